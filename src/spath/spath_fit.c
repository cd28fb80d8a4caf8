/* Secondary-path fit (SPEC §10): options, data checks, the fit bins, the
 * order and delay search, the regularised FIR, and the errors of a model
 * against an FRF per frequency and in summary (the FxLMS verdict, paper
 * sec. 4.4). */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_permutation.h>

#include "mrsusp/alloc.h"
#include "spath_internal.h"

/* The FxLMS convergence condition on the phase error (paper sec. 4.4). */
#define FXLMS_PHASE_LIMIT_DEG 90.0

void mrs_spath_options_default(mrs_spath_options *o)
{
    if (!o)
        return;
    memset(o, 0, sizeof *o);
    o->name = NULL;
    o->kind = MRS_SPATH_IIR;
    o->fs = 500.0;
    o->band_lo = 1.0;
    o->band_hi = 25.0;
    o->auto_order = 1;
    o->na = o->nb = 8;
    o->n_max = 12;
    o->delay = 0;
    o->delay_search = 0;
    o->delay_max = 10;
    o->max_iterations = 30;
    o->tolerance = 1e-10;
    o->r_max = 0.9999;
    o->max_phase_error_deg = 20.0;
    o->max_magnitude_error_db = 2.0;
    o->coherence_min = 0.9;
    o->coherence_weighting = 1;
    o->weights = NULL;
    o->taps = 1024;
    o->fir_lambda = 1e-4;
    o->resonance_zeta_max = 0.3;
}

static const char *path_name(const mrs_spath_options *o)
{
    return o->name && o->name[0] ? o->name : "path";
}

static int open_unit(double x)
{
    return isfinite(x) && x > 0.0 && x < 1.0;
}

/* Every option against its documented range (spath.h). */
static mrs_status check_options(const mrs_spath_options *o, mrs_error *err)
{
    const char *nm = path_name(o);
    if (o->name && strlen(o->name) >= MRS_SPATH_NAME_SIZE)
        return mrs_error_set(err, MRS_EINVAL, "path name '%s' longer than %d characters",
                             o->name, MRS_SPATH_NAME_SIZE - 1);
    if (o->kind != MRS_SPATH_IIR && o->kind != MRS_SPATH_FIR)
        return mrs_error_set(err, MRS_EINVAL, "path %s: model kind %d is neither IIR nor FIR", nm,
                             (int)o->kind);
    if (!isfinite(o->fs) || o->fs <= 0.0)
        return mrs_error_set(err, MRS_EINVAL, "path %s: model rate fs = %g Hz must be finite "
                             "and > 0", nm, o->fs);
    if (!isfinite(o->band_lo) || !isfinite(o->band_hi) || o->band_lo < 0.0 ||
        o->band_hi <= o->band_lo)
        return mrs_error_set(err, MRS_EINVAL, "path %s: band [%g, %g] Hz: need 0 <= lo < hi, "
                             "finite", nm, o->band_lo, o->band_hi);
    if (o->band_hi >= o->fs / 2.0)
        return mrs_error_set(err, MRS_ERANGE, "path %s: the band [%g, %g] Hz reaches the "
                             "Nyquist frequency %g Hz of fs = %g Hz: the model rate is too low "
                             "for the band", nm, o->band_lo, o->band_hi, o->fs / 2.0, o->fs);
    if (!o->auto_order && (o->na > MRS_SPATH_MAX_ORDER || o->nb > MRS_SPATH_MAX_ORDER))
        return mrs_error_set(err, MRS_ERANGE, "path %s: IIR order na = %zu, nb = %zu outside "
                             "0..%d", nm, o->na, o->nb, MRS_SPATH_MAX_ORDER);
    if (o->auto_order && (o->n_max < 1 || o->n_max > MRS_SPATH_MAX_ORDER))
        return mrs_error_set(err, MRS_ERANGE, "path %s: largest automatic order n_max = %zu "
                             "outside 1..%d", nm, o->n_max, MRS_SPATH_MAX_ORDER);
    if (o->delay > MRS_SPATH_MAX_DELAY || o->delay_max > MRS_SPATH_MAX_DELAY)
        return mrs_error_set(err, MRS_ERANGE, "path %s: delay %u (search up to %u) samples "
                             "above %d", nm, o->delay, o->delay_max, MRS_SPATH_MAX_DELAY);
    if (o->max_iterations < 1 || o->max_iterations > 1000)
        return mrs_error_set(err, MRS_ERANGE, "path %s: max_iterations = %u outside 1..1000",
                             nm, o->max_iterations);
    if (!open_unit(o->tolerance))
        return mrs_error_set(err, MRS_EINVAL, "path %s: tolerance = %g outside (0, 1)", nm,
                             o->tolerance);
    if (!open_unit(o->r_max))
        return mrs_error_set(err, MRS_EINVAL, "path %s: r_max = %g outside (0, 1)", nm,
                             o->r_max);
    if (!(o->max_phase_error_deg > 0.0) || !(o->max_magnitude_error_db > 0.0) ||
        !isfinite(o->max_phase_error_deg) || !isfinite(o->max_magnitude_error_db))
        return mrs_error_set(err, MRS_EINVAL, "path %s: criterion %g deg, %g dB must be finite "
                             "and > 0", nm, o->max_phase_error_deg, o->max_magnitude_error_db);
    if (!(o->coherence_min >= 0.0 && o->coherence_min <= 1.0))
        return mrs_error_set(err, MRS_EINVAL, "path %s: coherence_min = %g outside [0, 1]", nm,
                             o->coherence_min);
    if (o->kind == MRS_SPATH_FIR && (o->taps < 1 || o->taps > MRS_SPATH_MAX_TAPS))
        return mrs_error_set(err, MRS_ERANGE, "path %s: FIR length %zu outside 1..%d", nm,
                             o->taps, MRS_SPATH_MAX_TAPS);
    if (!isfinite(o->fir_lambda) || o->fir_lambda < 0.0)
        return mrs_error_set(err, MRS_EINVAL, "path %s: fir_lambda = %g must be finite and >= 0",
                             nm, o->fir_lambda);
    if (!(o->resonance_zeta_max > 0.0 && o->resonance_zeta_max <= 1.0))
        return mrs_error_set(err, MRS_EINVAL, "path %s: resonance_zeta_max = %g outside (0, 1]",
                             nm, o->resonance_zeta_max);
    return MRS_OK;
}

