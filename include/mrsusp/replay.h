/**
 * @file replay.h
 * @brief The model driven by a recording's own inputs (issue 14): the
 *        measured currents and the measured road, for the fit (fit.h) and
 *        for the time-domain validation of a model (`simulate --replay`).
 *
 * The road. A recording from a real car starts at whatever phase its
 * exciters happen to have; rebuilding the exciter motion from the recorded
 * frequencies alone (eq. 1 from Θ_r(0) = −π/2) puts the model's road a
 * fraction of a period off the car's, and the fitted parameters then absorb
 * an input error. So the drive is, by mrs_drive_source:
 *  - ROAD: the measured exciter displacements z_r_fr, z_r_fl themselves
 *    (sim.h ext_z_r: cubic Hermite between samples);
 *  - ESTIMATE (no z_r channels): each exciter's absolute phase and amplitude
 *    estimated from what the recording has — the deflections z_sa_fr,
 *    z_sa_fl demodulated at the exciter phases Θ_b = 2π∫f_exc,b — against two
 *    probe simulations of the model at the given parameters (one exciter at
 *    A_rf each: the 2 × 2 complex gains from road phasors to deflection
 *    phasors), solved for the road phasors and refined twice by simulating
 *    at the estimate (a Newton step with the probes' Jacobian: the damper is
 *    nonlinear). The estimate is as good as the model's phase lag from road
 *    to deflection at those parameters;
 *  - PROTOCOL: eq. 1 from the recorded frequencies with Θ_r(0) = −π/2 and
 *    the phase shift δ between the exciters (mrs_fit_estimate_phase_offset
 *    from z_r, else the metadata `phase_offset`, else the setting) —
 *    exact for recordings that mrsusp made and did not cut, kept for them.
 * AUTO takes ROAD when both z_r channels are there, else ESTIMATE.
 * With ROAD and ESTIMATE the simulation starts with a lead-in (sim.h
 * lead_in) so the car meets the recording's first sample moving with the
 * road; the start transient of a measured recording cannot be reproduced and
 * should lie before the analysis window. A recording that mrsusp simulated
 * (and nobody cut) starts settled at rest: there the automatic lead-in is 0
 * and its own start is reproduced.
 *
 * Currents: i_fr, i_fl are required; i_rr, i_rl are used when present (else
 * 0 A). Sample rate: the recording's, divided by options.decimate (every
 * q-th sample: the inputs are band-limited far below fs/q).
 */
#ifndef MRSUSP_REPLAY_H
#define MRSUSP_REPLAY_H

#include <stddef.h>

#include "mrsusp/io.h"
#include "mrsusp/params.h"
#include "mrsusp/recording.h"
#include "mrsusp/sim.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Where the model's road comes from (see the file comment). */
typedef enum mrs_drive_source {
    MRS_DRIVE_AUTO = 0, /**< ROAD with z_r_fr and z_r_fl, else ESTIMATE */
    MRS_DRIVE_ROAD,     /**< the measured z_r_fr, z_r_fl (required) */
    MRS_DRIVE_ESTIMATE, /**< f_exc with phase and amplitude estimated from z_sa */
    MRS_DRIVE_PROTOCOL  /**< f_exc with eq. 1 from Θ_r(0) = −π/2 and δ */
} mrs_drive_source;

/** "auto", "road", "estimate", "protocol" ↔ enum (MRS_EINVAL naming the word). */
mrs_status mrs_drive_source_parse(const char *name, mrs_drive_source *out, mrs_error *err);
const char *mrs_drive_source_name(mrs_drive_source s);

typedef struct mrs_drive_options {
    mrs_drive_source source; /**< MRS_DRIVE_AUTO */
    double lead_in;          /**< ROAD, ESTIMATE: lead-in before the first sample [s], at
                                  most 600; < 0 (default −1): automatic — 0 for a recording
                                  that mrsusp simulated and nobody cut
                                  (mrs_drive_own_start(): it starts settled at rest, so its
                                  own start is reproduced), else 5 */
    unsigned decimate;       /**< simulate at fs/q, 1..1000; 1 */
    int phase_fixed;         /**< PROTOCOL: 1: δ = phase_offset always; 0 (default): from
                                  z_r, else the metadata `phase_offset`, else phase_offset */
    double phase_offset;     /**< PROTOCOL: δ = Θ_l(0) − Θ_r(0) [rad], finite; 0 */
} mrs_drive_options;

void mrs_drive_options_default(mrs_drive_options *o);

/** The inputs of one recording at the simulation rate. Free with mrs_drive_free(). */
typedef struct mrs_drive {
    size_t n;                 /**< samples */
    double fs;                /**< [Hz] */
    double *current[4];       /**< i_fr .. i_rl [A]; NULL: not recorded (0 A) */
    double *f_exc[2];         /**< f_exc_r, f_exc_l [Hz]; NULL: not recorded */
    double *z_r[2];           /**< the road driven [m] (measured or estimated); NULL with
                                   PROTOCOL */
    mrs_drive_source source;  /**< what was used (never AUTO) */
    double amplitude_m[2];    /**< ESTIMATE: the exciters' amplitudes [m]; NaN otherwise */
    double phase_rad[2];      /**< ESTIMATE: Θ_b(0), z_r,b = A_b cos Θ_b [rad]; NaN otherwise */
    double phase_offset;      /**< PROTOCOL: δ used [rad]; NaN otherwise */
    const char *phase_source; /**< PROTOCOL: "z_r", "metadata" or "setting"; NULL otherwise */
    double lead_in;           /**< [s] (0 with PROTOCOL) */
    char note[512];           /**< one sentence: what drives the model and what is assumed */
} mrs_drive;

