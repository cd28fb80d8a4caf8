/* Multi-input H1 estimate and multiple coherence (SPEC §5.7, eqs. 14, 15). */
#include "mrsusp/mimo_h1.h"

#include <complex.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_vector.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "welch_internal.h"

void mrs_h1_options_default(mrs_h1_options *opt)
{
    if (opt)
        opt->cond_max = 1e12;
}

void mrs_h1_result_free(mrs_h1_result *res)
{
    if (!res)
        return;
    mrs_free(res->f);
    mrs_free(res->H);
    mrs_free(res->coherence);
    mrs_free(res->cond);
    mrs_free(res->valid);
    mrs_free(res->psd_in);
    mrs_free(res->psd_out);
    mrs_free(res);
}

static mrs_h1_result *result_alloc(size_t m, size_t p, size_t nf)
{
    mrs_h1_result *r = mrs_calloc(1, sizeof *r);
    if (!r)
        return NULL;
    r->m = m;
    r->p = p;
    r->nf = nf;
    r->f = mrs_calloc(nf, sizeof *r->f);
    r->H = mrs_calloc(m * p * nf, sizeof *r->H); /* size checked by the caller */
    r->coherence = mrs_calloc(p * nf, sizeof *r->coherence);
    r->cond = mrs_calloc(nf, sizeof *r->cond);
    r->valid = mrs_calloc(nf, 1);
    r->psd_in = mrs_calloc(m * nf, sizeof *r->psd_in);
    r->psd_out = mrs_calloc(p * nf, sizeof *r->psd_out);
    if (!r->f || !r->H || !r->coherence || !r->cond || !r->valid || !r->psd_in || !r->psd_out) {
        mrs_h1_result_free(r);
        return NULL;
    }
    return r;
}

/* Element (i,j) of a GSL complex matrix / vector, through the raw storage so
 * that the code does not depend on how gsl_complex is defined. */
static void cm_set(gsl_matrix_complex *A, size_t i, size_t j, double complex v)
{
    double *d = A->data + 2 * (i * A->tda + j);
    d[0] = creal(v);
    d[1] = cimag(v);
}

static double complex cm_get(const gsl_matrix_complex *A, size_t i, size_t j)
{
    const double *d = A->data + 2 * (i * A->tda + j);
    return d[0] + I * d[1]; /* finite values: no CMPLX needed (clang lacks it) */
}

/* Bins [k0, k1) of mrs_h1_estimate with their own GSL workspace: the bins
 * are independent, so two halves run on both cores (mrs_run2) and give the
 * serial result. */
typedef struct {
    const mrs_welch *w;
    const size_t *inputs, *outputs;
    size_t m, p, nf, k0, k1, n_invalid;
    double cond_max;
    mrs_h1_result *r;
    int nomem;
} h1_bins_job;

/* Bin k of two inputs in closed form, S = [a b; conj(b) d] (GSL's general
 * eigensolver took most of the time of the two-input case): eigenvalues
 * (a+d)/2 -+ hypot((a-d)/2, |b|) for the condition number, then
 * H = S^-1 S_uY (eq. 14) with S^-1 = [d -b; -conj(b) a] / (l1 l2) and
 * γ² = Re(S_uY^H H) / S_YY (eq. 15). */
static void h1_bin2(h1_bins_job *j, const gsl_matrix_complex *S, size_t k)
{
    mrs_h1_result *r = j->r;
    const size_t p = j->p, nf = j->nf;
    const double a = creal(cm_get(S, 0, 0)), d = creal(cm_get(S, 1, 1));
    const double complex b = cm_get(S, 0, 1);
    const double rad = hypot(0.5 * (a - d), cabs(b)), mid = 0.5 * (a + d);
    const double lmin = mid - rad, lmax = mid + rad;
    const int singular = !(lmax > 0.0) || !(lmin > 0.0);
    r->cond[k] = singular ? INFINITY : lmax / lmin;
    if (singular || !(r->cond[k] <= j->cond_max)) {
        j->n_invalid++; /* H, γ² stay 0 */
        return;
    }
    r->valid[k] = 1;
    const double det = lmin * lmax;
    for (size_t q = 0; q < p; q++) {
        const double complex s0 = mrs_welch_cross_bin(j->w, j->inputs[0], j->outputs[q], k);
        const double complex s1 = mrs_welch_cross_bin(j->w, j->inputs[1], j->outputs[q], k);
        const double complex h0 = (d * s0 - b * s1) / det, h1 = (a * s1 - conj(b) * s0) / det;
        r->H[(0 * p + q) * nf + k] = h0;
        r->H[(1 * p + q) * nf + k] = h1;
        const double quad = creal(conj(s0) * h0 + conj(s1) * h1);
        const double syy = r->psd_out[q * nf + k];
        r->coherence[q * nf + k] = syy > 0.0 ? quad / syy : 0.0;
    }
}

