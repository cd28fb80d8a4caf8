/* Lab files as they come (issue 15): delimiters and decimal commas, sample
 * rates written as tools write them, a time column of another name or not
 * starting at 0, gaps named at their line, missing samples, units converted
 * to SI. Every variant of one recording reads to the same numbers as the
 * plain SI file, or is refused naming the file, line, column or channel. */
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

#include "mrsusp/io.h"

static char g_dir[64];

static void path_in(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "%s/%s", g_dir, name);
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, strlen(text), f), strlen(text));
    assert_int_equal(fclose(f), 0);
}

/* Read @p text as file @p name (its extension picks the reader) with @p o. */
static mrs_status read_text(const char *name, const char *text, const mrs_io_options *o,
                            mrs_recording **r, mrs_error *e)
{
    char path[160];
    path_in(path, sizeof path, name);
    write_text(path, text);
    *r = NULL;
    mrs_error_clear(e);
    return mrs_recording_read(path, o, r, e);
}

static mrs_recording *read_ok(const char *name, const char *text, const mrs_io_options *o)
{
    mrs_recording *r;
    mrs_error e;
    mrs_status st = read_text(name, text, o, &r, &e);
    if (st)
        fail_msg("%s: unexpected error %d: %s", name, st, e.msg);
    return r;
}

static void expect_fail(const char *name, const char *text, const mrs_io_options *o,
                        mrs_status code, const char *part)
{
    mrs_recording *r;
    mrs_error e;
    mrs_status st = read_text(name, text, o, &r, &e);
    if (st != code || !strstr(e.msg, part) || !strstr(e.msg, name))
        fail_msg("%s: status %d (want %d), message '%s', want '%s' and the file name", name, st,
                 code, e.msg, part);
    assert_null(r);
}

static const double *chan(const mrs_recording *r, const char *name)
{
    const double *d = mrs_recording_get(r, name);
    if (!d)
        fail_msg("missing channel '%s'", name);
    return d;
}

/* The reference: 4 samples of two channels at 1 kHz, SI, comma-separated. */
static const char *REF = "# fs = 1000\nF_sa_fr [N],a_sf [m/s^2]\n1540.25,-0.5\n1587.5,0.25\n"
                         "1601.125,1.75\n1499,-2\n";
static const double REF_F[4] = {1540.25, 1587.5, 1601.125, 1499};
static const double REF_A[4] = {-0.5, 0.25, 1.75, -2};

static void assert_ref(const mrs_recording *r)
{
    assert_int_equal(mrs_recording_length(r), 4);
    assert_true(mrs_recording_fs(r) == 1000.0);
    for (int i = 0; i < 4; i++) {
        assert_true(chan(r, "F_sa_fr")[i] == REF_F[i]);
        assert_true(chan(r, "a_sf")[i] == REF_A[i]);
    }
}

static void test_reference(void **state)
{
    (void)state;
    mrs_recording *r = read_ok("ref.csv", REF, NULL);
    assert_ref(r);
    assert_string_equal(mrs_recording_channel_unit(r, 0), "N");
    mrs_recording_destroy(r);
}

/* ---- delimiters and decimal marks ---- */

static void test_semicolon_and_tab(void **state)
{
    (void)state;
    const char *semi = "# fs = 1000\nF_sa_fr [N];a_sf [m/s^2]\n1540.25;-0.5\n1587.5;0.25\n"
                       "1601.125;1.75\n1499;-2\n";
    mrs_recording *r = read_ok("semi.csv", semi, NULL);
    assert_ref(r);
    mrs_recording_destroy(r);
    const char *tab = "# fs = 1000\nF_sa_fr [N]\ta_sf [m/s^2]\n1540.25\t-0.5\n1587.5\t0.25\n"
                      "1601.125\t1.75\n1499\t-2\n";
    r = read_ok("tab.tsv", tab, NULL);
    assert_ref(r);
    mrs_recording_destroy(r);
    r = read_ok("tab.txt", tab, NULL);
    assert_ref(r);
    mrs_recording_destroy(r);
    /* quoted header with the semicolon delimiter goes through libcsv */
    const char *quoted = "# fs = 1000\n\"F_sa_fr [N]\";\"a_sf [m/s^2]\"\n1540.25;-0.5\n"
                         "\"1587.5\";0.25\n1601.125;1.75\n1499;-2\n";
    r = read_ok("quoted.csv", quoted, NULL);
    assert_ref(r);
    mrs_recording_destroy(r);
}

