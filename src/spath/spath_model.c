/* Secondary-path models (SPEC §10): the factored form and its sections, the
 * expanded b, a, models from coefficients, the frequency response, the modes
 * and the real-time filter. */
#include <complex.h>
#include <math.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_poly.h>

#include "mrsusp/alloc.h"
#include "spath_internal.h"

void spath_model_clear(mrs_spath_model *m)
{
    memset(m, 0, sizeof *m);
    m->a[0] = 1.0;
    m->first_resonance_hz = m->first_resonance_zeta = NAN;
    m->band_lo = m->band_hi = NAN;
    m->max_phase_error_deg = m->max_magnitude_error_db = NAN;
    m->rms_phase_error_deg = m->rms_magnitude_error_db = NAN;
    m->max_phase_error_all_deg = NAN;
}

double spath_phase_error_deg(double complex model, double complex ref)
{
    double d = carg(model * conj(ref)) * MRS_DEG_PER_RAD;
    return d <= -180.0 ? d + 360.0 : d;
}

int spath_pair_roots(double complex *r, size_t n)
{
    double complex up[MRS_SPATH_MAX_ORDER], re[MRS_SPATH_MAX_ORDER];
    size_t nu = 0, nl = 0, nr = 0;
    if (n > MRS_SPATH_MAX_ORDER)
        return -1;
    for (size_t i = 0; i < n; i++) {
        if (cimag(r[i]) > 0.0)
            up[nu++] = r[i];
        else if (cimag(r[i]) < 0.0)
            nl++;
        else
            re[nr++] = r[i];
    }
    if (nu != nl)
        return -1;
    /* The lower members are the conjugates of the upper ones up to rounding
     * (a real matrix's eigenvalues, a real polynomial's roots): use the upper
     * ones exactly, so that every section has real coefficients. */
    size_t k = 0;
    for (size_t i = 0; i < nu; i++) {
        r[k++] = up[i];
        r[k++] = conj(up[i]);
    }
    for (size_t i = 0; i < nr; i++)
        r[k++] = re[i];
    return 0;
}

/* ---- sections -------------------------------------------------------------- */

/* A group of at most two first-order factors (1 − r u), or u for a root at
 * infinity, that becomes one quadratic in u = z⁻¹. */
typedef struct group {
    double q[3];  /* c0 + c1 u + c2 u² */
    double complex rep; /* a representative root (pairing by distance) */
    int infinite; /* zero group holding a root at infinity */
} group;

static void group_pair(group *g, double complex r)
{
    g->q[0] = 1.0;
    g->q[1] = -2.0 * creal(r);
    g->q[2] = creal(r) * creal(r) + cimag(r) * cimag(r);
    g->rep = r;
    g->infinite = 0;
}

/* Real first-order factors: roots (finite) then n_inf roots at infinity. */
static size_t group_reals(group *g, const double complex *r, size_t n, size_t n_inf)
{
    size_t ng = 0, total = n + n_inf;
    for (size_t i = 0; i < total; i += 2) {
        double f1[2], f2[2] = {1.0, 0.0};
        int inf1 = i >= n, inf2 = 0;
        f1[0] = inf1 ? 0.0 : 1.0;
        f1[1] = inf1 ? 1.0 : -creal(r[i]);
        if (i + 1 < total) {
            inf2 = i + 1 >= n;
            f2[0] = inf2 ? 0.0 : 1.0;
            f2[1] = inf2 ? 1.0 : -creal(r[i + 1]);
        }
        g[ng].q[0] = f1[0] * f2[0];
        g[ng].q[1] = f1[0] * f2[1] + f1[1] * f2[0];
        g[ng].q[2] = f1[1] * f2[1];
        g[ng].rep = inf1 ? 0.0 : r[i];
        g[ng].infinite = inf1 || inf2;
        ng++;
    }
    return ng;
}

/* Split conjugate-paired roots (spath_pair_roots order) into groups. */
static size_t make_groups(group *g, const double complex *r, size_t n, size_t n_inf)
{
    size_t ng = 0, i = 0;
    while (i < n && cimag(r[i]) > 0.0) {
        group_pair(&g[ng++], r[i]);
        i += 2;
    }
    return ng + group_reals(g + ng, r + i, n - i, n_inf);
}

