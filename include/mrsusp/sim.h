/**
 * @file sim.h
 * @brief Simulated experiments on the diagnostic station (SPEC §3.10, §4, §11).
 *
 * Two levels:
 *
 *  - mrs_sim_run(): the whole experiment of SPEC §4 (settling, exciter
 *    protocol, random front currents, sensors at fs) into an ::mrs_recording.
 *  - the ::mrs_sim object: one vehicle + integrator that advances one output
 *    sample at a time with the currents and exciter frequencies the caller
 *    gives, and exposes the state and the measurable outputs after each step.
 *    This is what a closed-loop controller (FxLMS) drives sample by sample.
 *
 * Inputs between output samples (SPEC §3.10): the currents are interpolated
 * LINEARLY between consecutive samples (continuous, so adaptive steppers see
 * no jumps; the kinks fall on output instants, where every integrator has a
 * step boundary). The exciter frequency is likewise linear between samples and
 * the phase is its exact integral, Θ_b(t) = 2π∫f_b dt + δ_b (eq. 1, never
 * cos(2π f(t) t)); the road is evaluated exactly from it:
 * z_r = A cos Θ, ż_r = −A 2π f sin Θ.
 *
 * Time origin: t = 0 is the first recorded sample, the end of settling.
 * Exciter phases start at Θ_r(0) = −π/2, Θ_l(0) = −π/2 + δ: z_r,fr(0) = 0,
 * and during settling each road input is held at its t = 0 value with
 * ż_r = 0 (exciters at rest), so the experiment starts without a jump.
 */
#ifndef MRSUSP_SIM_H
#define MRSUSP_SIM_H

#include <stddef.h>

#include "mrsusp/core.h"
#include "mrsusp/params.h"
#include "mrsusp/recording.h"
#include "mrsusp/status.h"
#include "mrsusp/vehicle.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* Integrators (const vtables, GSL style).                                  */

/** An ODE integration method; opaque, compare pointers. */
typedef struct mrs_integrator_type mrs_integrator_type;

/** GSL gsl_odeiv2 Runge–Kutta–Fehlberg 4(5) with adaptive step control: the
 *  paper's method and the reference (tolerances rtol/atol of the config). */
extern const mrs_integrator_type *mrs_integrator_rkf45;
/** The default: fixed-step 4th-order Adams–Bashforth on the 20 mechanical
 *  states with the exact n = 2 Bouc–Wen flow for the four hysteretic states
 *  (one evaluation of the dynamics per step; RK4 for the first steps after a
 *  reset, and RK4 throughout for other Bouc–Wen exponents or where the
 *  hysteretic stiffness is beyond an accurate AB4 step). m equal steps per
 *  output interval (the step divides 1/fs exactly, so every input kink is on
 *  a step boundary); see mrs_sim_config.substeps and fast_max_step. */
extern const mrs_integrator_type *mrs_integrator_fast;
/** Classical fixed-step RK4 on all 24 states, the same step rule as fast
 *  (four evaluations per step; v0.1's fast integrator). */
extern const mrs_integrator_type *mrs_integrator_rk4;

/** "rkf45", "fast" or "rk4" → the type; NULL if unknown. */
const mrs_integrator_type *mrs_integrator_lookup(const char *name);
/** The type's name ("rkf45", "fast", "rk4"). */
const char *mrs_integrator_name(const mrs_integrator_type *t);

/* ------------------------------------------------------------------------ */
/* Configuration.                                                           */

typedef enum mrs_protocol {
    /** SPEC §4: spin-up 0→f_high, hold f_high, down to f_hold, hold f_hold with
     *  synchronisation dips, stop (ramp to 0), idle. 90 s with the defaults. */
    MRS_PROTOCOL_PAPER = 0,
    /** ramp 0→f_hold over t_hold_ramp (0: start at f_hold), then t_hold at f_hold. */
    MRS_PROTOCOL_HOLD = 1
} mrs_protocol;

