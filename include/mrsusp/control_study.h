/**
 * @file control_study.h
 * @brief From a recording to working controllers (SPEC §10, issue 10): the
 *        paths identified (or read from a measured frf.csv), their models
 *        fitted at the controller rate, every control law run in closed loop
 *        on the simulator against the same scenario, and the paper's
 *        robustness claim tested.
 *
 * mrs_control_study_run() does, in order:
 *  1. the paths: the paper's identification experiment (config 2, SPEC §4)
 *     simulated and identified by the one pipeline (ident.h), or a measured
 *     frf.csv read (frf.h);
 *  2. their IIR models at the controller rate (spath.h), and the errors of
 *     those models against the linearised vehicle of the same parameters
 *     (linearize.h) — the honest error, since the FRF itself is noisy;
 *  3. the closed loop (control.h) on the scenario: a passive sweep of constant
 *     currents (the best one, by the Wk-weighted RMS of â_sf, is
 *     `passive_best`), on-off and continuous Skyhook, groundhook, ADD, the
 *     narrowband FxLMS (scenarios with a road fundamental) and the broadband
 *     FxLMS, each designed on the models of step 2;
 *  4. robustness: the FxLMS designed on the unloaded car run on the loaded
 *     one (`fxlms_loaded`, beside `passive_loaded` at i_min), and with a
 *     deliberately delayed model whose phase error at the road fundamental
 *     exceeds 90° (`fxlms_delayed`); and the same three on the linearised car
 *     with an active force actuator, where the FxLMS's convergence is not
 *     blurred by the semi-active constraint (`linear`).
 * Each closed-loop run's recording (SPEC §11 channels, so `identify` reads
 * it; decimated to record_fs) is written to DIR/<name>/recording.mat as the
 * study goes, so memory stays one run deep.
 */
#ifndef MRSUSP_CONTROL_STUDY_H
#define MRSUSP_CONTROL_STUDY_H

#include <stddef.h>

#include "mrsusp/control.h"
#include "mrsusp/frf.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/linearize.h"
#include "mrsusp/spath.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Most entries of a study (runs with a name in summary.json). */
#define MRS_CONTROL_STUDY_MAX_ENTRIES 16
/** Most currents of the passive sweep. */
#define MRS_CONTROL_STUDY_MAX_PASSIVE 64

typedef struct mrs_control_study_options {
    /* 1. the paths */
    const char *frf_path;          /**< a measured frf.csv (inputs F_mr_fr, F_mr_fl, or its
                                        first two inputs); NULL (default): simulate and
                                        identify */
    mrs_sim_config ident_sim;      /**< the identification experiment:
                                        mrs_sim_config_default() (paper protocol, config 2,
                                        seed 1) */
    mrs_ident_settings ident;      /**< the pipeline: mrs_ident_settings_default() */
    /* 2. the models */
    mrs_spath_options spath;       /**< IIR, automatic order, fs 500 Hz, band 1–25 Hz */
    /* 3. the closed loop */
    mrs_control_scenario scenario; /**< mrs_control_scenario_default(): the station hold */
    mrs_controller_config controller; /**< the laws' settings: mrs_controller_config_default()
                                        but mu 0.002, leakage 1e-3 (the semi-active FxLMS's
                                        anti-windup); fs is set to spath.fs and the path
                                        models filled in. The linearised-car runs keep the
                                        active defaults' mu and leakage */
    mrs_control_loop_options loop; /**< mrs_control_loop_options_default(); record is
                                        forced on (the recordings are written) */
    const char *controllers;       /**< comma-separated types to run (control.h names); NULL
                                        (default): all that apply to the scenario; a list
                                        naming none is MRS_EINVAL */
    double passive_step;           /**< passive sweep step [A], in (0, 1.4]; 0.1 */
    /* 4. robustness */
    double loaded_mass;            /**< body mass of the loaded car [kg] (I_sp, I_sr scaled),
                                        in [0, 1e5]; 460; 0: no loaded runs */
    unsigned delayed_samples;      /**< extra delay of the wrong model [controller samples];
                                        0 (default): the smallest giving more than 120° of
                                        phase error at the road fundamental */
    double linear_duration;        /**< length of the linearised-car runs [s], in [1, 600];
                                        30; 0: no linearised-car runs */
    double record_fs;              /**< rate of the written recordings [Hz]: the plant rate
                                        divided by a whole factor; 2000 (0: the plant rate) */
    mrs_progress progress;         /**< stage "control: <step>" */
} mrs_control_study_options;

/** Fill @p o with the defaults above. */
void mrs_control_study_options_default(mrs_control_study_options *o);

/** One named run of the study. */
typedef struct mrs_control_entry {
    char name[32];                 /**< key in summary.json (passive_best, skyhook, fxlms,
                                        fxlms_loaded, ...) */
    char type[32];                 /**< the controller type (control.h) */
    double plant_m_s;              /**< body mass of the plant it ran on [kg] */
    mrs_control_metrics metrics;
    double wk_vs_passive_db;           /**< 20 log10 of its Wk RMS over the Wk RMS of the
                                        passive run at i_min on the same plant (< 0: better) */
    int weights_bounded;           /**< FxLMS: the weight norm of the last quarter stays within
                                        1.5 times its value at half time (no runaway); other
                                        laws: 1 */
    double weight_norm_final;      /**< FxLMS weight norm at the end (NaN otherwise) */
    size_t n_running;              /**< running RMS of â_sf at the controller samples */
    double *running_rms;
    double running_dt;
    size_t n_psd;                  /**< Welch PSD of â_sf over the evaluation span */
    double *psd_f, *psd;           /**< [Hz], [(m/s²)²/Hz] */
    size_t n_zoom;                 /**< commanded currents over 1 s in the evaluation span */
    double zoom_t0, zoom_dt;       /**< [s] */
    double *i_zoom[2];             /**< fr, fl [A] */
    size_t n_weights, n_snapshots; /**< FxLMS weights, one snapshot per 0.1 s */
    double *weights;
} mrs_control_entry;

