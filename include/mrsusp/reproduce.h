/**
 * @file reproduce.h
 * @brief The paper end to end (issue 5, SPEC §9): every experiment of
 *        Krauze (2023) on the simulator, through the one identification
 *        pipeline, with the side-by-side reproduction report.
 *
 * mrs_reproduce_run() runs, with built-in defaults:
 *  - five simulated experiments (sim.h, paper protocol): the constant-current
 *    case (0.36 A, std 0; the Fig. 7 comparison) and the paper's current
 *    configurations 1–4 (SPEC §4), each through mrs_identify() (ident.h);
 *  - the model fit on configuration 2 (fit.h; Fig. 12), the load study
 *    (load_study.h; Figs. 13–14) and the damper figures (damper.h; Figs. 4,
 *    8), each where the library has it (a step that is not available is
 *    listed in the notes, never silently dropped);
 *  - the overlay figures: Fig. 7 (F_sa_fl, offset removed, whole experiment,
 *    50–52 s, 51.6–52 s), Fig. 10 (coherence), Fig. 11 (|H_r|, |H_l|).
 * mrs_reproduce_write_report() then writes DIR/report.md, DIR/report.html and
 * DIR/summary.json from the numbers in ::mrs_reproduce_result.
 *
 * Folder layout (every step can be opened on its own):
 *   DIR/constant/, DIR/config1/ .. DIR/config4/
 *       recording.mat (compressed MAT v5, all channels + metadata incl. the
 *       parameters as param.<key>), ident/ (frf.csv, summary.json, bode, coherence, psd)
 *   DIR/fit/, DIR/load_study/, DIR/damper/   (the optional steps' own outputs)
 *       params.cfg, command.txt (with the single simulate/identify commands that
 *       repeat the step exactly)
 *   DIR/figures/   fig04_loops, fig07_force, fig08_modulation, fig10_coherence,
 *                  fig11_abs_h (.png .svg .csv .gp); Fig. 12 is DIR/fit/fit.png,
 *                  Figs. 13–14 DIR/load_study/magnitude.png, phase.png
 *
 * Determinism: case k (0 = constant, 1..4 = configurations) is simulated with
 * seed + k; every other random signal derives from seed. The same options give
 * the same numbers (the fit's parallel starts included; no time limits).
 *
 * Threads: the cases run one after the other (FFTW plan creation is not
 * thread-safe); with OpenMP each recording is written by a task beside the
 * next case, and the fit runs its own parallel starts.
 *
 * Definitions of the reported values (all computed from the results, none
 * tuned): see the field comments of ::mrs_reproduce_case.
 */
#ifndef MRSUSP_REPRODUCE_H
#define MRSUSP_REPRODUCE_H

#include <stddef.h>

#include "mrsusp/core.h"
#include "mrsusp/params.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Experiments: index 0 the constant-current case, 1..4 the configurations. */
enum { MRS_REPRO_CONSTANT = 0, MRS_REPRO_NCASES = 5 };

/** Largest number of notes (skipped steps, warnings) kept in a result. */
#define MRS_REPRO_MAX_NOTES 32
/** Size of one note, including the terminating NUL. */
#define MRS_REPRO_NOTE_SIZE 320

typedef struct mrs_reproduce_options {
    /** 0: the paper's protocol and lengths (10 kHz, 90 s runs, 48 s windows);
     *  1: a shortened chain (2 kHz, 30 s runs with every phase of the
     *  protocol, 20 s windows, a shorter fit) that shows every figure and
     *  number in under a minute; its numbers are indicative only. */
    int quick;
    unsigned long seed;    /**< base seed (1); case k uses seed + k */
    int render;            /**< 1 (default): run gnuplot for PNG/SVG */
    int keep_recordings;   /**< 1 (default): write each case's recording.mat */
    int fit;               /**< 1 (default): run the fit step when available */
    int load_study;        /**< 1 (default): run the load study when available */
    int damper;            /**< 1 (default): run the damper figures when available */
    const char *command;   /**< command line recorded in the files (may be NULL) */
    /** Progress (core.h): fraction of the whole run and the step's name
     *  ("config2: simulate"); a non-zero answer stops the run
     *  (MRS_EINTERRUPTED). fn NULL: no reports. */
    mrs_progress progress;
} mrs_reproduce_options;

/** Fill @p o with the defaults above. */
void mrs_reproduce_options_default(mrs_reproduce_options *o);

