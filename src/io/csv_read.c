/*
 * CSV recording reader (SPEC §11).
 *
 * Lines are split here (so every message has a line number, CR LF is handled
 * and a quoted field may not hide a line end); a line that contains a quote
 * goes through libcsv (strict mode) — the header always does. Plain numeric
 * data lines (no quote) take a fast path: split at commas, exact number
 * parsing (numparse.c). Why a fast path: bench/bench_csv.c (2 shared cores,
 * noisy) measured plain libcsv + strtod at 73 MB/s on the F16 file (short
 * cells: the per-cell callback and copy dominate) and ~150 MB/s on a
 * generated 16-channel file; libcsv with the exact parser of numparse.c
 * 155-230 MB/s; this fast path 260-420 MB/s (F16) and 180-330 MB/s
 * (generated). Both paths give identical results (test_io_csv reads every
 * case both ways; mrs_io_options.csv_force_libcsv). Numbers use the "C"
 * convention (decimal point): strtod, on the rare slow path, follows
 * LC_NUMERIC, so the process must not set a locale with a decimal comma.
 */
#include <csv.h>
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "csv_ctx.h"
#include "csv_split.h"
#include "core/alloc_internal.h"
#include "io_internal.h"
#include "mrsusp/alloc.h"

#define LINE_MAX_BYTES ((size_t)64 << 20)
#define CHUNK_BYTES ((size_t)1 << 20)

/* ---------------- line reader ---------------- */

typedef struct lreader {
    FILE *f;
    char *buf;
    size_t cap, beg, end, scan;
    size_t base; /* file offset of buf[0] */
    int eof;
} lreader;

/* 1 = a line, 0 = end of file, -1 = error (set). */
static int lr_next(lreader *r, const char *src, size_t lineno, const char **line, size_t *len,
                   mrs_error *err)
{
    for (;;) {
        char *nl = r->end > r->scan ? memchr(r->buf + r->scan, '\n', r->end - r->scan) : NULL;
        if (nl) {
            *line = r->buf + r->beg;
            *len = (size_t)(nl - (r->buf + r->beg));
            r->beg = r->scan = (size_t)(nl - r->buf) + 1;
            break;
        }
        r->scan = r->end;
        if (r->eof) {
            if (r->beg == r->end)
                return 0;
            *line = r->buf + r->beg;
            *len = r->end - r->beg;
            r->beg = r->scan = r->end;
            break;
        }
        if (r->beg > 0) {
            memmove(r->buf, r->buf + r->beg, r->end - r->beg);
            r->base += r->beg;
            r->end -= r->beg;
            r->scan -= r->beg;
            r->beg = 0;
        }
        if (r->cap - r->end < CHUNK_BYTES / 2) {
            if (r->end >= LINE_MAX_BYTES) {
                mrs_error_set(err, MRS_EFORMAT,
                              "%s:%zu: line longer than %zu bytes (binary file or no line ends?)",
                              src, lineno, LINE_MAX_BYTES);
                return -1;
            }
            size_t ncap = r->cap ? 2 * r->cap : CHUNK_BYTES;
            char *nb = mrs_realloc(r->buf, ncap);
            if (!nb) {
                mrs_error_set(err, MRS_ENOMEM, "%s:%zu: out of memory reading the file", src,
                              lineno);
                return -1;
            }
            r->buf = nb;
            r->cap = ncap;
        }
        size_t want = r->cap - r->end;
        size_t got = fread(r->buf + r->end, 1, want, r->f);
        r->end += got;
        if (got < want) {
            if (ferror(r->f)) {
                mrs_error_set(err, MRS_EIO, "%s:%zu: read error: %s", src, lineno,
                              strerror(errno));
                return -1;
            }
            r->eof = 1;
        }
    }
    if (*len && (*line)[*len - 1] == '\r')
        (*len)--;
    return 1;
}

/* 1-based byte column where field j starts (quotes respected). */
size_t mrs_csv_field_col(const char *line, size_t len, size_t j, char delim)
{
    size_t f = 0;
    int inq = 0;
    if (j == 0)
        return 1;
    for (size_t i = 0; i < len; i++) {
        char ch = line[i];
        if (inq) {
            if (ch == '"') {
                if (i + 1 < len && line[i + 1] == '"')
                    i++;
                else
                    inq = 0;
            }
        } else if (ch == '"') {
            inq = 1;
        } else if (ch == delim && ++f == j) {
            return i + 2;
        }
    }
    return len + 1;
}

