/* Secondary-path models (SPEC §10): recovery of known discrete and
 * continuous systems, the linearised vehicle's paths, noise, stabilisation,
 * FIR, the real-time filter against the frequency response, files, bad
 * input and allocation failures. */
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

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_poly.h>

#include "mrsusp/alloc.h"
#include "mrsusp/linearize.h"
#include "mrsusp/params.h"
#include "mrsusp/spath.h"

#include "fail_alloc.h"

/* re + i·im exactly, NaN and Inf parts included (C11 lays a complex out as
 * double[2]; CMPLX is missing from clang's view of glibc's complex.h, and
 * re + I * im would turn an infinite im into a NaN real part). */
static double complex cmplx_of(double re, double im)
{
    double complex z;
    double *p = (double *)&z;
    p[0] = re;
    p[1] = im;
    return z;
}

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

#define assert_status(st, code, err) assert_status_impl((st), (code), (err), __FILE__, __LINE__)
static void assert_status_impl(mrs_status st, mrs_status code, const mrs_error *err,
                               const char *file, int line)
{
    if (st != code) {
        print_error("status %d (%s), expected %d: %s\n", (int)st, mrs_strerror(st), (int)code,
                    err ? err->msg : "");
        _fail(file, line);
    }
}

/* ---- helpers ---------------------------------------------------------------- */

/* Deterministic standard normal numbers (xorshift64* + Box–Muller). */
typedef struct {
    uint64_t s;
} rng_t;

static double rng_uniform(rng_t *r)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return (double)((r->s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}

static double rng_normal(rng_t *r)
{
    double u1 = rng_uniform(r), u2 = rng_uniform(r);
    if (u1 < 1e-300)
        u1 = 1e-300;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * PI * u2);
}

/* s-plane pole of a mode (f_n [Hz], ζ), upper half plane. */
static double complex s_pole(double fn, double zeta)
{
    double w = 2.0 * PI * fn;
    return w * (-zeta + I * sqrt(1.0 - zeta * zeta));
}

/* Coefficients (u = z⁻¹) of Π (1 − r_i u) for n roots with real products. */
static void expand(const double complex *r, size_t n, double scale, double *c)
{
    double complex p[MRS_SPATH_MAX_ORDER + 1] = {1.0};
    for (size_t i = 0; i < n; i++)
        for (size_t j = i + 1; j > 0; j--)
            p[j] -= r[i] * p[j - 1];
    for (size_t j = 0; j <= n; j++)
        c[j] = scale * creal(p[j]);
}

/* The known discrete system at 500 Hz: resonances 2 Hz (ζ 0.1) and 8 Hz
 * (ζ 0.05), a zero pair at 5 Hz (ζ 0.02) and real zeros 0.5, −0.3. */
typedef struct known {
    double b[5], a[5];
    double complex poles[4];
    double f_n[2], zeta[2];
} known;

static void known_system(known *k)
{
    const double fs = 500.0;
    k->f_n[0] = 2.0;
    k->zeta[0] = 0.1;
    k->f_n[1] = 8.0;
    k->zeta[1] = 0.05;
    double complex s1 = s_pole(2.0, 0.1), s2 = s_pole(8.0, 0.05), s3 = s_pole(5.0, 0.02);
    k->poles[0] = cexp(s1 / fs);
    k->poles[1] = conj(k->poles[0]);
    k->poles[2] = cexp(s2 / fs);
    k->poles[3] = conj(k->poles[2]);
    double complex z[4] = {cexp(s3 / fs), conj(cexp(s3 / fs)), 0.5, -0.3};
    expand(k->poles, 4, 1.0, k->a);
    expand(z, 4, 0.01, k->b);
}

/* The band's bins: 1..25 Hz every 0.1 Hz. */
enum { NB = 241 };
static void band_grid(double *f)
{
    for (size_t k = 0; k < NB; k++)
        f[k] = 1.0 + 0.1 * (double)k;
}

/* The linearised vehicle (default parameters): both force paths on a grid
 * 0.05..30 Hz every 0.05 Hz (SPEC §7, linearize.h). */
enum { NL = 600 };
typedef struct linpaths {
    double f[NL];
    double complex H[2][NL];
    double body_hz, body_zeta; /* the lowest mode of the model in the band */
} linpaths;

static void linear_paths(linpaths *lp)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_linear_model *lm = malloc(sizeof *lm);
    double *re = malloc(2 * NL * sizeof *re), *im = malloc(2 * NL * sizeof *im);
    assert_non_null(lm);
    assert_non_null(re);
    assert_non_null(im);
    mrs_error err;
    assert_status(mrs_linearize_force_paths(&p, NULL, lm, &err), MRS_OK, &err);
    for (size_t k = 0; k < NL; k++)
        lp->f[k] = 0.05 * (double)(k + 1);
    assert_status(mrs_linear_model_frf(lm, lp->f, NL, re, im, &err), MRS_OK, &err);
    for (size_t k = 0; k < NL; k++)
        for (int j = 0; j < 2; j++)
            lp->H[j][k] = cmplx_of(re[2 * k + (size_t)j], im[2 * k + (size_t)j]);
    /* the modes of the force-path model itself: eigenvalues of its A */
    gsl_matrix_view A = gsl_matrix_view_array(lm->A, MRS_NX, MRS_NX);
    gsl_vector_complex *ev = gsl_vector_complex_alloc(MRS_NX);
    gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc(MRS_NX);
    assert_int_equal(gsl_eigen_nonsymm(&A.matrix, ev, w), 0);
    lp->body_hz = lp->body_zeta = INFINITY;
    for (size_t i = 0; i < MRS_NX; i++) {
        gsl_complex l = gsl_vector_complex_get(ev, i);
        double wn = hypot(GSL_REAL(l), GSL_IMAG(l)), fn = wn / (2.0 * PI);
        if (GSL_IMAG(l) > 0.0 && fn >= 1.0 && fn <= 25.0 && fn < lp->body_hz) {
            lp->body_hz = fn;
            lp->body_zeta = -GSL_REAL(l) / wn;
        }
    }
    gsl_eigen_nonsymm_free(w);
    gsl_vector_complex_free(ev);
    free(lm);
    free(re);
    free(im);
}

static void make_tmpdir(char *buf, size_t n)
{
    snprintf(buf, n, "/tmp/mrs_test_spath_XXXXXX");
    assert_non_null(mkdtemp(buf));
}

static void rm_rf(const char *dir)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static int file_exists(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    struct stat st;
    return stat(p, &st) == 0 && st.st_size > 0;
}

static double max_pole_radius(const mrs_spath_model *m)
{
    double r = 0.0;
    for (size_t i = 0; i < m->n_poles; i++)
        r = fmax(r, cabs(m->poles[i]));
    return r;
}

/* ---- a known rational discrete system --------------------------------------- */

