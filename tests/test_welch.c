/* Tests of the Welch spectra (SPEC §5.6, §5.7): scipy references, white-noise
 * variance, the cross-spectrum phase convention, errors, allocation failures. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <complex.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/mimo_h1.h"
#include "mrsusp/status.h"
#include "mrsusp/welch.h"

#include "fail_alloc.h"

#define TWO_PI 6.283185307179586476925286766559

/* ---- fixtures ---------------------------------------------------------- */

#define REF_N 4000
#define REF_FS 1000.0

static int read_input(double *x, double *y)
{
    FILE *fp = fopen("tests/fixtures/welch_input.txt", "r");
    if (!fp)
        return -1;
    char line[256];
    size_t i = 0;
    while (i < REF_N && fgets(line, sizeof line, fp)) {
        if (line[0] == '#')
            continue;
        if (sscanf(line, "%lf %lf", &x[i], &y[i]) != 2)
            break;
        i++;
    }
    fclose(fp);
    return i == REF_N ? 0 : -1;
}

typedef struct ref_row {
    double f, pxx, pyy, re, im, coh;
} ref_row;

/* Returns the number of rows read (<= cap), or -1. */
static long read_ref(const char *name, ref_row *rows, size_t cap)
{
    char path[256];
    snprintf(path, sizeof path, "tests/fixtures/welch_ref_%s.txt", name);
    FILE *fp = fopen(path, "r");
    if (!fp)
        return -1;
    char line[512];
    size_t n = 0;
    while (n < cap && fgets(line, sizeof line, fp)) {
        if (line[0] == '#')
            continue;
        long k;
        ref_row r;
        if (sscanf(line, "%ld %lf %lf %lf %lf %lf %lf", &k, &r.f, &r.pxx, &r.pyy, &r.re, &r.im,
                   &r.coh) != 7 ||
            k != (long)n)
            break;
        rows[n++] = r;
    }
    fclose(fp);
    return (long)n;
}

static double g_worst_rel; /* worst relative deviation over all reference sets */

static double rel(double a, double b)
{
    double d = fabs(a - b), s = fabs(b);
    return s > 0.0 ? d / s : d;
}

/* Compare one option set with its scipy reference to 1e-10 relative. */
static void check_ref(const char *name, const mrs_welch_options *opt, size_t expect_nf)
{
    static double x[REF_N], y[REF_N];
    assert_int_equal(read_input(x, y), 0);
    static ref_row rows[4096];
    long nrow = read_ref(name, rows, 4096);
    assert_true(nrow > 0);
    assert_int_equal((size_t)nrow, expect_nf);

    mrs_error e;
    mrs_welch *w = mrs_welch_create(REF_N, REF_FS, 2, opt, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_nfreq(w), expect_nf);
    assert_int_equal(mrs_welch_execute(w, 0, x, &e), MRS_OK);
    assert_int_equal(mrs_welch_execute(w, 1, y, &e), MRS_OK);
    size_t nf = mrs_welch_nfreq(w);
    double *pxx = malloc(nf * sizeof *pxx), *pyy = malloc(nf * sizeof *pyy);
    double *coh = malloc(nf * sizeof *coh);
    double complex *pxy = malloc(nf * sizeof *pxy);
    assert_non_null(pxx);
    assert_non_null(pyy);
    assert_non_null(coh);
    assert_non_null(pxy);
    assert_int_equal(mrs_welch_psd(w, 0, pxx, &e), MRS_OK);
    assert_int_equal(mrs_welch_psd(w, 1, pyy, &e), MRS_OK);
    assert_int_equal(mrs_welch_csd(w, 0, 1, pxy, &e), MRS_OK);
    assert_int_equal(mrs_welch_coherence(w, 0, 1, coh, &e), MRS_OK);
    const double *f = mrs_welch_freq(w);
    double worst = 0.0;
    size_t nfft = mrs_welch_nfft(w);
    for (size_t k = 0; k < nf; k++) {
        /* scipy's two-sided frequencies above nfft/2 are negative (fftfreq). */
        double fref = rows[k].f < 0.0 ? rows[k].f + REF_FS : rows[k].f;
        assert_true(fabs(f[k] - fref) <= 1e-12 * REF_FS);
        assert_true(fabs(f[k] - (double)k * REF_FS / (double)nfft) <= 1e-12 * REF_FS);
        double r1 = rel(pxx[k], rows[k].pxx), r2 = rel(pyy[k], rows[k].pyy);
        double complex ref = rows[k].re + I * rows[k].im;
        double r3 = cabs(pxy[k] - ref) / cabs(ref);
        double r4 = rel(coh[k], rows[k].coh);
        double m = fmax(fmax(r1, r2), fmax(r3, r4));
        if (m > worst)
            worst = m;
    }
    if (worst > g_worst_rel)
        g_worst_rel = worst;
    print_message("  scipy set %-8s nf=%5zu segments=%zu worst relative deviation %.3g\n", name,
                  nf, mrs_welch_nsegments(w), worst);
    assert_true(worst < 1e-10);
    free(pxx);
    free(pyy);
    free(coh);
    free(pxy);
    mrs_welch_destroy(w);
}