static void h1_bins(void *arg)
{
    h1_bins_job *j = arg;
    const mrs_welch *w = j->w;
    const size_t *inputs = j->inputs, *outputs = j->outputs;
    const size_t m = j->m, p = j->p, nf = j->nf;
    mrs_h1_result *r = j->r;
    gsl_matrix_complex *S = gsl_matrix_complex_alloc(m, m);
    gsl_matrix_complex *V = gsl_matrix_complex_alloc(m, m);
    gsl_vector *lambda = gsl_vector_alloc(m);
    gsl_eigen_hermv_workspace *ws = gsl_eigen_hermv_alloc(m);
    j->nomem = !S || !V || !lambda || !ws;
    for (size_t k = j->k0; k < j->k1 && !j->nomem; k++) {
        /* S(f) = [⟨conj(U_a) U_b⟩], Hermitian (SPEC §5.7). */
        for (size_t a = 0; a < m; a++) {
            double saa = mrs_welch_auto_bin(w, inputs[a], k);
            r->psd_in[a * nf + k] = saa;
            cm_set(S, a, a, saa);
            for (size_t b = a + 1; b < m; b++) {
                double complex sab = mrs_welch_cross_bin(w, inputs[a], inputs[b], k);
                cm_set(S, a, b, sab);
                cm_set(S, b, a, conj(sab));
            }
        }
        for (size_t q = 0; q < p; q++)
            r->psd_out[q * nf + k] = mrs_welch_auto_bin(w, outputs[q], k);

        if (m == 2) {
            h1_bin2(j, S, k);
            continue;
        }
        if (gsl_eigen_hermv(S, lambda, V, ws) != GSL_SUCCESS) {
            r->cond[k] = INFINITY;
            j->n_invalid++;
            continue;
        }
        double lmin = INFINITY, lmax = -INFINITY;
        for (size_t i = 0; i < m; i++) {
            double l = gsl_vector_get(lambda, i);
            lmin = l < lmin ? l : lmin;
            lmax = l > lmax ? l : lmax;
        }
        int singular = !(lmax > 0.0) || !(lmin > 0.0);
        r->cond[k] = singular ? INFINITY : lmax / lmin;
        if (singular || !(r->cond[k] <= j->cond_max)) {
            j->n_invalid++; /* H, γ² stay 0 */
            continue;
        }
        r->valid[k] = 1;

        /* S = V Λ V^H, so H = V Λ^{-1} V^H S_uY (eq. 14) and
         * S_uY^H S^{-1} S_uY = Σ_i |v_i^H S_uY|² / λ_i (eq. 15). */
        for (size_t q = 0; q < p; q++) {
            double complex sv[MRS_H1_MAX_INPUTS], h[MRS_H1_MAX_INPUTS] = {0};
            for (size_t a = 0; a < m; a++)
                sv[a] = mrs_welch_cross_bin(w, inputs[a], outputs[q], k);
            double quad = 0.0;
            for (size_t i = 0; i < m; i++) {
                double complex z = 0.0;
                for (size_t a = 0; a < m; a++)
                    z += conj(cm_get(V, a, i)) * sv[a];
                double li = gsl_vector_get(lambda, i);
                quad += (creal(z) * creal(z) + cimag(z) * cimag(z)) / li;
                for (size_t b = 0; b < m; b++)
                    h[b] += cm_get(V, b, i) * (z / li);
            }
            for (size_t b = 0; b < m; b++)
                r->H[(b * p + q) * nf + k] = h[b];
            double syy = r->psd_out[q * nf + k];
            r->coherence[q * nf + k] = syy > 0.0 ? quad / syy : 0.0;
        }
    }
    if (ws)
        gsl_eigen_hermv_free(ws);
    if (lambda)
        gsl_vector_free(lambda);
    if (V)
        gsl_matrix_complex_free(V);
    if (S)
        gsl_matrix_complex_free(S);
}

