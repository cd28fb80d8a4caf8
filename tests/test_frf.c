/* The FRF module (frf.h): tables, frf.csv written and read back exactly,
 * files of the previous version, hand-made files, malformed files refused
 * with file, line and column, the table of an identification, summary.json
 * of a result without a valid bin, NULL arguments and allocation failures. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <cjson/cJSON.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/frf.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"

#include "fail_alloc.h"

#define OLD_FILE "tests/fixtures/frf/frf_v0.1.0.csv"

/* ---- helpers --------------------------------------------------------------------- */

static char tmp_dir[64];

static int setup_dir(void **state)
{
    (void)state;
    snprintf(tmp_dir, sizeof tmp_dir, "/tmp/mrs_test_frf_XXXXXX");
    return mkdtemp(tmp_dir) ? 0 : -1;
}

static int teardown_dir(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp_dir);
    return system(cmd) == 0 ? 0 : -1;
}

static const char *tmp_path(const char *name)
{
    static char buf[4][256];
    static int next = 0;
    char *p = buf[next++ % 4];
    snprintf(p, 256, "%s/%s", tmp_dir, name);
    return p;
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static int same_double(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0 || (isnan(a) && isnan(b));
}

/* Every field of two tables equal, numbers to the bit (NaN equal to NaN). */
static void assert_tables_equal(const mrs_frf *a, const mrs_frf *b)
{
    assert_int_equal(a->m, b->m);
    assert_int_equal(a->p, b->p);
    assert_int_equal(a->nf, b->nf);
    assert_int_equal(a->has_phase, b->has_phase);
    for (size_t k = 0; k < a->nf; k++) {
        if (!same_double(a->f[k], b->f[k]) || !same_double(a->cond[k], b->cond[k]) ||
            a->valid[k] != b->valid[k] || a->removed[k] != b->removed[k])
            fail_msg("bin %zu: f %.17g/%.17g cond %.17g/%.17g valid %d/%d removed %d/%d", k,
                     a->f[k], b->f[k], a->cond[k], b->cond[k], a->valid[k], b->valid[k],
                     a->removed[k], b->removed[k]);
    }
    for (size_t i = 0; i < a->m * a->p * a->nf; i++)
        if (!same_double(creal(a->H[i]), creal(b->H[i])) ||
            !same_double(cimag(a->H[i]), cimag(b->H[i])))
            fail_msg("H[%zu]: %.17g%+.17gi vs %.17g%+.17gi", i, creal(a->H[i]), cimag(a->H[i]),
                     creal(b->H[i]), cimag(b->H[i]));
    for (size_t i = 0; i < a->p * a->nf; i++)
        if (!same_double(a->coherence[i], b->coherence[i]))
            fail_msg("coherence[%zu]: %.17g vs %.17g", i, a->coherence[i], b->coherence[i]);
    for (size_t j = 0; j < a->m; j++) {
        assert_string_equal(a->input_names[j], b->input_names[j]);
        assert_string_equal(a->input_units[j], b->input_units[j]);
    }
    for (size_t o = 0; o < a->p; o++) {
        assert_string_equal(a->output_names[o], b->output_names[o]);
        assert_string_equal(a->output_units[o], b->output_units[o]);
    }
    assert_int_equal(a->n_meta, b->n_meta);
    for (size_t i = 0; i < a->n_meta; i++) {
        assert_string_equal(a->meta_keys[i], b->meta_keys[i]);
        assert_string_equal(a->meta_values[i], b->meta_values[i]);
    }
}

/* A table with values that test the printing: subnormals, -0, extremes,
 * unknown coherence, a singular bin, removed bins. */
static mrs_frf *awkward_table(size_t m, size_t p, size_t nf)
{
    mrs_frf *t = NULL;
    mrs_error e;
    assert_int_equal(mrs_frf_alloc(m, p, nf, &t, &e), MRS_OK);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 11);
    for (size_t k = 0; k < nf; k++) {
        t->f[k] = (double)k * 0.06103515625 + (k ? gsl_rng_uniform(rng) * 1e-3 : 0.0);
        t->valid[k] = (unsigned char)(k % 7 != 3);
        t->removed[k] = (unsigned char)(k % 5 == 2);
        t->cond[k] = k == 4 ? INFINITY : 1.0 + gsl_ran_exponential(rng, 1e3);
    }
    for (size_t i = 0; i < m * p * nf; i++)
        t->H[i] = gsl_ran_gaussian(rng, 1e-3) + I * gsl_ran_gaussian(rng, 1e-3);
    t->H[1] = 4.9406564584124654e-324; /* subnormal, */
    ((double *)&t->H[1])[1] = -0.0;      /* and -0 (C11: re, im as an array) */
    t->H[2] = -1.7976931348623157e308 + I * 2.2250738585072014e-308;
    for (size_t i = 0; i < p * nf; i++)
        t->coherence[i] = i == 5 ? NAN : gsl_rng_uniform(rng);
    gsl_rng_free(rng);
    static const char *const IN[3] = {"F_mr_fr", "F_mr_fl", "x3"};
    static const char *const OUT[2] = {"a_sf", "a_x"};
    for (size_t b = 0; b < m; b++)
        assert_int_equal(mrs_frf_set_input(t, b, IN[b], b == 2 ? "" : "N", &e), MRS_OK);
    for (size_t o = 0; o < p; o++)
        assert_int_equal(mrs_frf_set_output(t, o, OUT[o], "m/s^2", &e), MRS_OK);
    assert_int_equal(mrs_frf_set_meta(t, "fs", "1000", &e), MRS_OK);
    assert_int_equal(mrs_frf_set_meta(t, "seed", "42", &e), MRS_OK);
    assert_int_equal(mrs_frf_set_meta(t, "note", "a, b; c [d]", &e), MRS_OK);
    assert_int_equal(mrs_frf_set_meta(t, "seed", "43", &e), MRS_OK); /* replaced in place */
    return t;
}

