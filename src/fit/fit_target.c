/* The target |H| of a fit read from a frf.csv (SPEC §11, written by
 * `mrsusp identify`), parsed with libcsv line by line so that every error
 * names its line and column. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <csv.h>

#include "fit_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/fit.h"

void mrs_fit_target_free(mrs_fit_target *t)
{
    if (!t)
        return;
    mrs_free(t->f);
    mrs_free(t->absH);
    mrs_free(t->valid);
    mrs_free(t->source);
    mrs_free(t);
}

#define MAX_COLS 1024

typedef struct rd {
    const char *path;
    size_t line;
    /* header */
    int in_header;
    size_t ncol;
    char *names[MAX_COLS];
    /* column indices of what we need (-1 = absent) */
    long c_f, c_valid, c_abs[MRS_IDENT_MAX_INPUTS];
    size_t m;
    /* data */
    size_t field;
    size_t nf, cap;
    double *f, *absH[MRS_IDENT_MAX_INPUTS];
    unsigned char *valid;
    double row_f, row_abs[MRS_IDENT_MAX_INPUTS], row_valid;
    mrs_status st;
    mrs_error *err;
} rd;

static void trim(const char **s, size_t *len)
{
    while (*len && isspace((unsigned char)**s)) {
        (*s)++;
        (*len)--;
    }
    while (*len && isspace((unsigned char)(*s)[*len - 1]))
        (*len)--;
}

static void on_field(void *s, size_t len, void *data)
{
    rd *r = data;
    if (r->st)
        return;
    const char *t = s;
    trim(&t, &len);
    size_t j = r->field++;
    if (r->in_header) {
        if (j >= MAX_COLS) {
            r->st = mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: more than %d columns", r->path,
                                  r->line, MAX_COLS);
            return;
        }
        /* "name [unit]" → name */
        const char *br = memchr(t, '[', len);
        size_t nl = br ? (size_t)(br - t) : len;
        while (nl && isspace((unsigned char)t[nl - 1]))
            nl--;
        char *nm = mrs_malloc(nl + 1);
        if (!nm) {
            r->st = mrs_error_set(r->err, MRS_ENOMEM, "out of memory");
            return;
        }
        memcpy(nm, t, nl);
        nm[nl] = '\0';
        r->names[j] = nm;
        r->ncol = j + 1;
        return;
    }
    double *dst = NULL;
    const char *what = NULL;
    if ((long)j == r->c_f) {
        dst = &r->row_f;
        what = "f_Hz";
    } else if ((long)j == r->c_valid) {
        dst = &r->row_valid;
        what = "valid";
    } else {
        for (size_t b = 0; b < r->m; b++)
            if ((long)j == r->c_abs[b]) {
                dst = &r->row_abs[b];
                what = r->names[j];
            }
    }
    if (!dst)
        return;
    char buf[80];
    if (len == 0 || len >= sizeof buf) {
        r->st = mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: column %zu ('%s'): %s", r->path,
                              r->line, j + 1, what, len ? "cell too long" : "empty cell");
        return;
    }
    memcpy(buf, t, len);
    buf[len] = '\0';
    char *end;
    errno = 0;
    double x = strtod(buf, &end);
    if (end == buf || *end != '\0' || errno == ERANGE || !isfinite(x)) {
        r->st = mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: column %zu ('%s'): not a number: '%s'",
                              r->path, r->line, j + 1, what, buf);
        return;
    }
    *dst = x;
}

static void on_row(int c, void *data)
{
    (void)c;
    rd *r = data;
    (void)r;
}

