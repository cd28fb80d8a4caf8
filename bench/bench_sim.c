/* Speed of the simulator and of the `simulate` command (SPEC §3.10; issue 11
 * targets 1 and 2), every figure beside its baseline measured in the same
 * run, medians of the repeats (the machine is shared: say its load). Not a
 * ctest test:
 *     ./bench_sim [repeats [output-dir [mrsusp-executable]]]   (5, /tmp, the built CLI)
 *
 * 1. Stepping with the recording in memory (target 1): settling (10 s) and
 *    the 90 s paper protocol at 10 kHz, sample by sample exactly as
 *    mrs_sim_run's recording loop (mrs_sim_output_step: outputs of the
 *    sample, then the step), writing the 20 channels' values into arrays
 *    already in memory, laid out as mrs_sim_run's. Inputs are made once beforehand. For the fast
 *    integrator (AB4 + exact hysteresis), the classical RK4 it replaces and
 *    GSL's rkf45 at rtol = atol = 1e-6.
 * 2. mrs_sim_run as a whole (inputs, settling, stepping, sensors, the
 *    recording's fresh memory), "cold" with the C library's allocator (as
 *    the CLI runs it) and "warm" with one that keeps freed blocks.
 * 3. The `simulate` command against the paper's approach (target 2): the
 *    baseline is GSL rkf45 at rtol 1e-6 stopping at every sample of the 56 s
 *    hold experiment and writing nothing (no settling); against it the
 *    whole process `mrsusp simulate --protocol hold --hold 56 -o REC` (the
 *    default settling, the file written, synced and renamed), for MAT
 *    (uncompressed, the default), MAT --compress and CSV.
 * Times are wall clock (CLOCK_MONOTONIC); CPU time beside them where it
 * tells the machine's load apart. */
#define _POSIX_C_SOURCE 200809L
#include "bench_common.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/sim.h"
#include "sim/sim_internal.h"

#ifndef MRS_BENCH_CLI
#define MRS_BENCH_CLI "mrsusp"
#endif

/* ---- the "warm" allocator: freed blocks are kept (by size) for reuse ---- */

enum { POOL_MAX = 256 };
typedef struct {
    size_t size;
    size_t pad; /* keeps the payload 16-byte aligned */
} block_head;
static struct {
    void *blk[POOL_MAX];
    size_t size[POOL_MAX];
    int n;
} g_pool;

static void *pool_malloc(size_t size)
{
    for (int k = 0; k < g_pool.n; k++) {
        if (g_pool.size[k] == size) {
            void *b = g_pool.blk[k];
            g_pool.n--;
            g_pool.blk[k] = g_pool.blk[g_pool.n];
            g_pool.size[k] = g_pool.size[g_pool.n];
            return (block_head *)b + 1;
        }
    }
    block_head *h = malloc(sizeof *h + size);
    if (!h)
        return NULL;
    h->size = size;
    return h + 1;
}

static void pool_free(void *p)
{
    if (!p)
        return;
    block_head *h = (block_head *)p - 1;
    if (h->size >= ((size_t)1 << 16) && g_pool.n < POOL_MAX) {
        g_pool.blk[g_pool.n] = h;
        g_pool.size[g_pool.n] = h->size;
        g_pool.n++;
        return;
    }
    free(h);
}

static void *pool_realloc(void *p, size_t size)
{
    if (!p)
        return pool_malloc(size);
    block_head *h = (block_head *)p - 1;
    if (size <= h->size)
        return p;
    void *q = pool_malloc(size);
    if (!q)
        return NULL;
    memcpy(q, p, h->size);
    pool_free(p);
    return q;
}

static void pool_drain(void)
{
    for (int k = 0; k < g_pool.n; k++)
        free(g_pool.blk[k]);
    g_pool.n = 0;
}

/* ---- 1. stepping with the recording in memory ---- */

typedef struct inputs {
    size_t n;
    double *f, *cur; /* f_r, f_l; i_fr, i_fl (n each) */
    double *out[20]; /* the recorded channels, faulted in beforehand */
    char *block;     /* where they lie */
} inputs;