static mrs_frf *write_read(const mrs_frf *t, const char *name)
{
    mrs_error e;
    if (mrs_frf_write(t, tmp_path(name), &e))
        fail_msg("write: %s", e.msg);
    mrs_frf *back = NULL;
    if (mrs_frf_read(tmp_path(name), &back, &e))
        fail_msg("read: %s", e.msg);
    assert_string_equal(back->source, tmp_path(name));
    return back;
}

/* ---- round trips ------------------------------------------------------------------- */

static void test_round_trip_exact(void **state)
{
    (void)state;
    mrs_frf *t = awkward_table(2, 1, 40);
    assert_int_equal(t->n_meta, 3);
    assert_string_equal(mrs_frf_meta(t, "seed"), "43");
    mrs_frf *back = write_read(t, "rt.csv");
    assert_tables_equal(t, back);
    assert_true(isinf(back->cond[4]));
    mrs_frf_free(back);
    mrs_frf_free(t);
}

/* A table of 1024 rows or more is formatted in two halves at once: the
 * rows come back whole, in order, and the text is the serial writer's
 * (mrs_set_single_thread keeps the halves on this thread, as when no
 * thread can be made). */
static void test_round_trip_large(void **state)
{
    (void)state;
    mrs_frf *t = awkward_table(2, 1, 3001);
    mrs_frf *back = write_read(t, "big.csv");
    assert_tables_equal(t, back);
    mrs_frf_free(back);
    mrs_set_single_thread(1);
    mrs_frf *one = write_read(t, "big1.csv");
    mrs_set_single_thread(0);
    assert_tables_equal(t, one);
    mrs_frf_free(one);
    FILE *a = fopen(tmp_path("big.csv"), "rb"), *b = fopen(tmp_path("big1.csv"), "rb");
    assert_non_null(a);
    assert_non_null(b);
    int ca, cb;
    do {
        ca = fgetc(a);
        cb = fgetc(b);
    } while (ca == cb && ca != EOF);
    assert_int_equal(ca, cb);
    fclose(a);
    fclose(b);
    mrs_frf_free(t);
}

static void test_round_trip_outputs(void **state)
{
    (void)state;
    mrs_frf *t = awkward_table(3, 2, 17);
    mrs_frf *back = write_read(t, "rt2.csv");
    assert_tables_equal(t, back);
    /* The columns of output o, input b are named X_to_Y. */
    FILE *f = fopen(tmp_path("rt2.csv"), "r");
    char line[4096];
    int found = 0;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, "f_Hz,", 5) == 0)
            found = strstr(line, ",absH_x3_to_a_x,argH_x3_to_a_x_deg,") != NULL &&
                    strstr(line, ",coherence_a_sf,coherence_a_x,valid,cond_S,removed") != NULL;
    fclose(f);
    assert_true(found);
    mrs_frf_free(back);
    mrs_frf_free(t);
}

static void test_round_trip_magnitudes_only(void **state)
{
    (void)state;
    mrs_frf *t = awkward_table(2, 1, 9);
    t->has_phase = 0;
    for (size_t i = 0; i < 18; i++)
        t->H[i] = cabs(t->H[i]);
    mrs_frf *back = write_read(t, "mag.csv");
    assert_tables_equal(t, back);
    mrs_frf_free(back);
    mrs_frf_free(t);
}

/* The units and names lines come back into the table, not the metadata;
 * the header stays within the first 20 lines of an identification's file. */