static void test_scipy_matlab_defaults(void **state)
{
    (void)state;
    check_ref("matlab", NULL, 513); /* NULL options = MATLAB defaults */
    mrs_welch_options o;
    mrs_welch_options_default(&o); /* and the explicit defaults */
    check_ref("matlab", &o, 513);
}

static void test_scipy_hann_periodic_detrend(void **state)
{
    (void)state;
    mrs_welch_options o;
    mrs_welch_options_default(&o);
    o.window = MRS_WINDOW_HANN_PERIODIC;
    o.nperseg = 500;
    o.noverlap = 100;
    o.nfft = 2048;
    o.detrend_mean = 1;
    check_ref("hann", &o, 1025);
    /* The same window handed in as a user array gives the same numbers. */
    double uw[500];
    for (size_t k = 0; k < 500; k++)
        uw[k] = 0.5 - 0.5 * cos(TWO_PI * (double)k / 500.0);
    o.window = MRS_WINDOW_USER;
    o.user_window = uw;
    check_ref("hann", &o, 1025);
}

static void test_scipy_rect_spectrum_twosided(void **state)
{
    (void)state;
    mrs_welch_options o;
    mrs_welch_options_default(&o);
    o.window = MRS_WINDOW_RECTANGULAR;
    o.nperseg = 600;
    o.noverlap = 0;
    o.nfft = 600;
    o.scaling = MRS_WELCH_SPECTRUM;
    o.sides = MRS_WELCH_TWOSIDED;
    check_ref("rect", &o, 600);
}

static void test_scipy_odd_nfft(void **state)
{
    (void)state;
    mrs_welch_options o;
    mrs_welch_options_default(&o);
    o.window = MRS_WINDOW_HANN;
    o.nperseg = 301;
    o.noverlap = 150;
    o.nfft = 301;
    check_ref("oddnfft", &o, 151);
    print_message("  worst relative deviation from scipy over all sets: %.3g\n", g_worst_rel);
}

/* ---- MATLAB default geometry ------------------------------------------ */

static void test_default_geometry(void **state)
{
    (void)state;
    mrs_error e;
    /* N = 1000: L = floor(1000/4.5) = 222, overlap 111, nfft 256, 8 segments. */
    mrs_welch *w = mrs_welch_create(1000, 100.0, 1, NULL, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_nperseg(w), 222);
    assert_int_equal(mrs_welch_noverlap(w), 111);
    assert_int_equal(mrs_welch_nfft(w), 256);
    assert_int_equal(mrs_welch_nsegments(w), 8);
    assert_int_equal(mrs_welch_nfreq(w), 129);
    assert_int_equal(mrs_welch_length(w), 1000);
    assert_int_equal(mrs_welch_channels(w), 1);
    assert_true(mrs_welch_fs(w) == 100.0);
    assert_true(mrs_welch_freq(w)[128] == 50.0 && mrs_welch_freq(w)[1] == 100.0 / 256.0);
    const mrs_welch_options *eo = mrs_welch_get_options(w);
    assert_int_equal(eo->nperseg, 222);
    assert_int_equal(eo->noverlap, 111);
    assert_int_equal(eo->nfft, 256);
    assert_int_equal(eo->window, MRS_WINDOW_HAMMING);
    assert_int_equal(eo->detrend_mean, 0);
    const double *win = mrs_welch_window(w);
    assert_true(fabs(win[0] - 0.08) < 1e-15 && fabs(win[221] - 0.08) < 1e-15);
    assert_true(fabs(win[111] - (0.54 - 0.46 * cos(TWO_PI * 111.0 / 221.0))) < 1e-15);
    mrs_welch_destroy(w);
    /* N = 48000 (48 s at 1 kHz): L = 10666, nfft 16384. */
    w = mrs_welch_create(48000, 1000.0, 1, NULL, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_nperseg(w), 10666);
    assert_int_equal(mrs_welch_noverlap(w), 5333);
    assert_int_equal(mrs_welch_nfft(w), 16384);
    assert_int_equal(mrs_welch_nsegments(w), 8);
    mrs_welch_destroy(w);
    /* MATLAB's count floor((N-noverlap)/(L-noverlap)) with explicit options. */
    mrs_welch_options o;
    mrs_welch_options_default(&o);
    o.nperseg = 100;
    o.noverlap = 30;
    w = mrs_welch_create(1000, 1.0, 1, &o, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_nsegments(w), 13); /* (1000-30)/70 = 13.86 */
    assert_int_equal(mrs_welch_nfft(w), 256);
    mrs_welch_destroy(w);
    o.nperseg = 300; /* nfft = 512 */
    o.noverlap = -1;
    w = mrs_welch_create(1000, 1.0, 1, &o, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_nfft(w), 512);
    assert_int_equal(mrs_welch_noverlap(w), 150);
    assert_int_equal(mrs_welch_nsegments(w), 5); /* (1000-150)/150 = 5.67 */
    mrs_welch_destroy(w);
}

