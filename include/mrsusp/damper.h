/**
 * @file damper.h
 * @brief MR damper studies (SPEC §3.6, §8; paper sec. 2.3, 3.3): sinusoidal
 *        force–velocity loops, the modulation effect, the Noël–Schoukens
 *        Bouc–Wen benchmark, fitting the damper model to test data, and the
 *        files and figures of `mrsusp damper loops|modulation|benchmark|fit`
 *        (the figures of Figs. 4 and 8 are reproduce's too).
 *
 * Conventions. Piston velocity v [m/s], displacement x [m], force F [N] in the
 * model's sign convention F = −γ p − c v (the force opposes the velocity:
 * F·v < 0 for a dissipating damper). The control input u is the model's
 * "current" i [A] of eqs. 8–9; it must lie in [0, i_max] (params.i_max).
 *
 * **Loop width (definition).** The force–velocity loop of a sinusoidal test
 * has two branches (accelerating and decelerating). Because p saturates at
 * |p| = 1 soon after every reversal (n = 2, SPEC §3.6), the force at v = 0 is
 * ±γ p on both branches whatever the frequency; what grows with frequency is
 * the velocity the piston has reached when the force passes through zero
 * after a reversal. So the *loop width* is the velocity difference between the
 * two branches at F = 0, `width_velocity` [m/s] (zero crossings located by
 * linear interpolation on a dense grid). Also reported: the force gap between
 * the branches at v = 0 [N], and the energy dissipated per cycle
 * E = −∮ F dx [J] (area of the force–displacement loop).
 *
 * Nothing here prints; every fallible call returns ::mrs_status and fills the
 * optional ::mrs_error.
 */
#ifndef MRSUSP_DAMPER_H
#define MRSUSP_DAMPER_H

#include <stddef.h>

#include "mrsusp/bouc_wen.h"
#include "mrsusp/core.h"
#include "mrsusp/io.h"
#include "mrsusp/params.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ======================================================================
 * Time-domain damper simulation (any velocity and control signal)
 * ====================================================================== */

/** What a simulation did beyond its output. */
typedef struct mrs_damper_sim_info {
    size_t clamped;      /**< samples whose control was outside [0, i_max] (clamped) */
    size_t substeps;     /**< integration segments (n = 2) or RK4 substeps (other n) */
} mrs_damper_sim_info;

/**
 * Force of one damper driven by sampled piston velocity @p v [m/s] and control
 * @p u [A] (n samples at @p fs [Hz], > 0), from p(0) = @p p0 (|p0| <= 10).
 * Between samples v and λ(u) are linearly interpolated (γ, c are applied at
 * the samples). For n = 2 eq. 7 with eq. 8 is separable, ṗ = λ s v g(p) with
 * g = 1 − p² (p v >= 0) or 1 + (2ε − 1) p² (p v < 0), and is solved in closed
 * form (tanh/tan of Θ = s∫λv dt, Simpson-exact for the linear pieces, split
 * where v changes sign): exact for the interpolated inputs and unconditionally
 * stable however stiff the reversal is at s_bw = 1000. Other n: classical RK4
 * in substeps chosen per sample so that h·|∂ṗ/∂p| <= 0.5. Control outside [0, i_max] is
 * clamped and counted in @p info (may be NULL). Outputs @p F (n values) and
 * @p p_out (may be NULL) at the samples. Errors: MRS_EINVAL (arguments),
 * MRS_EFORMAT (non-finite input, naming the signal, sample and time),
 * MRS_ENUMERIC (non-finite state, naming the time).
 */
mrs_status mrs_damper_simulate(const mrs_params *par, size_t n, double fs, const double *v,
                               const double *u, double p0, double *F, double *p_out,
                               mrs_damper_sim_info *info, mrs_error *err);

/* ======================================================================
 * Sinusoidal loops (Fig. 4)
 * ====================================================================== */

/** One sinusoidal test: x(t) = X sin(2π f t), constant current. */
typedef struct mrs_damper_sine_case {
    double frequency_hz; /**< f [Hz], in (0, 1000] */
    double amplitude_m;  /**< X [m], in (0, 1] */
    double current_a;    /**< i [A], in [0, i_max] */
} mrs_damper_sine_case;

