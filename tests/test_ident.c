/* The identification pipeline (SPEC §5) end to end on synthetic recordings
 * with known answers, and on the real F-16 ground-vibration data. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <complex.h>
#include <fftw3.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "ident/ident_bins.h"


#define PI 3.14159265358979323846
/* Gain of the band-limited output noise of test_low_coherence_bins_ignored. */
#define NOISE_GAIN 0.2

/* A biquad b/a applied causally (direct form I), and its response. */
typedef struct biquad {
    double b[3], a[3];
} biquad;

static void biquad_filter(const biquad *q, const double *x, double *y, size_t n)
{
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (size_t i = 0; i < n; i++) {
        double v = q->b[0] * x[i] + q->b[1] * x1 + q->b[2] * x2 - q->a[1] * y1 - q->a[2] * y2;
        x2 = x1;
        x1 = x[i];
        y2 = y1;
        y1 = v;
        y[i] = v;
    }
}

static double complex biquad_response(const biquad *q, double f, double fs)
{
    double complex z1 = cexp(-I * 2.0 * PI * f / fs), z2 = z1 * z1;
    return (q->b[0] + q->b[1] * z1 + q->b[2] * z2) / (1.0 + q->a[1] * z1 + q->a[2] * z2);
}

/* Resonator at f0 with pole radius r, unit gain scale g. */
static biquad resonator(double f0, double r, double g, double fs)
{
    biquad q;
    double w = 2.0 * PI * f0 / fs;
    q.a[0] = 1.0;
    q.a[1] = -2.0 * r * cos(w);
    q.a[2] = r * r;
    /* Low-pass resonator: static gain g, peak near f0. */
    q.b[0] = g * (1.0 + q.a[1] + q.a[2]);
    q.b[1] = 0.0;
    q.b[2] = 0.0;
    return q;
}

static void lowpass_noise(gsl_rng *rng, double *x, size_t n, double sd)
{
    /* White noise smoothed by a one-pole low-pass: wide-band, not white. */
    double s = 0;
    for (size_t i = 0; i < n; i++) {
        s = 0.995 * s + gsl_ran_gaussian(rng, sd);
        x[i] = s;
    }
}

typedef struct synth {
    mrs_recording *rec;
    biquad h[2];
    size_t delay; /* samples of pure delay on path 2 */
    double fs;
} synth;

/* Two damper-like inputs measured as F_sa = -k_sa z_sa + F_mr with the same
 * road harmonics in both (correlated), output a_sf = h1*F_mr_fr + h2*F_mr_fl
 * (delayed) + harmonics. */
static void make_synth(synth *S, double fs, double seconds, double f0, int with_truth)
{
    mrs_error e;
    size_t n = (size_t)(fs * seconds);
    S->fs = fs;
    S->h[0] = resonator(2.0, 0.99962, 0.005, fs); /* zeta ~ 0.3 */
    S->h[1] = resonator(6.0, 0.99906, 0.004, fs); /* zeta ~ 0.25 */
    S->delay = (size_t)(0.004 * fs); /* 4 ms */
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 7);
    double *u1 = malloc(n * sizeof *u1), *u2 = malloc(n * sizeof *u2);
    double *y1 = malloc(n * sizeof *y1), *y2 = malloc(n * sizeof *y2);
    lowpass_noise(rng, u1, n, 15.0);
    lowpass_noise(rng, u2, n, 15.0);
    biquad_filter(&S->h[0], u1, y1, n);
    biquad_filter(&S->h[1], u2, y2, n);
    S->rec = mrs_recording_create(fs, n, &e);
    assert_non_null(S->rec);
    double *fsa_r, *fsa_l, *zr, *zl, *a, *fr, *fl, *mr, *ml;
    const double k = 22208.0; /* default k_sa front */
    assert_int_equal(mrs_recording_add_channel(S->rec, "F_sa_fr", "N", NULL, &fsa_r, &e), 0);
    assert_int_equal(mrs_recording_add_channel(S->rec, "F_sa_fl", "N", NULL, &fsa_l, &e), 0);
    assert_int_equal(mrs_recording_add_channel(S->rec, "z_sa_fr", "m", NULL, &zr, &e), 0);
    assert_int_equal(mrs_recording_add_channel(S->rec, "z_sa_fl", "m", NULL, &zl, &e), 0);
    assert_int_equal(mrs_recording_add_channel(S->rec, "a_sf", "m/s^2", NULL, &a, &e), 0);
    assert_int_equal(mrs_recording_add_channel(S->rec, "f_exc_r", "Hz", NULL, &fr, &e), 0);
    assert_int_equal(mrs_recording_add_channel(S->rec, "f_exc_l", "Hz", NULL, &fl, &e), 0);
    if (with_truth) {
        assert_int_equal(mrs_recording_add_channel(S->rec, "F_mr_fr", "N", NULL, &mr, &e), 0);
        assert_int_equal(mrs_recording_add_channel(S->rec, "F_mr_fl", "N", NULL, &ml, &e), 0);
    }
    for (size_t i = 0; i < n; i++) {
        double t = (double)i / fs;
        /* Road harmonics common to all signals (k = 1, 3, 5). */
        double road = 300.0 * sin(2 * PI * f0 * t) + 60.0 * sin(2 * PI * 3 * f0 * t + 0.3) +
                      20.0 * sin(2 * PI * 5 * f0 * t + 1.0);
        double F1 = u1[i] + road, F2 = u2[i] + 0.8 * road;
        double z1 = 0.01 * sin(2 * PI * f0 * t) - 0.07, z2 = 0.008 * sin(2 * PI * f0 * t + 0.2) - 0.07;
        fsa_r[i] = -k * z1 + F1;
        fsa_l[i] = -k * z2 + F2;
        zr[i] = z1;
        zl[i] = z2;
        double y2d = i >= S->delay ? y2[i - S->delay] : 0.0;
        a[i] = y1[i] + y2d + 2.0 * sin(2 * PI * f0 * t + 0.5) + 0.3 * sin(2 * PI * 2 * f0 * t);
        fr[i] = fl[i] = f0;
        if (with_truth) {
            mr[i] = F1;
            ml[i] = F2;
        }
    }
    /* The road parts of the inputs are not through h: the harmonics make the
     * inputs correlated, which the pipeline must undo before H1. Their
     * contribution to the output is a separate harmonic term here. */
    free(u1);
    free(u2);
    free(y1);
    free(y2);
    gsl_rng_free(rng);
}

/* ---- two known paths from correlated inputs ------------------------------------ */

/* The shared fixture: 60 s at 10 kHz (decimation 10 kHz -> 1 kHz is
 * exercised), spring-compensated inputs with common road harmonics, the
 * simulator-style truth channels, identified once. */
typedef struct two_paths {
    synth S;
    mrs_ident_result *r;
} two_paths;

static int setup_two_paths(void **state)
{
    two_paths *T = calloc(1, sizeof *T);
    make_synth(&T->S, 10000.0, 60.0, 11.9, 1);
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.window_length = 48.0;
    /* Symmetric Hann: with MATLAB's Hamming and 8 segments H1 has a few per
     * cent bias from the window's 0.08 end values (see test_mimo_h1); the
     * window option is passed through, which this also checks. */
    s.welch.window = MRS_WINDOW_HANN;
    mrs_error e;
    if (mrs_identify(T->S.rec, NULL, &s, &T->r, &e)) {
        print_error("identify: %s\n", e.msg);
        return -1;
    }
    *state = T;
    return 0;
}

static int teardown_two_paths(void **state)
{
    two_paths *T = *state;
    mrs_ident_result_free(T->r);
    mrs_recording_destroy(T->S.rec);
    free(T);
    return 0;
}