static int in_band(const mrs_spath_options *o, double f)
{
    return f >= o->band_lo && f <= o->band_hi;
}

/*
 * The data checks of spath.h: f finite, ≥ 0, strictly increasing; at the bins
 * in the band with use set (the fit bins) H finite and non-zero, coherence in
 * [0, 1], weights finite and ≥ 0; at least one fit bin (MRS_ERANGE naming the
 * band and what the FRF covers). *n_fit: their number.
 */
static mrs_status check_data(const double *f, const double complex *H, const unsigned char *use,
                             const double *coh, size_t n, const mrs_spath_options *o,
                             size_t *n_fit, mrs_error *err)
{
    const char *nm = path_name(o);
    if (!f || !H)
        return mrs_error_set(err, MRS_EINVAL, "path %s: NULL %s", nm, !f ? "frequencies" : "H");
    if (n == 0)
        return mrs_error_set(err, MRS_EINVAL, "path %s: no bins (n = 0)", nm);
    size_t nf = 0, nused = 0;
    for (size_t k = 0; k < n; k++) {
        if (!isfinite(f[k]) || f[k] < 0.0)
            return mrs_error_set(err, MRS_EINVAL, "path %s: bin %zu: frequency %g Hz is not "
                                 "finite and >= 0", nm, k, f[k]);
        if (k > 0 && !(f[k] > f[k - 1]))
            return mrs_error_set(err, MRS_EINVAL, "path %s: frequencies not strictly "
                                 "increasing at bin %zu (%.17g Hz after %.17g Hz)", nm, k, f[k],
                                 f[k - 1]);
        if (use && !use[k])
            continue;
        nused++;
        if (!in_band(o, f[k]))
            continue;
        double complex h = H[k];
        if (!isfinite(creal(h)) || !isfinite(cimag(h)))
            return mrs_error_set(err, MRS_EINVAL, "path %s: bin %zu (%g Hz): H = %g%+gi is not "
                                 "finite (mark the bin unused)", nm, k, f[k], creal(h), cimag(h));
        if (h == 0.0)
            return mrs_error_set(err, MRS_EINVAL, "path %s: bin %zu (%g Hz): H = 0 gives no "
                                 "relative error (mark the bin unused)", nm, k, f[k]);
        if (coh && !(coh[k] >= 0.0 && coh[k] <= 1.0))
            return mrs_error_set(err, MRS_EINVAL, "path %s: bin %zu (%g Hz): coherence %g "
                                 "outside [0, 1]", nm, k, f[k], coh[k]);
        if (o->weights && !(isfinite(o->weights[k]) && o->weights[k] >= 0.0))
            return mrs_error_set(err, MRS_EINVAL, "path %s: bin %zu (%g Hz): weight %g is not "
                                 "finite and >= 0", nm, k, f[k], o->weights[k]);
        nf++;
    }
    if (nf == 0)
        return mrs_error_set(err, MRS_ERANGE, "path %s: no used bin in the band [%g, %g] Hz: the "
                             "FRF covers %g-%g Hz (%zu bins, %zu of them used)", nm, o->band_lo,
                             o->band_hi, f[0], f[n - 1], n, nused);
    *n_fit = nf;
    return MRS_OK;
}