static double pole_group_radius(const group *g)
{
    /* |p|² = q2 for a pair; for two reals the larger |root| */
    double c = g->q[1], d = g->q[2];
    double disc = c * c - 4.0 * d;
    if (disc < 0.0)
        return sqrt(d);
    double s = sqrt(disc);
    return fmax(fabs((-c + s) / 2.0), fabs((-c - s) / 2.0));
}

/* Sections by pole groups ordered from the farthest from the unit circle to
 * the closest (the closest last, as scipy's zpk2sos), each with the nearest
 * remaining zero group; extra zero groups come first with A = 1. */
static size_t build_sections(mrs_spath_model *m, group *pg, size_t np, group *zg, size_t nz)
{
    /* sort pole groups by radius ascending (insertion sort, ≤ 12 groups) */
    for (size_t i = 1; i < np; i++) {
        group t = pg[i];
        double rt = pole_group_radius(&t);
        size_t j = i;
        while (j > 0 && pole_group_radius(&pg[j - 1]) > rt) {
            pg[j] = pg[j - 1];
            j--;
        }
        pg[j] = t;
    }
    size_t nsec = np > nz ? np : nz;
    int taken[MRS_SPATH_MAX_SECTIONS] = {0};
    size_t s = nsec;
    for (size_t i = np; i-- > 0;) {
        s--;
        size_t best = nz;
        double bd = INFINITY;
        for (size_t j = 0; j < nz; j++) {
            if (taken[j])
                continue;
            double dd = zg[j].infinite ? 1e300 : cabs(zg[j].rep - pg[i].rep);
            if (best == nz || dd < bd) {
                best = j;
                bd = dd;
            }
        }
        double *row = m->sos[s];
        row[3] = 1.0;
        row[4] = pg[i].q[1];
        row[5] = pg[i].q[2];
        if (best < nz) {
            taken[best] = 1;
            memcpy(row, zg[best].q, 3 * sizeof(double));
        } else {
            row[0] = 1.0;
            row[1] = row[2] = 0.0;
        }
    }
    for (size_t j = 0; j < nz && s > 0; j++) {
        if (taken[j])
            continue;
        double *row = m->sos[--s];
        memcpy(row, zg[j].q, 3 * sizeof(double));
        row[3] = 1.0;
        row[4] = row[5] = 0.0;
    }
    return nsec;
}

/* p ← p · q (q of degree 2), p of degree *deg. */
static void poly_mul2(double *p, size_t *deg, const double *q)
{
    size_t n = *deg;
    double out[2 * MRS_SPATH_MAX_SECTIONS + 1] = {0};
    for (size_t i = 0; i <= n; i++)
        for (size_t j = 0; j < 3; j++)
            out[i + j] += p[i] * q[j];
    *deg = n + 2;
    memcpy(p, out, (*deg + 1) * sizeof(double));
}

