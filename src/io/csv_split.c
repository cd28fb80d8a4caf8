/* The second half of a large CSV file (csv_split.h). */
#include "csv_split.h"

#include <string.h>

#include "io_internal.h"

int mrs_csv_parse_cell(const char *s, size_t len, char dec, double *v)
{
    if (dec != ',' || !memchr(s, ',', len))
        return mrs_io_parse_number(s, len, v);
    char buf[128];
    if (len >= sizeof buf)
        return MRS_NUM_INVALID;
    for (size_t i = 0; i < len; i++) {
        if (s[i] == '.')
            return MRS_NUM_INVALID; /* a point in a decimal-comma file: thousands? refuse */
        buf[i] = s[i] == ',' ? '.' : s[i];
    }
    return mrs_io_parse_number(buf, len, v);
}

size_t mrs_csv_next_line(const char *text, size_t len, size_t at)
{
    const char *nl = at < len ? memchr(text + at, '\n', len - at) : NULL;
    return nl ? (size_t)(nl - text) + 1 : len;
}

size_t mrs_csv_count_lines(const char *text, size_t len)
{
    size_t n = 0;
    for (const char *p = text, *e = text + len; p < e; n++) {
        const char *nl = memchr(p, '\n', (size_t)(e - p));
        if (!nl)
            return n + 1;
        p = nl + 1;
    }
    return n;
}

static int blank_only(const char *s, size_t len)
{
    for (size_t i = 0; i < len; i++)
        if (s[i] != ' ' && s[i] != '\t')
            return 0;
    return 1;
}

/* One line as the fast path takes it (csv_read.c fast_line + data_cell),
 * into row @p row; 0 when the reader must judge it itself. */
static int plain_row(const mrs_csv_half *h, const char *p, const char *e, size_t row)
{
    if (p == e || *p == '#' || memchr(p, '"', (size_t)(e - p)) || blank_only(p, (size_t)(e - p)))
        return 0;
    for (size_t j = 0;; j++) {
        if (j >= h->nf)
            return 0;
        const char *q = memchr(p, h->delim, (size_t)(e - p));
        if (!q)
            q = e;
        const size_t len = (size_t)(q - p);
        const long k = h->map[j];
        double v;
        if (k >= 0) {
            if (mrs_csv_parse_cell(p, len, h->dec, &v) != MRS_NUM_OK)
                return 0;
            h->data[k][row] = v;
        } else if ((long)j == h->trail_field) {
            if (!blank_only(p, len))
                return 0;
        } else if (!blank_only(p, len)) { /* the sample-rate column: empty or the same */
            if (mrs_csv_parse_cell(p, len, h->dec, &v) != MRS_NUM_OK || v != h->fs_col)
                return 0;
        }
        if (q == e)
            return j + 1 == h->nf;
        p = q + 1;
    }
}

void mrs_csv_half_parse(mrs_csv_half *h)
{
    size_t at = 0;
    h->rows = 0;
    while (at < h->len && h->rows < h->cap) {
        const char *p = h->text + at;
        const size_t next = mrs_csv_next_line(h->text, h->len, at);
        const char *e = h->text + next;
        if (e > p && e[-1] == '\n')
            e--;
        if (e > p && e[-1] == '\r')
            e--;
        if (!plain_row(h, p, e, h->row0 + h->rows))
            break;
        h->rows++;
        at = next;
    }
    h->stop = at;
}
