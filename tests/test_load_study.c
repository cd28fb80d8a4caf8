/* The load study (SPEC §7): the comparison arithmetic on constructed paths
 * with known answers, the linearised model's resonance shift against the
 * body-mode scaling law, the experiment-based paths against the linearised
 * model, the files, sweeps, determinism and bad input. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <cjson/cJSON.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/frf.h"
#include "mrsusp/load_study.h"

#define PI 3.14159265358979323846

/* cmocka's assert_float_equal works in float; doubles need their own. */
#define assert_close(a, b, tol) assert_close_impl((a), (b), (tol), #a, __FILE__, __LINE__)
static void assert_close_impl(double a, double b, double tol, const char *what, const char *file,
                              int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s = %.17g, expected %.17g +- %g\n", what, a, b, tol);
        _fail(file, line);
    }
}

/* ---- helpers --------------------------------------------------------------- */

/* Constructed paths on a uniform grid (only the fields the comparison reads). */
typedef struct fake {
    mrs_load_paths p;
    double f[1000];
    double complex H[2000];
    unsigned char valid[1000];
} fake;

static void fake_init(fake *x, size_t nf, double df, double m)
{
    memset(x, 0, sizeof *x);
    x->p.nf = nf;
    x->p.f = x->f;
    x->p.H = x->H;
    x->p.valid = x->valid;
    x->p.m_s = m;
    x->p.first_resonance_hz[0] = x->p.first_resonance_hz[1] = NAN;
    for (size_t k = 0; k < nf; k++) {
        x->f[k] = (double)k * df;
        x->valid[k] = 1;
        x->H[k] = x->H[nf + k] = 1.0;
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    if (s && fread(s, 1, (size_t)n, f) != (size_t)n) {
        free(s);
        s = NULL;
    }
    if (s)
        s[n] = '\0';
    fclose(f);
    return s;
}

static cJSON *read_json(const char *path)
{
    char *s = read_text(path);
    assert_non_null(s);
    cJSON *j = cJSON_Parse(s);
    free(s);
    assert_non_null(j);
    return j;
}

static double jpair(const cJSON *o, const char *name, int i)
{
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, name);
    assert_non_null(a);
    assert_true(cJSON_IsArray(a));
    assert_int_equal(cJSON_GetArraySize(a), 2);
    const cJSON *v = cJSON_GetArrayItem(a, i);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static void make_tmpdir(char *buf, size_t n)
{
    snprintf(buf, n, "/tmp/mrs_test_load_study_XXXXXX");
    assert_non_null(mkdtemp(buf));
}

static void rm_rf(const char *dir)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

/* A short experiment (hold protocol) so the default suite stays fast. */
static void short_experiment(mrs_load_study_options *o, double hold)
{
    o->sim.protocol = MRS_PROTOCOL_HOLD;
    o->sim.t_hold = hold;
    o->ident.window_length = hold - 2.0;
}

/* ---- phase wrapping -------------------------------------------------------- */

static void test_phase_wrap(void **state)
{
    (void)state;
    const double deg = PI / 180.0;
    double complex one = 1.0;
    /* Known differences, including across the ±180° cut. */
    assert_close(mrs_load_phase_change_deg(one, cexp(I * 30 * deg)), 30.0, 1e-12);
    assert_close(mrs_load_phase_change_deg(one, cexp(-I * 179 * deg)), -179.0, 1e-9);
    assert_close(mrs_load_phase_change_deg(one, cexp(I * 181 * deg)), -179.0, 1e-9);
    assert_close(mrs_load_phase_change_deg(cexp(I * 170 * deg), cexp(-I * 170 * deg)),
                       20.0, 1e-9);
    assert_close(mrs_load_phase_change_deg(cexp(-I * 170 * deg), cexp(I * 170 * deg)),
                       -20.0, 1e-9);
    /* Exactly opposite: +180, never -180 (the interval is (-180, 180]). */
    assert_close(mrs_load_phase_change_deg(one, -1.0), 180.0, 0.0);
    assert_close(mrs_load_phase_change_deg(one, -1.0 - 0.0 * I), 180.0, 0.0);
    assert_close(mrs_load_phase_change_deg(-1.0 + 0.0 * I, 1.0), 180.0, 0.0);
    /* Magnitudes do not matter. */
    assert_close(mrs_load_phase_change_deg(3e-4 * cexp(I * 100 * deg),
                                                 7e3 * cexp(I * 40 * deg)), -60.0, 1e-9);
    assert_true(isnan(mrs_load_phase_change_deg(0.0, 1.0)));
    assert_true(isnan(mrs_load_phase_change_deg(1.0, NAN)));
}

/* ---- comparison on constructed paths --------------------------------------------- */

static void test_compare_constructed(void **state)
{
    (void)state;
    static fake u, l;
    const size_t nf = 500;
    const double df = 0.1;
    fake_init(&u, nf, df, 300.0);
    fake_init(&l, nf, df, 460.0);
    mrs_harmonic_band band = {.k = 1, .f_center = 12.0, .f_lo = 11.6, .f_hi = 12.4};
    /* Loaded: magnitude 0.5 (right) and 0.8 (left) except a few bins; phase
     * change θ(f) = 80° at 2 Hz falling linearly to 0 at 10 Hz (right), a
     * −170° → +170° crossing on the left at 20 Hz (wrapping must give 20°). */
    for (size_t k = 0; k < nf; k++) {
        double f = u.f[k];
        double th = f < 2.0 ? 0.0 : (f < 10.0 ? 80.0 * (10.0 - f) / 8.0 : 0.0);
        l.H[k] = 0.5 * cexp(I * th * PI / 180.0);
        u.H[nf + k] = cexp(I * 170.0 * PI / 180.0);
        l.H[nf + k] = 0.8 * cexp(I * (f > 19.95 && f < 20.05 ? -170.0 : 175.0) * PI / 180.0);
    }
    /* Outliers that must not count: 150° inside the harmonic band, 120° at
     * an invalid bin, 100° below the analysed band; the median ignores a
     * handful of wild magnitudes. */
    l.H[120] = 0.5 * cexp(I * 150.0 * PI / 180.0); /* 12.0 Hz */
    l.H[300] = 0.5 * cexp(I * 120.0 * PI / 180.0); /* 30 Hz */
    l.valid[300] = 0;
    l.H[10] = 0.5 * cexp(I * 100.0 * PI / 180.0); /* 1.0 Hz */
    l.H[400] = 40.0;
    l.H[401] = 1e-6;
    l.p.first_resonance_hz[0] = 4.02;
    l.p.first_resonance_hz[1] = NAN;
    mrs_load_compare c;
    mrs_error err = {0};
    assert_int_equal(mrs_load_compare_paths(&u.p, &l.p, 1.2, 45.0, &band, 1, &c, &err), MRS_OK);
    assert_close(c.mass_ratio, 460.0 / 300.0, 1e-15);
    assert_close(c.magnitude_ratio[0], 0.5, 1e-12);
    assert_close(c.magnitude_ratio[1], 0.8, 1e-12);
    assert_close(c.max_abs_phase_change_deg[0], 80.0, 1e-9);
    assert_close(c.max_abs_phase_change_at_hz[0], 2.0, 1e-9);
    assert_true(c.fxlms_condition_met[0]);
    assert_close(c.max_abs_phase_change_deg[1], 20.0, 1e-9);
    assert_close(c.max_abs_phase_change_at_hz[1], 20.0, 1e-9);
    /* Δφ at the loaded resonance: the bin nearest 4.02 Hz is 4.0 Hz: 60°. */
    assert_close(c.phase_change_at_loaded_resonance_bin_hz[0], 4.0, 1e-9);
    assert_close(c.phase_change_at_loaded_resonance_deg[0], 60.0, 1e-9);
    assert_true(isnan(c.phase_change_at_loaded_resonance_deg[1]));
    /* 1.2..45 Hz = bins 12..450, minus 11.6..12.4 (9 bins), minus bin 300. */
    assert_int_equal(c.n_analysed, 450 - 12 + 1 - 9 - 1);
    assert_true(isnan(c.coherence_at_max[0]));
    /* Without the band the 150° spike breaks the FxLMS condition. */
    assert_int_equal(mrs_load_compare_paths(&u.p, &l.p, 1.2, 45.0, NULL, 0, &c, &err), MRS_OK);
    assert_close(c.max_abs_phase_change_deg[0], 150.0, 1e-9);
    assert_close(c.max_abs_phase_change_at_hz[0], 12.0, 1e-9);
    assert_false(c.fxlms_condition_met[0]);
    /* Different grids, an empty band. */
    l.f[7] += 1e-3;
    assert_int_equal(mrs_load_compare_paths(&u.p, &l.p, 1.2, 45.0, NULL, 0, &c, &err),
                     MRS_EINVAL);
    assert_non_null(strstr(err.msg, "frequency 7"));
    l.f[7] -= 1e-3;
    l.p.nf = 499;
    assert_int_equal(mrs_load_compare_paths(&u.p, &l.p, 1.2, 45.0, NULL, 0, &c, &err),
                     MRS_EINVAL);
    l.p.nf = 500;
    assert_int_equal(mrs_load_compare_paths(&u.p, &l.p, 60.0, 70.0, NULL, 0, &c, &err),
                     MRS_ESHORT);
    assert_non_null(strstr(err.msg, "no usable frequency"));
}

/* ---- loaded parameters ------------------------------------------------------- */

static void test_loaded_params(void **state)
{
    (void)state;
    mrs_params p, q;
    mrs_params_default(&p);
    mrs_load_study_loaded_params(&p, 460.0, 1, &q);
    assert_close(q.m_s, 460.0, 0.0);
    assert_close(q.I_sp, p.I_sp * 460.0 / p.m_s, 1e-12);
    assert_close(q.I_sr, p.I_sr * 460.0 / p.m_s, 1e-12);
    assert_close(q.g_res, p.g_res, 0.0);
    assert_close(q.k_t[0], p.k_t[0], 0.0);
    mrs_load_study_loaded_params(&p, 460.0, 0, &q);
    assert_close(q.I_sp, p.I_sp, 0.0);
    assert_close(q.I_sr, p.I_sr, 0.0);
}

/* ---- the linearised model: resonance shift with the mass (a sweep) -------------- */

/* ---- the linearised model over a mass sweep ---------------------------------------- */

static const double SWEEP_MASSES[5] = {340.0, 400.0, 460.0, 520.0, 600.0};

typedef struct sweep {
    mrs_params p;
    mrs_load_study_options o;
    mrs_load_study_result *r;
} sweep;

/* The linear model only, five loads: computed once for the sweep tests. */
static int setup_sweep(void **state)
{
    sweep *S = calloc(1, sizeof *S);
    mrs_params_default(&S->p);
    mrs_load_study_options_default(&S->o);
    S->o.experiment = 0;
    S->o.n_masses = 5;
    memcpy(S->o.masses, SWEEP_MASSES, sizeof SWEEP_MASSES);
    mrs_error err = {0};
    if (mrs_load_study_run(&S->p, &S->o, NULL, &S->r, &err) != MRS_OK) {
        print_error("%s\n", err.msg);
        return -1;
    }
    *state = S;
    return 0;
}

static int teardown_sweep(void **state)
{
    sweep *S = *state;
    mrs_load_study_result_free(S->r);
    free(S);
    return 0;
}

/* Unloaded first resonance of the default set: the heave/pitch pair is
 * 1.35/1.61 Hz undamped (SPEC §9), the force paths peak in between. */
static void test_sweep_unloaded_resonance(void **state)
{
    const sweep *S = *state;
    assert_false(S->r->has_experiment);
    for (int b = 0; b < 2; b++) {
        double f = S->r->lin_unloaded.first_resonance_hz[b];
        assert_true(f > 1.3 && f < 1.65);
    }
}

/* The first resonance decreases with the mass, as the body modes scale
 * when m_s, I_sp, I_sr all scale by the same ratio: f ∝ 1/sqrt(m) if the
 * suspension were massless with rigid tires. Wheel masses and tire
 * compliance make the real shift a little larger; 5 % covers it. */
static void test_sweep_resonance_falls_with_mass(void **state)
{
    const sweep *S = *state;
    const mrs_load_study_result *r = S->r;
    for (int b = 0; b < 2; b++) {
        double f_u = r->lin_unloaded.first_resonance_hz[b], prev = f_u;
        for (size_t i = 0; i < S->o.n_masses; i++) {
            double f = r->lin_loaded[i].first_resonance_hz[b];
            assert_true(f < prev - 0.02);
            prev = f;
            double law = f_u * sqrt(S->p.m_s / SWEEP_MASSES[i]);
            print_message("%g kg path %d: f_res %.3f (law %.3f)\n", SWEEP_MASSES[i], b, f, law);
            assert_true(fabs(f / law - 1.0) < 0.05);
        }
    }
}

/* Magnitude: roughly in proportion to 1/m (paper), i.e. the median ratio
 * within 15 % of m_u/m, and falling with m. */
static void test_sweep_magnitude_ratio(void **state)
{
    const sweep *S = *state;
    for (int b = 0; b < 2; b++) {
        double prev_ratio = 1.0;
        for (size_t i = 0; i < S->o.n_masses; i++) {
            const mrs_load_compare *c = &S->r->lin_cmp[i];
            double inv = S->p.m_s / SWEEP_MASSES[i];
            print_message("%g kg path %d: ratio %.3f (1/m %.3f)\n", SWEEP_MASSES[i], b,
                          c->magnitude_ratio[b], inv);
            assert_true(fabs(c->magnitude_ratio[b] / inv - 1.0) < 0.15);
            assert_true(c->magnitude_ratio[b] < prev_ratio);
            prev_ratio = c->magnitude_ratio[b];
        }
    }
}

/* The FxLMS verdict and where the largest change happens: at the low end of
 * the band, near the shifted first resonance; a larger load changes the
 * phase more. */
static void test_sweep_phase_change(void **state)
{
    const sweep *S = *state;
    for (size_t i = 0; i < S->o.n_masses; i++) {
        const mrs_load_compare *c = &S->r->lin_cmp[i];
        for (int b = 0; b < 2; b++) {
            assert_int_equal(c->fxlms_condition_met[b], c->max_abs_phase_change_deg[b] < 90.0);
            assert_true(c->max_abs_phase_change_at_hz[b] >= S->o.band_lo);
            print_message("%g kg path %d: max dphase %.1f at %.2f Hz\n", SWEEP_MASSES[i], b,
                          c->max_abs_phase_change_deg[b], c->max_abs_phase_change_at_hz[b]);
            if (SWEEP_MASSES[i] == 460.0) /* the paper's case: at the low end of the band */
                assert_true(c->max_abs_phase_change_at_hz[b] < 2.0);
        }
        if (i > 0)
            assert_true(c->max_abs_phase_change_deg[0] >
                        S->r->lin_cmp[i - 1].max_abs_phase_change_deg[0]);
    }
}

/* The linear paths are independent of the simulation: the same result at
 * 460 kg alone. */
static void test_sweep_masses_independent(void **state)
{
    const sweep *S = *state;
    mrs_load_study_options o1 = S->o;
    o1.n_masses = 1;
    o1.masses[0] = 460.0;
    mrs_load_study_result *r1 = NULL;
    mrs_error err = {0};
    assert_int_equal(mrs_load_study_run(&S->p, &o1, NULL, &r1, &err), MRS_OK);
    assert_close(r1->lin_cmp[0].max_abs_phase_change_deg[0],
                 S->r->lin_cmp[2].max_abs_phase_change_deg[0], 0.0);
    mrs_load_study_result_free(r1);
}

/* ---- files: summary.json and the CSV consistent with the result ---------------- */

static void check_summary_against(const char *dir, const mrs_load_study_result *r)
{
    char path[600];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    cJSON *j = read_json(path);
    const char *src = r->has_experiment ? "experiment" : "linear_model";
    assert_string_equal(cJSON_GetObjectItemCaseSensitive(j, "source")->valuestring, src);
    const mrs_load_paths *u = r->has_experiment ? &r->exp_unloaded : &r->lin_unloaded;
    const mrs_load_paths *l = r->has_experiment ? &r->exp_loaded[0] : &r->lin_loaded[0];
    const mrs_load_compare *c = r->has_experiment ? &r->exp_cmp[0] : &r->lin_cmp[0];
    const cJSON *fr = cJSON_GetObjectItemCaseSensitive(j, "first_resonance_hz");
    assert_non_null(fr);
    for (int b = 0; b < 2; b++) {
        assert_close(jpair(fr, "unloaded", b), u->first_resonance_hz[b], 1e-12);
        assert_close(jpair(fr, "loaded", b), l->first_resonance_hz[b], 1e-12);
        assert_close(jpair(j, "magnitude_ratio", b), c->magnitude_ratio[b], 1e-12);
        assert_close(jpair(j, "max_abs_phase_change_deg", b),
                           c->max_abs_phase_change_deg[b], 1e-12);
        double fat = jpair(j, "max_abs_phase_change_at_hz", b);
        assert_close(fat, c->max_abs_phase_change_at_hz[b], 1e-12);
        /* inside the analysed band, outside every excluded band */
        assert_true(fat >= r->options.band_lo && fat <= r->options.band_hi);
        for (size_t q = 0; q < r->n_bands; q++)
            assert_false(fat >= r->bands[q].f_lo && fat <= r->bands[q].f_hi);
        assert_close(jpair(j, "phase_change_at_loaded_resonance_deg", b),
                           c->phase_change_at_loaded_resonance_deg[b], 1e-12);
    }
    const cJSON *fx = cJSON_GetObjectItemCaseSensitive(j, "fxlms_condition_met");
    assert_true(cJSON_IsBool(fx));
    assert_int_equal(cJSON_IsTrue(fx), jpair(j, "max_abs_phase_change_deg", 0) < 90.0 &&
                                           jpair(j, "max_abs_phase_change_deg", 1) < 90.0);
    assert_close(cJSON_GetObjectItemCaseSensitive(j, "mass_ratio")->valuedouble,
                       r->options.masses[0] / r->params_unloaded.m_s, 1e-12);
    const cJSON *lin = cJSON_GetObjectItemCaseSensitive(j, "linear_model");
    assert_non_null(lin);
    assert_close(jpair(lin, "max_abs_phase_change_deg", 0),
                       r->lin_cmp[0].max_abs_phase_change_deg[0], 1e-12);
    assert_true(cJSON_IsBool(cJSON_GetObjectItemCaseSensitive(lin, "fxlms_condition_met")));
    const cJSON *pm = cJSON_GetObjectItemCaseSensitive(j, "per_mass");
    assert_int_equal(cJSON_GetArraySize(pm), (int)r->n_masses);
    for (size_t i = 0; i < r->n_masses; i++) {
        const cJSON *m = cJSON_GetArrayItem(pm, (int)i);
        assert_close(cJSON_GetObjectItemCaseSensitive(m, "mass_kg")->valuedouble,
                           r->options.masses[i], 0.0);
        const cJSON *ml = cJSON_GetObjectItemCaseSensitive(m, "linear_model");
        const cJSON *mfr = cJSON_GetObjectItemCaseSensitive(ml, "first_resonance_hz");
        assert_close(jpair(mfr, "loaded", 0), r->lin_loaded[i].first_resonance_hz[0],
                           1e-12);
        assert_int_equal(cJSON_GetObjectItemCaseSensitive(m, "experiment") != NULL,
                         r->has_experiment);
    }
    assert_true(cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(j, "notes")));
    assert_true(cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(j, "excluded_bands_hz")));
    assert_int_equal(cJSON_GetObjectItemCaseSensitive(j, "coherence_drops") != NULL,
                     r->has_experiment);
    cJSON_Delete(j);

    /* The CSV: the largest |dphase| over the analysed rows is the summary's. */
    snprintf(path, sizeof path, "%s/paths_%s.csv", dir,
             r->has_experiment ? "experiment" : "linear");
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char line[8192];
    int col_dr = -1, col_an = -1;
    char tag[32];
    snprintf(tag, sizeof tag, "m%g", r->options.masses[0]);
    char want_dr[64], want_an[64];
    snprintf(want_dr, sizeof want_dr, "dphase_r_%s_deg", tag);
    snprintf(want_an, sizeof want_an, "analysed_%s", tag);
    double best = -1.0, fbest = NAN;
    size_t rows = 0;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#')
            continue;
        line[strcspn(line, "\r\n")] = '\0';
        char *cells[64];
        int nc = 0;
        for (char *s = line; nc < 64;) {
            cells[nc++] = s;
            char *comma = strchr(s, ',');
            if (!comma)
                break;
            *comma = '\0';
            s = comma + 1;
        }
        if (col_dr < 0) {
            for (int k = 0; k < nc; k++) {
                if (!strcmp(cells[k], want_dr))
                    col_dr = k;
                if (!strcmp(cells[k], want_an))
                    col_an = k;
            }
            assert_true(col_dr > 0 && col_an > 0);
            continue;
        }
        assert_true(nc > col_an);
        rows++;
        if (atoi(cells[col_an]) == 1 && cells[col_dr][0]) {
            double d = fabs(strtod(cells[col_dr], NULL));
            if (d > best) {
                best = d;
                fbest = strtod(cells[0], NULL);
            }
        }
    }
    fclose(f);
    assert_int_equal(rows, u->nf);
    assert_close(best, c->max_abs_phase_change_deg[0], 1e-9);
    assert_close(fbest, c->max_abs_phase_change_at_hz[0], 1e-9);
}

