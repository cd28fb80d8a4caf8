/**
 * @file fit.h
 * @brief Model identification (SPEC §6, paper sec. 4.3, eq. 17): fit chosen
 *        vehicle-model parameters so that the simulated |Ĥ_r|, |Ĥ_l| match the
 *        measured |Ȟ_r|, |Ȟ_l| over 1–25 Hz.
 *
 * The model is driven by the recording's own inputs (replay.h): its
 * measured front currents i_fr, i_fl (rear i_rr, i_rl when present, else
 * 0 A) and the measured road — the exciter displacements z_r_fr, z_r_fl
 * when present, else the exciter frequencies with each exciter's absolute
 * phase and amplitude estimated from the deflections at the start
 * parameters —, after a lead-in in phase with that road (settings.drive,
 * settings.lead_in; summary.json `drive` says which). The v0.1 drive (eq. 1
 * from the frequencies with Θ_r(0) = −π/2 and the phase shift δ, see
 * mrs_fit_estimate_phase_offset()) stays as MRS_DRIVE_PROTOCOL. Each simulated
 * recording goes through mrs_identify() — the one pipeline code path — with
 * the same settings as the target. Automatic choices of those settings (the
 * analysis window, f0 from the exciters or the spectrum) are resolved once,
 * on the target recording (or, when the target is a frf.csv, on the
 * simulation at the start point), and then held fixed, so every evaluation
 * sees exactly the same window and the same removed harmonic bands.
 *
 * Objective (eq. 17 on log-magnitude):
 *
 *     E(θ) = mean over paths b and target bins k of
 *            ( log10 |Ĥ_b(f_k; θ)| − log10 |Ȟ_b(f_k)| )²
 *
 * over the bins with f_lo <= f_k <= f_hi (1–25 Hz) that are valid in both
 * estimates (well-conditioned input spectra, |H| > 0), outside the removed
 * harmonic bands (unless exclude_harmonics = 0) and outside the user's
 * excluded bands of that path (the paper leaves out > 21.5 Hz on the right and
 * 14.5–18 Hz on the left: mrs_fit_add_paper_bands()). When the target's bins
 * differ from the simulated ones (a frf.csv made with other Welch settings),
 * log10 |Ĥ| is interpolated linearly in f onto the target's bins.
 *
 * Parameters (SPEC §3.9 keys): a scalar or suffixed key (`c_ge`, `k_t_fr`)
 * is one free variable; a group key without its suffix (`c_us`, `c_t`) is ONE
 * free variable too — a common factor applied to every member (the members
 * keep their ratios; list the suffixed keys to fit them separately). The
 * optimiser works on x = ln(value / start) per variable, so every start value
 * must be non-zero (negative values keep their sign). Bounds are given in
 * the parameter's unit (for a group: every member must stay within them) or
 * default to [start/bound_factor, start·bound_factor].
 *
 * Default subset (the paper's, sec. 4.3): c_ge, c_re, c_t (one factor for all
 * four tires: the paper names c_t without a corner), c_us (one factor),
 * k_t_fr and k_t_fl (the front tires separately: they set the different
 * wheel minima of the right and left paths, 15.5 and 17.5 Hz), f_res,
 * zeta_res, g_res.
 *
 * Optimisation: NLopt, bounded. Local methods: BOBYQA (default), Sbplx,
 * Nelder–Mead, COBYLA (derivative-free; each run is sequential), and L-BFGS
 * and MMA with a forward finite-difference gradient whose n+1 evaluations run
 * in parallel (OpenMP). Several starts (the start point, then points drawn
 * uniformly in the log-bounds from `seed`) run in parallel, one per thread.
 * An optional global stage (CRS2, ISRES or DIRECT-L, sequential) runs before
 * the local stage, which then starts from the global best. The result does
 * not depend on the number of threads: the same inputs, settings and seed
 * give the same fitted values.
 *
 * Parallel evaluations: each runs mrs_sim_run() and mrs_identify() on its own
 * objects, fully in parallel (FFTW's planner is thread-safe after
 * mrs_library_init(), status.h).
 */
#ifndef MRSUSP_FIT_H
#define MRSUSP_FIT_H

#include <stddef.h>

