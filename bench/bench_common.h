/* What the benchmarks share: clocks, medians, the machine's load, running a
 * command. Header-only (static functions), private to bench/. */
#ifndef MRSUSP_BENCH_COMMON_H
#define MRSUSP_BENCH_COMMON_H
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

/* Wall clock [s] (CLOCK_MONOTONIC). */
static inline double bench_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* This process's CPU time [s]: apart from the wall time it tells the
 * machine's other load apart. */
static inline double bench_cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static inline int bench_cmp_d(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median of v[0..n) (sorts v). */
static inline double bench_median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, bench_cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* "load average a b c (N CPUs)" on stdout: the figures are the machine's too. */
static inline void bench_print_load(void)
{
    double l[3];
    FILE *f = fopen("/proc/loadavg", "r");
    if (f && fscanf(f, "%lf %lf %lf", &l[0], &l[1], &l[2]) == 3)
        printf("load average %.2f %.2f %.2f (%ld CPUs)\n", l[0], l[1], l[2],
               sysconf(_SC_NPROCESSORS_ONLN));
    if (f)
        fclose(f);
}

/* Bytes of the file at @p path, -1 when it cannot be told. */
static inline long bench_file_size(const char *path)
{
    FILE *f = fopen(path, "rb");
    long n = -1;
    if (f && fseek(f, 0, SEEK_END) == 0)
        n = ftell(f);
    if (f)
        fclose(f);
    return n;
}

/* Wall time of a shell command [s], -1 when it fails. */
static inline double bench_run_cmd(const char *cmd)
{
    const double t0 = bench_now();
    const int rc = system(cmd);
    const double dt = bench_now() - t0;
    return rc == 0 ? dt : -1.0;
}
#endif
