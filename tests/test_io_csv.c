/* CSV reader/writer tests: real files, quirks, malformed inputs, round trip,
 * exact number parsing, allocation failures. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "io/io_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

#include "fail_alloc.h"

static char g_dir[64];

static void path_in(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "%s/%s", g_dir, name);
}

static void write_bytes(const char *path, const char *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
}

static mrs_recording *read_ok(const char *path, const mrs_io_options *o)
{
    mrs_recording *r = NULL;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st = mrs_csv_read(path, o, &r, &e);
    if (st)
        fail_msg("%s: unexpected error %d: %s", path, st, e.msg);
    assert_non_null(r);
    return r;
}

static const double *chan(const mrs_recording *r, const char *name)
{
    const double *d = mrs_recording_get(r, name);
    if (!d)
        fail_msg("missing channel '%s'", name);
    return d;
}

/* ---------------- real files ---------------- */

static void test_f16_level1(void **state)
{
    (void)state;
    mrs_io_options o;
    mrs_io_options_default(&o);
    for (int force = 0; force < 2; force++) {
        o.csv_force_libcsv = force;
        mrs_recording *r = read_ok("../shared/data/f16-gvt/F16Data_FullMSine_Level1.csv", &o);
        assert_int_equal(mrs_recording_length(r), 73728); /* 9 periods x 8192 */
        assert_int_equal(mrs_recording_channel_count(r), 5);
        const char *names[] = {"Force", "Voltage", "Acceleration1", "Acceleration2",
                               "Acceleration3"};
        for (size_t k = 0; k < 5; k++) {
            assert_string_equal(mrs_recording_channel_name(r, k), names[k]);
            assert_string_equal(mrs_recording_channel_unit(r, k), "");
        }
        assert_true(mrs_recording_fs(r) == 400.0);
        /* values checked with awk on the file: lines 2, 36866, 73729 */
        assert_true(chan(r, "Force")[0] == 0.95714);
        assert_true(chan(r, "Acceleration3")[0] == -0.046328);
        assert_true(chan(r, "Force")[36864] == 14.9769);
        assert_true(chan(r, "Acceleration2")[36864] == 0.35498);
        assert_true(chan(r, "Acceleration3")[73727] == 0.014724);
        assert_true(chan(r, "Voltage")[73727] == -0.0034486);
        mrs_recording_destroy(r);
    }
}

static void test_f16_levels_3_5(void **state)
{
    (void)state;
    const char *f[] = {"../shared/data/f16-gvt/F16Data_FullMSine_Level3.csv",
                       "../shared/data/f16-gvt/F16Data_FullMSine_Level5.csv"};
    for (int i = 0; i < 2; i++) {
        mrs_recording *r = read_ok(f[i], NULL);
        assert_int_equal(mrs_recording_length(r), 73728);
        assert_int_equal(mrs_recording_channel_count(r), 5);
        assert_true(mrs_recording_fs(r) == 400.0);
        mrs_recording_destroy(r);
    }
}

static void test_dyke(void **state)
{
    (void)state;
    mrs_recording *r = read_ok("../shared/data/mr-damper-dyke/ranran_50.csv", NULL);
    assert_int_equal(mrs_recording_length(r), 74068);
    assert_int_equal(mrs_recording_channel_count(r), 6);
    const char *names[] = {"t", "A", "D", "Y", "V", "F"};
    for (size_t k = 0; k < 6; k++)
        assert_string_equal(mrs_recording_channel_name(r, k), names[k]);
    /* the fs column wins over the (coarsely printed) t column, which agrees */
    assert_true(mrs_recording_fs(r) == 3004.8);
    assert_true(chan(r, "t")[0] == 0.0);
    assert_true(chan(r, "F")[0] == 946.961);
    assert_true(chan(r, "F")[36999] == -643.5839);
    assert_true(chan(r, "t")[74067] == 24.6496);
    assert_true(chan(r, "F")[74067] == -88.5717);
    mrs_recording_destroy(r);
}

/* ---------------- quirks ---------------- */

static void test_quirks_fixture(void **state)
{
    (void)state;
    mrs_io_options o;
    mrs_io_options_default(&o);
    for (int force = 0; force < 2; force++) {
        o.csv_force_libcsv = force;
        mrs_recording *r = read_ok("tests/fixtures/io/quirks_all.csv", &o);
        assert_int_equal(mrs_recording_length(r), 3);
        assert_int_equal(mrs_recording_channel_count(r), 2);
        assert_string_equal(mrs_recording_channel_name(r, 0), "t");
        assert_string_equal(mrs_recording_channel_unit(r, 0), "s");
        assert_string_equal(mrs_recording_channel_name(r, 1), "x");
        assert_string_equal(mrs_recording_channel_unit(r, 1), "m");
        assert_true(mrs_recording_fs(r) == 100.0);
        const double *x = chan(r, "x");
        assert_true(x[0] == 1.5 && x[1] == -2.25 && x[2] == 3e-3);
        assert_true(chan(r, "t")[2] == 0.02);
        mrs_recording_destroy(r);
    }
}

static void test_meta_units_fixture(void **state)
{
    (void)state;
    mrs_recording *r = read_ok("tests/fixtures/io/meta_units.csv", NULL);
    assert_true(mrs_recording_fs(r) == 1000.0);
    assert_int_equal(mrs_recording_meta_count(r), 3); /* fs is the rate, not an entry */
    assert_string_equal(mrs_recording_meta(r, "seed"), "42");
    assert_string_equal(mrs_recording_meta(r, "version"), "0.1.0");
    assert_string_equal(mrs_recording_meta(r, "params.k_t_fr"), "2.1e5");
    assert_null(mrs_recording_meta(r, "fs"));
    assert_string_equal(mrs_recording_channel_unit(r, 1), "N");
    assert_string_equal(mrs_recording_channel_name(r, 2), "a_sf");
    assert_string_equal(mrs_recording_channel_unit(r, 2), "m/s^2");
    const double *F = chan(r, "F_sa_fr"), *a = chan(r, "a_sf");
    assert_true(F[1] == 1499.75 && a[1] == 0.5);
    assert_true(F[2] == 0.0 && signbit(F[2])); /* -0 keeps its sign */
    assert_true(a[2] == 1e-310);                 /* subnormal, exact */
    mrs_recording_destroy(r);
}

typedef struct quirk {
    const char *what;
    const char *text;
    size_t len; /* 0 = strlen */
    double opt_fs;
    size_t n, nch;
    double fs;
    const char *ch;
    size_t idx;
    double val;
} quirk;

