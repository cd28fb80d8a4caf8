/* The identification pipeline with several outputs (issue 12): m inputs and
 * p outputs in one pass give what p one-output passes give, to the bit; the
 * paths are numbered as H (j = b·p + o); the H of known linear paths comes
 * out analytically; the outputs are checked and named; frf.csv holds every
 * path and reads back. */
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
#include <unistd.h>

#include "mrsusp/frf.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"

#define PI 3.14159265358979323846
#define FS 1000.0
#define N 60000 /* 60 s at 1 kHz: no decimation, ~13 Welch segments */
#define DELAY 3 /* samples of pure delay on the second input's paths */

/* Two independent wide-band inputs u1 [N], u2 [N] and three outputs, each a
 * known linear combination: y_o(t) = g[o][0] u1(t) + g[o][1] u2(t - d_o),
 * d_o = 0 for the first two outputs and DELAY for the third. Then
 * H_{o,b} = g[o][b] e^{-j2πf d_o/fs} (noise-free: coherence 1 up to the
 * windowing leakage of the delay). */
static const double G[3][2] = {{2.0, -0.5}, {0.25, 1.5}, {0.0, -1.0}};
static const size_t D[3] = {0, 0, DELAY};

static mrs_recording *synthetic(void)
{
    mrs_error e;
    mrs_recording *rec = mrs_recording_create(FS, N, &e);
    assert_non_null(rec);
    double *u1, *u2, *y[3];
    assert_int_equal(mrs_recording_add_channel(rec, "u1", "N", NULL, &u1, &e), MRS_OK);
    assert_int_equal(mrs_recording_add_channel(rec, "u2", "N", NULL, &u2, &e), MRS_OK);
    const char *names[3] = {"y1", "y2", "y3"};
    const char *units[3] = {"m/s^2", "m/s^2", ""};
    for (int o = 0; o < 3; o++)
        assert_int_equal(mrs_recording_add_channel(rec, names[o], units[o], NULL, &y[o], &e),
                         MRS_OK);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 12);
    for (size_t i = 0; i < N; i++) {
        u1[i] = gsl_ran_gaussian(rng, 100.0);
        u2[i] = gsl_ran_gaussian(rng, 50.0);
    }
    for (size_t i = 0; i < N; i++)
        for (int o = 0; o < 3; o++)
            y[o][i] = G[o][0] * u1[i] + G[o][1] * (i >= D[o] ? u2[i - D[o]] : 0.0);
    gsl_rng_free(rng);
    return rec;
}

static void settings(mrs_ident_settings *s)
{
    mrs_ident_settings_default(s);
    s->inputs[0] = "u1";
    s->inputs[1] = "u2";
    s->n_inputs = 2;
    s->f0_source = MRS_F0_NONE;
    s->window_length = 0.0;
    s->welch.nperseg = 4096;
}

static mrs_ident_result *run(const mrs_recording *rec, const mrs_ident_settings *s)
{
    mrs_error e;
    mrs_ident_result *r = NULL;
    mrs_status st = mrs_identify(rec, NULL, s, &r, &e);
    if (st)
        fail_msg("identify: %s", e.msg);
    return r;
}

static void assert_same_doubles(const double *a, const double *b, size_t n, const char *what)
{
    if (memcmp(a, b, n * sizeof *a) != 0)
        fail_msg("%s differs", what);
}