static void test_decimation_applied(void **state)
{
    const mrs_ident_result *r = ((two_paths *)*state)->r;
    assert_int_equal(r->q, 10);
    assert_true(fabs(r->fs - 1000.0) < 1e-9);
}

#define SAME_ARRAY(a, b, count)                                                                  \
    do {                                                                                         \
        if (memcmp((a), (b), (count) * sizeof *(a)) != 0)                                        \
            fail_msg("%s differs between the threaded and the serial run", #a);                  \
    } while (0)

/* The stages that run on two threads (filter beside the FFT plans and the
 * compensation check, correlations beside the spectra, the H1 bins in two
 * halves) give the serial run's result to the bit. */
static void test_threads_equal_serial(void **state)
{
    const two_paths *T = *state;
    const mrs_ident_result *a = T->r;
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.window_length = 48.0;
    s.welch.window = MRS_WINDOW_HANN; /* as setup_two_paths */
    mrs_ident_result *b = NULL;
    mrs_error e;
    mrs_set_single_thread(1);
    mrs_status st = mrs_identify(T->S.rec, NULL, &s, &b, &e);
    mrs_set_single_thread(0);
    assert_int_equal(st, MRS_OK);
    const size_t nch = a->m + a->p, nf = a->h1->nf, m = a->m;
    assert_int_equal(b->n, a->n);
    assert_int_equal(b->h1->nf, nf);
    SAME_ARRAY(b->signal, a->signal, nch * a->n);
    SAME_ARRAY(b->psd_before, a->psd_before, nch * nf);
    SAME_ARRAY(b->h1->H, a->h1->H, m * a->p * nf);
    SAME_ARRAY(b->h1->coherence, a->h1->coherence, a->p * nf);
    SAME_ARRAY(b->h1->cond, a->h1->cond, nf);
    SAME_ARRAY(b->h1->valid, a->h1->valid, nf);
    SAME_ARRAY(b->h1->psd_in, a->h1->psd_in, m * nf);
    SAME_ARRAY(b->h1->psd_out, a->h1->psd_out, a->p * nf);
    assert_int_equal(b->h1->n_invalid, a->h1->n_invalid);
    SAME_ARRAY(b->corr_before, a->corr_before, m * m);
    SAME_ARRAY(b->corr_after, a->corr_after, m * m);
    SAME_ARRAY(b->xcorr_before, a->xcorr_before, m * m);
    SAME_ARRAY(b->xcorr_after, a->xcorr_after, m * m);
    SAME_ARRAY(b->xcorr_lag_before, a->xcorr_lag_before, m * m);
    SAME_ARRAY(b->xcorr_lag_after, a->xcorr_lag_after, m * m);
    SAME_ARRAY(b->compensation_error, a->compensation_error, m);
    assert_int_equal(b->n_bands, a->n_bands);
    assert_true(b->f0 == a->f0);
    mrs_ident_result_free(b);
}

/* F_sa + k z_sa equals the true F_mr up to the filter's edge effects. */
static void test_spring_compensation_matches_truth(void **state)
{
    const mrs_ident_result *r = ((two_paths *)*state)->r;
    assert_true(r->compensated[0] && r->compensated[1]);
    assert_true(r->compensation_error[0] < 1e-6);
    assert_true(r->compensation_error[1] < 1e-6);
    /* The units of the channels the inputs came from (F_sa_*). */
    assert_string_equal(r->input_units[0], "N");
    assert_string_equal(r->output_unit, "m/s^2");
}

/* Harmonic removal decorrelates the inputs (road parts are common). */
static void test_harmonic_removal_decorrelates(void **state)
{
    const mrs_ident_result *r = ((two_paths *)*state)->r;
    assert_true(r->corr_before[1] > 0.5);
    print_message("correlation before %.3f after %.3f; max xcorr before %.3f after %.3f\n",
                  r->corr_before[1], r->corr_after[1], r->xcorr_before[1], r->xcorr_after[1]);
    /* What is left after removal is the leakage of the harmonics (11.9 Hz does
     * not complete whole periods in 48 s) and the chance correlation. */
    assert_true(fabs(r->corr_after[1]) < 0.1);
    assert_true(r->xcorr_before[1] > r->xcorr_after[1]);
    assert_true(r->xcorr_after[1] < 0.15);
}

/* The pipeline recovers two known paths (4 % of the larger |H|, 3° on 95 %
 * of the bins; a swapped path, a flipped phase or a missed harmonic is off
 * by far more) from correlated inputs once the harmonics are removed. */
static void test_paths_match_analytic(void **state)
{
    const two_paths *T = *state;
    const synth *S = &T->S;
    const mrs_ident_result *r = T->r;
    /* |H| and phase against the analytic responses at 1..25 Hz, off the bands;
     * the anti-alias filter cancels (applied to input and output alike). The
     * paths act on the 10 kHz signals, so evaluate them at 10 kHz. */
    size_t checked = 0, bad = 0;
    double worst_mag = 0, worst_ph = 0;
    const mrs_h1_result *h = r->h1;
    for (size_t k = 0; k < h->nf; k++) {
        double f = h->f[k];
        if (f < 1.0 || f > 25.0 || mrs_ident_bin_removed(r, k) || h->coherence[k] < 0.99)
            continue;
        double complex H1 = biquad_response(&S->h[0], f, S->fs);
        double complex H2 = biquad_response(&S->h[1], f, S->fs) *
                            cexp(-I * 2 * PI * f * (double)S->delay / S->fs);
        double complex e1 = h->H[0 * h->nf + k], e2 = h->H[1 * h->nf + k];
        /* Each path's error relative to the larger path: where one path
         * dominates the output, the other is estimated with a few per cent
         * random error from 8 Welch segments, as expected of H1. */
        double big = fmax(cabs(H1), cabs(H2));
        double dm1 = cabs(e1 - H1) / big, dm2 = cabs(e2 - H2) / big;
        double dp = cabs(H1) >= cabs(H2) ? fabs(carg(e1 / H1)) : fabs(carg(e2 / H2));
        dp *= 180 / PI;
        worst_mag = fmax(worst_mag, fmax(dm1, dm2));
        worst_ph = fmax(worst_ph, dp);
        if (dm1 > 0.04 || dm2 > 0.04 || dp > 3.0) {
            bad++;
            print_message("  f %.3f: err %.3g %% %.3g %%, phase of the larger %.3g deg, coh %.5f\n",
                          f, 100 * dm1, 100 * dm2, dp, h->coherence[k]);
        }
        checked++;
    }
    print_message("two paths: %zu bins checked, worst |H| error %.3g %%, phase %.3g deg\n",
                  checked, 100 * worst_mag, worst_ph);
    assert_true(checked > 200);
    assert_true(bad <= checked / 20); /* 95 % of the bins within 4 % / 3 degrees */
}

/* The 4 ms delay: the phase of H2/H2_without_delay falls as -2 pi f tau. */
static void test_delay_lagging_phase(void **state)
{
    const two_paths *T = *state;
    const mrs_ident_result *r = T->r;
    const mrs_h1_result *h = r->h1;
    size_t k5 = mrs_ident_bin(r, 5.0), k20 = mrs_ident_bin(r, 20.0);
    double complex q5 = h->H[h->nf + k5] / biquad_response(&T->S.h[1], h->f[k5], T->S.fs);
    double complex q20 = h->H[h->nf + k20] / biquad_response(&T->S.h[1], h->f[k20], T->S.fs);
    double slope = (carg(q20) - carg(q5)) / (2 * PI * (h->f[k20] - h->f[k5]));
    assert_true(fabs(slope + 0.004) < 2e-4);
}

/* Removed bands: DC then k f0 up to the Nyquist frequency of 1 kHz. */
static void test_removed_bands(void **state)
{
    const mrs_ident_result *r = ((two_paths *)*state)->r;
    assert_true(r->n_bands > 40);
    assert_int_equal(r->bands[0].k, 0);
    assert_true(fabs(r->bands[1].f_center - 11.9) < 1e-12);
}

/* The resonance of path 2 near 6 Hz is found as a peak (stage 8), at a bin
 * that is valid, off the removed bands and inside the band, with the peaks
 * in increasing frequency. */
static void test_resonance_found(void **state)
{
    const mrs_ident_result *r = ((two_paths *)*state)->r;
    int found = 0;
    for (size_t j = 0; j < r->n_peaks[1]; j++) {
        const mrs_ident_extremum *e = &r->peaks[1][j];
        if (fabs(e->f - 6.0) < 0.5)
            found = 1;
        size_t k = mrs_ident_bin(r, e->f);
        assert_true(r->h1->f[k] == e->f); /* not refined: the bin's frequency */
        assert_true(r->h1->valid[k] && !mrs_ident_bin_removed(r, k));
        unsigned char *use = malloc(r->h1->nf);
        mrs_ident_settings s;
        mrs_ident_settings_default(&s);
        assert_int_equal(mrs_ident_path_bins(r, &s, 1, use, NULL), MRS_OK);
        assert_true(use[k]); /* the rule of stage 8 (ident_bins.h) */
        free(use);
        assert_true(e->f >= 1.0 && e->f <= 25.0 && e->prominence_db >= 3.0);
        assert_true(e->abs_h == cabs(r->h1->H[r->h1->nf + k]));
        if (j)
            assert_true(e->f > r->peaks[1][j - 1].f);
    }
    assert_true(found);
}

/* ---- f0 from the exciter channels and from the spectrum ------------------------- */

static int setup_f0(void **state)
{
    synth *S = malloc(sizeof *S);
    make_synth(S, 1000.0, 50.0, 11.937, 0);
    *state = S;
    return 0;
}

static mrs_ident_result *identify_f0(const synth *S, mrs_f0_source src)
{
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.window_length = 40.0;
    s.f0_source = src;
    mrs_ident_result *r = NULL;
    mrs_error e;
    if (mrs_identify(S->rec, NULL, &s, &r, &e))
        fail_msg("identify: %s", e.msg);
    return r;
}

static void test_f0_from_exciters(void **state)
{
    mrs_ident_result *r = identify_f0(*state, MRS_F0_EXCITER);
    assert_true(fabs(r->f0 - 11.937) < 1e-9);
    assert_int_equal(r->q, 1);
    mrs_ident_result_free(r);
}

static void test_f0_from_spectrum(void **state)
{
    mrs_ident_result *r = identify_f0(*state, MRS_F0_SPECTRUM);
    assert_true(fabs(r->f0 - 11.937) < 0.01);
    mrs_ident_result_free(r);
}

static void test_f0_none(void **state)
{
    mrs_ident_result *r = identify_f0(*state, MRS_F0_NONE);
    assert_true(isnan(r->f0));
    assert_int_equal(r->n_bands, 0);
    mrs_ident_result_free(r);
}

/* ---- refused recordings and settings ---------------------------------------- */

/* A 20 s synthetic recording at 1 kHz named "lab.csv" in messages. */
static int setup_short(void **state)
{
    synth *S = malloc(sizeof *S);
    make_synth(S, 1000.0, 20.0, 11.9, 0);
    mrs_recording_set_source(S->rec, "lab.csv", NULL);
    *state = S;
    return 0;
}

static int teardown_short(void **state)
{
    synth *S = *state;
    mrs_recording_destroy(S->rec);
    free(S);
    return 0;
}

/* Settings that fit the 20 s recording. */
static void short_settings(mrs_ident_settings *s)
{
    mrs_ident_settings_default(s);
    s->window_length = 10.0;
}

static void test_window_longer_than_record(void **state)
{
    synth *S = *state;
    mrs_ident_settings s;
    mrs_ident_settings_default(&s); /* 48 s */
    mrs_ident_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, &e), MRS_ESHORT);
    assert_non_null(strstr(e.msg, "lab.csv"));
    assert_null(r);
}