static void test_exact_discrete(void **state)
{
    (void)state;
    known k;
    known_system(&k);
    mrs_spath_model ref, m;
    mrs_spath_fit_report r;
    mrs_error err;
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, 500.0, 0, &ref, &err), MRS_OK, &err);
    double f[NB];
    double complex H[NB];
    band_grid(f);
    mrs_spath_response(&ref, f, NB, H);

    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "known";
    o.auto_order = 0;
    o.na = o.nb = 4;
    assert_status(mrs_spath_fit(f, H, NULL, NULL, NB, &o, &m, &r, &err), MRS_OK, &err);
    assert_int_equal(m.kind, MRS_SPATH_IIR);
    assert_int_equal(m.na, 4);
    assert_int_equal(m.nb, 4);
    assert_string_equal(m.name, "known");
    for (size_t j = 0; j <= 4; j++) {
        assert_close(m.b[j], k.b[j], 1e-8 * fabs(k.b[j]));
        assert_close(m.a[j], k.a[j], 1e-8 * fabs(k.a[j]));
    }
    assert_true(m.max_phase_error_deg < 1e-7);
    assert_true(m.max_magnitude_error_db < 1e-8);
    assert_true(r.relative_rms_error < 1e-10);
    assert_true(m.criterion_met);
    assert_true(m.fxlms_condition_met);
    assert_int_equal(m.n_stabilised, 0);
    assert_true(r.converged);
    assert_int_equal(r.errors.n_used, NB);
    assert_int_equal(r.n_fit_bins, NB);
    assert_int_equal(m.n_modes, 2);
    for (size_t i = 0; i < 2; i++) {
        assert_close(m.modes[i].f_n, k.f_n[i], 1e-8 * k.f_n[i]);
        assert_close(m.modes[i].zeta, k.zeta[i], 1e-8 * k.zeta[i]);
    }
    assert_close(m.first_resonance_hz, 2.0, 1e-8);
    /* the orthonormal basis keeps the problem well conditioned, the
     * monomial one does not */
    print_message("known (4, 4): cond %.3g (orthonormal bases), %.3g (monomials)\n", r.cond,
                  r.cond_monomial);
    assert_true(r.cond < 1e3);
    assert_true(r.cond_monomial > 1e4);
    mrs_spath_fit_report_free(&r);

    /* automatic order: the orders below 4 miss, 4 is exact */
    o.auto_order = 1;
    assert_status(mrs_spath_fit(f, H, NULL, NULL, NB, &o, &m, &r, &err), MRS_OK, &err);
    assert_int_equal(m.na, 4);
    assert_int_equal(r.n_trials, 4);
    for (size_t i = 0; i < 3; i++)
        assert_false(r.trials[i].criterion_met);
    assert_true(r.trials[3].criterion_met);
    assert_true(m.max_phase_error_deg < 1e-7);
    mrs_spath_fit_report_free(&r);

    /* a pure delay of 3 samples: given, and found by the search */
    double complex Hd[NB];
    for (size_t i = 0; i < NB; i++)
        Hd[i] = H[i] * cexp(-I * 2.0 * PI * f[i] * 3.0 / 500.0);
    o.auto_order = 0;
    o.delay = 3;
    assert_status(mrs_spath_fit(f, Hd, NULL, NULL, NB, &o, &m, NULL, &err), MRS_OK, &err);
    assert_int_equal(m.delay, 3);
    for (size_t j = 0; j <= 4; j++)
        assert_close(m.b[j], k.b[j], 1e-8 * fabs(k.b[j]));
    o.delay = 0;
    o.delay_search = 1;
    o.delay_max = 6;
    assert_status(mrs_spath_fit(f, Hd, NULL, NULL, NB, &o, &m, &r, &err), MRS_OK, &err);
    assert_int_equal(m.delay, 3);
    assert_int_equal(r.n_trials, 7);
    assert_true(m.max_phase_error_deg < 1e-7);
    mrs_spath_fit_report_free(&r);
}

/* ---- a continuous-time 2-DOF system ------------------------------------------- */

/* Quarter car: body m_s, wheel m_u, suspension k_s, c_s, tire k_t; the force F
 * acts between body and wheel, the output is the body acceleration. */
typedef struct qcar {
    double ms, mu, ks, cs, kt;
} qcar;

static double complex qcar_frf(const qcar *q, double f)
{
    double complex s = I * 2.0 * PI * f;
    /* [ms s² + cs s + ks, −(cs s + ks); −(cs s + ks), mu s² + cs s + ks + kt] x = [1; −1] */
    double complex a11 = q->ms * s * s + q->cs * s + q->ks, a12 = -(q->cs * s + q->ks);
    double complex a22 = q->mu * s * s + q->cs * s + q->ks + q->kt;
    double complex det = a11 * a22 - a12 * a12;
    double complex xs = (a22 * 1.0 - a12 * -1.0) / det;
    return s * s * xs;
}

/* The analytic modes: roots of det(M s² + C s + K), a quartic. */
static void qcar_modes(const qcar *q, double fn[2], double zeta[2])
{
    double ms = q->ms, mu = q->mu, c = q->cs, ks = q->ks, kt = q->kt;
    /* (ms s² + c s + ks)(mu s² + c s + ks + kt) − (c s + ks)² */
    double coef[5] = {ks * (ks + kt) - ks * ks, c * (ks + kt) + ks * c - 2.0 * c * ks,
                      ms * (ks + kt) + c * c + ks * mu - c * c, ms * c + c * mu, ms * mu};
    double z[8];
    gsl_poly_complex_workspace *w = gsl_poly_complex_workspace_alloc(5);
    assert_int_equal(gsl_poly_complex_solve(coef, 5, w, z), 0);
    gsl_poly_complex_workspace_free(w);
    size_t n = 0;
    for (size_t i = 0; i < 4; i++) {
        if (z[2 * i + 1] <= 0.0)
            continue;
        double wn = hypot(z[2 * i], z[2 * i + 1]);
        assert_true(n < 2);
        fn[n] = wn / (2.0 * PI);
        zeta[n] = -z[2 * i] / wn;
        n++;
    }
    assert_int_equal(n, 2);
    if (fn[0] > fn[1]) {
        double t = fn[0];
        fn[0] = fn[1];
        fn[1] = t;
        t = zeta[0];
        zeta[0] = zeta[1];
        zeta[1] = t;
    }
}

static void test_continuous_2dof(void **state)
{
    (void)state;
    qcar q = {300.0, 40.0, 20000.0, 1000.0, 200000.0};
    double fn[2], zeta[2];
    qcar_modes(&q, fn, zeta);
    double f[NB];
    double complex H[NB];
    band_grid(f);
    for (size_t k = 0; k < NB; k++)
        H[k] = qcar_frf(&q, f[k]);
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "qcar";
    o.max_phase_error_deg = 1.0; /* a stricter criterion than the default */
    o.max_magnitude_error_db = 0.1;
    mrs_spath_model m;
    mrs_spath_fit_report r;
    mrs_error err;
    assert_status(mrs_spath_fit(f, H, NULL, NULL, NB, &o, &m, &r, &err), MRS_OK, &err);
    print_message("quarter car: order (%zu, %zu), max errors %.3g deg, %.3g dB; modes "
                  "%.4f Hz (zeta %.3f), %.4f Hz (zeta %.3f); analytic %.4f (%.3f), %.4f (%.3f)\n",
                  m.na, m.nb, m.max_phase_error_deg, m.max_magnitude_error_db, m.modes[0].f_n,
                  m.modes[0].zeta, m.n_modes > 1 ? m.modes[1].f_n : NAN,
                  m.n_modes > 1 ? m.modes[1].zeta : NAN, fn[0], zeta[0], fn[1], zeta[1]);
    assert_true(m.criterion_met);
    assert_true(m.max_phase_error_deg < 1.0);
    /* each analytic mode has a fitted mode within 0.5 % */
    for (size_t i = 0; i < 2; i++) {
        double best = INFINITY;
        for (size_t j = 0; j < m.n_modes; j++)
            best = fmin(best, fabs(m.modes[j].f_n - fn[i]) / fn[i]);
        assert_true(best < 5e-3);
    }
    assert_close(m.first_resonance_hz, fn[0], 5e-3 * fn[0]);
    mrs_spath_fit_report_free(&r);
}

/* ---- the linearised vehicle ---------------------------------------------------- */

