/* The keys of a study file's groups: parameters (params.h's own keys), the
 * simulator (sim.h's one table between the configuration and its names,
 * through mrs_sim_config_from_meta), and tables of the pipeline, load-study
 * and control settings. One table per group serves the check, the setting
 * and case.cfg. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/recording.h"
#include "sweep_internal.h"

static const char *const GROUP_NAMES[SW_NGROUPS] = {"params", "sim",     "ident",
                                                     "load",   "control", "scenario"};

const char *sw_group_name(sw_group g) { return (unsigned)g < SW_NGROUPS ? GROUP_NAMES[g] : "?"; }

int sw_group_lookup(const char *name)
{
    for (int g = 0; g < SW_NGROUPS; g++)
        if (strcmp(name, GROUP_NAMES[g]) == 0)
            return g;
    return -1;
}

/* ---- field tables ---------------------------------------------------------- */

typedef enum ftype {
    F_DOUBLE, /* double; words give numbers ("auto" = -1) */
    F_UINT,   /* unsigned */
    F_SIZE,   /* size_t */
    F_LONG,   /* long */
    F_BOOL,   /* int 0/1 */
    F_ENUM,   /* int: one of words */
    F_STRING, /* const char * (points into the study) */
    F_NAMES,  /* const char *[max] at off, size_t count at off2: "a,b" */
    F_LIST,   /* double[max] at off, size_t count at off2 */
    F_ULIST,  /* unsigned[max] at off, size_t count at off2 */
    F_PAIR,   /* double[2] at off: a list of two */
    F_CALL    /* set()/print() */
} ftype;

/* Which struct of sw_inputs a field lives in. */
typedef enum fbase { B_IDENT, B_LOAD, B_CONTROL, B_LOOP, B_SCENARIO, B_INPUTS } fbase;

typedef struct fword {
    const char *word;
    double value;
} fword;

typedef struct field {
    const char *name;
    ftype type;
    fbase base;
    size_t off, off2, max;
    const fword *words;
    mrs_status (*set)(void *base, const sw_value *v, mrs_error *err); /* F_CALL */
    void (*print)(const void *base, char *buf, size_t cap);           /* F_CALL */
} field;

/* ---- special fields ---- */

static mrs_status set_f0(void *base, const sw_value *v, mrs_error *err);
static mrs_status set_controller(void *base, const sw_value *v, mrs_error *err);
static mrs_status set_paths(void *base, const sw_value *v, mrs_error *err);
static mrs_status set_design(void *base, const sw_value *v, mrs_error *err);
static void print_f0(const void *base, char *buf, size_t cap);
static void print_controller(const void *base, char *buf, size_t cap);
static void print_paths(const void *base, char *buf, size_t cap);
static void print_design(const void *base, char *buf, size_t cap);

static const fword W_AUTO[] = {{"auto", -1.0}, {NULL, 0}};
static const fword W_ALL[] = {{"all", 0.0}, {NULL, 0}};
static const fword W_EVERY_LAG[] = {{"all", -1.0}, {NULL, 0}};
static const fword W_WINDOW[] = {{"hamming", MRS_WINDOW_HAMMING},
                                 {"hann", MRS_WINDOW_HANN},
                                 {"hann-periodic", MRS_WINDOW_HANN_PERIODIC},
                                 {"rectangular", MRS_WINDOW_RECTANGULAR},
                                 {NULL, 0}};
static const fword W_HYST[] = {{"off", MRS_LIN_HYST_OFF}, {"preyield", MRS_LIN_HYST_PREYIELD},
                               {NULL, 0}};
static const fword W_FREQ[] = {{"exciter", MRS_FXLMS_FREQ_EXCITER},
                               {"track", MRS_FXLMS_FREQ_TRACK}, {NULL, 0}};
static const fword W_SCEN[] = {{"hold", MRS_SCENARIO_HOLD},
                               {"sweep", MRS_SCENARIO_SWEEP},
                               {"multitone", MRS_SCENARIO_MULTITONE},
                               {"random", MRS_SCENARIO_RANDOM},
                               {NULL, 0}};

_Static_assert(sizeof(mrs_window_type) == sizeof(int), "enum as int");
_Static_assert(sizeof(mrs_lin_hysteresis) == sizeof(int), "enum as int");
_Static_assert(sizeof(mrs_fxlms_frequency) == sizeof(int), "enum as int");
_Static_assert(sizeof(mrs_scenario_kind) == sizeof(int), "enum as int");

