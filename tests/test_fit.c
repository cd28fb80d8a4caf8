/* Model identification (SPEC §6): settings and bad input, the phase shift of
 * the exciters, frf.csv targets, and the recovery check — a recording
 * simulated with known altered parameters, fitted from the defaults, must
 * give each altered parameter back within 5 % and cut the |H| error at least
 * tenfold. Run with --slow for the full check (the paper's whole default
 * subset of nine parameters). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/fit.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/replay.h"
#include "mrsusp/sim.h"

/* ---- fixtures ------------------------------------------------------------- */

/* A short identification experiment: hold protocol at 2 kHz, 12 s recorded
 * after 3 s of settling, random front currents of the paper's config 2. */
static mrs_recording *simulate(const mrs_params *p, double phase_offset, double t_hold)
{
    mrs_sim_config cfg;
    mrs_sim_config_default(&cfg);
    cfg.protocol = MRS_PROTOCOL_HOLD;
    cfg.fs = 2000.0;
    cfg.t_hold = t_hold;
    cfg.settle_time = 3.0;
    cfg.record_truth = 0;
    cfg.phase_offset = phase_offset;
    mrs_recording *rec = NULL;
    mrs_error err = {0};
    mrs_status st = mrs_sim_run(p, &cfg, NULL, &rec, NULL, &err);
    if (st)
        fprintf(stderr, "simulate: %s\n", err.msg);
    assert_int_equal(st, MRS_OK);
    return rec;
}

/* Fit settings matching the fixture: its numerics (settle 3 s), a 10 s window. */
static void short_settings(mrs_fit_settings *s)
{
    mrs_fit_settings_default(s);
    s->sim.settle_time = 3.0;
    s->ident.window_length = 10.0;
}

/* The brief's alteration: c_us × 1.5, k_t_fr × 0.8, zeta_res × 2, g_res × 1.3. */
static void altered(mrs_params *p)
{
    mrs_params_default(p);
    for (int k = 0; k < 4; k++)
        p->c_us[k] *= 1.5;
    p->k_t[MRS_FR] *= 0.8;
    p->zeta_res *= 2.0;
    p->g_res *= 1.3;
}

typedef struct tmpdir {
    char path[64];
} tmpdir;

static void tmp_make(tmpdir *t)
{
    snprintf(t->path, sizeof t->path, "/tmp/mrs_test_fit_XXXXXX");
    assert_non_null(mkdtemp(t->path));
}

static void tmp_file(const tmpdir *t, const char *name, char *out, size_t n)
{
    snprintf(out, n, "%s/%s", t->path, name);
}

static void tmp_remove(const tmpdir *t, const char *const *names)
{
    char p[256];
    for (size_t i = 0; names[i]; i++) {
        tmp_file(t, names[i], p, sizeof p);
        unlink(p);
    }
    rmdir(t->path);
}

static const mrs_fit_var *find_var(const mrs_fit_result *r, const char *key)
{
    for (size_t i = 0; i < r->n_vars; i++)
        if (strcmp(r->vars[i].key, key) == 0)
            return &r->vars[i];
    fail_msg("no fitted variable '%s'", key);
    return NULL;
}

/* ---- settings and keys ---------------------------------------------------- */

/* The paper's subset by default; keys resolved, unknown and overlapping
 * ones named, the subset unchanged on error. */
static void test_fitted_keys(void **state)
{
    (void)state;
    mrs_fit_settings s;
    mrs_fit_settings_default(&s);
    assert_int_equal(s.n_params, 9);
    assert_string_equal(s.params[0].key, "c_ge");
    assert_string_equal(s.params[4].key, "k_t_fr");
    mrs_error err = {0};
    /* Unknown key: named. */
    assert_int_equal(mrs_fit_set_params(&s, "c_us,k_t_xx", &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "k_t_xx"));
    assert_int_equal(s.n_params, 9); /* unchanged on error */
    /* A group and one of its members overlap. */
    assert_int_equal(mrs_fit_set_params(&s, "c_us,c_us_fr", &err), MRS_EINVAL);
    assert_non_null(strstr(err.msg, "c_us_fr"));
    assert_int_equal(mrs_fit_set_params(&s, "k_t_fr,k_t_fr", &err), MRS_EINVAL);
    /* Groups of every kind resolve. */
    assert_int_equal(mrs_fit_set_params(&s, "c_us, g_z,m_ef,bw_gamma,k_t_fl", &err), MRS_OK);
    assert_int_equal(s.n_params, 5);
    assert_string_equal(s.params[1].key, "g_z");
}

