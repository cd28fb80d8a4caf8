/* Tests of the reproduction report (issue 5, table-driven since issue 9)
 * against made-up numbers: the SPEC §9 table's rows carry the paper's values
 * and ours with the right differences (checked as numbers, row by row, not as
 * sentences), summary.json holds the same numbers under its keys, figures
 * are linked only when they exist, a step that did not run is reported as
 * absent, and bad arguments are refused. The chain itself is tested end to
 * end by tests/cli_reproduce.sh. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>
#include <cjson/cJSON.h>

#include "mrsusp/alloc.h"
#include "mrsusp/reproduce.h"
#include "report/report_internal.h"

/* |a − b| <= tol in double precision (cmocka's float version rounds). */
#define assert_near(a, b, tol) assert_true(fabs((double)(a) - (double)(b)) <= (double)(tol))

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    if (buf)
        buf[n] = '\0';
    fclose(f);
    return buf;
}

static void make_tmpdir(char *buf, size_t cap)
{
    snprintf(buf, cap, "/tmp/mrs_test_reproduce_XXXXXX");
    assert_non_null(mkdtemp(buf));
}

static void rm_rf(const char *dir)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void touch(const char *dir, const char *rel)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, rel);
    char *slash = strrchr(path, '/');
    *slash = '\0';
    char cmd[600];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", path);
    assert_int_equal(system(cmd), 0);
    *slash = '/';
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("x", f);
    fclose(f);
}

/* A result with made-up but plausible numbers; the load study and the damper
 * figures did not run (a note says why for the load study). */
static mrs_reproduce_result *fake_result(void)
{
    mrs_reproduce_result *r = malloc(sizeof *r);
    assert_non_null(r);
    repro_result_init(r);
    r->quick = 1;
    r->seed = 42;
    r->fs = 2000;
    r->t_ramp_up = 2;
    r->t_high = 2;
    r->t_ramp_down = 1;
    r->t_hold = 22;
    r->t_stop = 2;
    r->t_idle = 1;
    r->hold_start = 5;
    r->sync_dip = 0.8;
    r->sync_period = 1.0;
    r->ident_window = 20;
    r->fig7_zoom[0] = 15;
    r->fig7_zoom[1] = 17;
    r->fig7_zoom[2] = 16.6;
    for (int k = 0; k < REPRO_NCASES; k++) {
        repro_case *c = &r->cases[k];
        c->simulated = 1;
        c->identified = k > 0;
        c->corr_before = 0.30 + 0.01 * k;
        c->corr_after = 0.05;
        c->xcorr_before = 0.70;
        c->xcorr_after = 0.10;
        c->xcorr_lag_after_s = 1.0;
        c->coherence_from_hz = 8.0;
        c->coherence_from_dips_hz = 1.5;
        c->coherence_frac_2_25 = 0.97;
        c->coherence_mean_2_25 = 0.99 - 0.001 * k;
        c->n_dips = 1;
        c->dips[0][0] = 7.8;
        c->dips[0][1] = 8.0;
        c->n_dip_values = 2;
        for (int b = 0; b < 2; b++) {
            c->peak_abs_h[b] = 6.0e-3;
            c->peak_abs_h_hz[b] = 1.5;
            c->first_resonance_hz[b] = 1.5;
            c->second_resonance_hz[b] = 5.7;
            c->exciter_resonance_hz[b] = 8.8;
        }
        c->wheel_minimum_hz[0] = 14.5;
        c->wheel_minimum_hz[1] = 17.7;
        c->force_hold_amplitude = k ? 780.0 : 400.0;
        c->force_hold_p2p_half = 390.0;
        c->force_startup_peak = 500.0;
        c->force_stop_peak = 450.0;
    }
    for (int k = 0; k < 9; k++)
        r->natural_hz[k] = 0.56 + k;
    r->natural_ok = 1;
    r->fit.ran = 1;
    r->fit.error_before = 4e-3;
    r->fit.error_after = 1e-6;
    r->fit.n_fitted = 1;
    snprintf(r->fit.keys[0], sizeof r->fit.keys[0], "c_us");
    r->fit.start[0] = 450;
    r->fit.values[0] = 301;
    r->fit.truth[0] = 300;
    r->fit.evaluations = 80;
    r->fit.replay_ran = 1;
    for (int k = 0; k < 5; k++) {
        r->fit.replay_nrmse_start[k] = 0.2 + 0.1 * k;
        r->fit.replay_nrmse_fitted[k] = 0.002 + 0.001 * k;
    }
    r->load.ran = 0; /* the load study "failed" */
    repro_note(r, "load study failed: made-up reason");
    return r;
}