#include "mrsusp/frf.h"
#include "mrsusp/ident.h"
#include "mrsusp/replay.h"
#include "mrsusp/io.h"
#include "mrsusp/params.h"
#include "mrsusp/recording.h"
#include "mrsusp/sim.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Most fitted keys, excluded bands, and characters of a key (with NUL). */
#define MRS_FIT_MAX_PARAMS 32
#define MRS_FIT_MAX_BANDS 32
#define MRS_FIT_KEY_SIZE MRS_PARAMS_KEY_SIZE
/** Most members of one fitted variable (a corner group has 4). */
#define MRS_FIT_MAX_MEMBERS MRS_PARAMS_MAX_MEMBERS

/** One fitted key with optional bounds in the parameter's unit. */
typedef struct mrs_fit_spec {
    char key[MRS_FIT_KEY_SIZE]; /**< SPEC §3.9 key: scalar, suffixed or group */
    double lo, hi;              /**< bounds; NaN: start/bound_factor, start·bound_factor */
} mrs_fit_spec;

/** A frequency band left out of the error. */
typedef struct mrs_fit_band {
    double lo, hi;   /**< [Hz], lo < hi (hi may be +INFINITY) */
    unsigned paths;  /**< bit b set: excluded on path b (bit 0 right, bit 1 left); 0 = all */
} mrs_fit_band;

typedef enum mrs_fit_method {
    MRS_FIT_BOBYQA = 0,  /**< NLopt LN_BOBYQA (default) */
    MRS_FIT_SBPLX,       /**< LN_SBPLX */
    MRS_FIT_NELDERMEAD,  /**< LN_NELDERMEAD */
    MRS_FIT_COBYLA,      /**< LN_COBYLA */
    MRS_FIT_LBFGS,       /**< LD_LBFGS, parallel finite-difference gradient */
    MRS_FIT_MMA          /**< LD_MMA, parallel finite-difference gradient */
} mrs_fit_method;

typedef enum mrs_fit_global {
    MRS_FIT_GLOBAL_NONE = 0, /**< local stage only (default) */
    MRS_FIT_GLOBAL_CRS2,     /**< GN_CRS2_LM */
    MRS_FIT_GLOBAL_ISRES,    /**< GN_ISRES */
    MRS_FIT_GLOBAL_DIRECT    /**< GN_DIRECT_L */
} mrs_fit_global;

/** "bobyqa", "sbplx", "neldermead", "cobyla", "lbfgs", "mma" ↔ enum (MRS_EINVAL). */
mrs_status mrs_fit_method_parse(const char *name, mrs_fit_method *out, mrs_error *err);
const char *mrs_fit_method_name(mrs_fit_method m);
/** "none", "crs2", "isres", "direct" ↔ enum (MRS_EINVAL). */
mrs_status mrs_fit_global_parse(const char *name, mrs_fit_global *out, mrs_error *err);
const char *mrs_fit_global_name(mrs_fit_global g);

/** Where the exciter phase shift δ comes from. */
typedef enum mrs_fit_phase_source {
    MRS_FIT_PHASE_AUTO = 0, /**< z_r_fr/z_r_fl, else metadata `phase_offset`, else phase_offset */
    MRS_FIT_PHASE_FIXED     /**< always mrs_fit_settings.phase_offset */
} mrs_fit_phase_source;