/** One simulated experiment and what the pipeline found in it. NaN where a
 *  value was not found or not computed. Index b: 0 right (fr), 1 left (fl). */
typedef struct mrs_reproduce_case {
    char name[16];              /**< "constant", "config1" .. "config4" (also the folder) */
    double current_mean;        /**< requested front current mean [A] */
    double current_std;         /**< requested std [A] (0: constant) */
    unsigned long seed;         /**< simulation seed */
    double achieved_mean[2];    /**< achieved front current mean (fr, fl) after clamping [A] */
    double achieved_std[2];     /**< achieved std [A] */
    size_t clamped[2];          /**< current samples clamped to [0, i_max] */
    int simulated;              /**< 1 when the simulation ran */
    int identified;             /**< 1 when mrs_identify succeeded */
    double window_start;        /**< analysis window used [s] */
    double window_length;       /**< [s] */
    /* SPEC §5.5: between the two spring-compensated damper forces. */
    double corr_before, corr_after;   /**< correlation coefficient */
    double xcorr_before, xcorr_after; /**< max |normalised cross-correlation| over lags */
    double xcorr_lag_after_s;         /**< lag of the maximum after removal [s] */
    /* Multiple coherence γ² over the usable bins (not in a removed band, valid). */
    double coherence_from_hz;   /**< lowest f in [1, 25] Hz from which γ² >= 0.9 at every
                                     usable bin up to 25 Hz */
    double coherence_frac_2_25; /**< fraction of usable bins in [2, 25] Hz with γ² >= 0.9 */
    double coherence_mean_2_25; /**< mean γ² over the usable bins in [2, 25] Hz */
    double coherence_min, coherence_min_hz; /**< smallest γ² in [2, 25] Hz and where */
    /** Like coherence_from_hz, but dips of γ² < 0.9 no wider than 0.5 Hz are
     *  allowed (they are listed in dip_lo/dip_hi). */
    double coherence_from_dips_hz;
    size_t n_dips;              /**< intervals in [1, 25] Hz with γ² < 0.9 (at most 8 kept) */
    double dip_lo[8], dip_hi[8];/**< their first and last usable bin [Hz] */
    /* |H_b| in [1, 25] Hz, usable bins. */
    double peak_abs_h[2];       /**< max |H_b| [m s^-2 N^-1] */
    double peak_abs_h_hz[2];    /**< where [Hz] */
    double first_resonance_hz[2];  /**< lowest pipeline peak (prominence >= 3 dB) in [1, 4) Hz */
    /* The next three on log|H_b| smoothed by a ±0.3 Hz moving average over the
     * usable bins (the raw estimate has single-bin spikes and notches where the
     * coherence dips); NaN when the extremum falls on the search band's edge. */
    double second_resonance_hz[2]; /**< maximum in [4, 7.5] Hz */
    double exciter_resonance_hz[2];/**< maximum in [7.5, 10] Hz */
    double wheel_minimum_hz[2];    /**< minimum in [13, 20] Hz */
    /* Fig. 7: F_sa_fl minus its static value (the offset the paper left out). */
    double force_hold_amplitude;   /**< max |F| over the 12 Hz hold after its first 5 s [N] */
    double force_hold_p2p_half;    /**< (max − min)/2 over the same span [N] */
    double force_startup_peak;     /**< max |F| from t = 0 to the end of the spin-up + 1 s [N] */
    double force_stop_peak;        /**< max |F| from the end of the hold to the end [N] */
    double f_exc_mean_hold[2];     /**< mean exciter frequency over the hold (r, l) [Hz] */
    double time_sim, time_ident;   /**< wall time [s] */
} mrs_reproduce_case;

/** The model fit on configuration 2 (SPEC §6, Fig. 12). */
typedef struct mrs_reproduce_fit {
    int available;               /**< 1: the library has fit.h */
    int ran;                     /**< 1: the fit ran and succeeded */
    double error_before, error_after; /**< the fit's own error measure */
    size_t n_fitted;
    char keys[24][32];           /**< fitted parameter keys */
    double values[24];           /**< fitted values */
    double start[24];            /**< start values (Table 2 put off, see the report) */
    double truth[24];            /**< the values config 2 was simulated with */
    size_t evaluations;          /**< objective evaluations */
    double first_resonance_hz[2];/**< of the fitted model's paths (NaN if not given) */
    double time;                 /**< wall time [s] */
} mrs_reproduce_fit;

