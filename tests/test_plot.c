/* Tests of the plot module: the four output files, exact CSV round trip, the
 * script re-running on its own, escaping of hostile labels, gnuplot missing
 * or failing, unwritable folders, NaN/log skipping, allocation failures, and
 * drawing a folder's figures in parallel (same bytes as one at a time,
 * failures, cancelling, no partial image kept, the time limit). */
#define _GNU_SOURCE /* mkdtemp, setenv, posix_spawn_file_actions_addchdir_np */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <csv.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/plot.h"
#include "mrsusp/status.h"

#include "fail_alloc.h"

extern char **environ;

/* ---------------------------------------------------------------- helpers */

static char *make_dir(void)
{
    char tmpl[] = "/tmp/mrs_plot_test_XXXXXX";
    char *d = mkdtemp(tmpl);
    assert_non_null(d);
    return strdup(d);
}

/* Set MRS_PLOT_TEST_KEEP=1 to keep the output folders for inspection. */
static void remove_dir(char *dir)
{
    if (getenv("MRS_PLOT_TEST_KEEP")) {
        free(dir);
        return;
    }
    DIR *d = opendir(dir);
    if (d) {
        struct dirent *e;
        char path[4096];
        while ((e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
                continue;
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            struct stat sb;
            if (lstat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
                char *sub = strdup(path);
                remove_dir(sub);
            } else {
                unlink(path);
            }
        }
        closedir(d);
    }
    rmdir(dir);
    free(dir);
}

/* Number of entries whose name contains @p needle. */
static int count_names(const char *dir, const char *needle)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        n += strstr(e->d_name, needle) != NULL;
    closedir(d);
    return n;
}

static char *path_in(const char *dir, const char *name)
{
    static char buf[4][4096];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
    return buf[k];
}

static int file_exists(const char *dir, const char *name)
{
    struct stat sb;
    return stat(path_in(dir, name), &sb) == 0 && S_ISREG(sb.st_mode);
}

static char *read_all(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    size_t cap = 1 << 16, n = 0;
    char *b = malloc(cap + 1);
    size_t r;
    while ((r = fread(b + n, 1, cap - n, f)) > 0) {
        n += r;
        if (n == cap) {
            cap *= 2;
            b = realloc(b, cap + 1);
        }
    }
    fclose(f);
    b[n] = '\0';
    if (len)
        *len = n;
    return b;
}

/* Width and height from a PNG's IHDR; asserts the PNG signature. */
static void png_size(const char *path, unsigned *w, unsigned *h)
{
    size_t n;
    unsigned char *b = (unsigned char *)read_all(path, &n);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    assert_true(n > 24);
    assert_memory_equal(b, sig, 8);
    assert_memory_equal(b + 12, "IHDR", 4);
    *w = (unsigned)b[16] << 24 | (unsigned)b[17] << 16 | (unsigned)b[18] << 8 | b[19];
    *h = (unsigned)b[20] << 24 | (unsigned)b[21] << 16 | (unsigned)b[22] << 8 | b[23];
    free(b);
}

