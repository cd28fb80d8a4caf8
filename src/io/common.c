/* Options, sample-rate sources and time-column checks shared by the readers. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "io_internal.h"

void mrs_io_random_letters(char *out, size_t size, const void *salt)
{
    /* Names only need to differ between concurrent writers (processes, threads,
     * objects): time, pid and the caller's address, stirred by an LCG. */
    static const char al[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint64_t x = (uint64_t)ts.tv_nsec ^ ((uint64_t)ts.tv_sec << 20) ^
                 ((uint64_t)getpid() << 40) ^ (uint64_t)(uintptr_t)salt;
    for (size_t i = 0; i + 1 < size; i++) {
        x = x * 6364136223846793005u + 1442695040888963407u;
        out[i] = al[(x >> 33) % (sizeof al - 1)];
    }
    if (size)
        out[size - 1] = '\0';
}

void mrs_io_options_default(mrs_io_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    /* uncompressed: written and read at disk speed, and MATLAB and scipy read
     * it as well (issue 11); zlib on request */
    opt->mat_version = MRS_MAT_V5_UNCOMPRESSED;
}

void mrs_io_options_resolve(const mrs_io_options *opt, mrs_io_options *dst)
{
    if (opt)
        *dst = *opt;
    else
        mrs_io_options_default(dst);
    if (dst->max_samples == 0)
        dst->max_samples = (size_t)1 << 31;
    if (dst->max_channels == 0)
        dst->max_channels = 4096;
    if (dst->max_samples > SIZE_MAX / sizeof(double))
        dst->max_samples = SIZE_MAX / sizeof(double);
}

int mrs_io_listed(const char *list, const char *name, size_t n)
{
    for (const char *p = list; p && *p;) {
        const char *c = strchr(p, ',');
        const size_t len = c ? (size_t)(c - p) : strlen(p);
        if (len == n && strncmp(p, name, n) == 0)
            return 1;
        p = c ? c + 1 : NULL;
    }
    return 0;
}

int mrs_io_fs_agree(double a, double b, double rel)
{
    return fabs(a - b) <= rel * fmax(fabs(a), fabs(b));
}

mrs_status mrs_io_check_time(const double *t, size_t n, const char *src, const char *name,
                             mrs_io_where_fn where, void *ctx, double *fs_t, mrs_error *err)
{
    char loc[96];
    *fs_t = 0.0;
    for (size_t i = 1; i < n; i++) {
        if (!(t[i] > t[i - 1])) {
            where(ctx, i, loc, sizeof loc);
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s%s: time column '%s' is not strictly increasing "
                                 "(t = %.17g after %.17g)",
                                 src, loc, name, t[i], t[i - 1]);
        }
    }
    if (n < 2)
        return MRS_OK;
    /* A gap or a repeated sample first shows as one step far from the typical
     * step: find it there, so the message names the line where it happens
     * (a fit of the whole axis would spread it over the record). The typical
     * step is the median of a sample of steps; printed times with few decimals
     * vary each step by up to a quantum (Dyke: 1e-4 s at dt = 3.3e-4 s), well
     * inside [0.5, 1.5]·dt. */
    double steps[257];
    size_t ns = 0, stride = (n - 1) / 256 + 1;
    for (size_t i = 1; i < n && ns < 257; i += stride)
        steps[ns++] = t[i] - t[i - 1];
    for (size_t i = 1; i < ns; i++) /* insertion sort: at most 257 values */
        for (size_t j = i; j > 0 && steps[j] < steps[j - 1]; j--) {
            double x = steps[j];
            steps[j] = steps[j - 1];
            steps[j - 1] = x;
        }
    const double dt_med = steps[ns / 2];
    for (size_t i = 1; i < n; i++) {
        double d = t[i] - t[i - 1];
        if (d > 1.5 * dt_med || d < 0.5 * dt_med) {
            where(ctx, i, loc, sizeof loc);
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s%s: time column '%s' is not uniformly sampled: it jumps by "
                                 "%.6g s after t = %.17g, the typical step being %.6g s (%s)",
                                 src, loc, name, d, t[i - 1], dt_med,
                                 d > 1.5 * dt_med ? "missing samples?" : "a repeated sample?");
        }
    }
    /* Least-squares line t0 + i·dt (not the end points: they carry the print
     * rounding too); uniform grid within 0.25·dt (io.h explains the choice). */
    long double tbar = 0.0L, sxy = 0.0L;
    for (size_t i = 0; i < n; i++)
        tbar += t[i];
    tbar /= (long double)n;
    long double ibar = 0.5L * (long double)(n - 1);
    for (size_t i = 0; i < n; i++)
        sxy += ((long double)i - ibar) * ((long double)t[i] - tbar);
    long double nn = (long double)n;
    long double sxx = nn * (nn * nn - 1.0L) / 12.0L;
    double dt = (double)(sxy / sxx);
    double t0 = (double)(tbar - (sxy / sxx) * ibar);
    for (size_t i = 0; i < n; i++) {
        double expect = t0 + (double)i * dt;
        if (fabs(t[i] - expect) > 0.25 * dt) {
            where(ctx, i, loc, sizeof loc);
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s%s: time column '%s' is not uniformly sampled "
                                 "(t = %.17g, expected %.17g for dt = %.6g s: a gap or "
                                 "a repeated sample?)",
                                 src, loc, name, t[i], expect, dt);
        }
    }
    if (!(dt > 0.0) || !isfinite(1.0 / dt))
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s: time column '%s' gives no usable sample rate", src, name);
    *fs_t = 1.0 / dt;
    return MRS_OK;
}