/** One steady-state period of a sinusoidal test and its figures. */
typedef struct mrs_damper_loop {
    mrs_damper_sine_case sine;
    size_t n;                /**< samples in the period (t in [0, T)) */
    double *t;               /**< time from the start of the period [s] */
    double *x;               /**< displacement [m] */
    double *v;               /**< velocity [m/s] */
    double *F;               /**< force [N] */
    double *p;               /**< hysteretic variable [-] */
    double peak_force_n;     /**< max |F| over the period [N] */
    double width_velocity;   /**< loop width: |Δv| between branches at F = 0 [m/s] */
    double force_gap_n;      /**< |ΔF| between branches at v = 0 [N] */
    double energy_j;         /**< dissipated energy per cycle −∮F dx [J] */
    double p_max;            /**< max |p| over the period */
    int periods;             /**< periods integrated before the recorded one */
} mrs_damper_loop;

/** Fig. 4 defaults: fills up to @p cap cases, returns their number (10):
 *  6 Hz / 5 mm at 0, 0.37, 0.5, 0.63, 0.8, 1.15, 1.4 A (Fig. 4a), then
 *  1.4 A at 1.5 Hz / 15 mm, 6 Hz / 5 mm, 20 Hz / 2 mm (Fig. 4b). */
size_t mrs_damper_default_cases(mrs_damper_sine_case *out, size_t cap);

/**
 * Integrate eq. 7 for the sinusoidal piston motion of @p c with GSL's adaptive
 * rkf45 (abs/rel tolerance 1e-10), from rest (p = 0) period by period until
 * p at the period start changes by less than 1e-9 (at least 2, at most 200
 * periods), then record one period at @p n_per_period (>= 16) samples.
 * Errors: MRS_EINVAL / MRS_ERANGE (case outside its ranges; a current outside
 * [0, i_max] is refused, not clamped), MRS_ENUMERIC, MRS_ENOCONV, MRS_ENOMEM.
 * Free with mrs_damper_loop_free().
 */
mrs_status mrs_damper_sine_loop(const mrs_params *par, const mrs_damper_sine_case *c,
                                size_t n_per_period, mrs_damper_loop *out, mrs_error *err);
/** Free the arrays of @p l (NULL-safe) and zero it. */
void mrs_damper_loop_free(mrs_damper_loop *l);

/* ======================================================================
 * Modulation effect (Fig. 8, paper sec. 3.3)
 * ====================================================================== */

typedef struct mrs_damper_mod_options {
    double piston_frequency_hz; /**< carrier f0 [Hz] (12) */
    double piston_amplitude_m;  /**< [m] (0.001) */
    double current_mean_a;      /**< [A] (0.36) */
    double current_std_a;       /**< [A] (0.15) */
    double fs;                  /**< simulation sample rate [Hz] (2000) */
    double duration_s;          /**< recorded length [s] (64), after 1 s of settling */
    double welch_segment_s;     /**< Welch segment [s] (4: 0.25 Hz resolution), Hann, 50 % */
    double f_max_hz;            /**< PSDs reported up to [Hz] (50), <= fs/2 */
    double excess_db;           /**< sideband: random PSD above constant PSD by (10 dB) */
    double sideband_drop_db;    /**< ... and within this of the sideband peak (20 dB) */
    unsigned long seed;         /**< seed of the random currents (1); see mrs_damper_modulation */
} mrs_damper_mod_options;

void mrs_damper_mod_options_default(mrs_damper_mod_options *o);

/** One current case of the modulation study. */
typedef struct mrs_damper_mod_case {
    double bandwidth_hz;        /**< 0 = constant current */
    double current_mean, current_std; /**< achieved over the record (after clamping) [A] */
    size_t clamped;             /**< samples of the record clamped to [0, i_max] */
    double *psd_current;        /**< [A²/Hz], nfreq values */
    double *psd_force;          /**< [N²/Hz], nfreq values */
    double force_rms;           /**< [N] */
    double sideband_lo_hz, sideband_hi_hz; /**< extent around f0 (NaN for constant) */
    double harmonic_hz[5];      /**< f0·1..5 */
    double harmonic_psd[5];     /**< force PSD peak within ±0.5 Hz of each [N²/Hz], from the
                                     full spectrum (up to fs/2, not only f_max); NaN above fs/2 */
} mrs_damper_mod_case;

typedef struct mrs_damper_mod_result {
    mrs_damper_mod_options options; /**< the options the study ran with (defaults filled in) */
    size_t nfreq;               /**< bins 0..f_max */
    double *freq;               /**< [Hz] */
    size_t ncases;              /**< constant first, then one per bandwidth */
    mrs_damper_mod_case *cases;
} mrs_damper_mod_result;

