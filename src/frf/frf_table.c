/* FRF tables (frf.h): construction, checks, and the table of an
 * identification. */
#include "mrsusp/frf.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "frf_internal.h"
#include "mrsusp/alloc.h"

void mrs_frf_free(mrs_frf *t)
{
    if (!t)
        return;
    mrs_free(t->f);
    mrs_free(t->H);
    mrs_free(t->coherence);
    mrs_free(t->valid);
    mrs_free(t->removed);
    mrs_free(t->cond);
    for (size_t b = 0; b < MRS_FRF_MAX_INPUTS; b++) {
        mrs_free(t->input_names[b]);
        mrs_free(t->input_units[b]);
    }
    for (size_t o = 0; o < MRS_FRF_MAX_OUTPUTS; o++) {
        mrs_free(t->output_names[o]);
        mrs_free(t->output_units[o]);
    }
    for (size_t i = 0; i < t->n_meta; i++) {
        mrs_free(t->meta_keys[i]);
        mrs_free(t->meta_values[i]);
    }
    mrs_free(t->meta_keys);
    mrs_free(t->meta_values);
    mrs_free(t->source);
    mrs_free(t);
}

mrs_status mrs_frf_alloc(size_t m, size_t p, size_t nf, mrs_frf **out, mrs_error *err)
{
    if (!out)
        return mrs_error_set(err, MRS_EINVAL, "FRF table: NULL result");
    *out = NULL;
    if (m < 1 || m > MRS_FRF_MAX_INPUTS || p < 1 || p > MRS_FRF_MAX_OUTPUTS || nf < 1)
        return mrs_error_set(err, MRS_EINVAL,
                             "FRF table: %zu inputs (1..%d), %zu outputs (1..%d), %zu bins (>= 1)",
                             m, MRS_FRF_MAX_INPUTS, p, MRS_FRF_MAX_OUTPUTS, nf);
    if (nf > ((size_t)1 << 40) / (m * p))
        return mrs_error_set(err, MRS_EINVAL, "FRF table: %zu bins are too many", nf);
    mrs_frf *t = mrs_calloc(1, sizeof *t);
    if (!t)
        return mrs_error_set(err, MRS_ENOMEM, "FRF table: out of memory");
    t->m = m;
    t->p = p;
    t->nf = nf;
    t->has_phase = 1;
    t->f = mrs_calloc(nf, sizeof *t->f);
    t->H = mrs_calloc(m * p * nf, sizeof *t->H);
    t->coherence = mrs_malloc(p * nf * sizeof *t->coherence);
    t->valid = mrs_malloc(nf);
    t->removed = mrs_calloc(nf, 1);
    t->cond = mrs_malloc(nf * sizeof *t->cond);
    int ok = t->f && t->H && t->coherence && t->valid && t->removed && t->cond;
    for (size_t b = 0; ok && b < m; b++)
        ok = (t->input_names[b] = mrs_strdup("")) && (t->input_units[b] = mrs_strdup(""));
    for (size_t o = 0; ok && o < p; o++)
        ok = (t->output_names[o] = mrs_strdup("")) && (t->output_units[o] = mrs_strdup(""));
    if (!ok) {
        mrs_frf_free(t);
        return mrs_error_set(err, MRS_ENOMEM, "FRF table: out of memory for %zu bins", nf);
    }
    for (size_t i = 0; i < p * nf; i++)
        t->coherence[i] = NAN;
    memset(t->valid, 1, nf);
    for (size_t k = 0; k < nf; k++)
        t->cond[k] = NAN;
    *out = t;
    return MRS_OK;
}

/* Replace *slot by a copy of @p s (NULL: ""). */
static mrs_status set_string(char **slot, const char *s, mrs_error *err)
{
    char *d = mrs_strdup(s ? s : "");
    if (!d)
        return mrs_error_set(err, MRS_ENOMEM, "FRF table: out of memory");
    mrs_free(*slot);
    *slot = d;
    return MRS_OK;
}