static int make_inputs(const mrs_params *p, const mrs_sim_config *c, inputs *in)
{
    mrs_error e;
    memset(in, 0, sizeof *in);
    in->n = mrs_sim_config_samples(c);
    in->f = malloc(2 * in->n * sizeof *in->f);
    in->cur = malloc(2 * in->n * sizeof *in->cur);
    /* the channels laid out as mrs_sim_run lays out its recording's (run.c,
     * make_recording: one block, each channel 192 bytes further into its
     * page than the one before, so the per-sample stores do not alias) */
    const size_t stride = (in->n * sizeof(double) + 4095) / 4096 * 4096 + 192;
    in->block = malloc(20 * stride);
    if (in->block)
        memset(in->block, 0, 20 * stride);
    for (int k = 0; k < 20; k++)
        in->out[k] = in->block ? (double *)(void *)(in->block + (size_t)k * stride) : NULL;
    double *o2[2] = {in->cur, in->cur + in->n};
    if (!in->f || !in->cur || !in->out[19] ||
        mrs_sim_protocol_frequencies(c, in->f, in->f + in->n, NULL, NULL, &e) != MRS_OK ||
        mrs_sim_random_currents(o2, 2, in->n, c->fs, c->current_mean, c->current_std,
                                c->current_bandwidth, p->i_max, c->seed, 0, NULL, &e) != MRS_OK) {
        fprintf(stderr, "bench_sim: inputs failed\n");
        return 1;
    }
    return 0;
}

static void free_inputs(inputs *in)
{
    free(in->f);
    free(in->cur);
    free(in->block);
}

/* Settling, then the recording loop of mrs_sim_run (run.c: record()) into
 * in->out. Returns wall seconds, or -1. */
static double stepping(mrs_sim *s, const mrs_sim_config *c, inputs *in, double *cpu)
{
    mrs_error e;
    const size_t N = in->n;
    const double *fr = in->f, *fl = in->f + N, *ifr = in->cur, *ifl = in->cur + N;
    const double i_settle[4] = {c->current_mean, c->current_mean, 0.0, 0.0};
    const double rest[2] = {0.0, 0.0};
    double t0 = bench_now(), c0 = bench_cpu_now();
    if (mrs_sim_reset(s, NULL, i_settle, rest, &e) || mrs_sim_settle(s, c->settle_time, &e))
        return -1.0;
    double X[MRS_NX];
    memcpy(X, mrs_sim_state(s), sizeof X);
    const double i0[4] = {ifr[0], ifl[0], 0.0, 0.0}, f0[2] = {fr[0], fl[0]};
    if (mrs_sim_reset(s, X, i0, f0, &e))
        return -1.0;
    double **o = in->out;
    for (size_t n = 0; n < N; n++) {
        mrs_vehicle_outputs v;
        double U[MRS_NU];
        const int more = n + 1 < N;
        const size_t m = more ? n + 1 : n;
        const double i1[4] = {ifr[m], ifl[m], 0.0, 0.0}, f1[2] = {fr[m], fl[m]};
        if (mrs_sim_output_step(s, &v, U, more ? i1 : NULL, f1, &e) != MRS_OK) {
            fprintf(stderr, "bench_sim: %s\n", e.msg);
            return -1.0;
        }
        o[0][n] = (double)n / c->fs;
        o[1][n] = U[MRS_U_ZR_R];
        o[2][n] = U[MRS_U_ZR_L];
        for (int k = 0; k < 4; k++) {
            o[3 + k][n] = v.F_sa[k];
            o[7 + k][n] = v.F_mr[k];
        }
        o[11][n] = v.z_sa[MRS_FR];
        o[12][n] = v.z_sa[MRS_FL];
        o[13][n] = v.a_sf_hat;
    }
    *cpu = bench_cpu_now() - c0;
    return bench_now() - t0;
}

static int bench_stepping(const mrs_params *p, int repeats)
{
    mrs_sim_config c;
    mrs_sim_config_default(&c); /* paper protocol, 90 s, 10 kHz, settling 10 s */
    const double T = (double)mrs_sim_config_samples(&c) / c.fs;
    inputs in;
    if (make_inputs(p, &c, &in))
        return 1;
    static const char *const names[3] = {"fast", "rk4", "rkf45"};
    double med[3];
    printf("\n1. stepping with the recording in memory: settling %.0f s + the paper protocol, "
           "%.0f s at %.0f Hz (target 1: >= 1000x real time, fast)\n",
           c.settle_time, T, c.fs);
    for (int q = 0; q < 3; q++) {
        mrs_sim_config cq = c;
        cq.integrator = mrs_integrator_lookup(names[q]);
        mrs_error e;
        mrs_sim *s = mrs_sim_create(p, &cq, &e);
        double w[64], cp[64];
        int nr = q == 2 ? (repeats + 1) / 2 : repeats;
        for (int r = 0; r < nr && s; r++)
            if ((w[r] = stepping(s, &cq, &in, &cp[r])) < 0.0)
                return 1;
        unsigned long steps = 0, evals = 0;
        mrs_sim_counters(s, &steps, &evals);
        mrs_sim_destroy(s);
        med[q] = bench_median(w, nr);
        double mc = bench_median(cp, nr);
        printf("  %-6s %7.4f s (CPU %.4f s)  %7.0f x real time   %lu steps, %lu F_X "
               "evaluations after settling\n",
               names[q], med[q], mc, T / med[q], steps, evals);
    }
    printf("  fast / rk4 speed %.2f, fast / rkf45 %.2f\n", med[1] / med[0], med[2] / med[0]);
    free_inputs(&in);
    return 0;
}

