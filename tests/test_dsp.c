/* Tests of the dsp module: Butterworth SOS design and filtering against scipy
 * references (tests/fixtures/gen_dsp_ref.py) and the analytic magnitude,
 * decimation, FFT harmonic removal, f0 estimation, correlation, the
 * extremum finder, bad input and allocation failure. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
/* cmocka needs the headers above first */
#include <cmocka.h>

#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/dsp.h"
#include "mrsusp/status.h"

#include "dsp/dsp_internal.h"
#include "fail_alloc.h"

/* The recursions as butter.c compiles them for a processor without FMA
 * (libm's fma, exact in software), to compare with what the library runs
 * here (butter_fma.c's compilation where the CPU has AVX2 + FMA). */
#define KERN_FMA(a, b, c) fma((a), (b), (c))
#define KERN_VFMA(a, b, c)                                                                     \
    ((kern_v4d){fma((a)[0], (b)[0], (c)[0]), fma((a)[1], (b)[1], (c)[1]),                     \
                fma((a)[2], (b)[2], (c)[2]), fma((a)[3], (b)[3], (c)[3])})
#include "dsp/butter_kern.h"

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

/* ---- helpers ------------------------------------------------------------ */

/* Deterministic standard normal numbers (xorshift64* + Box-Muller). */
typedef struct {
    uint64_t s;
} rng_t;
static double rng_uniform(rng_t *r)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    uint64_t v = r->s * 2685821657736338717ULL;
    return ((double)(v >> 11) + 0.5) / 9007199254740992.0;
}
static double rng_normal(rng_t *r)
{
    double u1 = rng_uniform(r), u2 = rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * PI * u2);
}

static double *dalloc(size_t n)
{
    double *p = calloc(n ? n : 1, sizeof *p);
    assert_non_null(p);
    return p;
}

static double rms(const double *x, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += x[i] * x[i];
    return sqrt(s / (double)n);
}

/* max |a - b| / rms(b) */
static double err_rel_rms(const double *a, const double *b, size_t n)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        if (fabs(a[i] - b[i]) > m)
            m = fabs(a[i] - b[i]);
    return m / rms(b, n);
}

/* Least-squares amplitude and phase of A sin(2 pi f t + phase) in y[i0..i1). */
static void fit_sine(const double *y, size_t i0, size_t i1, double f, double fs, double *amp,
                     double *phase)
{
    double ss = 0, cc = 0, sc = 0, ys = 0, yc = 0;
    for (size_t i = i0; i < i1; i++) {
        double w = 2.0 * PI * f * (double)i / fs, s = sin(w), c = cos(w);
        ss += s * s;
        cc += c * c;
        sc += s * c;
        ys += y[i] * s;
        yc += y[i] * c;
    }
    double det = ss * cc - sc * sc;
    double a = (ys * cc - yc * sc) / det; /* coefficient of sin */
    double b = (yc * ss - ys * sc) / det; /* coefficient of cos */
    *amp = hypot(a, b);
    *phase = atan2(b, a);
}

static double analytic_mag2(unsigned N, mrs_band_type t, double fc, double f, double fs)
{
    double r = tan(PI * f / fs) / tan(PI * fc / fs);
    if (t == MRS_HIGHPASS)
        r = 1.0 / r;
    return 1.0 / (1.0 + pow(r, 2.0 * N));
}

static FILE *open_fixture(const char *name)
{
    char path[256];
    snprintf(path, sizeof path, "tests/fixtures/%s", name);
    FILE *f = fopen(path, "r");
    if (!f)
        fail_msg("cannot open %s (run the test from the project root)", path);
    return f;
}

/* Next non-comment line into buf; 0 at EOF. */
static int next_line(FILE *f, char *buf, size_t cap)
{
    while (fgets(buf, (int)cap, f))
        if (buf[0] != '#' && buf[0] != '\n')
            return 1;
    return 0;
}

static void read_values(FILE *f, double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        assert_int_equal(fscanf(f, "%lf", &v[i]), 1);
}

/* ---- Butterworth design -------------------------------------------------- */

static void test_butter_sos_vs_scipy(void **state)
{
    (void)state;
    FILE *f = open_fixture("dsp_butter_sos.txt");
    char line[512];
    int ndesign = 0;
    double worst = 0.0;
    while (next_line(f, line, sizeof line)) {
        unsigned N;
        char bt[16];
        double fc, fs;
        size_t nsec;
        assert_int_equal(sscanf(line, "design %u %15s %lf %lf %zu", &N, bt, &fc, &fs, &nsec), 5);
        double ref[6 * 10];
        read_values(f, ref, 6 * nsec);
        mrs_error e;
        mrs_butter *bw =
            mrs_butter_create(N, strcmp(bt, "low") ? MRS_HIGHPASS : MRS_LOWPASS, fc, fs, &e);
        assert_non_null(bw);
        assert_int_equal(mrs_butter_nsections(bw), nsec);
        const double *sos = mrs_butter_sos(bw);
        for (size_t s = 0; s < nsec; s++)
            for (int half = 0; half < 2; half++) {
                /* relative to the largest coefficient of that polynomial, so
                 * that a coefficient that is zero in exact arithmetic
                 * (scipy's 5.6e-17) does not demand an absurd relative match */
                const double *r = ref + 6 * s + 3 * half, *c = sos + 6 * s + 3 * half;
                double scale = fmax(fabs(r[0]), fmax(fabs(r[1]), fabs(r[2])));
                for (int j = 0; j < 3; j++) {
                    double d = fabs(c[j] - r[j]) / scale;
                    if (d > worst)
                        worst = d;
                    if (d > 1e-12)
                        fail_msg("N=%u %s fc=%g fs=%g section %zu coef %d: %.17g vs scipy %.17g", N,
                                 bt, fc, fs, s, 3 * half + j, c[j], r[j]);
                }
            }
        mrs_butter_destroy(bw);
        ndesign++;
    }
    fclose(f);
    assert_int_equal(ndesign, 360);
    print_message("SOS vs scipy: %d designs, worst relative coefficient error %.2e\n", ndesign,
                  worst);
}

static void test_butter_magnitude_analytic(void **state)
{
    (void)state;
    struct {
        unsigned N;
        mrs_band_type t;
        double fc, fs;
    } cases[] = {{8, MRS_LOWPASS, 100.0, 10000.0},  {2, MRS_LOWPASS, 30.0, 1000.0},
                 {5, MRS_LOWPASS, 2500.0, 10000.0}, {20, MRS_LOWPASS, 200.0, 1000.0},
                 {1, MRS_HIGHPASS, 10.0, 1000.0},   {4, MRS_HIGHPASS, 50.0, 1000.0},
                 {7, MRS_HIGHPASS, 3000.0, 10000.0}};
    double worst = 0.0;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        mrs_error e;
        mrs_butter *bw = mrs_butter_create(cases[c].N, cases[c].t, cases[c].fc, cases[c].fs, &e);
        assert_non_null(bw);
        double fc = cases[c].fc, fs = cases[c].fs;
        double f[] = {fc,        0.05 * fc, 0.3 * fc, 0.7 * fc,  0.95 * fc,
                      1.05 * fc, 1.5 * fc,  0.2 * fs, 0.35 * fs, 0.45 * fs};
        size_t nf = sizeof f / sizeof f[0];
        double mag[10], ph[10];
        assert_int_equal(mrs_butter_response(bw, f, nf, mag, ph, &e), MRS_OK);
        /* -3.01 dB at the cut-off */
        assert_close(20.0 * log10(mag[0]), 10.0 * log10(0.5), 1e-9);
        for (size_t i = 1; i < nf; i++) {
            if (f[i] >= fs / 2.0)
                continue;
            double a = analytic_mag2(cases[c].N, cases[c].t, fc, f[i], fs);
            double d = fabs(mag[i] * mag[i] - a) / a;
            if (d > worst)
                worst = d;
            if (d > 1e-9)
                fail_msg("N=%u fc=%g f=%g: |H|^2 %.15g vs analytic %.15g", cases[c].N, fc, f[i],
                         mag[i] * mag[i], a);
        }
        /* roll-off: N x 6.02 dB per octave far in the stop band (low-pass) */
        if (cases[c].t == MRS_LOWPASS && 8.0 * fc < 0.1 * fs) {
            double f2[2] = {4.0 * fc, 8.0 * fc}, m2[2];
            mrs_butter_response(bw, f2, 2, m2, NULL, &e);
            double slope = 20.0 * log10(m2[1] / m2[0]);
            double expect = 10.0 * log10(analytic_mag2(cases[c].N, MRS_LOWPASS, fc, f2[1], fs) /
                                         analytic_mag2(cases[c].N, MRS_LOWPASS, fc, f2[0], fs));
            assert_close(slope, expect, 1e-8);
            /* about N x -6.02 dB/octave (a little steeper: frequency warping) */
            assert_true(slope < -5.9 * cases[c].N && slope > -6.6 * cases[c].N);
        }
        mrs_butter_destroy(bw);
    }
    print_message("|H|^2 vs analytic: worst relative error %.2e\n", worst);
}

/* The response's phase is that of the causal filter: a steady sinusoid
 * through mrs_butter_execute comes out with gain |H| and phase arg H. */
static void test_butter_response_phase_vs_filter(void **state)
{
    (void)state;
    mrs_error e;
    const double fs = 1000.0, f = 40.0;
    mrs_butter *bw = mrs_butter_create(6, MRS_LOWPASS, 50.0, fs, &e);
    assert_non_null(bw);
    size_t n = 20000;
    double *x = dalloc(n), *y = dalloc(n);
    for (size_t i = 0; i < n; i++)
        x[i] = sin(2.0 * PI * f * (double)i / fs);
    assert_int_equal(mrs_butter_execute(bw, x, y, n, &e), MRS_OK);
    double amp, ph, mag, arg;
    fit_sine(y, n / 2, n, f, fs, &amp, &ph);
    mrs_butter_response(bw, &f, 1, &mag, &arg, &e);
    assert_close(amp, mag, 1e-9);
    double dph = remainder(ph - arg, 2.0 * PI);
    assert_true(fabs(dph) < 1e-8);
    assert_true(fabs(arg) > 0.5); /* a real phase shift, not a trivially zero one */
    free(x);
    free(y);
    mrs_butter_destroy(bw);
}