#define ID(f) offsetof(mrs_ident_settings, f)
static const field IDENT_FIELDS[] = {
    {"inputs", F_NAMES, B_IDENT, ID(inputs), ID(n_inputs), MRS_IDENT_MAX_INPUTS, NULL, NULL, NULL},
    {"output", F_STRING, B_IDENT, ID(output), 0, 0, NULL, NULL, NULL},
    {"fs_target", F_DOUBLE, B_IDENT, ID(fs_target), 0, 0, NULL, NULL, NULL},
    {"aa_cutoff", F_DOUBLE, B_IDENT, ID(aa_cutoff), 0, 0, NULL, NULL, NULL},
    {"aa_order", F_UINT, B_IDENT, ID(aa_order), 0, 0, NULL, NULL, NULL},
    {"aa_zero_phase", F_BOOL, B_IDENT, ID(aa_zero_phase), 0, 0, NULL, NULL, NULL},
    {"window_start", F_DOUBLE, B_IDENT, ID(window_start), 0, 0, W_AUTO, NULL, NULL},
    {"window_length", F_DOUBLE, B_IDENT, ID(window_length), 0, 0, W_ALL, NULL, NULL},
    {"spring_compensation", F_BOOL, B_IDENT, ID(spring_compensation), 0, 0, NULL, NULL, NULL},
    {"f0", F_CALL, B_IDENT, 0, 0, 0, NULL, set_f0, print_f0},
    {"band_halfwidth", F_DOUBLE, B_IDENT, ID(band_halfwidth), 0, 0, NULL, NULL, NULL},
    {"keep_dc", F_BOOL, B_IDENT, ID(keep_dc), 0, 0, NULL, NULL, NULL},
    {"maxlag", F_DOUBLE, B_IDENT, ID(maxlag), 0, 0, W_EVERY_LAG, NULL, NULL},
    {"welch_window", F_ENUM, B_IDENT, ID(welch.window), 0, 0, W_WINDOW, NULL, NULL},
    {"nperseg", F_SIZE, B_IDENT, ID(welch.nperseg), 0, 0, NULL, NULL, NULL},
    {"noverlap", F_LONG, B_IDENT, ID(welch.noverlap), 0, 0, NULL, NULL, NULL},
    {"nfft", F_SIZE, B_IDENT, ID(welch.nfft), 0, 0, NULL, NULL, NULL},
    {"detrend", F_BOOL, B_IDENT, ID(welch.detrend_mean), 0, 0, NULL, NULL, NULL},
    {"cond_max", F_DOUBLE, B_IDENT, ID(h1.cond_max), 0, 0, NULL, NULL, NULL},
    {"band_lo", F_DOUBLE, B_IDENT, ID(band_lo), 0, 0, NULL, NULL, NULL},
    {"band_hi", F_DOUBLE, B_IDENT, ID(band_hi), 0, 0, NULL, NULL, NULL},
    {"peak_prominence_db", F_DOUBLE, B_IDENT, ID(peak_prominence_db), 0, 0, NULL, NULL, NULL},
    {NULL, F_DOUBLE, B_IDENT, 0, 0, 0, NULL, NULL, NULL}};
#undef ID

#define LS(f) offsetof(mrs_load_study_options, f)
static const field LOAD_FIELDS[] = {
    {"mass", F_LIST, B_LOAD, LS(masses), LS(n_masses), MRS_LOAD_STUDY_MAX_MASSES, NULL, NULL, NULL},
    {"scale_inertia", F_BOOL, B_LOAD, LS(scale_inertia), 0, 0, NULL, NULL, NULL},
    {"experiment", F_BOOL, B_LOAD, LS(experiment), 0, 0, NULL, NULL, NULL},
    {"linear_hysteresis", F_ENUM, B_LOAD, LS(linear_hysteresis), 0, 0, W_HYST, NULL, NULL},
    {"band_lo", F_DOUBLE, B_LOAD, LS(band_lo), 0, 0, NULL, NULL, NULL},
    {"band_hi", F_DOUBLE, B_LOAD, LS(band_hi), 0, 0, NULL, NULL, NULL},
    {"resonance_lo", F_DOUBLE, B_LOAD, LS(resonance_lo), 0, 0, NULL, NULL, NULL},
    {"resonance_prominence_db", F_DOUBLE, B_LOAD, LS(resonance_prominence_db), 0, 0, NULL, NULL,
     NULL},
    {"lin_f_lo", F_DOUBLE, B_LOAD, LS(lin_f_lo), 0, 0, NULL, NULL, NULL},
    {"lin_f_hi", F_DOUBLE, B_LOAD, LS(lin_f_hi), 0, 0, NULL, NULL, NULL},
    {"lin_df", F_DOUBLE, B_LOAD, LS(lin_df), 0, 0, NULL, NULL, NULL},
    {"coherence_min", F_DOUBLE, B_LOAD, LS(coherence_min), 0, 0, NULL, NULL, NULL},
    {NULL, F_DOUBLE, B_LOAD, 0, 0, 0, NULL, NULL, NULL}};