/* Column of the quote that is still open at the end of the line. */
static size_t open_quote_col(const char *line, size_t len)
{
    size_t at = 0;
    int inq = 0;
    for (size_t i = 0; i < len; i++) {
        if (line[i] != '"')
            continue;
        if (inq && i + 1 < len && line[i + 1] == '"') {
            i++;
            continue;
        }
        inq = !inq;
        if (inq)
            at = i;
    }
    return at + 1;
}

/* First control byte (other than tab), or NULL. */
const char *mrs_csv_find_ctrl(const char *s, size_t len)
{
    for (size_t i = 0; i < len; i++) {
        unsigned char ch = (unsigned char)s[i];
        if (ch < 0x20 && ch != '\t')
            return s + i;
        if (ch == 0x7f)
            return s + i;
    }
    return NULL;
}

/* The words before "byte 0x.." in the binary-data message; one wording for
 * the libcsv and the fast path. */
static const char *ctrl_kind(unsigned char ch)
{
    return ch == 0 ? "embedded NUL" : ch == '\r' ? "carriage return inside a line," : "control";
}

mrs_status mrs_csv_fail_ctrl(ctx *c, const char *at)
{
    unsigned char ch = (unsigned char)*at;
    return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                 "%s:%zu:%zu: binary data in a text file (%s byte 0x%02x)", c->src,
                                 c->lineno, (size_t)(at - c->line) + 1, ctrl_kind(ch), ch);
}

static mrs_status no_memory(ctx *c, size_t rows)
{
    return c->st = mrs_error_set(c->err, MRS_ENOMEM,
                                 "%s:%zu: out of memory for %zu samples x %zu channels", c->src,
                                 c->lineno, rows, c->nch);
}

/* The channels' arrays replaced by one block of @p rows rows each, their
 * contents dropped (the split's halves write into arrays that do not move;
 * split_read keeps row 0 aside). */
static mrs_status to_block(ctx *c, size_t rows)
{
    double **cols = mrs_malloc((c->nch ? c->nch : 1) * sizeof *cols);
    void *block = cols ? mrs_csv_columns(c->nch, rows, cols) : NULL;
    if (!block) {
        mrs_free(cols);
        return no_memory(c, rows);
    }
    for (size_t k = 0; k < c->nch; k++) {
        if (!c->block)
            mrs_free(c->data[k]);
        c->data[k] = cols[k];
    }
    mrs_free(c->block);
    mrs_free(cols);
    c->block = block;
    c->cap = rows;
    return MRS_OK;
}

/* The channels out of their block again, into arrays of their own (a file
 * that grew under the reader: they must grow). */
static mrs_status from_block(ctx *c)
{
    double **own = mrs_malloc((c->nch ? c->nch : 1) * sizeof *own);
    size_t k = 0;
    for (; own && k < c->nch; k++)
        if (!(own[k] = mrs_malloc(c->cap * sizeof(double))))
            break;
    if (!own || k < c->nch) {
        while (own && k)
            mrs_free(own[--k]);
        mrs_free(own);
        return no_memory(c, c->cap);
    }
    for (k = 0; k < c->nch; k++) {
        memcpy(own[k], c->data[k], c->n * sizeof(double));
        c->data[k] = own[k];
    }
    mrs_free(own);
    mrs_free(c->block);
    c->block = NULL;
    return MRS_OK;
}

/* Exactly @p rows rows of every channel. */
static mrs_status reserve_rows(ctx *c, size_t rows)
{
    if (c->block && from_block(c))
        return c->st;
    for (size_t k = 0; k < c->nch; k++) {
        double *nd = mrs_realloc(c->data[k], rows * sizeof(double));
        if (!nd)
            return no_memory(c, rows);
        c->data[k] = nd;
        mrs_advise_hugepages(nd, rows * sizeof(double));
    }
    c->cap = rows;
    return MRS_OK;
}

/* Room for more rows: twice as many, or at first @p guess (the rows the
 * file's size suggests: no copy of the columns while they grow, and the
 * pages beyond the real end are never touched). */
static mrs_status grow_rows(ctx *c, size_t guess)
{
    if (c->cap >= c->o.max_samples)
        return c->st = mrs_error_set(c->err, MRS_ERANGE,
                                     "%s:%zu: more than %zu data rows (the reader's limit)",
                                     c->src, c->lineno, c->o.max_samples);
    size_t ncap = c->cap ? c->cap * 2 : (guess > 4096 ? guess : 4096);
    if (ncap > c->o.max_samples || ncap < c->cap)
        ncap = c->o.max_samples;
    return reserve_rows(c, ncap);
}

static const char *chan_name(const ctx *c, size_t j)
{
    if ((long)j == c->fs_field)
        return c->hf[j];
    long k = c->map[j];
    return k >= 0 ? c->names[k] : "";
}

