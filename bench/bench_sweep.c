/* Sweep throughput (issue 13): cases per second of the serial loop
 * (mrs_sweep_run_case one case after the other: the baseline), of
 * mrs_sweep_execute with 1 and 2 local worker threads, and of
 * `mpirun -np 2 mrsusp sweep` (2 MPI ranks, one worker each; its start-up
 * measured on the complete folder and shown apart), all in the same run; and
 * the dispatch overhead per case: the executor's time per case with one
 * worker minus the serial loop's, on cases short enough for it to show.
 * Each figure is the best of REPEATS rounds, the configurations taking
 * turns within a round (so a shared machine's load falls on all of them),
 * after a warm-up run (page cache, FFTW's first plans).
 *
 *   ./bench_sweep [CASES [TMPDIR]]     (default 24 cases in /tmp)
 */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "mrsusp/core.h"
#include "mrsusp/io.h"
#include "mrsusp/sweep.h"

#ifndef MRS_CLI_PATH
#define MRS_CLI_PATH "mrsusp"
#endif
#ifndef MRS_MPIEXEC
#define MRS_MPIEXEC ""
#endif

static int write_study(const char *path, const char *kind_lines, int n)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f, "%s", kind_lines);
    fprintf(f, "random = { count = %d; params = { c_us = { dist = \"uniform\"; min = 250.0; "
               "max = 350.0; }; }; };\n",
            n);
    fclose(f);
    return 0;
}

static void rm_rf(const char *dir)
{
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "bench_sweep: could not remove %s\n", dir);
}

static double serial_loop(const mrs_sweep *s, const char *dir)
{
    char cases[1100];
    snprintf(cases, sizeof cases, "%s/cases", dir);
    rm_rf(dir);
    mrs_error e;
    if (mrs_make_dir(cases, &e))
        return NAN;
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.figures = 0;
    oo.render = 0;
    const double t0 = mrs_clock_seconds();
    for (size_t i = 0; i < mrs_sweep_case_count(s); i++) {
        mrs_sweep_outcome o;
        memset(&o, 0, sizeof o);
        if (mrs_sweep_run_case(s, i, dir, &oo, NULL, &o)) {
            fprintf(stderr, "bench_sweep: case %zu: %s\n", i, o.message);
            return NAN;
        }
    }
    return mrs_clock_seconds() - t0;
}

/* The serial loop runs in a thread of its own, as the executor's workers do:
 * glibc serves the main thread from the brk heap, which it trims after each
 * case's large frees (the recording: 20 channels × 90 000 samples), so a
 * loop in the main thread faults those pages in again for every case and
 * would be up to 1.8× slower for the allocator's sake, not the dispatch's. */
typedef struct serial_job {
    const mrs_sweep *s;
    const char *dir;
    double t;
} serial_job;

static void *serial_thread(void *arg)
{
    serial_job *j = arg;
    j->t = serial_loop(j->s, j->dir);
    return NULL;
}

static double run_s_of_last; /* the executor's own time for its cases */

static double executor(const mrs_sweep *s, const char *dir, unsigned jobs)
{
    rm_rf(dir);
    mrs_sweep_options o;
    mrs_sweep_options_default(&o);
    o.jobs = jobs;
    o.output.figures = 0;
    o.output.render = 0;
    mrs_sweep_report r;
    mrs_error e;
    const double t0 = mrs_clock_seconds();
    if (mrs_sweep_execute(s, dir, &o, NULL, &r, &e) || r.failed) {
        fprintf(stderr, "bench_sweep: %s\n", e.msg);
        return NAN;
    }
    run_s_of_last = r.run_s;
    return mrs_clock_seconds() - t0;
}

/* `mpirun -np 2 mrsusp sweep`: the whole run, and its start-up alone (the
 * same command on the complete folder: every case resumed). */
static int mpi_run(const char *study, const char *dir, double *total, double *startup)
{
    *total = *startup = NAN;
    if (!mrs_sweep_mpi_available() || !MRS_MPIEXEC[0])
        return -1;
    rm_rf(dir);
    char cmd[3000];
    snprintf(cmd, sizeof cmd,
             "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 '%s' --oversubscribe "
             "--bind-to none -np 2 '%s' sweep '%s' -o '%s' --no-figures > /dev/null",
             MRS_MPIEXEC, MRS_CLI_PATH, study, dir);
    double t0 = mrs_clock_seconds();
    if (system(cmd) != 0)
        return -1;
    *total = mrs_clock_seconds() - t0;
    t0 = mrs_clock_seconds();
    if (system(cmd) != 0)
        return -1;
    *startup = mrs_clock_seconds() - t0;
    return 0;
}

enum { REPEATS = 5 };

static double serial_fn(const mrs_sweep *s, const char *dir, unsigned jobs)
{
    (void)jobs;
    serial_job j = {s, dir, NAN};
    pthread_t t;
    if (pthread_create(&t, NULL, serial_thread, &j) != 0)
        return NAN;
    pthread_join(t, NULL);
    return j.t;
}