/* ---- 2. mrs_sim_run as a whole ---- */

static int bench_run(const mrs_params *p, int repeats, mrs_recording **keep)
{
    static const mrs_allocator pool = {pool_malloc, pool_realloc, pool_free};
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    const double T = (double)mrs_sim_config_samples(&c) / c.fs;
    printf("\n2. mrs_sim_run, paper protocol (inputs, settling, stepping, sensors, the "
           "recording's memory)\n");
    for (int warm = 0; warm < 2; warm++) {
        double w[64];
        if (warm)
            mrs_set_allocator(&pool);
        for (int r = warm ? -1 : 0; r < repeats; r++) { /* warm: one untimed run fills the pool */
            mrs_error e;
            mrs_recording *rec = NULL;
            double t0 = bench_now();
            if (mrs_sim_run(p, &c, NULL, &rec, NULL, &e) != MRS_OK) {
                fprintf(stderr, "bench_sim: %s\n", e.msg);
                mrs_set_allocator(NULL);
                return 1;
            }
            double dt = bench_now() - t0;
            if (r >= 0)
                w[r] = dt;
            if (!warm && keep && r + 1 == repeats)
                *keep = rec;
            else
                mrs_recording_destroy(rec);
        }
        if (warm) {
            mrs_set_allocator(NULL);
            pool_drain();
        }
        double m = bench_median(w, repeats);
        printf("  %s: %7.4f s  %6.0f x real time\n",
               warm ? "warm memory (freed blocks reused)" : "cold memory (as the CLI)       ", m,
               T / m);
    }
    return 0;
}

/* ---- 3. the simulate command against the paper's approach ---- */

/* The floor of any command that leaves a file of @p bytes: writing them
 * from memory already touched into a new file, fsync and rename, as the
 * atomic writer does (seconds; < 0 on failure). */
static double write_floor(const char *dir, const char *buf, size_t bytes)
{
    char tmp[1100], dst[1100];
    snprintf(tmp, sizeof tmp, "%s/bench_sim_floor.tmp", dir);
    snprintf(dst, sizeof dst, "%s/bench_sim_floor.bin", dir);
    double t0 = bench_now();
    FILE *f = fopen(tmp, "wb");
    int bad = !f || fwrite(buf, 1, bytes, f) != bytes || fflush(f) != 0 || fsync(fileno(f)) != 0;
    if (f)
        bad |= fclose(f) != 0;
    bad |= rename(tmp, dst) != 0;
    double t = bench_now() - t0;
    remove(dst);
    return bad ? -1.0 : t;
}

/* GSL rkf45 at rtol = atol = 1e-6 stopping at every sample of the
 * protocol in c, writing nothing, no settling. Wall seconds or -1. */
static double paper_approach(const mrs_params *p, const mrs_sim_config *c0, const inputs *in)
{
    mrs_sim_config c = *c0;
    c.integrator = mrs_integrator_rkf45;
    c.rtol = c.atol = 1e-6;
    mrs_error e;
    mrs_sim *s = mrs_sim_create(p, &c, &e);
    if (!s)
        return -1.0;
    const size_t N = in->n;
    double t0 = bench_now();
    const double i0[4] = {in->cur[0], in->cur[N], 0.0, 0.0}, f0[2] = {in->f[0], in->f[N]};
    mrs_status st = mrs_sim_reset(s, NULL, i0, f0, &e);
    for (size_t k = 1; k < N && !st; k++) {
        const double i[4] = {in->cur[k], in->cur[N + k], 0.0, 0.0}, f[2] = {in->f[k], in->f[N + k]};
        st = mrs_sim_step(s, i, f, &e);
    }
    double dt = bench_now() - t0;
    mrs_sim_destroy(s);
    return st ? -1.0 : dt;
}

