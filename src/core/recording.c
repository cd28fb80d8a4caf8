#include "mrsusp/recording.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"

typedef struct channel {
    char *name;
    char *unit;
    double *data;
    int view; /* data lives in memory held by the recording (a mapped file), not owned */
} channel;

typedef struct meta {
    char *key;
    char *value;
} meta;

struct mrs_recording {
    double fs;
    size_t n;
    channel *ch;
    size_t nch, capch;
    meta *md;
    size_t nmd, capmd;
    char *source;
    double t0; /* time of sample 0 in the file's own axis [s] */
    /* what the channel views live in (mrs_recording_hold), released last */
    void *held;
    void (*release)(void *held);
};

mrs_recording *mrs_recording_create(double fs, size_t n, mrs_error *err)
{
    if (!(fs > 0.0) || !isfinite(fs)) {
        mrs_error_set(err, MRS_EINVAL, "sample rate must be positive and finite (got %g Hz)", fs);
        return NULL;
    }
    mrs_recording *r = mrs_calloc(1, sizeof *r);
    if (!r) {
        mrs_error_set(err, MRS_ENOMEM, "out of memory creating a recording");
        return NULL;
    }
    r->fs = fs;
    r->n = n;
    return r;
}

void mrs_recording_destroy(mrs_recording *r)
{
    if (!r)
        return;
    for (size_t k = 0; k < r->nch; k++) {
        mrs_free(r->ch[k].name);
        mrs_free(r->ch[k].unit);
        if (!r->ch[k].view)
            mrs_free(r->ch[k].data);
    }
    for (size_t k = 0; k < r->nmd; k++) {
        mrs_free(r->md[k].key);
        mrs_free(r->md[k].value);
    }
    mrs_free(r->ch);
    mrs_free(r->md);
    mrs_free(r->source);
    if (r->release)
        r->release(r->held);
    mrs_free(r);
}

double mrs_recording_fs(const mrs_recording *r) { return r->fs; }
size_t mrs_recording_length(const mrs_recording *r) { return r->n; }
size_t mrs_recording_channel_count(const mrs_recording *r) { return r->nch; }

const char *mrs_recording_channel_name(const mrs_recording *r, size_t k)
{
    return k < r->nch ? r->ch[k].name : NULL;
}
const char *mrs_recording_channel_unit(const mrs_recording *r, size_t k)
{
    return k < r->nch ? r->ch[k].unit : NULL;
}
mrs_status mrs_recording_set_unit(mrs_recording *r, size_t k, const char *unit, mrs_error *err)
{
    if (!r || k >= r->nch)
        return mrs_error_set(err, MRS_EINVAL, "set unit: no channel %zu", k);
    char *u = mrs_strdup(unit ? unit : "");
    if (!u)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_free(r->ch[k].unit);
    r->ch[k].unit = u;
    return MRS_OK;
}

double *mrs_recording_channel_data(mrs_recording *r, size_t k)
{
    return k < r->nch ? r->ch[k].data : NULL;
}
const double *mrs_recording_channel_data_const(const mrs_recording *r, size_t k)
{
    return k < r->nch ? r->ch[k].data : NULL;
}

long mrs_recording_find(const mrs_recording *r, const char *name)
{
    if (!r || !name)
        return -1;
    for (size_t k = 0; k < r->nch; k++)
        if (strcmp(r->ch[k].name, name) == 0)
            return (long)k;
    return -1;
}

const double *mrs_recording_get(const mrs_recording *r, const char *name)
{
    long k = mrs_recording_find(r, name);
    return k < 0 ? NULL : r->ch[k].data;
}

/* A channel over @p data, owned or a view; @p data is left alone on error. */
static mrs_status add_storage(mrs_recording *r, const char *name, const char *unit, double *data,
                              int view, mrs_error *err)
{
    if (!r || !name || !name[0] || !data) {
        return mrs_error_set(err, MRS_EINVAL, "channel needs a non-empty name and data");
    }
    if (mrs_recording_find(r, name) >= 0) {
        return mrs_error_set(err, MRS_EINVAL, "%s%sduplicate channel name '%s'",
                             r->source ? r->source : "", r->source ? ": " : "", name);
    }
    if (r->nch == r->capch) {
        size_t cap = r->capch ? 2 * r->capch : 16;
        channel *nc = mrs_realloc(r->ch, cap * sizeof *nc);
        if (!nc) {
                return mrs_error_set(err, MRS_ENOMEM, "out of memory adding channel '%s'", name);
        }
        r->ch = nc;
        r->capch = cap;
    }
    char *nm = mrs_strdup(name);
    char *un = mrs_strdup(unit ? unit : "");
    if (!nm || !un) {
        mrs_free(nm);
        mrs_free(un);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory adding channel '%s'", name);
    }
    r->ch[r->nch++] = (channel){nm, un, data, view};
    return MRS_OK;
}