#undef LS

#define CC(f) offsetof(mrs_controller_config, f)
#define LO(f) offsetof(mrs_control_loop_options, f)
static const field CONTROL_FIELDS[] = {
    {"controller", F_CALL, B_INPUTS, 0, 0, 0, NULL, set_controller, print_controller},
    {"paths", F_CALL, B_INPUTS, 0, 0, 0, NULL, set_paths, print_paths},
    {"design", F_CALL, B_INPUTS, 0, 0, 0, NULL, set_design, print_design},
    {"fs", F_DOUBLE, B_CONTROL, CC(fs), 0, 0, NULL, NULL, NULL},
    {"i_min", F_DOUBLE, B_CONTROL, CC(i_min), 0, 0, NULL, NULL, NULL},
    {"i_max", F_DOUBLE, B_CONTROL, CC(i_max), 0, 0, NULL, NULL, NULL},
    {"ideal_states", F_BOOL, B_CONTROL, CC(ideal_states), 0, 0, NULL, NULL, NULL},
    {"v_body_hp_hz", F_DOUBLE, B_CONTROL, CC(v_body_hp_hz), 0, 0, NULL, NULL, NULL},
    {"v_sa_lp_hz", F_DOUBLE, B_CONTROL, CC(v_sa_lp_hz), 0, 0, NULL, NULL, NULL},
    {"i_passive", F_DOUBLE, B_CONTROL, CC(i_passive), 0, 0, NULL, NULL, NULL},
    {"c_sky", F_DOUBLE, B_CONTROL, CC(c_sky), 0, 0, NULL, NULL, NULL},
    {"c_ground", F_DOUBLE, B_CONTROL, CC(c_ground), 0, 0, NULL, NULL, NULL},
    {"harmonics", F_ULIST, B_CONTROL, CC(harmonics), CC(n_harmonics), MRS_FXLMS_MAX_HARMONICS,
     NULL, NULL, NULL},
    {"freq_source", F_ENUM, B_CONTROL, CC(freq_source), 0, 0, W_FREQ, NULL, NULL},
    {"mu", F_DOUBLE, B_CONTROL, CC(mu), 0, 0, NULL, NULL, NULL},
    {"leakage", F_DOUBLE, B_CONTROL, CC(leakage), 0, 0, NULL, NULL, NULL},
    {"F_max", F_DOUBLE, B_CONTROL, CC(F_max), 0, 0, NULL, NULL, NULL},
    {"taps", F_SIZE, B_CONTROL, CC(taps), 0, 0, NULL, NULL, NULL},
    {"ref_gain", F_DOUBLE, B_CONTROL, CC(ref_gain), 0, 0, NULL, NULL, NULL},
    {"active", F_BOOL, B_CONTROL, CC(active), 0, 0, NULL, NULL, NULL},
    {"tau_driver", F_DOUBLE, B_LOOP, LO(tau_driver), 0, 0, NULL, NULL, NULL},
    {"i_rear", F_DOUBLE, B_LOOP, LO(i_rear), 0, 0, NULL, NULL, NULL},
    {"eval_start", F_DOUBLE, B_LOOP, LO(eval_start), 0, 0, NULL, NULL, NULL},
    {"running_window", F_DOUBLE, B_LOOP, LO(running_window), 0, 0, NULL, NULL, NULL},
    {NULL, F_DOUBLE, B_CONTROL, 0, 0, 0, NULL, NULL, NULL}};
#undef CC
#undef LO