static int bench_command(const mrs_params *p, int repeats, const char *dir, const char *cli)
{
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    c.protocol = MRS_PROTOCOL_HOLD;
    c.t_hold = 56.0;
    inputs in;
    if (make_inputs(p, &c, &in))
        return 1;
    printf("\n3. the simulate command, 56 s hold experiment at 10 kHz, against the paper's "
           "approach (target 2: >= 10x, MAT)\n");
    static const char *const kinds[3] = {"MAT (default: v5 uncompressed)", "MAT --compress",
                                         "CSV (exact digits)"};
    static const char *const opts[3] = {"", " --compress", ""};
    static const char *const ext[3] = {"mat", "mat", "csv"};
    double wb[64], wc[3][64], wf[64];
    size_t mat_bytes = 0;
    char *floor_buf = NULL;
    for (int r = 0; r < repeats; r++) { /* interleaved: a change of load hits all alike */
        if ((wb[r] = paper_approach(p, &c, &in)) < 0.0) {
            fprintf(stderr, "bench_sim: the rkf45 baseline failed\n");
            return 1;
        }
        for (int k = 0; k < 3; k++) {
            char cmd[2048];
            snprintf(cmd, sizeof cmd,
                     "'%s' simulate --protocol hold --hold 56%s -o '%s/bench_sim_rec.%s' "
                     "2>/dev/null",
                     cli, opts[k], dir, ext[k]);
            if ((wc[k][r] = bench_run_cmd(cmd)) < 0.0) {
                fprintf(stderr, "bench_sim: '%s' failed\n", cmd);
                return 1;
            }
            char path[1100];
            snprintf(path, sizeof path, "%s/bench_sim_rec.%s", dir, ext[k]);
            const long sz = bench_file_size(path);
            if (r + 1 == repeats)
                printf("  %-32s %.1f MB\n", path, (double)sz / 1e6);
            if (k == 0 && sz > 0 && !floor_buf) {
                mat_bytes = (size_t)sz;
                if ((floor_buf = malloc(mat_bytes)) != NULL)
                    memset(floor_buf, 1, mat_bytes);
            }
            remove(path);
        }
        if (!floor_buf || (wf[r] = write_floor(dir, floor_buf, mat_bytes)) < 0.0) {
            fprintf(stderr, "bench_sim: the file-writing floor failed\n");
            free(floor_buf);
            return 1;
        }
    }
    free(floor_buf);
    const double b = bench_median(wb, repeats);
    printf("  baseline: rkf45 1e-6 stopping at every sample, no output  %7.3f s\n", b);
    const double fl = bench_median(wf, repeats);
    printf("  floor: writing %.1f MB from memory, fsync, rename           %7.3f s   (10x the "
           "baseline needs %.3f s in all)\n",
           (double)mat_bytes / 1e6, fl, b / 10.0);
    for (int k = 0; k < 3; k++) {
        const double m = bench_median(wc[k], repeats);
        printf("  mrsusp simulate -> %-31s %7.3f s   %5.2f x faster than the baseline\n",
               kinds[k], m, b / m);
    }
    free_inputs(&in);
    return 0;
}

/* ---- file writing of the paper recording ---- */

static int write_once(const mrs_recording *rec, const char *path, const mrs_io_options *o)
{
    mrs_error e;
    double t0 = bench_now(), c0 = bench_cpu_now();
    if (mrs_recording_write(rec, path, o, &e) != MRS_OK) {
        fprintf(stderr, "bench_sim: writing %s: %s\n", path, e.msg);
        return 1;
    }
    double w = bench_now() - t0, cpu = bench_cpu_now() - c0;
    const long size = bench_file_size(path);
    printf("  %-34s %7.3f s (CPU %.3f s), %6.1f MB, %6.0f MB/s\n", path, w, cpu,
           (double)size / 1e6, (double)size / 1e6 / w);
    remove(path);
    return 0;
}

int main(int argc, char **argv)
{
    int repeats = argc > 1 ? atoi(argv[1]) : 5;
    const char *dir = argc > 2 ? argv[2] : "/tmp";
    const char *cli = argc > 3 ? argv[3] : MRS_BENCH_CLI;
    if (repeats < 1)
        repeats = 1;
    if (repeats > 64)
        repeats = 64;
    mrs_params p;
    mrs_params_default(&p);
    bench_print_load();
    printf("medians of %d repeats, wall time\n", repeats);
    mrs_recording *keep = NULL;
    if (bench_stepping(&p, repeats) || bench_run(&p, repeats, &keep) ||
        bench_command(&p, repeats, dir, cli))
        return 1;
    printf("\nfile writing of the paper recording (mrs_recording_write, %zu samples x %zu "
           "channels)\n",
           mrs_recording_length(keep), mrs_recording_channel_count(keep));
    char path[1024];
    mrs_io_options o;
    mrs_io_options_default(&o);
    int bad = 0;
    snprintf(path, sizeof path, "%s/bench_sim.mat", dir);
    bad |= write_once(keep, path, &o);
    o.mat_version = MRS_MAT_V5;
    snprintf(path, sizeof path, "%s/bench_sim_z.mat", dir);
    bad |= write_once(keep, path, &o);
    snprintf(path, sizeof path, "%s/bench_sim.csv", dir);
    bad |= write_once(keep, path, NULL);
    mrs_recording_destroy(keep);
    bench_print_load();
    return bad;
}