/**
 * Run the modulation study: the constant-current case (i = mean) and one case
 * per bandwidth in @p bandwidths (n_bw values in (0, fs/2)). Current for the
 * b-th band B (b = 0, 1, ...): the simulator's band-limited random current,
 * mrs_sim_random_current (sim.h) over the recorded duration_s with seed
 * @p opt->seed and stream b: GSL mt19937 Gaussian noise, FFT brick wall at B,
 * mean and std exact after clamping to [0, i_max] (clamped samples counted).
 * So one seed gives the same current as a simulator corner of that stream
 * with the same fs, length, mean, std and bandwidth, and a case's current does
 * not depend on the other bandwidths. The 1 s of settling before the record
 * is the current's periodic continuation (the FFT-made noise is circular).
 * Force by mrs_damper_simulate; PSDs by Welch (mrs_welch).
 *
 * **Sideband extent (definition).** With S_r the random-case force PSD and
 * S_c the constant-case one, the excess is ΔS = S_r − S_c. Starting 1 Hz
 * either side of f0 (the carrier line itself is excluded) and moving outward,
 * a bin belongs to the sideband while S_r >= S_c·10^(excess_db/10) and
 * ΔS >= ΔS_peak·10^(−sideband_drop_db/10), ΔS_peak being the largest ΔS in
 * [f0 − B, f0 + B] minus the excluded ±1 Hz (clipped to [0, f_max]). The lower
 * and upper edges reached are sideband_lo_hz, sideband_hi_hz.
 */
mrs_status mrs_damper_modulation(const mrs_params *par, const mrs_damper_mod_options *opt,
                                 const double *bandwidths, size_t n_bw,
                                 mrs_damper_mod_result *out, mrs_error *err);
void mrs_damper_mod_result_free(mrs_damper_mod_result *r);

/* ======================================================================
 * Noël–Schoukens Bouc–Wen benchmark
 * ====================================================================== */

/** The benchmark system m ÿ + c ẏ + k y + z = u, ż = A ẏ − α|ẏ||z|^(n−1)z − β ẏ|z|^n
 *  (A = α_b, α = β_b γ_b, β = β_b δ_b, n = ν; data/README.md). */
typedef struct mrs_bw_sdof {
    double m, c, k;          /**< [kg], [N s/m], [N/m] */
    mrs_bouc_wen bw;         /**< hysteresis: uses A, alpha, beta, n (s = 1, gamma/c unused) */
} mrs_bw_sdof;

/** The benchmark's values: m 2, c 10, k 5e4, α_b 5e4, β_b 1e3, γ_b 0.8, δ_b −1.1, ν 1. */
void mrs_bw_sdof_benchmark(mrs_bw_sdof *s);

/** How the input is interpolated between its samples. */
typedef enum mrs_interp {
    MRS_INTERP_BANDLIMITED = 0, /**< FFT zero-padding ×20, then cubic within the fine grid */
    MRS_INTERP_LINEAR           /**< straight lines between samples (for comparison) */
} mrs_interp;

/**
 * Simulate the SDOF system for input @p u (n samples at @p fs) and write the
 * displacement at the sample instants to @p y. @p periodic: the input is one
 * period of a periodic signal; the system is run period after period until
 * the state at the period end repeats (relative change < 1e-12, at least 3,
 * at most 50 periods) and y is the last period. Otherwise the run starts at
 * rest with the input zero before t = 0 (the end of the record is tapered to
 * zero outside it so the band-limited extension is smooth). Fixed-step RK4 at
 * fs·20/2 (the midpoint values are fine-grid samples). @p periods_run (may be
 * NULL) gets the number of periods run. Errors: MRS_EINVAL (arguments),
 * MRS_ESHORT (n < 4), MRS_EFORMAT (non-finite input, naming sample and time),
 * MRS_ENUMERIC (non-finite state, naming the time), MRS_ENOCONV (no periodic
 * steady state), MRS_ENOMEM.
 */
mrs_status mrs_bw_sdof_simulate(const mrs_bw_sdof *s, size_t n, double fs, const double *u,
                                int periodic, mrs_interp interp, double *y, int *periods_run,
                                mrs_error *err);

/** Error RMS and error in dB relative to the reference RMS. */
void mrs_damper_error_db(size_t n, const double *y, const double *ref, double *rms_err,
                         double *db);