/* ---- filtering against scipy ---------------------------------------------- */

static void test_filters_vs_scipy(void **state)
{
    (void)state;
    FILE *f = open_fixture("dsp_filt_ref.txt");
    char line[512];
    int ncase = 0;
    double worst1 = 0.0, worst2 = 0.0;
    while (next_line(f, line, sizeof line)) {
        unsigned N;
        char bt[16];
        double fc, fs;
        size_t n, padlen;
        assert_int_equal(
            sscanf(line, "case %u %15s %lf %lf %zu %zu", &N, bt, &fc, &fs, &n, &padlen), 6);
        double *x = dalloc(n), *r1 = dalloc(n), *r2 = dalloc(n), *y = dalloc(n);
        read_values(f, x, n);
        read_values(f, r1, n);
        read_values(f, r2, n);
        mrs_error e;
        mrs_butter *bw =
            mrs_butter_create(N, strcmp(bt, "low") ? MRS_HIGHPASS : MRS_LOWPASS, fc, fs, &e);
        assert_non_null(bw);
        assert_int_equal(mrs_butter_padlen(bw), padlen);

        /* causal, in three chunks: the state carries across calls */
        size_t c1 = n / 3, c2 = n / 2;
        assert_int_equal(mrs_butter_execute(bw, x, y, c1, &e), MRS_OK);
        assert_int_equal(mrs_butter_execute(bw, x + c1, y + c1, c2 - c1, &e), MRS_OK);
        assert_int_equal(mrs_butter_execute(bw, x + c2, y + c2, n - c2, &e), MRS_OK);
        double d1 = err_rel_rms(y, r1, n);
        /* after reset, one call, in place */
        mrs_butter_reset(bw);
        memcpy(y, x, n * sizeof *y);
        assert_int_equal(mrs_butter_execute(bw, y, y, n, &e), MRS_OK);
        d1 = fmax(d1, err_rel_rms(y, r1, n));
        if (d1 > 1e-10)
            fail_msg("sosfilt N=%u %s fc=%g: error %.3e x RMS", N, bt, fc, d1);

        /* zero-phase */
        assert_int_equal(mrs_butter_filtfilt(bw, x, y, n, &e), MRS_OK);
        double d2 = err_rel_rms(y, r2, n);
        if (d2 > 1e-10)
            fail_msg("sosfiltfilt N=%u %s fc=%g n=%zu: error %.3e x RMS", N, bt, fc, n, d2);
        /* in place too */
        memcpy(y, x, n * sizeof *y);
        assert_int_equal(mrs_butter_filtfilt(bw, y, y, n, &e), MRS_OK);
        assert_true(err_rel_rms(y, r2, n) <= 1e-10);
        /* one sample fewer than scipy accepts at the shortest length */
        if (n == padlen + 1) {
            assert_int_equal(mrs_butter_filtfilt(bw, x, y, padlen, &e), MRS_ESHORT);
            assert_non_null(strstr(e.msg, "too short"));
        }
        worst1 = fmax(worst1, d1);
        worst2 = fmax(worst2, d2);
        mrs_butter_destroy(bw);
        free(x);
        free(r1);
        free(r2);
        free(y);
        ncase++;
    }
    fclose(f);
    assert_int_equal(ncase, 8);
    print_message("vs scipy: sosfilt worst %.2e, sosfiltfilt worst %.2e (max abs err / RMS)\n",
                  worst1, worst2);
}

static void test_filtfilt_zero_phase_passband(void **state)
{
    (void)state;
    mrs_error e;
    const double fs = 10000.0;
    mrs_butter *bw = mrs_butter_create(8, MRS_LOWPASS, 100.0, fs, &e);
    assert_non_null(bw);
    size_t n = 40000;
    double *x = dalloc(n), *y = dalloc(n), *yc = dalloc(n);
    const double freqs[] = {5.0, 20.0, 60.0};
    for (size_t k = 0; k < 3; k++) {
        double f = freqs[k], ph0 = 0.3;
        for (size_t i = 0; i < n; i++)
            x[i] = 2.0 * sin(2.0 * PI * f * (double)i / fs + ph0);
        assert_int_equal(mrs_butter_filtfilt(bw, x, y, n, &e), MRS_OK);
        double amp, ph, mag;
        fit_sine(y, n / 10, n - n / 10, f, fs, &amp, &ph);
        mrs_butter_response(bw, &f, 1, &mag, NULL, &e);
        assert_true(fabs(amp / 2.0 - 1.0) < 1e-3);
        assert_true(fabs(amp / 2.0 - mag * mag) < 1e-6); /* |H|^2 for zero phase */
        assert_true(fabs(ph - ph0) * 180.0 / PI < 0.01);
        /* the causal filter does shift the phase (so the check above can fail) */
        mrs_butter_reset(bw);
        mrs_butter_execute(bw, x, yc, n, &e);
        double ampc, phc;
        fit_sine(yc, n / 10, n - n / 10, f, fs, &ampc, &phc);
        assert_true(fabs(remainder(phc - ph0, 2.0 * PI)) * 180.0 / PI > 10.0);
    }
    free(x);
    free(y);
    free(yc);
    mrs_butter_destroy(bw);
}

/* ---- several channels at once ----------------------------------------------- */

static int same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

/* mrs_butter_filtfilt_multi (the channels in the lanes of one recursion) gives
 * every channel the bits of mrs_butter_filtfilt_inplace: 1..6 channels (a
 * group of four lanes, a partial one, unused lanes), compensated channels
 * x + k (z + z0) against the sum formed first, several q / first / count, and
 * orders with four sections (8, 7: the lanes) and two (4: one channel at a
 * time). */
static void test_filtfilt_multi_equals_single(void **state)
{
    (void)state;
    enum { NCH = 6 };
    const size_t n = 3001;
    rng_t g = {0x9e3779b97f4a7c15ULL};
    double *x[NCH], *z[NCH], *sum[NCH], *y[NCH];
    mrs_dsp_chan ch[NCH];
    for (size_t c = 0; c < NCH; c++) {
        x[c] = dalloc(n);
        z[c] = dalloc(n);
        sum[c] = dalloc(n);
        y[c] = dalloc(n);
        for (size_t i = 0; i < n; i++) {
            x[c][i] = 100.0 * rng_normal(&g) + 50.0 * sin(0.01 * (double)(i * (c + 1)));
            z[c][i] = 1e-3 * rng_normal(&g);
        }
        const double k = 22208.0, z0 = 0.0125 * (double)c;
        ch[c] = (mrs_dsp_chan){x[c], c % 2 ? z[c] : NULL, c % 2 ? k : 0.0, c % 2 ? z0 : 0.0};
        for (size_t i = 0; i < n; i++)
            sum[c][i] = c % 2 ? x[c][i] + k * (z[c][i] + z0) : x[c][i];
    }
    const unsigned orders[] = {8, 7, 4};
    const size_t cases[][3] = {{1, 0, 3001}, {10, 0, 301}, {10, 35, 120}, {7, 13, 427}, {3, 2999, 1}};
    mrs_error e;
    size_t checked = 0;
    for (size_t o = 0; o < sizeof orders / sizeof orders[0]; o++) {
        mrs_butter *bw = mrs_butter_create(orders[o], MRS_LOWPASS, 100.0, 10000.0, &e);
        assert_non_null(bw);
        const size_t pad = mrs_butter_padlen(bw);
        double *work = dalloc(mrs_butter_filtfilt_multi_work(bw, n));
        double *ref = dalloc(n + 2 * pad);
        for (size_t nch = 1; nch <= NCH; nch++)
            for (size_t t = 0; t < sizeof cases / sizeof cases[0]; t++) {
                const size_t q = cases[t][0], first = cases[t][1], count = cases[t][2];
                assert_true(first + (count - 1) * q < n);
                mrs_butter_filtfilt_multi(bw, nch, ch, n, q, first, count, y, work);
                for (size_t c = 0; c < nch; c++) {
                    mrs_butter_filtfilt_inplace(bw, sum[c], n, ref);
                    for (size_t j = 0; j < count; j++)
                        if (!same_bits(y[c][j], ref[pad + first + j * q]))
                            fail_msg("order %u, %zu channels, q %zu: channel %zu sample %zu: "
                                     "%.17g, one channel alone %.17g",
                                     orders[o], nch, q, c, j, y[c][j], ref[pad + first + j * q]);
                    checked += count;
                }
            }
        free(work);
        free(ref);
        mrs_butter_destroy(bw);
    }
    print_message("filtfilt of several channels at once: %zu samples, all the same bits\n",
                  checked);
    for (size_t c = 0; c < NCH; c++) {
        free(x[c]);
        free(z[c]);
        free(sum[c]);
        free(y[c]);
    }
}

/* mrs_decimator_execute_multi keeps a stretch of each channel's
 * mrs_decimator_execute output, to the bit, zero-phase and causal; a
 * stretch beyond the output is refused. */
