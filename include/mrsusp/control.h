/**
 * @file control.h
 * @brief Semi-active control of the front MR dampers in closed loop on the
 *        simulator (SPEC §10): the ISO 2631-1 Wk weighting, the semi-active
 *        mapping from a desired force to a current, the controllers (passive,
 *        Skyhook, groundhook, ADD, FxLMS narrowband and broadband) and the
 *        closed-loop run with its metrics.
 *
 * Sign conventions (SPEC §3.6, §10), written down once:
 *  - the damper force F_mr = −γ(i) p − c(i) v acts with the shock-absorber
 *    velocity v = ż_sa (deflection rate, positive in extension); a damper
 *    dissipates iff F_mr·v <= 0, so a requested force with F·v > 0 cannot be
 *    produced and the minimum current is commanded instead;
 *  - the control-related paths H_b (SPEC §5.7) map F_mr,b to â_sf, so the
 *    error the FxLMS minimises is e = d + Σ_b H_b F_mr,b with d the road's
 *    contribution, and its update is w ← (1 − μλ) w − μ e x' / (ε + ‖x'‖²)
 *    with x' the reference filtered through the model of H_b: a model phase
 *    error above 90° at a frequency turns this into a gradient ascent there
 *    (the paper's convergence condition, sec. 4.4);
 *  - body velocity is positive upwards (the body's z_s axis), so Skyhook asks
 *    for F_des = −c_sky v_body at the corner (a force on the body opposing
 *    its motion), and a damper produces a force on the body of the sign of
 *    F_mr's reaction: above the damper, F_body = g_F sin α F_mr (eq. 6).
 *
 * Real time: every controller allocates in `_create` only; `_step` does no
 * allocation, no I/O, no locking and bounded work (the semi-active mapping
 * searches a fixed grid of currents).
 */
#ifndef MRSUSP_CONTROL_H
#define MRSUSP_CONTROL_H

#include "mrsusp/cplx.h"
#include <stddef.h>

#include "mrsusp/core.h"
#include "mrsusp/params.h"
#include "mrsusp/recording.h"
#include "mrsusp/sim.h"
#include "mrsusp/spath.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ======================================================================== */
/* ISO 2631-1 frequency weighting Wk (vertical, seated; SPEC §10)           */
/* ======================================================================== */

/**
 * |Wk(j2πf)| of the analogue formula: the product of the band-limiting
 * high-pass (f1 = 0.4 Hz) and low-pass (f2 = 100 Hz), the acceleration–
 * velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step
 * (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91), no further gain.
 * 0.482 at 1 Hz, 0.967 at 4 Hz, 1.054 at 6.3 Hz, 0.768 at 16 Hz.
 */
double mrs_wk_magnitude(double f_hz);

/** The digital Wk filter: each of the four analogue sections
 *  bilinear-transformed on its own at fs (no pre-warping, as SPEC §10 says). */
typedef struct mrs_wk_filter mrs_wk_filter;

/** @p fs sample rate [Hz], in [400, 1e6] (the 100 Hz section needs fs > 200
 *  Hz, and 400 Hz keeps its bilinear warping small). */
mrs_wk_filter *mrs_wk_filter_create(double fs, mrs_error *err);
void mrs_wk_filter_destroy(mrs_wk_filter *w);
void mrs_wk_filter_reset(mrs_wk_filter *w);
/** One sample through the filter (no allocation). */
double mrs_wk_filter_step(mrs_wk_filter *w, double x);
/** Frequency response of the digital filter at @p f_hz. */
mrs_complex mrs_wk_filter_response(const mrs_wk_filter *w, double f_hz);

/**
 * Wk-weighted RMS of x[0..n) at @p fs: the signal filtered from its first
 * sample, the RMS taken over x[skip..n) (skip lets the filter's start
 * transient die out). MRS_ESHORT when skip >= n; MRS_EINVAL for a bad fs.
 */
mrs_status mrs_wk_rms(const double *x, size_t n, double fs, size_t skip, double *rms,
                      mrs_error *err);