/** Sample rate of the benchmark records [Hz] (data/README.md; the files state none). */
#define MRS_BW_BENCHMARK_FS 750.0

/** One benchmark record simulated and compared with its official output. */
typedef struct mrs_bw_benchmark_result {
    size_t n;          /**< samples simulated and compared */
    double fs;         /**< [Hz], MRS_BW_BENCHMARK_FS */
    double *u;         /**< official input [N] (at least n values; mrs_malloc'ed) */
    double *y_ref;     /**< official output [m] */
    double *y;         /**< simulated output [m] (n values) */
    double err_rms;    /**< RMS(y − y_ref) [m] */
    double err_db;     /**< 20 log10(err_rms / out_rms) [dB] */
    double out_rms;    /**< RMS(y_ref) [m] */
    int periods;       /**< periods run (periodic records; 1 otherwise) */
    int periodic;      /**< 1: run to periodic steady state; 0: from rest */
    mrs_interp interp; /**< the input interpolation used */
} mrs_bw_benchmark_result;

/**
 * Read the official input and output of one record, @p dir/u<record>.mat and
 * @p dir/y<record>.mat (one vector each, e.g. record "val_multisine"), with
 * io.h's mrs_mat_read at MRS_BW_BENCHMARK_FS; simulate system @p s (NULL: the
 * benchmark's, mrs_bw_sdof_benchmark) over the first @p nmax samples (0: all)
 * with mrs_bw_sdof_simulate(@p periodic, @p interp); compare. Errors: those of
 * mrs_mat_read (naming the file and variable), MRS_EFORMAT (not exactly one
 * vector in a file, or the lengths differ, naming both files), those of
 * mrs_bw_sdof_simulate (prefixed by the input file), MRS_ENOMEM. On error
 * @p out is empty. Free with mrs_bw_benchmark_result_free().
 */
mrs_status mrs_bw_benchmark_run(const mrs_bw_sdof *s, const char *dir, const char *record,
                                size_t nmax, int periodic, mrs_interp interp,
                                mrs_bw_benchmark_result *out, mrs_error *err);
/** Free the arrays of @p r (NULL-safe) and zero it. */
void mrs_bw_benchmark_result_free(mrs_bw_benchmark_result *r);

/* ======================================================================
 * Fitting the damper model to test data (paper sec. 2.3)
 * ====================================================================== */

/** One test record in model units (after any unit/sign/control mapping). */
typedef struct mrs_damper_test {
    const char *name;   /**< for messages and reports */
    size_t n;           /**< samples */
    double fs;          /**< [Hz] */
    const double *v;    /**< piston velocity [m/s] */
    const double *u;    /**< control, model input [A], within [0, i_max] */
    const double *F;    /**< measured force [N], model sign convention */
    size_t eval_from;   /**< samples before this only warm the state up (not in the loss) */
    size_t eval_to;     /**< loss over [eval_from, eval_to) (0 = n) */
} mrs_damper_test;

typedef enum mrs_damper_fit_method {
    MRS_DAMPER_FIT_LEVELS = 0, /**< per-level fits (constant control per test), then cubics */
    MRS_DAMPER_FIT_DIRECT      /**< the 12 polynomial coefficients at once (random control) */
} mrs_damper_fit_method;

typedef struct mrs_damper_fit_options {
    mrs_damper_fit_method method;
    int fit_eps;          /**< also fit ε (shared by all levels / the whole record); 0 */
    int fit_offset;       /**< add a constant force offset f0 (linear, reported); 0 */
    int fit_lag;          /**< first-order lag τ on the control (fitted, direct only); 0 */
    int global;           /**< GN_CRS2_LM before the local search; 0 */
    int maxeval;          /**< local evaluations per search (1000); reaching it is
                               reported as MRS_ENOCONV */
    double xtol_rel;      /**< NLopt relative parameter tolerance (1e-6) */
    double ftol_rel;      /**< NLopt relative loss tolerance (1e-8) */
    double level_tol;     /**< tests whose control differs less than this form a level (1e-6 A) */
    /** Progress (core.h), stage "damper fit"; a non-zero answer stops with
     *  MRS_EINTERRUPTED. fn NULL: no reports. */
    mrs_progress progress;
} mrs_damper_fit_options;

void mrs_damper_fit_options_default(mrs_damper_fit_options *o);

