/* Private to the sweep module: values, key groups, the case-kind table,
 * the study, and the pieces the executors share. */
#ifndef MRSUSP_SWEEP_INTERNAL_H
#define MRSUSP_SWEEP_INTERNAL_H

#include <stddef.h>
#include <stdio.h>

#include "mrsusp/control.h"
#include "mrsusp/ident.h"
#include "mrsusp/load_study.h"
#include "mrsusp/params.h"
#include "mrsusp/sim.h"
#include "mrsusp/status.h"
#include "mrsusp/sweep.h"

struct cJSON;

/* ---- values --------------------------------------------------------------- */

typedef enum sw_vtype { SW_NUM = 1, SW_STR = 2, SW_LIST = 3, SW_NAMES = 4 } sw_vtype;

/* A value a key takes: a number, a text, a list of numbers or of names. */
typedef struct sw_value {
    sw_vtype type;
    double x;
    char *s;      /* SW_STR; SW_NAMES: the names joined by ',' (owned) */
    double *v;    /* SW_LIST (owned) */
    size_t n;     /* SW_LIST: numbers; SW_NAMES: names */
    char **names; /* SW_NAMES (owned) */
} sw_value;

void sw_value_free(sw_value *v);
mrs_status sw_value_copy(sw_value *dst, const sw_value *src, mrs_error *err);
/* As results.csv and case.cfg write it: numbers with the fewest digits that
 * read back exactly; lists as "[a, b]"; texts as they are. */
void sw_value_format(const sw_value *v, char *buf, size_t cap);
/* Shortest of %.1g .. %.17g that reads back to @p x ("nan", "inf" as such). */
void sw_format_number(double x, char *buf, size_t cap);

/* SplitMix64's finaliser (mrs_sweep_case_seed). */
unsigned long long sw_mix64(unsigned long long z);

/* ---- key groups ---------------------------------------------------------------- */

typedef enum sw_group {
    SW_PARAMS = 0,
    SW_SIM,
    SW_IDENT,
    SW_LOAD,
    SW_CONTROL,
    SW_SCENARIO,
    SW_NGROUPS
} sw_group;

const char *sw_group_name(sw_group g);
/* The group called @p name, or -1. */
int sw_group_lookup(const char *name);

/* Everything one case runs with (heap: the controller config holds path
 * models). Strings point into the study. */
typedef struct sw_inputs {
    mrs_params params;
    mrs_sim_config sim;         /* identify */
    mrs_ident_settings ident;   /* identify */
    mrs_load_study_options load;/* load-study (its own sim and ident) */
    mrs_controller_config control;
    mrs_control_scenario scenario; /* control (its own sim) */
    mrs_control_loop_options loop;
    const mrs_controller_type *controller;
    const char *paths;          /* control: "linear" or a spath.json */
    int design_case;            /* control: 1 = the controller's model is the case's car */
    unsigned long seed;
} sw_inputs;

typedef struct sw_kind sw_kind;

/* Whether @p key is a key of group @p g for kind @p k and @p v's type fits
 * it: MRS_ENOTFOUND naming an unknown key with the group's keys, MRS_EINVAL
 * for a wrong type. */
mrs_status sw_key_check(const sw_kind *k, sw_group g, const char *key, const sw_value *v,
                        mrs_error *err);
/* Set @p key of group @p g to @p v in @p in. Errors name the key. */
mrs_status sw_key_apply(const sw_kind *k, sw_inputs *in, sw_group g, const char *key,
                        const sw_value *v, mrs_error *err);
/* Write every setting of @p in (the groups of @p k) as libconfig text. */
mrs_status sw_inputs_write(const sw_kind *k, const sw_inputs *in, FILE *f, mrs_error *err);

/* ---- kinds ------------------------------------------------------------------------ */

struct sw_kind {
    const char *name;     /* "identify" */
    unsigned groups;      /* 1u << sw_group accepted */
    const char *const *outputs; /* declared numeric paths of summary.json */
    int has_frf;          /* the cases write frf.csv (the seed band) */
    int has_recording;    /* keep_recording applies */
    void (*defaults)(sw_inputs *in);
    mrs_sim_config *(*sim_of)(sw_inputs *in);
    mrs_ident_settings *(*ident_of)(sw_inputs *in);
    /* Check a case's settings (the library's validate functions). */
    mrs_status (*check)(const sw_inputs *in, mrs_error *err);
    /* Compute the case and write its outputs into the existing folder @p dir. */
    mrs_status (*run)(const sw_inputs *in, const char *dir, const mrs_output_options *oo,
                      int keep_recording, const mrs_progress *progress, mrs_error *err);
};

const sw_kind *sw_kind_lookup(const char *name);

/* ---- key paths into summary.json ------------------------------------------------- */

/* Whether @p path matches one of @p patterns ({input} one of @p inputs). */
int sw_path_declared(const char *path, const char *const *patterns, const char *const *inputs,
                     size_t n_inputs);
/* A syntax check of a key path; MRS_EINVAL naming the fault. */
mrs_status sw_path_check(const char *path, mrs_error *err);
/* The number at @p path in @p root: 0 and *x set (bool 0/1, a numeric
 * string read, null NaN); -1 when missing or not a number. */
int sw_path_lookup(const struct cJSON *root, const char *path, double *x);

/* ---- the study ------------------------------------------------------------------- */

