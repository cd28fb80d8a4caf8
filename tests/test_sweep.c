/* The sweep module (issue 13): the seed formula against an independent
 * implementation, the study file's expansion (order, ids, ranges, draws),
 * every refusal before any case runs (with the file's line), each kind's
 * declared summary.json numbers against what its cases write (both ways),
 * failed cases recorded and run again, a stopped sweep finished by a rerun
 * with the same results, folders of other studies and of users refused,
 * one sweep per folder, and allocation failures while reading a study. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <cjson/cJSON.h>
#include <complex.h>
#include <dirent.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mrsusp/io.h"
#include "mrsusp/linearize.h"
#include "mrsusp/spath.h"
#include "mrsusp/sweep.h"
#include "sweep/sweep_internal.h"

#include "fail_alloc.h"

/* ---- helpers ------------------------------------------------------------------- */

typedef struct fixture {
    char root[256];
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    snprintf(f->root, sizeof f->root, "/tmp/mrs_test_sweep.XXXXXX");
    if (!f || !mkdtemp(f->root))
        return -1;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    sw_remove_tree(f->root);
    free(f);
    return 0;
}

static const char *path_in(const fixture *f, const char *name, char *buf, size_t cap)
{
    snprintf(buf, cap, "%s/%s", f->root, name);
    return buf;
}

static const char *write_file(const fixture *f, const char *name, const char *text)
{
    static char buf[512];
    path_in(f, name, buf, sizeof buf);
    FILE *fp = fopen(buf, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    return buf;
}

/* A short identification (a 4 s hold, a 3 s window): about 0.1 s a case. */
#define QUICK                                                                                      \
    "kind = \"identify\";\nseed = 3;\n"                                                            \
    "sim = { protocol = \"hold\"; t_hold = 4.0; settle_time = 1.0; };\n"                           \
    "ident = { window_length = 3.0; };\n"

static mrs_sweep *load_text(const fixture *f, const char *text, mrs_error *e)
{
    const char *p = write_file(f, "study.cfg", text);
    char path[512];
    snprintf(path, sizeof path, "%s", p);
    return mrs_sweep_load(path, e);
}

static char *slurp(const char *path)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return NULL;
    fseek(fp, 0, SEEK_END);
    long n = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    char *t = malloc((size_t)n + 1);
    size_t got = fread(t, 1, (size_t)n, fp);
    t[got] = '\0';
    fclose(fp);
    return t;
}

static mrs_sweep_options quiet_options(unsigned jobs)
{
    mrs_sweep_options o;
    mrs_sweep_options_default(&o);
    o.jobs = jobs;
    o.output.figures = 0;
    o.output.render = 0;
    o.output.command = "test_sweep";
    return o;
}

/* ---- the seed -------------------------------------------------------------------- */

static void test_seed_formula(void **state)
{
    (void)state;
    /* from a Python transcription of the formula in sweep.h (exact integers) */
    static const struct {
        unsigned long seed;
        size_t k;
        unsigned long want;
    } T[] = {{1, 0, 1216681718UL},       {1, 1, 1601554128UL},
             {3, 0, 243632754UL},        {3, 7, 1908508304UL},
             {2147483647UL, 999999, 1371754929UL}, {0, 0, 1896895516UL}};
    for (size_t i = 0; i < sizeof T / sizeof T[0]; i++)
        assert_int_equal(mrs_sweep_case_seed(T[i].seed, T[i].k), T[i].want);
}

/* ---- expansion ------------------------------------------------------------------- */

