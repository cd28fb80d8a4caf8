/* CSV recording writer (SPEC §11): `# fs = ..`, `# key = value` lines, a
 * `name [unit]` header, one row per sample. Default number format: the
 * shortest of 15/16/17 significant digits that reads back to the same double
 * (exact round trip, and 0.1 stays "0.1"); see mrs_io_format_exact. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "io_internal.h"
#include "mrsusp/alloc.h"
#include "par2.h"

static int fmt_num(char *buf, size_t size, double v, int digits)
{
    if (digits > 0)
        return snprintf(buf, size, "%.*g", digits, v);
    return mrs_io_format_exact(buf, v);
}

static int has_any(const char *s, const char *set) { return strpbrk(s, set) != NULL; }

static void put_field(FILE *f, const char *s)
{
    size_t n = strlen(s);
    int q = has_any(s, ",\"") || (n && (s[0] == ' ' || s[n - 1] == ' ' || s[0] == '#'));
    if (!q) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

/* Rows per block: formatted into one buffer and written with one fwrite. */
enum { BLOCK_ROWS = 4096, CELL_MAX = 26 }; /* a number (<= 24), its comma or line end */

/* Rows [r0, r1) of the channels d[0..nch) into buf (room for CELL_MAX per
 * cell); returns the bytes, or sets *bad (row * nch + channel) at the first
 * non-finite value and returns what precedes it. */
static size_t format_rows(const double *const *d, size_t nch, size_t r0, size_t r1,
                          const int *digits, char *buf, size_t *bad)
{
    char *p = buf;
    for (size_t i = r0; i < r1; i++) {
        for (size_t k = 0; k < nch; k++) {
            const double v = d[k][i];
            if (!isfinite(v)) {
                *bad = i * nch + k;
                return (size_t)(p - buf);
            }
            if (k)
                *p++ = ',';
            p += fmt_num(p, CELL_MAX, v, digits[k]);
        }
        *p++ = '\n';
    }
    return (size_t)(p - buf);
}

/* Two consecutive blocks from block b0 on, one per part (par2.h). */
typedef struct blocks {
    const double *const *d;
    size_t nch, n;
    const int *digits;
    char *buf;
    size_t cap, b0;
    size_t len[2], bad[2];
} blocks;

static void format_part(void *ctx, int part)
{
    blocks *b = ctx;
    const size_t r0 = (b->b0 + (size_t)part) * BLOCK_ROWS;
    const size_t r1 = r0 + BLOCK_ROWS < b->n ? r0 + BLOCK_ROWS : b->n;
    b->len[part] = format_rows(b->d, b->nch, r0, r1, b->digits, b->buf + (size_t)part * b->cap,
                               &b->bad[part]);
}

/*
 * The data rows. Formatting is what costs (the exact shortest digits): two
 * blocks at a time are formatted in parallel, then written in order, so the
 * bytes are those of one row after the other. On a non-finite value the
 * rows before it are written and the error names the first one.
 */
static mrs_status write_rows(const mrs_recording *rec, FILE *f, const char *src, int digits,
                             const mrs_progress *pg, mrs_error *err)
{
    const size_t nch = mrs_recording_channel_count(rec), n = mrs_recording_length(rec);
    /* + 64: mrs_io_format_exact may use a few bytes beyond its number */
    const size_t cap = (size_t)BLOCK_ROWS * nch * CELL_MAX + 64;
    const double **d = mrs_malloc(nch * sizeof *d);
    int *dg = mrs_malloc(nch * sizeof *dg);
    char *buf = mrs_malloc(2 * cap);
    if (!d || !dg || !buf) {
        mrs_free(d);
        mrs_free(dg);
        mrs_free(buf);
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", src);
    }
    /* The time column exact whatever the digits: rounded to 6, t = 100.0001 s
     * at 10 kHz became 100 after 100, and the file could not be read back. */
    for (size_t k = 0; k < nch; k++) {
        d[k] = mrs_recording_channel_data_const(rec, k);
        dg[k] = strcmp(mrs_recording_channel_name(rec, k), "t") == 0 ? 0 : digits;
    }
    const size_t nblocks = (n + BLOCK_ROWS - 1) / BLOCK_ROWS;
    size_t bad = SIZE_MAX;
    int stop = 0;
    for (size_t b0 = 0; b0 < nblocks && bad == SIZE_MAX && !ferror(f) && !stop; b0 += 2) {
        stop = mrs_progress_report(pg, (double)b0 / (double)nblocks, "write");
        if (stop)
            break;
        const int nb = b0 + 1 < nblocks ? 2 : 1;
        blocks job = {d, nch, n, dg, buf, cap, b0, {0, 0}, {SIZE_MAX, SIZE_MAX}};
        if (nb == 2)
            mrs_io_run2(format_part, &job);
        else
            format_part(&job, 0);
        for (int t = 0; t < nb && bad == SIZE_MAX; t++) {
            fwrite(buf + (size_t)t * cap, 1, job.len[t], f);
            bad = job.bad[t];
        }
    }
    mrs_free(d);
    mrs_free(dg);
    mrs_free(buf);
    if (stop)
        return mrs_error_set(err, MRS_EINTERRUPTED, "%s: interrupted while writing", src);
    if (bad != SIZE_MAX)
        return mrs_error_set(err, MRS_ENUMERIC,
                             "%s: channel '%s' has a non-finite value at sample %zu", src,
                             mrs_recording_channel_name(rec, bad % nch), bad / nch);
    if (ferror(f))
        return mrs_error_set(err, MRS_EIO, "%s: write error: %s", src, strerror(errno));
    return MRS_OK;
}

