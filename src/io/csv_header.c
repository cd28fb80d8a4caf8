/* The CSV reader's metadata (`# key = value`) and header lines, and the
 * file's dialect: delimiter and decimal mark (SPEC §11; csv_ctx.h). */
#include <math.h>
#include <string.h>

#include "csv_ctx.h"
#include "io_internal.h"

/* The sample-rate keys of `# key = value` lines as tools write them: fs, Fs,
 * FS, sample_rate, SampleRate, "sampling frequency", ... (case, blanks and
 * underscores ignored). */
static int is_fs_key(const char *k, size_t kl)
{
    static const char *const KEYS[] = {"fs", "samplerate", "samplingrate", "samplingfrequency",
                                       "samplefrequency", "samplingfreq"};
    char norm[40];
    size_t n = 0;
    for (size_t i = 0; i < kl; i++) {
        char ch = k[i];
        if (ch == ' ' || ch == '_' || ch == '-')
            continue;
        if (n + 1 >= sizeof norm)
            return 0;
        norm[n++] = (char)(ch >= 'A' && ch <= 'Z' ? ch + 32 : ch);
    }
    norm[n] = '\0';
    for (size_t i = 0; i < sizeof KEYS / sizeof KEYS[0]; i++)
        if (strcmp(norm, KEYS[i]) == 0)
            return 1;
    return 0;
}

/* A trailing "Hz" or "kHz" on a sample-rate value: its factor; *len is cut. */
static double fs_unit(const char *v, size_t *len)
{
    size_t n = *len;
    double mult = 1.0;
    if (n >= 2 && v[n - 2] == 'H' && v[n - 1] == 'z') {
        n -= 2;
        if (n >= 1 && v[n - 1] == 'k') {
            n--;
            mult = 1e3;
        }
        while (n && is_blank(v[n - 1]))
            n--;
    }
    *len = n;
    return mult;
}

/* Count c outside double quotes in line[0..len). */
static size_t count_unquoted(const char *line, size_t len, char ch)
{
    size_t n = 0;
    int inq = 0;
    for (size_t i = 0; i < len; i++) {
        if (line[i] == '"')
            inq = !inq;
        else if (!inq && line[i] == ch)
            n++;
    }
    return n;
}

/* The delimiter: given, or the one of ',', ';', tab the header uses most. */
static void choose_delimiter(ctx *c)
{
    if (c->o.delimiter) {
        c->delim = c->o.delimiter;
        return;
    }
    size_t nc = count_unquoted(c->line, c->linelen, ',');
    size_t ns = count_unquoted(c->line, c->linelen, ';');
    size_t nt = count_unquoted(c->line, c->linelen, '\t');
    c->delim = ',';
    if (ns > nc && ns >= nt)
        c->delim = ';';
    else if (nt > nc && nt > ns)
        c->delim = '\t';
}

/* The decimal mark, decided on the first data row: ',' when the delimiter
 * is not a comma and the row writes a number with a comma and none with a
 * point. */
void mrs_csv_choose_decimal(ctx *c)
{
    if (c->dec)
        return;
    if (c->o.decimal) {
        c->dec = c->o.decimal;
        return;
    }
    c->dec = '.';
    if (c->delim == ',')
        return;
    if (memchr(c->line, ',', c->linelen) && !memchr(c->line, '.', c->linelen))
        c->dec = ',';
}

/* Metadata entry k = v (copied) for the recording. */
static mrs_status add_meta(ctx *c, const char *k, size_t kl, const char *v, size_t vl)
{
    if (c->nmd == c->capmd) {
        size_t ncap = c->capmd ? 2 * c->capmd : 16;
        kv *nm = mrs_realloc(c->md, ncap * sizeof *nm);
        if (!nm)
            return c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s:%zu: out of memory", c->src,
                                         c->lineno);
        c->md = nm;
        c->capmd = ncap;
    }
    char *kd = dupn(k, kl), *vd = dupn(v, vl);
    if (!kd || !vd) {
        mrs_free(kd);
        mrs_free(vd);
        return c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s:%zu: out of memory", c->src,
                                     c->lineno);
    }
    c->md[c->nmd++] = (kv){kd, vd};
    return MRS_OK;
}

