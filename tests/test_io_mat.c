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

#if defined(__has_include)
#if __has_include(<zlib.h>)
#include <zlib.h>
#endif
#endif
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
    /* Acceleration is a 3x73728 matrix: without splitting it is skipped
     * (and named in the note), and refused when asked for */
    mrs_io_options o;
    mrs_io_options_default(&o);
    r = read_ok(mat, &o);
    assert_int_equal(mrs_recording_channel_count(r), 2);
    const char *note = mrs_recording_meta(r, MRS_READ_NOTE_PREFIX "skipped");
    assert_non_null(note);
    assert_non_null(strstr(note, "'Acceleration' is a 3x73728 matrix, not a vector "
                                 "(--split-matrix makes it channels"));
    mrs_recording_destroy(r);
    o.channels = "Force,Acceleration";
    assert_int_equal(mrs_recording_read(mat, &o, &r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "channel 'Acceleration' cannot be read: variable "
                                  "'Acceleration' is a 3x73728 matrix, not a vector"));
    o.channels = NULL;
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

/* The compressed writer (--compress; zlib, two variables at a time): every
 * miCOMPRESSED element inflates to exactly the plain file's miMATRIX element
 * in the same order, the header is the plain one (no date), and the same
 * recording gives the same bytes. (Without zlib at build time matio
 * compresses, and this checks nothing of it.) */
static void test_compressed_layout(void **state)
{
    (void)state;
#if defined(__has_include)
#if __has_include(<zlib.h>)
    mrs_recording *a = make_rec();
    char p1[128], p2[128];
    path_in(p1, sizeof p1, "plain.mat");
    path_in(p2, sizeof p2, "zlib.mat");
    mrs_error e;
    mrs_io_options o;
    mrs_io_options_default(&o);
    assert_int_equal(mrs_recording_write(a, p1, &o, &e), MRS_OK);
    o.mat_version = MRS_MAT_V5;
    assert_int_equal(mrs_recording_write(a, p2, &o, &e), MRS_OK);
    size_t n1, n2;
    unsigned char *b1 = slurp(p1, &n1), *b2 = slurp(p2, &n2);
    char head[117];
    memcpy(head, b2, 116);
    head[116] = '\0';
    if (!strstr(head, "Created by: mrsusp")) { /* matio's: not this writer */
        free(b1);
        free(b2);
        mrs_recording_destroy(a);
        skip();
    }
    assert_memory_equal(b1, b2, 128); /* the same header */
    size_t at1 = 128, at2 = 128, elements = 0;
    while (at2 < n2) {
        uint32_t type, size;
        memcpy(&type, b2 + at2, 4);
        memcpy(&size, b2 + at2 + 4, 4);
        assert_int_equal(type, 15); /* miCOMPRESSED */
        assert_true(at2 + 8 + size <= n2);
        uint32_t body;
        memcpy(&body, b1 + at1 + 4, 4);
        const size_t want = 8 + (size_t)body; /* the plain element, tag included */
        unsigned char *out = malloc(want + 16);
        assert_non_null(out);
        uLongf got = (uLongf)(want + 16);
        assert_int_equal(uncompress(out, &got, b2 + at2 + 8, size), Z_OK);
        assert_int_equal((size_t)got, want);
        assert_memory_equal(out, b1 + at1, want);
        free(out);
        at1 += want;
        at2 += 8 + size;
        elements++;
    }
    assert_int_equal(at1, n1); /* every plain element had its compressed one */
    assert_true(elements >= mrs_recording_channel_count(a) + 2);
    /* the same bytes again */
    assert_int_equal(mrs_recording_write(a, p2, &o, &e), MRS_OK);
    size_t n3;
    unsigned char *b3 = slurp(p2, &n3);
    assert_int_equal(n2, n3);
    assert_memory_equal(b2, b3, n2);
    free(b1);
    free(b2);
    free(b3);
    mrs_recording_destroy(a);
#else
    skip();
#endif
#else
    skip();
#endif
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

/* ---------------- lab files (the reader's audit) ---------------- */

static void fix_path(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "tests/fixtures/mat_lab/%s", name);
}