mrs_status spath_model_set_zpk(mrs_spath_model *m, const double complex *poles, size_t na,
                               const double complex *zeros, size_t nz, double gain, size_t nb,
                               mrs_error *err)
{
    if (na > MRS_SPATH_MAX_ORDER || nb > MRS_SPATH_MAX_ORDER || nz > nb)
        return mrs_error_set(err, MRS_ERANGE, "IIR order (%zu, %zu) with %zu zeros out of range",
                             na, nb, nz);
    if (!isfinite(gain))
        return mrs_error_set(err, MRS_ENUMERIC, "IIR (%zu, %zu): gain is not finite", na, nb);
    for (size_t i = 0; i < na; i++)
        if (!isfinite(creal(poles[i])) || !isfinite(cimag(poles[i])))
            return mrs_error_set(err, MRS_ENUMERIC, "IIR (%zu, %zu): pole %zu is not finite",
                                 na, nb, i);
    for (size_t i = 0; i < nz; i++)
        if (!isfinite(creal(zeros[i])) || !isfinite(cimag(zeros[i])))
            return mrs_error_set(err, MRS_ENUMERIC, "IIR (%zu, %zu): zero %zu is not finite",
                                 na, nb, i);
    m->kind = MRS_SPATH_IIR;
    m->na = na;
    m->nb = nb;
    m->n_poles = na;
    m->n_zeros = nz;
    memcpy(m->poles, poles, na * sizeof *poles);
    memcpy(m->zeros, zeros, nz * sizeof *zeros);
    if (spath_pair_roots(m->poles, na) || spath_pair_roots(m->zeros, nz))
        return mrs_error_set(err, MRS_ENUMERIC,
                             "IIR (%zu, %zu): complex roots do not form conjugate pairs", na, nb);
    m->gain = gain;

    group pg[MRS_SPATH_MAX_SECTIONS + 1], zg[MRS_SPATH_MAX_SECTIONS + 1];
    size_t npg = make_groups(pg, m->poles, na, 0);
    size_t nzg = make_groups(zg, m->zeros, nz, nb - nz);
    memset(m->sos, 0, sizeof m->sos);
    m->nsos = build_sections(m, pg, npg, zg, nzg);
    if (m->nsos == 0) { /* a constant: one trivial section carries the gain */
        m->nsos = 1;
        m->sos[0][0] = 1.0;
        m->sos[0][3] = 1.0;
    }
    for (size_t j = 0; j < 3; j++)
        m->sos[0][j] *= gain;

    /* b, a: the products of the sections (their degrees are nb, na exactly) */
    double pb[2 * MRS_SPATH_MAX_SECTIONS + 1] = {1.0}, pa[2 * MRS_SPATH_MAX_SECTIONS + 1] = {1.0};
    size_t db = 0, da = 0;
    for (size_t s = 0; s < m->nsos; s++) {
        poly_mul2(pb, &db, m->sos[s]);
        poly_mul2(pa, &da, m->sos[s] + 3);
    }
    memset(m->b, 0, sizeof m->b);
    memset(m->a, 0, sizeof m->a);
    memcpy(m->b, pb, (nb + 1) * sizeof(double));
    memcpy(m->a, pa, (na + 1) * sizeof(double));
    return MRS_OK;
}

/* ---- models from coefficients ------------------------------------------------ */

/* Roots in z of c[0] + c[1] z + … + c[deg] z^deg (c[deg] ≠ 0) into r. */
static mrs_status poly_roots(const double *c, size_t deg, double complex *r, mrs_error *err)
{
    size_t nzero = 0;
    while (nzero < deg && c[nzero] == 0.0)
        r[nzero++] = 0.0; /* roots at z = 0 */
    size_t n = deg - nzero;
    if (n == 0)
        return MRS_OK;
    if (n == 1) {
        r[nzero] = -c[nzero] / c[deg];
        return MRS_OK;
    }
    double *zz = mrs_malloc(2 * n * sizeof *zz);
    gsl_poly_complex_workspace *w = zz ? gsl_poly_complex_workspace_alloc(n + 1) : NULL;
    if (!w) {
        mrs_free(zz);
        return mrs_error_set(err, MRS_ENOMEM, "polynomial roots: out of memory");
    }
    int st = gsl_poly_complex_solve(c + nzero, n + 1, w, zz);
    gsl_poly_complex_workspace_free(w);
    if (st == GSL_SUCCESS)
        for (size_t i = 0; i < n; i++)
            r[nzero + i] = zz[2 * i] + I * zz[2 * i + 1]; /* finite roots; no CMPLX in clang */
    mrs_free(zz);
    if (st != GSL_SUCCESS)
        return mrs_error_set(err, MRS_ENUMERIC,
                             "polynomial roots of degree %zu: GSL QR iteration failed", deg);
    return MRS_OK;
}

static mrs_status check_rate(double fs, unsigned delay, mrs_error *err)
{
    if (!isfinite(fs) || fs <= 0.0)
        return mrs_error_set(err, MRS_EINVAL, "model sample rate fs = %g Hz must be finite and > 0",
                             fs);
    if (delay > MRS_SPATH_MAX_DELAY)
        return mrs_error_set(err, MRS_ERANGE, "delay %u samples above the largest, %d", delay,
                             MRS_SPATH_MAX_DELAY);
    return MRS_OK;
}

static mrs_status check_coeffs(const double *x, size_t n, const char *what, mrs_error *err)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return mrs_error_set(err, MRS_EINVAL, "%s[%zu] = %g is not finite", what, i, x[i]);
    return MRS_OK;
}

