/* Tests of the multi-input H1 estimate and multiple coherence (SPEC §5.7):
 * a known two-input IIR system with a delay, coherence versus SNR, singular
 * input spectra, the m = 1 case against scipy, errors, allocation failures. */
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
#define DEG (360.0 / TWO_PI)

/* Second-order section y = (b0 + b1 z^-1 + b2 z^-2)/(1 + a1 z^-1 + a2 z^-2) x. */
typedef struct biquad {
    double b0, b1, b2, a1, a2;
} biquad;

/* Resonant section: poles r·e^{±iθ}, θ = 2π f0/fs. */
static biquad resonator(double f0, double r, double fs, double b0, double b1, double b2)
{
    double th = TWO_PI * f0 / fs;
    biquad q = {b0, b1, b2, -2.0 * r * cos(th), r * r};
    return q;
}

static void biquad_filter(const biquad *q, const double *x, double *y, size_t n)
{
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (size_t i = 0; i < n; i++) {
        double v = q->b0 * x[i] + q->b1 * x1 + q->b2 * x2 - q->a1 * y1 - q->a2 * y2;
        x2 = x1;
        x1 = x[i];
        y2 = y1;
        y1 = v;
        y[i] = v;
    }
}

/* Analytic frequency response at f [Hz]. */
static double complex biquad_response(const biquad *q, double f, double fs)
{
    double complex z1 = cexp(-I * TWO_PI * f / fs);
    return (q->b0 + q->b1 * z1 + q->b2 * z1 * z1) / (1.0 + q->a1 * z1 + q->a2 * z1 * z1);
}

static double *white(size_t n, unsigned long seed, double sigma)
{
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed);
    for (size_t i = 0; i < n; i++)
        x[i] = gsl_ran_gaussian(rng, sigma);
    gsl_rng_free(rng);
    return x;
}

static int all_finite(const mrs_h1_result *r)
{
    for (size_t i = 0; i < r->m * r->p * r->nf; i++)
        if (!isfinite(creal(r->H[i])) || !isfinite(cimag(r->H[i])))
            return 0;
    for (size_t i = 0; i < r->p * r->nf; i++)
        if (!isfinite(r->coherence[i]))
            return 0;
    return 1;
}

/* ---- the two-input system ----------------------------------------------------- */

/* Two resonant sections (40 Hz and 70 Hz, different numerators) on two
 * independent white inputs, a pure delay of D samples on path 2, summed into
 * output 0; output 1 is a memoryless mix. fs = 1 kHz, N = 2^17. */
#define SYS_N ((size_t)1 << 17)
#define SYS_FS 1000.0
#define SYS_D 3

typedef struct two_input_system {
    double *u1, *u2, *y1, *y2;
    biquad g1, g2;
} two_input_system;

static void system_make(two_input_system *s)
{
    const size_t n = SYS_N;
    s->u1 = white(n, 1, 1.0);
    s->u2 = white(n, 2, 1.0);
    s->y1 = malloc(n * sizeof *s->y1);
    s->y2 = malloc(n * sizeof *s->y2);
    double *v = malloc(n * sizeof *v);
    assert_non_null(s->y1);
    assert_non_null(s->y2);
    assert_non_null(v);
    s->g1 = resonator(40.0, 0.9, SYS_FS, 0.05, 0.02, 0.0);
    s->g2 = resonator(70.0, 0.9, SYS_FS, 0.1, -0.05, 0.03);
    biquad_filter(&s->g1, s->u1, s->y1, n);
    biquad_filter(&s->g2, s->u2, v, n);
    for (size_t i = 0; i < n; i++) {
        s->y1[i] += i >= SYS_D ? v[i - SYS_D] : 0.0; /* y1 = G1 u1 + z^-D G2 u2 */
        s->y2[i] = 1.5 * s->u1[i] - 0.7 * s->u2[i];  /* memoryless: γ² = 1 exactly */
    }
    free(v);
}

static void system_free(two_input_system *s)
{
    free(s->u1);
    free(s->u2);
    free(s->y1);
    free(s->y2);
}

/* Analytic responses of the two paths of output 0 at f [Hz]. */
static void system_response(const two_input_system *s, double f, double complex *t1,
                            double complex *t2)
{
    *t1 = biquad_response(&s->g1, f, SYS_FS);
    *t2 = biquad_response(&s->g2, f, SYS_FS) * cexp(-I * TWO_PI * f * (double)SYS_D / SYS_FS);
}