static void test_decimator_multi_equals_single(void **state)
{
    (void)state;
    const size_t n = 20005, q = 10;
    rng_t g = {42};
    double *x[3], *y[3], *full = dalloc(n);
    mrs_dsp_chan ch[3];
    for (size_t c = 0; c < 3; c++) {
        x[c] = dalloc(n);
        y[c] = dalloc(n);
        for (size_t i = 0; i < n; i++)
            x[c][i] = rng_normal(&g);
        ch[c] = (mrs_dsp_chan){x[c], NULL, 0.0, 0.0};
    }
    mrs_error e;
    for (int zp = 0; zp <= 1; zp++) {
        mrs_decimator_options o;
        mrs_decimator_options_default(&o);
        o.zero_phase = zp;
        mrs_decimator *d = mrs_decimator_create(10000.0, (unsigned)q, 100.0, &o, &e);
        assert_non_null(d);
        const size_t nout = mrs_decimator_output_length(d, n), j0 = 37, cnt = 1500;
        assert_int_equal(mrs_decimator_execute_multi(d, 3, ch, n, j0, cnt, y, &e), MRS_OK);
        for (size_t c = 0; c < 3; c++) {
            size_t ny = 0;
            assert_int_equal(mrs_decimator_execute(d, x[c], n, full, n, &ny, &e), MRS_OK);
            assert_int_equal(ny, nout);
            for (size_t j = 0; j < cnt; j++)
                if (!same_bits(y[c][j], full[j0 + j]))
                    fail_msg("zero_phase %d, channel %zu, sample %zu: %.17g vs %.17g", zp, c, j,
                             y[c][j], full[j0 + j]);
        }
        assert_int_equal(mrs_decimator_execute_multi(d, 3, ch, n, nout - 10, 11, y, &e),
                         MRS_ERANGE);
        mrs_decimator_destroy(d);
    }
    for (size_t c = 0; c < 3; c++) {
        free(x[c]);
        free(y[c]);
    }
    free(full);
}

/* ---- decimation ------------------------------------------------------------ */

static void test_decimate_10k_to_1k(void **state)
{
    (void)state;
    mrs_error e;
    const double fs = 10000.0, fs2 = 1000.0;
    mrs_decimator *d = mrs_decimator_create(fs, 10, 100.0, NULL, &e);
    assert_non_null(d);
    const mrs_butter *lp = mrs_decimator_filter(d);
    assert_int_equal(mrs_butter_order(lp), 8);
    size_t n = 40000, nout = mrs_decimator_output_length(d, n);
    assert_int_equal(nout, 4000);
    assert_int_equal(mrs_decimator_output_length(d, 40001), 4001);
    double *x = dalloc(n), *y = dalloc(nout), *ref = dalloc(n);
    size_t ny = 0;

    /* pass band: 10 Hz kept in amplitude and phase */
    for (size_t i = 0; i < n; i++)
        x[i] = sin(2.0 * PI * 10.0 * (double)i / fs + 0.7);
    assert_int_equal(mrs_decimator_execute(d, x, n, y, nout, &ny, &e), MRS_OK);
    assert_int_equal(ny, nout);
    double amp, ph;
    fit_sine(y, 400, nout - 400, 10.0, fs2, &amp, &ph);
    assert_true(fabs(amp - 1.0) < 1e-3);
    assert_true(fabs(ph - 0.7) * 180.0 / PI < 0.01);
    /* equals zero-phase filtering then every 10th sample */
    assert_int_equal(mrs_butter_filtfilt(lp, x, ref, n, &e), MRS_OK);
    for (size_t j = 0; j < nout; j++)
        assert_true(y[j] == ref[10 * j]);

    /* stop band: tones above the new Nyquist alias into the band; they must
     * be attenuated at least by the design |H(f)|^2 (zero-phase: squared) */
    const double tones[] = {520.0, 700.0};
    for (size_t k = 0; k < 2; k++) {
        double f = tones[k], falias = fabs(f - fs2);
        for (size_t i = 0; i < n; i++)
            x[i] = sin(2.0 * PI * f * (double)i / fs);
        /* same object, next "channel" */
        assert_int_equal(mrs_decimator_execute(d, x, n, y, nout, &ny, &e), MRS_OK);
        fit_sine(y, 400, nout - 400, falias, fs2, &amp, &ph);
        /* amplitude gain of the two passes: |H(f)|^2 */
        double design = analytic_mag2(8, MRS_LOWPASS, 100.0, f, fs);
        print_message("decimation: %g Hz tone -> %g Hz alias, amplitude %.4e (design %.4e = "
                      "%.1f dB)\n",
                      f, falias, amp, design, 20.0 * log10(design));
        assert_true(amp <= design * 1.01);
        assert_true(amp >= design * 0.99); /* the measurement is not at a rounding floor */
    }

    /* causal mode: same filter, no state carried between channels */
    mrs_decimator_options o;
    mrs_decimator_options_default(&o);
    o.zero_phase = 0;
    mrs_decimator *dc = mrs_decimator_create(fs, 10, 100.0, &o, &e);
    assert_non_null(dc);
    double *y2 = dalloc(nout);
    assert_int_equal(mrs_decimator_execute(dc, x, n, y, nout, &ny, &e), MRS_OK);
    assert_int_equal(mrs_decimator_execute(dc, x, n, y2, nout, &ny, &e), MRS_OK);
    for (size_t j = 0; j < nout; j++)
        assert_true(y[j] == y2[j]);
    mrs_decimator_destroy(dc);
    free(y2);

    mrs_decimator_reset(d);
    assert_int_equal(mrs_decimator_execute(d, x, n, y, nout, &ny, &e), MRS_OK);
    free(x);
    free(y);
    free(ref);
    mrs_decimator_destroy(d);
}

/* ---- harmonic removal ------------------------------------------------------ */

static void harmonic_tone(double *x, size_t n, double fs, double f0, double amp0, double noise,
                          uint64_t seed)
{
    rng_t r = {seed};
    memset(x, 0, n * sizeof *x);
    for (unsigned k = 1; k * f0 < fs / 2.0; k++) {
        double a = amp0 / k, ph = 0.37 * k * k;
        for (size_t i = 0; i < n; i++)
            x[i] += a * sin(2.0 * PI * k * f0 * (double)i / fs + ph);
    }
    for (size_t i = 0; i < n; i++)
        x[i] += 3.0 + noise * rng_normal(&r); /* offset: the DC bin goes too */
}

/* Power outside the listed bands, from an FFT made here. */
static double power_outside(const double *y, size_t n, const mrs_harmonic_band *b, size_t nb)
{
    size_t nbin = n / 2 + 1;
    double *in = fftw_malloc(n * sizeof *in);
    fftw_complex *out = fftw_malloc(nbin * sizeof *out);
    fftw_plan p = fftw_plan_dft_r2c_1d((int)n, in, out, FFTW_ESTIMATE);
    memcpy(in, y, n * sizeof *in);
    fftw_execute(p);
    char *mask = calloc(nbin, 1);
    for (size_t j = 0; j < nb; j++)
        for (size_t i = b[j].bin_lo; b[j].nbins && i <= b[j].bin_hi; i++)
            mask[i] = 1;
    double s = 0.0;
    for (size_t i = 0; i < nbin; i++)
        if (!mask[i]) {
            double w = (i == 0 || 2 * i == n) ? 1.0 : 2.0;
            s += w * (out[i][0] * out[i][0] + out[i][1] * out[i][1]);
        }
    free(mask);
    fftw_destroy_plan(p);
    fftw_free(in);
    fftw_free(out);
    return s / ((double)n * (double)n);
}

static double mean_square(const double *x, size_t n)
{
    double r = rms(x, n);
    return r * r;
}

static void test_harmonic_removal_periodic(void **state)
{
    (void)state;
    mrs_error e;
    /* f0 = 11.9 Hz, 50 s at 1 kHz: the window holds 595 whole periods, so
     * every harmonic is exactly on a bin and nothing leaks out of the bands */
    const double fs = 1000.0, f0 = 11.9, hw = 0.41;
    const size_t n = 50000;
    mrs_harmrem *h = mrs_harmrem_create(n, fs, &e);
    assert_non_null(h);
    double *tone = dalloc(n), *noise = dalloc(n), *x = dalloc(n), *y = dalloc(n);
    harmonic_tone(tone, n, fs, f0, 10.0, 0.0, 1);
    rng_t r = {99};
    for (size_t i = 0; i < n; i++)
        noise[i] = rng_normal(&r);

    assert_int_equal(mrs_harmrem_execute(h, tone, y, f0, hw, 0, &e), MRS_OK);
    double att = 10.0 * log10(mean_square(y, n) / mean_square(tone, n));
    print_message("harmonic removal, periodic tone: %.1f dB\n", att);
    assert_true(att <= -100.0);

    size_t nb;
    const mrs_harmonic_band *b = mrs_harmrem_bands(h, &nb);
    assert_non_null(b);
    assert_int_equal(nb, 1 + 42); /* DC + 42 harmonics (42 x 11.9 = 499.8 Hz) */
    assert_int_equal(b[0].k, 0);
    assert_int_equal(b[0].nbins, 1);
    const double df = fs / (double)n;
    for (size_t j = 1; j < nb; j++) {
        double fc = (double)j * f0;
        assert_int_equal(b[j].k, j);
        assert_close(b[j].f_center, fc, 1e-9);
        assert_close(b[j].f_lo, fc - hw, 1e-9);
        assert_close(b[j].f_hi, fc + hw, 1e-9);
        size_t lo = (size_t)ceil((fc - hw) / df);
        size_t hi = (size_t)floor((fc + hw) / df);
        if (hi > n / 2)
            hi = n / 2;
        assert_int_equal(b[j].bin_lo, lo);
        assert_int_equal(b[j].bin_hi, hi);
        assert_int_equal(b[j].nbins, hi - lo + 1);
    }
    assert_int_equal(b[nb - 1].bin_hi, n / 2); /* 499.8 + 0.41 reaches Nyquist */

    /* tone + white noise: noise power outside the bands unchanged (< 1 %),
     * tone still gone */
    for (size_t i = 0; i < n; i++)
        x[i] = tone[i] + noise[i];
    assert_int_equal(mrs_harmrem_execute(h, x, y, f0, hw, 0, &e), MRS_OK);
    double pn = power_outside(noise, n, b, nb), py = power_outside(y, n, b, nb);
    print_message("noise power outside bands: changed by %.2e\n", py / pn - 1.0);
    assert_true(fabs(py / pn - 1.0) < 0.01);
    /* the output is the noise minus its in-band part: its total power is the
     * out-of-band noise power */
    assert_true(fabs(mean_square(y, n) / pn - 1.0) < 0.01);
    /* and the removed fraction matches the fraction of bins zeroed (white) */
    size_t zeroed = 0;
    for (size_t j = 0; j < nb; j++)
        zeroed += b[j].nbins;
    double frac = 1.0 - (double)zeroed / (double)(n / 2 + 1);
    assert_true(fabs(mean_square(y, n) / mean_square(noise, n) / frac - 1.0) < 0.03);

    /* keep_dc: the offset survives */
    assert_int_equal(mrs_harmrem_execute(h, tone, y, f0, hw, 1, &e), MRS_OK);
    b = mrs_harmrem_bands(h, &nb);
    assert_int_equal(nb, 42);
    assert_int_equal(b[0].k, 1);
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        m += y[i];
    assert_close(m / (double)n, 3.0, 1e-9);

    /* in place */
    memcpy(x, tone, n * sizeof *x);
    assert_int_equal(mrs_harmrem_execute(h, x, x, f0, hw, 0, &e), MRS_OK);
    assert_true(mean_square(x, n) / mean_square(tone, n) < 1e-10);

    mrs_harmrem_reset(h);
    assert_null(mrs_harmrem_bands(h, &nb));
    assert_int_equal(nb, 0);
    free(tone);
    free(noise);
    free(x);
    free(y);
    mrs_harmrem_destroy(h);
}