/** Per-level values (MRS_DAMPER_FIT_LEVELS). */
typedef struct mrs_damper_level {
    double u;             /**< control of the level [A] */
    double gamma, lambda, c, eps; /**< fitted values at the level */
    double nrms;          /**< of the level's own fit */
} mrs_damper_level;

typedef struct mrs_damper_fit_result {
    mrs_params params;    /**< the input parameters with bw_gamma/lambda/c (and eps) fitted */
    double offset_n;      /**< fitted constant force [N] (0 unless fit_offset) */
    double lag_s;         /**< fitted control lag τ [s] (0 unless fit_lag) */
    size_t nlevels;
    mrs_damper_level *levels;   /**< nlevels values (levels method) */
    size_t ntests;
    double *nrms;         /**< per test, final model over [eval_from, eval_to) */
    double nrms_all;      /**< all tests together */
    int evaluations;      /**< objective evaluations */
    int nlopt_result;     /**< last NLopt return code */
    mrs_damper_fit_method method; /**< the method that made the result */
} mrs_damper_fit_result;

/**
 * NRMS used everywhere here: RMS(F_model − F_meas) / std(F_meas) over the
 * evaluated samples (std: the measured force minus its mean), so a model that
 * predicts only the mean scores 1.
 */
double mrs_damper_nrms(size_t n, const double *model, const double *meas);

/**
 * Fit the damper model (eqs. 7–9) to @p tests by least squares on the force.
 * γ and c (and f0) enter the force linearly for a given p(t), so they are
 * solved by linear least squares inside the objective (variable projection:
 * the same minimum as a search over all of them); NLopt (bounded, LN_BOBYQA,
 * optionally GN_CRS2_LM first) searches the rest: log λ (and ε) per level, or
 * the four λ coefficients (and ε, τ) for the direct fit, starting from
 * @p init's values. Levels: every test must have a constant control (else
 * MRS_ERANGE naming the test, sample and time); at least 4 levels for the
 * cubics (fitted by GSL least squares). Direct: λ(u) must stay positive over [0, i_max], and
 * the stiffness λ(|ε| + |1 − ε|) within 10× that of @p init (for n != 2 the
 * fixed RK4 substep schedules, made for twice @p init's, stay stable there;
 * trial points outside get a penalty). The control lag (fit_lag, direct only)
 * filters u by u_f' = (u − u_f)/τ, τ in [0.1 ms, 0.5 s], before eqs. 8–9.
 * The loss covers [eval_from, eval_to) of each test; the model always starts
 * at p = 0 at sample 0.
 * Errors: MRS_EINVAL (NULL/empty tests, bad options, the lag without the
 * direct method), MRS_EFORMAT (non-finite sample, naming test, signal,
 * sample and time; fewer than 4 levels), MRS_ESHORT (evaluated range < 10
 * samples), MRS_ERANGE (control outside [0, i_max], naming test, sample,
 * time, value; a non-constant control for the levels method), MRS_ESINGULAR
 * (constant force, singular cubic), MRS_ENOCONV (NLopt failure, the
 * evaluation limit reached, or a result no better than the force's mean),
 * MRS_EINTERRUPTED. Free with mrs_damper_fit_result_free().
 */
mrs_status mrs_damper_fit(const mrs_damper_test *tests, size_t ntests, const mrs_params *init,
                          const mrs_damper_fit_options *opt, mrs_damper_fit_result *out,
                          mrs_error *err);

/**
 * The checks mrs_damper_fit() makes before it searches, without fitting: the
 * options, every test (signals present and finite, sample rate, evaluated
 * range, control within [0, init->i_max]) and, for the levels method, a
 * constant control per test and at least 4 levels. The same errors as
 * mrs_damper_fit() (MRS_EINVAL, MRS_EFORMAT, MRS_ESHORT, MRS_ERANGE), so a
 * caller can refuse its inputs before it creates any output.
 */
mrs_status mrs_damper_fit_validate(const mrs_damper_test *tests, size_t ntests,
                                   const mrs_params *init, const mrs_damper_fit_options *opt,
                                   mrs_error *err);
void mrs_damper_fit_result_free(mrs_damper_fit_result *r);

/** Force of the fitted model for one test (with the fit's offset and lag). */
mrs_status mrs_damper_fit_predict(const mrs_damper_fit_result *r, const mrs_damper_test *t,
                                  double *F, mrs_error *err);

/** Number of values in a viscous + Coulomb coefficient vector. */
#define MRS_DAMPER_VC_NCOEF 10