static void test_expansion(void **state)
{
    fixture *f = *state;
    mrs_error e;
    mrs_sweep *s = load_text(f,
                             QUICK "grid = { params = { m_s = [300.0, 380.0, 460.0]; };\n"
                                   "  sim = { current_mean = { from = 0.1; to = 0.3; step = 0.1; "
                                   "}; }; };\n"
                                   "replicates = 2;\ncollect = [\"coherence.mean\"];\n",
                             &e);
    assert_non_null(s);
    assert_int_equal(mrs_sweep_case_count(s), 3 * 3 * 2);
    assert_string_equal(mrs_sweep_case_id(s, 0), "0000");
    assert_string_equal(mrs_sweep_case_id(s, 17), "0017");
    assert_null(mrs_sweep_case_id(s, 18));
    assert_int_equal(mrs_sweep_varied_count(s), 2);
    assert_string_equal(mrs_sweep_varied_name(s, 0), "m_s");
    assert_string_equal(mrs_sweep_varied_name(s, 1), "current_mean");
    /* the first key slowest, replicates innermost; a 0.1 step gives 0.3 */
    static const char *const MS[18] = {"300", "300", "300", "300", "300", "300",
                                       "380", "380", "380", "380", "380", "380",
                                       "460", "460", "460", "460", "460", "460"};
    static const char *const CM[6] = {"0.1", "0.1", "0.2", "0.2", "0.3", "0.3"};
    for (size_t i = 0; i < 18; i++) {
        assert_string_equal(mrs_sweep_case_value(s, i, 0), MS[i]);
        assert_string_equal(mrs_sweep_case_value(s, i, 1), CM[i % 6]);
        assert_int_equal(mrs_sweep_case_seed_of(s, i), mrs_sweep_case_seed(3, i));
    }
    mrs_sweep_destroy(s);

    /* common seeds: the grid points share the replicates' seeds */
    s = load_text(f,
                  QUICK "grid = { params = { m_s = [300.0, 460.0]; }; };\nreplicates = 3;\n"
                        "common_seeds = true;\ncollect = [\"coherence.mean\"];\n",
                  &e);
    assert_non_null(s);
    for (size_t i = 0; i < 6; i++)
        assert_int_equal(mrs_sweep_case_seed_of(s, i), mrs_sweep_case_seed(3, i % 3));
    mrs_sweep_destroy(s);

    /* count and log ranges; a step that does not reach 'to' stops before it */
    s = load_text(f,
                  QUICK "grid = { params = { m_s = { from = 100.0; to = 1000.0; count = 3; log = "
                        "true; }; };\n  sim = { t_hold = { from = 4.0; to = 5.0; step = 0.3; }; "
                        "}; };\ncollect = [\"coherence.mean\"];\n",
                  &e);
    assert_non_null(s);
    assert_int_equal(mrs_sweep_case_count(s), 3 * 4);
    assert_string_equal(mrs_sweep_case_value(s, 4, 0), "316.227766016838");
    static const char *const TH[4] = {"4", "4.3", "4.6", "4.9"};
    for (size_t i = 0; i < 4; i++)
        assert_string_equal(mrs_sweep_case_value(s, i, 1), TH[i]);
    mrs_sweep_destroy(s);

    /* more digits than the ids' four */
    s = load_text(f, QUICK "grid = { params = { m_s = { from = 300.0; to = 400.0; count = 12000; "
                           "}; }; };\ncollect = [\"coherence.mean\"];\n",
                  &e);
    assert_non_null(s);
    assert_string_equal(mrs_sweep_case_id(s, 11999), "11999");
    assert_string_equal(mrs_sweep_case_id(s, 7), "00007");
    mrs_sweep_destroy(s);
}

static void test_random_draws(void **state)
{
    fixture *f = *state;
    mrs_error e;
    const char *one = QUICK
        "random = { count = 2000; seed = 11;\n"
        "  params = { c_us = { dist = \"uniform\"; min = 200.0; max = 400.0; }; }; };\n"
        "collect = [\"coherence.mean\"];\n";
    mrs_sweep *s = load_text(f, one, &e);
    assert_non_null(s);
    assert_int_equal(mrs_sweep_case_count(s), 2000);
    double sum = 0.0, first[5];
    for (size_t i = 0; i < 2000; i++) {
        double x = strtod(mrs_sweep_case_value(s, i, 0), NULL);
        assert_true(x >= 200.0 && x <= 400.0);
        sum += x;
        if (i < 5)
            first[i] = x;
    }
    /* mean of 2000 uniform draws: 300 ± 4 standard errors (57.7/√2000 = 1.29) */
    assert_true(fabs(sum / 2000.0 - 300.0) < 4 * 1.29);
    mrs_sweep_destroy(s);

    /* a second random key (before it in the file) leaves the first one's draws */
    s = load_text(f,
                  QUICK "random = { count = 2000; seed = 11;\n"
                        "  params = { c_us = { dist = \"uniform\"; min = 200.0; max = 400.0; }; "
                        "};\n  sim = { current_mean = { dist = \"normal\"; mean = 0.36; std = 0.1; "
                        "min = 0.2; max = 0.5; }; }; };\n"
                        "collect = [\"coherence.mean\"];\n",
                  &e);
    assert_non_null(s);
    for (size_t i = 0; i < 5; i++)
        assert_true(strtod(mrs_sweep_case_value(s, i, 0), NULL) == first[i]);
    for (size_t i = 0; i < 2000; i++) {
        double x = strtod(mrs_sweep_case_value(s, i, 1), NULL);
        assert_true(x >= 0.2 && x <= 0.5);
    }
    mrs_sweep_destroy(s);

    /* choice of texts */
    s = load_text(f,
                  "kind = \"control\";\nrandom = { count = 50; control = { controller = { dist = "
                  "\"choice\"; values = [\"passive\", \"skyhook\"]; }; }; };\n"
                  "collect = [\"metrics.rms_a_sf\"];\n",
                  &e);
    assert_non_null(s);
    int seen[2] = {0, 0};
    for (size_t i = 0; i < 50; i++) {
        const char *v = mrs_sweep_case_value(s, i, 0);
        assert_true(!strcmp(v, "passive") || !strcmp(v, "skyhook"));
        seen[!strcmp(v, "skyhook")] = 1;
    }
    assert_true(seen[0] && seen[1]);
    mrs_sweep_destroy(s);
}