static void test_quirks_single(void **state)
{
    (void)state;
    static const quirk q[] = {
        {"BOM", "\xef\xbb\xbf# fs = 10\na,b\n1,2\n3,4\n", 0, 0, 2, 2, 10, "a", 1, 3},
        {"CRLF", "# fs = 10\r\na,b\r\n1,2\r\n3,4\r\n", 0, 0, 2, 2, 10, "b", 1, 4},
        {"no final newline", "# fs = 10\na,b\n1,2\n3,4", 0, 0, 2, 2, 10, "b", 1, 4},
        {"quoted header", "# fs = 10\n\"a [V]\",\"b\"\n1,2\n", 0, 0, 1, 2, 10, "a", 0, 1},
        {"quoted comma in name", "# fs = 10\n\"a,1\",b\n1,2\n", 0, 0, 1, 2, 10, "a,1", 0, 1},
        {"trailing comma", "# fs = 10\na,b,\n1,2,\n3,4,\n", 0, 0, 2, 2, 10, "b", 1, 4},
        {"fs column", "a,fs,b\n1,250,2\n3,,4\n", 0, 0, 2, 2, 250, "b", 1, 4},
        {"fs column repeated", "a,Fs\n1,250\n3,250\n", 0, 0, 2, 1, 250, "a", 1, 3},
        {"blank trailing lines", "# fs = 10\na\n1\n2\n\n  \n\n", 0, 0, 2, 1, 10, "a", 1, 2},
        {"t column", "t,a\n0,5\n0.5,6\n1,7\n1.5,8\n", 0, 0, 4, 2, 2, "a", 3, 8},
        {"caller fs", "a\n1\n2\n", 0, 8000, 2, 1, 8000, "a", 1, 2},
        {"caller fs agrees", "# fs = 8000\na\n1\n2\n", 0, 8000, 2, 1, 8000, "a", 0, 1},
        {"blank lines before header", "\n\n# fs = 3\n\na\n1\n", 0, 0, 1, 1, 3, "a", 0, 1},
        {"quoted data row", "# fs = 1\na,b\n\"1.25\",\" -2\"\n", 0, 0, 1, 2, 1, "b", 0, -2},
        {"blanks around", "# fs = 1\n a , b \n 1 ,\t2 \n", 0, 0, 1, 2, 1, "b", 0, 2},
        {"plain comment", "# hello\n#\n# fs=5\na\n7\n", 0, 0, 1, 1, 5, "a", 0, 7},
        {"big exponent", "# fs = 1\na\n1.7976931348623157e308\n", 0, 0, 1, 1, 1, "a", 0,
         1.7976931348623157e308},
        {"leading dot", "# fs = 1\na\n-.5\n", 0, 0, 1, 1, 1, "a", 0, -0.5},
        /* Excel's first line naming the delimiter (here ';' with decimal commas) */
        {"Excel sep=", "sep=;\r\n# fs = 10\r\na;b\r\n1,5;2\r\n3;4,25\r\n", 0, 0, 2, 2, 10, "b",
         1, 4.25},
    };
    char path[128];
    path_in(path, sizeof path, "quirk.csv");
    for (size_t i = 0; i < sizeof q / sizeof q[0]; i++) {
        for (int force = 0; force < 2; force++) {
            write_bytes(path, q[i].text, q[i].len ? q[i].len : strlen(q[i].text));
            mrs_io_options o;
            mrs_io_options_default(&o);
            o.fs = q[i].opt_fs;
            o.csv_force_libcsv = force;
            mrs_recording *r = NULL;
            mrs_error e;
            mrs_status st = mrs_csv_read(path, &o, &r, &e);
            if (st)
                fail_msg("quirk '%s': %s", q[i].what, e.msg);
            if (mrs_recording_length(r) != q[i].n || mrs_recording_channel_count(r) != q[i].nch ||
                mrs_recording_fs(r) != q[i].fs)
                fail_msg("quirk '%s': n=%zu nch=%zu fs=%g", q[i].what, mrs_recording_length(r),
                         mrs_recording_channel_count(r), mrs_recording_fs(r));
            const double *d = mrs_recording_get(r, q[i].ch);
            if (!d || d[q[i].idx] != q[i].val)
                fail_msg("quirk '%s': channel %s[%zu] = %g", q[i].what, q[i].ch, q[i].idx,
                         d ? d[q[i].idx] : NAN);
            /* only a file without its final line end gets the note of a cut */
            const char *note = mrs_recording_meta(r, MRS_READ_NOTE_PREFIX "last_line");
            const char *text = q[i].text;
            const size_t tl = q[i].len ? q[i].len : strlen(text);
            if ((text[tl - 1] != '\n') != (note != NULL))
                fail_msg("quirk '%s': note of a cut last line: %s", q[i].what,
                         note ? note : "(none)");
            if (note && !strstr(note, "line 4, the last, has no line end"))
                fail_msg("quirk '%s': %s", q[i].what, note);
            mrs_recording_destroy(r);
        }
    }
}

/* ---------------- malformed ---------------- */

typedef struct bad {
    const char *text;
    size_t len; /* 0 = strlen */
    mrs_status code;
    const char *frag; /* after "bad.csv" */
    double opt_fs;
    size_t max_samples;
} bad;