/* Run a program (PATH lookup) in @p cwd with output discarded; exit status. */
static int run(char *const argv[], const char *cwd)
{
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    if (cwd)
        posix_spawn_file_actions_addchdir_np(&fa, cwd);
    pid_t pid;
    int rc = posix_spawnp(&pid, argv[0], &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0)
        return -1;
    int st;
    if (waitpid(pid, &st, 0) < 0)
        return -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* The SVG is well-formed XML whose root element is <svg> (Debian's python3). */
static int svg_is_xml(const char *path)
{
    char *argv[] = {(char *)"/usr/bin/python3", (char *)"-c",
                    (char *)"import sys, xml.etree.ElementTree as E\n"
                            "r = E.parse(sys.argv[1]).getroot()\n"
                            "sys.exit(0 if r.tag in ('svg', '{http://www.w3.org/2000/svg}svg') "
                            "else 3)\n",
                    (char *)path, NULL};
    return run(argv, NULL) == 0;
}

/* --------------------------------------------------------- CSV read-back */

typedef struct csv_table {
    char ***cells; /* rows of fields */
    size_t *nf;    /* fields per row */
    size_t rows, cap;
    char **cur;
    size_t cur_n;
} csv_table;

static void cb_field(void *s, size_t len, void *data)
{
    csv_table *t = data;
    char *c = malloc(len + 1);
    memcpy(c, s, len);
    c[len] = '\0';
    t->cur = realloc(t->cur, (t->cur_n + 1) * sizeof *t->cur);
    t->cur[t->cur_n++] = c;
}

static void cb_row(int ch, void *data)
{
    (void)ch;
    csv_table *t = data;
    if (t->rows == t->cap) {
        t->cap = t->cap ? 2 * t->cap : 64;
        t->cells = realloc(t->cells, t->cap * sizeof *t->cells);
        t->nf = realloc(t->nf, t->cap * sizeof *t->nf);
    }
    t->cells[t->rows] = t->cur;
    t->nf[t->rows] = t->cur_n;
    t->rows++;
    t->cur = NULL;
    t->cur_n = 0;
}

static void csv_load(const char *path, csv_table *t)
{
    memset(t, 0, sizeof *t);
    size_t n;
    char *b = read_all(path, &n);
    struct csv_parser p;
    assert_int_equal(csv_init(&p, CSV_STRICT | CSV_STRICT_FINI), 0);
    assert_int_equal(csv_parse(&p, b, n, cb_field, cb_row, t), n);
    assert_int_equal(csv_fini(&p, cb_field, cb_row, t), 0);
    csv_free(&p);
    free(b);
}

static void csv_drop(csv_table *t)
{
    for (size_t r = 0; r < t->rows; r++) {
        for (size_t c = 0; c < t->nf[r]; c++)
            free(t->cells[r][c]);
        free(t->cells[r]);
    }
    free(t->cells);
    free(t->nf);
}

/* Cell as a number; NAN for an empty cell. Asserts the whole cell parsed. */
static double cell(const csv_table *t, size_t r, size_t c)
{
    assert_true(r < t->rows);
    assert_true(c < t->nf[r]);
    const char *s = t->cells[r][c];
    if (!s[0])
        return NAN;
    char *end;
    double v = strtod(s, &end);
    assert_true(*end == '\0');
    return v;
}

/* ------------------------------------------------------- Bode-like figure */

#define NF 200
typedef struct bode_data {
    double f[NF], mag[NF], ph[NF], mag_fit[NF], ph_fit[NF];
    double f_short[50], coh[50];
} bode_data;

static void make_bode(bode_data *d)
{
    for (int i = 0; i < NF; i++) {
        d->f[i] = 0.5 * pow(60.0, i / (NF - 1.0)); /* 0.5 .. 30 Hz */
        double r = d->f[i] / 8.0, z = 0.15;
        double re = 1 - r * r, im = 2 * z * r;
        d->mag[i] = 1.0 / sqrt(re * re + im * im);
        d->ph[i] = -atan2(im, re) * 180.0 / M_PI;
        d->mag_fit[i] = d->mag[i] * (1.0 + 0.05 * sin(d->f[i]));
        d->ph_fit[i] = d->ph[i] + 3.0;
    }
    for (int i = 0; i < 50; i++) {
        d->f_short[i] = 1.0 + 0.5 * i;
        d->coh[i] = 0.9 + 0.09 * cos(i / 5.0);
    }
}

/* Two-panel Bode figure: log-log magnitude with removed bands, phase with
 * ±90° lines, shared x. Returns NULL on any failure (for the allocation
 * test, which needs every step to be checked). */
static mrs_plot *build_bode(const bode_data *d, const char *mag_label, mrs_error *e)
{
    mrs_plot *p = mrs_plot_create("H_r: measured vs fitted", e);
    if (!p)
        return NULL;
    size_t a, b;
    if (mrs_plot_add_panel(p, &a, e) || mrs_plot_add_panel(p, &b, e) ||
        mrs_plot_set_labels(p, a, "f (Hz)", "|H_r| (m/s^2/N)", e) ||
        mrs_plot_set_labels(p, b, "f (Hz)", "phase (°)", e) ||
        mrs_plot_set_log(p, a, true, true, e) || mrs_plot_set_log(p, b, true, false, e) ||
        mrs_plot_set_yrange(p, b, -200, 20, e) ||
        mrs_plot_add_series(p, a, d->f, d->mag, NF, mag_label, MRS_PLOT_LINES, e) ||
        mrs_plot_add_series(p, a, d->f, d->mag_fit, NF, "fitted", MRS_PLOT_DASHED, e) ||
        mrs_plot_add_series(p, b, d->f, d->ph, NF, "measured", MRS_PLOT_POINTS, e) ||
        mrs_plot_add_series(p, b, d->f, d->ph_fit, NF, "fitted", MRS_PLOT_DASHED, e) ||
        mrs_plot_add_series(p, b, d->f_short, d->coh, 50, NULL, MRS_PLOT_LINES, e) ||
        mrs_plot_add_band(p, a, 4.8, 5.2, e) || mrs_plot_add_band(p, a, 9.8, 10.2, e) ||
        mrs_plot_add_band(p, b, 4.8, 5.2, e) || mrs_plot_set_band_label(p, a, "removed bands", e) ||
        mrs_plot_add_hline(p, b, -90, e) || mrs_plot_add_hline(p, b, 90, e) ||
        mrs_plot_add_vline(p, a, 8.0, e)) {
        mrs_plot_destroy(p);
        return NULL;
    }
    mrs_plot_set_shared_x(p, true);
    return p;
}

/* ------------------------------------------------------------------ tests */

static void test_bode_four_files(void **state)
{
    (void)state;
    char *dir = make_dir();
    static bode_data d;
    make_bode(&d);
    mrs_error e;
    mrs_plot *p = build_bode(&d, "measured", &e);
    assert_non_null(p);
    mrs_status st = mrs_plot_write(p, dir, "bode", &e);
    if (st != MRS_OK)
        fail_msg("write: %s", e.msg);
    size_t nf, np;
    mrs_plot_skipped(p, &nf, &np);
    assert_int_equal(nf, 0);
    assert_int_equal(np, 0);
    mrs_plot_destroy(p);

    assert_true(file_exists(dir, "bode.csv"));
    assert_true(file_exists(dir, "bode.gp"));
    assert_true(file_exists(dir, "bode.png"));
    assert_true(file_exists(dir, "bode.svg"));
    assert_int_equal(count_names(dir, ".tmp."), 0);

    /* CSV: header names, then every value exactly (17 significant digits),
     * shorter series padded with empty cells. */
    csv_table t;
    csv_load(path_in(dir, "bode.csv"), &t);
    assert_int_equal(t.rows, NF + 1);
    assert_int_equal(t.nf[0], 10);
    assert_string_equal(t.cells[0][0], "p1:measured:x");
    assert_string_equal(t.cells[0][3], "p1:fitted:y");
    assert_string_equal(t.cells[0][8], "p2:series3:x");
    for (size_t r = 0; r < NF; r++) {
        assert_int_equal(t.nf[r + 1], 10);
        assert_true(cell(&t, r + 1, 0) == d.f[r]);
        assert_true(cell(&t, r + 1, 1) == d.mag[r]);
        assert_true(cell(&t, r + 1, 2) == d.f[r]);
        assert_true(cell(&t, r + 1, 3) == d.mag_fit[r]);
        assert_true(cell(&t, r + 1, 5) == d.ph[r]);
        assert_true(cell(&t, r + 1, 7) == d.ph_fit[r]);
        if (r < 50) {
            assert_true(cell(&t, r + 1, 8) == d.f_short[r]);
            assert_true(cell(&t, r + 1, 9) == d.coh[r]);
        } else {
            assert_true(isnan(cell(&t, r + 1, 8)) && isnan(cell(&t, r + 1, 9)));
        }
    }
    csv_drop(&t);

    /* Images. */
    unsigned w, h;
    png_size(path_in(dir, "bode.png"), &w, &h);
    assert_int_equal(w, 1000);
    assert_int_equal(h, 2 * 340 + 60);
    assert_true(svg_is_xml(path_in(dir, "bode.svg")));
    char *svg = read_all(path_in(dir, "bode.svg"), NULL);
    assert_non_null(strstr(svg, "<svg"));
    assert_non_null(strstr(svg, "removed bands"));
    free(svg);

    /* The script is self-contained: re-run by hand, same image size. */
    assert_int_equal(unlink(path_in(dir, "bode.png")), 0);
    assert_int_equal(unlink(path_in(dir, "bode.svg")), 0);
    char *argv[] = {(char *)"gnuplot", (char *)"bode.gp", NULL};
    assert_int_equal(run(argv, dir), 0);
    unsigned w2, h2;
    png_size(path_in(dir, "bode.png"), &w2, &h2);
    assert_int_equal(w2, w);
    assert_int_equal(h2, h);
    assert_true(svg_is_xml(path_in(dir, "bode.svg")));

    /* Writing again replaces the files in place. */
    p = build_bode(&d, "measured", &e);
    mrs_plot_set_render(p, false);
    assert_int_equal(mrs_plot_write(p, dir, "bode", &e), MRS_OK);
    mrs_plot_destroy(p);
    assert_int_equal(count_names(dir, ".tmp."), 0);
    remove_dir(dir);
}

static void test_hostile_labels(void **state)
{
    (void)state;
    char *dir = make_dir();
    /* Quotes of both kinds, backslashes, a backquote command (gnuplot would
     * run it inside a double-quoted string), a macro, enhanced-text markup,
     * a newline, a comma and UTF-8. */
    const char *label = "He said \"hi\" it's \\n a\\b `touch pwned` @x _s^p {b} ~&, Ω\nend";
    double x[3] = {1, 2, 3}, y[3] = {1, 4, 9};
    mrs_error e;
    mrs_plot *p = mrs_plot_create("title 'q' \"dq\" \\ `touch pwned2`", &e);
    size_t a;
    assert_int_equal(mrs_plot_add_panel(p, &a, &e), MRS_OK);
    assert_int_equal(mrs_plot_set_labels(p, a, label, "y \\\"", &e), MRS_OK);
    assert_int_equal(mrs_plot_add_series(p, a, x, y, 3, label, 0, &e), MRS_OK);
    mrs_status st = mrs_plot_write(p, dir, "it's a \"name\"", &e);
    if (st != MRS_OK)
        fail_msg("write: %s", e.msg);
    mrs_plot_destroy(p);
    assert_false(file_exists(dir, "pwned"));
    assert_false(file_exists(dir, "pwned2"));
    assert_true(file_exists(dir, "it's a \"name\".png"));
    assert_true(svg_is_xml(path_in(dir, "it's a \"name\".svg")));

    /* The CSV header keeps the label (newline -> space), quotes doubled. */
    csv_table t;
    csv_load(path_in(dir, "it's a \"name\".csv"), &t);
    assert_string_equal(t.cells[0][0],
                        "p1:He said \"hi\" it's \\n a\\b `touch pwned` @x _s^p {b} ~&, Ω end:x");
    assert_true(cell(&t, 3, 1) == 9.0);
    csv_drop(&t);

    /* The rendered text is literal: no escape processed, no markup applied. */
    char *svg = read_all(path_in(dir, "it's a \"name\".svg"), NULL);
    assert_non_null(strstr(svg, "\\n a\\b `touch pwned` @x _s^p {b} ~&amp;, Ω end"));
    assert_non_null(strstr(svg, "\\ `touch pwned2`"));
    free(svg);
    remove_dir(dir);
}

static mrs_plot *small_plot(void)
{
    static const double x[4] = {1, 2, 3, 4}, y[4] = {2, 1, 2, 1};
    mrs_error e;
    mrs_plot *p = mrs_plot_create("small", &e);
    assert_non_null(p);
    assert_int_equal(mrs_plot_add_panel(p, NULL, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_series(p, 0, x, y, 4, "s", 0, &e), MRS_OK);
    return p;
}

static void test_gnuplot_missing_or_failing(void **state)
{
    (void)state;
    char *dir = make_dir();
    char *empty = make_dir();
    const char *old = getenv("PATH");
    char *saved = strdup(old ? old : "/usr/bin:/bin");

    mrs_plot *p = small_plot();
    mrs_error e;
    assert_int_equal(setenv("PATH", empty, 1), 0);
    mrs_status st = mrs_plot_write(p, dir, "fig", &e);
    assert_int_equal(setenv("PATH", saved, 1), 0);
    assert_int_equal(st, MRS_EIO);
    assert_int_equal(e.code, MRS_EIO);
    assert_non_null(strstr(e.msg, "gnuplot"));
    assert_non_null(strstr(e.msg, "not found"));
    assert_non_null(strstr(e.msg, "fig.gp"));
    assert_true(file_exists(dir, "fig.csv"));
    assert_true(file_exists(dir, "fig.gp"));
    assert_false(file_exists(dir, "fig.png"));
    assert_false(file_exists(dir, "fig.svg"));
    assert_int_equal(count_names(dir, ".tmp."), 0);

    /* A gnuplot that fails: its first error line is in the message, and an
     * existing PNG is left as it was. */
    FILE *f = fopen(path_in(empty, "fakeplot"), "w");
    assert_non_null(f);
    fputs("#!/bin/sh\necho 'some warning'\n"
          "echo '\"fig.gp\" line 7: undefined variable: boom' >&2\nexit 1\n",
          f);
    fclose(f);
    assert_int_equal(chmod(path_in(empty, "fakeplot"), 0755), 0);
    f = fopen(path_in(dir, "fig.png"), "w");
    fputs("old", f);
    fclose(f);
    assert_int_equal(mrs_plot_set_gnuplot(p, path_in(empty, "fakeplot"), &e), MRS_OK);
    st = mrs_plot_write(p, dir, "fig", &e);
    assert_int_equal(st, MRS_EIO);
    assert_non_null(strstr(e.msg, "line 7: undefined variable: boom"));
    assert_non_null(strstr(e.msg, "exit status 1"));
    char *png = read_all(path_in(dir, "fig.png"), NULL);
    assert_string_equal(png, "old");
    free(png);
    assert_false(file_exists(dir, "fig.svg"));
    assert_int_equal(count_names(dir, ".tmp."), 0);

    /* A program that exits 0 without writing anything is not a success. */
    assert_int_equal(mrs_plot_set_gnuplot(p, "true", &e), MRS_OK);
    assert_int_equal(mrs_plot_write(p, dir, "fig", &e), MRS_EIO);
    assert_non_null(strstr(e.msg, "empty"));
    assert_int_equal(count_names(dir, ".tmp."), 0);

    /* Rendering off: only data and script, gnuplot never run. */
    assert_int_equal(mrs_plot_set_gnuplot(p, path_in(empty, "missing"), &e), MRS_OK);
    mrs_plot_set_render(p, false);
    assert_int_equal(mrs_plot_write(p, dir, "data_only", &e), MRS_OK);
    assert_true(file_exists(dir, "data_only.csv") && file_exists(dir, "data_only.gp"));
    assert_false(file_exists(dir, "data_only.png") || file_exists(dir, "data_only.svg"));

    mrs_plot_destroy(p);
    free(saved);
    remove_dir(empty);
    remove_dir(dir);
}

static void test_unwritable_dir(void **state)
{
    (void)state;
    char *dir = make_dir();
    mrs_plot *p = small_plot();
    mrs_error e;

    /* Missing folder. */
    const char *missing = path_in(dir, "no_such_dir");
    char missing_copy[4096];
    snprintf(missing_copy, sizeof missing_copy, "%s", missing);
    assert_int_equal(mrs_plot_write(p, missing_copy, "fig", &e), MRS_EIO);
    assert_non_null(strstr(e.msg, missing_copy));
    assert_non_null(strstr(e.msg, "fig.csv"));
    assert_non_null(strstr(e.msg, strerror(ENOENT)));

    /* A regular file where the folder should be (unwritable even for root). */
    FILE *f = fopen(path_in(dir, "plain"), "w");
    fclose(f);
    char plain[4096];
    snprintf(plain, sizeof plain, "%s", path_in(dir, "plain"));
    assert_int_equal(mrs_plot_write(p, plain, "fig", &e), MRS_EIO);
    assert_non_null(strstr(e.msg, strerror(ENOTDIR)));

    /* A read-only folder (permissions do not bind root, so only then). */
    char ro[4096];
    snprintf(ro, sizeof ro, "%s", path_in(dir, "ro"));
    assert_int_equal(mkdir(ro, 0555), 0);
    if (geteuid() != 0) {
        assert_int_equal(mrs_plot_write(p, ro, "fig", &e), MRS_EIO);
        assert_non_null(strstr(e.msg, strerror(EACCES)));
        assert_non_null(strstr(e.msg, ro));
    }
    assert_int_equal(count_names(ro, "fig"), 0);
    assert_int_equal(count_names(dir, ".tmp."), 0);
    mrs_plot_destroy(p);
    remove_dir(dir);
}

static void test_nan_and_log_skipped(void **state)
{
    (void)state;
    char *dir = make_dir();
    double x[10], y[10], bad[3] = {NAN, INFINITY, NAN};
    for (int i = 0; i < 10; i++) {
        x[i] = i + 1.0;
        y[i] = (i + 1.0) * (i + 1.0);
    }
    x[2] = NAN;       /* non-finite */
    y[4] = -INFINITY; /* non-finite */
    y[6] = -3.0;      /* non-positive on log y */
    y[7] = 0.0;       /* non-positive on log y */
    mrs_error e;
    mrs_plot *p = mrs_plot_create(NULL, &e);
    size_t a, b, c;
    assert_int_equal(mrs_plot_add_panel(p, &a, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_panel(p, &b, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_panel(p, &c, &e), MRS_OK);
    assert_int_equal(mrs_plot_set_log(p, a, false, true, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_series(p, a, x, y, 10, "data", 0, &e), MRS_OK);
    /* Reference lines: gnuplot does not clip arrows, so one outside the x
     * range (data 1..10) must not be in the script at all. */
    assert_int_equal(mrs_plot_add_vline(p, a, 5.5, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_vline(p, a, 99.0, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_hline(p, a, -4.0, &e), MRS_OK); /* <= 0 on log y */
    /* A series with no drawable point at all, and a panel without series. */
    assert_int_equal(mrs_plot_add_series(p, b, bad, bad, 3, "all bad", 0, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_hline(p, b, 0.5, &e), MRS_OK);
    assert_int_equal(mrs_plot_set_log(p, c, true, true, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_band(p, c, -1.0, 5.0, &e), MRS_OK);
    mrs_status st = mrs_plot_write(p, dir, "nan", &e);
    if (st != MRS_OK)
        fail_msg("write: %s", e.msg);
    size_t nf, np;
    mrs_plot_skipped(p, &nf, &np);
    assert_int_equal(nf, 2 + 3);
    assert_int_equal(np, 2);
    mrs_plot_destroy(p);
    assert_true(file_exists(dir, "nan.png") && file_exists(dir, "nan.svg"));

    csv_table t;
    csv_load(path_in(dir, "nan.csv"), &t);
    assert_int_equal(t.rows, 11);
    for (size_t r = 0; r < 10; r++) {
        int skipped = r == 2 || r == 4 || r == 6 || r == 7;
        if (skipped) {
            assert_true(isnan(cell(&t, r + 1, 0)) && isnan(cell(&t, r + 1, 1)));
        } else {
            assert_true(cell(&t, r + 1, 0) == x[r]);
            assert_true(cell(&t, r + 1, 1) == y[r]);
        }
        if (r < 3)
            assert_true(isnan(cell(&t, r + 1, 2)) && isnan(cell(&t, r + 1, 3)));
    }
    csv_drop(&t);
    char *gp = read_all(path_in(dir, "nan.gp"), NULL);
    assert_non_null(strstr(gp, "set arrow from first 5.5, graph 0"));
    assert_null(strstr(gp, "first 99"));
    assert_null(strstr(gp, "(-4)"));
    assert_non_null(strstr(gp, "(0.5) with lines"));
    free(gp);
    char *csv = read_all(path_in(dir, "nan.csv"), NULL);
    assert_null(strstr(csv, "nan"));
    assert_null(strstr(csv, "inf"));
    free(csv);
    remove_dir(dir);
}

/* Four separate panels on the smallest image, a points-only force–velocity
 * loop and a time series: renders, at the requested size. */
static void test_small_four_panels(void **state)
{
    (void)state;
    char *dir = make_dir();
    double t[100], v[100], F[100];
    for (int i = 0; i < 100; i++) {
        t[i] = i * 0.01;
        v[i] = cos(2 * M_PI * t[i]);
        F[i] = 800 * tanh(3 * v[i]) + 100 * sin(2 * M_PI * t[i]);
    }
    mrs_error e;
    mrs_plot *p = mrs_plot_create("F-v", &e);
    for (size_t k = 0; k < 4; k++) {
        assert_int_equal(mrs_plot_add_panel(p, NULL, &e), MRS_OK);
        if (k % 2)
            assert_int_equal(mrs_plot_add_series(p, k, v, F, 100, "loop", MRS_PLOT_POINTS, &e),
                             MRS_OK);
        else
            assert_int_equal(mrs_plot_add_series(p, k, t, F, 100, "F_sa", 0, &e), MRS_OK);
    }
    assert_int_equal(mrs_plot_set_xrange(p, 3, -2, NAN, &e), MRS_OK);
    assert_int_equal(mrs_plot_set_size(p, 200, 200, &e), MRS_OK);
    mrs_status st = mrs_plot_write(p, dir, "fv", &e);
    if (st != MRS_OK)
        fail_msg("write: %s", e.msg);
    mrs_plot_destroy(p);
    unsigned w, h;
    png_size(path_in(dir, "fv.png"), &w, &h);
    assert_int_equal(w, 200);
    assert_int_equal(h, 200);
    assert_true(svg_is_xml(path_in(dir, "fv.svg")));
    remove_dir(dir);
}

static void test_invalid_arguments(void **state)
{
    (void)state;
    mrs_error e;
    double x[2] = {1, 2};
    mrs_plot_destroy(NULL);
    mrs_plot *p = mrs_plot_create(NULL, &e);
    assert_non_null(p);
    assert_int_equal(mrs_plot_write(p, "/tmp", "x", &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "no panels"));
    for (int i = 0; i < MRS_PLOT_MAX_PANELS; i++)
        assert_int_equal(mrs_plot_add_panel(p, NULL, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_panel(p, NULL, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_set_labels(p, 4, "a", "b", &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "panel 4"));
    assert_int_equal(mrs_plot_set_xrange(p, 0, 2, 1, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_set_xrange(p, 0, 1, INFINITY, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_set_yrange(p, 0, NAN, 3, &e), MRS_OK);
    assert_int_equal(mrs_plot_add_series(p, 0, x, NULL, 2, "a", 0, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_add_series(p, 0, x, x, 0, "a", 0, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_add_series(p, 0, x, x, 2, "a", 0x80, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_add_band(p, 0, 3, 2, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_add_band(p, 0, NAN, 2, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_add_hline(p, 0, INFINITY, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_add_vline(p, 0, NAN, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_set_size(p, 100, 0, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_set_size(p, 0, 9000, &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_set_gnuplot(p, "", &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_write(p, "/tmp", "a/b", &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_write(p, "/tmp", "a\nb", &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_write(p, "/tmp", "..", &e), MRS_EINVAL);
    assert_int_equal(mrs_plot_write(p, "", "x", &e), MRS_EINVAL);
    /* A log axis with a non-positive range end is caught at write time. */
    assert_int_equal(mrs_plot_set_yrange(p, 1, -1, 3, &e), MRS_OK);
    assert_int_equal(mrs_plot_set_log(p, 1, false, true, &e), MRS_OK);
    assert_int_equal(mrs_plot_write(p, "/tmp", "x", &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "panel 1: log y"));
    mrs_plot_reset(p);
    assert_int_equal(mrs_plot_add_series(p, 0, x, x, 2, "a", 0, &e), MRS_EINVAL);
    mrs_plot_destroy(p);
    /* NULL error records are fine. */
    assert_int_equal(mrs_plot_add_panel(NULL, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_plot_write(NULL, "/tmp", "x", NULL), MRS_EINVAL);
    size_t nf = 7;
    mrs_plot_skipped(NULL, &nf, NULL);
    assert_int_equal(nf, 0);
}


/* ------------------------------------------ drawing a folder in parallel */

/* Files @p name of @p a and @p b have the same bytes. */
static int same_file(const char *a, const char *b, const char *name)
{
    size_t na, nb;
    char *x = read_all(path_in(a, name), &na);
    char *y = read_all(path_in(b, name), &nb);
    int same = na == nb && memcmp(x, y, na) == 0;
    free(x);
    free(y);
    return same;
}

/* Entries of @p dir and its subfolders whose name contains @p needle. */
static int count_tree(const char *dir, const char *needle)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        n += strstr(e->d_name, needle) != NULL;
        char sub[4096];
        snprintf(sub, sizeof sub, "%s/%s", dir, e->d_name);
        struct stat sb;
        if (lstat(sub, &sb) == 0 && S_ISDIR(sb.st_mode))
            n += count_tree(sub, needle);
    }
    closedir(d);
    return n;
}

static void write_script_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    assert_int_equal(chmod(path, 0755), 0);
}

/* Three figures: a and b in @p dir, c in @p dir/sub; rendered or not. */
static void three_figures(const char *dir, bool render)
{
    static bode_data d;
    make_bode(&d);
    mrs_error e;
    char sub[4096];
    snprintf(sub, sizeof sub, "%s/sub", dir);
    assert_true(mkdir(sub, 0777) == 0 || errno == EEXIST);
    const char *where[3] = {dir, dir, sub}, *names[3] = {"a", "b", "c"};
    for (int k = 0; k < 3; k++) {
        mrs_plot *p = build_bode(&d, names[k], &e);
        assert_non_null(p);
        mrs_plot_set_render(p, render);
        if (mrs_plot_write(p, where[k], names[k], &e) != MRS_OK)
            fail_msg("write %s: %s", names[k], e.msg);
        mrs_plot_destroy(p);
    }
}

static void test_render_dir_same_as_write(void **state)
{
    (void)state;
    char *one = make_dir(), *later = make_dir();
    three_figures(one, true);    /* drawn by mrs_plot_write, one at a time */
    three_figures(later, false); /* data and scripts only, drawn below */
    /* A script mrsusp did not write is not run. */
    FILE *f = fopen(path_in(later, "foreign.gp"), "w");
    assert_non_null(f);
    fputs("set terminal png\nset output 'foreign.png'\nplot x\n", f);
    fclose(f);

    mrs_plot_render_options o;
    mrs_plot_render_options_default(&o);
    assert_int_equal(o.jobs, 0);
    assert_null(o.gnuplot);
    o.jobs = 3;
    mrs_plot_render_report rep;
    mrs_error e;
    mrs_status st = mrs_plot_render_dir(later, &o, &rep, &e);
    if (st != MRS_OK)
        fail_msg("render: %s", e.msg);
    assert_int_equal(rep.scripts, 3);
    assert_int_equal(rep.rendered, 3);
    assert_int_equal(rep.failed, 0);
    assert_false(file_exists(later, "foreign.png"));
    assert_int_equal(count_tree(later, ".tmp"), 0);

    /* Data and scripts are the same bytes on both paths, and the images of
     * both are drawn by the same command on the same script. */
    static const char *const names[] = {"a.csv", "a.gp", "b.csv", "b.gp", "sub/c.csv",
                                        "sub/c.gp", "a.svg", "b.svg", "sub/c.svg"};
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++)
        if (!same_file(one, later, names[k]))
            fail_msg("%s differs between mrs_plot_write and mrs_plot_render_dir", names[k]);
    unsigned w1, h1, w2, h2;
    png_size(path_in(one, "sub/c.png"), &w1, &h1);
    png_size(path_in(later, "sub/c.png"), &w2, &h2);
    assert_int_equal(w1, w2);
    assert_int_equal(h1, h2);
    assert_true(file_exists(later, "a.png") && file_exists(later, "b.png"));

    /* An empty folder: nothing to draw. */
    char *empty = make_dir();
    assert_int_equal(mrs_plot_render_dir(empty, NULL, &rep, &e), MRS_OK);
    assert_int_equal(rep.scripts, 0);
    remove_dir(empty);
    remove_dir(one);
    remove_dir(later);
}

static void test_render_dir_gnuplot_missing_or_failing(void **state)
{
    (void)state;
    char *dir = make_dir(), *bin = make_dir();
    three_figures(dir, false);
    mrs_plot_render_options o;
    mrs_plot_render_options_default(&o);
    mrs_plot_render_report rep;
    mrs_error e;

    /* Missing: every figure fails, the first by name is reported. */
    o.gnuplot = path_in(bin, "missing");
    assert_int_equal(mrs_plot_render_dir(dir, &o, &rep, &e), MRS_EIO);
    assert_int_equal(e.code, MRS_EIO);
    assert_int_equal(rep.scripts, 3);
    assert_int_equal(rep.failed, 3);
    assert_int_equal(rep.rendered, 0);
    assert_true(strncmp(e.msg, "a.gp: ", 6) == 0);
    assert_non_null(strstr(e.msg, "not found"));
    assert_int_equal(count_tree(dir, ".png"), 0);
    assert_int_equal(count_tree(dir, ".tmp"), 0);

    /* One script fails: the others are drawn, the failure is named with its
     * folder and gnuplot's error line. */
    char fake[8192];
    snprintf(fake, sizeof fake,
             "#!/bin/sh\ncase \"$3\" in c.gp) echo '\"c.gp\" line 3: boom' >&2; exit 1;; "
             "esac\nexec gnuplot \"$@\"\n");
    write_script_file(path_in(bin, "fakeplot"), fake);
    o.gnuplot = path_in(bin, "fakeplot");
    o.jobs = 1;
    assert_int_equal(mrs_plot_render_dir(dir, &o, &rep, &e), MRS_EIO);
    assert_int_equal(rep.failed, 1);
    assert_int_equal(rep.rendered, 2);
    assert_non_null(strstr(e.msg, "sub/c.gp: "));
    assert_non_null(strstr(e.msg, "line 3: boom"));
    assert_true(file_exists(dir, "a.png") && file_exists(dir, "b.svg"));
    assert_false(file_exists(dir, "sub/c.png") || file_exists(dir, "sub/c.svg"));
    assert_int_equal(count_tree(dir, ".tmp"), 0);

    /* Bad arguments. */
    assert_int_equal(mrs_plot_render_dir(NULL, NULL, NULL, NULL), MRS_EINVAL);
    assert_int_equal(mrs_plot_render_dir(path_in(dir, "nothere"), NULL, &rep, &e), MRS_EIO);
    assert_non_null(strstr(e.msg, "nothere"));
    remove_dir(bin);
    remove_dir(dir);
}

/* ------------------------------------- fake gnuplots, complete images */

/* Put a fake "gnuplot" first on PATH: @p body is its shell script after the
 * "#!/bin/sh" line. It is run as `gnuplot -e "out_png='..'; out_svg='..'"
 * NAME.gp`, so `eval "$2"` sets out_png and out_svg, $3 is the script, and
 * `real "$@"` runs the real gnuplot. Returns the PATH to restore. */
static char *fake_gnuplot_begin(const char *bin, const char *body)
{
    const char *old = getenv("PATH");
    char *saved = strdup(old ? old : "/usr/bin:/bin");
    size_t n = strlen(body) + strlen(saved) + 200;
    char *text = malloc(n);
    snprintf(text, n, "#!/bin/sh\nreal() { PATH='%s' gnuplot \"$@\"; }\n%s", saved, body);
    write_script_file(path_in(bin, "gnuplot"), text);
    free(text);
    char *path = malloc(strlen(bin) + strlen(saved) + 2);
    sprintf(path, "%s:%s", bin, saved);
    assert_int_equal(setenv("PATH", path, 1), 0);
    free(path);
    return saved;
}

static void fake_gnuplot_end(char *saved)
{
    assert_int_equal(setenv("PATH", saved, 1), 0);
    free(saved);
}

static uint32_t be32(const unsigned char *b)
{
    return (uint32_t)b[0] << 24 | (uint32_t)b[1] << 16 | (uint32_t)b[2] << 8 | b[3];
}

/* A PNG whose chunks (length, type, data, CRC) follow each other from the
 * signature to an IEND chunk that ends exactly at the end of the file. */
static int png_complete(const char *path)
{
    size_t n;
    unsigned char *b = (unsigned char *)read_all(path, &n);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    int ok = n >= 8 && memcmp(b, sig, 8) == 0, iend = 0;
    for (size_t at = 8; ok && !iend;) {
        if (n - at < 12) {
            ok = 0;
            break;
        }
        uint32_t len = be32(b + at);
        iend = memcmp(b + at + 4, "IEND", 4) == 0;
        if (len > n - at - 12)
            ok = 0;
        at += 12 + (size_t)len;
        if (iend && at != n)
            ok = 0;
    }
    free(b);
    return ok && iend;
}

/* Both images of figure @p stem (path without extension) there and complete. */
static int figure_drawn(const char *dir, const char *stem)
{
    char png[4096], svg[4096];
    snprintf(png, sizeof png, "%s/%s.png", dir, stem);
    snprintf(svg, sizeof svg, "%s/%s.svg", dir, stem);
    struct stat sb;
    return stat(png, &sb) == 0 && stat(svg, &sb) == 0 && png_complete(png) && svg_is_xml(svg);
}

/* Neither image of figure @p stem is there. */
static int figure_absent(const char *dir, const char *stem)
{
    char png[4096], svg[4096];
    snprintf(png, sizeof png, "%s/%s.png", dir, stem);
    snprintf(svg, sizeof svg, "%s/%s.svg", dir, stem);
    struct stat sb;
    return stat(png, &sb) != 0 && stat(svg, &sb) != 0;
}

/* Process @p pid no longer runs: gone, or dead and waiting to be reaped by
 * its parent (an orphan's zombie, which init reaps). Waits up to 2 s. */
static int process_gone(int pid)
{
    for (int i = 0; i < 100; i++) {
        if (kill(pid, 0) != 0 && errno == ESRCH)
            return 1;
        char path[64], st[512] = "";
        snprintf(path, sizeof path, "/proc/%d/stat", pid);
        FILE *f = fopen(path, "r");
        if (f) {
            size_t n = fread(st, 1, sizeof st - 1, f);
            st[n] = '\0';
            fclose(f);
            const char *rp = strrchr(st, ')'); /* "pid (comm) S ..." */
            if (rp && rp[1] == ' ' && rp[2] == 'Z')
                return 1;
        }
        usleep(20000);
    }
    return 0;
}

/* Every pid listed in @p file is gone; returns how many there were. */
static int all_gone(const char *file)
{
    FILE *f = fopen(file, "r");
    int n = 0, pid;
    while (f && fscanf(f, "%d", &pid) == 1) {
        n++;
        if (!process_gone(pid))
            fail_msg("process %d (a fake gnuplot or its child) is still running", pid);
    }
    if (f)
        fclose(f);
    return n;
}

/* The test process has no child left, running or zombie. */
static void assert_no_children(void)
{
    errno = 0;
    assert_int_equal(waitpid(-1, NULL, WNOHANG), -1);
    assert_int_equal(errno, ECHILD);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A gnuplot that dies half way through: sub/c.gp writes the start of a PNG
 * and an SVG into its outputs and under the final names, then exits 1 (as a
 * gnuplot that hits a write error does). None of c's images may stay, an
 * image of c from before included; a and b are drawn. */
static void test_render_dir_failure_leaves_no_image(void **state)
{
    (void)state;
    char *dir = make_dir(), *bin = make_dir();
    three_figures(dir, false);
    write_script_file(path_in(dir, "sub/c.svg"), "<svg>an old image</svg>\n");
    char *saved = fake_gnuplot_begin(
        bin, "case \"$3\" in c.gp)\n"
             "  eval \"$2\"\n"
             "  printf '\\211PNG\\r\\n\\032\\n\\0\\0\\0\\rIHDR' > \"$out_png\"\n"
             "  printf '<svg><g>' > \"$out_svg\"\n"
             "  printf 'half' > c.png\n"
             "  echo '\"c.gp\" line 9: write error: No space left on device' >&2\n"
             "  exit 1;;\n"
             "esac\n"
             "real \"$@\"\n");
    mrs_plot_render_options o;
    mrs_plot_render_options_default(&o);
    o.jobs = 2;
    mrs_plot_render_report rep;
    mrs_error e;
    mrs_status st = mrs_plot_render_dir(dir, &o, &rep, &e);
    fake_gnuplot_end(saved);
    assert_int_equal(st, MRS_EIO);
    assert_int_equal(rep.scripts, 3);
    assert_int_equal(rep.failed, 1);
    assert_int_equal(rep.rendered, 2);
    assert_non_null(strstr(e.msg, "sub/c.gp: "));
    assert_non_null(strstr(e.msg, "exit status 1"));
    assert_non_null(strstr(e.msg, "line 9: write error"));
    assert_true(figure_absent(dir, "sub/c"));
    assert_true(figure_drawn(dir, "a"));
    assert_true(figure_drawn(dir, "b"));
    assert_true(file_exists(dir, "sub/c.csv") && file_exists(dir, "sub/c.gp"));
    assert_int_equal(count_tree(dir, ".tmp"), 0);
    remove_dir(bin);
    remove_dir(dir);
}

/* A gnuplot that exits 0 although its image was cut short (a full disk:
 * gnuplot does not report the failed writes). Each of a PNG without its
 * IEND chunk, an SVG without its closing tag and a file that is no PNG at
 * all is caught, and that figure has no image; the others are drawn. */
static void test_render_dir_unfinished_image_exit_0(void **state)
{
    (void)state;
    char *dir = make_dir(), *bin = make_dir();
    three_figures(dir, false);
    static const struct {
        const char *body, *script, *expect;
    } cases[] = {
        {"case \"$3\" in a.gp) eval \"$2\"; real \"$@\" || exit; truncate -s 4096 \"$out_png\";;\n"
         "*) real \"$@\";; esac\n",
         "a.gp: ", "IEND"},
        {"case \"$3\" in b.gp) eval \"$2\"; real \"$@\" || exit; truncate -s 3000 \"$out_svg\";;\n"
         "*) real \"$@\";; esac\n",
         "b.gp: ", "</svg>"},
        {"case \"$3\" in c.gp) eval \"$2\"; real \"$@\" || exit; echo 'not an image' > \"$out_png\";;\n"
         "*) real \"$@\";; esac\n",
         "sub/c.gp: ", "no PNG image"},
    };
    static const char *const stems[3] = {"a", "b", "sub/c"};
    for (int k = 0; k < 3; k++) {
        char *saved = fake_gnuplot_begin(bin, cases[k].body);
        mrs_plot_render_options o;
        mrs_plot_render_options_default(&o);
        mrs_plot_render_report rep;
        mrs_error e;
        mrs_status st = mrs_plot_render_dir(dir, &o, &rep, &e);
        fake_gnuplot_end(saved);
        if (st != MRS_EIO || rep.failed != 1 || rep.rendered != 2)
            fail_msg("case %d: status %d, %zu failed, %zu drawn: %s", k, st, rep.failed,
                     rep.rendered, e.msg);
        if (strncmp(e.msg, cases[k].script, strlen(cases[k].script)) != 0 ||
            !strstr(e.msg, cases[k].expect) || !strstr(e.msg, "unfinished") != (k == 2))
            fail_msg("case %d: message '%s'", k, e.msg);
        for (int j = 0; j < 3; j++)
            if (j == k ? !figure_absent(dir, stems[j]) : !figure_drawn(dir, stems[j]))
                fail_msg("case %d: figure %s %s", k, stems[j],
                         j == k ? "has an image" : "is not drawn");
        assert_int_equal(count_tree(dir, ".tmp"), 0);
    }
    remove_dir(bin);
    remove_dir(dir);
}

/* mrs_plot_write() moves a figure's images only together and only complete:
 * an earlier image stays as it was when the new PNG is cut short, or when
 * the PNG is fine but the SVG is empty. */
static void test_write_unfinished_image_keeps_old(void **state)
{
    (void)state;
    char *dir = make_dir(), *bin = make_dir();
    mrs_plot *p = small_plot();
    mrs_error e;
    write_script_file(path_in(dir, "fig.png"), "old");
    static const char *const bodies[2] = {
        "eval \"$2\"; real \"$@\" || exit; truncate -s 100 \"$out_png\"\n",
        "eval \"$2\"; real \"$@\" || exit; : > \"$out_svg\"\n",
    };
    static const char *const expect[2] = {"IEND", "empty"};
    for (int k = 0; k < 2; k++) {
        char *saved = fake_gnuplot_begin(bin, bodies[k]);
        mrs_status st = mrs_plot_write(p, dir, "fig", &e);
        fake_gnuplot_end(saved);
        assert_int_equal(st, MRS_EIO);
        if (!strstr(e.msg, expect[k]))
            fail_msg("case %d: message '%s'", k, e.msg);
        char *png = read_all(path_in(dir, "fig.png"), NULL);
        assert_string_equal(png, "old");
        free(png);
        assert_false(file_exists(dir, "fig.svg"));
        assert_int_equal(count_names(dir, ".tmp."), 0);
    }
    /* The real gnuplot draws it. */
    assert_int_equal(mrs_plot_write(p, dir, "fig", &e), MRS_OK);
    assert_true(figure_drawn(dir, "fig"));
    mrs_plot_destroy(p);
    remove_dir(bin);
    remove_dir(dir);
}

/* A gnuplot that never returns (here a wrapper waiting for a child of its
 * own, after writing the start of an image) is killed at the time limit with
 * its child, reaped, and its figure has no image; the others are drawn. */
static void test_render_dir_timeout(void **state)
{
    (void)state;
    char *dir = make_dir(), *bin = make_dir();
    three_figures(dir, false);
    char body[8192];
    snprintf(body, sizeof body,
             "case \"$3\" in c.gp)\n"
             "  eval \"$2\"; printf '\\211PNG' > \"$out_png\"; printf 'x' > c.png\n"
             "  echo $$ >> '%s/pids'; sleep 30 & echo $! >> '%s/pids'; wait; exit 0;;\n"
             "esac\n"
             "real \"$@\"\n",
             bin, bin);
    mrs_plot_render_options o;
    mrs_plot_render_options_default(&o);
    assert_int_equal(o.timeout_s, MRS_PLOT_RENDER_TIMEOUT_DEFAULT);
    assert_int_equal(MRS_PLOT_RENDER_TIMEOUT_DEFAULT, 60);
    o.timeout_s = 1;
    o.jobs = 3;
    mrs_plot_render_report rep;
    mrs_error e;
    char *saved = fake_gnuplot_begin(bin, body);
    double t0 = now_s();
    mrs_status st = mrs_plot_render_dir(dir, &o, &rep, &e);
    double took = now_s() - t0;
    fake_gnuplot_end(saved);
    print_message("a 1 s time limit returned after %.2f s: %s\n", took, e.msg);
    assert_int_equal(st, MRS_EIO);
    assert_true(took >= 0.9 && took < 8.0);
    assert_int_equal(rep.failed, 1);
    assert_int_equal(rep.rendered, 2);
    assert_true(strncmp(e.msg, "sub/c.gp: ", 10) == 0);
    assert_non_null(strstr(e.msg, "timed out after 1 s"));
    assert_true(figure_absent(dir, "sub/c"));
    assert_true(figure_drawn(dir, "a") && figure_drawn(dir, "b"));
    assert_int_equal(count_tree(dir, ".tmp"), 0);
    assert_int_equal(all_gone(path_in(bin, "pids")), 2);
    assert_no_children();

    /* The limit is checked: 0 (none) .. one day. */
    o.timeout_s = MRS_PLOT_RENDER_TIMEOUT_MAX + 1;
    assert_int_equal(mrs_plot_render_dir(dir, &o, &rep, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "time limit"));
    assert_non_null(strstr(e.msg, "86401"));
    o.timeout_s = 0; /* none: real figures are drawn as before */
    assert_int_equal(mrs_plot_render_dir(dir, &o, &rep, &e), MRS_OK);
    assert_int_equal(rep.rendered, 3);
    remove_dir(bin);
    remove_dir(dir);
}

/* Stop after a few polls, once the fake gnuplots have started. */
static int stop_soon(void *user)
{
    int *calls = user;
    return ++*calls > 10;
}

static void test_render_dir_cancel_kills_gnuplot(void **state)
{
    (void)state;
    char *dir = make_dir(), *bin = make_dir();
    three_figures(dir, false);
    char fake[8192];
    /* A wrapper that starts a child of its own: the whole process group must go. */
    snprintf(fake, sizeof fake,
             "#!/bin/sh\necho $$ >> '%s/pids'\nsleep 60 &\necho $! >> '%s/pids'\nwait\n", bin,
             bin);
    write_script_file(path_in(bin, "slowplot"), fake);
    mrs_plot_render_options o;
    mrs_plot_render_options_default(&o);
    o.gnuplot = path_in(bin, "slowplot");
    o.jobs = 2;
    int calls = 0;
    o.cancel = stop_soon;
    o.cancel_user = &calls;
    mrs_plot_render_report rep;
    mrs_error e;
    assert_int_equal(mrs_plot_render_dir(dir, &o, &rep, &e), MRS_EINTERRUPTED);
    assert_int_equal(rep.rendered, 0);
    assert_int_equal(count_tree(dir, ".png"), 0);
    assert_int_equal(count_tree(dir, ".tmp"), 0);
    /* Every gnuplot started, and what it started, is gone (killed and
     * reaped, not left running), and no child of ours is left. */
    int n = all_gone(path_in(bin, "pids"));
    assert_true(n >= 2);
    assert_no_children();
    print_message("cancelled with %d fake gnuplot process(es) started\n", n);
    remove_dir(bin);
    remove_dir(dir);
}

/* ------------------------------------------------- allocation failures */

static void test_allocation_failure_every_n(void **state)
{
    (void)state;
    char *dir = make_dir();
    static bode_data d;
    make_bode(&d);
    int succeeded_at = -1;
    for (int n = 0; n < 500; n++) {
        fail_alloc_begin(n, FAIL_FROM);
        mrs_error e;
        mrs_error_clear(&e);
        mrs_plot *p = build_bode(&d, "measured", &e);
        mrs_status st = p ? mrs_plot_write(p, dir, "alloc", &e) : e.code;
        mrs_plot_destroy(p);
        fail_alloc_end();
        if (st == MRS_OK) {
            succeeded_at = n;
            break;
        }
        /* Only allocation failures, reported as such, and nothing left. */
        if (st != MRS_ENOMEM)
            fail_msg("n=%d: %s", n, e.msg);
        assert_int_equal(count_names(dir, ".tmp."), 0);
        assert_int_equal(count_names(dir, "alloc.png"), 0);
    }
    print_message("allocation failure test: first success at n = %d\n", succeeded_at);
    assert_true(succeeded_at > 20); /* every allocation of create/add/write was exercised */
    assert_true(file_exists(dir, "alloc.png") && file_exists(dir, "alloc.svg"));
    remove_dir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bode_four_files),
        cmocka_unit_test(test_hostile_labels),
        cmocka_unit_test(test_gnuplot_missing_or_failing),
        cmocka_unit_test(test_unwritable_dir),
        cmocka_unit_test(test_nan_and_log_skipped),
        cmocka_unit_test(test_small_four_panels),
        cmocka_unit_test(test_invalid_arguments),
        cmocka_unit_test(test_allocation_failure_every_n),
        cmocka_unit_test(test_render_dir_same_as_write),
        cmocka_unit_test(test_render_dir_gnuplot_missing_or_failing),
        cmocka_unit_test(test_render_dir_cancel_kills_gnuplot),
        cmocka_unit_test(test_render_dir_failure_leaves_no_image),
        cmocka_unit_test(test_render_dir_unfinished_image_exit_0),
        cmocka_unit_test(test_write_unfinished_image_keeps_old),
        cmocka_unit_test(test_render_dir_timeout),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