static void test_channel_lines(void **state)
{
    (void)state;
    mrs_frf *t = awkward_table(2, 1, 3);
    mrs_error e;
    assert_int_equal(mrs_frf_write(t, tmp_path("ch.csv"), &e), MRS_OK);
    FILE *f = fopen(tmp_path("ch.csv"), "r");
    char line[1024];
    int seen = 0;
    while (fgets(line, sizeof line, f)) {
        seen |= strcmp(line, "# inputs = F_mr_fr, F_mr_fl\n") == 0;
        seen |= (strcmp(line, "# output = a_sf\n") == 0) << 1;
        seen |= (strcmp(line, "# input_units = N, N\n") == 0) << 2;
        seen |= (strcmp(line, "# output_units = m/s^2\n") == 0) << 3;
        seen |= (strstr(line, "# units = f_Hz in Hz; absH_*, reH_*, imH_* in m/s^2 per N") ==
                 line) << 4;
    }
    fclose(f);
    assert_int_equal(seen, 31);
    mrs_frf *back = write_read(t, "ch.csv");
    assert_null(mrs_frf_meta(back, "inputs"));
    assert_null(mrs_frf_meta(back, "units"));
    assert_string_equal(mrs_frf_meta(back, "note"), "a, b; c [d]");
    mrs_frf_free(back);
    /* An unknown unit is written as ? and read back as "". */
    assert_int_equal(mrs_frf_set_input(t, 1, "F_mr_fl", NULL, &e), MRS_OK);
    back = write_read(t, "ch2.csv");
    assert_string_equal(back->input_units[1], "");
    mrs_frf_free(back);
    mrs_frf_free(t);
}

/* ---- files of the previous version and by hand -------------------------------------- */

/* The previous version's frf.csv (tests/fixtures/frf/README.md) reads as
 * its text says, parsed here independently: H from re/im, no removed column
 * (all 0), names from the absH_* columns, the output from its line. */
static void test_previous_version_file(void **state)
{
    (void)state;
    mrs_frf *t = NULL;
    mrs_error e;
    if (mrs_frf_read(OLD_FILE, &t, &e))
        fail_msg("%s", e.msg);
    assert_int_equal(t->m, 2);
    assert_int_equal(t->p, 1);
    assert_int_equal(t->has_phase, 1);
    assert_string_equal(t->input_names[0], "F_mr_fr");
    assert_string_equal(t->input_names[1], "F_mr_fl");
    assert_string_equal(t->output_names[0], "a_sf");
    assert_string_equal(t->input_units[0], "");
    assert_string_equal(mrs_frf_meta(t, "nfft"), "16384");
    assert_string_equal(mrs_frf_meta(t, "fs"), "1000");
    assert_null(mrs_frf_meta(t, "output"));
    FILE *f = fopen(OLD_FILE, "r");
    assert_non_null(f);
    char line[4096];
    size_t k = 0;
    int header = 0;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#')
            continue;
        if (!header) {
            header = 1;
            continue;
        }
        double v[12];
        char *s = line, *end;
        for (int j = 0; j < 12; j++) {
            v[j] = strtod(s, &end);
            if (end == s)
                v[j] = INFINITY; /* the empty cond_S of a singular bin */
            s = end + (*end == ',');
        }
        assert_true(k < t->nf);
        assert_true(t->f[k] == v[0]);
        assert_true(t->H[k] == v[3] + I * v[4]);
        assert_true(t->H[t->nf + k] == v[7] + I * v[8]);
        assert_true(fabs(cabs(t->H[k]) - v[1]) <= 1e-15 * v[1]);
        assert_true(t->coherence[k] == v[9]);
        assert_int_equal(t->valid[k], v[10] != 0.0);
        assert_true(t->cond[k] == v[11]);
        assert_int_equal(t->removed[k], 0);
        k++;
    }
    fclose(f);
    assert_int_equal(k, t->nf);
    assert_true(t->nf > 100);
    /* Written again in the new format, it reads back the same. */
    mrs_frf *back = write_read(t, "again.csv");
    mrs_free(back->source);
    mrs_free(t->source);
    back->source = NULL;
    t->source = NULL;
    assert_tables_equal(t, back);
    mrs_frf_free(back);
    mrs_frf_free(t);
}

/* An empty cond_S is a singular bin (+inf); CRLF line ends; no removed. */
static void test_empty_cond_is_singular(void **state)
{
    (void)state;
    write_text(tmp_path("old.csv"),
               "# fs = 1000\r\n# source = x.csv\r\n"
               "f_Hz,absH_F_mr_fr,argH_F_mr_fr_deg,reH_F_mr_fr,imH_F_mr_fr,coherence,valid,"
               "cond_S\r\n"
               "0.5,2,90,0,2,0.9,1,3\r\n"
               "1.5,0,0,0,0,0,0,\r\n");
    mrs_frf *t = NULL;
    mrs_error e;
    assert_int_equal(mrs_frf_read(tmp_path("old.csv"), &t, &e), MRS_OK);
    assert_int_equal(t->m, 1);
    assert_true(t->H[0] == 2.0 * I);
    assert_true(t->cond[0] == 3.0 && isinf(t->cond[1]));
    assert_true(t->valid[0] == 1 && t->valid[1] == 0);
    assert_true(t->removed[0] == 0 && t->removed[1] == 0);
    assert_string_equal(t->output_names[0], "");
    mrs_frf_free(t);
}