mrs_status mrs_recording_adopt_channel(mrs_recording *r, const char *name, const char *unit,
                                       double *data, mrs_error *err)
{
    mrs_status st = add_storage(r, name, unit, data, 0, err);
    if (st)
        mrs_free(data);
    return st;
}

mrs_status mrs_recording_view_channel(mrs_recording *r, const char *name, const char *unit,
                                      double *data, mrs_error *err)
{
    return add_storage(r, name, unit, data, 1, err);
}

mrs_status mrs_recording_hold(mrs_recording *r, void *held, void (*release)(void *held),
                              mrs_error *err)
{
    if (!r || !release)
        return mrs_error_set(err, MRS_EINVAL, "mrs_recording_hold: NULL %s",
                             !r ? "recording" : "release");
    if (r->release)
        return mrs_error_set(err, MRS_EINVAL, "mrs_recording_hold: the recording holds memory "
                                              "already");
    r->held = held;
    r->release = release;
    return MRS_OK;
}

mrs_status mrs_recording_add_channel(mrs_recording *r, const char *name, const char *unit,
                                     const double *data, double **out, mrs_error *err)
{
    if (!r)
        return mrs_error_set(err, MRS_EINVAL, "NULL recording");
    double *d = mrs_calloc(r->n ? r->n : 1, sizeof *d);
    if (!d)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory for channel '%s' (%zu samples)",
                             name ? name : "?", r->n);
    if (data && r->n)
        memcpy(d, data, r->n * sizeof *d);
    mrs_status st = mrs_recording_adopt_channel(r, name, unit, d, err);
    if (st == MRS_OK && out)
        *out = d;
    return st;
}

mrs_status mrs_recording_require(const mrs_recording *r, const char *name, const double **data,
                                 mrs_error *err)
{
    long k = mrs_recording_find(r, name);
    if (k >= 0) {
        if (data)
            *data = r->ch[k].data;
        return MRS_OK;
    }
    char list[256];
    size_t used = 0;
    list[0] = '\0';
    for (size_t j = 0; j < r->nch && used + 1 < sizeof list; j++) {
        int w = snprintf(list + used, sizeof list - used, "%s%s", j ? ", " : "", r->ch[j].name);
        if (w < 0)
            break;
        used += (size_t)w;
    }
    if (used >= sizeof list)
        strcpy(list + sizeof list - 5, "...");
    const char *skipped = mrs_recording_meta(r, MRS_META_SKIPPED);
    return mrs_error_set(err, MRS_ENOTFOUND,
                         "%s%smissing channel '%s' (channels present: %s%s%.200s)",
                         r->source ? r->source : "", r->source ? ": " : "", name,
                         r->nch ? list : "none", skipped ? "; not read: " : "",
                         skipped ? skipped : "");
}

mrs_status mrs_recording_rename(mrs_recording *r, const char *from, const char *to,
                                mrs_error *err)
{
    long k = mrs_recording_find(r, from);
    if (k < 0)
        return mrs_recording_require(r, from, NULL, err);
    if (strcmp(from, to) == 0)
        return MRS_OK;
    if (mrs_recording_find(r, to) >= 0)
        return mrs_error_set(err, MRS_EINVAL, "cannot map '%s' onto '%s': a channel '%s' exists",
                             from, to, to);
    char *nm = mrs_strdup(to);
    if (!nm)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_free(r->ch[k].name);
    r->ch[k].name = nm;
    return MRS_OK;
}

void mrs_recording_remove(mrs_recording *r, const char *name)
{
    long k = mrs_recording_find(r, name);
    if (k < 0)
        return;
    mrs_free(r->ch[k].name);
    mrs_free(r->ch[k].unit);
    if (!r->ch[k].view)
        mrs_free(r->ch[k].data);
    memmove(&r->ch[k], &r->ch[k + 1], (r->nch - (size_t)k - 1) * sizeof *r->ch);
    r->nch--;
}

mrs_status mrs_recording_set_meta(mrs_recording *r, const char *key, const char *value,
                                  mrs_error *err)
{
    if (!r || !key || !value)
        return mrs_error_set(err, MRS_EINVAL, "metadata needs a key and a value");
    char *v = mrs_strdup(value);
    if (!v)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t k = 0; k < r->nmd; k++) {
        if (strcmp(r->md[k].key, key) == 0) {
            mrs_free(r->md[k].value);
            r->md[k].value = v;
            return MRS_OK;
        }
    }
    if (r->nmd == r->capmd) {
        size_t cap = r->capmd ? 2 * r->capmd : 16;
        meta *nm = mrs_realloc(r->md, cap * sizeof *nm);
        if (!nm) {
            mrs_free(v);
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        }
        r->md = nm;
        r->capmd = cap;
    }
    char *k2 = mrs_strdup(key);
    if (!k2) {
        mrs_free(v);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    r->md[r->nmd++] = (meta){k2, v};
    return MRS_OK;
}