static void test_linear_model(void **state)
{
    (void)state;
    linpaths *lp = malloc(sizeof *lp);
    assert_non_null(lp);
    linear_paths(lp);
    mrs_spath_model m[2];
    mrs_error err;
    for (int j = 0; j < 2; j++) {
        mrs_spath_options o;
        mrs_spath_options_default(&o);
        o.name = j ? "l" : "r";
        mrs_spath_fit_report r;
        assert_status(mrs_spath_fit(lp->f, lp->H[j], NULL, NULL, NL, &o, &m[j], &r, &err),
                      MRS_OK, &err);
        assert_true(m[j].criterion_met);
        assert_true(m[j].max_phase_error_deg < 20.0);
        assert_true(m[j].max_magnitude_error_db < 2.0);
        assert_true(m[j].fxlms_condition_met);
        assert_true(max_pole_radius(&m[j]) < 1.0);
        /* the order is the smallest that meets the criterion */
        assert_int_equal(r.trials[r.n_trials - 1].na, m[j].na);
        for (size_t i = 0; i + 1 < r.n_trials; i++)
            assert_false(r.trials[i].criterion_met);
        /* the lead's use: the model against the linearised model's FRF */
        mrs_spath_errors e;
        assert_status(mrs_spath_evaluate(&m[j], lp->f, lp->H[j], NULL, NULL, NL, NULL, &e, &err),
                      MRS_OK, &err);
        assert_close(e.max_phase_error_deg, m[j].max_phase_error_deg, 1e-12);
        assert_close(e.max_magnitude_error_db, m[j].max_magnitude_error_db, 1e-12);
        print_message("path %s vs the linearised model: order (%zu, %zu), max phase error %.3g "
                      "deg at %.3g Hz, max magnitude error %.3g dB at %.3g Hz, rms %.3g deg / "
                      "%.3g dB, cond %.3g (monomials %.3g), first resonance %.4f Hz (zeta "
                      "%.3f), body mode %.4f Hz (zeta %.3f)\n",
                      o.name, m[j].na, m[j].nb, e.max_phase_error_deg, e.max_phase_error_at_hz,
                      e.max_magnitude_error_db, e.max_magnitude_error_at_hz,
                      e.rms_phase_error_deg, e.rms_magnitude_error_db, r.cond, r.cond_monomial,
                      m[j].first_resonance_hz, m[j].first_resonance_zeta, lp->body_hz,
                      lp->body_zeta);
        mrs_spath_errors_free(&e);
        mrs_spath_fit_report_free(&r);
        /* the first resonance is the body mode */
        assert_close(m[j].first_resonance_hz, lp->body_hz, 0.05);
    }
    assert_close(m[0].first_resonance_hz, m[1].first_resonance_hz, 0.05);
    free(lp);
}


/* An FRF table (frf.h) as identify writes it: a DC bin, bins flagged invalid
 * or removed carrying garbage; the fit from the table is the fit of the bins
 * it vouches for, and its errors against the linearised vehicle are
 * mrs_spath_evaluate()'s. */
static void test_fit_frf(void **state)
{
    (void)state;
    linpaths *lp = malloc(sizeof *lp);
    assert_non_null(lp);
    linear_paths(lp);
    mrs_error err;
    mrs_frf *t = NULL;
    assert_status(mrs_frf_alloc(2, 1, NL + 1, &t, &err), MRS_OK, &err);
    assert_status(mrs_frf_set_input(t, 0, "F_mr_fr", "N", &err), MRS_OK, &err);
    assert_status(mrs_frf_set_input(t, 1, "F_mr_fl", "N", &err), MRS_OK, &err);
    unsigned char use[NL];
    t->f[0] = 0.0;
    for (size_t k = 0; k < NL; k++) {
        t->f[k + 1] = lp->f[k];
        t->coherence[k + 1] = 1.0;
        use[k] = k % 7 != 3 && k % 11 != 5;
        t->valid[k + 1] = k % 7 != 3;
        t->removed[k + 1] = k % 11 == 5;
        for (size_t b = 0; b < 2; b++)
            t->H[mrs_frf_index(t, 0, b, k + 1)] = use[k] ? lp->H[b][k] : 1e3 * (1.0 + I);
    }
    t->coherence[0] = 1.0;
    t->H[mrs_frf_index(t, 0, 0, 0)] = t->H[mrs_frf_index(t, 0, 1, 0)] = 1e6;
    mrs_params p;
    mrs_params_default(&p);
    mrs_linear_model lm;
    assert_status(mrs_linearize_force_paths(&p, NULL, &lm, &err), MRS_OK, &err);
    for (size_t b = 0; b < 2; b++) {
        mrs_spath_model m, ref;
        mrs_spath_fit_report r, rr;
        mrs_spath_errors vl, e;
        assert_status(mrs_spath_fit_frf(t, 0, b, NULL, &lm, (int)b, &m, &r, &vl, &err), MRS_OK,
                      &err);
        mrs_spath_options o;
        mrs_spath_options_default(&o);
        o.name = b ? "F_mr_fl" : "F_mr_fr";
        double coh[NL];
        for (size_t k = 0; k < NL; k++)
            coh[k] = 1.0;
        assert_status(mrs_spath_fit(lp->f, lp->H[b], use, coh, NL, &o, &ref, &rr, &err), MRS_OK,
                      &err);
        assert_string_equal(m.name, o.name);
        assert_int_equal(m.na, ref.na);
        for (size_t j = 0; j <= m.na; j++)
            assert_true(m.a[j] == ref.a[j] && m.b[j] == ref.b[j]);
        assert_status(mrs_spath_evaluate(&m, lp->f, lp->H[b], use, NULL, NL, NULL, &e, &err),
                      MRS_OK, &err);
        assert_true(vl.max_phase_error_deg == e.max_phase_error_deg);
        assert_true(vl.max_magnitude_error_db == e.max_magnitude_error_db);
        assert_true(vl.max_phase_error_deg < 20.0);
        mrs_spath_errors_free(&vl);
        mrs_spath_errors_free(&e);
        mrs_spath_fit_report_free(&r);
        mrs_spath_fit_report_free(&rr);
    }
    /* no linearised vehicle: vs_linear stays empty */
    mrs_spath_model m;
    mrs_spath_fit_report r;
    mrs_spath_errors vl;
    assert_status(mrs_spath_fit_frf(t, 0, 1, NULL, NULL, -1, &m, &r, &vl, &err), MRS_OK, &err);
    assert_int_equal(vl.n, 0);
    mrs_spath_fit_report_free(&r);
    /* indices outside the table, NULL */
    assert_status(mrs_spath_fit_frf(t, 1, 0, NULL, NULL, -1, &m, &r, NULL, &err), MRS_EINVAL,
                  &err);
    assert_status(mrs_spath_fit_frf(t, 0, 2, NULL, NULL, -1, &m, &r, NULL, &err), MRS_EINVAL,
                  &err);
    assert_status(mrs_spath_fit_frf(NULL, 0, 0, NULL, NULL, -1, &m, &r, NULL, &err), MRS_EINVAL,
                  &err);
    assert_status(mrs_spath_fit_frf(t, 0, 0, NULL, &lm, 0, &m, &r, NULL, &err), MRS_EINVAL, &err);
    /* nothing usable in the band: the path named */
    memset(t->valid, 0, t->nf);
    assert_status(mrs_spath_fit_frf(t, 0, 0, NULL, NULL, -1, &m, &r, NULL, &err), MRS_ERANGE,
                  &err);
    assert_non_null(strstr(err.msg, "path F_mr_fr"));
    mrs_frf_free(t);
    free(lp);
}

/* ---- noise ------------------------------------------------------------------------ */