static void bins_free(spath_bins *b)
{
    mrs_free(b->f);
    mrs_free(b->theta);
    mrs_free(b->z);
    mrs_free(b->H);
    mrs_free(b->w);
    mrs_free(b->crit);
    mrs_free(b->idx);
    memset(b, 0, sizeof *b);
}

/* The fit bins with their weights and criterion flags (spath.h). */
static mrs_status bins_make(const double *f, const double complex *H, const unsigned char *use,
                            const double *coh, size_t n, size_t K, const mrs_spath_options *o,
                            spath_bins *b, mrs_error *err)
{
    const char *nm = path_name(o);
    memset(b, 0, sizeof *b);
    b->f = mrs_malloc(K * sizeof *b->f);
    b->theta = mrs_malloc(K * sizeof *b->theta);
    b->z = mrs_malloc(K * sizeof *b->z);
    b->H = mrs_malloc(K * sizeof *b->H);
    b->w = mrs_malloc(K * sizeof *b->w);
    b->crit = mrs_malloc(K * sizeof *b->crit);
    b->idx = mrs_malloc(K * sizeof *b->idx);
    if (!b->f || !b->theta || !b->z || !b->H || !b->w || !b->crit || !b->idx) {
        bins_free(b);
        return mrs_error_set(err, MRS_ENOMEM, "path %s: out of memory", nm);
    }
    size_t j = 0, ncrit = 0;
    double wmax = 0.0, cmax = -1.0, cmax_f = NAN;
    for (size_t k = 0; k < n && j < K; k++) {
        if ((use && !use[k]) || !in_band(o, f[k]))
            continue;
        double w = o->weights ? o->weights[k] : 1.0;
        if (coh && o->coherence_weighting) {
            double g = fmin(fmax(coh[k], 1e-3), 0.999);
            w *= g / (1.0 - g); /* inverse variance of the H1 estimate */
        }
        double ah = cabs(H[k]);
        b->f[j] = f[k];
        b->theta[j] = 2.0 * MRS_PI * f[k] / o->fs;
        b->z[j] = cexp(I * b->theta[j]);
        b->H[j] = H[k];
        b->w[j] = w / (ah * ah);
        b->crit[j] = !coh || coh[k] >= o->coherence_min;
        b->idx[j] = k;
        ncrit += b->crit[j];
        wmax = fmax(wmax, b->w[j]);
        if (coh && coh[k] > cmax) {
            cmax = coh[k];
            cmax_f = f[k];
        }
        j++;
    }
    b->K = j;
    if (!(wmax > 0.0) || !isfinite(wmax)) {
        bins_free(b);
        return mrs_error_set(err, MRS_EINVAL, "path %s: every fit weight in the band [%g, %g] "
                             "Hz is zero", nm, o->band_lo, o->band_hi);
    }
    if (ncrit == 0) {
        bins_free(b);
        return mrs_error_set(err, MRS_ERANGE, "path %s: no fit bin has coherence >= %g (the "
                             "largest is %g at %g Hz): lower coherence_min", nm,
                             o->coherence_min, cmax, cmax_f);
    }
    for (size_t k = 0; k < b->K; k++)
        b->w[k] /= wmax;
    return MRS_OK;
}

/* ---- errors ------------------------------------------------------------------------ */

void mrs_spath_errors_free(mrs_spath_errors *e)
{
    if (!e)
        return;
    mrs_free(e->f);
    mrs_free(e->H_ref);
    mrs_free(e->H_model);
    mrs_free(e->magnitude_error_db);
    mrs_free(e->phase_error_deg);
    mrs_free(e->used);
    mrs_free(e->criterion);
    memset(e, 0, sizeof *e);
}

/* Maxima and RMS of the per-bin errors (criterion bins and all used bins);
 * a NaN error (a zero or non-finite response) counts as infinite. */
