/* IIR fit of a secondary path (SPEC §10): Levy's linearised least squares,
 * Sanathanan–Koerner iterations, stabilisation, all in polynomial bases that
 * are orthonormal on the fit bins (spath.h explains why the monomial basis
 * cannot be used at 500 Hz). */
#include <complex.h>
#include <math.h>
#include <string.h>

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_permutation.h>

#include "mrsusp/alloc.h"
#include "spath_internal.h"

/* A leading basis coefficient below this fraction of the coefficient norm is
 * rounding noise: the polynomial's degree is one less (a zero at z = ∞). */
#define DEGREE_DROP_REL 1e-14
/* Finite zeros beyond this radius are taken as zeros at z = ∞ (the factor
 * (1 − z_i u) is −z_i u to 1e-10 relative). */
#define ZERO_INF_RADIUS 1e10
/* Arnoldi breakdown: the new direction has no length left (|z q_j| = 1). */
#define ARNOLDI_BREAKDOWN 1e-13

struct spath_iir_ws {
    size_t K, nmax;
    double complex *QB, *QA; /* K × (nmax + 1), column j at j·K */
    double *HB, *HA;         /* (nmax + 1) × nmax recurrence, row-major */
    double *lcB, *lcA;       /* leading coefficients of the basis polynomials */
    double *WB, *WA, *Aabs;  /* K */
    double complex *G, *Hm, *Hprev, *Aval; /* K */
    double *X, *y, *res;     /* 2K × (2 nmax + 1), 2K, 2K */
    double *tau, *norm, *x, *work;
    size_t *perm;
    double *M;               /* nmax × nmax */
};

void spath_iir_ws_destroy(spath_iir_ws *ws)
{
    if (!ws)
        return;
    void *p[] = {ws->QB, ws->QA, ws->HB, ws->HA, ws->lcB, ws->lcA, ws->WB, ws->WA, ws->Aabs,
                 ws->G, ws->Hm, ws->Hprev, ws->Aval, ws->X, ws->y, ws->res, ws->tau, ws->norm,
                 ws->x, ws->work, ws->perm, ws->M};
    for (size_t i = 0; i < sizeof p / sizeof p[0]; i++)
        mrs_free(p[i]);
    mrs_free(ws);
}

spath_iir_ws *spath_iir_ws_create(size_t K, size_t nmax, mrs_error *err)
{
    spath_iir_ws *ws = mrs_calloc(1, sizeof *ws);
    if (!ws) {
        mrs_error_set(err, MRS_ENOMEM, "spath IIR fit: out of memory");
        return NULL;
    }
    ws->K = K;
    ws->nmax = nmax;
    size_t nq = K * (nmax + 1), nh = (nmax + 1) * (nmax ? nmax : 1), p = 2 * nmax + 1;
    ws->QB = mrs_malloc(nq * sizeof *ws->QB);
    ws->QA = mrs_malloc(nq * sizeof *ws->QA);
    ws->HB = mrs_calloc(nh, sizeof *ws->HB);
    ws->HA = mrs_calloc(nh, sizeof *ws->HA);
    ws->lcB = mrs_malloc((nmax + 1) * sizeof *ws->lcB);
    ws->lcA = mrs_malloc((nmax + 1) * sizeof *ws->lcA);
    ws->WB = mrs_malloc(K * sizeof *ws->WB);
    ws->WA = mrs_malloc(K * sizeof *ws->WA);
    ws->Aabs = mrs_malloc(K * sizeof *ws->Aabs);
    ws->G = mrs_malloc(K * sizeof *ws->G);
    ws->Hm = mrs_malloc(K * sizeof *ws->Hm);
    ws->Hprev = mrs_malloc(K * sizeof *ws->Hprev);
    ws->Aval = mrs_malloc(K * sizeof *ws->Aval);
    ws->X = mrs_malloc(2 * K * p * sizeof *ws->X);
    ws->y = mrs_malloc(2 * K * sizeof *ws->y);
    ws->res = mrs_malloc(2 * K * sizeof *ws->res);
    ws->tau = mrs_malloc(p * sizeof *ws->tau);
    ws->norm = mrs_malloc(p * sizeof *ws->norm);
    ws->x = mrs_malloc(p * sizeof *ws->x);
    ws->work = mrs_malloc(3 * p * sizeof *ws->work);
    ws->perm = mrs_malloc(p * sizeof *ws->perm);
    ws->M = mrs_malloc((nmax ? nmax * nmax : 1) * sizeof *ws->M);
    if (!ws->QB || !ws->QA || !ws->HB || !ws->HA || !ws->lcB || !ws->lcA || !ws->WB ||
        !ws->WA || !ws->Aabs || !ws->G || !ws->Hm || !ws->Hprev || !ws->Aval || !ws->X ||
        !ws->y || !ws->res || !ws->tau || !ws->norm || !ws->x || !ws->work || !ws->perm ||
        !ws->M) {
        spath_iir_ws_destroy(ws);
        mrs_error_set(err, MRS_ENOMEM, "spath IIR fit: out of memory");
        return NULL;
    }
    return ws;
}

