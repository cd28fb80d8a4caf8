/* Parameter set: defaults (SPEC §3.9), keys, validation, files round trip. */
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

#include "mrsusp/params.h"

static void test_defaults_match_spec(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_error e;
    assert_int_equal(mrs_params_validate(&p, &e), MRS_OK);
    /* Spot checks against SPEC §3.9. */
    assert_true(p.k_t[MRS_FL] == 110000.0);
    assert_true(p.c_t[MRS_FR] == 87.0);
    assert_true(p.k_sa[MRS_RR] == 34857.0);
    assert_true(p.g_F[MRS_REAR] == 0.501);
    assert_true(p.alpha[MRS_FRONT] == 67.0);
    assert_true(p.bw_c[3] == -1342.062);
    assert_true(p.bw_s == 1000.0);
    assert_true(p.g_res == 8.42e-4);
    assert_true(p.i_max == 1.4);
}

static void test_keys(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_error e;
    double v;
    assert_int_equal(mrs_params_set(&p, "c_us", 450.0, &e), MRS_OK);
    for (int k = 0; k < 4; k++)
        assert_true(p.c_us[k] == 450.0);
    assert_int_equal(mrs_params_set(&p, "k_t_fl", 99000.0, &e), MRS_OK);
    assert_true(p.k_t[MRS_FL] == 99000.0 && p.k_t[MRS_FR] == 75000.0);
    assert_int_equal(mrs_params_set(&p, "g_z_r", 0.5, &e), MRS_OK);
    assert_true(p.g_z[MRS_REAR] == 0.5);
    assert_int_equal(mrs_params_set(&p, "m_ef_l", 90.0, &e), MRS_OK);
    assert_true(p.m_ef[MRS_LEFT] == 90.0);
    assert_int_equal(mrs_params_set(&p, "l_f", 0.6, &e), MRS_OK); /* scalar, not l + _f */
    assert_true(p.l_f == 0.6);
    assert_int_equal(mrs_params_set(&p, "bw_gamma_2", 1100.0, &e), MRS_OK);
    assert_true(p.bw_gamma[2] == 1100.0);
    assert_int_equal(mrs_params_set(&p, "bw_gamma", 1.0, &e), MRS_EINVAL);
    assert_int_equal(mrs_params_set(&p, "k_t_xx", 1.0, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "k_t_xx"));
    assert_int_equal(mrs_params_set(&p, "m_s", NAN, &e), MRS_ERANGE);
    assert_int_equal(mrs_params_get(&p, "k_t_fl", &v, &e), MRS_OK);
    assert_true(v == 99000.0);
    assert_int_equal(mrs_params_get(&p, "k_t", &v, &e), MRS_EINVAL);
    assert_non_null(mrs_params_ref(&p, "c_us_rl"));
    assert_null(mrs_params_ref(&p, "c_us"));
    assert_null(mrs_params_ref(&p, "nonsense"));
}

static void test_assign(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_error e;
    assert_int_equal(mrs_params_assign(&p, "bw_lambda=[1, 2, 3, 4]", &e), MRS_OK);
    assert_true(p.bw_lambda[0] == 1.0 && p.bw_lambda[3] == 4.0);
    assert_int_equal(mrs_params_assign(&p, "bw_c=1,2,3,4", &e), MRS_OK);
    assert_true(p.bw_c[1] == 2.0);
    assert_int_equal(mrs_params_assign(&p, "m_s = 460", &e), MRS_OK);
    assert_true(p.m_s == 460.0);
    assert_int_equal(mrs_params_assign(&p, "m_s=abc", &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "m_s"));
    assert_int_equal(mrs_params_assign(&p, "m_s=1,2", &e), MRS_EINVAL);
    assert_int_equal(mrs_params_assign(&p, "m_s", &e), MRS_EINVAL);
    assert_int_equal(mrs_params_assign(&p, "bw_c=[1,2,3]", &e), MRS_EINVAL);
    assert_int_equal(mrs_params_assign(&p, "unknown=3", &e), MRS_ENOTFOUND);
    assert_int_equal(mrs_params_assign(&p, "m_s=3x", &e), MRS_EINVAL);
}