mrs_status mrs_csv_meta_line(ctx *c)
{
    const char *s = c->line + 1, *eq;
    size_t len = c->linelen - 1;
    const char *ctl = mrs_csv_find_ctrl(c->line, c->linelen);
    if (ctl)
        return mrs_csv_fail_ctrl(c, ctl);
    eq = memchr(s, '=', len);
    if (!eq)
        return MRS_OK; /* a plain comment */
    const char *k = s, *v = eq + 1;
    size_t kl = (size_t)(eq - s), vl = len - kl - 1;
    trim(&k, &kl);
    trim(&v, &vl);
    if (!kl)
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:%zu: metadata line without a key before '='",
                                     c->src, c->lineno, (size_t)(eq - c->line) + 1);
    if (is_fs_key(k, kl) && !c->o.csv_table) {
        double fs;
        size_t vn = vl;
        double mult = fs_unit(v, &vn);
        int rc = mrs_io_parse_number(v, vn, &fs);
        fs *= mult;
        if (rc != MRS_NUM_OK || !(fs > 0.0) || !isfinite(fs))
            return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                         "%s:%zu:%zu: '# fs =' needs a positive number of Hz "
                                         "(got '%.*s')",
                                         c->src, c->lineno, (size_t)(v - c->line) + 1,
                                         (int)(vl > 40 ? 40 : vl), v);
        if (c->fs_meta > 0.0 && !mrs_io_fs_agree(fs, c->fs_meta, 1e-9))
            return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                         "%s:%zu:%zu: contradictory sample rates: '# fs =' gives "
                                         "%.17g Hz here, %.17g Hz on line %zu",
                                         c->src, c->lineno, (size_t)(v - c->line) + 1, fs,
                                         c->fs_meta, c->fs_meta_line);
        c->fs_meta = fs;
        c->fs_meta_line = c->lineno;
        return MRS_OK; /* the recording's fs, not a metadata entry */
    }
    return add_meta(c, k, kl, v, vl);
}

/* A unit mrsusp converts (mrs_unit_to_si), given as s[0..n). */
static int known_unit(const char *s, size_t n)
{
    char buf[32];
    double scale;
    const char *si;
    if (n == 0 || n >= sizeof buf)
        return 0;
    memcpy(buf, s, n);
    buf[n] = '\0';
    return mrs_unit_to_si(buf, &scale, &si) == MRS_OK;
}

/*
 * The unit a header field s[0..len) gives after its name, if any: *u, *ul
 * the unit (trimmed), *nl the name's length. "name [unit]" takes any unit
 * (an unknown one is refused where the channel is used); "name (unit)",
 * "name {unit}" and ISO 80000's "name / unit" only a unit mrsusp converts,
 * since a parenthesis or a slash may belong to a name ("Force (right)").
 * Read as part of the name, "F_sa_fr (kN)" mapped to F_sa_fr gave kN taken
 * for N.
 */
static void header_unit(const char *s, size_t len, const char **u, size_t *ul, size_t *nl)
{
    static const char close[] = "])}", open[] = "[({";
    const char *c = len ? strchr(close, s[len - 1]) : NULL;
    if (c && *c) {
        const char want = open[c - close];
        for (size_t i = len - 1; i-- > 0;) {
            if (s[i] != want)
                continue;
            const char *v = s + i + 1;
            size_t vl = len - 1 - (i + 1);
            trim(&v, &vl);
            if (want == '[' || known_unit(v, vl)) {
                *u = v;
                *ul = vl;
                *nl = i;
                while (*nl && is_blank(s[*nl - 1]))
                    (*nl)--;
            }
            return;
        }
        return;
    }
    for (size_t i = 1; i + 2 < len; i++) { /* the first " / " */
        if (!(is_blank(s[i - 1]) && s[i] == '/' && is_blank(s[i + 1])))
            continue;
        const char *v = s + i + 1;
        size_t vl = len - (i + 1);
        trim(&v, &vl);
        if (known_unit(v, vl)) {
            *u = v;
            *ul = vl;
            *nl = i - 1;
            while (*nl && is_blank(s[*nl - 1]))
                (*nl)--;
        }
        return;
    }
}

/*
 * Columns the caller does not want (o.channels) read past, whatever they
 * hold: a comment column with words, or an empty cell of an unused channel,
 * refused whole files. As the MAT reader: only when the header has at least
 * one wanted channel (else all are read). The time column always stays. The
 * names skipped go to the metadata (MRS_META_SKIPPED), so that a message
 * about a missing channel still lists them. Non-zero on an error (set).
 */