static void test_malformed(void **state)
{
    (void)state;
    static const bad b[] = {
        {"", 0, MRS_EFORMAT, ":0: empty file", 0, 0},
        {"\xff\xfet\0,\0a\0\n\0", 10, MRS_EFORMAT, ":1:1: UTF-16 text", 0, 0},
        {"sep=|\na|b\n1|2\n", 0, MRS_EFORMAT, ":1:5: 'sep=' names the delimiter '|'", 0, 0},
        {"# fs = 10\nt a b\n0 1.5 2\n", 0, MRS_EFORMAT, ":3:1: not a number: '0 1.5 2' in channel 't a b' (columns separated by spaces?", 0, 0},
        {"# fs = 10\na\tb\n1,5,2\t3\n", 0, MRS_EFORMAT, ":3:1: not a number: '1,5,2' in channel 'a' (fields separated by ','?", 0, 0},
        {"# fs = 1\n# only = metadata\n", 0, MRS_EFORMAT, ":2: empty file: no header", 0, 0},
        {"a,b\n", 0, MRS_EFORMAT, ":1: no data rows", 0, 0},
        {"# fs = 1\na,b\n\n\n", 0, MRS_EFORMAT, ":4: no data rows", 0, 0},
        {"# fs = 10\na,b\n1,2\n3\n", 0, MRS_EFORMAT, ":4:2: ragged row: 1 fields, the header has 2", 0, 0},
        {"# fs = 10\na,b\n1,2,3\n", 0, MRS_EFORMAT, ":3:5: ragged row: more than the header's 2", 0, 0},
        {"# fs = 10\na,b\n1,x\n", 0, MRS_EFORMAT, ":3:3: not a number: 'x' in channel 'b'", 0, 0},
        {"# fs = 10\na,b\n1.2.3,4\n", 0, MRS_EFORMAT, ":3:1: not a number: '1.2.3' in channel 'a'", 0, 0},
        {"# fs = 10\na,b\n1,\n", 0, MRS_EFORMAT, ":3:3: empty cell in channel 'b'", 0, 0},
        {"# fs = 10\na,b\n1,2\n,4\n", 0, MRS_EFORMAT, ":4:1: empty cell in channel 'a'", 0, 0},
        /* finite in the file, infinite in SI: refused after the conversion */
        {"# fs = 10\nt [s],F [kN]\n0,1e306\n0.1,1\n", 0, MRS_EFORMAT,
         ": channel 'F' has a non-finite value (inf) at sample 0", 0, 0},
        {"# fs = 10\n\"a\",\"b\n1,2\n", 0, MRS_EFORMAT, ":2:5: unterminated quoted field", 0, 0},
        {"# fs = 10\na,b\n1,\"2\n", 0, MRS_EFORMAT, ":3:3: unterminated quoted field", 0, 0},
        {"a,b\"c\n1,2\n", 0, MRS_EFORMAT, ":1:4: malformed quoting", 0, 0},
        {"\"a\"x,b\n1,2\n", 0, MRS_EFORMAT, ":1:4: malformed quoting", 0, 0},
        {"# fs = 10\na,b\n1,2\0\n", 19, MRS_EFORMAT, ":3:4: binary data in a text file (embedded NUL byte 0x00)", 0, 0},
        {"# fs = 10\na\0,b\n1,2\n", 19, MRS_EFORMAT, ":2:2: binary data in a text file (embedded NUL", 0, 0},
        {"\x01\x02\xff\xfe garbage", 0, MRS_EFORMAT, ":1:1: binary data in a text file (control byte 0x01)", 0, 0},
        {"a\rb,c\n1,2\n", 0, MRS_EFORMAT, ":1:2: binary data in a text file (carriage return", 0, 0},
        {"a,b\r1,2\r3,4\r", 0, MRS_EFORMAT, ":1:4: binary data in a text file (carriage return", 0, 0},
        /* the same words on the fast path (a CR inside an unquoted number) */
        {"# fs = 10\na,b\n1,2\r3,4\n", 0, MRS_EFORMAT, ":3:4: binary data in a text file (carriage return inside a line, byte 0x0d)", 0, 0},
        {"a,b,a\n1,2,3\n", 0, MRS_EFORMAT, ":1:5: duplicate channel name 'a' (header fields 1 and 3)", 0, 0},
        {"a [m],a [s]\n1,2\n", 0, MRS_EFORMAT, ":1:7: duplicate channel name 'a'", 0, 0},
        {"# fs = 10\na,b\n1,nan\n", 0, MRS_EFORMAT, ":3:3: non-finite value 'nan' in channel 'b'", 0, 0},
        {"# fs = 10\na,b\n-Inf,1\n", 0, MRS_EFORMAT, ":3:1: non-finite value '-Inf' in channel 'a'", 0, 0},
        {"# fs = 10\na,b\n1,1e999\n", 0, MRS_EFORMAT, ":3:3: non-finite value '1e999' in channel 'b' (beyond the double range)", 0, 0},
        {"t,a\n0,1\n0.1,2\n0.05,3\n", 0, MRS_EFORMAT, ":4: time column 't' is not strictly increasing", 0, 0},
        {"t,a\n0,1\n0.1,2\n0.1,3\n0.2,4\n", 0, MRS_EFORMAT, ":4: time column 't' is not strictly increasing", 0, 0},
        {"t\n0\n1\n2\n3\n5\n6\n7\n8\n", 0, MRS_EFORMAT, ":6: time column 't' is not uniformly sampled: it jumps by 2 s after t = 3", 0, 0},
        {"a,b\n1,2\n", 0, MRS_ENOTFOUND, ": no sample rate", 0, 0},
        {"# fs = 100\na,fs\n1,200\n2,\n", 0, MRS_EFORMAT, ": contradictory sample rates: '# fs =' (line 1) gives 100 Hz, the fs column (line 3) gives 200 Hz", 0, 0},
        {"# fs = 100\nt,a\n0,1\n0.1,2\n0.2,3\n", 0, MRS_EFORMAT, ": contradictory sample rates: '# fs =' (line 1) gives 100 Hz, the time column 't' gives 10", 0, 0},
        {"# fs = 100\na\n1\n", 0, MRS_EFORMAT, ": contradictory sample rates: '# fs =' (line 1) gives 100 Hz, the --fs option gives 50 Hz", 50, 0},
        {"a,fs\n1,\n2,400\n", 0, MRS_EFORMAT, ":2:3: the sample-rate column 'fs' is empty on the first data row", 0, 0},
        {"a,fs\n1,400\n2,500\n", 0, MRS_EFORMAT, ":3:3: sample-rate column changes (500, was 400 on line 2)", 0, 0},
        {"a,fs\n1,-400\n", 0, MRS_EFORMAT, ":2:3: sample rate must be positive", 0, 0},
        {"# fs = fast\na\n1\n", 0, MRS_EFORMAT, ":1:8: '# fs =' needs a positive number of Hz (got 'fast')", 0, 0},
        {"# fs = -5\na\n1\n", 0, MRS_EFORMAT, ":1:8: '# fs =' needs a positive number", 0, 0},
        {"# = 5\na\n1\n", 0, MRS_EFORMAT, ":1:3: metadata line without a key", 0, 0},
        {"1,2\n3,4\n", 0, MRS_EFORMAT, ":1:1: the header line holds numbers, not channel names", 0, 0},
        {"# fs = 1\na\n1\n\n2\n", 0, MRS_EFORMAT, ":4: blank line inside the data (data continues on line 5)", 0, 0},
        {"# fs = 1\na\n1\n# late = 2\n", 0, MRS_EFORMAT, ":4:1: '#' line after the header", 0, 0},
        {"# fs = 1\na,,b\n1,2,3\n", 0, MRS_EFORMAT, ":2:3: empty channel name in header field 2", 0, 0},
        {"# fs = 1\na,b,\n1,2,3\n", 0, MRS_EFORMAT, ":3:5: a value in the unnamed last column", 0, 0},
        {"# fs = 1\n[m],b\n1,2\n", 0, MRS_EFORMAT, ":2:1: header field 1 has a unit but no name", 0, 0},
        {"fs,Fs,a\n1,1,2\n", 0, MRS_EFORMAT, ":1:4: a second sample-rate column 'Fs'", 0, 0},
        {"# fs = 1\na\n0x1p3\n", 0, MRS_EFORMAT, ":3:1: not a number: '0x1p3'", 0, 0},
        {"# fs = 1\na\n1e\n", 0, MRS_EFORMAT, ":3:1: not a number: '1e'", 0, 0},
        {"# fs = 1\na\n1\n2\n3\n4\n", 0, MRS_ERANGE, ":6: more than 3 data rows (the reader's limit)", 0, 3},
        {"# fs = 1\na\n\"1\"x\n", 0, MRS_EFORMAT, ":3:4: malformed quoting", 0, 0},
    };
    char path[128];
    path_in(path, sizeof path, "bad.csv");
    size_t nb = sizeof b / sizeof b[0];
    assert_true(nb >= 30);
    for (size_t i = 0; i < nb; i++) {
        write_bytes(path, b[i].text, b[i].len ? b[i].len : strlen(b[i].text));
        for (int force = 0; force < 2; force++) {
            mrs_io_options o;
            mrs_io_options_default(&o);
            o.fs = b[i].opt_fs;
            o.max_samples = b[i].max_samples;
            o.csv_force_libcsv = force;
            mrs_recording *r = (mrs_recording *)&o; /* must be reset to NULL */
            mrs_error e;
            mrs_error_clear(&e);
            mrs_status st = mrs_csv_read(path, &o, &r, &e);
            char want[600];
            snprintf(want, sizeof want, "%s%s", path, b[i].frag);
            if (st != b[i].code || r != NULL || !strstr(e.msg, want))
                fail_msg("case %zu (libcsv=%d): code %d (want %d), message '%s', want '%s'", i,
                         force, st, b[i].code, e.msg, want);
        }
    }
}