/* Bounds "KEY=LO:HI", either side optional, for fitted keys only. */
static void test_bounds_syntax(void **state)
{
    (void)state;
    mrs_fit_settings s;
    mrs_fit_settings_default(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us, g_z,m_ef,bw_gamma,k_t_fl", &err), MRS_OK);
    assert_int_equal(mrs_fit_set_bounds(&s, "c_us=100:900", &err), MRS_OK);
    assert_true(s.params[0].lo == 100.0 && s.params[0].hi == 900.0);
    assert_int_equal(mrs_fit_set_bounds(&s, "c_us=:500", &err), MRS_OK);
    assert_true(isnan(s.params[0].lo) && s.params[0].hi == 500.0);
    assert_int_equal(mrs_fit_set_bounds(&s, "c_us=900:100", &err), MRS_EINVAL);
    assert_int_equal(mrs_fit_set_bounds(&s, "c_us=abc:100", &err), MRS_EINVAL);
    assert_int_equal(mrs_fit_set_bounds(&s, "zeta_res=0.01:1", &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "not among the fitted"));
    assert_int_equal(mrs_fit_set_bounds(&s, "nokey=1:2", &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "unknown parameter 'nokey'"));
}

/* Excluded bands "LO:HI[@r|@l]", HI may be inf; the paper's pair. */
static void test_excluded_bands(void **state)
{
    (void)state;
    mrs_fit_settings s;
    mrs_fit_settings_default(&s);
    mrs_error err = {0};
    size_t nb = s.n_bands;
    assert_int_equal(mrs_fit_add_band(&s, "14.5:18@l", &err), MRS_OK);
    assert_int_equal(s.bands[nb].paths, 2u);
    assert_int_equal(mrs_fit_add_band(&s, "21.5:inf@r", &err), MRS_OK);
    assert_true(isinf(s.bands[nb + 1].hi) && s.bands[nb + 1].paths == 1u);
    assert_int_equal(mrs_fit_add_band(&s, "3:5", &err), MRS_OK);
    assert_int_equal(s.bands[nb + 2].paths, 0u);
    assert_int_equal(mrs_fit_add_band(&s, "5:3", &err), MRS_EINVAL);
    assert_int_equal(mrs_fit_add_band(&s, "3:5@x", &err), MRS_EINVAL);
    assert_int_equal(mrs_fit_add_paper_bands(&s, &err), MRS_OK);
}

/* Optimiser names, case-insensitive; unknown ones refused. */
static void test_method_names(void **state)
{
    (void)state;
    mrs_error err = {0};
    mrs_fit_method m;
    assert_int_equal(mrs_fit_method_parse("LBFGS", &m, &err), MRS_OK);
    assert_int_equal(m, MRS_FIT_LBFGS);
    assert_int_equal(mrs_fit_method_parse("newton", &m, &err), MRS_EINVAL);
    mrs_fit_global g;
    assert_int_equal(mrs_fit_global_parse("crs2", &g, &err), MRS_OK);
    assert_string_equal(mrs_fit_global_name(g), "crs2");
}

/* ---- phase shift ---------------------------------------------------------- */

static void test_phase_offset(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    const double deltas[3] = {0.7, -2.5, 3.0};
    for (int i = 0; i < 3; i++) {
        mrs_recording *rec = simulate(&p, deltas[i], 2.0);
        double d = 99.0;
        mrs_error err = {0};
        assert_int_equal(mrs_fit_estimate_phase_offset(rec, &d, &err), MRS_OK);
        /* The simulator integrates the same linear frequency exactly: only
         * rounding remains. */
        assert_true(fabs(d - deltas[i]) < 1e-6);
        /* Without z_r_fl: named. */
        mrs_recording_remove(rec, "z_r_fl");
        assert_int_equal(mrs_fit_estimate_phase_offset(rec, &d, &err), MRS_ENOTFOUND);
        assert_non_null(strstr(err.msg, "z_r_fl"));
        mrs_recording_destroy(rec);
    }
}

/* ---- frf.csv targets ------------------------------------------------------ */

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* Read @p text as frf.csv into a target with the default settings. */
static mrs_status read_target(const char *text, mrs_fit_target **tg, mrs_error *err)
{
    tmpdir t;
    tmp_make(&t);
    char path[256];
    tmp_file(&t, "frf.csv", path, sizeof path);
    write_text(path, text);
    mrs_fit_settings s;
    mrs_fit_settings_default(&s);
    mrs_status st = mrs_fit_target_read(path, &s, tg, err);
    const char *names[] = {"frf.csv", NULL};
    tmp_remove(&t, names);
    return st;
}

/* As identify wrote it before the FRF module: metadata, SPEC §11 columns,
 * valid, an empty cond_S, no removed column (H real: re = |H|, im = 0). */
static void test_target_as_identify_wrote_it(void **state)
{
    (void)state;
    mrs_error err = {0};
    mrs_fit_target *tg = NULL;
    assert_int_equal(read_target("# fs = 1000\n# source = x.csv\n"
                                 "f_Hz,absH_F_mr_fr,argH_F_mr_fr_deg,reH_F_mr_fr,imH_F_mr_fr,"
                                 "absH_F_mr_fl,argH_F_mr_fl_deg,reH_F_mr_fl,imH_F_mr_fl,"
                                 "coherence,valid,cond_S\r\n"
                                 "0.5,1e-3,0,1e-3,0,2e-3,0,2e-3,0,0.9,1,3\r\n"
                                 "1.5,3e-3,0,3e-3,0,4e-3,0,4e-3,0,0.9,0,\r\n"
                                 "2.5,5e-3,0,5e-3,0,6e-3,0,6e-3,0,0.9,1,4\r\n",
                                 &tg, &err),
                     MRS_OK);
    assert_int_equal(tg->m, 2);
    assert_int_equal(tg->nf, 3);
    assert_true(tg->f[1] == 1.5 && tg->absH[1] == 3e-3 && tg->absH[3 + 2] == 6e-3);
    assert_int_equal(tg->valid[1], 0);
    assert_int_equal(tg->valid[2], 1);
    mrs_fit_target_free(tg);
}

/* Other input names: the b-th absH_* column; no valid column: all valid. */
static void test_target_other_input_names(void **state)
{
    (void)state;
    mrs_error err = {0};
    mrs_fit_target *tg = NULL;
    assert_int_equal(read_target("f_Hz [Hz],absH_ForceR,absH_ForceL\n1,1,2\n2,3,4\n", &tg, &err),
                     MRS_OK);
    assert_true(tg->absH[0] == 1 && tg->absH[2 + 1] == 4 && tg->valid[0] == 1);
    mrs_fit_target_free(tg);
}

/* No overlap with 1-25 Hz: a clear error stating the range. */
static void test_target_outside_band(void **state)
{
    (void)state;
    mrs_error err = {0};
    mrs_fit_target *tg = NULL;
    assert_int_equal(read_target("f_Hz,absH_F_mr_fr,absH_F_mr_fl\n30,1,1\n40,1,1\n50,1,1\n", &tg,
                                 &err),
                     MRS_ERANGE);
    assert_null(tg);
    assert_non_null(strstr(err.msg, "no valid frequency in the fitted band 1-25 Hz"));
    assert_non_null(strstr(err.msg, "30-50 Hz"));
}

/* Malformed: missing f_Hz; a non-number with its line and column; a
 * decreasing frequency; a missing path column. */
static void test_target_malformed(void **state)
{
    (void)state;
    mrs_error err = {0};
    mrs_fit_target *tg = NULL;
    assert_int_equal(read_target("freq,absH_a,absH_b\n1,1,1\n", &tg, &err), MRS_EFORMAT);
    assert_non_null(strstr(err.msg, "f_Hz"));
    assert_int_equal(read_target("f_Hz,absH_a,absH_b\n1,1,1\n2,x1,1\n", &tg, &err), MRS_EFORMAT);
    assert_non_null(strstr(err.msg, ":3:3:")); /* line 3, byte column 3 (io's reader) */
    assert_non_null(strstr(err.msg, "'absH_a'"));
    assert_int_equal(read_target("f_Hz,absH_a,absH_b\n2,1,1\n1,1,1\n", &tg, &err), MRS_EFORMAT);
    assert_non_null(strstr(err.msg, "does not increase"));
    assert_int_equal(read_target("f_Hz,absH_a\n2,1\n", &tg, &err), MRS_EFORMAT);
    assert_non_null(strstr(err.msg, "path 2"));
    assert_null(tg);
}

/* A file that cannot be opened is an I/O error (fit.h), with or without an
 * error record. */
static void test_target_missing_file(void **state)
{
    (void)state;
    mrs_fit_settings s;
    mrs_fit_settings_default(&s);
    mrs_error err = {0};
    mrs_fit_target *tg = NULL;
    assert_int_equal(mrs_fit_target_read("/nonexistent/frf.csv", &s, &tg, &err), MRS_EIO);
    assert_non_null(strstr(err.msg, "/nonexistent/frf.csv"));
    assert_int_equal(mrs_fit_target_read("/nonexistent/frf.csv", &s, &tg, NULL), MRS_EIO);
    assert_int_equal(mrs_fit_target_read(NULL, &s, &tg, NULL), MRS_EINVAL);
    assert_int_equal(mrs_fit_target_read("x.csv", NULL, &tg, NULL), MRS_EINVAL);
    assert_null(tg);
}

/* A table in memory: |H| of the named inputs (in the fit's order, whatever
 * the table's), of the output the pipeline names when there are several. */
static void test_target_from_frf_table(void **state)
{
    (void)state;
    mrs_frf *t = NULL;
    mrs_error err = {0};
    assert_int_equal(mrs_frf_alloc(2, 2, 3, &t, &err), MRS_OK);
    assert_int_equal(mrs_frf_set_input(t, 0, "F_mr_fl", "N", &err), MRS_OK);
    assert_int_equal(mrs_frf_set_input(t, 1, "F_mr_fr", "N", &err), MRS_OK);
    assert_int_equal(mrs_frf_set_output(t, 0, "a_x", "m/s^2", &err), MRS_OK);
    assert_int_equal(mrs_frf_set_output(t, 1, "a_sf", "m/s^2", &err), MRS_OK);
    for (size_t k = 0; k < 3; k++) {
        t->f[k] = 1.0 + (double)k;
        for (size_t o = 0; o < 2; o++)
            for (size_t b = 0; b < 2; b++)
                t->H[mrs_frf_index(t, o, b, k)] = (double)(100 * o + 10 * b + k) * I;
    }
    t->valid[2] = 0;
    mrs_fit_settings s;
    mrs_fit_settings_default(&s);
    mrs_fit_target *g = NULL;
    assert_int_equal(mrs_fit_target_from_frf(t, &s, &g, &err), MRS_OK);
    assert_int_equal(g->m, 2);
    /* Path 0 is F_mr_fr (the table's input 1), output a_sf (its output 1). */
    assert_true(g->absH[0] == 110.0 && g->absH[3 + 1] == 101.0);
    assert_true(g->valid[2] == 0 && g->valid[0] == 1);
    assert_string_equal(g->source, "target");
    mrs_fit_target_free(g);
    s.ident.output = "a_z";
    assert_int_equal(mrs_fit_target_from_frf(t, &s, &g, &err), MRS_EFORMAT);
    assert_non_null(strstr(err.msg, "'a_z'"));
    assert_int_equal(mrs_fit_target_from_frf(NULL, &s, &g, NULL), MRS_EINVAL);
    assert_null(g);
    mrs_frf_free(t);
}

/* ---- bad input: clear errors, nothing run --------------------------------- */

/* The bad-input tests share a 1 s recording of the defaults. */
static int setup_bad_input(void **state)
{
    mrs_params p;
    mrs_params_default(&p);
    *state = simulate(&p, 0.0, 1.0);
    return 0;
}

static int teardown_recording(void **state)
{
    mrs_recording_destroy(*state);
    return 0;
}

static void bad_input_settings(mrs_fit_settings *s)
{
    short_settings(s);
    s->ident.window_length = 0.5;
}

/* Bounds that exclude the start point, of the wrong sign, or that a
 * group's members cannot share; a zero start value. */
static void test_bounds_exclude_start(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_fit_settings s;
    bad_input_settings(&s);
    mrs_error err = {0};
    mrs_fit_result *res = (mrs_fit_result *)(uintptr_t)1;
    assert_int_equal(mrs_fit_set_params(&s, "c_us,k_t_fr", &err), MRS_OK);
    assert_int_equal(mrs_fit_set_bounds(&s, "c_us=400:900", &err), MRS_OK);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ERANGE);
    assert_non_null(strstr(err.msg, "exclude its start value 300"));
    assert_non_null(strstr(err.msg, "c_us_fr"));
    assert_int_equal(mrs_fit_run(rec, &p, NULL, &s, &res, &err), MRS_ERANGE);
    assert_null(res);
    assert_int_equal(mrs_fit_set_bounds(&s, "c_us=-1:900", &err), MRS_OK);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ERANGE);
    assert_non_null(strstr(err.msg, "> 0"));
    /* A group whose members cannot share the bounds' factor range: k_t. */
    assert_int_equal(mrs_fit_set_params(&s, "k_t", &err), MRS_OK);
    assert_int_equal(mrs_fit_set_bounds(&s, "k_t=72000:100000", &err), MRS_OK);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ERANGE);
    assert_non_null(strstr(err.msg, "k_t_f"));
    /* A zero start value cannot be varied in log space. */
    mrs_params p0 = p;
    p0.g_res = 0.0;
    assert_int_equal(mrs_fit_set_params(&s, "g_res", &err), MRS_OK);
    assert_int_equal(mrs_fit_validate(rec, &p0, NULL, &s, &err), MRS_ERANGE);
    assert_non_null(strstr(err.msg, "g_res"));
    assert_int_equal(mrs_fit_set_params(&s, "c_us", &err), MRS_OK);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_OK);
}