/** The active FxLMS on the linearised car (robustness, step 4). */
typedef struct mrs_control_linear_run {
    char name[32];                 /**< unloaded, loaded, delayed */
    double attenuation_db;         /**< of the fundamental of e over the last quarter against
                                        the disturbance's */
    double model_phase_error_deg;  /**< of the design model against this plant at the
                                        fundamental, the worse path */
    int converged;                 /**< attenuation below −10 dB and e bounded */
} mrs_control_linear_run;

typedef struct mrs_control_study_result {
    mrs_frf *frf;                  /**< the paths the models were fitted to */
    double f0_hz;                  /**< the road fundamental of the scenario (NaN: none) */
    mrs_spath_model models[2];     /**< r, l at the controller rate */
    mrs_spath_fit_report reports[2];
    mrs_spath_errors vs_linear[2]; /**< the models against the linearised vehicle */
    unsigned delayed_samples;      /**< the wrong model's extra delay */
    size_t n_passive;              /**< the passive sweep */
    double passive_current[MRS_CONTROL_STUDY_MAX_PASSIVE];
    double passive_rms[MRS_CONTROL_STUDY_MAX_PASSIVE];
    double passive_rms_wk[MRS_CONTROL_STUDY_MAX_PASSIVE];
    double passive_harmonic[MRS_CONTROL_STUDY_MAX_PASSIVE];
    size_t passive_best;           /**< index of the best (lowest Wk RMS) */
    size_t n_entries;
    mrs_control_entry entries[MRS_CONTROL_STUDY_MAX_ENTRIES];
    size_t n_linear;
    mrs_control_linear_run linear[3];
    mrs_control_scenario scenario; /**< as run */
    double time_s;                 /**< wall time [s] */
} mrs_control_study_result;

/**
 * Check @p o (NULL: defaults) against the parameters @p p without running
 * anything, as mrs_control_study_run() does first: MRS_EINVAL naming the
 * field (an unknown controller, a duration within the running window, ...).
 */
mrs_status mrs_control_study_options_validate(const mrs_params *p,
                                              const mrs_control_study_options *o,
                                              mrs_error *err);

/**
 * Run the study for the design parameters @p p (the plant of every run but
 * the loaded ones), with @p o (NULL: defaults), writing the recordings and the
 * identification's outputs into the existing folder @p dir as it goes; *out
 * gets the result (free with mrs_control_study_result_free()). Errors: bad
 * options (MRS_EINVAL naming the field), an unknown controller name (naming
 * it), anything the identification, the model fit or a run reports (prefixed
 * with the step: "path models: ..."), MRS_EINTERRUPTED.
 */
mrs_status mrs_control_study_run(const mrs_params *p, const mrs_control_study_options *o,
                                 const char *dir, mrs_control_study_result **out,
                                 mrs_error *err);

/**
 * Write into @p dir: summary.json (`controllers` keyed by entry name, each with
 * rms_a_sf, rms_a_sf_wk, harmonic_a_sf, rms_deflection_fr, rms_tire_force_fr,
 * i_min, i_max, i_mean, converged, convergence_time_s, wk_vs_passive_db,
 * weights_bounded, energy_requests, energy_violations; `passive_sweep`;
 * `paths` with the models' errors and modes, also against the linearised
 * model; `robustness`; `linear_car`; `scenario`; `verdict` sentences), the
 * models (spath/spath.json, its errors and figure, and the FRF they were
 * fitted to, spath/frf.csv), and the figures psd (â_sf PSD per controller),
 * running_rms (convergence), currents and, for the FxLMS, weights.
 */
mrs_status mrs_control_study_write(const mrs_control_study_result *r, const char *dir,
                                   const mrs_output_options *o, mrs_error *err);

/** NULL-safe. */
void mrs_control_study_result_free(mrs_control_study_result *r);

/**
 * The study's conclusions as sentences (summary.json's `verdict`): each
 * FxLMS that ran (narrowband, broadband) against the best constant current
 * and against Skyhook (Wk RMS and, with a road fundamental, its component, in
 * dB), and each linearised-car run (model phase error, attenuation,
 * convergence). Returns how many there are; sentence @p i (when
 * < that) is written to @p buf (@p cap bytes, truncated; buf may be NULL to
 * count). NULL @p r: 0.
 */
size_t mrs_control_study_verdict(const mrs_control_study_result *r, size_t i, char *buf,
                                 size_t cap);

/**
 * The active FxLMS of @p cc (cc->active is forced on) on the linear plant
 * @p plant (force inputs at the front dampers, â_sf out; linearize.h)
 * against a disturbance at â_sf of the fundamental @p f0 [Hz] and its
 * harmonics 2, 3 (amplitudes 1, 0.3, 0.1 m/s²) for @p duration s; the plant
 * integrated by RK4 at 20 steps per controller period, the force held
 * between controller samples. @p out gets the attenuation and convergence
 * (its model_phase_error_deg is the caller's). Errors: MRS_EINVAL, those of
 * mrs_controller_create().
 */
mrs_status mrs_control_run_linear(const mrs_linear_model *plant, const mrs_controller_config *cc,
                                  double f0, double duration, mrs_control_linear_run *out,
                                  mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