typedef struct mrs_fit_settings {
    /* --- what is fitted --- */
    mrs_fit_spec params[MRS_FIT_MAX_PARAMS]; /**< default: the paper's subset (above) */
    size_t n_params;                         /**< 1..MRS_FIT_MAX_PARAMS */
    double bound_factor;  /**< default bounds start/F..start·F, F in (1, 1e6]; 3 */

    /* --- error (eq. 17) --- */
    double f_lo, f_hi;         /**< band of the error [Hz]; 1, 25 */
    int exclude_harmonics;     /**< 1 (default): leave out the removed harmonic bands */
    mrs_fit_band bands[MRS_FIT_MAX_BANDS]; /**< user-excluded bands; none by default */
    size_t n_bands;

    /* --- the pipeline and the simulator --- */
    mrs_ident_settings ident;  /**< pipeline settings for target and simulation (defaults) */
    /** Base simulator configuration: integrator, substeps, tolerances,
     *  settle_time, sensors. fs, the protocol, the currents, ext_* and
     *  phase_offset are set by the fit from the recording. Defaults:
     *  mrs_sim_config_default() with record_truth = 0. */
    mrs_sim_config sim;
    /** Simulate at fs/q, taking every q-th sample of the measured inputs
     *  (they are band-limited to ~25 Hz, far below fs/q); 1..1000, or 0
     *  (default): automatic, mrs_fit_sim_decimate(). The pipeline then
     *  decimates the simulated record to the same analysis rate as the
     *  target. */
    unsigned sim_decimate;
    mrs_drive_source drive;    /**< the model's road (replay.h): MRS_DRIVE_AUTO (the
                                    measured z_r, else the estimate from z_sa) */
    double lead_in;            /**< ROAD, ESTIMATE: lead-in before the first sample [s],
                                    at most 600; < 0 (default −1): automatic (replay.h: 0
                                    for mrsusp's own uncut simulations, else 5) */
    mrs_fit_phase_source phase_source; /**< MRS_DRIVE_PROTOCOL only: MRS_FIT_PHASE_AUTO */
    double phase_offset;       /**< MRS_DRIVE_PROTOCOL only: δ [rad] for FIXED, or the last
                                    fallback of AUTO; 0 */

    /* --- optimiser --- */
    mrs_fit_method method;     /**< MRS_FIT_BOBYQA */
    mrs_fit_global global;     /**< MRS_FIT_GLOBAL_NONE */
    size_t global_maxeval;     /**< evaluations of the global stage, >= 1; 200 */
    size_t starts;             /**< local runs (1 = from the start point only), 1..256; 1 */
    size_t maxeval;            /**< evaluations per local run, >= 1; 400 */
    double maxtime;            /**< wall-time limit of the whole fit [s]; 0 = none */
    double xtol;               /**< absolute tolerance on x = ln(value/start); 1e-4 */
    double ftol;               /**< relative tolerance on E; 1e-10 */
    double fd_step;            /**< finite-difference step in x (LBFGS, MMA); 1e-4 */
    double initial_step;       /**< first step in x of derivative-free methods; 0.2 */
    unsigned long seed;        /**< random starts and NLopt's global methods; 1 */
    int threads;               /**< OpenMP threads, 0 = the OpenMP default; 0 */

    /** Progress (core.h), after every evaluation and, during a long
     *  simulation, about every 1 % of it, from one thread at a time: stage
     *  "fit: start point", "fit: global" or "fit: local"; done/total the
     *  evaluations and the budget (global + starts × local); value the best
     *  E so far and reference E at the start point (NaN before they are
     *  known). A non-zero answer stops: mrs_fit_run() then returns
     *  MRS_EINTERRUPTED with the best point found so far in *out. fn NULL:
     *  no reports. */
    mrs_progress progress;
} mrs_fit_settings;

/** Fill @p s with the defaults documented above. */
void mrs_fit_settings_default(mrs_fit_settings *s);
/** The simulation decimation the fit uses on a recording at @p fs [Hz]:
 *  s->sim_decimate when given, else the largest q with fs/q at least twice
 *  the pipeline's analysis rate (ident.fs_target), at least 1 (10 kHz with
 *  the default 1 kHz analysis: 5). */
unsigned mrs_fit_sim_decimate(const mrs_fit_settings *s, double fs);

/**
 * Replace the fitted subset by the comma-separated keys of @p list
 * ("k_t_fr,c_us,zeta_res"; bounds reset to the defaults). Unknown keys
 * (MRS_ENOTFOUND), duplicates or overlapping groups and members (MRS_EINVAL)
 * are named.
 */
mrs_status mrs_fit_set_params(mrs_fit_settings *s, const char *list, mrs_error *err);

/**
 * Bounds "KEY=LO:HI" (in the parameter's unit; either side may be empty for
 * its default) for a key already in the fitted subset (MRS_ENOTFOUND
 * otherwise, naming it); LO < HI, both finite and of the sign of the start.
 */
mrs_status mrs_fit_set_bounds(mrs_fit_settings *s, const char *assignment, mrs_error *err);

/**
 * Add an excluded band "LO:HI" or "LO:HI@r" / "@l" / "@rl" (path right /
 * left / both; numbers in Hz, HI may be "inf").
 */
mrs_status mrs_fit_add_band(mrs_fit_settings *s, const char *spec, mrs_error *err);

/** Add the paper's exclusions: > 21.5 Hz on the right, 14.5–18 Hz on the left. */
mrs_status mrs_fit_add_paper_bands(mrs_fit_settings *s, mrs_error *err);