/** "paper"/"hold" ↔ enum. Parse returns MRS_EINVAL naming the text. */
mrs_status mrs_protocol_parse(const char *name, mrs_protocol *out, mrs_error *err);
const char *mrs_protocol_name(mrs_protocol p);

/** Sensor channels whose range clips (index into ::mrs_sim_report.clipped). */
enum {
    MRS_SENS_I_FR = 0, MRS_SENS_I_FL, MRS_SENS_I_RR, MRS_SENS_I_RL, /* current transducers ±2 A */
    MRS_SENS_F_SA_FR, MRS_SENS_F_SA_FL,                            /* force transducers ±5 kN */
    MRS_SENS_Z_SA_FR, MRS_SENS_Z_SA_FL,                            /* LVDTs ±30 mm */
    MRS_SENS_A_SF,                                                  /* accelerometer ±10 g */
    MRS_SENS_COUNT
};
/** Channel name of sensor @p k ("i_fr", ..., "a_sf"); "?" out of range. */
const char *mrs_sim_sensor_name(size_t k);
/** Name of recording channel @p k in the order mrs_sim_run records them
 *  (SPEC §11: "t", "i_fr", ..., "F_t_rl"; every channel the simulator can
 *  record, truth and tire forces included); NULL for k past the last. */
const char *mrs_sim_channel_name(size_t k);