/* Find the needed columns once the header is known. */
static mrs_status map_columns(rd *r, const mrs_fit_settings *s)
{
    r->c_f = r->c_valid = -1;
    for (size_t j = 0; j < r->ncol; j++) {
        if (strcmp(r->names[j], "f_Hz") == 0 && r->c_f < 0)
            r->c_f = (long)j;
        else if (strcmp(r->names[j], "valid") == 0 && r->c_valid < 0)
            r->c_valid = (long)j;
    }
    if (r->c_f < 0)
        return mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: no column 'f_Hz' in the header",
                             r->path, r->line);
    r->m = s->ident.n_inputs;
    for (size_t b = 0; b < r->m; b++) {
        r->c_abs[b] = -1;
        char want[96];
        snprintf(want, sizeof want, "absH_%s", s->ident.inputs[b] ? s->ident.inputs[b] : "");
        for (size_t j = 0; j < r->ncol; j++)
            if (strcmp(r->names[j], want) == 0)
                r->c_abs[b] = (long)j;
    }
    /* Fallback: the b-th absH_* column. */
    size_t nth = 0;
    for (size_t j = 0; j < r->ncol; j++) {
        if (strncmp(r->names[j], "absH_", 5) != 0)
            continue;
        if (nth < r->m && r->c_abs[nth] < 0) {
            int used = 0;
            for (size_t b = 0; b < r->m; b++)
                used |= r->c_abs[b] == (long)j;
            if (!used)
                r->c_abs[nth] = (long)j;
        }
        nth++;
    }
    for (size_t b = 0; b < r->m; b++)
        if (r->c_abs[b] < 0)
            return mrs_error_set(r->err, MRS_EFORMAT,
                                 "%s:%zu: no column 'absH_%s' (nor a %zu-th absH_* column) for path "
                                 "%zu",
                                 r->path, r->line, s->ident.inputs[b], b + 1, b + 1);
    return MRS_OK;
}

static mrs_status push_row(rd *r)
{
    if (r->nf == r->cap) {
        size_t nc = r->cap ? 2 * r->cap : 512;
        double *f = mrs_realloc(r->f, nc * sizeof *f);
        if (!f)
            return mrs_error_set(r->err, MRS_ENOMEM, "out of memory");
        r->f = f;
        for (size_t b = 0; b < r->m; b++) {
            double *a = mrs_realloc(r->absH[b], nc * sizeof *a);
            if (!a)
                return mrs_error_set(r->err, MRS_ENOMEM, "out of memory");
            r->absH[b] = a;
        }
        unsigned char *v = mrs_realloc(r->valid, nc);
        if (!v)
            return mrs_error_set(r->err, MRS_ENOMEM, "out of memory");
        r->valid = v;
        r->cap = nc;
    }
    if (r->nf > 0 && !(r->row_f > r->f[r->nf - 1]))
        return mrs_error_set(r->err, MRS_EFORMAT,
                             "%s:%zu: f_Hz = %g does not increase (previous row %g)", r->path,
                             r->line, r->row_f, r->f[r->nf - 1]);
    r->f[r->nf] = r->row_f;
    int ok = r->row_valid != 0.0;
    for (size_t b = 0; b < r->m; b++) {
        if (r->row_abs[b] < 0.0)
            return mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: column '%s' is negative (%g)",
                                 r->path, r->line, r->names[r->c_abs[b]], r->row_abs[b]);
        r->absH[b][r->nf] = r->row_abs[b];
    }
    r->valid[r->nf] = (unsigned char)ok;
    r->nf++;
    return MRS_OK;
}