static void test_too_many_columns(void **state)
{
    (void)state;
    size_t ncol = 5000;
    char *text = malloc(ncol * 8 + 64);
    assert_non_null(text);
    size_t w = (size_t)sprintf(text, "# fs = 1\n");
    for (size_t k = 0; k < ncol; k++)
        w += (size_t)sprintf(text + w, "%sc%zu", k ? "," : "", k);
    w += (size_t)sprintf(text + w, "\n");
    char path[128];
    path_in(path, sizeof path, "wide.csv");
    write_bytes(path, text, w);
    free(text);
    mrs_recording *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_csv_read(path, NULL, &r, &e), MRS_ERANGE);
    assert_non_null(strstr(e.msg, ":2: 5000 columns exceed the reader's limit of 4096"));
    assert_null(r);
}

static void test_long_line(void **state)
{
    (void)state;
    /* 65 MiB without a line end: refused without reading on forever */
    char path[128];
    path_in(path, sizeof path, "long.csv");
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    static char blk[1 << 16];
    memset(blk, 'a', sizeof blk);
    for (int i = 0; i < 65 * 16; i++)
        assert_int_equal(fwrite(blk, 1, sizeof blk, f), sizeof blk);
    fclose(f);
    mrs_recording *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_csv_read(path, NULL, &r, &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, ":1: line longer than"));
    unlink(path);
}

static void test_missing_file(void **state)
{
    (void)state;
    mrs_recording *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_csv_read("/nonexistent/x.csv", NULL, &r, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "/nonexistent/x.csv: cannot open: No such file"));
}

/* ---------------- numbers ---------------- */

static uint64_t rng_state = 88172645463325252u;
static uint64_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}

static void test_number_parser_exact(void **state)
{
    (void)state;
    char buf[96];
    size_t plain_tried[7] = {0}, plain_decided[7] = {0};
    for (int i = 0; i < 1000000; i++) {
        int kind = (int)(rnd() % 7);
        if (kind == 0) { /* short decimals, the fast path */
            snprintf(buf, sizeof buf, "%s%llu.%0*llu", rnd() % 2 ? "-" : "",
                     (unsigned long long)(rnd() % 100000), (int)(rnd() % 8 + 1),
                     (unsigned long long)(rnd() % 10000000));
        } else if (kind == 1) { /* with exponent */
            snprintf(buf, sizeof buf, "%llue%d", (unsigned long long)(rnd() % 10000000000ull),
                     (int)(rnd() % 61) - 30);
        } else if (kind == 2) { /* random doubles at 17 digits */
            uint64_t bits = rnd();
            double v;
            memcpy(&v, &bits, sizeof v);
            if (!isfinite(v))
                continue;
            snprintf(buf, sizeof buf, "%.17g", v);
        } else if (kind == 3) { /* many digits, near halfway cases */
            snprintf(buf, sizeof buf, "%llu%llu.%llue%d",
                     (unsigned long long)(rnd() % 1000000000ull),
                     (unsigned long long)(rnd() % 1000000000000ull),
                     (unsigned long long)(rnd() % 1000000000ull), (int)(rnd() % 40) - 20);
        } else if (kind == 5) { /* moderate doubles at 16..19 digits (x87 path) */
            double v = ldexp((double)(rnd() >> 11), (int)(rnd() % 120) - 110);
            snprintf(buf, sizeof buf, "%.*g", 16 + (int)(rnd() % 4), v);
        } else if (kind == 6) { /* near-halfway between two doubles, cut at 17..19 digits */
            double v = ldexp((double)(rnd() >> 11), (int)(rnd() % 120) - 110);
            long double mid = ((long double)v + (long double)nextafter(v, INFINITY)) / 2.0L;
            snprintf(buf, sizeof buf, "%.*Lg", 17 + (int)(rnd() % 3), mid);
        } else { /* integers up to 2^53 and a bit beyond */
            snprintf(buf, sizeof buf, "%llu",
                     (unsigned long long)(rnd() % (UINT64_C(1) << 55)));
        }
        double a = 0, b = strtod(buf, NULL);
        int rc = mrs_io_parse_number(buf, strlen(buf), &a);
        if (rc != MRS_NUM_OK || memcmp(&a, &b, sizeof a) != 0)
            fail_msg("'%s': parsed %.17g (rc %d), strtod %.17g", buf, a, rc, b);
        /* the same number where a cell starts, more of the line after it
         * (mrs_io_parse_plain): its end and strtod's value, or undecided;
         * an 'e' without digits is never a number; tail 8: the text ends */
        static const char *const tails[] = {",", ";", "\t", "\n", "\r\n", " ", "x#",
                                            "e,", "", "E+;"};
        const size_t len = strlen(buf), ti = (size_t)(rnd() % 10);
        char line[128];
        snprintf(line, sizeof line, "%s%s", buf, tails[ti]);
        const char *end = mrs_io_parse_plain(line, line + strlen(line), &a);
        const size_t ends = ti != 7 && ti != 9; /* the number ends where its tail starts */
        plain_tried[kind] += ends;
        if (end) {
            plain_decided[kind] += ends;
            if (end != line + len || ((ti == 7 || ti == 9) && !strpbrk(buf, "eE")))
                fail_msg("'%s': mrs_io_parse_plain ends at %td", line, end - line);
            if (memcmp(&a, &b, sizeof a) != 0)
                fail_msg("'%s': mrs_io_parse_plain %.17g, strtod %.17g", line, a, b);
        }
    }
    /* the plain reader decides short decimals itself, and most 16-19-digit
     * numbers of a moderate exponent (measured: 80 %; ties go to strtod) */
    assert_true(plain_tried[0] > 0 && plain_decided[0] == plain_tried[0]);
    assert_true(plain_decided[5] * 4 >= plain_tried[5] * 3);
    /* the eight-digit path (SWAR): every byte value at every place of a long
     * fraction is read as strtod reads it, or refused where strtod stops
     * early ('e' starts an exponent there; blanks at the end are trimmed) */
    for (int pos = 0; pos < 17; pos++)
        for (int b = 1; b < 256; b++) {
            char t8[40] = "12.34567890123456789";
            t8[3 + pos] = (char)b;
            const size_t len = strlen(t8);
            double a = 0.0;
            const int rc = mrs_io_parse_number(t8, len, &a);
            char *end;
            const double ref = strtod(t8, &end);
            const int whole = end == t8 + len;
            if (b == 'e' || b == 'E' || ((b == ' ' || b == '\t') && pos == 16))
                continue;
            if ((rc == MRS_NUM_OK) != whole || (whole && memcmp(&a, &ref, sizeof a) != 0))
                fail_msg("'%s' (byte %d at %d): rc %d, %.17g; strtod %s %.17g", t8, b, pos, rc,
                         a, whole ? "reads it as" : "stops early,", ref);
        }
    double v;
    assert_int_equal(mrs_io_parse_number("9007199254740993", 16, &v), MRS_NUM_OK);
    assert_true(v == 9007199254740992.0); /* ties to even, like strtod */
    assert_int_equal(mrs_io_parse_number("  ", 2, &v), MRS_NUM_EMPTY);
    assert_int_equal(mrs_io_parse_number("nan", 3, &v), MRS_NUM_NONFINITE);
    assert_int_equal(mrs_io_parse_number("+infinity", 9, &v), MRS_NUM_NONFINITE);
    assert_int_equal(mrs_io_parse_number("1e-400", 6, &v), MRS_NUM_OK);
    assert_true(v == 0.0);
    assert_int_equal(mrs_io_parse_number("1e400", 5, &v), MRS_NUM_OVERFLOW);
    assert_int_equal(mrs_io_parse_number("1d5", 3, &v), MRS_NUM_INVALID);
    assert_int_equal(mrs_io_parse_number(".", 1, &v), MRS_NUM_INVALID);
    assert_int_equal(mrs_io_parse_number("-", 1, &v), MRS_NUM_INVALID);
}

