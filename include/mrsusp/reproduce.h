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
 *    8: mrs_damper_plot_loops and mrs_damper_plot_modulation, the figures of
 *    `mrsusp damper loops|modulation`) and, beyond the paper, config 2's
 *    identified paths in closed loop (control_study.h: path models, the
 *    passive sweep, Skyhook, groundhook, ADD, FxLMS, robustness); a step
 *    turned off in the options or failing is listed in the notes, never
 *    silently dropped;
 *  - the overlay figures: Fig. 7 (F_sa_fl, offset removed, whole experiment,
 *    50–52 s, 51.6–52 s), Fig. 10 (coherence), Fig. 11 (|H_r|, |H_l|).
 * mrs_reproduce_write_report() then writes DIR/report.md, DIR/report.html and
 * DIR/summary.json from the numbers the run found (an opaque
 * ::mrs_reproduce_result).
 *
 * Folder layout (every step can be opened on its own):
 *   DIR/constant/, DIR/config1/ .. DIR/config4/
 *       recording.mat (compressed MAT v5, all channels + metadata incl. the
 *       parameters as param.<key>), ident/ (frf.csv, summary.json, bode, coherence, psd)
 *       params.cfg, command.txt (with the single simulate/identify commands that
 *       repeat the step exactly)
 *   DIR/fit/, DIR/load_study/, DIR/control/   (the optional steps' own outputs)
 *   DIR/figures/   fig04_loops, fig07_force, fig08_modulation, fig10_coherence,
 *                  fig11_abs_h (.png .svg .csv .gp); Fig. 12 is DIR/fit/fit.png,
 *                  Figs. 13–14 DIR/load_study/magnitude.png, phase.png
 *
 * Determinism: case k (0 = constant, 1..4 = configurations) is simulated with
 * seed + k; every other random signal derives from seed. The same options give
 * the same numbers (the fit's parallel starts included; no time limits).
 *
 * Threads: the cases run one after the other; with OpenMP each recording is
 * written by a task beside the next case, and the fit runs its own parallel
 * starts.
 *
 * The reported values and their definitions (all computed from the results,
 * none tuned) are listed in the report itself, beside the paper's.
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

typedef struct mrs_reproduce_options {
    /** 0: the paper's protocol and lengths (10 kHz, 90 s runs, 48 s windows);
     *  1: a shortened chain (2 kHz, 30 s runs with every phase of the
     *  protocol, 20 s windows, a shorter fit) that shows every figure and
     *  number in under a minute; its numbers are indicative only. */
    int quick;
    unsigned long seed;    /**< base seed (1); case k uses seed + k */
    int render;            /**< 1 (default): run gnuplot for PNG/SVG */
    int keep_recordings;   /**< 1 (default): write each case's recording.mat */
    int compress_recordings; /**< 0 (default): those files plain MAT v5 (144 MB for a
                                  90 s run, written at disk speed, mapped when read);
                                  1: zlib-compressed (98 MB, but zlib's 25 MB/s made
                                  them half of a full run's time) */
    int fit;               /**< 1 (default): run the model fit */
    int load_study;        /**< 1 (default): run the load study */
    int damper;            /**< 1 (default): run the damper figures */
    int control;           /**< 1 (default): beyond the paper, config 2's paths in closed
                                loop (control_study.h; DIR/control/) */
    const char *command;   /**< command line recorded in the files (may be NULL) */
    /** Progress (core.h): fraction of the whole run and the step's name
     *  ("config2: simulate"); a non-zero answer stops the run
     *  (MRS_EINTERRUPTED). fn NULL: no reports. */
    mrs_progress progress;
} mrs_reproduce_options;

/** Fill @p o with the defaults above. */
void mrs_reproduce_options_default(mrs_reproduce_options *o);

/** What a run found (opaque): the input of mrs_reproduce_write_report(). */
typedef struct mrs_reproduce_result mrs_reproduce_result;

/**
 * Run the whole chain for parameter set @p p (validated; NULL: the paper's
 * defaults) with options @p o (NULL: defaults) into the folder @p dir (must
 * exist and be writable); *out gets the result (free it with
 * mrs_reproduce_result_free). A step that fails after the simulations (fit,
 * load study, damper, one case's identification) is recorded in the result's
 * notes and the run goes on; failures that leave nothing to report (a
 * simulation, an unwritable folder) are returned, *out then NULL. Errors name
 * the case and the step ("config2: identify: ..."); MRS_EINVAL (NULL @p out
 * or folder), MRS_EIO (no such folder, not writable), those of the
 * parameters' validation, MRS_ENOMEM, MRS_EINTERRUPTED when the progress
 * callback asked to stop.
 */
mrs_status mrs_reproduce_run(const mrs_params *p, const mrs_reproduce_options *o,
                             const char *dir, mrs_reproduce_result **out, mrs_error *err);

/**
 * Write DIR/report.md, DIR/report.html and DIR/summary.json from @p res: the
 * SPEC §9 table (quantity, paper, mrsusp, difference, note), the experiments
 * table, the figures (linked as PNG, with their SVG, only when their PNG
 * exists in @p dir) and the notes. Every file atomically. @p command may be
 * NULL. Errors: MRS_EINVAL (NULL result, empty folder), those of the atomic
 * writer (naming the file), MRS_ENOMEM.
 */
mrs_status mrs_reproduce_write_report(const mrs_reproduce_result *res, const char *dir,
                                      const char *command, mrs_error *err);

/** Wall time of the run [s] (NaN for NULL). */
double mrs_reproduce_result_time(const mrs_reproduce_result *res);
/** Number of notes (skipped steps, warnings) in the report (0 for NULL). */
size_t mrs_reproduce_result_note_count(const mrs_reproduce_result *res);
/** Free a result (NULL-safe). */
void mrs_reproduce_result_free(mrs_reproduce_result *res);

#ifdef __cplusplus
}
#endif
#endif
