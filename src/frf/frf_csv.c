/* frf.csv (frf.h): the writer, and the reader built on io's CSV reader in
 * table mode (a table reads as a recording whose channels are its columns). */
#include "mrsusp/frf.h"
#include "mrsusp/core.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "frf_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

/* Column name of quantity @p q (absH, argH, reH, imH) of output o, input b. */
static void column_name(const mrs_frf *t, const char *q, size_t o, size_t b, char *buf,
                        size_t size)
{
    if (t->p == 1)
        snprintf(buf, size, "%s_%s%s", q, t->input_names[b], strcmp(q, "argH") ? "" : "_deg");
    else
        snprintf(buf, size, "%s_%s_to_%s%s", q, t->input_names[b], t->output_names[o],
                 strcmp(q, "argH") ? "" : "_deg");
}

static void coherence_name(const mrs_frf *t, size_t o, char *buf, size_t size)
{
    if (t->p == 1)
        snprintf(buf, size, "coherence");
    else
        snprintf(buf, size, "coherence_%s", t->output_names[o]);
}

/* ---- writer ------------------------------------------------------------------ */

/* `key = a, b, c` of @p n strings (unknown units: ?). */
static void put_list(FILE *f, const char *key, char *const *items, size_t n, int unit)
{
    fprintf(f, "# %s = ", key);
    for (size_t i = 0; i < n; i++)
        fprintf(f, "%s%s", i ? ", " : "", unit && !items[i][0] ? "?" : items[i]);
    fputc('\n', f);
}

/* The unit of H of output o to input b, "(?)" parts where unknown. */
static void h_unit(const mrs_frf *t, size_t o, size_t b, char *buf, size_t size)
{
    const char *y = t->output_units[o], *x = t->input_units[b];
    snprintf(buf, size, "%s per %s", y[0] ? y : "(output unit)", x[0] ? x : "(input unit)");
}

/* The lines the writer makes from the table: names, units, and what the
 * columns mean (the reader takes the names and units back). */
static void put_channels(FILE *f, const mrs_frf *t)
{
    put_list(f, "inputs", t->input_names, t->m, 0);
    if (t->p == 1)
        fprintf(f, "# output = %s\n", t->output_names[0]);
    else
        put_list(f, "outputs", t->output_names, t->p, 0);
    put_list(f, "input_units", t->input_units, t->m, 1);
    put_list(f, "output_units", t->output_units, t->p, 1);
    char u0[160], u[160];
    h_unit(t, 0, 0, u0, sizeof u0);
    int same = 1;
    for (size_t o = 0; o < t->p; o++)
        for (size_t b = 0; b < t->m; b++) {
            h_unit(t, o, b, u, sizeof u);
            same &= strcmp(u, u0) == 0;
        }
    fprintf(f, "# units = f_Hz in Hz; absH_*%s in %s; %sdegrees; coherence, valid, removed and "
               "cond_S dimensionless\n",
            t->has_phase ? ", reH_*, imH_*" : "", same ? u0 : "output unit per input unit",
            t->has_phase ? "argH_*_deg in " : "no phase; ");
    fputs("# valid 0: input spectral matrix singular or ill-conditioned (H and coherence 0 "
          "there); removed 1: inside a removed harmonic band (no path estimate); cond_S empty: "
          "singular\n",
          f);
}

static void put_header(FILE *f, const mrs_frf *t)
{
    char name[256];
    fputs("f_Hz", f);
    static const char *const Q[4] = {"absH", "argH", "reH", "imH"};
    for (size_t o = 0; o < t->p; o++)
        for (size_t b = 0; b < t->m; b++)
            for (int q = 0; q < (t->has_phase ? 4 : 1); q++) {
                column_name(t, Q[q], o, b, name, sizeof name);
                fprintf(f, ",%s", name);
            }
    for (size_t o = 0; o < t->p; o++) {
        coherence_name(t, o, name, sizeof name);
        fprintf(f, ",%s", name);
    }
    fputs(",valid,cond_S,removed\n", f);
}

/* A row is built in memory and written with one fwrite: a cell holds at
 * most mrs_io_format_exact's 32 bytes (and its comma), and the formatter may
 * use a few bytes beyond its number (csv_write.c), hence the margin. */
enum { CELL_MAX = 40 };

static size_t row_cap(const mrs_frf *t)
{
    return (1 + t->p * t->m * (t->has_phase ? 4 : 1) + t->p + 3) * CELL_MAX + CELL_MAX;
}

/* A cell: the number exact and short (mrs_io_format_exact: the table has
 * thousands of rows), after a comma unless it starts the row. */