static void write_vars_c(const char *path, matvar_t **v, size_t n, enum matio_compression comp)
{
    mat_t *m = Mat_CreateVer(path, NULL, MAT_FT_MAT5);
    assert_non_null(m);
    for (size_t k = 0; k < n; k++) {
        assert_non_null(v[k]);
        assert_int_equal(Mat_VarWrite(m, v[k], comp), 0);
        Mat_VarFree(v[k]);
    }
    Mat_Close(m);
}

static matvar_t *text_var(const char *name, const char *s)
{
    size_t dims[2] = {1, strlen(s)};
    return Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UTF8, 2, dims, (void *)(uintptr_t)s, 0);
}

/* A reader's note (MRS_READ_NOTE_PREFIX + @p what), or NULL. */
static const char *note_of(const mrs_recording *r, const char *what)
{
    char key[64];
    snprintf(key, sizeof key, "%s%s", MRS_READ_NOTE_PREFIX, what);
    return mrs_recording_meta(r, key);
}

/* Channel @p name of the file at @p path as matio reads it (doubles). */
static double *matio_doubles(const char *path, const char *name, size_t *n)
{
    mat_t *m = Mat_Open(path, MAT_ACC_RDONLY);
    assert_non_null(m);
    matvar_t *v = Mat_VarRead(m, name);
    assert_non_null(v);
    assert_int_equal(v->class_type, MAT_C_DOUBLE);
    *n = v->dims[0] * v->dims[1];
    double *d = malloc(*n * sizeof *d);
    assert_non_null(d);
    memcpy(d, v->data, *n * sizeof *d);
    Mat_VarFree(v);
    Mat_Close(m);
    return d;
}

/* t, x (n samples), fs and the extras of a lab file: a scalar, a text, a
 * short vector, a 3x3 matrix. */
