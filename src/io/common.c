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
    opt->mat_version = MRS_MAT_V5;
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

int mrs_io_fs_agree(double a, double b, double rel)
{
    return fabs(a - b) <= rel * fmax(fabs(a), fabs(b));
}

mrs_status mrs_io_check_time(const double *t, size_t n, const char *src, mrs_io_where_fn where,
                             void *ctx, double *fs_t, mrs_error *err)
{
    char loc[96];
    *fs_t = 0.0;
    for (size_t i = 1; i < n; i++) {
        if (!(t[i] > t[i - 1])) {
            where(ctx, i, loc, sizeof loc);
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s%s: time column 't' is not strictly increasing "
                                 "(t = %.17g after %.17g)",
                                 src, loc, t[i], t[i - 1]);
        }
    }
    if (n < 2)
        return MRS_OK;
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
                                 "%s%s: time column 't' is not uniformly sampled "
                                 "(t = %.17g, expected %.17g for dt = %.6g s: a gap or "
                                 "a repeated sample?)",
                                 src, loc, t[i], expect, dt);
        }
    }
    if (!(dt > 0.0) || !isfinite(1.0 / dt))
        return mrs_error_set(err, MRS_EFORMAT, "%s: time column 't' gives no usable sample rate",
                             src);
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
                             "variable) and no time column 't'; give it with --fs",
                             src);
    return MRS_OK;
}