#define SC(f) offsetof(mrs_control_scenario, f)
static const field SCENARIO_FIELDS[] = {
    {"kind", F_ENUM, B_SCENARIO, SC(kind), 0, 0, W_SCEN, NULL, NULL},
    {"duration", F_DOUBLE, B_SCENARIO, SC(duration), 0, 0, NULL, NULL, NULL},
    {"sweep_f0", F_DOUBLE, B_SCENARIO, SC(sweep_f0), 0, 0, NULL, NULL, NULL},
    {"sweep_f1", F_DOUBLE, B_SCENARIO, SC(sweep_f1), 0, 0, NULL, NULL, NULL},
    {"tones", F_LIST, B_SCENARIO, SC(tones), SC(n_tones), MRS_SCENARIO_MAX_TONES, NULL, NULL,
     NULL},
    {"road_rms", F_DOUBLE, B_SCENARIO, SC(road_rms), 0, 0, NULL, NULL, NULL},
    {"road_band", F_PAIR, B_SCENARIO, SC(road_band), 0, 2, NULL, NULL, NULL},
    {NULL, F_DOUBLE, B_SCENARIO, 0, 0, 0, NULL, NULL, NULL}};
#undef SC

static const field *fields_of(sw_group g)
{
    switch (g) {
    case SW_IDENT: return IDENT_FIELDS;
    case SW_LOAD: return LOAD_FIELDS;
    case SW_CONTROL: return CONTROL_FIELDS;
    case SW_SCENARIO: return SCENARIO_FIELDS;
    default: return NULL;
    }
}

static const field *find_field(sw_group g, const char *key)
{
    const field *t = fields_of(g);
    for (; t && t->name; t++)
        if (strcmp(t->name, key) == 0)
            return t;
    return NULL;
}

static void *base_of(const sw_kind *k, sw_inputs *in, fbase b)
{
    switch (b) {
    case B_IDENT: return k->ident_of ? (void *)k->ident_of(in) : NULL;
    case B_LOAD: return &in->load;
    case B_CONTROL: return &in->control;
    case B_LOOP: return &in->loop;
    case B_SCENARIO: return &in->scenario;
    case B_INPUTS: return in;
    }
    return NULL;
}

/* ---- the simulator's keys (sim.h's table) ---- */

static int is_sim_key(const char *key)
{
    for (size_t i = 0; i < mrs_sim_meta_key_count(); i++)
        if (strcmp(mrs_sim_meta_key_name(i), key) == 0)
            return 1;
    return 0;
}

static int sim_key_is_text(const char *key)
{
    return strcmp(key, "protocol") == 0 || strcmp(key, "integrator") == 0;
}

/* The key list of a group for messages ("protocol, f_hold, ..."). */
static void key_list(sw_group g, char *buf, size_t cap)
{
    size_t k = 0;
    buf[0] = '\0';
    if (g == SW_SIM) {
        for (size_t i = 0; i < mrs_sim_meta_key_count() && k + 1 < cap; i++)
            if (strcmp(mrs_sim_meta_key_name(i), "seed") != 0)
                k += (size_t)snprintf(buf + k, cap - k, "%s%s", k ? ", " : "",
                                      mrs_sim_meta_key_name(i));
        return;
    }
    if (g == SW_PARAMS) {
        snprintf(buf, cap, "the keys of a parameter file, see 'mrsusp params'");
        return;
    }
    for (const field *t = fields_of(g); t && t->name && k + 1 < cap; t++)
        k += (size_t)snprintf(buf + k, cap - k, "%s%s", k ? ", " : "", t->name);
}

/* ---- check ---------------------------------------------------------------- */

static const char *type_name(sw_vtype t)
{
    switch (t) {
    case SW_NUM: return "a number";
    case SW_STR: return "a text";
    case SW_LIST: return "a list of numbers";
    case SW_NAMES: return "a list of texts";
    }
    return "?";
}

static mrs_status wrong_type(sw_group g, const char *key, const sw_value *v, const char *want,
                             mrs_error *err)
{
    return mrs_error_set(err, MRS_EINVAL, "%s.%s must be %s, not %s", sw_group_name(g), key,
                         want, type_name(v->type));
}