/* A copy of @p rec without the channels of the NULL-terminated @p drop. */
static mrs_recording *copy_without(const mrs_recording *rec, const char *const *drop)
{
    mrs_error err = {0};
    mrs_recording *copy =
        mrs_recording_create(mrs_recording_fs(rec), mrs_recording_length(rec), &err);
    assert_non_null(copy);
    for (size_t k = 0; k < mrs_recording_channel_count(rec); k++) {
        const char *name = mrs_recording_channel_name(rec, k);
        int keep = 1;
        for (size_t j = 0; drop[j]; j++)
            keep &= strcmp(name, drop[j]) != 0;
        if (keep)
            assert_int_equal(mrs_recording_add_channel(copy, name,
                                                       mrs_recording_channel_unit(rec, k),
                                                       mrs_recording_channel_data_const(rec, k),
                                                       NULL, &err),
                             MRS_OK);
    }
    for (size_t k = 0; k < mrs_recording_meta_count(rec); k++)
        assert_int_equal(mrs_recording_set_meta(copy, mrs_recording_meta_key(rec, k),
                                                mrs_recording_meta_value(rec, k), &err),
                         MRS_OK);
    return copy;
}

/* A recording without currents: named, with the fit's need. */
static void test_missing_drive_channel(void **state)
{
    static const char *const DROP[] = {"i_fl", NULL};
    mrs_recording *rec = copy_without(*state, DROP);
    mrs_params p;
    mrs_params_default(&p);
    mrs_fit_settings s;
    bad_input_settings(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us", &err), MRS_OK);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "i_fl"));
    assert_non_null(strstr(err.msg, "measured front currents"));
    mrs_fit_result *res = (mrs_fit_result *)(uintptr_t)1;
    assert_int_equal(mrs_fit_run(rec, &p, NULL, &s, &res, &err), MRS_ENOTFOUND);
    assert_null(res);
    mrs_recording_destroy(rec);
}

/* Its own target needs the pipeline's channels. */
static void test_own_target_needs_pipeline_channels(void **state)
{
    static const char *const DROP1[] = {"a_sf", NULL}, *const DROP2[] = {"a_sf", "F_sa_fr", NULL};
    mrs_params p;
    mrs_params_default(&p);
    mrs_fit_settings s;
    bad_input_settings(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us", &err), MRS_OK);
    mrs_recording *rec = copy_without(*state, DROP1);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "a_sf"));
    mrs_recording_destroy(rec);
    rec = copy_without(*state, DROP2);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "F_sa_fr"));
    mrs_recording_destroy(rec);
}

/* A target with no bin in the band (built in memory); with a frf target,
 * the recording only has to drive the model. */