/* The decimal value of a %g- or %e-like string as sign, significant digits
 * (no leading or trailing zeros) and the exponent of the first one. */
static void canonical(const char *s, char *digits, int *exp10, int *neg)
{
    *neg = *s == '-';
    s += *s == '-' || *s == '+';
    int n = 0, point = -1, pos = 0, first = -1;
    for (; *s && *s != 'e' && *s != 'E'; s++) {
        if (*s == '.') {
            point = pos;
            continue;
        }
        if (first < 0 && *s == '0') {
            pos++;
            continue;
        }
        if (first < 0)
            first = pos;
        digits[n++] = *s;
        pos++;
    }
    while (n > 1 && digits[n - 1] == '0')
        n--;
    digits[n] = '\0';
    if (point < 0)
        point = pos;
    *exp10 = (first < 0 ? 0 : point - first - 1) + (*s ? atoi(s + 1) : 0);
}

/* The writers' layout (io.h: %g-like, fixed for -5 <= e < 17, else
 * d.ddde±XX) of a sign, significant digits d and the first one's exponent e,
 * written here one character at a time: the oracle for the formatter's
 * fixed-size copies. */
static void layout(char *out, int neg, const char *d, int e)
{
    char *p = out;
    const int q = (int)strlen(d);
    if (neg)
        *p++ = '-';
    if (e >= -5 && e < 17) {
        if (e >= 0) {
            for (int i = 0; i <= e; i++)
                *p++ = i < q ? d[i] : '0';
            if (q > e + 1)
                *p++ = '.';
            for (int i = e + 1; i < q; i++)
                *p++ = d[i];
        } else {
            *p++ = '0';
            *p++ = '.';
            for (int i = 0; i < -e - 1; i++)
                *p++ = '0';
            for (int i = 0; i < q; i++)
                *p++ = d[i];
        }
        *p = '\0';
        return;
    }
    *p++ = d[0];
    if (q > 1)
        *p++ = '.';
    for (int i = 1; i < q; i++)
        *p++ = d[i];
    sprintf(p, "e%c%02d", e < 0 ? '-' : '+', e < 0 ? -e : e);
}

/* printf's answer: the shortest of its correctly rounded 15, 16, 17 digits
 * that reads back (glibc rounds exactly, ties to even). */
static void reference(double v, char *ref, size_t cap)
{
    for (int d = 15; d <= 17; d++) {
        snprintf(ref, cap, "%.*e", d - 1, v);
        if (strtod(ref, NULL) == v)
            return;
    }
}

static double formatter_case(int i)
{
    double v;
    switch (i % 8) {
    case 0: { /* any finite double */
        uint64_t bits = rnd();
        memcpy(&v, &bits, sizeof v);
        return isfinite(v) ? v : 1.0;
    }
    case 1: /* 1e-11..1e7, full 53-bit mantissas */
        return ldexp((double)(rnd() >> 11), (int)(rnd() % 80) - 80);
    case 2: /* short decimals */
        return (double)(int64_t)(rnd() % 2000001 - 1000000) / 1000.0;
    case 3:
        return sin((double)i) * 1500.0;
    case 4: /* the integer path's whole range and a little beyond, 1e-13..1e18 */
        return (rnd() & 1 ? 1 : -1) * pow(10.0, -13.0 + 31.0 * (double)(rnd() >> 11) * 0x1p-53);
    case 5: /* powers of two (the gap below is half) and their neighbours */
        v = ldexp(1.0, (int)(rnd() % 110) - 50);
        return rnd() & 1 ? v : nextafter(v, rnd() & 1 ? 0.0 : INFINITY);
    case 6: /* exact ties at 15 and 16 digits: integers and halves */
        return (double)(rnd() % (UINT64_C(1) << 53)) * (rnd() & 1 ? 1.0 : 0.5);
    default: { /* next to the powers of ten, where floor(log10) turns */
        double p10 = pow(10.0, (double)((int)(rnd() % 34) - 15));
        int steps = (int)(rnd() % 3);
        for (int s = 0; s < steps; s++)
            p10 = nextafter(p10, rnd() & 1 ? 0.0 : INFINITY);
        return p10;
    }
    }
}