static mrs_status check_field_type(sw_group g, const field *f, const sw_value *v,
                                   mrs_error *err)
{
    switch (f->type) {
    case F_DOUBLE:
        if (v->type == SW_NUM || (v->type == SW_STR && f->words))
            return MRS_OK;
        return wrong_type(g, f->name, v, f->words ? "a number or a word" : "a number", err);
    case F_UINT:
    case F_SIZE:
    case F_LONG:
    case F_BOOL:
        return v->type == SW_NUM ? MRS_OK : wrong_type(g, f->name, v, "a number", err);
    case F_ENUM:
    case F_STRING:
        return v->type == SW_STR ? MRS_OK : wrong_type(g, f->name, v, "a text", err);
    case F_NAMES:
        return v->type == SW_STR || v->type == SW_NAMES
                   ? MRS_OK
                   : wrong_type(g, f->name, v, "a text or a list of texts", err);
    case F_LIST:
    case F_ULIST:
        return v->type == SW_NUM || v->type == SW_LIST
                   ? MRS_OK
                   : wrong_type(g, f->name, v, "a number or a list of numbers", err);
    case F_PAIR:
        return v->type == SW_LIST && v->n == 2
                   ? MRS_OK
                   : wrong_type(g, f->name, v, "a list of two numbers", err);
    case F_CALL:
        if (f->set == set_f0)
            return MRS_OK;
        return v->type == SW_STR ? MRS_OK : wrong_type(g, f->name, v, "a text", err);
    }
    return MRS_OK;
}

mrs_status sw_key_check(const sw_kind *k, sw_group g, const char *key, const sw_value *v,
                        mrs_error *err)
{
    char keys[1024];
    if (!(k->groups & (1u << g)))
        return mrs_error_set(err, MRS_ENOTFOUND, "group '%s' does not apply to %s cases",
                             sw_group_name(g), k->name);
    if (g == SW_PARAMS) {
        char members[MRS_PARAMS_MAX_MEMBERS][MRS_PARAMS_KEY_SIZE];
        size_t n;
        mrs_error e;
        if (mrs_params_members(key, members, &n, &e))
            return mrs_error_set(err, MRS_ENOTFOUND, "unknown parameter params.%s (%s)", key,
                                 "the keys of a parameter file: see 'mrsusp params'");
        return v->type == SW_NUM || v->type == SW_LIST
                   ? MRS_OK
                   : wrong_type(g, key, v, "a number or a list of numbers", err);
    }
    if (g == SW_SIM) {
        if (strcmp(key, "seed") == 0)
            return mrs_error_set(err, MRS_EINVAL,
                                 "sim.seed cannot be set: each case's seed derives from the "
                                 "study's seed and the case (set 'seed', or 'common_seeds')");
        if (!is_sim_key(key)) {
            key_list(g, keys, sizeof keys);
            return mrs_error_set(err, MRS_ENOTFOUND, "unknown key sim.%s (the keys: %s)", key,
                                 keys);
        }
        if (v->type != (sim_key_is_text(key) ? SW_STR : SW_NUM))
            return wrong_type(g, key, v, sim_key_is_text(key) ? "a text" : "a number", err);
        return MRS_OK;
    }
    if (g == SW_SCENARIO && strcmp(key, "seed") == 0)
        return mrs_error_set(err, MRS_EINVAL,
                             "scenario.seed cannot be set: each case's seed derives from the "
                             "study's seed and the case");
    const field *f = find_field(g, key);
    if (!f) {
        key_list(g, keys, sizeof keys);
        return mrs_error_set(err, MRS_ENOTFOUND, "unknown key %s.%s (the keys: %s)",
                             sw_group_name(g), key, keys);
    }
    return check_field_type(g, f, v, err);
}

/* ---- apply ---------------------------------------------------------------- */

static mrs_status whole(const char *name, double x, double lo, double hi, mrs_error *err)
{
    if (!(x >= lo && x <= hi) || x != floor(x))
        return mrs_error_set(err, MRS_EINVAL, "%s = %g is not a whole number in [%g, %g]", name,
                             x, lo, hi);
    return MRS_OK;
}

static mrs_status word_value(const field *f, const char *s, double *out, mrs_error *err)
{
    char list[256];
    size_t k = 0;
    list[0] = '\0';
    for (const fword *w = f->words; w && w->word; w++) {
        if (strcmp(w->word, s) == 0) {
            *out = w->value;
            return MRS_OK;
        }
        k += (size_t)snprintf(list + k, sizeof list - k, "%s%s", k ? ", " : "", w->word);
        if (k >= sizeof list)
            k = sizeof list - 1;
    }
    return mrs_error_set(err, MRS_EINVAL, "%s = '%s': give %sone of: %s", f->name, s,
                         f->type == F_DOUBLE ? "a number or " : "", list);
}