/* ======================================================================== */
/* Semi-active mapping: desired damper force → current                      */
/* ======================================================================== */

/**
 * The inverse of the damper model at the controller (one object for both
 * front dampers): it keeps an estimate p̂_b of each damper's hysteretic
 * state (eq. 7, advanced exactly for n = 2 with the measured velocity and
 * the current it commanded, mrs_bouc_wen_advance_n2), and for a desired
 * force F and the present velocity v returns the current in
 * [i_min, i_max] whose force F(i) = −γ(i) p̂ − c(i) v (eqs. 7, 9) is closest
 * to F — except that a request the damper cannot meet without supplying
 * energy (F·v > 0) gets i_min. Search: a fixed grid of currents, refined by
 * golden-section on the best interval (bounded time).
 */
typedef struct mrs_semiactive mrs_semiactive;

/**
 * @param p      the damper model (Bouc–Wen polynomials, ε, n, s_bw, i_max);
 *               validated
 * @param fs     controller rate [Hz], in [10, 1e5]
 * @param i_min  lowest current commanded [A] (a bias current), in [0, i_max)
 * @param i_max  highest current commanded [A], in (i_min, p->i_max]
 */
mrs_semiactive *mrs_semiactive_create(const mrs_params *p, double fs, double i_min,
                                      double i_max, mrs_error *err);
void mrs_semiactive_destroy(mrs_semiactive *m);
/** p̂ = 0 and the previous commands at i_min. */
void mrs_semiactive_reset(mrs_semiactive *m);
/**
 * Advance damper @p side's (0 fr, 1 fl) state estimate over one controller
 * period with velocity @p v [m/s] and its last command, then return the
 * current for the desired force @p F_des [N] (NaN → i_min). The returned
 * current becomes the side's last command.
 */
double mrs_semiactive_current(mrs_semiactive *m, size_t side, double F_des, double v);
/** The force the model predicts for current @p i at the present estimate. */
double mrs_semiactive_force(const mrs_semiactive *m, size_t side, double i, double v);
/** The present estimate p̂ of @p side. */
double mrs_semiactive_state(const mrs_semiactive *m, size_t side);

/* ======================================================================== */
/* Controllers                                                              */
/* ======================================================================== */

/** What a controller sees at each of its samples. Signals a car has: */
typedef struct mrs_control_input {
    double t;          /**< time [s] */
    double a_sf;       /**< accelerometer, middle front of the body [m/s²] (no 1 g) */
    double z_sa[2];    /**< front shock-absorber deflections fr, fl [m] (LVDTs, zeroed at
                            the static position) */
    double z_r[2];     /**< exciter (road) displacements r, l [m] */
    double f_exc[2];   /**< exciter frequencies r, l [Hz] (0: unknown) */
    /** Ideal states, for comparison only (read when the config's ideal_states
     *  is set): body velocity at the front corners, front wheel velocities,
     *  shock-absorber velocities [m/s]. */
    double v_body[2], v_wheel[2], v_sa[2];
} mrs_control_input;

/** What a controller commands. */
typedef struct mrs_control_output {
    double i_cmd[2];   /**< front damper currents fr, fl [A], in [i_min, i_max] */
    double F_des[2];   /**< the force asked of each damper [N]; NaN when the controller
                            commands currents directly */
    double v_sa[2];    /**< the shock-absorber velocities it used [m/s] */
} mrs_control_output;

/** Reference frequency of the narrowband FxLMS. */
typedef enum mrs_fxlms_frequency {
    MRS_FXLMS_FREQ_EXCITER = 0, /**< the exciter-frequency channels (each exciter its own
                                     phase: integral of its frequency) */
    MRS_FXLMS_FREQ_TRACK        /**< tracked online from the road displacement z_r by a
                                     phase-locked loop (no frequency channel needed) */
} mrs_fxlms_frequency;

/** Largest number of harmonics of the narrowband FxLMS. */
#define MRS_FXLMS_MAX_HARMONICS 8
/** Largest FIR length of the broadband FxLMS. */
#define MRS_FXLMS_MAX_TAPS 256