static void test_decimal_comma(void **state)
{
    (void)state;
    const char *dc = "# fs = 1000\nF_sa_fr [N];a_sf [m/s^2]\n1540,25;-0,5\n1587,5;0,25\n"
                     "1601,125;1,75\n1499;-2\n";
    mrs_recording *r = read_ok("dc.csv", dc, NULL);
    assert_ref(r);
    mrs_recording_destroy(r);
    /* given explicitly, also when the first row has no comma */
    const char *dc2 = "# fs = 1000\nF_sa_fr [N];a_sf [m/s^2]\n1540;-1\n1587,5;0,25\n";
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.decimal = ',';
    r = read_ok("dc2.csv", dc2, &o);
    assert_true(chan(r, "F_sa_fr")[1] == 1587.5);
    mrs_recording_destroy(r);
    /* without it, the comma is refused with a hint */
    expect_fail("dc3.csv", dc2, NULL, MRS_EFORMAT, ":4:1: not a number: '1587,5'");
    expect_fail("dc3.csv", dc2, NULL, MRS_EFORMAT, "give --decimal ,");
    /* a decimal comma with the comma delimiter is ambiguous */
    o.delimiter = ',';
    expect_fail("dc4.csv", dc2, &o, MRS_EINVAL, "a decimal comma needs another delimiter");
    /* a point in a decimal-comma file is refused, never read as thousands */
    const char *mixed = "# fs = 1000\nx;y\n1,5;2,5\n1.000,5;3\n";
    expect_fail("mixed.csv", mixed, NULL, MRS_EFORMAT, ":4:1: not a number: '1.000,5'");
    /* a delimiter given on the command line wins over the detection */
    mrs_io_options_default(&o);
    o.delimiter = ';';
    r = read_ok("forced.csv", "# fs = 10\na,b;c\n1;2\n", &o);
    assert_non_null(mrs_recording_get(r, "a,b"));
    mrs_recording_destroy(r);
    o.delimiter = '|';
    expect_fail("bad_delim.csv", REF, &o, MRS_EINVAL, "delimiter must be");
}

/* ---- sample rates and time columns ---- */

static void test_fs_spellings(void **state)
{
    (void)state;
    const char *variants[] = {"# Fs = 1000\n", "# FS=1000\n", "# sample_rate = 1000\n",
                              "# SampleRate = 1 kHz\n", "# sampling frequency = 1000 Hz\n",
                              "# Sample Rate = 1000Hz\n"};
    for (size_t i = 0; i < sizeof variants / sizeof variants[0]; i++) {
        char text[256];
        snprintf(text, sizeof text, "%sF_sa_fr [N],a_sf [m/s^2]\n1540.25,-0.5\n1587.5,0.25\n"
                                    "1601.125,1.75\n1499,-2\n",
                 variants[i]);
        mrs_recording *r = read_ok("fs.csv", text, NULL);
        assert_ref(r);
        /* the rate is the recording's, not a metadata entry */
        assert_int_equal(mrs_recording_meta_count(r), 0);
        mrs_recording_destroy(r);
    }
    expect_fail("fs_bad.csv", "# Fs = 10 MHz\na\n1\n", NULL, MRS_EFORMAT,
                ":1:8: '# fs =' needs a positive number of Hz");
}

static void test_time_column(void **state)
{
    (void)state;
    /* a time column of another name, not starting at 0 */
    const char *text = "Time [s],F_sa_fr [N]\n12.5,1\n12.501,2\n12.502,3\n12.503,4\n";
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.time_channel = "Time";
    mrs_recording *r = read_ok("time.csv", text, &o);
    assert_true(fabs(mrs_recording_fs(r) - 1000.0) < 1e-6);
    assert_true(mrs_recording_t0(r) == 12.5);
    mrs_recording_destroy(r);
    /* not named: no rate at all */
    expect_fail("time.csv", text, NULL, MRS_ENOTFOUND, "no sample rate");
    /* named but absent */
    o.time_channel = "Zeit";
    expect_fail("time.csv", text, &o, MRS_ENOTFOUND, "no time column 'Zeit'");
    /* the time in ms is converted, so the rate is right */
    const char *ms = "t [ms],x\n0,1\n1,2\n2,3\n3,4\n";
    r = read_ok("ms.csv", ms, NULL);
    assert_true(fabs(mrs_recording_fs(r) - 1000.0) < 1e-6);
    assert_true(chan(r, "t")[3] == 0.003);
    mrs_recording_destroy(r);
}