/* The numbers in a cell, in order (ASCII digits; '-' and '+' signs). */
static size_t numbers(const char *s, double *out, size_t max)
{
    size_t n = 0;
    while (*s && n < max) {
        if ((*s >= '0' && *s <= '9') ||
            ((*s == '-' || *s == '+' || *s == '.') && s[1] >= '0' && s[1] <= '9')) {
            char *end;
            out[n++] = strtod(s, &end);
            s = end;
        } else {
            s++;
        }
    }
    return n;
}

/* The cell of @p row under @p key has exactly the numbers @p want (to 1e-9). */
static void check_numbers(const cJSON *row, const char *key, const double *want, size_t n)
{
    const char *cell = cJSON_GetObjectItem(row, key)->valuestring;
    double got[32];
    const size_t m = numbers(cell, got, 32);
    if (m != n)
        print_message("%s: '%s' has %zu numbers, expected %zu\n", key, cell, m, n);
    assert_int_equal(m, n);
    for (size_t i = 0; i < n; i++) {
        if (fabs(got[i] - want[i]) > 1e-9)
            print_message("%s: '%s': number %zu is %g, expected %g\n", key, cell, i, got[i],
                          want[i]);
        assert_near(got[i], want[i], 1e-9);
    }
}

/* The cell's numbers include each of @p want (a note, whose prose has others). */
static void check_has_numbers(const cJSON *row, const char *key, const double *want, size_t n)
{
    const char *cell = cJSON_GetObjectItem(row, key)->valuestring;
    double got[64];
    const size_t m = numbers(cell, got, 64);
    for (size_t i = 0; i < n; i++) {
        size_t j = 0;
        while (j < m && fabs(got[j] - want[i]) > 1e-9)
            j++;
        if (j == m)
            print_message("%s: '%s' lacks the number %g\n", key, cell, want[i]);
        assert_true(j < m);
    }
}

#define NUMS(...) (const double[]){__VA_ARGS__}, sizeof((const double[]){__VA_ARGS__}) / sizeof(double)

/* The row of summary.json's table whose quantity is @p q (must exist). */
static const cJSON *table_row(const cJSON *root, const char *q)
{
    const cJSON *table = cJSON_GetObjectItem(root, "table");
    for (int i = 0; i < cJSON_GetArraySize(table); i++) {
        const cJSON *row = cJSON_GetArrayItem(table, i);
        if (!strcmp(cJSON_GetObjectItem(row, "quantity")->valuestring, q))
            return row;
    }
    print_message("no table row '%s'\n", q);
    fail();
    return NULL;
}

static const char *cell(const cJSON *row, const char *key)
{
    return cJSON_GetObjectItem(row, key)->valuestring;
}

static cJSON *write_and_parse(const mrs_reproduce_result *r, const char *dir, char **md)
{
    mrs_error err = {0};
    assert_int_equal(mrs_reproduce_write_report(r, dir, "mrsusp reproduce --quick", &err), MRS_OK);
    char path[256];
    snprintf(path, sizeof path, "%s/report.md", dir);
    *md = slurp(path);
    assert_non_null(*md);
    snprintf(path, sizeof path, "%s/summary.json", dir);
    char *js = slurp(path);
    assert_non_null(js);
    cJSON *root = cJSON_Parse(js);
    free(js);
    assert_non_null(root);
    return root;
}

