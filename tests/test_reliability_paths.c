/* Error returns of the parsers that the malformed-file suite cannot reach
 * with a file alone (issue 6): NULL arguments, reader limits and options,
 * folders and devices given as files, write errors, MAT writer refusals.
 * Each must fail with its own message; scripts/coverage.sh lists any error
 * return of the parsers still not exercised. */
#include <math.h>
#include <matio.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "mrsusp/io.h"
#include "mrsusp/params.h"

static char g_dir[64];

static void expect_msg(mrs_status st, mrs_status code, const mrs_error *e, const char *frag)
{
    if (st != code || !strstr(e->msg, frag))
        fail_msg("status %d (want %d), message '%s' (want '%s')", (int)st, (int)code, e->msg,
                 frag);
}

static const char *path_in(const char *name)
{
    static char p[4][128];
    static int k;
    k = (k + 1) % 4;
    snprintf(p[k], sizeof p[k], "%s/%s", g_dir, name);
    return p[k];
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static void test_csv_paths(void **state)
{
    (void)state;
    mrs_error e;
    mrs_recording *rec = NULL;
    expect_msg(mrs_csv_read(NULL, NULL, &rec, &e), MRS_EINVAL, &e, "NULL argument");
    expect_msg(mrs_csv_read_stream(NULL, "x", NULL, &rec, &e), MRS_EINVAL, &e, "NULL argument");
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.fs = -5;
    const char *p = path_in("a.csv");
    write_text(p, "a\n1\n");
    expect_msg(mrs_csv_read(p, &o, &rec, &e), MRS_EINVAL, &e, "--fs must be a positive number");
    write_text(p, "fs\n100\n");
    expect_msg(mrs_csv_read(p, NULL, &rec, &e), MRS_EFORMAT, &e, ":1:1: the header names no channel");
    mrs_io_options_default(&o);
    o.max_channels = 2;
    write_text(p, "# fs = 1\na,b,c\n1,2,3\n");
    expect_msg(mrs_csv_read(p, &o, &rec, &e), MRS_ERANGE, &e,
               ":2: 3 channels exceed the reader's limit of 2");
    const char *d = path_in("folder.csv");
    assert_int_equal(mkdir(d, 0700), 0);
    expect_msg(mrs_recording_read(d, NULL, &rec, &e), MRS_EIO, &e, ":1: read error: Is a directory");
    rmdir(d);
    assert_null(rec);
}

static void put(mat_t *m, const char *name, size_t r, size_t c, const double *x)
{
    size_t dims[2] = {r, c};
    matvar_t *v = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, (void *)(uintptr_t)x, 0);
    assert_non_null(v);
    assert_int_equal(Mat_VarWrite(m, v, MAT_COMPRESSION_NONE), 0);
    Mat_VarFree(v);
}