/* "nan" in any case, with an optional sign: a missing sample, not an error,
 * when the policy accepts missing samples. */
static int is_nan_text(const char *s, size_t len)
{
    trim(&s, &len);
    if (len && (*s == '-' || *s == '+')) {
        s++;
        len--;
    }
    return len == 3 && (s[0] | 32) == 'n' && (s[1] | 32) == 'a' && (s[2] | 32) == 'n';
}

/* What a cell that is no number may say about the file's dialect. */
static const char *number_hint(const ctx *c, const char *t, size_t n)
{
    size_t commas = 0, semis = 0, gaps = 0;
    for (size_t i = 0; i < n; i++) {
        commas += t[i] == ',';
        semis += t[i] == ';';
        /* a blank between two digits: numbers separated by spaces */
        gaps += i > 0 && i + 1 < n && (t[i] == ' ') && t[i - 1] >= '0' && t[i - 1] <= '9' &&
                ((t[i + 1] >= '0' && t[i + 1] <= '9') || t[i + 1] == '-' || t[i + 1] == '.');
    }
    if (c->delim != ',' && commas >= 2)
        return " (fields separated by ','? give --delimiter , or leave --delimiter out)";
    if (c->delim != ';' && semis >= 1)
        return " (fields separated by ';'? give --delimiter ';' or leave --delimiter out)";
    if (gaps)
        return " (columns separated by spaces? mrsusp reads ',', ';' or tab-delimited files)";
    if (c->dec != ',' && commas == 1)
        return " (a decimal comma? give --decimal ,)";
    return "";
}

static mrs_status bad_number(ctx *c, size_t j, const char *s, size_t len, size_t col, int rc)
{
    if (!col)
        col = field_col(c, j);
    const char *ctl = mrs_csv_find_ctrl(s, len);
    if (ctl && len && ctl >= s) {
        size_t at = col + (size_t)(ctl - s);
        unsigned char ch = (unsigned char)*ctl;
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:%zu: binary data in a text file (%s byte 0x%02x)",
                                     c->src, c->lineno, at, ctrl_kind(ch), ch);
    }
    const char *t = s;
    size_t tl = len;
    trim(&t, &tl);
    int show = (int)(tl > 40 ? 40 : tl);
    switch (rc) {
    case MRS_NUM_EMPTY:
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:%zu: empty cell in channel '%s' (--nan "
                                     "drop|interpolate accepts missing samples)",
                                     c->src, c->lineno, col, chan_name(c, j));
    case MRS_NUM_NONFINITE:
    case MRS_NUM_OVERFLOW:
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:%zu: non-finite value '%.*s' in channel '%s'%s",
                                     c->src, c->lineno, col, show, t, chan_name(c, j),
                                     rc == MRS_NUM_OVERFLOW ? " (beyond the double range)"
                                     : is_nan_text(s, len)
                                         ? " (--nan drop|interpolate accepts missing samples)"
                                         : "");
    case MRS_NUM_NOMEM:
        return c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s:%zu:%zu: out of memory", c->src,
                                     c->lineno, col);
    default:
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:%zu: not a number: '%.*s' in channel '%s'%s", c->src,
                                     c->lineno, col, show, t, chan_name(c, j),
                                     number_hint(c, t, (size_t)show));
    }
}

/* The number in a cell, in the file's decimal convention. */
static int parse_cell(const ctx *c, const char *s, size_t len, double *v)
{
    return mrs_csv_parse_cell(s, len, c->dec, v);
}