/* Rows: quantity → the paper's value, ours and the difference, as numbers. */
static void test_table_rows(void **state)
{
    (void)state;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_reproduce_result *r = fake_result();
    r->cases[2].xcorr_after = 0.30;
    r->cases[3].xcorr_after = 0.30;
    r->cases[3].xcorr_lag_after_s = 0.04;
    char *md;
    cJSON *root = write_and_parse(r, dir, &md);
    const cJSON *row = table_row(root, "force amplitude at the 12 Hz hold, constant 0.36 A");
    assert_string_equal(cell(row, "section"), "Fig. 7: shock-absorber force F_sa,fl");
    check_numbers(row, "paper", NUMS(500));
    check_numbers(row, "mrsusp", NUMS(400, 390));
    check_numbers(row, "difference", NUMS(-100, -20)); /* mrsusp − paper, and in % */
    row = table_row(root, "start-up resonance force, constant / random");
    check_numbers(row, "mrsusp", NUMS(500, 500));
    check_numbers(row, "difference", NUMS(-100, -17, -300, -38));
    row = table_row(root, "stop resonance force, constant / random");
    check_numbers(row, "difference", NUMS(-250, -36, -350, -44));
    check_has_numbers(row, "note", NUMS(2)); /* the ramp-down of 2 s */
    /* Correlations: the paper's before → after beside ours. */
    row = table_row(root, "correlation coefficient, config 1 (0.12/0.08 A), before → after");
    check_numbers(row, "paper", NUMS(0.37, 0.06));
    check_numbers(row, "mrsusp", NUMS(0.31, 0.05));
    check_numbers(row, "difference", NUMS(-0.06, -0.01));
    row = table_row(root, "correlation coefficient, config 2 (0.36/0.15 A), before → after");
    check_numbers(row, "paper", NUMS(0.42, 0.06));
    check_numbers(row, "mrsusp", NUMS(0.32, 0.05));
    row = table_row(root, "max normalised cross-correlation, config 4 (0.78/0.32 A), before → "
                          "after");
    check_numbers(row, "paper", NUMS(0.75, 0.14));
    check_numbers(row, "mrsusp", NUMS(0.70, 0.10));
    check_numbers(row, "difference", NUMS(-0.05, -0.04));
    /* After removal config 2 stays 0.22 above the paper at the lag of the
     * synchronisation period (1 s), config 3 at another lag (0.04 s): the notes
     * tell the two apart; config 1 is within 0.1 of the paper (no remark). */
    row = table_row(root, "max normalised cross-correlation, config 2 (0.36/0.15 A), before → "
                          "after");
    check_numbers(row, "difference", NUMS(-0.03, 0.22));
    assert_non_null(strstr(cell(row, "note"), "at a lag of 1.00 s: the period"));
    assert_non_null(strstr(cell(row, "note"), "11.9 ± k·0.5 Hz"));
    row = table_row(root, "max normalised cross-correlation, config 3 (0.59/0.24 A), before → "
                          "after");
    assert_non_null(strstr(cell(row, "note"), "at a lag of 0.04 s (not the 1 s period"));
    row = table_row(root, "max normalised cross-correlation, config 1 (0.12/0.08 A), before → "
                          "after");
    assert_null(strstr(cell(row, "note"), "lag"));
    /* Paths of config 2. */
    row = table_row(root, "wheel-related minima");
    check_numbers(row, "mrsusp", NUMS(14.50, 17.70, 2));
    check_numbers(row, "difference", NUMS(-1.00, 0.20));
    check_has_numbers(row, "note", NUMS(7.56, 8.56)); /* natural_hz[7], [8] */
    row = table_row(root, "second resonance");
    check_numbers(row, "difference", NUMS(0.20, 0.20, 5.5));
    row = table_row(root, "peak of |H| (1–25 Hz, all configs)");
    check_numbers(row, "mrsusp", NUMS(6.00, 10, 1, 1.50)); /* 6.00·10⁻³, config 1, at 1.5 Hz */
    check_numbers(row, "difference", NUMS(-1.00, 10, -14));
    row = table_row(root, "multiple coherence ≈ 1 (γ² ≥ 0.9) from … to 25 Hz");
    check_numbers(row, "mrsusp",
                  NUMS(1, 1.50, 8.00, 2, 1.50, 8.00, 3, 1.50, 8.00, 4, 1.50, 8.00, 2, 0.9, 7.80,
                       8.00));
    check_numbers(row, "difference", NUMS(2, 0.10)); /* config 2: 1.5 − 1.4 Hz */
    /* The fit: error before → after and the fitted value against the truth. */
    row = table_row(root, "model fit on config 2 (eq. 17), log-|H| error");
    check_numbers(row, "mrsusp", NUMS(0.004, 1e-6, 1, 80));
    check_numbers(row, "difference", NUMS(4000));
    row = table_row(root, "fitted c_us (start → fitted)");
    check_numbers(row, "mrsusp", NUMS(450, 301, 300));
    check_numbers(row, "difference", NUMS(0.3));
    assert_non_null(strstr(cell(row, "note"), "Recovered within 5 %"));
    /* The time-domain replay: start → fitted per channel, the a_sf ratio */
    row = table_row(root, "time-domain replay of config 2, NRMSE (start → fitted)");
    check_numbers(row, "mrsusp", NUMS(0.2, 0.002, 0.3, 0.003, 0.4, 0.004, 0.5, 0.005, 0.6, 0.006));
    assert_string_equal(cell(row, "difference"), "a_sf 100-fold closer");
    /* The Markdown table holds the same rows under its header. */
    assert_non_null(strstr(md, "| quantity | paper | mrsusp | difference | note |"));
    assert_non_null(strstr(md, "| fitted c_us (start → fitted) | (paper: tuned, values in "
                               "Table 2) | 450 → 301 (simulated with 300) |"));
    const cJSON *table = cJSON_GetObjectItem(root, "table");
    assert_int_equal(cJSON_GetArraySize(table), 33); /* 32 rows + 1 fitted parameter */
    cJSON_Delete(root);
    free(md);
    free(r);
    rm_rf(dir);
}