static void errors_summary(mrs_spath_errors *e, const mrs_spath_options *o)
{
    double mp = NAN, mpf = NAN, mm = NAN, mmf = NAN, sp = 0.0, sm = 0.0;
    double ap = NAN, apf = NAN, am = NAN;
    size_t nc = 0, nu = 0;
    for (size_t k = 0; k < e->n; k++) {
        if (!e->used[k])
            continue;
        double p = fabs(e->phase_error_deg[k]), m = fabs(e->magnitude_error_db[k]);
        if (isnan(p))
            p = INFINITY;
        if (isnan(m))
            m = INFINITY;
        if (nu++ == 0 || p > ap) {
            ap = p;
            apf = e->f[k];
        }
        am = nu == 1 ? m : fmax(am, m);
        if (!e->criterion[k])
            continue;
        if (nc == 0 || p > mp) {
            mp = p;
            mpf = e->f[k];
        }
        if (nc == 0 || m > mm) {
            mm = m;
            mmf = e->f[k];
        }
        nc++;
        sp += p * p;
        sm += m * m;
    }
    e->n_used = nu;
    e->n_criterion = nc;
    e->max_phase_error_deg = mp;
    e->max_phase_error_at_hz = mpf;
    e->max_magnitude_error_db = mm;
    e->max_magnitude_error_at_hz = mmf;
    e->rms_phase_error_deg = nc ? sqrt(sp / (double)nc) : NAN;
    e->rms_magnitude_error_db = nc ? sqrt(sm / (double)nc) : NAN;
    e->max_phase_error_all_deg = ap;
    e->max_phase_error_all_at_hz = apf;
    e->max_magnitude_error_all_db = am;
    e->criterion_met = nc > 0 && mp < o->max_phase_error_deg && mm < o->max_magnitude_error_db;
    e->fxlms_condition_met = nu > 0 && ap < FXLMS_PHASE_LIMIT_DEG;
}

/* Per-bin errors of @p m on the caller's grid (data already checked). */
static mrs_status errors_compute(const mrs_spath_model *m, const double *f,
                                 const double complex *H, const unsigned char *use,
                                 const double *coh, size_t n, const mrs_spath_options *o,
                                 mrs_spath_errors *e, mrs_error *err)
{
    memset(e, 0, sizeof *e);
    e->n = n;
    e->f = mrs_malloc(n * sizeof *e->f);
    e->H_ref = mrs_malloc(n * sizeof *e->H_ref);
    e->H_model = mrs_malloc(n * sizeof *e->H_model);
    e->magnitude_error_db = mrs_malloc(n * sizeof *e->magnitude_error_db);
    e->phase_error_deg = mrs_malloc(n * sizeof *e->phase_error_deg);
    e->used = mrs_malloc(n * sizeof *e->used);
    e->criterion = mrs_malloc(n * sizeof *e->criterion);
    if (!e->f || !e->H_ref || !e->H_model || !e->magnitude_error_db || !e->phase_error_deg ||
        !e->used || !e->criterion) {
        mrs_spath_errors_free(e);
        return mrs_error_set(err, MRS_ENOMEM, "path %s: out of memory", path_name(o));
    }
    memcpy(e->f, f, n * sizeof *f);
    memcpy(e->H_ref, H, n * sizeof *H);
    mrs_spath_response(m, f, n, e->H_model);
    for (size_t k = 0; k < n; k++) {
        int u = (!use || use[k]) && in_band(o, f[k]);
        e->used[k] = (unsigned char)u;
        e->criterion[k] = (unsigned char)(u && (!coh || coh[k] >= o->coherence_min));
        if (u) {
            e->magnitude_error_db[k] = 20.0 * log10(cabs(e->H_model[k]) / cabs(H[k]));
            e->phase_error_deg[k] = spath_phase_error_deg(e->H_model[k], H[k]);
        } else {
            e->magnitude_error_db[k] = e->phase_error_deg[k] = NAN;
        }
    }
    errors_summary(e, o);
    return MRS_OK;
}

static mrs_status check_model(const mrs_spath_model *m, mrs_error *err)
{
    if (!m)
        return mrs_error_set(err, MRS_EINVAL, "spath evaluate: NULL model");
    if (m->kind != MRS_SPATH_IIR && m->kind != MRS_SPATH_FIR)
        return mrs_error_set(err, MRS_EINVAL, "model kind %d is neither IIR nor FIR", (int)m->kind);
    if (!isfinite(m->fs) || m->fs <= 0.0)
        return mrs_error_set(err, MRS_EINVAL, "model rate fs = %g Hz must be finite and > 0",
                             m->fs);
    if (m->nb >= MRS_SPATH_MAX_TAPS || m->na > MRS_SPATH_MAX_ORDER ||
        m->nsos > MRS_SPATH_MAX_SECTIONS || (m->kind == MRS_SPATH_IIR && m->nb > MRS_SPATH_MAX_ORDER))
        return mrs_error_set(err, MRS_ERANGE, "model orders (na %zu, nb %zu, %zu sections) out "
                             "of range", m->na, m->nb, m->nsos);
    return MRS_OK;
}