static void test_files_linear(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_load_study_options o;
    mrs_load_study_options_default(&o);
    o.experiment = 0;
    o.n_masses = 2;
    o.masses[0] = 460.0;
    o.masses[1] = 380.0;
    mrs_load_study_result *r = NULL;
    mrs_error err = {0};
    assert_int_equal(mrs_load_study_run(&p, &o, NULL, &r, &err), MRS_OK);
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.render = 0;
    assert_int_equal(mrs_load_study_write(r, dir, &oo, &err), MRS_OK);
    check_summary_against(dir, r);
    char path[600];
    static const char *const names[] = {"magnitude.csv", "magnitude.gp", "phase.csv",
                                        "phase_change.gp", "paths_linear.csv"};
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        assert_int_equal(access(path, R_OK), 0);
    }
    /* No experiment: no experiment files. */
    snprintf(path, sizeof path, "%s/paths_experiment.csv", dir);
    assert_int_not_equal(access(path, F_OK), 0);
    snprintf(path, sizeof path, "%s/coherence.csv", dir);
    assert_int_not_equal(access(path, F_OK), 0);
    /* The ±90° lines are in the phase-change script. */
    snprintf(path, sizeof path, "%s/phase_change.gp", dir);
    char *gp = read_text(path);
    assert_non_null(gp);
    assert_non_null(strstr(gp, "90"));
    free(gp);
    /* Unwritable destination: a clear error naming it. */
    snprintf(path, sizeof path, "%s/paths_linear.csv/sub", dir);
    assert_int_not_equal(mrs_load_study_write(r, path, &oo, &err), MRS_OK);
    assert_non_null(strstr(err.msg, "paths_linear.csv/sub"));
    rm_rf(dir);
    mrs_load_study_result_free(r);
}