mrs_status mrs_spath_model_from_ba(const double *b, size_t nb, const double *a, size_t na,
                                   double fs, unsigned delay, mrs_spath_model *m,
                                   mrs_error *err)
{
    mrs_library_init();
    if (!b || !a || !m)
        return mrs_error_set(err, MRS_EINVAL, "spath model from b, a: NULL %s",
                             !b ? "b" : !a ? "a" : "model");
    if (na > MRS_SPATH_MAX_ORDER || nb > MRS_SPATH_MAX_ORDER)
        return mrs_error_set(err, MRS_ERANGE, "IIR order (na %zu, nb %zu) outside 0..%d", na, nb,
                             MRS_SPATH_MAX_ORDER);
    mrs_status st = check_rate(fs, delay, err);
    if (!st) st = check_coeffs(b, nb + 1, "b", err);
    if (!st) st = check_coeffs(a, na + 1, "a", err);
    if (st)
        return st;
    if (a[0] == 0.0)
        return mrs_error_set(err, MRS_EINVAL, "a[0] = 0: the model is not causal");
    size_t k0 = 0; /* leading zero b: roots at z = ∞ (one-sample delays) */
    while (k0 <= nb && b[k0] == 0.0)
        k0++;
    if (k0 > nb)
        return mrs_error_set(err, MRS_EINVAL, "b is all zero");

    double bn[MRS_SPATH_MAX_ORDER + 1], an[MRS_SPATH_MAX_ORDER + 1];
    for (size_t i = 0; i <= nb; i++)
        bn[i] = b[i] / a[0];
    for (size_t i = 0; i <= na; i++)
        an[i] = a[i] / a[0];
    /* poles: roots of z^na A(1/z) = z^na + a1 z^(na−1) + … + a_na (ascending c[i] = a_(na−i)) */
    double c[MRS_SPATH_MAX_ORDER + 1];
    double complex poles[MRS_SPATH_MAX_ORDER], zeros[MRS_SPATH_MAX_ORDER];
    for (size_t i = 0; i <= na; i++)
        c[i] = an[na - i];
    st = poly_roots(c, na, poles, err);
    /* zeros: roots of z^nb B(1/z) of degree nb − k0 (ascending c[i] = b_(nb−i)) */
    size_t nz = nb - k0;
    for (size_t i = 0; i <= nz && !st; i++)
        c[i] = bn[nb - i];
    if (!st) st = poly_roots(c, nz, zeros, err);
    spath_model_clear(m);
    if (!st) st = spath_model_set_zpk(m, poles, na, zeros, nz, bn[k0], nb, err);
    if (st) {
        spath_model_clear(m);
        return st;
    }
    /* keep the given coefficients exactly (the sections are their factored form) */
    memcpy(m->b, bn, (nb + 1) * sizeof(double));
    memcpy(m->a, an, (na + 1) * sizeof(double));
    m->fs = fs;
    m->delay = delay;
    m->n_modes = mrs_spath_modes(m, 0.0, fs / 2.0, 0.3, m->modes, &m->first_resonance_hz,
                                 &m->first_resonance_zeta);
    return MRS_OK;
}

mrs_status mrs_spath_model_from_fir(const double *h, size_t taps, double fs, unsigned delay,
                                    mrs_spath_model *m, mrs_error *err)
{
    if (!h || !m)
        return mrs_error_set(err, MRS_EINVAL, "spath FIR model: NULL %s", !h ? "h" : "model");
    if (taps < 1 || taps > MRS_SPATH_MAX_TAPS)
        return mrs_error_set(err, MRS_ERANGE, "FIR length %zu outside 1..%d", taps,
                             MRS_SPATH_MAX_TAPS);
    mrs_status st = check_rate(fs, delay, err);
    if (!st) st = check_coeffs(h, taps, "h", err);
    if (st)
        return st;
    spath_model_clear(m);
    m->kind = MRS_SPATH_FIR;
    m->fs = fs;
    m->delay = delay;
    m->nb = taps - 1;
    m->na = 0;
    memcpy(m->b, h, taps * sizeof *h);
    return MRS_OK;
}

/* ---- response ---------------------------------------------------------------- */

/* Σ c[i] u^i by Horner. */
static double complex horner(const double *c, size_t deg, double complex u)
{
    double complex s = c[deg];
    for (size_t i = deg; i-- > 0;)
        s = s * u + c[i];
    return s;
}