static void test_target_band_checked(void **state)
{
    static const char *const DROP[] = {"a_sf", "F_sa_fr", NULL};
    mrs_recording *rec = copy_without(*state, DROP);
    mrs_params p;
    mrs_params_default(&p);
    mrs_fit_settings s;
    bad_input_settings(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us", &err), MRS_OK);
    mrs_fit_target tg = {0};
    double f[3] = {30, 40, 50}, a[6] = {1, 1, 1, 1, 1, 1};
    unsigned char v[3] = {1, 1, 1};
    tg.m = 2;
    tg.nf = 3;
    tg.f = f;
    tg.absH = a;
    tg.valid = v;
    tg.source = (char *)"mem";
    assert_int_equal(mrs_fit_validate(rec, &p, &tg, &s, &err), MRS_ERANGE);
    assert_non_null(strstr(err.msg, "no valid frequency"));
    f[0] = 2;
    assert_int_equal(mrs_fit_validate(rec, &p, &tg, &s, &err), MRS_OK);
    mrs_recording_destroy(rec);
}

/* Bad settings are named. */
static void test_bad_settings_named(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_fit_settings s;
    bad_input_settings(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us", &err), MRS_OK);
    s.starts = 0;
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_EINVAL);
    assert_non_null(strstr(err.msg, "starts"));
}

/* Statuses do not depend on the error record: a failure deep inside (the
 * target's identification, whose message gets a prefix) is returned as it
 * is without one too. */
static void test_status_without_error_record(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_fit_settings s;
    bad_input_settings(&s);
    assert_int_equal(mrs_fit_set_params(&s, "c_us", NULL), MRS_OK);
    mrs_fit_result *res = (mrs_fit_result *)(uintptr_t)1;
    s.ident.window_length = 100.0; /* longer than the recording */
    mrs_error err = {0};
    assert_int_equal(mrs_fit_run(rec, &p, NULL, &s, &res, &err), MRS_ESHORT);
    assert_non_null(strstr(err.msg, "identification of the target recording"));
    res = (mrs_fit_result *)(uintptr_t)1;
    assert_int_equal(mrs_fit_run(rec, &p, NULL, &s, &res, NULL), MRS_ESHORT);
    assert_null(res);
    s.ident.window_length = 0.5;
    s.bound_factor = 0.5;
    assert_int_equal(mrs_fit_run(rec, &p, NULL, &s, &res, NULL), MRS_EINVAL);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, NULL), MRS_EINVAL);
    assert_null(res);
}

/* NULL arguments: MRS_EINVAL, never a crash (NULL settings used to be
 * dereferenced after they were refused). */
