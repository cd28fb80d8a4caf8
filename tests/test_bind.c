/* The bindings' common core (python/csrc/bind.h) on its own, so that the
 * sanitizer build checks it for memory errors and leaks (the Python and
 * Octave interpreters cannot load instrumented code): options read by the
 * CLI's engine with its rules, and the commands' steps against the library
 * called directly. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bind.h"
#include "mrsusp/alloc.h"

static void start(mb_call *c, const cli_command *cmd)
{
    mrs_error e;
    if (mb_start(c, cmd, &e))
        fail_msg("start: %s", e.msg);
}

static void give(mb_call *c, const char *name, const char *arg)
{
    mrs_error e;
    if (mb_give(c, name, arg, &e))
        fail_msg("give %s: %s", name, e.msg);
}

/* Options by the CLI's names ('_' or '-'), kinds and messages. */
static void test_options(void **state)
{
    (void)state;
    mb_call c;
    mrs_error e;
    start(&c, &CLI_SIMULATE);
    assert_non_null(mb_find(&c, "f_hold"));
    assert_ptr_equal(mb_find(&c, "f_hold"), mb_find(&c, "f-hold"));
    assert_int_equal(mb_form_of(mb_find(&c, "no_clip")), MB_FLAG);
    assert_int_equal(mb_form_of(mb_find(&c, "set")), MB_REPEATED);
    assert_int_equal(mb_give(&c, "bogus", "1", &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "bogus"));
    assert_int_equal(mb_give(&c, "no_clip", "1", &e), MRS_EINVAL); /* a flag takes no value */
    assert_int_equal(mb_give(&c, "hold", NULL, &e), MRS_EINVAL);   /* a value is needed */
    assert_int_equal(mb_give(&c, "help", NULL, &e), MRS_EINVAL);
    give(&c, "hold", "7.5");
    give(&c, "protocol", "hold");
    give(&c, "no-clip", NULL);
    give(&c, "set", "m_s=460");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    const mrs_sim_config *cfg = mb_group(&c, CLI_SIM_PROTOCOL);
    assert_non_null(cfg);
    assert_true(cfg->t_hold == 7.5 && cfg->protocol == MRS_PROTOCOL_HOLD && !cfg->sensor_clip);
    assert_string_equal(mb_given(&c, "hold"), "7.5");
    assert_null(mb_given(&c, "fs"));
    mb_end(&c);
    /* A bad value: the CLI's message, naming the option. */
    start(&c, &CLI_SIMULATE);
    give(&c, "fs", "abc");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "--fs"));
    mb_end(&c);
    mb_end(NULL);
}

/* Messages with the options named as the front ends' users write them, the
 * rate of a recording in memory, and the forms of values. */
static void test_names_and_rate(void **state)
{
    (void)state;
    mb_call c;
    mrs_error e;
    char out[128];
    start(&c, &CLI_IDENTIFY);
    mb_names(&c, "out", "--window-length: x", out, sizeof out);
    assert_string_equal(out, "window_length: x");
    mb_names(&c, "out", "bad (see 'mrsusp identify --help')", out, sizeof out);
    assert_string_equal(out, "bad (see 'mrsusp identify --help')"); /* a command, kept */
    mb_names(&c, "o", "-o DIR: exists (use --force)", out, sizeof out);
    assert_string_equal(out, "o DIR: exists (use force)");
    mb_names(&c, "out", "--window-length: a long message", out, 8);
    assert_int_equal(strlen(out), 7); /* truncated, terminated */
    double fs = 0.0;
    assert_int_equal(mb_recording_fs(&c, 0.0, &fs, &e), MRS_EINVAL); /* no rate at all */
    assert_non_null(strstr(e.msg, "fs"));
    assert_int_equal(mb_recording_fs(&c, 250.0, &fs, &e), MRS_OK);
    assert_true(fs == 250.0);
    give(&c, "fs", "500");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    assert_int_equal(mb_recording_fs(&c, NAN, &fs, &e), MRS_OK); /* the option's */
    assert_true(fs == 500.0);
    assert_int_equal(mb_recording_fs(&c, 250.0, &fs, &e), MRS_EINVAL); /* they disagree */
    assert_non_null(strstr(e.msg, "fs: 500 Hz"));
    mb_end(&c);
    start(&c, &CLI_FIT);
    assert_int_equal(mb_form_of(mb_find(&c, "exclude")), MB_REPEATED);
    assert_int_equal(mb_form_of(mb_find(&c, "window_length")), MB_VALUE);
    mb_end(&c);
}