/* ---- refusals -------------------------------------------------------------------- */

static void test_refusals(void **state)
{
    fixture *f = *state;
    static const struct {
        const char *text;
        int line;       /* 0: no line */
        const char *has;
    } T[] = {
        {"kind = \"identify\";\nbogus = 1;\ncollect = [\"coherence.mean\"];\n", 2,
         "unknown key 'bogus'"},
        {"kind = \"identify\";\nsim = { protocl = \"hold\"; };\ncollect = [\"coherence.mean\"];\n",
         2, "unknown key sim.protocl"},
        {"kind = \"identify\";\nparams = { m_z = 3.0; };\ncollect = [\"coherence.mean\"];\n", 2,
         "unknown parameter params.m_z"},
        {"kind = \"identify\";\ngrid = { params = {\n m_s = []; }; };\n"
         "collect = [\"coherence.mean\"];\n",
         3, "empty list"},
        {"kind = \"identify\";\ngrid = { params = { m_s = { from = 400.0; to = 300.0; step = "
         "10.0; }; }; };\ncollect = [\"coherence.mean\"];\n",
         2, "range of m_s is empty"},
        {"kind = \"identify\";\ngrid = { params = { m_s = { from = 300.0; to = 400.0; count = 0; "
         "}; }; };\ncollect = [\"coherence.mean\"];\n",
         2, "empty: count = 0"},
        {"kind = \"identify\";\nrandom = { count = 0; };\ncollect = [\"coherence.mean\"];\n", 2,
         "draws nothing"},
        {"kind = \"identify\";\n\n\ncollect = [\"coherence.mean\",\n \"coherence.meen\"];\n", 5,
         "no identify case produces 'coherence.meen'"},
        {"kind = \"identify\";\ncollect = [\"peaks.F_mr_rr[0].f_hz\"];\n", 2,
         "no identify case produces"},
        {"kind = \"load-study\";\ncollect = [\"coherence.mean\"];\n", 2,
         "no load-study case produces"},
        {"kind = \"identify\";\ncollect = [\"peaks..f_hz\"];\n", 2, "empty name"},
        {"kind = \"identify\";\ngrid = { sim = { current_mean = [0.2, -1.0]; }; };\n"
         "collect = [\"coherence.mean\"];\n",
         2, "case 0001"},
        {"kind = \"identify\";\nsim = { seed = 4; };\ncollect = [\"coherence.mean\"];\n", 2,
         "sim.seed cannot be set"},
        {"kind = \"identify\";\nload = { mass = 400.0; };\ncollect = [\"coherence.mean\"];\n", 2,
         "does not apply to identify"},
        {"kind = \"identify\";\nident = { window_length = \"x\"; };\n"
         "collect = [\"coherence.mean\"];\n",
         2, "window_length"},
        {"kind = \"identify\";\nsim = { current_std = -1.0; };\ncollect = [\"coherence.mean\"];\n",
         2, "current_std"},
        {"kind = \"identify\";\ngrid = { params = { m_s = [300.0]; }; sim = {}; params2 = {}; };\n"
         "collect = [\"coherence.mean\"];\n",
         2, "unknown key 'params2' in grid"},
        {"kind = \"identify\";\n", 0, "'collect' is missing"},
        {"collect = [\"coherence.mean\"];\n", 0, "'kind' is missing"},
        {"kind = \"identifi\";\ncollect = [\"coherence.mean\"];\n", 1, "unknown kind"},
        {"kind = \"control\";\ncontrol = { controller = \"magic\"; };\n"
         "collect = [\"metrics.rms_a_sf\"];\n",
         2, "not one of"},
        {"kind = \"identify\";\nseed = 3;\nrandom = { count = 3; params = { c_us = { dist = "
         "\"uniform\"; min = 400.0; max = 200.0; }; }; };\ncollect = [\"coherence.mean\"];\n",
         3, "empty or bad uniform"},
        {"kind = \"identify\";\ncollect = [\"coherence.mean\"]\n x = ;\n", 3, ""},
    };
    for (size_t i = 0; i < sizeof T / sizeof T[0]; i++) {
        mrs_error e;
        mrs_error_clear(&e);
        mrs_sweep *s = load_text(f, T[i].text, &e);
        if (s)
            fail_msg("study %zu was accepted:\n%s", i, T[i].text);
        assert_int_not_equal(e.code, MRS_OK);
        char want[600];
        snprintf(want, sizeof want, "%s/study.cfg:%d: ", f->root, T[i].line);
        if (T[i].line && strncmp(e.msg, want, strlen(want)) != 0)
            fail_msg("study %zu: message '%s' does not start with '%s'", i, e.msg, want);
        if (!strstr(e.msg, T[i].has))
            fail_msg("study %zu: message '%s' lacks '%s'", i, e.msg, T[i].has);
    }
    mrs_error e;
    assert_null(mrs_sweep_load("/nonexistent/study.cfg", &e));
    assert_int_equal(e.code, MRS_ENOTFOUND);
    assert_null(mrs_sweep_load(NULL, NULL));
    mrs_sweep_destroy(NULL);
}