static void make_extras_file(const char *path, enum matio_compression comp, size_t n)
{
    double t[64], x[64], temp = 23.5, gains[3] = {1, 2, 3}, fs = 100;
    double calib[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    assert_true(n <= 64);
    for (size_t i = 0; i < n; i++) {
        t[i] = (double)i / 100.0;
        x[i] = sin(0.3 * (double)i);
    }
    matvar_t *v[7] = {vec("t", n, 1, t),           vec("x", n, 1, x),
                      vec("fs", 1, 1, &fs),        vec("temperature", 1, 1, &temp),
                      text_var("comment", "run 3"), vec("gains", 1, 3, gains),
                      vec("calib", 3, 3, calib)};
    write_vars_c(path, v, 7, comp);
}

/* D1: the same variables give the same recording and the same note whether
 * the file is plain (the direct reader) or compressed (matio): what cannot
 * be a channel is skipped and named; asked for, it is refused naming the
 * variable and why, in both. */
static void test_extras_both_paths(void **state)
{
    (void)state;
    char p[2][128];
    path_in(p[0], sizeof p[0], "extras_plain.mat");
    path_in(p[1], sizeof p[1], "extras_z.mat");
    make_extras_file(p[0], MAT_COMPRESSION_NONE, 40);
    make_extras_file(p[1], MAT_COMPRESSION_ZLIB, 40);
    mrs_recording *r[2];
    for (int k = 0; k < 2; k++) {
        r[k] = read_ok(p[k], NULL);
        if (k == 0) /* the plain file took the direct reader's path */
            assert_int_equal(is_mapped(p[0]) != 0, 1);
        assert_int_equal(mrs_recording_channel_count(r[k]), 2);
        assert_string_equal(mrs_recording_channel_name(r[k], 0), "t");
        assert_string_equal(mrs_recording_channel_name(r[k], 1), "x");
        assert_int_equal(mrs_recording_length(r[k]), 40);
        assert_true(mrs_recording_fs(r[k]) == 100.0);
    }
    assert_memory_equal(mrs_recording_get(r[0], "x"), mrs_recording_get(r[1], "x"),
                        40 * sizeof(double));
    const char *n0 = note_of(r[0], "skipped"), *n1 = note_of(r[1], "skipped");
    assert_non_null(n0);
    assert_non_null(n1);
    assert_string_equal(n0, n1);
    assert_string_equal(n0, "skipped 4 variables that are not channels: 'temperature' is a "
                            "scalar; 'comment' is a char array; 'gains' has 3 samples, the "
                            "channels 40; 'calib' is a 3x3 matrix, not a vector (--split-matrix "
                            "makes it channels calib_1, calib_2, ...)");
    mrs_recording_destroy(r[0]);
    mrs_recording_destroy(r[1]);
    static const struct {
        const char *ask, *frag;
    } refused[] = {
        {"x,temperature", "channel 'temperature' cannot be read: variable 'temperature' is a "
                          "scalar; channels are real numeric vectors of the recording's length"},
        {"comment", "channel 'comment' cannot be read: variable 'comment' is a char array"},
        {"x,gains", "channel 'gains' cannot be read: variable 'gains' has 3 samples, the "
                    "channels 40"},
        {"calib_2", "channel 'calib_2' cannot be read: variable 'calib' is a 3x3 matrix, not a "
                    "vector (--split-matrix"},
    };
    mrs_io_options o;
    mrs_io_options_default(&o);
    for (int k = 0; k < 2; k++) {
        for (size_t j = 0; j < sizeof refused / sizeof refused[0]; j++) {
            o.channels = refused[j].ask;
            expect_fail(p[k], &o, MRS_EFORMAT, refused[j].frag);
        }
        o.channels = "x";
        mrs_recording *b = read_ok(p[k], &o);
        assert_int_equal(mrs_recording_channel_count(b), 2);
        assert_non_null(note_of(b, "skipped"));
        mrs_recording_destroy(b);
        /* split: calib's 3 samples are not the channels' 40 */
        o.channels = NULL;
        o.split_matrix = 1;
        b = read_ok(p[k], &o);
        assert_non_null(strstr(note_of(b, "skipped"),
                               "'calib' is a 3x3 matrix of 3 samples, the channels 40"));
        mrs_recording_destroy(b);
        o.split_matrix = 0;
    }
    /* only extras: no channel, and the message says what the first one is */
    double temp = 23.5;
    matvar_t *w[2] = {vec("temperature", 1, 1, &temp), text_var("comment", "run 3")};
    write_vars_c(p[0], w, 2, MAT_COMPRESSION_NONE);
    expect_fail(p[0], NULL, MRS_EFORMAT,
                "no channel: the file holds no numeric vector; variable 'temperature' is a "
                "scalar (nor are the other variables channels)");
    unlink(p[0]);
    unlink(p[1]);
}

/* D1 with files as scipy and Octave write them (tests/fixtures/mat_lab,
 * gen_mat_lab.py): compressed with every kind of extra, a struct, a cell,
 * a 3x3 matrix, Octave's -v7 with a text. The channels are matio's own
 * read of the same variables, bit for bit. */
static void test_lab_extras(void **state)
{
    (void)state;
    static const struct {
        const char *file, *note, *ask, *refusal;
        size_t nch;
    } c[] = {
        {"lab_extras_z.mat",
         "skipped 6 variables that are not channels: 'temperature' is a scalar; 'comment' is a "
         "char array; 'gains' has 3 samples, the channels 300; 'info' is a struct array; "
         "'calib' is a 3x3 matrix, not a vector (--split-matrix makes it channels calib_1, "
         "calib_2, ...); 'names' is a cell array",
         "F_sa_fr,info", "channel 'info' cannot be read: variable 'info' is a struct array", 3},
        {"lab_info.mat", "skipped 1 variable that is not a channel: 'info' is a struct array",
         "info", "channel 'info' cannot be read: variable 'info' is a struct array", 3},
        {"lab_names.mat", "skipped 1 variable that is not a channel: 'names' is a cell array",
         "names", "channel 'names' cannot be read: variable 'names' is a cell array", 3},
        {"lab_calib.mat",
         "skipped 1 variable that is not a channel: 'calib' is a 3x3 matrix, not a vector "
         "(--split-matrix makes it channels calib_1, calib_2, ...)",
         "calib", "channel 'calib' cannot be read: variable 'calib' is a 3x3 matrix", 3},
        {"octave_v7.mat", "skipped 1 variable that is not a channel: 'comment' is a char array",
         "comment", "channel 'comment' cannot be read: variable 'comment' is a char array", 2},
    };
    mrs_io_options o;
    mrs_io_options_default(&o);
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        char p[128];
        fix_path(p, sizeof p, c[k].file);
        mrs_recording *r = read_ok(p, NULL);
        assert_int_equal(mrs_recording_channel_count(r), c[k].nch);
        assert_int_equal(mrs_recording_length(r), 300);
        assert_true(mrs_recording_fs(r) == 1000.0);
        const char *note = note_of(r, "skipped");
        if (!note || strcmp(note, c[k].note) != 0)
            fail_msg("%s: note '%s', want '%s'", p, note ? note : "(none)", c[k].note);
        size_t n;
        double *ref = matio_doubles(p, "F_sa_fr", &n);
        assert_int_equal(n, 300);
        assert_memory_equal(mrs_recording_get(r, "F_sa_fr"), ref, n * sizeof(double));
        free(ref);
        mrs_recording_destroy(r);
        o.channels = c[k].ask;
        expect_fail(p, &o, MRS_EFORMAT, c[k].refusal);
        o.channels = NULL;
    }
}

