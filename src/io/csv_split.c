/* A large CSV file parsed in two halves at once (csv_split.h). */
#include "csv_split.h"

#include <stdint.h>
#include <string.h>
#include <sys/mman.h>

#include "io_internal.h"
#include "core/alloc_internal.h"
#include "mat5.h" /* mrs_io_populate */
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"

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

/* The end of the line at p (its '\n' or @p end), a CR before it left out. */
static const char *line_end(const char *p, const char *end)
{
    const char *nl = memchr(p, '\n', (size_t)(end - p));
    const char *e = nl ? nl : end;
    return e > p && e[-1] == '\r' ? e - 1 : e;
}

/* Cell [p, q) of field j as the fast path takes it (csv_read.c data_cell):
 * 1, or 0 when the reader must judge it itself. */
static int plain_cell(const mrs_csv_half *h, size_t j, const char *p, const char *q, size_t row)
{
    const size_t len = (size_t)(q - p);
    const long k = h->map[j];
    double v;
    if (k >= 0) {
        if (mrs_csv_parse_cell(p, len, h->dec, &v) != MRS_NUM_OK)
            return 0;
        h->data[k][row] = v;
        return 1;
    }
    if (k == CSV_SKIP)
        return 1;
    if (blank_only(p, len))
        return 1; /* the trailing field, or the sample-rate column left empty */
    return (long)j != h->trail_field && mrs_csv_parse_cell(p, len, h->dec, &v) == MRS_NUM_OK &&
           v == h->fs_col;
}

/* The line at p as the fast path takes it (csv_read.c fast_line), into row
 * @p row: the start of the next line, or NULL when the reader must judge
 * the line itself. A channel's number is read where it starts, and its end
 * must be the delimiter or the line's end (mrs_io_parse_plain): no search
 * for the delimiter first, no second pass over the cell. Any other cell is
 * delimited and judged as in csv_read.c. A blank, '#' or quoted line fails
 * in its cells: the header names at least one channel, and a number's cell
 * may not be blank. */
static const char *plain_row(const mrs_csv_half *h, const char *p, const char *end, size_t row)
{
    const char *eol = NULL; /* the line's end, found when a cell needs it */
    for (size_t j = 0; j < h->nf; j++) {
        const long k = h->map[j];
        const char *q = NULL;
        double v;
        if (k >= 0 && h->dec != ',' && (q = mrs_io_parse_plain(p, end, &v)) != NULL &&
            (q == end || *q == h->delim || *q == '\n' || *q == '\r')) {
            h->data[k][row] = v;
        } else {
            if (!eol)
                eol = line_end(p, end);
            q = memchr(p, h->delim, (size_t)(eol - p));
            if (!q)
                q = eol;
            if (!plain_cell(h, j, p, q, row))
                return NULL;
        }
        if (q < end && *q == h->delim) {
            p = q + 1;
            continue;
        }
        /* the line's end: the last field, a CR only before its LF */
        if (j + 1 != h->nf)
            return NULL;
        if (q < end && *q == '\r')
            q++;
        if (q == end)
            return q;
        return *q == '\n' ? q + 1 : NULL;
    }
    return NULL; /* more fields than the header's */
}

void mrs_csv_half_parse(mrs_csv_half *h)
{
    const char *p = h->text, *const end = h->text + h->len;
    h->rows = 0;
    while (p < end && h->rows < h->cap) {
        const char *next = plain_row(h, p, end, h->row0 + h->rows);
        if (!next)
            break;
        h->rows++;
        p = next;
    }
    h->stop = (size_t)(p - h->text);
}

/* Each half's pages mapped in one call, then its lines counted (touched one
 * by one, the faults cost as much as the parsing on a virtual machine). */
static void count_half(void *arg)
{
    mrs_csv_half *h = arg;
    mrs_io_populate(h->text, h->len);
    h->cap = mrs_csv_count_lines(h->text, h->len);
}

int mrs_csv_split_begin(mrs_csv_split *sp, int fd, size_t size, size_t next)
{
    memset(sp, 0, sizeof *sp);
    char *map = size ? mmap(NULL, size, PROT_READ, MAP_PRIVATE, fd, 0) : MAP_FAILED;
    if (map == MAP_FAILED)
        return -1;
    mrs_advise_hugepages(map, size); /* from disk: cached in 2 MiB pages (mat_io.c) */
    const size_t mid = mrs_csv_next_line(map, size, next + (size - next) / 2);
    *sp = (mrs_csv_split){.map = map, .size = size, .mid = mid};
    sp->half[0] = (mrs_csv_half){.text = map + next, .len = mid - next};
    sp->half[1] = (mrs_csv_half){.text = map + mid, .len = size - mid};
    mrs_run2(count_half, &sp->half[0], count_half, &sp->half[1]);
    return 0;
}

static void parse_half(void *arg) { mrs_csv_half_parse(arg); }

void mrs_csv_split_parse(mrs_csv_split *sp)
{
    mrs_run2(parse_half, &sp->half[0], parse_half, &sp->half[1]);
}

void mrs_csv_split_end(mrs_csv_split *sp)
{
    if (sp && sp->map) {
        munmap(sp->map, sp->size);
        sp->map = NULL;
    }
}

void *mrs_csv_columns(size_t nch, size_t rows, double **cols)
{
    const size_t huge = (size_t)2 << 20;
    /* each channel a whole number of cache lines */
    const size_t per = (rows + 7) / 8 * 8;
    if (rows > SIZE_MAX / sizeof(double) / 2 ||
        (nch && per > (SIZE_MAX - huge) / sizeof(double) / nch))
        return NULL;
    const size_t bytes = nch * per * sizeof(double);
    char *block = mrs_malloc(bytes + huge);
    if (!block)
        return NULL;
    char *at = (char *)(((uintptr_t)block + huge - 1) & ~(uintptr_t)(huge - 1));
    mrs_advise_hugepages(at, bytes + huge - (size_t)(at - block));
    for (size_t k = 0; k < nch; k++)
        cols[k] = (double *)(void *)(at + k * per * sizeof(double));
    return block;
}