mrs_status mrs_io_choose_fs(const char *src, const double *given, const char *const *names,
                            size_t ng, double fs_t, size_t n_t, double *fs, mrs_error *err)
{
    long first = -1;
    for (size_t k = 0; k < ng; k++) {
        if (!(given[k] > 0.0))
            continue;
        if (first < 0) {
            first = (long)k;
            continue;
        }
        if (!mrs_io_fs_agree(given[k], given[first], 1e-9))
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: contradictory sample rates: %s gives %.17g Hz, %s gives "
                                 "%.17g Hz",
                                 src, names[first], given[first], names[k], given[k]);
    }
    if (first >= 0 && fs_t > 0.0) {
        double rel = 0.5 / (double)(n_t > 1 ? n_t - 1 : 1) + 1e-9;
        if (!mrs_io_fs_agree(fs_t, given[first], rel))
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: contradictory sample rates: %s gives %.17g Hz, the time "
                                 "column 't' gives %.17g Hz",
                                 src, names[first], given[first], fs_t);
    }
    if (first >= 0)
        *fs = given[first];
    else if (fs_t > 0.0)
        *fs = fs_t;
    else
        return mrs_error_set(err, MRS_ENOTFOUND,
                             "%s: no sample rate: the file has no fs (metadata, column or "
                             "variable) and no time column 't'; give it with --fs, or name "
                             "the time column with --map t=NAME",
                             src);
    return MRS_OK;
}

/* Sample index in the reader's numbering: rows dropped at the start for
 * missing samples shift it. */
typedef struct shifted_where {
    mrs_io_where_fn where;
    void *ctx;
    size_t offset;
} shifted_where;

static void where_shifted(void *vw, size_t sample, char *buf, size_t size)
{
    const shifted_where *w = vw;
    w->where(w->ctx, sample + w->offset, buf, size);
}

/* The time column's check and its sample rate; t0 from its first sample. */
static mrs_status time_column(mrs_recording *rec, const char *tname, int required,
                              mrs_io_where_fn where, void *wctx, size_t offset, double *fs_t,
                              mrs_error *err)
{
    *fs_t = 0.0;
    long k = mrs_recording_find(rec, tname);
    if (k < 0) {
        if (!required)
            return MRS_OK;
        return mrs_error_set(err, MRS_ENOTFOUND, "%s: no time column '%s'",
                             mrs_recording_source(rec), tname);
    }
    const double *t = mrs_recording_channel_data_const(rec, (size_t)k);
    shifted_where w = {where, wctx, offset};
    mrs_status st = mrs_io_check_time(t, mrs_recording_length(rec), mrs_recording_source(rec),
                                      tname, where_shifted, &w, fs_t, err);
    if (!st && mrs_recording_length(rec))
        mrs_recording_set_t0(rec, t[0]);
    return st;
}

/* 1 / the median step of the finite samples of the time column (a rate for
 * messages only, before the column is checked). */
static int provisional_fs_from_t(const mrs_recording *rec, const char *tname, double *fs)
{
    long k = mrs_recording_find(rec, tname);
    size_t n = mrs_recording_length(rec);
    if (k < 0 || n < 2)
        return 0;
    const double *t = mrs_recording_channel_data_const(rec, (size_t)k);
    double d[257];
    size_t nd = 0, stride = (n - 1) / 256 + 1;
    for (size_t i = 1; i < n && nd < 257; i += stride)
        if (isfinite(t[i]) && isfinite(t[i - 1]) && t[i] > t[i - 1])
            d[nd++] = t[i] - t[i - 1];
    if (nd == 0)
        return 0;
    for (size_t i = 1; i < nd; i++)
        for (size_t j = i; j > 0 && d[j] < d[j - 1]; j--) {
            double x = d[j];
            d[j] = d[j - 1];
            d[j - 1] = x;
        }
    *fs = 1.0 / d[nd / 2];
    return isfinite(*fs) && *fs > 0.0;
}

/* Non-zero when every sample of every channel is finite: x·0 is 0 for
 * finite x and NaN otherwise, summed without branches in blocks (memory
 * speed; mrs_recording_check_finite's test per sample took a reader's
 * recording three times as long), so the exact check with its message runs
 * only when there is something to report. */
static int all_finite(const mrs_recording *rec)
{
    const size_t n = mrs_recording_length(rec);
    for (size_t k = 0; k < mrs_recording_channel_count(rec); k++)
        if (!mrs_all_finite(mrs_recording_channel_data_const(rec, k), n))
            return 0;
    return 1;
}