static void test_window_start_past_end(void **state)
{
    synth *S = *state;
    mrs_ident_settings s;
    short_settings(&s);
    s.window_start = 15.0;
    mrs_ident_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, &e), MRS_ESHORT);
    assert_null(r);
}

static void test_missing_channels(void **state)
{
    synth *S = *state;
    mrs_ident_settings s;
    short_settings(&s);
    mrs_ident_result *r = NULL;
    mrs_error e;
    s.output = "a_missing";
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "'a_missing'"));
    s.output = "a_sf";
    /* F_mr_rr can be neither read nor compensated: the message names what
     * compensation would need. */
    s.inputs[1] = "F_mr_rr";
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "F_sa_rr"));
    assert_null(r);
}

static void test_same_input_twice(void **state)
{
    synth *S = *state;
    mrs_ident_settings s;
    short_settings(&s);
    s.inputs[1] = "F_mr_fr";
    mrs_ident_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "twice"));
    assert_null(r);
}

static void test_welch_segment_longer_than_window(void **state)
{
    synth *S = *state;
    mrs_ident_settings s;
    short_settings(&s);
    s.welch.nperseg = 20000;
    mrs_ident_result *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, &e), MRS_ESHORT);
    assert_null(r);
}

/* NaN in a channel: named with its time. */
static void test_nonfinite_sample(void **state)
{
    synth *S = *state;
    mrs_ident_settings s;
    short_settings(&s);
    mrs_ident_result *r = NULL;
    mrs_error e;
    double *a = mrs_recording_channel_data(S->rec, (size_t)mrs_recording_find(S->rec, "a_sf"));
    a[5000] = NAN;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "'a_sf'"));
    assert_non_null(strstr(e.msg, "t = 5 s"));
    a[5000] = 0.0;
    assert_null(r);
}

/* Run with inputs @p in0, @p in1 (2 inputs) or @p in0 alone (in1 NULL);
 * expect MRS_ESINGULAR, no result, and a message naming @p named. */
static void expect_singular(const mrs_recording *rec, const char *in0, const char *in1,
                            mrs_f0_source f0, const char *named)
{
    mrs_ident_settings s;
    short_settings(&s);
    s.inputs[0] = in0;
    s.inputs[1] = in1;
    s.n_inputs = in1 ? 2 : 1;
    s.f0_source = f0;
    mrs_ident_result *r = (mrs_ident_result *)(uintptr_t)1;
    mrs_error e;
    assert_int_equal(mrs_identify(rec, NULL, &s, &r, &e), MRS_ESINGULAR);
    assert_null(r);
    print_message("  %s%s%s: %s\n", in0, in1 ? ", " : "", in1 ? in1 : "", e.msg);
    assert_non_null(strstr(e.msg, named));
    assert_non_null(strstr(e.msg, "lab.csv"));
    /* The same status without an error record. */
    r = (mrs_ident_result *)(uintptr_t)1;
    assert_int_equal(mrs_identify(rec, NULL, &s, &r, NULL), MRS_ESINGULAR);
    assert_null(r);
}

/* Identical inputs (a copy under another name): the input spectral matrix
 * is singular at every bin (test_mimo_h1 checks the per-bin flags); the
 * pipeline refuses the recording, naming both inputs, with or without the
 * harmonic removal. */
static void test_identical_inputs_refused(void **state)
{
    synth *S = *state;
    const double *fr = mrs_recording_get(S->rec, "F_sa_fr");
    mrs_error e;
    if (mrs_recording_find(S->rec, "copy") < 0)
        assert_int_equal(mrs_recording_add_channel(S->rec, "copy", "N", fr, NULL, &e), 0);
    expect_singular(S->rec, "F_sa_fr", "copy", MRS_F0_NONE, "'F_sa_fr', 'copy'");
    expect_singular(S->rec, "F_sa_fr", "copy", MRS_F0_FIXED, "'F_sa_fr', 'copy'");
}

