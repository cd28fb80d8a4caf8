/* Private to the io module: MAT v5 without matio for the plain case (issue
 * 11): uncompressed (or zlib, channels compressed in parallel) files of
 * double column vectors and char rows, written and read straight from and
 * into the recording's arrays. mat_io.c decides when it applies and falls
 * back to matio otherwise. */
#ifndef MRS_IO_MAT5_H
#define MRS_IO_MAT5_H

#include <stddef.h>
#include <stdio.h>
#include <stdint.h>
#include <sys/types.h>

#include "mrsusp/recording.h"
#include "mrsusp/status.h"

/* MAT v5 data types and array classes used here (MAT-file format, Level 5). */
enum {
    MRS_MI_INT8 = 1,
    MRS_MI_INT32 = 5,
    MRS_MI_UINT32 = 6,
    MRS_MI_DOUBLE = 9,
    MRS_MI_MATRIX = 14,
    MRS_MI_COMPRESSED = 15,
    MRS_MI_UTF8 = 16
};
enum { MRS_MX_CHAR = 4, MRS_MX_DOUBLE = 6 };

/* One variable to write: a double matrix rows × cols (column-major) or a
 * char row vector of nbytes UTF-8 bytes (cols = nbytes, as matio writes). */
typedef struct mrs_mat5_var {
    const char *name; /* 1..63 characters */
    int cls;          /* MRS_MX_DOUBLE or MRS_MX_CHAR */
    size_t rows, cols;
    const void *data;
    size_t nbytes;    /* bytes of data */
} mrs_mat5_var;

/* Non-zero when this host writes and reads v5 natively (little-endian). */
int mrs_mat5_native(void);

/* Write a whole MAT v5 file at @p file (created or truncated): header, then
 * the variables in order, each as matio writes it (so the elements are the
 * same bytes), uncompressed or (compress, when built with zlib) each
 * variable zlib-compressed, two at a time in parallel. @p path names the
 * destination in messages. MRS_EIO on a failed write, MRS_ERANGE when a
 * variable exceeds v5's 32-bit sizes, MRS_EUNSUPPORTED for compress without
 * zlib. */
mrs_status mrs_mat5_write(const char *file, const char *path, const mrs_mat5_var *vars, size_t n,
                          int compress, mrs_error *err);

/* Non-zero when mrs_mat5_write can compress (built with zlib). */
int mrs_mat5_can_compress(void);

/* One top-level variable of a plain file, as mrs_mat5_scan found it. */
typedef struct mrs_mat5_item {
    char name[64];
    int cls;          /* MRS_MX_DOUBLE or MRS_MX_CHAR */
    size_t rows, cols;
    int data_type;    /* MRS_MI_DOUBLE (double) or MRS_MI_UTF8 (char) */
    off_t data_at;    /* file offset of the data */
    size_t nbytes;    /* bytes of data */
} mrs_mat5_item;

/*
 * Walk the file open on @p fd (@p size bytes). Returns 1 when it is plain:
 * a little-endian v5 header, then only uncompressed 2-D, real, unflagged
 * miMATRIX elements of class double stored as miDOUBLE or char stored as
 * miUTF8, every size consistent, names of 1..63 bytes without NUL and
 * without repeats, nothing after the last element; *items (mrs_malloc,
 * caller frees) then lists them in file order. Returns 0 for anything else
 * (the caller uses matio, whose messages name what is wrong), -1 with
 * errno on a read error or when out of memory. @p map: the file mapped
 * whole (its headers are then read from it: the page cache gets 2 MiB pages
 * where the mapping is advised so, which reads would have cut into small
 * ones), or NULL.
 */
int mrs_mat5_scan(int fd, off_t size, const void *map, mrs_mat5_item **items, size_t *n);

/* Map the pages of [p, p + bytes) of a file mapping in one call (Linux
 * MADV_POPULATE_READ; advice only, nothing elsewhere): a page at a time,
 * as touching them would, costs a fault per few pages. */
void mrs_io_populate(const void *p, size_t bytes);

/* MRS_EFORMAT naming @p path when the v5 file open on @p f ends inside an
 * element, or holds a top-level element that is no variable (a truncated or
 * short-written file, which matio reads as fewer variables); MRS_OK for
 * whatever is not v5 (matio decides). *count (may be NULL): the top-level
 * elements. Moves the file position. */
mrs_status mrs_mat5_check_complete(FILE *f, const char *path, size_t *count, mrs_error *err);

/* Read @p nbytes at @p at into @p dst (all of them, or -1 with errno;
 * a short file gives EIO). */
int mrs_mat5_pread_all(int fd, void *dst, size_t nbytes, off_t at);

#endif