const char *mrs_recording_meta(const mrs_recording *r, const char *key)
{
    for (size_t k = 0; r && k < r->nmd; k++)
        if (strcmp(r->md[k].key, key) == 0)
            return r->md[k].value;
    return NULL;
}
size_t mrs_recording_meta_count(const mrs_recording *r) { return r->nmd; }
const char *mrs_recording_meta_key(const mrs_recording *r, size_t k)
{
    return k < r->nmd ? r->md[k].key : NULL;
}
const char *mrs_recording_meta_value(const mrs_recording *r, size_t k)
{
    return k < r->nmd ? r->md[k].value : NULL;
}

mrs_status mrs_recording_set_source(mrs_recording *r, const char *source, mrs_error *err)
{
    char *s = mrs_strdup(source ? source : "");
    if (!s)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_free(r->source);
    r->source = s;
    return MRS_OK;
}
const char *mrs_recording_source(const mrs_recording *r) { return r->source; }

mrs_status mrs_recording_check_finite(const mrs_recording *r, mrs_error *err)
{
    /* the earliest non-finite sample (ties: the first channel), as a CSV
     * reader meets it row by row: each channel scanned only up to the
     * earliest found so far */
    size_t at = r->n, ch = 0;
    for (size_t k = 0; k < r->nch; k++) {
        const double *d = r->ch[k].data;
        for (size_t i = 0; i < at; i++)
            if (!isfinite(d[i])) {
                at = i;
                ch = k;
                break;
            }
    }
    if (at == r->n)
        return MRS_OK;
    return mrs_error_set(err, MRS_EFORMAT,
                         "%s%schannel '%s' has a non-finite value (%g) at sample %zu (t = %.6g s)",
                         r->source ? r->source : "", r->source ? ": " : "", r->ch[ch].name,
                         r->ch[ch].data[at], at, r->t0 + (double)at / r->fs);
}

double mrs_recording_t0(const mrs_recording *r) { return r ? r->t0 : 0.0; }

void mrs_recording_set_t0(mrs_recording *r, double t0)
{
    if (r && isfinite(t0))
        r->t0 = t0;
}

mrs_status mrs_missing_policy_parse(const char *name, mrs_missing_policy *out, mrs_error *err)
{
    static const char *const N[3] = {"refuse", "drop", "interpolate"};
    for (int k = 0; k < 3; k++)
        if (name && strcmp(name, N[k]) == 0) {
            *out = (mrs_missing_policy)k;
            return MRS_OK;
        }
    return mrs_error_set(err, MRS_EINVAL,
                         "unknown policy for missing samples '%s' (refuse, drop, interpolate)",
                         name ? name : "");
}

static mrs_status meta_count(mrs_recording *r, const char *key, size_t v, mrs_error *err)
{
    char buf[32];
    snprintf(buf, sizeof buf, "%zu", v);
    return mrs_recording_set_meta(r, key, buf, err);
}

/* Row i has a NaN in some channel. */
static int row_missing(const mrs_recording *r, size_t i)
{
    for (size_t k = 0; k < r->nch; k++)
        if (isnan(r->ch[k].data[i]))
            return 1;
    return 0;
}

static mrs_status bad_sample(const mrs_recording *r, size_t k, size_t i, const char *why,
                             mrs_error *err)
{
    return mrs_error_set(err, MRS_EFORMAT, "%s%schannel '%s' has %s at sample %zu (t = %.6g s)%s",
                         r->source ? r->source : "", r->source ? ": " : "", r->ch[k].name,
                         isnan(r->ch[k].data[i]) ? "a missing value (NaN)" : "an infinite value",
                         i, r->t0 + (double)i / r->fs, why);
}

/* Linear interpolation of the NaN runs of x[0..n) (both ends finite). */
static void interpolate_runs(double *x, size_t n, size_t *count, size_t *longest)
{
    size_t i = 0;
    while (i < n) {
        if (!isnan(x[i])) {
            i++;
            continue;
        }
        size_t a = i - 1, b = i; /* x[a] finite: the ends were dropped */
        while (b < n && isnan(x[b]))
            b++;
        for (size_t j = a + 1; j < b; j++)
            x[j] = x[a] + (x[b] - x[a]) * (double)(j - a) / (double)(b - a);
        *count += b - a - 1;
        if (b - a - 1 > *longest)
            *longest = b - a - 1;
        i = b;
    }
}

