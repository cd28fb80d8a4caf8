/**
 * @file spath.h
 * @brief Parametric models of the control-related (secondary) paths H_r, H_l
 *        for an FxLMS controller (SPEC §10, §7; paper sec. 4.4): an IIR
 *        B(z⁻¹)/A(z⁻¹) or a regularised FIR at the controller rate fs_c,
 *        fitted to a complex FRF; its errors per frequency, its modes, its
 *        frequency response, a real-time filter through it, and the files
 *        spath.json / spath_errors.csv / figure.
 *
 * Units: frequencies in Hz, sample rates in Hz, H in the FRF's units (for the
 * paths m s⁻² N⁻¹), phases in degrees in results, delays in samples.
 *
 * **The IIR fit** (mrs_spath_fit with ::MRS_SPATH_IIR). The model is
 *
 *     H(z) = z^-d · B(z⁻¹)/A(z⁻¹),  B = b0 + b1 z⁻¹ + … + b_nb z^-nb,
 *                                    A = 1 + a1 z⁻¹ + … + a_na z^-na,
 *
 * fitted to the bins f_k of the band (default 1–25 Hz) that the caller marks
 * used, at z_k = exp(j 2π f_k / fs_c). Levy's linearised error
 * B(z_k) − H_k A(z_k) is weighted to make it relative (÷|H_k|) and by the
 * optional per-bin weights (inverse variance of the H1 estimate from the
 * coherence, γ²/(1 − γ²), and the caller's own); Sanathanan–Koerner
 * iterations then divide by |A^(i−1)(z_k)| so that the error becomes the true
 * relative error |Ĥ − H|/|H| at convergence. The iterate with the smallest
 * true weighted relative error is kept.
 *
 * *Conditioning.* The band occupies only ωT ∈ [0.0126, 0.314] rad at 500 Hz:
 * every column z_k^-j of the monomial basis is nearly the same vector. For
 * the linearised vehicle's path (481 bins), the monomial least-squares matrix
 * of the SK step, columns scaled to unit norm, has condition numbers 2.7e3,
 * 8e5, 4e8, 7e11, 5e15 at n = na = nb = 2, 4, 6, 8, 10 and beyond 1e16 (no
 * digit left) from n = 11 on (report field cond_monomial). So B and A are
 * represented in polynomial bases that are orthonormal on the fit bins under
 * each iteration's weights, built by the Arnoldi (Stieltjes) recurrence
 * z·q_j = Σ h_ij q_i; each block of the least-squares matrix then has
 * orthonormal columns, and the matrix condition numbers of 2–40 up to n = 8
 * and 1e3–1e7 for n = 9–19 (report field cond: what remains is the angle
 * between the B and A blocks). From n = 20 on the problem itself is nearly
 * rank deficient (the linearised path has 20 poles, so a common factor of B
 * and A costs nothing; 1e9–2e15), which GSL's column-pivoted QR with rank
 * detection, the solver throughout, handles. The
 * roots come straight from that representation (eigenvalues of the
 * recurrence matrix with its last column replaced, GSL's nonsymmetric
 * eigensolver) and the model is kept in factored form: gain, zeros, poles and
 * second-order sections. The expanded b, a are derived from the sections (a
 * forward, accurate computation) for the interface and the files, but a
 * polynomial in z⁻¹ with poles near z = 1 cannot be evaluated accurately in
 * direct form: for the same fits, Horner on b, a is off by 7e-5 relative at
 * n = 8, 5e-3 at n = 9 and by 0.6 to 180 (relative) from n = 10 on. Response and
 * filter therefore use the sections whenever the model has them (nsos > 0).
 *
 * *Stability.* Poles with |p| ≥ 1 are reflected to 1/conj(p), poles beyond
 * r_max (default 0.9999) are pulled back to r_max, and B is then fitted again
 * by linear least squares for that fixed A; model.n_stabilised counts them.
 *
 * *Order.* Given (na, nb), or automatic: the smallest n = na = nb in
 * 1..n_max (default 12) whose maximum phase error is below 20° and maximum
 * magnitude error below 2 dB over the criterion bins; if none meets it, the
 * one with the smallest score max(phase/20°, magnitude/2 dB), with
 * criterion_met = 0.
 *
 * *Criterion bins.* The fit bins, and when coherence is given only those with
 * γ² ≥ coherence_min (default 0.9). Why 0.9: the H1 estimate's own random
 * error is ε = √((1 − γ²)/(2 n_d γ²)) relative (Bendat & Piersol); with the
 * pipeline's n_d = 8 Welch segments (SPEC §5.6) that is 0.083 (0.7 dB, 4.8°)
 * at γ² = 0.9, so the largest of a few hundred bins (≈ 3ε: 1.9 dB, 14°) stays
 * inside the 2 dB / 20° criterion; at γ² = 0.8 it would not (3ε: 3.1 dB,
 * 21°), and the criterion would judge the estimator's noise, not the model.
 *
 * **The FIR fit** (::MRS_SPATH_FIR): h[0..L−1] at fs_c (after the delay d)
 * by the same weighted relative least squares plus Tikhonov λ‖h‖².
 * λ = fir_lambda × the squared norm of each column of the weighted matrix
 * (all columns have the same, Σ w), so it is dimensionless and does not depend
 * on the units of H. Solved by GSL's Cholesky of the regularised normal
 * equations, whose Gram matrix is Toeplitz (λ bounds their condition number by
 * 1 + L/fir_lambda), or by pivoted QR when fir_lambda = 0. The band alone
 * hardly determines the taps (the columns e^−jnωT are nearly parallel on
 * ωT ≤ 0.31: condition 1e16 for 16 taps), so λ matters for the taps but
 * little for the response: on the linearised vehicle λ = 1e-10 and 1e-4 give
 * the same errors, but taps whose second half holds 70 % resp. 18 % of the
 * norm. The length matters: the body mode (1.4 Hz, ζ ≈ 0.2) decays with
 * τ ≈ 0.55 s, and 256 / 512 / 1024 taps (0.5 / 1 / 2 s) give 29° / 16° / 3.6°
 * and 4.8 / 2.6 / 0.6 dB maximum errors there.
 *
 * **The FxLMS verdict** (paper sec. 4.4, after its ref. [22]): FxLMS converges
 * when the phase error between the secondary-path model and the actual path
 * is below 90° at every analysed frequency; here at every fit bin (the
 * criterion's coherence threshold does not apply: a bin that is used in the
 * fit is judged).
 *
 * **Modes** of a fitted model: each pole p (one per conjugate pair) mapped to
 * s = fs_c ln p, natural frequency |s|/2π, damping ratio −Re s/|s|, sorted by
 * frequency; poles at 0 (pure delays) have no mode. The first resonance is
 * the lowest mode inside the band with ζ ≤ resonance_zeta_max (default 0.3).
 */