typedef struct mrs_sim_config {
    /* --- acquisition --- */
    double fs;                 /**< output (recording) sample rate [Hz], in [100, 1e6]; 10000 */
    unsigned long seed;        /**< seed of every random signal (currents, noise); 1 */

    /* --- integrator (SPEC §3.10) --- */
    const mrs_integrator_type *integrator; /**< mrs_integrator_fast (NULL = fast) */
    double rtol;               /**< rkf45 relative tolerance, in [1e-14, 1e-2]; 1e-6 */
    double atol;               /**< rkf45 absolute tolerance, in [1e-16, 1e-2]; 1e-6 */
    double h_min;              /**< rkf45 minimum step [s], in [0, 1/fs); below = collapse; 1e-12 */
    unsigned long max_steps;   /**< rkf45 max steps per output interval, >= 1; 100000 */
    unsigned substeps;         /**< fast: minimum RK4 steps per output interval, in [1, 1000]; 1 */
    /** fast: largest RK4 step [s], in [1e-7, 1e-3]; 1e-4. The step is
     *  1/(fs·m) with m = max(substeps, ceil(1/(fs·fast_max_step))): at 10 kHz
     *  one step per sample. 1e-4 s keeps h·|∂ṗ/∂p| (≈ 2λ s_bw |v| ≲ 1e4 1/s)
     *  inside RK4's stability region with margin; 4e-4 s is already less
     *  accurate than 1e-4 relative RMS, 8e-4 s unstable (wheel modes). */
    double fast_max_step;

    /* --- exciter protocol (SPEC §4) --- */
    mrs_protocol protocol;     /**< MRS_PROTOCOL_PAPER */
    double f_high;             /**< paper: first hold frequency [Hz], in (0, 100]; 15 */
    double t_ramp_up;          /**< paper: spin-up 0 → f_high [s], >= 0; 3 */
    double t_high;             /**< paper: duration at f_high [s], >= 0; 15 */
    double t_ramp_down;        /**< paper: f_high → f_hold [s], >= 0; 2 */
    double f_hold;             /**< nominal hold frequency [Hz], in (0, 100]; 12 */
    double t_hold;             /**< hold duration at f_hold [s] (both protocols), >= 0; 60 */
    double t_stop;             /**< paper: f_hold → 0 [s], >= 0; 3 */
    double t_idle;             /**< paper: exciters at rest at the end [s], >= 0; 7 */
    double t_hold_ramp;        /**< hold: ramp 0 → f_hold before the hold [s], >= 0; 0 */
    double phase_offset;       /**< δ: Θ_l(0) − Θ_r(0) [rad], finite; 0 */
    /** Synchronisation slow-downs during the f_hold segment: every sync_period
     *  one exciter (alternately r, l) dips by sync_dip [Hz] with a raised-cosine
     *  shape of length sync_duration. Mean frequency of each exciter over the
     *  hold = f_hold − sync_dip·sync_duration/(4·sync_period) = 11.9 Hz with the
     *  defaults. sync_dip = 0 switches them off. */
    double sync_dip;           /**< dip depth [Hz], in [0, f_hold); 0.4 (inside the ±0.4 Hz band) */
    double sync_duration;      /**< dip length [s], in (0, sync_period]; 4 */
    double sync_period;        /**< time between dips (of alternating exciters) [s], > 0; 4 */

    /* --- control currents (SPEC §4) --- */
    double current_mean;       /**< front current mean [A], in [0, i_max]; 0.36 (config 2) */
    double current_std;        /**< front current std [A], >= 0 (0: constant); 0.15 */
    double current_bandwidth;  /**< band limit of the noise [Hz], in (0, fs/2]; 25 */
    double i_rear[2];          /**< rear currents rr, rl [A], in [0, i_max]; 0, 0 (passive) */

    /* --- settling (SPEC §3.7) --- */
    double settle_time;        /**< settling duration from X = 0 [s], in (0, 1e4]; 10
                                    (the Bouc–Wen friction makes the car
                                    creep: residual velocity ~3e-4 m/s at 10 s) */

    /* --- sensors (SPEC §4) --- */
    int sensor_clip;           /**< 1: sensor ranges clip (counted); 0: ideal; 1 */
    double noise_current;      /**< current transducer noise std [A], >= 0; 0 */
    double noise_force;        /**< force transducer noise std [N], >= 0; 0 */
    double noise_lvdt;         /**< LVDT noise std [m], >= 0; 0 */
    double noise_accel;        /**< accelerometer noise std [m/s^2], >= 0; 0 */
    unsigned quant_bits;       /**< ADC bits over each sensor's full range (0: off), <= 32; 0 */
    int record_truth;          /**< 1: add F_mr_fr..rl, F_sa_rr, F_sa_rl; 1 */
    int record_tires;          /**< 1: add truth F_t_fr..rl [N]; 0 */

    /* --- external inputs (model fitting on measured recordings) --- */
    size_t ext_n;              /**< length of the arrays below (samples at fs); 0 */
    /** Given currents per corner at fs (NULL: generated/constant as above). A
     *  given front current replaces the random one; the settling uses its mean. */
    const double *ext_current[4];
    /** Bit k (corner k, fr fl rr rl): a given current of that corner settles at
     *  the nominal current (current_mean for the fronts, i_rear for the rears)
     *  instead of the mean of the given samples — how a recording that mrsusp
     *  generated the currents of was settled, so its replay starts from the
     *  same state. 0 */
    unsigned ext_settle_nominal;
    /** Given exciter frequencies r, l [Hz] at fs (both or neither; NULL: protocol). */
    const double *ext_f_exc[2];
    /** Given exciter displacements r, l [m] at fs (both or neither; NULL: eq. 1
     *  from the frequencies): a measured road replayed. Between samples the
     *  road is the cubic Hermite interpolant with central-difference
     *  velocities; the f_exc channels record ext_f_exc when given, else 0. */
    const double *ext_z_r[2];
    /** With ext_z_r: a lead-in of this length [s] between the settling and
     *  t = 0 that brings the car into the motion the given road has at its
     *  start: each exciter's first seconds (max(1 s, 4 periods)) fitted by
     *  c + a cos φ + b sin φ (φ at the first sample's frequency: ext_f_exc,
     *  else the zero crossings) and continued backwards, raised from rest
     *  over the lead-in's first half by a raised-cosine window, so the start
     *  transient is gone where the recording begins. 0: the road starts at
     *  its first value from rest. In [0, 600]; 0. */
    double lead_in;
} mrs_sim_config;

/** Fill @p cfg with the defaults documented above. */
void mrs_sim_config_default(mrs_sim_config *cfg);