static int has_key_anywhere(const cJSON *x, const char *key)
{
    for (const cJSON *c = x ? x->child : NULL; c; c = c->next) {
        if (c->string && !strcmp(c->string, key))
            return 1;
        if (has_key_anywhere(c, key))
            return 1;
    }
    return 0;
}

/* summary.json: the numbers under their keys. */
static void test_json_keys(void **state)
{
    (void)state;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_reproduce_result *r = fake_result();
    r->damper.n_loops = 2;
    r->damper.loop_peak_force[0] = 180.0;
    r->damper.loop_peak_force[1] = 520.0;
    r->load.fxlms_ok[1] = 1;
    char *md;
    cJSON *root = write_and_parse(r, dir, &md);
    assert_string_equal(cJSON_GetObjectItem(root, "command")->valuestring,
                        "mrsusp reproduce --quick");
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(root, "quick")));
    assert_near(cJSON_GetObjectItem(root, "seed")->valuedouble, 42, 0);
    const cJSON *pr = cJSON_GetObjectItem(root, "protocol");
    assert_near(cJSON_GetObjectItem(pr, "fs_hz")->valuedouble, 2000, 0);
    assert_near(cJSON_GetObjectItem(pr, "hold_start_s")->valuedouble, 5, 0);
    assert_near(cJSON_GetArrayItem(cJSON_GetObjectItem(pr, "fig7_zoom_s"), 2)->valuedouble, 16.6,
                0);
    const cJSON *cases = cJSON_GetObjectItem(root, "cases");
    assert_int_equal(cJSON_GetArraySize(cases), REPRO_NCASES);
    const cJSON *c2 = cJSON_GetArrayItem(cases, 2);
    assert_string_equal(cJSON_GetObjectItem(c2, "name")->valuestring, "config2");
    assert_near(cJSON_GetObjectItem(c2, "current_mean_a")->valuedouble, 0.36, 1e-12);
    const cJSON *corr = cJSON_GetObjectItem(c2, "correlation");
    assert_near(cJSON_GetObjectItem(corr, "coefficient_before")->valuedouble, 0.32, 1e-12);
    assert_near(cJSON_GetObjectItem(corr, "max_normalised_xcorr_after_lag_s")->valuedouble, 1.0,
                0);
    const cJSON *coh = cJSON_GetObjectItem(c2, "coherence");
    const cJSON *dips = cJSON_GetObjectItem(coh, "dips_below_0_9_hz_lo_hi");
    assert_int_equal(cJSON_GetArraySize(dips), 2);
    assert_near(cJSON_GetArrayItem(dips, 1)->valuedouble, 8.0, 0);
    const cJSON *paths = cJSON_GetObjectItem(c2, "paths");
    assert_near(cJSON_GetArrayItem(cJSON_GetObjectItem(paths, "wheel_minimum_hz"), 1)->valuedouble,
                17.7, 0);
    assert_near(cJSON_GetObjectItem(cJSON_GetObjectItem(c2, "force_F_sa_fl"), "hold_amplitude_n")
                    ->valuedouble,
                780, 0);
    assert_true(cJSON_IsFalse(cJSON_GetObjectItem(cJSON_GetArrayItem(cases, 0), "identified")));
    /* NaN becomes null, not a bogus number. */
    assert_true(cJSON_IsNull(cJSON_GetArrayItem(cJSON_GetObjectItem(c2, "achieved_mean_a"), 0)));
    const cJSON *nat = cJSON_GetObjectItem(root, "natural_frequencies_undamped_hz");
    assert_int_equal(cJSON_GetArraySize(nat), 9);
    assert_near(cJSON_GetArrayItem(nat, 8)->valuedouble, 8.56, 1e-12);
    const cJSON *fit = cJSON_GetObjectItem(root, "fit");
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(fit, "ran")));
    assert_near(cJSON_GetObjectItem(cJSON_GetObjectItem(fit, "fitted"), "c_us")->valuedouble, 301,
                0);
    const cJSON *ld = cJSON_GetObjectItem(root, "load_study");
    assert_true(cJSON_IsFalse(cJSON_GetObjectItem(ld, "ran")));
    const cJSON *exp = cJSON_GetObjectItem(ld, "experiment");
    assert_true(cJSON_IsNull(cJSON_GetArrayItem(cJSON_GetObjectItem(exp, "max_abs_phase_change_deg"),
                                                0)));
    const cJSON *fx = cJSON_GetObjectItem(exp, "fxlms_condition_met");
    assert_near(cJSON_GetArrayItem(fx, 0)->valuedouble, 0, 0);
    assert_near(cJSON_GetArrayItem(fx, 1)->valuedouble, 1, 0);
    assert_non_null(cJSON_GetObjectItem(ld, "linear"));
    const cJSON *dm = cJSON_GetObjectItem(root, "damper");
    const cJSON *pk = cJSON_GetObjectItem(dm, "loop_peak_force_n");
    assert_int_equal(cJSON_GetArraySize(pk), 2); /* as many as there are loops */
    assert_near(cJSON_GetArrayItem(pk, 1)->valuedouble, 520, 0);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(dm, "sideband_lo_hz")), 0);
    /* The parallel-development flags are gone. */
    assert_false(has_key_anywhere(root, "available"));
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(root, "notes")), 1);
    /* The table's rows have every column. */
    const cJSON *table = cJSON_GetObjectItem(root, "table");
    for (int i = 0; i < cJSON_GetArraySize(table); i++)
        for (int k = 0; k < 6; k++) {
            static const char *const cols[6] = {"section", "quantity", "paper",
                                                "mrsusp",  "difference", "note"};
            const cJSON *x = cJSON_GetObjectItem(cJSON_GetArrayItem(table, i), cols[k]);
            assert_true(cJSON_IsString(x) && x->valuestring[0]);
        }
    assert_non_null(strstr(md, "seed 42"));
    cJSON_Delete(root);
    free(md);
    free(r);
    rm_rf(dir);
}