/** The load study (SPEC §7, Figs. 13–14). Index b: right, left. */
typedef struct mrs_reproduce_load {
    int available, ran;
    double m_unloaded, m_loaded;
    /* From the simulated experiment through the pipeline (the paper's way). */
    double first_res_unloaded[2], first_res_loaded[2];
    double magnitude_ratio[2];
    double max_phase_change_deg[2], max_phase_change_hz[2];
    double phase_change_at_loaded_res_deg[2], phase_change_at_loaded_res_hz[2];
    int fxlms_ok[2];
    /* The same from the noise-free linearised model. */
    double lin_first_res_unloaded[2], lin_first_res_loaded[2];
    double lin_magnitude_ratio[2];
    double lin_max_phase_change_deg[2], lin_max_phase_change_hz[2];
    double lin_phase_change_at_loaded_res_deg[2];
    int lin_fxlms_ok[2];
    double time;
} mrs_reproduce_load;

/** The damper figures (SPEC §8, Figs. 4 and 8). */
typedef struct mrs_reproduce_damper {
    int available, ran_loops, ran_modulation;
    size_t n_loops;
    double loop_frequency[10], loop_amplitude[10], loop_current[10];
    double loop_peak_force[10], loop_width_velocity[10];
    size_t n_bw;
    double bandwidth_hz[3];      /**< 5, 11, 25 */
    double sideband_lo_hz[3], sideband_hi_hz[3];
    double harmonic_hz[5];       /**< f0·1..5 */
    double harmonic_psd[5];      /**< force PSD at the harmonics, 25 Hz case [N²/Hz] */
    double harmonic_psd_const[5];/**< the same for the constant current */
    double time;
} mrs_reproduce_damper;

/** Everything the run found; plain data (no pointers to free). */
typedef struct mrs_reproduce_result {
    int quick;
    unsigned long seed;
    mrs_params params;           /**< the effective parameter set */
    /* Protocol used. */
    double fs, t_ramp_up, t_high, t_ramp_down, t_hold, t_stop, t_idle, hold_start;
    double sync_dip, sync_period; /**< synchronisation slow-downs [Hz], [s] */
    double ident_window;         /**< analysis window length [s] */
    double fig7_zoom[3];         /**< Fig. 7 zooms: (b) from [0] to [1], (c) from [2] to [1] [s] */
    mrs_reproduce_case cases[MRS_REPRO_NCASES];
    /* The linear undamped model of Table 2 (SPEC §9 last paragraph). */
    double natural_hz[9];
    int natural_ok;
    /* First resonance of the linearised force paths at 0.36 A (unloaded). */
    double lin_first_res_hz[2];
    mrs_reproduce_fit fit;
    mrs_reproduce_load load;
    mrs_reproduce_damper damper;
    char notes[MRS_REPRO_MAX_NOTES][MRS_REPRO_NOTE_SIZE];
    size_t n_notes;
    double time_total;           /**< wall time of mrs_reproduce_run [s] */
} mrs_reproduce_result;

/** Every number NaN, every flag 0, names and currents of the five cases. */
void mrs_reproduce_result_init(mrs_reproduce_result *res);

/** Append a note (printf-style); silently dropped beyond MRS_REPRO_MAX_NOTES. */
void mrs_reproduce_note(mrs_reproduce_result *res, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/**
 * Run the whole chain for parameter set @p p (validated; NULL: the paper's
 * defaults) with options @p o (NULL: defaults) into the folder @p dir (must
 * exist and be writable), filling @p res. A step that fails after the
 * simulations (fit, load study, damper, one case's identification) is recorded
 * in res->notes and the run goes on; failures that leave nothing to report
 * (a simulation, an unwritable folder) are returned. Errors name the case and
 * the step ("config2: identify: ..."); MRS_EINTERRUPTED when the progress
 * callback asked to stop.
 */
mrs_status mrs_reproduce_run(const mrs_params *p, const mrs_reproduce_options *o,
                             const char *dir, mrs_reproduce_result *res, mrs_error *err);

/**
 * Write DIR/report.md, DIR/report.html and DIR/summary.json from @p res: the
 * SPEC §9 table (quantity, paper, mrsusp, difference, note), the correlation
 * table per configuration, the figures (linked as PNG, with their SVG), the
 * per-case folders and the notes. Figures are linked only when their PNG
 * exists in @p dir. Every file atomically. @p command may be NULL.
 */
mrs_status mrs_reproduce_write_report(const mrs_reproduce_result *res, const char *dir,
                                      const char *command, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