/* The channels' length: the most common one (each variable once), a tie
 * decided by the time vector, else refused; with io.channels, among the
 * vectors asked for (and t). The same in both paths. */
static void test_channel_length_rule(void **state)
{
    (void)state;
    double a[16], fs = 100;
    for (size_t i = 0; i < 16; i++)
        a[i] = (double)i / 100.0;
    char p[128];
    path_in(p, sizeof p, "len.mat");
    const enum matio_compression comps[2] = {MAT_COMPRESSION_NONE, MAT_COMPRESSION_ZLIB};
    mrs_io_options o;
    mrs_io_options_default(&o);
    for (int k = 0; k < 2; k++) {
        /* t and x (10) against g1, g2 (3): a tie, decided by t */
        matvar_t *v1[5] = {vec("g1", 1, 3, a), vec("t", 10, 1, a), vec("g2", 3, 1, a),
                           vec("x", 10, 1, a), vec("fs", 1, 1, &fs)};
        write_vars_c(p, v1, 5, comps[k]);
        mrs_recording *r = read_ok(p, NULL);
        assert_int_equal(mrs_recording_length(r), 10);
        assert_int_equal(mrs_recording_channel_count(r), 2);
        assert_non_null(strstr(note_of(r, "skipped"), "'g1' has 3 samples, the channels 10; "
                                                      "'g2' has 3 samples, the channels 10"));
        mrs_recording_destroy(r);
        /* no t: the most common */
        matvar_t *v2[4] = {vec("g", 1, 3, a), vec("x", 10, 1, a), vec("y", 10, 1, a),
                           vec("fs", 1, 1, &fs)};
        write_vars_c(p, v2, 4, comps[k]);
        r = read_ok(p, NULL);
        assert_int_equal(mrs_recording_length(r), 10);
        assert_int_equal(mrs_recording_channel_count(r), 2);
        mrs_recording_destroy(r);
        /* a tie without t: refused, naming one of each length */
        matvar_t *v3[3] = {vec("a", 1, 8, a), vec("b", 5, 1, a), vec("fs", 1, 1, &fs)};
        write_vars_c(p, v3, 3, comps[k]);
        expect_fail(p, NULL, MRS_EFORMAT,
                    "vectors of different lengths: 'a' has 8 samples, 'b' has 5, as many "
                    "variables of each length");
        /* three calibration vectors outnumber the one signal, unless it is asked for */
        matvar_t *v4[5] = {vec("x", 12, 1, a), vec("c1", 4, 1, a), vec("c2", 4, 1, a),
                           vec("c3", 4, 1, a), vec("fs", 1, 1, &fs)};
        write_vars_c(p, v4, 5, comps[k]);
        r = read_ok(p, NULL);
        assert_int_equal(mrs_recording_length(r), 4);
        assert_non_null(strstr(note_of(r, "skipped"), "'x' has 12 samples, the channels 4"));
        mrs_recording_destroy(r);
        o.channels = "x";
        r = read_ok(p, &o);
        assert_int_equal(mrs_recording_length(r), 12);
        assert_int_equal(mrs_recording_channel_count(r), 1);
        assert_string_equal(mrs_recording_channel_name(r, 0), "x");
        mrs_recording_destroy(r);
        o.channels = NULL;
    }
    unlink(p);
}