/* By hand: magnitudes only, or magnitude and phase in degrees; coherence,
 * valid, cond_S and removed optional; other columns (even t and fs, which a
 * recording would interpret) ignored. */
static void test_hand_made_files(void **state)
{
    (void)state;
    mrs_frf *t = NULL;
    mrs_error e;
    write_text(tmp_path("h1.csv"), "f_Hz [Hz],absH_ForceR,absH_ForceL\n1,1,2\n2,3,4\n");
    assert_int_equal(mrs_frf_read(tmp_path("h1.csv"), &t, &e), MRS_OK);
    assert_int_equal(t->has_phase, 0);
    assert_int_equal(t->m, 2);
    assert_string_equal(t->input_names[1], "ForceL");
    assert_true(t->H[1] == 3.0 && t->H[2 + 1] == 4.0);
    assert_true(t->valid[0] == 1 && t->removed[1] == 0);
    assert_true(isnan(t->coherence[0]) && isnan(t->cond[0]));
    mrs_frf_free(t);

    write_text(tmp_path("h2.csv"),
               "t,fs,f_Hz,absH_u,argH_u_deg,note\n0,7,1,2,90,5\n9,,2,1,-180,\n");
    assert_int_equal(mrs_frf_read(tmp_path("h2.csv"), &t, &e), MRS_OK);
    assert_int_equal(t->has_phase, 1);
    assert_true(fabs(creal(t->H[0])) < 1e-15 && cimag(t->H[0]) == 2.0);
    assert_true(creal(t->H[1]) == -1.0 && fabs(cimag(t->H[1])) < 1e-15);
    mrs_frf_free(t);
}

/* ---- malformed files -------------------------------------------------------------- */

/* Read @p text; expect @p code and every one of the NULL-terminated
 * fragments in the message, which always starts with the file. */
static void expect_refused(const char *name, const char *text, mrs_status code, ...)
{
    const char *path = tmp_path(name);
    write_text(path, text);
    mrs_frf *t = (mrs_frf *)(uintptr_t)1;
    mrs_error e;
    mrs_status st = mrs_frf_read(path, &t, &e);
    if (st != code)
        fail_msg("%s: status %d, expected %d (%s)", name, (int)st, (int)code, e.msg);
    assert_null(t);
    assert_true(strncmp(e.msg, path, strlen(path)) == 0);
    va_list ap;
    va_start(ap, code);
    for (const char *frag; (frag = va_arg(ap, const char *)) != NULL;)
        if (!strstr(e.msg, frag))
            fail_msg("%s: '%s' not in '%s'", name, frag, e.msg);
    va_end(ap);
    /* The same status without an error record. */
    t = (mrs_frf *)(uintptr_t)1;
    assert_int_equal(mrs_frf_read(path, &t, NULL), code);
    assert_null(t);
}

static void test_missing_columns(void **state)
{
    (void)state;
    expect_refused("m1.csv", "# fs = 1\nfreq,absH_a\n1,1\n", MRS_EFORMAT, ":2:", "'f_Hz'",
                   NULL);
    expect_refused("m2.csv", "# inputs = a, b\n\nf_Hz,absH_a\n1,1\n", MRS_EFORMAT, ":3:",
                   "'absH_b'", "input 'b'", NULL);
    expect_refused("m3.csv", "f_Hz,coherence\n1,1\n", MRS_EFORMAT, ":1:", "no path column",
                   NULL);
    expect_refused("m4.csv", "# outputs = y1, y2\nf_Hz,absH_a_to_y1\n1,1\n", MRS_EFORMAT,
                   "'inputs'", NULL);
}