static void test_gap_named_at_its_line(void **state)
{
    (void)state;
    /* 2000 samples at 1 kHz, 5 missing after sample 1000 (line 1002) */
    size_t cap = 64 * 2000;
    char *text = malloc(cap);
    assert_non_null(text);
    size_t len = (size_t)snprintf(text, cap, "t,x\n");
    for (int i = 0; i < 2000; i++) {
        int k = i < 1000 ? i : i + 5;
        len += (size_t)snprintf(text + len, cap - len, "%.3f,%d\n", k * 1e-3, i);
    }
    /* header line 1, sample i on line i + 2: the sample after the gap is on line 1002 */
    expect_fail("gap5.csv", text, NULL, MRS_EFORMAT,
                ":1002: time column 't' is not uniformly sampled: it jumps by 0.006 s after "
                "t = 0.999");
    /* one missing sample at 667 */
    len = (size_t)snprintf(text, cap, "t,x\n");
    for (int i = 0; i < 2000; i++) {
        int k = i < 667 ? i : i + 1;
        len += (size_t)snprintf(text + len, cap - len, "%.3f,%d\n", k * 1e-3, i);
    }
    expect_fail("gap1.csv", text, NULL, MRS_EFORMAT, ":669: time column 't'");
    /* a repeated sample */
    len = (size_t)snprintf(text, cap, "t,x\n");
    for (int i = 0; i < 100; i++)
        len += (size_t)snprintf(text + len, cap - len, "%.3f,%d\n", (i == 50 ? 49 : i) * 1e-3, i);
    expect_fail("rep.csv", text, NULL, MRS_EFORMAT, ":52:");
    free(text);
}

/* ---- missing samples ---- */

static void test_missing_samples(void **state)
{
    (void)state;
    const char *text = "# fs = 100\na,b\nnan,1\n1,2\n2,NaN\n,4\n4,5\n5,\n";
    /* refused by default, at the first one, with the way out */
    expect_fail("nan.csv", text, NULL, MRS_EFORMAT, ":3:1: non-finite value 'nan' in channel 'a'");
    expect_fail("nan.csv", text, NULL, MRS_EFORMAT, "--nan drop|interpolate");
    mrs_io_options o;
    mrs_io_options_default(&o);
    /* drop: only at the ends; inside it is refused with the sample and time */
    o.missing = MRS_MISSING_DROP;
    expect_fail("nan.csv", text, &o, MRS_EFORMAT, "channel 'b' has a missing value (NaN) at sample 2 (t = 0.02 s)");
    /* interpolate: ends dropped, inside filled linearly */
    o.missing = MRS_MISSING_INTERPOLATE;
    mrs_recording *r = read_ok("nan.csv", text, &o);
    assert_int_equal(mrs_recording_length(r), 4); /* rows 1 and 6 dropped */
    const double *a = chan(r, "a"), *b = chan(r, "b");
    const double wa[4] = {1, 2, 3, 4}, wb[4] = {2, 3, 4, 5};
    for (int i = 0; i < 4; i++) {
        assert_true(a[i] == wa[i]);
        assert_true(b[i] == wb[i]);
    }
    assert_true(fabs(mrs_recording_t0(r) - 0.01) < 1e-15);
    assert_string_equal(mrs_recording_meta(r, "missing_dropped_start"), "1");
    assert_string_equal(mrs_recording_meta(r, "missing_dropped_end"), "1");
    assert_string_equal(mrs_recording_meta(r, "missing_interpolated"), "2");
    mrs_recording_destroy(r);
    /* drop of leading and trailing rows keeps the t column consistent */
    const char *tt = "t,a\n0,nan\n0.01,1\n0.02,2\n0.03,3\n0.04,nan\n";
    o.missing = MRS_MISSING_DROP;
    r = read_ok("tdrop.csv", tt, &o);
    assert_int_equal(mrs_recording_length(r), 3);
    assert_true(mrs_recording_t0(r) == 0.01);
    assert_true(fabs(mrs_recording_fs(r) - 100.0) < 1e-9);
    mrs_recording_destroy(r);
    /* inf is never a missing sample */
    expect_fail("inf.csv", "# fs = 1\na\n1\ninf\n3\n", &o, MRS_EFORMAT, "non-finite value 'inf'");
}