/**
 * The inputs of @p rec for the model @p p (ESTIMATE simulates it: numerics,
 * settling and sensors from @p base, which may be NULL for
 * mrs_sim_config_default() with record_truth = 0). Errors name the file and
 * the channel: MRS_ENOTFOUND (i_fr, i_fl; z_r_* for ROAD; f_exc_*, z_sa_*
 * for ESTIMATE and PROTOCOL — a recording with neither z_r nor f_exc says
 * that the exciter motion is unknown), MRS_ESHORT (fewer than 1 s with both
 * exciters above 1 Hz for ESTIMATE), MRS_ESINGULAR (deflections without a
 * component at the exciter phases), MRS_EINVAL, MRS_ENOMEM, and those of the
 * probe simulations.
 */
mrs_status mrs_drive_from_recording(const mrs_recording *rec, const mrs_params *p,
                                    const mrs_sim_config *base, const mrs_drive_options *o,
                                    mrs_drive *d, mrs_error *err);

/** 1 when @p rec is a simulation by mrsusp as it was written (metadata
 *  `mrsusp_version` and `settle_time`, no `slice_from_s` or `replay_of`, t0 =
 *  0): it starts from the settled state at rest. */
int mrs_drive_own_start(const mrs_recording *rec);

/** Set fs, ext_n, ext_current, ext_f_exc, ext_z_r, lead_in and phase_offset of
 *  @p cfg from @p d (which must outlive the simulations using @p cfg). */
void mrs_drive_config(const mrs_drive *d, mrs_sim_config *cfg);

/** Free the arrays of @p d and zero it. NULL-safe. */
void mrs_drive_free(mrs_drive *d);

/* ---- replay: the model against a recording, channel by channel ---------- */

/** Most compared channels. */
#define MRS_REPLAY_MAX_CHANNELS 24

typedef struct mrs_replay_options {
    mrs_drive_options drive;  /**< the model's inputs (decimate must be 1) */
    mrs_sim_config sim;       /**< numerics, settling, sensor ranges (record_truth on, noise
                                   and quantisation off whatever is set: the model itself);
                                   mrs_sim_config_default() with record_truth = 1. A
                                   recording that mrsusp simulated (mrs_drive_own_start())
                                   brings its own integrator, tolerances and settle time */
    double skip;              /**< seconds at the start left out of the comparison, in
                                   [0, duration); 0 */
    double zoom_length;       /**< length of the zoomed overlay [s], > 0; 0.5 */
    double zoom_start;        /**< its start [s] (< 0: the middle of the record); −1 */
    mrs_progress progress;    /**< the simulation's progress */
} mrs_replay_options;

void mrs_replay_options_default(mrs_replay_options *o);

/** One channel present in both recordings (inputs excluded). */
typedef struct mrs_replay_channel {
    char name[32];
    char unit[16];
    double offset;            /**< mean of simulated − measured [unit] (sensor zeros differ) */
    double rms_residual;      /**< RMS of simulated − measured about that offset [unit] */
    double rms_measured;      /**< RMS of the measured channel about its mean [unit] */
    double nrmse;             /**< rms_residual / rms_measured [1] (Inf when the measured is
                                   constant) */
    double correlation;       /**< Pearson correlation [−1, 1] (NaN when constant) */
    double max_abs_residual;  /**< largest |simulated − measured|, offset included [unit] */
} mrs_replay_channel;

typedef struct mrs_replay_result {
    mrs_drive drive;          /**< what drove the model (its note says what is assumed) */
    size_t n_channels;
    mrs_replay_channel channels[MRS_REPLAY_MAX_CHANNELS];
    double t_from, t_to;      /**< compared span, in the recording's time [s] */
    double zoom_from, zoom_to;
    mrs_sim_report report;    /**< the simulation's */
    double time_s;            /**< wall time [s] */
} mrs_replay_result;

/**
 * Run the model @p p with the inputs of @p rec on its time axis; *out_sim gets
 * the simulated recording (SPEC §11 channels, t0 and the time column of
 * @p rec, metadata `replay_of`), *res the comparison of every channel that
 * is in both and is not an input (t, i_*, f_exc_*, z_r_*). Free with
 * mrs_recording_destroy() and mrs_replay_result_free(). Errors: those of
 * mrs_drive_from_recording() and mrs_sim_run(), MRS_EINVAL (options), nothing
 * to compare (MRS_ENOTFOUND naming the channels looked for).
 */
mrs_status mrs_replay_run(const mrs_recording *rec, const mrs_params *p,
                          const mrs_replay_options *o, mrs_recording **out_sim,
                          mrs_replay_result *res, mrs_error *err);

/** NULL-safe. */
void mrs_replay_result_free(mrs_replay_result *res);

/**
 * Write into the existing folder @p dir: comparison.json (per channel the
 * figures above, the drive, the span), comparison.csv (the same, one row per
 * channel) and the overlay figures replay (measured vs simulated, every
 * compared channel, whole run) and replay_zoom (@p o->zoom_length s), with
 * their data and scripts (plot.h; drawn by the caller's mrs_output_options).
 */
mrs_status mrs_replay_write(const mrs_recording *measured, const mrs_recording *simulated,
                            const mrs_replay_result *res, const char *dir,
                            const mrs_output_options *o, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
