/* Reading and writing recordings (issue 11, target 3: MAT and CSV reading at
 * >= 1 GB/s from the page cache), each figure beside baselines measured in
 * the same run, medians of the repeats. Not a ctest test:
 *     ./bench_io [repeats [dir]]        (5, /tmp)
 *
 * The recording is the 56 s hold experiment at 10 kHz (mrs_sim_run, 20
 * channels), written to DIR as MAT v5 (uncompressed, the default), MAT v5
 * compressed and CSV (exact digits); the files stay in the page cache (each
 * is read once before timing). For each file:
 *  - "fresh process": mrs_recording_read in a child process (fork), as a
 *    command sees it: the recording's memory is new to the process;
 *  - "memory reused": in this process after a first read, so the freed
 *    arrays come back from the C library (what the reader itself costs);
 * and as baselines, in the same run: the price of fresh memory (a child
 * that allocates the file's size in channel-sized arrays and writes every
 * byte once), the page-cache copy (read() of the whole file into a buffer
 * already in memory) and scipy.io.loadmat (/usr/bin/python3, when present).
 * MB = 1e6 bytes. */
#define _POSIX_C_SOURCE 200809L
#include "bench_common.h"
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "mrsusp/io.h"
#include "mrsusp/sim.h"

static double read_once(const char *path)
{
    mrs_recording *r = NULL;
    mrs_error e;
    double t0 = bench_now();
    if (mrs_recording_read(path, NULL, &r, &e) != MRS_OK) {
        fprintf(stderr, "bench_io: %s\n", e.msg);
        return -1.0;
    }
    double dt = bench_now() - t0;
    mrs_recording_destroy(r);
    return dt;
}

/* Fresh memory: n bytes in arrays of @p chunk bytes, every byte written. */
static double touch_fresh(size_t n, size_t chunk)
{
    double t0 = bench_now();
    for (size_t at = 0; at < n; at += chunk) {
        char *p = malloc(chunk);
        if (!p)
            return -1.0;
        memset(p, 1, chunk);
        if (p[chunk - 1] != 1)
            return -1.0; /* keeps the stores */
        /* not freed: the next array is fresh memory too */
    }
    return bench_now() - t0;
}

/* f(arg) in a child process; its result through a pipe. */
static double in_child(double (*f)(const void *), const void *arg)
{
    int fd[2];
    if (pipe(fd) != 0)
        return -1.0;
    pid_t pid = fork();
    if (pid == 0) {
        double r = f(arg);
        ssize_t w = write(fd[1], &r, sizeof r);
        _exit(w == (ssize_t)sizeof r ? 0 : 1);
    }
    close(fd[1]);
    double r = -1.0;
    if (pid < 0 || read(fd[0], &r, sizeof r) != (ssize_t)sizeof r)
        r = -1.0;
    close(fd[0]);
    if (pid > 0)
        waitpid(pid, NULL, 0);
    return r;
}

static double child_read(const void *path) { return read_once(path); }

typedef struct fresh_arg {
    size_t n, chunk;
} fresh_arg;
static double child_touch(const void *a)
{
    const fresh_arg *f = a;
    return touch_fresh(f->n, f->chunk);
}

/* read() of the whole file into a buffer already faulted in. */
static double page_cache_copy(const char *path, char *buf, size_t n)
{
    int fd = open(path, O_RDONLY);
    if (fd < 0)
        return -1.0;
    double t0 = bench_now();
    size_t got = 0;
    while (got < n) {
        ssize_t r = read(fd, buf + got, n - got);
        if (r <= 0)
            break;
        got += (size_t)r;
    }
    double dt = bench_now() - t0;
    close(fd);
    return got == n ? dt : -1.0;
}

