/**
 * @file sweep.h
 * @brief Parameter studies and Monte Carlo runs (issue 13): a study file
 *        names the base settings, the kind of case, the varied keys (a grid
 *        and/or random draws) and the figures of merit; every case runs
 *        through the library into its own folder, on all cores (threads) or
 *        under MPI, resumably.
 *
 * **The study file** (libconfig syntax, like parameter files; every key is
 * optional except `kind` and `collect`):
 *
 *     kind = "identify";               # identify | load-study | control
 *     seed = 1;                        # the study seed (0 .. 2^31-1; default 1)
 *     params_file = "car.cfg";         # a parameter file under the base (relative
 *                                      # to the study file)
 *     params = { m_s = 320.0; };       # parameter keys of SPEC §3.9 (params.h)
 *     sim = { protocol = "hold"; t_hold = 20.0; };   # simulator keys (sim.h)
 *     ident = { window_length = 16.0; };             # pipeline keys (below)
 *     grid = {                         # the cartesian product of its keys
 *       params = { m_s = [300.0, 380.0, 460.0]; };
 *       sim = { current_mean = { from = 0.2; to = 0.5; step = 0.1; }; };
 *     };
 *     random = {                       # count draws, the same for every grid point
 *       count = 10; seed = 7;
 *       params = { c_us = { dist = "uniform"; min = 200.0; max = 400.0; }; };
 *     };
 *     replicates = 5;                  # each grid point × draw this many times
 *     collect = ["coherence.mean", "f1 = peaks.F_mr_fr[0].f_hz"];
 *
 * Groups of keys (the same names in the base, in `grid` and in `random`):
 *  - `params`: the keys of the parameter file (mrs_params_set: "m_s",
 *    "k_t" for all corners, "k_t_fr" for one, lists for group keys);
 *  - `sim`: the simulator configuration, by the names of the one table
 *    between ::mrs_sim_config and a recording's metadata
 *    (mrs_sim_meta_key_name(): protocol, f_hold, t_hold, current_mean, ...),
 *    except `seed`, which is each case's own (below);
 *  - `ident` (identify, load-study): the pipeline settings of
 *    ::mrs_ident_settings: inputs, output, fs_target, aa_cutoff, aa_order,
 *    aa_zero_phase, window_start ("auto" or s), window_length ("all" or s),
 *    spring_compensation, f0 (Hz, "exciter", "auto", "none"), band_halfwidth,
 *    keep_dc, maxlag, welch_window, nperseg, noverlap, nfft, detrend,
 *    cond_max, band_lo, band_hi, peak_prominence_db;
 *  - `load` (load-study): the ::mrs_load_study_options: mass (kg or a list),
 *    scale_inertia, experiment, band_lo, band_hi, resonance_lo,
 *    resonance_prominence_db, coherence_min, linear_hysteresis;
 *  - `control` (control): the controller and the loop: controller (a name of
 *    mrs_controller_lookup()), fs, i_min, i_max, ideal_states, v_body_hp_hz,
 *    v_sa_lp_hz, i_passive, c_sky, c_ground, harmonics, freq_source
 *    ("exciter", "track"), mu, leakage, F_max, taps, ref_gain, active,
 *    paths ("linear": IIR models fitted to the linearised base car at the
 *    controller rate; else a spath.json, paths "r" and "l"), design ("base":
 *    the controller's model is the base car, the plant the case's; "case":
 *    both the case's car), tau_driver, i_rear, eval_start, running_window;
 *  - `scenario` (control): kind ("hold", "sweep", "multitone", "random"),
 *    duration, sweep_f0, sweep_f1, tones, road_rms, road_band.
 * Other top-level keys: `case_figures` (true: each case also writes its
 * figures; default false), `keep_recording` (true: identify and control
 * cases keep their recording, recording.mat; default false), `common_seeds`
 * (below).
 *
 * A grid value is a list `[a, b, c]` (numbers or strings; a list of lists
 * `([1, 2], [1, 2, 3])` for a list key), or a range `{ from; to; step }`
 * (to included when it is within 1e-9 steps) or `{ from; to; count;
 * log = false }` (count points, evenly or log-evenly spaced). A random key is
 * `{ dist = "uniform"; min; max }`, `"loguniform"` (0 < min < max),
 * `"normal"` (mean, std, optional min, max: redrawn until inside), `"lognormal"`
 * (median, sigma of the logarithm, optional min, max) or `"choice"` (values:
 * a list, each equally likely). Draws come from GSL's mt19937, one stream
 * per random key seeded from the random seed (default: the study seed) and
 * the key's place in the file, so they do not depend on how the cases run.
 *
 * Cases: the grid points (first key slowest) × the draws × the replicates,
 * numbered 0 .. N−1; case n is `DIR/cases/<id>/` with id the number
 * zero-padded to max(4, digits of N−1). Its seed (every random signal of its
 * simulation, mrs_sim_config.seed) is mrs_sweep_case_seed(study seed, k) with
 * k = n, or with `common_seeds = true` k = draw·replicates + replicate, so
 * that the grid points share their current realisations (the load study's
 * way: the difference is then the varied key, not the noise).
 *
 * Figures of merit: any number of the case's summary.json by key path
 * (`a.b[0].c`; booleans are 0/1, null or a missing key an empty cell), named
 * as written or by `NAME = PATH`. Each kind declares the paths its
 * summary.json holds (mrs_sweep_kind_outputs()); a path no case produces is
 * refused with the study file's line before any case runs, as are an
 * unknown key, an empty range, and settings a case would refuse.
 *
 * **The result folder** DIR (new, empty, or one a sweep wrote: it holds
 * study.cfg): study.cfg (the study file as given), command.txt,
 * cases/<id>/ (the kind's normal outputs, params.cfg, case.cfg: the case's
 * every setting, run.json: its wall time and worker), results.csv (id, seed,
 * the varied values, the figures of merit, status ok | failed | pending,
 * error; numbers with the fewest digits that read back exactly: the same
 * bytes however many processes ran, in whatever order), times.csv (id,
 * wall time, worker: what differs between runs), summary.json (counts,
 * statistics of each figure of merit, failures, timing), figures/ (each
 * figure of merit against each varied key; the |H| and arg H band) and,
 * for identify studies whose cases differ only in their seeds (per grid
 * point when the study has replicates and no random keys), frf_band.csv
 * (per frequency the mean and the 5–95 % band of |H| and arg H over the
 * cases; frf_band_g<k>.csv per grid point k).
 *
 * Resuming: a case folder exists only when the case is complete (io.h
 * mrs_output_dir), so a complete case is not run again when its case.cfg is
 * the one this study makes; a folder of another study is refused
 * (MRS_EEXIST naming the case), or run again with @c replace. A failed case
 * leaves no folder: it is recorded with its error and run again next time.
 */
