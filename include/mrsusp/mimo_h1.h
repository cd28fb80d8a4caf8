/**
 * @file mimo_h1.h
 * @brief Multi-input H1 frequency-response estimate and multiple coherence
 *        (SPEC §5.7, paper eqs. 14, 15), on top of welch.h.
 *
 * For m inputs U_1..U_m (1 <= m <= MRS_H1_MAX_INPUTS) and p outputs Y, per
 * frequency bin f_k:
 *
 *     S_ab = ⟨conj(U_a) U_b⟩   (m×m Hermitian),   S_aY = ⟨conj(U_a) Y⟩,
 *     S(f) H(f) = S_uY(f),     γ²(f) = S_uY^H S^{-1} S_uY / S_YY,
 *
 * so that Y(f) = Σ_b H_b(f) U_b(f): a pure delay τ on a path gives phase
 * −2πfτ (lagging). For m = 1 this is MATLAB tfestimate(u,y) (H1) and
 * mscohere(u,y), and H = scipy csd(u,y)/welch(u).
 *
 * Conditioning: cond(f) = λ_max/λ_min of the Hermitian S(f) (its 2-norm
 * condition number, from the eigenvalues). A bin where λ_max <= 0,
 * λ_min <= 0 or cond > cond_max is flagged invalid: H and γ² there are 0
 * (never Inf/NaN) and cond is +INFINITY when λ_min <= 0. Note that S(f) is an
 * average of K rank-one matrices (K = number of Welch segments), so it is
 * singular everywhere when K < m.
 */
#ifndef MRSUSP_MIMO_H1_H
#define MRSUSP_MIMO_H1_H

#include "mrsusp/cplx.h"
#include <stddef.h>

#include "mrsusp/status.h"
#include "mrsusp/welch.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest number of inputs. */
#define MRS_H1_MAX_INPUTS 8

typedef struct mrs_h1_options {
    /** Bins with cond(S) above this are invalid; finite, >= 1; default 1e12. */
    double cond_max;
} mrs_h1_options;

/** Fill @p opt with the defaults. NULL-safe. */
void mrs_h1_options_default(mrs_h1_options *opt);

/**
 * Result. All arrays are owned by the result (free with
 * mrs_h1_result_free()). Index conventions, with k the bin (0 <= k < nf),
 * b the input (0 <= b < m), o the output (0 <= o < p):
 */
typedef struct mrs_h1_result {
    size_t m;              /**< number of inputs */
    size_t p;              /**< number of outputs */
    size_t nf;             /**< number of bins (mrs_welch_nfreq()) */
    double *f;             /**< [nf] frequencies f_k [Hz] */
    mrs_complex *H;     /**< [m·p·nf] H[(b·p + o)·nf + k]: response of output o to input b,
                                [unit_Y / unit_U_b]; 0 at invalid bins */
    double *coherence;     /**< [p·nf] multiple coherence γ²_o(f) in [0,1] (up to rounding),
                                coherence[o·nf + k]; 0 at invalid bins or where S_YY = 0 */
    double *cond;          /**< [nf] 2-norm condition number of S(f), >= 1, +INFINITY if singular */
    unsigned char *valid;  /**< [nf] 1 valid, 0 flagged */
    size_t n_invalid;      /**< number of flagged bins */
    double *psd_in;        /**< [m·nf] input auto-spectra S_bb, psd_in[b·nf + k] */
    double *psd_out;       /**< [p·nf] output auto-spectra S_YY, psd_out[o·nf + k] */
} mrs_h1_result;

/** NULL-safe. */
void mrs_h1_result_free(mrs_h1_result *res);

/**
 * Estimate H and γ² from channels already transformed in @p w: inputs are the
 * channel numbers inputs[0..m-1], outputs outputs[0..p-1] (all must be
 * stored; repeats are allowed, a repeated input makes S singular).
 * @p opt may be NULL (defaults). On success *out holds a new result.
 * Errors: MRS_EINVAL (m = 0 or > MRS_H1_MAX_INPUTS, p = 0, NULL pointers,
 * channel not stored or out of range, bad cond_max), MRS_ENOMEM.
 * Flagged bins are not an error: check res->n_invalid.
 * Two inputs are solved in closed form (eigenvalues of the 2x2 Hermitian S
 * for the condition number, S^-1 by its adjugate), more inputs with GSL's
 * Hermitian eigensolver. The bins are independent: the two halves run on
 * a second POSIX thread made and joined within the call (one after the
 * other when none can be made), with the same result to the bit; @p w is
 * only read, so it must not be changed meanwhile.
 */
mrs_status mrs_h1_estimate(const mrs_welch *w, const size_t *inputs, size_t m,
                           const size_t *outputs, size_t p, const mrs_h1_options *opt,
                           mrs_h1_result **out, mrs_error *err);

/**
 * Convenience: Welch-transform the m input signals u[b] and p output
 * signals y[o] (each @p n samples at @p fs [Hz]) with @p wopt (NULL:
 * MATLAB defaults) and estimate as above. Errors as mrs_welch_create(),
 * mrs_welch_execute() (the message names "input b"/"output o") and
 * mrs_h1_estimate().
 */
mrs_status mrs_h1_from_signals(size_t n, double fs, const double *const *u, size_t m,
                               const double *const *y, size_t p,
                               const mrs_welch_options *wopt, const mrs_h1_options *opt,
                               mrs_h1_result **out, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