/* D3: integer DAQ channels. NAME_scale and NAME_offset scale channel NAME
 * (value = counts · scale + offset, recorded as mat_scale_NAME); one
 * without a scale is read as counts, its unit 'counts' (which a command
 * needing a physical unit refuses, unless --units says what it is) and
 * noted; single and logical channels are read as they are, no note. */
static void test_int_counts_and_scale(void **state)
{
    (void)state;
    char p[128];
    fix_path(p, sizeof p, "lab_int16.mat");
    mrs_recording *r = read_ok(p, NULL);
    assert_int_equal(mrs_recording_channel_count(r), 5);
    mat_t *m = Mat_Open(p, MAT_ACC_RDONLY);
    assert_non_null(m);
    matvar_t *f = Mat_VarRead(m, "F_sa_fr"), *z = Mat_VarRead(m, "z_sa_fr");
    matvar_t *a = Mat_VarRead(m, "a_sf");
    assert_true(f && z && a);
    assert_int_equal(f->class_type, MAT_C_INT16);
    assert_int_equal(a->class_type, MAT_C_SINGLE);
    const double *F = mrs_recording_get(r, "F_sa_fr"), *Z = mrs_recording_get(r, "z_sa_fr");
    const double *A = mrs_recording_get(r, "a_sf"), *T = mrs_recording_get(r, "trig");
    assert_true(F && Z && A && T);
    size_t ntrig = 0;
    for (size_t i = 0; i < 300; i++) {
        const double want = (double)((const int16_t *)f->data)[i] * 0.01 + -2.5;
        if (F[i] != want) /* one multiply and one add, as the reader does */
            fail_msg("F_sa_fr[%zu] = %.17g, want %.17g", i, F[i], want);
        assert_true(Z[i] == (double)((const int16_t *)z->data)[i]);
        assert_true(A[i] == (double)((const float *)a->data)[i]);
        assert_true(T[i] == 0.0 || T[i] == 1.0);
        ntrig += T[i] == 1.0;
    }
    assert_int_equal(ntrig, 6);
    Mat_VarFree(f);
    Mat_VarFree(z);
    Mat_VarFree(a);
    Mat_Close(m);
    assert_string_equal(mrs_recording_meta(r, "mat_scale_F_sa_fr"),
                        "int16 x 0.01 + -2.5 (variables F_sa_fr_scale, F_sa_fr_offset)");
    const long kz = mrs_recording_find(r, "z_sa_fr"), kf = mrs_recording_find(r, "F_sa_fr");
    assert_string_equal(mrs_recording_channel_unit(r, (size_t)kz), "counts");
    assert_string_equal(mrs_recording_channel_unit(r, (size_t)kf), "");
    assert_string_equal(mrs_recording_channel_unit(r, (size_t)mrs_recording_find(r, "trig")), "");
    const char *note = note_of(r, "counts");
    assert_non_null(note);
    assert_non_null(strstr(note, "channel 'z_sa_fr' (int16) holds integers and the file has no "
                                 "scale variable (NAME_scale) for it: read as raw counts"));
    assert_null(strstr(note, "F_sa_fr"));
    assert_null(strstr(note, "trig"));
    assert_null(note_of(r, "skipped")); /* the scales are used, not skipped */
    mrs_error e;
    assert_int_equal(mrs_recording_check_unit(r, "z_sa_fr", &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "channel 'z_sa_fr' holds integer counts without a scale"));
    assert_int_equal(mrs_recording_check_unit(r, "F_sa_fr", &e), MRS_OK);
    mrs_recording_destroy(r);
    /* --units says what the counts are */
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.units = "z_sa_fr=mm";
    r = read_ok(p, &o);
    assert_int_equal(mrs_recording_check_unit(r, "z_sa_fr", &e), MRS_OK);
    assert_true(mrs_recording_get(r, "z_sa_fr")[0] == 3.0); /* 3000 mm */
    mrs_recording_destroy(r);

    /* a plain double file (the direct reader, mapped): the scale applies to
     * the recording's copy, never the file; an orphan scale is skipped; a
     * scale of 0 or an offset of NaN is refused, unless its channel is not
     * read */
    double x[8] = {1, 2, 3, 4, 5, 6, 7, 8}, two = 2, one = 1, three = 3, zero = 0, nan = NAN;
    double fs = 10;
    path_in(p, sizeof p, "scaled.mat");
    matvar_t *v[6] = {vec("x", 8, 1, x),  vec("x_scale", 1, 1, &two), vec("x_offset", 1, 1, &one),
                      vec("y", 8, 1, x),  vec("orphan_scale", 1, 1, &three),
                      vec("fs", 1, 1, &fs)};
    write_vars_c(p, v, 6, MAT_COMPRESSION_NONE);
    const uint64_t h0 = file_hash(p);
    r = read_ok(p, NULL);
    assert_int_equal(is_mapped(p) != 0, 1);
    for (size_t i = 0; i < 8; i++) {
        assert_true(mrs_recording_get(r, "x")[i] == 2 * x[i] + 1);
        assert_true(mrs_recording_get(r, "y")[i] == x[i]);
    }
    assert_string_equal(mrs_recording_meta(r, "mat_scale_x"),
                        "double x 2 + 1 (variables x_scale, x_offset)");
    assert_string_equal(note_of(r, "skipped"),
                        "skipped 1 variable that is not a channel: 'orphan_scale' is a scalar, "
                        "and no channel 'orphan' to scale");
    assert_null(note_of(r, "counts"));
    mrs_recording_destroy(r);
    assert_true(file_hash(p) == h0);
    matvar_t *w[4] = {vec("x", 8, 1, x), vec("x_scale", 1, 1, &zero), vec("y", 8, 1, x),
                      vec("fs", 1, 1, &fs)};
    write_vars_c(p, w, 4, MAT_COMPRESSION_NONE);
    expect_fail(p, NULL, MRS_EFORMAT,
                "variable 'x_scale' = 0 cannot scale channel 'x' (a finite, non-zero number");
    o.units = NULL;
    o.channels = "y"; /* x is not read: its scale is not used */
    r = read_ok(p, &o);
    assert_int_equal(mrs_recording_channel_count(r), 1);
    assert_null(note_of(r, "skipped"));
    mrs_recording_destroy(r);
    o.channels = NULL;
    matvar_t *u[3] = {vec("x", 8, 1, x), vec("x_offset", 1, 1, &nan), vec("fs", 1, 1, &fs)};
    write_vars_c(p, u, 3, MAT_COMPRESSION_ZLIB);
    expect_fail(p, NULL, MRS_EFORMAT, "variable 'x_offset' = nan cannot offset channel 'x'");
    unlink(p);
}

