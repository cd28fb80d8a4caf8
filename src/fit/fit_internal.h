/* Internal helpers of the fit module (SPEC §6). */
#ifndef MRS_FIT_INTERNAL_H
#define MRS_FIT_INTERNAL_H

#include <stddef.h>

#include "mrsusp/fit.h"
#include "mrsusp/core.h"

/* OpenMP pragmas that vanish without OpenMP (no -Wunknown-pragmas). */
#ifdef _OPENMP
#define MRS_OMP(...) _Pragma(#__VA_ARGS__)
#else
#define MRS_OMP(...)
#endif


/* A fitted key resolved to its members: byte offsets of the double fields
 * inside mrs_params, and their suffixed key names. */
typedef struct fit_key {
    size_t n;                                    /* members */
    size_t offset[MRS_FIT_MAX_MEMBERS];
    char member[MRS_FIT_MAX_MEMBERS][MRS_FIT_KEY_SIZE];
} fit_key;

/* Resolve @key (scalar, suffixed or group). MRS_ENOTFOUND naming it. */
mrs_status mrs_fit_resolve_key(const char *key, fit_key *out, mrs_error *err);

/* The field of @p at @offset. */
static inline double *fit_field(mrs_params *p, size_t offset)
{
    return (double *)(void *)((char *)p + offset);
}

#endif