#ifndef MRSUSP_SPATH_H
#define MRSUSP_SPATH_H

#include "mrsusp/cplx.h"
#include <stddef.h>

#include "mrsusp/core.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"
#include "mrsusp/linearize.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MRS_SPATH_MAX_ORDER 24    /**< IIR na, nb at most */
#define MRS_SPATH_MAX_TAPS 1024   /**< FIR length at most */
/** Second-order sections of an IIR model at most (⌈MRS_SPATH_MAX_ORDER/2⌉). */
#define MRS_SPATH_MAX_SECTIONS ((MRS_SPATH_MAX_ORDER + 1) / 2)
/** Pure delay at most [samples]. */
#define MRS_SPATH_MAX_DELAY 1024
/** Size of a path name, including the NUL. */
#define MRS_SPATH_NAME_SIZE 32

typedef enum mrs_spath_kind { MRS_SPATH_IIR = 0, MRS_SPATH_FIR = 1 } mrs_spath_kind;

/** One mode of a model: natural frequency [Hz] and damping ratio [-]
 *  (1 for a real pole). */
typedef struct mrs_spath_mode {
    double f_n, zeta;
} mrs_spath_mode;

/**
 * Plain data, copyable: a fitted (or given) model of one path.
 *
 * IIR: H(u) = u^delay · B(u)/A(u) with u = z⁻¹ = exp(−j2πf/fs); B = b[0..nb],
 * A = a[0..na], a[0] = 1. When nsos > 0 the model also holds its factored
 * form, which is what mrs_spath_response() and the filter use:
 *
 *     H(u) = u^delay · Π_s (sos[s][0] + sos[s][1] u + sos[s][2] u²)
 *                        / (1 + sos[s][4] u + sos[s][5] u²)       (sos[s][3] = 1)
 *          = u^delay · gain · u^(nb − n_zeros) · Π_i (1 − zeros_i u) / Π_j (1 − poles_j u)
 *
 * (the gain in the first section; u^(nb − n_zeros): zeros at z = ∞, i.e.
 * leading b coefficients that are zero). A model with nsos = 0 (built by hand
 * with only b, a) is evaluated and filtered in direct form.
 *
 * FIR: h = b[0..nb] (L = nb + 1 taps), na = 0, a[0] = 1, nsos = 0.
 *
 * The summary fields are those of the fit; NaN and 0 for a model built from
 * coefficients.
 */
