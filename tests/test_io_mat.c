/* MAT reader/writer tests: real files, round trips (v5, v5 uncompressed, v7.3),
 * malformed files built with matio, allocation failures. */
#include <math.h>
#include <matio.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

#include "fail_alloc.h"
#include "io/matio_lazy.h"

static char g_dir[64];

static void path_in(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "%s/%s", g_dir, name);
}

static mrs_recording *read_ok(const char *path, const mrs_io_options *o)
{
    mrs_recording *r = NULL;
    mrs_error e;
    mrs_status st = mrs_recording_read(path, o, &r, &e);
    if (st)
        fail_msg("%s: unexpected error %d: %s", path, st, e.msg);
    return r;
}

static void test_f16_mat_vs_csv(void **state)
{
    (void)state;
    const char *mat = "../shared/data/f16-gvt/F16Data_FullMSine_Level1.mat";
    mrs_recording *r = NULL;
    mrs_error e;
    /* Acceleration is a 3x73728 matrix: refused unless splitting is asked for */
    assert_int_equal(mrs_recording_read(mat, NULL, &r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "variable 'Acceleration' is a 3x73728 matrix, not a vector"));
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.split_matrix = 1;
    r = read_ok(mat, &o);
    mrs_recording *c = read_ok("../shared/data/f16-gvt/F16Data_FullMSine_Level1.csv", NULL);
    assert_true(mrs_recording_fs(r) == 400.0);
    assert_int_equal(mrs_recording_length(r), 73728);
    assert_int_equal(mrs_recording_channel_count(r), 5);
    const char *mn[] = {"Force", "Voltage", "Acceleration_1", "Acceleration_2", "Acceleration_3"};
    const char *cn[] = {"Force", "Voltage", "Acceleration1", "Acceleration2", "Acceleration3"};
    for (size_t k = 0; k < 5; k++) {
        assert_string_equal(mrs_recording_channel_name(r, k), mn[k]);
        const double *a = mrs_recording_get(r, mn[k]), *b = mrs_recording_get(c, cn[k]);
        assert_non_null(a);
        assert_non_null(b);
        /* The CSV prints 5 significant digits: agree to that rounding. */
        for (size_t i = 0; i < 73728; i++)
            if (fabs(a[i] - b[i]) > 5e-5 * fabs(a[i]) + 1e-12)
                fail_msg("%s[%zu]: mat %.17g csv %.17g", mn[k], i, a[i], b[i]);
    }
    mrs_recording_destroy(r);
    mrs_recording_destroy(c);
}

static void test_boucwen_needs_fs(void **state)
{
    (void)state;
    const char *f = "../shared/data/boucwen-benchmark/uval_multisine.mat";
    mrs_recording *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_recording_read(f, NULL, &r, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "no sample rate"));
    assert_non_null(strstr(e.msg, "--fs"));
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.fs = 750.0;
    r = read_ok(f, &o);
    assert_int_equal(mrs_recording_length(r), 8192);
    assert_int_equal(mrs_recording_channel_count(r), 1);
    assert_string_equal(mrs_recording_channel_name(r, 0), "uval_multisine");
    assert_true(mrs_recording_fs(r) == 750.0);
    double rms = 0;
    const double *u = mrs_recording_channel_data_const(r, 0);
    for (size_t i = 0; i < 8192; i++)
        rms += u[i] * u[i];
    rms = sqrt(rms / 8192);
    assert_true(fabs(rms - 50.0) < 1.0); /* README: 50 N RMS */
    mrs_recording_destroy(r);
}

