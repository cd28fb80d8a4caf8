/* Private to the io module: a large CSV file's data rows parsed in two
 * halves, one on each core, straight from the file's mapping (issue 11).
 *
 * A half only vouches for what the fast path would take as it is: plain
 * rows of exactly nf numeric cells, no quote, no blank or '#' line, no
 * missing value, the sample-rate column empty or equal to the first row's.
 * At the first line that is anything else it stops; the reader then goes on
 * from that line itself, so every message, line number and missing-value
 * rule stays the serial reader's (csv_read.c). */
#ifndef MRS_IO_CSV_SPLIT_H
#define MRS_IO_CSV_SPLIT_H

#include <stddef.h>
#include <sys/types.h>

/* A column the caller does not want (mrs_io_options.channels): read past,
 * whatever it holds (a comment column, an empty cell of an unused channel). */
#define CSV_SKIP (-2L)

typedef struct mrs_csv_half {
    /* in: the text [text, text + len) starts at a line start */
    const char *text;
    size_t len;
    size_t nf;                   /* fields per line (the header's) */
    const long *map;             /* field -> channel, -1: not a channel, CSV_SKIP */
    long fs_field, trail_field;  /* the sample-rate and trailing empty fields, or -1 */
    double fs_col;               /* the sample-rate column's value on the first row */
    char delim, dec;             /* field delimiter and decimal mark */
    double *const *data;         /* the channels' arrays, rows row0 .. row0 + cap - 1 free */
    size_t row0, cap;
    /* out */
    size_t rows; /* rows parsed, each one line */
    size_t stop; /* offset in text of the first line not parsed (len: all) */
} mrs_csv_half;

/* Parse as much of the half as it vouches for (see above); thread-safe for
 * halves writing different rows. */
void mrs_csv_half_parse(mrs_csv_half *h);

/* The file mapped and cut in two at the line nearest the middle of what
 * follows offset next (the second data row): half[0] is [next, mid),
 * half[1] is [mid, size). Each half's text, len and cap (its lines) are
 * set; the reader fills in the rest and parses both with
 * mrs_csv_split_parse. */
typedef struct mrs_csv_split {
    char *map; /* the file, mapped read-only; NULL: none */
    size_t size, mid; /* the file's bytes; where half[1] starts */
    mrs_csv_half half[2];
} mrs_csv_split;

/* Map @p fd (@p size bytes) and count both halves' lines at once, one on
 * each core; 0, or -1 when the file cannot be mapped (nothing to end). */
int mrs_csv_split_begin(mrs_csv_split *sp, int fd, size_t size, size_t next);

/* Both halves parsed at once, one on each core (one after the other when no
 * thread starts). */
void mrs_csv_split_parse(mrs_csv_split *sp);

/* The mapping gone (the halves' results stay); NULL-safe, idempotent. */
void mrs_csv_split_end(mrs_csv_split *sp);

/* Storage for @p nch channels of @p rows samples in one allocation
 * (mrs_malloc; free the returned block with mrs_free): cols[k] is channel
 * k, the first at a 2 MiB boundary, the block advised huge. A new process
 * writing 90 MB of fresh memory faults it in 4 KiB pages otherwise, each
 * costing microseconds on a virtual machine (bench/README.md). NULL when
 * out of memory. */
void *mrs_csv_columns(size_t nch, size_t rows, double **cols);

/* One decimal cell with decimal mark @p dec (',' or '.'): mrs_io_parse_number
 * after the mark is made a point; a point in a decimal-comma cell is
 * MRS_NUM_INVALID (a thousands separator?). */
int mrs_csv_parse_cell(const char *s, size_t len, char dec, double *v);

/* Start of the line after the first '\n' at or after text + at (len: none). */
size_t mrs_csv_next_line(const char *text, size_t len, size_t at);

/* Lines in [text, text + len): its '\n's, plus one for a last line without. */
size_t mrs_csv_count_lines(const char *text, size_t len);

#endif