/* One data cell: field j of the current line; col = 1-based column or 0. */
static void data_cell(ctx *c, size_t j, const char *s, size_t len, size_t col)
{
    if (c->st)
        return;
    if (j >= c->nf) {
        c->st = mrs_error_set(c->err, MRS_EFORMAT,
                              "%s:%zu:%zu: ragged row: more than the header's %zu fields",
                              c->src, c->lineno, col ? col : field_col(c, j),
                              c->nf);
        return;
    }
    long k = c->map[j];
    if (k == CSV_SKIP)
        return;
    if (k >= 0) {
        double v;
        int rc = parse_cell(c, s, len, &v);
        if (rc == MRS_NUM_EMPTY && c->o.csv_table) {
            c->data[k][c->n] = NAN; /* a missing value in a table */
            return;
        }
        if (rc != MRS_NUM_OK) {
            if (c->o.missing != MRS_MISSING_REFUSE &&
                (rc == MRS_NUM_EMPTY || (rc == MRS_NUM_NONFINITE && is_nan_text(s, len)))) {
                c->data[k][c->n] = NAN; /* resolved by mrs_recording_fill_missing */
                return;
            }
            bad_number(c, j, s, len, col, rc);
            return;
        }
        c->data[k][c->n] = v;
        return;
    }
    const char *t = s;
    size_t tl = len;
    trim(&t, &tl);
    if ((long)j == c->trail_field) {
        if (tl)
            c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                  "%s:%zu:%zu: a value in the unnamed last column (the header "
                                  "ends with a comma)",
                                  c->src, c->lineno,
                                  col ? col : field_col(c, j));
        return;
    }
    /* the fs column: filled on the first data row, empty (or equal) afterwards */
    if (!tl && c->n > 0)
        return;
    double v;
    int rc = parse_cell(c, s, len, &v);
    if (rc != MRS_NUM_OK) {
        if (rc == MRS_NUM_EMPTY)
            c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                  "%s:%zu:%zu: the sample-rate column '%s' is empty on the first "
                                  "data row",
                                  c->src, c->lineno,
                                  col ? col : field_col(c, j),
                                  c->hf[j] ? c->hf[j] : "fs");
        else
            bad_number(c, j, s, len, col, rc);
        return;
    }
    if (c->n == 0) {
        if (!(v > 0.0)) {
            c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                  "%s:%zu:%zu: sample rate must be positive (got %g)", c->src,
                                  c->lineno, col ? col : field_col(c, j), v);
            return;
        }
        c->fs_col = v;
        c->fs_col_line = c->lineno;
    } else if (v != c->fs_col) {
        c->st = mrs_error_set(c->err, MRS_EFORMAT,
                              "%s:%zu:%zu: sample-rate column changes (%.17g, was %.17g on line "
                              "%zu)",
                              c->src, c->lineno, col ? col : field_col(c, j), v,
                              c->fs_col, c->fs_col_line);
    }
}

static void data_row_end(ctx *c, size_t nfields)
{
    if (c->st)
        return;
    if (nfields != c->nf) {
        c->st = mrs_error_set(c->err, MRS_EFORMAT,
                              "%s:%zu:%zu: ragged row: %zu fields, the header has %zu", c->src,
                              c->lineno, c->linelen + 1, nfields, c->nf);
        return;
    }
    c->n++;
}

/* libcsv callbacks */
static void cb_field(void *s, size_t len, void *data)
{
    ctx *c = data;
    if (c->st)
        return;
    if (c->in_header) {
        if (c->nhf == c->caphf) {
            size_t ncap = c->caphf ? 2 * c->caphf : 16;
            char **nh = mrs_realloc(c->hf, ncap * sizeof *nh);
            if (!nh) {
                c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s:%zu: out of memory", c->src,
                                      c->lineno);
                return;
            }
            c->hf = nh;
            c->caphf = ncap;
        }
        char *d = dupn(s ? s : "", s ? len : 0);
        if (!d) {
            c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s:%zu: out of memory", c->src,
                                  c->lineno);
            return;
        }
        c->hf[c->nhf++] = d;
        return;
    }
    data_cell(c, c->fi, s ? s : "", s ? len : 0, 0);
    c->fi++;
}

static void cb_row(int term, void *data)
{
    (void)term;
    ctx *c = data;
    c->row_ended = 1;
    if (!c->in_header)
        data_row_end(c, c->fi);
}

mrs_status mrs_csv_parse_quoted(ctx *c, struct csv_parser *p)
{
    c->row_ended = 0;
    c->fi = 0;
    size_t used = csv_parse(p, c->line, c->linelen, cb_field, cb_row, c);
    if (!c->st && used == c->linelen && csv_parse(p, "\n", 1, cb_field, cb_row, c) != 1)
        used = c->linelen > 0 ? c->linelen - 1 : 0;
    if (c->st)
        return c->st;
    int e = csv_error(p);
    if (e == CSV_ENOMEM)
        return c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s:%zu: out of memory", c->src,
                                     c->lineno);
    if (e == CSV_EPARSE || used < c->linelen) {
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:%zu: malformed quoting (a quote inside an unquoted "
                                     "field or text after a closing quote)",
                                     c->src, c->lineno, used + 1);
    }
    if (!c->row_ended)
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:%zu: unterminated quoted field (a quoted field may "
                                     "not span lines)",
                                     c->src, c->lineno, open_quote_col(c->line, c->linelen));
    return MRS_OK;
}