/**
 * Viscous + Coulomb reference, fitted the same way as mrs_damper_fit (same
 * samples, same loss, same control dependence and options): F = −c(u) v −
 * f_c(u) sgn(v) (+ f0), c and f_c cubic in the (optionally lagged, with
 * opt->fit_lag) control; the linear coefficients by least squares, the lag τ
 * by NLopt (1-D, bounded). @p coef gets c0..c3, fc0..fc3, f0, τ [s].
 * @p opt may be NULL (defaults); fit_offset and fit_lag are used.
 */
mrs_status mrs_damper_fit_viscous_coulomb(const mrs_damper_test *tests, size_t ntests,
                                          const mrs_damper_fit_options *opt,
                                          double coef[MRS_DAMPER_VC_NCOEF], mrs_error *err);
/** Force of the viscous + Coulomb model with @p coef for one test. */
mrs_status mrs_damper_viscous_coulomb_predict(const double coef[MRS_DAMPER_VC_NCOEF],
                                              const mrs_damper_test *t, double *F,
                                              mrs_error *err);

/* ---- Test data from a recording (units, sign and control mapping) ---- */

struct mrs_recording;

/** Which channels hold what, and how to convert them to model units. */
typedef struct mrs_damper_columns {
    const char *velocity;     /**< piston velocity channel; NULL: differentiate displacement */
    const char *displacement; /**< piston displacement channel (needed when velocity is NULL) */
    const char *control;      /**< control channel; NULL: constant control_const */
    const char *force;        /**< force channel */
    double length_scale;      /**< metres per file unit of x and v (> 0; 1, 0.01 for cm) */
    /** newtons per file unit, sign included (−1 flips a force that is positive
     *  along the velocity); 0 = auto: ±1 chosen so that F·v correlates
     *  negatively, as in the model (F = −γp − cv). */
    double force_scale;
    /** The control signal's valid range [lo, hi] in its own unit (e.g. V).
     *  The model input is u = raw − lo, so the model's range is [0, hi − lo]
     *  (set params.i_max to that). A sample outside is an error (MRS_ERANGE). */
    double control_lo, control_hi;
    double control_const;     /**< raw control when @c control is NULL */
} mrs_damper_columns;

/** Defaults: channels "v", "x", "i", "F"; scales 1, force sign auto; control
 *  range [0, 1.4] (a current in A). */
void mrs_damper_columns_default(mrs_damper_columns *c);

/** Test data in model units (owned arrays). */
typedef struct mrs_damper_data {
    size_t n;
    double fs;
    double *x;           /**< [m] (NULL when the recording has no displacement) */
    double *v;           /**< [m/s] */
    double *u;           /**< model input [A] = raw control − control_lo */
    double *F;           /**< [N], model sign convention */
    double force_sign;   /**< the force factor applied (the auto sign, or force_scale) */
} mrs_damper_data;

/** Extract and convert. Messages name the recording's source file (if set).
 *  Errors: MRS_ENOTFOUND (missing channel, naming it and the channels
 *  present), MRS_ERANGE (control outside [lo, hi], naming the channel,
 *  sample, time and value), MRS_EFORMAT (a non-finite value, naming the
 *  channel, sample and time), MRS_EINVAL (bad scales or range, no channel
 *  named), MRS_ESHORT (< 16 samples). Free with mrs_damper_data_free(). */
mrs_status mrs_damper_data_from_recording(const struct mrs_recording *rec,
                                          const mrs_damper_columns *c, mrs_damper_data *out,
                                          mrs_error *err);
void mrs_damper_data_free(mrs_damper_data *d);

/** Check that every sample of @p u lies in [lo, hi]; MRS_ERANGE names the
 *  channel @p what, the sample, its time (at @p fs) and value (MRS_EFORMAT
 *  for a non-finite sample). */
mrs_status mrs_damper_check_control(const double *u, size_t n, double fs, double lo, double hi,
                                    const char *what, mrs_error *err);

/* ---- Test records of a fit run ------------------------------------------- */

/** One test record of a fit run: its data in model units, its name, and
 *  its split: samples [0, warmup) only warm the model up, [warmup, ntrain)
 *  are fitted, [ntrain, d.n) are held out and reported. */
typedef struct mrs_damper_record {
    char name[256];      /**< for messages and files (the file, or the synthetic case) */
    mrs_damper_data d;   /**< owned (mrs_damper_records_free) */
    size_t warmup;       /**< <= ntrain */
    size_t ntrain;       /**< <= d.n */
} mrs_damper_record;