static void test_proportional_inputs_refused(void **state)
{
    synth *S = *state;
    const double *fr = mrs_recording_get(S->rec, "F_sa_fr");
    size_t n = mrs_recording_length(S->rec);
    double *d = NULL;
    mrs_error e;
    if (mrs_recording_find(S->rec, "scaled") < 0) {
        assert_int_equal(mrs_recording_add_channel(S->rec, "scaled", "N", NULL, &d, &e), 0);
        for (size_t i = 0; i < n; i++)
            d[i] = -2.5 * fr[i];
    }
    expect_singular(S->rec, "scaled", "F_sa_fr", MRS_F0_FIXED, "'scaled', 'F_sa_fr'");
}

/* A constant channel (a dead sensor): named, whether it is the first or
 * the second input, and as the only input. */
static void test_constant_input_refused(void **state)
{
    synth *S = *state;
    double *d = NULL;
    mrs_error e;
    if (mrs_recording_find(S->rec, "dead") < 0) {
        assert_int_equal(mrs_recording_add_channel(S->rec, "dead", "N", NULL, &d, &e), 0);
        for (size_t i = 0; i < mrs_recording_length(S->rec); i++)
            d[i] = 812.5;
    }
    expect_singular(S->rec, "F_sa_fr", "dead", MRS_F0_FIXED, "input 'dead' is constant");
    expect_singular(S->rec, "dead", "F_sa_fr", MRS_F0_NONE, "input 'dead' is constant");
    expect_singular(S->rec, "dead", NULL, MRS_F0_FIXED, "input 'dead' is constant");
}

/* Statuses do not depend on the error record (status.h). */
static void test_status_without_error_record(void **state)
{
    synth *S = *state;
    mrs_ident_settings s;
    short_settings(&s);
    mrs_ident_result *r = NULL;
    assert_int_equal(mrs_identify(NULL, NULL, &s, &r, NULL), MRS_EINVAL);
    assert_int_equal(mrs_identify(S->rec, NULL, &s, NULL, NULL), MRS_EINVAL);
    s.output = "a_missing";
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, NULL), MRS_ENOTFOUND);
    assert_null(r);
    s.output = "a_sf";
    s.aa_order = 0;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, NULL), MRS_EINVAL);
    s.aa_order = 8;
    s.welch.nperseg = 20000;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, NULL), MRS_ESHORT);
    s.welch.nperseg = 0;
    assert_int_equal(mrs_identify(S->rec, NULL, &s, &r, NULL), MRS_OK);
    assert_non_null(r);
    mrs_ident_result_free(r);
    /* NULL settings: the defaults (a 48 s window here: too long). */
    r = NULL;
    assert_int_equal(mrs_identify(S->rec, NULL, NULL, &r, NULL), MRS_ESHORT);
    assert_null(r);
}

/* One bad field at a time: MRS_EINVAL and a message that starts with the
 * field's name; the defaults pass. */
static void test_settings_validate(void **state)
{
    (void)state;
    mrs_ident_settings s;
    mrs_error e;
    mrs_ident_settings_default(&s);
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_OK);
    assert_int_equal(mrs_ident_settings_validate(NULL, &e), MRS_EINVAL);
    /* Each mutation applied to fresh defaults. */
#define EXPECT_FIELD(field, stmt)                                                                  \
    do {                                                                                           \
        mrs_ident_settings_default(&s);                                                            \
        stmt;                                                                                      \
        assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_EINVAL);                         \
        if (strncmp(e.msg, field, strlen(field)) != 0)                                             \
            fail_msg("%s: message '%s' does not start with the field", field, e.msg);              \
        assert_int_equal(mrs_ident_settings_validate(&s, NULL), MRS_EINVAL);                       \
    } while (0)
    EXPECT_FIELD("n_inputs", s.n_inputs = 0);
    EXPECT_FIELD("n_inputs", s.n_inputs = MRS_IDENT_MAX_INPUTS + 1);
    EXPECT_FIELD("inputs[1]", s.inputs[1] = "");
    EXPECT_FIELD("inputs[1]", s.inputs[1] = NULL);
    EXPECT_FIELD("inputs[1]", s.inputs[1] = "F_mr_fr");
    EXPECT_FIELD("output", s.output = NULL);
    EXPECT_FIELD("fs_target", s.fs_target = 0.0);
    EXPECT_FIELD("fs_target", s.fs_target = INFINITY);
    EXPECT_FIELD("aa_cutoff", s.aa_cutoff = -1.0);
    EXPECT_FIELD("aa_order", s.aa_order = 0);
    EXPECT_FIELD("aa_order", s.aa_order = MRS_BUTTER_MAX_ORDER + 1);
    EXPECT_FIELD("window_start", s.window_start = NAN);
    EXPECT_FIELD("window_length", s.window_length = -1.0);
    EXPECT_FIELD("f0_source", s.f0_source = (mrs_f0_source)7);
    EXPECT_FIELD("f0", s.f0 = 0.0);
    EXPECT_FIELD("band_halfwidth", s.band_halfwidth = -0.1);
    EXPECT_FIELD("maxlag", s.maxlag = NAN);
    EXPECT_FIELD("welch.window", s.welch.window = (mrs_window_type)9);
    EXPECT_FIELD("welch.user_window", s.welch.window = MRS_WINDOW_USER);
    EXPECT_FIELD("welch.sides", s.welch.sides = (mrs_welch_sides)5);
    EXPECT_FIELD("welch.scaling", s.welch.scaling = (mrs_welch_scaling)5);
    EXPECT_FIELD("welch.nperseg", s.welch.nperseg = 1);
    EXPECT_FIELD("welch.noverlap", (s.welch.nperseg = 100, s.welch.noverlap = 100));
    EXPECT_FIELD("welch.nfft", (s.welch.nperseg = 100, s.welch.nfft = 64));
    EXPECT_FIELD("h1.cond_max", s.h1.cond_max = 0.5);
    EXPECT_FIELD("band_lo", s.band_hi = s.band_lo);
    EXPECT_FIELD("band_lo", s.band_lo = -1.0);
    EXPECT_FIELD("peak_prominence_db", s.peak_prominence_db = NAN);
#undef EXPECT_FIELD
    /* Not errors: an automatic window start, the whole record, f0 unused by
     * the other sources, maxlag < 0 (every lag). */
    mrs_ident_settings_default(&s);
    s.window_start = -5.0;
    s.window_length = 0.0;
    s.f0_source = MRS_F0_NONE;
    s.f0 = 0.0;
    s.maxlag = -1.0;
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_OK);
}

/* Real measured data: F-16 ground vibration test, level 1 (nearly linear).
 * H1 (one input, Welch defaults) from Force to each acceleration against the
 * exact period-averaged DFT ratio at the excited lines in 2-15 Hz. */
