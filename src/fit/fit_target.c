/* The target |H| of a fit (SPEC §6): from an FRF table (frf.h), read from a
 * frf.csv or made from the recording's own identification. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fit_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/fit.h"
#include "mrsusp/frf.h"

void mrs_fit_target_free(mrs_fit_target *t)
{
    if (!t)
        return;
    mrs_free(t->f);
    mrs_free(t->absH);
    mrs_free(t->valid);
    mrs_free(t->source);
    mrs_free(t);
}

/* The table's output the fit compares with: the only one, else the one
 * named as the pipeline's output. */
static mrs_status pick_output(const mrs_frf *t, const mrs_fit_settings *s, const char *src,
                              size_t *o, mrs_error *err)
{
    *o = 0;
    if (t->p == 1)
        return MRS_OK;
    for (size_t j = 0; j < t->p; j++)
        if (s->ident.output && strcmp(t->output_names[j], s->ident.output) == 0) {
            *o = j;
            return MRS_OK;
        }
    return mrs_error_set(err, MRS_EFORMAT, "%s: the table has %zu outputs, none named '%s'", src,
                         t->p, s->ident.output ? s->ident.output : "");
}

/* Path b of the fit is the table's input named ident.inputs[b], else the
 * b-th input of the table that no path took by name (fit.h). */
static mrs_status map_inputs(const mrs_frf *t, const mrs_fit_settings *s, const char *src,
                             long *col, mrs_error *err)
{
    const size_t m = s->ident.n_inputs;
    for (size_t b = 0; b < m; b++) {
        col[b] = -1;
        for (size_t j = 0; j < t->m; j++)
            if (s->ident.inputs[b] && strcmp(t->input_names[j], s->ident.inputs[b]) == 0)
                col[b] = (long)j;
    }
    for (size_t j = 0, nth = 0; j < t->m; j++, nth++) {
        if (nth >= m || col[nth] >= 0)
            continue;
        int used = 0;
        for (size_t b = 0; b < m; b++)
            used |= col[b] == (long)j;
        if (!used)
            col[nth] = (long)j;
    }
    for (size_t b = 0; b < m; b++)
        if (col[b] < 0)
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: no column 'absH_%s' (nor a %zu-th absH_* column) for path "
                                 "%zu",
                                 src, s->ident.inputs[b] ? s->ident.inputs[b] : "", b + 1, b + 1);
    return MRS_OK;
}

mrs_status mrs_fit_target_from_frf(const mrs_frf *t, const mrs_fit_settings *s,
                                   mrs_fit_target **out, mrs_error *err)
{
    if (!t || !s || !out)
        return mrs_error_set(err, MRS_EINVAL, "fit target: NULL argument");
    *out = NULL;
    if (s->ident.n_inputs < 1 || s->ident.n_inputs > MRS_IDENT_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "fit target: 1 to %d paths", MRS_IDENT_MAX_INPUTS);
    const char *src = t->source ? t->source : "target";
    const size_t m = s->ident.n_inputs, nf = t->nf;
    size_t o = 0;
    long col[MRS_IDENT_MAX_INPUTS];
    mrs_status st = pick_output(t, s, src, &o, err);
    if (!st)
        st = map_inputs(t, s, src, col, err);
    if (st)
        return st;
    size_t in_band = 0;
    for (size_t k = 0; k < nf; k++)
        if (t->f[k] >= s->f_lo && t->f[k] <= s->f_hi && t->valid[k])
            in_band++;
    if (in_band == 0)
        return mrs_error_set(err, MRS_ERANGE,
                             "%s: target FRF has no valid frequency in the fitted band %g-%g Hz "
                             "(it covers %g-%g Hz)",
                             src, s->f_lo, s->f_hi, t->f[0], t->f[nf - 1]);
    mrs_fit_target *g = mrs_calloc(1, sizeof *g);
    if (g) {
        g->m = m;
        g->nf = nf;
        g->f = mrs_malloc(nf * sizeof *g->f);
        g->absH = mrs_malloc(m * nf * sizeof *g->absH);
        g->valid = mrs_malloc(nf);
        g->source = mrs_strdup(src);
    }
    if (!g || !g->f || !g->absH || !g->valid || !g->source) {
        mrs_fit_target_free(g);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    memcpy(g->f, t->f, nf * sizeof *g->f);
    memcpy(g->valid, t->valid, nf);
    for (size_t b = 0; b < m; b++)
        for (size_t k = 0; k < nf; k++)
            g->absH[b * nf + k] = cabs(t->H[mrs_frf_index(t, o, (size_t)col[b], k)]);
    *out = g;
    return MRS_OK;
}

mrs_status mrs_fit_target_read(const char *path, const mrs_fit_settings *s, mrs_fit_target **out,
                               mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!path || !s || !out)
        return mrs_error_set(err, MRS_EINVAL, "fit target: NULL argument");
    *out = NULL;
    if (s->ident.n_inputs < 1 || s->ident.n_inputs > MRS_IDENT_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "fit target: 1 to %d paths", MRS_IDENT_MAX_INPUTS);
    mrs_frf *t = NULL;
    mrs_status st = mrs_frf_read(path, &t, err);
    if (st == MRS_ENOTFOUND) /* a target file that cannot be opened is an I/O error (fit.h) */
        st = err->code = MRS_EIO;
    if (!st)
        st = mrs_fit_target_from_frf(t, s, out, err);
    mrs_frf_free(t);
    return st;
}
