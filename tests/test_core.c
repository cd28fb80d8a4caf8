/* Tests of the core module: error records, the allocator hooks, recordings. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/recording.h"
#include "mrsusp/status.h"

#include "fail_alloc.h"

static void test_error_set_and_prefix(void **state)
{
    (void)state;
    mrs_error e;
    mrs_error_clear(&e);
    assert_int_equal(e.code, MRS_OK);
    assert_int_equal(mrs_error_set(&e, MRS_EFORMAT, "line %d, column %d: bad", 3, 7), MRS_EFORMAT);
    assert_string_equal(e.msg, "line 3, column 7: bad");
    mrs_error_prefix(&e, "%s: ", "rec.csv");
    assert_string_equal(e.msg, "rec.csv: line 3, column 7: bad");
    assert_int_equal(e.code, MRS_EFORMAT);
    /* NULL error pointers are allowed everywhere. */
    assert_int_equal(mrs_error_set(NULL, MRS_EIO, "x"), MRS_EIO);
    mrs_error_clear(NULL);
    for (int c = 0; c < MRS_STATUS_COUNT; c++)
        assert_true(strlen(mrs_strerror((mrs_status)c)) > 0);
    assert_string_equal(mrs_strerror((mrs_status)999), "unknown status");
}

static void build_recording(int *ok)
{
    mrs_error e;
    *ok = 0;
    mrs_recording *r = mrs_recording_create(100.0, 4, &e);
    if (!r)
        return;
    double x[4] = {1, 2, 3, 4};
    if (mrs_recording_add_channel(r, "a", "N", x, NULL, &e) == MRS_OK &&
        mrs_recording_add_channel(r, "b", "m", NULL, NULL, &e) == MRS_OK &&
        mrs_recording_set_meta(r, "seed", "1", &e) == MRS_OK &&
        mrs_recording_set_source(r, "f.csv", &e) == MRS_OK)
        *ok = 1;
    mrs_recording_destroy(r);
}

static void test_allocation_failure_every_n(void **state)
{
    (void)state;
    int succeeded_at = -1;
    for (int n = 0; n < 100; n++) {
        fail_alloc_begin(n, FAIL_FROM);
        int ok;
        build_recording(&ok); /* must not crash or leak (ASan/LSan checks that) */
        fail_alloc_end();
        if (ok) {
            succeeded_at = n;
            break;
        }
    }
    assert_true(succeeded_at > 3); /* several allocations were really exercised */
}