/**
 * The phase shift δ = Θ_l − Θ_r of the exciters (SPEC §3.2, eq. 1) from the
 * eccentric displacements z_r_fr, z_r_fl and the frequencies f_exc_r,
 * f_exc_l: with Θ_b^0(t) = −π/2 + 2π∫f_b dt (the simulator's convention,
 * trapezoidal integral of the linearly interpolated frequency), the phase
 * e_b of z_r,b ≈ A cos(Θ_b^0 + e_b) is fitted by least squares over the
 * samples where f_b > 1 Hz, and δ = e_l − e_r wrapped to (−π, π]. Exact for
 * a recording made by the simulator. MRS_ENOTFOUND when a channel is
 * missing; MRS_ESHORT when fewer than 16 samples run above 1 Hz;
 * MRS_ESINGULAR when a displacement has no component at the exciter phase.
 */
mrs_status mrs_fit_estimate_phase_offset(const mrs_recording *rec, double *delta,
                                         mrs_error *err);

/** The target |Ȟ_b(f)|: public data, built by the functions below. */
typedef struct mrs_fit_target {
    size_t m;             /**< paths (inputs) */
    size_t nf;            /**< bins */
    double *f;            /**< [nf] increasing [Hz] */
    double *absH;         /**< [m·nf] |H_b(f_k)| at absH[b·nf + k] */
    unsigned char *valid; /**< [nf] 1 valid */
    char *source;         /**< where it came from (file or recording) */
} mrs_fit_target;

/** NULL-safe. */
void mrs_fit_target_free(mrs_fit_target *t);

/**
 * The target of an FRF table (frf.h): |H| of the table's output (its only
 * one, else the one named ident.output) to, for path b, the table's input
 * named ident.inputs[b], or, when there is none, the b-th input of the
 * table that no path took by name; valid as the table's. MRS_EFORMAT when a
 * path has no column (naming it), MRS_ERANGE for a target with no valid bin
 * in [f_lo, f_hi] (stating the range it covers), MRS_EINVAL, MRS_ENOMEM.
 */
mrs_status mrs_fit_target_from_frf(const mrs_frf *table, const mrs_fit_settings *s,
                                   mrs_fit_target **out, mrs_error *err);

/**
 * Read a target from a frf.csv (SPEC §11) as `mrsusp identify` writes it, or
 * any file mrs_frf_read() takes (column f_Hz, for path b the column
 * absH_<ident.inputs[b]> or the b-th absH_* column, optional `valid`), and
 * take its target as mrs_fit_target_from_frf() does. Errors name the file
 * and the line and column: those of mrs_frf_read() (MRS_EFORMAT), a file
 * that cannot be opened (MRS_EIO), and those above.
 */
mrs_status mrs_fit_target_read(const char *path, const mrs_fit_settings *s,
                               mrs_fit_target **out, mrs_error *err);

/** One fitted variable of the result. */
typedef struct mrs_fit_var {
    char key[MRS_FIT_KEY_SIZE];                       /**< as given (c_us, k_t_fr) */
    size_t n_members;                                 /**< 1, or the group size */
    char member[MRS_FIT_MAX_MEMBERS][MRS_FIT_KEY_SIZE]; /**< suffixed keys */
    double start[MRS_FIT_MAX_MEMBERS];                /**< start values */
    double fitted[MRS_FIT_MAX_MEMBERS];               /**< fitted values */
    double factor;                                    /**< fitted / start */
    double lo_factor, hi_factor;                      /**< bounds as factors of the start */
    int at_bound;                                     /**< -1 lower, +1 upper, 0 inside */
} mrs_fit_var;