typedef struct mrs_spath_model {
    mrs_spath_kind kind;
    double fs;                       /**< model sample rate [Hz] */
    unsigned delay;                  /**< pure delay z^-delay [samples] */
    size_t nb, na;                   /**< IIR: b[0..nb], a[0..na] with a[0] = 1; FIR: h = b[0..nb], na = 0 */
    double b[MRS_SPATH_MAX_TAPS];
    double a[MRS_SPATH_MAX_ORDER + 1];

    /* factored form (IIR) */
    size_t nsos;                                  /**< sections; 0: b, a only */
    double sos[MRS_SPATH_MAX_SECTIONS][6];        /**< [b0 b1 b2 1 a1 a2] in u = z⁻¹ */
    size_t n_poles, n_zeros;                      /**< finite poles (= na), finite zeros (≤ nb) */
    mrs_complex poles[MRS_SPATH_MAX_ORDER];    /**< z-plane, conjugate pairs adjacent */
    mrs_complex zeros[MRS_SPATH_MAX_ORDER];    /**< z-plane, conjugate pairs adjacent */
    double gain;                                  /**< first non-zero b coefficient */

    /* modes (IIR) */
    size_t n_modes;                               /**< one per conjugate pair or real pole */
    mrs_spath_mode modes[MRS_SPATH_MAX_ORDER];    /**< sorted by f_n */
    double first_resonance_hz;                    /**< NaN if none */
    double first_resonance_zeta;                  /**< NaN if none */

    /* fit summary */
    char name[MRS_SPATH_NAME_SIZE];               /**< path name ("r", "l"); "" if none */
    double band_lo, band_hi;                      /**< fit band [Hz] */
    double max_phase_error_deg;                   /**< |phase error| max over the criterion bins */
    double max_magnitude_error_db;                /**< |magnitude error| max over the criterion bins */
    double rms_phase_error_deg;                   /**< RMS over the criterion bins */
    double rms_magnitude_error_db;                /**< RMS over the criterion bins */
    double max_phase_error_all_deg;               /**< |phase error| max over every fit bin */
    int criterion_met;                            /**< both maxima below the limits */
    int fxlms_condition_met;                      /**< |phase error| < 90° at every fit bin */
    unsigned n_stabilised;                        /**< poles reflected or pulled inside */
} mrs_spath_model;

/* ---- options and fit ------------------------------------------------------ */

/** Fit options. Initialise with mrs_spath_options_default(); NULL means defaults. */
typedef struct mrs_spath_options {
    const char *name;            /**< path name for messages and files (≤ 31 chars);
                                      NULL: "path" */
    mrs_spath_kind kind;         /**< ::MRS_SPATH_IIR (default) or ::MRS_SPATH_FIR */
    double fs;                   /**< controller rate fs_c [Hz]: default 500; finite, > 0,
                                      and fs/2 > band_hi (MRS_ERANGE otherwise) */
    double band_lo;              /**< fit band start [Hz], default 1; ≥ 0 */
    double band_hi;              /**< fit band end [Hz], default 25; > band_lo */

    int auto_order;              /**< 1 (default): automatic order (see the file comment);
                                      0: na, nb as given */
    size_t na, nb;               /**< IIR order when auto_order = 0: 0..MRS_SPATH_MAX_ORDER
                                      each (default 8, 8) */
    size_t n_max;                /**< automatic order: n = 1..n_max, default 12,
                                      1..MRS_SPATH_MAX_ORDER */
    unsigned delay;              /**< pure delay d [samples], default 0,
                                      ≤ MRS_SPATH_MAX_DELAY (not searched) */
    int delay_search;            /**< 1: search d = 0..delay_max (then delay is
                                      ignored); default 0 */
    unsigned delay_max;          /**< largest d searched, default 10, ≤ MRS_SPATH_MAX_DELAY */

    unsigned max_iterations;     /**< SK iterations at most, including Levy's first
                                      one: default 30, 1..1000 (1: Levy only) */
    double tolerance;            /**< SK stops when the response changes by less than
                                      this, relative to |H|, at every bin: default 1e-10,
                                      in (0, 1) */
    double r_max;                /**< largest pole radius, default 0.9999, in (0, 1) */

    double max_phase_error_deg;  /**< criterion, default 20 [deg], > 0 */
    double max_magnitude_error_db; /**< criterion, default 2 [dB], > 0 */
    double coherence_min;        /**< criterion bins: γ² ≥ this when coherence is
                                      given; default 0.9, in [0, 1] */
    int coherence_weighting;     /**< 1 (default): weight each bin by γ²/(1 − γ²) (γ²
                                      clamped to [0.001, 0.999]) when coherence is given */
    const double *weights;       /**< extra per-bin weights (the caller's n values,
                                      finite, ≥ 0), or NULL */

    size_t taps;                 /**< FIR length L, default 1024 (2.05 s at 500 Hz,
                                      ≈ 3.7 decay times of the body mode; see above),
                                      1..MRS_SPATH_MAX_TAPS */
    double fir_lambda;           /**< FIR Tikhonov weight relative to the squared
                                      column norm of the weighted matrix, default 1e-4,
                                      ≥ 0, finite (0: no regularisation, needs
                                      2 × fit bins ≥ L) */

    double resonance_zeta_max;   /**< first resonance: ζ at most, default 0.3, in (0, 1] */
    mrs_progress progress;       /**< automatic order / delay search progress; none by
                                      default */
} mrs_spath_options;