static void check_f16(const char *path, const char *const outs[3], int split)
{
    mrs_recording *rec = NULL;
    mrs_error e;
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.split_matrix = split;
    mrs_status st = mrs_recording_read(path, &io, &rec, &e);
    if (st)
        fail_msg("%s: %s", path, e.msg);
    const double fs = mrs_recording_fs(rec);
    assert_true(fabs(fs - 400.0) < 1e-9);
    const size_t P = 8192, periods = 9;
    assert_true(mrs_recording_length(rec) >= P * periods);
    const double *u;
    assert_int_equal(mrs_recording_require(rec, "Force", &u, &e), MRS_OK);
    /* Period-averaged spectra of periods 2..9 (the first is a transient). */
    double *buf = fftw_alloc_real(P);
    fftw_complex *X = fftw_alloc_complex(P / 2 + 1);
    fftw_plan plan = fftw_plan_dft_r2c_1d((int)P, buf, X, FFTW_ESTIMATE);
    double complex *U = calloc(P / 2 + 1, sizeof *U), *Y = calloc(P / 2 + 1, sizeof *Y);
    for (size_t j = 1; j < periods; j++) {
        memcpy(buf, u + j * P, P * sizeof *buf);
        fftw_execute(plan);
        for (size_t k = 0; k <= P / 2; k++)
            U[k] += X[k] / (double)(periods - 1);
    }
    double umax = 0;
    for (size_t k = 0; k <= P / 2; k++)
        if ((double)k * fs / (double)P >= 2.0 && (double)k * fs / (double)P <= 15.0 && cabs(U[k]) > umax)
            umax = cabs(U[k]);
    for (int o = 0; o < 3; o++) {
        const double *y;
        assert_int_equal(mrs_recording_require(rec, outs[o], &y, &e), MRS_OK);
        memset(Y, 0, (P / 2 + 1) * sizeof *Y);
        for (size_t j = 1; j < periods; j++) {
            memcpy(buf, y + j * P, P * sizeof *buf);
            fftw_execute(plan);
            for (size_t k = 0; k <= P / 2; k++)
                Y[k] += X[k] / (double)(periods - 1);
        }
        mrs_ident_settings s;
        mrs_ident_settings_default(&s);
        s.inputs[0] = "Force";
        s.n_inputs = 1;
        s.output = outs[o];
        s.f0_source = MRS_F0_NONE;
        s.window_start = (double)P / fs;
        s.window_length = (double)(P * (periods - 1)) / fs;
        mrs_ident_result *r = NULL;
        st = mrs_identify(rec, NULL, &s, &r, &e);
        if (st)
            fail_msg("identify %s: %s", outs[o], e.msg);
        /* Welch bins are k fs/nfft; the multisine lines are j fs/P. */
        double *rel = malloc((P / 2 + 1) * sizeof *rel);
        size_t nl = 0;
        for (size_t j = 0; j <= P / 2; j++) {
            double f = (double)j * fs / (double)P;
            if (f < 2.0 || f > 15.0 || cabs(U[j]) < 0.1 * umax)
                continue;
            double kk = f * (double)r->nfft / fs;
            size_t k = (size_t)llround(kk);
            if (fabs(kk - (double)k) > 1e-9)
                continue;
            double complex exact = Y[j] / U[j];
            rel[nl++] = cabs(r->h1->H[k] - exact) / cabs(exact);
        }
        /* median */
        for (size_t a = 1; a < nl; a++)
            for (size_t b = a; b > 0 && rel[b - 1] > rel[b]; b--) {
                double t = rel[b];
                rel[b] = rel[b - 1];
                rel[b - 1] = t;
            }
        assert_true(nl > 100);
        double med = rel[nl / 2];
        print_message("F-16 %s %s: %zu excited lines, median |H1 - DFT ratio|/|ratio| = %.3g %%\n",
                      path, outs[o], nl, 100 * med);
        assert_true(med < 0.02);
        free(rel);
        mrs_ident_result_free(r);
    }
    free(U);
    free(Y);
    fftw_destroy_plan(plan);
    fftw_free(buf);
    fftw_free(X);
    mrs_recording_destroy(rec);
}

static void test_f16_csv(void **state)
{
    (void)state;
    static const char *const outs[3] = {"Acceleration1", "Acceleration2", "Acceleration3"};
    check_f16("../shared/data/f16-gvt/F16Data_FullMSine_Level1.csv", outs, 0);
}

static void test_f16_mat_equals_csv(void **state)
{
    (void)state;
    /* The MAT file holds the accelerations as one 3 x N matrix. */
    static const char *const outs[3] = {"Acceleration_1", "Acceleration_2", "Acceleration_3"};
    check_f16("../shared/data/f16-gvt/F16Data_FullMSine_Level1.mat", outs, 1);
    /* Same H from both files, bin for bin. */
    mrs_recording *a = NULL, *b = NULL;
    mrs_error e;
    assert_int_equal(mrs_recording_read("../shared/data/f16-gvt/F16Data_FullMSine_Level1.csv",
                                        NULL, &a, &e), MRS_OK);
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.split_matrix = 1;
    assert_int_equal(mrs_recording_read("../shared/data/f16-gvt/F16Data_FullMSine_Level1.mat",
                                        &io, &b, &e), MRS_OK);
    assert_int_equal(mrs_recording_rename(b, "Acceleration_2", "Acceleration2", &e), MRS_OK);
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.inputs[0] = "Force";
    s.n_inputs = 1;
    s.output = "Acceleration2";
    s.f0_source = MRS_F0_NONE;
    s.window_length = 0.0;
    mrs_ident_result *ra = NULL, *rb = NULL;
    assert_int_equal(mrs_identify(a, NULL, &s, &ra, &e), MRS_OK);
    assert_int_equal(mrs_identify(b, NULL, &s, &rb, &e), MRS_OK);
    assert_int_equal(ra->h1->nf, rb->h1->nf);
    double worst = 0;
    for (size_t k = 0; k < ra->h1->nf; k++) {
        if (ra->h1->f[k] < 2.0 || ra->h1->f[k] > 15.0) /* the excited band */
            continue;
        double d = cabs(ra->h1->H[k] - rb->h1->H[k]);
        double m = cabs(ra->h1->H[k]);
        if (m > 0)
            worst = fmax(worst, d / m);
    }
    print_message("F-16 CSV vs MAT: worst relative H difference %.3g\n", worst);
    assert_true(worst < 1e-3); /* the CSV prints 5 significant digits */
    mrs_ident_result_free(ra);
    mrs_ident_result_free(rb);
    mrs_recording_destroy(a);
    mrs_recording_destroy(b);
}

/* ---- refused outputs and values that overflow the spectra ------------------- */

/* Run the short settings with @p adjust applied; expect @p code, no result,
 * the source and every string of @p named (NULL-terminated) in the message;
 * the same status without an error record. */
static void expect_refused(const mrs_recording *rec, const mrs_ident_settings *s,
                           mrs_status code, const char *const *named)
{
    mrs_ident_result *r = (mrs_ident_result *)(uintptr_t)1;
    mrs_error e;
    mrs_status st = mrs_identify(rec, NULL, s, &r, &e);
    if (st != code)
        fail_msg("status %d, not %d: %s", (int)st, (int)code, st ? e.msg : "(no error)");
    assert_null(r);
    print_message("  %s\n", e.msg);
    for (size_t i = 0; named[i]; i++)
        if (!strstr(e.msg, named[i]))
            fail_msg("message '%s' does not say '%s'", e.msg, named[i]);
    r = (mrs_ident_result *)(uintptr_t)1;
    assert_int_equal(mrs_identify(rec, NULL, s, &r, NULL), code);
    assert_null(r);
}

/* A constant output (a dead sensor, all zero or a stuck 1) identified H = 0
 * and coherence 0 with every bin valid: refused now, naming the output and
 * the window, with and without harmonic removal and decimation (q = 4: the
 * filtered constant deviates by rounding only), alone or as one of two
 * outputs. */
