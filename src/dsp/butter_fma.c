/* The Butterworth recursions (butter_kern.h) compiled for x86 processors
 * with AVX2 and FMA: butter.c calls these when the processor has both
 * (the same bits as its own compilation, about twice as fast: the fused
 * multiply-adds are single instructions instead of libm calls). */
#include "dsp_internal.h"

#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma,avx512f,avx512vl")
#endif

#define KERN_FMA(a, b, c) __builtin_fma((a), (b), (c))
#define KERN_VFMA(a, b, c)                                                                     \
    ((kern_v4d)_mm256_fmadd_pd((__m256d)(a), (__m256d)(b), (__m256d)(c)))
#include "butter_kern.h"

void mrs_dsp_fma_sosfilt(const double *sos, size_t nsec, double *zi, const double *x, double *y,
                         size_t n)
{
    kern_sosfilt(sos, nsec, zi, x, y, n);
}

void mrs_dsp_fma_sosfilt4_inplace(const double *c, const double *zi0, double *v, size_t m,
                                  int dir)
{
    kern_sosfilt4_inplace(c, zi0, v, m, dir);
}

void mrs_dsp_fma_filtfilt4(const double *sos, const double *zi, size_t padlen, size_t nl,
                           const mrs_dsp_chan *x, size_t n, size_t q, size_t first, size_t count,
                           double *const *y, double *work)
{
    const kern_filter f = {sos, zi, 4, padlen};
    kern_filtfilt4(&f, nl, x, n, q, first, count, y, work);
}

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

int mrs_dsp_have_fma(void)
{
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
#else
int mrs_dsp_have_fma(void)
{
    return 0; /* butter.c's own compilation is the one (never calls these) */
}

void mrs_dsp_fma_sosfilt(const double *sos, size_t nsec, double *zi, const double *x, double *y,
                         size_t n)
{
    (void)sos, (void)nsec, (void)zi, (void)x, (void)y, (void)n;
}

void mrs_dsp_fma_sosfilt4_inplace(const double *c, const double *zi0, double *v, size_t m,
                                  int dir)
{
    (void)c, (void)zi0, (void)v, (void)m, (void)dir;
}

void mrs_dsp_fma_filtfilt4(const double *sos, const double *zi, size_t padlen, size_t nl,
                           const mrs_dsp_chan *x, size_t n, size_t q, size_t first, size_t count,
                           double *const *y, double *work)
{
    (void)sos, (void)zi, (void)padlen, (void)nl, (void)x, (void)n, (void)q, (void)first;
    (void)count, (void)y, (void)work;
}
#endif