static int skip_unwanted(ctx *c)
{
    const char *list = c->o.channels;
    if (!list || !list[0] || c->o.csv_table)
        return 0;
    int any = 0;
    for (size_t k = 0; k < c->nch && !any; k++)
        any = (long)k != c->t_ch && mrs_io_listed(list, c->names[k], strlen(c->names[k]));
    if (!any)
        return 0;
    size_t kept = 0, sl = 0;
    for (size_t k = 0; k < c->nch; k++)
        sl += strlen(c->names[k]) + 1;
    char *skipped = mrs_malloc(sl + 1);
    if (!skipped) {
        c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s: out of memory", c->src);
        return 1;
    }
    sl = 0;
    for (size_t j = 0; j < c->nf; j++) {
        const long k = c->map[j];
        if (k < 0)
            continue;
        if ((long)k == c->t_ch || mrs_io_listed(list, c->names[k], strlen(c->names[k]))) {
            if (k == c->t_ch)
                c->t_ch = (long)kept;
            c->names[kept] = c->names[k];
            c->units[kept] = c->units[k];
            c->map[j] = (long)kept++;
        } else {
            sl += (size_t)sprintf(skipped + sl, "%s%s", sl ? "," : "", c->names[k]);
            mrs_free(c->names[k]);
            mrs_free(c->units[k]);
            c->map[j] = CSV_SKIP;
        }
    }
    for (size_t k = kept; k < c->nch; k++)
        c->names[k] = c->units[k] = NULL;
    c->nch = kept;
    if (sl && add_meta(c, MRS_META_SKIPPED, strlen(MRS_META_SKIPPED), skipped, sl)) {
        mrs_free(skipped);
        return 1;
    }
    mrs_free(skipped);
    return 0;
}

static int ieq_fs(const char *s)
{
    return (s[0] == 'f' || s[0] == 'F') && (s[1] == 's' || s[1] == 'S') && !s[2];
}

int mrs_csv_units_row(ctx *c)
{
    const char *s = c->line, *end = c->line + c->linelen;
    if (c->o.csv_table || memchr(s, '"', c->linelen))
        return 0; /* (a quoted row is data here) */
    const char *f[512];
    size_t fl[512], n = 0;
    int any = 0;
    for (const char *p = s; n < 512;) {
        const char *q = memchr(p, c->delim, (size_t)(end - p));
        if (!q)
            q = end;
        const char *u = p;
        size_t ul = (size_t)(q - p);
        if (ul && u[ul - 1] == '\r')
            ul--;
        trim(&u, &ul);
        if (ul >= 2 && ((u[0] == '[' && u[ul - 1] == ']') || (u[0] == '(' && u[ul - 1] == ')'))) {
            u++;
            ul -= 2;
            trim(&u, &ul);
        }
        if (ul && !known_unit(u, ul))
            return 0;
        any |= ul != 0;
        f[n] = u;
        fl[n++] = ul;
        if (q == end)
            break;
        p = q + 1;
    }
    if (!any || n != c->nf)
        return 0;
    for (size_t j = 0; j < n; j++) {
        const long k = c->map[j];
        if (k < 0 || !fl[j])
            continue;
        if (c->units[k][0]) {
            if (strlen(c->units[k]) != fl[j] || strncmp(c->units[k], f[j], fl[j]) != 0) {
                c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                      "%s:%zu:%zu: the units row says '%.*s' for channel '%s', "
                                      "its header '%s'",
                                      c->src, c->lineno, mrs_csv_field_col(s, c->linelen, j, c->delim),
                                      (int)fl[j], f[j], c->names[k], c->units[k]);
                return -1;
            }
            continue;
        }
        char *un = dupn(f[j], fl[j]);
        if (!un) {
            c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s: out of memory", c->src);
            return -1;
        }
        mrs_free(c->units[k]);
        c->units[k] = un;
    }
    return 1;
}