mrs_status mrs_spath_evaluate(const mrs_spath_model *m, const double *f_hz,
                              const double complex *H_ref, const unsigned char *use,
                              const double *coherence, size_t n, const mrs_spath_options *opt,
                              mrs_spath_errors *out, mrs_error *err)
{
    if (out)
        memset(out, 0, sizeof *out);
    mrs_spath_options def;
    if (!opt) {
        mrs_spath_options_default(&def);
        if (m)
            def.fs = m->fs;
        opt = &def;
    }
    if (!out)
        return mrs_error_set(err, MRS_EINVAL, "spath evaluate: NULL output");
    mrs_status st = check_model(m, err);
    if (st)
        return st;
    mrs_spath_options o = *opt;
    o.fs = m->fs; /* the band is judged against the model's own Nyquist frequency */
    size_t nfit = 0;
    st = check_options(&o, err);
    if (!st) st = check_data(f_hz, H_ref, use, coherence, n, &o, &nfit, err);
    if (!st) st = errors_compute(m, f_hz, H_ref, use, coherence, n, &o, out, err);
    return st;
}

void mrs_spath_fit_report_free(mrs_spath_fit_report *r)
{
    if (!r)
        return;
    mrs_spath_errors_free(&r->errors);
    mrs_free(r->trials);
    memset(r, 0, sizeof *r);
}

/* ---- candidates --------------------------------------------------------------------- */

/* Criterion maxima of model @p m on the fit bins (response into Hm). */
static void candidate_errors(const mrs_spath_model *m, const spath_bins *b,
                             const mrs_spath_options *o, double complex *Hm, mrs_spath_trial *t)
{
    mrs_spath_response(m, b->f, b->K, Hm);
    double mp = 0.0, mm = 0.0;
    for (size_t k = 0; k < b->K; k++) {
        if (!b->crit[k])
            continue;
        double p = fabs(spath_phase_error_deg(Hm[k], b->H[k]));
        double g = fabs(20.0 * log10(cabs(Hm[k]) / cabs(b->H[k])));
        mp = isnan(p) ? INFINITY : fmax(mp, p);
        mm = isnan(g) ? INFINITY : fmax(mm, g);
    }
    t->max_phase_error_deg = mp;
    t->max_magnitude_error_db = mm;
    t->score = fmax(mp / o->max_phase_error_deg, mm / o->max_magnitude_error_db);
    t->criterion_met = mp < o->max_phase_error_deg && mm < o->max_magnitude_error_db;
}

/* Is trial @p t better than @p best (NULL: none yet)? Met beats not met; among
 * met the lower order (na + nb), then the lower score; else the lower score. */
static int better(const mrs_spath_trial *t, const mrs_spath_trial *best)
{
    if (!best)
        return 1;
    if (t->criterion_met != best->criterion_met)
        return t->criterion_met;
    if (t->criterion_met && t->na + t->nb != best->na + best->nb)
        return t->na + t->nb < best->na + best->nb;
    return t->score < best->score;
}

/* ---- FIR --------------------------------------------------------------------------- */

/*
 * min Σ w |Σ h_n u_k^n − H_k z_k^d|² + λ‖h‖². With λ > 0: the regularised
 * normal equations (G + λI) h = c, whose Gram matrix is Toeplitz,
 * G_nm = Σ w cos((n − m) ωT), so they cost O(K L + L³/3) by GSL's Cholesky —
 * the pivoted QR of the augmented (2K + L) × L system took 4 s at L = 512 and
 * 21 s at 1024. Squaring the condition number is harmless here: λ bounds it by
 * 1 + L/λ_rel (≤ 1e7 at the defaults). With λ = 0 (exact recovery of a known
 * FIR), the rank-revealing pivoted QR of the plain system.
 */
static mrs_status fir_normal(const spath_bins *b, size_t L, const double complex *Hd,
                             double lambda, double *h, double *rcond)
{
    double *G = mrs_malloc(L * L * sizeof *G), *r = mrs_calloc(L, sizeof *r);
    double *work = mrs_malloc(3 * L * sizeof *work);
    mrs_status st = MRS_OK;
    if (!G || !r || !work) {
        st = MRS_ENOMEM;
        goto done;
    }
    memset(h, 0, L * sizeof *h);
    for (size_t k = 0; k < b->K; k++) {
        for (size_t n = 0; n < L; n++) {
            double th = (double)n * b->theta[k];
            r[n] += b->w[k] * cos(th);
            h[n] += b->w[k] * (cos(th) * creal(Hd[k]) - sin(th) * cimag(Hd[k]));
        }
    }
    for (size_t i = 0; i < L; i++)
        for (size_t j = 0; j < L; j++)
            G[i * L + j] = r[i > j ? i - j : j - i] + (i == j ? lambda : 0.0);
    gsl_matrix_view Gv = gsl_matrix_view_array(G, L, L);
    gsl_vector_view hv = gsl_vector_view_array(h, L), wv = gsl_vector_view_array(work, 3 * L);
    if (gsl_linalg_cholesky_decomp1(&Gv.matrix) ||
        gsl_linalg_cholesky_svx(&Gv.matrix, &hv.vector)) {
        st = MRS_ESINGULAR;
        goto done;
    }
    double rc = NAN;
    if (gsl_linalg_cholesky_rcond(&Gv.matrix, &rc, &wv.vector) == 0 && rc > 0.0)
        *rcond = sqrt(rc); /* of the least-squares matrix, as the QR path reports */
done:
    mrs_free(G);
    mrs_free(r);
    mrs_free(work);
    return st;
}