/** The paper's current configurations (SPEC §4), @p index 1..4: sets
 *  current_mean/current_std to 0.12/0.08, 0.36/0.15, 0.59/0.24, 0.78/0.32.
 *  MRS_EINVAL for another index. */
mrs_status mrs_sim_config_paper_currents(mrs_sim_config *cfg, int index, mrs_error *err);

/** Check every field (message names the option, e.g. "current_std"). @p p
 *  (may be NULL) supplies i_max. */
mrs_status mrs_sim_config_validate(const mrs_sim_config *cfg, const mrs_params *p,
                                   mrs_error *err);

/** Mean exciter frequency over the f_hold segment [Hz] implied by f_hold and
 *  the sync dips: f_hold − sync_dip·sync_duration/(4·sync_period) (11.9 with
 *  the defaults; exact over whole pairs of dip periods). A CLI option giving
 *  the effective hold frequency can set f_hold = value + (f_hold − this). */
double mrs_sim_config_hold_mean(const mrs_sim_config *cfg);

/** Number of recorded samples the config produces (protocol or ext_n). */
size_t mrs_sim_config_samples(const mrs_sim_config *cfg);

/** Groups of configuration keys in a recording's metadata. */
enum {
    MRS_SIM_META_NUMERICS = 1u << 0, /**< integrator, rtol, atol, h_min, max_steps, substeps,
                                          fast_max_step, settle_time, sensor_clip */
    MRS_SIM_META_PROTOCOL = 1u << 1, /**< protocol, f_high .. sync_period, phase_offset */
    MRS_SIM_META_CURRENTS = 1u << 2, /**< seed, current_mean/std/bandwidth, i_rear_rr/rl */
    MRS_SIM_META_SENSORS = 1u << 3,  /**< noise_*, quant_bits, record_truth, record_tires */
    MRS_SIM_META_ALL = 0xfu
};

/** Write every configuration value as metadata of @p rec (the key names are
 *  the field names; i_rear as i_rear_rr, i_rear_rl; numbers with 17 digits,
 *  so they read back exactly). mrs_sim_run() calls it. */
mrs_status mrs_sim_config_to_meta(const mrs_sim_config *cfg, mrs_recording *rec,
                                  mrs_error *err);
/** Write every parameter of @p p as metadata `param.<key>` of @p rec, from
 *  the parameter-file text itself (mrs_params_write), so the keys and the
 *  values are exactly the file's. */
mrs_status mrs_params_to_meta(const mrs_params *p, mrs_recording *rec, mrs_error *err);

/**
 * Read back into @p cfg the keys of the groups in @p groups (OR of
 * MRS_SIM_META_*) that @p rec's metadata holds — the same table
 * mrs_sim_config_to_meta() writes with, so a recording made by
 * `mrsusp simulate` gives back exactly its configuration. Absent keys leave
 * @p cfg unchanged; an unreadable value is MRS_EFORMAT naming the source and
 * the key, and @p cfg is then unchanged. Ranges are not checked here: call
 * mrs_sim_config_validate() afterwards.
 */
mrs_status mrs_sim_config_from_meta(mrs_sim_config *cfg, const mrs_recording *rec,
                                    unsigned groups, mrs_error *err);

/** The metadata keys of the table above, for documentation and tests. */
size_t mrs_sim_meta_key_count(void);
const char *mrs_sim_meta_key_name(size_t i);

/* ------------------------------------------------------------------------ */
/* The whole experiment.                                                    */