/* The names point into the value, which the study keeps. */
static mrs_status set_names(const field *f, void *base, const sw_value *v, mrs_error *err)
{
    const char **names = (const char **)((char *)base + f->off);
    size_t *count = (size_t *)((char *)base + f->off2);
    size_t n = v->type == SW_NAMES ? v->n : 1;
    if (n == 0 || n > f->max)
        return mrs_error_set(err, MRS_EINVAL, "%s: %zu names (1 to %zu)", f->name, n, f->max);
    for (size_t i = 0; i < n; i++)
        names[i] = v->type == SW_NAMES ? v->names[i] : v->s;
    *count = n;
    return MRS_OK;
}

static mrs_status set_list(const field *f, void *base, const sw_value *v, mrs_error *err)
{
    const double *x = v->type == SW_NUM ? &v->x : v->v;
    size_t n = v->type == SW_NUM ? 1 : v->n;
    if (n == 0 || n > f->max)
        return mrs_error_set(err, MRS_EINVAL, "%s: %zu values (1 to %zu)", f->name, n, f->max);
    size_t *count = (size_t *)((char *)base + f->off2);
    for (size_t i = 0; i < n; i++) {
        if (f->type == F_ULIST) {
            mrs_status st = whole(f->name, x[i], 0, 4294967295.0, err);
            if (st)
                return st;
            ((unsigned *)((char *)base + f->off))[i] = (unsigned)x[i];
        } else {
            ((double *)((char *)base + f->off))[i] = x[i];
        }
    }
    *count = n;
    return MRS_OK;
}

static mrs_status set_field(const field *f, void *base, const sw_value *v, mrs_error *err)
{
    char *at = (char *)base + f->off;
    double x = v->x;
    mrs_status st = MRS_OK;
    if (v->type == SW_STR && (f->type == F_DOUBLE || f->type == F_ENUM)) {
        st = word_value(f, v->s, &x, err);
        if (st)
            return st;
    }
    switch (f->type) {
    case F_DOUBLE: *(double *)at = x; return MRS_OK;
    case F_UINT:
        st = whole(f->name, x, 0, 4294967295.0, err);
        if (!st)
            *(unsigned *)at = (unsigned)x;
        return st;
    case F_SIZE:
        st = whole(f->name, x, 0, 1e15, err);
        if (!st)
            *(size_t *)at = (size_t)x;
        return st;
    case F_LONG:
        st = whole(f->name, x, -1e15, 1e15, err);
        if (!st)
            *(long *)at = (long)x;
        return st;
    case F_BOOL:
        if (x != 0.0 && x != 1.0)
            return mrs_error_set(err, MRS_EINVAL, "%s = %g is not true or false", f->name, x);
        *(int *)at = x != 0.0;
        return MRS_OK;
    case F_ENUM: *(int *)at = (int)x; return MRS_OK;
    case F_STRING: *(const char **)at = v->s; return MRS_OK;
    case F_NAMES: return set_names(f, base, v, err);
    case F_LIST:
    case F_ULIST: return set_list(f, base, v, err);
    case F_PAIR:
        ((double *)at)[0] = v->v[0];
        ((double *)at)[1] = v->v[1];
        return MRS_OK;
    case F_CALL: return f->set(base, v, err);
    }
    return MRS_OK;
}

static mrs_status apply_sim(const sw_kind *k, sw_inputs *in, const char *key, const sw_value *v,
                            mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_sim_config *cfg = k->sim_of ? k->sim_of(in) : NULL;
    if (!cfg)
        return mrs_error_set(err, MRS_ENOTFOUND, "no simulator in %s cases", k->name);
    mrs_recording *rec = mrs_recording_create(1.0, 0, err);
    if (!rec)
        return err->code;
    char text[64];
    sw_value_format(v, text, sizeof text);
    mrs_status st = mrs_recording_set_source(rec, "sim", err);
    if (!st)
        st = mrs_recording_set_meta(rec, key, text, err);
    if (!st)
        st = mrs_sim_config_from_meta(cfg, rec, MRS_SIM_META_ALL, err);
    mrs_recording_destroy(rec);
    return st;
}