static void test_noise(void **state)
{
    (void)state;
    linpaths *lp = malloc(sizeof *lp);
    assert_non_null(lp);
    linear_paths(lp);
    rng_t g = {0x9e3779b97f4a7c15ULL};
    double complex Hn[NL];
    const double rel = 0.05; /* |noise| / |H|, RMS */
    for (size_t k = 0; k < NL; k++)
        Hn[k] = lp->H[0][k] * (1.0 + rel / sqrt(2.0) * (rng_normal(&g) + I * rng_normal(&g)));
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "r";
    mrs_spath_model m;
    mrs_spath_fit_report r;
    mrs_error err;
    assert_status(mrs_spath_fit(lp->f, Hn, NULL, NULL, NL, &o, &m, &r, &err), MRS_OK, &err);
    assert_true(max_pole_radius(&m) < 1.0);
    /* against the noisy data: the noise level (σ_phase = 0.05/√2 rad = 2.0°,
     * σ_mag = 0.31 dB); against the truth: well below it */
    double sp = rel / sqrt(2.0) * 180.0 / PI, sm = rel / sqrt(2.0) * 20.0 / log(10.0);
    mrs_spath_errors e;
    assert_status(mrs_spath_evaluate(&m, lp->f, lp->H[0], NULL, NULL, NL, &o, &e, &err), MRS_OK,
                  &err);
    print_message("5 %% noise: order (%zu, %zu), rms errors vs data %.3g deg / %.3g dB (noise "
                  "%.3g / %.3g), max %.3g deg / %.3g dB; vs truth rms %.3g deg / %.3g dB, max "
                  "%.3g deg / %.3g dB\n",
                  m.na, m.nb, m.rms_phase_error_deg, m.rms_magnitude_error_db, sp, sm,
                  m.max_phase_error_deg, m.max_magnitude_error_db, e.rms_phase_error_deg,
                  e.rms_magnitude_error_db, e.max_phase_error_deg, e.max_magnitude_error_db);
    assert_true(m.criterion_met);
    assert_true(m.rms_phase_error_deg > 0.7 * sp && m.rms_phase_error_deg < 1.3 * sp);
    assert_true(m.rms_magnitude_error_db > 0.7 * sm && m.rms_magnitude_error_db < 1.3 * sm);
    assert_true(m.max_phase_error_deg < 5.0 * sp);
    assert_true(e.rms_phase_error_deg < 0.5 * sp);
    assert_true(e.rms_magnitude_error_db < 0.5 * sm);
    mrs_spath_errors_free(&e);
    mrs_spath_fit_report_free(&r);

    /* with a coherence: the criterion skips the low-coherence bins */
    double coh[NL];
    for (size_t k = 0; k < NL; k++)
        coh[k] = (lp->f[k] > 14.0 && lp->f[k] < 16.0) ? 0.5 : 0.99;
    assert_status(mrs_spath_fit(lp->f, Hn, NULL, coh, NL, &o, &m, &r, &err), MRS_OK, &err);
    size_t nc = 0, nu = 0;
    for (size_t k = 0; k < NL; k++) {
        nu += r.errors.used[k];
        nc += r.errors.criterion[k];
        if (r.errors.criterion[k])
            assert_true(coh[k] >= o.coherence_min);
    }
    assert_int_equal(nu, r.n_fit_bins);
    assert_int_equal(nc, r.errors.n_criterion);
    assert_true(nc < nu);
    assert_true(max_pole_radius(&m) < 1.0);
    mrs_spath_fit_report_free(&r);
    free(lp);
}

/* ---- stabilisation ------------------------------------------------------------------ */

static void check_reported_errors(const mrs_spath_model *m, const double *f,
                                  const double complex *H, size_t n)
{
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.fs = m->fs;
    mrs_spath_errors e;
    mrs_error err;
    assert_status(mrs_spath_evaluate(m, f, H, NULL, NULL, n, &o, &e, &err), MRS_OK, &err);
    assert_close(e.max_phase_error_deg, m->max_phase_error_deg, 1e-9);
    assert_close(e.max_magnitude_error_db, m->max_magnitude_error_db, 1e-9);
    assert_int_equal(e.fxlms_condition_met, m->fxlms_condition_met);
    mrs_spath_errors_free(&e);
}

static void test_stabilisation(void **state)
{
    (void)state;
    known k;
    known_system(&k);
    mrs_spath_model ref, m;
    mrs_error err;
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, 500.0, 0, &ref, &err), MRS_OK, &err);
    double f[NB];
    double complex H[NB];
    band_grid(f);
    mrs_spath_response(&ref, f, NB, H);
    /* a time advance of 10 ms (5 samples): no causal stable model has it, and
     * the least squares put poles outside the unit circle */
    for (size_t i = 0; i < NB; i++)
        H[i] *= cexp(I * 2.0 * PI * f[i] * 0.01);
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "advanced";
    o.auto_order = 0;
    o.na = o.nb = 8;
    o.max_iterations = 1; /* Levy's step alone already goes unstable */
    mrs_spath_fit_report r;
    assert_status(mrs_spath_fit(f, H, NULL, NULL, NB, &o, &m, &r, &err), MRS_OK, &err);
    print_message("time-advanced FRF, (8, 8), Levy only: %u poles stabilised, max |p| %.6f, "
                  "errors %.3g deg / %.3g dB\n", m.n_stabilised, max_pole_radius(&m),
                  m.max_phase_error_deg, m.max_magnitude_error_db);
    assert_true(m.n_stabilised >= 1);
    assert_true(max_pole_radius(&m) <= o.r_max * (1.0 + 1e-15));
    check_reported_errors(&m, f, H, NB);
    mrs_spath_fit_report_free(&r);
    o.max_iterations = 30;
    assert_status(mrs_spath_fit(f, H, NULL, NULL, NB, &o, &m, &r, &err), MRS_OK, &err);
    print_message("time-advanced FRF, (8, 8), SK: %u poles stabilised, max |p| %.6f, errors "
                  "%.3g deg / %.3g dB\n", m.n_stabilised, max_pole_radius(&m),
                  m.max_phase_error_deg, m.max_magnitude_error_db);
    assert_true(m.n_stabilised >= 1);
    assert_true(max_pole_radius(&m) <= o.r_max * (1.0 + 1e-15));
    check_reported_errors(&m, f, H, NB);
    mrs_spath_fit_report_free(&r);

    /* a forced too-high order on the linearised vehicle */
    linpaths *lp = malloc(sizeof *lp);
    assert_non_null(lp);
    linear_paths(lp);
    o.name = "r";
    o.na = o.nb = 24;
    assert_status(mrs_spath_fit(lp->f, lp->H[0], NULL, NULL, NL, &o, &m, &r, &err), MRS_OK,
                  &err);
    print_message("linearised vehicle at (24, 24): %u poles stabilised, max |p| %.6f, errors "
                  "%.3g deg / %.3g dB\n", m.n_stabilised, max_pole_radius(&m),
                  m.max_phase_error_deg, m.max_magnitude_error_db);
    assert_true(max_pole_radius(&m) <= o.r_max * (1.0 + 1e-15));
    assert_true(m.max_phase_error_deg < 1.0);
    check_reported_errors(&m, lp->f, lp->H[0], NL);
    mrs_spath_fit_report_free(&r);
    free(lp);
}

/* ---- FIR ------------------------------------------------------------------------------ */