#ifndef MRSUSP_SWEEP_H
#define MRSUSP_SWEEP_H

#include <stddef.h>

#include "mrsusp/core.h"
#include "mrsusp/io.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** A loaded study: its settings and its cases. Opaque. */
typedef struct mrs_sweep mrs_sweep;

/**
 * Read, check and expand the study file @p path. Every case's settings are
 * built and checked here (the library's validate functions), so nothing
 * runs for a study with a fault. Errors name the file and line and the key:
 * a syntax error (MRS_EFORMAT), an unknown key or group (MRS_ENOTFOUND), a
 * wrong type, an empty or bad range, a bad distribution, a figure of merit
 * the kind does not produce, a setting a case refuses (MRS_EINVAL, naming
 * the case), more than 1e6 cases (MRS_ERANGE). NULL on error.
 */
mrs_sweep *mrs_sweep_load(const char *path, mrs_error *err);
/** NULL-safe. */
void mrs_sweep_destroy(mrs_sweep *s);

/** The kind's name ("identify", "load-study", "control"). */
const char *mrs_sweep_kind(const mrs_sweep *s);
size_t mrs_sweep_case_count(const mrs_sweep *s);
/** Case @p i's id ("0007"); NULL out of range. */
const char *mrs_sweep_case_id(const mrs_sweep *s, size_t i);
/** Case @p i's seed. */
unsigned long mrs_sweep_case_seed_of(const mrs_sweep *s, size_t i);
/** The varied keys (results.csv's columns after id and seed). */
size_t mrs_sweep_varied_count(const mrs_sweep *s);
const char *mrs_sweep_varied_name(const mrs_sweep *s, size_t k);
/** Case @p i's value of varied key @p k as results.csv writes it. */
const char *mrs_sweep_case_value(const mrs_sweep *s, size_t i, size_t k);
/** The figures of merit (their column names). */
size_t mrs_sweep_merit_count(const mrs_sweep *s);
const char *mrs_sweep_merit_name(const mrs_sweep *s, size_t k);