static void test_null_arguments(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_recording *rec = simulate(&p, 0.0, 1.0);
    mrs_fit_settings s;
    bad_input_settings(&s);
    mrs_fit_result *res = (mrs_fit_result *)(uintptr_t)1;
    mrs_error err = {0};
    assert_int_equal(mrs_fit_run(rec, &p, NULL, NULL, &res, &err), MRS_EINVAL);
    assert_null(res);
    assert_non_null(strstr(err.msg, "settings"));
    res = (mrs_fit_result *)(uintptr_t)1;
    assert_int_equal(mrs_fit_run(rec, &p, NULL, NULL, &res, NULL), MRS_EINVAL);
    assert_null(res);
    assert_int_equal(mrs_fit_run(NULL, &p, NULL, &s, &res, NULL), MRS_EINVAL);
    assert_int_equal(mrs_fit_run(rec, NULL, NULL, &s, &res, NULL), MRS_EINVAL);
    assert_int_equal(mrs_fit_run(rec, &p, NULL, &s, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_fit_write_outputs(NULL, &s, "/tmp", NULL, NULL), MRS_EINVAL);
    mrs_fit_result_free(NULL);
    mrs_fit_target_free(NULL);
    mrs_recording_destroy(rec);
}

/* ---- recovery ------------------------------------------------------------- */

typedef struct stop_after {
    size_t n;
    size_t calls;
} stop_after;

static int stop_cb(const mrs_progress_info *pr, void *user)
{
    stop_after *sa = user;
    sa->calls++;
    assert_true(pr->total > 0);
    assert_non_null(strstr(pr->stage, "fit"));
    return pr->done >= sa->n;
}

static void check_recovery(const mrs_fit_result *r, const char *const *keys, const double *truth,
                           size_t n, int tenfold)
{
    for (size_t i = 0; i < n; i++) {
        const mrs_fit_var *v = find_var(r, keys[i]);
        double rel = v->factor / truth[i] - 1.0;
        printf("  %-9s true factor %.3f fitted %.6f (%+.3f %%)\n", keys[i], truth[i], v->factor,
               100.0 * rel);
        assert_true(fabs(rel) < 0.05);
    }
    printf("  error %.4g -> %.4g (%.3g x), %zu evaluations, %.1f s\n", r->error_before,
           r->error_after, r->error_before / r->error_after, r->evaluations, r->time_s);
    if (tenfold)
        assert_true(r->error_after * 10.0 <= r->error_before);
    else
        assert_true(r->error_after < r->error_before);
}

/* The brief's check at the default-suite size: the four altered parameters
 * fitted from the defaults, target = the recording's own identification. */
static void test_recovery(void **state)
{
    (void)state;
    mrs_params truth, start;
    altered(&truth);
    mrs_params_default(&start);
    mrs_recording *rec = simulate(&truth, 0.0, 12.0);
    mrs_fit_settings s;
    short_settings(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us,k_t_fr,zeta_res,g_res", &err), MRS_OK);
    mrs_fit_result *r = NULL;
    mrs_status st = mrs_fit_run(rec, &start, NULL, &s, &r, &err);
    if (st)
        fail_msg("%s", err.msg);
    static const char *const keys[] = {"c_us", "k_t_fr", "zeta_res", "g_res"};
    static const double fac[] = {1.5, 0.8, 2.0, 1.3};
    check_recovery(r, keys, fac, 4, 1);
    /* The group moved all four corners together. */
    const mrs_fit_var *v = find_var(r, "c_us");
    assert_int_equal(v->n_members, 4);
    for (int k = 0; k < 4; k++)
        assert_true(r->fitted.c_us[k] == v->fitted[k] && v->start[k] == 300.0);
    assert_true(r->fitted.k_t[MRS_FL] == start.k_t[MRS_FL]); /* not fitted: untouched */
    assert_int_equal(r->drive, MRS_DRIVE_ROAD); /* the recording has z_r: the measured road */
    assert_null(r->phase_source);
    assert_true(r->lead_in == 0.0); /* mrsusp's own recording: its own start */
    assert_false(r->interrupted);
    assert_int_equal(r->failed_evaluations, 0);
    /* Curves for the figure: the fitted one lies on the target where used. */
    size_t used = 0;
    for (size_t i = 0; i < r->m * r->nf; i++)
        if (r->used[i]) {
            used++;
            assert_true(fabs(log10(r->absH_fitted[i] / r->absH_target[i])) < 0.02);
        }
    assert_int_equal(used, r->n_bins);
    assert_true(used > 100);
    /* Harmonic bands are left out of the error. */
    for (size_t k = 0; k < r->nf; k++)
        if (fabs(r->f[k] - 11.9) < 0.3)
            assert_int_equal(r->used[k], 0);

    /* Outputs. */
    tmpdir t;
    tmp_make(&t);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.render = 0;
    oo.command = "test";
    assert_int_equal(mrs_fit_write_outputs(r, &s, t.path, &oo, &err), MRS_OK);
    char path[256];
    tmp_file(&t, "fitted.cfg", path, sizeof path);
    mrs_params back;
    mrs_params_default(&back);
    assert_int_equal(mrs_params_load(&back, path, &err), MRS_OK);
    assert_memory_equal(&back, &r->fitted, sizeof back);
    tmp_file(&t, "summary.json", path, sizeof path);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char buf[16384];
    size_t nr = fread(buf, 1, sizeof buf - 1, f);
    buf[nr] = '\0';
    fclose(f);
    assert_non_null(strstr(buf, "\"error_before\""));
    assert_non_null(strstr(buf, "\"error_after\""));
    assert_non_null(strstr(buf, "\"fitted\""));
    assert_non_null(strstr(buf, "\"c_us_rl\""));
    const char *names[] = {"fitted.cfg", "summary.json", "fit.csv", "fit.gp", NULL};
    for (size_t i = 2; names[i]; i++) {
        tmp_file(&t, names[i], path, sizeof path);
        assert_int_equal(access(path, R_OK), 0);
    }
    tmp_remove(&t, names);
    mrs_fit_result_free(r);
    mrs_recording_destroy(rec);
}

/* Target from a frf.csv with twice the FFT length of the simulation's
 * pipeline (bins at half the spacing: the simulated log|H| is interpolated
 * onto them); one parameter, gradient method with parallel finite
 * differences. */
static void test_frf_target_lbfgs(void **state)
{
    (void)state;
    mrs_params truth, start;
    mrs_params_default(&start);
    truth = start;
    truth.k_t[MRS_FR] *= 0.8;
    mrs_recording *rec = simulate(&truth, 0.0, 12.0);
    mrs_fit_settings s;
    short_settings(&s);
    mrs_error err = {0};
    /* The target: identified with a zero-padded FFT. */
    mrs_ident_settings is = s.ident;
    is.welch.nfft = 8192;
    mrs_ident_result *ir = NULL;
    assert_int_equal(mrs_identify(rec, &truth, &is, &ir, &err), MRS_OK);
    tmpdir t;
    tmp_make(&t);
    char path[256];
    tmp_file(&t, "frf.csv", path, sizeof path);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "# fs = 1000\nf_Hz,absH_F_mr_fr,absH_F_mr_fl,valid\n");
    size_t nf = ir->h1->nf;
    for (size_t k = 0; k < nf; k++)
        fprintf(f, "%.17g,%.17g,%.17g,%d\n", ir->h1->f[k], cabs(ir->h1->H[k]),
                cabs(ir->h1->H[nf + k]), ir->h1->valid[k]);
    fclose(f);
    mrs_ident_result_free(ir);
    mrs_fit_target *tg = NULL;
    assert_int_equal(mrs_fit_target_read(path, &s, &tg, &err), MRS_OK);
    /* The recording now only drives the model. */
    mrs_recording_remove(rec, "a_sf");
    assert_int_equal(mrs_fit_set_params(&s, "k_t_fr", &err), MRS_OK);
    s.method = MRS_FIT_LBFGS;
    s.maxeval = 120;
    mrs_fit_result *r = NULL;
    mrs_status st = mrs_fit_run(rec, &start, tg, &s, &r, &err);
    if (st)
        fail_msg("%s", err.msg);
    /* Interpolated bins: the error cannot vanish (its floor is the error at
     * the true parameters), but k_t_fr comes back. */
    static const char *const keys[] = {"k_t_fr"};
    static const double fac[] = {0.8};
    check_recovery(r, keys, fac, 1, 0);
    assert_int_equal(r->nf, tg->nf);
    mrs_fit_result *rt = NULL;
    s.maxeval = 1;
    assert_int_equal(mrs_fit_run(rec, &truth, tg, &s, &rt, &err), MRS_OK);
    printf("  error at the true parameters %.6g, fitted %.6g\n", rt->error_before, r->error_after);
    assert_true(r->error_after <= rt->error_before * 1.001);
    assert_true(r->error_before > 1.2 * rt->error_before);
    mrs_fit_result_free(rt);
    mrs_fit_result_free(r);
    mrs_fit_target_free(tg);
    const char *names[] = {"frf.csv", NULL};
    tmp_remove(&t, names);
    mrs_recording_destroy(rec);
}

/* Simulating at half the recording's rate (every 2nd measured input sample):
 * the pipeline brings both to the same analysis rate; k_t_fr comes back. */
static void test_sim_decimate(void **state)
{
    (void)state;
    mrs_params truth, start;
    mrs_params_default(&start);
    truth = start;
    truth.k_t[MRS_FR] *= 0.8;
    mrs_recording *rec = simulate(&truth, 0.0, 12.0);
    mrs_fit_settings s;
    short_settings(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "k_t_fr", &err), MRS_OK);
    s.sim_decimate = 2;
    mrs_fit_result *r = NULL;
    mrs_status st = mrs_fit_run(rec, &start, NULL, &s, &r, &err);
    if (st)
        fail_msg("%s", err.msg);
    assert_true(r->sim_fs == 1000.0);
    static const char *const keys[] = {"k_t_fr"};
    static const double fac[] = {0.8};
    check_recovery(r, keys, fac, 1, 1);
    mrs_fit_result_free(r);
    s.sim_decimate = 1001;
    assert_int_equal(mrs_fit_validate(rec, &start, NULL, &s, &err), MRS_EINVAL);
    assert_non_null(strstr(err.msg, "decimation"));
    /* Automatic (0, the default): twice the analysis rate. */
    s.sim_decimate = 0;
    assert_int_equal(mrs_fit_validate(rec, &start, NULL, &s, &err), MRS_OK);
    s.ident.fs_target = 1000.0;
    assert_int_equal(mrs_fit_sim_decimate(&s, 10000.0), 5);
    assert_int_equal(mrs_fit_sim_decimate(&s, 9999.0), 4);
    assert_int_equal(mrs_fit_sim_decimate(&s, 2000.0), 1);
    assert_int_equal(mrs_fit_sim_decimate(&s, 400.0), 1);
    s.ident.fs_target = 500.0;
    assert_int_equal(mrs_fit_sim_decimate(&s, 10000.0), 10);
    s.sim_decimate = 3;
    assert_int_equal(mrs_fit_sim_decimate(&s, 10000.0), 3);
    mrs_recording_destroy(rec);
}

/* The determinism and stopping tests share a 6 s recording with
 * zeta_res x 1.5 and a phase shift of 0.3 rad. */