static void test_constant_output_refused(void **state)
{
    (void)state;
    synth own, *S = &own; /* its own: a failure leaves the group's intact */
    make_synth(S, 1000.0, 20.0, 11.9, 0);
    mrs_recording_set_source(S->rec, "lab.csv", NULL);
    mrs_error e;
    double *d0 = NULL, *d1 = NULL;
    if (mrs_recording_find(S->rec, "dead0") < 0) {
        assert_int_equal(mrs_recording_add_channel(S->rec, "dead0", "m/s^2", NULL, &d0, &e), 0);
        assert_int_equal(mrs_recording_add_channel(S->rec, "dead1", "m/s^2", NULL, &d1, &e), 0);
        for (size_t i = 0; i < mrs_recording_length(S->rec); i++) {
            d0[i] = 0.0;
            d1[i] = 1.0;
        }
    }
    static const char *const zero[] = {"lab.csv", "output 'dead0' is constant",
                                       "window 0..10 s", NULL};
    static const char *const one[] = {"lab.csv", "output 'dead1' is constant", NULL};
    mrs_ident_settings s;
    short_settings(&s);
    s.output = "dead0";
    expect_refused(S->rec, &s, MRS_ESINGULAR, zero);
    s.f0_source = MRS_F0_NONE;
    expect_refused(S->rec, &s, MRS_ESINGULAR, zero);
    s.output = "dead1";
    expect_refused(S->rec, &s, MRS_ESINGULAR, one);
    s.f0_source = MRS_F0_FIXED;
    s.fs_target = 250.0; /* q = 4 through the 100 Hz anti-alias filter */
    expect_refused(S->rec, &s, MRS_ESINGULAR, one);
    short_settings(&s);
    s.outputs[0] = "a_sf";
    s.outputs[1] = "dead1";
    s.n_outputs = 2;
    expect_refused(S->rec, &s, MRS_ESINGULAR, one);
    mrs_recording_destroy(S->rec);
}

/* Every spectrum, H, coherence and correlation of @p r is finite. */
static void assert_all_finite(const mrs_ident_result *r)
{
    const mrs_h1_result *h = r->h1;
    const size_t nf = h->nf, m = r->m, p = r->p;
    for (size_t k = 0; k < (m + p) * nf; k++)
        assert_true(isfinite(r->psd_before[k]));
    for (size_t k = 0; k < m * nf; k++)
        assert_true(isfinite(h->psd_in[k]));
    for (size_t k = 0; k < p * nf; k++)
        assert_true(isfinite(h->psd_out[k]) && isfinite(h->coherence[k]));
    for (size_t k = 0; k < m * p * nf; k++)
        assert_true(isfinite(creal(h->H[k])) && isfinite(cimag(h->H[k])));
    for (size_t k = 0; k < m * m; k++)
        assert_true(isfinite(r->corr_before[k]) && isfinite(r->corr_after[k]) &&
                    isfinite(r->xcorr_before[k]) && isfinite(r->xcorr_after[k]));
}

/* One huge but finite sample: 1e200 and 1e160 in the output made the PSD
 * Inf and the coherence NaN (valid = 1, summary "mean": null), 1e100 gave a
 * finite garbage result (|H| 1e96), 1e200 in an input was called
 * "constant". All are refused as an overflow of the spectra, naming the
 * channel, the value and its time (sample 5000 of 1 kHz: t = 5 s; 7000: 7 s),
 * also when the anti-alias filter has spread the outlier (q = 4). Below the
 * bound (1e69) the result stands and holds no NaN or Inf. */
static void test_outlier_refused(void **state)
{
    (void)state;
    synth own, *S = &own;
    make_synth(S, 1000.0, 20.0, 11.9, 0);
    mrs_recording_set_source(S->rec, "lab.csv", NULL);
    double *a = mrs_recording_channel_data(S->rec, (size_t)mrs_recording_find(S->rec, "a_sf"));
    double *fsa =
        mrs_recording_channel_data(S->rec, (size_t)mrs_recording_find(S->rec, "F_sa_fr"));
    const double keep_a = a[5000], keep_f = fsa[7000];
    mrs_ident_settings s;
    short_settings(&s);
    static const char *const out200[] = {"lab.csv", "output 'a_sf' has an outlier of 1e+200",
                                         "t = 5 s", "overflow the spectra", NULL};
    static const char *const out160[] = {"output 'a_sf' has an outlier of 1e+160", "t = 5 s",
                                         "overflow the spectra", NULL};
    static const char *const out100[] = {"output 'a_sf' has an outlier of 1e+100", "t = 5 s",
                                         "overflow the spectra", NULL};
    a[5000] = 1e200;
    expect_refused(S->rec, &s, MRS_ENUMERIC, out200);
    s.f0_source = MRS_F0_NONE;
    expect_refused(S->rec, &s, MRS_ENUMERIC, out200);
    a[5000] = 1e160;
    expect_refused(S->rec, &s, MRS_ENUMERIC, out160);
    a[5000] = -1e100;
    static const char *const neg100[] = {"outlier of -1e+100", "t = 5 s", NULL};
    expect_refused(S->rec, &s, MRS_ENUMERIC, neg100);
    a[5000] = 1e100;
    s.fs_target = 250.0; /* filtered and decimated: the raw sample is named */
    expect_refused(S->rec, &s, MRS_ENUMERIC, out100);
    /* Below the bound: finite, a result. */
    short_settings(&s);
    a[5000] = 1e69;
    mrs_ident_result *r = NULL;
    mrs_error e;
    if (mrs_identify(S->rec, NULL, &s, &r, &e))
        fail_msg("identify with a 1e69 output sample: %s", e.msg);
    assert_all_finite(r);
    mrs_ident_result_free(r);
    a[5000] = keep_a;
    /* In the compensated input F_mr_fr = F_sa_fr + k_sa (z_sa_fr + ...). */
    fsa[7000] = 1e200;
    static const char *const in200[] = {"input 'F_mr_fr' has an outlier of 1e+200", "t = 7 s",
                                        "overflow the spectra", NULL};
    expect_refused(S->rec, &s, MRS_ENUMERIC, in200);
    s.fs_target = 250.0;
    expect_refused(S->rec, &s, MRS_ENUMERIC, in200);
    /* Below the bound the outlier's spectrum dwarfs the other input's: S is
     * ill-conditioned at every bin, and the message says why. */
    short_settings(&s);
    fsa[7000] = 1e69;
    static const char *const in69[] = {"singular or ill-conditioned",
                                       "the PSD of input 'F_mr_fr' reaches",
                                       "an outlier in 'F_mr_fr'", NULL};
    expect_refused(S->rec, &s, MRS_ESINGULAR, in69);
    fsa[7000] = keep_f;
    mrs_recording_destroy(S->rec);
}

/* The guarantee behind the bound: at a rate far below 1 Hz the densities
 * (1/fs) overflow the products of spectra even for values under 1e70; the
 * result is refused, naming the channel, instead of holding Inf or NaN. */
/* A recording of an input u [N] and an output y [@p yunit], @p n samples at
 * @p fs, to be filled (*u, *y). */
static mrs_recording *uy_recording(double fs, size_t n, const char *yunit, double **u, double **y)
{
    mrs_error e;
    mrs_recording *rec = mrs_recording_create(fs, n, &e);
    assert_non_null(rec);
    assert_int_equal(mrs_recording_add_channel(rec, "u", "N", NULL, u, &e), 0);
    assert_int_equal(mrs_recording_add_channel(rec, "y", yunit, NULL, y, &e), 0);
    return rec;
}

static void test_overflow_at_low_rate(void **state)
{
    (void)state;
    const double fs = 1e-30;
    const size_t n = 4000;
    double *u, *y;
    mrs_recording *rec = uy_recording(fs, n, "m", &u, &y);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 11);
    for (size_t i = 0; i < n; i++) {
        u[i] = gsl_ran_gaussian(rng, 1.0);
        y[i] = 0.5 * u[i] + gsl_ran_gaussian(rng, 0.1);
    }
    gsl_rng_free(rng);
    u[1000] = y[1000] = 1e69;
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.inputs[0] = "u";
    s.n_inputs = 1;
    s.output = "y";
    s.f0_source = MRS_F0_NONE;
    s.window_length = 0.0;
    s.band_lo = 0.0;
    s.band_hi = 0.25 * fs;
    static const char *const named[] = {"overflow the spectra", "outlier of 1e+69", NULL};
    expect_refused(rec, &s, MRS_ENUMERIC, named);
    mrs_recording_destroy(rec);
}