static void test_recording_channels(void **state)
{
    (void)state;
    mrs_error e;
    mrs_recording *r = mrs_recording_create(10.0, 3, &e);
    assert_non_null(r);
    double x[3] = {1, 2, 3};
    assert_int_equal(mrs_recording_add_channel(r, "F_sa_fr", "N", x, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_add_channel(r, "F_sa_fr", "N", x, NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "duplicate"));
    mrs_recording_set_source(r, "lab.csv", &e);
    const double *d;
    assert_int_equal(mrs_recording_require(r, "a_sf", &d, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "lab.csv"));
    assert_non_null(strstr(e.msg, "'a_sf'"));
    assert_non_null(strstr(e.msg, "F_sa_fr"));
    assert_int_equal(mrs_recording_rename(r, "F_sa_fr", "a_sf", &e), MRS_OK);
    assert_int_equal(mrs_recording_require(r, "a_sf", &d, &e), MRS_OK);
    assert_true(d[2] == 3.0);
    assert_int_equal(mrs_recording_check_finite(r, &e), MRS_OK);
    double *w = mrs_recording_channel_data(r, 0);
    w[1] = NAN;
    assert_int_equal(mrs_recording_check_finite(r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "sample 1"));
    /* the earliest sample is named, whichever channel holds it (a MAT file
     * named the first channel's first NaN, a CSV the first row's) */
    double y[3] = {4, 5, INFINITY};
    assert_int_equal(mrs_recording_add_channel(r, "b", "", y, NULL, &e), MRS_OK);
    w[1] = 2.0;
    w[2] = NAN;
    mrs_recording_channel_data(r, 1)[1] = -INFINITY;
    assert_int_equal(mrs_recording_check_finite(r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "channel 'b' has a non-finite value (-inf) at sample 1"));
    mrs_recording_channel_data(r, 1)[1] = 5.0;
    assert_int_equal(mrs_recording_check_finite(r, &e), MRS_EFORMAT); /* a tie: the first */
    assert_non_null(strstr(e.msg, "channel 'a_sf' has a non-finite value (nan) at sample 2"));
    mrs_recording_remove(r, "b");
    mrs_recording_set_meta(r, "fs", "10", &e);
    mrs_recording_set_meta(r, "fs", "20", &e);
    assert_int_equal(mrs_recording_meta_count(r), 1);
    assert_string_equal(mrs_recording_meta(r, "fs"), "20");
    mrs_recording_remove(r, "a_sf");
    assert_int_equal(mrs_recording_channel_count(r), 0);
    mrs_recording_destroy(r);
    mrs_recording_destroy(NULL);
    assert_null(mrs_recording_create(0.0, 3, &e));
    assert_int_equal(e.code, MRS_EINVAL);
    assert_null(mrs_recording_create(NAN, 3, &e));
}


/* Views: the recording never frees them (ASan would report a free of this
 * stack array) and releases what holds them once, at destroy, after the
 * channels; a second holder is refused. */
static int g_released;
static void release_count(void *held)
{
    assert_int_equal(*(int *)held, 42);
    g_released++;
}

static void test_recording_views(void **state)
{
    (void)state;
    mrs_error e;
    double a[4] = {1, 2, 3, 4}, b[4] = {5, 6, 7, 8};
    int token = 42;
    mrs_recording *r = mrs_recording_create(100.0, 4, &e);
    assert_non_null(r);
    assert_int_equal(mrs_recording_hold(r, &token, release_count, &e), MRS_OK);
    assert_int_equal(mrs_recording_hold(r, &token, release_count, &e), MRS_EINVAL);
    assert_int_equal(mrs_recording_view_channel(r, "a", "N", a, &e), MRS_OK);
    assert_int_equal(mrs_recording_view_channel(r, "b", "", b, &e), MRS_OK);
    assert_int_equal(mrs_recording_view_channel(r, "a", "", b, &e), MRS_EINVAL); /* duplicate */
    assert_true(mrs_recording_get(r, "b") == b);
    mrs_recording_channel_data(r, 0)[1] = -2.0; /* a view writes through */
    assert_true(a[1] == -2.0);
    mrs_recording_remove(r, "a");
    assert_int_equal(mrs_recording_channel_count(r), 1);
    assert_int_equal(mrs_recording_add_channel(r, "c", "", b, NULL, &e), MRS_OK);
    assert_int_equal(g_released, 0);
    mrs_recording_destroy(r);
    assert_int_equal(g_released, 1);
    assert_true(a[0] == 1.0 && b[3] == 8.0);
}

static void test_unit_table(void **state)
{
    (void)state;
    static const struct {
        const char *unit, *si;
        double scale;
    } T[] = {{"N", "N", 1},         {"kN", "N", 1e3},      {"daN", "N", 10},
             {"mm", "m", 1e-3},     {"cm", "m", 1e-2},     {" um ", "m", 1e-6},
             {"m/s2", "m/s^2", 1},  {"g", "m/s^2", 9.80665}, {"mg", "m/s^2", 9.80665e-3},
             {"mA", "A", 1e-3},     {"ms", "s", 1e-3},     {"kHz", "Hz", 1e3},
             {"", "", 1},           {"-", "", 1}};
    for (size_t i = 0; i < sizeof T / sizeof T[0]; i++) {
        double sc = 0;
        const char *si = NULL;
        assert_int_equal(mrs_unit_to_si(T[i].unit, &sc, &si), MRS_OK);
        assert_string_equal(si, T[i].si);
        assert_true(sc == T[i].scale);
    }
    double sc = 7;
    const char *si = "x";
    assert_int_equal(mrs_unit_to_si("Mm", &sc, &si), MRS_ENOTFOUND); /* case matters */
    assert_int_equal(mrs_unit_to_si("lbf", &sc, &si), MRS_ENOTFOUND);
    assert_true(sc == 7); /* nothing set */
    assert_string_equal(mrs_channel_si_unit("F_sa_fr"), "N");
    assert_string_equal(mrs_channel_si_unit("z_sa_fl"), "m");
    assert_string_equal(mrs_channel_si_unit("a_sf"), "m/s^2");
    assert_string_equal(mrs_channel_si_unit("i_rr"), "A");
    assert_string_equal(mrs_channel_si_unit("f_exc_r"), "Hz");
    assert_string_equal(mrs_channel_si_unit("t"), "s");
    assert_null(mrs_channel_si_unit("AccFront"));
    assert_null(mrs_channel_si_unit("F_sa_"));
}

/* A 6-sample recording at 10 Hz with channels a, b. */
static mrs_recording *nan_rec(const double *a, const double *b)
{
    mrs_error e;
    mrs_recording *r = mrs_recording_create(10.0, 6, &e);
    assert_non_null(r);
    assert_int_equal(mrs_recording_add_channel(r, "a", "", a, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_add_channel(r, "b", "", b, NULL, &e), MRS_OK);
    return r;
}

static void test_fill_missing(void **state)
{
    (void)state;
    const double a[6] = {NAN, 1, NAN, NAN, 4, 5};
    const double b[6] = {0, 1, 2, 3, 4, NAN};
    mrs_error e;
    mrs_recording *r = nan_rec(a, b);
    /* refuse: the earliest, with sample and time */
    assert_int_equal(mrs_recording_fill_missing(r, MRS_MISSING_REFUSE, NULL, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "channel 'a' has a missing value (NaN) at sample 0 (t = 0 s)"));
    /* drop: the interior NaN of a is refused */
    assert_int_equal(mrs_recording_fill_missing(r, MRS_MISSING_DROP, NULL, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "channel 'a' has a missing value (NaN) at sample 2 (t = 0.2 s)"));
    assert_int_equal(mrs_recording_length(r), 6); /* unchanged on error */
    /* interpolate */
    mrs_missing_report rep;
    assert_int_equal(mrs_recording_fill_missing(r, MRS_MISSING_INTERPOLATE, &rep, &e), MRS_OK);
    assert_int_equal(mrs_recording_length(r), 4);
    assert_int_equal(rep.dropped_start, 1);
    assert_int_equal(rep.dropped_end, 1);
    assert_int_equal(rep.interpolated, 2);
    assert_int_equal(rep.longest_run, 2);
    assert_string_equal(rep.longest_channel, "a");
    const double *x = mrs_recording_get(r, "a");
    assert_true(x[0] == 1 && x[1] == 2 && x[2] == 3 && x[3] == 4);
    assert_true(fabs(mrs_recording_t0(r) - 0.1) < 1e-15);
    assert_string_equal(mrs_recording_meta(r, "missing_interpolated"), "2");
    mrs_recording_destroy(r);
    /* Inf is never missing; all-NaN leaves nothing */
    const double c[6] = {1, 2, INFINITY, 4, 5, 6};
    r = nan_rec(c, b);
    assert_int_equal(mrs_recording_fill_missing(r, MRS_MISSING_INTERPOLATE, NULL, &e),
                     MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "an infinite value at sample 2"));
    mrs_recording_destroy(r);
    const double d[6] = {NAN, NAN, NAN, NAN, NAN, 1};
    r = nan_rec(d, b);
    assert_int_equal(mrs_recording_fill_missing(r, MRS_MISSING_DROP, NULL, &e), MRS_ESHORT);
    mrs_recording_destroy(r);
    mrs_missing_policy pol;
    assert_int_equal(mrs_missing_policy_parse("interpolate", &pol, &e), MRS_OK);
    assert_int_equal(pol, MRS_MISSING_INTERPOLATE);
    assert_int_equal(mrs_missing_policy_parse("zero", &pol, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "'zero'"));
    assert_int_equal(mrs_recording_fill_missing(NULL, MRS_MISSING_DROP, NULL, &e), MRS_EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_error_set_and_prefix),
        cmocka_unit_test(test_allocation_failure_every_n),
        cmocka_unit_test(test_recording_channels),
        cmocka_unit_test(test_recording_views),
        cmocka_unit_test(test_unit_table),
        cmocka_unit_test(test_fill_missing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