static void row(const char *what, double t, size_t n, double base)
{
    printf("  %-44s %7.2f s  %7.2f cases/s  x%.2f\n", what, t, (double)n / t, base / t);
}

int main(int argc, char **argv)
{
    int n = argc > 1 ? atoi(argv[1]) : 24;
    const char *tmp = argc > 2 ? argv[2] : "/tmp";
    if (n < 2 || n > 100000) {
        fprintf(stderr, "usage: bench_sweep [CASES [TMPDIR]]\n");
        return 2;
    }
    char study[1024], dir[1024], cheap[1024];
    snprintf(study, sizeof study, "%s/bench_sweep_study.cfg", tmp);
    snprintf(cheap, sizeof cheap, "%s/bench_sweep_cheap.cfg", tmp);
    snprintf(dir, sizeof dir, "%s/bench_sweep_out", tmp);
    /* identification cases of some 50 ms: an 8 s hold, a 6 s window */
    if (write_study(study,
                    "kind = \"identify\";\nsim = { protocol = \"hold\"; t_hold = 8.0; "
                    "settle_time = 1.0; };\ncollect = [\"coherence.mean\"];\n",
                    n) ||
        /* cases of a few ms: the linearised model's paths on a coarse grid */
        write_study(cheap,
                    "kind = \"load-study\";\nload = { experiment = false; lin_df = 0.5; };\n"
                    "collect = [\"linear_model.first_resonance_hz.loaded[0]\"];\n",
                    4 * n)) {
        fprintf(stderr, "bench_sweep: cannot write in %s\n", tmp);
        return 1;
    }
    mrs_error e;
    mrs_sweep *s = mrs_sweep_load(study, &e), *c = s ? mrs_sweep_load(cheap, &e) : NULL;
    if (!c) {
        fprintf(stderr, "bench_sweep: %s\n", e.msg);
        mrs_sweep_destroy(s);
        return 1;
    }
    double load[3] = {NAN, NAN, NAN};
    FILE *la = fopen("/proc/loadavg", "r");
    if (la) {
        if (fscanf(la, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3)
            load[0] = NAN;
        fclose(la);
    }
    printf("bench_sweep: %d identify cases, %ld online CPUs, load average %.2f %.2f %.2f\n", n,
           sysconf(_SC_NPROCESSORS_ONLN), load[0], load[1], load[2]);
    (void)serial_fn(s, dir, 1); /* warm-up */
    double t_serial = INFINITY, t1 = INFINITY, t2 = INFINITY, t_mpi = INFINITY,
           t_mpi0 = INFINITY;
    int mpi = 0;
    for (int r = 0; r < REPEATS; r++) {
        t_serial = fmin(t_serial, serial_fn(s, dir, 1));
        t1 = fmin(t1, executor(s, dir, 1));
        t2 = fmin(t2, executor(s, dir, 2));
        double a, b;
        if (mpi == 0 && (mpi = mpi_run(study, dir, &a, &b)) == 0 && a < t_mpi) {
            t_mpi = a;
            t_mpi0 = b;
        }
    }
    const size_t N = mrs_sweep_case_count(s);
    row("serial loop (mrs_sweep_run_case)", t_serial, N, t_serial);
    row("mrs_sweep_execute, 1 worker thread", t1, N, t_serial);
    row("mrs_sweep_execute, 2 worker threads", t2, N, t_serial);
    if (mpi == 0) {
        row("mpirun -np 2 mrsusp sweep (2 ranks)", t_mpi, N, t_serial);
        printf("  %-44s %7.2f s\n", "  of which MPI start-up, study and gathering", t_mpi0);
        row("  2 ranks without the start-up", t_mpi - t_mpi0, N, t_serial);
    } else {
        printf("  mpirun -np 2: not measured (no MPI in this build, or mpirun missing)\n");
    }
    /* dispatch overhead: on cheap cases, the executor's run (1 worker) against
     * the serial loop; its gathering of the results is shown apart */
    (void)serial_fn(c, dir, 1); /* warm-up */
    const size_t M = mrs_sweep_case_count(c);
    double c_serial = INFINITY, c_run = INFINITY, c_all = INFINITY;
    for (int r = 0; r < REPEATS; r++) {
        c_serial = fmin(c_serial, serial_fn(c, dir, 1));
        double all = executor(c, dir, 1);
        c_run = fmin(c_run, run_s_of_last);
        c_all = fmin(c_all, all);
    }
    printf("dispatch overhead per case (%zu linear-model load-study cases of %.2f ms): %.3f ms "
           "(%.1f %%; the executor's run %.3f ms/case, the serial loop's %.3f ms/case); "
           "checking the folder, gathering and writing the results: %.3f ms/case more\n",
           M, 1e3 * c_serial / (double)M, 1e3 * (c_run - c_serial) / (double)M,
           100.0 * (c_run - c_serial) / c_serial, 1e3 * c_run / (double)M,
           1e3 * c_serial / (double)M, 1e3 * (c_all - c_run) / (double)M);
    rm_rf(dir);
    remove(study);
    remove(cheap);
    mrs_sweep_destroy(c);
    mrs_sweep_destroy(s);
    return 0;
}
