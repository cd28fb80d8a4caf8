/* CSV recording writer (SPEC §11): `# fs = ..`, `# key = value` lines, a
 * `name [unit]` header, one row per sample. Default number format: the
 * shortest of 15/16/17 significant digits that reads back to the same double
 * (exact round trip, and 0.1 stays "0.1"); see mrs_io_format_exact. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "io_internal.h"
#include "mrsusp/alloc.h"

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
    size_t nch = mrs_recording_channel_count(rec), n = mrs_recording_length(rec);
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
    const double **d = mrs_malloc(nch * sizeof *d);
    if (!d)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", src);
    for (size_t k = 0; k < nch; k++)
        d[k] = mrs_recording_channel_data_const(rec, k);
    for (size_t i = 0; i < n; i++) {
        for (size_t k = 0; k < nch; k++) {
            double v = d[k][i];
            if (!isfinite(v)) {
                mrs_free(d);
                return mrs_error_set(err, MRS_ENUMERIC,
                                     "%s: channel '%s' has a non-finite value at sample %zu",
                                     src, mrs_recording_channel_name(rec, k), i);
            }
            int w = fmt_num(num, sizeof num, v, o.significant_digits);
            if (k)
                fputc(',', f);
            fwrite(num, 1, (size_t)w, f);
        }
        if (fputc('\n', f) == EOF)
            break;
    }
    mrs_free(d);
    if (ferror(f))
        return mrs_error_set(err, MRS_EIO, "%s: write error: %s", src, strerror(errno));
    return MRS_OK;
}

mrs_status mrs_csv_write(const mrs_recording *rec, const char *path, const mrs_io_options *opt,
                         mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    mrs_status st = mrs_csv_write_stream(rec, mrs_atomic_file_stream(af), path, opt, err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}