/**
 * The seed of a case: with z = study_seed + 0x9E3779B97F4A7C15·(k + 1)
 * (mod 2^64) and SplitMix64's finaliser
 *   z ^= z >> 30; z *= 0xBF58476D1CE4E5B9; z ^= z >> 27;
 *   z *= 0x94D049BB133111EB; z ^= z >> 31,
 * the seed is z >> 33 (0 .. 2^31 − 1, the range of `--seed`). It depends on
 * the study seed and k only (see the file comment for k).
 */
unsigned long mrs_sweep_case_seed(unsigned long study_seed, size_t k);

/** Number of case kinds and their names, for listings. */
size_t mrs_sweep_kind_count(void);
const char *mrs_sweep_kind_name(size_t i);
/**
 * The key paths of the numbers a kind's summary.json holds, one pattern per
 * entry: `[#]` stands for any index, `{input}` for an input channel of the
 * pipeline, `*` for any name. NULL-terminated; NULL for an unknown kind.
 */
const char *const *mrs_sweep_kind_outputs(const char *kind);

/* ------------------------------------------------------------------------ */
/* Running.                                                                 */

/** What became of a case. */
typedef enum mrs_sweep_status {
    MRS_SWEEP_PENDING = 0, /**< not run (yet): interrupted, or gathering only */
    MRS_SWEEP_OK,          /**< complete: its folder is in place */
    MRS_SWEEP_FAILED       /**< failed with an error (no folder) */
} mrs_sweep_status;

/** A case's outcome, as results.csv and times.csv record it. */
typedef struct mrs_sweep_outcome {
    mrs_sweep_status status;
    mrs_status code;               /**< the library's status of a failed case */
    char message[MRS_ERROR_MSG_SIZE]; /**< its error, paths relative to DIR */
    double time_s;                 /**< wall time of the run [s]; NaN if unknown */
    char worker[64];               /**< "host:pid/thread" that ran it; "" if unknown */
    int resumed;                   /**< 1: complete from an earlier run */
} mrs_sweep_outcome;

typedef struct mrs_sweep_options {
    /** Worker threads of this process, 1..1024; 0 (default): the CPUs this
     *  process may run on (mrs_sweep_usable_cpus(); local), 1 (each MPI rank). */
    unsigned jobs;
    /** 1: run no case, gather what DIR holds (the others are pending). */
    int gather_only;
    /** 1: run again the cases whose folder another study made (else refused). */
    int replace;
    /** 1: MPI mode (after mrs_sweep_mpi_begin()); 0 (default): local. */
    int mpi;
    /** Polled by the calling thread about every 50 ms (NULL: never); non-zero
     *  stops: no new case starts, running cases stop at their next progress
     *  report and leave nothing, and the call returns MRS_EINTERRUPTED. */
    int (*cancel)(void *user);
    void *cancel_user;
    /** Reports from the calling thread about every 50 ms: the fraction of
     *  the cases finished (stage "sweep", done/total the cases). A non-zero
     *  answer stops as @c cancel does. */
    mrs_progress progress;
    /** figures: the study's figures (data and scripts; never drawn here: the
     *  caller draws DIR/figures, e.g. mrs_plot_render_dir()); render: case
     *  figures are drawn in the workers (case_figures); command: recorded in
     *  command.txt. */
    mrs_output_options output;
} mrs_sweep_options;

