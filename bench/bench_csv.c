/* CSV reader benchmark (not a test).
 *   bench_csv [DIR] [SECONDS]
 * Generates DIR/bench_csv.csv: SECONDS (default 90) s x 10 kHz x 16 channels
 * written by mrs_csv_write (exact shortest round-trip digits), then times, best
 * of 3, on it and on the real F16 file (../shared/data, run from the project
 * root): a baseline (fread of the whole file + strtod over every cell), plain
 * libcsv with strtod in its field callback, the reader's fast path, and the
 * reader forced through libcsv (with its own exact number parser).
 * MB/s = 1e6 bytes/s. */
#include <csv.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mrsusp/io.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static long file_size(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fclose(f);
    return n;
}

/* fread the whole file, then strtod every cell (header and '#' lines skipped). */
static double baseline(const char *path, double *sum)
{
    long n = file_size(path);
    char *buf = malloc((size_t)n + 1);
    double t0 = now();
    FILE *f = fopen(path, "rb");
    size_t got = fread(buf, 1, (size_t)n, f);
    fclose(f);
    buf[got] = '\0';
    char *p = buf;
    /* skip metadata and the header */
    while (*p == '#' || (*p >= 'A' && *p <= 'z') || *p == '"' || *p == '\xef') {
        char *nl = strchr(p, '\n');
        p = nl ? nl + 1 : buf + got;
    }
    double s = 0;
    while (*p) {
        char *e;
        double v = strtod(p, &e);
        if (e == p)
            e++; /* a comma, an empty cell, a line end */
        else
            s += v;
        p = e;
        while (*p == ',' || *p == '\n' || *p == '\r')
            p++;
    }
    double t = now() - t0;
    free(buf);
    *sum = s;
    return t;
}

/* libcsv + strtod, the plain way: one callback per cell, strtod on each. */
typedef struct lc {
    double sum;
    long row;
} lc;
static void lc_field(void *s, size_t len, void *data)
{
    lc *c = data;
    if (c->row > 0 && s && len) {
        char buf[64];
        size_t n = len < 63 ? len : 63;
        memcpy(buf, s, n);
        buf[n] = '\0';
        c->sum += strtod(buf, NULL);
    }
}
static void lc_row(int ch, void *data)
{
    (void)ch;
    ((lc *)data)->row++;
}
static double libcsv_strtod(const char *path, double *sum)
{
    double t0 = now();
    FILE *f = fopen(path, "rb");
    struct csv_parser p;
    csv_init(&p, CSV_APPEND_NULL);
    lc c = {0, 0};
    static char buf[1 << 16];
    size_t n;
    /* skip '#' metadata lines: count them as rows (row 0 = header is skipped) */
    int ch;
    while ((ch = fgetc(f)) == '#') {
        while ((ch = fgetc(f)) != '\n' && ch != EOF)
            ;
    }
    ungetc(ch, f);
    while ((n = fread(buf, 1, sizeof buf, f)) > 0)
        csv_parse(&p, buf, n, lc_field, lc_row, &c);
    csv_fini(&p, lc_field, lc_row, &c);
    csv_free(&p);
    fclose(f);
    *sum = c.sum;
    return now() - t0;
}

static double time_read(const char *path, int force, double fs, double *sum)
{
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.csv_force_libcsv = force;
    o.fs = fs;
    mrs_recording *r = NULL;
    mrs_error e;
    double t0 = now();
    if (mrs_csv_read(path, &o, &r, &e)) {
        fprintf(stderr, "%s\n", e.msg);
        exit(1);
    }
    double t = now() - t0;
    double s = 0;
    for (size_t k = 0; k < mrs_recording_channel_count(r); k++) {
        const double *d = mrs_recording_channel_data_const(r, k);
        for (size_t i = 0; i < mrs_recording_length(r); i++)
            s += d[i];
    }
    *sum = s;
    mrs_recording_destroy(r);
    return t;
}

static void bench_file(const char *label, const char *path, double fs)
{
    double mb = (double)file_size(path) / 1e6;
    double best[4] = {1e30, 1e30, 1e30, 1e30}, sums[4] = {0, 0, 0, 0};
    for (int rep = 0; rep < 3; rep++) {
        best[3] = fmin(best[3], libcsv_strtod(path, &sums[3]));
        double t = baseline(path, &sums[0]);
        best[0] = fmin(best[0], t);
        t = time_read(path, 0, fs, &sums[1]);
        best[1] = fmin(best[1], t);
        t = time_read(path, 1, fs, &sums[2]);
        best[2] = fmin(best[2], t);
    }
    printf("%s (%.1f MB)\n", label, mb);
    printf("  baseline fread+strtod : %7.1f MB/s (%.3f s)\n", mb / best[0], best[0]);
    printf("  libcsv + strtod (plain): %6.1f MB/s (%.3f s)\n", mb / best[3], best[3]);
    printf("  mrs_csv_read fast path: %7.1f MB/s (%.3f s)\n", mb / best[1], best[1]);
    printf("  mrs_csv_read libcsv   : %7.1f MB/s (%.3f s)\n", mb / best[2], best[2]);
    printf("  checksums %.17g %.17g %.17g %.17g\n", sums[0], sums[1], sums[2], sums[3]);
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "/tmp";
    double seconds = argc > 2 ? atof(argv[2]) : 90.0;
    char path[512];
    snprintf(path, sizeof path, "%s/bench_csv.csv", dir);
    size_t n = (size_t)(seconds * 10000.0), nch = 16;
    mrs_error e;
    mrs_recording *r = mrs_recording_create(10000.0, n, &e);
    for (size_t k = 0; k < nch; k++) {
        char name[16];
        snprintf(name, sizeof name, "ch%zu", k);
        double *d;
        if (mrs_recording_add_channel(r, name, "N", NULL, &d, &e)) {
            fprintf(stderr, "%s\n", e.msg);
            return 1;
        }
        /* simulated-looking signals: a sine per channel plus a deterministic ripple */
        for (size_t i = 0; i < n; i++)
            d[i] = (double)(k + 1) * 100.0 * sin(2 * 3.14159265358979323846 * 11.9 * (double)i / 10000.0 + (double)k) +
                   0.001 * (double)((i * 7919 + k * 104729) % 1000);
    }
    double t0 = now();
    if (mrs_csv_write(r, path, NULL, &e)) {
        fprintf(stderr, "%s\n", e.msg);
        return 1;
    }
    double tw = now() - t0;
    mrs_recording_destroy(r);
    printf("generated %s: %zu rows x %zu channels, %.1f MB, written at %.1f MB/s\n", path, n, nch,
           (double)file_size(path) / 1e6, (double)file_size(path) / 1e6 / tw);
    bench_file("generated 16-channel file", path, 0.0);
    bench_file("F16 level 1", "../shared/data/f16-gvt/F16Data_FullMSine_Level1.csv", 0.0);
    remove(path);
    return 0;
}