/* ---- declared outputs ------------------------------------------------------------------ */

typedef struct leaves {
    char **paths;
    size_t n, cap;
} leaves;

static void walk(const cJSON *j, const char *at, leaves *l)
{
    char p[1024];
    if (cJSON_IsObject(j)) {
        for (const cJSON *c = j->child; c; c = c->next) {
            snprintf(p, sizeof p, "%s%s%s", at, at[0] ? "." : "", c->string);
            walk(c, p, l);
        }
        return;
    }
    if (cJSON_IsArray(j)) {
        int k = 0;
        for (const cJSON *c = j->child; c; c = c->next, k++) {
            snprintf(p, sizeof p, "%s[%d]", at, k);
            walk(c, p, l);
        }
        return;
    }
    if (!cJSON_IsNumber(j) && !cJSON_IsBool(j) && !cJSON_IsNull(j) && !cJSON_IsString(j))
        return;
    if (cJSON_IsString(j)) {
        char *end;
        strtod(j->valuestring, &end);
        if (end == j->valuestring || *end)
            return; /* a text, not a number */
    }
    if (l->n == l->cap) {
        l->cap = l->cap ? 2 * l->cap : 256;
        l->paths = realloc(l->paths, l->cap * sizeof *l->paths);
    }
    l->paths[l->n++] = strdup(at);
}

/* Every number of @p dir/summary.json is declared by @p kind, and every
 * declared path is written (but those in @p absent). */
static void check_outputs(const char *dir, const char *kind, const char *const *absent)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    char *t = slurp(path);
    assert_non_null(t);
    cJSON *j = cJSON_Parse(t);
    assert_non_null(j);
    leaves l = {0};
    walk(j, "", &l);
    const char *const *decl = mrs_sweep_kind_outputs(kind);
    static const char *const INPUTS[] = {"F_mr_fr", "F_mr_fl"};
    for (size_t i = 0; i < l.n; i++)
        if (!sw_path_declared(l.paths[i], decl, INPUTS, 2))
            fail_msg("%s: '%s' is written but not declared", kind, l.paths[i]);
    for (size_t k = 0; decl[k]; k++) {
        const char *one[2] = {decl[k], NULL};
        int found = 0, skip = 0;
        for (size_t i = 0; i < l.n && !found; i++)
            found = sw_path_declared(l.paths[i], one, INPUTS, 2);
        for (size_t a = 0; absent && absent[a] && !skip; a++)
            skip = strcmp(absent[a], decl[k]) == 0;
        if (!found && !skip)
            fail_msg("%s: '%s' is declared but not written", kind, decl[k]);
        if (found && skip)
            fail_msg("%s: '%s' is written after all: take it off the list", kind, decl[k]);
    }
    for (size_t i = 0; i < l.n; i++)
        free(l.paths[i]);
    free(l.paths);
    cJSON_Delete(j);
    free(t);
}