/* D7: Octave's own formats, and HDF5 without the MAT 7.3 header, are named
 * for what they are, with what to do; not "bad or truncated header". */
static void test_octave_formats(void **state)
{
    (void)state;
    static const struct {
        const char *file, *what;
    } c[] = {
        {"octave_text.mat", "an Octave text file (save -text), not a MAT file"},
        {"octave_binary.mat", "an Octave binary file (save -binary), not a MAT file"},
        {"octave_hdf5.mat", "an HDF5 file without the MAT 7.3 header (as Octave's save -hdf5 "
                            "writes), not a MAT file"},
        {"octave_zip.mat", "a gzip-compressed file (as Octave's save -zip writes)"},
    };
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        char p[128];
        fix_path(p, sizeof p, c[k].file);
        expect_fail(p, NULL, MRS_EUNSUPPORTED, c[k].what);
        expect_fail(p, NULL, MRS_EUNSUPPORTED, "save -v7 (or -mat7-binary)");
    }
    /* the header test is on the first bytes only: an Octave binary file
     * with a big-endian tag too */
    char p[128];
    path_in(p, sizeof p, "octave_be.mat");
    FILE *fo = fopen(p, "wb");
    assert_non_null(fo);
    fputs("Octave-1-B\0\0\0", fo);
    fclose(fo);
    expect_fail(p, NULL, MRS_EUNSUPPORTED, "an Octave binary file (save -binary)");
    unlink(p);
}

/* A missing channel's message names every channel of the file: the
 * vectors the direct reader leaves unread (io.channels) are listed in
 * MRS_META_SKIPPED, which mrs_recording_require() adds; notes of an earlier
 * read that a written recording carries in its metadata are not this
 * file's, and dropped. */