/* Closed-form DFT of a sinusoid a sin(w i + ph), i = 0..n-1, at bin k. */
static void dft_sine(double a, double w, double ph, size_t n, size_t k, double *re, double *im)
{
    /* sin = (e^{j(wi+ph)} - e^{-j(wi+ph)}) / 2j; S(t) = sum_i e^{j t i} */
    double sr = 0, si = 0;
    for (int sgn = 1; sgn >= -1; sgn -= 2) {
        double t = sgn * w - 2.0 * PI * (double)k / (double)n;
        double Sr, Si;
        double tt = remainder(t, 2.0 * PI);
        if (fabs(tt) < 1e-12) {
            Sr = (double)n;
            Si = 0.0;
        } else {
            /* (1 - e^{jtn}) / (1 - e^{jt}) */
            double nr = 1.0 - cos(t * (double)n), ni = -sin(t * (double)n);
            double dr = 1.0 - cos(t), di = -sin(t), dd = dr * dr + di * di;
            Sr = (nr * dr + ni * di) / dd;
            Si = (ni * dr - nr * di) / dd;
        }
        /* coefficient sgn * e^{j sgn ph} / (2j) = sgn * e^{j sgn ph} * (-j/2) */
        double cr = cos(sgn * ph), ci = sin(sgn * ph);
        double qr = sgn * ci / 2.0, qi = -sgn * cr / 2.0;
        sr += qr * Sr - qi * Si;
        si += qr * Si + qi * Sr;
    }
    *re = a * sr;
    *im = a * si;
}

/* Off-bin f0: the window does not hold whole periods, so the tone leaks out of
 * its bands (rectangular window, as the paper's method). The residual must be
 * exactly the leakage outside the bands, from the closed-form DFT. */
static void test_harmonic_removal_off_bin(void **state)
{
    (void)state;
    mrs_error e;
    const double fs = 1000.0, hw = 0.4;
    const size_t n = 48000; /* 48 s: 11.9 x 48 = 571.2 and 11.937 x 48 = 572.98 bins */
    mrs_harmrem *h = mrs_harmrem_create(n, fs, &e);
    assert_non_null(h);
    double *x = dalloc(n), *y = dalloc(n);
    char *mask = calloc(n / 2 + 1, 1);
    const double f0s[] = {11.9, 11.937};
    const size_t nbands[] = {1 + 42, 1 + 41}; /* 42 x 11.9 = 499.8; 42 x 11.937 - 0.4 > 500 */
    for (size_t c = 0; c < 2; c++) {
        const double f0 = f0s[c];
        harmonic_tone(x, n, fs, f0, 1.0, 0.0, 1);
        for (size_t i = 0; i < n; i++)
            x[i] -= 3.0;
        assert_int_equal(mrs_harmrem_execute(h, x, y, f0, hw, 0, &e), MRS_OK);
        size_t nb;
        const mrs_harmonic_band *b = mrs_harmrem_bands(h, &nb);
        assert_int_equal(nb, nbands[c]);
        memset(mask, 0, n / 2 + 1);
        for (size_t j = 0; j < nb; j++)
            for (size_t i = b[j].bin_lo; b[j].nbins && i <= b[j].bin_hi; i++)
                mask[i] = 1;
        /* predicted residual power by Parseval over the kept bins */
        double pred = 0.0;
        for (size_t i = 0; i <= n / 2; i++) {
            if (mask[i])
                continue;
            double re = 0, im = 0;
            for (unsigned k = 1; k * f0 < fs / 2.0; k++) {
                double r1, i1;
                dft_sine(1.0 / k, 2.0 * PI * k * f0 / fs, 0.37 * k * k, n, i, &r1, &i1);
                re += r1;
                im += i1;
            }
            double w = (i == 0 || 2 * i == n) ? 1.0 : 2.0;
            pred += w * (re * re + im * im);
        }
        pred /= (double)n * (double)n;
        double got = mean_square(y, n);
        print_message("harmonic removal, off-bin f0 = %g Hz: %.1f dB (leakage-limited; predicted "
                      "%.1f dB, relative difference %.1e)\n",
                      f0, 10.0 * log10(got / mean_square(x, n)),
                      10.0 * log10(pred / mean_square(x, n)), got / pred - 1.0);
        assert_true(fabs(got / pred - 1.0) < 1e-6);
    }
    free(mask);
    free(x);
    free(y);
    mrs_harmrem_destroy(h);
}

/* ---- f0 estimation --------------------------------------------------------- */

static void test_f0_estimation(void **state)
{
    (void)state;
    mrs_error e;
    const double fs = 1000.0;
    const size_t n = 48000;
    mrs_f0est *est = mrs_f0est_create(n, fs, 0, &e);
    assert_non_null(est);
    double *x = dalloc(n);
    const double f0s[] = {11.937, 11.9, 12.0104};
    for (size_t c = 0; c < 3; c++) {
        harmonic_tone(x, n, fs, f0s[c], 1.0, 2.0, 7 + c); /* noise SNR per sample < 0 dB */
        for (unsigned nh = 1; nh <= 5; nh += 4) {
            double f0 = 0.0;
            assert_int_equal(mrs_f0est_execute(est, x, 8.0, 16.0, nh, &f0, &e), MRS_OK);
            print_message("f0 estimate (true %g Hz, %u harmonics): %.5f Hz, error %.1e Hz\n",
                          f0s[c], nh, f0, f0 - f0s[c]);
            assert_true(fabs(f0 - f0s[c]) <= 0.01);
            assert_true(fabs(f0 - f0s[c]) <= 1e-3); /* margin actually reached */
        }
    }
    /* no peak: constant signal */
    for (size_t i = 0; i < n; i++)
        x[i] = 1.0;
    double f0;
    assert_int_equal(mrs_f0est_execute(est, x, 8.0, 16.0, 1, &f0, &e), MRS_ENOTFOUND);
    assert_int_equal(mrs_f0est_execute(est, x, 16.0, 8.0, 1, &f0, &e), MRS_ERANGE);
    assert_int_equal(mrs_f0est_execute(est, x, 8.0, 600.0, 1, &f0, &e), MRS_ERANGE);
    mrs_f0est_reset(est);
    free(x);
    mrs_f0est_destroy(est);
}

/* ---- correlation ----------------------------------------------------------- */

static double direct_pearson(const double *x, const double *y, size_t n)
{
    double mx = 0, my = 0;
    for (size_t i = 0; i < n; i++) {
        mx += x[i];
        my += y[i];
    }
    mx /= (double)n;
    my /= (double)n;
    double sxy = 0, sxx = 0, syy = 0;
    for (size_t i = 0; i < n; i++) {
        sxy += (x[i] - mx) * (y[i] - my);
        sxx += (x[i] - mx) * (x[i] - mx);
        syy += (y[i] - my) * (y[i] - my);
    }
    return sxy / sqrt(sxx * syy);
}

/* MATLAB xcorr(x - mean, y - mean, 'coeff') at lag m: sum_i x(i+m) y(i). */
static double direct_xcorr(const double *x, const double *y, size_t n, long m)
{
    double mx = 0, my = 0;
    for (size_t i = 0; i < n; i++) {
        mx += x[i];
        my += y[i];
    }
    mx /= (double)n;
    my /= (double)n;
    double s = 0, sxx = 0, syy = 0;
    for (size_t i = 0; i < n; i++) {
        sxx += (x[i] - mx) * (x[i] - mx);
        syy += (y[i] - my) * (y[i] - my);
        long j = (long)i + m;
        if (j >= 0 && j < (long)n)
            s += (x[j] - mx) * (y[i] - my);
    }
    return s / sqrt(sxx * syy);
}