static int setup_runs(void **state)
{
    mrs_params truth;
    mrs_params_default(&truth);
    truth.zeta_res *= 1.5;
    *state = simulate(&truth, 0.3, 6.0);
    return 0;
}

static void run_settings(mrs_fit_settings *s)
{
    short_settings(s);
    s->ident.window_length = 5.0;
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(s, "zeta_res,g_res", &err), MRS_OK);
    s->starts = 2;
    s->maxeval = 12;
}

/* The same result with one thread as with two; the phase shift from z_r. */
static void test_deterministic_across_threads(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params start;
    mrs_params_default(&start);
    mrs_fit_settings s;
    run_settings(&s);
    mrs_error err = {0};
    mrs_fit_result *r1 = NULL, *r2 = NULL;
    s.threads = 1;
    assert_int_equal(mrs_fit_run(rec, &start, NULL, &s, &r1, &err), MRS_OK);
    s.threads = 2;
    assert_int_equal(mrs_fit_run(rec, &start, NULL, &s, &r2, &err), MRS_OK);
    assert_int_equal(r1->evaluations, r2->evaluations);
    assert_true(r1->error_after == r2->error_after);
    assert_memory_equal(&r1->fitted, &r2->fitted, sizeof r1->fitted);
    assert_true(r1->error_after < r1->error_before);
    assert_int_equal(r1->drive, MRS_DRIVE_ROAD);
    mrs_fit_result_free(r1);
    mrs_fit_result_free(r2);
}

/* A global stage first (CRS2, seeded): deterministic too, within budget. */
static void test_global_stage_deterministic(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params start;
    mrs_params_default(&start);
    mrs_fit_settings s;
    run_settings(&s);
    s.threads = 2;
    mrs_error err = {0};
    mrs_fit_result *g1 = NULL, *g2 = NULL;
    s.starts = 1;
    s.maxeval = 6;
    s.global = MRS_FIT_GLOBAL_CRS2;
    s.global_maxeval = 8;
    assert_int_equal(mrs_fit_run(rec, &start, NULL, &s, &g1, &err), MRS_OK);
    assert_int_equal(mrs_fit_run(rec, &start, NULL, &s, &g2, &err), MRS_OK);
    assert_true(g1->error_after == g2->error_after && g1->evaluations == g2->evaluations);
    assert_true(g1->evaluations <= 1 + 8 + 6);
    assert_true(g1->error_after <= g1->error_before);
    mrs_fit_result_free(g1);
    mrs_fit_result_free(g2);
}

/* Interrupt after 5 evaluations: MRS_EINTERRUPTED with the best so far. */
static void test_interrupt_keeps_best(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params start;
    mrs_params_default(&start);
    mrs_fit_settings s;
    run_settings(&s);
    s.threads = 2;
    mrs_error err = {0};
    stop_after sa = {5, 0};
    s.progress.fn = stop_cb;
    s.progress.user = &sa;
    s.starts = 1;
    s.maxeval = 100;
    mrs_fit_result *r3 = NULL;
    assert_int_equal(mrs_fit_run(rec, &start, NULL, &s, &r3, &err), MRS_EINTERRUPTED);
    assert_non_null(r3);
    assert_true(r3->interrupted);
    assert_true(r3->evaluations >= 5 && r3->evaluations <= 7);
    assert_true(r3->error_after <= r3->error_before);
    assert_true(sa.calls >= 5);
    assert_non_null(strstr(err.msg, "interrupted"));
    mrs_fit_result_free(r3);
}

/* A time limit stops without error, with the best point and the reason. */
static void test_time_limit(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params start;
    mrs_params_default(&start);
    mrs_fit_settings s;
    run_settings(&s);
    s.threads = 2;
    s.starts = 1;
    s.maxeval = 100;
    s.maxtime = 1e-9;
    mrs_error err = {0};
    mrs_fit_result *r5 = NULL;
    assert_int_equal(mrs_fit_run(rec, &start, NULL, &s, &r5, &err), MRS_OK);
    assert_string_equal(r5->stop_reason, "MAXTIME_REACHED");
    assert_false(r5->interrupted);
    assert_true(r5->evaluations <= 3);
    mrs_fit_result_free(r5);
}

/* Stopped during the start point: nothing to return. */
static void test_interrupt_during_start(void **state)
{
    const mrs_recording *rec = *state;
    mrs_params start;
    mrs_params_default(&start);
    mrs_fit_settings s;
    run_settings(&s);
    s.threads = 2;
    s.starts = 1;
    s.maxeval = 100;
    stop_after sa = {0, 0};
    s.progress.fn = stop_cb;
    s.progress.user = &sa;
    mrs_error err = {0};
    mrs_fit_result *r4 = (mrs_fit_result *)(uintptr_t)1;
    assert_int_equal(mrs_fit_run(rec, &start, NULL, &s, &r4, &err), MRS_EINTERRUPTED);
    assert_null(r4);
}


/* ---- the measured road (issue 14) ------------------------------------------ */

/* A 2 kHz hold recording without synchronisation dips, 20 s, from @p p with
 * exciter phase shift @p delta, cut by @p cut samples at its start (a real
 * car's recording starts at whatever phase its exciters have). */
static mrs_recording *cut_recording(const mrs_params *p, double delta, double dip, size_t cut)
{
    mrs_sim_config cfg;
    mrs_sim_config_default(&cfg);
    cfg.protocol = MRS_PROTOCOL_HOLD;
    cfg.fs = 2000.0;
    cfg.t_hold = 20.0;
    cfg.settle_time = 3.0;
    cfg.record_truth = 0;
    cfg.sync_dip = dip;
    cfg.phase_offset = delta;
    mrs_recording *rec = NULL, *out;
    mrs_error err = {0};
    assert_int_equal(mrs_sim_run(p, &cfg, NULL, &rec, NULL, &err), MRS_OK);
    out = mrs_recording_slice(rec, cut, mrs_recording_length(rec) - cut, &err);
    assert_non_null(out);
    mrs_recording_set_t0(out, 0.0);
    mrs_recording_destroy(rec);
    return out;
}

/* E at @p p itself (one evaluation), the window after the start transient. */
static double error_at(const mrs_recording *rec, const mrs_params *p, mrs_drive_source drive,
                       mrs_fit_result **keep)
{
    mrs_fit_settings s;
    short_settings(&s);
    s.ident.window_start = 4.0;
    s.ident.window_length = 15.0;
    s.maxeval = 1;
    s.drive = drive;
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us", &err), MRS_OK);
    mrs_fit_result *r = NULL;
    if (mrs_fit_run(rec, p, NULL, &s, &r, &err))
        fail_msg("%s", err.msg);
    const double E = r->error_before;
    if (keep)
        *keep = r;
    else
        mrs_fit_result_free(r);
    return E;
}

/* The check: a quarter period (42 samples at 2 kHz, 12 Hz) cut from
 * the start. Driven by the measured road the error at the true parameters is
 * at the identification's noise floor; the v0.1 drive (eq. 1 from the
 * frequencies, the eccentric at mid-stroke at the first sample) is not. */