static void check_memoryless_output(const mrs_h1_result *r)
{
    size_t nf = r->nf;
    double worst_c = 0.0, worst_h = 0.0;
    for (size_t k = 0; k < nf; k++) {
        worst_c = fmax(worst_c, fabs(r->coherence[1 * nf + k] - 1.0));
        worst_h = fmax(worst_h, cabs(r->H[(0 * 2 + 1) * nf + k] - 1.5));
        worst_h = fmax(worst_h, cabs(r->H[(1 * 2 + 1) * nf + k] + 0.7));
    }
    print_message("  noise-free memoryless output: |coherence - 1| <= %.3g, |H - gain| <= %.3g\n",
                  worst_c, worst_h);
    assert_true(worst_c < 1e-6);
    assert_true(worst_h < 1e-9);
}

/* Hann window (zero end points): |H| within 1 %, phase within 1° where
 * γ² > 0.99, and the delay's lagging phase slope. */
static void test_two_input_iir_with_delay(void **state)
{
    (void)state;
    two_input_system s;
    system_make(&s);
    const double *u[2] = {s.u1, s.u2}, *y[2] = {s.y1, s.y2};
    mrs_welch_options wo;
    mrs_welch_options_default(&wo);
    wo.window = MRS_WINDOW_HANN;
    mrs_h1_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_h1_from_signals(SYS_N, SYS_FS, u, 2, y, 2, &wo, NULL, &r, &e), MRS_OK);
    assert_non_null(r);
    assert_int_equal(r->m, 2);
    assert_int_equal(r->p, 2);
    assert_int_equal(r->n_invalid, 0);
    assert_true(all_finite(r));
    size_t nf = r->nf;
    assert_int_equal(nf, 16385); /* L = floor(N/4.5) = 29127, nfft = 32768 */

    double worst_mag = 0.0, worst_ph = 0.0, min_coh = 1.0;
    size_t checked = 0;
    for (size_t k = 1; k + 1 < nf; k++) {
        double coh = r->coherence[k];
        min_coh = fmin(min_coh, coh);
        if (!(coh > 0.99))
            continue;
        double complex t1, t2;
        system_response(&s, r->f[k], &t1, &t2);
        double complex q1 = r->H[(0 * 2 + 0) * nf + k] / t1;
        double complex q2 = r->H[(1 * 2 + 0) * nf + k] / t2;
        worst_mag = fmax(worst_mag, fmax(fabs(cabs(q1) - 1.0), fabs(cabs(q2) - 1.0)));
        worst_ph = fmax(worst_ph, fmax(fabs(carg(q1)), fabs(carg(q2))) * DEG);
        checked++;
    }
    print_message("  two-input IIR (hann): %zu of %zu bins with coherence > 0.99 (min %.6f); "
                  "worst |H| error %.3g %%, phase error %.3g deg\n",
                  checked, nf - 2, min_coh, 100.0 * worst_mag, worst_ph);
    assert_true(checked > (nf - 2) * 9 / 10);
    assert_true(worst_mag < 0.01);
    assert_true(worst_ph < 1.0);

    /* The delay: phase of H_2 / G2 (delay left in) is −2π f D/fs, a lagging slope. */
    double prev = 0.0, unwrapped = 0.0, sfx = 0.0, sff = 0.0;
    for (size_t k = 1; k + 1 < nf; k++) {
        double f = r->f[k];
        double ph = carg(r->H[(1 * 2 + 0) * nf + k] / biquad_response(&s.g2, f, SYS_FS));
        double d = ph - prev;
        d -= TWO_PI * floor((d + TWO_PI / 2.0) / TWO_PI);
        unwrapped += d;
        prev = ph;
        sfx += f * unwrapped;
        sff += f * f;
    }
    double slope = sfx / sff, expect = -TWO_PI * (double)SYS_D / SYS_FS;
    print_message("  delay path: phase slope %.6f rad/Hz, expected -2 pi tau = %.6f\n", slope,
                  expect);
    assert_true(fabs(slope - expect) < 0.01 * fabs(expect));

    check_memoryless_output(r);

    /* Input PSDs: white, variance 1 → one-sided density 2σ²/fs. */
    double m1 = 0, m2 = 0;
    for (size_t k = 1; k + 1 < nf; k++) {
        m1 += r->psd_in[k];
        m2 += r->psd_in[nf + k];
    }
    m1 /= (double)(nf - 2);
    m2 /= (double)(nf - 2);
    assert_true(fabs(m1 / (2.0 / SYS_FS) - 1.0) < 0.02);
    assert_true(fabs(m2 / (2.0 / SYS_FS) - 1.0) < 0.02);
    for (size_t k = 0; k < nf; k++)
        assert_true(r->cond[k] >= 1.0 && r->cond[k] < 1e3 && r->valid[k]);
    mrs_h1_result_free(r);
    system_free(&s);
}