void mrs_spath_response(const mrs_spath_model *m, const double *f_hz, size_t n,
                        double complex *H)
{
    if (!m || !f_hz || !H)
        return;
    for (size_t k = 0; k < n; k++) {
        double th = 2.0 * MRS_PI * f_hz[k] / m->fs;
        double complex u = cexp(-I * th);
        double complex h;
        if (m->kind == MRS_SPATH_IIR && m->nsos > 0) {
            h = 1.0;
            for (size_t s = 0; s < m->nsos; s++) {
                const double *r = m->sos[s];
                h *= (r[0] + u * (r[1] + u * r[2])) / (r[3] + u * (r[4] + u * r[5]));
            }
        } else if (m->kind == MRS_SPATH_IIR) {
            h = horner(m->b, m->nb, u) / horner(m->a, m->na, u);
        } else {
            h = horner(m->b, m->nb, u);
        }
        /* the delay exactly, without accumulating powers of u */
        H[k] = h * cexp(-I * th * (double)m->delay);
    }
}

/* ---- modes ---------------------------------------------------------------------- */

size_t mrs_spath_modes(const mrs_spath_model *m, double f_lo, double f_hi, double zeta_max,
                       mrs_spath_mode *modes, double *f_first, double *zeta_first)
{
    size_t nm = 0;
    if (f_first)
        *f_first = NAN;
    if (zeta_first)
        *zeta_first = NAN;
    if (!m || !modes || m->kind != MRS_SPATH_IIR)
        return 0;
    for (size_t i = 0; i < m->n_poles && i < MRS_SPATH_MAX_ORDER; i++) {
        double complex p = m->poles[i];
        if (cimag(p) < 0.0 || cabs(p) == 0.0)
            continue; /* the lower member of a pair; a pure delay */
        double complex s = m->fs * clog(p);
        double w = cabs(s);
        mrs_spath_mode md = {w / (2.0 * MRS_PI), w > 0.0 ? -creal(s) / w : 1.0};
        size_t j = nm++;
        while (j > 0 && modes[j - 1].f_n > md.f_n) {
            modes[j] = modes[j - 1];
            j--;
        }
        modes[j] = md;
    }
    for (size_t i = 0; i < nm; i++) {
        if (modes[i].f_n >= f_lo && modes[i].f_n <= f_hi && modes[i].zeta <= zeta_max) {
            if (f_first)
                *f_first = modes[i].f_n;
            if (zeta_first)
                *zeta_first = modes[i].zeta;
            break;
        }
    }
    return nm;
}

/* ---- the real-time filter ------------------------------------------------------ */

struct mrs_spath_filter {
    int mode;                 /* 0 cascade, 1 direct form, 2 FIR */
    size_t nsec;
    double sos[MRS_SPATH_MAX_SECTIONS][6];
    double z[MRS_SPATH_MAX_SECTIONS][2];
    size_t order;             /* direct form: max(na, nb) */
    double b[MRS_SPATH_MAX_ORDER + 1], a[MRS_SPATH_MAX_ORDER + 1];
    double s[MRS_SPATH_MAX_ORDER + 1];
    size_t taps, pos;         /* FIR */
    double *h, *buf;          /* h[taps], buf[2 taps] */
    unsigned delay;
    size_t dpos;
    double *dline;            /* delay[delay] */
};

static mrs_status filter_check(const mrs_spath_model *m, mrs_error *err)
{
    mrs_status st = check_rate(m->fs, m->delay, err);
    if (st)
        return st;
    if (m->kind == MRS_SPATH_FIR) {
        if (m->nb + 1 > MRS_SPATH_MAX_TAPS)
            return mrs_error_set(err, MRS_ERANGE, "FIR length %zu above %d", m->nb + 1,
                                 MRS_SPATH_MAX_TAPS);
        return check_coeffs(m->b, m->nb + 1, "h", err);
    }
    if (m->kind != MRS_SPATH_IIR)
        return mrs_error_set(err, MRS_EINVAL, "model kind %d is neither IIR nor FIR", (int)m->kind);
    if (m->nsos > MRS_SPATH_MAX_SECTIONS)
        return mrs_error_set(err, MRS_ERANGE, "%zu sections, at most %d", m->nsos,
                             MRS_SPATH_MAX_SECTIONS);
    if (m->nsos > 0)
        return check_coeffs(&m->sos[0][0], 6 * m->nsos, "sos", err);
    if (m->na > MRS_SPATH_MAX_ORDER || m->nb > MRS_SPATH_MAX_ORDER)
        return mrs_error_set(err, MRS_ERANGE, "IIR order (na %zu, nb %zu) outside 0..%d", m->na,
                             m->nb, MRS_SPATH_MAX_ORDER);
    st = check_coeffs(m->b, m->nb + 1, "b", err);
    if (!st) st = check_coeffs(m->a, m->na + 1, "a", err);
    if (!st && m->a[0] == 0.0)
        st = mrs_error_set(err, MRS_EINVAL, "a[0] = 0: the model is not causal");
    return st;
}