static void run_one(const fixture *f, const char *text, const char *name, char *case_dir,
                    size_t cap)
{
    mrs_error e;
    mrs_sweep *s = load_text(f, text, &e);
    if (!s)
        fail_msg("%s", e.msg);
    char dir[512], cases[600];
    path_in(f, name, dir, sizeof dir);
    snprintf(cases, sizeof cases, "%s/cases", dir);
    assert_int_equal(mrs_make_dir(cases, &e), MRS_OK);
    mrs_sweep_outcome o;
    memset(&o, 0, sizeof o);
    mrs_status st = mrs_sweep_run_case(s, 0, dir, NULL, NULL, &o);
    if (st)
        fail_msg("%s: %s", name, o.message);
    assert_int_equal(o.status, MRS_SWEEP_OK);
    snprintf(case_dir, cap, "%s/cases/%s", dir, mrs_sweep_case_id(s, 0));
    mrs_sweep_destroy(s);
}

static void test_declared_outputs(void **state)
{
    fixture *f = *state;
    char dir[700];
    /* m = 2: no correlation matrices */
    static const char *const ID_ABSENT[] = {
        "correlation.before.coefficient[#][#]", "correlation.before.max_normalised_xcorr[#][#]",
        "correlation.after.coefficient[#][#]", "correlation.after.max_normalised_xcorr[#][#]",
        NULL};
    run_one(f, QUICK "collect = [\"coherence.mean\"];\n", "out_identify", dir, sizeof dir);
    check_outputs(dir, "identify", ID_ABSENT);

    /* the linearised model's comparison has no coherence */
    static const char *const LS_ABSENT[] = {
        "linear_model.coherence_at_max_phase_change[#]",
        "per_mass[#].linear_model.coherence_at_max_phase_change[#]", NULL};
    run_one(f,
            "kind = \"load-study\";\nsim = { protocol = \"hold\"; t_hold = 8.0; settle_time = "
            "1.0; };\ncollect = [\"magnitude_ratio[0]\"];\n",
            "out_load", dir, sizeof dir);
    check_outputs(dir, "load-study", LS_ABSENT);

    run_one(f,
            "kind = \"control\";\nscenario = { duration = 6.0; };\nsim = { settle_time = 1.0; };\n"
            "control = { controller = \"fxlms\"; };\ncollect = [\"metrics.rms_a_sf\"];\n",
            "out_control", dir, sizeof dir);
    check_outputs(dir, "control", NULL);
}

/* The control kind's path models from a spath.json: the linearised car's
 * models written and read back give the run of paths = "linear" to the bit;
 * a model at another rate than the controller's fails the case, named. */
static double control_rms(const fixture *f, const char *paths, const char *extra, const char *name,
                          mrs_sweep_outcome *o)
{
    char text[1024], dir[512], cases[600];
    snprintf(text, sizeof text,
             "kind = \"control\";\nscenario = { duration = 6.0; };\nsim = { settle_time = 1.0; "
             "};\ncontrol = { controller = \"fxlms\"; paths = \"%s\"; %s };\n"
             "collect = [\"metrics.rms_a_sf\"];\n",
             paths, extra);
    mrs_error e;
    mrs_sweep *s = load_text(f, text, &e);
    if (!s)
        fail_msg("%s", e.msg);
    path_in(f, name, dir, sizeof dir);
    snprintf(cases, sizeof cases, "%s/cases", dir);
    assert_int_equal(mrs_make_dir(cases, &e), MRS_OK);
    memset(o, 0, sizeof *o);
    double rms = NAN;
    if (mrs_sweep_run_case(s, 0, dir, NULL, NULL, o) == MRS_OK) {
        char p[700];
        snprintf(p, sizeof p, "%s/cases/0000/summary.json", dir);
        char *t = slurp(p);
        cJSON *j = cJSON_Parse(t);
        assert_int_equal(sw_path_lookup(j, "metrics.rms_a_sf", &rms), 0);
        cJSON_Delete(j);
        free(t);
    }
    mrs_sweep_destroy(s);
    return rms;
}