static void test_validation_names_key(void **state)
{
    (void)state;
    mrs_params p;
    mrs_error e;
    struct {
        const char *set;
        const char *expect;
    } cases[] = {
        {"m_u_rl=-1", "m_u_rl"}, {"m_s=0", "m_s"},       {"alpha_f=95", "alpha_f"},
        {"alpha_r=0", "alpha_r"}, {"bw_n=0.5", "bw_n"},   {"i_max=2.0", "bw_c"},
        {"k_t_fr=0", "k_t_fr"},   {"c_re=-3", "c_re"},    {"zeta_res=-0.1", "zeta_res"},
        {"i_max=0", "i_max"},     {"bw_s=0", "bw_s"},     {"f_res=0", "f_res"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        mrs_params_default(&p);
        assert_int_equal(mrs_params_assign(&p, cases[k].set, &e), MRS_OK);
        assert_int_equal(mrs_params_validate(&p, &e), MRS_ERANGE);
        if (!strstr(e.msg, cases[k].expect))
            fail_msg("'%s': message '%s' does not name '%s'", cases[k].set, e.msg,
                     cases[k].expect);
    }
}

static char *tmp_path(const char *name)
{
    static char buf[256];
    snprintf(buf, sizeof buf, "/tmp/mrs_test_params_%ld_%s", (long)getpid(), name);
    return buf;
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static void test_file_round_trip(void **state)
{
    (void)state;
    mrs_params p, q;
    mrs_params_default(&p);
    mrs_error e;
    p.c_us[MRS_RR] = 1.0 / 3.0;
    p.bw_gamma[1] = -1e-300;
    p.k_t[MRS_FL] = 123456.789012345678;
    const char *path = tmp_path("rt.cfg");
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    assert_int_equal(mrs_params_write(&p, f, "a header\nsecond line", &e), MRS_OK);
    fclose(f);
    mrs_params_default(&q);
    assert_int_equal(mrs_params_load(&q, path, &e), MRS_OK);
    assert_memory_equal(&p, &q, sizeof p); /* exact round trip */
    unlink(path);
}

static void test_file_errors(void **state)
{
    (void)state;
    mrs_params p;
    mrs_error e;
    const char *path = tmp_path("bad.cfg");
    struct {
        const char *text;
        mrs_status code;
        const char *expect;
    } cases[] = {
        {"m_s = 300.0;\nk_t_fr = ;\n", MRS_EFORMAT, ":2:"},
        {"m_s = 300.0;\nbogus = 1.0;\n", MRS_ENOTFOUND, ":2: unknown parameter 'bogus'"},
        {"m_s = \"heavy\";\n", MRS_EFORMAT, "'m_s' must be a number"},
        {"bw_c = [1.0, 2.0];\n", MRS_EFORMAT, "'bw_c' takes 4"},
        {"\n\nm_s = -5.0;\n", MRS_ERANGE, "'m_s'"},
        {"grp = { a = 1; };\n", MRS_ENOTFOUND, "'grp'"},
        {"\xef\xbb\xbfm_s = 300.0;\nc_us = 250;\n", MRS_OK, ""}, /* a BOM (Windows editors) */
        {"c_us = 250;\n", MRS_OK, ""},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        write_file(path, cases[k].text);
        mrs_params_default(&p);
        mrs_params before = p;
        mrs_status st = mrs_params_load(&p, path, &e);
        if (st != cases[k].code)
            fail_msg("case %zu: status %d, expected %d (%s)", k, st, cases[k].code, e.msg);
        if (st) {
            if (!strstr(e.msg, cases[k].expect) || !strstr(e.msg, path))
                fail_msg("case %zu: message '%s' lacks '%s' or the path", k, e.msg,
                         cases[k].expect);
            assert_memory_equal(&p, &before, sizeof p); /* unchanged on error */
        }
    }
    assert_true(p.c_us[MRS_RL] == 250.0); /* integers accepted */
    unlink(path);
    assert_int_equal(mrs_params_load(&p, "/nonexistent/x.cfg", &e), MRS_EIO);
    assert_non_null(strstr(e.msg, "/nonexistent/x.cfg"));
}

static void test_key_listing(void **state)
{
    (void)state;
    assert_true(mrs_params_key_count() >= 31);
    for (size_t i = 0; i < mrs_params_key_count(); i++) {
        assert_non_null(mrs_params_key_name(i));
        assert_non_null(mrs_params_key_doc(i));
    }
    assert_null(mrs_params_key_name(mrs_params_key_count()));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_match_spec), cmocka_unit_test(test_keys),
        cmocka_unit_test(test_assign),              cmocka_unit_test(test_validation_names_key),
        cmocka_unit_test(test_file_round_trip),     cmocka_unit_test(test_file_errors),
        cmocka_unit_test(test_key_listing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
