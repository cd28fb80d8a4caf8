/* Private to the io module: the second half of a large CSV file parsed on
 * a second core while the reader goes through the first (issue 11).
 *
 * The half only vouches for what the fast path would take as it is: plain
 * rows of exactly nf numeric cells, no quote, no blank or '#' line, no
 * missing value, the sample-rate column empty or equal to the first row's.
 * At the first line that is anything else it stops; the reader then goes on
 * from that line itself, so every message, line number and missing-value
 * rule stays the serial reader's (csv_read.c). */
#ifndef MRS_IO_CSV_SPLIT_H
#define MRS_IO_CSV_SPLIT_H

#include <stddef.h>

typedef struct mrs_csv_half {
    /* in: the text [text, text + len) starts at a line start */
    const char *text;
    size_t len;
    size_t nf;                   /* fields per line (the header's) */
    const long *map;             /* field -> channel, -1: not a channel */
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

/* One decimal cell with decimal mark @p dec (',' or '.'): mrs_io_parse_number
 * after the mark is made a point; a point in a decimal-comma cell is
 * MRS_NUM_INVALID (a thousands separator?). */
int mrs_csv_parse_cell(const char *s, size_t len, char dec, double *v);

/* Start of the line after the first '\n' at or after text + at (len: none). */
size_t mrs_csv_next_line(const char *text, size_t len, size_t at);

/* Lines in [text, text + len): its '\n's, plus one for a last line without. */
size_t mrs_csv_count_lines(const char *text, size_t len);

#endif