static mrs_status read_file(rd *r, FILE *fp, const mrs_fit_settings *s)
{
    struct csv_parser p;
    if (csv_init(&p, CSV_APPEND_NULL) != 0)
        return mrs_error_set(r->err, MRS_ENOMEM, "out of memory");
    csv_set_realloc_func(&p, mrs_realloc);
    csv_set_free_func(&p, mrs_free);
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    r->in_header = 1;
    mrs_status st = MRS_OK;
    while (!st && (len = getline(&line, &cap, fp)) >= 0) {
        r->line++;
        const char *t = line;
        size_t tl = (size_t)len;
        if (r->line == 1 && tl >= 3 && memcmp(t, "\xEF\xBB\xBF", 3) == 0) {
            t += 3;
            tl -= 3;
        }
        size_t k = 0;
        while (k < tl && isspace((unsigned char)t[k]))
            k++;
        if (k == tl || (r->in_header && t[k] == '#'))
            continue; /* blank line, or metadata/comment before the header */
        r->field = 0;
        r->row_valid = 1.0;
        r->row_f = NAN;
        for (size_t b = 0; b < r->m; b++)
            r->row_abs[b] = NAN;
        if (csv_parse(&p, t, tl, on_field, on_row, r) != tl || csv_fini(&p, on_field, on_row, r)) {
            st = r->st ? r->st
                       : mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: %s", r->path, r->line,
                                       csv_strerror(csv_error(&p)));
            break;
        }
        if ((st = r->st))
            break;
        if (r->in_header) {
            r->in_header = 0;
            st = map_columns(r, s);
            continue;
        }
        if (r->field < r->ncol && r->field != 0) {
            /* short row: a needed column may be missing */
            long need = r->c_f;
            for (size_t b = 0; b < r->m; b++)
                if (r->c_abs[b] > need)
                    need = r->c_abs[b];
            if ((long)r->field <= need) {
                st = mrs_error_set(r->err, MRS_EFORMAT, "%s:%zu: %zu fields, the header has %zu",
                                   r->path, r->line, r->field, r->ncol);
                break;
            }
        }
        st = push_row(r);
    }
    if (!st && ferror(fp))
        st = mrs_error_set(r->err, MRS_EIO, "%s: read error: %s", r->path, strerror(errno));
    free(line);
    csv_free(&p);
    if (!st && r->in_header)
        st = mrs_error_set(r->err, MRS_EFORMAT, "%s: no header line", r->path);
    if (!st && r->nf == 0)
        st = mrs_error_set(r->err, MRS_EFORMAT, "%s: no data rows", r->path);
    return st;
}

mrs_status mrs_fit_target_read(const char *path, const mrs_fit_settings *s, mrs_fit_target **out,
                               mrs_error *err)
{
    if (!path || !s || !out)
        return mrs_error_set(err, MRS_EINVAL, "fit target: NULL argument");
    *out = NULL;
    if (s->ident.n_inputs < 1 || s->ident.n_inputs > MRS_IDENT_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "fit target: 1 to %d paths", MRS_IDENT_MAX_INPUTS);
    FILE *fp = fopen(path, "r");
    if (!fp)
        return mrs_error_set(err, MRS_EIO, "%s: cannot open: %s", path, strerror(errno));
    rd *r = mrs_calloc(1, sizeof *r);
    if (!r) {
        fclose(fp);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    r->path = path;
    r->err = err;
    r->m = s->ident.n_inputs; /* for the row reset before the header is mapped */
    for (size_t b = 0; b < MRS_IDENT_MAX_INPUTS; b++)
        r->c_abs[b] = -1;
    r->c_f = r->c_valid = -1;
    mrs_status st = read_file(r, fp, s);
    fclose(fp);
    mrs_fit_target *t = NULL;
    if (!st) {
        /* Overlap with the band of the error. */
        size_t in_band = 0;
        for (size_t k = 0; k < r->nf; k++)
            if (r->f[k] >= s->f_lo && r->f[k] <= s->f_hi && r->valid[k])
                in_band++;
        if (in_band == 0)
            st = mrs_error_set(err, MRS_ERANGE,
                               "%s: target FRF has no valid frequency in the fitted band %g-%g Hz "
                               "(it covers %g-%g Hz)",
                               path, s->f_lo, s->f_hi, r->f[0], r->f[r->nf - 1]);
    }
    if (!st) {
        t = mrs_calloc(1, sizeof *t);
        if (!t || !(t->absH = mrs_malloc(r->m * r->nf * sizeof *t->absH)) ||
            !(t->source = mrs_strdup(path)))
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    if (!st) {
        t->m = r->m;
        t->nf = r->nf;
        t->f = r->f;
        r->f = NULL;
        t->valid = r->valid;
        r->valid = NULL;
        for (size_t b = 0; b < r->m; b++)
            memcpy(t->absH + b * r->nf, r->absH[b], r->nf * sizeof *t->absH);
        *out = t;
        t = NULL;
    }
    mrs_fit_target_free(t);
    for (size_t j = 0; j < r->ncol; j++)
        mrs_free(r->names[j]);
    for (size_t b = 0; b < MRS_IDENT_MAX_INPUTS; b++)
        mrs_free(r->absH[b]);
    mrs_free(r->f);
    mrs_free(r->valid);
    mrs_free(r);
    return st;
}