static char *put_num(char *p, double x, int first)
{
    if (!first)
        *p++ = ',';
    return p + mrs_io_format_exact(p, x);
}

/* A number, or an empty cell when it is not finite (unknown, singular). */
static char *put_optional(char *p, double x)
{
    if (isfinite(x))
        return put_num(p, x, 0);
    *p++ = ',';
    return p;
}

/* Row k into line (row_cap bytes); returns its length. */
static size_t put_row(char *line, const mrs_frf *t, size_t k)
{
    char *p = put_num(line, t->f[k], 1);
    for (size_t o = 0; o < t->p; o++)
        for (size_t b = 0; b < t->m; b++) {
            double complex z = t->H[mrs_frf_index(t, o, b, k)];
            if (t->has_phase) {
                p = put_num(p, cabs(z), 0);
                p = put_num(p, carg(z) * MRS_DEG_PER_RAD, 0);
                p = put_num(p, creal(z), 0);
                p = put_num(p, cimag(z), 0);
            } else {
                p = put_num(p, creal(z), 0);
            }
        }
    for (size_t o = 0; o < t->p; o++)
        p = put_optional(p, t->coherence[o * t->nf + k]);
    *p++ = ',';
    *p++ = t->valid[k] ? '1' : '0';
    p = put_optional(p, t->cond[k]);
    *p++ = ',';
    *p++ = t->removed[k] ? '1' : '0';
    *p++ = '\n';
    return (size_t)(p - line);
}

/* Rows k0..k1-1 formatted into one buffer, for the two halves of a large
 * table at once: formatting exact digits is most of the writer's time
 * (identify's frf.csv has 8193 rows of 13 numbers). */
typedef struct rows_job {
    const mrs_frf *t;
    size_t k0, k1;
    char *buf;
    size_t len;
    int bad;
} rows_job;

static void rows_run(void *arg)
{
    rows_job *j = arg;
    const size_t cap = row_cap(j->t);
    j->buf = mrs_malloc((j->k1 - j->k0) * cap + 1);
    j->bad = !j->buf;
    for (size_t k = j->k0; k < j->k1 && j->buf; k++)
        j->len += put_row(j->buf + j->len, j->t, k);
}

static mrs_status put_rows(FILE *f, const mrs_frf *t, mrs_error *err)
{
    rows_job h[2] = {{t, 0, t->nf / 2, NULL, 0, 0}, {t, t->nf / 2, t->nf, NULL, 0, 0}};
    if (t->nf >= 1024)
        mrs_run2(rows_run, &h[0], rows_run, &h[1]);
    else
        h[1].k0 = 0, rows_run(&h[1]); /* small: one buffer */
    mrs_status st = MRS_OK;
    if (h[0].bad || h[1].bad)
        st = mrs_error_set(err, MRS_ENOMEM, "FRF table: out of memory for %zu rows", t->nf);
    else {
        for (int k = 0; k < 2; k++)
            if (h[k].len) /* a small table has one buffer (h[0] unused) */
                fwrite(h[k].buf, 1, h[k].len, f);
    }
    mrs_free(h[0].buf);
    mrs_free(h[1].buf);
    return st;
}