mrs_status mrs_csv_write_stream(const mrs_recording *rec, FILE *f, const char *name,
                                const mrs_io_options *opt, mrs_error *err)
{
    mrs_io_options o;
    mrs_io_options_resolve(opt, &o);
    const char *src = name ? name : "<stream>";
    if (!rec || !f)
        return mrs_error_set(err, MRS_EINVAL, "%s: NULL recording or stream", src);
    if (o.significant_digits < 0 || o.significant_digits > 17)
        return mrs_error_set(err, MRS_EINVAL,
                             "%s: significant digits must be 0 (exact) or 1..17 (got %d)", src,
                             o.significant_digits);
    size_t nch = mrs_recording_channel_count(rec);
    if (nch == 0)
        return mrs_error_set(err, MRS_EINVAL, "%s: the recording has no channels", src);
    for (size_t k = 0; k < nch; k++) {
        const char *nm = mrs_recording_channel_name(rec, k), *u = mrs_recording_channel_unit(rec, k);
        if (strcasecmp(nm, "fs") == 0)
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: a channel named '%s' would be read back as the "
                                 "sample-rate column; rename it",
                                 src, nm);
        if (has_any(nm, "\r\n[]") || has_any(u, "\r\n[]"))
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: channel '%s' (unit '%s'): names and units may not contain "
                                 "line breaks or brackets in CSV",
                                 src, nm, u);
    }
    for (size_t k = 0; k < mrs_recording_meta_count(rec); k++) {
        const char *key = mrs_recording_meta_key(rec, k), *v = mrs_recording_meta_value(rec, k);
        if (!key[0] || has_any(key, "=\r\n") || has_any(v, "\r\n") || strcmp(key, "fs") == 0)
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: metadata key '%s' cannot be written as a '# key = value' "
                                 "line (empty key, '=' or a line break, or the reserved key 'fs')",
                                 src, key);
    }
    char num[40];
    fmt_num(num, sizeof num, mrs_recording_fs(rec), 0);
    fprintf(f, "# fs = %s\n", num);
    for (size_t k = 0; k < mrs_recording_meta_count(rec); k++)
        fprintf(f, "# %s = %s\n", mrs_recording_meta_key(rec, k), mrs_recording_meta_value(rec, k));
    char *hbuf = NULL;
    for (size_t k = 0; k < nch; k++) {
        const char *nm = mrs_recording_channel_name(rec, k), *u = mrs_recording_channel_unit(rec, k);
        if (k)
            fputc(',', f);
        size_t need = strlen(nm) + strlen(u) + 4;
        char *nb = mrs_realloc(hbuf, need);
        if (!nb) {
            mrs_free(hbuf);
            return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", src);
        }
        hbuf = nb;
        if (u[0])
            snprintf(hbuf, need, "%s [%s]", nm, u);
        else
            snprintf(hbuf, need, "%s", nm);
        put_field(f, hbuf);
    }
    mrs_free(hbuf);
    fputc('\n', f);
    if (ferror(f))
        return mrs_error_set(err, MRS_EIO, "%s: write error: %s", src, strerror(errno));
    return write_rows(rec, f, src, o.significant_digits, &o.progress, err);
}

mrs_status mrs_csv_write(const mrs_recording *rec, const char *path, const mrs_io_options *opt,
                         mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    mrs_status st = MRS_OK;
    /* a recording of more than a few MB: written in 2 MiB pieces (atomic.c) */
    const double cells = (double)mrs_recording_length(rec) *
                         (double)(mrs_recording_channel_count(rec) + 1);
    if (cells * 20.0 > 4e6 && mrs_atomic_file_big_buffer(af))
        st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory for the write buffer", path);
    if (!st)
        st = mrs_csv_write_stream(rec, mrs_atomic_file_stream(af), path, opt, err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}