/* Every "](X.png)" of the Markdown names an existing file; how many there are. */
static int md_links_exist(const char *md, const char *dir)
{
    int n = 0;
    for (const char *p = strstr(md, "]("); p; p = strstr(p + 2, "](")) {
        const char *end = strchr(p, ')');
        assert_non_null(end);
        if (end - p < 6 || strncmp(end - 4, ".png", 4) != 0)
            continue;
        char path[512];
        snprintf(path, sizeof path, "%s/%.*s", dir, (int)(end - p - 2), p + 2);
        struct stat st;
        if (stat(path, &st) != 0)
            print_message("linked figure %s does not exist\n", path);
        assert_int_equal(stat(path, &st), 0);
        n++;
    }
    return n;
}

static void test_figure_links(void **state)
{
    (void)state;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_reproduce_result *r = fake_result();
    char *md;
    cJSON *root = write_and_parse(r, dir, &md);
    cJSON_Delete(root);
    assert_int_equal(md_links_exist(md, dir), 0); /* no figure in the folder, none linked */
    free(md);
    /* Two figures exist (one without its SVG): exactly those are linked. */
    touch(dir, "figures/fig10_coherence.png");
    touch(dir, "figures/fig10_coherence.svg");
    touch(dir, "config2/ident/psd.png");
    touch(dir, "config2/ident/frf.csv");
    root = write_and_parse(r, dir, &md);
    cJSON_Delete(root);
    assert_int_equal(md_links_exist(md, dir), 2);
    assert_non_null(strstr(md, "[SVG](figures/fig10_coherence.svg)"));
    assert_null(strstr(md, "config2/ident/psd.svg"));
    assert_null(strstr(md, "fig07_force"));
    /* The experiments table links the outputs that exist. */
    assert_non_null(strstr(md, "[frf.csv](config2/ident/frf.csv)"));
    assert_null(strstr(md, "config2/recording.mat"));
    free(md);
    char path[256];
    snprintf(path, sizeof path, "%s/report.html", dir);
    char *html = slurp(path);
    assert_non_null(html);
    assert_non_null(strstr(html, "<img src=\"figures/fig10_coherence.png\""));
    assert_non_null(strstr(html, "<img src=\"config2/ident/psd.png\""));
    assert_null(strstr(html, "fig07_force"));
    assert_non_null(strstr(html, "<th>quantity</th>"));
    free(html);
    free(r);
    rm_rf(dir);
}