mrs_status mrs_frf_write(const mrs_frf *t, const char *path, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!path)
        return mrs_error_set(err, MRS_EINVAL, "FRF table: NULL path");
    mrs_status st = mrs_frf_validate(t, err);
    if (st)
        return mrs_error_prefix(err, "%s: ", path);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    for (size_t i = 0; i < t->n_meta; i++)
        fprintf(f, "# %s = %s\n", t->meta_keys[i], t->meta_values[i]);
    put_channels(f, t);
    put_header(f, t);
    st = put_rows(f, t, err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

mrs_status mrs_ident_write_frf(const mrs_ident_result *res, const mrs_recording *rec,
                               const char *path, const char *command, mrs_error *err)
{
    mrs_frf *t = NULL;
    mrs_status st = mrs_frf_from_ident(res, rec, command, &t, err);
    if (!st)
        st = mrs_frf_write(t, path, err);
    mrs_frf_free(t);
    return st;
}

/* ---- reader ------------------------------------------------------------------ */

/* What the reader knows about the file beside the recording io made of it. */
typedef struct frf_rd {
    const char *path;
    const mrs_recording *rec;
    size_t header_line; /* 1-based; data row k is on line header_line + 1 + k */
    mrs_frf *t;
    mrs_error *err;
} frf_rd;

/* The header's line number: the first line that is neither blank nor a `#`
 * line, as io's reader sees them (a `#` counts in the first column only,
 * after a byte order mark); io allows no blank line inside the data, so row
 * k is on the k-th line after it. 0 when the file has none. */
static size_t find_header_line(FILE *f)
{
    static const char BOM[3] = {'\xEF', '\xBB', '\xBF'};
    char buf[4096];
    size_t line = 0, col = 0, pos = 0, bom = 0, got;
    int start = 1, comment = 0;
    while ((got = fread(buf, 1, sizeof buf, f)) > 0) {
        for (size_t i = 0; i < got; i++, pos++) {
            char c = buf[i];
            if (pos == bom && bom < 3 && c == BOM[bom]) {
                bom++; /* the UTF-8 byte order mark */
                continue;
            }
            if (start) {
                line++;
                start = comment = 0;
                col = 0;
            }
            if (c == '\n') {
                start = 1;
                continue;
            }
            if (comment)
                continue; /* the rest of a # line */
            if (c == '#' && col == 0) {
                comment = 1;
                continue;
            }
            col++;
            if (c != ' ' && c != '\t' && c != '\r')
                return line;
        }
    }
    return 0;
}

static long find_column(const frf_rd *r, const char *name)
{
    return mrs_recording_find(r->rec, name);
}

static mrs_status cell_error(const frf_rd *r, long col, size_t k, const char *what)
{
    return mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: column %ld ('%s'): %s", r->path,
                         r->header_line + 1 + k, col + 1,
                         mrs_recording_channel_name(r->rec, (size_t)col), what);
}

/* The column's data, every cell required (an empty cell is an error). */
static mrs_status required_column(const frf_rd *r, long col, const double **out)
{
    const double *d = mrs_recording_channel_data_const(r->rec, (size_t)col);
    for (size_t k = 0; k < r->t->nf; k++)
        if (isnan(d[k]))
            return cell_error(r, col, k, "empty cell");
    *out = d;
    return MRS_OK;
}

/* Split "a, b, c" into at most @p max trimmed copies. */
static mrs_status split_list(const frf_rd *r, const char *key, const char *value, char **items,
                             size_t max, size_t *n)
{
    *n = 0;
    const char *s = value;
    for (;;) {
        const char *e = strchr(s, ',');
        size_t len = e ? (size_t)(e - s) : strlen(s);
        while (len && (*s == ' ' || *s == '\t')) {
            s++;
            len--;
        }
        while (len && (s[len - 1] == ' ' || s[len - 1] == '\t'))
            len--;
        if (*n == max)
            return mrs_error_set(r->err, MRS_EFORMAT, "%s: metadata '%s' lists more than %zu names",
                                 r->path, key, max);
        char *d = mrs_malloc(len + 1);
        if (!d)
            return mrs_error_set(r->err, MRS_ENOMEM, "%s: out of memory", r->path);
        memcpy(d, s, len);
        d[len] = '\0';
        items[(*n)++] = d;
        if (!e)
            return MRS_OK;
        s = e + 1;
    }
}

static void free_list(char **items, size_t n)
{
    for (size_t i = 0; i < n; i++)
        mrs_free(items[i]);
}

/* Inputs: the `inputs` line, else the absH_* (else reH_*) columns in order. */
static mrs_status read_input_names(const frf_rd *r, char **names, size_t *m)
{
    const char *list = mrs_recording_meta(r->rec, "inputs");
    if (list)
        return split_list(r, "inputs", list, names, MRS_FRF_MAX_INPUTS, m);
    *m = 0;
    for (int pass = 0; pass < 2 && *m == 0; pass++) {
        const char *prefix = pass ? "reH_" : "absH_";
        size_t pl = strlen(prefix);
        for (size_t c = 0; c < mrs_recording_channel_count(r->rec); c++) {
            const char *nm = mrs_recording_channel_name(r->rec, c);
            if (strncmp(nm, prefix, pl) != 0 || !nm[pl])
                continue;
            if (*m == MRS_FRF_MAX_INPUTS) {
                free_list(names, *m);
                *m = 0;
                return mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: more than %d %s* columns",
                                     r->path, r->header_line, MRS_FRF_MAX_INPUTS, prefix);
            }
            if (!(names[*m] = mrs_strdup(nm + pl)))
                return mrs_error_set(r->err, MRS_ENOMEM, "%s: out of memory", r->path);
            (*m)++;
        }
    }
    if (*m == 0)
        return mrs_error_set(r->err, MRS_EFORMAT,
                             "%s:%zu: no path column: an FRF table has absH_X (or reH_X and "
                             "imH_X) columns for each input X",
                             r->path, r->header_line);
    return MRS_OK;
}