static void test_control_paths_file(void **state)
{
    fixture *f = *state;
    mrs_sweep_outcome o;
    const double lin = control_rms(f, "linear", "", "out_ctl_linear", &o);
    assert_int_equal(o.status, MRS_SWEEP_OK);
    /* the same models as the kind fits: the base car linearised, IIR at 500 Hz */
    mrs_params p;
    mrs_params_default(&p);
    mrs_linear_model lm;
    mrs_error e;
    assert_int_equal(mrs_linearize_force_paths(&p, NULL, &lm, &e), MRS_OK);
    enum { NF = 797 };
    static double fr[NF], re[2 * NF], im[2 * NF];
    static double complex H[NF];
    for (size_t k = 0; k < NF; k++)
        fr[k] = 0.2 + 0.05 * (double)k;
    assert_int_equal(mrs_linear_model_frf(&lm, fr, NF, re, im, &e), MRS_OK);
    static mrs_spath_model m[2];
    for (int b = 0; b < 2; b++) {
        for (size_t k = 0; k < NF; k++)
            H[k] = re[k * 2 + (size_t)b] + I * im[k * 2 + (size_t)b];
        mrs_spath_options so;
        mrs_spath_options_default(&so);
        so.name = b ? "l" : "r";
        so.fs = 500.0;
        assert_int_equal(mrs_spath_fit(fr, H, NULL, NULL, NF, &so, &m[b], NULL, &e), MRS_OK);
    }
    const mrs_spath_model *mp[2] = {&m[0], &m[1]};
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.figures = 0;
    assert_int_equal(mrs_spath_write(f->root, mp, NULL, 2, &oo, &e), MRS_OK);
    const double file = control_rms(f, "spath.json", "", "out_ctl_file", &o);
    assert_int_equal(o.status, MRS_SWEEP_OK);
    assert_true(file == lin);
    (void)control_rms(f, "spath.json", "fs = 1000.0;", "out_ctl_rate", &o);
    assert_int_equal(o.status, MRS_SWEEP_FAILED);
    assert_non_null(strstr(o.message, "500 Hz"));
    /* a file that is not there is refused when the study is read */
    mrs_sweep *s = load_text(f,
                             "kind = \"control\";\ncontrol = { paths = \"nowhere.json\"; };\n"
                             "collect = [\"metrics.rms_a_sf\"];\n",
                             &e);
    assert_null(s);
    assert_non_null(strstr(e.msg, "nowhere.json"));
}

/* ---- key paths --------------------------------------------------------------------- */

static void test_key_paths(void **state)
{
    (void)state;
    mrs_error e;
    assert_int_equal(sw_path_check("peaks.F_mr_fr[0].f_hz", &e), MRS_OK);
    assert_int_equal(sw_path_check("a[1][2]", &e), MRS_OK);
    static const char *const BAD[] = {"", "a.", ".a", "a..b", "a[x]", "a[1", "[0]", "a[0]b",
                                      "a b", "a[#]", "{input}.x", NULL};
    for (size_t i = 0; BAD[i]; i++)
        if (sw_path_check(BAD[i], &e) == MRS_OK)
            fail_msg("'%s' accepted", BAD[i]);
    static const char *const PAT[] = {"peaks.{input}[#].f_hz", "m.*", "x[#][#]", NULL};
    static const char *const IN[] = {"F_mr_fr"};
    assert_true(sw_path_declared("peaks.F_mr_fr[3].f_hz", PAT, IN, 1));
    assert_false(sw_path_declared("peaks.F_mr_fl[3].f_hz", PAT, IN, 1));
    assert_false(sw_path_declared("peaks.F_mr_fr.f_hz", PAT, IN, 1));
    assert_true(sw_path_declared("m.anything", PAT, IN, 1));
    assert_false(sw_path_declared("m.a.b", PAT, IN, 1));
    assert_true(sw_path_declared("x[0][1]", PAT, IN, 1));
    assert_false(sw_path_declared("x[0]", PAT, IN, 1));
    cJSON *j = cJSON_Parse("{\"a\": {\"b\": [1.5, {\"c\": true}, null, \"2.25\", \"x\"]}}");
    double x = 0;
    assert_int_equal(sw_path_lookup(j, "a.b[0]", &x), 0);
    assert_true(x == 1.5);
    assert_int_equal(sw_path_lookup(j, "a.b[1].c", &x), 0);
    assert_true(x == 1.0);
    assert_int_equal(sw_path_lookup(j, "a.b[2]", &x), 0);
    assert_true(isnan(x));
    assert_int_equal(sw_path_lookup(j, "a.b[3]", &x), 0);
    assert_true(x == 2.25);
    assert_int_equal(sw_path_lookup(j, "a.b[4]", &x), -1); /* a text */
    assert_int_equal(sw_path_lookup(j, "a.b[5]", &x), -1);
    assert_int_equal(sw_path_lookup(j, "a.c", &x), -1);
    assert_int_equal(sw_path_lookup(j, "a", &x), -1); /* an object */
    cJSON_Delete(j);
}

/* ---- running: failures, resuming, stopping ---------------------------------------------- */

static size_t count_entries(const char *dir, const char *suffix)
{
    DIR *d = opendir(dir);
    size_t n = 0;
    for (struct dirent *e; d && (e = readdir(d)) != NULL;) {
        size_t l = strlen(e->d_name), m = strlen(suffix);
        if (e->d_name[0] != '.' && l >= m && strcmp(e->d_name + l - m, suffix) == 0)
            n++;
    }
    if (d)
        closedir(d);
    return n;
}

