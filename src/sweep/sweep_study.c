/* The study file: read (libconfig), checked key by key with its line, and
 * expanded into cases, each of which is built and checked before anything
 * runs. */
#define _XOPEN_SOURCE 700 /* realpath */
#include <errno.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <libconfig.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "sweep_internal.h"

enum { MAX_CASES = 1000000, MAX_TEXT = 4 << 20 };

/* A parse in progress: the study and where errors point. */
typedef struct parse {
    mrs_sweep *s;
    const char *path;
    mrs_error *err;
} parse;

static mrs_status fail(parse *P, const config_setting_t *at, mrs_status code, const char *fmt,
                       ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static mrs_status fail(parse *P, const config_setting_t *at, mrs_status code, const char *fmt,
                       ...)
{
    char msg[MRS_ERROR_MSG_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (at)
        return mrs_error_set(P->err, code, "%s:%u: %s", P->path, config_setting_source_line(at),
                             msg);
    return mrs_error_set(P->err, code, "%s: %s", P->path, msg);
}

/* ---- reading values -------------------------------------------------------- */

static int is_number(int t)
{
    return t == CONFIG_TYPE_INT || t == CONFIG_TYPE_INT64 || t == CONFIG_TYPE_FLOAT ||
           t == CONFIG_TYPE_BOOL;
}

static double number_of(const config_setting_t *c)
{
    switch (config_setting_type(c)) {
    case CONFIG_TYPE_FLOAT: return config_setting_get_float(c);
    case CONFIG_TYPE_BOOL: return config_setting_get_bool(c) ? 1.0 : 0.0;
    default: return (double)config_setting_get_int64(c);
    }
}

/* A plain value: a number, a text, an array of numbers or of texts. */
static mrs_status read_value(parse *P, const config_setting_t *c, sw_value *v)
{
    memset(v, 0, sizeof *v);
    int t = config_setting_type(c);
    if (is_number(t)) {
        v->type = SW_NUM;
        v->x = number_of(c);
        if (!isfinite(v->x))
            return fail(P, c, MRS_EINVAL, "not a finite number");
        return MRS_OK;
    }
    if (t == CONFIG_TYPE_STRING) {
        v->type = SW_STR;
        v->s = mrs_strdup(config_setting_get_string(c));
        return v->s ? MRS_OK : fail(P, c, MRS_ENOMEM, "out of memory");
    }
    if (t != CONFIG_TYPE_ARRAY && t != CONFIG_TYPE_LIST)
        return fail(P, c, MRS_EINVAL, "a value must be a number, a text or a list of them");
    size_t n = (size_t)config_setting_length(c);
    if (n == 0)
        return fail(P, c, MRS_EINVAL, "an empty list is not a value");
    int texts = config_setting_type(config_setting_get_elem(c, 0)) == CONFIG_TYPE_STRING;
    v->type = texts ? SW_NAMES : SW_LIST;
    v->n = n;
    if (texts ? !(v->names = mrs_calloc(n, sizeof *v->names))
              : !(v->v = mrs_malloc(n * sizeof *v->v)))
        return fail(P, c, MRS_ENOMEM, "out of memory");
    size_t joined = 1;
    for (size_t i = 0; i < n; i++) {
        const config_setting_t *e = config_setting_get_elem(c, (unsigned)i);
        int et = config_setting_type(e);
        if (texts ? et != CONFIG_TYPE_STRING : !is_number(et))
            return fail(P, e, MRS_EINVAL, "a list must hold only numbers or only texts");
        if (texts) {
            if (!(v->names[i] = mrs_strdup(config_setting_get_string(e))))
                return fail(P, e, MRS_ENOMEM, "out of memory");
            joined += strlen(v->names[i]) + 1;
        } else if (!isfinite(v->v[i] = number_of(e))) {
            return fail(P, e, MRS_EINVAL, "not a finite number");
        }
    }
    if (texts) {
        if (!(v->s = mrs_malloc(joined)))
            return fail(P, c, MRS_ENOMEM, "out of memory");
        v->s[0] = '\0';
        for (size_t i = 0; i < n; i++) {
            if (i)
                strcat(v->s, ",");
            strcat(v->s, v->names[i]);
        }
    }
    return MRS_OK;
}

/* A file named in the study is relative to the study's folder; kept as its
 * absolute path, so case.cfg does not depend on where the sweep is run from. */
static mrs_status resolve(parse *P, const config_setting_t *c, char **s)
{
    if (!*s)
        return MRS_OK;
    size_t n = strlen(P->s->base_dir) + strlen(*s) + 2;
    char *r = mrs_malloc(n);
    if (!r)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    if ((*s)[0] == '/')
        snprintf(r, n, "%s", *s);
    else
        snprintf(r, n, "%s/%s", P->s->base_dir, *s);
    char *abs = realpath(r, NULL);
    mrs_free(r);
    if (!abs)
        return fail(P, c, MRS_ENOTFOUND, "%s: %s", *s, strerror(errno));
    char *keep = mrs_strdup(abs);
    free(abs);
    if (!keep)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    mrs_free(*s);
    *s = keep;
    return MRS_OK;
}

static int is_paths_key(sw_group g, const char *key)
{
    return g == SW_CONTROL && strcmp(key, "paths") == 0;
}

/* A value of key @p key of group @p g: read, resolved, checked against the kind. */
static mrs_status key_value(parse *P, const config_setting_t *c, sw_group g, const char *key,
                            sw_value *v, int plain)
{
    mrs_status st = plain ? read_value(P, c, v) : MRS_OK;
    if (!st && v->type == SW_STR && is_paths_key(g, key) && strcmp(v->s, "linear") != 0)
        st = resolve(P, c, &v->s);
    if (st)
        return st;
    mrs_error e;
    mrs_error_clear(&e);
    if (sw_key_check(P->s->kind, g, key, v, &e))
        return fail(P, c, e.code, "%s", e.msg);
    return MRS_OK;
}

/* ---- the base ---------------------------------------------------------------- */

static mrs_status add_setting(parse *P, const config_setting_t *c, sw_group g)
{
    mrs_sweep *s = P->s;
    sw_setting *nb = mrs_realloc(s->base, (s->n_base + 1) * sizeof *nb);
    if (!nb)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    s->base = nb;
    sw_setting *t = &s->base[s->n_base];
    memset(t, 0, sizeof *t);
    t->group = g;
    t->line = (int)config_setting_source_line(c);
    t->key = mrs_strdup(config_setting_name(c));
    if (!t->key)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    s->n_base++;
    return key_value(P, c, g, t->key, &t->value, 1);
}

static mrs_status read_group(parse *P, const config_setting_t *grp, sw_group g)
{
    if (config_setting_type(grp) != CONFIG_TYPE_GROUP)
        return fail(P, grp, MRS_EINVAL, "'%s' must be a group { key = value; ... }",
                    sw_group_name(g));
    if (!(P->s->kind->groups & (1u << g)))
        return fail(P, grp, MRS_ENOTFOUND, "group '%s' does not apply to %s cases",
                    sw_group_name(g), P->s->kind->name);
    for (int i = 0; i < config_setting_length(grp); i++) {
        mrs_status st = add_setting(P, config_setting_get_elem(grp, (unsigned)i), g);
        if (st)
            return st;
    }
    return MRS_OK;
}

/* ---- axes: grid values and random draws ------------------------------------------ */

static sw_axis *new_axis(parse *P, const config_setting_t *c, sw_group g, int random)
{
    mrs_sweep *s = P->s;
    sw_axis *na = mrs_realloc(s->axes, (s->n_axes + 1) * sizeof *na);
    if (!na) {
        fail(P, c, MRS_ENOMEM, "out of memory");
        return NULL;
    }
    s->axes = na;
    sw_axis *a = &s->axes[s->n_axes++];
    memset(a, 0, sizeof *a);
    a->group = g;
    a->random = random;
    a->line = (int)config_setting_source_line(c);
    a->key = mrs_strdup(config_setting_name(c));
    if (!a->key) {
        fail(P, c, MRS_ENOMEM, "out of memory");
        return NULL;
    }
    for (size_t k = 0; k + 1 < s->n_axes; k++)
        if (s->axes[k].group == g && strcmp(s->axes[k].key, a->key) == 0) {
            fail(P, c, MRS_EINVAL, "%s.%s is varied twice (also on line %d)", sw_group_name(g),
                 a->key, s->axes[k].line);
            return NULL;
        }
    return a;
}

static mrs_status axis_alloc(parse *P, const config_setting_t *c, sw_axis *a, size_t n)
{
    a->values = mrs_calloc(n, sizeof *a->values);
    if (!a->values)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    a->n = n;
    return MRS_OK;
}

static int member(const config_setting_t *grp, const char *name, double *x)
{
    const config_setting_t *m = config_setting_get_member(grp, name);
    if (!m || !is_number(config_setting_type(m)))
        return 0;
    *x = number_of(m);
    return 1;
}

/* Range points are rounded to 15 significant digits: a 0.1 step gives 0.3,
 * not 0.30000000000000004, in the cases and in results.csv. */
static double tidy(double x)
{
    char buf[40];
    snprintf(buf, sizeof buf, "%.15g", x);
    return strtod(buf, NULL);
}

static mrs_status check_range_keys(parse *P, const config_setting_t *grp)
{
    static const char *const KEYS[] = {"from", "to", "step", "count", "log", NULL};
    for (int i = 0; i < config_setting_length(grp); i++) {
        const config_setting_t *m = config_setting_get_elem(grp, (unsigned)i);
        int ok = 0;
        for (size_t k = 0; KEYS[k] && !ok; k++)
            ok = strcmp(config_setting_name(m), KEYS[k]) == 0;
        if (!ok)
            return fail(P, m, MRS_ENOTFOUND,
                        "unknown key '%s' in a range (from, to, and step or count; log)",
                        config_setting_name(m));
    }
    return MRS_OK;
}

/* { from; to; step } or { from; to; count; log } */
static mrs_status read_range(parse *P, const config_setting_t *grp, sw_axis *a)
{
    mrs_status st = check_range_keys(P, grp);
    if (st)
        return st;
    double from, to, step = NAN, cnt = NAN;
    const config_setting_t *lg = config_setting_get_member(grp, "log");
    int log_spacing = lg && config_setting_type(lg) == CONFIG_TYPE_BOOL && config_setting_get_bool(lg);
    if (!member(grp, "from", &from) || !member(grp, "to", &to) || !isfinite(from) ||
        !isfinite(to))
        return fail(P, grp, MRS_EINVAL, "range of %s: needs numbers 'from' and 'to'", a->key);
    int has_step = member(grp, "step", &step), has_count = member(grp, "count", &cnt);
    if (has_step == has_count)
        return fail(P, grp, MRS_EINVAL, "range of %s: give either 'step' or 'count'", a->key);
    double n;
    if (has_step) {
        if (!(step != 0.0 && isfinite(step)) || log_spacing)
            return fail(P, grp, MRS_EINVAL, "range of %s: 'step' must be a non-zero number%s",
                        a->key, log_spacing ? " (and 'log' goes with 'count')" : "");
        double q = (to - from) / step;
        if (q < -1e-9)
            return fail(P, grp, MRS_EINVAL,
                        "range of %s is empty: from %g to %g in steps of %g never gets there",
                        a->key, from, to, step);
        n = floor(q + 1e-9) + 1.0;
    } else {
        if (cnt != floor(cnt) || cnt < 0)
            return fail(P, grp, MRS_EINVAL, "range of %s: 'count' must be a whole number",
                        a->key);
        if (cnt == 0)
            return fail(P, grp, MRS_EINVAL, "range of %s is empty: count = 0", a->key);
        if (log_spacing && !(from > 0 && to > 0))
            return fail(P, grp, MRS_EINVAL, "range of %s: a log range needs from, to > 0",
                        a->key);
        n = cnt;
    }
    if (n > MAX_CASES)
        return fail(P, grp, MRS_ERANGE, "range of %s has %.0f points (at most %d)", a->key, n,
                    MAX_CASES);
    st = axis_alloc(P, grp, a, (size_t)n);
    for (size_t i = 0; !st && i < a->n; i++) {
        double x;
        if (has_step)
            x = fabs(from + step * (double)i - to) <= 1e-9 * fabs(step) ? to
                                                                       : from + step * (double)i;
        else if (a->n == 1)
            x = from;
        else if (log_spacing)
            x = i + 1 == a->n ? to : from * pow(to / from, (double)i / (double)(a->n - 1));
        else
            x = i + 1 == a->n ? to : from + (to - from) * (double)i / (double)(a->n - 1);
        a->values[i].type = SW_NUM;
        a->values[i].x = tidy(x);
        st = key_value(P, grp, a->group, a->key, &a->values[i], 0);
    }
    return st;
}

/* A grid key: a list of values or a range. */
static mrs_status read_grid_key(parse *P, const config_setting_t *c, sw_group g)
{
    sw_axis *a = new_axis(P, c, g, 0);
    if (!a)
        return P->err ? P->err->code : MRS_ENOMEM;
    int t = config_setting_type(c);
    if (t == CONFIG_TYPE_GROUP)
        return read_range(P, c, a);
    if (t != CONFIG_TYPE_ARRAY && t != CONFIG_TYPE_LIST)
        return fail(P, c, MRS_EINVAL,
                    "grid %s.%s: give the values as a list [a, b, ...] or a range { from; to; "
                    "step; } (one value is a base setting)",
                    sw_group_name(g), a->key);
    size_t n = (size_t)config_setting_length(c);
    if (n == 0)
        return fail(P, c, MRS_EINVAL, "grid %s.%s is an empty list", sw_group_name(g), a->key);
    mrs_status st = axis_alloc(P, c, a, n);
    for (size_t i = 0; !st && i < n; i++) {
        const config_setting_t *e = config_setting_get_elem(c, (unsigned)i);
        st = key_value(P, e, g, a->key, &a->values[i], 1);
    }
    return st;
}

static mrs_status read_groups_of(parse *P, const config_setting_t *outer, int random);

static mrs_status read_grid(parse *P, const config_setting_t *grid)
{
    if (config_setting_type(grid) != CONFIG_TYPE_GROUP)
        return fail(P, grid, MRS_EINVAL, "'grid' must be a group { params = { ... }; ... }");
    return read_groups_of(P, grid, 0);
}

/* ---- random draws ---------------------------------------------------------------- */

typedef struct dist {
    const char *name;
    double a, b;       /* min/max, mean/std, median/sigma */
    double lo, hi;     /* bounds (normal, lognormal) */
    const config_setting_t *values; /* choice */
} dist;

static mrs_status read_dist(parse *P, const config_setting_t *c, const char *key, dist *d)
{
    memset(d, 0, sizeof *d);
    d->lo = -INFINITY;
    d->hi = INFINITY;
    const char *name = NULL;
    if (config_setting_type(c) != CONFIG_TYPE_GROUP ||
        !config_setting_lookup_string(c, "dist", &name))
        return fail(P, c, MRS_EINVAL,
                    "random %s: give { dist = \"uniform\"; min; max; } (uniform, loguniform, "
                    "normal, lognormal, choice)",
                    key);
    d->name = name;
    static const struct {
        const char *dist, *a, *b;
    } FORMS[] = {{"uniform", "min", "max"},      {"loguniform", "min", "max"},
                 {"normal", "mean", "std"},      {"lognormal", "median", "sigma"},
                 {"choice", NULL, NULL}};
    for (size_t k = 0; k < sizeof FORMS / sizeof FORMS[0]; k++) {
        if (strcmp(name, FORMS[k].dist) != 0)
            continue;
        for (int i = 0; i < config_setting_length(c); i++) {
            const config_setting_t *m = config_setting_get_elem(c, (unsigned)i);
            const char *mn = config_setting_name(m);
            int known = strcmp(mn, "dist") == 0 ||
                        (FORMS[k].a && (!strcmp(mn, FORMS[k].a) || !strcmp(mn, FORMS[k].b))) ||
                        (!FORMS[k].a && !strcmp(mn, "values")) ||
                        ((k == 2 || k == 3) && (!strcmp(mn, "min") || !strcmp(mn, "max")));
            if (!known)
                return fail(P, m, MRS_ENOTFOUND, "random %s: '%s' is not a setting of %s", key,
                            mn, name);
        }
        if (!FORMS[k].a) {
            d->values = config_setting_get_member(c, "values");
            if (!d->values || config_setting_length(d->values) == 0)
                return fail(P, c, MRS_EINVAL, "random %s: choice needs a non-empty 'values' list",
                            key);
            return MRS_OK;
        }
        if (!member(c, FORMS[k].a, &d->a) || !member(c, FORMS[k].b, &d->b))
            return fail(P, c, MRS_EINVAL, "random %s: %s needs '%s' and '%s'", key, name,
                        FORMS[k].a, FORMS[k].b);
        if (k == 2 || k == 3) {
            member(c, "min", &d->lo);
            member(c, "max", &d->hi);
        }
        int ok = k < 2 ? d->a < d->b && (k == 0 || d->a > 0) : d->b > 0 && (k != 3 || d->a > 0);
        if (!ok || !(d->lo < d->hi))
            return fail(P, c, MRS_EINVAL, "random %s: empty or bad %s (%s %g, %s %g%s)", key,
                        name, FORMS[k].a, d->a, FORMS[k].b, d->b,
                        d->lo < d->hi ? "" : "; min must be below max");
        return MRS_OK;
    }
    return fail(P, c, MRS_EINVAL,
                "random %s: unknown distribution '%s' (uniform, loguniform, normal, lognormal, "
                "choice)",
                key, name);
}

/* One draw; 0, or -1 when a bounded distribution did not land inside. */
static int draw(const dist *d, gsl_rng *r, double *x)
{
    if (!strcmp(d->name, "uniform")) {
        *x = d->a + (d->b - d->a) * gsl_rng_uniform(r);
        return 0;
    }
    if (!strcmp(d->name, "loguniform")) {
        *x = exp(log(d->a) + (log(d->b) - log(d->a)) * gsl_rng_uniform(r));
        return 0;
    }
    for (int tries = 0; tries < 10000; tries++) {
        double g = gsl_ran_gaussian(r, 1.0);
        *x = !strcmp(d->name, "normal") ? d->a + d->b * g : d->a * exp(d->b * g);
        if (*x >= d->lo && *x <= d->hi)
            return 0;
    }
    return -1;
}

static mrs_status read_random_key(parse *P, const config_setting_t *c, sw_group g)
{
    size_t axis = 0; /* its place among the random keys */
    for (size_t k = 0; k < P->s->n_axes; k++)
        axis += (size_t)P->s->axes[k].random;
    sw_axis *a = new_axis(P, c, g, 1);
    if (!a)
        return P->err ? P->err->code : MRS_ENOMEM;
    dist d;
    mrs_status st = read_dist(P, c, a->key, &d);
    if (!st)
        st = axis_alloc(P, c, a, P->s->draws);
    if (st)
        return st;
    /* one stream per random key: its draws do not move when another key is added */
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    if (!r)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    gsl_rng_set(r, (unsigned long)(sw_mix64(P->s->random_seed * 0x100000001B3ULL + axis + 1) >> 32));
    for (size_t i = 0; !st && i < a->n; i++) {
        if (d.values) {
            unsigned long j = gsl_rng_uniform_int(r, (unsigned long)config_setting_length(d.values));
            st = key_value(P, config_setting_get_elem(d.values, (unsigned)j), g, a->key,
                           &a->values[i], 1);
            continue;
        }
        a->values[i].type = SW_NUM;
        if (draw(&d, r, &a->values[i].x))
            st = fail(P, c, MRS_EINVAL, "random %s: no draw inside [%g, %g] in 10000 tries",
                      a->key, d.lo, d.hi);
        else
            st = key_value(P, c, g, a->key, &a->values[i], 0);
    }
    gsl_rng_free(r);
    return st;
}

/* grid = { params = {...}; sim = {...}; } and the groups inside random */
static mrs_status read_groups_of(parse *P, const config_setting_t *outer, int random)
{
    for (int i = 0; i < config_setting_length(outer); i++) {
        const config_setting_t *grp = config_setting_get_elem(outer, (unsigned)i);
        const char *name = config_setting_name(grp);
        if (random && (!strcmp(name, "count") || !strcmp(name, "seed")))
            continue;
        int g = sw_group_lookup(name);
        if (g < 0)
            return fail(P, grp, MRS_ENOTFOUND,
                        "unknown key '%s' in %s (the groups: params, sim, ident, load, control, "
                        "scenario%s)",
                        name, random ? "random" : "grid", random ? "; count, seed" : "");
        if (config_setting_type(grp) != CONFIG_TYPE_GROUP)
            return fail(P, grp, MRS_EINVAL, "%s.%s must be a group { key = ...; }",
                        random ? "random" : "grid", name);
        if (!(P->s->kind->groups & (1u << g)))
            return fail(P, grp, MRS_ENOTFOUND, "group '%s' does not apply to %s cases", name,
                        P->s->kind->name);
        for (int k = 0; k < config_setting_length(grp); k++) {
            const config_setting_t *c = config_setting_get_elem(grp, (unsigned)k);
            mrs_status st = random ? read_random_key(P, c, (sw_group)g)
                                   : read_grid_key(P, c, (sw_group)g);
            if (st)
                return st;
        }
    }
    return MRS_OK;
}

static mrs_status whole_setting(parse *P, const config_setting_t *c, double lo, double hi,
                                unsigned long *out)
{
    if (!c)
        return MRS_OK;
    int t = config_setting_type(c);
    double x = is_number(t) && t != CONFIG_TYPE_BOOL ? number_of(c) : NAN;
    if (!(x >= lo && x <= hi) || x != floor(x))
        return fail(P, c, MRS_EINVAL, "'%s' must be a whole number in [%.0f, %.0f]",
                    config_setting_name(c), lo, hi);
    *out = (unsigned long)x;
    return MRS_OK;
}

static mrs_status read_random(parse *P, const config_setting_t *rnd)
{
    if (config_setting_type(rnd) != CONFIG_TYPE_GROUP)
        return fail(P, rnd, MRS_EINVAL, "'random' must be a group { count = N; ... }");
    const config_setting_t *cnt = config_setting_get_member(rnd, "count");
    if (!cnt)
        return fail(P, rnd, MRS_EINVAL, "random: 'count' (the number of draws) is missing");
    unsigned long n = 0, seed = P->s->seed;
    mrs_status st = whole_setting(P, cnt, 0, MAX_CASES, &n);
    if (!st && n == 0)
        st = fail(P, cnt, MRS_EINVAL, "random: count = 0 draws nothing (an empty study)");
    if (!st)
        st = whole_setting(P, config_setting_get_member(rnd, "seed"), 0, 2147483647.0, &seed);
    if (st)
        return st;
    P->s->draws = n;
    P->s->random_seed = seed;
    return read_groups_of(P, rnd, 1);
}

/* ---- collect -------------------------------------------------------------------------- */

static void trim(char *s)
{
    size_t n = strlen(s), b = 0;
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t'))
        s[--n] = '\0';
    while (s[b] == ' ' || s[b] == '\t')
        b++;
    memmove(s, s + b, strlen(s + b) + 1);
}

static mrs_status read_merit(parse *P, const config_setting_t *e, sw_merit *m)
{
    mrs_sweep *s = P->s;
    const char *text = config_setting_get_string(e);
    const char *eq = strchr(text, '=');
    m->line = (int)config_setting_source_line(e);
    m->path = mrs_strdup(eq ? eq + 1 : text);
    m->name = eq ? mrs_malloc((size_t)(eq - text) + 1) : mrs_strdup(text);
    if (!m->path || !m->name)
        return fail(P, e, MRS_ENOMEM, "out of memory");
    if (eq) {
        memcpy(m->name, text, (size_t)(eq - text));
        m->name[eq - text] = '\0';
    }
    trim(m->name);
    trim(m->path);
    mrs_error pe;
    if (!m->name[0] || strpbrk(m->name, ",\"\n"))
        return fail(P, e, MRS_EINVAL, "collect: bad name '%s' (no commas or quotes)", m->name);
    if (sw_path_check(m->path, &pe))
        return fail(P, e, MRS_EINVAL, "collect: %s", pe.msg);
    const mrs_ident_settings *id = NULL;
    sw_inputs *in = NULL;
    if (sw_case_inputs(s, SW_BASE, &in, P->err))
        return P->err ? P->err->code : MRS_EINVAL;
    id = s->kind->ident_of ? s->kind->ident_of(in) : NULL;
    int ok = sw_path_declared(m->path, s->kind->outputs, id ? id->inputs : NULL,
                              id ? id->n_inputs : 0);
    mrs_free(in);
    if (!ok)
        return fail(P, e, MRS_EINVAL,
                    "collect: no %s case produces '%s' (the numbers of its summary.json are "
                    "listed by 'mrsusp sweep --outputs %s')",
                    s->kind->name, m->path, s->kind->name);
    for (const sw_merit *q = s->merits; q < m; q++)
        if (strcmp(q->name, m->name) == 0)
            return fail(P, e, MRS_EINVAL, "collect: '%s' is collected twice", m->name);
    return MRS_OK;
}

static mrs_status read_collect(parse *P, const config_setting_t *c)
{
    int t = config_setting_type(c);
    if (t == CONFIG_TYPE_STRING) {
        P->s->merits = mrs_calloc(1, sizeof *P->s->merits);
        if (!P->s->merits)
            return fail(P, c, MRS_ENOMEM, "out of memory");
        P->s->n_merits = 1;
        return read_merit(P, c, &P->s->merits[0]);
    }
    if (t != CONFIG_TYPE_ARRAY && t != CONFIG_TYPE_LIST)
        return fail(P, c, MRS_EINVAL, "'collect' must be a list of key paths [\"a.b\", ...]");
    size_t n = (size_t)config_setting_length(c);
    if (n == 0)
        return fail(P, c, MRS_EINVAL, "'collect' is empty: name at least one figure of merit");
    P->s->merits = mrs_calloc(n, sizeof *P->s->merits);
    if (!P->s->merits)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    for (size_t i = 0; i < n; i++) {
        const config_setting_t *e = config_setting_get_elem(c, (unsigned)i);
        if (config_setting_type(e) != CONFIG_TYPE_STRING)
            return fail(P, e, MRS_EINVAL, "'collect' must hold texts (key paths)");
        P->s->n_merits = i + 1;
        mrs_status st = read_merit(P, e, &P->s->merits[i]);
        if (st)
            return st;
    }
    return MRS_OK;
}

/* ---- the top level ---------------------------------------------------------------- */

static mrs_status read_flag(parse *P, const config_setting_t *c, int *out)
{
    if (config_setting_type(c) != CONFIG_TYPE_BOOL)
        return fail(P, c, MRS_EINVAL, "'%s' must be true or false", config_setting_name(c));
    *out = config_setting_get_bool(c);
    return MRS_OK;
}

static mrs_status read_params_file(parse *P, const config_setting_t *c)
{
    if (config_setting_type(c) != CONFIG_TYPE_STRING)
        return fail(P, c, MRS_EINVAL, "'params_file' must be a file name");
    sw_value v;
    memset(&v, 0, sizeof v);
    v.type = SW_STR;
    v.s = mrs_strdup(config_setting_get_string(c));
    if (!v.s)
        return fail(P, c, MRS_ENOMEM, "out of memory");
    mrs_status st = resolve(P, c, &v.s);
    sw_setting *nb = st ? NULL : mrs_realloc(P->s->base, (P->s->n_base + 1) * sizeof *nb);
    if (!nb) {
        sw_value_free(&v);
        return st ? st : fail(P, c, MRS_ENOMEM, "out of memory");
    }
    P->s->base = nb;
    /* the parameter file first, whatever its place: params = {...} goes on top */
    memmove(nb + 1, nb, P->s->n_base * sizeof *nb);
    nb[0] = (sw_setting){SW_PARAMS, NULL, v, (int)config_setting_source_line(c)};
    P->s->n_base++;
    return MRS_OK;
}

static mrs_status read_top(parse *P, const config_setting_t *c)
{
    mrs_sweep *s = P->s;
    const char *name = config_setting_name(c);
    int g = sw_group_lookup(name);
    if (g >= 0)
        return read_group(P, c, (sw_group)g);
    if (!strcmp(name, "kind"))
        return MRS_OK; /* read first */
    if (!strcmp(name, "seed"))
        return whole_setting(P, c, 0, 2147483647.0, &s->seed);
    if (!strcmp(name, "replicates")) {
        unsigned long n = 1;
        mrs_status st = whole_setting(P, c, 1, MAX_CASES, &n);
        s->replicates = n;
        return st;
    }
    if (!strcmp(name, "common_seeds"))
        return read_flag(P, c, &s->common_seeds);
    if (!strcmp(name, "case_figures"))
        return read_flag(P, c, &s->case_figures);
    if (!strcmp(name, "keep_recording"))
        return read_flag(P, c, &s->keep_recording);
    if (!strcmp(name, "params_file"))
        return read_params_file(P, c);
    if (!strcmp(name, "grid"))
        return read_grid(P, c);
    if (!strcmp(name, "random") || !strcmp(name, "collect"))
        return MRS_OK; /* after the seed, and after the base */
    return fail(P, c, MRS_ENOTFOUND,
                "unknown key '%s' (the keys: kind, seed, params_file, params, sim, ident, load, "
                "control, scenario, grid, random, replicates, common_seeds, collect, "
                "case_figures, keep_recording)",
                name);
}

static mrs_status read_kind(parse *P, config_t *cfg)
{
    const config_setting_t *k = config_lookup(cfg, "kind");
    const char *name = NULL;
    if (!k || !config_setting_lookup_string(config_root_setting(cfg), "kind", &name))
        return fail(P, k, MRS_EINVAL,
                    "'kind' is missing or not a text (identify, load-study, control)");
    P->s->kind = sw_kind_lookup(name);
    if (!P->s->kind)
        return fail(P, k, MRS_EINVAL, "unknown kind '%s' (identify, load-study, control)", name);
    return MRS_OK;
}

static mrs_status read_all(parse *P, config_t *cfg)
{
    config_setting_t *root = config_root_setting(cfg);
    mrs_status st = read_kind(P, cfg);
    const config_setting_t *seed = config_lookup(cfg, "seed");
    if (!st && seed)
        st = read_top(P, seed);
    for (int i = 0; !st && i < config_setting_length(root); i++) {
        const config_setting_t *c = config_setting_get_elem(root, (unsigned)i);
        if (c != seed)
            st = read_top(P, c);
    }
    const config_setting_t *rnd = config_lookup(cfg, "random");
    if (!st && rnd)
        st = read_random(P, rnd);
    const config_setting_t *col = config_lookup(cfg, "collect");
    if (!st && !col)
        st = fail(P, NULL, MRS_EINVAL,
                  "'collect' is missing: name the figures of merit (key paths of the cases' "
                  "summary.json)");
    if (!st)
        st = read_collect(P, col);
    return st;
}

/* ---- the file --------------------------------------------------------------------------- */

static mrs_status read_text(mrs_sweep *s, mrs_error *err)
{
    FILE *f = fopen(s->path, "rb");
    if (!f)
        return mrs_error_set(err, errno == ENOENT ? MRS_ENOTFOUND : MRS_EIO,
                             "%s: cannot open the study file: %s", s->path, strerror(errno));
    size_t cap = 4096, len = 0;
    char *t = mrs_malloc(cap);
    mrs_status st = t ? MRS_OK : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    while (!st) {
        if (len + 1 >= cap) {
            char *nt = cap >= MAX_TEXT ? NULL : mrs_realloc(t, 2 * cap);
            if (!nt) {
                st = cap >= MAX_TEXT ? mrs_error_set(err, MRS_EFORMAT, "%s: larger than %d MB",
                                                     s->path, MAX_TEXT >> 20)
                                     : mrs_error_set(err, MRS_ENOMEM, "out of memory");
                break;
            }
            t = nt;
            cap *= 2;
        }
        size_t got = fread(t + len, 1, cap - 1 - len, f);
        len += got;
        if (got == 0)
            break;
    }
    if (!st && ferror(f))
        st = mrs_error_set(err, MRS_EIO, "%s: cannot read the study file", s->path);
    fclose(f);
    if (!st && memchr(t, '\0', len))
        st = mrs_error_set(err, MRS_EFORMAT, "%s: a NUL byte in a study file", s->path);
    if (st) {
        mrs_free(t);
        return st;
    }
    t[len] = '\0';
    s->text = t;
    s->text_len = len;
    return MRS_OK;
}

static char *dir_of(const char *path)
{
    const char *sl = strrchr(path, '/');
    if (!sl)
        return mrs_strdup(".");
    size_t n = sl == path ? 1 : (size_t)(sl - path);
    char *d = mrs_malloc(n + 1);
    if (d) {
        memcpy(d, path, n);
        d[n] = '\0';
    }
    return d;
}

mrs_status sw_study_expand(mrs_sweep *s, mrs_error *err);
mrs_status sw_study_check(mrs_sweep *s, mrs_error *err);

mrs_sweep *mrs_sweep_load(const char *path, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_library_init();
    if (!path) {
        mrs_error_set(err, MRS_EINVAL, "sweep: NULL study file");
        return NULL;
    }
    mrs_sweep *s = mrs_calloc(1, sizeof *s);
    if (!s) {
        mrs_error_set(err, MRS_ENOMEM, "out of memory");
        return NULL;
    }
    s->seed = 1;
    s->replicates = 1;
    s->draws = 1;
    s->path = mrs_strdup(path);
    s->base_dir = s->path ? dir_of(path) : NULL;
    mrs_status st = s->base_dir ? read_text(s, err) : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (!st) {
        config_t cfg;
        config_init(&cfg);
        /* a UTF-8 byte order mark (Windows editors write one) is no syntax */
        const int bom = s->text_len >= 3 && (unsigned char)s->text[0] == 0xEF &&
                        (unsigned char)s->text[1] == 0xBB && (unsigned char)s->text[2] == 0xBF;
        if (config_read_string(&cfg, s->text + (bom ? 3 : 0)) != CONFIG_TRUE) {
            st = mrs_error_set(err, MRS_EFORMAT, "%s:%d: %s", path, config_error_line(&cfg),
                               config_error_text(&cfg) ? config_error_text(&cfg)
                                                       : "syntax error");
        } else {
            s->random_seed = s->seed;
            parse P = {s, path, err};
            st = read_all(&P, &cfg);
        }
        config_destroy(&cfg);
    }
    if (!st)
        st = sw_study_expand(s, err);
    if (!st)
        st = sw_study_check(s, err);
    if (st) {
        mrs_sweep_destroy(s);
        return NULL;
    }
    return s;
}

void mrs_sweep_destroy(mrs_sweep *s)
{
    if (!s)
        return;
    for (size_t i = 0; i < s->n_base; i++) {
        mrs_free(s->base[i].key);
        sw_value_free(&s->base[i].value);
    }
    mrs_free(s->base);
    for (size_t a = 0; a < s->n_axes; a++) {
        for (size_t i = 0; s->axes[a].values && i < s->axes[a].n; i++) {
            sw_value_free(&s->axes[a].values[i]);
            if (s->axes[a].texts)
                mrs_free(s->axes[a].texts[i]);
        }
        mrs_free(s->axes[a].values);
        mrs_free(s->axes[a].texts);
        mrs_free(s->axes[a].key);
        mrs_free(s->axes[a].column);
    }
    mrs_free(s->axes);
    for (size_t k = 0; k < s->n_merits; k++) {
        mrs_free(s->merits[k].name);
        mrs_free(s->merits[k].path);
    }
    mrs_free(s->merits);
    for (size_t i = 0; s->ids && i < s->n_cases; i++)
        mrs_free(s->ids[i]);
    mrs_free(s->ids);
    mrs_free(s->base_in);
    mrs_free(s->text);
    mrs_free(s->base_dir);
    mrs_free(s->path);
    mrs_free(s);
}