/* ---- orthonormal polynomial bases -------------------------------------------- */

/* <u, v> = Σ W_k Re(conj(u_k) v_k): half the inner product, on the point set
 * {z_k} ∪ {conj z_k}, of two polynomials with real coefficients. */
static double ip(const double complex *u, const double complex *v, const double *W, size_t K)
{
    double s = 0.0;
    for (size_t k = 0; k < K; k++)
        s += W[k] * (creal(u[k]) * creal(v[k]) + cimag(u[k]) * cimag(v[k]));
    return s;
}

/*
 * Weighted Arnoldi (Stieltjes) on the points z_k: q_0..q_n orthonormal in
 * <·,·> (values Q[j·K + k] = q_j(z_k)), real-coefficient polynomials of
 * degree j with leading coefficients lc[j], and the recurrence
 * z q_j = Σ_{i ≤ j+1} H[i·ldh + j] q_i. Classical Gram–Schmidt twice (CGS2)
 * keeps the columns orthonormal to rounding. Returns −1 at a breakdown (fewer
 * distinct points than the degree needs).
 */
static int arnoldi(const double complex *z, const double *W, size_t K, size_t n,
                   double complex *Q, double *H, size_t ldh, double *lc)
{
    double b0 = 0.0;
    for (size_t k = 0; k < K; k++)
        b0 += W[k];
    b0 = sqrt(b0);
    if (!(b0 > 0.0) || !isfinite(b0))
        return -1;
    for (size_t k = 0; k < K; k++)
        Q[k] = 1.0 / b0;
    lc[0] = 1.0 / b0;
    for (size_t j = 0; j < n; j++) {
        double complex *v = Q + (j + 1) * K;
        for (size_t k = 0; k < K; k++)
            v[k] = z[k] * Q[j * K + k];
        for (size_t i = 0; i <= j; i++)
            H[i * ldh + j] = 0.0;
        for (int pass = 0; pass < 2; pass++) {
            for (size_t i = 0; i <= j; i++) {
                const double complex *qi = Q + i * K;
                double h = ip(qi, v, W, K);
                H[i * ldh + j] += h;
                for (size_t k = 0; k < K; k++)
                    v[k] -= h * qi[k];
            }
        }
        double h = sqrt(ip(v, v, W, K));
        if (!(h > ARNOLDI_BREAKDOWN) || !isfinite(h))
            return -1;
        H[(j + 1) * ldh + j] = h;
        for (size_t k = 0; k < K; k++)
            v[k] /= h;
        lc[j + 1] = lc[j] / h;
    }
    return 0;
}