static mrs_status fir_qr(const spath_bins *b, size_t L, const double complex *Hd, double *h,
                         double *rcond)
{
    size_t rows = 2 * b->K;
    if (rows < L)
        return MRS_ERANGE;
    double *X = mrs_malloc(rows * L * sizeof *X);
    double *y = mrs_malloc(rows * sizeof *y), *res = mrs_malloc(rows * sizeof *res);
    double *tau = mrs_malloc(L * sizeof *tau), *nrm = mrs_malloc(L * sizeof *nrm);
    double *work = mrs_malloc(3 * L * sizeof *work);
    size_t *pd = mrs_malloc(L * sizeof *pd);
    mrs_status st = MRS_OK;
    if (!X || !y || !res || !tau || !nrm || !work || !pd) {
        st = MRS_ENOMEM;
        goto done;
    }
    for (size_t k = 0; k < b->K; k++) {
        double s = sqrt(b->w[k]);
        for (size_t j = 0; j < L; j++) {
            double th = (double)j * b->theta[k];
            X[(2 * k) * L + j] = s * cos(th);
            X[(2 * k + 1) * L + j] = -s * sin(th);
        }
        y[2 * k] = s * creal(Hd[k]);
        y[2 * k + 1] = s * cimag(Hd[k]);
    }
    gsl_matrix_view Xv = gsl_matrix_view_array(X, rows, L);
    gsl_vector_view tv = gsl_vector_view_array(tau, L), nv = gsl_vector_view_array(nrm, L);
    gsl_vector_view yv = gsl_vector_view_array(y, rows), rv = gsl_vector_view_array(res, rows);
    gsl_vector_view hv = gsl_vector_view_array(h, L), wv = gsl_vector_view_array(work, 3 * L);
    gsl_permutation perm = {L, pd};
    int signum = 0;
    size_t rank = 0;
    if (gsl_linalg_QRPT_decomp(&Xv.matrix, &tv.vector, &perm, &signum, &nv.vector) ||
        (rank = gsl_linalg_QRPT_rank(&Xv.matrix, -1.0)) == 0 ||
        gsl_linalg_QRPT_lssolve2(&Xv.matrix, &tv.vector, &perm, &yv.vector, rank, &hv.vector,
                                 &rv.vector)) {
        st = MRS_ESINGULAR;
        goto done;
    }
    if (gsl_linalg_QRPT_rcond(&Xv.matrix, rcond, &wv.vector))
        *rcond = NAN;
done:
    mrs_free(X);
    mrs_free(y);
    mrs_free(res);
    mrs_free(tau);
    mrs_free(nrm);
    mrs_free(work);
    mrs_free(pd);
    return st;
}

static mrs_status fir_fit(const spath_bins *b, size_t L, unsigned d, double lambda_rel,
                          double fs, const char *nm, mrs_spath_model *m, double *rcond,
                          mrs_error *err)
{
    double *h = mrs_malloc(L * sizeof *h);
    double complex *Hd = mrs_malloc(b->K * sizeof *Hd);
    mrs_status st = MRS_OK;
    if (!h || !Hd) {
        st = MRS_ENOMEM;
    } else {
        double wsum = 0.0;
        for (size_t k = 0; k < b->K; k++) {
            Hd[k] = b->H[k] * cexp(I * (double)d * b->theta[k]); /* the delay removed */
            wsum += b->w[k];
        }
        /* every column has squared norm Σ w: λ relative to it is dimensionless */
        st = lambda_rel > 0.0 ? fir_normal(b, L, Hd, lambda_rel * wsum, h, rcond)
                              : fir_qr(b, L, Hd, h, rcond);
    }
    if (st == MRS_ENOMEM)
        mrs_error_set(err, MRS_ENOMEM, "path %s: FIR fit: out of memory", nm);
    else if (st == MRS_ERANGE)
        mrs_error_set(err, MRS_ERANGE, "path %s: FIR (%zu taps) without regularisation needs "
                      "%zu real equations, the %zu fit bins give %zu", nm, L, L, b->K, 2 * b->K);
    else if (st)
        mrs_error_set(err, st, "path %s: FIR (%zu taps): singular least squares", nm, L);
    else if ((st = mrs_spath_model_from_fir(h, L, fs, d, m, err)) != MRS_OK)
        mrs_error_prefix(err, "path %s: FIR (%zu taps): ", nm, L);
    mrs_free(h);
    mrs_free(Hd);
    return st;
}