mrs_spath_filter *mrs_spath_filter_create(const mrs_spath_model *m, mrs_error *err)
{
    if (!m) {
        mrs_error_set(err, MRS_EINVAL, "spath filter: NULL model");
        return NULL;
    }
    if (filter_check(m, err))
        return NULL;
    mrs_spath_filter *f = mrs_calloc(1, sizeof *f);
    if (!f) {
        mrs_error_set(err, MRS_ENOMEM, "spath filter: out of memory");
        return NULL;
    }
    f->delay = m->delay;
    if (m->delay > 0)
        f->dline = mrs_calloc(m->delay, sizeof *f->dline);
    if (m->kind == MRS_SPATH_FIR) {
        f->mode = 2;
        f->taps = m->nb + 1;
        f->h = mrs_malloc(f->taps * sizeof *f->h);
        f->buf = mrs_calloc(2 * f->taps, sizeof *f->buf);
        if (f->h)
            memcpy(f->h, m->b, f->taps * sizeof *f->h);
    } else if (m->nsos > 0) {
        f->mode = 0;
        f->nsec = m->nsos;
        memcpy(f->sos, m->sos, sizeof f->sos);
    } else {
        /* direct form II transposed over b, a normalised by a[0] */
        f->mode = 1;
        f->order = m->na > m->nb ? m->na : m->nb;
        for (size_t i = 0; i <= m->nb; i++)
            f->b[i] = m->b[i] / m->a[0];
        for (size_t i = 0; i <= m->na; i++)
            f->a[i] = m->a[i] / m->a[0];
    }
    if ((m->delay > 0 && !f->dline) || (f->mode == 2 && (!f->h || !f->buf))) {
        mrs_spath_filter_destroy(f);
        mrs_error_set(err, MRS_ENOMEM, "spath filter: out of memory");
        return NULL;
    }
    return f;
}

double mrs_spath_filter_step(mrs_spath_filter *f, double x)
{
    if (f->delay > 0) {
        double old = f->dline[f->dpos];
        f->dline[f->dpos] = x;
        f->dpos = f->dpos + 1 == f->delay ? 0 : f->dpos + 1;
        x = old;
    }
    if (f->mode == 0) {
        for (size_t s = 0; s < f->nsec; s++) {
            const double *c = f->sos[s];
            double *z = f->z[s];
            double y = c[0] * x + z[0];
            z[0] = c[1] * x - c[4] * y + z[1];
            z[1] = c[2] * x - c[5] * y;
            x = y;
        }
        return x;
    }
    if (f->mode == 1) {
        size_t n = f->order;
        double y = f->b[0] * x + (n > 0 ? f->s[0] : 0.0);
        for (size_t i = 0; i < n; i++)
            f->s[i] = f->b[i + 1] * x - f->a[i + 1] * y + (i + 1 < n ? f->s[i + 1] : 0.0);
        return y;
    }
    f->pos = f->pos == 0 ? f->taps - 1 : f->pos - 1;
    f->buf[f->pos] = f->buf[f->pos + f->taps] = x;
    const double *v = f->buf + f->pos;
    double y = 0.0;
    for (size_t i = 0; i < f->taps; i++)
        y += f->h[i] * v[i];
    return y;
}

void mrs_spath_filter_reset(mrs_spath_filter *f)
{
    if (!f)
        return;
    memset(f->z, 0, sizeof f->z);
    memset(f->s, 0, sizeof f->s);
    if (f->buf)
        memset(f->buf, 0, 2 * f->taps * sizeof *f->buf);
    if (f->dline)
        memset(f->dline, 0, f->delay * sizeof *f->dline);
    f->pos = f->dpos = 0;
}

void mrs_spath_filter_destroy(mrs_spath_filter *f)
{
    if (!f)
        return;
    mrs_free(f->h);
    mrs_free(f->buf);
    mrs_free(f->dline);
    mrs_free(f);
}