typedef struct mrs_sim_report {
    size_t n_samples;                /**< recorded samples */
    double X_settled[MRS_NX];        /**< state at the end of settling (t = 0) */
    double z_sa_static[4];           /**< static shock-absorber deflections [m] (LVDT zeros) */
    double F_sa_static[4];           /**< static shock-absorber forces [N] */
    double settle_residual;          /**< max |velocity| of the mechanical states at t = 0 */
    double current_mean[4];          /**< achieved mean current per corner [A] */
    double current_std[4];           /**< achieved std per corner [A] */
    size_t current_clamped[4];       /**< samples clamped to [0, i_max] per corner */
    size_t clipped[MRS_SENS_COUNT];  /**< samples clipped per sensor channel */
    size_t lifted[4];                /**< samples with the tire lifted off, per corner */
    double f_exc_mean_hold[2];       /**< mean exciter frequency over the f_hold segment [Hz] */
    unsigned long steps;             /**< integrator steps (excluding settling) */
    unsigned long rhs_evals;         /**< right-hand-side evaluations (excluding settling) */
} mrs_sim_report;

/**
 * Run the experiment. On success *out is a new recording with the channels
 * (SPEC §11): t [s], i_fr i_fl i_rr i_rl [A], f_exc_r f_exc_l [Hz], z_r_fr
 * z_r_fl [m], F_sa_fr F_sa_fl [N] (whole force incl. static load), z_sa_fr
 * z_sa_fl [m] (zeroed at the settled state), a_sf [m/s^2] (â_sf, no 1 g),
 * then (record_truth) F_mr_fr F_mr_fl F_mr_rr F_mr_rl F_sa_rr F_sa_rl [N],
 * then (record_tires) F_t_fr .. F_t_rl [N]; and metadata (fs, seed, protocol,
 * every config value, z_sa_static_fr/fl/rr/rl, F_sa_static_*, clamp and clip
 * counts, mrsusp_version). Deterministic: the same inputs give identical bytes.
 * @p progress (reports about every 1 % with stage "simulate"; a non-zero
 * answer stops the run) and @p report may be NULL. On error *out is NULL; MRS_ENUMERIC names
 * the time and state component, MRS_EINTERRUPTED when the callback stopped it.
 */
mrs_status mrs_sim_run(const mrs_params *p, const mrs_sim_config *cfg,
                       const mrs_progress *progress, mrs_recording **out,
                       mrs_sim_report *report, mrs_error *err);

/**
 * The band-limited random current of SPEC §4 for one corner: Gaussian white
 * noise (gsl_rng_mt19937 seeded from @p seed and @p stream), FFT brick-wall
 * limited to @p bandwidth [Hz], scaled so that AFTER clamping to [0, i_max]
 * the mean and std are @p mean and @p std (fixed-point iteration; exact up to
 * 1e-9 unless the clamp makes it impossible). @p std = 0 gives the constant
 * clamp(mean). *n_clamped (may be NULL) receives the clamped sample count.
 */
mrs_status mrs_sim_random_current(double *out, size_t n, double fs, double mean, double std,
                                  double bandwidth, double i_max, unsigned long seed,
                                  unsigned stream, size_t *n_clamped, mrs_error *err);

/** The same for @p count corners at once (one FFT plan pair): out[j] gets
 *  stream first_stream + j; n_clamped (may be NULL) has count entries.
 *  mrs_sim_run uses streams 0 (fr) and 1 (fl). */
mrs_status mrs_sim_random_currents(double *const out[], unsigned count, size_t n, double fs,
                                   double mean, double std, double bandwidth, double i_max,
                                   unsigned long seed, unsigned first_stream, size_t n_clamped[],
                                   mrs_error *err);

/** Exciter frequencies of the protocol in @p cfg at fs: @p f_r, @p f_l of
 *  mrs_sim_config_samples(cfg) samples each. hold_begin, hold_end (may be
 *  NULL) receive the sample range of the f_hold segment. */
mrs_status mrs_sim_protocol_frequencies(const mrs_sim_config *cfg, double *f_r, double *f_l,
                                        size_t *hold_begin, size_t *hold_end, mrs_error *err);

/* ------------------------------------------------------------------------ */
/* Sample-by-sample object (closed loop).                                   */

typedef struct mrs_sim mrs_sim;

/** Vehicle from @p p plus the integrator and step settings of @p cfg (fs,
 *  integrator, tolerances, substeps, phase_offset). State X = 0, t = 0,
 *  exciters at rest. NULL on error (message names the key or option). */