/* ---- the experiment against the linearised model ---------------------------------- */

/* The linear model's paths at the experiment's bins, computed here directly
 * from linearize.h (independently of the load-study code). */
static void linear_at(const mrs_params *p, const mrs_load_study_options *o, const double *f,
                      size_t nf, double complex *H)
{
    mrs_force_path_options fo;
    mrs_force_path_options_default(&fo);
    fo.i_op[2] = o->sim.i_rear[0];
    fo.i_op[3] = o->sim.i_rear[1];
    static mrs_linear_model lm;
    mrs_error err = {0};
    assert_int_equal(mrs_linearize_force_paths(p, &fo, &lm, &err), MRS_OK);
    double *hr = malloc(2 * nf * sizeof *hr), *hi = malloc(2 * nf * sizeof *hi);
    assert_non_null(hr);
    assert_non_null(hi);
    /* bin 0 is DC (outside every band; the FRF needs f > 0) */
    assert_true(f[0] == 0.0 && nf > 1);
    assert_int_equal(mrs_linear_model_frf(&lm, f + 1, nf - 1, hr, hi, &err), MRS_OK);
    for (size_t b = 0; b < 2; b++) {
        H[b * nf] = 0.0;
        for (size_t k = 1; k < nf; k++)
            H[b * nf + k] = hr[2 * (k - 1) + b] + I * hi[2 * (k - 1) + b];
    }
    free(hr);
    free(hi);
}

