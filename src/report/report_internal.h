/* The numbers a reproduction run found (reproduce.c fills them, the report
 * writer reproduce_report.c reads them): private to the report module;
 * tests/test_reproduce.c includes this header to write reports from made-up
 * numbers. NaN wherever a value was not found or not computed. */
#ifndef MRSUSP_REPORT_INTERNAL_H
#define MRSUSP_REPORT_INTERNAL_H

#include <stddef.h>
#include <stdio.h>

#include "mrsusp/io.h"
#include "mrsusp/params.h"
#include "mrsusp/reproduce.h"

/** Experiments: index 0 the constant-current case, 1..4 the configurations. */
enum { REPRO_CONSTANT = 0, REPRO_NCASES = 5 };

/** Largest number of notes (skipped steps, warnings) kept in a result. */
#define REPRO_MAX_NOTES 32
/** Size of one note, including the terminating NUL. */
#define REPRO_NOTE_SIZE 320
/** Coherence dips kept per case. */
#define REPRO_MAX_DIPS 8

/** One simulated experiment and what the pipeline found in it. Index b:
 *  0 right (fr), 1 left (fl). */
typedef struct repro_case {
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
     *  allowed (they are listed in dips). */
    double coherence_from_dips_hz;
    size_t n_dips;              /**< intervals in [1, 25] Hz with γ² < 0.9 */
    double dips[REPRO_MAX_DIPS][2]; /**< the first REPRO_MAX_DIPS: first and last usable bin [Hz] */
    size_t n_dip_values;        /**< 2 × the dips kept (the numbers in dips) */
    /* |H_b| in [1, 25] Hz, usable bins. */
    double peak_abs_h[2];       /**< max |H_b| [m s^-2 N^-1] */
    double peak_abs_h_hz[2];    /**< where [Hz] */
    double first_resonance_hz[2];  /**< lowest pipeline peak (prominence >= 3 dB) in [1, 4) Hz */
    /* The next three on log|H_b| smoothed by a ±0.3 Hz moving average over the
     * usable bins (the raw estimate has single-bin spikes and notches where the
     * coherence dips): the highest (lowest) of the smoothed curve's extrema in
     * the band (mrs_find_extrema), NaN when the band's edge is higher (lower). */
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
} repro_case;

/** The model fit on configuration 2 (SPEC §6, Fig. 12). */
typedef struct repro_fit {
    int ran;                     /**< 1: the fit ran and succeeded */
    double error_before, error_after; /**< the fit's own error measure */
    size_t n_fitted;
    char keys[24][32];           /**< fitted parameter keys */
    double values[24];           /**< fitted values */
    double start[24];            /**< start values (Table 2 put off, see the report) */
    double truth[24];            /**< the values config 2 was simulated with */
    size_t evaluations;          /**< objective evaluations */
    /* The time-domain replay of config 2 (replay.h, issue 14): NRMSE of
     * a_sf, F_sa_fr, F_sa_fl, z_sa_fr, z_sa_fl with the start and the fitted
     * model (NaN: not run). */
    int replay_ran;
    double replay_nrmse_start[5], replay_nrmse_fitted[5];
    double time;                 /**< wall time [s] */
} repro_fit;

/** The channels of repro_fit's replay figures, in order. */
extern const char *const REPRO_REPLAY_CHANNELS[5];

/** The load study (SPEC §7, Figs. 13–14). Index b: right, left. */
typedef struct repro_load {
    int ran;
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
} repro_load;

/** The damper figures (SPEC §8, Figs. 4 and 8). */
typedef struct repro_damper {
    int ran_loops, ran_modulation;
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
} repro_damper;

/** Beyond the paper: the identified paths of config 2 in closed loop
 *  (control_study.h, issue 10). */
#define REPRO_CONTROL_MAX 16
#define REPRO_VERDICT_MAX 8
typedef struct repro_control {
    int ran;
    size_t n;                                /**< controllers run */
    char name[REPRO_CONTROL_MAX][32];
    double m_s[REPRO_CONTROL_MAX];           /**< body mass of the plant [kg] */
    double rms_wk[REPRO_CONTROL_MAX], rms[REPRO_CONTROL_MAX], harmonic[REPRO_CONTROL_MAX];
    double vs_passive_db[REPRO_CONTROL_MAX]; /**< Wk RMS against 0 A on the same plant */
    double i_mean[REPRO_CONTROL_MAX];        /**< mean front-right current [A] */
    int converged[REPRO_CONTROL_MAX];
    size_t n_verdict;
    char verdict[REPRO_VERDICT_MAX][256];
    double duration;                         /**< of each closed-loop run [s] */
    double time;
} repro_control;

/** Everything the run found; plain data (no pointers to free). */
struct mrs_reproduce_result {
    int quick;
    unsigned long seed;
    mrs_params params;           /**< the effective parameter set */
    /* Protocol used. */
    double fs, t_ramp_up, t_high, t_ramp_down, t_hold, t_stop, t_idle, hold_start;
    double sync_dip, sync_period; /**< synchronisation slow-downs [Hz], [s] */
    double ident_window;         /**< analysis window length [s] */
    double fig7_zoom[3];         /**< Fig. 7 zooms: (b) from [0] to [1], (c) from [2] to [1] [s] */
    repro_case cases[REPRO_NCASES];
    /* The linear undamped model of Table 2 (SPEC §9 last paragraph). */
    double natural_hz[9];
    int natural_ok;
    /* First resonance of the linearised force paths at 0.36 A (unloaded). */
    double lin_first_res_hz[2];
    repro_fit fit;
    repro_load load;
    repro_damper damper;
    repro_control control;
    char notes[REPRO_MAX_NOTES][REPRO_NOTE_SIZE];
    size_t n_notes;
    double time_total;           /**< wall time of mrs_reproduce_run [s] */
};

/* The "Beyond the paper" section of report.md, report.html, summary.json
 * (reproduce_control.c). */
void repro_control_md(FILE *f, const mrs_reproduce_result *res, const char *dir);
void repro_control_html(FILE *f, const mrs_reproduce_result *res, const char *dir);
void repro_control_json(mrs_json_builder *b, struct cJSON *root, const mrs_reproduce_result *res);

/** Every number NaN, every flag 0, names and currents of the five cases. */
void repro_result_init(mrs_reproduce_result *res);

/** Append a note (printf-style); silently dropped beyond REPRO_MAX_NOTES. */
void repro_note(mrs_reproduce_result *res, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

#endif
