/**
 * @file cplx.h
 * @brief The complex type of the public headers, mrs_complex: C99's
 *        `double complex` in C, `std::complex<double>` in C++.
 *
 * The two have the same layout (two doubles, real then imaginary: C11
 * 6.2.5, C++ [complex.numbers]), so arrays and struct members of one are
 * arrays and members of the other, and the x86-64 and AArch64 calling
 * conventions pass and return them alike. In C the typedef is the type the
 * library is built with; `double complex` variables may be used as they are.
 */
#ifndef MRSUSP_CPLX_H
#define MRSUSP_CPLX_H

#ifdef __cplusplus
#include <complex>
typedef std::complex<double> mrs_complex;
#else
#include <complex.h>
typedef double complex mrs_complex;
#endif

#endif