static void test_formatter_exact(void **state)
{
    (void)state;
    char *buf = malloc(32); /* the documented size, exactly: ASan sees a byte beyond */
    assert_non_null(buf);
    for (int i = 0; i < 800000; i++) {
        const double v = formatter_case(i);
        char ref[40], want[48];
        int w = mrs_io_format_exact(buf, v);
        assert_int_equal((size_t)w, strlen(buf));
        double back = strtod(buf, NULL);
        if (memcmp(&back, &v, sizeof v) != 0)
            fail_msg("%.17g formatted as '%s' reads back as %.17g", v, buf, back);
        reference(v, ref, sizeof ref);
        /* the same digits and exponent: layouts differ (1e+20, 1.0000e+20) */
        char d1[40], d2[40];
        int e1, e2, n1, n2;
        canonical(buf, d1, &e1, &n1);
        canonical(ref, d2, &e2, &n2);
        if (strcmp(d1, d2) != 0 || e1 != e2 || n1 != n2)
            fail_msg("%.17g: '%s', printf's shortest exact form is '%s'", v, buf, ref);
        layout(want, n2, d2, e2); /* and laid out as documented */
        if (strcmp(buf, want) != 0)
            fail_msg("%.17g: '%s', laid out as documented '%s'", v, buf, want);
    }
    mrs_io_format_exact(buf, 0.1);
    assert_string_equal(buf, "0.1");
    mrs_io_format_exact(buf, -0.0);
    assert_string_equal(buf, "-0");
    mrs_io_format_exact(buf, 1e-7);
    assert_string_equal(buf, "1e-07");
    mrs_io_format_exact(buf, 123456.75);
    assert_string_equal(buf, "123456.75");
    mrs_io_format_exact(buf, 1e300);
    assert_string_equal(buf, "1e+300");
    mrs_io_format_exact(buf, 0.3);
    assert_string_equal(buf, "0.3");
    mrs_io_format_exact(buf, 1e16);
    assert_string_equal(buf, "10000000000000000");
    mrs_io_format_exact(buf, 1e17);
    assert_string_equal(buf, "1e+17");
    mrs_io_format_exact(buf, 9007199254740993.0); /* 2^53 + 1 rounds to 2^53 */
    assert_string_equal(buf, "9007199254740992");
    mrs_io_format_exact(buf, 5e-324);
    assert_string_equal(buf, "4.94065645841247e-324"); /* 15 digits read back */
    mrs_io_format_exact(buf, -1234567890123456.75); /* a point after 16 digits, a sign */
    assert_string_equal(buf, "-1234567890123456.8");
    mrs_io_format_exact(buf, -0.00012345678901234567);
    assert_string_equal(buf, "-0.00012345678901234567");
    mrs_io_format_exact(buf, -1.2345678901234567e-12);
    assert_string_equal(buf, "-1.2345678901234567e-12");
    free(buf);
}

/* ---------------- round trip ---------------- */

