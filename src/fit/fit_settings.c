/* Fit settings: defaults, the fitted subset, bounds and excluded bands
 * (SPEC §6, keys of §3.9). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "fit_internal.h"
#include "mrsusp/fit.h"

/* The paper's subset (sec. 4.3): see fit.h for why c_t and c_us are groups and
 * the front k_t are separate. */
static const char *const PAPER_KEYS[] = {"c_ge",   "c_re",   "c_t",      "c_us",  "k_t_fr",
                                         "k_t_fl", "f_res",  "zeta_res", "g_res"};

static void set_key(mrs_fit_spec *sp, const char *key)
{
    snprintf(sp->key, sizeof sp->key, "%s", key);
    sp->lo = NAN;
    sp->hi = NAN;
}

void mrs_fit_settings_default(mrs_fit_settings *s)
{
    memset(s, 0, sizeof *s);
    s->n_params = sizeof PAPER_KEYS / sizeof PAPER_KEYS[0];
    for (size_t i = 0; i < s->n_params; i++)
        set_key(&s->params[i], PAPER_KEYS[i]);
    s->bound_factor = 3.0;
    s->f_lo = 1.0;
    s->f_hi = 25.0;
    s->exclude_harmonics = 1;
    s->n_bands = 0;
    mrs_ident_settings_default(&s->ident);
    mrs_sim_config_default(&s->sim);
    s->sim.record_truth = 0;
    s->sim.record_tires = 0;
    s->sim_decimate = 0; /* automatic: mrs_fit_sim_decimate() */
    s->drive = MRS_DRIVE_AUTO;
    s->lead_in = -1.0;
    s->phase_source = MRS_FIT_PHASE_AUTO;
    s->phase_offset = 0.0;
    s->method = MRS_FIT_BOBYQA;
    s->global = MRS_FIT_GLOBAL_NONE;
    s->global_maxeval = 200;
    s->starts = 1;
    s->maxeval = 400;
    s->maxtime = 0.0;
    s->xtol = 1e-4;
    s->ftol = 1e-10;
    s->fd_step = 1e-4;
    s->initial_step = 0.2;
    s->seed = 1;
    s->threads = 0;
    s->progress.fn = NULL;
    s->progress.user = NULL;
}

/* ---- names ---------------------------------------------------------------- */

static const char *const METHOD_NAMES[] = {"bobyqa", "sbplx", "neldermead", "cobyla", "lbfgs",
                                           "mma"};
static const char *const GLOBAL_NAMES[] = {"none", "crs2", "isres", "direct"};

mrs_status mrs_fit_method_parse(const char *name, mrs_fit_method *out, mrs_error *err)
{
    for (size_t i = 0; i < sizeof METHOD_NAMES / sizeof METHOD_NAMES[0]; i++)
        if (name && strcasecmp(name, METHOD_NAMES[i]) == 0) {
            *out = (mrs_fit_method)i;
            return MRS_OK;
        }
    return mrs_error_set(err, MRS_EINVAL,
                         "unknown fit method '%s' (bobyqa, sbplx, neldermead, cobyla, lbfgs, mma)",
                         name ? name : "");
}

const char *mrs_fit_method_name(mrs_fit_method m)
{
    return (unsigned)m < sizeof METHOD_NAMES / sizeof METHOD_NAMES[0] ? METHOD_NAMES[m] : "?";
}

mrs_status mrs_fit_global_parse(const char *name, mrs_fit_global *out, mrs_error *err)
{
    for (size_t i = 0; i < sizeof GLOBAL_NAMES / sizeof GLOBAL_NAMES[0]; i++)
        if (name && strcasecmp(name, GLOBAL_NAMES[i]) == 0) {
            *out = (mrs_fit_global)i;
            return MRS_OK;
        }
    return mrs_error_set(err, MRS_EINVAL,
                         "unknown global method '%s' (none, crs2, isres, direct)",
                         name ? name : "");
}

const char *mrs_fit_global_name(mrs_fit_global g)
{
    return (unsigned)g < sizeof GLOBAL_NAMES / sizeof GLOBAL_NAMES[0] ? GLOBAL_NAMES[g] : "?";
}

/* ---- keys ----------------------------------------------------------------- */