mrs_sim *mrs_sim_create(const mrs_params *p, const mrs_sim_config *cfg, mrs_error *err);
/** NULL-safe. */
void mrs_sim_destroy(mrs_sim *s);

/**
 * Restart at state @p X0 (NULL: X = 0), time 0, currents @p i0 [A] (NULL: 0),
 * exciters at phase Θ_r = −π/2, Θ_l = −π/2 + phase_offset (so z_r,fr = 0 at
 * t = 0: the eccentric at mid stroke) with frequencies @p f0 [Hz]
 * (NULL: 0, at rest).
 */
mrs_status mrs_sim_reset(mrs_sim *s, const double X0[MRS_NX], const double i0[4],
                         const double f0[2], mrs_error *err);

/**
 * Settling (SPEC §3.7): from the current state integrate for @p duration [s]
 * with the current inputs held constant and the exciters at rest at their
 * present phase (z_r = A cos Θ held, ż_r = 0). Time is not advanced (the
 * settled state is the new t = 0 state of the recorded experiment).
 */
mrs_status mrs_sim_settle(mrs_sim *s, double duration, mrs_error *err);

/**
 * Advance one output interval 1/fs to the next sample, the currents going
 * linearly from the present ones to @p i_next [A] and the exciter frequencies
 * from the present ones to @p f_next [Hz] (NULL: unchanged). MRS_ENUMERIC on
 * a failing step (message: time and state component); the state is then
 * unusable until mrs_sim_reset.
 */
mrs_status mrs_sim_step(mrs_sim *s, const double i_next[4], const double f_next[2],
                        mrs_error *err);

/**
 * Restart as mrs_sim_reset() (state @p X0, currents @p i0), but with the
 * exciter motion GIVEN sample by sample instead of eq. 1 (SPEC §10: a
 * measured road replayed, or a random displacement): @p road0 = {z_r,fr,
 * z_r,fl [m], ż_r,fr, ż_r,fl [m/s]} at the present sample. Between samples
 * the road is the cubic Hermite interpolant of the displacements and
 * velocities at both ends, so z_r is continuous with a continuous velocity
 * (what the adaptive and the fixed-step integrators both need); settling holds
 * z_r at its present value with ż_r = 0. Advance with mrs_sim_step_road().
 * MRS_EINVAL for a non-finite value.
 */
mrs_status mrs_sim_reset_road(mrs_sim *s, const double X0[MRS_NX], const double i0[4],
                              const double road0[4], mrs_error *err);

/**
 * Advance one output interval with the given road, to @p road_next (z_r,fr,
 * z_r,fl, ż_r,fr, ż_r,fl at the next sample) and the currents to @p i_next
 * (NULL: unchanged). MRS_EINVAL unless started with mrs_sim_reset_road() (and
 * mrs_sim_step() is MRS_EINVAL after it). Errors as mrs_sim_step().
 */
mrs_status mrs_sim_step_road(mrs_sim *s, const double i_next[4], const double road_next[4],
                             mrs_error *err);

/** Present time [s], state (MRS_NX values), exciter phases [rad] and road. */
double mrs_sim_time(const mrs_sim *s);
const double *mrs_sim_state(const mrs_sim *s);
/** Input vector U (eq. 12) at the present time, currents clamped as the model sees them. */
void mrs_sim_input(const mrs_sim *s, double U[MRS_NU]);
/** Everything measurable at the present time (model truth, no sensors). */
void mrs_sim_outputs(const mrs_sim *s, mrs_vehicle_outputs *out);
/** The vehicle model (for mrs_vehicle_outputs_at etc.). */
const mrs_vehicle *mrs_sim_vehicle(const mrs_sim *s);
/** Integrator step and RHS-evaluation counters since create/reset. */
void mrs_sim_counters(const mrs_sim *s, unsigned long *steps, unsigned long *rhs_evals);

#ifdef __cplusplus
}
#endif
#endif