/* After a time column the reader could not use while the file (or --fs)
 * states a rate: say how to read the file with that rate. */
static mrs_status hint_ignore_time(mrs_status st, mrs_error *err, const double *given, size_t ng)
{
    double fs = 0.0;
    for (size_t k = 0; k < ng && !(fs > 0.0); k++)
        fs = given[k];
    if (st == MRS_EFORMAT && fs > 0.0 && err && strstr(err->msg, "time column")) {
        const size_t n = strlen(err->msg);
        snprintf(err->msg + n, sizeof err->msg - n,
                 "; the file states fs = %.17g Hz: --map t=none reads it with that rate and "
                 "leaves the time column unused",
                 fs);
    }
    return st;
}

mrs_status mrs_io_finish(mrs_recording *rec, const mrs_io_options *o, const double *given,
                         const char *const *names, size_t ng, mrs_io_where_fn where, void *wctx,
                         int finite_known, mrs_error *err)
{
    const char *src = mrs_recording_source(rec);
    const char *tname = o->time_channel && o->time_channel[0] ? o->time_channel : "t";
    mrs_status st = MRS_OK;
    if (o->units && o->units[0])
        st = mrs_recording_set_units(rec, o->units, err);
    const size_t nmeta = mrs_recording_meta_count(rec);
    if (!st && !o->keep_units) /* SPEC §2: SI in the library, converted at the file edge */
        st = mrs_recording_units_to_si(rec, err);
    if (mrs_recording_meta_count(rec) != nmeta)
        finite_known = 0; /* a conversion (recorded as metadata) may have overflowed */
    mrs_missing_report mr;
    memset(&mr, 0, sizeof mr);
    double fs_t = 0.0, fs = 0.0;
    size_t n = mrs_recording_length(rec);
    if (!st && o->ignore_time) { /* the stated rate, no time axis (--map t=none) */
        int stated = 0;
        for (size_t k = 0; k < ng; k++)
            stated |= given[k] > 0.0;
        if (!stated)
            return mrs_error_set(err, MRS_ENOTFOUND,
                                 "%s: no sample rate: the time column is not used (--map t=none), "
                                 "and the file states no fs; give it with --fs",
                                 src);
        if (o->missing != MRS_MISSING_REFUSE) {
            mrs_error ignore;
            if (mrs_io_choose_fs(src, given, names, ng, 0.0, n, &fs, &ignore) == MRS_OK)
                (void)mrs_recording_set_fs(rec, fs, NULL);
            st = mrs_recording_fill_missing(rec, o->missing, &mr, err);
            n = mrs_recording_length(rec);
        }
        if (!st)
            st = mrs_io_choose_fs(src, given, names, ng, 0.0, n, &fs, err);
        if (!st)
            st = mrs_recording_set_fs(rec, fs, err);
        if (!st && o->missing == MRS_MISSING_REFUSE && !finite_known && !all_finite(rec))
            st = mrs_recording_check_finite(rec, err);
        if (!st)
            mrs_recording_set_t0(rec, (double)mr.dropped_start / fs);
        return st;
    }
    if (!st && o->missing == MRS_MISSING_REFUSE) {
        /* The rate first, so the message of a NaN gives its right time. */
        st = time_column(rec, tname, o->time_channel != NULL, where, wctx, 0, &fs_t, err);
        if (!st)
            st = mrs_io_choose_fs(src, given, names, ng, fs_t, n, &fs, err);
        st = hint_ignore_time(st, err, given, ng);
        if (!st)
            st = mrs_recording_set_fs(rec, fs, err);
        if (!st && !finite_known && !all_finite(rec))
            st = mrs_recording_check_finite(rec, err);
        return st;
    }
    if (!st) {
        /* A provisional rate for the messages of fill_missing: an explicit one, or
         * the time column's typical step. */
        mrs_error ignore;
        if (mrs_io_choose_fs(src, given, names, ng, 0.0, n, &fs, &ignore) == MRS_OK)
            (void)mrs_recording_set_fs(rec, fs, NULL);
        else if (provisional_fs_from_t(rec, tname, &fs))
            (void)mrs_recording_set_fs(rec, fs, NULL);
        long kt = mrs_recording_find(rec, tname);
        if (kt >= 0 && n)
            mrs_recording_set_t0(rec, mrs_recording_channel_data_const(rec, (size_t)kt)[0]);
        st = mrs_recording_fill_missing(rec, o->missing, &mr, err);
    }
    n = mrs_recording_length(rec);
    if (!st)
        st = time_column(rec, tname, o->time_channel != NULL, where, wctx, mr.dropped_start,
                         &fs_t, err);
    if (!st)
        st = mrs_io_choose_fs(src, given, names, ng, fs_t, n, &fs, err);
    st = hint_ignore_time(st, err, given, ng);
    if (!st)
        st = mrs_recording_set_fs(rec, fs, err);
    if (!st && mrs_recording_find(rec, tname) < 0)
        mrs_recording_set_t0(rec, (double)mr.dropped_start / fs);
    return st;
}