static void test_fir(void **state)
{
    (void)state;
    enum { L = 16 };
    double h[L];
    rng_t g = {12345};
    for (size_t i = 0; i < L; i++)
        h[i] = rng_normal(&g) * exp(-0.2 * (double)i);
    mrs_spath_model ref, m;
    mrs_error err;
    assert_status(mrs_spath_model_from_fir(h, L, 500.0, 2, &ref, &err), MRS_OK, &err);
    /* a band over most of the Nyquist range (1..240 Hz) determines the taps */
    enum { NW = 479 };
    double fw[NW];
    double complex Hw[NW];
    for (size_t k = 0; k < NW; k++)
        fw[k] = 1.0 + 0.5 * (double)k;
    mrs_spath_response(&ref, fw, NW, Hw);
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "fir";
    o.kind = MRS_SPATH_FIR;
    o.band_hi = 240.0;
    o.taps = L;
    o.delay = 2;
    o.fir_lambda = 0.0;
    mrs_spath_fit_report r;
    assert_status(mrs_spath_fit(fw, Hw, NULL, NULL, NW, &o, &m, &r, &err), MRS_OK, &err);
    assert_int_equal(m.kind, MRS_SPATH_FIR);
    assert_int_equal(m.nb, L - 1);
    assert_int_equal(m.delay, 2);
    print_message("known FIR (16 taps), band 1-240 Hz: cond %.3g\n", r.cond);
    for (size_t i = 0; i < L; i++)
        assert_close(m.b[i], h[i], 1e-9 * fabs(h[0]));
    assert_true(m.max_phase_error_deg < 1e-6);
    assert_int_equal(m.n_modes, 0);
    assert_true(isnan(m.first_resonance_hz));
    mrs_spath_fit_report_free(&r);

    /* on the 1-25 Hz band alone the taps are not determined (the columns
     * e^-jnωT are nearly parallel there), but the response still is */
    double f[NB];
    double complex H[NB];
    band_grid(f);
    mrs_spath_response(&ref, f, NB, H);
    o.band_hi = 25.0;
    assert_status(mrs_spath_fit(f, H, NULL, NULL, NB, &o, &m, &r, &err), MRS_OK, &err);
    print_message("known FIR (16 taps), band 1-25 Hz: cond %.3g, max errors %.3g deg / %.3g dB\n",
                  r.cond, m.max_phase_error_deg, m.max_magnitude_error_db);
    assert_true(r.cond > 1e10);
    assert_true(m.max_phase_error_deg < 1e-3);
    mrs_spath_fit_report_free(&r);

    /* the default FIR of the linearised vehicle's path: what it achieves */
    linpaths *lp = malloc(sizeof *lp);
    assert_non_null(lp);
    linear_paths(lp);
    mrs_spath_options_default(&o);
    o.name = "r";
    o.kind = MRS_SPATH_FIR;
    assert_status(mrs_spath_fit(lp->f, lp->H[0], NULL, NULL, NL, &o, &m, &r, &err), MRS_OK,
                  &err);
    print_message("linearised vehicle, FIR %zu taps, lambda %g: max errors %.3g deg / %.3g dB, "
                  "rms %.3g deg / %.3g dB, FxLMS condition %s, cond %.3g\n", m.nb + 1,
                  o.fir_lambda, m.max_phase_error_deg, m.max_magnitude_error_db,
                  m.rms_phase_error_deg, m.rms_magnitude_error_db,
                  m.fxlms_condition_met ? "met" : "not met", r.cond);
    assert_int_equal(m.nb + 1, 1024);
    assert_true(m.criterion_met);
    assert_true(m.fxlms_condition_met);
    mrs_spath_fit_report_free(&r);
    free(lp);
}

/* ---- the real-time filter --------------------------------------------------------------- */

/* The DFT of the filter's impulse response (N samples) equals the response. */
static void check_impulse(const mrs_spath_model *m, size_t N, double tol)
{
    mrs_error err;
    mrs_spath_filter *flt = mrs_spath_filter_create(m, &err);
    assert_non_null(flt);
    double *y = malloc(N * sizeof *y);
    assert_non_null(y);
    for (size_t n = 0; n < N; n++)
        y[n] = mrs_spath_filter_step(flt, n == 0 ? 1.0 : 0.0);
    const double fk[4] = {1.3, 5.5, 12.0, 24.0};
    double complex Hm[4];
    mrs_spath_response(m, fk, 4, Hm);
    for (size_t i = 0; i < 4; i++) {
        double complex s = 0.0;
        for (size_t n = 0; n < N; n++)
            s += y[n] * cexp(-I * 2.0 * PI * fk[i] * (double)n / m->fs);
        assert_true(cabs(s - Hm[i]) <= tol * cabs(Hm[i]));
    }
    /* reset: the same impulse response again */
    mrs_spath_filter_reset(flt);
    for (size_t n = 0; n < 64 && n < N; n++) {
        double yy = mrs_spath_filter_step(flt, n == 0 ? 1.0 : 0.0);
        if (yy != y[n])
            fail_msg("after reset, sample %zu: %.17g, first time %.17g (delay %u, nsos %zu)", n,
                     yy, y[n], m->delay, m->nsos);
    }
    free(y);
    mrs_spath_filter_destroy(flt);
}

static void test_filter(void **state)
{
    (void)state;
    linpaths *lp = malloc(sizeof *lp);
    assert_non_null(lp);
    linear_paths(lp);
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "r";
    mrs_spath_model m;
    mrs_error err;
    assert_status(mrs_spath_fit(lp->f, lp->H[0], NULL, NULL, NL, &o, &m, NULL, &err), MRS_OK,
                  &err);
    assert_true(m.nsos > 0);
    /* poles ≤ 0.997 in radius: 20000 samples decay below 1e-25 */
    check_impulse(&m, 20000, 1e-9);
    /* with a delay */
    m.delay = 7;
    check_impulse(&m, 20000, 1e-9);
    m.delay = 0;

    /* steady state of a sinusoid at 5.5 Hz (the oscillator resonance) */
    mrs_spath_filter *flt = mrs_spath_filter_create(&m, &err);
    assert_non_null(flt);
    const double f0 = 5.5, fs = m.fs;
    double complex H0;
    mrs_spath_response(&m, &f0, 1, &H0);
    double maxdev = 0.0;
    for (size_t n = 0; n < 40000; n++) {
        double t = (double)n / fs;
        double y = mrs_spath_filter_step(flt, cos(2.0 * PI * f0 * t));
        if (n >= 30000)
            maxdev = fmax(maxdev, fabs(y - cabs(H0) * cos(2.0 * PI * f0 * t + carg(H0))));
    }
    assert_true(maxdev < 1e-9 * cabs(H0));
    mrs_spath_filter_destroy(flt);

    /* a model from b, a (direct form when its sections are dropped) */
    known k;
    known_system(&k);
    mrs_spath_model kb;
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, 500.0, 1, &kb, &err), MRS_OK, &err);
    check_impulse(&kb, 20000, 1e-9);
    kb.nsos = 0;
    check_impulse(&kb, 20000, 1e-9);
    /* FIR */
    double h[5] = {0.5, -0.25, 0.125, 1.0, -2.0};
    mrs_spath_model fm;
    assert_status(mrs_spath_model_from_fir(h, 5, 500.0, 3, &fm, &err), MRS_OK, &err);
    check_impulse(&fm, 16, 1e-13);
    flt = mrs_spath_filter_create(&fm, &err);
    assert_non_null(flt);
    for (size_t n = 0; n < 8; n++) {
        double y = mrs_spath_filter_step(flt, n == 0 ? 1.0 : 0.0);
        assert_true(y == (n >= 3 ? h[n - 3] : 0.0));
    }
    mrs_spath_filter_destroy(flt);
    free(lp);
}

/* ---- files ---------------------------------------------------------------------------- */