mrs_status mrs_frf_set_input(mrs_frf *t, size_t b, const char *name, const char *unit,
                             mrs_error *err)
{
    if (!t || b >= t->m)
        return mrs_error_set(err, MRS_EINVAL, "FRF table: no input %zu", b);
    mrs_status st = set_string(&t->input_names[b], name, err);
    return st ? st : set_string(&t->input_units[b], unit, err);
}

mrs_status mrs_frf_set_output(mrs_frf *t, size_t o, const char *name, const char *unit,
                              mrs_error *err)
{
    if (!t || o >= t->p)
        return mrs_error_set(err, MRS_EINVAL, "FRF table: no output %zu", o);
    mrs_status st = set_string(&t->output_names[o], name, err);
    return st ? st : set_string(&t->output_units[o], unit, err);
}

const char *mrs_frf_meta(const mrs_frf *t, const char *key)
{
    for (size_t i = 0; t && key && i < t->n_meta; i++)
        if (strcmp(t->meta_keys[i], key) == 0)
            return t->meta_values[i];
    return NULL;
}

mrs_status mrs_frf_set_meta(mrs_frf *t, const char *key, const char *value, mrs_error *err)
{
    if (!t || !key || !value)
        return mrs_error_set(err, MRS_EINVAL, "FRF table metadata: NULL argument");
    for (size_t i = 0; i < t->n_meta; i++)
        if (strcmp(t->meta_keys[i], key) == 0)
            return set_string(&t->meta_values[i], value, err);
    /* Grown one at a time: a table has a dozen entries. */
    char **k = mrs_realloc(t->meta_keys, (t->n_meta + 1) * sizeof *k);
    if (k)
        t->meta_keys = k;
    char **v = k ? mrs_realloc(t->meta_values, (t->n_meta + 1) * sizeof *v) : NULL;
    if (v)
        t->meta_values = v;
    char *kd = v ? mrs_strdup(key) : NULL, *vd = kd ? mrs_strdup(value) : NULL;
    if (!vd) {
        mrs_free(kd);
        return mrs_error_set(err, MRS_ENOMEM, "FRF table metadata: out of memory");
    }
    t->meta_keys[t->n_meta] = kd;
    t->meta_values[t->n_meta] = vd;
    t->n_meta++;
    return MRS_OK;
}

int mrs_frf_reserved_key(const char *key)
{
    static const char *const R[] = {"inputs",       "output", "outputs", "input_units",
                                    "output_units", "units"};
    for (size_t i = 0; i < sizeof R / sizeof R[0]; i++)
        if (strcmp(key, R[i]) == 0)
            return 1;
    return 0;
}

/* ---- validation ------------------------------------------------------------- */

static int has_any(const char *s, const char *set)
{
    return strpbrk(s, set) != NULL;
}

static int outer_blank(const char *s)
{
    size_t n = strlen(s);
    return n && (s[0] == ' ' || s[0] == '\t' || s[n - 1] == ' ' || s[n - 1] == '\t');
}

/* A channel name goes into column names and a comma-separated list. */
static mrs_status check_name(const char *what, size_t i, const char *name, int may_be_empty,
                             mrs_error *err)
{
    if (!name || (!name[0] && !may_be_empty))
        return mrs_error_set(err, MRS_EINVAL, "FRF table: %s %zu has no name", what, i + 1);
    if (has_any(name, ",\"[]\r\n") || outer_blank(name))
        return mrs_error_set(err, MRS_EINVAL,
                             "FRF table: %s name '%s' cannot be a column name (no , \" [ ] line "
                             "ends or outer blanks)",
                             what, name);
    return MRS_OK;
}

static mrs_status check_unit(const char *what, const char *name, const char *unit,
                             mrs_error *err)
{
    if (!unit || has_any(unit, ",\r\n") || outer_blank(unit))
        return mrs_error_set(err, MRS_EINVAL,
                             "FRF table: unit '%s' of %s '%s' cannot be listed (no , line ends or "
                             "outer blanks)",
                             unit ? unit : "(null)", what, name);
    return MRS_OK;
}

