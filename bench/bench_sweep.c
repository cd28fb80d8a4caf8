/* Sweep throughput (issue 13): cases per second of the serial loop
 * (mrs_sweep_run_case one case after the other: the baseline), of
 * mrs_sweep_execute with 1 and 2 local worker threads, and of
 * `mpirun -np 2 mrsusp sweep` (2 MPI ranks, one worker each), in the same
 * run; the workers' busy fraction (the cases' own time over run time ×
 * workers: what dispatching loses, independent of how fast the cases run on
 * a loaded machine); MPI's start-up apart; and the dispatch overhead per
 * case: the executor's run time per case with one worker minus the serial
 * loop's, on cases short enough for it to show. Each figure is the best of
 * REPEATS rounds, the configurations taking turns within a round (so a
 * shared machine's load falls on all of them), after a warm-up run (page
 * cache, FFTW's first plans).
 *
 *   ./bench_sweep [CASES [TMPDIR]]     (default 24 cases in /tmp)
 */
#include <cjson/cJSON.h>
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

enum { REPEATS = 5 };

/* One measurement: wall time of the whole call, time spent running cases,
 * the cases' own times added up, and the workers. */
typedef struct timing {
    double wall, run, cases;
    unsigned workers;
} timing;

static void keep_best(timing *best, const timing *t)
{
    if (isfinite(t->wall) && !(t->wall >= best->wall))
        *best = *t;
}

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

/* ---- the serial loop ---------------------------------------------------------- */

/* It runs in a thread of its own, as the executor's workers do: glibc serves
 * the main thread from the brk heap, which it trims after each case's large
 * frees (the recording: 20 channels × 90 000 samples), so a loop in the main
 * thread faults those pages in again for every case and was up to 1.8×
 * slower for the allocator's sake, not the dispatch's. */
typedef struct serial_job {
    const mrs_sweep *s;
    const char *dir;
    timing t;
} serial_job;

static void *serial_thread(void *arg)
{
    serial_job *j = arg;
    j->t = (timing){NAN, NAN, 0.0, 1};
    char cases[1100];
    snprintf(cases, sizeof cases, "%s/cases", j->dir);
    rm_rf(j->dir);
    mrs_error e;
    if (mrs_make_dir(cases, &e))
        return NULL;
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.figures = 0;
    oo.render = 0;
    const double t0 = mrs_clock_seconds();
    for (size_t i = 0; i < mrs_sweep_case_count(j->s); i++) {
        mrs_sweep_outcome o;
        memset(&o, 0, sizeof o);
        if (mrs_sweep_run_case(j->s, i, j->dir, &oo, NULL, &o)) {
            fprintf(stderr, "bench_sweep: case %zu: %s\n", i, o.message);
            return NULL;
        }
        j->t.cases += o.time_s;
    }
    j->t.wall = j->t.run = mrs_clock_seconds() - t0;
    return NULL;
}

static timing serial(const mrs_sweep *s, const char *dir)
{
    serial_job j = {s, dir, {NAN, NAN, NAN, 1}};
    pthread_t t;
    if (pthread_create(&t, NULL, serial_thread, &j) == 0)
        pthread_join(t, NULL);
    return j.t;
}

/* ---- the executor, local and under MPI --------------------------------------------- */

static timing executor(const mrs_sweep *s, const char *dir, unsigned jobs)
{
    timing t = {NAN, NAN, NAN, jobs};
    rm_rf(dir);
    mrs_sweep_options o;
    mrs_sweep_options_default(&o);
    o.jobs = jobs;
    o.output.figures = 0;
    o.output.render = 0;
    mrs_sweep_outcome *out = calloc(mrs_sweep_case_count(s), sizeof *out);
    mrs_sweep_report r;
    mrs_error e;
    const double t0 = mrs_clock_seconds();
    mrs_status st = out ? mrs_sweep_execute(s, dir, &o, out, &r, &e) : MRS_ENOMEM;
    const double t1 = mrs_clock_seconds();
    if (st || r.failed) {
        fprintf(stderr, "bench_sweep: %s\n", st ? e.msg : "a case failed");
    } else {
        t.wall = t1 - t0;
        t.run = r.run_s;
        t.cases = 0.0;
        for (size_t i = 0; i < mrs_sweep_case_count(s); i++)
            t.cases += out[i].time_s;
    }
    free(out);
    return t;
}