typedef struct mrs_controller_config {
    double fs;              /**< controller rate [Hz], in [50, 10000]; 500 */
    double i_min;           /**< lowest current (bias) [A], in [0, i_max); 0 */
    double i_max;           /**< highest current [A], in (i_min, params.i_max]; 1.4 */
    mrs_params params;      /**< the damper model of the semi-active mapping and the
                                 geometry (levers) of the design: mrs_params_default() */
    int ideal_states;       /**< 1: true velocities from the input; 0 (default): estimated
                                 from the accelerometer and the LVDTs */
    double v_body_hp_hz;    /**< body velocity = leaky integral of a_sf, corner [Hz],
                                 in (0, fs/10]; 0.3 */
    double v_sa_lp_hz;      /**< deflection velocity = derivative of z_sa through a
                                 first-order low-pass [Hz], in (0, fs/2); 40 */
    /* passive */
    double i_passive;       /**< constant current [A] (passive); 0.36 */
    /* Skyhook, groundhook */
    double c_sky;           /**< Skyhook gain [N s/m] (continuous: F = −c_sky v_body); 4000 */
    double c_ground;        /**< groundhook gain [N s/m] (F = +c_ground v_wheel); 4000 */
    /* FxLMS */
    mrs_spath_model path[2];/**< models of H_r, H_l (fs must equal the controller's) */
    unsigned harmonics[MRS_FXLMS_MAX_HARMONICS]; /**< narrowband: multiples of the road
                                 fundamental; {1, 2, 3} */
    size_t n_harmonics;     /**< 1..MRS_FXLMS_MAX_HARMONICS; 3 */
    mrs_fxlms_frequency freq_source; /**< MRS_FXLMS_FREQ_EXCITER */
    double mu;              /**< normalised step size, in (0, 1]; 0.02 */
    double leakage;         /**< leakage λ per update, in [0, 0.1]; 1e-4 */
    double F_max;           /**< limit of the asked force |F_des| [N], > 0; 3000 */
    size_t taps;            /**< broadband: FIR taps per (damper, reference), in
                                 [1, MRS_FXLMS_MAX_TAPS]; 48 */
    double ref_gain;        /**< broadband: reference z_r scaled by this [1/m] before the
                                 filter (the step is normalised; the gain sets ε's
                                 relative size); 1000 */
    /** 1: an ACTIVE actuator is assumed — the asked force is produced exactly, no
     *  semi-active mapping (currents stay i_min): for tests of the adaptive law on
     *  linear plants and for comparisons; 0 (default): semi-active. */
    int active;
} mrs_controller_config;

/** Fill @p c with the defaults above (no path models: kind FIR, nb = 0, b = 0). */
void mrs_controller_config_default(mrs_controller_config *c);

/**
 * Check every field of @p c against the ranges above except the path models
 * (the FxLMS types check those at create, against their own needs).
 * MRS_EINVAL naming the field ("controller: mu = 5 outside (0, 1]").
 */
mrs_status mrs_controller_config_validate(const mrs_controller_config *c, mrs_error *err);

/** A control law; opaque, compare pointers (GSL-style const vtables). */
typedef struct mrs_controller_type mrs_controller_type;

/** Constant current i_passive. */
extern const mrs_controller_type *mrs_controller_passive;
/** On-off Skyhook: i_max when v_body·v_sa > 0 (the damper can push against the
 *  body's motion), else i_min. */
extern const mrs_controller_type *mrs_controller_skyhook_onoff;
/** Continuous Skyhook: F_des = −c_sky v_body through the semi-active mapping. */
extern const mrs_controller_type *mrs_controller_skyhook;
/** On-off groundhook: i_max when v_wheel·v_sa < 0, else i_min. */
extern const mrs_controller_type *mrs_controller_groundhook;
/** Acceleration-driven damping (Savaresi et al.): i_max when a_sf·v_sa > 0, else i_min. */
extern const mrs_controller_type *mrs_controller_add;
/** Narrowband FxLMS, two dampers, one error a_sf: sin/cos references at the
 *  harmonics of each exciter's phase, filtered through the path models. */