static mrs_recording *make_rec(void)
{
    mrs_error e;
    size_t n = 1000;
    mrs_recording *r = mrs_recording_create(10000.0, n, &e);
    const char *names[] = {"t", "F_sa_fr", "a_sf", "i_fr"};
    const char *units[] = {"s", "N", "m s\xe2\x81\xbb\xc2\xb2", ""};
    uint64_t x = 12345;
    for (size_t k = 0; k < 4; k++) {
        double *d;
        assert_int_equal(mrs_recording_add_channel(r, names[k], units[k], NULL, &d, &e), MRS_OK);
        for (size_t i = 0; i < n; i++) {
            if (k == 0) {
                d[i] = (double)i / 10000.0;
                continue;
            }
            do {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                memcpy(&d[i], &x, sizeof x);
            } while (!isfinite(d[i]));
        }
    }
    assert_int_equal(mrs_recording_set_meta(r, "seed", "7", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(r, "params.k_t_fr", "210000", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(r, "empty", "", &e), MRS_OK);
    return r;
}

/* io.channels: a plain file gives the wanted vectors (and t, fs, units,
 * metadata) without the others, bit for bit; a list that matches nothing
 * reads everything; a compressed file is read whole. */
static void test_wanted_channels(void **state)
{
    (void)state;
    mrs_recording *a = make_rec();
    const mrs_mat_version vers[] = {MRS_MAT_V5_UNCOMPRESSED, MRS_MAT_V5};
    for (size_t v = 0; v < 2; v++) {
        char path[128];
        path_in(path, sizeof path, "wanted.mat");
        mrs_io_options o;
        mrs_io_options_default(&o);
        o.mat_version = vers[v];
        mrs_error e;
        if (mrs_recording_write(a, path, &o, &e))
            fail_msg("write: %s", e.msg);
        o.channels = "a_sf,nothere";
        mrs_recording *b = NULL;
        if (mrs_recording_read(path, &o, &b, &e))
            fail_msg("read: %s", e.msg);
        const size_t want = v == 0 ? 2 : 4; /* t and a_sf, or all from the compressed one */
        assert_int_equal(mrs_recording_channel_count(b), want);
        assert_true(mrs_recording_find(b, "t") >= 0 && mrs_recording_find(b, "a_sf") >= 0);
        assert_true(v == 1 || mrs_recording_find(b, "F_sa_fr") < 0);
        assert_memory_equal(mrs_recording_get(a, "a_sf"), mrs_recording_get(b, "a_sf"),
                            1000 * sizeof(double));
        assert_string_equal(mrs_recording_meta(b, "seed"), "7");
        assert_true(mrs_recording_fs(b) == 10000.0);
        mrs_recording_destroy(b);
        o.channels = "nothere";
        if (mrs_recording_read(path, &o, &b, &e))
            fail_msg("read: %s", e.msg);
        assert_int_equal(mrs_recording_channel_count(b), 4);
        mrs_recording_destroy(b);
        remove(path);
    }
    mrs_recording_destroy(a);
}

/* Whether the file at @p path is mapped into this process (Linux: listed in
 * /proc/self/maps); -1 when that cannot be told. */
static int is_mapped(const char *path)
{
    FILE *f = fopen("/proc/self/maps", "r");
    if (!f)
        return -1;
    char line[512]; /* the path is absolute (g_dir is made under /tmp) */
    int found = 0;
    while (fgets(line, sizeof line, f))
        found |= strstr(line, path) != NULL;
    fclose(f);
    return found;
}

static uint64_t file_hash(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    uint64_t h = 1469598103934665603u;
    int c;
    while ((c = fgetc(f)) != EOF)
        h = (h ^ (uint64_t)c) * 1099511628211u;
    fclose(f);
    return h;
}

/* A plain v5 file is mapped (issue 11): its channels are the file's pages,
 * the same samples as the copying reader's, held as long as the recording
 * lives; a caller that changes samples changes its own copy, never the
 * file; a view removed from the recording is not freed. */
static void test_mapped_read(void **state)
{
    (void)state;
    mrs_recording *a = make_rec();
    char path[128];
    path_in(path, sizeof path, "mapped.mat");
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.mat_version = MRS_MAT_V5_UNCOMPRESSED;
    mrs_error e;
    if (mrs_recording_write(a, path, &o, &e))
        fail_msg("write: %s", e.msg);
    const uint64_t h0 = file_hash(path);
    mrs_recording *m = read_ok(path, &o);
    o.no_map = 1;
    mrs_recording *c = read_ok(path, &o);
    assert_int_equal(is_mapped(path) != 0, 1); /* m maps it (or /proc is not there: -1) */
    assert_int_equal(mrs_recording_channel_count(m), mrs_recording_channel_count(c));
    for (size_t k = 0; k < mrs_recording_channel_count(c); k++) {
        assert_string_equal(mrs_recording_channel_name(m, k), mrs_recording_channel_name(c, k));
        assert_string_equal(mrs_recording_channel_unit(m, k), mrs_recording_channel_unit(c, k));
        assert_memory_equal(mrs_recording_channel_data_const(m, k),
                            mrs_recording_channel_data_const(c, k), 1000 * sizeof(double));
    }
    assert_string_equal(mrs_recording_meta(m, "seed"), "7");
    double *x = mrs_recording_channel_data(m, (size_t)mrs_recording_find(m, "a_sf"));
    for (size_t i = 0; i < 1000; i++)
        x[i] = 1.0;
    mrs_recording_remove(m, "F_sa_fr");
    mrs_recording_destroy(m);
    assert_int_equal(is_mapped(path) > 0, 0); /* released with the recording */
    assert_true(file_hash(path) == h0);     /* copy-on-write: the file is as written */
    m = read_ok(path, NULL);
    assert_memory_equal(mrs_recording_get(m, "a_sf"), mrs_recording_get(c, "a_sf"),
                        1000 * sizeof(double));
    mrs_recording_destroy(m);
    mrs_recording_destroy(c);
    mrs_recording_destroy(a);
    remove(path);
}

/* matio is loaded when a file needs it: a library that cannot be loaded is
 * one clear error naming the file and the library, never a crash; the real
 * one gives its functions. */
static void test_matio_lazy(void **state)
{
    (void)state;
    mrs_matio_api api;
    mrs_error e;
    assert_int_equal(mrs_matio_load("libmrs_no_such_matio.so.0", "x.mat", &api, &e),
                     MRS_EUNSUPPORTED);
    assert_non_null(strstr(e.msg, "x.mat: this MAT file needs matio (libmrs_no_such_matio.so.0), "
                                  "which cannot be loaded: "));
    assert_null(api.Open);
    const mrs_matio_api *mx = mrs_matio("y.mat", &e);
    assert_non_null(mx);
    assert_non_null(mx->Open);
    assert_true(mx == mrs_matio(NULL, &e)); /* loaded once */
}

static void test_round_trip(void **state)
{
    (void)state;
    mrs_recording *a = make_rec();
    const mrs_mat_version vers[] = {MRS_MAT_V5, MRS_MAT_V5_UNCOMPRESSED, MRS_MAT_V73};
    for (size_t v = 0; v < 3; v++) {
        char path[128];
        path_in(path, sizeof path, v == 2 ? "rt73.MAT" : "rt.mat");
        mrs_io_options o;
        mrs_io_options_default(&o);
        o.mat_version = vers[v];
        mrs_error e;
        if (mrs_recording_write(a, path, &o, &e))
            fail_msg("write v%zu: %s", v, e.msg);
        mrs_recording *b = read_ok(path, NULL);
        assert_true(mrs_recording_fs(b) == 10000.0);
        assert_int_equal(mrs_recording_length(b), 1000);
        assert_int_equal(mrs_recording_channel_count(b), 4);
        for (size_t k = 0; k < 4; k++) {
            assert_string_equal(mrs_recording_channel_name(a, k), mrs_recording_channel_name(b, k));
            assert_string_equal(mrs_recording_channel_unit(a, k), mrs_recording_channel_unit(b, k));
            assert_memory_equal(mrs_recording_channel_data_const(a, k),
                                mrs_recording_channel_data_const(b, k), 1000 * sizeof(double));
        }
        assert_int_equal(mrs_recording_meta_count(b), 3);
        assert_string_equal(mrs_recording_meta(b, "seed"), "7");
        assert_string_equal(mrs_recording_meta(b, "params.k_t_fr"), "210000");
        assert_string_equal(mrs_recording_meta(b, "empty"), "");
        mrs_recording_destroy(b);
        /* the file really is the flavour asked for */
        mat_t *m = Mat_Open(path, MAT_ACC_RDONLY);
        assert_non_null(m);
        assert_int_equal(Mat_GetVersion(m), v == 2 ? MAT_FT_MAT73 : MAT_FT_MAT5);
        matvar_t *fv = Mat_VarRead(m, "F_sa_fr");
        assert_non_null(fv);
        assert_int_equal(fv->dims[0], 1000); /* column vector */
        assert_int_equal(fv->dims[1], 1);
        if (v < 2)
            assert_int_equal(fv->compression, v == 0 ? MAT_COMPRESSION_ZLIB : MAT_COMPRESSION_NONE);
        Mat_VarFree(fv);
        Mat_Close(m);
        unlink(path);
    }
    char path[128];
    path_in(path, sizeof path, "bad.mat");
    mrs_error e;
    mrs_recording *r = mrs_recording_create(1.0, 1, &e);
    assert_int_equal(mrs_recording_add_channel(r, "F [N]", NULL, NULL, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_write(r, path, NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "channel 'F [N]' is not a valid MATLAB variable name"));
    mrs_recording_destroy(r);
    r = mrs_recording_create(1.0, 1, &e);
    assert_int_equal(mrs_recording_add_channel(r, "units", NULL, NULL, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_write(r, path, NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "'units' is reserved"));
    mrs_recording_destroy(r);
    mrs_recording_destroy(a);
}

/* ---------------- malformed files built with matio ---------------- */

static matvar_t *vec(const char *name, size_t r, size_t c, const double *d)
{
    size_t dims[2] = {r, c};
    return Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, (void *)(uintptr_t)d, 0);
}

static unsigned char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    assert_int_equal(fseek(f, 0, SEEK_END), 0);
    long len = ftell(f);
    assert_true(len > 0);
    rewind(f);
    unsigned char *b = malloc((size_t)len);
    assert_non_null(b);
    assert_int_equal(fread(b, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    *n = (size_t)len;
    return b;
}

static void expect_fail(const char *path, const mrs_io_options *o, mrs_status code,
                        const char *frag);

/* The direct v5 writer (the default, uncompressed) lays every variable out
 * byte for byte as matio does: the same recording written through matio
 * itself gives the same file after the 128-byte header (whose text differs:
 * matio's names itself and the date, mrsusp's is the same every time).
 * ASCII text here: for text with multi-byte UTF-8 characters matio 1.5.23
 * writes one byte more data than its dimensions (and the text) hold; the
 * direct writer writes the text. */
static void test_direct_v5_layout(void **state)
{
    (void)state;
    mrs_recording *a = make_rec();
    char p1[128], p2[128];
    path_in(p1, sizeof p1, "direct.mat");
    path_in(p2, sizeof p2, "matio.mat");
    mrs_error e;
    assert_int_equal(mrs_recording_set_unit(a, 2, "m/s^2", &e), MRS_OK);
    assert_int_equal(mrs_recording_write(a, p1, NULL, &e), MRS_OK);
    mat_t *m = Mat_CreateVer(p2, NULL, MAT_FT_MAT5);
    assert_non_null(m);
    const size_t nch = mrs_recording_channel_count(a), n = mrs_recording_length(a);
    for (size_t k = 0; k < nch; k++) {
        size_t dims[2] = {n, 1};
        matvar_t *v = Mat_VarCreate(mrs_recording_channel_name(a, k), MAT_C_DOUBLE, MAT_T_DOUBLE,
                                    2, dims,
                                    (void *)(uintptr_t)mrs_recording_channel_data_const(a, k),
                                    MAT_F_DONT_COPY_DATA);
        assert_int_equal(Mat_VarWrite(m, v, MAT_COMPRESSION_NONE), 0);
        Mat_VarFree(v);
    }
    double fs = mrs_recording_fs(a);
    size_t d1[2] = {1, 1};
    matvar_t *v = Mat_VarCreate("fs", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, d1, &fs, MAT_F_DONT_COPY_DATA);
    assert_int_equal(Mat_VarWrite(m, v, MAT_COMPRESSION_NONE), 0);
    Mat_VarFree(v);
    char text[1024];
    for (int t = 0; t < 2; t++) {
        size_t w = 0, cnt = t ? mrs_recording_meta_count(a) : nch;
        for (size_t k = 0; k < cnt; k++)
            w += (size_t)snprintf(text + w, sizeof text - w, "%s%s = %s", k ? "\n" : "",
                                  t ? mrs_recording_meta_key(a, k) : mrs_recording_channel_name(a, k),
                                  t ? mrs_recording_meta_value(a, k) : mrs_recording_channel_unit(a, k));
        size_t dt[2] = {1, w};
        v = Mat_VarCreate(t ? "metadata" : "units", MAT_C_CHAR, MAT_T_UTF8, 2, dt, text,
                          MAT_F_DONT_COPY_DATA);
        assert_int_equal(Mat_VarWrite(m, v, MAT_COMPRESSION_NONE), 0);
        Mat_VarFree(v);
    }
    Mat_Close(m);
    size_t n1, n2;
    unsigned char *b1 = slurp(p1, &n1), *b2 = slurp(p2, &n2);
    assert_int_equal(n1, n2);
    assert_memory_equal(b1 + 124, b2 + 124, n1 - 124); /* version, endianness, variables */
    assert_memory_equal(b1, "MATLAB 5.0 MAT-file", 19);
    /* the same recording gives the same bytes */
    assert_int_equal(mrs_recording_write(a, p2, NULL, &e), MRS_OK);
    free(b2);
    b2 = slurp(p2, &n2);
    assert_int_equal(n1, n2);
    assert_memory_equal(b1, b2, n1);
    free(b1);
    free(b2);
    /* and it reads back (the direct reader) as the compressed file does
     * (matio), UTF-8 units included */
    mrs_recording_destroy(a);
    a = make_rec();
    assert_int_equal(mrs_recording_write(a, p1, NULL, &e), MRS_OK);
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.mat_version = MRS_MAT_V5;
    assert_int_equal(mrs_recording_write(a, p2, &o, &e), MRS_OK);
    mrs_recording *r1 = read_ok(p1, NULL), *r2 = read_ok(p2, NULL);
    assert_int_equal(mrs_recording_channel_count(r1), mrs_recording_channel_count(r2));
    for (size_t k = 0; k < mrs_recording_channel_count(r1); k++) {
        assert_string_equal(mrs_recording_channel_name(r1, k), mrs_recording_channel_name(r2, k));
        assert_string_equal(mrs_recording_channel_unit(r1, k), mrs_recording_channel_unit(r2, k));
        assert_memory_equal(mrs_recording_channel_data_const(r1, k),
                            mrs_recording_channel_data_const(r2, k), n * sizeof(double));
    }
    assert_int_equal(mrs_recording_meta_count(r1), mrs_recording_meta_count(r2));
    for (size_t k = 0; k < mrs_recording_meta_count(r1); k++) {
        assert_string_equal(mrs_recording_meta_key(r1, k), mrs_recording_meta_key(r2, k));
        assert_string_equal(mrs_recording_meta_value(r1, k), mrs_recording_meta_value(r2, k));
    }
    assert_true(mrs_recording_fs(r1) == mrs_recording_fs(r2));
    mrs_recording_destroy(r1);
    mrs_recording_destroy(r2);
    mrs_recording_destroy(a);
    /* the direct reader sees the samples finite as they arrive; one that the
     * conversion to SI makes infinite is still refused */
    a = mrs_recording_create(10.0, 2, &e);
    const double big[2] = {1e306, 1.0};
    assert_int_equal(mrs_recording_add_channel(a, "F", "kN", big, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_write(a, p1, NULL, &e), MRS_OK);
    mrs_recording_destroy(a);
    expect_fail(p1, NULL, MRS_EFORMAT, "channel 'F' has a non-finite value (inf) at sample 0");
    unlink(p1);
    unlink(p2);
}

static void write_vars(const char *path, matvar_t **v, size_t n)
{
    mat_t *m = Mat_CreateVer(path, NULL, MAT_FT_MAT5);
    assert_non_null(m);
    for (size_t k = 0; k < n; k++) {
        assert_non_null(v[k]);
        assert_int_equal(Mat_VarWrite(m, v[k], MAT_COMPRESSION_NONE), 0);
        Mat_VarFree(v[k]);
    }
    Mat_Close(m);
}

static void expect_fail(const char *path, const mrs_io_options *o, mrs_status code,
                        const char *frag)
{
    mrs_recording *r = (mrs_recording *)(uintptr_t)1;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st = mrs_recording_read(path, o, &r, &e);
    if (st != code || r != NULL || !strstr(e.msg, frag) || !strstr(e.msg, path))
        fail_msg("%s: code %d (want %d) '%s', want '%s'", path, st, code, e.msg, frag);
}

static void test_malformed(void **state)
{
    (void)state;
    char p[128];
    double d[6] = {1, 2, 3, 4, 5, 6}, fs = 100, im[6] = {0};
    size_t dims[2];
    path_in(p, sizeof p, "m.mat");

    { /* complex */
        mat_complex_split_t z = {d, im};
        dims[0] = 1;
        dims[1] = 6;
        matvar_t *v[2] = {Mat_VarCreate("z", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, &z,
                                        MAT_F_COMPLEX),
                          vec("fs", 1, 1, &fs)};
        write_vars(p, v, 2);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'z' is complex");
    }
    { /* sparse */
        mat_uint32_t ir[2] = {0, 1}, jc[3] = {0, 1, 2};
        mat_sparse_t sp;
        memset(&sp, 0, sizeof sp);
        sp.nzmax = 2;
        sp.ir = ir;
        sp.nir = 2;
        sp.jc = jc;
        sp.njc = 3;
        sp.ndata = 2;
        sp.data = d;
        dims[0] = 2;
        dims[1] = 2;
        matvar_t *v[1] = {Mat_VarCreate("S", MAT_C_SPARSE, MAT_T_DOUBLE, 2, dims, &sp, 0)};
        write_vars(p, v, 1);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'S' is a sparse array");
    }
    { /* char */
        dims[0] = 1;
        dims[1] = 5;
        matvar_t *v[1] = {Mat_VarCreate("txt", MAT_C_CHAR, MAT_T_UINT8, 2, dims, "hello", 0)};
        write_vars(p, v, 1);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'txt' is a char array");
    }
    { /* struct */
        const char *fields[1] = {"a"};
        dims[0] = 1;
        dims[1] = 1;
        matvar_t *s = Mat_VarCreateStruct("st", 2, dims, fields, 1);
        Mat_VarSetStructFieldByName(s, "a", 0, vec(NULL, 1, 1, &fs));
        matvar_t *v[1] = {s};
        write_vars(p, v, 1);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'st' is a struct array");
    }
    { /* cell */
        dims[0] = 1;
        dims[1] = 1;
        matvar_t *c = Mat_VarCreate("cc", MAT_C_CELL, MAT_T_CELL, 2, dims, NULL, 0);
        Mat_VarSetCell(c, 0, vec(NULL, 1, 1, &fs));
        matvar_t *v[1] = {c};
        write_vars(p, v, 1);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'cc' is a cell array");
    }
    { /* empty */
        matvar_t *v[2] = {vec("e", 0, 0, NULL), vec("fs", 1, 1, &fs)};
        write_vars(p, v, 2);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'e' is empty");
    }
    { /* matrix */
        matvar_t *v[2] = {vec("M", 2, 3, d), vec("fs", 1, 1, &fs)};
        write_vars(p, v, 2);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'M' is a 2x3 matrix, not a vector");
        /* split: the longer dimension (3 columns) is time, 2 channels */
        mrs_io_options o;
        mrs_io_options_default(&o);
        o.split_matrix = 1;
        mrs_recording *r = read_ok(p, &o);
        assert_int_equal(mrs_recording_channel_count(r), 2);
        assert_int_equal(mrs_recording_length(r), 3);
        const double *m1 = mrs_recording_get(r, "M_1"), *m2 = mrs_recording_get(r, "M_2");
        /* column-major [1 3 5; 2 4 6] */
        assert_true(m1[0] == 1 && m1[1] == 3 && m1[2] == 5);
        assert_true(m2[0] == 2 && m2[2] == 6);
        mrs_recording_destroy(r);
    }
    { /* 3-D */
        size_t d3[3] = {1, 2, 3};
        matvar_t *v[1] = {Mat_VarCreate("c3", MAT_C_DOUBLE, MAT_T_DOUBLE, 3, d3, d, 0)};
        write_vars(p, v, 1);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'c3' has 3 dimensions");
    }
    { /* mismatched lengths */
        matvar_t *v[3] = {vec("a", 1, 6, d), vec("b", 5, 1, d), vec("fs", 1, 1, &fs)};
        write_vars(p, v, 3);
        expect_fail(p, NULL, MRS_EFORMAT,
                    "vectors of different lengths: 'a' has 6 samples, 'b' has 5");
    }
    { /* missing fs */
        matvar_t *v[1] = {vec("a", 1, 6, d)};
        write_vars(p, v, 1);
        expect_fail(p, NULL, MRS_ENOTFOUND, "no sample rate");
    }
    { /* fs not a scalar, fs twice, fs contradicting option, no channel */
        matvar_t *v[2] = {vec("a", 1, 6, d), vec("fs", 1, 2, d)};
        write_vars(p, v, 2);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 'fs' must be a positive scalar");
        matvar_t *w[3] = {vec("a", 1, 6, d), vec("fs", 1, 1, &fs), vec("Fs", 1, 1, &fs)};
        write_vars(p, w, 3);
        expect_fail(p, NULL, MRS_EFORMAT, "two sample-rate variables 'fs' and 'Fs'");
        matvar_t *x[2] = {vec("a", 1, 6, d), vec("fs", 1, 1, &fs)};
        write_vars(p, x, 2);
        mrs_io_options o;
        mrs_io_options_default(&o);
        o.fs = 200;
        expect_fail(p, &o, MRS_EFORMAT,
                    "contradictory sample rates: variable 'fs' gives 100 Hz, the --fs option gives 200");
        matvar_t *y[1] = {vec("fs", 1, 1, &fs)};
        write_vars(p, y, 1);
        expect_fail(p, NULL, MRS_EFORMAT, "no channel");
    }
    { /* NaN in a channel */
        double nd[3] = {1, NAN, 3};
        matvar_t *v[2] = {vec("x", 1, 3, nd), vec("fs", 1, 1, &fs)};
        write_vars(p, v, 2);
        expect_fail(p, NULL, MRS_EFORMAT, "channel 'x' has a non-finite value (nan) at sample 1");
    }
    { /* a non-uniform t */
        double t[6] = {0, 1, 2, 3, 5, 6};
        matvar_t *v[1] = {vec("t", 1, 6, t)};
        write_vars(p, v, 1);
        expect_fail(p, NULL, MRS_EFORMAT, "variable 't', sample 5: time column 't' is not uniformly sampled: it jumps by 2 s");
    }
    { /* other numeric classes are converted */
        int16_t i16[4] = {-3, 0, 7, 32767};
        float f32[4] = {0.5f, 1.25f, -2, 3};
        dims[0] = 4;
        dims[1] = 1;
        matvar_t *v[3] = {Mat_VarCreate("i", MAT_C_INT16, MAT_T_INT16, 2, dims, i16, 0),
                          Mat_VarCreate("f", MAT_C_SINGLE, MAT_T_SINGLE, 2, dims, f32, 0),
                          vec("fs", 1, 1, &fs)};
        write_vars(p, v, 3);
        mrs_recording *r = read_ok(p, NULL);
        assert_true(mrs_recording_get(r, "i")[0] == -3.0 && mrs_recording_get(r, "i")[3] == 32767.0);
        assert_true(mrs_recording_get(r, "f")[1] == 1.25);
        mrs_recording_destroy(r);
    }
    { /* not a MAT file, missing file */
        FILE *f = fopen(p, "w");
        fputs("this is not a MAT file\n", f);
        fclose(f);
        expect_fail(p, NULL, MRS_EFORMAT, "not a readable MAT file");
        mrs_recording *r = NULL;
        mrs_error e;
        assert_int_equal(mrs_recording_read("/nonexistent/x.mat", NULL, &r, &e), MRS_ENOTFOUND);
    }
    unlink(p);
}

static void test_truncated(void **state)
{
    (void)state;
    /* Copies of the real F16 file cut at several lengths: refused, never a crash. */
    FILE *in = fopen("../shared/data/f16-gvt/F16Data_FullMSine_Level1.mat", "rb");
    assert_non_null(in);
    static char buf[3 << 20];
    size_t n = fread(buf, 1, sizeof buf, in);
    fclose(in);
    assert_true(n > 1000000);
    char p[128];
    path_in(p, sizeof p, "trunc.mat");
    const size_t cuts[] = {100, 128, 200, 1000, 100000, 1000000, 2000000, 2790000};
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.split_matrix = 1;
    for (size_t k = 0; k < sizeof cuts / sizeof cuts[0]; k++) {
        FILE *f = fopen(p, "wb");
        assert_int_equal(fwrite(buf, 1, cuts[k], f), cuts[k]);
        fclose(f);
        mrs_recording *r = NULL;
        mrs_error e;
        mrs_status st = mrs_recording_read(p, &o, &r, &e);
        if (st == MRS_OK || !strstr(e.msg, p))
            fail_msg("cut at %zu: code %d '%s'", cuts[k], st, e.msg);
        assert_null(r);
    }
    unlink(p);
}

static void test_alloc_failures(void **state)
{
    (void)state;
    mrs_recording *a = make_rec();
    char p[128];
    path_in(p, sizeof p, "af.mat");
    mrs_error e;
    assert_int_equal(mrs_recording_write(a, p, NULL, &e), MRS_OK);
    for (int w = 0; w < 2; w++) {
        long failures = 0;
        for (long n = 0;; n++) {
            fail_alloc_begin(n, FAIL_ONCE);
            mrs_recording *r = NULL;
            mrs_status st = w ? mrs_recording_write(a, p, NULL, &e) : mrs_recording_read(p, NULL, &r, &e);
            int reached = fail_alloc_end();
            if (st != MRS_OK) {
                if (st != MRS_ENOMEM)
                    fail_msg("%s allocation %ld: code %d '%s'", w ? "write" : "read", n, st, e.msg);
                failures++;
            }
            mrs_recording_destroy(r);
            if (!reached) {
                assert_int_equal(st, MRS_OK);
                break;
            }
        }
        assert_true(failures >= 3);
    }
    int ntmp = 0;
    /* no temp files left behind by the failed writes */
    char cmd[160];
    snprintf(cmd, sizeof cmd, "ls %s | grep -c '\\.tmp$' > /dev/null", g_dir);
    ntmp = system(cmd) == 0;
    assert_int_equal(ntmp, 0);
    mrs_recording_destroy(a);
    unlink(p);
}

/* The readers and writers run two threads inside a call and leave none
 * behind: a process that forks after using them can use them in the child
 * (an OpenMP pool, as a first version had, deadlocked that child). */
static void test_fork_after_io(void **state)
{
    (void)state;
    mrs_recording *a = make_rec();
    char p1[128], p2[128];
    path_in(p1, sizeof p1, "fork.mat");
    path_in(p2, sizeof p2, "fork.csv");
    mrs_error e;
    assert_int_equal(mrs_recording_write(a, p1, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_write(a, p2, NULL, &e), MRS_OK);
    mrs_recording *b = read_ok(p1, NULL);
    mrs_recording_destroy(b);
    fflush(NULL);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        alarm(30); /* a deadlock ends the child, and the test fails */
        mrs_recording *r = NULL;
        int ok = mrs_recording_read(p1, NULL, &r, &e) == MRS_OK &&
                 mrs_recording_write(r, p2, NULL, &e) == MRS_OK;
        mrs_recording_destroy(r);
        _exit(ok ? 0 : 1);
    }
    int status = 0;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 0);
    mrs_recording_destroy(a);
    unlink(p1);
    unlink(p2);
}

static int setup(void **state)
{
    (void)state;
    mrs_library_init();
    snprintf(g_dir, sizeof g_dir, "/tmp/mrs_io_mat_XXXXXX");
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
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_f16_mat_vs_csv), cmocka_unit_test(test_boucwen_needs_fs),
        cmocka_unit_test(test_round_trip),     cmocka_unit_test(test_malformed),
        cmocka_unit_test(test_wanted_channels), cmocka_unit_test(test_mapped_read),
        cmocka_unit_test(test_matio_lazy),
        cmocka_unit_test(test_truncated),      cmocka_unit_test(test_alloc_failures),
        cmocka_unit_test(test_direct_v5_layout), cmocka_unit_test(test_fork_after_io),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