/* Outputs: the `outputs` line, else the `output` line, else one unnamed. */
static mrs_status read_output_names(const frf_rd *r, char **names, size_t *p)
{
    const char *list = mrs_recording_meta(r->rec, "outputs");
    if (list)
        return split_list(r, "outputs", list, names, MRS_FRF_MAX_OUTPUTS, p);
    const char *one = mrs_recording_meta(r->rec, "output");
    *p = 1;
    names[0] = mrs_strdup(one ? one : "");
    return names[0] ? MRS_OK : mrs_error_set(r->err, MRS_ENOMEM, "%s: out of memory", r->path);
}

/* Units from an `input_units`/`output_units` line (n entries, ? = unknown). */
static mrs_status read_units(const frf_rd *r, const char *key, char **units, size_t n)
{
    const char *list = mrs_recording_meta(r->rec, key);
    if (!list)
        return MRS_OK;
    char *items[MRS_FRF_MAX_INPUTS + MRS_FRF_MAX_OUTPUTS];
    size_t ni = 0;
    mrs_status st = split_list(r, key, list, items, sizeof items / sizeof items[0], &ni);
    if (!st && ni != n)
        st = mrs_error_set(r->err, MRS_EFORMAT, "%s: metadata '%s' lists %zu units for %zu %s",
                           r->path, key, ni, n, key[0] == 'i' ? "inputs" : "outputs");
    for (size_t i = 0; i < ni && !st; i++) {
        mrs_free(units[i]);
        units[i] = items[i];
        items[i] = NULL;
        if (strcmp(units[i], "?") == 0)
            units[i][0] = '\0';
    }
    free_list(items, ni);
    return st;
}

/* H of output o, input b from re/im, else abs/arg, else abs alone. */
static mrs_status read_path(frf_rd *r, size_t o, size_t b)
{
    mrs_frf *t = r->t;
    char nre[256], nim[256], nabs[256], narg[256];
    column_name(t, "reH", o, b, nre, sizeof nre);
    column_name(t, "imH", o, b, nim, sizeof nim);
    column_name(t, "absH", o, b, nabs, sizeof nabs);
    column_name(t, "argH", o, b, narg, sizeof narg);
    long cre = find_column(r, nre), cim = find_column(r, nim);
    long cabs_ = find_column(r, nabs), carg_ = find_column(r, narg);
    double complex *H = t->H + mrs_frf_index(t, o, b, 0);
    const double *a = NULL, *g = NULL;
    mrs_status st = MRS_OK;
    if (cre >= 0 && cim >= 0) {
        st = required_column(r, cre, &a);
        if (!st)
            st = required_column(r, cim, &g);
        for (size_t k = 0; k < t->nf && !st; k++)
            H[k] = a[k] + I * g[k];
        return st;
    }
    if (cabs_ < 0)
        return mrs_error_set(r->err, MRS_EFORMAT,
                             "%s:%zu: no column '%s' (nor '%s' and '%s') for input '%s'",
                             r->path, r->header_line, nabs, nre, nim, t->input_names[b]);
    st = required_column(r, cabs_, &a);
    if (!st && carg_ >= 0)
        st = required_column(r, carg_, &g);
    for (size_t k = 0; k < t->nf && !st; k++) {
        if (a[k] < 0.0)
            return cell_error(r, cabs_, k, "|H| is negative");
        H[k] = g ? a[k] * cexp(I * (g[k] / MRS_DEG_PER_RAD)) : a[k];
    }
    if (!g)
        t->has_phase = 0;
    return st;
}

static mrs_status read_frequencies(frf_rd *r)
{
    long c = find_column(r, "f_Hz");
    if (c < 0)
        return mrs_error_set(r->err, MRS_EFORMAT,
                             "%s:%zu: no column 'f_Hz' in the header (an FRF table starts with "
                             "the frequency f_Hz)",
                             r->path, r->header_line);
    const double *f = NULL;
    mrs_status st = required_column(r, c, &f);
    for (size_t k = 0; k < r->t->nf && !st; k++) {
        if (k > 0 && !(f[k] > f[k - 1])) {
            char what[128];
            snprintf(what, sizeof what, "f_Hz = %g does not increase (previous row %g)", f[k],
                     f[k - 1]);
            return cell_error(r, c, k, what);
        }
        r->t->f[k] = f[k];
    }
    return st;
}

/* valid and removed: 0/1 columns (any non-zero is 1), optional. */
static mrs_status read_flags(frf_rd *r, const char *name, unsigned char *dst)
{
    long c = find_column(r, name);
    if (c < 0)
        return MRS_OK;
    const double *d = NULL;
    mrs_status st = required_column(r, c, &d);
    for (size_t k = 0; k < r->t->nf && !st; k++)
        dst[k] = (unsigned char)(d[k] != 0.0);
    return st;
}

