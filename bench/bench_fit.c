/* Speed of the model fit (issue 11, target 5: fit >= 3x faster at the same
 * result), whole `mrsusp fit` processes against the v0.1 path measured in
 * the same run, medians of the repeats. Not a ctest test:
 *     ./bench_fit [repeats [dir [v0.1-cli]]]   (3, /tmp, none)
 *
 * The recording is the 56 s hold experiment at 10 kHz (`mrsusp simulate
 * --protocol hold --hold 56`, default parameters); the fit adjusts c_us,
 * k_t_fr, zeta_res and g_res from a start away from the truth (c_us 420,
 * zeta_res 0.06). Four runs of the same command:
 *   v0.1:   --integrator rk4 --sim-decimate 1 with glibc's allocator
 *           defaults (MRSUSP_MALLOC=system): what the fit cost before
 *           issue 11;
 *   AB4:    the fast integrator (AB4 + exact Bouc-Wen flow), still at the
 *           recording's 10 kHz and with glibc's defaults;
 *   + the CLI's allocator settings (freed recordings reused instead of
 *           faulted in again);
 *   now:    the defaults: also simulated at 2 kHz (automatic
 *           --sim-decimate, the 0.1 ms integrator step kept).
 * The first row emulates v0.1 with today's code; the code shared with it
 * gets faster too (identify's plans, buffers and threads), so with a third
 * argument, the CLI built from the commit before issue 11 (see
 * bench/README.md), that binary runs the same fit first and is the
 * baseline of the headline ratio. Each prints its wall time, the
 * evaluations, the error after the fit and the fitted values (from
 * summary.json), so "the same result" is visible. */
#define _POSIX_C_SOURCE 200809L
#include "bench_common.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cjson/cJSON.h>

#ifndef MRS_BENCH_CLI
#define MRS_BENCH_CLI "mrsusp"
#endif

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = n > 0 ? malloc((size_t)n + 1) : NULL;
    if (b && fread(b, 1, (size_t)n, f) == (size_t)n)
        b[n] = '\0';
    else {
        free(b);
        b = NULL;
    }
    fclose(f);
    return b;
}

/* The fit's outcome from DIR/summary.json, one line. */
static void outcome(const char *dir)
{
    char path[2048];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    char *text = slurp(path);
    cJSON *j = text ? cJSON_Parse(text) : NULL;
    free(text);
    if (!j) {
        printf("      (no summary.json)\n");
        return;
    }
    const cJSON *e = cJSON_GetObjectItemCaseSensitive(j, "error_after");
    const cJSON *ev = cJSON_GetObjectItemCaseSensitive(j, "evaluations");
    printf("      error after %.4g, %d evaluations, fitted", cJSON_IsNumber(e) ? e->valuedouble : -1.0,
           cJSON_IsNumber(ev) ? ev->valueint : -1);
    const cJSON *fit = cJSON_GetObjectItemCaseSensitive(j, "fitted"), *v;
    cJSON_ArrayForEach(v, fit) printf(" %s %.6g", v->string, v->valuedouble);
    printf("\n");
    cJSON_Delete(j);
}

int main(int argc, char **argv)
{
    int repeats = argc > 1 ? atoi(argv[1]) : 3;
    const char *dir = argc > 2 ? argv[2] : "/tmp";
    const char *cli = MRS_BENCH_CLI;
    const char *old = argc > 3 ? argv[3] : NULL; /* the v0.1 binary */
    if (repeats < 1)
        repeats = 1;
    bench_print_load();
    printf("medians of %d repeats, wall time of whole processes\n", repeats);
    char rec[1024], cmd[4096];
    snprintf(rec, sizeof rec, "%s/bench_fit_rec.mat", dir);
    snprintf(cmd, sizeof cmd,
             "%s simulate --protocol hold --hold 56 --seed 1 -o %s 2>/dev/null", cli, rec);
    if (bench_run_cmd(cmd) < 0) {
        fprintf(stderr, "bench_fit: simulate failed: %s\n", cmd);
        return 1;
    }
    double old_med = 0.0;
    if (old) {
        double t[64];
        int n = repeats < 64 ? repeats : 64;
        char out[1024];
        snprintf(out, sizeof out, "%s/bench_fit_old", dir);
        for (int r = 0; r < n; r++) {
            snprintf(cmd, sizeof cmd,
                     "%s fit %s --fit-params c_us,k_t_fr,zeta_res,g_res --set c_us=420 "
                     "--set zeta_res=0.06 --no-figures --force -o %s >/dev/null 2>&1",
                     old, rec, out);
            if ((t[r] = bench_run_cmd(cmd)) < 0) {
                fprintf(stderr, "bench_fit: failed: %s\n", cmd);
                return 1;
            }
        }
        qsort(t, (size_t)n, sizeof t[0], bench_cmp_d);
        old_med = t[n / 2];
        printf("  %-40s %7.2f s\n", "the v0.1 binary", old_med);
        outcome(out);
    }
    static const struct {
        const char *name, *env, *opts;
    } V[4] = {{"v0.1 settings (rk4, 10 kHz, glibc)", "MRSUSP_MALLOC=system",
               "--integrator rk4 --sim-decimate 1"},
              {"AB4, 10 kHz, glibc defaults", "MRSUSP_MALLOC=system", "--sim-decimate 1"},
              {"AB4, 10 kHz, freed memory reused", "", "--sim-decimate 1"},
              {"now (AB4, 2 kHz, memory reused)", "", ""}};
    double med[4];
    for (int v = 0; v < 4; v++) {
        double t[64];
        int n = repeats < 64 ? repeats : 64;
        char out[1024];
        snprintf(out, sizeof out, "%s/bench_fit_%d", dir, v);
        for (int r = 0; r < n; r++) {
            snprintf(cmd, sizeof cmd,
                     "env %s %s fit %s --fit-params c_us,k_t_fr,zeta_res,g_res --set c_us=420 "
                     "--set zeta_res=0.06 %s --no-figures --force -o %s >/dev/null 2>&1",
                     V[v].env, cli, rec, V[v].opts, out);
            t[r] = bench_run_cmd(cmd);
            if (t[r] < 0) {
                fprintf(stderr, "bench_fit: failed: %s\n", cmd);
                return 1;
            }
        }
        qsort(t, (size_t)n, sizeof t[0], bench_cmp_d);
        med[v] = t[n / 2];
        printf("  %-40s %7.2f s\n", V[v].name, med[v]);
        outcome(out);
    }
    printf("  speed-up against v0.1's settings: AB4 %.2fx, + memory reuse %.2fx, now %.2fx\n",
           med[0] / med[1], med[0] / med[2], med[0] / med[3]);
    if (old)
        printf("  now against the v0.1 binary: %.2fx (target 3x)\n", old_med / med[3]);
    remove(rec);
    return 0;
}