/* ---- units ---- */

static void test_units_to_si(void **state)
{
    (void)state;
    const char *text = "# fs = 1000\nF_sa_fr [kN],z_sa_fr [mm],a_sf [g],i_fr [mA]\n"
                       "1.54025,2.5,1,360\n1.5875,-1,0.5,150\n";
    mrs_recording *r = read_ok("units.csv", text, NULL);
    assert_true(fabs(chan(r, "F_sa_fr")[0] - 1540.25) < 1e-9);
    assert_true(fabs(chan(r, "z_sa_fr")[0] - 0.0025) < 1e-15);
    assert_true(chan(r, "a_sf")[0] == 9.80665);
    assert_true(fabs(chan(r, "i_fr")[1] - 0.15) < 1e-15);
    assert_string_equal(mrs_recording_channel_unit(r, 0), "N");
    assert_string_equal(mrs_recording_channel_unit(r, 2), "m/s^2");
    assert_string_equal(mrs_recording_meta(r, "unit_conversion_F_sa_fr"), "kN -> N x 1000");
    mrs_error e;
    assert_int_equal(mrs_recording_check_units(r, &e), MRS_OK);
    mrs_recording_destroy(r);
    /* keep_units reads the numbers as written */
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.keep_units = 1;
    r = read_ok("units.csv", text, &o);
    assert_true(chan(r, "F_sa_fr")[0] == 1.54025);
    assert_int_equal(mrs_recording_check_unit(r, "F_sa_fr", &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "channel 'F_sa_fr' is still in 'kN'"));
    mrs_recording_destroy(r);
    /* a file without units, given with --units */
    mrs_io_options_default(&o);
    o.units = "F_sa_fr = kN, a_sf=g";
    r = read_ok("nounits.csv", "# fs = 10\nF_sa_fr,a_sf\n1,2\n", &o);
    assert_true(chan(r, "F_sa_fr")[0] == 1000.0);
    assert_true(chan(r, "a_sf")[0] == 2 * 9.80665);
    mrs_recording_destroy(r);
    o.units = "F_sa_fr=furlong";
    expect_fail("nounits.csv", "# fs = 10\nF_sa_fr,a_sf\n1,2\n", &o, MRS_EINVAL,
                "unknown unit 'furlong' for channel 'F_sa_fr'");
    o.units = "F_sa_rl=N";
    expect_fail("nounits.csv", "# fs = 10\nF_sa_fr,a_sf\n1,2\n", &o, MRS_ENOTFOUND,
                "missing channel 'F_sa_rl'");
}

/* Units in parentheses, braces and ISO 80000's "name / unit", and Latin-1
 * exports: read as units when mrsusp knows them (the values converted),
 * otherwise left in the name ("Force (right)"). Before, "F_sa_fr (kN)" was
 * a name, and mapped to F_sa_fr its kN passed for N. */
static void test_unit_spellings(void **state)
{
    (void)state;
    const char *text = "# fs = 10\nF_sa_fr (kN),F_sa_fl / kN,a_sf {g},z_sa_fr ( mm ),"
                       "Force (right),Gain (x),d [\xb5m],b / m/s\xb2,q/kN\n"
                       "1.5,2,1,4,5,6,7,8,9\n";
    mrs_recording *r = read_ok("paren.csv", text, NULL);
    assert_true(chan(r, "F_sa_fr")[0] == 1500.0);
    assert_true(chan(r, "F_sa_fl")[0] == 2000.0);
    assert_true(chan(r, "a_sf")[0] == 9.80665);
    assert_true(fabs(chan(r, "z_sa_fr")[0] - 0.004) < 1e-15);
    assert_true(chan(r, "Force (right)")[0] == 5.0); /* not a unit: the name */
    assert_true(chan(r, "Gain (x)")[0] == 6.0);
    assert_true(fabs(chan(r, "d")[0] - 7e-6) < 1e-18);
    assert_true(chan(r, "b")[0] == 8.0);
    assert_string_equal(mrs_recording_channel_unit(r, 7), "m/s^2");
    assert_true(chan(r, "q/kN")[0] == 9.0); /* no blanks around the slash: a name */
    assert_string_equal(mrs_recording_meta(r, "unit_conversion_F_sa_fr"), "kN -> N x 1000");
    assert_string_equal(mrs_recording_meta(r, "unit_conversion_d"), "\xc2\xb5m -> m x 9.9999999999999995e-07");
    mrs_recording_destroy(r);
}

