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


#define PI 3.14159265358979323846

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