/* MATLAB defaults (symmetric Hamming, 8 segments). The window's 0.08 end
 * pedestal makes the segment spectra of y and u differ by more than H (the
 * response to input from outside the segment is cut with a step), leaving
 * 1 − γ² ~ 4e-4; that residual spreads over both path estimates. Measured
 * here: a few % worst-case bin error where a path carries >= 10 % of the
 * output power, against 0.3 % with the Hann window above. The bounds below
 * are about 1.5–2x the measured values, so a convention or scaling error
 * (conjugated H, wrong path) still fails. */
static void test_two_input_matlab_defaults(void **state)
{
    (void)state;
    two_input_system s;
    system_make(&s);
    const double *u[2] = {s.u1, s.u2}, *y[2] = {s.y1, s.y2};
    mrs_h1_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_h1_from_signals(SYS_N, SYS_FS, u, 2, y, 2, NULL, NULL, &r, &e), MRS_OK);
    assert_int_equal(r->n_invalid, 0);
    size_t nf = r->nf, nchk = 0;
    double worst_rel = 0.0, worst_ph = 0.0, sum2 = 0.0, min_coh = 1.0;
    for (size_t k = 1; k + 1 < nf; k++) {
        double complex t[2];
        system_response(&s, r->f[k], &t[0], &t[1]);
        min_coh = fmin(min_coh, r->coherence[k]);
        for (size_t b = 0; b < 2; b++) {
            double share = cabs(t[b]) * cabs(t[b]) * r->psd_in[b * nf + k] / r->psd_out[k];
            if (share < 0.1)
                continue;
            double complex q = r->H[(b * 2 + 0) * nf + k] / t[b];
            double rel = cabs(q - 1.0);
            worst_rel = fmax(worst_rel, rel);
            worst_ph = fmax(worst_ph, fabs(carg(q)) * DEG);
            sum2 += rel * rel;
            nchk++;
        }
    }
    double rms = sqrt(sum2 / (double)nchk);
    print_message("  two-input IIR (MATLAB defaults): min coherence %.6f; over %zu path-bins "
                  "with >= 10 %% of the output power: worst H error %.3g %%, rms %.3g %%, "
                  "worst phase %.3g deg\n",
                  min_coh, nchk, 100.0 * worst_rel, 100.0 * rms, worst_ph);
    assert_true(min_coh > 0.999);
    assert_true(nchk > nf);
    assert_true(worst_rel < 0.05);
    assert_true(worst_ph < 3.0);
    assert_true(rms < 0.01);
    check_memoryless_output(r);
    mrs_h1_result_free(r);
    system_free(&s);
}

/* ---- eight inputs, exact gains ------------------------------------------------- */