mrs_status sw_key_apply(const sw_kind *k, sw_inputs *in, sw_group g, const char *key,
                        const sw_value *v, mrs_error *err)
{
    if (g == SW_PARAMS) {
        if (v->type == SW_NUM)
            return mrs_params_set(&in->params, key, v->x, err);
        return mrs_params_set_list(&in->params, key, v->v, v->n, err);
    }
    if (g == SW_SIM)
        return apply_sim(k, in, key, v, err);
    const field *f = find_field(g, key);
    if (!f)
        return mrs_error_set(err, MRS_ENOTFOUND, "unknown key %s.%s", sw_group_name(g), key);
    void *base = base_of(k, in, f->base);
    if (!base)
        return mrs_error_set(err, MRS_ENOTFOUND, "%s.%s does not apply to %s cases",
                             sw_group_name(g), key, k->name);
    return set_field(f, base, v, err);
}

/* ---- the special fields ---- */

static mrs_status set_f0(void *base, const sw_value *v, mrs_error *err)
{
    mrs_ident_settings *s = base;
    if (v->type == SW_NUM) {
        s->f0_source = MRS_F0_FIXED;
        s->f0 = v->x;
        return MRS_OK;
    }
    static const struct {
        const char *word;
        mrs_f0_source src;
    } words[] = {{"exciter", MRS_F0_EXCITER}, {"auto", MRS_F0_SPECTRUM}, {"none", MRS_F0_NONE}};
    if (v->type == SW_STR)
        for (size_t i = 0; i < sizeof words / sizeof words[0]; i++)
            if (strcmp(v->s, words[i].word) == 0) {
                s->f0_source = words[i].src;
                return MRS_OK;
            }
    return mrs_error_set(err, MRS_EINVAL,
                         "f0 must be a frequency [Hz] or one of: exciter, auto, none");
}

static void print_f0(const void *base, char *buf, size_t cap)
{
    const mrs_ident_settings *s = base;
    switch (s->f0_source) {
    case MRS_F0_FIXED: sw_format_number(s->f0, buf, cap); return;
    case MRS_F0_EXCITER: snprintf(buf, cap, "\"exciter\""); return;
    case MRS_F0_SPECTRUM: snprintf(buf, cap, "\"auto\""); return;
    case MRS_F0_NONE: snprintf(buf, cap, "\"none\""); return;
    }
}

static mrs_status set_controller(void *base, const sw_value *v, mrs_error *err)
{
    sw_inputs *in = base;
    const mrs_controller_type *t = mrs_controller_lookup(v->s);
    if (!t) {
        char list[256];
        size_t k = 0;
        list[0] = '\0';
        for (size_t i = 0; i < mrs_controller_type_count() && k + 1 < sizeof list; i++)
            k += (size_t)snprintf(list + k, sizeof list - k, "%s%s", i ? ", " : "",
                                  mrs_controller_type_name(mrs_controller_type_at(i)));
        return mrs_error_set(err, MRS_EINVAL, "controller = '%s' is not one of: %s", v->s, list);
    }
    in->controller = t;
    return MRS_OK;
}

/* The study resolves a file against its own folder when it reads the value. */
static mrs_status set_paths(void *base, const sw_value *v, mrs_error *err)
{
    (void)err;
    ((sw_inputs *)base)->paths = v->s;
    return MRS_OK;
}

static mrs_status set_design(void *base, const sw_value *v, mrs_error *err)
{
    sw_inputs *in = base;
    if (strcmp(v->s, "base") == 0 || strcmp(v->s, "case") == 0) {
        in->design_case = strcmp(v->s, "case") == 0;
        return MRS_OK;
    }
    return mrs_error_set(err, MRS_EINVAL, "design = '%s' is not one of: base, case", v->s);
}

static void print_controller(const void *base, char *buf, size_t cap)
{
    const sw_inputs *in = base;
    snprintf(buf, cap, "\"%s\"", in->controller ? mrs_controller_type_name(in->controller) : "");
}

static void print_paths(const void *base, char *buf, size_t cap)
{
    const sw_inputs *in = base;
    snprintf(buf, cap, "\"%s\"", in->paths ? in->paths : "linear");
}

static void print_design(const void *base, char *buf, size_t cap)
{
    snprintf(buf, cap, "\"%s\"", ((const sw_inputs *)base)->design_case ? "case" : "base");
}

/* ---- case.cfg ---------------------------------------------------------------- */

static void quote(const char *s, char *buf, size_t cap)
{
    size_t k = 0;
    if (cap < 3)
        return;
    buf[k++] = '"';
    for (; s && *s && k + 3 < cap; s++) {
        if (*s == '"' || *s == '\\')
            buf[k++] = '\\';
        buf[k++] = *s;
    }
    buf[k++] = '"';
    buf[k] = '\0';
}