static void test_cut_recording(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_recording *rec = cut_recording(&p, 0.0, 0.0, 42);
    mrs_fit_result *r = NULL;
    const double E_road = error_at(rec, &p, MRS_DRIVE_AUTO, &r);
    const double E_protocol = error_at(rec, &p, MRS_DRIVE_PROTOCOL, NULL);
    printf("  quarter period cut: E = %.3g with the measured road, %.3g with the v0.1 drive\n",
           E_road, E_protocol);
    assert_true(E_road <= 1e-6);
    assert_true(E_protocol > 1e-4);
    assert_int_equal(r->drive, MRS_DRIVE_ROAD);
    assert_non_null(strstr(r->drive_note, "z_r_fr, z_r_fl"));
    assert_true(r->lead_in == 5.0); /* a cut recording: the automatic lead-in */
    mrs_fit_result_free(r);
    mrs_recording_destroy(rec);
}

/* A recording whose exciters run 1.1 rad apart, with an amplitude 1.3 × A_rf
 * and the synchronisation dips, cut by an arbitrary 27 samples: fitted as
 * well as the original with its z_r; without z_r the phases and amplitudes
 * are estimated from the deflections, to 1 % and 1 deg. */
static void test_shifted_road(void **state)
{
    (void)state;
    mrs_params p, car;
    mrs_params_default(&p);
    car = p;
    car.A_rf *= 1.3;
    mrs_recording *rec = cut_recording(&car, 1.1, 0.4, 27);
    const double E_road = error_at(rec, &p, MRS_DRIVE_AUTO, NULL); /* A_rf of p is not used */
    mrs_recording_remove(rec, "z_r_fr");
    mrs_recording_remove(rec, "z_r_fl");
    mrs_fit_result *r = NULL;
    const double E_est = error_at(rec, &p, MRS_DRIVE_AUTO, &r);
    /* the truth at the cut: Θ_r = −π/2 + 2π·12·27/2000, Θ_l = Θ_r + 1.1 */
    const double th_r = -0.5 * MRS_PI + 2.0 * MRS_PI * 12.0 * 27.0 / 2000.0, th_l = th_r + 1.1;
    printf("  shifted road: E = %.3g (z_r), %.3g (estimated: %s)\n", E_road, E_est,
           r->drive_note);
    assert_true(E_road <= 1e-6);
    assert_true(E_est <= 1e-6);
    assert_int_equal(r->drive, MRS_DRIVE_ESTIMATE);
    assert_non_null(strstr(r->drive_note, "estimated from z_sa_fr, z_sa_fl"));
    for (int b = 0; b < 2; b++) {
        assert_true(fabs(r->drive_amplitude_m[b] / car.A_rf - 1.0) < 0.01);
        const double d = remainder(r->drive_phase_rad[b] - (b ? th_l : th_r), 2.0 * MRS_PI);
        assert_true(fabs(d) < MRS_PI / 180.0);
    }
    mrs_fit_result_free(r);
    mrs_recording_destroy(rec);
}

/* The recovery check of test_recovery on a cut recording, same tolerances. */
static void test_recovery_cut(void **state)
{
    (void)state;
    mrs_params truth, start;
    altered(&truth);
    mrs_params_default(&start);
    mrs_recording *rec = cut_recording(&truth, 0.0, 0.4, 42);
    mrs_fit_settings s;
    short_settings(&s);
    s.ident.window_start = 4.0;
    s.ident.window_length = 12.0;
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us,k_t_fr,zeta_res,g_res", &err), MRS_OK);
    mrs_fit_result *r = NULL;
    if (mrs_fit_run(rec, &start, NULL, &s, &r, &err))
        fail_msg("%s", err.msg);
    static const char *const keys[] = {"c_us", "k_t_fr", "zeta_res", "g_res"};
    static const double fac[] = {1.5, 0.8, 2.0, 1.3};
    check_recovery(r, keys, fac, 4, 1);
    mrs_fit_result_free(r);
    mrs_recording_destroy(rec);
}

/* What cannot drive the model is named, with what would. */
static void test_drive_refusals(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_recording *rec = cut_recording(&p, 0.0, 0.0, 0);
    mrs_fit_settings s;
    short_settings(&s);
    mrs_error err = {0};
    assert_int_equal(mrs_fit_set_params(&s, "c_us", &err), MRS_OK);
    mrs_recording_remove(rec, "z_r_fl");
    s.drive = MRS_DRIVE_ROAD;
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "z_r_fl"));
    s.drive = MRS_DRIVE_AUTO;
    mrs_recording_remove(rec, "f_exc_l");
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "'f_exc_r' without 'f_exc_l'"));
    mrs_recording_remove(rec, "f_exc_r");
    mrs_recording_remove(rec, "z_r_fr");
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "the road that drove the car is unknown"));
    s.lead_in = 1000.0;
    assert_int_equal(mrs_fit_validate(rec, &p, NULL, &s, &err), MRS_EINVAL);
    assert_non_null(strstr(err.msg, "lead_in"));
    mrs_drive_source ds;
    assert_int_equal(mrs_drive_source_parse("estimate", &ds, &err), MRS_OK);
    assert_int_equal(ds, MRS_DRIVE_ESTIMATE);
    assert_int_equal(mrs_drive_source_parse("measured", &ds, &err), MRS_EINVAL);
    assert_non_null(strstr(err.msg, "'measured'"));
    mrs_recording_destroy(rec);
}


/* ---- replay (issue 14) ------------------------------------------------------ */

static const mrs_replay_channel *replay_channel(const mrs_replay_result *r, const char *name)
{
    for (size_t k = 0; k < r->n_channels; k++)
        if (!strcmp(r->channels[k].name, name))
            return &r->channels[k];
    fail_msg("replay: no channel %s", name);
    return NULL;
}

/* A recording mrsusp made, replayed with its own parameters, is reproduced
 * to the integrator's tolerance (the road given sample by sample instead of
 * eq. 1: cubic Hermite between the 2 kHz samples); with other parameters it
 * is not, and the replay says by how much. */