/*
 * Roots of p = Σ_{j ≤ m} c_j q_j (c_m ≠ 0): with the row vector
 * Q(z) = [q_0 … q_{m−1}], z Q = Q H_m + h_{m,m−1} q_m e_{m−1}ᵀ, and at a root
 * q_m = −Σ c_j q_j / c_m, so the roots are the eigenvalues of H_m with its last
 * column reduced by h_{m,m−1} c_{0..m−1} / c_m (a "confederate" matrix). The
 * monomial coefficients never appear.
 */
static mrs_status basis_roots(const double *H, size_t ldh, const double *c, size_t m, double *M,
                              double complex *r)
{
    if (m == 0)
        return MRS_OK;
    double hm = H[m * ldh + (m - 1)];
    for (size_t i = 0; i < m; i++)
        for (size_t j = 0; j < m; j++)
            M[i * m + j] = H[i * ldh + j];
    for (size_t i = 0; i < m; i++)
        M[i * m + (m - 1)] -= hm * c[i] / c[m];
    if (m == 1) {
        r[0] = M[0];
        return isfinite(M[0]) ? MRS_OK : MRS_ENUMERIC;
    }
    for (size_t i = 0; i < m * m; i++)
        if (!isfinite(M[i]))
            return MRS_ENUMERIC;
    gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc(m);
    if (!w)
        return MRS_ENOMEM;
    gsl_eigen_nonsymm_params(0, 1, w); /* eigenvalues only, balanced */
    gsl_matrix_view Mv = gsl_matrix_view_array(M, m, m);
    gsl_vector_complex_view ev = gsl_vector_complex_view_array((double *)r, m);
    int st = gsl_eigen_nonsymm(&Mv.matrix, &ev.vector, w);
    gsl_eigen_nonsymm_free(w);
    return st == GSL_SUCCESS ? MRS_OK : MRS_ENUMERIC;
}

/* ---- least squares ---------------------------------------------------------------- */

/* Column-pivoted QR with rank detection (GSL's default tolerance
 * 20 (M + N) ε max|R_ii|): the basic solution of min ‖X x − y‖ for the
 * 2K × p matrix in ws->X; rcond its 1-norm reciprocal condition estimate. */
static mrs_status lsq(spath_iir_ws *ws, size_t rows, size_t p, double *rcond)
{
    gsl_matrix_view Xv = gsl_matrix_view_array(ws->X, rows, p);
    gsl_vector_view tau = gsl_vector_view_array(ws->tau, p);
    gsl_vector_view nrm = gsl_vector_view_array(ws->norm, p);
    gsl_vector_view yv = gsl_vector_view_array(ws->y, rows);
    gsl_vector_view xv = gsl_vector_view_array(ws->x, p);
    gsl_vector_view rv = gsl_vector_view_array(ws->res, rows);
    gsl_vector_view wv = gsl_vector_view_array(ws->work, 3 * p);
    gsl_permutation perm = {p, ws->perm};
    int signum = 0;
    if (gsl_linalg_QRPT_decomp(&Xv.matrix, &tau.vector, &perm, &signum, &nrm.vector))
        return MRS_ENUMERIC;
    size_t rank = gsl_linalg_QRPT_rank(&Xv.matrix, -1.0);
    if (rank == 0)
        return MRS_ESINGULAR;
    if (gsl_linalg_QRPT_lssolve2(&Xv.matrix, &tau.vector, &perm, &yv.vector, rank, &xv.vector,
                                 &rv.vector))
        return MRS_ENUMERIC;
    if (gsl_linalg_QRPT_rcond(&Xv.matrix, rcond, &wv.vector))
        *rcond = NAN;
    for (size_t i = 0; i < p; i++)
        if (!isfinite(ws->x[i]))
            return MRS_ENUMERIC;
    return MRS_OK;
}

/* The numerator from its basis coefficients d[0..nb]: degree (dropping a
 * negligible top), zeros (those beyond ZERO_INF_RADIUS moved to infinity, their
 * factor −z_i folded into the gain) and the leading coefficient. */