void mrs_sweep_options_default(mrs_sweep_options *o);

/** The CPUs this process may run on: its affinity mask (taskset, cgroups, an
 *  MPI launcher's binding), else the online CPUs. */
unsigned mrs_sweep_usable_cpus(void);

/** What a run did. */
typedef struct mrs_sweep_report {
    int is_root;          /**< 1: this process wrote the results (always, locally; rank 0
                               under MPI) */
    size_t cases;         /**< in the study */
    size_t resumed;       /**< complete from an earlier run, not run again */
    size_t ran;           /**< run now (finished: ok or failed) */
    size_t ok, failed, pending;
    unsigned workers;     /**< worker threads over all processes */
    unsigned processes;   /**< 1, or the MPI ranks */
    double elapsed_s;     /**< wall time of the call [s] */
    double run_s;         /**< of which running the cases: from the first case handed out
                               to the last outcome [s] */
    double results_s;     /**< of which gathering and writing the results [s] */
    size_t band_groups;   /**< FRF bands written (frf_band*.csv) */
} mrs_sweep_report;

/**
 * Run study @p s into folder @p dir: check the folder (new, empty, or one a
 * sweep wrote; a sweep already running on it is refused), remove the
 * temporary folders of killed runs, run every case not complete yet
 * (dynamically: the next case goes to the next idle worker), then write
 * results.csv, times.csv, summary.json, the FRF band and the study's
 * figures (their data and scripts in DIR/figures). A failing case is an
 * outcome, not an error. Returns MRS_OK when the results are written
 * (whatever the cases did); MRS_EINTERRUPTED after a stop (results.csv and
 * summary.json are then written with the cases not finished pending, no
 * figures); the folder's and the writers' errors. Under MPI every rank calls
 * it; rank 0 hands out the cases and writes the results (@p rep->is_root).
 * @p outcomes (may be NULL) receives mrs_sweep_case_count() entries (rank 0).
 */
mrs_status mrs_sweep_execute(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                             mrs_sweep_outcome *outcomes, mrs_sweep_report *rep,
                             mrs_error *err);

/**
 * Run case @p i alone into `dir/cases/<id>/` (which must not hold a complete
 * case; `dir/cases` must exist): the serial loop, for tests and benchmarks.
 * @p progress may stop it (MRS_EINTERRUPTED, nothing left). Returns the
 * case's status; @p out gets the outcome.
 */
mrs_status mrs_sweep_run_case(const mrs_sweep *s, size_t i, const char *dir,
                              const mrs_output_options *oo, const mrs_progress *progress,
                              mrs_sweep_outcome *out);

/* ------------------------------------------------------------------------ */
/* MPI (optional in the build).                                             */

/** 1 when this build has the MPI mode. */
int mrs_sweep_mpi_available(void);
/** 1 when the process was started by an MPI launcher (mpirun, mpiexec,
 *  srun): OMPI_COMM_WORLD_SIZE, PMIX_RANK, PMI_RANK or PMI_SIZE is set. */
int mrs_sweep_mpi_launched(void);
/** MPI_Init_thread (funneled: only the calling thread talks to MPI) with
 *  errors returned instead of aborting; @p rank and @p size of
 *  MPI_COMM_WORLD. MRS_EUNSUPPORTED without MPI in the build. */
mrs_status mrs_sweep_mpi_begin(int *rank, int *size, mrs_error *err);
/** MPI_Finalize after mrs_sweep_mpi_begin() (no-op otherwise). */
void mrs_sweep_mpi_end(void);

#ifdef __cplusplus
}
#endif
#endif