/** Result. Free with mrs_fit_result_free(). */
typedef struct mrs_fit_result {
    mrs_params start;        /**< start parameter set */
    mrs_params fitted;       /**< best parameter set found */
    size_t n_vars;
    mrs_fit_var vars[MRS_FIT_MAX_PARAMS];
    double error_before;     /**< E at the start point */
    double error_after;      /**< E at the fitted point */
    double error_before_path[MRS_IDENT_MAX_INPUTS]; /**< per path (mean over its bins) */
    double error_after_path[MRS_IDENT_MAX_INPUTS];
    size_t n_bins;           /**< bins in the error at the fitted point (all paths) */
    size_t evaluations;      /**< objective evaluations */
    size_t failed_evaluations; /**< simulations or identifications that failed (penalised) */
    char failure_msg[MRS_ERROR_MSG_SIZE]; /**< message of the first failed evaluation ("" if none) */
    double time_s;           /**< wall time [s] */
    int interrupted;         /**< 1: stopped by the callback (best point so far) */
    const char *stop_reason; /**< NLopt's reason of the best local run (static string) */
    size_t best_start;       /**< index of the start that gave the best point */
    mrs_drive_source drive;  /**< the road used (never AUTO) */
    char drive_note[512];    /**< what drove the model and what was assumed (replay.h) */
    double drive_amplitude_m[2]; /**< ESTIMATE: the exciters' amplitudes [m]; else NaN */
    double drive_phase_rad[2];   /**< ESTIMATE: their phases at the first sample; else NaN */
    double lead_in;          /**< [s] */
    double phase_offset;     /**< PROTOCOL: δ used [rad]; NaN otherwise */
    const char *phase_source;/**< PROTOCOL: "z_r", "metadata" or "setting"; NULL otherwise */
    double sim_fs;           /**< simulation sample rate [Hz] */
    double window_start, window_length; /**< analysis window used [s] */
    double f0;               /**< harmonic fundamental used [Hz] (NaN: none) */
    mrs_harmonic_band *bands; /**< removed harmonic bands (of the fitted simulation) */
    size_t n_bands;
    /* Curves for the overlay figure (the target's bins). */
    size_t m, nf;
    double *f;               /**< [nf] */
    double *absH_target;     /**< [m·nf] */
    double *absH_start;      /**< [m·nf] simulated at the start (NaN where unavailable) */
    double *absH_fitted;     /**< [m·nf] simulated at the fitted point (NaN where unavailable) */
    unsigned char *used;     /**< [m·nf] 1: bin in the error at the fitted point */
    char *target_source;
} mrs_fit_result;

/** NULL-safe. */
void mrs_fit_result_free(mrs_fit_result *r);

/**
 * Check everything that can be checked without simulating — the settings,
 * the fitted keys and their start values and bounds against @p start, the
 * recording's driving channels (i_fr, i_fl, f_exc_r, f_exc_l: MRS_ENOTFOUND
 * naming the missing one and the fit's need), the target's overlap with
 * [f_lo, f_hi] (MRS_ERANGE) — so that a caller can refuse before creating
 * any output. @p target may be NULL (the recording's own identification:
 * its input and output channels must then exist, or the force/deflection
 * pairs that make them).
 */
mrs_status mrs_fit_validate(const mrs_recording *rec, const mrs_params *start,
                            const mrs_fit_target *target, const mrs_fit_settings *s,
                            mrs_error *err);

/**
 * Fit. @p rec drives the model; @p target is the |Ȟ| to match, or NULL for
 * the recording's own identification (mrs_identify(rec, start, &s->ident)).
 * Validates as mrs_fit_validate() first. On success *out is a new result.
 * When the callback stops the fit, returns MRS_EINTERRUPTED and *out still
 * holds the best point so far (if the start point was evaluated; NULL
 * otherwise). A failure of the start-point simulation or identification is an
 * error; failures at later points are penalised (E = 10·(1 + E_start)) and
 * counted. Deterministic (see above).
 */
mrs_status mrs_fit_run(const mrs_recording *rec, const mrs_params *start,
                       const mrs_fit_target *target, const mrs_fit_settings *s,
                       mrs_fit_result **out, mrs_error *err);

/**
 * Write into the existing folder @p dir: fitted.cfg (the fitted parameter
 * set, loadable with --params), summary.json (error_before, error_after,
 * fitted: key → value — for a group key the common value when its members
 * agree, else the list of member values —, fitted_members, start,
 * start_members, factors, bounds, evaluations, failed_evaluations, time_s,
 * interrupted, the optimiser, the phase shift and its source, the band and
 * the excluded bands) and the overlay figure of measured and fitted |H| (the
 * paper's Fig. 12): fit.png, fit.svg with fit.csv and fit.gp. Atomic files.
 */
mrs_status mrs_fit_write_outputs(const mrs_fit_result *r, const mrs_fit_settings *s,
                                 const char *dir, const mrs_output_options *opt,
                                 mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
