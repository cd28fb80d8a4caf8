/* Speed of `identify` (issue 3, "Performance"): parse time and MB/s, and the wall
 * time of each stage of mrs_identify() with default settings, then the same chain
 * written with numpy/scipy (bench/identify_chain.py, run with /usr/bin/python3) on
 * the same file and the same samples, and a check that both computed the same
 * thing. Not a ctest test:
 *
 *     bench_identify [options] [REC.csv|REC.mat]
 *
 * Without a file it simulates the 90 s, 10 kHz `paper` protocol (mrs_sim_run with
 * defaults) and writes it to a temporary CSV (mrs_recording_write, exact digits).
 * Targets: processing after parsing >= 10x faster than scipy; CSV parsing
 * >= 100 MB/s (MB = 1e6 bytes). Times are wall clock (CLOCK_MONOTONIC), best of
 * the repetitions. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/params.h"
#include "mrsusp/sim.h"

#ifndef MRS_BENCH_DIR
#define MRS_BENCH_DIR "bench"
#endif
#ifndef MRS_BENCH_CLI
#define MRS_BENCH_CLI "mrsusp"
#endif

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: bench_identify [options] [REC.csv|REC.mat]\n"
            "  no file: simulate the 90 s, 10 kHz 'paper' protocol to a temporary CSV\n"
            "  --reps N         mrs_identify repetitions, best kept (10)\n"
            "  --parse-reps N   mrsusp parse repetitions, best kept (3)\n"
            "  --py-reps N      scipy chain repetitions, best kept (5)\n"
            "  --py-parse-reps N  scipy parse repetitions (1)\n"
            "  --python EXE     (/usr/bin/python3)\n"
            "  --script FILE    (%s/identify_chain.py)\n"
            "  --no-python      mrsusp only\n"
            "  --whole-reps N   whole-process runs of 'mrsusp identify --no-figures' and of\n"
            "                   the scipy script, median kept (5; 0: skip)\n"
            "  --mrsusp EXE     the CLI for the whole-process runs (%s)\n"
            "  --keep           keep the generated CSV (its path is printed)\n"
            "  --tmpdir DIR     where to write the generated CSV ($TMPDIR or /tmp)\n",
            MRS_BENCH_CLI, MRS_BENCH_DIR);
}

/* 'text' for /bin/sh. */
static int shell_quote(char *out, size_t cap, const char *s)
{
    size_t k = 0;
    if (k + 1 >= cap)
        return -1;
    out[k++] = '\'';
    for (; *s; s++) {
        if (*s == '\'') {
            if (k + 4 >= cap)
                return -1;
            memcpy(out + k, "'\\''", 4);
            k += 4;
        } else {
            if (k + 1 >= cap)
                return -1;
            out[k++] = *s;
        }
    }
    if (k + 2 > cap)
        return -1;
    out[k++] = '\'';
    out[k] = '\0';
    return 0;
}

/* Whole stdout of @p cmd (malloc'd), or NULL. */
static char *run_capture(const char *cmd, int *status)
{
    FILE *p = popen(cmd, "r");
    if (!p)
        return NULL;
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    while (buf) {
        if (len + 4096 > cap) {
            char *nb = realloc(buf, cap * 2);
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + len, 1, cap - len - 1, p);
        len += got;
        if (got == 0)
            break;
    }
    *status = pclose(p);
    if (buf)
        buf[len] = '\0';
    return buf;
}

static double jnum(const cJSON *o, const char *name)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static const char *jstr(const cJSON *o, const char *name)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
    return cJSON_IsString(v) ? v->valuestring : "?";
}

static long file_size(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 ? (long)sb.st_size : -1;
}

static int has_ext(const char *path, const char *ext)
{
    size_t n = strlen(path), e = strlen(ext);
    if (n < e)
        return 0;
    for (size_t i = 0; i < e; i++) {
        char c = path[n - e + i];
        if (c >= 'A' && c <= 'Z')
            c = (char)(c - 'A' + 'a');
        if (c != ext[i])
            return 0;
    }
    return 1;
}