/* Tolerances for the experiment-based paths vs the linearised model:
 *  - first resonance within 0.2 Hz (about 3 Welch bins of 0.061 Hz): the
 *    unloaded body resonance is broad (a 1.3–1.6 Hz plateau) and the noisy
 *    estimate's highest bin wanders over it between realisations (seen:
 *    1.40–1.59 Hz against the linear model's 1.45 Hz); the rear Bouc–Wen
 *    dampers, which the linear model keeps as their viscous part only, add
 *    a little friction stiffness;
 *  - shift with the mass (loaded − unloaded) within 0.2 Hz as well (the
 *    linear shift is 0.31 Hz, so the loaded and unloaded windows do not
 *    overlap);
 *  - median magnitude ratio within 0.03;
 *  - the phase-change curve: at the analysed bins where the coherence of
 *    both loads is >= 0.9, the median |Δφ_exp − Δφ_lin| below 3° and the
 *    90th percentile below 10°;
 *  - the largest phase change within 8° of the linear model's, and where the
 *    experiment puts it the linear model's change is at least 75 % of its
 *    own maximum (the low end of the band and the 5 Hz anti-resonance
 *    region carry similar changes, ~56° and ~50°, so the location may flip
 *    between them with the noise). */
static void check_experiment_vs_linear(const mrs_load_study_result *r)
{
    assert_true(r->has_experiment);
    size_t nf = r->exp_unloaded.nf;
    const double *f = r->exp_unloaded.f;
    double complex *Lu = malloc(2 * nf * sizeof *Lu), *Ll = malloc(2 * nf * sizeof *Ll);
    double *dev = malloc(nf * sizeof *dev);
    assert_non_null(Lu);
    assert_non_null(Ll);
    assert_non_null(dev);
    linear_at(&r->params_unloaded, &r->options, f, nf, Lu);
    for (size_t i = 0; i < r->n_masses; i++) {
        const mrs_load_compare *ce = &r->exp_cmp[i], *cl = &r->lin_cmp[i];
        const mrs_load_paths *eu_p = &r->exp_unloaded, *el_p = &r->exp_loaded[i];
        linear_at(&r->params_loaded[i], &r->options, f, nf, Ll);
        for (int b = 0; b < 2; b++) {
            double eu = eu_p->first_resonance_hz[b];
            double lu = r->lin_unloaded.first_resonance_hz[b];
            double el = el_p->first_resonance_hz[b];
            double ll = r->lin_loaded[i].first_resonance_hz[b];
            size_t nd = 0;
            double lin_at_max = NAN;
            for (size_t k = 0; k < nf; k++) {
                int in_band = 0;
                for (size_t q = 0; q < r->n_bands; q++)
                    in_band |= f[k] >= r->bands[q].f_lo && f[k] <= r->bands[q].f_hi;
                if (!(f[k] >= r->options.band_lo && f[k] <= r->options.band_hi) || in_band ||
                    !eu_p->valid[k] || !el_p->valid[k])
                    continue;
                double dl = mrs_load_phase_change_deg(Lu[(size_t)b * nf + k],
                                                      Ll[(size_t)b * nf + k]);
                if (f[k] == ce->max_abs_phase_change_at_hz[b])
                    lin_at_max = fabs(dl);
                if (eu_p->coherence[k] < 0.9 || el_p->coherence[k] < 0.9)
                    continue;
                double de = mrs_load_phase_change_deg(eu_p->H[(size_t)b * nf + k],
                                                      el_p->H[(size_t)b * nf + k]);
                dev[nd++] = fabs(mrs_load_phase_change_deg(cexp(I * dl * PI / 180.0),
                                                           cexp(I * de * PI / 180.0)));
            }
            qsort(dev, nd, sizeof *dev, cmp_double);
            double med = dev[nd / 2], p90 = dev[(size_t)(0.9 * (double)(nd - 1))];
            print_message("path %d, %g kg: f_res unloaded exp %.3f lin %.3f, loaded exp %.3f "
                          "lin %.3f; ratio exp %.3f lin %.3f; max dphase exp %.1f at %.2f "
                          "(lin there %.1f), lin %.1f at %.2f; |dphase exp - lin| median %.2f "
                          "p90 %.2f over %zu bins\n", b, r->options.masses[i], eu, lu, el, ll,
                          ce->magnitude_ratio[b], cl->magnitude_ratio[b],
                          ce->max_abs_phase_change_deg[b], ce->max_abs_phase_change_at_hz[b],
                          lin_at_max, cl->max_abs_phase_change_deg[b],
                          cl->max_abs_phase_change_at_hz[b], med, p90, nd);
            assert_true(nd > 200);
            assert_true(fabs(eu - lu) < 0.05); /* the model-based resonance */
            assert_true(fabs(el - ll) < 0.05);
            assert_true(el < eu - 0.15); /* the resonance falls with the load */
            assert_true(fabs((el - eu) - (ll - lu)) < 0.2);
            assert_true(fabs(ce->magnitude_ratio[b] - cl->magnitude_ratio[b]) < 0.03);
            assert_true(fabs(ce->magnitude_ratio[b] / (1.0 / ce->mass_ratio) - 1.0) < 0.15);
            assert_true(med < 3.0);
            assert_true(p90 < 10.0);
            assert_true(fabs(ce->max_abs_phase_change_deg[b] - cl->max_abs_phase_change_deg[b]) <
                        8.0);
            assert_true(lin_at_max > 0.75 * cl->max_abs_phase_change_deg[b]);
            assert_int_equal(ce->fxlms_condition_met[b], cl->fxlms_condition_met[b]);
            /* the resonance is a mode of a fitted model, with a damping ratio */
            assert_true(eu_p->first_resonance_from_model[b] && el_p->first_resonance_from_model[b]);
            assert_true(eu_p->first_resonance_zeta[b] > 0.0 && eu_p->first_resonance_zeta[b] < 0.3);
        }
        /* one body mode, one frequency: the right and left paths agree to 0.05 Hz
         * (the peak pick of the same bins differs by up to 0.2 Hz) */
        assert_true(fabs(eu_p->first_resonance_hz[0] - eu_p->first_resonance_hz[1]) < 0.05);
        assert_true(fabs(el_p->first_resonance_hz[0] - el_p->first_resonance_hz[1]) < 0.05);
    }
    free(dev);
    free(Lu);
    free(Ll);
}