static void test_correlation(void **state)
{
    (void)state;
    mrs_error e;
    const size_t n = 700;
    const size_t L = 60;
    double *x = dalloc(n), *y = dalloc(n), *rho = dalloc(2 * L + 1);
    rng_t r = {5};
    for (size_t i = 0; i < n; i++) {
        x[i] = 4.0 + rng_normal(&r) + sin(0.05 * (double)i);
        y[i] = -1.0 + 0.5 * rng_normal(&r) + 0.8 * x[i];
    }
    double rr;
    assert_int_equal(mrs_pearson(x, y, n, &rr, &e), MRS_OK);
    assert_close(rr, direct_pearson(x, y, n), 1e-13);

    mrs_xcorr *xc = mrs_xcorr_create(n, L, &e);
    assert_non_null(xc);
    double mx;
    long lag;
    assert_int_equal(mrs_xcorr_execute(xc, x, y, rho, &mx, &lag, &e), MRS_OK);
    double worst = 0.0, dmax = -1.0;
    long dlag = 0;
    for (long m = -(long)L; m <= (long)L; m++) {
        double d = direct_xcorr(x, y, n, m);
        worst = fmax(worst, fabs(rho[m + (long)L] - d));
        if (fabs(d) > dmax) {
            dmax = fabs(d);
            dlag = m;
        }
    }
    print_message("xcorr vs direct O(N^2): max error %.2e\n", worst);
    assert_true(worst < 1e-12);
    assert_close(mx, dmax, 1e-12);
    assert_int_equal(lag, dlag);
    assert_close(rho[L], rr, 1e-12); /* lag 0 = Pearson */

    /* identical signals: 1 at lag 0 */
    assert_int_equal(mrs_xcorr_execute(xc, x, x, NULL, &mx, &lag, &e), MRS_OK);
    assert_close(mx, 1.0, 1e-12);
    assert_int_equal(lag, 0);
    assert_int_equal(mrs_pearson(x, x, n, &rr, &e), MRS_OK);
    assert_close(rr, 1.0, 1e-14);

    /* delayed copy: x(i) = y(i - 7), x lags y -> peak at lag +7; swapped -7 */
    double *s = dalloc(n + 7);
    for (size_t i = 0; i < n + 7; i++)
        s[i] = rng_normal(&r);
    for (size_t i = 0; i < n; i++) {
        y[i] = s[i + 7];
        x[i] = s[i];
    }
    assert_int_equal(mrs_xcorr_execute(xc, y, x, NULL, &mx, &lag, &e), MRS_OK);
    assert_int_equal(lag, -7);
    assert_true(mx > 0.95);
    assert_int_equal(mrs_xcorr_execute(xc, x, y, NULL, &mx, &lag, &e), MRS_OK);
    assert_int_equal(lag, 7);
    assert_true(mx > 0.95);
    /* inverted copy: |value| counts */
    for (size_t i = 0; i < n; i++)
        x[i] = -y[i];
    assert_int_equal(mrs_xcorr_execute(xc, x, y, rho, &mx, &lag, &e), MRS_OK);
    assert_int_equal(lag, 0);
    assert_close(rho[L], -1.0, 1e-12);
    assert_close(mx, 1.0, 1e-12);
    mrs_xcorr_destroy(xc);

    /* independent noise: small everywhere */
    const size_t n2 = 20000;
    double *a = dalloc(n2), *b2 = dalloc(n2);
    for (size_t i = 0; i < n2; i++) {
        a[i] = rng_normal(&r);
        b2[i] = rng_normal(&r);
    }
    xc = mrs_xcorr_create(n2, 20, &e);
    assert_non_null(xc);
    assert_int_equal(mrs_xcorr_execute(xc, a, b2, NULL, &mx, &lag, &e), MRS_OK);
    assert_true(mx < 4.5 / sqrt((double)n2));

    /* zero variance, named */
    for (size_t i = 0; i < n2; i++)
        b2[i] = 2.5;
    assert_int_equal(mrs_xcorr_execute(xc, a, b2, NULL, &mx, &lag, &e), MRS_ESINGULAR);
    assert_non_null(strstr(e.msg, "input y"));
    assert_int_equal(mrs_pearson(b2, a, n2, &rr, &e), MRS_ESINGULAR);
    assert_non_null(strstr(e.msg, "input x"));
    mrs_xcorr_reset(xc);
    mrs_xcorr_destroy(xc);
    free(a);
    free(b2);
    free(s);
    free(x);
    free(y);
    free(rho);
}

/* ---- bad input ------------------------------------------------------------- */

/* Butterworth design and filtering: bad orders, cut-offs, rates, types, NULL
 * arrays, short records, NaN samples named. */