static void test_replay(void **state)
{
    (void)state;
    mrs_params truth, other;
    altered(&truth);
    mrs_params_default(&other);
    mrs_recording *rec = simulate(&truth, 0.4, 6.0);
    mrs_replay_options o;
    mrs_replay_options_default(&o);
    mrs_recording *sim = NULL;
    mrs_replay_result r;
    mrs_error err = {0};
    if (mrs_replay_run(rec, &truth, &o, &sim, &r, &err))
        fail_msg("%s", err.msg);
    assert_int_equal(r.drive.source, MRS_DRIVE_ROAD);
    assert_true(r.drive.lead_in == 0.0); /* its own start */
    static const char *const OUT[5] = {"a_sf", "F_sa_fr", "F_sa_fl", "z_sa_fr", "z_sa_fl"};
    assert_int_equal(r.n_channels, 5); /* the fixture records no truth channels */
    for (int k = 0; k < 5; k++) {
        const mrs_replay_channel *c = replay_channel(&r, OUT[k]);
        printf("  replay, own parameters: %-8s nrmse %.3g, correlation %.12f\n", c->name,
               c->nrmse, c->correlation);
        assert_true(c->nrmse < 1e-6);
        assert_true(c->correlation > 1.0 - 1e-9);
        assert_true(fabs(c->offset) < 1e-6 * c->rms_measured);
    }
    assert_int_equal(mrs_recording_length(sim), mrs_recording_length(rec));
    assert_memory_equal(mrs_recording_get(sim, "t"), mrs_recording_get(rec, "t"),
                        mrs_recording_length(rec) * sizeof(double));
    assert_non_null(mrs_recording_meta(sim, "replay_of"));
    assert_null(mrs_recording_get(sim, "nope"));
    /* the files */
    tmpdir t;
    tmp_make(&t);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.render = 0;
    assert_int_equal(mrs_replay_write(rec, sim, &r, t.path, &oo, &err), MRS_OK);
    char path[256];
    static const char *const FILES[] = {"comparison.json", "comparison.csv", "replay.csv",
                                        "replay.gp", "replay_zoom.csv", "replay_zoom.gp", NULL};
    for (size_t i = 0; FILES[i]; i++) {
        tmp_file(&t, FILES[i], path, sizeof path);
        assert_int_equal(access(path, R_OK), 0);
    }
    tmp_remove(&t, FILES);
    /* zoom: 0.5 s in the middle */
    assert_true(fabs((r.zoom_to - r.zoom_from) - 0.5) < 1e-12);
    assert_true(fabs(0.5 * (r.zoom_from + r.zoom_to) - 0.5 * (r.t_from + r.t_to)) < 1e-9);
    mrs_recording_destroy(sim);
    mrs_replay_result_free(&r);
    /* the default model against the altered car: the replay shows the mismatch */
    assert_int_equal(mrs_replay_run(rec, &other, &o, &sim, &r, &err), MRS_OK);
    const mrs_replay_channel *c = replay_channel(&r, "a_sf");
    printf("  replay, default parameters on the altered car: a_sf nrmse %.3g\n", c->nrmse);
    assert_true(c->nrmse > 0.02);
    mrs_recording_destroy(sim);
    mrs_replay_result_free(&r);
    /* refusals */
    o.skip = 100.0;
    assert_int_equal(mrs_replay_run(rec, &truth, &o, &sim, &r, &err), MRS_EINVAL);
    assert_non_null(strstr(err.msg, "skip"));
    mrs_replay_options_default(&o);
    o.zoom_length = 0.0;
    assert_int_equal(mrs_replay_run(rec, &truth, &o, &sim, &r, &err), MRS_EINVAL);
    mrs_replay_options_default(&o);
    static const char *const KEEP_INPUTS_ONLY[] = {"a_sf", "F_sa_fr", "F_sa_fl", "z_sa_fr",
                                                   "z_sa_fl"};
    for (int k = 0; k < 5; k++)
        mrs_recording_remove(rec, KEEP_INPUTS_ONLY[k]);
    assert_int_equal(mrs_replay_run(rec, &truth, &o, &sim, &r, &err), MRS_ENOTFOUND);
    assert_non_null(strstr(err.msg, "none of the model's outputs"));
    assert_null(sim);
    assert_int_equal(mrs_replay_run(NULL, &truth, &o, &sim, &r, &err), MRS_EINVAL);
    mrs_recording_destroy(rec);
}

/* --slow: the paper's whole default subset (nine parameters) from the
 * defaults, with the four altered ones; the others must stay close too. */
static void test_recovery_full(void **state)
{
    (void)state;
    mrs_params truth, start;
    altered(&truth);
    mrs_params_default(&start);
    mrs_recording *rec = simulate(&truth, 0.4, 12.0);
    mrs_fit_settings s;
    short_settings(&s);
    s.maxeval = 3000;
    s.starts = 2;
    mrs_error err = {0};
    mrs_fit_result *r = NULL;
    mrs_status st = mrs_fit_run(rec, &start, NULL, &s, &r, &err);
    if (st)
        fail_msg("%s", err.msg);
    static const char *const keys[] = {"c_us", "k_t_fr", "zeta_res", "g_res", "k_t_fl", "f_res"};
    static const double fac[] = {1.5, 0.8, 2.0, 1.3, 1.0, 1.0};
    check_recovery(r, keys, fac, 6, 1);
    for (size_t i = 0; i < r->n_vars; i++)
        printf("  %-9s factor %.5f\n", r->vars[i].key, r->vars[i].factor);
    mrs_fit_result_free(r);
    mrs_recording_destroy(rec);
}

int main(int argc, char **argv)
{
    mrs_library_init();
    int slow = argc > 1 && strcmp(argv[1], "--slow") == 0;
    const struct CMUnitTest fast_tests[] = {
        cmocka_unit_test(test_fitted_keys),
        cmocka_unit_test(test_bounds_syntax),
        cmocka_unit_test(test_excluded_bands),
        cmocka_unit_test(test_method_names),
        cmocka_unit_test(test_phase_offset),
        cmocka_unit_test(test_target_as_identify_wrote_it),
        cmocka_unit_test(test_target_other_input_names),
        cmocka_unit_test(test_target_outside_band),
        cmocka_unit_test(test_target_malformed),
        cmocka_unit_test(test_target_missing_file),
        cmocka_unit_test(test_target_from_frf_table),
        cmocka_unit_test(test_null_arguments),
        cmocka_unit_test(test_recovery),
        cmocka_unit_test(test_cut_recording),
        cmocka_unit_test(test_shifted_road),
        cmocka_unit_test(test_recovery_cut),
        cmocka_unit_test(test_drive_refusals),
        cmocka_unit_test(test_replay),
        cmocka_unit_test(test_frf_target_lbfgs),
        cmocka_unit_test(test_sim_decimate),
    };
    const struct CMUnitTest bad_input_tests[] = {
        cmocka_unit_test(test_bounds_exclude_start),
        cmocka_unit_test(test_missing_drive_channel),
        cmocka_unit_test(test_own_target_needs_pipeline_channels),
        cmocka_unit_test(test_target_band_checked),
        cmocka_unit_test(test_bad_settings_named),
        cmocka_unit_test(test_status_without_error_record),
    };
    const struct CMUnitTest run_tests[] = {
        cmocka_unit_test(test_deterministic_across_threads),
        cmocka_unit_test(test_global_stage_deterministic),
        cmocka_unit_test(test_interrupt_keeps_best),
        cmocka_unit_test(test_time_limit),
        cmocka_unit_test(test_interrupt_during_start),
    };
    const struct CMUnitTest slow_tests[] = {
        cmocka_unit_test(test_recovery_full),
    };
    if (slow)
        return cmocka_run_group_tests(slow_tests, NULL, NULL);
    int rc = cmocka_run_group_tests_name("fit: settings, targets, recovery", fast_tests, NULL,
                                         NULL);
    rc |= cmocka_run_group_tests_name("fit: bad input", bad_input_tests, setup_bad_input,
                                      teardown_recording);
    return rc | cmocka_run_group_tests_name("fit: determinism and stopping", run_tests,
                                            setup_runs, teardown_recording);
}