static mrs_recording *make_rec(size_t n)
{
    mrs_error e;
    mrs_recording *r = mrs_recording_create(10000.0, n, &e);
    assert_non_null(r);
    const char *names[] = {"t", "i_fr", "F_sa_fr", "a_sf", "weird"};
    const char *units[] = {"s", "A", "N", "m/s^2", ""};
    for (size_t k = 0; k < 5; k++) {
        double *d = NULL;
        assert_int_equal(mrs_recording_add_channel(r, names[k], units[k], NULL, &d, &e), MRS_OK);
        for (size_t i = 0; i < n; i++) {
            if (k == 0) {
                d[i] = (double)i / 10000.0;
            } else if (k == 4) {
                uint64_t bits;
                do {
                    bits = rnd();
                    memcpy(&d[i], &bits, sizeof bits);
                } while (!isfinite(d[i]));
            } else {
                d[i] = sin(0.001 * (double)(i * (k + 1))) * pow(10.0, (double)k);
            }
        }
    }
    assert_int_equal(mrs_recording_set_meta(r, "seed", "12345", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(r, "params.k_t_fr", "210000", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(r, "command", "mrsusp simulate --fs 10000 -o x.csv", &e), MRS_OK);
    return r;
}

static void assert_same(const mrs_recording *a, const mrs_recording *b, int bits)
{
    assert_true(mrs_recording_fs(a) == mrs_recording_fs(b));
    assert_int_equal(mrs_recording_length(a), mrs_recording_length(b));
    assert_int_equal(mrs_recording_channel_count(a), mrs_recording_channel_count(b));
    size_t n = mrs_recording_length(a);
    for (size_t k = 0; k < mrs_recording_channel_count(a); k++) {
        assert_string_equal(mrs_recording_channel_name(a, k), mrs_recording_channel_name(b, k));
        assert_string_equal(mrs_recording_channel_unit(a, k), mrs_recording_channel_unit(b, k));
        const double *x = mrs_recording_channel_data_const(a, k);
        const double *y = mrs_recording_channel_data_const(b, k);
        if (bits)
            assert_memory_equal(x, y, n * sizeof *x);
    }
    assert_int_equal(mrs_recording_meta_count(a), mrs_recording_meta_count(b));
    for (size_t k = 0; k < mrs_recording_meta_count(a); k++) {
        const char *key = mrs_recording_meta_key(a, k);
        assert_non_null(mrs_recording_meta(b, key));
        assert_string_equal(mrs_recording_meta_value(a, k), mrs_recording_meta(b, key));
    }
}

static void test_round_trip(void **state)
{
    (void)state;
    mrs_recording *a = make_rec(2000);
    char path[128];
    path_in(path, sizeof path, "rt.csv");
    mrs_error e;
    assert_int_equal(mrs_recording_write(a, path, NULL, &e), MRS_OK);
    mrs_recording *b = NULL;
    for (int force = 0; force < 2; force++) {
        mrs_io_options o;
        mrs_io_options_default(&o);
        o.csv_force_libcsv = force;
        assert_int_equal(mrs_recording_read(path, &o, &b, &e), MRS_OK);
        assert_same(a, b, 1);
        assert_string_equal(mrs_recording_source(b), path);
        mrs_recording_destroy(b);
    }
    /* fewer digits: values within the rounding, not exact */
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.significant_digits = 6;
    assert_int_equal(mrs_recording_write(a, path, &o, &e), MRS_OK);
    assert_int_equal(mrs_recording_read(path, NULL, &b, &e), MRS_OK);
    assert_same(a, b, 0);
    const double *x = mrs_recording_get(a, "F_sa_fr"), *y = mrs_recording_get(b, "F_sa_fr");
    int differ = 0;
    for (size_t i = 0; i < 2000; i++) {
        assert_true(fabs(x[i] - y[i]) <= 5e-6 * fabs(x[i]));
        differ |= x[i] != y[i];
    }
    assert_true(differ);
    mrs_recording_destroy(b);
    /* the time column stays exact at any digits (at 2, t = 0.0101 s was
     * written 0.01 after 0.01: not increasing, the file unreadable) */
    o.significant_digits = 2;
    assert_int_equal(mrs_recording_write(a, path, &o, &e), MRS_OK);
    assert_int_equal(mrs_recording_read(path, NULL, &b, &e), MRS_OK);
    assert_memory_equal(mrs_recording_get(a, "t"), mrs_recording_get(b, "t"), 2000 * sizeof(double));
    assert_true(mrs_recording_get(a, "i_fr")[7] != mrs_recording_get(b, "i_fr")[7]);
    mrs_recording_destroy(b);
    o.significant_digits = 18;
    assert_int_equal(mrs_recording_write(a, path, &o, &e), MRS_EINVAL);
    assert_int_equal(mrs_recording_rename(a, "weird", "Fs", &e), MRS_OK);
    assert_int_equal(mrs_recording_write(a, path, NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "channel named 'Fs' would be read back as the sample-rate"));
    assert_int_equal(mrs_recording_rename(a, "Fs", "weird", &e), MRS_OK);
    /* writer refuses what the reader could not read back */
    assert_int_equal(mrs_recording_set_meta(a, "bad", "two\nlines", &e), MRS_OK);
    assert_int_equal(mrs_recording_write(a, path, NULL, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "metadata key 'bad'"));
    mrs_recording_destroy(a);
    /* 0.1 stays 0.1 (shortest exact form) */
    a = mrs_recording_create(1.0, 1, &e);
    double v = 0.1;
    assert_int_equal(mrs_recording_add_channel(a, "x", NULL, &v, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_write(a, path, NULL, &e), MRS_OK);
    FILE *f = fopen(path, "r");
    char text[256] = {0};
    assert_true(fread(text, 1, sizeof text - 1, f) > 0);
    fclose(f);
    assert_string_equal(text, "# fs = 1\nx\n0.1\n");
    mrs_recording_destroy(a);
}

static void test_dispatch(void **state)
{
    (void)state;
    mrs_recording *r = NULL;
    mrs_error e;
    assert_int_equal(mrs_recording_read("x.xlsx", NULL, &r, &e), MRS_EUNSUPPORTED);
    assert_non_null(
        strstr(e.msg, "x.xlsx: unknown recording format '.xlsx' (use .csv, .tsv, .txt or .mat)"));
    /* .txt and .tsv are text recordings: read by the CSV reader */
    assert_int_equal(mrs_recording_read("no_such_file.txt", NULL, &r, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "no_such_file.txt: cannot open"));
    assert_int_equal(mrs_recording_read("dir.csv/noext", NULL, &r, &e), MRS_EUNSUPPORTED);
    assert_non_null(strstr(e.msg, "dir.csv/noext: no file extension"));
    r = make_rec(10);
    char path[128];
    path_in(path, sizeof path, "UPPER.CSV");
    assert_int_equal(mrs_recording_write(r, path, NULL, &e), MRS_OK);
    mrs_recording *b = NULL;
    assert_int_equal(mrs_recording_read(path, NULL, &b, &e), MRS_OK);
    assert_same(r, b, 1);
    mrs_recording_destroy(b);
    assert_int_equal(mrs_recording_write(r, "out.xlsx", NULL, &e), MRS_EUNSUPPORTED);
    mrs_recording_destroy(r);
}

/* ---------------- allocation failures ---------------- */

static void test_alloc_failures(void **state)
{
    (void)state;
    const char *files[] = {"tests/fixtures/io/quirks_all.csv", "tests/fixtures/io/meta_units.csv"};
    for (size_t fi = 0; fi < 2; fi++) {
        for (int force = 0; force < 2; force++) {
            mrs_io_options o;
            mrs_io_options_default(&o);
            o.csv_force_libcsv = force;
            /* fail allocation n = 0, 1, ... until a run never reaches n */
            long failures = 0;
            for (long n = 0;; n++) {
                fail_alloc_begin(n, FAIL_ONCE);
                mrs_recording *r = NULL;
                mrs_error e;
                mrs_status st = mrs_csv_read(files[fi], &o, &r, &e);
                int reached = fail_alloc_end();
                if (st == MRS_OK) {
                    mrs_recording_destroy(r); /* failure absorbed (libcsv retries smaller) */
                } else {
                    if (st != MRS_ENOMEM)
                        fail_msg("%s: failing allocation %ld gave code %d: %s", files[fi], n, st,
                                 e.msg);
                    assert_null(r);
                    failures++;
                }
                if (!reached) {
                    assert_int_equal(st, MRS_OK);
                    break;
                }
            }
            assert_true(failures >= 10);
        }
    }
    /* the writer too */
    mrs_recording *r = make_rec(5);
    char path[128];
    path_in(path, sizeof path, "af.csv");
    int ok = 0;
    for (long n = 0; n < 1000 && !ok; n++) {
        fail_alloc_begin(n, FAIL_ONCE);
        mrs_error e;
        mrs_status st = mrs_csv_write(r, path, NULL, &e);
        fail_alloc_end();
        if (st == MRS_OK)
            ok = 1;
        else
            assert_int_equal(st, MRS_ENOMEM);
    }
    assert_true(ok);
    mrs_recording_destroy(r);
}

/* Two reads of one file, alike: the same status and message, or the same
 * channels, names, units and samples to the bit. */
static void same_read(const char *path, const mrs_io_options *a, const mrs_io_options *b)
{
    mrs_recording *r[2] = {NULL, NULL};
    mrs_error e[2];
    mrs_status st[2];
    const mrs_io_options *o[2] = {a, b};
    for (int k = 0; k < 2; k++) {
        mrs_error_clear(&e[k]);
        st[k] = mrs_csv_read(path, o[k], &r[k], &e[k]);
    }
    if (st[0] != st[1] || (st[0] && strcmp(e[0].msg, e[1].msg) != 0))
        fail_msg("%s: %d '%s' against %d '%s'", path, st[0], st[0] ? e[0].msg : "",
                 st[1], st[1] ? e[1].msg : "");
    if (!st[0]) {
        const size_t n = mrs_recording_length(r[0]);
        assert_int_equal(n, mrs_recording_length(r[1]));
        assert_int_equal(mrs_recording_channel_count(r[0]), mrs_recording_channel_count(r[1]));
        assert_true(mrs_recording_fs(r[0]) == mrs_recording_fs(r[1]));
        for (size_t k = 0; k < mrs_recording_channel_count(r[0]); k++) {
            assert_string_equal(mrs_recording_channel_name(r[0], k),
                                mrs_recording_channel_name(r[1], k));
            assert_string_equal(mrs_recording_channel_unit(r[0], k),
                                mrs_recording_channel_unit(r[1], k));
            if (memcmp(mrs_recording_channel_data_const(r[0], k),
                       mrs_recording_channel_data_const(r[1], k), n * sizeof(double)) != 0)
                fail_msg("%s: channel %zu differs", path, k);
        }
    }
    mrs_recording_destroy(r[0]);
    mrs_recording_destroy(r[1]);
}

/* The second half on a second core (csv_split.h) reads every file as the
 * reader alone does: a clean file, and one line of every kind the half
 * does not vouch for (missing values under each policy, quotes, blank and
 * '#' lines, ragged rows, bad numbers, a changing fs column) at places on
 * both sides of the split, CRLF line ends, decimal commas, trailing blank
 * lines, a last line without its end, a sample-rate column and a trailing
 * empty field; numbers the halves read where they start (mrs_io_parse_plain)
 * ending in something else than a delimiter. The clean file has 1 MB of
 * data: the automatic choice splits it. */
static void test_split_equal(void **state)
{
    (void)state;
    static const char *const odd[] = {
        NULL,          "nan,1,2",      ",1,2",        "\"0.5\",1,2", "",
        "# late",      "1,2",          "1,2,3,4",     "abc,1,2",     "0.5,1e999,2",
        "0.5, 1 ,2",   "0.5,1,2,",     "inf,1,2",     "0.5\r,1,2",   "0.5x,1,2",
        "1e5,-2.5e-3,+3", "-.5,+1.,2", "0x10,1,2",    ".,1,2",       "1e,1,2",
        "1e+,1,2",     "12345678901234567890123,1,2", "0.12345678901234567890123,1,2",
        "1,2,3\r\r",   "-0,0.,-0.0",   " 1,2,3"};
    /* dialect 3: columns t, fs, x, y and an empty trailing field */
    static const char *const odd3[] = {
        NULL,           "0.5,999,1,2,",  "0.5,,1,2,x",  "0.5, ,1,2, ",  "0.5,1000,1,2",
        "0.5,1e3,1,2,", "0.5,1000,1,2,,", ",,1,2,",     "0.5,1000x,1,2,", "0.5,,1,2\r,"};
    const size_t nodd = sizeof odd / sizeof odd[0], nodd3 = sizeof odd3 / sizeof odd3[0];
    char path[128];
    path_in(path, sizeof path, "split.csv");
    size_t cap = 24000 * 64 + 4096;
    char *buf = malloc(cap);
    assert_non_null(buf);
    /* 0: ',' LF, 1: ',' CRLF, 2: ';' decimal comma, 3: fs column, trailing field */
    for (int dialect = 0; dialect < 4; dialect++) {
        for (size_t w = 0; w < (dialect == 3 ? nodd3 : nodd); w++) {
            /* the clean file: 1 MB, split automatically; the others small, split by force */
            const size_t rows = w ? 3000 : 24000;
            const size_t places[] = {rows / 4, rows / 2 + 7, rows - 2};
            for (size_t pl = 0; pl < (w ? 3 : 1); pl++) {
                const char *eol = dialect == 1 ? "\r\n" : "\n";
                size_t len =
                    dialect == 3
                        ? (size_t)snprintf(buf, cap, "t [s],fs,x [m],y,\n")
                        : (size_t)snprintf(buf, cap, "# fs = 1000%st [s]%cx [m]%cy%s", eol,
                                           dialect == 2 ? ';' : ',', dialect == 2 ? ';' : ',',
                                           eol);
                for (size_t i = 0; i < rows; i++) {
                    char line[96];
                    if (w && i == places[pl]) {
                        snprintf(line, sizeof line, "%s", dialect == 3 ? odd3[w] : odd[w]);
                        if (dialect == 2)
                            for (char *c = line; *c; c++)
                                *c = *c == ',' ? ';' : *c;
                    } else if (dialect == 2) {
                        snprintf(line, sizeof line, "%zu,%03zu;%.6f;%zu", i / 1000, i % 1000,
                                 (double)i * 0.37, i % 7);
                        for (char *c = strchr(line, ';') + 1; *c; c++)
                            *c = *c == '.' ? ',' : *c;
                    } else if (dialect == 3) { /* the fs cell filled, then empty or equal */
                        snprintf(line, sizeof line, "%.17g,%s,%.17g,%zu,", (double)i / 1000.0,
                                 i == 0 || i % 3 == 1 ? "1000" : "", cos((double)i * 0.01) * 2.9,
                                 i % 5);
                    } else {
                        snprintf(line, sizeof line, "%.17g,%.17g,%zu", (double)i / 1000.0,
                                 sin((double)i * 0.01) * 3.1, i % 7);
                    }
                    len += (size_t)snprintf(buf + len, cap - len, "%s%s", line, eol);
                }
                if (w == 0 && dialect == 0)
                    len += (size_t)snprintf(buf + len, cap - len, "\n\n");
                if (w == 0 && dialect >= 1) /* the last line without its end */
                    len -= strlen(eol);
                write_bytes(path, buf, len);
                for (int policy = 0; policy < 4; policy++) {
                    mrs_io_options a, b;
                    mrs_io_options_default(&a);
                    a.missing = (mrs_missing_policy)(policy % 3);
                    if (policy == 3) /* column x not wanted: read past in the halves too */
                        a.channels = "y";
                    b = a;
                    a.csv_threads = 1;
                    b.csv_threads = w ? 2 : 0;
                    same_read(path, &a, &b);
                }
            }
        }
    }
    free(buf);
    remove(path);
}

/* Random byte edits of the fixtures: every result is a recording or an error
 * naming the file; never a crash (run under ASan). */
static void test_mutations(void **state)
{
    (void)state;
    const char *files[] = {"tests/fixtures/io/quirks_all.csv", "tests/fixtures/io/meta_units.csv"};
    static const char alphabet[] = "0123456789.,-+eE\"#= \r\n\t[]\0\x01\xff";
    char path[128];
    path_in(path, sizeof path, "mut.csv");
    int ok = 0, nbad = 0;
    for (size_t fi = 0; fi < 2; fi++) {
        FILE *f = fopen(files[fi], "rb");
        assert_non_null(f);
        char orig[1024];
        size_t n = fread(orig, 1, sizeof orig, f);
        fclose(f);
        for (int it = 0; it < 1500; it++) {
            char buf[1100];
            memcpy(buf, orig, n);
            size_t len = n;
            int edits = 1 + (int)(rnd() % 4);
            for (int k = 0; k < edits; k++) {
                size_t at = (size_t)(rnd() % len);
                int op = (int)(rnd() % 3);
                char ch = alphabet[rnd() % (sizeof alphabet - 1)];
                if (op == 0)
                    buf[at] = ch;
                else if (op == 1 && len > 1) {
                    memmove(buf + at, buf + at + 1, len - at - 1);
                    len--;
                } else if (len < sizeof buf) {
                    memmove(buf + at + 1, buf + at, len - at);
                    buf[at] = ch;
                    len++;
                }
            }
            write_bytes(path, buf, len);
            mrs_io_options serial, two;
            mrs_io_options_default(&serial);
            serial.csv_threads = 1;
            two = serial;
            two.csv_threads = 2; /* the second half on a second core, even this small */
            same_read(path, &serial, &two);
            for (int force = 0; force < 2; force++) {
                mrs_io_options o;
                mrs_io_options_default(&o);
                o.csv_force_libcsv = force;
                mrs_recording *r = NULL;
                mrs_error e;
                mrs_status st = mrs_csv_read(path, &o, &r, &e);
                if (st == MRS_OK) {
                    ok++;
                    assert_non_null(r);
                    mrs_recording_destroy(r);
                } else {
                    nbad++;
                    assert_null(r);
                    if (!strstr(e.msg, path))
                        fail_msg("message without the file: '%s'", e.msg);
                }
            }
        }
    }
    assert_true(ok > 0 && nbad > 0);
}

static int setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/mrs_io_csv_XXXXXX");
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
        cmocka_unit_test(test_f16_level1),      cmocka_unit_test(test_f16_levels_3_5),
        cmocka_unit_test(test_dyke),
        cmocka_unit_test(test_quirks_fixture),  cmocka_unit_test(test_meta_units_fixture),
        cmocka_unit_test(test_quirks_single),   cmocka_unit_test(test_malformed),
        cmocka_unit_test(test_too_many_columns), cmocka_unit_test(test_long_line),
        cmocka_unit_test(test_missing_file),    cmocka_unit_test(test_number_parser_exact),
        cmocka_unit_test(test_formatter_exact),
        cmocka_unit_test(test_round_trip),      cmocka_unit_test(test_dispatch),
        cmocka_unit_test(test_alloc_failures), cmocka_unit_test(test_mutations),
        cmocka_unit_test(test_split_equal),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