static void fast_line(ctx *c)
{
    const char *p = c->line, *e = c->line + c->linelen;
    size_t j = 0;
    for (;;) {
        const char *q = memchr(p, c->delim, (size_t)(e - p));
        if (!q)
            q = e;
        data_cell(c, j, p, (size_t)(q - p), (size_t)(p - c->line) + 1);
        if (c->st)
            return;
        j++;
        if (q == e)
            break;
        p = q + 1;
    }
    data_row_end(c, j);
}

/* Line of data sample @p sample. */
static void where_line(void *vc, size_t sample, char *buf, size_t size)
{
    const ctx *c = vc;
    snprintf(buf, size, ":%zu", c->first_data_line + sample);
}

static void ctx_free(ctx *c)
{
    for (size_t j = 0; j < c->nhf; j++)
        mrs_free(c->hf[j]);
    mrs_free(c->hf);
    for (size_t j = 0; j < c->nf; j++) {
        if (c->names)
            mrs_free(c->names[j]);
        if (c->units)
            mrs_free(c->units[j]);
        if (c->data && !c->block)
            mrs_free(c->data[j]);
    }
    mrs_free(c->block);
    mrs_free(c->names);
    mrs_free(c->units);
    mrs_free(c->data);
    mrs_free(c->map);
    for (size_t k = 0; k < c->nmd; k++) {
        mrs_free(c->md[k].key);
        mrs_free(c->md[k].value);
    }
    mrs_free(c->md);
}

/* The recording from the parsed columns; then missing samples, the time
 * column and the sample rate. */
static mrs_status finish(ctx *c, mrs_recording **out)
{
    mrs_error *err = c->err;
    if (c->nf == 0)
        return mrs_error_set(err, MRS_EFORMAT, "%s:%zu: empty file: no header line", c->src,
                             c->lineno);
    if (c->n == 0)
        return mrs_error_set(err, MRS_EFORMAT, "%s:%zu: no data rows after the header", c->src,
                             c->lineno);
    /* fs 1 until the sources are weighed below (the time check needs the
     * columns after missing samples are resolved); a table keeps 1 (io.h). */
    mrs_recording *rec = mrs_recording_create(1.0, c->n, err);
    if (!rec)
        return err->code;
    mrs_status st = mrs_recording_set_source(rec, c->src, err);
    if (c->block) { /* the channels are views into the block it holds */
        if (!st && !(st = mrs_recording_hold(rec, c->block, mrs_free, err)))
            c->block = NULL;
        for (size_t k = 0; k < c->nch; k++) {
            double *d = c->data[k];
            c->data[k] = NULL;
            if (!st && !c->block)
                st = mrs_recording_view_channel(rec, c->names[k], c->units[k], d, err);
        }
    }
    for (size_t k = 0; k < c->nch && !st && c->data[k]; k++) {
        double *d = c->data[k];
        c->data[k] = NULL;
        if (c->n < c->cap) {
            double *sh = mrs_realloc(d, c->n * sizeof *d);
            if (sh)
                d = sh;
        }
        st = mrs_recording_adopt_channel(rec, c->names[k], c->units[k], d, err);
    }
    for (size_t k = 0; k < c->nmd && !st; k++)
        st = mrs_recording_set_meta(rec, c->md[k].key, c->md[k].value, err);
    if (!st && c->cut_line) {
        char note[200];
        snprintf(note, sizeof note,
                 "line %zu, the last, has no line end: if the file was cut short, that row is "
                 "incomplete",
                 c->cut_line);
        st = mrs_recording_set_meta(rec, MRS_READ_NOTE_PREFIX "last_line", note, err);
    }
    char n0[64], n1[64];
    snprintf(n0, sizeof n0, "'# fs =' (line %zu)", c->fs_meta_line);
    snprintf(n1, sizeof n1, "the fs column (line %zu)", c->fs_col_line);
    const char *names[3] = {n0, n1, "the --fs option"};
    double given[3] = {c->fs_meta, c->fs_field >= 0 ? c->fs_col : 0.0, c->o.fs};
    if (!st && !c->o.csv_table) /* a table has no time axis and no units in brackets */
        /* refusing missing samples, every stored cell parsed as a finite number */
        st = mrs_io_finish(rec, &c->o, given, names, 3, where_line, (void *)c,
                           c->o.missing == MRS_MISSING_REFUSE, err);
    if (st) {
        mrs_recording_destroy(rec);
        return st;
    }
    *out = rec;
    return MRS_OK;
}

static int is_blank_line(const char *s, size_t len)
{
    for (size_t i = 0; i < len; i++)
        if (!is_blank(s[i]))
            return 0;
    return 1;
}

/* ---------------- both halves at once (csv_split.h) ---------------- */