/* A step that did not run says so in its rows, never a number. */
static void test_absent_steps(void **state)
{
    (void)state;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_reproduce_result *r = fake_result();
    r->fit.ran = 0;                 /* the fit did not run */
    r->cases[3].identified = 0;     /* config 3 was not identified */
    r->damper.ran_modulation = 1;   /* the modulation ran with one band only */
    r->damper.n_bw = 1;
    r->damper.bandwidth_hz[0] = 5.0;
    r->damper.sideband_lo_hz[0] = 6.5;
    r->damper.sideband_hi_hz[0] = 17.5;
    char *md;
    cJSON *root = write_and_parse(r, dir, &md);
    static const char *const load_rows[] = {
        "first resonance, model loaded (460 kg)",
        "largest phase change, loaded vs unloaded (1.2–25 Hz)",
        "phase change at the loaded first resonance", "FxLMS condition |Δφ| < 90° everywhere",
        "magnitude with passengers"};
    for (size_t i = 0; i < sizeof load_rows / sizeof load_rows[0]; i++) {
        const cJSON *row = table_row(root, load_rows[i]);
        assert_string_equal(cell(row, "mrsusp"), "not run");
        assert_string_equal(cell(row, "difference"), "n/a");
        assert_non_null(strstr(cell(row, "note"), "load study did not run"));
    }
    /* The paper's value still stands beside it. */
    assert_string_equal(cell(table_row(root, load_rows[1]), "paper"),
                        "63° (right), 61° (left), at 1.2 Hz");
    const cJSON *row = table_row(root, "model fit on config 2 (eq. 17), log-|H| error");
    assert_string_equal(cell(row, "mrsusp"), "not run");
    /* No fitted-parameter rows without a fit. */
    const cJSON *table = cJSON_GetObjectItem(root, "table");
    assert_int_equal(cJSON_GetArraySize(table), 32);
    row = table_row(root, "correlation coefficient, config 3 (0.59/0.24 A), before → after");
    assert_string_equal(cell(row, "mrsusp"), "not identified");
    check_numbers(row, "paper", NUMS(0.28, 0.14));
    /* The 5 Hz band ran; the 11 and 25 Hz bands (and the loops) did not. */
    row = table_row(root, "modulation: 5 Hz current band → force sidebands");
    check_numbers(row, "mrsusp", NUMS(6.5, 17.5));
    check_numbers(row, "difference", NUMS(-0.5, 0.5));
    row = table_row(root, "modulation: 11 Hz current band → force sidebands");
    assert_string_equal(cell(row, "mrsusp"), "not run");
    row = table_row(root, "loops grow with frequency at 1.4 A (Fig. 4b)");
    assert_string_equal(cell(row, "mrsusp"), "not run");
    assert_non_null(strstr(cell(row, "note"), "did not run"));
    /* The reason is in the notes, in the JSON and under the report's Notes. */
    const cJSON *notes = cJSON_GetObjectItem(root, "notes");
    assert_string_equal(cJSON_GetArrayItem(notes, 0)->valuestring,
                        "load study failed: made-up reason");
    assert_non_null(strstr(strstr(md, "## Notes"), "- load study failed: made-up reason"));
    assert_true(cJSON_IsFalse(cJSON_GetObjectItem(cJSON_GetObjectItem(root, "fit"), "ran")));
    cJSON_Delete(root);
    free(md);
    free(r);
    rm_rf(dir);
}