/* The second case's window is longer than its recording: it fails when it
 * runs (no check can know the record length before), the others do not. */
static const char *const FAILING = QUICK
    "grid = { ident = { window_length = [3.0, 100.0, 2.5]; }; };\n"
    "collect = [\"coherence.mean\", \"welch.nsegments\"];\n";

static void test_failure_recorded(void **state)
{
    fixture *f = *state;
    mrs_error e;
    mrs_sweep *s = load_text(f, FAILING, &e);
    assert_non_null(s);
    char dir[512];
    path_in(f, "out_fail", dir, sizeof dir);
    mrs_sweep_options o = quiet_options(2);
    mrs_sweep_outcome out[3];
    mrs_sweep_report r;
    assert_int_equal(mrs_sweep_execute(s, dir, &o, out, &r, &e), MRS_OK);
    assert_int_equal(r.ok, 2);
    assert_int_equal(r.failed, 1);
    assert_int_equal(out[1].status, MRS_SWEEP_FAILED);
    assert_int_equal(out[1].code, MRS_ESHORT);
    assert_non_null(strstr(out[1].message, "window"));
    assert_null(strstr(out[1].message, dir)); /* paths relative to DIR */
    char p[700];
    snprintf(p, sizeof p, "%s/results.csv", dir);
    char *csv = slurp(p);
    assert_non_null(csv);
    assert_non_null(strstr(csv, "id,seed,window_length,coherence.mean,welch.nsegments,status,error\n"));
    assert_non_null(strstr(csv, ",failed,"));
    assert_int_equal(strstr(csv, "0000,243632754,3,") != NULL, 1);
    /* no folder for the failed case */
    snprintf(p, sizeof p, "%s/cases/0001", dir);
    struct stat sb;
    assert_int_not_equal(stat(p, &sb), 0);
    /* a rerun keeps the complete cases and runs the failed one again */
    assert_int_equal(mrs_sweep_execute(s, dir, &o, out, &r, &e), MRS_OK);
    assert_int_equal(r.resumed, 2);
    assert_int_equal(r.ran, 1);
    assert_int_equal(r.failed, 1);
    assert_true(out[0].resumed && out[2].resumed);
    snprintf(p, sizeof p, "%s/results.csv", dir);
    char *csv2 = slurp(p);
    assert_string_equal(csv, csv2);
    free(csv2);
    free(csv);
    mrs_sweep_destroy(s);
}

typedef struct stop_after {
    const char *cases;
    size_t after;
} stop_after;

/* Stop once @p after case folders are complete. */
static int stop_when(void *user)
{
    const stop_after *sa = user;
    DIR *d = opendir(sa->cases);
    size_t n = 0;
    for (struct dirent *e; d && (e = readdir(d)) != NULL;)
        n += e->d_name[0] != '.' && !strchr(e->d_name, '.');
    if (d)
        closedir(d);
    return n >= sa->after;
}

static void test_interrupted_and_resumed(void **state)
{
    fixture *f = *state;
    mrs_error e;
    mrs_sweep *s = load_text(
        f, QUICK "grid = { params = { m_s = { from = 300.0; to = 400.0; count = 6; }; }; };\n"
                 "collect = [\"coherence.mean\"];\n",
        &e);
    assert_non_null(s);
    char ref[512], dir[512], cases[600], p[700];
    path_in(f, "out_ref", ref, sizeof ref);
    path_in(f, "out_stop", dir, sizeof dir);
    snprintf(cases, sizeof cases, "%s/cases", dir);
    mrs_sweep_options o = quiet_options(1);
    mrs_sweep_report r;
    assert_int_equal(mrs_sweep_execute(s, ref, &o, NULL, &r, &e), MRS_OK);
    assert_int_equal(r.ok, 6);

    stop_after sa = {cases, 2};
    o.cancel = stop_when;
    o.cancel_user = &sa;
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_EINTERRUPTED);
    assert_true(r.ok >= 2 && r.ok < 6);
    assert_int_equal(r.pending, 6 - r.ok);
    assert_int_equal(count_entries(cases, ".tmp"), 0); /* nothing half-written */
    snprintf(p, sizeof p, "%s/results.csv", dir);
    char *partial = slurp(p);
    assert_non_null(strstr(partial, ",pending,"));
    free(partial);
    const size_t done = r.ok;
    /* the run.json of a complete case is not rewritten by the rerun */
    snprintf(p, sizeof p, "%s/cases/0000/run.json", dir);
    char *run0 = slurp(p);

    o.cancel = NULL;
    o.jobs = 2;
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_OK);
    assert_int_equal(r.resumed, done);
    assert_int_equal(r.ran, 6 - done);
    char *run0b = slurp(p);
    assert_string_equal(run0, run0b);
    char a[700], b[700];
    snprintf(a, sizeof a, "%s/results.csv", ref);
    snprintf(b, sizeof b, "%s/results.csv", dir);
    char *ca = slurp(a), *cb = slurp(b);
    assert_string_equal(ca, cb); /* the same bytes as the run that was never stopped */
    free(ca);
    free(cb);
    free(run0);
    free(run0b);
    mrs_sweep_destroy(s);
}