/** The fitted part of @p r as a test of mrs_damper_fit(): samples [0,
 *  ntrain), loss over [warmup, ntrain). The arrays are @p r's. */
mrs_damper_test mrs_damper_record_fitted(const mrs_damper_record *r);
/** The whole of @p r as a test (for the predictions of the held-out part):
 *  samples [0, d.n), evaluated over [ntrain, d.n). */
mrs_damper_test mrs_damper_record_whole(const mrs_damper_record *r);
/** Free the data of @p n records and the array (NULL-safe). */
void mrs_damper_records_free(mrs_damper_record *r, size_t n);

/**
 * Read the test record @p path (CSV or MAT: mrs_recording_read with @p io,
 * NULL: defaults), rename its channels by @p map (NULL: none) and convert it
 * by @p c (mrs_damper_data_from_recording) into @p out, named by the path,
 * with the split left at 0 (the caller sets warmup and ntrain). Errors are
 * those of the three steps, each naming the file; @p out then holds no data.
 */
mrs_status mrs_damper_record_read(const char *path, const mrs_io_options *io,
                                  const mrs_channel_map *map, const mrs_damper_columns *c,
                                  mrs_damper_record *out, mrs_error *err);

/** The fit method for @p tests: MRS_DAMPER_FIT_LEVELS when every test has a
 *  control constant within @p level_tol (>= 0) and there are at least 4
 *  distinct levels (the cubics need them), else MRS_DAMPER_FIT_DIRECT (also
 *  for NULL or no tests). */
mrs_damper_fit_method mrs_damper_fit_choose_method(const mrs_damper_test *tests, size_t ntests,
                                                   double level_tol);

/**
 * Synthetic test records made with the parameters @p truth (validated by the
 * caller) plus white Gaussian noise of @p noise (in [0, 10]) times the
 * record's force RMS (GSL mt19937 seeded with @p seed):
 *  - MRS_DAMPER_FIT_LEVELS: 21 records, the paper's 7 currents 0, 0.37, 0.5,
 *    0.63, 0.8, 1.15, 1.4 A scaled to [0, i_max] × the sine cases 1.5 Hz /
 *    15 mm, 6 Hz / 5 mm, 20 Hz / 2 mm (mrs_damper_sine_loop, 8000/f samples
 *    per period): two steady-state periods, the first the warm-up, the
 *    second fitted (ntrain = n, nothing held out);
 *  - MRS_DAMPER_FIT_DIRECT: one record of 8 s at 5 kHz (made at 20 kHz and
 *    decimated), piston motion of three sines (4 mm at 1.7 Hz, 1.5 mm at
 *    6.3 Hz, 0.6 mm at 14.1 Hz) and a sum of three slow sines as control
 *    over [0, i_max]; warmup 0 and ntrain = n (the caller splits it).
 * *out (freed with mrs_damper_records_free) gets *n records. Errors:
 * MRS_EINVAL (NULL argument, noise outside [0, 10]), those of
 * mrs_damper_sine_loop / mrs_damper_simulate, MRS_ENOMEM.
 */
mrs_status mrs_damper_synthetic_records(const mrs_params *truth, mrs_damper_fit_method kind,
                                        double noise, unsigned long seed,
                                        mrs_damper_record **out, size_t *n, mrs_error *err);

/* ======================================================================
 * Result files and figures (`mrsusp damper loops|modulation|benchmark|fit`)
 * ======================================================================
 *
 * Each writer puts its files into the existing folder @p dir, every file
 * atomically (io.h). @p opt (io.h; NULL: defaults) chooses the figures
 * (opt->figures; opt->render runs gnuplot for the PNG and SVG beside each
 * figure's CSV data and gnuplot script, plot.h) and the command line the
 * files record (opt->command). The data files are written first; a figure
 * that cannot be drawn (gnuplot missing or failing) is an error after them
 * (MRS_EIO naming the figure). Errors: MRS_EINVAL (NULL or empty input,
 * naming it), those of the CSV, JSON and plot writers (naming the file),
 * MRS_ENOMEM.
 */

/** Which quantity the loop figure puts on its x axis. */
typedef enum mrs_damper_loop_axis {
    MRS_DAMPER_LOOP_VELOCITY = 0, /**< force–velocity (Fig. 4) */
    MRS_DAMPER_LOOP_DISPLACEMENT  /**< force–displacement */
} mrs_damper_loop_axis;