static void test_eight_inputs(void **state)
{
    (void)state;
    const size_t n = 20000, m = MRS_H1_MAX_INPUTS;
    double *u[MRS_H1_MAX_INPUTS];
    double g[MRS_H1_MAX_INPUTS] = {1.0, -2.0, 0.5, 3.0, -0.25, 0.75, 1.25, -1.5};
    double *y = calloc(n, sizeof *y);
    assert_non_null(y);
    for (size_t b = 0; b < m; b++) {
        u[b] = white(n, 100 + b, 1.0 + 0.1 * (double)b);
        for (size_t i = 0; i < n; i++)
            y[i] += g[b] * u[b][i];
    }
    mrs_welch_options wo;
    mrs_welch_options_default(&wo);
    wo.nperseg = 256; /* many segments: S well conditioned for m = 8 */
    const double *yy[1] = {y};
    mrs_h1_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_h1_from_signals(n, 1.0, (const double *const *)u, m, yy, 1, &wo, NULL,
                                         &r, &e),
                     MRS_OK);
    assert_int_equal(r->n_invalid, 0);
    double worst = 0.0, worst_c = 0.0;
    for (size_t k = 0; k < r->nf; k++) {
        for (size_t b = 0; b < m; b++)
            worst = fmax(worst, cabs(r->H[b * r->nf + k] - g[b]));
        worst_c = fmax(worst_c, fabs(r->coherence[k] - 1.0));
    }
    print_message("  m = 8: |H - gain| <= %.3g, |coherence - 1| <= %.3g\n", worst, worst_c);
    assert_true(worst < 1e-9);
    assert_true(worst_c < 1e-6);
    mrs_h1_result_free(r);
    /* Fewer segments than inputs: S is singular at every bin. */
    wo.nperseg = 5000; /* 7 segments < 8 inputs */
    wo.noverlap = 2500;
    assert_int_equal(mrs_h1_from_signals(n, 1.0, (const double *const *)u, m, yy, 1, &wo, NULL,
                                         &r, &e),
                     MRS_OK);
    assert_int_equal(r->n_invalid, r->nf);
    assert_true(all_finite(r));
    mrs_h1_result_free(r);
    for (size_t b = 0; b < m; b++)
        free(u[b]);
    free(y);
}

/* ---- coherence versus SNR -------------------------------------------------------- */

static void test_coherence_snr(void **state)
{
    (void)state;
    const size_t n = 1 << 18;
    double *u1 = white(n, 21, 1.0), *u2 = white(n, 22, 1.0);
    double *y = malloc(n * sizeof *y);
    assert_non_null(y);
    const double snrs[2] = {1.0, 4.0};
    for (int s = 0; s < 2; s++) {
        /* Signal part 0.8 u1 − 0.6 u2 has variance 1: noise variance 1/SNR, flat. */
        double *noise = white(n, 30 + (unsigned long)s, sqrt(1.0 / snrs[s]));
        for (size_t i = 0; i < n; i++)
            y[i] = 0.8 * u1[i] - 0.6 * u2[i] + noise[i];
        free(noise);
        mrs_welch_options wo;
        mrs_welch_options_default(&wo);
        wo.nperseg = 256; /* ~2000 segments: estimator bias ~ m/K(1−γ²) is negligible */
        const double *u[2] = {u1, u2}, *yy[1] = {y};
        mrs_h1_result *r = NULL;
        mrs_error e;
        assert_int_equal(mrs_h1_from_signals(n, 200.0, u, 2, yy, 1, &wo, NULL, &r, &e), MRS_OK);
        double expect = snrs[s] / (1.0 + snrs[s]), mean = 0.0, worst = 0.0;
        for (size_t k = 0; k < r->nf; k++) {
            mean += r->coherence[k];
            worst = fmax(worst, fabs(r->coherence[k] - expect));
        }
        mean /= (double)r->nf;
        print_message("  SNR %.0f: mean coherence %.4f (expected %.4f), worst bin off by %.3f\n",
                      snrs[s], mean, expect, worst);
        assert_true(fabs(mean - expect) < 0.02); /* stated tolerance */
        assert_true(worst < 0.1);                /* per bin: > 7 standard deviations */
        mrs_h1_result_free(r);
    }
    free(u1);
    free(u2);
    free(y);
}

/* ---- identical inputs: singular everywhere --------------------------------------- */

static void test_identical_inputs_flagged(void **state)
{
    (void)state;
    const size_t n = 8000;
    double *u1 = white(n, 5, 1.0), *y = malloc(n * sizeof *y);
    assert_non_null(y);
    for (size_t i = 0; i < n; i++)
        y[i] = 2.0 * u1[i] + (i ? u1[i - 1] : 0.0);
    const double *u[2] = {u1, u1}, *yy[1] = {y};
    mrs_h1_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_h1_from_signals(n, 100.0, u, 2, yy, 1, NULL, NULL, &r, &e), MRS_OK);
    assert_int_equal(r->n_invalid, r->nf);
    assert_true(all_finite(r));
    for (size_t k = 0; k < r->nf; k++) {
        assert_int_equal(r->valid[k], 0);
        assert_true(r->cond[k] > 1e12); /* INFINITY when λ_min <= 0 */
        assert_true(r->H[k] == 0.0 && r->H[r->nf + k] == 0.0);
        assert_true(r->coherence[k] == 0.0);
        assert_true(r->psd_out[k] > 0.0 && isfinite(r->psd_in[k]));
    }
    print_message("  identical inputs: %zu of %zu bins flagged\n", r->n_invalid, r->nf);
    mrs_h1_result_free(r);

    /* The threshold is an option: 1 + 1e-9 flags (almost) every bin of
     * independent inputs, whose estimated S is never exactly diagonal. */
    double *u2 = white(n, 6, 1.0);
    const double *uu[2] = {u1, u2};
    mrs_h1_options ho;
    mrs_h1_options_default(&ho);
    assert_true(ho.cond_max == 1e12);
    assert_int_equal(mrs_h1_from_signals(n, 100.0, uu, 2, yy, 1, NULL, &ho, &r, &e), MRS_OK);
    assert_int_equal(r->n_invalid, 0);
    mrs_h1_result_free(r);
    ho.cond_max = 1.0 + 1e-9;
    assert_int_equal(mrs_h1_from_signals(n, 100.0, uu, 2, yy, 1, NULL, &ho, &r, &e), MRS_OK);
    assert_true(r->n_invalid > r->nf - 3);
    assert_true(all_finite(r));
    mrs_h1_result_free(r);
    free(u1);
    free(u2);
    free(y);
}