mrs_status mrs_csv_header_line(ctx *c, struct csv_parser *p)
{
    const char *ctl = mrs_csv_find_ctrl(c->line, c->linelen);
    if (ctl)
        return mrs_csv_fail_ctrl(c, ctl);
    choose_delimiter(c);
    csv_set_delim(p, (unsigned char)c->delim);
    c->in_header = 1;
    if (mrs_csv_parse_quoted(c, p))
        return c->st;
    c->in_header = 0;
    size_t nf = c->nhf;
    if (nf > c->o.max_channels + 2)
        return c->st = mrs_error_set(c->err, MRS_ERANGE,
                                     "%s:%zu: %zu columns exceed the reader's limit of %zu "
                                     "channels",
                                     c->src, c->lineno, nf, c->o.max_channels);
    c->nf = nf;
    c->map = mrs_calloc(nf, sizeof *c->map);
    c->names = mrs_calloc(nf, sizeof *c->names);
    c->units = mrs_calloc(nf, sizeof *c->units);
    c->data = mrs_calloc(nf, sizeof *c->data);
    if (!c->map || !c->names || !c->units || !c->data)
        return c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s:%zu: out of memory", c->src,
                                     c->lineno);
    size_t numeric = 0;
    for (size_t j = 0; j < nf; j++) {
        const char *s = c->hf[j];
        size_t len = strlen(s);
        double dummy;
        trim(&s, &len);
        if (mrs_io_parse_number(s, len, &dummy) == MRS_NUM_OK)
            numeric++;
        c->map[j] = -1;
        if (!len) {
            if (j + 1 == nf && nf > 1) {
                c->trail_field = (long)j;
                continue;
            }
            return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                         "%s:%zu:%zu: empty channel name in header field %zu",
                                         c->src, c->lineno, field_col(c, j),
                                         j + 1);
        }
        const char *u = NULL;
        size_t ul = 0, nl = len;
        header_unit(s, len, &u, &ul, &nl);
        if (!nl)
            return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                         "%s:%zu:%zu: header field %zu has a unit but no name",
                                         c->src, c->lineno, field_col(c, j),
                                         j + 1);
        char *nm = dupn(s, nl);
        if (!nm)
            return c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s: out of memory", c->src);
        if (ieq_fs(nm) && !c->o.csv_table) {
            if (c->fs_field >= 0) {
                mrs_free(nm);
                return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                             "%s:%zu:%zu: a second sample-rate column '%s'",
                                             c->src, c->lineno,
                                             field_col(c, j), c->hf[j]);
            }
            c->fs_field = (long)j;
            mrs_free(nm);
            continue;
        }
        for (size_t k = 0; k < c->nch; k++) {
            if (strcmp(c->names[k], nm) == 0) {
                mrs_free(nm);
                return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                             "%s:%zu:%zu: duplicate channel name '%s' (header "
                                             "fields %zu and %zu)",
                                             c->src, c->lineno,
                                             field_col(c, j), c->names[k],
                                             (size_t)0 + k + 1, j + 1);
            }
        }
        char *un = dupn(u ? u : "", ul);
        if (!un) {
            mrs_free(nm);
            return c->st = mrs_error_set(c->err, MRS_ENOMEM, "%s: out of memory", c->src);
        }
        c->names[c->nch] = nm;
        c->units[c->nch] = un;
        if (strcmp(nm, c->tname) == 0 && !c->o.csv_table && !c->o.ignore_time)
            c->t_ch = (long)c->nch;
        c->map[j] = (long)c->nch++;
    }
    if (c->nch && skip_unwanted(c))
        return c->st;
    if (numeric == nf || (c->trail_field >= 0 && numeric + 1 == nf))
        return c->st = mrs_error_set(c->err, MRS_EFORMAT,
                                     "%s:%zu:1: the header line holds numbers, not channel "
                                     "names: the first line (after '#' metadata) must name the "
                                     "channels",
                                     c->src, c->lineno);
    if (c->nch == 0)
        return c->st = mrs_error_set(c->err, MRS_EFORMAT, "%s:%zu:1: the header names no channel",
                                     c->src, c->lineno);
    if (c->o.time_channel && c->t_ch < 0 && !c->o.ignore_time)
        return c->st = mrs_error_set(c->err, MRS_ENOTFOUND,
                                     "%s:%zu: no time column '%s' in the header", c->src,
                                     c->lineno, c->tname);
    if (c->nch > c->o.max_channels)
        return c->st = mrs_error_set(c->err, MRS_ERANGE,
                                     "%s:%zu: %zu channels exceed the reader's limit of %zu",
                                     c->src, c->lineno, c->nch, c->o.max_channels);
    return MRS_OK;
}