/* ---- the analysis rate in messages, and a band above its Nyquist frequency ---- */

/* Two inputs and an output at @p fs, @p n samples of noise (a recording
 * whose time was in ms: fs 1000 times too low). */
static mrs_recording *low_rate_recording(double fs, size_t n)
{
    mrs_error e;
    mrs_recording *rec = mrs_recording_create(fs, n, &e);
    assert_non_null(rec);
    mrs_recording_set_source(rec, "ms.csv", NULL);
    double *u1, *u2, *a;
    assert_int_equal(mrs_recording_add_channel(rec, "F_mr_fr", "N", NULL, &u1, &e), 0);
    assert_int_equal(mrs_recording_add_channel(rec, "F_mr_fl", "N", NULL, &u2, &e), 0);
    assert_int_equal(mrs_recording_add_channel(rec, "a_sf", "m/s^2", NULL, &a, &e), 0);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 5);
    for (size_t i = 0; i < n; i++) {
        u1[i] = gsl_ran_gaussian(rng, 10.0);
        u2[i] = gsl_ran_gaussian(rng, 10.0);
        a[i] = 0.01 * u1[i] - 0.02 * u2[i] + gsl_ran_gaussian(rng, 0.01);
    }
    gsl_rng_free(rng);
    return rec;
}

/* f0 = 11.9 Hz above the Nyquist frequency: the message names the rate it
 * was judged by and where it came from, decimated or not. */
static void test_f0_range_names_rate(void **state)
{
    (void)state;
    mrs_recording *rec = low_rate_recording(10.0, 2000);
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.window_length = 0.0;
    static const char *const plain[] = {"ms.csv", "f0 = 11.9 Hz is outside",
                                        "the recording's sample rate 10 Hz",
                                        "time in seconds", NULL};
    expect_refused(rec, &s, MRS_ERANGE, plain);
    mrs_recording_destroy(rec);
    rec = low_rate_recording(100.0, 4000);
    s.fs_target = 20.0; /* q = 5 */
    s.aa_cutoff = 8.0;
    static const char *const dec[] = {
        "the recording's sample rate 100 Hz (decimated to 20 Hz)", "(0.025, 10] Hz", NULL};
    expect_refused(rec, &s, MRS_ERANGE, dec);
    mrs_recording_destroy(rec);
}

/* The band 1-25 Hz with a 5 Hz Nyquist frequency ran silently: now a
 * warning naming the rate, the peaks below 5 Hz; a band wholly above it is
 * refused by the rate (it was "singular at every frequency" for want of
 * bins). Within the Nyquist frequency no warning. */
static void test_band_above_nyquist(void **state)
{
    (void)state;
    mrs_recording *rec = low_rate_recording(10.0, 2000);
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.window_length = 0.0;
    s.f0_source = MRS_F0_NONE;
    mrs_ident_result *r = NULL;
    mrs_error e;
    if (mrs_identify(rec, NULL, &s, &r, &e))
        fail_msg("identify: %s", e.msg);
    int warned = 0;
    for (size_t i = 0; i < r->n_warnings; i++)
        if (strstr(r->warnings[i], "reaches above the Nyquist frequency 5 Hz of the "
                                   "recording's sample rate 10 Hz") &&
            strstr(r->warnings[i], "cover 1-5 Hz only")) {
            warned = 1;
            print_message("  warning: %s\n", r->warnings[i]);
        }
    assert_true(warned);
    for (size_t j = 0; j < r->m * r->p; j++)
        for (size_t i = 0; i < r->n_peaks[j]; i++)
            assert_true(r->peaks[j][i].f <= 5.0);
    mrs_ident_result_free(r);
    s.band_lo = 6.0;
    static const char *const above[] = {"ms.csv", "band 6-25 Hz lies at or above the Nyquist "
                                        "frequency 5 Hz of the recording's sample rate 10 Hz",
                                        NULL};
    expect_refused(rec, &s, MRS_ERANGE, above);
    s.band_lo = 5.0; /* the Nyquist bin alone: nothing to analyse either */
    static const char *const at[] = {"at or above the Nyquist frequency 5 Hz", NULL};
    expect_refused(rec, &s, MRS_ERANGE, at);
    s.band_lo = 0.5;
    s.band_hi = 4.5;
    r = NULL;
    assert_int_equal(mrs_identify(rec, NULL, &s, &r, &e), MRS_OK);
    for (size_t i = 0; i < r->n_warnings; i++)
        assert_null(strstr(r->warnings[i], "Nyquist"));
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

/* ---- stage 8 ignores bins without a measurement ------------------------------- */

/* Band-pass biquad at f0 with pole radius r: zeros at DC and Nyquist. */
static biquad bandpass(double f0, double r, double fs)
{
    biquad q;
    double w = 2.0 * PI * f0 / fs;
    q.a[0] = 1.0;
    q.a[1] = -2.0 * r * cos(w);
    q.a[2] = r * r;
    q.b[0] = 1.0 - r;
    q.b[1] = 0.0;
    q.b[2] = -(1.0 - r);
    return q;
}

/* Output noise that swamps the path in 14-20 Hz (coherence far below the
 * floor there, near 1 below 10 Hz): |H1| fluctuates by more than 3 dB from
 * bin to bin there, which made peaks and minima of noise. Stage 8 skips the
 * bins under the coherence floor (ident_bins.h) and still finds the 2 Hz
 * resonance. */
static void test_low_coherence_bins_ignored(void **state)
{
    (void)state;
    const double fs = 1000.0;
    const size_t n = 60000;
    mrs_error e;
    double *u, *y;
    mrs_recording *rec = uy_recording(fs, n, "m/s^2", &u, &y);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 21);
    double *v = malloc(n * sizeof *v), *nz = malloc(n * sizeof *nz), *w = malloc(n * sizeof *w);
    for (size_t i = 0; i < n; i++) {
        u[i] = gsl_ran_gaussian(rng, 1.0);
        w[i] = gsl_ran_gaussian(rng, 1.0);
    }
    gsl_rng_free(rng);
    biquad path = resonator(2.0, 0.999, 1.0, fs); /* zeta ~ 0.08 */
    biquad_filter(&path, u, v, n);
    biquad n1 = bandpass(15.5, 0.99, fs), n2 = bandpass(18.5, 0.99, fs);
    biquad_filter(&n1, w, nz, n);
    biquad_filter(&n2, nz, y, n);
    for (size_t i = 0; i < n; i++)
        y[i] = v[i] + NOISE_GAIN * y[i];
    free(v);
    free(nz);
    free(w);
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.inputs[0] = "u";
    s.n_inputs = 1;
    s.output = "y";
    s.f0_source = MRS_F0_NONE;
    s.window_length = 0.0;
    mrs_ident_result *r = NULL;
    if (mrs_identify(rec, NULL, &s, &r, &e))
        fail_msg("identify: %s", e.msg);
    const mrs_h1_result *h = r->h1;
    size_t low = 0;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] >= 1.0 && h->f[k] <= 25.0 && h->coherence[k] < MRS_IDENT_PEAK_MIN_COHERENCE)
            low++;
        if (h->f[k] >= 1.0 && h->f[k] <= 8.0 && !(h->coherence[k] > 0.9))
            fail_msg("coherence %.3g at %.3f Hz", h->coherence[k], h->f[k]);
    }
    print_message("  %zu bins of 1-25 Hz under the coherence floor, %.3g at 17 Hz\n", low,
                  h->coherence[mrs_ident_bin(r, 17.0)]);
    assert_true(low > 50);
    /* noise alone: the estimate's bias with 8 overlapping segments, ~1/8 */
    assert_true(h->coherence[mrs_ident_bin(r, 17.0)] < 0.3);
    int resonance = 0;
    for (size_t i = 0; i < r->n_peaks[0]; i++) {
        const mrs_ident_extremum *x = &r->peaks[0][i];
        size_t k = mrs_ident_bin(r, x->f);
        print_message("  peak %.3f Hz, coherence %.3f\n", x->f, h->coherence[k]);
        assert_true(h->coherence[k] >= MRS_IDENT_PEAK_MIN_COHERENCE);
        if (fabs(x->f - 2.0) < 0.1)
            resonance = 1;
    }
    for (size_t i = 0; i < r->n_minima[0]; i++) {
        size_t k = mrs_ident_bin(r, r->minima[0][i].f);
        print_message("  minimum %.3f Hz, coherence %.3f\n", r->minima[0][i].f, h->coherence[k]);
        assert_true(h->coherence[k] >= MRS_IDENT_PEAK_MIN_COHERENCE);
    }
    assert_true(resonance);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