static void assert_same_model(const mrs_spath_model *x, const mrs_spath_model *y)
{
    assert_int_equal(x->kind, y->kind);
    assert_true(x->fs == y->fs);
    assert_int_equal(x->delay, y->delay);
    assert_int_equal(x->na, y->na);
    assert_int_equal(x->nb, y->nb);
    for (size_t i = 0; i <= x->nb; i++)
        assert_true(x->b[i] == y->b[i]);
    for (size_t i = 0; i <= x->na; i++)
        assert_true(x->a[i] == y->a[i]);
    assert_int_equal(x->nsos, y->nsos);
    for (size_t s = 0; s < x->nsos; s++)
        for (size_t j = 0; j < 6; j++)
            assert_true(x->sos[s][j] == y->sos[s][j]);
    assert_int_equal(x->n_poles, y->n_poles);
    assert_int_equal(x->n_zeros, y->n_zeros);
    for (size_t i = 0; i < x->n_poles; i++)
        assert_true(x->poles[i] == y->poles[i]);
    for (size_t i = 0; i < x->n_zeros; i++)
        assert_true(x->zeros[i] == y->zeros[i]);
    if (x->kind == MRS_SPATH_IIR)
        assert_true(x->gain == y->gain);
    assert_int_equal(x->n_modes, y->n_modes);
    for (size_t i = 0; i < x->n_modes; i++) {
        assert_true(x->modes[i].f_n == y->modes[i].f_n);
        assert_true(x->modes[i].zeta == y->modes[i].zeta);
    }
    assert_true(x->max_phase_error_deg == y->max_phase_error_deg);
    assert_true(x->max_magnitude_error_db == y->max_magnitude_error_db);
    assert_int_equal(x->criterion_met, y->criterion_met);
    assert_int_equal(x->fxlms_condition_met, y->fxlms_condition_met);
    assert_string_equal(x->name, y->name);
}

static void test_files(void **state)
{
    (void)state;
    linpaths *lp = malloc(sizeof *lp);
    assert_non_null(lp);
    linear_paths(lp);
    mrs_spath_model m[3], back;
    mrs_spath_fit_report r[3];
    mrs_error err;
    const char *names[3] = {"r", "l", "r_fir"};
    for (int j = 0; j < 3; j++) {
        mrs_spath_options o;
        mrs_spath_options_default(&o);
        o.name = names[j];
        if (j == 2) {
            o.kind = MRS_SPATH_FIR;
            o.taps = 64;
        }
        assert_status(mrs_spath_fit(lp->f, lp->H[j == 1], NULL, NULL, NL, &o, &m[j], &r[j],
                                    &err), MRS_OK, &err);
    }
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.render = 0;
    oo.command = "test_spath";
    const mrs_spath_model *mp[3] = {&m[0], &m[1], &m[2]};
    const mrs_spath_fit_report *rp[3] = {&r[0], &r[1], &r[2]};
    assert_status(mrs_spath_write(dir, mp, rp, 3, &oo, &err), MRS_OK, &err);
    assert_true(file_exists(dir, "spath.json"));
    assert_true(file_exists(dir, "spath_errors.csv"));
    assert_true(file_exists(dir, "spath_fit.csv"));
    assert_true(file_exists(dir, "spath_fit.gp"));
    char path[128];
    snprintf(path, sizeof path, "%s/spath.json", dir);
    for (int j = 0; j < 3; j++) {
        assert_status(mrs_spath_read(path, names[j], &back, &err), MRS_OK, &err);
        assert_same_model(&m[j], &back);
    }
    assert_status(mrs_spath_read(path, NULL, &back, &err), MRS_OK, &err);
    assert_string_equal(back.name, "r");
    assert_status(mrs_spath_read(path, "x", &back, &err), MRS_ENOTFOUND, &err);
    assert_non_null(strstr(err.msg, "'x'"));

    /* the JSON itself: the keys of the brief */
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    static char text[1 << 20];
    size_t nt = fread(text, 1, sizeof text - 1, fp);
    fclose(fp);
    text[nt] = '\0';
    cJSON *root = cJSON_Parse(text);
    assert_non_null(root);
    const cJSON *pr = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItem(root, "paths"), "r");
    const char *keys[] = {"kind", "fs_hz", "b", "a", "delay_samples", "order",
                          "max_phase_error_deg", "max_magnitude_error_db", "criterion_met",
                          "fxlms_condition_met", "modes", "sos", "first_resonance_hz"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        assert_non_null(cJSON_GetObjectItemCaseSensitive(pr, keys[i]));
    assert_string_equal(cJSON_GetObjectItem(pr, "kind")->valuestring, "iir");
    const cJSON *pf = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItem(root, "paths"),
                                                       "r_fir");
    assert_string_equal(cJSON_GetObjectItem(pf, "kind")->valuestring, "fir");
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(pf, "h")), 64);
    cJSON_Delete(root);

    /* the error CSV: a header and one row per bin and path */
    snprintf(path, sizeof path, "%s/spath_errors.csv", dir);
    fp = fopen(path, "rb");
    assert_non_null(fp);
    size_t rows = 0, header = 0;
    char line[1024];
    while (fgets(line, sizeof line, fp)) {
        if (line[0] == '#')
            continue;
        if (!header++) {
            assert_int_equal(strncmp(line, "path,f_Hz,absH,argH_deg", 23), 0);
            continue;
        }
        rows++;
    }
    fclose(fp);
    assert_int_equal(rows, 3 * NL);

    /* a file written by hand, without sections: factored from b, a */
    snprintf(path, sizeof path, "%s/hand.json", dir);
    fp = fopen(path, "wb");
    assert_non_null(fp);
    known k;
    known_system(&k);
    fprintf(fp, "{\"paths\": {\"hand\": {\"kind\": \"iir\", \"fs_hz\": 500, \"delay_samples\": 1, "
                "\"order\": {\"na\": 4, \"nb\": 4}, \"b\": [%.17g, %.17g, %.17g, %.17g, %.17g], "
                "\"a\": [%.17g, %.17g, %.17g, %.17g, %.17g]}}}\n",
            k.b[0], k.b[1], k.b[2], k.b[3], k.b[4], k.a[0], k.a[1], k.a[2], k.a[3], k.a[4]);
    fclose(fp);
    assert_status(mrs_spath_read(path, "hand", &back, &err), MRS_OK, &err);
    assert_int_equal(back.nsos, 2);
    assert_int_equal(back.delay, 1);
    assert_int_equal(back.n_modes, 2);
    assert_close(back.modes[0].f_n, 2.0, 1e-9);
    for (size_t j = 0; j <= 4; j++)
        assert_true(back.b[j] == k.b[j] && back.a[j] == k.a[j]);
    /* malformed files name the place */
    fp = fopen(path, "wb");
    assert_non_null(fp);
    fputs("{\"paths\": {\"hand\": {\"kind\": \"iir\", \"fs_hz\": 500,\n \"delay_samples\": ]}}}\n",
          fp);
    fclose(fp);
    assert_status(mrs_spath_read(path, "hand", &back, &err), MRS_EFORMAT, &err);
    assert_non_null(strstr(err.msg, ":2:"));
    fp = fopen(path, "wb");
    assert_non_null(fp);
    fputs("{\"paths\": {\"hand\": {\"kind\": \"iir\", \"fs_hz\": 500, \"delay_samples\": 0, "
          "\"order\": {\"na\": 1, \"nb\": 1}, \"b\": [1], \"a\": [1, 0.5]}}}\n", fp);
    fclose(fp);
    assert_status(mrs_spath_read(path, "hand", &back, &err), MRS_EFORMAT, &err);
    assert_non_null(strstr(err.msg, "paths.hand.b"));
    snprintf(path, sizeof path, "%s/none.json", dir);
    assert_status(mrs_spath_read(path, NULL, &back, &err), MRS_EIO, &err);

    /* bad writer arguments */
    mrs_spath_model unnamed = m[0];
    unnamed.name[0] = '\0';
    const mrs_spath_model *up[1] = {&unnamed};
    assert_status(mrs_spath_write(dir, up, NULL, 1, &oo, &err), MRS_EINVAL, &err);
    const mrs_spath_model *dup[2] = {&m[0], &m[0]};
    assert_status(mrs_spath_write(dir, dup, NULL, 2, &oo, &err), MRS_EINVAL, &err);
    for (int j = 0; j < 3; j++)
        mrs_spath_fit_report_free(&r[j]);
    rm_rf(dir);
    free(lp);
}