static mrs_status read_columns(frf_rd *r)
{
    mrs_frf *t = r->t;
    mrs_status st = read_frequencies(r);
    for (size_t o = 0; o < t->p && !st; o++)
        for (size_t b = 0; b < t->m && !st; b++)
            st = read_path(r, o, b);
    for (size_t o = 0; o < t->p && !st; o++) {
        char name[256];
        coherence_name(t, o, name, sizeof name);
        long c = find_column(r, name);
        if (c >= 0)
            memcpy(t->coherence + o * t->nf, mrs_recording_channel_data_const(r->rec, (size_t)c),
                   t->nf * sizeof *t->coherence);
    }
    if (!st)
        st = read_flags(r, "valid", t->valid);
    if (!st)
        st = read_flags(r, "removed", t->removed);
    long c = st ? -1 : find_column(r, "cond_S");
    if (c >= 0) {
        const double *d = mrs_recording_channel_data_const(r->rec, (size_t)c);
        for (size_t k = 0; k < t->nf; k++)
            t->cond[k] = isnan(d[k]) ? INFINITY : d[k]; /* empty: singular */
    }
    return st;
}

static mrs_status read_meta(frf_rd *r)
{
    mrs_status st = MRS_OK;
    for (size_t i = 0; i < mrs_recording_meta_count(r->rec) && !st; i++) {
        const char *k = mrs_recording_meta_key(r->rec, i);
        if (!mrs_frf_reserved_key(k))
            st = mrs_frf_set_meta(r->t, k, mrs_recording_meta_value(r->rec, i), r->err);
    }
    return st;
}

/* The table of the recording io read. */
static mrs_status table_of(frf_rd *r)
{
    char *in[MRS_FRF_MAX_INPUTS] = {0}, *outn[MRS_FRF_MAX_OUTPUTS] = {0};
    size_t m = 0, p = 0;
    mrs_status st = read_input_names(r, in, &m);
    if (!st)
        st = read_output_names(r, outn, &p);
    if (!st && p > 1 && !mrs_recording_meta(r->rec, "inputs"))
        st = mrs_error_set(r->err, MRS_EFORMAT,
                           "%s: a table of %zu outputs needs the 'inputs' metadata line", r->path,
                           p);
    if (!st)
        st = mrs_frf_alloc(m, p, mrs_recording_length(r->rec), &r->t, r->err);
    for (size_t b = 0; b < m && !st; b++) {
        mrs_free(r->t->input_names[b]);
        r->t->input_names[b] = in[b];
        in[b] = NULL;
    }
    for (size_t o = 0; o < p && !st; o++) {
        mrs_free(r->t->output_names[o]);
        r->t->output_names[o] = outn[o];
        outn[o] = NULL;
    }
    free_list(in, m);
    free_list(outn, p);
    if (!st)
        st = read_units(r, "input_units", r->t->input_units, m);
    if (!st)
        st = read_units(r, "output_units", r->t->output_units, p);
    if (!st)
        st = read_columns(r);
    if (!st)
        st = read_meta(r);
    if (!st && !(r->t->source = mrs_strdup(r->path)))
        st = mrs_error_set(r->err, MRS_ENOMEM, "%s: out of memory", r->path);
    return st;
}

mrs_status mrs_frf_read(const char *path, mrs_frf **out, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (out)
        *out = NULL;
    if (!path || !out)
        return mrs_error_set(err, MRS_EINVAL, "FRF table: NULL path or result");
    FILE *f = fopen(path, "rb");
    if (!f)
        return mrs_error_set(err, errno == ENOENT ? MRS_ENOTFOUND : MRS_EIO,
                             "%s: cannot open: %s", path, strerror(errno));
    frf_rd r = {path, NULL, find_header_line(f), NULL, err};
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.csv_table = 1;
    mrs_recording *rec = NULL;
    mrs_status st = MRS_OK;
    if (ferror(f) || fseek(f, 0L, SEEK_SET) != 0)
        st = mrs_error_set(err, MRS_EIO, "%s: read error: %s", path, strerror(errno));
    if (!st)
        st = mrs_csv_read_stream(f, path, &io, &rec, err);
    fclose(f);
    r.rec = rec;
    if (!st)
        st = table_of(&r);
    mrs_recording_destroy(rec);
    if (st) {
        mrs_frf_free(r.t);
        return st;
    }
    *out = r.t;
    return MRS_OK;
}