/* The rule's arguments. */
static void test_path_bins_arguments(void **state)
{
    (void)state;
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    unsigned char use[4];
    mrs_error e;
    assert_int_equal(mrs_ident_path_bins(NULL, &s, 0, use, &e), MRS_EINVAL);
    mrs_h1_result h = {0};
    mrs_ident_result r = {0};
    r.m = 2;
    r.p = 1;
    r.h1 = &h;
    assert_int_equal(mrs_ident_path_bins(&r, NULL, 0, use, &e), MRS_EINVAL);
    assert_int_equal(mrs_ident_path_bins(&r, &s, 0, NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_ident_path_bins(&r, &s, 2, use, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "path 2 out of range (2 paths)"));
}

/* The F-16 multisine excites 2-15 Hz only; outside it the input PSD lies
 * 70-90 dB lower and |H| of noise over leakage peaked highest (16.38 Hz)
 * and crowded modes out of the 16 peaks. Stage 8 and max |H| over the
 * stage's bins keep to the excited band: the dominant mode at 7.32 Hz, the
 * modes near 3.44, 5.20, 6.6 and 9.2 Hz among the peaks (one bin, 0.024 Hz,
 * of the frequencies of the GVT literature at the Welch resolution: within
 * 0.06 Hz). */
static void test_f16_peaks_in_excited_band(void **state)
{
    (void)state;
    mrs_recording *rec = NULL;
    mrs_error e;
    if (mrs_recording_read("../shared/data/f16-gvt/F16Data_FullMSine_Level1.csv", NULL, &rec,
                           &e))
        fail_msg("%s", e.msg);
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.inputs[0] = "Force";
    s.n_inputs = 1;
    s.outputs[0] = "Acceleration1";
    s.outputs[1] = "Acceleration2";
    s.outputs[2] = "Acceleration3";
    s.n_outputs = 3;
    s.f0_source = MRS_F0_NONE;
    s.window_length = 0.0;
    mrs_ident_result *r = NULL;
    if (mrs_identify(rec, NULL, &s, &r, &e))
        fail_msg("identify: %s", e.msg);
    const mrs_h1_result *h = r->h1;
    unsigned char *use = malloc(h->nf);
    static const double modes[] = {3.44, 5.20, 6.6, 7.32, 9.2};
    for (size_t j = 0; j < 3; j++) {
        assert_int_equal(mrs_ident_path_bins(r, &s, j, use, &e), MRS_OK);
        double best = -1.0, fbest = 0.0, old = -1.0, fold = 0.0;
        for (size_t k = 0; k < h->nf; k++) {
            double a = cabs(h->H[j * h->nf + k]);
            if (use[k] && a > best) {
                best = a;
                fbest = h->f[k];
            }
            /* the rule before: valid bins of the band */
            if (h->valid[k] && h->f[k] >= 1.0 && h->f[k] <= 25.0 && a > old) {
                old = a;
                fold = h->f[k];
            }
        }
        print_message("  %s: max |H| %.4g at %.3f Hz (valid bins alone: %.4g at %.3f Hz); "
                      "%zu peaks:",
                      r->output_names[j], best, fbest, old, fold, r->n_peaks[j]);
        for (size_t i = 0; i < r->n_peaks[j]; i++)
            print_message(" %.3f", r->peaks[j][i].f);
        print_message("; %zu minima:", r->n_minima[j]);
        for (size_t i = 0; i < r->n_minima[j]; i++)
            print_message(" %.3f", r->minima[j][i].f);
        print_message("\n");
        assert_true(fabs(fbest - 7.32) < 0.06);
        for (size_t i = 0; i < r->n_peaks[j]; i++)
            assert_true(r->peaks[j][i].f >= 2.0 && r->peaks[j][i].f <= 15.0);
        for (size_t i = 0; i < r->n_minima[j]; i++)
            assert_true(r->minima[j][i].f >= 2.0 && r->minima[j][i].f <= 15.0);
    }
    /* Every mode among the peaks of some path. */
    for (size_t q = 0; q < sizeof modes / sizeof modes[0]; q++) {
        int found = 0;
        for (size_t j = 0; j < 3; j++)
            for (size_t i = 0; i < r->n_peaks[j]; i++)
                if (fabs(r->peaks[j][i].f - modes[q]) < 0.06)
                    found = 1;
        if (!found)
            fail_msg("no peak near %.2f Hz", modes[q]);
    }
    free(use);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

int main(void)
{
    const struct CMUnitTest two_paths_tests[] = {
        cmocka_unit_test(test_decimation_applied),
        cmocka_unit_test(test_threads_equal_serial),
        cmocka_unit_test(test_spring_compensation_matches_truth),
        cmocka_unit_test(test_harmonic_removal_decorrelates),
        cmocka_unit_test(test_paths_match_analytic),
        cmocka_unit_test(test_delay_lagging_phase),
        cmocka_unit_test(test_removed_bands),
        cmocka_unit_test(test_resonance_found),
    };
    const struct CMUnitTest f0_tests[] = {
        cmocka_unit_test(test_f0_from_exciters),
        cmocka_unit_test(test_f0_from_spectrum),
        cmocka_unit_test(test_f0_none),
    };
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_f16_csv),
        cmocka_unit_test(test_f16_mat_equals_csv),
        cmocka_unit_test(test_f16_peaks_in_excited_band),
        cmocka_unit_test(test_overflow_at_low_rate),
        cmocka_unit_test(test_f0_range_names_rate),
        cmocka_unit_test(test_band_above_nyquist),
        cmocka_unit_test(test_low_coherence_bins_ignored),
        cmocka_unit_test(test_path_bins_arguments),
    };
    const struct CMUnitTest refused[] = {
        cmocka_unit_test(test_window_longer_than_record),
        cmocka_unit_test(test_window_start_past_end),
        cmocka_unit_test(test_missing_channels),
        cmocka_unit_test(test_same_input_twice),
        cmocka_unit_test(test_welch_segment_longer_than_window),
        cmocka_unit_test(test_nonfinite_sample),
        cmocka_unit_test(test_identical_inputs_refused),
        cmocka_unit_test(test_proportional_inputs_refused),
        cmocka_unit_test(test_constant_input_refused),
        cmocka_unit_test(test_constant_output_refused),
        cmocka_unit_test(test_outlier_refused),
        cmocka_unit_test(test_status_without_error_record),
        cmocka_unit_test(test_settings_validate),
    };
    int rc = cmocka_run_group_tests_name("two known paths", two_paths_tests, setup_two_paths,
                                         teardown_two_paths);
    rc |= cmocka_run_group_tests_name("f0 sources", f0_tests, setup_f0, teardown_short);
    rc |= cmocka_run_group_tests_name("refused recordings and settings", refused, setup_short,
                                      teardown_short);
    return rc | cmocka_run_group_tests_name("F-16 ground vibration data", tests, NULL, NULL);
}