extern const mrs_controller_type *mrs_controller_fxlms;
/** Broadband FxLMS: adaptive FIR filters from the road displacements z_r,
 *  filtered through the path models. */
extern const mrs_controller_type *mrs_controller_fxlms_broadband;

/** "passive", "skyhook_onoff", "skyhook", "groundhook", "add", "fxlms",
 *  "fxlms_broadband" → type; NULL if unknown. */
const mrs_controller_type *mrs_controller_lookup(const char *name);
const char *mrs_controller_type_name(const mrs_controller_type *t);
/** The i-th type (0..mrs_controller_type_count()-1), for listings. */
size_t mrs_controller_type_count(void);
const mrs_controller_type *mrs_controller_type_at(size_t i);

typedef struct mrs_controller mrs_controller;

/** Validates @p c (messages name the field); NULL on error. FxLMS types need
 *  path models at the controller rate. */
mrs_controller *mrs_controller_create(const mrs_controller_type *t,
                                      const mrs_controller_config *c, mrs_error *err);
void mrs_controller_destroy(mrs_controller *c);
/** Back to the just-created state (weights 0, estimators at rest). */
void mrs_controller_reset(mrs_controller *c);
/**
 * One controller sample: @p in → @p out. Real-time safe. Returns MRS_OK, or
 * MRS_ENUMERIC when an input is not finite (the output is then i_min on both
 * sides and the state is kept).
 */
mrs_status mrs_controller_step(mrs_controller *c, const mrs_control_input *in,
                               mrs_control_output *out);
/** The type of @p c. */
const mrs_controller_type *mrs_controller_type_of(const mrs_controller *c);
/** The FxLMS weights (copied into @p w, at most @p max); returns how many there
 *  are (0 for the other laws). Order: damper-major, then reference, then tap. */
size_t mrs_controller_weights(const mrs_controller *c, double *w, size_t max);

/* ======================================================================== */
/* Closed loop on the simulator                                             */
/* ======================================================================== */

typedef enum mrs_scenario_kind {
    MRS_SCENARIO_HOLD = 0,  /**< the paper's station hold: hold protocol at f_hold with the
                                 synchronisation slow-downs (sim config) */
    MRS_SCENARIO_SWEEP,     /**< exciter frequency swept linearly f0 → f1 */
    MRS_SCENARIO_MULTITONE, /**< exciter displacement = sum of equal sines (given road) */
    MRS_SCENARIO_RANDOM     /**< band-limited random exciter displacement (given road) */
} mrs_scenario_kind;

/** "hold", "sweep", "multitone", "random" ↔ enum (MRS_EINVAL naming the text). */
mrs_status mrs_scenario_parse(const char *name, mrs_scenario_kind *out, mrs_error *err);
const char *mrs_scenario_name(mrs_scenario_kind k);

#define MRS_SCENARIO_MAX_TONES 16

typedef struct mrs_control_scenario {
    mrs_scenario_kind kind;  /**< MRS_SCENARIO_HOLD */
    /** Plant numerics and the hold's protocol (fs 10 kHz, integrator, f_hold, sync
     *  dips, settle_time): mrs_sim_config_default() with t_hold = duration and
     *  t_hold_ramp 2 s. The currents of the config are not used. */
    mrs_sim_config sim;
    double duration;         /**< recorded length [s], in [1, 3600]; 40 */
    double sweep_f0, sweep_f1; /**< sweep ends [Hz], in (0, 100]; 5, 20 */
    double tones[MRS_SCENARIO_MAX_TONES]; /**< multitone frequencies [Hz]; 2, 5, 8, 12 */
    size_t n_tones;          /**< 1..MRS_SCENARIO_MAX_TONES; 4 */
    double road_rms;         /**< multitone / random: RMS displacement per exciter [m], in
                                  (0, 0.01]; 0.001 */
    double road_band[2];     /**< random: band [Hz]; 0.5, 20 */
    unsigned long seed;      /**< random phases and road; 1 */
} mrs_control_scenario;