/* A copy of @p rec without the metadata key @p key. */
static mrs_recording *strip_meta(const mrs_recording *rec, const char *key, mrs_error *e)
{
    mrs_recording *c = mrs_recording_create(mrs_recording_fs(rec), mrs_recording_length(rec), e);
    for (size_t k = 0; c && k < mrs_recording_channel_count(rec); k++)
        if (mrs_recording_add_channel(c, mrs_recording_channel_name(rec, k),
                                      mrs_recording_channel_unit(rec, k),
                                      mrs_recording_channel_data_const(rec, k), NULL, e)) {
            mrs_recording_destroy(c);
            c = NULL;
        }
    for (size_t k = 0; c && k < mrs_recording_meta_count(rec); k++)
        if (strcmp(mrs_recording_meta_key(rec, k), key) &&
            mrs_recording_set_meta(c, mrs_recording_meta_key(rec, k),
                                   mrs_recording_meta_value(rec, k), e)) {
            mrs_recording_destroy(c);
            c = NULL;
        }
    return c;
}

/* Simulate the paper protocol with defaults and write it as CSV into a new
 * directory under @p tmpdir. Returns 0 and fills @p path / @p dir. */
static int make_recording(const char *tmpdir, char *path, size_t cap, char *dir, size_t dcap)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config cfg;
    mrs_sim_config_default(&cfg);
    mrs_error e;
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    printf("simulating the 'paper' protocol (%zu samples at %g Hz, defaults) ...\n",
           mrs_sim_config_samples(&cfg), cfg.fs);
    fflush(stdout);
    double t0 = now();
    if (mrs_sim_run(&p, &cfg, NULL, &rec, &rep, &e) != MRS_OK) {
        fprintf(stderr, "bench_identify: simulation failed: %s\n", e.msg);
        return 1;
    }
    double t_sim = now() - t0;
    if ((size_t)snprintf(dir, dcap, "%s/mrsusp_bench_identify.XXXXXX", tmpdir) >= dcap ||
        !mkdtemp(dir)) {
        fprintf(stderr, "bench_identify: cannot make a directory in %s: %s\n", tmpdir,
                strerror(errno));
        mrs_recording_destroy(rec);
        return 1;
    }
    int len = snprintf(path, cap, "%s/paper_90s_10kHz.csv", dir);
    if (len < 0 || (size_t)len >= cap) {
        fprintf(stderr, "bench_identify: temporary path too long: %s\n", dir);
        rmdir(dir);
        mrs_recording_destroy(rec);
        return 1;
    }
    if (mrs_recording_meta(rec, "fs")) {
        /* The CSV writer reserves the key 'fs' (it writes the sample rate
         * itself): copy the recording without it. */
        mrs_recording *c = strip_meta(rec, "fs", &e);
        mrs_recording_destroy(rec);
        if (!c) {
            fprintf(stderr, "bench_identify: %s\n", e.msg);
            rmdir(dir);
            return 1;
        }
        rec = c;
    }
    t0 = now();
    if (mrs_recording_write(rec, path, NULL, &e) != MRS_OK) {
        fprintf(stderr, "bench_identify: %s\n", e.msg);
        mrs_recording_destroy(rec);
        rmdir(dir);
        return 1;
    }
    double t_write = now() - t0;
    printf("  simulated in %.1f s, wrote %zu channels x %zu samples (%.1f MB) in %.1f s: %s\n",
           t_sim, mrs_recording_channel_count(rec), mrs_recording_length(rec),
           (double)file_size(path) / 1e6, t_write, path);
    mrs_recording_destroy(rec);
    return 0;
}

typedef struct stages {
    double filter, correlation, harmonic, spectra, total, total_cpu;
} stages;

static double maxd(double a, double b) { return a > b ? a : b; }

/* One table row; scipy columns blank when the scipy chain did not run. */
static void row(const char *label, double mrs, double py)
{
    if (isnan(py))
        printf("%-36s %12.4f %12s %9s\n", label, mrs, "-", "-");
    else
        printf("%-36s %12.4f %12.4f %9.1f\n", label, mrs, py, py / mrs);
}