/* ---- the search ---------------------------------------------------------------------- */

typedef struct search {
    const spath_bins *bins;
    const mrs_spath_options *o;
    spath_iir_ws *ws;
    double complex *Hm;
    mrs_spath_trial *trials;
    size_t n_trials, cap;
    mrs_spath_model cand;
    mrs_spath_trial best_t;
    int have_best;
    spath_iir_info best_info;
    double best_rcond;
    mrs_status first_fail;
    mrs_error first_err;
} search;

/* Fit one candidate (na, nb, d) and keep it in *best if better. */
static mrs_status try_candidate(search *s, size_t na, size_t nb, unsigned d,
                                mrs_spath_model *best, mrs_error *err)
{
    const mrs_spath_options *o = s->o;
    mrs_spath_trial t;
    memset(&t, 0, sizeof t);
    t.na = na;
    t.nb = nb;
    t.delay = d;
    spath_iir_info info = {0, 0, NAN, NAN};
    double rcond = NAN;
    mrs_error e;
    mrs_error_clear(&e);
    if (o->kind == MRS_SPATH_FIR) {
        t.status = fir_fit(s->bins, o->taps, d, o->fir_lambda, o->fs, path_name(o), &s->cand,
                           &rcond, &e);
    } else {
        spath_iir_settings set = {o->max_iterations, o->tolerance, o->r_max, path_name(o)};
        t.status = spath_iir_fit(s->bins, na, nb, d, o->fs, &set, s->ws, &s->cand, &info, &e);
        rcond = info.rcond;
    }
    if (t.status == MRS_ENOMEM) {
        *err = e;
        return MRS_ENOMEM;
    }
    if (t.status) {
        if (!s->first_fail) {
            s->first_fail = t.status;
            s->first_err = e;
        }
        t.score = t.max_phase_error_deg = t.max_magnitude_error_db = NAN;
    } else {
        candidate_errors(&s->cand, s->bins, o, s->Hm, &t);
        t.iterations = info.iterations;
        t.n_stabilised = s->cand.n_stabilised;
        if (better(&t, s->have_best ? &s->best_t : NULL)) {
            *best = s->cand;
            s->best_t = t;
            s->best_info = info;
            s->best_rcond = rcond;
            s->have_best = 1;
        }
    }
    if (s->n_trials < s->cap)
        s->trials[s->n_trials++] = t;
    return MRS_OK;
}

/* Orders (auto: 1..n_max, stopping at the first that meets the criterion)
 * times delays (searched or fixed). */
static mrs_status run_search(search *s, mrs_spath_model *best, mrs_error *err)
{
    const mrs_spath_options *o = s->o;
    unsigned d0 = o->delay_search ? 0 : o->delay, d1 = o->delay_search ? o->delay_max : o->delay;
    int iir_auto = o->kind == MRS_SPATH_IIR && o->auto_order;
    size_t n0 = iir_auto ? 1 : 0, n1 = iir_auto ? o->n_max : 0;
    double total = (double)(d1 - d0 + 1) * (double)(n1 - n0 + 1), done = 0.0;
    for (unsigned d = d0; d <= d1; d++) {
        for (size_t n = n0; n <= n1; n++) {
            size_t na = iir_auto ? n : o->na, nb = iir_auto ? n : o->nb;
            if (o->kind == MRS_SPATH_FIR) {
                na = 0;
                nb = o->taps - 1;
            }
            size_t before = s->n_trials;
            mrs_status st = try_candidate(s, na, nb, d, best, err);
            if (st)
                return st;
            done += 1.0;
            if (mrs_progress_report(&o->progress, done / total, "spath fit"))
                return mrs_error_set(err, MRS_EINTERRUPTED, "path %s: fit interrupted",
                                     path_name(o));
            const mrs_spath_trial *t = &s->trials[before];
            if (iir_auto && t->status == MRS_ERANGE)
                break; /* too few bins for this order and every higher one */
            if (iir_auto && t->status == MRS_OK && t->criterion_met)
                break;
        }
    }
    if (!s->have_best) {
        *err = s->first_err;
        return s->first_fail ? s->first_fail : MRS_ENUMERIC;
    }
    return MRS_OK;
}