static void test_folders_refused(void **state)
{
    fixture *f = *state;
    mrs_error e;
    char dir[512], p[700];
    mrs_sweep_options o = quiet_options(1);
    mrs_sweep_report r;
    /* a user's folder */
    path_in(f, "users", dir, sizeof dir);
    mkdir(dir, 0777);
    snprintf(p, sizeof p, "%s/thesis.tex", dir);
    FILE *fp = fopen(p, "w");
    fputs("mine", fp);
    fclose(fp);
    mrs_sweep *s = load_text(f, QUICK "collect = [\"coherence.mean\"];\n", &e);
    assert_non_null(s);
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_EEXIST);
    assert_non_null(strstr(e.msg, "no sweep wrote"));
    assert_int_equal(count_entries(dir, ""), 1);
    /* a sweep's folder holding another study's case */
    path_in(f, "out_other", dir, sizeof dir);
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_OK);
    mrs_sweep_destroy(s);
    s = load_text(f, QUICK "params = { m_s = 320.0; };\ncollect = [\"coherence.mean\"];\n", &e);
    assert_non_null(s);
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_EEXIST);
    assert_non_null(strstr(e.msg, "cases/0000 holds a case of another study"));
    assert_non_null(strstr(e.msg, "m_s"));
    o.replace = 1;
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_OK);
    assert_int_equal(r.ran, 1);
    /* one sweep at a time */
    snprintf(p, sizeof p, "%s/.lock", dir);
    int fd = open(p, O_RDWR);
    assert_true(fd >= 0);
    assert_int_equal(flock(fd, LOCK_EX | LOCK_NB), 0);
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_EEXIST);
    assert_non_null(strstr(e.msg, "another sweep is running"));
    close(fd);
    /* gathering only: nothing runs */
    path_in(f, "out_gather", dir, sizeof dir);
    o.gather_only = 1;
    assert_int_equal(mrs_sweep_execute(s, dir, &o, NULL, &r, &e), MRS_OK);
    assert_int_equal(r.pending, 1);
    assert_int_equal(r.ran, 0);
    mrs_sweep_destroy(s);
    assert_int_equal(mrs_sweep_execute(NULL, dir, &o, NULL, &r, &e), MRS_EINVAL);
}

static void test_allocation_failures(void **state)
{
    fixture *f = *state;
    const char *p = write_file(f, "alloc.cfg",
                               QUICK "grid = { params = { m_s = [300.0, 400.0]; }; };\n"
                                     "random = { count = 2; params = { c_us = { dist = "
                                     "\"normal\"; mean = 300.0; std = 10.0; }; }; };\n"
                                     "collect = [\"coherence.mean\", \"f = peaks.F_mr_fr[0].f_hz\"];\n");
    char path[512];
    snprintf(path, sizeof path, "%s", p);
    for (long n = 0;; n++) {
        mrs_error e;
        fail_alloc_begin(n, FAIL_FROM);
        mrs_sweep *s = mrs_sweep_load(path, &e);
        int injected = fail_alloc_end();
        if (injected) {
            if (s)
                fail_msg("allocation %ld failed, yet the study loaded", n);
            assert_int_equal(e.code, MRS_ENOMEM);
        } else {
            assert_non_null(s);
            assert_int_equal(mrs_sweep_case_count(s), 4);
        }
        mrs_sweep_destroy(s);
        if (!injected)
            break;
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_seed_formula),
        cmocka_unit_test(test_expansion),
        cmocka_unit_test(test_random_draws),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_key_paths),
        cmocka_unit_test(test_declared_outputs),
        cmocka_unit_test(test_control_paths_file),
        cmocka_unit_test(test_failure_recorded),
        cmocka_unit_test(test_interrupted_and_resumed),
        cmocka_unit_test(test_folders_refused),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