static mrs_status numerator_roots(spath_iir_ws *ws, const double *d, size_t nb,
                                  double complex *zeros, size_t *nz, double *lcB)
{
    double nrm = 0.0;
    for (size_t j = 0; j <= nb; j++)
        nrm += d[j] * d[j];
    nrm = sqrt(nrm);
    if (!(nrm > 0.0))
        return MRS_ESINGULAR;
    size_t m = nb;
    while (m > 0 && fabs(d[m]) <= DEGREE_DROP_REL * nrm)
        m--;
    double g = d[m] * ws->lcB[m];
    mrs_status st = basis_roots(ws->HB, ws->nmax, d, m, ws->M, zeros);
    if (st)
        return st;
    if (spath_pair_roots(zeros, m))
        return MRS_ENUMERIC;
    size_t k = 0;
    for (size_t i = 0; i < m;) {
        int pair = cimag(zeros[i]) > 0.0;
        double r = cabs(zeros[i]);
        if (r > ZERO_INF_RADIUS) {
            g *= pair ? r * r : -creal(zeros[i]);
        } else {
            zeros[k++] = zeros[i];
            if (pair)
                zeros[k++] = zeros[i + 1];
        }
        i += pair ? 2 : 1;
    }
    *nz = k;
    *lcB = g;
    return MRS_OK;
}

/* Ĥ at the bins: gain · u^upow · Π(1 − z_i u) / Π(1 − p_j u). */
static void zpk_eval(const spath_bins *bins, const double complex *poles, size_t na,
                     const double complex *zeros, size_t nz, double gain, double upow,
                     double complex *Hm)
{
    for (size_t k = 0; k < bins->K; k++) {
        double complex u = conj(bins->z[k]);
        double complex num = gain, den = 1.0;
        for (size_t i = 0; i < nz; i++)
            num *= 1.0 - zeros[i] * u;
        for (size_t j = 0; j < na; j++)
            den *= 1.0 - poles[j] * u;
        Hm[k] = num / den * cexp(-I * bins->theta[k] * upow);
    }
}

/* |A(z_k)| = |Π(1 − p_j u_k)| (|u| = 1), the SK weights' denominator. */
static void denominator_abs(const spath_bins *bins, const double complex *poles, size_t na,
                            double *Aabs)
{
    for (size_t k = 0; k < bins->K; k++) {
        double complex u = conj(bins->z[k]), den = 1.0;
        for (size_t j = 0; j < na; j++)
            den *= 1.0 - poles[j] * u;
        Aabs[k] = cabs(den);
    }
}

/* Weights of one SK step: WB = w / |A_prev|² (normalised), WA = WB |H|². */
static void sk_weights(const spath_bins *bins, spath_iir_ws *ws)
{
    double amax = 0.0, wmax = 0.0;
    for (size_t k = 0; k < bins->K; k++)
        amax = fmax(amax, ws->Aabs[k]);
    for (size_t k = 0; k < bins->K; k++) {
        double a = fmax(ws->Aabs[k], 1e-12 * amax);
        ws->WB[k] = bins->w[k] / (a * a);
        wmax = fmax(wmax, ws->WB[k]);
    }
    for (size_t k = 0; k < bins->K; k++) {
        ws->WB[k] /= wmax;
        double h = cabs(bins->H[k]);
        ws->WA[k] = ws->WB[k] * h * h;
    }
}

/* Put s_k v into rows 2k, 2k+1 of column j. */
static void put(double *X, size_t p, size_t k, size_t j, double complex v)
{
    X[(2 * k) * p + j] = creal(v);
    X[(2 * k + 1) * p + j] = cimag(v);
}

/* One Levy/SK step: B and A in their bases, the least squares with the top
 * coefficient of A fixed (A monic), the roots. */