static mrs_status check_channels(const mrs_frf *t, mrs_error *err)
{
    mrs_status st = MRS_OK;
    for (size_t b = 0; b < t->m && !st; b++) {
        st = check_name("input", b, t->input_names[b], 0, err);
        if (!st)
            st = check_unit("input", t->input_names[b], t->input_units[b], err);
        for (size_t a = 0; a < b && !st; a++)
            if (strcmp(t->input_names[a], t->input_names[b]) == 0)
                st = mrs_error_set(err, MRS_EINVAL, "FRF table: input '%s' is listed twice",
                                   t->input_names[b]);
    }
    for (size_t o = 0; o < t->p && !st; o++) {
        st = check_name("output", o, t->output_names[o], t->p == 1, err);
        if (!st)
            st = check_unit("output", t->output_names[o], t->output_units[o], err);
        for (size_t a = 0; a < o && !st; a++)
            if (strcmp(t->output_names[a], t->output_names[o]) == 0)
                st = mrs_error_set(err, MRS_EINVAL, "FRF table: output '%s' is listed twice",
                                   t->output_names[o]);
    }
    return st;
}

static mrs_status check_meta(const mrs_frf *t, mrs_error *err)
{
    for (size_t i = 0; i < t->n_meta; i++) {
        const char *k = t->meta_keys[i], *v = t->meta_values[i];
        if (!k || !k[0] || has_any(k, "=#\r\n") || outer_blank(k))
            return mrs_error_set(err, MRS_EINVAL,
                                 "FRF table: metadata key '%s' cannot be written (non-empty, no "
                                 "= # line ends or outer blanks)",
                                 k ? k : "(null)");
        if (mrs_frf_reserved_key(k))
            return mrs_error_set(err, MRS_EINVAL,
                                 "FRF table: metadata key '%s' is the writer's own (it comes from "
                                 "the table's channels)",
                                 k);
        if (!v || has_any(v, "\r\n"))
            return mrs_error_set(err, MRS_EINVAL,
                                 "FRF table: metadata '%s' has a line end in its value", k);
    }
    return MRS_OK;
}

static mrs_status check_values(const mrs_frf *t, mrs_error *err)
{
    for (size_t k = 0; k < t->nf; k++) {
        if (!isfinite(t->f[k]) || (k > 0 && !(t->f[k] > t->f[k - 1])))
            return mrs_error_set(err, MRS_EINVAL,
                                 "FRF table: frequency %zu (%g Hz) is not finite or does not "
                                 "increase",
                                 k, t->f[k]);
        for (size_t o = 0; o < t->p; o++) {
            double c = t->coherence[o * t->nf + k];
            if (!isfinite(c) && !isnan(c))
                return mrs_error_set(err, MRS_EINVAL,
                                     "FRF table: coherence at %g Hz is infinite", t->f[k]);
        }
    }
    for (size_t i = 0; i < t->m * t->p * t->nf; i++) {
        double complex z = t->H[i];
        if (!isfinite(creal(z)) || !isfinite(cimag(z)) ||
            (!t->has_phase && (cimag(z) != 0.0 || !(creal(z) >= 0.0))))
            return mrs_error_set(err, MRS_EINVAL,
                                 "FRF table: H at %g Hz is not finite (or, without phase, not a "
                                 "magnitude)",
                                 t->f[i % t->nf]);
    }
    return MRS_OK;
}

mrs_status mrs_frf_validate(const mrs_frf *t, mrs_error *err)
{
    if (!t || !t->f || !t->H || !t->coherence || !t->valid || !t->removed || !t->cond)
        return mrs_error_set(err, MRS_EINVAL, "FRF table: NULL table or array");
    if (t->m < 1 || t->m > MRS_FRF_MAX_INPUTS || t->p < 1 || t->p > MRS_FRF_MAX_OUTPUTS ||
        t->nf < 1)
        return mrs_error_set(err, MRS_EINVAL, "FRF table: %zu inputs, %zu outputs, %zu bins", t->m,
                             t->p, t->nf);
    mrs_status st = check_channels(t, err);
    if (!st)
        st = check_meta(t, err);
    if (!st)
        st = check_values(t, err);
    return st;
}

/* ---- the table of an identification ----------------------------------------------- */

/* A number with 17 significant digits (exact; "nan" for NaN). */
static mrs_status meta_num(mrs_frf *t, const char *key, double x, mrs_error *err)
{
    char buf[64];
    snprintf(buf, sizeof buf, "%.17g", x);
    return mrs_frf_set_meta(t, key, buf, err);
}