/* Columns a command does not want (o.channels) are read past whatever they
 * hold (a comment column with words, an empty cell of an unused channel
 * refused the whole file); the time column stays; a missing wanted channel
 * is named with the skipped ones listed. Without a wanted channel in the
 * header, everything is read (and judged) as before. */
static void test_unwanted_columns(void **state)
{
    (void)state;
    const char *text = "t,Comment,F_sa_fr,i_rr,a_sf\n0,start,1,,2\n0.5,,3,0.1,4\n"
                       "1,end of run,5,,6\n";
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.channels = "F_sa_fr,a_sf,f_exc_r";
    mrs_recording *r = read_ok("comment.csv", text, &o);
    assert_int_equal(mrs_recording_channel_count(r), 3);
    assert_true(chan(r, "F_sa_fr")[2] == 5.0);
    assert_true(chan(r, "a_sf")[1] == 4.0);
    assert_true(mrs_recording_fs(r) == 2.0); /* from the time column, kept */
    assert_string_equal(mrs_recording_meta(r, MRS_META_SKIPPED), "Comment,i_rr");
    mrs_error e;
    assert_int_equal(mrs_recording_require(r, "z_sa_fr", NULL, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "channels present: t, F_sa_fr, a_sf; not read: Comment,i_rr"));
    mrs_recording_destroy(r);
    /* a wanted column is judged as ever */
    o.channels = "Comment";
    expect_fail("comment.csv", text, &o, MRS_EFORMAT, "'start'");
    /* no wanted channel in the header: all read, all judged */
    o.channels = "x_none";
    expect_fail("comment.csv", text, &o, MRS_EFORMAT, "'start'");
    expect_fail("comment.csv", text, NULL, MRS_EFORMAT, "'start'");
}

/* A time column printed with too few digits, or drifting against the stated
 * rate: refused with a hint when the file states fs; with ignore_time
 * (--map t=none) read at the stated rate, the column kept as a channel. */
static void test_ignore_time(void **state)
{
    (void)state;
    const char *rounded = "# fs = 10000\nt,a\n100,1\n100,2\n100.0002,3\n100.0003,4\n";
    expect_fail("rounded.csv", rounded, NULL, MRS_EFORMAT,
                "--map t=none reads it with that rate");
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.ignore_time = 1;
    mrs_recording *r = read_ok("rounded.csv", rounded, &o);
    assert_true(mrs_recording_fs(r) == 10000.0);
    assert_int_equal(mrs_recording_length(r), 4);
    assert_true(chan(r, "t")[1] == 100.0); /* kept as it was written */
    assert_true(mrs_recording_t0(r) == 0.0);
    mrs_recording_destroy(r);
    /* the rate must be stated somewhere */
    expect_fail("nofs.csv", "t,a\n0,1\n0.1,2\n", &o, MRS_ENOTFOUND, "--map t=none");
    o.fs = 10.0;
    r = read_ok("nofs.csv", "t,a\n0,1\n0.1,2\n", &o);
    assert_true(mrs_recording_fs(r) == 10.0);
    mrs_recording_destroy(r);
    /* two stated rates that disagree: no such hint (t=none would not help) */
    mrs_io_options_default(&o);
    o.fs = 5000.0;
    mrs_error e;
    assert_int_equal(read_text("twofs.csv", "# fs = 10000\na\n1\n2\n", &o, &r, &e),
                     MRS_EFORMAT);
    assert_null(strstr(e.msg, "t=none"));
    /* the map's t=none is no pair */
    mrs_channel_map *m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_parse(m, "t=none,F_sa_fr=F", &e), MRS_OK);
    assert_int_equal(mrs_channel_map_count(m), 1);
    mrs_channel_map_destroy(m);
}