/**
 * Figure DIR/@p basename of the @p n loops (each closed): force against
 * velocity or displacement. Panel (a): the loops from the first that share
 * its frequency and amplitude (Fig. 4a: the currents, each labelled by its
 * current); panel (b), when there are others, the rest (Fig. 4b).
 */
mrs_status mrs_damper_plot_loops(const mrs_damper_loop *loops, size_t n,
                                 mrs_damper_loop_axis axis, const char *dir,
                                 const char *basename, const mrs_output_options *opt,
                                 mrs_error *err);

/**
 * `damper loops`: DIR/loops.csv (column phase in [0, 1), then x_k [m],
 * v_k [m/s], F_k [N], p_k for loop k = 1..n; every loop must have the same
 * number of samples), DIR/summary.json (per loop: frequency_hz, amplitude_m,
 * current_a, peak_force_n, loop_width_mps, force_gap_n, energy_per_cycle_j,
 * peak_velocity_mps, p_max, periods_to_steady_state) and the figures
 * loops_fv and loops_fx (mrs_damper_plot_loops).
 */
mrs_status mrs_damper_write_loops(const mrs_damper_loop *loops, size_t n, const char *dir,
                                  const mrs_output_options *opt, mrs_error *err);

/**
 * Figure DIR/@p basename of the modulation study (Fig. 8): (a) the PSDs of
 * the currents, (b) those of the forces, every case in both, on log y axes
 * floored 8 and 10 decades below their largest value (the constant case's
 * spectra are rounding noise away from its lines).
 */
mrs_status mrs_damper_plot_modulation(const mrs_damper_mod_result *r, const char *dir,
                                      const char *basename, const mrs_output_options *opt,
                                      mrs_error *err);

/**
 * `damper modulation`: DIR/psd.csv (f_Hz, then S_i_const, S_i_<B>Hz ... and
 * S_F_const, S_F_<B>Hz ...), DIR/summary.json (the options, then per case:
 * achieved current mean and std, clamped samples, force RMS, sideband_lo_hz
 * and sideband_hi_hz, the force PSD at the five harmonics) and the figure
 * modulation (mrs_damper_plot_modulation).
 */
mrs_status mrs_damper_write_modulation(const mrs_damper_mod_result *r, const char *dir,
                                       const mrs_output_options *opt, mrs_error *err);

/**
 * `damper benchmark`: DIR/multisine.csv and DIR/sweep.csv (u, y_ref, y_sim,
 * error), DIR/summary.json (error RMS and dB of each record against the
 * benchmark's targets −60 dB and −45 dB) and the figure benchmark (official
 * output and simulation error of both records).
 */
mrs_status mrs_damper_write_benchmark(const mrs_bw_benchmark_result *multisine,
                                      const mrs_bw_benchmark_result *sweep, const char *dir,
                                      const mrs_output_options *opt, mrs_error *err);

/** What a fit run reports (mrs_damper_write_fit). */
typedef struct mrs_damper_fit_report {
    const mrs_damper_record *records; /**< the test records, whole */
    size_t nrecords;
    const mrs_damper_fit_result *fit; /**< mrs_damper_fit() on the records' fitted parts */
    const double *vc;                 /**< viscous + Coulomb coefficients (MRS_DAMPER_VC_NCOEF) */
    const mrs_damper_columns *columns;/**< the unit and control mapping applied (NULL: defaults) */
    double train_fraction;            /**< share of each record fitted, as reported */
    const mrs_params *truth;          /**< synthetic records: the parameters that made them
                                           (the recovery table); NULL: measured data */
    double noise_fraction;            /**< synthetic records: the noise added */
} mrs_damper_fit_report;

/**
 * `damper fit`: DIR/fitted.cfg (the fitted parameters, a file `mrsusp
 * simulate --params` loads, headed by the version and opt->command),
 * DIR/summary.json (method, NRMS of both models per record on the fitted and
 * the held-out part, the fitted parameters, the levels, the recovery of
 * synthetic data), DIR/fit_K.csv for record K = 1.. (t, v, u, F_measured,
 * F_bouc_wen, F_viscous_coulomb, heldout) and the overlay figures
 * fit_K_overlay (up to 2 s of the held-out part, or of the fitted part when
 * none is held out).
 */
mrs_status mrs_damper_write_fit(const mrs_damper_fit_report *rep, const char *dir,
                                const mrs_output_options *opt, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