/* ---- white noise integrates to its variance ---------------------------- */

static void test_white_noise_variance(void **state)
{
    (void)state;
    const size_t n = 200000;
    const double fs = 500.0, sigma = 1.7;
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 7);
    for (size_t i = 0; i < n; i++)
        x[i] = sigma * gsl_ran_gaussian(rng, 1.0);
    gsl_rng_free(rng);

    const mrs_window_type types[] = {MRS_WINDOW_HAMMING, MRS_WINDOW_HANN,
                                     MRS_WINDOW_RECTANGULAR};
    for (size_t t = 0; t < 3; t++) {
        for (int sides = 0; sides < 2; sides++) {
            mrs_welch_options o;
            mrs_welch_options_default(&o);
            o.window = types[t];
            o.sides = sides ? MRS_WELCH_TWOSIDED : MRS_WELCH_ONESIDED;
            o.nperseg = 1000;
            o.nfft = 1500; /* zero padding, even */
            mrs_error e;
            mrs_welch *w = mrs_welch_create(n, fs, 1, &o, &e);
            assert_non_null(w);
            assert_int_equal(mrs_welch_execute(w, 0, x, &e), MRS_OK);
            size_t nf = mrs_welch_nfreq(w);
            double *p = malloc(nf * sizeof *p);
            assert_non_null(p);
            assert_int_equal(mrs_welch_psd(w, 0, p, &e), MRS_OK);
            double sum = 0.0;
            for (size_t k = 0; k < nf; k++)
                sum += p[k];
            sum *= fs / (double)mrs_welch_nfft(w);
            double relerr = fabs(sum - sigma * sigma) / (sigma * sigma);
            print_message("  white noise, window %zu, %s: sum PSD df = %.5f (var %.5f), "
                          "rel. error %.4f\n",
                          t, sides ? "two-sided" : "one-sided", sum, sigma * sigma, relerr);
            assert_true(relerr < 0.02);
            free(p);
            mrs_welch_destroy(w);
        }
    }
    /* Default (MATLAB) settings too. */
    mrs_error e;
    mrs_welch *w = mrs_welch_create(n, fs, 1, NULL, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_execute(w, 0, x, &e), MRS_OK);
    size_t nf = mrs_welch_nfreq(w);
    double *p = malloc(nf * sizeof *p);
    assert_non_null(p);
    assert_int_equal(mrs_welch_psd(w, 0, p, &e), MRS_OK);
    double sum = 0.0;
    for (size_t k = 0; k < nf; k++)
        sum += p[k];
    sum *= fs / (double)mrs_welch_nfft(w);
    print_message("  white noise, MATLAB defaults: sum PSD df = %.5f (var %.5f)\n", sum,
                  sigma * sigma);
    assert_true(fabs(sum - sigma * sigma) < 0.02 * sigma * sigma);
    free(p);
    mrs_welch_destroy(w);
    free(x);
}

/* ---- phase convention: a delay lags --------------------------------------- */