void mrs_control_scenario_default(mrs_control_scenario *s);

typedef struct mrs_control_loop_options {
    double tau_driver;       /**< first-order current-driver lag [s], >= 0; 0.005 */
    double i_rear;           /**< rear damper currents [A] (passive); 0 */
    double eval_start;       /**< metrics over [eval_start, duration) [s]; < 0 (default):
                                  the second half */
    double running_window;   /**< window of the running RMS [s], in (0, duration); 4 (one
                                  period of the synchronisation slow-downs, which swing the
                                  1 s RMS by a factor 2 on the station hold) */
    int record;              /**< 1 (default): keep the run's recording */
    mrs_progress progress;   /**< stage "control: <name>" */
} mrs_control_loop_options;

void mrs_control_loop_options_default(mrs_control_loop_options *o);

/** What a run measured (SPEC §10). NaN where not applicable. */
typedef struct mrs_control_metrics {
    double rms_a_sf;          /**< RMS of â_sf over the evaluation span [m/s²] */
    double rms_a_sf_wk;       /**< ISO 2631-1 Wk-weighted RMS [m/s²] */
    double harmonic_a_sf;     /**< amplitude of â_sf at the road fundamental [m/s²] (hold
                                   and sweep: lock-in on the exciter r phase) */
    double rms_deflection_fr; /**< RMS of z_sa,fr about its mean [m] */
    double rms_tire_force_fr; /**< RMS of the front-right tire force about its mean [N] */
    double i_mean[2], i_min, i_max; /**< commanded currents over the span [A] */
    double convergence_time;  /**< first time after which the running RMS of â_sf stays
                                   within 10 % of its final value [s] */
    int converged;            /**< 1: it does so for the last quarter of the run and the
                                   final running RMS is below the first second's */
    size_t energy_requests;   /**< controller samples asking F·v > 0 (answered with i_min) */
    size_t energy_violations; /**< samples where i > i_min was commanded for F·v > 0: 0 */
} mrs_control_metrics;

/** A run: metrics, its recording and trajectories. Free with _free. */
typedef struct mrs_control_run_result {
    char name[32];            /**< the controller type's name */
    mrs_control_metrics metrics;
    /** SPEC §11 channels (t, i_fr..i_rl, f_exc_r/l, z_r_fr/fl, F_sa_fr/fl, z_sa_fr/fl,
     *  a_sf, F_mr_*, F_t_fr/fl) plus i_cmd_fr/fl and F_des_fr/fl at the plant rate;
     *  NULL when not recorded. */
    mrs_recording *rec;
    size_t n_running;         /**< running RMS of â_sf, one value per controller sample */
    double *running_rms;      /**< [n_running] */
    double running_dt;        /**< [s] between values */
    size_t n_weights;         /**< FxLMS weights per snapshot (0 otherwise) */
    size_t n_snapshots;       /**< snapshots, one per 0.1 s */
    double *weights;          /**< [n_snapshots × n_weights] */
} mrs_control_run_result;

void mrs_control_run_result_free(mrs_control_run_result *r);

/**
 * Run @p type with @p cc on the plant @p plant (which may differ from the
 * design parameters in cc->params: a loaded car) in scenario @p sc. The
 * plant runs sample by sample at sc->sim.fs (10 kHz); the controller at
 * cc->fs with zero-order hold (sc->sim.fs must be a whole multiple of it);
 * its current commands pass the driver lag, then the plant's clamp. The
 * controller sees the sensor signals of SPEC §4 (no noise) at its samples.
 * Errors: invalid settings (MRS_EINVAL naming the field), anything the
 * simulator or the controller reports, MRS_EINTERRUPTED.
 */
mrs_status mrs_control_run(const mrs_params *plant, const mrs_control_scenario *sc,
                           const mrs_controller_type *type, const mrs_controller_config *cc,
                           const mrs_control_loop_options *lo, mrs_control_run_result *out,
                           mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