/* Files whose data after the first row is at least this long are split
 * (mrs_io_options.csv_threads 0): below it a thread costs more than it buys. */
#define SPLIT_MIN_BYTES ((size_t)1 << 20)

/* Whether the data after file offset @p next of a @p size-byte file would
 * be read in halves (split_read). */
static int split_wanted(const ctx *c, int fd, size_t size, size_t next)
{
    const int threads = c->o.csv_threads;
    return !(threads == 1 || c->o.no_map || c->o.csv_force_libcsv || c->o.csv_table || fd < 0 ||
             next >= size || (threads == 0 && size - next < SPLIT_MIN_BYTES));
}

/* Where the line reader goes on after the halves: file offset resume, and
 * the second half (when the first stopped short of it) taken when the line
 * reader gets to mid. */
typedef struct split {
    int tried;      /* split_read ran (it runs once) */
    int pending;    /* the second half waits for the line reader at mid */
    size_t mid, resume;
    mrs_csv_half second;
} split;

/* The second half's rows taken: they follow if every line before was one
 * row. 1 = the file's end reached (done), else *resume = where to go on. */
static int take_second(ctx *c, const mrs_csv_half *h, size_t mid, size_t *resume)
{
    c->n += h->rows;
    c->lineno += h->rows;
    *resume = mid + h->stop;
    return h->stop == h->len;
}

/* After the first data row (its sample-rate cell and decimal mark known):
 * the rest of the file, from @p next (the file offset of the line after that
 * row), parsed in two halves at once, straight from its mapping. 2: the
 * line reader goes on from sp->resume, past both halves or from the first
 * half's first line they did not vouch for (the second half is then taken
 * when the line reader reaches it); 1: the file's end was reached. 0:
 * nothing happened (the file is small or cannot be mapped, or the reader
 * must judge its line counts). -1: error (c->st). */
static int split_read(ctx *c, split *sp, int fd, size_t size, size_t next)
{
    memset(sp, 0, sizeof *sp);
    sp->tried = 1;
    if (!split_wanted(c, fd, size, next))
        return 0;
    mrs_csv_split hs;
    if (mrs_csv_split_begin(&hs, fd, size, next) != 0)
        return 0;
    const size_t first = hs.half[0].cap, second = hs.half[1].cap;
    if (second == 0 || 1 + first + second > c->o.max_samples) { /* the reader judges */
        mrs_csv_split_end(&hs);
        return 0;
    }
    /* row 0 put back after the halves: its pages are the first half's to
     * fault in, on its core (20 channels: 20 fresh 2 MiB pages one by one) */
    double *row0 = mrs_malloc((c->nch ? c->nch : 1) * sizeof *row0);
    if (!row0)
        no_memory(c, 1);
    for (size_t k = 0; row0 && k < c->nch; k++)
        row0[k] = c->data[k][0];
    if (!row0 || to_block(c, 1 + first + second)) {
        mrs_free(row0);
        mrs_csv_split_end(&hs);
        return -1;
    }
    for (int k = 0; k < 2; k++) {
        mrs_csv_half *h = &hs.half[k];
        h->nf = c->nf;
        h->map = c->map;
        h->fs_field = c->fs_field;
        h->trail_field = c->trail_field;
        h->fs_col = c->fs_col;
        h->delim = c->delim;
        h->dec = c->dec;
        h->data = c->data;
        h->row0 = k == 0 ? 1 : 1 + first;
    }
    mrs_csv_split_parse(&hs);
    mrs_csv_split_end(&hs);
    for (size_t k = 0; k < c->nch; k++)
        c->data[k][0] = row0[k];
    mrs_free(row0);
    const mrs_csv_half *h0 = &hs.half[0];
    c->n += h0->rows;
    c->lineno += h0->rows;
    sp->mid = hs.mid;
    sp->second = hs.half[1];
    if (h0->stop < h0->len) { /* the line reader judges from there */
        sp->resume = next + h0->stop;
        sp->pending = hs.half[1].rows > 0;
        return 2;
    }
    return take_second(c, &sp->second, sp->mid, &sp->resume) ? 1 : 2;
}

/* The line reader moved to file offset @p at. */
static mrs_status reader_seek(ctx *c, FILE *f, lreader *r, size_t at)
{
    if (fseek(f, (long)at, SEEK_SET) != 0)
        return c->st = mrs_error_set(c->err, MRS_EIO, "%s:%zu: cannot seek: %s", c->src,
                                     c->lineno + 1, strerror(errno));
    r->beg = r->end = r->scan = 0;
    r->eof = 0;
    r->base = at;
    return MRS_OK;
}