static int cmp_d(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/*
 * Issue 11 target 4: `mrsusp identify FILE --no-figures -o DIR` and the
 * scipy script (interpreter start, imports, loadmat/loadtxt, the chain once)
 * each as a new process, alternately, median wall times (system(): the
 * shell's start is in both).
 */
static int whole_process(const char *cli, const char *file, const char *tmpdir,
                         const char *cmd_py, int n, double *t_mrs, double *t_py)
{
    double a[64], b[64];
    if (n > 64)
        n = 64;
    char out[4096], qcli[4200], qfile[4200], qout[4200], cmd[16384];
    snprintf(out, sizeof out, "%s/bench_identify_out_%ld", tmpdir, (long)getpid());
    if (shell_quote(qcli, sizeof qcli, cli) || shell_quote(qfile, sizeof qfile, file) ||
        shell_quote(qout, sizeof qout, out))
        return 1;
    for (int r = 0; r < n; r++) {
        snprintf(cmd, sizeof cmd, "rm -rf %s", qout);
        if (system(cmd) != 0)
            return 1;
        snprintf(cmd, sizeof cmd, "%s identify %s --no-figures -o %s >/dev/null", qcli, qfile,
                 qout);
        double t0 = now();
        int rc = system(cmd);
        a[r] = now() - t0;
        t0 = now();
        int rp = system(cmd_py);
        b[r] = now() - t0;
        if (rc != 0 || rp != 0) {
            fprintf(stderr, "bench_identify: whole-process run failed (%s: %d, script: %d)\n",
                    cli, rc, rp);
            return 1;
        }
    }
    snprintf(cmd, sizeof cmd, "rm -rf %s", qout);
    if (system(cmd) != 0)
        return 1;
    qsort(a, (size_t)n, sizeof *a, cmp_d);
    qsort(b, (size_t)n, sizeof *b, cmp_d);
    *t_mrs = n % 2 ? a[n / 2] : 0.5 * (a[n / 2 - 1] + a[n / 2]);
    *t_py = n % 2 ? b[n / 2] : 0.5 * (b[n / 2 - 1] + b[n / 2]);
    return 0;
}

int main(int argc, char **argv)
{
    int reps = 10, parse_reps = 3, py_reps = 5, py_parse_reps = 1, use_python = 1, keep = 0;
    int whole_reps = 5;
    const char *python = "/usr/bin/python3", *script = MRS_BENCH_DIR "/identify_chain.py";
    const char *cli = MRS_BENCH_CLI;
    const char *tmpdir = getenv("TMPDIR");
    const char *file = NULL;
    if (!tmpdir || !*tmpdir)
        tmpdir = "/tmp";
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int more = i + 1 < argc;
        if (!strcmp(a, "--reps") && more)
            reps = atoi(argv[++i]);
        else if (!strcmp(a, "--parse-reps") && more)
            parse_reps = atoi(argv[++i]);
        else if (!strcmp(a, "--py-reps") && more)
            py_reps = atoi(argv[++i]);
        else if (!strcmp(a, "--py-parse-reps") && more)
            py_parse_reps = atoi(argv[++i]);
        else if (!strcmp(a, "--whole-reps") && more)
            whole_reps = atoi(argv[++i]);
        else if (!strcmp(a, "--mrsusp") && more)
            cli = argv[++i];
        else if (!strcmp(a, "--python") && more)
            python = argv[++i];
        else if (!strcmp(a, "--script") && more)
            script = argv[++i];
        else if (!strcmp(a, "--tmpdir") && more)
            tmpdir = argv[++i];
        else if (!strcmp(a, "--no-python"))
            use_python = 0;
        else if (!strcmp(a, "--keep"))
            keep = 1;
        else if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        } else if (a[0] == '-' || file) {
            usage(stderr);
            return 2;
        } else
            file = a;
    }
    if (reps < 1 || parse_reps < 1 || py_reps < 1 || py_parse_reps < 1 || whole_reps < 0) {
        fprintf(stderr, "bench_identify: repetition counts must be >= 1\n");
        return 2;
    }
    mrs_library_init();

    char gen_path[4096] = "", gen_dir[4096] = "";
    if (!file) {
        if (make_recording(tmpdir, gen_path, sizeof gen_path, gen_dir, sizeof gen_dir))
            return 1;
        file = gen_path;
    }
    int rc = 1;
    mrs_recording *rec = NULL;
    mrs_ident_result *res = NULL;
    char *pyout = NULL;
    cJSON *js = NULL;
    const long bytes = file_size(file);
    const int is_csv = has_ext(file, ".csv");

    /* ---- parsing ---- */
    double t_parse = INFINITY, t_parse_cpu = INFINITY;
    for (int r = 0; r < parse_reps; r++) {
        mrs_error e;
        mrs_recording_destroy(rec);
        rec = NULL;
        double c0 = cpu_now(), t0 = now();
        if (mrs_recording_read(file, NULL, &rec, &e) != MRS_OK) {
            fprintf(stderr, "bench_identify: %s\n", e.msg);
            goto done;
        }
        double dt = now() - t0;
        t_parse_cpu = fmin(t_parse_cpu, cpu_now() - c0);
        if (dt < t_parse)
            t_parse = dt;
    }
    printf("file %s: %.1f MB, %zu channels x %zu samples at %g Hz\n", file, (double)bytes / 1e6,
           mrs_recording_channel_count(rec), mrs_recording_length(rec), mrs_recording_fs(rec));

    /* ---- mrs_identify, defaults ---- */
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    mrs_params p;
    mrs_params_default(&p);
    stages best = {INFINITY, INFINITY, INFINITY, INFINITY, INFINITY, INFINITY};
    for (int r = 0; r < reps; r++) {
        mrs_error e;
        mrs_ident_result_free(res);
        res = NULL;
        double c0 = cpu_now(), t0 = now();
        if (mrs_identify(rec, &p, &s, &res, &e) != MRS_OK) {
            fprintf(stderr, "bench_identify: identify: %s\n", e.msg);
            goto done;
        }
        double dt = now() - t0;
        best.total_cpu = fmin(best.total_cpu, cpu_now() - c0);
        best.total = fmin(best.total, dt);
        best.filter = fmin(best.filter, res->time_filter);
        best.correlation = fmin(best.correlation, res->time_correlation);
        best.harmonic = fmin(best.harmonic, res->time_harmonic);
        best.spectra = fmin(best.spectra, res->time_spectra);
    }
    const size_t nf = res->h1->nf, m = res->m;
    const long i0 = lround(res->window_start * res->fs);
    printf("mrsusp: q = %u, fs = %g Hz, window %.3f..%.3f s (%zu samples), f0 = %g Hz, "
           "%zu bands removed, Welch L = %zu, overlap %zu, nfft %zu, K = %zu\n",
           res->q, res->fs, res->window_start, res->window_start + res->window_length, res->n,
           res->f0, res->n_bands, res->nperseg, res->noverlap, res->nfft, res->nsegments);

    /* ---- the scipy chain ---- */
    stages py = {NAN, NAN, NAN, NAN, NAN, NAN};
    static char cmd_py[16384];
    double whole_mrs = NAN, whole_py = NAN;
    double py_parse = NAN, py_parse_cpu = NAN;
    if (use_python) {
        if (!is_csv && !has_ext(file, ".mat")) {
            fprintf(stderr, "bench_identify: the scipy chain reads .csv and .mat only\n");
            goto done;
        }
        char qfile[4200], qpy[4200], qscript[4200], ksa[256] = "", inputs[512] = "";
        if (shell_quote(qfile, sizeof qfile, file) || shell_quote(qpy, sizeof qpy, python) ||
            shell_quote(qscript, sizeof qscript, script)) {
            fprintf(stderr, "bench_identify: path too long\n");
            goto done;
        }
        for (size_t b = 0; b < m; b++) {
            /* k_sa of the input's corner (default parameters, as mrs_identify used) */
            static const char *const C[4] = {"fr", "fl", "rr", "rl"};
            double k = 0;
            for (int c = 0; c < 4; c++)
                if (res->compensated[b] && !strcmp(res->input_names[b] + 5, C[c]))
                    k = p.k_sa[c];
            size_t l = strlen(ksa), li = strlen(inputs);
            snprintf(ksa + l, sizeof ksa - l, "%s%.17g", b ? "," : "", k);
            snprintf(inputs + li, sizeof inputs - li, "%s%s", b ? "," : "", res->input_names[b]);
        }
        char cmd[16384];
        snprintf(cmd, sizeof cmd,
                 "%s %s %s --i0 %ld --n %zu --q %u --fc %.17g --order %u --inputs %s "
                 "--output %s --k-sa %s --f0 %.17g --halfwidth %.17g --nperseg %zu "
                 "--noverlap %zu --nfft %zu --reps %d --parse-reps %d",
                 qpy, qscript, qfile, i0, res->n, res->q, s.aa_cutoff, s.aa_order, inputs,
                 res->output_name, ksa, res->f0, s.band_halfwidth, res->nperseg, res->noverlap,
                 res->nfft, py_reps, py_parse_reps);
        /* the same for a whole-process run: one processing, one parse */
        snprintf(cmd_py, sizeof cmd_py,
                 "%s %s %s --i0 %ld --n %zu --q %u --fc %.17g --order %u --inputs %s "
                 "--output %s --k-sa %s --f0 %.17g --halfwidth %.17g --nperseg %zu "
                 "--noverlap %zu --nfft %zu --reps 1 --parse-reps 1 >/dev/null",
                 qpy, qscript, qfile, i0, res->n, res->q, s.aa_cutoff, s.aa_order, inputs,
                 res->output_name, ksa, res->f0, s.band_halfwidth, res->nperseg, res->noverlap,
                 res->nfft);
        printf("running the scipy chain: %s\n", cmd);
        fflush(stdout);
        int status = 0;
        pyout = run_capture(cmd, &status);
        if (!pyout || status != 0 || !(js = cJSON_Parse(pyout))) {
            fprintf(stderr, "bench_identify: the scipy chain failed (status %d)%s\n", status,
                    pyout && *pyout ? "; its output:" : "");
            if (pyout)
                fputs(pyout, stderr);
            goto done;
        }
        py_parse = jnum(js, "t_parse");
        py.filter = jnum(js, "t_filter");
        py.correlation = jnum(js, "t_correlation");
        py.harmonic = jnum(js, "t_harmonic");
        py.spectra = jnum(js, "t_spectra");
        py.total = jnum(js, "t_total");
        py.total_cpu = jnum(js, "cpu_total");
        py_parse_cpu = jnum(js, "cpu_parse");
        printf("  python %s, numpy %s, scipy %s, reader %s\n", jstr(js, "python"),
               jstr(js, "numpy"), jstr(js, "scipy"), jstr(js, "reader"));
    }

    /* ---- the table ---- */
    const double mb = (double)bytes / 1e6;
    printf("\n%-36s %12s %12s %9s\n", "stage (wall, best of reps)", "mrsusp [s]", "scipy [s]",
           "ratio");
    row(is_csv ? "parse (CSV)" : "parse (MAT)", t_parse, py_parse);
    row("filter + decimate + compensation", best.filter, py.filter);
    row("harmonic removal", best.harmonic, py.harmonic);
    row("correlations (before + after)", best.correlation, py.correlation);
    row("spectra, H1, coherence, peaks", best.spectra, py.spectra);
    row("total after parsing", best.total, py.total);
    row("  CPU time: parse", t_parse_cpu, py_parse_cpu);
    row("  CPU time: total after parsing", best.total_cpu, py.total_cpu);
    if (use_python) {
        printf("parse throughput: mrsusp %.1f MB/s, %s %.1f MB/s (MB = 1e6 bytes)\n",
               mb / t_parse, jstr(js, "reader"), mb / py_parse);
        printf("parse throughput by CPU time: mrsusp %.1f MB/s, %s %.1f MB/s\n",
               mb / t_parse_cpu, jstr(js, "reader"), mb / py_parse_cpu);
    } else {
        printf("parse throughput: mrsusp %.1f MB/s (MB = 1e6 bytes), by CPU time %.1f MB/s\n",
               mb / t_parse, mb / t_parse_cpu);
    }
    int ok_speed = use_python ? py.total / best.total >= 10.0 : -1;
    int ok_parse = is_csv ? mb / t_parse >= 100.0 : -1;
    printf("targets: processing after parsing >= 10x scipy: %s; CSV parsing >= 100 MB/s: %s\n",
           ok_speed < 0 ? "n/a" : ok_speed ? "MET" : "MISSED",
           ok_parse < 0 ? "n/a (not CSV)" : ok_parse ? "MET" : "MISSED");

    /* ---- whole processes: the command against the script, each started afresh ---- */
    if (use_python && whole_reps > 0 &&
        whole_process(cli, file, tmpdir, cmd_py, whole_reps, &whole_mrs, &whole_py))
        goto done;
    if (use_python && whole_reps > 0) {
        printf("whole process (interpreter or program start, reading, processing, results; "
               "median of %d):\n",
               whole_reps);
        printf("  mrsusp identify --no-figures %.3f s, the scipy script %.3f s: %.2f x "
               "(target >= 10x: %s)\n",
               whole_mrs, whole_py, whole_py / whole_mrs,
               whole_py / whole_mrs >= 10.0 ? "MET" : "MISSED");
    }

    /* ---- agreement ---- */
    if (use_python) {
        const cJSON *pr = cJSON_GetObjectItemCaseSensitive(js, "result");
        const cJSON *bins = cJSON_GetObjectItemCaseSensitive(pr, "band_bins");
        const cJSON *absH = cJSON_GetObjectItemCaseSensitive(pr, "absH");
        const cJSON *argH = cJSON_GetObjectItemCaseSensitive(pr, "argH_deg");
        const cJSON *coh = cJSON_GetObjectItemCaseSensitive(pr, "coherence");
        if (!cJSON_IsArray(bins) || !cJSON_IsArray(absH) || !cJSON_IsArray(coh)) {
            fprintf(stderr, "bench_identify: the scipy chain gave no H\n");
            goto done;
        }
        const int nb = cJSON_GetArraySize(bins);
        double dh_all = 0, dh_off = 0, dph_all = 0, dph_off = 0, dc_all = 0, dc_off = 0;
        size_t n_all = 0, n_off = 0, n_valid_mismatch = 0;
        for (int j = 0; j < nb; j++) {
            long k = (long)cJSON_GetArrayItem(bins, j)->valuedouble;
            if (k < 0 || (size_t)k >= nf || !res->h1->valid[k]) {
                n_valid_mismatch++;
                continue;
            }
            int off = !mrs_ident_bin_removed(res, (size_t)k);
            for (size_t b = 0; b < m; b++) {
                double complex h = res->h1->H[b * nf + (size_t)k];
                double ap = cJSON_GetArrayItem(cJSON_GetArrayItem(absH, (int)b), j)->valuedouble;
                double pp = cJSON_GetArrayItem(cJSON_GetArrayItem(argH, (int)b), j)->valuedouble;
                double dh = fabs(cabs(h) - ap) / ap;
                double dp = fabs(remainder(carg(h) * (180.0 / 3.14159265358979323846) - pp, 360.0));
                dh_all = maxd(dh_all, dh);
                dph_all = maxd(dph_all, dp);
                if (off) {
                    dh_off = maxd(dh_off, dh);
                    dph_off = maxd(dph_off, dp);
                }
            }
            double dc = fabs(res->h1->coherence[k] - cJSON_GetArrayItem(coh, j)->valuedouble);
            dc_all = maxd(dc_all, dc);
            n_all++;
            if (off) {
                dc_off = maxd(dc_off, dc);
                n_off++;
            }
        }
        size_t n_mrs_valid = 0;
        for (size_t k = 0; k < nf; k++)
            n_mrs_valid += res->h1->valid[k] && res->h1->f[k] >= 1.0 && res->h1->f[k] <= 25.0;
        printf("\nagreement, 1-25 Hz, bins valid in both (%zu bins; %zu outside the removed "
               "bands; %zu valid in scipy only, %zu in mrsusp only):\n",
               n_all, n_off, n_valid_mismatch, n_mrs_valid - n_all);
        printf("  max rel. diff |H| : %.3g (all), %.3g (off the removed bands)\n", dh_all,
               dh_off);
        printf("  max diff arg H    : %.3g deg (all), %.3g deg (off the bands)\n", dph_all,
               dph_off);
        printf("  max diff coherence: %.3g (all), %.3g (off the bands)\n", dc_all, dc_off);
        static const char *const when[2] = {"corr_before", "corr_after"};
        double dmax = 0;
        for (int w = 0; w < 2; w++) {
            const cJSON *arr = cJSON_GetObjectItemCaseSensitive(pr, when[w]);
            const cJSON *it;
            cJSON_ArrayForEach(it, arr)
            {
                size_t a = (size_t)jnum(it, "a"), b = (size_t)jnum(it, "b");
                const double *cm = w ? res->corr_after : res->corr_before;
                const double *xm = w ? res->xcorr_after : res->xcorr_before;
                const long *lg = w ? res->xcorr_lag_after : res->xcorr_lag_before;
                double c = cm[a * m + b], x = xm[a * m + b];
                printf("  %s %s/%s: corr %.10f vs %.10f, max xcorr %.10f vs %.10f, lag %ld vs "
                       "%ld\n",
                       w ? "after " : "before", res->input_names[a], res->input_names[b], c,
                       jnum(it, "corr"), x, jnum(it, "xcorr"), lg[a * m + b],
                       (long)jnum(it, "lag"));
                dmax = maxd(dmax, maxd(fabs(c - jnum(it, "corr")), fabs(x - jnum(it, "xcorr"))));
            }
        }
        printf("  max abs diff of the correlation figures: %.3g\n", dmax);
        /* resonance peaks / minima of |H_b| (prominence >= 3 dB, off the bands) */
        const cJSON *ex = cJSON_GetObjectItemCaseSensitive(pr, "extrema");
        for (size_t b = 0; b < m; b++) {
            const cJSON *eb = cJSON_GetArrayItem(ex, (int)b);
            for (int kind = 0; kind < 2; kind++) {
                const cJSON *list = cJSON_GetObjectItemCaseSensitive(eb, kind ? "minima" : "peaks");
                const mrs_ident_extremum *me = kind ? res->minima[b] : res->peaks[b];
                size_t mn = kind ? res->n_minima[b] : res->n_peaks[b];
                printf("  %s of |H| %s [Hz]: mrsusp", kind ? "minima" : "peaks ",
                       res->input_names[b]);
                for (size_t j = 0; j < mn; j++)
                    printf(" %.2f", me[j].f);
                printf("; scipy");
                const cJSON *it;
                cJSON_ArrayForEach(it, list)
                {
                    printf(" %.2f", it->valuedouble);
                }
                printf("\n");
            }
        }
        const cJSON *ce = cJSON_GetObjectItemCaseSensitive(pr, "compensation_error");
        for (size_t b = 0; b < m; b++) {
            const cJSON *v = cJSON_GetArrayItem(ce, (int)b);
            if (cJSON_IsNumber(v))
                printf("  spring compensation error %s: %.6g vs %.6g\n", res->input_names[b],
                       res->compensation_error[b], v->valuedouble);
        }
        int agree = dh_off < 1e-6 && dc_off < 1e-6 && dmax < 1e-9;
        printf("  verdict: %s (|H| off the bands < 1e-6 relative, coherence < 1e-6, "
               "correlations < 1e-9)\n",
               agree ? "SAME RESULT" : "DIFFERENT");
        if (!agree)
            goto done;
    }
    rc = 0;
done:
    cJSON_Delete(js);
    free(pyout);
    mrs_ident_result_free(res);
    mrs_recording_destroy(rec);
    if (gen_path[0]) {
        if (keep) {
            printf("kept %s\n", gen_path);
        } else {
            remove(gen_path);
            rmdir(gen_dir);
        }
    }
    return rc;
}