/* simulate through the call equals the library called directly. */
static void test_simulate(void **state)
{
    (void)state;
    mb_call c;
    mrs_error e;
    start(&c, &CLI_SIMULATE);
    give(&c, "protocol", "hold");
    give(&c, "hold", "3");
    give(&c, "settle", "1");
    give(&c, "fs", "1000");
    give(&c, "seed", "4");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    mrs_recording *a = NULL, *b = NULL;
    mrs_sim_report rep;
    if (mb_simulate(&c, NULL, &a, &rep, &e))
        fail_msg("simulate: %s", e.msg);
    mb_end(&c);
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config cfg;
    mrs_sim_config_default(&cfg);
    cfg.protocol = MRS_PROTOCOL_HOLD;
    cfg.t_hold = 3;
    cfg.settle_time = 1;
    cfg.fs = 1000;
    cfg.seed = 4;
    assert_int_equal(mrs_sim_run(&p, &cfg, NULL, &b, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_length(a), mrs_recording_length(b));
    const double *x = mrs_recording_get(a, "a_sf"), *y = mrs_recording_get(b, "a_sf");
    assert_memory_equal(x, y, mrs_recording_length(a) * sizeof *x);
    mrs_recording_destroy(a);
    mrs_recording_destroy(b);
    /* Refused settings are the library's. */
    start(&c, &CLI_SIMULATE);
    give(&c, "hold", "-1");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    assert_int_equal(mb_simulate(&c, NULL, &a, &rep, &e), MRS_EINVAL);
    assert_null(a);
    mb_end(&c);
}

static mrs_recording *short_recording(void)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config cfg;
    mrs_sim_config_default(&cfg);
    cfg.protocol = MRS_PROTOCOL_HOLD;
    cfg.t_hold = 8;
    cfg.settle_time = 1;
    cfg.fs = 1000;
    mrs_recording *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_sim_run(&p, &cfg, NULL, &r, NULL, &e), MRS_OK);
    return r;
}

/* identify with and without a result folder; the summary is summary.json. */
static void test_identify(void **state)
{
    (void)state;
    mrs_recording *rec = short_recording();
    mb_call c;
    mrs_error e;
    start(&c, &CLI_IDENTIFY);
    give(&c, "window-length", "6");
    give(&c, "outputs", "a_sf,F_sa_fr");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    mrs_recording *read = NULL;
    mrs_ident_result *r = NULL;
    mb_folder f = {0};
    if (mb_identify(&c, NULL, rec, &read, &r, &f, &e))
        fail_msg("identify: %s", e.msg);
    assert_null(read);
    assert_int_equal(r->p, 2);
    assert_non_null(f.summary);
    assert_non_null(strstr(f.summary, "\"outputs\""));
    mb_folder_free(&f);
    mrs_ident_result_free(r);
    mb_end(&c);

    char dir[] = "/tmp/mrs_test_bind.XXXXXX";
    assert_non_null(mkdtemp(dir));
    char out[256], path[300];
    snprintf(out, sizeof out, "%s/id", dir);
    start(&c, &CLI_IDENTIFY);
    give(&c, "window-length", "6");
    give(&c, "no-figures", NULL);
    give(&c, "o", out);
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    if (mb_identify(&c, NULL, rec, &read, &r, &f, &e))
        fail_msg("identify -o: %s", e.msg);
    const char *files[] = {"frf.csv", "summary.json", "params.cfg", "command.txt"};
    for (size_t i = 0; i < 4; i++) {
        snprintf(path, sizeof path, "%s/%s", out, files[i]);
        assert_int_equal(access(path, R_OK), 0);
        unlink(path);
    }
    rmdir(out);
    rmdir(dir);
    mb_folder_free(&f);
    mrs_ident_result_free(r);
    mb_end(&c);

    /* Failures leave nothing allocated and nothing returned. */
    start(&c, &CLI_IDENTIFY);
    give(&c, "outputs", "a_sf,missing");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    assert_int_equal(mb_identify(&c, NULL, rec, &read, &r, &f, &e), MRS_ENOTFOUND);
    assert_null(r);
    assert_null(f.summary);
    mb_end(&c);
    start(&c, &CLI_IDENTIFY);
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    assert_int_equal(mb_identify(&c, "/nonexistent/rec.csv", NULL, &read, &r, &f, &e),
                     MRS_ENOTFOUND);
    assert_null(read);
    mb_end(&c);
    mrs_recording_destroy(rec);
}

static void test_load_study(void **state)
{
    (void)state;
    mb_call c;
    mrs_error e;
    start(&c, &CLI_LOAD_STUDY);
    give(&c, "linear-only", NULL);
    give(&c, "mass", "400");
    assert_int_equal(mb_apply(&c, NULL, &e), MRS_OK);
    mrs_load_study_result *r = NULL;
    mb_folder f = {0};
    if (mb_load_study(&c, NULL, &r, &f, &e))
        fail_msg("load study: %s", e.msg);
    assert_int_equal(r->n_masses, 1);
    assert_true(r->lin_loaded[0].m_s == 400.0);
    assert_non_null(f.summary);
    mb_folder_free(&f);
    mrs_load_study_result_free(r);
    mb_end(&c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_options),
        cmocka_unit_test(test_names_and_rate),
        cmocka_unit_test(test_simulate),
        cmocka_unit_test(test_identify),
        cmocka_unit_test(test_load_study),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
