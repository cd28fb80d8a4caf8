/* Private helpers shared by the io sources. */
#ifndef MRS_IO_INTERNAL_H
#define MRS_IO_INTERNAL_H

#include <stddef.h>

#include "mrsusp/io.h"

/** Result of mrs_io_parse_number. */
enum {
    MRS_NUM_OK = 0,
    MRS_NUM_EMPTY,     /* only blanks */
    MRS_NUM_INVALID,   /* not a decimal number */
    MRS_NUM_NONFINITE, /* nan / inf spelled out */
    MRS_NUM_OVERFLOW,  /* beyond the double range */
    MRS_NUM_NOMEM      /* allocation failed (numbers over 127 characters only) */
};

/**
 * Parse the decimal number in [s, s+len) (blanks around it allowed), exactly:
 * the result is the correctly rounded double. Plain numbers of <= 19 digits with
 * a small exponent take Clinger's fast path (one exact-operand IEEE multiply or
 * divide is correctly rounded); up to 19 digits with |exponent| <= 27 use one
 * x87 extended-precision operation with a double-rounding guard (numparse.c);
 * everything else goes to strtod (glibc's is correctly rounded). Hexadecimal floats are refused. Expects LC_NUMERIC "C".
 */
int mrs_io_parse_number(const char *s, size_t len, double *out);

/**
 * The decimal number that starts right at @p p (no blank before it), read
 * no further than @p e and no further than it goes: the end of it, with its
 * value in *out, when it is well formed and a fast path converts it (as
 * mrs_io_parse_number would: the same double). NULL otherwise: then nothing
 * is decided, and the caller delimits the cell and asks mrs_io_parse_number.
 * For a reader that walks a line cell by cell without looking for each
 * delimiter first (csv_split.c).
 */
const char *mrs_io_parse_plain(const char *p, const char *e, double *out);

/** @p size − 1 random letters and digits and a NUL into @p out, for temporary
 *  names; @p salt (any address of the caller's) separates concurrent callers. */
void mrs_io_random_letters(char *out, size_t size, const void *salt);

/** Fill defaults into *dst from opt (NULL = defaults). */
void mrs_io_options_resolve(const mrs_io_options *opt, mrs_io_options *dst);

/** Relative agreement test for two sample rates. */
int mrs_io_fs_agree(double a, double b, double rel);

/* Non-zero when @p name (its first @p n bytes) is an entry of the
 * comma-separated @p list (mrs_io_options.channels; NULL: none). */
int mrs_io_listed(const char *list, const char *name, size_t n);

/** Strictly increasing, uniform t (see io.h), the column @p name. Returns
 *  MRS_OK and *fs_t, or an error naming the column and the sample via
 *  @p where (formats the location). */
typedef void (*mrs_io_where_fn)(void *ctx, size_t sample, char *buf, size_t size);
mrs_status mrs_io_check_time(const double *t, size_t n, const char *src, const char *name,
                             mrs_io_where_fn where, void *ctx, double *fs_t, mrs_error *err);

/** Combine the sample-rate sources (SPEC §11): @p given[k] > 0 for the k-th
 *  explicit source named names[k]; t-derived @p fs_t (0 if none) with its
 *  tolerance. *fs = result. */
mrs_status mrs_io_choose_fs(const char *src, const double *given, const char *const *names,
                            size_t ng, double fs_t, size_t n_t, double *fs, mrs_error *err);

/**
 * What every reader ends with, on the recording it built (provisional fs):
 * the units given in the options, the conversion to SI (unless keep_units),
 * missing samples (the policy), the time column (o->time_channel or "t":
 * uniform, its rate, t0 = its first sample) and the sample rate from the
 * @p ng explicit sources (mrs_io_choose_fs). @p where names sample i for
 * messages (in the reader's own numbering). @p finite_known: the reader has
 * seen every sample finite already (a pass over the whole recording less).
 */
mrs_status mrs_io_finish(mrs_recording *rec, const mrs_io_options *o, const double *given,
                         const char *const *names, size_t ng, mrs_io_where_fn where, void *wctx,
                         int finite_known, mrs_error *err);

/* 1 when @p dir is an output folder being staged (mrs_output_dir, folder.c):
 * its commit syncs every file in it, so the files need not sync themselves. */
int mrs_io_in_staging(const char *dir);

/* fsync of folder @p path (a rename in it made durable); failures ignored:
 * not worth failing the results that are already written (folder.c). */
void mrs_io_sync_dir(const char *path);

/* Give a large file's stream a 2 MiB buffer (atomic.c: why); 0 or -1. */
int mrs_atomic_file_big_buffer(mrs_atomic_file *af);

#endif