mrs_status mrs_csv_read_stream(FILE *f, const char *name, const mrs_io_options *opt,
                               mrs_recording **out, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (out)
        *out = NULL;
    if (!f || !out)
        return mrs_error_set(err, MRS_EINVAL, "mrs_csv_read_stream: NULL argument");
    ctx c;
    memset(&c, 0, sizeof c);
    c.src = name ? name : "<stream>";
    c.err = err;
    c.fs_field = c.trail_field = c.t_ch = -1;
    mrs_io_options_resolve(opt, &c.o);
    c.tname = c.o.time_channel && c.o.time_channel[0] ? c.o.time_channel : "t";
    if (c.o.delimiter && c.o.delimiter != ',' && c.o.delimiter != ';' && c.o.delimiter != '\t')
        return mrs_error_set(err, MRS_EINVAL,
                             "%s: delimiter must be ',', ';' or a tab (got '%c')", c.src,
                             c.o.delimiter);
    if (c.o.decimal && c.o.decimal != '.' && c.o.decimal != ',')
        return mrs_error_set(err, MRS_EINVAL, "%s: decimal mark must be '.' or ',' (got '%c')",
                             c.src, c.o.decimal);
    if (c.o.decimal == ',' && c.o.delimiter == ',')
        return mrs_error_set(err, MRS_EINVAL,
                             "%s: a decimal comma needs another delimiter (';' or a tab)",
                             c.src);
    if (c.o.fs != 0.0 && (!(c.o.fs > 0.0) || !isfinite(c.o.fs)))
        return mrs_error_set(err, MRS_EINVAL, "%s: --fs must be a positive number of Hz (got %g)",
                             c.src, c.o.fs);
    lreader r;
    memset(&r, 0, sizeof r);
    r.f = f;
    struct csv_parser p;
    if (csv_init(&p, CSV_STRICT | CSV_APPEND_NULL) != 0)
        return mrs_error_set(err, MRS_ENOMEM, "%s: cannot initialise the CSV parser", c.src);
    csv_set_realloc_func(&p, mrs_realloc);
    csv_set_free_func(&p, mrs_free);
    size_t blank_at = 0;
    int header_done = 0, units_row_done = 0;
    /* the file's size, when it is one (a stream may be a pipe): the columns'
     * first size; consumed counts the bytes of the lines so far */
    struct stat sb;
    const size_t size =
        fstat(fileno(f), &sb) == 0 && S_ISREG(sb.st_mode) ? (size_t)sb.st_size : 0;
    size_t consumed = 0;
    const int at_start = ftell(f) == 0; /* offsets count from the file's start */
    split sp;
    memset(&sp, 0, sizeof sp);
    for (;;) {
        const char *line;
        size_t len;
        int rc = lr_next(&r, c.src, c.lineno + 1, &line, &len, err);
        if (rc < 0) {
            c.st = err->code;
            break;
        }
        if (rc == 0)
            break;
        if (sp.pending && r.base + (size_t)(line - r.buf) >= sp.mid) {
            /* the first half read line by line from where the halves
             * stopped: the second half's rows follow if every line before
             * was one row (else this reader goes on with the same lines) */
            sp.pending = 0;
            if (!blank_at && c.n == sp.second.row0) {
                if (take_second(&c, &sp.second, sp.mid, &sp.resume))
                    break;
                if (reader_seek(&c, f, &r, sp.resume))
                    break;
                continue;
            }
        }
        c.lineno++;
        consumed += len + 1;
        if (c.lineno == 1 && len >= 3 && (unsigned char)line[0] == 0xEF &&
            (unsigned char)line[1] == 0xBB && (unsigned char)line[2] == 0xBF) {
            line += 3; /* UTF-8 byte order mark */
            len -= 3;
        }
        if (c.lineno == 1 && len >= 2 &&
            (((unsigned char)line[0] == 0xFF && (unsigned char)line[1] == 0xFE) ||
             ((unsigned char)line[0] == 0xFE && (unsigned char)line[1] == 0xFF))) {
            c.st = mrs_error_set(err, MRS_EFORMAT,
                                 "%s:1:1: UTF-16 text (a spreadsheet's \"Unicode text\" "
                                 "export): save it as CSV in UTF-8 instead",
                                 c.src);
            break;
        }
        /* Excel's first line "sep=;" names the delimiter */
        if (!header_done && c.nmd == 0 && len >= 5 && len <= 6 && !strncmp(line, "sep=", 4) &&
            (len == 5 || line[5] == '\r') && !c.o.csv_table) {
            const char d = line[4];
            if (d != ',' && d != ';' && d != '\t') {
                c.st = mrs_error_set(err, MRS_EFORMAT,
                                     "%s:%zu:5: 'sep=' names the delimiter '%c'; mrsusp reads "
                                     "',', ';' or a tab",
                                     c.src, c.lineno, d);
                break;
            }
            if (c.o.delimiter && c.o.delimiter != d) {
                c.st = mrs_error_set(err, MRS_EINVAL,
                                     "%s:%zu: the file says sep=%c, --delimiter says '%c'", c.src,
                                     c.lineno, d, c.o.delimiter);
                break;
            }
            c.o.delimiter = d;
            continue;
        }
        c.line = line;
        c.linelen = len;
        if (is_blank_line(line, len)) {
            if (header_done && !blank_at)
                blank_at = c.lineno;
            continue;
        }
        if (!header_done) {
            if (line[0] == '#') {
                if (mrs_csv_meta_line(&c))
                    break;
                continue;
            }
            if (mrs_csv_header_line(&c, &p))
                break;
            header_done = 1;
            continue;
        }
        if (blank_at) {
            c.st = mrs_error_set(err, MRS_EFORMAT,
                                 "%s:%zu: blank line inside the data (data continues on line "
                                 "%zu)",
                                 c.src, blank_at, c.lineno);
            break;
        }
        if (line[0] == '#') {
            c.st = mrs_error_set(err, MRS_EFORMAT,
                                 "%s:%zu:1: '#' line after the header (metadata must come "
                                 "before the header)",
                                 c.src, c.lineno);
            break;
        }
        if (c.n == 0 && !units_row_done) {
            /* a row of units under the header (DAQ exports: "s,kN,mm") */
            units_row_done = 1;
            const int ur = mrs_csv_units_row(&c);
            if (ur < 0)
                break;
            if (ur > 0)
                continue;
        }
        if (c.n == 0) {
            c.first_data_line = c.lineno;
            mrs_csv_choose_decimal(&c);
        }
        size_t guess = 0;
        /* the rest of the file in lines like this one, +25 % (unless the
         * halves will get a block of their own: arrays that size would
         * cost milliseconds to free) */
        if (c.n == 0 && size > consumed &&
            !(at_start && split_wanted(&c, fileno(f), size, consumed)))
            guess = (size - consumed) / (len + 1) / 4 * 5 + 16;
        if (c.n == c.cap) /* (a file changed under the reader) */
            sp.pending = 0; /* the arrays move: the second half is dropped */
        if (c.n == c.cap && grow_rows(&c, guess))
            break;
        if (!c.o.csv_force_libcsv && !memchr(line, '"', len)) {
            fast_line(&c);
        } else {
            /* libcsv would end a row at a CR and keep a NUL inside a field */
            const char *ctl = mrs_csv_find_ctrl(line, len);
            if (ctl)
                mrs_csv_fail_ctrl(&c, ctl);
            else
                mrs_csv_parse_quoted(&c, &p);
        }
        if (c.st)
            break;
        if (c.n == 1 && !sp.tried && size > 0 && at_start) {
            const int rs = split_read(&c, &sp, fileno(f), size, r.base + r.beg);
            if (rs < 0 || rs == 1 || (rs == 2 && reader_seek(&c, f, &r, sp.resume)))
                break;
        }
    }
    csv_free(&p);
    mrs_free(r.buf);
    /* A file cut short (a copy or a recording interrupted) ends inside its
     * last row, which then reads as numbers that are wrong (3.0677e-01 cut
     * to 3.0677e-0 is ten times too large): without its line end the last
     * line is suspect, which the recording notes. */
    unsigned char last = '\n';
    if (!c.st && size > 0 && c.n > 0 && pread(fileno(f), &last, 1, (off_t)size - 1) == 1 &&
        last != '\n')
        c.cut_line = c.lineno;
    mrs_status st = c.st;
    if (!st)
        st = finish(&c, out);
    ctx_free(&c);
    return st;
}

mrs_status mrs_csv_read(const char *path, const mrs_io_options *opt, mrs_recording **out,
                        mrs_error *err)
{
    if (out)
        *out = NULL;
    if (!path || !out)
        return mrs_error_set(err, MRS_EINVAL, "mrs_csv_read: NULL argument");
    FILE *f = fopen(path, "rb");
    if (!f)
        return mrs_error_set(err, errno == ENOENT ? MRS_ENOTFOUND : MRS_EIO,
                             "%s: cannot open: %s", path, strerror(errno));
    mrs_status st = mrs_csv_read_stream(f, path, opt, out, err);
    fclose(f);
    return st;
}
