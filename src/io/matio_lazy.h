/* Private to the io module: matio loaded when a file needs it (issue 11).
 * Linked at start-up, Debian's matio brings HDF5 and, through it, 35 more
 * shared libraries (curl, gnutls, ...): 25 ms of every mrsusp process
 * before main, a quarter of what `identify` on a plain MAT file costs in
 * all. Plain v5 files are read and written without matio (mat5.c), CSV
 * never needs it; compressed files read, v7.3 and the matio fall-backs load
 * it on first use (dlopen of its soname, found at configure time). */
#ifndef MRS_IO_MATIO_LAZY_H
#define MRS_IO_MATIO_LAZY_H

#include <matio.h>

#include "mrsusp/status.h"

/* The matio functions mrsusp calls. */
typedef struct mrs_matio_api {
    mat_t *(*Open)(const char *name, int mode);
    mat_t *(*CreateVer)(const char *name, const char *hdr_str, enum mat_ft ver);
    int (*Close)(mat_t *mat);
    matvar_t *(*VarReadNextInfo)(mat_t *mat);
    matvar_t *(*VarRead)(mat_t *mat, const char *name);
    matvar_t *(*VarCreate)(const char *name, enum matio_classes class_type,
                           enum matio_types data_type, int rank, size_t *dims, void *data,
                           int opt);
    int (*VarWrite)(mat_t *mat, matvar_t *matvar, enum matio_compression compress);
    void (*VarFree)(matvar_t *matvar);
} mrs_matio_api;

/* matio, loaded once (thread-safe) with its log function silenced (the
 * default prints and may abort on Mat_Critical); NULL with MRS_EUNSUPPORTED
 * naming @p path, the library and the loader's reason when it cannot be
 * loaded. */
const mrs_matio_api *mrs_matio(const char *path, mrs_error *err);

/* The loader itself, for a given soname (tests: a missing library's
 * message): a fresh table in *api, or MRS_EUNSUPPORTED as above. */
mrs_status mrs_matio_load(const char *soname, const char *path, mrs_matio_api *api,
                          mrs_error *err);

#endif