mrs_status mrs_recording_fill_missing(mrs_recording *r, mrs_missing_policy policy,
                                      mrs_missing_report *report, mrs_error *err)
{
    mrs_missing_report rep;
    memset(&rep, 0, sizeof rep);
    if (report)
        *report = rep;
    if (!r)
        return mrs_error_set(err, MRS_EINVAL, "missing samples: NULL recording");
    for (size_t i = 0; i < r->n; i++) /* the earliest first */
        for (size_t k = 0; k < r->nch; k++)
            if (isinf(r->ch[k].data[i]) || (isnan(r->ch[k].data[i]) && policy == MRS_MISSING_REFUSE))
                return bad_sample(r, k, i,
                                  isnan(r->ch[k].data[i])
                                      ? " (--nan drop|interpolate accepts missing samples)"
                                      : "",
                                  err);
    if (policy == MRS_MISSING_REFUSE || r->n == 0)
        return MRS_OK;
    size_t a = 0, b = r->n;
    while (a < b && row_missing(r, a))
        a++;
    while (b > a && row_missing(r, b - 1))
        b--;
    if (b - a < 2)
        return mrs_error_set(err, MRS_ESHORT,
                             "%s%sfewer than 2 rows without missing samples are left",
                             r->source ? r->source : "", r->source ? ": " : "");
    for (size_t i = a; i < b && policy == MRS_MISSING_DROP; i++)
        for (size_t k = 0; k < r->nch; k++)
            if (isnan(r->ch[k].data[i]))
                return bad_sample(r, k, i,
                                  " inside the record (--nan drop removes rows at the start and "
                                  "the end only; --nan interpolate fills it)",
                                  err);
    rep.dropped_start = a;
    rep.dropped_end = r->n - b;
    if (a > 0 || b < r->n) {
        for (size_t k = 0; k < r->nch; k++)
            memmove(r->ch[k].data, r->ch[k].data + a, (b - a) * sizeof(double));
        r->n = b - a;
        r->t0 += (double)a / r->fs;
    }
    for (size_t k = 0; k < r->nch; k++) {
        size_t before = rep.longest_run;
        interpolate_runs(r->ch[k].data, r->n, &rep.interpolated, &rep.longest_run);
        if (rep.longest_run > before)
            snprintf(rep.longest_channel, sizeof rep.longest_channel, "%s", r->ch[k].name);
    }
    mrs_status st = MRS_OK;
    if (rep.dropped_start && !st)
        st = meta_count(r, "missing_dropped_start", rep.dropped_start, err);
    if (rep.dropped_end && !st)
        st = meta_count(r, "missing_dropped_end", rep.dropped_end, err);
    if (rep.interpolated && !st)
        st = meta_count(r, "missing_interpolated", rep.interpolated, err);
    if (rep.interpolated && !st)
        st = meta_count(r, "missing_longest_run", rep.longest_run, err);
    if (report)
        *report = rep;
    return st;
}

mrs_status mrs_recording_set_fs(mrs_recording *r, double fs, mrs_error *err)
{
    if (!r || !(fs > 0.0) || !isfinite(fs))
        return mrs_error_set(err, MRS_EINVAL, "sample rate must be positive and finite (got %g Hz)",
                             fs);
    r->fs = fs;
    return MRS_OK;
}

mrs_recording *mrs_recording_slice(const mrs_recording *r, size_t i0, size_t n, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!r || n == 0 || i0 > r->n || n > r->n - i0) {
        mrs_error_set(err, MRS_EINVAL, "slice of %zu samples from sample %zu: the recording "
                      "has %zu", n, i0, r ? r->n : 0);
        return NULL;
    }
    mrs_recording *out = mrs_recording_create(r->fs, n, err);
    mrs_status st = out ? MRS_OK : err->code;
    for (size_t c = 0; c < r->nch && !st; c++)
        st = mrs_recording_add_channel(out, r->ch[c].name, r->ch[c].unit, r->ch[c].data + i0,
                                       NULL, err);
    for (size_t k = 0; k < mrs_recording_meta_count(r) && !st; k++)
        st = mrs_recording_set_meta(out, mrs_recording_meta_key(r, k),
                                    mrs_recording_meta_value(r, k), err);
    char buf[64];
    snprintf(buf, sizeof buf, "%.17g", (double)i0 / r->fs);
    if (!st)
        st = mrs_recording_set_meta(out, "slice_from_s", buf, err);
    if (!st && mrs_recording_source(r))
        st = mrs_recording_set_source(out, mrs_recording_source(r), err);
    if (st) {
        mrs_recording_destroy(out);
        return NULL;
    }
    out->t0 = r->t0 + (double)i0 / r->fs;
    return out;
}
