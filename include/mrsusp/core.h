/**
 * @file core.h
 * @brief What every module shares: π, the corner and exciter names, the
 *        monotonic clock and the progress callback.
 *
 * One place for each, so that a corner is spelled "fr" in one table and a
 * progress callback has one shape from the simulator up to `reproduce`.
 */
#ifndef MRSUSP_CORE_H
#define MRSUSP_CORE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** π (M_PI is not part of strict C11). */
#define MRS_PI 3.14159265358979323846264338327950288
/** Degrees per radian. */
#define MRS_DEG_PER_RAD (180.0 / MRS_PI)

/** Corners in the order of SPEC §2: fr, fl, rr, rl (arrays, files, columns). */
enum { MRS_FR = 0, MRS_FL = 1, MRS_RR = 2, MRS_RL = 3, MRS_CORNERS = 4 };
/** Axles f, r and exciters (front sides) r, l. */
enum { MRS_FRONT = 0, MRS_REAR = 1 };
enum { MRS_RIGHT = 0, MRS_LEFT = 1 };

/** "fr", "fl", "rr", "rl" for 0..3; "?" otherwise. */
const char *mrs_corner_name(size_t corner);
/** Exciter (front side) names "r", "l" for 0, 1; "?" otherwise. */
const char *mrs_side_name(size_t side);
/** Corner index of "fr".."rl", or -1. */
int mrs_corner_index(const char *name);

/** Seconds of CLOCK_MONOTONIC (for wall times reported in results). */
double mrs_clock_seconds(void);
/** Non-zero when x[0..n) are all finite: one branch-free pass at memory
 *  speed (x·0 is 0 for finite x, NaN otherwise); callers search for the
 *  culprit only when it says no. */
int mrs_all_finite(const double *x, size_t n);

/** Run a(arg_a) on the calling thread and b(arg_b) on a second one, and
 *  return when both are done; when no thread can be made (or after
 *  mrs_set_single_thread(1)) b runs here after a: the same results, since
 *  a and b must share nothing they write. No thread outlives the call. */
void mrs_run2(void (*a)(void *), void *arg_a, void (*b)(void *), void *arg_b);
/** on != 0: the library's two-part work (identify's stages, the readers and
 *  writers, the control study's runs) stays on the calling thread, with
 *  results equal to the bit;
 *  for programs that must not start threads, and for tests. Process-wide,
 *  thread-safe; the CSV reader's split is mrs_io_options.csv_threads. */
void mrs_set_single_thread(int on);

/* ------------------------------------------------------------------------ */
/* Progress.                                                                */

/** What a long call reports about itself. */
typedef struct mrs_progress_info {
    double fraction;   /**< of the whole call, in [0, 1], non-decreasing */
    const char *stage; /**< what runs now ("simulate", "config2: identify", "fit: local"),
                            never NULL */
    size_t done;       /**< the stage's own counter (e.g. fit evaluations), 0 if none */
    size_t total;      /**< its end (e.g. the evaluation budget), 0 if none */
    double value;      /**< the stage's figure of merit so far (e.g. the best fit
                            error), NaN if none */
    double reference;  /**< a value to compare it with (e.g. the error at the start
                            point), NaN if none */
} mrs_progress_info;

/**
 * The one progress callback type of the library. Called from one thread at a
 * time, about every 1 % of a call. Return 0 to go on, non-zero to stop: the
 * call then returns MRS_EINTERRUPTED.
 */
typedef int (*mrs_progress_fn)(const mrs_progress_info *info, void *user);

/** A callback and its user pointer. fn NULL: no reports. */
typedef struct mrs_progress {
    mrs_progress_fn fn;
    void *user;
} mrs_progress;

/**
 * Report @p fraction of @p stage to @p p (NULL or without fn: nothing).
 * Returns the callback's answer (non-zero: stop).
 */
int mrs_progress_report(const mrs_progress *p, double fraction, const char *stage);
/** The same with every field given. */
int mrs_progress_report_info(const mrs_progress *p, const mrs_progress_info *info);

/**
 * A part of a longer call: reports made through @p child->progress are passed
 * to @p parent with fraction base + span·fraction and, when @p stage is not
 * NULL, that stage name (else the child's). Fill it with mrs_progress_part()
 * and give &child->progress to the callee; nothing is allocated.
 */
typedef struct mrs_progress_part {
    mrs_progress progress;        /**< give this to the callee */
    const mrs_progress *parent;   /**< may be NULL */
    double base, span;
    const char *stage;
} mrs_progress_part;

/** Set up @p part (see ::mrs_progress_part) and return &part->progress. */
const mrs_progress *mrs_progress_part_init(mrs_progress_part *part, const mrs_progress *parent,
                                           double base, double span, const char *stage);

#ifdef __cplusplus
}
#endif
#endif