/* The short experiment (a 50 s hold, the paper's 48 s window) is run once
 * for the tests below. */
static int setup_experiment(void **state)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_load_study_options o;
    mrs_load_study_options_default(&o);
    short_experiment(&o, 50.0);
    mrs_load_study_result *r = NULL;
    mrs_error err = {0};
    if (mrs_load_study_run(&p, &o, NULL, &r, &err) != MRS_OK) {
        print_error("%s\n", err.msg);
        return -1;
    }
    *state = r;
    return 0;
}

static int teardown_result(void **state)
{
    mrs_load_study_result_free(*state);
    return 0;
}

static void test_experiment_matches_linear(void **state)
{
    check_experiment_vs_linear(*state);
}

/* The same currents for both loads: the pipeline saw the same windows. */
static void test_experiment_same_inputs_per_load(void **state)
{
    const mrs_load_study_result *r = *state;
    assert_close(r->exp_unloaded.ident->window_start, r->exp_loaded[0].ident->window_start,
                       0.0);
    assert_close(r->exp_unloaded.sim_report.current_mean[0],
                       r->exp_loaded[0].sim_report.current_mean[0], 0.0);
}

/* Files: the summary consistent with the result, each case's frf.csv
 * (readable as an FRF table, with the removed bands flagged), the figures. */
