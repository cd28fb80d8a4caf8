/* A path model from an FRF table (frf.h): the bins the table vouches for,
 * fitted, and the model held against the linearised vehicle (SPEC §10). */
#include <complex.h>
#include <math.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/spath.h"

typedef struct path_bins {
    size_t n;
    double *f, *coh;
    double complex *H, *H_lin;
    unsigned char *use;
    double *hr, *hi;
} path_bins;

static void path_bins_free(path_bins *pb)
{
    mrs_free(pb->f);
    mrs_free(pb->coh);
    mrs_free(pb->H);
    mrs_free(pb->H_lin);
    mrs_free(pb->use);
    mrs_free(pb->hr);
    mrs_free(pb->hi);
}

static mrs_status path_bins_of(const mrs_frf *t, size_t o, size_t b, path_bins *pb,
                               mrs_error *err)
{
    memset(pb, 0, sizeof *pb);
    const size_t nf = t->nf;
    pb->f = mrs_malloc(nf * sizeof *pb->f);
    pb->coh = mrs_malloc(nf * sizeof *pb->coh);
    pb->H = mrs_malloc(nf * sizeof *pb->H);
    pb->H_lin = mrs_malloc(nf * sizeof *pb->H_lin);
    pb->use = mrs_malloc(nf);
    pb->hr = mrs_malloc(2 * nf * sizeof *pb->hr);
    pb->hi = mrs_malloc(2 * nf * sizeof *pb->hi);
    if (!pb->f || !pb->coh || !pb->H || !pb->H_lin || !pb->use || !pb->hr || !pb->hi)
        return mrs_error_set(err, MRS_ENOMEM, "path %s: out of memory", t->input_names[b]);
    for (size_t k = 0; k < nf; k++) {
        if (!(t->f[k] > 0.0))
            continue; /* the DC bin: removed with the static loads, no path estimate */
        const size_t i = pb->n++;
        pb->f[i] = t->f[k];
        pb->H[i] = t->H[mrs_frf_index(t, o, b, k)];
        pb->coh[i] = t->coherence ? t->coherence[o * nf + k] : NAN;
        pb->use[i] = t->valid[k] && !t->removed[k] && cabs(pb->H[i]) > 0.0;
    }
    return MRS_OK;
}

mrs_status mrs_spath_fit_frf(const mrs_frf *t, size_t o, size_t b, const mrs_spath_options *opt,
                             const mrs_linear_model *lm, int side, mrs_spath_model *model,
                             mrs_spath_fit_report *report, mrs_spath_errors *vs_linear,
                             mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (vs_linear)
        memset(vs_linear, 0, sizeof *vs_linear);
    if (!t || !model || !report || (lm && !vs_linear))
        return mrs_error_set(err, MRS_EINVAL, "path model: NULL argument");
    if (o >= t->p || b >= t->m)
        return mrs_error_set(err, MRS_EINVAL, "path model: output %zu or input %zu outside the "
                             "table's %zu outputs, %zu inputs", o, b, t->p, t->m);
    mrs_spath_options so;
    if (opt)
        so = *opt;
    else
        mrs_spath_options_default(&so);
    if (!so.name)
        so.name = t->input_names[b];
    path_bins pb;
    mrs_status st = path_bins_of(t, o, b, &pb, err);
    const int have_coh = !st && pb.n && isfinite(pb.coh[0]);
    if (!st)
        st = mrs_spath_fit(pb.f, pb.H, pb.use, have_coh ? pb.coh : NULL, pb.n, &so, model,
                           report, err);
    if (!st && lm && (side == 0 || side == 1)) {
        st = mrs_linear_model_frf(lm, pb.f, pb.n, pb.hr, pb.hi, err);
        for (size_t k = 0; !st && k < pb.n; k++)
            pb.H_lin[k] = pb.hr[2 * k + (size_t)side] + I * pb.hi[2 * k + (size_t)side];
        if (!st)
            st = mrs_spath_evaluate(model, pb.f, pb.H_lin, pb.use, NULL, pb.n, &so, vs_linear,
                                    err);
        if (st)
            mrs_spath_fit_report_free(report);
    }
    path_bins_free(&pb);
    return st;
}