static mrs_status sk_step(const spath_bins *bins, spath_iir_ws *ws, size_t na, size_t nb,
                          double complex *poles, double complex *zeros, size_t *nz,
                          double *gain, double *rcond)
{
    size_t K = bins->K, p = nb + 1 + na, ld = ws->nmax;
    sk_weights(bins, ws);
    if (arnoldi(bins->z, ws->WB, K, nb, ws->QB, ws->HB, ld, ws->lcB) ||
        arnoldi(bins->z, ws->WA, K, na, ws->QA, ws->HA, ld, ws->lcA))
        return MRS_ESINGULAR;
    for (size_t k = 0; k < K; k++) {
        double s = sqrt(ws->WB[k]);
        for (size_t j = 0; j <= nb; j++)
            put(ws->X, p, k, j, s * ws->QB[j * K + k]);
        double complex sg = s * ws->G[k];
        for (size_t j = 0; j < na; j++)
            put(ws->X, p, k, nb + 1 + j, -sg * ws->QA[j * K + k]);
        double complex yk = sg * ws->QA[na * K + k];
        ws->y[2 * k] = creal(yk);
        ws->y[2 * k + 1] = cimag(yk);
    }
    mrs_status st = lsq(ws, 2 * K, p, rcond);
    if (st)
        return st;
    double c[MRS_SPATH_MAX_ORDER + 1];
    memcpy(c, ws->x + nb + 1, na * sizeof(double));
    c[na] = 1.0;
    st = basis_roots(ws->HA, ld, c, na, ws->M, poles);
    if (!st && spath_pair_roots(poles, na))
        st = MRS_ENUMERIC;
    double lcB = 0.0;
    if (!st) st = numerator_roots(ws, ws->x, nb, zeros, nz, &lcB);
    if (st)
        return st;
    *gain = lcB / ws->lcA[na];
    return isfinite(*gain) ? MRS_OK : MRS_ENUMERIC;
}

/* B for fixed poles (A monic): min Σ w |B̃(z_k) − G_k Ã(z_k)|² / |Ã(z_k)|². */
static mrs_status refit_numerator(const spath_bins *bins, spath_iir_ws *ws, size_t na,
                                  size_t nb, const double complex *poles,
                                  double complex *zeros, size_t *nz, double *gain,
                                  double *rcond)
{
    size_t K = bins->K, p = nb + 1;
    for (size_t k = 0; k < K; k++) {
        double complex a = 1.0; /* Ã(z) = Π(z − p_j) */
        for (size_t j = 0; j < na; j++)
            a *= bins->z[k] - poles[j];
        ws->Aval[k] = a;
        ws->Aabs[k] = cabs(a);
    }
    sk_weights(bins, ws);
    if (arnoldi(bins->z, ws->WB, K, nb, ws->QB, ws->HB, ws->nmax, ws->lcB))
        return MRS_ESINGULAR;
    for (size_t k = 0; k < K; k++) {
        double s = sqrt(ws->WB[k]);
        for (size_t j = 0; j <= nb; j++)
            put(ws->X, p, k, j, s * ws->QB[j * K + k]);
        double complex yk = s * ws->G[k] * ws->Aval[k];
        ws->y[2 * k] = creal(yk);
        ws->y[2 * k + 1] = cimag(yk);
    }
    mrs_status st = lsq(ws, 2 * K, p, rcond);
    if (!st) st = numerator_roots(ws, ws->x, nb, zeros, nz, gain);
    return st;
}

/* Reflect |p| ≥ 1 to 1/conj(p), pull |p| > r_max back to r_max. */
static unsigned stabilise(double complex *poles, size_t na, double r_max)
{
    unsigned n = 0;
    for (size_t j = 0; j < na; j++) {
        double r = cabs(poles[j]);
        if (r < 1.0 && r <= r_max)
            continue;
        if (r >= 1.0) {
            poles[j] = 1.0 / conj(poles[j]);
            r = 1.0 / r;
        }
        if (r > r_max)
            poles[j] *= r_max / r;
        n++;
    }
    return n;
}