static void test_experiment_files(void **state)
{
    const mrs_load_study_result *r = *state;
    mrs_error err = {0};
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.render = 0;
    assert_int_equal(mrs_load_study_write(r, dir, &oo, &err), MRS_OK);
    check_summary_against(dir, r);
    char path[600];
    snprintf(path, sizeof path, "%s/ident_m460/frf.csv", dir);
    assert_int_equal(access(path, R_OK), 0);
    mrs_frf *t = NULL;
    assert_int_equal(mrs_frf_read(path, &t, &err), MRS_OK);
    const mrs_ident_result *id = r->exp_loaded[0].ident;
    assert_int_equal(t->nf, id->h1->nf);
    for (size_t k = 0; k < t->nf; k++) {
        assert_int_equal(t->removed[k], mrs_ident_bin_removed(id, k));
        assert_true(t->H[k] == id->h1->H[k]);
    }
    mrs_frf_free(t);
    snprintf(path, sizeof path, "%s/coherence.csv", dir);
    assert_int_equal(access(path, R_OK), 0);
    rm_rf(dir);
}

/* Full paper protocol (LABELS slow). */
static void test_experiment_paper(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_load_study_options o;
    mrs_load_study_options_default(&o);
    mrs_load_study_result *r = NULL;
    mrs_error err = {0};
    mrs_status st = mrs_load_study_run(&p, &o, NULL, &r, &err);
    if (st)
        print_error("%s\n", err.msg);
    assert_int_equal(st, MRS_OK);
    assert_int_equal(o.sim.protocol, MRS_PROTOCOL_PAPER);
    check_experiment_vs_linear(r);
    mrs_load_study_result_free(r);
}