/* p outputs in one run == p runs of one output, every number to the bit. */
static void test_outputs_equal_single_runs(void **state)
{
    (void)state;
    mrs_recording *rec = synthetic();
    mrs_ident_settings s;
    settings(&s);
    s.outputs[0] = "y1";
    s.outputs[1] = "y2";
    s.outputs[2] = "y3";
    s.n_outputs = 3;
    mrs_ident_result *all = run(rec, &s);
    const size_t m = 2, p = 3, nf = all->h1->nf, n = all->n;
    assert_int_equal(all->m, m);
    assert_int_equal(all->p, p);
    assert_int_equal(all->h1->p, p);
    assert_ptr_equal(all->output_name, all->output_names[0]);
    assert_string_equal(all->output_names[2], "y3");
    assert_string_equal(all->output_units[1], "m/s^2");
    assert_string_equal(all->output_units[2], "");
    for (size_t o = 0; o < p; o++) {
        mrs_ident_settings s1;
        settings(&s1);
        s1.output = s.outputs[o];
        mrs_ident_result *one = run(rec, &s1);
        assert_int_equal(one->p, 1);
        assert_int_equal(one->h1->nf, nf);
        for (size_t b = 0; b < m; b++) {
            const size_t j = b * p + o; /* the path's number in the p-output result */
            if (memcmp(all->h1->H + j * nf, one->h1->H + b * nf, nf * sizeof(double complex)))
                fail_msg("H of output %zu, input %zu differs", o, b);
            assert_int_equal(all->n_peaks[j], one->n_peaks[b]);
            assert_int_equal(all->n_minima[j], one->n_minima[b]);
            assert_memory_equal(all->peaks[j], one->peaks[b],
                                one->n_peaks[b] * sizeof(mrs_ident_extremum));
            assert_memory_equal(all->minima[j], one->minima[b],
                                one->n_minima[b] * sizeof(mrs_ident_extremum));
        }
        assert_same_doubles(all->h1->coherence + o * nf, one->h1->coherence, nf, "coherence");
        assert_same_doubles(all->h1->psd_out + o * nf, one->h1->psd_out, nf, "psd_out");
        assert_same_doubles(all->h1->psd_in, one->h1->psd_in, m * nf, "psd_in");
        assert_same_doubles(all->h1->cond, one->h1->cond, nf, "cond");
        assert_memory_equal(all->h1->valid, one->h1->valid, nf);
        assert_same_doubles(all->psd_before + (m + o) * nf, one->psd_before + m * nf, nf,
                            "psd_before of the output");
        assert_same_doubles(all->signal + (m + o) * n, one->signal + m * n, n,
                            "processed output");
        mrs_ident_result_free(one);
    }
    mrs_ident_result_free(all);
    mrs_recording_destroy(rec);
}

/* The known paths: the outputs without delay are pure gains of the inputs,
 * exact to rounding (1e-15 measured, 1e-9 asserted); the delayed output's paths carry the
 * H1 estimate's bias for a delay D over Welch segments of L samples, of
 * order D/L (3/4096 = 7e-4; 2.6e-3 measured): 5e-3. A path taken from the wrong output or
 * input is off by order 1. Coherence 1 within 1e-3 (the same leakage). */