static void test_bad_cells(void **state)
{
    (void)state;
    /* A non-number: line 4, byte column 3 (io's reader), the column's name. */
    expect_refused("b1.csv", "# c\nf_Hz,absH_a\n1,1\n2,x1\n", MRS_EFORMAT, ":4:3:", "'x1'",
                   "absH_a", NULL);
    /* An empty required cell: line and column. */
    expect_refused("b2.csv", "f_Hz,absH_a,argH_a_deg\n1,1,0\n2,,0\n", MRS_EFORMAT,
                   ":3: column 2 ('absH_a'): empty cell", NULL);
    expect_refused("b3.csv", "f_Hz,absH_a,valid\n1,1,1\n2,1,\n", MRS_EFORMAT,
                   ":3: column 3 ('valid'): empty cell", NULL);
    expect_refused("b4.csv", "f_Hz,absH_a\n1,-1\n", MRS_EFORMAT,
                   ":2: column 2 ('absH_a'): |H| is negative", NULL);
    expect_refused("b5.csv", "f_Hz,absH_a\n1,1\n1e400,1\n", MRS_EFORMAT, ":3:", NULL);
}

static void test_unsorted_frequencies(void **state)
{
    (void)state;
    expect_refused("u1.csv", "# a = b\n# c = d\nf_Hz,absH_a\n2,1\n3,1\n1,1\n", MRS_EFORMAT,
                   ":6: column 1 ('f_Hz'): f_Hz = 1 does not increase (previous row 3)", NULL);
    expect_refused("u2.csv", "absH_a,f_Hz\n1,2\n1,2\n", MRS_EFORMAT, ":3: column 2 ('f_Hz')",
                   "does not increase", NULL);
}

static void test_empty_files(void **state)
{
    (void)state;
    expect_refused("e1.csv", "", MRS_EFORMAT, "no header", NULL);
    expect_refused("e2.csv", "# only = metadata\n", MRS_EFORMAT, "no header", NULL);
    expect_refused("e3.csv", "f_Hz,absH_a\n", MRS_EFORMAT, "no data rows", NULL);
    expect_refused("e4.csv", "f_Hz,absH_a\n1,1\n\n2,1\n", MRS_EFORMAT, "blank line", NULL);
}

static void test_bad_channel_lines(void **state)
{
    (void)state;
    expect_refused("c1.csv", "# input_units = N, N\nf_Hz,absH_a\n1,1\n", MRS_EFORMAT,
                   "'input_units' lists 2 units for 1 inputs", NULL);
    expect_refused("c2.csv", "f_Hz,absH_a,absH_a\n1,1,1\n", MRS_EFORMAT, "duplicate", NULL);
}

static void test_missing_file(void **state)
{
    (void)state;
    mrs_frf *t = NULL;
    mrs_error e;
    assert_int_equal(mrs_frf_read(tmp_path("nothere.csv"), &t, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "nothere.csv"));
    assert_int_equal(mrs_frf_read(tmp_dir, &t, &e), MRS_EIO); /* a folder */
    assert_null(t);
}

/* ---- NULL arguments and bad tables ------------------------------------------------- */