/* ---- determinism, progress, interruption ------------------------------------------ */

typedef struct prog {
    double last;
    int calls, monotonic, stop_at;
} prog;

static int progress(const mrs_progress_info *info, void *user)
{
    const double fraction = info->fraction;
    prog *pr = user;
    if (fraction < pr->last || fraction < 0.0 || fraction > 1.0)
        pr->monotonic = 0;
    pr->last = fraction;
    pr->calls++;
    return pr->stop_at > 0 && pr->calls >= pr->stop_at;
}

typedef struct det {
    mrs_params p;
    mrs_load_study_options o;
    mrs_load_study_result *a;
    prog pr;
} det;

/* A short two-load experiment with a progress callback, run once. */
static int setup_determinism(void **state)
{
    det *D = calloc(1, sizeof *D);
    mrs_params_default(&D->p);
    mrs_load_study_options_default(&D->o);
    short_experiment(&D->o, 12.0);
    D->o.n_masses = 2;
    D->o.masses[1] = 380.0;
    D->pr = (prog){0.0, 0, 1, 0};
    mrs_progress cb = {progress, &D->pr};
    mrs_error err = {0};
    if (mrs_load_study_run(&D->p, &D->o, &cb, &D->a, &err) != MRS_OK) {
        print_error("%s\n", err.msg);
        return -1;
    }
    *state = D;
    return 0;
}

static int teardown_determinism(void **state)
{
    det *D = *state;
    mrs_load_study_result_free(D->a);
    free(D);
    return 0;
}

/* The progress goes from 0 to 1 without going back, in many reports. */
static void test_progress_monotonic(void **state)
{
    const det *D = *state;
    assert_true(D->pr.monotonic);
    assert_true(D->pr.calls > 10);
    assert_close(D->pr.last, 1.0, 0.0);
}

/* The same options give the same paths, with or without a callback. */
static void test_same_options_same_paths(void **state)
{
    const det *D = *state;
    const mrs_load_study_result *a = D->a;
    mrs_load_study_result *b = NULL;
    mrs_error err = {0};
    assert_int_equal(mrs_load_study_run(&D->p, &D->o, NULL, &b, &err), MRS_OK);
    const mrs_load_paths *pa[3] = {&a->exp_unloaded, &a->exp_loaded[0], &a->exp_loaded[1]};
    const mrs_load_paths *pb[3] = {&b->exp_unloaded, &b->exp_loaded[0], &b->exp_loaded[1]};
    for (int c = 0; c < 3; c++) {
        assert_int_equal(pa[c]->nf, pb[c]->nf);
        assert_memory_equal(pa[c]->H, pb[c]->H, 2 * pa[c]->nf * sizeof(double complex));
        assert_memory_equal(pa[c]->coherence, pb[c]->coherence, pa[c]->nf * sizeof(double));
    }
    assert_memory_equal(a->exp_cmp, b->exp_cmp, 2 * sizeof(mrs_load_compare));
    mrs_load_study_result_free(b);
}

/* A different seed gives different paths (the seed is used). */
static void test_seed_used(void **state)
{
    const det *D = *state;
    mrs_load_study_options o = D->o;
    o.sim.seed = 2;
    mrs_load_study_result *c = NULL;
    mrs_error err = {0};
    assert_int_equal(mrs_load_study_run(&D->p, &o, NULL, &c, &err), MRS_OK);
    assert_true(memcmp(D->a->exp_unloaded.H, c->exp_unloaded.H,
                       2 * D->a->exp_unloaded.nf * sizeof(double complex)) != 0);
    mrs_load_study_result_free(c);
}

/* Interrupted in the second simulation: MRS_EINTERRUPTED, no result. */
static void test_interrupted_no_result(void **state)
{
    const det *D = *state;
    prog stop = {0.0, 0, 1, 150};
    mrs_progress cb = {progress, &stop};
    mrs_error err = {0};
    mrs_load_study_result *d = (mrs_load_study_result *)&stop; /* must become NULL */
    assert_int_equal(mrs_load_study_run(&D->p, &D->o, &cb, &d, &err), MRS_EINTERRUPTED);
    assert_null(d);
}

/* ---- bad input ------------------------------------------------------------------------ */