static const char *status_what(mrs_status st)
{
    switch (st) {
    case MRS_ESINGULAR: return "the least-squares problem is singular (too few distinct bins "
                               "or zero weights)";
    case MRS_ENOMEM: return "out of memory";
    default: return "non-finite coefficients or roots (eigenvalue iteration failed)";
    }
}

typedef struct sk_best {
    double complex poles[MRS_SPATH_MAX_ORDER], zeros[MRS_SPATH_MAX_ORDER];
    size_t nz;
    double gain, cost, rcond;
    unsigned it;
} sk_best;

mrs_status spath_iir_fit(const spath_bins *bins, size_t na, size_t nb, unsigned d, double fs,
                         const spath_iir_settings *s, spath_iir_ws *ws, mrs_spath_model *m,
                         spath_iir_info *info, mrs_error *err)
{
    size_t K = bins->K;
    const char *name = s->name;
    if (na > ws->nmax || nb > ws->nmax)
        return mrs_error_set(err, MRS_ERANGE, "path %s: IIR (na %zu, nb %zu) above the "
                             "workspace order %zu", name, na, nb, ws->nmax);
    if (2 * K < nb + 1 + na)
        return mrs_error_set(err, MRS_ERANGE, "path %s: IIR (na %zu, nb %zu) needs %zu real "
                             "equations, the %zu fit bins give %zu", name, na, nb, nb + 1 + na,
                             K, 2 * K);
    double shift = (double)d + (double)nb - (double)na;
    for (size_t k = 0; k < K; k++) {
        ws->G[k] = bins->H[k] * cexp(I * shift * bins->theta[k]);
        ws->Aabs[k] = 1.0; /* Levy's first step */
    }
    sk_best best;
    best.cost = INFINITY;
    best.it = 0;
    int converged = 0;
    mrs_status st = MRS_OK;
    unsigned it = 0;
    while (it < s->max_iterations) {
        it++;
        double complex poles[MRS_SPATH_MAX_ORDER], zeros[MRS_SPATH_MAX_ORDER];
        size_t nz = 0;
        double gain = 0.0, rcond = NAN;
        st = sk_step(bins, ws, na, nb, poles, zeros, &nz, &gain, &rcond);
        if (st)
            break;
        double upow = (double)d + (double)(nb - nz);
        zpk_eval(bins, poles, na, zeros, nz, gain, upow, ws->Hm);
        double cost = 0.0, change = INFINITY;
        for (size_t k = 0; k < K; k++) {
            double complex e = ws->Hm[k] - bins->H[k];
            cost += bins->w[k] * (creal(e) * creal(e) + cimag(e) * cimag(e));
        }
        if (it > 1) {
            change = 0.0;
            for (size_t k = 0; k < K; k++)
                change = fmax(change, cabs(ws->Hm[k] - ws->Hprev[k]) / cabs(bins->H[k]));
        }
        if (!isfinite(cost)) {
            st = MRS_ENUMERIC;
            break;
        }
        if (cost < best.cost) {
            memcpy(best.poles, poles, na * sizeof *poles);
            memcpy(best.zeros, zeros, nz * sizeof *zeros);
            best.nz = nz;
            best.gain = gain;
            best.cost = cost;
            best.rcond = rcond;
            best.it = it;
        }
        if (change < s->tolerance) {
            converged = 1;
            break;
        }
        /* next weights: 1/|A^(i)(z_k)|², from the poles of this step */
        denominator_abs(bins, poles, na, ws->Aabs);
        memcpy(ws->Hprev, ws->Hm, K * sizeof *ws->Hm);
    }
    if (best.it == 0) {
        if (st == MRS_ENOMEM)
            return mrs_error_set(err, MRS_ENOMEM, "path %s: IIR fit: out of memory", name);
        return mrs_error_set(err, st ? st : MRS_ENUMERIC, "path %s: IIR (na %zu, nb %zu): %s",
                             name, na, nb, status_what(st));
    }
    /* stabilise the kept iterate and fit B again for its A */
    unsigned nstab = stabilise(best.poles, na, s->r_max);
    if (nstab > 0) {
        double rc = NAN; /* the SK matrix's condition is the one reported */
        st = refit_numerator(bins, ws, na, nb, best.poles, best.zeros, &best.nz, &best.gain, &rc);
        if (st)
            return mrs_error_set(err, st, "path %s: IIR (na %zu, nb %zu): after reflecting %u "
                                 "unstable poles the numerator could not be fitted: %s",
                                 name, na, nb, nstab, status_what(st));
    }
    spath_model_clear(m);
    st = spath_model_set_zpk(m, best.poles, na, best.zeros, best.nz, best.gain, nb, err);
    if (st)
        return mrs_error_prefix(err, "path %s: ", name);
    m->fs = fs;
    m->delay = d;
    m->n_stabilised = nstab;
    double upow = (double)d + (double)(nb - best.nz);
    zpk_eval(bins, m->poles, na, m->zeros, m->n_zeros, m->gain, upow, ws->Hm);
    double cost = 0.0;
    for (size_t k = 0; k < K; k++) {
        double complex e = ws->Hm[k] - bins->H[k];
        cost += bins->w[k] * (creal(e) * creal(e) + cimag(e) * cimag(e));
    }
    if (info) {
        info->iterations = it;
        info->converged = converged;
        info->rcond = best.rcond;
        info->cost = cost;
    }
    return MRS_OK;
}