static void test_butter_bad_input(void **state)
{
    (void)state;
    mrs_error e;
    double x[64] = {0}, y[64];
    for (int i = 0; i < 64; i++)
        x[i] = sin(i);
    assert_null(mrs_butter_create(0, MRS_LOWPASS, 10.0, 100.0, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_non_null(strstr(e.msg, "order 0"));
    assert_null(mrs_butter_create(21, MRS_LOWPASS, 10.0, 100.0, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_butter_create(2, MRS_LOWPASS, 50.0, 100.0, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_non_null(strstr(e.msg, "fc = 50"));
    assert_null(mrs_butter_create(2, MRS_LOWPASS, 0.0, 100.0, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_butter_create(2, MRS_HIGHPASS, NAN, 100.0, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_butter_create(2, MRS_LOWPASS, 10.0, 0.0, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_non_null(strstr(e.msg, "fs"));
    assert_null(mrs_butter_create(2, MRS_LOWPASS, 10.0, INFINITY, &e));
    assert_null(mrs_butter_create(2, (mrs_band_type)7, 10.0, 100.0, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_null(mrs_butter_create(0, MRS_LOWPASS, 10.0, 100.0, NULL)); /* NULL err ok */

    mrs_butter *bw = mrs_butter_create(4, MRS_LOWPASS, 10.0, 100.0, &e);
    assert_non_null(bw);
    assert_int_equal(mrs_butter_execute(NULL, x, y, 4, &e), MRS_EINVAL);
    assert_int_equal(mrs_butter_execute(bw, NULL, y, 4, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "input x"));
    assert_int_equal(mrs_butter_execute(bw, x, NULL, 4, &e), MRS_EINVAL);
    assert_int_equal(mrs_butter_execute(bw, x, y, 0, &e), MRS_EINVAL);
    assert_int_equal(mrs_butter_filtfilt(bw, x, NULL, 64, &e), MRS_EINVAL);
    assert_int_equal(mrs_butter_filtfilt(bw, x, y, 0, &e), MRS_ESHORT);
    assert_int_equal(mrs_butter_filtfilt(bw, x, y, 15, &e), MRS_ESHORT);
    assert_non_null(strstr(e.msg, "15 samples"));
    assert_int_equal(mrs_butter_filtfilt(bw, x, y, 16, &e), MRS_OK);
    assert_int_equal(mrs_butter_response(bw, NULL, 1, y, y, &e), MRS_EINVAL);
    assert_int_equal(mrs_butter_response(bw, x, 0, y, y, &e), MRS_EINVAL);
    x[5] = NAN;
    assert_int_equal(mrs_butter_execute(bw, x, y, 64, &e), MRS_ENUMERIC);
    assert_non_null(strstr(e.msg, "sample 5"));
    assert_int_equal(mrs_butter_filtfilt(bw, x, y, 64, &e), MRS_ENUMERIC);
    assert_int_equal(mrs_butter_response(bw, x, 64, y, NULL, &e), MRS_ENUMERIC);
    x[5] = 0.0;
    mrs_butter_destroy(bw);
    mrs_butter_destroy(NULL);
    mrs_butter_reset(NULL);
}

/* Decimator: bad factors, cut-offs, rates and orders, a short output buffer
 * or record, an infinite sample named. */
static void test_decimator_bad_input(void **state)
{
    (void)state;
    mrs_error e;
    double x[64] = {0}, y[64];
    for (int i = 0; i < 64; i++)
        x[i] = sin(i);
    assert_null(mrs_decimator_create(1000.0, 0, 10.0, NULL, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_decimator_create(1000.0, 10, 50.0, NULL, &e)); /* = new Nyquist */
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_decimator_create(-1.0, 10, 10.0, NULL, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    mrs_decimator_options o = {0, 1};
    assert_null(mrs_decimator_create(1000.0, 10, 10.0, &o, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_non_null(strstr(e.msg, "decimator: butterworth: order 0"));
    mrs_decimator *d = mrs_decimator_create(1000.0, 4, 10.0, NULL, &e);
    assert_non_null(d);
    size_t ny;
    assert_int_equal(mrs_decimator_execute(d, NULL, 64, y, 64, &ny, &e), MRS_EINVAL);
    assert_int_equal(mrs_decimator_execute(d, x, 0, y, 64, &ny, &e), MRS_EINVAL);
    assert_int_equal(mrs_decimator_execute(d, x, 64, y, 15, &ny, &e), MRS_ERANGE);
    assert_int_equal(mrs_decimator_execute(d, x, 27, y, 64, &ny, &e), MRS_ESHORT);
    x[63] = INFINITY;
    assert_int_equal(mrs_decimator_execute(d, x, 64, y, 64, &ny, &e), MRS_ENUMERIC);
    assert_non_null(strstr(e.msg, "sample 63"));
    x[63] = 0.0;
    assert_int_equal(mrs_decimator_execute(d, x, 64, y, 16, &ny, &e), MRS_OK);
    assert_int_equal(ny, 16);
    mrs_decimator_destroy(d);
    mrs_decimator_destroy(NULL);
    mrs_decimator_reset(NULL);
}

/* Harmonic removal: bad sizes, fundamentals and half-widths, NaN samples. */
static void test_harmrem_bad_input(void **state)
{
    (void)state;
    mrs_error e;
    double x[64] = {0}, y[64];
    for (int i = 0; i < 64; i++)
        x[i] = sin(i);
    assert_null(mrs_harmrem_create(1, 100.0, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_harmrem_create(64, 0.0, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    mrs_harmrem *h = mrs_harmrem_create(64, 64.0, &e);
    assert_non_null(h);
    assert_int_equal(mrs_harmrem_execute(h, NULL, y, 5.0, 0.4, 0, &e), MRS_EINVAL);
    assert_int_equal(mrs_harmrem_execute(h, x, y, 0.5, 0.1, 0, &e), MRS_ERANGE);  /* < fs/n */
    assert_int_equal(mrs_harmrem_execute(h, x, y, 40.0, 0.1, 0, &e), MRS_ERANGE); /* > fs/2 */
    assert_int_equal(mrs_harmrem_execute(h, x, y, 5.0, 2.5, 0, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, "half-width"));
    assert_int_equal(mrs_harmrem_execute(h, x, y, 5.0, -0.1, 0, &e), MRS_ERANGE);
    assert_int_equal(mrs_harmrem_execute(h, x, y, NAN, 0.1, 0, &e), MRS_ERANGE);
    x[2] = NAN;
    assert_int_equal(mrs_harmrem_execute(h, x, y, 5.0, 0.4, 0, &e), MRS_ENUMERIC);
    x[2] = 0.0;
    assert_null(mrs_harmrem_bands(h, NULL));
    mrs_harmrem_destroy(h);
    mrs_harmrem_destroy(NULL);
    mrs_harmrem_reset(NULL);
}

/* f0 estimation: bad sizes, padding, rates, harmonic counts, NaN samples. */
static void test_f0est_bad_input(void **state)
{
    (void)state;
    mrs_error e;
    double x[64] = {0};
    for (int i = 0; i < 64; i++)
        x[i] = sin(i);
    assert_null(mrs_f0est_create(8, 100.0, 8, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_f0est_create(64, 100.0, 65, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_f0est_create(64, NAN, 8, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    mrs_f0est *fe = mrs_f0est_create(64, 64.0, 4, &e);
    assert_non_null(fe);
    double f0;
    assert_int_equal(mrs_f0est_execute(fe, x, 1.0, 20.0, 0, &f0, &e), MRS_ERANGE);
    assert_int_equal(mrs_f0est_execute(fe, x, 1.0, 20.0, 1, NULL, &e), MRS_EINVAL);
    x[0] = NAN;
    assert_int_equal(mrs_f0est_execute(fe, x, 1.0, 20.0, 1, &f0, &e), MRS_ENUMERIC);
    x[0] = 0.0;
    mrs_f0est_destroy(fe);
    mrs_f0est_destroy(NULL);
}

/* Correlation: NULL arrays, short records, maxlag too large, NaN samples
 * named with their input. */
static void test_correlation_bad_input(void **state)
{
    (void)state;
    mrs_error e;
    double x[64] = {0}, y[64];
    for (int i = 0; i < 64; i++)
        x[i] = sin(i);
    double r;
    assert_int_equal(mrs_pearson(NULL, x, 64, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_pearson(x, y, 1, &r, &e), MRS_EINVAL);
    assert_int_equal(mrs_pearson(x, y, 0, &r, &e), MRS_EINVAL);
    assert_null(mrs_xcorr_create(1, 0, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_null(mrs_xcorr_create(64, 64, &e));
    assert_int_equal(e.code, MRS_ERANGE);
    assert_non_null(strstr(e.msg, "maxlag 64"));
    mrs_xcorr *xc = mrs_xcorr_create(64, 5, &e);
    assert_non_null(xc);
    assert_int_equal(mrs_xcorr_execute(xc, x, NULL, NULL, NULL, NULL, &e), MRS_EINVAL);
    for (int i = 0; i < 64; i++)
        y[i] = cos(i);
    y[9] = NAN;
    assert_int_equal(mrs_xcorr_execute(xc, x, y, NULL, NULL, NULL, &e), MRS_ENUMERIC);
    assert_non_null(strstr(e.msg, "input y: sample 9"));
    assert_int_equal(mrs_pearson(x, y, 64, &r, &e), MRS_ENUMERIC);
    mrs_xcorr_destroy(xc);
    mrs_xcorr_destroy(NULL);
}


/* ---- FFT sizes ------------------------------------------------------------- */

/* mrs_dsp_fft_size against a brute-force search by trial division. */
static void test_fft_size(void **state)
{
    (void)state;
    assert_int_equal(mrs_dsp_fft_size(0), 1);
    assert_int_equal(mrs_dsp_fft_size(1), 1);
    assert_int_equal(mrs_dsp_fft_size(11), 12);
    assert_int_equal(mrs_dsp_fft_size(121), 125);
    assert_int_equal(mrs_dsp_fft_size(1024), 1024);
    assert_int_equal(mrs_dsp_fft_size(1025), 1029); /* 3 * 7^3 */
    for (size_t n = 1; n < 3000; n++) {
        size_t m = n;
        for (;; m++) {
            size_t r = m;
            for (size_t p = 2; p * p <= r; p++)
                while (r % p == 0 && p <= 7)
                    r /= p;
            if (r <= 7)
                break;
        }
        if (mrs_dsp_fft_size(n) != m)
            fail_msg("n=%zu: %zu, expected %zu", n, mrs_dsp_fft_size(n), m);
    }
}

/* ---- allocation failure ---------------------------------------------------- */

/* Each scenario: create + execute, 1 on full success, 0 on a clean failure. */
static int scen_butter(void)
{
    mrs_error e;
    double x[100], y[100];
    for (int i = 0; i < 100; i++)
        x[i] = sin(0.1 * i);
    mrs_butter *bw = mrs_butter_create(6, MRS_HIGHPASS, 10.0, 100.0, &e);
    if (!bw) {
        assert_int_equal(e.code, MRS_ENOMEM);
        return 0;
    }
    int ok = mrs_butter_filtfilt(bw, x, y, 100, &e) == MRS_OK;
    if (!ok)
        assert_int_equal(e.code, MRS_ENOMEM);
    mrs_butter_destroy(bw);
    return ok;
}
static int scen_decimator(void)
{
    mrs_error e;
    double x[200], y[20];
    for (int i = 0; i < 200; i++)
        x[i] = sin(0.1 * i);
    mrs_decimator *d = mrs_decimator_create(1000.0, 10, 20.0, NULL, &e);
    if (!d) {
        assert_int_equal(e.code, MRS_ENOMEM);
        return 0;
    }
    int ok = mrs_decimator_execute(d, x, 200, y, 20, NULL, &e) == MRS_OK &&
             mrs_decimator_execute(d, x, 200, y, 20, NULL, &e) == MRS_OK;
    if (!ok)
        assert_int_equal(e.code, MRS_ENOMEM);
    mrs_decimator_destroy(d);
    return ok;
}
static int scen_harmrem(void)
{
    mrs_error e;
    double x[128], y[128];
    for (int i = 0; i < 128; i++)
        x[i] = sin(0.3 * i);
    mrs_harmrem *h = mrs_harmrem_create(128, 128.0, &e);
    if (!h) {
        assert_int_equal(e.code, MRS_ENOMEM);
        return 0;
    }
    int ok = mrs_harmrem_execute(h, x, y, 5.0, 0.5, 0, &e) == MRS_OK;
    if (!ok)
        assert_int_equal(e.code, MRS_ENOMEM);
    mrs_harmrem_destroy(h);
    return ok;
}
static int scen_f0est(void)
{
    mrs_error e;
    mrs_f0est *fe = mrs_f0est_create(128, 128.0, 4, &e);
    if (!fe) {
        assert_int_equal(e.code, MRS_ENOMEM);
        return 0;
    }
    mrs_f0est_destroy(fe);
    return 1;
}
static int scen_xcorr(void)
{
    mrs_error e;
    mrs_xcorr *xc = mrs_xcorr_create(100, 10, &e);
    if (!xc) {
        assert_int_equal(e.code, MRS_ENOMEM);
        return 0;
    }
    mrs_xcorr_destroy(xc);
    return 1;
}

/* ---- extrema (mrs_find_extrema) ------------------------------------------- */

/* |X/F| of a damped oscillator, acceleration form, times a notch at 5 Hz,
 * on the grid of a 48 s Welch window (0.061 Hz). */
#define EXT_N 400
#define EXT_DF 0.06103515625
static void oscillator_curve(double *f, double *y, unsigned char *use)
{
    const double fn = 1.45, zeta = 0.15;
    for (size_t k = 0; k < EXT_N; k++) {
        f[k] = (double)k * EXT_DF;
        double r = f[k] / fn;
        y[k] = r * r / hypot(1.0 - r * r, 2.0 * zeta * r);
        /* an anti-resonance at 5 Hz: a notch */
        y[k] *= hypot(1.0 - pow(f[k] / 5.0, 2), 0.02 * f[k] / 5.0);
        use[k] = 1;
    }
}

/* The first maximum, parabola-refined (the load study's use), or NaN. */
static double first_peak(const double *f, const double *y, const unsigned char *use, double lo,
                         double hi, double prom)
{
    mrs_extremum e;
    return mrs_find_extrema(f, y, use, EXT_N, lo, hi, +1, prom, 1, MRS_EXTREMA_FIRST, &e, 1)
               ? e.f
               : NAN;
}

/* The peak of the sampled oscillator: the parabola on a 0.061 Hz grid must
 * land within 0.01 Hz of the exact maximum (f_n / sqrt(1 - 2ζ²), moved
 * slightly by the notch: found on a fine grid as the reference). */
static void test_extrema_refined_peak(void **state)
{
    (void)state;
    const double fn = 1.45, zeta = 0.15;
    double f[EXT_N], y[EXT_N];
    unsigned char use[EXT_N];
    oscillator_curve(f, y, use);
    double peak = fn / sqrt(1.0 - 2.0 * zeta * zeta);
    double best = 0.0, fbest = 0.0;
    for (double x = 1.0; x < 2.0; x += 1e-5) {
        double r = x / fn;
        double v = r * r / hypot(1.0 - r * r, 2.0 * zeta * r) *
                   hypot(1.0 - pow(x / 5.0, 2), 0.02 * x / 5.0);
        if (v > best) {
            best = v;
            fbest = x;
        }
    }
    assert_true(fabs(fbest - peak) < 0.05); /* the notch moves it only slightly */
    assert_close(first_peak(f, y, use, 0.8, 20.0, 3.0), fbest, 0.01);
    /* Without refinement: the bin itself, with its value and prominence. */
    mrs_extremum e;
    assert_int_equal(mrs_find_extrema(f, y, use, EXT_N, 0.8, 20.0, +1, 3.0, 0, MRS_EXTREMA_FIRST,
                                      &e, 1),
                     1);
    assert_true(e.f == f[e.bin] && e.y == y[e.bin]);
    assert_true(fabs(e.f - fbest) <= EXT_DF);
    assert_true(e.prominence_db > 3.0);
}

/* The vertex of a parabola in dB is found exactly, off the grid. */
static void test_extrema_parabola_exact(void **state)
{
    (void)state;
    double f[9], y[9];
    for (size_t k = 0; k < 9; k++) {
        f[k] = 1.0 + 0.5 * (double)k;
        double d = f[k] - 2.8;
        y[k] = pow(10.0, -2.0 * d * d / 20.0); /* 20 log10 y = -2 (f - 2.8)^2 */
    }
    mrs_extremum e;
    assert_int_equal(mrs_find_extrema(f, y, NULL, 9, 0.0, 10.0, +1, 0.5, 1, MRS_EXTREMA_FIRST,
                                      &e, 1),
                     1);
    assert_close(e.f, 2.8, 1e-12);
    assert_int_equal(e.bin, 4); /* 3.0 Hz, the highest bin */
}

/* The prominence rule: a 1 dB bump below the resonance is not one at 3 dB,
 * but is one at 0.5 dB. */
static void test_extrema_prominence(void **state)
{
    (void)state;
    double f[EXT_N], y[EXT_N];
    unsigned char use[EXT_N];
    oscillator_curve(f, y, use);
    double ref = first_peak(f, y, use, 0.8, 20.0, 3.0);
    size_t kb = (size_t)(0.95 / EXT_DF);
    y[kb] = y[kb + 1] * 1.12; /* 0.98 dB above the higher neighbour */
    assert_close(first_peak(f, y, use, 0.8, 20.0, 3.0), ref, 1e-12);
    double fp = first_peak(f, y, use, 0.8, 20.0, 0.5);
    assert_true(fabs(fp - f[kb]) < EXT_DF);
    /* The bump's prominence is its height above the higher of the lowest
     * levels on either side: the valley towards the resonance. */
    mrs_extremum e;
    mrs_find_extrema(f, y, use, EXT_N, 0.8, 20.0, +1, 0.5, 0, MRS_EXTREMA_FIRST, &e, 1);
    assert_int_equal(e.bin, kb);
    assert_close(e.prominence_db, 20.0 * log10(y[kb] / y[kb + 1]), 1e-9);
}

/* The use mask: skipping the peak bin moves the estimate but still finds
 * the peak from its neighbours; a masked bin is never reported. */
static void test_extrema_use_mask(void **state)
{
    (void)state;
    double f[EXT_N], y[EXT_N];
    unsigned char use[EXT_N];
    oscillator_curve(f, y, use);
    double ref = first_peak(f, y, use, 0.8, 20.0, 3.0);
    mrs_extremum e;
    mrs_find_extrema(f, y, use, EXT_N, 0.8, 20.0, +1, 3.0, 0, MRS_EXTREMA_FIRST, &e, 1);
    size_t kp = e.bin;
    use[kp] = 0;
    double fp = first_peak(f, y, use, 0.8, 20.0, 3.0);
    assert_true(fabs(fp - ref) < 2 * EXT_DF);
    mrs_find_extrema(f, y, use, EXT_N, 0.8, 20.0, +1, 3.0, 0, MRS_EXTREMA_FIRST, &e, 1);
    assert_true(e.bin != kp);
    /* Bins with y <= 0 or not finite are skipped like masked ones. */
    use[kp] = 1;
    double keep = y[kp];
    y[kp] = 0.0;
    assert_close(first_peak(f, y, use, 0.8, 20.0, 3.0), fp, 1e-12);
    y[kp] = NAN;
    assert_close(first_peak(f, y, use, 0.8, 20.0, 3.0), fp, 1e-12);
    y[kp] = keep;
}

/* The minimum (anti-resonance) near 5 Hz, as −dB maxima. */
static void test_extrema_minima(void **state)
{
    (void)state;
    double f[EXT_N], y[EXT_N];
    unsigned char use[EXT_N];
    oscillator_curve(f, y, use);
    mrs_extremum mins[4];
    size_t nm = mrs_find_extrema(f, y, use, EXT_N, 0.8, 20.0, -1, 3.0, 1, MRS_EXTREMA_FIRST, mins,
                                 4);
    assert_int_equal(nm, 1);
    assert_close(mins[0].f, 5.0, 0.05);
    /* The bin is the lowest of its neighbourhood. */
    size_t k = mins[0].bin;
    assert_true(y[k] < y[k - 1] && y[k] <= y[k + 1]);
    assert_true(mins[0].prominence_db > 20.0);
    /* Nothing in a monotonic range: no maximum in 10-20 Hz. */
    assert_true(isnan(first_peak(f, y, use, 10.0, 20.0, 3.0)));
}

/* More extrema than fit: the count is of all that qualify; FIRST keeps the
 * lowest-frequency ones, PROMINENT the most prominent, both in frequency
 * order. */
static void test_extrema_keep_prominent_overflow(void **state)
{
    (void)state;
    /* Peaks at 1..8 Hz of heights (dB above a flat floor) 3, 9, 5, 12, 4, 8, 6, 10. */
    static const double H[8] = {3, 9, 5, 12, 4, 8, 6, 10};
    double f[81], y[81];
    for (size_t k = 0; k < 81; k++) {
        f[k] = 0.1 * (double)k;
        double db = 0.0;
        for (int j = 0; j < 8; j++)
            if (k == (size_t)(10 * (j + 1)))
                db = H[j];
        y[k] = pow(10.0, db / 20.0);
    }
    mrs_extremum e[3];
    size_t n = mrs_find_extrema(f, y, NULL, 81, 0.0, 8.05, +1, 2.0, 0, MRS_EXTREMA_PROMINENT, e,
                                3);
    assert_int_equal(n, 7); /* the 8 Hz peak is the range's last bin: no right neighbour */
    /* The three most prominent of 1..7 Hz: 12 (4 Hz), 9 (2 Hz), 8 (6 Hz). */
    assert_close(e[0].f, 2.0, 1e-12);
    assert_close(e[1].f, 4.0, 1e-12);
    assert_close(e[2].f, 6.0, 1e-12);
    assert_close(e[1].prominence_db, 12.0, 1e-9);
    n = mrs_find_extrema(f, y, NULL, 81, 0.0, 8.05, +1, 2.0, 0, MRS_EXTREMA_FIRST, e, 3);
    assert_int_equal(n, 7);
    assert_close(e[0].f, 1.0, 1e-12);
    assert_close(e[2].f, 3.0, 1e-12);
    /* A count only (no output). */
    assert_int_equal(mrs_find_extrema(f, y, NULL, 81, 0.0, 8.05, +1, 2.0, 0,
                                      MRS_EXTREMA_PROMINENT, NULL, 0),
                     7);
    /* The minimum prominence drops the small ones: 3 and 4 dB go at 4.5 dB. */
    assert_int_equal(mrs_find_extrema(f, y, NULL, 81, 0.0, 8.05, +1, 4.5, 0, MRS_EXTREMA_FIRST,
                                      NULL, 0),
                     5);
}

/* The ends of the range: an extremum needs a usable bin on each side; the
 * bounds are inclusive; prominence is measured within the range only. */
static void test_extrema_range_edges(void **state)
{
    (void)state;
    double f[7] = {0, 1, 2, 3, 4, 5, 6}, y[7];
    static const double DB[7] = {0, 6, 0, 12, 0, 30, 0};
    for (size_t k = 0; k < 7; k++)
        y[k] = pow(10.0, DB[k] / 20.0);
    mrs_extremum e[4];
    /* [1, 5]: the peaks at 1 and 5 Hz are the range's ends, only 3 Hz is one. */
    size_t n = mrs_find_extrema(f, y, NULL, 7, 1.0, 5.0, +1, 1.0, 0, MRS_EXTREMA_FIRST, e, 4);
    assert_int_equal(n, 1);
    assert_close(e[0].f, 3.0, 0.0);
    /* [0, 6]: all three; the 30 dB peak at 5 Hz limits the 12 dB one's
     * prominence only through the valleys: 12 dB either way. */
    n = mrs_find_extrema(f, y, NULL, 7, 0.0, 6.0, +1, 1.0, 0, MRS_EXTREMA_FIRST, e, 4);
    assert_int_equal(n, 3);
    assert_close(e[1].prominence_db, 12.0, 1e-9);
    /* [0, 4]: the 30 dB peak outside does not count. */
    n = mrs_find_extrema(f, y, NULL, 7, 0.0, 4.0, +1, 1.0, 0, MRS_EXTREMA_FIRST, e, 4);
    assert_int_equal(n, 2);
    assert_close(e[1].f, 3.0, 0.0);
    /* A range with fewer than three usable bins, an empty range, NULL data. */
    assert_int_equal(mrs_find_extrema(f, y, NULL, 7, 2.5, 3.5, +1, 1.0, 0, MRS_EXTREMA_FIRST, e,
                                      4),
                     0);
    assert_int_equal(mrs_find_extrema(f, y, NULL, 7, 8.0, 9.0, +1, 1.0, 0, MRS_EXTREMA_FIRST, e,
                                      4),
                     0);
    assert_int_equal(mrs_find_extrema(NULL, y, NULL, 7, 0.0, 6.0, +1, 1.0, 0, MRS_EXTREMA_FIRST,
                                      e, 4),
                     0);
    assert_int_equal(mrs_find_extrema(f, y, NULL, 7, 0.0, 6.0, +1, 1.0, 0, MRS_EXTREMA_FIRST,
                                      NULL, 4),
                     0);
    /* A plateau: its first bin is the extremum (above the previous, not
     * below the next). */
    double yp[7] = {1, 2, 4, 4, 2, 1, 1};
    n = mrs_find_extrema(f, yp, NULL, 7, 0.0, 6.0, +1, 1.0, 0, MRS_EXTREMA_FIRST, e, 4);
    assert_int_equal(n, 1);
    assert_int_equal(e[0].bin, 2);
}

static void test_allocation_failure_every_n(void **state)
{
    (void)state;
    struct {
        const char *name;
        int (*fn)(void);
        int min_allocs;
    } sc[] = {{"butter", scen_butter, 2},
              {"decimator", scen_decimator, 3},
              {"harmrem", scen_harmrem, 4},
              {"f0est", scen_f0est, 5},
              {"xcorr", scen_xcorr, 5}};
    for (size_t s = 0; s < sizeof sc / sizeof sc[0]; s++) {
        int succeeded_at = -1;
        for (int n = 0; n < 100; n++) {
            fail_alloc_begin(n, FAIL_FROM);
            const int ok = sc[s].fn(); /* must not crash or leak (ASan/LSan checks) */
            fail_alloc_end();
            if (ok) {
                succeeded_at = n;
                break;
            }
        }
        if (succeeded_at < sc[s].min_allocs)
            fail_msg("%s: succeeded after %d allocations, expected >= %d", sc[s].name, succeeded_at,
                     sc[s].min_allocs);
    }
}

/* The generic compilation of the recursions (butter_kern.h with libm's fma)
 * gives the bits the library gives here, through each of its three entry
 * points: results do not depend on the processor. */
static void test_filter_bits_any_cpu(void **state)
{
    (void)state;
    const size_t n = 4001;
    rng_t g = {0x2545f4914f6cdd1dULL};
    double *x = dalloc(n), *zc = dalloc(n), *y = dalloc(n), *v = dalloc(n);
    for (size_t i = 0; i < n; i++) {
        x[i] = 100.0 * rng_normal(&g) + 40.0 * sin(0.003 * (double)i);
        zc[i] = 1e-3 * rng_normal(&g);
    }
    mrs_error e;
    const unsigned orders[] = {8, 5, 2};
    for (size_t o = 0; o < sizeof orders / sizeof orders[0]; o++) {
        mrs_butter *bw = mrs_butter_create(orders[o], MRS_LOWPASS, 120.0, 10000.0, &e);
        assert_non_null(bw);
        const size_t nsec = (orders[o] + 1) / 2;
        /* causal, from rest: mrs_butter_execute against kern_sosfilt */
        double zs[2 * 10] = {0};
        assert_int_equal(mrs_butter_execute(bw, x, y, n, &e), MRS_OK);
        kern_sosfilt(mrs_butter_sos(bw), nsec, zs, x, v, n);
        for (size_t i = 0; i < n; i++)
            if (!same_bits(y[i], v[i]))
                fail_msg("order %u causal sample %zu: %.17g, generic %.17g", orders[o], i, y[i],
                         v[i]);
        if (nsec == 4) { /* the four-section kernels */
            const size_t pad = mrs_butter_padlen(bw), m = n + 2 * pad;
            double *ref = dalloc(m), *gen = dalloc(m);
            mrs_butter_filtfilt_inplace(bw, x, n, ref);
            for (size_t i = 0; i < pad; i++) { /* the same odd extension */
                gen[i] = 2.0 * x[0] - x[pad - i];
                gen[pad + n + i] = 2.0 * x[n - 1] - x[n - 2 - i];
            }
            memcpy(gen + pad, x, n * sizeof *x);
            const double *zi = mrs_butter_zi(bw);
            double z[8];
            for (size_t i = 0; i < 8; i++)
                z[i] = zi[i] * gen[0];
            kern_sosfilt4_inplace(mrs_butter_sos(bw), z, gen, m, 1);
            for (size_t i = 0; i < 8; i++)
                z[i] = zi[i] * gen[m - 1];
            kern_sosfilt4_inplace(mrs_butter_sos(bw), z, gen, m, -1);
            for (size_t i = 0; i < m; i++)
                if (!same_bits(ref[i], gen[i]))
                    fail_msg("filtfilt sample %zu: %.17g, generic %.17g", i, ref[i], gen[i]);
            /* three compensated channels in lanes, every 10th sample kept */
            mrs_dsp_chan ch[3] = {{x, NULL, 0.0, 0.0}, {x, zc, 22208.0, 0.01}, {zc, NULL, 0, 0}};
            double *w1 = dalloc(mrs_butter_filtfilt_multi_work(bw, n));
            double *w2 = dalloc(mrs_butter_filtfilt_multi_work(bw, n));
            double *y1[3], *y2[3];
            for (size_t c = 0; c < 3; c++) {
                y1[c] = dalloc(n / 10);
                y2[c] = dalloc(n / 10);
            }
            const kern_filter f = {mrs_butter_sos(bw), zi, 4, pad};
            mrs_butter_filtfilt_multi(bw, 3, ch, n, 10, 3, n / 10, y1, w1);
            kern_filtfilt4(&f, 3, ch, n, 10, 3, n / 10, y2, w2);
            for (size_t c = 0; c < 3; c++) {
                for (size_t j = 0; j < n / 10; j++)
                    if (!same_bits(y1[c][j], y2[c][j]))
                        fail_msg("lanes channel %zu sample %zu: %.17g, generic %.17g", c, j,
                                 y1[c][j], y2[c][j]);
                free(y1[c]);
                free(y2[c]);
            }
            free(w1);
            free(w2);
            free(ref);
            free(gen);
        }
        mrs_butter_destroy(bw);
    }
    print_message("the generic compilation gives the same bits (this CPU: %s)\n",
                  mrs_dsp_have_fma() ? "AVX2 + FMA kernels" : "the generic ones");
    free(x);
    free(zc);
    free(y);
    free(v);
}

/* FFTW wisdom (dsp.h): a stable machine key, export and import back, and
 * refusals that leave FFTW as it was. */
static void test_wisdom_round_trip(void **state)
{
    (void)state;
    char k1[MRS_DSP_WISDOM_KEY_SIZE], k2[MRS_DSP_WISDOM_KEY_SIZE];
    mrs_dsp_wisdom_key(k1);
    mrs_dsp_wisdom_key(k2);
    assert_string_equal(k1, k2);
    assert_int_equal(strlen(k1), 16);
    assert_int_equal(strspn(k1, "0123456789abcdef"), 16);
    /* something planned, so the wisdom is not empty */
    mrs_error err;
    mrs_harmrem *h = mrs_harmrem_create(4800, 1000.0, &err);
    assert_non_null(h);
    char *w = mrs_dsp_wisdom_export(&err);
    assert_non_null(w);
    assert_memory_equal(w, "(fftw-", 6);
    assert_non_null(strstr(w, "fftw_wisdom"));
    assert_int_equal(mrs_dsp_wisdom_import(w, &err), MRS_OK);
    char *again = mrs_dsp_wisdom_export(&err);
    assert_non_null(again);
    assert_string_equal(w, again); /* importing what is known adds nothing */
    w[strlen(w) / 2] = '\0';       /* truncated */
    assert_int_equal(mrs_dsp_wisdom_import(w, &err), MRS_EINVAL);
    assert_non_null(strstr(err.msg, "FFTW wisdom: refused"));
    assert_int_equal(mrs_dsp_wisdom_import("(not wisdom at all)", &err), MRS_EINVAL);
    assert_int_equal(mrs_dsp_wisdom_import(NULL, &err), MRS_EINVAL);
    char *after = mrs_dsp_wisdom_export(&err);
    assert_non_null(after);
    assert_string_equal(after, again); /* refusals kept the wisdom as it was */
    mrs_free(w);
    mrs_free(again);
    mrs_free(after);
    mrs_harmrem_destroy(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_butter_sos_vs_scipy),
        cmocka_unit_test(test_fft_size),
        cmocka_unit_test(test_butter_magnitude_analytic),
        cmocka_unit_test(test_butter_response_phase_vs_filter),
        cmocka_unit_test(test_filters_vs_scipy),
        cmocka_unit_test(test_filtfilt_multi_equals_single),
        cmocka_unit_test(test_decimator_multi_equals_single),
        cmocka_unit_test(test_filtfilt_zero_phase_passband),
        cmocka_unit_test(test_decimate_10k_to_1k),
        cmocka_unit_test(test_harmonic_removal_periodic),
        cmocka_unit_test(test_harmonic_removal_off_bin),
        cmocka_unit_test(test_f0_estimation),
        cmocka_unit_test(test_correlation),
        cmocka_unit_test(test_butter_bad_input),
        cmocka_unit_test(test_decimator_bad_input),
        cmocka_unit_test(test_harmrem_bad_input),
        cmocka_unit_test(test_f0est_bad_input),
        cmocka_unit_test(test_correlation_bad_input),
        cmocka_unit_test(test_extrema_refined_peak),
        cmocka_unit_test(test_extrema_parabola_exact),
        cmocka_unit_test(test_extrema_prominence),
        cmocka_unit_test(test_extrema_use_mask),
        cmocka_unit_test(test_extrema_minima),
        cmocka_unit_test(test_extrema_keep_prominent_overflow),
        cmocka_unit_test(test_extrema_range_edges),
        cmocka_unit_test(test_allocation_failure_every_n),
        cmocka_unit_test(test_wisdom_round_trip),
        cmocka_unit_test(test_filter_bits_any_cpu),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    fftw_cleanup();
    return rc;
}