static void expect_bad(const mrs_params *p, const mrs_load_study_options *o, mrs_status code,
                       const char *needle)
{
    mrs_load_study_result *r = NULL;
    mrs_error err = {0};
    mrs_status st = mrs_load_study_run(p, o, NULL, &r, &err);
    if (st != code)
        print_error("status %d (%s), expected %d\n", st, err.msg, code);
    assert_int_equal(st, code);
    assert_null(r);
    if (!strstr(err.msg, needle))
        print_error("message '%s' lacks '%s'\n", err.msg, needle);
    assert_non_null(strstr(err.msg, needle));
    /* The same status without an error record (prefixed messages included). */
    r = (mrs_load_study_result *)(uintptr_t)1;
    assert_int_equal(mrs_load_study_run(p, o, NULL, &r, NULL), code);
    assert_null(r);
}

static void test_bad_input(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_load_study_options o, d;
    mrs_load_study_options_default(&d);
    d.experiment = 0;
    o = d;
    o.masses[0] = 0.0;
    expect_bad(&p, &o, MRS_EINVAL, "loaded mass 0 kg");
    o.masses[0] = -460.0;
    expect_bad(&p, &o, MRS_EINVAL, "loaded mass -460 kg");
    o.masses[0] = NAN;
    expect_bad(&p, &o, MRS_EINVAL, "masses[0]");
    o = d;
    o.n_masses = 3;
    o.masses[1] = 380.0;
    o.masses[2] = 380.0;
    expect_bad(&p, &o, MRS_EINVAL, "380 kg is listed twice");
    o = d;
    o.n_masses = 0;
    expect_bad(&p, &o, MRS_EINVAL, "0 loaded masses");
    o = d;
    o.band_lo = 30.0;
    expect_bad(&p, &o, MRS_EINVAL, "analysed band");
    o = d;
    o.coherence_min = 1.5;
    expect_bad(&p, &o, MRS_EINVAL, "coherence_min");
    o = d;
    o.lin_df = 1e-7;
    expect_bad(&p, &o, MRS_EINVAL, "100000 points");
    o = d;
    o.experiment = 1;
    o.ident.n_inputs = 1;
    expect_bad(&p, &o, MRS_EINVAL, "2 inputs");
    o = d;
    o.experiment = 1;
    o.sim.current_std = -1.0;
    expect_bad(&p, &o, MRS_EINVAL, "current_std");
    /* A window that does not fit the short hold: the pipeline's error,
     * prefixed with the load case. */
    o = d;
    o.experiment = 1;
    o.sim.protocol = MRS_PROTOCOL_HOLD;
    o.sim.t_hold = 5.0;
    expect_bad(&p, &o, MRS_ESHORT, "experiment, m_s = 300 kg");
    /* A bad unloaded parameter set. */
    o = d;
    mrs_params q = p;
    q.m_s = -1.0;
    expect_bad(&q, &o, MRS_ERANGE, "'m_s'");
    /* NULL out, NULL parameters; NULL options are the defaults. */
    mrs_error err = {0};
    assert_int_equal(mrs_load_study_run(&p, &d, NULL, NULL, &err), MRS_EINVAL);
    assert_int_equal(mrs_load_study_run(&p, &d, NULL, NULL, NULL), MRS_EINVAL);
    mrs_load_study_result *r = (mrs_load_study_result *)(uintptr_t)1;
    assert_int_equal(mrs_load_study_run(NULL, &d, NULL, &r, NULL), MRS_EINVAL);
    assert_int_equal(mrs_load_study_options_validate(NULL, &p, NULL), MRS_EINVAL);
    o = d;
    o.experiment = 1;
    o.sim.current_std = -1.0;
    assert_int_equal(mrs_load_study_options_validate(&o, &p, NULL), MRS_EINVAL);
    assert_int_equal(mrs_load_study_write(NULL, "/tmp", NULL, NULL), MRS_EINVAL);
}

int main(int argc, char **argv)
{
    int slow = argc > 1 && !strcmp(argv[1], "--slow");
    const struct CMUnitTest fast[] = {
        cmocka_unit_test(test_phase_wrap),
        cmocka_unit_test(test_compare_constructed),
        cmocka_unit_test(test_loaded_params),
        cmocka_unit_test(test_files_linear),
        cmocka_unit_test(test_bad_input),
    };
    const struct CMUnitTest sweep_tests[] = {
        cmocka_unit_test(test_sweep_unloaded_resonance),
        cmocka_unit_test(test_sweep_resonance_falls_with_mass),
        cmocka_unit_test(test_sweep_magnitude_ratio),
        cmocka_unit_test(test_sweep_phase_change),
        cmocka_unit_test(test_sweep_masses_independent),
    };
    const struct CMUnitTest experiment_tests[] = {
        cmocka_unit_test(test_experiment_matches_linear),
        cmocka_unit_test(test_experiment_same_inputs_per_load),
        cmocka_unit_test(test_experiment_files),
    };
    const struct CMUnitTest determinism_tests[] = {
        cmocka_unit_test(test_progress_monotonic),
        cmocka_unit_test(test_same_options_same_paths),
        cmocka_unit_test(test_seed_used),
        cmocka_unit_test(test_interrupted_no_result),
    };
    const struct CMUnitTest slow_tests[] = {
        cmocka_unit_test(test_experiment_paper),
    };
    if (slow)
        return cmocka_run_group_tests_name("load_study_slow", slow_tests, NULL, NULL);
    int rc = cmocka_run_group_tests_name("load_study", fast, NULL, NULL);
    rc |= cmocka_run_group_tests_name("load_study: linear mass sweep", sweep_tests, setup_sweep,
                                      teardown_sweep);
    rc |= cmocka_run_group_tests_name("load_study: short experiment", experiment_tests,
                                      setup_experiment, teardown_result);
    return rc | cmocka_run_group_tests_name("load_study: determinism", determinism_tests,
                                            setup_determinism, teardown_determinism);
}