/* this_run of DIR/summary.json */
static int read_this_run(const char *dir, timing *t)
{
    char path[1100];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    static char buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    cJSON *j = cJSON_Parse(buf);
    const cJSON *r = cJSON_GetObjectItemCaseSensitive(j, "this_run");
    const cJSON *run = cJSON_GetObjectItemCaseSensitive(r, "run_s");
    const cJSON *cs = cJSON_GetObjectItemCaseSensitive(r, "case_time_s");
    const cJSON *w = cJSON_GetObjectItemCaseSensitive(r, "workers");
    int ok = cJSON_IsNumber(run) && cJSON_IsNumber(cs) && cJSON_IsNumber(w);
    if (ok) {
        t->run = run->valuedouble;
        t->cases = cs->valuedouble;
        t->workers = (unsigned)w->valuedouble;
    }
    cJSON_Delete(j);
    return ok ? 0 : -1;
}

/* `mpirun -np 2 mrsusp sweep` (ranks not bound to a core: the launcher's
 * default for two ranks binds each to one); *startup: the same command on
 * the complete folder (MPI's start-up, the study, the gathering). */
static int mpi_run(const char *study, const char *dir, timing *t, double *startup)
{
    *t = (timing){NAN, NAN, NAN, 2};
    *startup = NAN;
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
    t->wall = mrs_clock_seconds() - t0;
    if (read_this_run(dir, t))
        return -1;
    t0 = mrs_clock_seconds();
    if (system(cmd) != 0)
        return -1;
    *startup = mrs_clock_seconds() - t0;
    return 0;
}

/* ---- report ---------------------------------------------------------------------- */

static void row(const char *what, const timing *t, size_t n, double base)
{
    printf("  %-40s %6.2f s %7.2f cases/s  x%.2f   busy %5.1f %%\n", what, t->wall,
           (double)n / t->wall, base / t->wall, 100.0 * t->cases / (t->run * t->workers));
}

static double load_average(void)
{
    double l = NAN;
    FILE *la = fopen("/proc/loadavg", "r");
    if (la) {
        if (fscanf(la, "%lf", &l) != 1)
            l = NAN;
        fclose(la);
    }
    return l;
}

static void throughput(const mrs_sweep *s, const char *study, const char *dir)
{
    timing ser = {INFINITY, 0, 0, 1}, one = ser, two = ser, mpi = ser, t;
    two.workers = mpi.workers = 2;
    double startup = NAN;
    int have_mpi = 1;
    (void)serial(s, dir); /* warm-up */
    for (int r = 0; r < REPEATS; r++) {
        t = serial(s, dir);
        keep_best(&ser, &t);
        t = executor(s, dir, 1);
        keep_best(&one, &t);
        t = executor(s, dir, 2);
        keep_best(&two, &t);
        double su;
        if (have_mpi && (have_mpi = mpi_run(study, dir, &t, &su) == 0) && t.wall < mpi.wall) {
            mpi = t;
            startup = su;
        }
    }
    const size_t N = mrs_sweep_case_count(s);
    row("serial loop (mrs_sweep_run_case)", &ser, N, ser.wall);
    row("mrs_sweep_execute, 1 worker thread", &one, N, ser.wall);
    row("mrs_sweep_execute, 2 worker threads", &two, N, ser.wall);
    if (have_mpi) {
        row("mpirun -np 2 mrsusp sweep (2 ranks)", &mpi, N, ser.wall);
        timing w = mpi;
        w.wall = mpi.run;
        row("  the same, its cases alone", &w, N, ser.wall);
        printf("  %-40s %6.2f s\n", "  MPI start-up, study, gathering", startup);
    } else {
        printf("  mpirun -np 2: not measured (no MPI in this build, or mpirun missing)\n");
    }
}

static void overhead(const mrs_sweep *c, const char *dir)
{
    timing ser = {INFINITY, 0, 0, 1}, one = ser, t;
    (void)serial(c, dir); /* warm-up */
    for (int r = 0; r < REPEATS; r++) {
        t = serial(c, dir);
        keep_best(&ser, &t);
        t = executor(c, dir, 1);
        keep_best(&one, &t);
    }
    const double M = (double)mrs_sweep_case_count(c);
    printf("dispatch overhead per case (%.0f linear-model load-study cases of %.2f ms): %.3f ms "
           "(the executor's run %.3f ms/case with 1 worker, the serial loop %.3f ms/case); "
           "checking the folder, gathering and writing the results %.3f ms/case more\n",
           M, 1e3 * ser.wall / M, 1e3 * (one.run - ser.wall) / M, 1e3 * one.run / M,
           1e3 * ser.wall / M, 1e3 * (one.wall - one.run) / M);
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
    const double l0 = load_average();
    printf("bench_sweep: %d identify cases, %ld online CPUs, best of %d rounds\n", n,
           sysconf(_SC_NPROCESSORS_ONLN), REPEATS);
    throughput(s, study, dir);
    overhead(c, dir);
    printf("load average (1 min) %.2f before, %.2f after\n", l0, load_average());
    rm_rf(dir);
    remove(study);
    remove(cheap);
    mrs_sweep_destroy(c);
    mrs_sweep_destroy(s);
    return 0;
}