void mrs_spath_options_default(mrs_spath_options *o);

/** One candidate of the order / delay search. */
typedef struct mrs_spath_trial {
    size_t na, nb;               /**< IIR order (FIR: na = 0, nb = L − 1) */
    unsigned delay;
    mrs_status status;           /**< MRS_OK, or why this candidate failed */
    double max_phase_error_deg, max_magnitude_error_db;
    double score;                /**< max(phase/limit, magnitude/limit) */
    int criterion_met;
    unsigned iterations;
    unsigned n_stabilised;
} mrs_spath_trial;

/** Errors of a model against a reference on the caller's grid. */
typedef struct mrs_spath_errors {
    size_t n;                    /**< bins of the caller's grid */
    double *f;                   /**< [Hz], n */
    mrs_complex *H_ref;       /**< the reference (copied), n */
    mrs_complex *H_model;     /**< the model's response, n */
    double *magnitude_error_db;  /**< 20 log10(|H_model|/|H_ref|); NaN where not used */
    double *phase_error_deg;     /**< arg H_model − arg H_ref wrapped to (−180, 180];
                                      NaN where not used */
    unsigned char *used;         /**< 1: evaluated (in band, use mask set) */
    unsigned char *criterion;    /**< 1: one of the criterion bins */
    size_t n_used, n_criterion;
    double max_phase_error_deg, max_phase_error_at_hz;           /**< criterion bins */
    double max_magnitude_error_db, max_magnitude_error_at_hz;    /**< criterion bins */
    double rms_phase_error_deg, rms_magnitude_error_db;          /**< criterion bins */
    double max_phase_error_all_deg, max_phase_error_all_at_hz;   /**< every used bin */
    double max_magnitude_error_all_db;                           /**< every used bin */
    int criterion_met;           /**< criterion maxima below the limits */
    int fxlms_condition_met;     /**< |phase error| < 90° at every used bin */
} mrs_spath_errors;

/** Free the arrays of @p e and zero it. NULL-safe. */
void mrs_spath_errors_free(mrs_spath_errors *e);

/** What a fit did beyond the model. */
typedef struct mrs_spath_fit_report {
    mrs_spath_errors errors;     /**< of the chosen model on the caller's grid */
    size_t n_fit_bins;           /**< bins in the band with use set */
    unsigned iterations;         /**< SK iterations of the chosen model (IIR) */
    int converged;               /**< SK met the tolerance (IIR) */
    double cond;                 /**< condition number (1/rcond, 1-norm) of the final
                                      least-squares matrix as solved */
    double cond_monomial;        /**< the same problem in the monomial basis, columns
                                      scaled to unit norm (IIR; for comparison) */
    double relative_rms_error;   /**< √(Σ w|Ĥ−H|²/|H|² / Σ w) over the fit bins */
    size_t n_trials;
    mrs_spath_trial *trials;     /**< every candidate tried, in order */
} mrs_spath_fit_report;

/** Free the arrays of @p r and zero it. NULL-safe. */
void mrs_spath_fit_report_free(mrs_spath_fit_report *r);