static void test_delay_phase_convention(void **state)
{
    (void)state;
    const size_t n = 1 << 16;
    const double fs = 1000.0;
    const size_t d = 5; /* y(t) = x(t - 5 ms) */
    double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
    assert_non_null(x);
    assert_non_null(y);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 11);
    for (size_t i = 0; i < n; i++)
        x[i] = gsl_ran_gaussian(rng, 1.0);
    gsl_rng_free(rng);
    for (size_t i = 0; i < n; i++)
        y[i] = i >= d ? x[i - d] : 0.0;

    mrs_error e;
    mrs_welch *w = mrs_welch_create(n, fs, 2, NULL, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_execute(w, 0, x, &e), MRS_OK);
    assert_int_equal(mrs_welch_execute(w, 1, y, &e), MRS_OK);
    size_t nf = mrs_welch_nfreq(w);
    double complex *sxy = malloc(nf * sizeof *sxy), *syx = malloc(nf * sizeof *syx);
    assert_non_null(sxy);
    assert_non_null(syx);
    assert_int_equal(mrs_welch_csd(w, 0, 1, sxy, &e), MRS_OK);
    assert_int_equal(mrs_welch_csd(w, 1, 0, syx, &e), MRS_OK);
    const double *f = mrs_welch_freq(w);
    double tau = (double)d / fs, worst = 0.0;
    size_t checked = 0;
    for (size_t k = 1; k < nf; k++) {
        if (f[k] > 90.0) /* −2πfτ stays within (−π, 0): no wrapping */
            break;
        double expect = -TWO_PI * f[k] * tau;
        double dev = fabs(carg(sxy[k]) - expect);
        worst = fmax(worst, dev);
        assert_true(cabs(syx[k] - conj(sxy[k])) <= 1e-12 * cabs(sxy[k]));
        checked++;
    }
    print_message("  delay 5 ms: arg S_xy = -2 pi f tau within %.4f deg over %zu bins\n",
                  worst * 360.0 / TWO_PI, checked);
    assert_true(checked > 50);
    assert_true(worst < 1.0 * TWO_PI / 360.0); /* 1 degree */

    /* H = S_xy/S_xx (m = 1 H1, MATLAB tfestimate): lagging phase slope −2πτ. */
    size_t in = 0, out = 1;
    mrs_h1_result *r = NULL;
    assert_int_equal(mrs_h1_estimate(w, &in, 1, &out, 1, NULL, &r, &e), MRS_OK);
    double sfx = 0.0, sff = 0.0;
    for (size_t k = 1; k < nf && f[k] <= 90.0; k++) {
        sfx += f[k] * carg(r->H[k]);
        sff += f[k] * f[k];
    }
    double slope = sfx / sff; /* least-squares slope through the origin [rad/Hz] */
    print_message("  H phase slope %.6f rad/Hz, expected %.6f\n", slope, -TWO_PI * tau);
    assert_true(fabs(slope + TWO_PI * tau) < 0.01 * TWO_PI * tau);
    mrs_h1_result_free(r);
    free(sxy);
    free(syx);
    mrs_welch_destroy(w);
    free(x);
    free(y);
}

/* ---- errors ------------------------------------------------------------- */

/* Options refused at creation: a record shorter than a segment (both
 * lengths named), L < 2, overlap >= L, nfft < L, bad fs, no channel, bad
 * windows; a NULL error record is allowed. */
