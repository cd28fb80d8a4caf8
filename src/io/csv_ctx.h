/* Private to the io module: the CSV reader's state, shared by the line by
 * line reader (csv_read.c) and the metadata and header lines (csv_header.c). */
#ifndef MRS_IO_CSV_CTX_H
#define MRS_IO_CSV_CTX_H

#include <csv.h>
#include <stddef.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/status.h"
#include "csv_split.h"

typedef struct kv {
    char *key, *value;
} kv;

typedef struct ctx {
    const char *src;
    mrs_io_options o;
    mrs_error *err;
    mrs_status st;
    size_t lineno;
    const char *line;
    size_t linelen;
    /* header */
    int in_header;
    char **hf;
    size_t nhf, caphf;
    size_t nf;    /* fields per line */
    long *map;    /* field -> channel, -1 = dropped, CSV_SKIP = not wanted */
    long fs_field, trail_field, t_ch;
    char **names, **units;
    size_t nch;
    /* data */
    double **data;
    void *block; /* when set, data[k] are views into it (mrs_csv_columns) */
    size_t n, cap, first_data_line;
    double fs_col;
    size_t fs_col_line;
    size_t fi;
    int row_ended;
    size_t cut_line; /* the last line, when the file ends without its line end */
    /* metadata */
    kv *md;
    size_t nmd, capmd;
    double fs_meta;
    size_t fs_meta_line;
    /* dialect */
    char delim;        /* ',', ';' or '\t' */
    char dec;          /* '.' or ','; 0 until the first data row decides */
    const char *tname; /* name of the time column */
} ctx;

static inline int is_blank(char c) { return c == ' ' || c == '\t'; }

static inline void trim(const char **s, size_t *len)
{
    while (*len && is_blank(**s)) {
        (*s)++;
        (*len)--;
    }
    while (*len && is_blank((*s)[*len - 1]))
        (*len)--;
}

static inline char *dupn(const char *s, size_t n)
{
    char *d = mrs_malloc(n + 1);
    if (d) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

/* 1-based byte column where field j starts (quotes respected). */
size_t mrs_csv_field_col(const char *line, size_t len, size_t j, char delim);

/* 1-based column where field j of the current line starts. */
static inline size_t field_col(const ctx *c, size_t j)
{
    return mrs_csv_field_col(c->line, c->linelen, j, c->delim);
}

/* First control byte (other than tab) in s[0..len), or NULL. */
const char *mrs_csv_find_ctrl(const char *s, size_t len);

/* The binary-data error for the control byte at @p at of the current line. */
mrs_status mrs_csv_fail_ctrl(ctx *c, const char *at);

/* The current line through libcsv (strict): its fields to the header or to
 * the data cells; quoting errors with their column. */
mrs_status mrs_csv_parse_quoted(ctx *c, struct csv_parser *p);

/* A `# key = value` line: the sample rate, another metadata entry, or a
 * plain comment. */
mrs_status mrs_csv_meta_line(ctx *c);

/* The header line: delimiter, channel names and units, the sample-rate,
 * time and trailing fields, every column's fate (c->map). */
mrs_status mrs_csv_header_line(ctx *c, struct csv_parser *p);

/* The decimal mark, decided on the first data row. */
void mrs_csv_choose_decimal(ctx *c);

/* The line after the header as a row of units (`s,kN,mm`, or `[s],[kN]`):
 * 1 when every field is empty or a unit mrsusp converts and one is not
 * empty (the units then go to the channels the header left without one),
 * 0 when it is no such row (data), -1 on an error (set). */
int mrs_csv_units_row(ctx *c);

#endif