/**
 * Fit a model of one path to its FRF.
 * @param f_hz      bin frequencies [Hz], @p n values, finite, ≥ 0, strictly
 *                  increasing (MRS_EINVAL naming the bin)
 * @param H         complex FRF, @p n values; finite and non-zero at every fit bin
 *                  (MRS_EINVAL naming the bin)
 * @param use       per-bin mask (non-zero: usable), or NULL (all)
 * @param coherence γ² per bin in [0, 1] at the fit bins, or NULL (none): selects
 *                  the criterion bins and, optionally, weights the fit
 * @param n         number of bins, ≥ 1
 * @param opt       options, NULL: defaults
 * @param model     out: the model (with the summary fields and the modes)
 * @param report    out (may be NULL): errors per bin, the search, conditioning;
 *                  free with mrs_spath_fit_report_free()
 * @return MRS_OK; MRS_EINVAL (NULL argument, bad data, bad option);
 *         MRS_ERANGE (no used bin in the band — the message names the band and
 *         what the FRF covers —, band at or above fs/2, order, taps or delay out
 *         of range, too few bins for the order); MRS_ENUMERIC / MRS_ESINGULAR
 *         (no model could be computed or stabilised; the message names the path
 *         and the order); MRS_ENOMEM; MRS_EINTERRUPTED (progress callback).
 *         On error @p model and @p report are zeroed.
 */
mrs_status mrs_spath_fit(const double *f_hz, const mrs_complex *H, const unsigned char *use,
                         const double *coherence, size_t n, const mrs_spath_options *opt,
                         mrs_spath_model *model, mrs_spath_fit_report *report, mrs_error *err);

/**
 * Errors of @p m against the complex reference @p H_ref on the grid @p f_hz
 * (e.g. the noise-free linearised model, mrs_linear_model_frf()), over the
 * band of @p opt with the criterion of @p opt (NULL: defaults; opt->fs is not
 * used: the model's own rate is, and the band must lie below its Nyquist
 * frequency). @p use, @p coherence as for mrs_spath_fit(). Free @p out with
 * mrs_spath_errors_free(). Errors as mrs_spath_fit()'s data checks, MRS_EINVAL
 * for a NULL or malformed model; MRS_ENOMEM.
 */
mrs_status mrs_spath_evaluate(const mrs_spath_model *m, const double *f_hz,
                              const mrs_complex *H_ref, const unsigned char *use,
                              const double *coherence, size_t n, const mrs_spath_options *opt,
                              mrs_spath_errors *out, mrs_error *err);

/**
 * Fit the path from input @p b to output @p o of the FRF table @p t (frf.h):
 * its bins above 0 Hz (the DC bin is no path estimate), used where the table
 * marks them valid, not removed, and |H| > 0, with the table's coherence
 * when it has one; opt->name (NULL: the input's name) names the path in
 * errors. When @p lm is given and @p side is 0 (fr) or 1 (fl), also the
 * model's errors against that input of the linearised vehicle on the same
 * bins (the honest error, the FRF being noisy) into @p vs_linear (free with
 * mrs_spath_errors_free(); zeroed otherwise). Errors: MRS_EINVAL (NULL,
 * indices), those of mrs_spath_fit() and mrs_linear_model_frf(), MRS_ENOMEM.
 */
mrs_status mrs_spath_fit_frf(const mrs_frf *t, size_t o, size_t b, const mrs_spath_options *opt,
                             const mrs_linear_model *lm, int side, mrs_spath_model *model,
                             mrs_spath_fit_report *report, mrs_spath_errors *vs_linear,
                             mrs_error *err);

/* ---- models ------------------------------------------------------------- */

/**
 * An IIR model from its coefficients (e.g. designed elsewhere): b[0..nb],
 * a[0..na] (a[0] ≠ 0; both are divided by it), fs > 0 [Hz], delay ≤
 * MRS_SPATH_MAX_DELAY. The roots are found with gsl_poly_complex_solve (so
 * with the accuracy the coefficients allow; exact for the low orders one
 * writes by hand) and the sections, modes and first resonance (in
 * [band_lo, band_hi] = [0, fs/2], ζ ≤ 0.3) are filled; summary fields NaN.
 * MRS_EINVAL (NULL, non-finite, a[0] = 0, all b zero), MRS_ERANGE (orders,
 * delay), MRS_ENUMERIC (root finding failed).
 */
mrs_status mrs_spath_model_from_ba(const double *b, size_t nb, const double *a, size_t na,
                                   double fs, unsigned delay, mrs_spath_model *m,
                                   mrs_error *err);