static void test_create_bad_options(void **state)
{
    (void)state;
    mrs_error e;
    mrs_welch_options o;
    /* Record shorter than one segment. */
    mrs_welch_options_default(&o);
    o.nperseg = 512;
    assert_null(mrs_welch_create(500, 1000.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_ESHORT);
    assert_non_null(strstr(e.msg, "500"));
    assert_non_null(strstr(e.msg, "512"));
    /* Default L = floor(N/4.5) < 2. */
    assert_null(mrs_welch_create(8, 1000.0, 1, NULL, &e));
    assert_int_equal(e.code, MRS_ESHORT);
    assert_non_null(strstr(e.msg, "8"));
    {
        mrs_welch *w9 = mrs_welch_create(9, 1000.0, 1, NULL, &e);
        assert_non_null(w9);
        assert_int_equal(mrs_welch_nperseg(w9), 2);
        mrs_welch_destroy(w9);
    }
    /* L < 2. */
    o.nperseg = 1;
    assert_null(mrs_welch_create(500, 1000.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    /* overlap >= L. */
    o.nperseg = 100;
    o.noverlap = 100;
    assert_null(mrs_welch_create(500, 1000.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_non_null(strstr(e.msg, "overlap"));
    /* nfft < L. */
    o.noverlap = 50;
    o.nfft = 99;
    assert_null(mrs_welch_create(500, 1000.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_non_null(strstr(e.msg, "nfft"));
    /* fs, channels, window. */
    assert_null(mrs_welch_create(500, 0.0, 1, NULL, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_null(mrs_welch_create(500, NAN, 1, NULL, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_null(mrs_welch_create(500, 1.0, 0, NULL, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    mrs_welch_options_default(&o);
    o.window = MRS_WINDOW_USER;
    o.nperseg = 4;
    assert_null(mrs_welch_create(500, 1.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    double zw[4] = {0, 0, 0, 0};
    o.user_window = zw;
    assert_null(mrs_welch_create(500, 1.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    zw[2] = INFINITY;
    assert_null(mrs_welch_create(500, 1.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    o.window = (mrs_window_type)42;
    assert_null(mrs_welch_create(500, 1.0, 1, &o, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_null(mrs_welch_create(500, -1.0, 1, NULL, NULL)); /* NULL err is allowed */
}

/* Using an estimator wrongly: NaN/Inf in a channel (channel and sample
 * named, the channel left unset), bad channel numbers and NULL arrays in
 * execute and the queries; reset forgets the channels. */
static void test_use_errors(void **state)
{
    (void)state;
    mrs_error e;
    /* NaN / Inf in a channel: named channel and sample. */
    mrs_welch *w = mrs_welch_create(500, 1.0, 3, NULL, &e);
    assert_non_null(w);
    double x[500];
    for (size_t i = 0; i < 500; i++)
        x[i] = sin(0.1 * (double)i);
    assert_int_equal(mrs_welch_execute(w, 0, x, &e), MRS_OK);
    x[123] = NAN;
    assert_int_equal(mrs_welch_execute(w, 2, x, &e), MRS_ENUMERIC);
    assert_non_null(strstr(e.msg, "channel 2"));
    assert_non_null(strstr(e.msg, "sample 123"));
    assert_false(mrs_welch_has_channel(w, 2));
    x[123] = -INFINITY;
    assert_int_equal(mrs_welch_execute(w, 1, x, NULL), MRS_ENUMERIC);
    assert_int_equal(mrs_welch_execute(w, 3, x, &e), MRS_EINVAL);
    assert_int_equal(mrs_welch_execute(w, 0, NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_welch_execute(NULL, 0, x, &e), MRS_EINVAL);
    /* Unset / out-of-range channels in queries. */
    double p[512];
    double complex c[512];
    assert_int_equal(mrs_welch_psd(w, 1, p, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "channel 1"));
    assert_int_equal(mrs_welch_psd(w, 7, p, &e), MRS_EINVAL);
    assert_int_equal(mrs_welch_csd(w, 0, 2, c, &e), MRS_EINVAL);
    assert_int_equal(mrs_welch_coherence(w, 2, 0, p, &e), MRS_EINVAL);
    assert_int_equal(mrs_welch_psd(w, 0, NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_welch_psd(w, 0, p, &e), MRS_OK);
    /* Reset forgets the channels. */
    mrs_welch_reset(w);
    assert_false(mrs_welch_has_channel(w, 0));
    assert_int_equal(mrs_welch_psd(w, 0, p, &e), MRS_EINVAL);
    mrs_welch_destroy(w);
    mrs_welch_destroy(NULL);
    mrs_welch_reset(NULL);
}

/* ---- allocation failures -------------------------------------------------- */

static int run_welch_once(const double *x)
{
    mrs_error e;
    mrs_welch *w = mrs_welch_create(2000, 100.0, 2, NULL, &e);
    if (!w) {
        assert_int_equal(e.code, MRS_ENOMEM);
        return 0;
    }
    int ok = mrs_welch_execute(w, 0, x, &e) == MRS_OK && mrs_welch_execute(w, 1, x, &e) == MRS_OK;
    if (ok) {
        double p[512]; /* nfft = 512 here: 257 bins */
        ok = mrs_welch_nfreq(w) == 257 && mrs_welch_psd(w, 0, p, &e) == MRS_OK;
    }
    mrs_welch_destroy(w);
    return ok;
}

static void test_allocation_failures(void **state)
{
    (void)state;
    double x[2000];
    for (size_t i = 0; i < 2000; i++)
        x[i] = cos(0.01 * (double)(i * i));
    long succeeded_at = -1;
    for (long n = 0; n < 100; n++) {
        fail_alloc_begin(n, FAIL_FROM);
        const int ok = run_welch_once(x); /* must not crash or leak (ASan/LSan) */
        fail_alloc_end();
        if (ok) {
            succeeded_at = n;
            break;
        }
    }
    print_message("  welch: first success after %ld failing allocation points\n", succeeded_at);
    assert_true(succeeded_at >= 7); /* every one of the object's buffers was exercised */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scipy_matlab_defaults),
        cmocka_unit_test(test_scipy_hann_periodic_detrend),
        cmocka_unit_test(test_scipy_rect_spectrum_twosided),
        cmocka_unit_test(test_scipy_odd_nfft),
        cmocka_unit_test(test_default_geometry),
        cmocka_unit_test(test_white_noise_variance),
        cmocka_unit_test(test_delay_phase_convention),
        cmocka_unit_test(test_create_bad_options),
        cmocka_unit_test(test_use_errors),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