mrs_status mrs_h1_estimate(const mrs_welch *w, const size_t *inputs, size_t m,
                           const size_t *outputs, size_t p, const mrs_h1_options *opt,
                           mrs_h1_result **out, mrs_error *err)
{
    mrs_error err_local; /* the prefixed errors below return the callee's code */
    err = mrs_error_or(err, &err_local);
    if (out)
        *out = NULL;
    if (!w || !inputs || !outputs || !out)
        return mrs_error_set(err, MRS_EINVAL, "h1: NULL argument");
    if (m == 0 || m > MRS_H1_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "h1: number of inputs m = %zu must be 1..%d", m,
                             MRS_H1_MAX_INPUTS);
    if (p == 0)
        return mrs_error_set(err, MRS_EINVAL, "h1: number of outputs must be >= 1");
    mrs_h1_options o;
    mrs_h1_options_default(&o);
    if (opt)
        o = *opt;
    if (!(o.cond_max >= 1.0) || !isfinite(o.cond_max))
        return mrs_error_set(err, MRS_EINVAL,
                             "h1: condition-number threshold cond_max = %g must be finite "
                             "and >= 1",
                             o.cond_max);
    for (size_t b = 0; b < m; b++)
        if (mrs_welch_check_channel(w, inputs[b], err) != MRS_OK)
            return mrs_error_prefix(err, "h1: input %zu: ", b);
    for (size_t q = 0; q < p; q++)
        if (mrs_welch_check_channel(w, outputs[q], err) != MRS_OK)
            return mrs_error_prefix(err, "h1: output %zu: ", q);

    mrs_library_init(); /* GSL must not abort */
    size_t nf = mrs_welch_nfreq(w);
    if (p > SIZE_MAX / sizeof(double complex) / m / nf)
        return mrs_error_set(err, MRS_ERANGE, "h1: %zu outputs x %zu bins is too large", p, nf);
    mrs_h1_result *r = result_alloc(m, p, nf);
    if (!r)
        return mrs_error_set(err, MRS_ENOMEM, "h1: out of memory (%zu inputs, %zu bins)", m, nf);
    memcpy(r->f, mrs_welch_freq(w), nf * sizeof *r->f);
    h1_bins_job lo = {.w = w, .inputs = inputs, .outputs = outputs, .m = m, .p = p, .nf = nf,
                      .k0 = 0, .k1 = nf / 2, .cond_max = o.cond_max, .r = r};
    h1_bins_job hi = lo;
    hi.k0 = nf / 2;
    hi.k1 = nf;
    mrs_run2(h1_bins, &lo, h1_bins, &hi);
    if (lo.nomem || hi.nomem) {
        mrs_h1_result_free(r);
        return mrs_error_set(err, MRS_ENOMEM, "h1: out of memory (%zu inputs, %zu bins)", m, nf);
    }
    r->n_invalid = lo.n_invalid + hi.n_invalid;
    *out = r;
    return MRS_OK;
}

mrs_status mrs_h1_from_signals(size_t n, double fs, const double *const *u, size_t m,
                               const double *const *y, size_t p,
                               const mrs_welch_options *wopt, const mrs_h1_options *opt,
                               mrs_h1_result **out, mrs_error *err)
{
    mrs_error err_local; /* the status of a failed create is read from it */
    err = mrs_error_or(err, &err_local);
    if (out)
        *out = NULL;
    if (!u || !y || !out)
        return mrs_error_set(err, MRS_EINVAL, "h1: NULL argument");
    if (m == 0 || m > MRS_H1_MAX_INPUTS)
        return mrs_error_set(err, MRS_EINVAL, "h1: number of inputs m = %zu must be 1..%d", m,
                             MRS_H1_MAX_INPUTS);
    if (p == 0 || p > SIZE_MAX - m)
        return mrs_error_set(err, MRS_EINVAL, "h1: number of outputs p = %zu must be >= 1", p);
    mrs_welch *w = mrs_welch_create(n, fs, m + p, wopt, err);
    if (!w)
        return err->code;
    size_t *idx = mrs_malloc((m + p) * sizeof *idx);
    mrs_status st = MRS_OK;
    if (!idx)
        st = mrs_error_set(err, MRS_ENOMEM, "h1: out of memory");
    for (size_t b = 0; st == MRS_OK && b < m; b++) {
        idx[b] = b;
        st = mrs_welch_execute(w, b, u[b], err);
        if (st != MRS_OK)
            mrs_error_prefix(err, "h1: input %zu: ", b);
    }
    for (size_t q = 0; st == MRS_OK && q < p; q++) {
        idx[m + q] = m + q;
        st = mrs_welch_execute(w, m + q, y[q], err);
        if (st != MRS_OK)
            mrs_error_prefix(err, "h1: output %zu: ", q);
    }
    if (st == MRS_OK)
        st = mrs_h1_estimate(w, idx, m, idx + m, p, opt, out, err);
    mrs_free(idx);
    mrs_welch_destroy(w);
    return st;
}