mrs_status mrs_spath_fit(const double *f_hz, const double complex *H, const unsigned char *use,
                         const double *coherence, size_t n, const mrs_spath_options *opt,
                         mrs_spath_model *model, mrs_spath_fit_report *report, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_library_init();
    if (report)
        memset(report, 0, sizeof *report);
    if (!model)
        return mrs_error_set(err, MRS_EINVAL, "spath fit: NULL model");
    spath_model_clear(model);
    mrs_spath_options def;
    if (!opt) {
        mrs_spath_options_default(&def);
        opt = &def;
    }
    size_t K = 0;
    mrs_status st = check_options(opt, err);
    if (!st) st = check_data(f_hz, H, use, coherence, n, opt, &K, err);
    if (st)
        return st;
    const char *nm = path_name(opt);
    mrs_spath_errors e;
    memset(&e, 0, sizeof e);
    search s;
    memset(&s, 0, sizeof s);
    s.o = opt;
    spath_bins bins;
    st = bins_make(f_hz, H, use, coherence, n, K, opt, &bins, err);
    if (st)
        return st;
    s.bins = &bins;
    size_t nd = opt->delay_search ? (size_t)opt->delay_max + 1 : 1;
    s.cap = nd * (opt->kind == MRS_SPATH_IIR && opt->auto_order ? opt->n_max : 1);
    s.trials = mrs_calloc(s.cap, sizeof *s.trials);
    s.Hm = mrs_malloc(bins.K * sizeof *s.Hm);
    mrs_spath_model *best = mrs_malloc(sizeof *best);
    if (!s.trials || !s.Hm || !best) {
        st = mrs_error_set(err, MRS_ENOMEM, "path %s: out of memory", nm);
        goto done;
    }
    if (opt->kind == MRS_SPATH_IIR) {
        size_t nmax = opt->auto_order ? opt->n_max : (opt->na > opt->nb ? opt->na : opt->nb);
        s.ws = spath_iir_ws_create(bins.K, nmax, err);
        if (!s.ws) {
            st = err->code;
            goto done;
        }
    }
    st = run_search(&s, best, err);
    if (st)
        goto done;

    /* the chosen model, its errors on the caller's grid, its modes */
    st = errors_compute(best, f_hz, H, use, coherence, n, opt, &e, err);
    if (st)
        goto done;
    *model = *best;
    snprintf(model->name, sizeof model->name, "%s", opt->name ? opt->name : "");
    model->band_lo = opt->band_lo;
    model->band_hi = opt->band_hi;
    model->max_phase_error_deg = e.max_phase_error_deg;
    model->max_magnitude_error_db = e.max_magnitude_error_db;
    model->rms_phase_error_deg = e.rms_phase_error_deg;
    model->rms_magnitude_error_db = e.rms_magnitude_error_db;
    model->max_phase_error_all_deg = e.max_phase_error_all_deg;
    model->criterion_met = e.criterion_met;
    model->fxlms_condition_met = e.fxlms_condition_met;
    model->n_modes = mrs_spath_modes(model, opt->band_lo, opt->band_hi, opt->resonance_zeta_max,
                                     model->modes, &model->first_resonance_hz,
                                     &model->first_resonance_zeta);
    if (report) {
        report->errors = e;
        report->n_fit_bins = bins.K;
        report->iterations = s.best_info.iterations;
        report->converged = s.best_info.converged;
        report->cond = s.best_rcond > 0.0 ? 1.0 / s.best_rcond : NAN;
        report->cond_monomial = s.ws ? spath_cond_monomial(&bins, model, s.ws) : NAN;
        double wsum = 0.0;
        for (size_t k = 0; k < bins.K; k++)
            wsum += bins.w[k];
        double complex *Hm = s.Hm;
        mrs_spath_response(model, bins.f, bins.K, Hm);
        double c = 0.0;
        for (size_t k = 0; k < bins.K; k++) {
            double complex d = Hm[k] - bins.H[k];
            c += bins.w[k] * (creal(d) * creal(d) + cimag(d) * cimag(d));
        }
        report->relative_rms_error = sqrt(c / wsum);
        report->n_trials = s.n_trials;
        report->trials = s.trials;
        s.trials = NULL;
    } else {
        mrs_spath_errors_free(&e);
    }
done:
    if (st)
        spath_model_clear(model);
    spath_iir_ws_destroy(s.ws);
    mrs_free(s.trials);
    mrs_free(s.Hm);
    mrs_free(best);
    bins_free(&bins);
    return st;
}