/* ---- m = 1 is tfestimate / mscohere (scipy reference) ---------------------------- */

static void test_single_input_matches_scipy(void **state)
{
    (void)state;
    enum { N = 4000, NF = 513 };
    static double x[N], y[N];
    FILE *fp = fopen("tests/fixtures/welch_input.txt", "r");
    assert_non_null(fp);
    char line[512];
    size_t i = 0;
    while (i < N && fgets(line, sizeof line, fp))
        if (line[0] != '#' && sscanf(line, "%lf %lf", &x[i], &y[i]) == 2)
            i++;
    fclose(fp);
    assert_int_equal(i, N);
    static double pxx[NF], rep[NF], imp[NF], cxy[NF];
    fp = fopen("tests/fixtures/welch_ref_matlab.txt", "r");
    assert_non_null(fp);
    size_t k = 0;
    while (k < NF && fgets(line, sizeof line, fp)) {
        long kk;
        double f, pyy;
        if (line[0] != '#' && sscanf(line, "%ld %lf %lf %lf %lf %lf %lf", &kk, &f, &pxx[k], &pyy,
                                     &rep[k], &imp[k], &cxy[k]) == 7)
            k++;
    }
    fclose(fp);
    assert_int_equal(k, NF);

    const double *u[1] = {x}, *yy[1] = {y};
    mrs_h1_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_h1_from_signals(N, 1000.0, u, 1, yy, 1, NULL, NULL, &r, &e), MRS_OK);
    assert_int_equal(r->nf, NF);
    double worst = 0.0;
    for (k = 0; k < NF; k++) {
        double complex h = (rep[k] + I * imp[k]) / pxx[k]; /* scipy csd(x,y)/welch(x) */
        worst = fmax(worst, cabs(r->H[k] - h) / cabs(h));
        worst = fmax(worst, fabs(r->coherence[k] - cxy[k]) / cxy[k]);
        assert_true(fabs(r->cond[k] - 1.0) < 1e-12);
    }
    print_message("  m = 1 vs scipy csd/welch and coherence: worst relative deviation %.3g\n",
                  worst);
    assert_true(worst < 1e-10);
    mrs_h1_result_free(r);
}

/* ---- errors ----------------------------------------------------------------------- */