static void test_unread_channels_and_old_notes(void **state)
{
    (void)state;
    double x[6] = {0, 0.1, 0.2, 0.3, 0.4, 0.5}, fs = 10;
    char p[128];
    path_in(p, sizeof p, "fc.mat");
    matvar_t *v[5] = {vec("t", 6, 1, x), vec("a", 6, 1, x), vec("b", 6, 1, x),
                      vec("c", 6, 1, x), vec("fs", 1, 1, &fs)};
    write_vars_c(p, v, 5, MAT_COMPRESSION_NONE);
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.channels = "a,zz";
    mrs_recording *r = read_ok(p, &o);
    assert_int_equal(mrs_recording_channel_count(r), 2); /* t, a */
    assert_string_equal(mrs_recording_meta(r, MRS_META_SKIPPED), "b,c");
    mrs_error e;
    assert_int_equal(mrs_recording_require(r, "zz", NULL, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "missing channel 'zz' (channels present: t, a; not read: b,c)"));
    mrs_recording_destroy(r);
    r = read_ok(p, NULL); /* everything read: nothing to add */
    assert_null(mrs_recording_meta(r, MRS_META_SKIPPED));
    assert_int_equal(mrs_recording_set_meta(r, MRS_READ_NOTE_PREFIX "skipped", "old", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(r, MRS_META_SKIPPED, "old", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(r, "seed", "1", &e), MRS_OK);
    assert_int_equal(mrs_recording_write(r, p, NULL, &e), MRS_OK);
    mrs_recording_destroy(r);
    r = read_ok(p, NULL);
    assert_null(note_of(r, "skipped"));
    assert_null(mrs_recording_meta(r, MRS_META_SKIPPED));
    assert_string_equal(mrs_recording_meta(r, "seed"), "1");
    mrs_recording_destroy(r);
    unlink(p);
}

/* Every allocation of the new steps (the variables' judgement, scales,
 * notes) failing in turn: MRS_ENOMEM, never another error or a leak (the
 * ASan build checks those), through both paths. */
static void test_alloc_failures_lab(void **state)
{
    (void)state;
    char p[3][128];
    path_in(p[0], sizeof p[0], "af_plain.mat");
    make_extras_file(p[0], MAT_COMPRESSION_NONE, 40);
    {
        double x[8] = {1, 2, 3, 4, 5, 6, 7, 8}, two = 2, three = 3, fs = 10;
        matvar_t *v[5] = {vec("x", 8, 1, x), vec("x_scale", 1, 1, &two), vec("y", 8, 1, x),
                          vec("orphan_scale", 1, 1, &three), vec("fs", 1, 1, &fs)};
        path_in(p[1], sizeof p[1], "af_scaled.mat");
        write_vars_c(p[1], v, 5, MAT_COMPRESSION_NONE);
    }
    fix_path(p[2], sizeof p[2], "lab_int16.mat");
    mrs_io_options o;
    mrs_io_options_default(&o);
    for (int f = 0; f < 3; f++) {
        for (int w = 0; w < 2; w++) {
            o.channels = w ? "x,y,F_sa_fr" : NULL;
            long failures = 0;
            for (long n = 0;; n++) {
                fail_alloc_begin(n, FAIL_ONCE);
                mrs_recording *r = NULL;
                mrs_error e;
                mrs_status st = mrs_recording_read(p[f], &o, &r, &e);
                int reached = fail_alloc_end();
                if (st != MRS_OK) {
                    if (st != MRS_ENOMEM)
                        fail_msg("%s allocation %ld: code %d '%s'", p[f], n, st, e.msg);
                    failures++;
                }
                mrs_recording_destroy(r);
                if (!reached) {
                    assert_int_equal(st, MRS_OK);
                    break;
                }
            }
            assert_true(failures >= 5);
        }
    }
    unlink(p[0]);
    unlink(p[1]);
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
        cmocka_unit_test(test_extras_both_paths), cmocka_unit_test(test_lab_extras),
        cmocka_unit_test(test_channel_length_rule), cmocka_unit_test(test_int_counts_and_scale),
        cmocka_unit_test(test_octave_formats), cmocka_unit_test(test_unread_channels_and_old_notes),
        cmocka_unit_test(test_alloc_failures_lab), cmocka_unit_test(test_compressed_layout),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