static void print_field(const field *f, const void *base, char *buf, size_t cap)
{
    const char *at = (const char *)base + f->off;
    buf[0] = '\0';
    switch (f->type) {
    case F_DOUBLE: sw_format_number(*(const double *)at, buf, cap); return;
    case F_UINT: snprintf(buf, cap, "%u", *(const unsigned *)at); return;
    case F_SIZE: snprintf(buf, cap, "%zu", *(const size_t *)at); return;
    case F_LONG: snprintf(buf, cap, "%ld", *(const long *)at); return;
    case F_BOOL: snprintf(buf, cap, "%s", *(const int *)at ? "true" : "false"); return;
    case F_ENUM:
        for (const fword *w = f->words; w->word; w++)
            if ((int)w->value == *(const int *)at) {
                quote(w->word, buf, cap);
                return;
            }
        snprintf(buf, cap, "%d", *(const int *)at);
        return;
    case F_STRING: quote(*(const char *const *)at, buf, cap); return;
    case F_NAMES:
    case F_LIST:
    case F_ULIST:
    case F_PAIR: {
        size_t n = f->type == F_PAIR ? 2 : *(const size_t *)((const char *)base + f->off2);
        size_t k = (size_t)snprintf(buf, cap, "[");
        for (size_t i = 0; i < n && k + 1 < cap; i++) {
            char one[128];
            if (f->type == F_NAMES)
                quote(((const char *const *)at)[i], one, sizeof one);
            else if (f->type == F_ULIST)
                snprintf(one, sizeof one, "%u", ((const unsigned *)at)[i]);
            else
                sw_format_number(((const double *)at)[i], one, sizeof one);
            k += (size_t)snprintf(buf + k, cap - k, "%s%s", i ? ", " : "", one);
        }
        if (k + 1 < cap)
            snprintf(buf + k, cap - k, "]");
        return;
    }
    case F_CALL: f->print(base, buf, cap); return;
    }
}

static mrs_status write_sim(const sw_kind *k, const sw_inputs *in, FILE *f, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_sim_config cfg = *k->sim_of((sw_inputs *)in);
    mrs_recording *rec = mrs_recording_create(1.0, 0, err);
    if (!rec)
        return err->code;
    mrs_status st = mrs_sim_config_to_meta(&cfg, rec, err);
    fprintf(f, "sim = {\n");
    for (size_t i = 0; !st && i < mrs_recording_meta_count(rec); i++) {
        const char *key = mrs_recording_meta_key(rec, i), *val = mrs_recording_meta_value(rec, i);
        char q[128];
        if (sim_key_is_text(key)) {
            quote(val, q, sizeof q);
        } else {
            double x = strtod(val, NULL);
            sw_format_number(x, q, sizeof q);
        }
        fprintf(f, "  %s = %s;\n", key, q);
    }
    fprintf(f, "};\n");
    mrs_recording_destroy(rec);
    return st;
}

static mrs_status write_params(const mrs_params *p, FILE *f, mrs_error *err)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    if (!m)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_status st = mrs_params_write(p, m, NULL, err);
    if (fclose(m) != 0 && !st)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (!st) {
        fprintf(f, "params = {\n");
        for (char *line = buf; line && *line;) {
            char *nl = strchr(line, '\n');
            if (nl)
                *nl = '\0';
            if (line[0] && line[0] != '#')
                fprintf(f, "  %s\n", line);
            line = nl ? nl + 1 : NULL;
        }
        fprintf(f, "};\n");
    }
    free(buf);
    return st;
}

mrs_status sw_inputs_write(const sw_kind *k, const sw_inputs *in, FILE *f, mrs_error *err)
{
    mrs_status st = write_params(&in->params, f, err);
    if (!st && k->sim_of)
        st = write_sim(k, in, f, err);
    for (int g = SW_IDENT; !st && g < SW_NGROUPS; g++) {
        if (!(k->groups & (1u << g)))
            continue;
        fprintf(f, "%s = {\n", sw_group_name((sw_group)g));
        for (const field *t = fields_of((sw_group)g); t && t->name; t++) {
            const void *base = base_of(k, (sw_inputs *)in, t->base);
            if (!base)
                continue;
            char buf[1024];
            print_field(t, base, buf, sizeof buf);
            fprintf(f, "  %s = %s;\n", t->name, buf);
        }
        fprintf(f, "};\n");
    }
    return st;
}