static void test_bad_input(void **state)
{
    (void)state;
    const size_t n = 1000;
    double *a = white(n, 1, 1.0), *b = white(n, 2, 1.0);
    mrs_error e;
    mrs_welch *w = mrs_welch_create(n, 10.0, 3, NULL, &e);
    assert_non_null(w);
    assert_int_equal(mrs_welch_execute(w, 0, a, &e), MRS_OK);
    assert_int_equal(mrs_welch_execute(w, 1, b, &e), MRS_OK);
    size_t in[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, out = 1, bad = 2, far = 5;
    mrs_h1_result *r = (mrs_h1_result *)&e; /* must be set to NULL on error */
    assert_int_equal(mrs_h1_estimate(w, in, 0, &out, 1, NULL, &r, &e), MRS_EINVAL);
    assert_null(r);
    assert_int_equal(mrs_h1_estimate(w, in, 9, &out, 1, NULL, &r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "m = 9"));
    assert_int_equal(mrs_h1_estimate(w, in, 1, &out, 0, NULL, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_h1_estimate(NULL, in, 1, &out, 1, NULL, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_h1_estimate(w, NULL, 1, &out, 1, NULL, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_h1_estimate(w, in, 1, &out, 1, NULL, NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_h1_estimate(w, &bad, 1, &out, 1, NULL, &r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "input 0"));
    assert_non_null(strstr(e.msg, "channel 2"));
    assert_int_equal(mrs_h1_estimate(w, in, 1, &far, 1, NULL, &r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "output 0"));
    mrs_h1_options ho = {0.5};
    assert_int_equal(mrs_h1_estimate(w, in, 1, &out, 1, &ho, &r, &e), MRS_EINVAL);
    ho.cond_max = NAN;
    assert_int_equal(mrs_h1_estimate(w, in, 1, &out, 1, &ho, &r, NULL), MRS_EINVAL);
    assert_null(r);
    assert_int_equal(mrs_h1_estimate(w, in, 1, &out, 1, NULL, &r, &e), MRS_OK);
    mrs_h1_result_free(r);
    mrs_welch_destroy(w);

    /* Convenience path: NaN in input 1 sample 17, short record, NULLs. */
    b[17] = NAN;
    const double *u[2] = {a, b}, *y[1] = {a};
    assert_int_equal(mrs_h1_from_signals(n, 10.0, u, 2, y, 1, NULL, NULL, &r, &e),
                     MRS_ENUMERIC);
    assert_null(r);
    assert_non_null(strstr(e.msg, "input 1"));
    assert_non_null(strstr(e.msg, "sample 17"));
    assert_int_equal(mrs_h1_from_signals(n, 10.0, u, 2, y, 1, NULL, NULL, &r, NULL),
                     MRS_ENUMERIC);
    const double *yb[1] = {b};
    assert_int_equal(mrs_h1_from_signals(n, 10.0, u, 1, yb, 1, NULL, NULL, &r, &e),
                     MRS_ENUMERIC);
    assert_non_null(strstr(e.msg, "output 0"));
    assert_int_equal(mrs_h1_from_signals(8, 10.0, u, 1, y, 1, NULL, NULL, &r, &e), MRS_ESHORT);
    assert_int_equal(mrs_h1_from_signals(8, 10.0, u, 1, y, 1, NULL, NULL, &r, NULL), MRS_ESHORT);
    assert_int_equal(mrs_h1_from_signals(n, 10.0, NULL, 1, y, 1, NULL, NULL, &r, &e),
                     MRS_EINVAL);
    assert_int_equal(mrs_h1_from_signals(n, 10.0, u, 0, y, 1, NULL, NULL, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_h1_from_signals(n, 10.0, u, 1, y, 0, NULL, NULL, &r, &e), MRS_EINVAL);
    mrs_h1_result_free(NULL);
    free(a);
    free(b);
}

/* ---- allocation failures ------------------------------------------------------------ */

static void test_allocation_failures(void **state)
{
    (void)state;
    const size_t n = 3000;
    double *a = white(n, 1, 1.0), *b = white(n, 2, 1.0), *c = white(n, 3, 1.0);
    const double *u[2] = {a, b}, *y[2] = {c, a};
    long succeeded_at = -1;
    for (long k = 0; k < 200; k++) {
        fail_alloc_begin(k, FAIL_FROM);
        mrs_h1_result *r = NULL;
        mrs_error e;
        mrs_status st = mrs_h1_from_signals(n, 50.0, u, 2, y, 2, NULL, NULL, &r, &e);
        fail_alloc_end();
        if (st == MRS_OK) {
            assert_non_null(r);
            mrs_h1_result_free(r);
            succeeded_at = k;
            break;
        }
        assert_int_equal(st, MRS_ENOMEM); /* no crash, no leak (ASan/LSan) */
        assert_null(r);
    }
    print_message("  h1: first success after %ld failing allocation points\n", succeeded_at);
    assert_true(succeeded_at >= 15); /* welch buffers + index array + 8 result arrays */
    free(a);
    free(b);
    free(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_two_input_iir_with_delay),
        cmocka_unit_test(test_two_input_matlab_defaults),
        cmocka_unit_test(test_eight_inputs),
        cmocka_unit_test(test_coherence_snr),
        cmocka_unit_test(test_identical_inputs_flagged),
        cmocka_unit_test(test_single_input_matches_scipy),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