static double scipy_loadmat(const char *path)
{
    if (access("/usr/bin/python3", X_OK) != 0)
        return NAN;
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "/usr/bin/python3 -c 'import sys, time, scipy.io\n"
             "t = time.perf_counter(); scipy.io.loadmat(sys.argv[1])\n"
             "print(time.perf_counter() - t)' '%s' 2>/dev/null",
             path);
    FILE *p = popen(cmd, "r");
    double t = NAN;
    if (p && fscanf(p, "%lf", &t) != 1)
        t = NAN;
    if (p)
        pclose(p);
    return t;
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 5;
    const char *dir = argc > 2 ? argv[2] : "/tmp";
    if (reps < 1)
        reps = 1;
    if (reps > 64)
        reps = 64;
    bench_print_load();
    printf("medians of %d repeats, wall time, MB = 1e6 bytes\n", reps);
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    c.protocol = MRS_PROTOCOL_HOLD;
    c.t_hold = 56.0;
    mrs_recording *rec = NULL;
    mrs_error e;
    if (mrs_sim_run(&p, &c, NULL, &rec, NULL, &e) != MRS_OK) {
        fprintf(stderr, "bench_io: %s\n", e.msg);
        return 1;
    }
    const size_t n = mrs_recording_length(rec), nch = mrs_recording_channel_count(rec);
    printf("recording: 56 s hold at 10 kHz, %zu channels x %zu samples\n", nch, n);
    static const char *const label[3] = {"MAT v5 (default)", "MAT v5 compressed", "CSV"};
    char path[3][1024];
    double tw[3];
    for (int k = 0; k < 3; k++) {
        snprintf(path[k], sizeof path[k], "%s/bench_io%s.%s", dir, k == 1 ? "_z" : "",
                 k == 2 ? "csv" : "mat");
        mrs_io_options o;
        mrs_io_options_default(&o);
        if (k == 1)
            o.mat_version = MRS_MAT_V5;
        double t0 = bench_now();
        if (mrs_recording_write(rec, path[k], &o, &e) != MRS_OK) {
            fprintf(stderr, "bench_io: %s\n", e.msg);
            return 1;
        }
        tw[k] = bench_now() - t0;
    }
    mrs_recording_destroy(rec);
    printf("\nwriting (mrs_recording_write, one run each; synced and renamed):\n");
    for (int k = 0; k < 3; k++)
        printf("  %-20s %7.1f MB  %7.3f s  %7.0f MB/s\n", label[k],
               (double)bench_file_size(path[k]) / 1e6, tw[k], (double)bench_file_size(path[k]) / 1e6 / tw[k]);
    printf("\nreading (mrs_recording_read):%32s%16s%14s\n", "fresh process", "memory reused",
           "scipy");
    int bad = 0;
    for (int k = 0; k < 3; k++) {
        const double mb = (double)bench_file_size(path[k]) / 1e6;
        double fr[64], wm[64];
        bad |= read_once(path[k]) < 0.0; /* into the page cache; fills the C library's pool */
        for (int r = 0; r < reps; r++) {
            fr[r] = in_child(child_read, path[k]);
            wm[r] = read_once(path[k]);
            bad |= fr[r] < 0.0 || wm[r] < 0.0;
        }
        const double f = bench_median(fr, reps), w = bench_median(wm, reps);
        const double py = k < 2 ? scipy_loadmat(path[k]) : NAN;
        printf("  %-20s %7.1f MB  %7.3f s %6.0f MB/s  %7.3f s %6.0f MB/s", label[k], mb, f,
               mb / f, w, mb / w);
        if (isfinite(py))
            printf("  %6.3f s %5.0f MB/s", py, mb / py);
        printf("\n");
    }
    /* baselines: what any reader pays for fresh memory and for the copy */
    const size_t bytes = (size_t)bench_file_size(path[0]);
    fresh_arg fa = {bytes, n * sizeof(double)};
    char *buf = malloc(bytes);
    double ft[64], ct[64];
    if (!buf)
        return 1;
    memset(buf, 0, bytes);
    for (int r = 0; r < reps; r++) {
        ft[r] = in_child(child_touch, &fa);
        ct[r] = page_cache_copy(path[0], buf, bytes);
        bad |= ft[r] < 0.0 || ct[r] < 0.0;
    }
    free(buf);
    const double mb = (double)bytes / 1e6, f = bench_median(ft, reps), cp = bench_median(ct, reps);
    printf("\nbaselines for the MAT file's %.1f MB:\n", mb);
    printf("  fresh memory (a new process writes every byte of %zu arrays once) %7.3f s %6.0f MB/s\n",
           nch, f, mb / f);
    printf("  page-cache copy (read() into memory already in use)              %7.3f s %6.0f MB/s\n",
           cp, mb / cp);
    for (int k = 0; k < 3; k++)
        remove(path[k]);
    return bad;
}
