/* The report's tables as text (report_table.c builds them from the row and
 * column descriptors; reproduce_report.c writes them). Templates:
 * {N:spec} is the value v[N] (spec [+].P f|g|e, then optionally |unit,
 * printed only when the value is finite), {qN} and {pN} the quantity's and
 * the paper's numbers, {sN} a word, {t} a list; a non-finite number prints
 * as "n/a". Private to the report module. */
#ifndef MRSUSP_REPORT_TABLE_H
#define MRSUSP_REPORT_TABLE_H

#include <stddef.h>

#include "report_internal.h"

/* The numbers and words a getter takes from the result for one row. */
typedef struct row_vals {
    double v[12];       /* {0} .. {11}: the mrsusp cell's numbers, then the note's */
    double q[4];        /* {q0} ..: numbers in the quantity */
    const char *s[4];   /* {s0} ..: words */
    char t[400];        /* {t}: a list built by the getter */
    double dv[4];       /* the difference: dv[i] − ref[i], i < nd */
    double ref[4];      /* (the paper's numbers unless the getter sets them) */
    size_t nd;
    char d_text[128];   /* the difference, when it is a verdict (diff kind D_TEXT) */
    unsigned flags;     /* which parts of the note apply */
    int na;             /* the mrsusp cell is "n/a" (nothing found) */
    int absent;         /* the row's step did not run */
} row_vals;

/* One row of the table as text. */
typedef struct row {
    const char *section;
    char quantity[128];
    char paper[128];
    char mrsusp[512];
    char diff[400];
    char note[640];
} row;

typedef struct table {
    row *r;
    size_t n, cap;
} table;

/* @p tmpl with its placeholders filled from @p v and the paper's numbers. */
void report_expand(char *out, size_t cap, const char *tmpl, const row_vals *v,
                   const double *paper);

/* The side-by-side table of @p res into @p t (t->cap rows at most; that
 * capacity, report_table_capacity(), holds every row). */
void report_build_table(const mrs_reproduce_result *res, table *t);
size_t report_table_capacity(void);

/* DIR/rel + ext is a regular file. */
int report_file_exists(const char *dir, const char *rel, const char *ext);

/* The experiments table: its columns (a header and a template over
 * report_case_values) and the values of case k ({t}: its outputs in @p dir). */
typedef struct report_column {
    const char *header;
    const char *cell; /* template over report_case_values */
} report_column;
extern const report_column REPORT_COLUMNS[];
extern const size_t REPORT_N_COLUMNS;
void report_case_values(const mrs_reproduce_result *res, int k, const char *dir, row_vals *v);

#endif