/** A FIR model h[0..taps−1] at fs [Hz] with delay; taps 1..MRS_SPATH_MAX_TAPS. */
mrs_status mrs_spath_model_from_fir(const double *h, size_t taps, double fs, unsigned delay,
                                    mrs_spath_model *m, mrs_error *err);

/** Frequency response at f_hz[0..n) (Hz). Uses the sections when nsos > 0. */
void mrs_spath_response(const mrs_spath_model *m, const double *f_hz, size_t n,
                        mrs_complex *H);

/**
 * Modes of the poles of @p m (see the file comment) into @p modes (capacity
 * MRS_SPATH_MAX_ORDER), sorted by f_n; returns their number. The first
 * resonance in [f_lo, f_hi] with ζ ≤ @p zeta_max into @p f_first / @p
 * zeta_first (NaN if none; either may be NULL).
 */
size_t mrs_spath_modes(const mrs_spath_model *m, double f_lo, double f_hi, double zeta_max,
                       mrs_spath_mode *modes, double *f_first, double *zeta_first);

/* ---- real-time filter ------------------------------------------------------ */

/**
 * Real-time filter through the model: allocates in create only.
 *
 * Structure: for IIR models with sections, a cascade of second-order
 * sections, each in direct form II transposed (as dsp.h's Butterworth), then
 * the delay line; the cascade because the direct form of a fitted polynomial
 * of order 8–24 with poles at ωT ≈ 0.02 would need more digits than a double
 * has (file comment), DF2T because it needs two states per section and has
 * the good round-off of the transposed forms. IIR without sections (nsos = 0):
 * one DF2T over b, a. FIR: a doubled circular buffer (one contiguous dot
 * product per sample).
 */
typedef struct mrs_spath_filter mrs_spath_filter;

/** NULL with @p err set: NULL model, fs ≤ 0, orders/taps/sections/delay out of
 *  range, non-finite coefficients (MRS_EINVAL/MRS_ERANGE), MRS_ENOMEM. */
mrs_spath_filter *mrs_spath_filter_create(const mrs_spath_model *m, mrs_error *err);
/** One sample in, one out; allocates nothing, no checks (x finite). */
double mrs_spath_filter_step(mrs_spath_filter *f, double x);
/** Zero the state (as created). NULL-safe. */
void mrs_spath_filter_reset(mrs_spath_filter *f);
/** NULL-safe. */
void mrs_spath_filter_destroy(mrs_spath_filter *f);

/* ---- files ------------------------------------------------------------------ */

/**
 * Write into the existing folder @p dir:
 *  - spath.json: {"mrsusp_version", "command"?, "paths": {NAME: {...}}} with per
 *    path kind ("iir"/"fir"), fs_hz, b, a (or h), delay_samples, order
 *    ({na, nb} or {taps}), sos, poles / zeros ([re, im] pairs), gain,
 *    max_phase_error_deg, max_magnitude_error_db, rms errors,
 *    max_phase_error_all_deg, criterion_met, fxlms_condition_met, modes
 *    ([{f_n_hz, zeta}]), first_resonance_hz, band_hz, n_stabilised and, when a
 *    report is given, the fit's conditioning, iterations and search;
 *  - spath_errors.csv: one row per bin and path (long format): path, f_Hz, |H|,
 *    arg H, |Ĥ|, arg Ĥ, magnitude and phase errors, used, criterion;
 *  - with @p o->figures: the figure spath_fit (.csv, .gp and, when rendering,
 *    .png, .svg): FRF vs model magnitude, phase, and phase error with the
 *    ±90° lines (plot.h).
 * @p models[i] are named by their name field (non-empty, distinct; MRS_EINVAL).
 * @p reports may be NULL or hold NULL entries (no per-bin errors: the CSV and
 * figure then show only the paths that have them). @p o NULL: defaults
 * (f_max_plot 0: the band end of the first model).
 */
mrs_status mrs_spath_write(const char *dir, const mrs_spath_model *const *models,
                           const mrs_spath_fit_report *const *reports, size_t n_paths,
                           const mrs_output_options *o, mrs_error *err);

/**
 * Read the path @p name (NULL: the first) of a spath.json into @p m: the
 * coefficients exactly as written (17 digits), the sections, roots, modes and
 * summary. A file without sections (written by hand) gets them from b, a as
 * mrs_spath_model_from_ba(). MRS_EIO, MRS_EFORMAT (naming the key),
 * MRS_ENOTFOUND (no such path), MRS_ERANGE (orders).
 */
mrs_status mrs_spath_read(const char *path, const char *name, mrs_spath_model *m,
                          mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