static void test_report_errors(void **state)
{
    (void)state;
    mrs_reproduce_result *r = fake_result();
    mrs_error err = {0};
    assert_int_equal(mrs_reproduce_write_report(NULL, "/tmp", NULL, &err), MRS_EINVAL);
    assert_int_equal(mrs_reproduce_write_report(r, "", NULL, &err), MRS_EINVAL);
    assert_int_equal(mrs_reproduce_write_report(r, NULL, NULL, NULL), MRS_EINVAL);
    /* A folder that does not exist: the error names the file. */
    assert_int_not_equal(mrs_reproduce_write_report(r, "/nonexistent-mrs-dir/x", NULL, &err),
                         MRS_OK);
    assert_non_null(strstr(err.msg, "/nonexistent-mrs-dir/x"));
    free(r);
    /* The run refuses a missing folder before doing anything; no result then. */
    mrs_reproduce_options o;
    mrs_reproduce_options_default(&o);
    mrs_reproduce_result *res = (mrs_reproduce_result *)&o; /* must become NULL */
    assert_int_equal(mrs_reproduce_run(NULL, &o, "/nonexistent-mrs-dir/x", &res, &err), MRS_EIO);
    assert_non_null(strstr(err.msg, "/nonexistent-mrs-dir/x"));
    assert_null(res);
    assert_int_equal(mrs_reproduce_run(NULL, &o, NULL, &res, &err), MRS_EINVAL);
    assert_int_equal(mrs_reproduce_run(NULL, &o, "", &res, NULL), MRS_EINVAL);
    assert_int_equal(mrs_reproduce_run(NULL, &o, "/tmp", NULL, &err), MRS_EINVAL);
    /* Invalid parameters are refused naming the key. */
    mrs_params p;
    mrs_params_default(&p);
    p.m_s = -1.0;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    assert_int_not_equal(mrs_reproduce_run(&p, &o, dir, &res, &err), MRS_OK);
    assert_non_null(strstr(err.msg, "m_s"));
    assert_null(res);
    rm_rf(dir);
    /* The accessors and free take NULL. */
    assert_true(isnan(mrs_reproduce_result_time(NULL)));
    assert_int_equal(mrs_reproduce_result_note_count(NULL), 0);
    mrs_reproduce_result_free(NULL);
}

static void test_result_init(void **state)
{
    (void)state;
    mrs_reproduce_result *r = malloc(sizeof *r);
    assert_non_null(r);
    repro_result_init(r);
    assert_string_equal(r->cases[0].name, "constant");
    assert_string_equal(r->cases[4].name, "config4");
    /* The paper's configurations (SPEC §4). */
    assert_near(r->cases[0].current_mean, 0.36, 1e-12);
    assert_near(r->cases[0].current_std, 0.0, 0.0);
    assert_near(r->cases[1].current_mean, 0.12, 1e-12);
    assert_near(r->cases[1].current_std, 0.08, 1e-12);
    assert_near(r->cases[4].current_mean, 0.78, 1e-12);
    assert_near(r->cases[4].current_std, 0.32, 1e-12);
    assert_true(isnan(r->cases[2].corr_after));
    assert_true(isnan(r->cases[2].dips[0][0]));
    assert_true(isnan(r->load.max_phase_change_deg[1]));
    assert_true(isnan(mrs_reproduce_result_time(r)));
    assert_int_equal(r->n_notes, 0);
    for (int i = 0; i < REPRO_MAX_NOTES + 5; i++)
        repro_note(r, "note %d", i);
    assert_int_equal(r->n_notes, REPRO_MAX_NOTES);
    assert_int_equal(mrs_reproduce_result_note_count(r), REPRO_MAX_NOTES);
    assert_string_equal(r->notes[3], "note 3");
    free(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_result_init),
        cmocka_unit_test(test_table_rows),
        cmocka_unit_test(test_json_keys),
        cmocka_unit_test(test_figure_links),
        cmocka_unit_test(test_absent_steps),
        cmocka_unit_test(test_report_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