/* ---- bad input ---------------------------------------------------------------------- */

static mrs_status fit_with(const double *f, const double complex *H, const unsigned char *use,
                           const double *coh, size_t n, const mrs_spath_options *o,
                           mrs_spath_model *m, mrs_error *err)
{
    mrs_spath_fit_report r;
    mrs_status st = mrs_spath_fit(f, H, use, coh, n, o, m, &r, err);
    if (st) {
        /* on error the outputs are zeroed */
        assert_int_equal(m->na, 0);
        assert_int_equal(m->nsos, 0);
        assert_true(isnan(m->max_phase_error_deg));
        assert_null(r.trials);
        assert_null(r.errors.f);
    }
    mrs_spath_fit_report_free(&r);
    return st;
}

static void test_bad_data(void **state)
{
    (void)state;
    known k;
    known_system(&k);
    mrs_spath_model ref, m;
    mrs_error err;
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, 500.0, 0, &ref, &err), MRS_OK, &err);
    double f[NB], g[NB], coh[NB];
    double complex H[NB];
    unsigned char use[NB];
    band_grid(f);
    mrs_spath_response(&ref, f, NB, H);
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "r";

    /* no used bin in the band: the message names the band and what the FRF covers */
    for (size_t i = 0; i < NB; i++)
        g[i] = 30.0 + 0.1 * (double)i;
    assert_status(fit_with(g, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    assert_non_null(strstr(err.msg, "[1, 25] Hz"));
    assert_non_null(strstr(err.msg, "30-54 Hz"));
    assert_non_null(strstr(err.msg, "path r"));
    memset(use, 0, sizeof use);
    assert_status(fit_with(f, H, use, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    assert_non_null(strstr(err.msg, "0 of them used"));

    /* NaN / Inf in H or f: named by bin */
    double complex Hb[NB];
    memcpy(Hb, H, sizeof H);
    Hb[17] = cmplx_of(NAN, 0.0);
    assert_status(fit_with(f, Hb, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 17"));
    Hb[17] = cmplx_of(1.0, INFINITY);
    assert_status(fit_with(f, Hb, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 17"));
    memset(use, 1, sizeof use);
    use[17] = 0; /* an unused bin may hold anything */
    assert_status(fit_with(f, Hb, use, NULL, NB, &o, &m, &err), MRS_OK, &err);
    Hb[17] = 0.0;
    assert_status(fit_with(f, Hb, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 17"));
    memcpy(g, f, sizeof f);
    g[40] = INFINITY;
    assert_status(fit_with(g, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 40"));
    g[40] = NAN;
    assert_status(fit_with(g, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 40"));
    /* unsorted or repeated f */
    memcpy(g, f, sizeof f);
    g[40] = g[39];
    assert_status(fit_with(g, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 40"));
    g[40] = g[38];
    assert_status(fit_with(g, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    g[0] = -1.0;
    assert_status(fit_with(g, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 0"));
    /* coherence and weights */
    for (size_t i = 0; i < NB; i++)
        coh[i] = 0.95;
    coh[3] = 1.5;
    assert_status(fit_with(f, H, NULL, coh, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 3"));
    coh[3] = 0.95;
    for (size_t i = 0; i < NB; i++)
        coh[i] = 0.5;
    assert_status(fit_with(f, H, NULL, coh, NB, &o, &m, &err), MRS_ERANGE, &err);
    assert_non_null(strstr(err.msg, "coherence"));
    double w[NB];
    for (size_t i = 0; i < NB; i++)
        w[i] = 1.0;
    w[9] = -1.0;
    o.weights = w;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "bin 9"));
    memset(w, 0, sizeof w);
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    o.weights = NULL;
}

static int stop_now(const mrs_progress_info *info, void *user)
{
    (void)info;
    (*(int *)user)++;
    return 1;
}

static void test_bad_options(void **state)
{
    (void)state;
    known k;
    known_system(&k);
    mrs_spath_model ref, m;
    mrs_error err;
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, 500.0, 0, &ref, &err), MRS_OK, &err);
    double f[NB];
    double complex H[NB];
    band_grid(f);
    mrs_spath_response(&ref, f, NB, H);
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "r";

    /* the model rate too low for the band */
    o.fs = 40.0;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    assert_non_null(strstr(err.msg, "Nyquist"));
    o.fs = 0.0;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    o.fs = 500.0;
    o.band_lo = 30.0;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    o.band_lo = 1.0;

    /* orders, taps, delays out of range */
    o.auto_order = 0;
    o.na = MRS_SPATH_MAX_ORDER + 1;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    o.na = 4;
    o.nb = MRS_SPATH_MAX_ORDER + 1;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    o.nb = 4;
    o.auto_order = 1;
    o.n_max = 0;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    o.n_max = MRS_SPATH_MAX_ORDER + 1;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    o.n_max = 12;
    o.delay = MRS_SPATH_MAX_DELAY + 1;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    o.delay = 0;
    o.kind = MRS_SPATH_FIR;
    o.taps = 0;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    o.taps = MRS_SPATH_MAX_TAPS + 1;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_ERANGE, &err);
    o.taps = 512;
    o.fir_lambda = -1.0;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    mrs_spath_options_default(&o);
    o.kind = (mrs_spath_kind)7;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    mrs_spath_options_default(&o);
    o.name = "a name that is much longer than thirty-one characters";
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINVAL, &err);
    mrs_spath_options_default(&o);
    /* too few bins for the order */
    o.auto_order = 0;
    o.na = o.nb = 4;
    assert_status(fit_with(f, H, NULL, NULL, 3, &o, &m, &err), MRS_ERANGE, &err);
    assert_non_null(strstr(err.msg, "(na 4, nb 4)"));
    /* automatic order stops where the bins run out, and still gives a model */
    o.auto_order = 1;
    assert_status(fit_with(f, H, NULL, NULL, 3, &o, &m, &err), MRS_OK, &err);
    assert_true(m.na <= 2);
    /* a progress callback that asks to stop */
    int calls = 0;
    mrs_spath_options_default(&o);
    o.progress.fn = stop_now;
    o.progress.user = &calls;
    assert_status(fit_with(f, H, NULL, NULL, NB, &o, &m, &err), MRS_EINTERRUPTED, &err);
    assert_int_equal(calls, 1);
}

static void test_bad_models(void **state)
{
    (void)state;
    known k;
    known_system(&k);
    mrs_spath_model ref, m;
    mrs_error err;
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, 500.0, 0, &ref, &err), MRS_OK, &err);
    double f[NB], g[NB];
    double complex H[NB];
    band_grid(f);
    memcpy(g, f, sizeof f);
    g[40] = NAN;
    mrs_spath_response(&ref, f, NB, H);

    /* NULL arguments */
    assert_status(fit_with(NULL, H, NULL, NULL, NB, NULL, &m, &err), MRS_EINVAL, &err);
    assert_status(fit_with(f, NULL, NULL, NULL, NB, NULL, &m, &err), MRS_EINVAL, &err);
    assert_status(fit_with(f, H, NULL, NULL, 0, NULL, &m, &err), MRS_EINVAL, &err);
    assert_status(mrs_spath_fit(f, H, NULL, NULL, NB, NULL, NULL, NULL, &err), MRS_EINVAL, &err);
    /* the status does not depend on the error record */
    assert_int_equal(mrs_spath_fit(f, H, NULL, NULL, 0, NULL, &m, NULL, NULL), MRS_EINVAL);
    mrs_spath_errors e;
    assert_status(mrs_spath_evaluate(NULL, f, H, NULL, NULL, NB, NULL, &e, &err), MRS_EINVAL,
                  &err);
    assert_status(mrs_spath_evaluate(&ref, f, H, NULL, NULL, NB, NULL, NULL, &err), MRS_EINVAL,
                  &err);
    assert_status(mrs_spath_evaluate(&ref, g, H, NULL, NULL, NB, NULL, &e, &err), MRS_EINVAL,
                  &err);
    assert_null(e.f);

    /* models from coefficients */
    double a0[5] = {0.0, 1.0, 0.0, 0.0, 0.0}, bz[5] = {0};
    assert_status(mrs_spath_model_from_ba(k.b, 4, a0, 4, 500.0, 0, &m, &err), MRS_EINVAL, &err);
    assert_status(mrs_spath_model_from_ba(bz, 4, k.a, 4, 500.0, 0, &m, &err), MRS_EINVAL, &err);
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 25, 500.0, 0, &m, &err), MRS_ERANGE,
                  &err);
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, -1.0, 0, &m, &err), MRS_EINVAL, &err);
    assert_status(mrs_spath_model_from_ba(NULL, 4, k.a, 4, 500.0, 0, &m, &err), MRS_EINVAL,
                  &err);
    assert_status(mrs_spath_model_from_fir(k.b, 0, 500.0, 0, &m, &err), MRS_ERANGE, &err);
    double hn[2] = {1.0, NAN};
    assert_status(mrs_spath_model_from_fir(hn, 2, 500.0, 0, &m, &err), MRS_EINVAL, &err);
    assert_non_null(strstr(err.msg, "h[1]"));

    /* filters */
    assert_null(mrs_spath_filter_create(NULL, &err));
    assert_int_equal(err.code, MRS_EINVAL);
    m = ref;
    m.fs = 0.0;
    assert_null(mrs_spath_filter_create(&m, &err));
    assert_int_equal(err.code, MRS_EINVAL);
    m = ref;
    m.sos[1][4] = NAN;
    assert_null(mrs_spath_filter_create(&m, &err));
    assert_int_equal(err.code, MRS_EINVAL);
    m = ref;
    m.delay = MRS_SPATH_MAX_DELAY + 1;
    assert_null(mrs_spath_filter_create(&m, &err));
    assert_int_equal(err.code, MRS_ERANGE);
    mrs_spath_filter_reset(NULL);
    mrs_spath_filter_destroy(NULL);
    mrs_spath_fit_report_free(NULL);
    mrs_spath_errors_free(NULL);
}

/* ---- allocation failures ------------------------------------------------------------- */

typedef struct alloc_case {
    const char *name;
    mrs_status (*fn)(void);
} alloc_case;

static double g_f[NB];
static double complex g_H[NB];
static mrs_spath_model g_model;
static char g_dir[64];

static mrs_status run_fit_iir(void)
{
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "r";
    o.n_max = 5;
    mrs_spath_model m;
    mrs_spath_fit_report r;
    mrs_status st = mrs_spath_fit(g_f, g_H, NULL, NULL, NB, &o, &m, &r, NULL);
    mrs_spath_fit_report_free(&r);
    return st;
}

static mrs_status run_fit_fir(void)
{
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    o.name = "r";
    o.kind = MRS_SPATH_FIR;
    o.taps = 8;
    o.delay_search = 1;
    o.delay_max = 2;
    mrs_spath_model m;
    return mrs_spath_fit(g_f, g_H, NULL, NULL, NB, &o, &m, NULL, NULL);
}

static mrs_status run_evaluate(void)
{
    mrs_spath_errors e;
    mrs_status st = mrs_spath_evaluate(&g_model, g_f, g_H, NULL, NULL, NB, NULL, &e, NULL);
    mrs_spath_errors_free(&e);
    return st;
}

static mrs_status run_filter(void)
{
    mrs_spath_model m = g_model;
    m.delay = 3;
    mrs_error err;
    mrs_spath_filter *f = mrs_spath_filter_create(&m, &err);
    if (!f)
        return err.code;
    mrs_spath_filter_destroy(f);
    double h[4] = {1, 2, 3, 4};
    mrs_spath_model fm;
    mrs_status st = mrs_spath_model_from_fir(h, 4, 500.0, 2, &fm, &err);
    if (st)
        return st;
    f = mrs_spath_filter_create(&fm, &err);
    if (!f)
        return err.code;
    mrs_spath_filter_destroy(f);
    return MRS_OK;
}

static mrs_status run_files(void)
{
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.render = 0;
    const mrs_spath_model *mp[1] = {&g_model};
    mrs_error err;
    mrs_status st = mrs_spath_write(g_dir, mp, NULL, 1, &oo, &err);
    if (st)
        return st;
    char path[128];
    snprintf(path, sizeof path, "%s/spath.json", g_dir);
    mrs_spath_model back;
    return mrs_spath_read(path, "r", &back, &err);
}

static void test_alloc_failure(void **state)
{
    (void)state;
    known k;
    known_system(&k);
    mrs_error err;
    assert_status(mrs_spath_model_from_ba(k.b, 4, k.a, 4, 500.0, 0, &g_model, &err), MRS_OK,
                  &err);
    snprintf(g_model.name, sizeof g_model.name, "r");
    band_grid(g_f);
    mrs_spath_response(&g_model, g_f, NB, g_H);
    make_tmpdir(g_dir, sizeof g_dir);
    const alloc_case cases[] = {{"fit IIR", run_fit_iir},
                                {"fit FIR", run_fit_fir},
                                {"evaluate", run_evaluate},
                                {"filter", run_filter},
                                {"files", run_files}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        long n;
        for (n = 0; n < 10000; n++) {
            fail_alloc_begin(n, FAIL_FROM);
            mrs_status st = cases[c].fn();
            long live = fail_alloc_live();
            int injected = fail_alloc_end();
            if (live != 0)
                fail_msg("%s: %ld blocks leaked with allocation %ld failing", cases[c].name, live,
                         n);
            if (!injected) {
                assert_status(st, MRS_OK, NULL);
                break;
            }
            if (st != MRS_ENOMEM)
                fail_msg("%s: allocation %ld failing gave status %d (%s), not ENOMEM",
                         cases[c].name, n, (int)st, mrs_strerror(st));
        }
        print_message("%s: every one of %ld allocations failed in turn\n", cases[c].name, n);
        assert_true(n > 0);
    }
    rm_rf(g_dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_discrete),
        cmocka_unit_test(test_continuous_2dof),
        cmocka_unit_test(test_linear_model),
        cmocka_unit_test(test_fit_frf),
        cmocka_unit_test(test_noise),
        cmocka_unit_test(test_stabilisation),
        cmocka_unit_test(test_fir),
        cmocka_unit_test(test_filter),
        cmocka_unit_test(test_files),
        cmocka_unit_test(test_bad_data),
        cmocka_unit_test(test_bad_options),
        cmocka_unit_test(test_bad_models),
        cmocka_unit_test(test_alloc_failure),
    };
    return cmocka_run_group_tests_name("spath", tests, NULL, NULL);
}