static void test_null_arguments(void **state)
{
    (void)state;
    mrs_frf *t = NULL;
    mrs_error e;
    assert_int_equal(mrs_frf_read(NULL, &t, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_read(OLD_FILE, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_read(NULL, &t, &e), MRS_EINVAL);
    assert_int_equal(mrs_frf_write(NULL, tmp_path("n.csv"), NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_alloc(0, 1, 1, &t, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_alloc(1, MRS_FRF_MAX_OUTPUTS + 1, 1, &t, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_alloc(1, 1, 0, &t, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_alloc(1, 1, 1, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_from_ident(NULL, NULL, NULL, &t, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_from_ident(NULL, NULL, NULL, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_validate(NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_set_meta(NULL, "a", "b", NULL), MRS_EINVAL);
    assert_null(mrs_frf_meta(NULL, "a"));
    mrs_frf_free(NULL);
    assert_int_equal(mrs_frf_alloc(1, 1, 2, &t, &e), MRS_OK);
    assert_int_equal(mrs_frf_write(t, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_set_input(t, 1, "x", NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_frf_set_output(t, 1, "y", NULL, NULL), MRS_EINVAL);
    mrs_frf_free(t);
    assert_int_equal(mrs_ident_write_frf(NULL, NULL, tmp_path("n.csv"), NULL, NULL),
                     MRS_EINVAL);
    assert_int_equal(access(tmp_path("n.csv"), F_OK), -1);
    /* No result (a refused recording): the outputs writer writes nothing. */
    char cmd[320];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", tmp_path("none"));
    assert_int_equal(system(cmd), 0);
    assert_int_equal(mrs_ident_write_outputs(NULL, NULL, NULL, tmp_path("none"), NULL, NULL),
                     MRS_EINVAL);
    snprintf(cmd, sizeof cmd, "test -z \"$(ls -A '%s')\"", tmp_path("none"));
    assert_int_equal(system(cmd), 0);
}

/* What cannot be written is refused before a file appears, naming it. */
static void test_unwritable_tables(void **state)
{
    (void)state;
    mrs_error e;
#define REFUSED(fragment, stmt)                                                                    \
    do {                                                                                           \
        mrs_frf *t = awkward_table(2, 1, 4);                                                       \
        stmt;                                                                                      \
        assert_int_equal(mrs_frf_write(t, tmp_path("bad.csv"), &e), MRS_EINVAL);                   \
        if (!strstr(e.msg, fragment))                                                              \
            fail_msg("'%s' not in '%s'", fragment, e.msg);                                         \
        assert_int_equal(mrs_frf_write(t, tmp_path("bad.csv"), NULL), MRS_EINVAL);                 \
        assert_int_equal(access(tmp_path("bad.csv"), F_OK), -1);                                   \
        mrs_frf_free(t);                                                                           \
    } while (0)
    REFUSED("input name 'a,b'", mrs_frf_set_input(t, 0, "a,b", "N", NULL));
    REFUSED("input 2 has no name", mrs_frf_set_input(t, 1, "", "N", NULL));
    REFUSED("'F_mr_fr' is listed twice", mrs_frf_set_input(t, 1, "F_mr_fr", "N", NULL));
    REFUSED("unit 'N, m'", mrs_frf_set_input(t, 1, "x", "N, m", NULL));
    REFUSED("'inputs' is the writer's own", mrs_frf_set_meta(t, "inputs", "x", NULL));
    REFUSED("key 'a=b'", mrs_frf_set_meta(t, "a=b", "x", NULL));
    REFUSED("line end", mrs_frf_set_meta(t, "k", "x\ny", NULL));
    REFUSED("does not increase", t->f[2] = t->f[1]);
    REFUSED("not finite", t->H[3] = NAN);
    REFUSED("magnitude", t->has_phase = 0);
#undef REFUSED
}

/* ---- the table of an identification ------------------------------------------------ */

/* Two independent noise inputs through two FIR paths plus a road tone, at
 * 1 kHz, 20 s, with units. */
static mrs_recording *small_recording(void)
{
    const double fs = 1000.0;
    const size_t n = 20000;
    mrs_error e;
    mrs_recording *rec = mrs_recording_create(fs, n, &e);
    assert_non_null(rec);
    double *u1, *u2, *y;
    assert_int_equal(mrs_recording_add_channel(rec, "F_mr_fr", "N", NULL, &u1, &e), MRS_OK);
    assert_int_equal(mrs_recording_add_channel(rec, "F_mr_fl", "N", NULL, &u2, &e), MRS_OK);
    assert_int_equal(mrs_recording_add_channel(rec, "a_sf", "m/s^2", NULL, &y, &e), MRS_OK);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 3);
    for (size_t i = 0; i < n; i++) {
        double tone = 50.0 * sin(2.0 * 3.141592653589793 * 11.9 * (double)i / fs);
        u1[i] = gsl_ran_gaussian(rng, 100.0) + tone;
        u2[i] = gsl_ran_gaussian(rng, 100.0) + 0.5 * tone;
    }
    for (size_t i = 0; i < n; i++)
        y[i] = 1e-3 * u1[i] + (i ? 5e-4 * u1[i - 1] : 0.0) - (i > 2 ? 2e-3 * u2[i - 3] : 0.0) +
               gsl_ran_gaussian(rng, 1e-3);
    gsl_rng_free(rng);
    assert_int_equal(mrs_recording_set_source(rec, "small.csv", &e), MRS_OK);
    assert_int_equal(mrs_recording_set_meta(rec, "seed", "3", &e), MRS_OK);
    return rec;
}

static mrs_ident_result *identify_small(const mrs_recording *rec)
{
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.window_length = 16.0;
    mrs_ident_result *r = NULL;
    mrs_error e;
    if (mrs_identify(rec, NULL, &s, &r, &e))
        fail_msg("identify: %s", e.msg);
    return r;
}

static void test_from_ident(void **state)
{
    (void)state;
    mrs_recording *rec = small_recording();
    mrs_ident_result *r = identify_small(rec);
    mrs_frf *t = NULL;
    mrs_error e;
    assert_int_equal(mrs_frf_from_ident(r, rec, "mrsusp identify x", &t, &e), MRS_OK);
    const mrs_h1_result *h = r->h1;
    assert_int_equal(t->m, 2);
    assert_int_equal(t->p, 1);
    assert_int_equal(t->nf, h->nf);
    size_t nrem = 0;
    for (size_t k = 0; k < h->nf; k++) {
        assert_true(t->f[k] == h->f[k] && t->coherence[k] == h->coherence[k]);
        assert_true(t->H[k] == h->H[k] && t->H[h->nf + k] == h->H[h->nf + k]);
        assert_true(t->valid[k] == h->valid[k] && same_double(t->cond[k], h->cond[k]));
        assert_int_equal(t->removed[k], mrs_ident_bin_removed(r, k));
        nrem += t->removed[k];
    }
    assert_true(nrem > 0 && nrem < h->nf / 2); /* DC and the bands around k 11.9 Hz */
    assert_int_equal(t->removed[0], 1);
    size_t k12 = mrs_ident_bin(r, 11.9);
    assert_int_equal(t->removed[k12], 1);
    assert_int_equal(t->valid[k12], 1); /* valid, yet no path estimate: the new column */
    assert_string_equal(t->input_units[1], "N");
    assert_string_equal(t->output_units[0], "m/s^2");
    assert_string_equal(t->output_names[0], "a_sf");
    static const char *const KEYS[] = {"mrsusp_version", "command",  "source",   "seed",
                                       "fs",             "window_start_s", "window_length_s",
                                       "f0_hz",          "nperseg",  "noverlap", "nfft"};
    assert_int_equal(t->n_meta, sizeof KEYS / sizeof KEYS[0]);
    for (size_t i = 0; i < t->n_meta; i++)
        assert_string_equal(t->meta_keys[i], KEYS[i]);
    assert_string_equal(mrs_frf_meta(t, "source"), "small.csv");
    assert_string_equal(mrs_frf_meta(t, "f0_hz"), "11.9");
    /* The identification's file: read back exactly; the header within the
     * first 20 lines. */
    assert_int_equal(mrs_ident_write_frf(r, rec, tmp_path("id.csv"), "mrsusp identify x", &e),
                     MRS_OK);
    mrs_frf *back = NULL;
    assert_int_equal(mrs_frf_read(tmp_path("id.csv"), &back, &e), MRS_OK);
    mrs_free(back->source);
    back->source = NULL;
    assert_tables_equal(t, back);
    FILE *f = fopen(tmp_path("id.csv"), "r");
    char line[4096];
    int at = 0;
    for (int i = 1; fgets(line, sizeof line, f); i++)
        if (strncmp(line, "f_Hz,absH_F_mr_fr,argH_F_mr_fr_deg,reH_F_mr_fr,imH_F_mr_fr,absH_F_mr_fl",
                    70) == 0)
            at = i;
    fclose(f);
    assert_true(at > 0 && at <= 20);
    mrs_frf_free(back);
    mrs_frf_free(t);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

/* A result whose bins are all invalid (the input spectral matrix flagged
 * everywhere): the summary's coherence statistics and largest |H| are null,
 * not 0. */
static void test_summary_without_valid_bins(void **state)
{
    (void)state;
    mrs_recording *rec = small_recording();
    mrs_ident_result *r = identify_small(rec);
    for (size_t k = 0; k < r->h1->nf; k++) {
        r->h1->valid[k] = 0;
        r->h1->coherence[k] = 0.0;
    }
    r->h1->n_invalid = r->h1->nf;
    char dir[256];
    snprintf(dir, sizeof dir, "%s", tmp_path("summary"));
    char cmd[320];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", dir);
    assert_int_equal(system(cmd), 0);
    mrs_output_options o;
    mrs_output_options_default(&o);
    o.figures = 0;
    mrs_error e;
    assert_int_equal(mrs_ident_write_outputs(r, NULL, rec, dir, &o, &e), MRS_OK);
    char path[320];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    static char text[1 << 20];
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    cJSON *root = cJSON_Parse(text);
    assert_non_null(root);
    const cJSON *coh = cJSON_GetObjectItemCaseSensitive(root, "coherence");
    static const char *const NULLS[] = {"mean", "min", "fraction_above_0_9",
                                        "fraction_above_0_99", "above_0_9_from_hz"};
    for (size_t i = 0; i < sizeof NULLS / sizeof NULLS[0]; i++)
        if (!cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(coh, NULLS[i])))
            fail_msg("coherence.%s is not null", NULLS[i]);
    const cJSON *mx = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(root, "max_abs_h"), "F_mr_fr");
    assert_true(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(mx, "abs_h")));
    assert_int_equal(cJSON_GetObjectItemCaseSensitive(root, "invalid_bins")->valuedouble,
                     (double)r->h1->nf);
    cJSON_Delete(root);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

/* With valid bins the statistics are numbers in [0, 1]. */
static void test_summary_with_valid_bins(void **state)
{
    (void)state;
    mrs_recording *rec = small_recording();
    mrs_ident_result *r = identify_small(rec);
    char dir[256];
    snprintf(dir, sizeof dir, "%s", tmp_path("summary2"));
    char cmd[320];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", dir);
    assert_int_equal(system(cmd), 0);
    mrs_output_options o;
    mrs_output_options_default(&o);
    o.figures = 0;
    mrs_error e;
    assert_int_equal(mrs_ident_write_outputs(r, NULL, rec, dir, &o, &e), MRS_OK);
    char path[320];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    FILE *f = fopen(path, "r");
    static char text[1 << 20];
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    cJSON *root = cJSON_Parse(text);
    const cJSON *mean = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(root, "coherence"), "mean");
    assert_true(cJSON_IsNumber(mean) && mean->valuedouble > 0.5 && mean->valuedouble <= 1.0);
    cJSON_Delete(root);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

/* ---- allocation failures ------------------------------------------------------------- */

/* Fail each allocation of @p run in turn (and every later one): MRS_ENOMEM,
 * or success where the failure is harmless (the atomic writer's folder
 * fsync), the same status with and without an error record, no block left. */
static void inject(const char *name, mrs_status (*run)(void *, mrs_error *), void *ctx)
{
    fail_alloc_begin(-1, FAIL_ONCE);
    mrs_error e;
    mrs_status st = run(ctx, &e);
    long total = fail_alloc_calls();
    fail_alloc_end();
    if (st)
        fail_msg("%s: clean run: %s", name, e.msg);
    size_t failures = 0;
    for (long n = 0; n < total; n++) {
        mrs_status seen[2];
        for (int with_err = 0; with_err <= 1; with_err++) {
            fail_alloc_begin(n, FAIL_FROM);
            st = seen[with_err] = run(ctx, with_err ? &e : NULL);
            long live = fail_alloc_live();
            fail_alloc_end();
            if (live)
                fail_msg("%s: allocation %ld failing: %ld blocks left", name, n, live);
            if (st != MRS_ENOMEM && st != MRS_OK)
                fail_msg("%s: allocation %ld failing (%s): status %d, not MRS_ENOMEM", name, n,
                         with_err ? "with an error record" : "without", (int)st);
            failures += st == MRS_ENOMEM;
        }
        if (seen[0] != seen[1])
            fail_msg("%s: allocation %ld failing: status %d without an error record, %d with",
                     name, n, (int)seen[0], (int)seen[1]);
    }
    print_message("%s: %ld allocations, %zu runs failed with MRS_ENOMEM\n", name, total,
                  failures);
    assert_true(failures > 0);
}

static mrs_status run_read(void *ctx, mrs_error *err)
{
    (void)ctx;
    mrs_frf *t = NULL;
    mrs_status st = mrs_frf_read(OLD_FILE, &t, err);
    mrs_frf_free(t);
    return st;
}

static mrs_status run_write(void *ctx, mrs_error *err)
{
    return mrs_frf_write(ctx, tmp_path("alloc.csv"), err);
}

typedef struct ident_ctx {
    const mrs_ident_result *r;
    const mrs_recording *rec;
} ident_ctx;

static mrs_status run_from_ident(void *ctx, mrs_error *err)
{
    const ident_ctx *c = ctx;
    mrs_frf *t = NULL;
    mrs_status st = mrs_frf_from_ident(c->r, c->rec, "cmd", &t, err);
    mrs_frf_free(t);
    return st;
}

static mrs_status run_ident_frf(void *ctx, mrs_error *err)
{
    const ident_ctx *c = ctx;
    return mrs_ident_write_frf(c->r, c->rec, tmp_path("alloc2.csv"), "cmd", err);
}

static void test_allocation_failures(void **state)
{
    (void)state;
    inject("mrs_frf_read", run_read, NULL);
    mrs_frf *t = awkward_table(2, 2, 30);
    inject("mrs_frf_write", run_write, t);
    mrs_frf_free(t);
    mrs_recording *rec = small_recording();
    mrs_ident_result *r = identify_small(rec);
    ident_ctx c = {r, rec};
    inject("mrs_frf_from_ident", run_from_ident, &c);
    inject("mrs_ident_write_frf", run_ident_frf, &c);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip_exact),
        cmocka_unit_test(test_round_trip_outputs),
        cmocka_unit_test(test_round_trip_large),
        cmocka_unit_test(test_round_trip_magnitudes_only),
        cmocka_unit_test(test_channel_lines),
        cmocka_unit_test(test_previous_version_file),
        cmocka_unit_test(test_empty_cond_is_singular),
        cmocka_unit_test(test_hand_made_files),
        cmocka_unit_test(test_missing_columns),
        cmocka_unit_test(test_bad_cells),
        cmocka_unit_test(test_unsorted_frequencies),
        cmocka_unit_test(test_empty_files),
        cmocka_unit_test(test_bad_channel_lines),
        cmocka_unit_test(test_missing_file),
        cmocka_unit_test(test_null_arguments),
        cmocka_unit_test(test_unwritable_tables),
        cmocka_unit_test(test_from_ident),
        cmocka_unit_test(test_summary_without_valid_bins),
        cmocka_unit_test(test_summary_with_valid_bins),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, setup_dir, teardown_dir);
}