static void test_outputs_known_paths(void **state)
{
    (void)state;
    mrs_recording *rec = synthetic();
    mrs_ident_settings s;
    settings(&s);
    s.outputs[0] = "y1";
    s.outputs[1] = "y2";
    s.outputs[2] = "y3";
    s.n_outputs = 3;
    mrs_ident_result *r = run(rec, &s);
    const mrs_h1_result *h = r->h1;
    double worst = 0, worst_gain = 0, worst_coh = 0;
    for (size_t k = 1; k < h->nf - 1; k++) {
        assert_true(h->valid[k]);
        for (size_t o = 0; o < 3; o++) {
            for (size_t b = 0; b < 2; b++) {
                double complex exact = G[o][b] * cexp(-I * 2.0 * PI * h->f[k] * (double)D[o] / FS);
                double complex got = h->H[(b * 3 + o) * h->nf + k];
                double scale = fabs(G[o][0]) + fabs(G[o][1]);
                if (D[o] == 0)
                    worst_gain = fmax(worst_gain, cabs(got - exact) / scale);
                else
                    worst = fmax(worst, cabs(got - exact) / scale);
            }
            worst_coh = fmax(worst_coh, fabs(1.0 - h->coherence[o * h->nf + k]));
        }
    }
    print_message("known paths: worst |H - exact|/sum|g| = %.3g (gains), %.3g (delayed), worst "
                  "|1 - coherence| = %.3g\n",
                  worst_gain, worst, worst_coh);
    assert_true(worst_gain < 1e-9);
    assert_true(worst < 5e-3);
    assert_true(worst_coh < 1e-3);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

static void test_outputs_settings(void **state)
{
    (void)state;
    mrs_ident_settings s;
    mrs_error e;
    const char *names[MRS_IDENT_MAX_OUTPUTS];
    settings(&s);
    assert_int_equal(mrs_ident_settings_outputs(&s, names), 1);
    assert_string_equal(names[0], "a_sf");
    s.outputs[0] = "y2";
    s.outputs[1] = "y1";
    s.n_outputs = 2;
    s.output = NULL; /* not used when outputs are given */
    assert_int_equal(mrs_ident_settings_outputs(&s, names), 2);
    assert_string_equal(names[1], "y1");
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_OK);
    s.outputs[1] = "y2";
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "outputs[1]"));
    s.outputs[1] = "";
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "outputs[1]"));
    s.outputs[1] = NULL;
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_EINVAL);
    s.n_outputs = MRS_IDENT_MAX_OUTPUTS + 1;
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "n_outputs"));
    s.n_outputs = 0;
    assert_int_equal(mrs_ident_settings_validate(&s, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "output"));

    /* A missing output is named; nothing is returned. */
    mrs_recording *rec = synthetic();
    settings(&s);
    s.outputs[0] = "y1";
    s.outputs[1] = "y_missing";
    s.n_outputs = 2;
    mrs_ident_result *r = (mrs_ident_result *)&s;
    assert_int_equal(mrs_identify(rec, NULL, &s, &r, &e), MRS_ENOTFOUND);
    assert_null(r);
    assert_non_null(strstr(e.msg, "y_missing"));
    mrs_recording_destroy(rec);
}

/* frf.csv of a p-output identification: every output named, every path's
 * columns, and it reads back into the same table. */
static void test_outputs_frf_file(void **state)
{
    (void)state;
    mrs_recording *rec = synthetic();
    mrs_ident_settings s;
    settings(&s);
    s.outputs[0] = "y1";
    s.outputs[1] = "y3";
    s.n_outputs = 2;
    mrs_ident_result *r = run(rec, &s);
    char dir[] = "/tmp/mrs_ident_outputs.XXXXXX";
    assert_non_null(mkdtemp(dir));
    mrs_output_options o;
    mrs_output_options_default(&o);
    o.figures = 0;
    mrs_error e;
    mrs_status st = mrs_ident_write_outputs(r, &s, rec, dir, &o, &e);
    if (st)
        fail_msg("write: %s", e.msg);
    char path[256];
    snprintf(path, sizeof path, "%s/frf.csv", dir);
    mrs_frf *t = NULL;
    st = mrs_frf_read(path, &t, &e);
    if (st)
        fail_msg("read back: %s", e.msg);
    assert_int_equal(t->m, 2);
    assert_int_equal(t->p, 2);
    assert_string_equal(t->output_names[0], "y1");
    assert_string_equal(t->output_names[1], "y3");
    assert_string_equal(t->output_units[0], "m/s^2");
    assert_string_equal(t->output_units[1], "");
    assert_int_equal(t->nf, r->h1->nf);
    for (size_t oo = 0; oo < 2; oo++)
        for (size_t b = 0; b < 2; b++)
            for (size_t k = 0; k < t->nf; k++)
                assert_true(t->H[mrs_frf_index(t, oo, b, k)] ==
                            r->h1->H[(b * 2 + oo) * r->h1->nf + k]);
    assert_memory_equal(t->coherence, r->h1->coherence, 2 * t->nf * sizeof(double));
    mrs_frf_free(t);
    const char *files[] = {"frf.csv", "summary.json"};
    for (size_t i = 0; i < 2; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        unlink(path);
    }
    rmdir(dir);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_outputs_equal_single_runs),
        cmocka_unit_test(test_outputs_known_paths),
        cmocka_unit_test(test_outputs_settings),
        cmocka_unit_test(test_outputs_frf_file),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