static void test_mat_paths(void **state)
{
    (void)state;
    mrs_error e;
    mrs_recording *rec = NULL;
    const double x[8] = {1, 2, 3, 4, 5, 6, 7, 8}, fs = 10;
    expect_msg(mrs_mat_read(NULL, NULL, &rec, &e), MRS_EINVAL, &e, "NULL argument");
    const char *d = path_in("folder.mat");
    assert_int_equal(mkdir(d, 0700), 0);
    expect_msg(mrs_mat_read(d, NULL, &rec, &e), MRS_EIO, &e, "is a folder, not a MAT file");
    rmdir(d);
    /* limits: samples, split matrix */
    const char *p = path_in("lim.mat");
    mat_t *m = Mat_CreateVer(p, NULL, MAT_FT_MAT5);
    put(m, "a", 8, 1, x);
    put(m, "M", 4, 2, x);
    put(m, "fs", 1, 1, &fs);
    Mat_Close(m);
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.max_samples = 4;
    expect_msg(mrs_mat_read(p, &o, &rec, &e), MRS_ERANGE, &e, "variable 'a' claims 8 elements, over the reader's limit 4");
    mrs_io_options_default(&o);
    o.split_matrix = 1;
    expect_msg(mrs_mat_read(p, &o, &rec, &e), MRS_EFORMAT, &e,
               "vectors of different lengths: 'a' has 8 samples, 'M_1' has 4");
    o.max_channels = 1;
    /* split works: a (8) and M_1, M_2 (4) differ in length; a 4x2 alone */
    m = Mat_CreateVer(p, NULL, MAT_FT_MAT5);
    put(m, "M", 4, 2, x);
    put(m, "fs", 1, 1, &fs);
    Mat_Close(m);
    expect_msg(mrs_mat_read(p, &o, &rec, &e), MRS_ERANGE, &e, "variable 'M' (4x2) exceeds the reader's limits");
    o.max_channels = 0;
    assert_int_equal(mrs_mat_read(p, &o, &rec, &e), MRS_OK);
    assert_int_equal(mrs_recording_channel_count(rec), 2);
    assert_string_equal(mrs_recording_channel_name(rec, 1), "M_2");
    /* writer refusals */
    expect_msg(mrs_mat_write(NULL, p, NULL, &e), MRS_EINVAL, &e, "NULL argument");
    mrs_recording *empty = mrs_recording_create(10, 4, &e);
    assert_non_null(empty);
    expect_msg(mrs_mat_write(empty, p, NULL, &e), MRS_EINVAL, &e, "the recording has no channels");
    mrs_recording_destroy(empty);
    mrs_io_options_default(&o);
    o.mat_version = (mrs_mat_version)42;
    expect_msg(mrs_mat_write(rec, p, &o, &e), MRS_EINVAL, &e, "unknown MAT version 42");
    assert_int_equal(mrs_recording_rename(rec, "M_1", "units", &e), MRS_OK);
    expect_msg(mrs_mat_write(rec, p, NULL, &e), MRS_EINVAL, &e, "channel name 'units' is reserved");
    assert_int_equal(mrs_recording_rename(rec, "units", "1x", &e), MRS_OK);
    expect_msg(mrs_mat_write(rec, p, NULL, &e), MRS_EINVAL, &e, "'1x' is not a valid MATLAB variable name");
    assert_int_equal(mrs_recording_rename(rec, "1x", "ok", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(rec, "two\nlines", "v", &e), MRS_OK);
    expect_msg(mrs_mat_write(rec, p, NULL, &e), MRS_EINVAL, &e, "cannot be written as a 'key = value' line");
    mrs_recording_destroy(rec);
    rec = NULL;
    unlink(p);
}

static void test_params_paths(void **state)
{
    (void)state;
    mrs_error e;
    mrs_params p;
    mrs_params_default(&p);
    double v = 1.0;
    expect_msg(mrs_params_set(NULL, "m_s", 1.0, &e), MRS_EINVAL, &e, "NULL parameter set or key");
    expect_msg(mrs_params_set_list(&p, NULL, &v, 1, &e), MRS_EINVAL, &e, "NULL argument");
    expect_msg(mrs_params_assign(&p, NULL, &e), MRS_EINVAL, &e, "NULL argument");
    expect_msg(mrs_params_validate(NULL, &e), MRS_EINVAL, &e, "NULL parameter set");
    expect_msg(mrs_params_load(&p, NULL, &e), MRS_EINVAL, &e, "NULL argument");
    expect_msg(mrs_params_write(&p, NULL, NULL, &e), MRS_EINVAL, &e, "NULL argument");
    double bad[4] = {1, 2, NAN, 4};
    expect_msg(mrs_params_set_list(&p, "bw_c", bad, 4, &e), MRS_ERANGE, &e,
               "parameter 'bw_c': value 3 must be finite");
    char longkey[200];
    memset(longkey, 'k', sizeof longkey);
    memcpy(longkey + 150, "=1", 3);
    expect_msg(mrs_params_assign(&p, longkey, &e), MRS_ENOTFOUND, &e, "unknown parameter 'kkkk");
    expect_msg(mrs_params_assign(&p, "k_t=1,2,3,4,5,6,7,8,9", &e), MRS_EINVAL, &e,
               "parameter 'k_t': too many values (9)");
    mrs_params q = p;
    q.m_s = NAN;
    expect_msg(mrs_params_validate(&q, &e), MRS_ERANGE, &e, "parameter 'm_s' = nan must be finite");
    /* a device that never ends, a folder, a missing file */
    expect_msg(mrs_params_load(&p, "/dev/zero", &e), MRS_EFORMAT, &e,
               "/dev/zero: parameter file larger than 16 MB");
    const char *d = path_in("folder.cfg");
    assert_int_equal(mkdir(d, 0700), 0);
    expect_msg(mrs_params_load(&p, d, &e), MRS_EIO, &e, "cannot read the parameter file: Is a directory");
    rmdir(d);
    expect_msg(mrs_params_load(&p, path_in("missing.cfg"), &e), MRS_EIO, &e,
               "cannot open parameter file: No such file or directory");
    /* a write error: /dev/full, unbuffered so the first write fails */
    FILE *f = fopen("/dev/full", "w");
    if (f) {
        setvbuf(f, NULL, _IONBF, 0);
        expect_msg(mrs_params_write(&p, f, "header", &e), MRS_EIO, &e,
                   "error writing the parameter file");
        fclose(f);
    }
    mrs_params def;
    mrs_params_default(&def);
    mrs_params_default(&p);
    assert_memory_equal(&p, &def, sizeof p);
}

static int setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/mrs_rel_paths_XXXXXX");
    return mkdtemp(g_dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
    mrs_library_init();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_csv_paths),
        cmocka_unit_test(test_mat_paths),
        cmocka_unit_test(test_params_paths),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