mrs_status mrs_fit_resolve_key(const char *key, fit_key *out, mrs_error *err)
{
    mrs_params p;
    mrs_params_default(&p);
    memset(out, 0, sizeof *out);
    if (!key || !key[0])
        return mrs_error_set(err, MRS_EINVAL, "empty parameter key");
    char members[MRS_PARAMS_MAX_MEMBERS][MRS_PARAMS_KEY_SIZE];
    size_t n = 0;
    if (mrs_params_members(key, members, &n, NULL) != MRS_OK || n > MRS_FIT_MAX_MEMBERS)
        return mrs_error_set(err, MRS_ENOTFOUND,
                             "unknown parameter '%s' (see 'mrsusp params --keys' for the keys)",
                             key);
    for (size_t j = 0; j < n; j++) {
        double *m = mrs_params_ref(&p, members[j]);
        if (!m)
            return mrs_error_set(err, MRS_ENOTFOUND, "unknown parameter '%s'", members[j]);
        out->offset[j] = (size_t)((char *)m - (char *)&p);
        snprintf(out->member[j], sizeof out->member[j], "%s", members[j]);
    }
    out->n = n;
    return MRS_OK;
}

static mrs_status check_overlap(const mrs_fit_settings *s, mrs_error *err)
{
    fit_key a, b;
    for (size_t i = 0; i < s->n_params; i++) {
        mrs_status st = mrs_fit_resolve_key(s->params[i].key, &a, err);
        if (st)
            return st;
        for (size_t j = 0; j < i; j++) {
            mrs_fit_resolve_key(s->params[j].key, &b, NULL);
            for (size_t x = 0; x < a.n; x++)
                for (size_t y = 0; y < b.n; y++)
                    if (a.offset[x] == b.offset[y])
                        return mrs_error_set(
                            err, MRS_EINVAL,
                            "fitted parameters '%s' and '%s' both vary %s: give each once",
                            s->params[j].key, s->params[i].key, a.member[x]);
        }
    }
    return MRS_OK;
}

mrs_status mrs_fit_set_params(mrs_fit_settings *s, const char *list, mrs_error *err)
{
    mrs_fit_settings t = *s;
    t.n_params = 0;
    const char *p = list ? list : "";
    while (*p) {
        while (*p == ' ' || *p == ',')
            p++;
        if (!*p)
            break;
        const char *e = p;
        while (*e && *e != ',' && *e != ' ')
            e++;
        size_t len = (size_t)(e - p);
        if (t.n_params >= MRS_FIT_MAX_PARAMS)
            return mrs_error_set(err, MRS_EINVAL, "at most %d fitted parameters",
                                 MRS_FIT_MAX_PARAMS);
        char key[MRS_FIT_KEY_SIZE];
        if (len >= sizeof key)
            return mrs_error_set(err, MRS_ENOTFOUND, "unknown parameter '%.*s'", (int)len, p);
        memcpy(key, p, len);
        key[len] = '\0';
        fit_key fk;
        mrs_status st = mrs_fit_resolve_key(key, &fk, err);
        if (st)
            return st;
        set_key(&t.params[t.n_params++], key);
        p = e;
    }
    if (t.n_params == 0)
        return mrs_error_set(err, MRS_EINVAL, "no parameter to fit in '%s'", list ? list : "");
    mrs_status st = check_overlap(&t, err);
    if (st)
        return st;
    *s = t;
    return MRS_OK;
}

/* Strict number: the whole text. Empty → NaN (default). */
static int parse_num(const char *s, size_t len, double *out)
{
    char buf[64];
    while (len && (*s == ' ')) {
        s++;
        len--;
    }
    while (len && s[len - 1] == ' ')
        len--;
    if (len == 0) {
        *out = NAN;
        return 0;
    }
    if (len >= sizeof buf)
        return -1;
    memcpy(buf, s, len);
    buf[len] = '\0';
    if (strcasecmp(buf, "inf") == 0 || strcasecmp(buf, "+inf") == 0) {
        *out = INFINITY;
        return 0;
    }
    char *end;
    errno = 0;
    double x = strtod(buf, &end);
    if (end == buf || *end != '\0' || errno == ERANGE || !isfinite(x))
        return -1;
    *out = x;
    return 0;
}