/* A row of units under the header (DAQ exports): the units of the channels
 * the header left without one, the row not a sample; a unit that
 * contradicts the header's is refused; a row that is not all units is data,
 * judged as ever. */
static void test_units_row(void **state)
{
    (void)state;
    mrs_recording *r = read_ok("urow.csv", "t,F_sa_fr,a_sf,x\ns,kN,g,\n0,1.5,1,7\n0.5,2,0.5,8\n", NULL);
    assert_int_equal(mrs_recording_length(r), 2);
    assert_true(mrs_recording_fs(r) == 2.0);
    assert_true(chan(r, "F_sa_fr")[0] == 1500.0);
    assert_true(chan(r, "a_sf")[1] == 0.5 * 9.80665);
    assert_true(chan(r, "x")[0] == 7.0);
    assert_string_equal(mrs_recording_channel_unit(r, 1), "N");
    mrs_recording_destroy(r);
    r = read_ok("urow2.csv", "# fs = 10\r\nF_sa_fr;z_sa_fr [mm]\r\n[kN];[mm]\r\n1,5;2\r\n", NULL);
    assert_true(chan(r, "F_sa_fr")[0] == 1500.0);
    assert_true(fabs(chan(r, "z_sa_fr")[0] - 0.002) < 1e-15);
    mrs_recording_destroy(r);
    expect_fail("urow3.csv", "# fs = 10\nF_sa_fr [N]\nkN\n1\n", NULL, MRS_EFORMAT,
                ":3:1: the units row says 'kN' for channel 'F_sa_fr', its header 'N'");
    expect_fail("urow4.csv", "# fs = 10\nF_sa_fr,b\nkN,lbf\n1,2\n", NULL, MRS_EFORMAT,
                ":3:1: not a number: 'kN' in channel 'F_sa_fr'");
}

static void test_unknown_units_refused_where_used(void **state)
{
    (void)state;
    /* a unit mrsusp does not know is kept (the channel may be unused) ... */
    const char *text = "# fs = 10\nF_sa_fr [lbf],Temp [degC],a_sf [m/s2]\n1,20,3\n";
    mrs_recording *r = read_ok("odd.csv", text, NULL);
    assert_true(chan(r, "F_sa_fr")[0] == 1.0);
    assert_string_equal(mrs_recording_channel_unit(r, 2), "m/s^2");
    mrs_error e;
    /* ... and refused by name when a step uses it */
    assert_int_equal(mrs_recording_check_unit(r, "F_sa_fr", &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "odd.csv: channel 'F_sa_fr' is in 'lbf', a unit mrsusp cannot "
                              "convert to N"));
    assert_int_equal(mrs_recording_check_unit(r, "Temp", &e), MRS_OK); /* not a SPEC name */
    assert_int_equal(mrs_recording_check_units(r, &e), MRS_EFORMAT);
    mrs_recording_destroy(r);
    /* a unit of the wrong quantity: a wrong mapping */
    r = read_ok("wrong.csv", "# fs = 10\nF_sa_fr [mm]\n1\n", NULL);
    assert_int_equal(mrs_recording_check_unit(r, "F_sa_fr", &e), MRS_EFORMAT);
    assert_non_null(strstr(e.msg, "'F_sa_fr' is in 'm' (m), but it must be a N quantity"));
    mrs_recording_destroy(r);
}

static int setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/mrs_io_lab_XXXXXX");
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
        cmocka_unit_test(test_reference),
        cmocka_unit_test(test_semicolon_and_tab),
        cmocka_unit_test(test_decimal_comma),
        cmocka_unit_test(test_fs_spellings),
        cmocka_unit_test(test_time_column),
        cmocka_unit_test(test_gap_named_at_its_line),
        cmocka_unit_test(test_missing_samples),
        cmocka_unit_test(test_units_to_si),
        cmocka_unit_test(test_unit_spellings), cmocka_unit_test(test_unwanted_columns), cmocka_unit_test(test_ignore_time), cmocka_unit_test(test_units_row), cmocka_unit_test(test_unknown_units_refused_where_used),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