static mrs_status meta_size(mrs_frf *t, const char *key, size_t x, mrs_error *err)
{
    char buf[32];
    snprintf(buf, sizeof buf, "%zu", x);
    return mrs_frf_set_meta(t, key, buf, err);
}

/* The metadata an identification's frf.csv has always carried (frf.h). */
static mrs_status ident_meta(mrs_frf *t, const mrs_ident_result *r, const mrs_recording *rec,
                             const char *command, mrs_error *err)
{
    mrs_status st = mrs_frf_set_meta(t, "mrsusp_version", mrs_version(), err);
    if (!st && command)
        st = mrs_frf_set_meta(t, "command", command, err);
    if (!st && rec && mrs_recording_source(rec))
        st = mrs_frf_set_meta(t, "source", mrs_recording_source(rec), err);
    if (!st && rec && mrs_recording_meta(rec, "seed"))
        st = mrs_frf_set_meta(t, "seed", mrs_recording_meta(rec, "seed"), err);
    if (!st)
        st = meta_num(t, "fs", r->fs, err);
    if (!st)
        st = meta_num(t, "window_start_s", r->window_start, err);
    if (!st)
        st = meta_num(t, "window_length_s", r->window_length, err);
    if (!st)
        st = meta_num(t, "f0_hz", r->f0, err);
    if (!st)
        st = meta_size(t, "nperseg", r->nperseg, err);
    if (!st)
        st = meta_size(t, "noverlap", r->noverlap, err);
    if (!st)
        st = meta_size(t, "nfft", r->nfft, err);
    return st;
}

/* A recording's unit string as a list entry: separators and line ends
 * become blanks, outer blanks go (units are text for people). */
static mrs_status set_unit_clean(char **slot, const char *unit, mrs_error *err)
{
    mrs_status st = set_string(slot, unit, err);
    if (st)
        return st;
    char *u = *slot;
    for (char *c = u; *c; c++)
        if (*c == ',' || *c == '\r' || *c == '\n')
            *c = ' ';
    size_t a = strspn(u, " \t"), n = strlen(u);
    while (n > a && (u[n - 1] == ' ' || u[n - 1] == '\t'))
        n--;
    memmove(u, u + a, n - a);
    u[n - a] = '\0';
    return MRS_OK;
}

mrs_status mrs_frf_from_ident(const mrs_ident_result *r, const mrs_recording *rec,
                              const char *command, mrs_frf **out, mrs_error *err)
{
    if (!out)
        return mrs_error_set(err, MRS_EINVAL, "FRF table of an identification: NULL result");
    *out = NULL;
    if (!r || !r->h1)
        return mrs_error_set(err, MRS_EINVAL, "FRF table of an identification: NULL argument");
    const mrs_h1_result *h = r->h1;
    mrs_frf *t = NULL;
    mrs_status st = mrs_frf_alloc(r->m, h->p, h->nf, &t, err);
    if (st)
        return st;
    memcpy(t->f, h->f, h->nf * sizeof *t->f);
    memcpy(t->H, h->H, r->m * h->p * h->nf * sizeof *t->H);
    memcpy(t->coherence, h->coherence, h->p * h->nf * sizeof *t->coherence);
    memcpy(t->valid, h->valid, h->nf);
    memcpy(t->cond, h->cond, h->nf * sizeof *t->cond);
    for (size_t k = 0; k < h->nf; k++)
        t->removed[k] = (unsigned char)mrs_ident_bin_removed(r, k);
    for (size_t b = 0; b < r->m && !st; b++) {
        st = set_string(&t->input_names[b], r->input_names[b], err);
        if (!st)
            st = set_unit_clean(&t->input_units[b], r->input_units[b], err);
    }
    if (!st)
        st = set_string(&t->output_names[0], r->output_name, err);
    if (!st)
        st = set_unit_clean(&t->output_units[0], r->output_unit, err);
    if (!st)
        st = ident_meta(t, r, rec, command, err);
    if (st) {
        mrs_frf_free(t);
        return st;
    }
    *out = t;
    return MRS_OK;
}