mrs_status mrs_fit_set_bounds(mrs_fit_settings *s, const char *a, mrs_error *err)
{
    const char *eq = a ? strchr(a, '=') : NULL;
    if (!eq || eq == a)
        return mrs_error_set(err, MRS_EINVAL, "bounds '%s': expected KEY=LO:HI", a ? a : "");
    size_t klen = (size_t)(eq - a);
    const char *colon = strchr(eq + 1, ':');
    if (!colon)
        return mrs_error_set(err, MRS_EINVAL, "bounds '%s': expected KEY=LO:HI", a);
    double lo, hi;
    if (parse_num(eq + 1, (size_t)(colon - eq - 1), &lo) ||
        parse_num(colon + 1, strlen(colon + 1), &hi) || isinf(lo) || isinf(hi))
        return mrs_error_set(err, MRS_EINVAL, "bounds '%s': LO and HI must be finite numbers", a);
    if (!isnan(lo) && !isnan(hi) && !(lo < hi))
        return mrs_error_set(err, MRS_EINVAL, "bounds '%s': LO must be below HI", a);
    for (size_t i = 0; i < s->n_params; i++)
        if (strlen(s->params[i].key) == klen && strncmp(s->params[i].key, a, klen) == 0) {
            s->params[i].lo = lo;
            s->params[i].hi = hi;
            return MRS_OK;
        }
    char key[MRS_FIT_KEY_SIZE];
    snprintf(key, sizeof key, "%.*s", (int)(klen < sizeof key ? klen : sizeof key - 1), a);
    fit_key fk;
    if (mrs_fit_resolve_key(key, &fk, NULL) != MRS_OK)
        return mrs_error_set(err, MRS_ENOTFOUND, "bounds '%s': unknown parameter '%s'", a, key);
    return mrs_error_set(err, MRS_ENOTFOUND,
                         "bounds '%s': '%s' is not among the fitted parameters (add it to "
                         "--fit-params)",
                         a, key);
}

mrs_status mrs_fit_add_band(mrs_fit_settings *s, const char *spec, mrs_error *err)
{
    if (!spec)
        return mrs_error_set(err, MRS_EINVAL, "excluded band: no text");
    if (s->n_bands >= MRS_FIT_MAX_BANDS)
        return mrs_error_set(err, MRS_EINVAL, "at most %d excluded bands", MRS_FIT_MAX_BANDS);
    const char *at = strchr(spec, '@');
    size_t len = at ? (size_t)(at - spec) : strlen(spec);
    const char *colon = memchr(spec, ':', len);
    double lo, hi;
    if (!colon || parse_num(spec, (size_t)(colon - spec), &lo) ||
        parse_num(colon + 1, len - (size_t)(colon - spec) - 1, &hi) || isnan(lo) || isnan(hi) ||
        isinf(lo) || !(lo >= 0.0) || !(hi > lo))
        return mrs_error_set(err, MRS_EINVAL,
                             "excluded band '%s': expected LO:HI[@r|@l] in Hz with 0 <= LO < HI",
                             spec);
    unsigned paths = 0;
    if (at) {
        for (const char *c = at + 1; *c; c++) {
            if (*c == 'r' || *c == 'R')
                paths |= 1u;
            else if (*c == 'l' || *c == 'L')
                paths |= 2u;
            else
                return mrs_error_set(err, MRS_EINVAL,
                                     "excluded band '%s': path must be r, l or rl after '@'",
                                     spec);
        }
        if (!paths)
            return mrs_error_set(err, MRS_EINVAL,
                                 "excluded band '%s': path must be r, l or rl after '@'", spec);
    }
    s->bands[s->n_bands++] = (mrs_fit_band){lo, hi, paths};
    return MRS_OK;
}

mrs_status mrs_fit_add_paper_bands(mrs_fit_settings *s, mrs_error *err)
{
    if (s->n_bands + 2 > MRS_FIT_MAX_BANDS)
        return mrs_error_set(err, MRS_EINVAL, "at most %d excluded bands", MRS_FIT_MAX_BANDS);
    /* Paper sec. 4.3: resonances the model does not reproduce. */
    s->bands[s->n_bands++] = (mrs_fit_band){21.5, INFINITY, 1u};
    s->bands[s->n_bands++] = (mrs_fit_band){14.5, 18.0, 2u};
    return MRS_OK;
}

/* ---- simulator settings from a simulated recording ------------------------ */