/* ---- the monomial basis, for comparison --------------------------------------- */

double spath_cond_monomial(const spath_bins *bins, const mrs_spath_model *m, spath_iir_ws *ws)
{
    size_t K = bins->K, na = m->na, nb = m->nb, p = nb + 1 + na;
    if (m->kind != MRS_SPATH_IIR || 2 * K < p || na > ws->nmax || nb > ws->nmax)
        return NAN;
    double *X = ws->X;
    /* Levy's form B(u) − H' A(u), H' = H z^d, columns u^j and −H' u^j,
     * weights of SK at m's denominator */
    for (size_t k = 0; k < K; k++) {
        double complex u = conj(bins->z[k]), den = 1.0;
        for (size_t j = 0; j < na; j++)
            den *= 1.0 - m->poles[j] * u;
        double s = sqrt(bins->w[k]) / cabs(den);
        double complex hp = bins->H[k] * cexp(I * (double)m->delay * bins->theta[k]);
        for (size_t j = 0; j <= nb; j++)
            put(X, p, k, j, s * cexp(-I * (double)j * bins->theta[k]));
        for (size_t j = 1; j <= na; j++)
            put(X, p, k, nb + j, -s * hp * cexp(-I * (double)j * bins->theta[k]));
    }
    for (size_t j = 0; j < p; j++) {
        double c = 0.0;
        for (size_t i = 0; i < 2 * K; i++)
            c += X[i * p + j] * X[i * p + j];
        c = c > 0.0 ? 1.0 / sqrt(c) : 1.0;
        for (size_t i = 0; i < 2 * K; i++)
            X[i * p + j] *= c;
    }
    gsl_matrix_view Xv = gsl_matrix_view_array(X, 2 * K, p);
    gsl_vector_view tv = gsl_vector_view_array(ws->tau, p), nv = gsl_vector_view_array(ws->norm, p);
    gsl_vector_view wv = gsl_vector_view_array(ws->work, 3 * p);
    gsl_permutation perm = {p, ws->perm};
    int signum = 0;
    double rcond = NAN;
    if (gsl_linalg_QRPT_decomp(&Xv.matrix, &tv.vector, &perm, &signum, &nv.vector) ||
        gsl_linalg_QRPT_rcond(&Xv.matrix, &rcond, &wv.vector))
        return NAN;
    return rcond > 0.0 ? 1.0 / rcond : INFINITY;
}