typedef struct sw_setting {
    sw_group group;
    char *key;
    sw_value value;
    int line;
} sw_setting;

/* A varied key: a grid axis or a random key. */
typedef struct sw_axis {
    sw_group group;
    char *key;
    char *column;     /* results.csv's name */
    int line;
    int random;       /* 0: grid axis; 1: one value per draw */
    size_t n;
    sw_value *values;
    char **texts;     /* [n]: the values as results.csv writes them */
} sw_axis;

typedef struct sw_merit {
    char *name;
    char *path;
    int line;
} sw_merit;

struct mrs_sweep {
    char *path;        /* the study file */
    char *base_dir;    /* its folder (relative files) */
    char *text;        /* its bytes (study.cfg) */
    size_t text_len;
    const sw_kind *kind;
    unsigned long seed;
    unsigned long random_seed;
    int common_seeds;
    int case_figures;
    int keep_recording;
    size_t replicates, draws;
    sw_setting *base;
    size_t n_base;
    sw_axis *axes;     /* grid axes first (file order), then random keys */
    size_t n_axes, n_grid;
    size_t grid_points;
    sw_merit *merits;
    size_t n_merits;
    size_t n_cases;
    unsigned id_width;
    char **ids;        /* [n_cases] */
    int window_given;  /* the study sets the pipeline's window itself */
    sw_inputs *base_in;/* the defaults and the base, once checked (NULL before) */
};

/* The grid point, draw and replicate of case @p i. */
void sw_case_coords(const mrs_sweep *s, size_t i, size_t *grid_point, size_t *draw,
                    size_t *replicate);
/* The index into axis @p a's values of case @p i. */
size_t sw_case_axis_index(const mrs_sweep *s, size_t i, size_t a);
/* Case @p i's inputs, built from the defaults, the base and its values
 * (@p i = SW_BASE: the base alone). *out is allocated (mrs_free). Errors
 * name the study file's line. */
#define SW_BASE ((size_t)-1)
mrs_status sw_case_inputs(const mrs_sweep *s, size_t i, sw_inputs **out, mrs_error *err);
/* The case.cfg text of case @p i (malloc'd, NUL-terminated). */
mrs_status sw_case_text(const mrs_sweep *s, size_t i, char **text, size_t *len,
                        mrs_error *err);

/* ---- folders and results ------------------------------------------------------- */

/* 1: DIR/cases/<id> exists as a folder. */
int sw_case_present(const char *dir, const char *id);
/* Compare DIR/cases/<id>/case.cfg with @p text: 0 same; 1 different (a
 * short description of the first difference in @p why); -1 unreadable. */
int sw_case_matches(const char *dir, const char *id, const char *text, char *why, size_t cap);
/* Remove a folder tree (no symbolic links followed); 0 or -1. */
int sw_remove_tree(const char *path);
/* Non-zero when @p s ends with @p end. */
int sw_ends_with(const char *s, const char *end);
/* Replace every occurrence of @p from in @p msg by @p to (in place, cut to cap). */
void sw_replace_all(char *msg, size_t cap, const char *from, const char *to);

/* Read the outcome of a complete case from its folder (run.json). */
void sw_read_run_info(const char *dir, const char *id, mrs_sweep_outcome *o);

/* results.csv, times.csv, summary.json, the band and the figures. */
mrs_status sw_write_results(const mrs_sweep *s, const char *dir, const mrs_sweep_outcome *out,
                            const mrs_sweep_options *o, const mrs_sweep_report *rep,
                            int finished, size_t *band_groups, mrs_error *err);

/* ---- the worker pool both executors use ---------------------------------------- */

typedef struct sw_pool sw_pool;

/* @p jobs threads running cases of @p s into @p dir. */
sw_pool *sw_pool_create(const mrs_sweep *s, const char *dir, const mrs_output_options *oo,
                        unsigned jobs, mrs_error *err);
/* Stop taking cases; running ones stop at their next progress report. */
void sw_pool_stop(sw_pool *p);
/* Join and free. NULL-safe. */
void sw_pool_destroy(sw_pool *p);
/* Idle threads that have no case queued. */
unsigned sw_pool_idle(sw_pool *p);
/* Queue case @p i. */
void sw_pool_submit(sw_pool *p, size_t i);
/* A finished case: 1 and its index and outcome, or 0 after waiting up to
 * @p timeout_s for one. */
int sw_pool_next_done(sw_pool *p, double timeout_s, size_t *i, mrs_sweep_outcome *o);
/* Cases queued or running. */
unsigned sw_pool_busy(sw_pool *p);

/* The MPI main loop (sweep_mpi.c); MRS_EUNSUPPORTED without MPI. Rank 0
 * hands out the cases of @p todo and fills their outcomes and
 * rep->workers; the other ranks run what they get. */
mrs_status sw_mpi_dispatch(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                           sw_pool *pool, const size_t *todo, size_t n_todo,
                           mrs_sweep_outcome *out, mrs_sweep_report *rep, mrs_error *err);
/* Under MPI: broadcast rank 0's status (and message) after its preparation. */
mrs_status sw_mpi_share_status(mrs_status st, mrs_error *err);
int sw_mpi_rank(void);
int sw_mpi_size(void);

/* The worker's name "host:pid/thread" into @p buf. */
void sw_worker_name(unsigned thread, char *buf, size_t cap);

#endif
