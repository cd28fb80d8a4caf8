/* Butterworth design in second-order sections, causal and zero-phase
 * filtering, frequency response (SPEC §5.1). The design follows the steps of
 * scipy.signal.butter(..., output='sos') so the sections agree with scipy's. */
#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "dsp_internal.h"
#include "mrsusp/core.h"
#include "mrsusp/alloc.h"

/* The recursions for any processor (butter_kern.h): fma() is one
 * instruction where the processor fuses (aarch64, and x86 builds for it)
 * and exact software elsewhere; x86 processors with AVX2 + FMA take
 * butter_fma.c's compilation instead, the same bits. KERN_VFMA is a macro,
 * lane by lane: a function taking or returning the 32-byte vector would
 * change the ABI without AVX (GCC refuses that with -Werror=psabi). Its
 * arguments are plain variables or array elements (butter_kern.h). */
#define KERN_FMA(a, b, c) fma((a), (b), (c))
#define KERN_VFMA(a, b, c)                                                                     \
    ((kern_v4d){fma((a)[0], (b)[0], (c)[0]), fma((a)[1], (b)[1], (c)[1]),                     \
                fma((a)[2], (b)[2], (c)[2]), fma((a)[3], (b)[3], (c)[3])})
#include "butter_kern.h"

#define MAXSEC ((MRS_BUTTER_MAX_ORDER + 1) / 2)
#define MAXROOTS (MRS_BUTTER_MAX_ORDER + 1)

struct mrs_butter {
    unsigned order;
    mrs_band_type type;
    double fc, fs;
    size_t nsec;
    size_t padlen;
    double sos[MAXSEC * 6];
    double zi[MAXSEC * 2]; /* sosfilt_zi: steady state for a unit step */
    double state[MAXSEC * 2];
};

mrs_status mrs_dsp_check_finite(const double *x, size_t n, const char *what, mrs_error *err)
{
    if (mrs_all_finite(x, n)) /* the search for the culprit only when there is one */
        return MRS_OK;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return mrs_error_set(err, MRS_ENUMERIC, "%s: sample %zu is not finite (%g)", what, i,
                                 x[i]);
    return MRS_OK;
}

size_t mrs_dsp_fft_size(size_t n)
{
    if (n < 1)
        return 1;
    for (size_t m = n;; m++) {
        size_t r = m;
        while (r % 2 == 0)
            r /= 2;
        while (r % 3 == 0)
            r /= 3;
        while (r % 5 == 0)
            r /= 5;
        while (r % 7 == 0)
            r /= 7;
        if (r == 1)
            return m;
    }
}

/* ---- design ------------------------------------------------------------ */

/* A root list as scipy's zpk2sos holds it after _cplxreal: one entry per
 * conjugate pair (positive imaginary part) first, sorted by real part, then
 * the real roots sorted. "Real" means an imaginary part of exactly zero. */
typedef struct {
    double complex v[MAXROOTS];
    size_t n;
} roots;

static int is_real(double complex c)
{
    return cimag(c) == 0.0;
}

static void roots_delete(roots *r, size_t i)
{
    memmove(&r->v[i], &r->v[i + 1], (r->n - i - 1) * sizeof r->v[0]);
    r->n--;
}

/* scipy _cplxreal ordering (the pair members are exact conjugates here, so
 * averaging them changes nothing). Input: all roots, pairs given by their
 * upper member only (cplx) plus reals. */
static void roots_sort(roots *r)
{
    /* stable insertion sort: complex before real; within each by real part,
     * then |imag| (lexsort order) */
    for (size_t i = 1; i < r->n; i++) {
        double complex c = r->v[i];
        size_t j = i;
        while (j > 0) {
            double complex p = r->v[j - 1];
            int before;
            if (is_real(p) != is_real(c))
                before = !is_real(c) && is_real(p);
            else
                before = creal(c) < creal(p) ||
                         (creal(c) == creal(p) && fabs(cimag(c)) < fabs(cimag(p)));
            if (!before)
                break;
            r->v[j] = p;
            j--;
        }
        r->v[j] = c;
    }
}

/* idx_worst (digital): closest to the unit circle; first on ties (argmin).
 * If only_real, restrict to real entries; returns r->n when none. */
static size_t idx_worst(const roots *r, int only_real)
{
    size_t best = r->n;
    double bd = INFINITY;
    for (size_t i = 0; i < r->n; i++) {
        if (only_real && !is_real(r->v[i]))
            continue;
        double d = fabs(1.0 - cabs(r->v[i]));
        if (d < bd) {
            bd = d;
            best = i;
        }
    }
    return best;
}

/* _nearest_real_complex_idx: which = 0 any, 1 real, 2 complex. */
static size_t idx_nearest(const roots *r, double complex to, int which)
{
    size_t best = r->n;
    double bd = INFINITY;
    for (size_t i = 0; i < r->n; i++) {
        if (which == 1 && !is_real(r->v[i]))
            continue;
        if (which == 2 && is_real(r->v[i]))
            continue;
        double d = cabs(r->v[i] - to);
        if (d < bd) {
            bd = d;
            best = i;
        }
    }
    return best;
}

/* numpy.poly of up to two roots, right-aligned in 3 coefficients (real parts;
 * the roots given are real or a conjugate pair, as in zpk2tf). */
static void poly2(const double complex *rt, size_t nr, double *c)
{
    if (nr == 0) {
        c[0] = 0.0;
        c[1] = 0.0;
        c[2] = 1.0;
    } else if (nr == 1) {
        c[0] = 0.0;
        c[1] = 1.0;
        c[2] = creal(-rt[0]);
    } else {
        c[0] = 1.0;
        c[1] = creal(-rt[1] + -rt[0]);
        c[2] = creal((-rt[0]) * (-rt[1]));
    }
}

static void single_sos(const double complex *z, size_t nz, const double complex *p, size_t np,
                       double *row)
{
    poly2(z, nz, row);
    poly2(p, np, row + 3);
}

/* scipy zpk2sos(z, p, k, pairing='nearest') for a digital system with
 * len(z) == len(p) (Butterworth always). */
static void zpk2sos(roots *z, roots *p, double k, size_t nsec, double *sos)
{
    for (size_t si = nsec; si-- > 0;) {
        double *row = sos + 6 * si;
        size_t i1 = idx_worst(p, 0);
        double complex p1 = p->v[i1];
        roots_delete(p, i1);
        size_t nreal_p = 0, nreal_z = 0;
        for (size_t i = 0; i < p->n; i++)
            nreal_p += (size_t)is_real(p->v[i]);
        for (size_t i = 0; i < z->n; i++)
            nreal_z += (size_t)is_real(z->v[i]);

        if (is_real(p1) && nreal_p == 0) {
            /* special case (1): last remaining real pole */
            size_t iz = idx_nearest(z, p1, 1);
            double complex zz[2] = {z->v[iz], 0.0};
            double complex pp[2] = {p1, 0.0};
            roots_delete(z, iz);
            single_sos(zz, 2, pp, 2, row);
        } else if (p->n + 1 == z->n && !is_real(p1) && nreal_p == 1 && nreal_z == 1) {
            /* special case (2): must pair with a complex zero */
            size_t iz = idx_nearest(z, p1, 2);
            double complex zz[2] = {z->v[iz], conj(z->v[iz])};
            double complex pp[2] = {p1, conj(p1)};
            roots_delete(z, iz);
            single_sos(zz, 2, pp, 2, row);
        } else {
            double complex p2;
            if (is_real(p1)) {
                size_t i2 = idx_worst(p, 1);
                p2 = p->v[i2];
                roots_delete(p, i2);
            } else {
                p2 = conj(p1);
            }
            double complex pp[2] = {p1, p2};
            if (z->n > 0) {
                size_t iz = idx_nearest(z, p1, 0);
                double complex z1 = z->v[iz];
                roots_delete(z, iz);
                if (!is_real(z1)) {
                    double complex zz[2] = {z1, conj(z1)};
                    single_sos(zz, 2, pp, 2, row);
                } else if (z->n > 0) {
                    size_t iz2 = idx_nearest(z, p1, 1);
                    double complex zz[2] = {z1, z->v[iz2]};
                    roots_delete(z, iz2);
                    single_sos(zz, 2, pp, 2, row);
                } else {
                    single_sos(&z1, 1, pp, 2, row);
                }
            } else {
                single_sos(NULL, 0, pp, 2, row);
            }
        }
    }
    for (int j = 0; j < 3; j++)
        sos[j] *= k;
}

/* scipy lfilter_zi for one section (a0 = 1): steady state of the DF-II-T
 * delays for a unit step input, solving zi = A zi + B. */
static void section_zi(const double *s, double *zi)
{
    double b0 = s[0], b1 = s[1], b2 = s[2], a1 = s[4], a2 = s[5];
    double B0 = b1 - a1 * b0, B1 = b2 - a2 * b0;
    zi[0] = (B0 + B1) / (1.0 + a1 + a2);
    zi[1] = B1 - a2 * zi[0];
}

static void design(mrs_butter *bw)
{
    const unsigned N = bw->order;
    const double fs2 = 4.0; /* scipy designs at fs = 2: 2*fs */
    const double Wn = 2.0 * bw->fc / bw->fs;
    const double warped = 2.0 * 2.0 * tan(MRS_PI * Wn / 2.0);

    /* analog prototype poles -exp(j pi m / (2N)), m = -N+1, -N+3, ..., N-1 */
    double complex pa[MRS_BUTTER_MAX_ORDER];
    for (unsigned i = 0; i < N; i++) {
        double m = -(double)N + 1.0 + 2.0 * (double)i;
        pa[i] = -cexp(I * MRS_PI * m / (2.0 * (double)N));
        if (2 * i + 1 == N)
            pa[i] = -1.0; /* middle pole exactly real */
    }

    double complex pd[MRS_BUTTER_MAX_ORDER];
    double k;
    roots z = {.n = 0}, p = {.n = 0};
    if (bw->type == MRS_LOWPASS) {
        /* lp2lp_zpk, then bilinear_zpk (zeros at -1) */
        double complex den = 1.0;
        for (unsigned i = 0; i < N; i++) {
            double complex s = warped * pa[i];
            pd[i] = (fs2 + s) / (fs2 - s);
            den *= fs2 - s;
        }
        k = pow(warped, (double)N) * creal(1.0 / den);
        for (unsigned i = 0; i < N; i++)
            z.v[z.n++] = -1.0;
    } else {
        /* lp2hp_zpk (N zeros at the origin), then bilinear_zpk (zeros at +1) */
        double complex dp = 1.0, den = 1.0, num = 1.0;
        for (unsigned i = 0; i < N; i++) {
            dp *= -pa[i];
            double complex s = warped / pa[i];
            pd[i] = (fs2 + s) / (fs2 - s);
            den *= fs2 - s;
            num *= fs2;
        }
        k = creal(1.0 / dp) * creal(num / den);
        for (unsigned i = 0; i < N; i++)
            z.v[z.n++] = 1.0;
    }
    /* pd holds the conjugate pairs as pd[i], pd[N-1-i]: keep the upper one */
    for (unsigned i = 0; i < N; i++) {
        double complex c = pd[i];
        if (2 * i + 1 == N)
            c = creal(c);
        if (cimag(c) < 0.0)
            continue;
        p.v[p.n++] = c;
    }
    if (N % 2 == 1) { /* 'nearest' pads an odd count with a pole and zero at 0 */
        p.v[p.n++] = 0.0;
        z.v[z.n++] = 0.0;
    }
    roots_sort(&p);
    roots_sort(&z);
    bw->nsec = (N + 1) / 2;
    zpk2sos(&z, &p, k, bw->nsec, bw->sos);

    /* sosfilt_zi: each section's steady state, scaled by the DC gain of the
     * sections before it */
    double scale = 1.0;
    size_t nb2 = 0, na2 = 0;
    for (size_t s = 0; s < bw->nsec; s++) {
        const double *row = bw->sos + 6 * s;
        section_zi(row, bw->zi + 2 * s);
        bw->zi[2 * s] *= scale;
        bw->zi[2 * s + 1] *= scale;
        scale *= (row[0] + row[1] + row[2]) / (row[3] + row[4] + row[5]);
        nb2 += (size_t)(row[2] == 0.0);
        na2 += (size_t)(row[5] == 0.0);
    }
    size_t ntaps = 2 * bw->nsec + 1 - (nb2 < na2 ? nb2 : na2);
    bw->padlen = 3 * ntaps;
}

mrs_butter *mrs_butter_create(unsigned order, mrs_band_type type, double fc, double fs,
                              mrs_error *err)
{
    if (order < 1 || order > MRS_BUTTER_MAX_ORDER) {
        mrs_error_set(err, MRS_ERANGE, "butterworth: order %u outside 1..%d", order,
                      MRS_BUTTER_MAX_ORDER);
        return NULL;
    }
    if (type != MRS_LOWPASS && type != MRS_HIGHPASS) {
        mrs_error_set(err, MRS_EINVAL, "butterworth: band type %d is neither low- nor high-pass",
                      (int)type);
        return NULL;
    }
    if (!isfinite(fs) || fs <= 0.0) {
        mrs_error_set(err, MRS_EINVAL, "butterworth: sample rate fs = %g Hz must be finite and > 0",
                      fs);
        return NULL;
    }
    if (!isfinite(fc) || fc <= 0.0 || fc >= fs / 2.0) {
        mrs_error_set(err, MRS_ERANGE,
                      "butterworth: cut-off fc = %g Hz outside (0, fs/2) = (0, %g) Hz", fc,
                      fs / 2.0);
        return NULL;
    }
    mrs_butter *bw = mrs_calloc(1, sizeof *bw);
    if (!bw) {
        mrs_error_set(err, MRS_ENOMEM, "butterworth: out of memory");
        return NULL;
    }
    bw->order = order;
    bw->type = type;
    bw->fc = fc;
    bw->fs = fs;
    design(bw);
    return bw;
}

void mrs_butter_destroy(mrs_butter *bw)
{
    mrs_free(bw);
}

void mrs_butter_reset(mrs_butter *bw)
{
    if (bw)
        memset(bw->state, 0, sizeof bw->state);
}

size_t mrs_butter_nsections(const mrs_butter *bw)
{
    return bw ? bw->nsec : 0;
}

unsigned mrs_butter_order(const mrs_butter *bw)
{
    return bw ? bw->order : 0;
}

const double *mrs_butter_sos(const mrs_butter *bw)
{
    return bw ? bw->sos : NULL;
}

const double *mrs_butter_zi(const mrs_butter *bw)
{
    return bw ? bw->zi : NULL;
}

size_t mrs_butter_padlen(const mrs_butter *bw)
{
    return bw ? bw->padlen : 0;
}

/* Causal filtering from the state zi (kept): the processor's compilation. */
static void sosfilt(const double *sos, size_t nsec, double *zi, const double *x, double *y,
                    size_t n)
{
    if (mrs_dsp_have_fma())
        mrs_dsp_fma_sosfilt(sos, nsec, zi, x, y, n);
    else
        kern_sosfilt(sos, nsec, zi, x, y, n);
}

static void sosfilt4_inplace(const double *c, const double *zi0, double *v, size_t m, int dir)
{
    if (mrs_dsp_have_fma())
        mrs_dsp_fma_sosfilt4_inplace(c, zi0, v, m, dir);
    else
        kern_sosfilt4_inplace(c, zi0, v, m, dir);
}

mrs_status mrs_butter_execute(mrs_butter *bw, const double *x, double *y, size_t n,
                              mrs_error *err)
{
    if (!bw || !x || !y)
        return mrs_error_set(err, MRS_EINVAL, "butterworth filter: NULL %s",
                             !bw ? "filter" : !x ? "input x" : "output y");
    if (n == 0)
        return mrs_error_set(err, MRS_EINVAL, "butterworth filter: empty input (n = 0)");
    mrs_status st = mrs_dsp_check_finite(x, n, "butterworth filter: input", err);
    if (st)
        return st;
    sosfilt(bw->sos, bw->nsec, bw->state, x, y, n);
    return MRS_OK;
}

void mrs_butter_filter_fresh(const mrs_butter *bw, const double *x, double *y, size_t n)
{
    double st[MAXSEC * 2] = {0};
    sosfilt(bw->sos, bw->nsec, st, x, y, n);
}

static void reverse(double *v, size_t m)
{
    for (size_t i = 0, j = m - 1; i < j; i++, j--) {
        double t = v[i];
        v[i] = v[j];
        v[j] = t;
    }
}

void mrs_butter_filtfilt_inplace(const mrs_butter *bw, const double *x, size_t n, double *work)
{
    const size_t e = bw->padlen, m = n + 2 * e;
    double *ext = work;
    /* odd extension (scipy odd_ext) */
    for (size_t i = 0; i < e; i++) {
        ext[i] = 2.0 * x[0] - x[e - i];
        ext[e + n + i] = 2.0 * x[n - 1] - x[n - 2 - i];
    }
    memcpy(ext + e, x, n * sizeof *x);

    double z[MAXSEC * 2];
    for (size_t i = 0; i < 2 * bw->nsec; i++)
        z[i] = bw->zi[i] * ext[0];
    if (bw->nsec == 4) {
        sosfilt4_inplace(bw->sos, z, ext, m, 1);
        /* backward pass: the reversed sequence's first sample is the last */
        for (size_t i = 0; i < 8; i++)
            z[i] = bw->zi[i] * ext[m - 1];
        sosfilt4_inplace(bw->sos, z, ext, m, -1);
        return;
    }
    sosfilt(bw->sos, bw->nsec, z, ext, ext, m);
    /* backward pass on the reversed sequence: reverse in place, filter, reverse */
    reverse(ext, m);
    for (size_t i = 0; i < 2 * bw->nsec; i++)
        z[i] = bw->zi[i] * ext[0];
    sosfilt(bw->sos, bw->nsec, z, ext, ext, m);
    reverse(ext, m);
}

/* ---- several channels at once (SPEC §5.1) ------------------------------ */

size_t mrs_butter_filtfilt_multi_work(const mrs_butter *bw, size_t n)
{
    return KERN_LANES * (n + 2 * bw->padlen);
}

void mrs_butter_filtfilt_multi(const mrs_butter *bw, size_t nch, const mrs_dsp_chan *x,
                               size_t n, size_t q, size_t first, size_t count,
                               double *const *y, double *work)
{
    if (bw->nsec != 4) {
        /* other orders: one channel at a time, from a copy of it */
        for (size_t c = 0; c < nch; c++) {
            double *xc = work + n + 2 * bw->padlen;
            for (size_t j = 0; j < n; j++)
                xc[j] = kern_chan_at(&x[c], j);
            mrs_butter_filtfilt_inplace(bw, xc, n, work);
            for (size_t j = 0; j < count; j++)
                y[c][j] = work[bw->padlen + first + j * q];
        }
        return;
    }
    const int fused = mrs_dsp_have_fma();
    const kern_filter f = {bw->sos, bw->zi, bw->nsec, bw->padlen};
    for (size_t c = 0; c < nch; c += KERN_LANES) {
        const size_t k = nch - c < KERN_LANES ? nch - c : KERN_LANES;
        if (fused)
            mrs_dsp_fma_filtfilt4(bw->sos, bw->zi, bw->padlen, k, x + c, n, q, first, count,
                                  y + c, work);
        else
            kern_filtfilt4(&f, k, x + c, n, q, first, count, y + c, work);
    }
}

void mrs_butter_filtfilt_ws(const mrs_butter *bw, const double *x, double *y, size_t n,
                            double *work)
{
    mrs_butter_filtfilt_inplace(bw, x, n, work);
    memmove(y, work + bw->padlen, n * sizeof *y); /* y may be the work buffer itself */
}

mrs_status mrs_butter_filtfilt(const mrs_butter *bw, const double *x, double *y, size_t n,
                               mrs_error *err)
{
    if (!bw || !x || !y)
        return mrs_error_set(err, MRS_EINVAL, "zero-phase filter: NULL %s",
                             !bw ? "filter" : !x ? "input x" : "output y");
    if (n <= bw->padlen)
        return mrs_error_set(err, MRS_ESHORT,
                             "zero-phase filter: signal of %zu samples is too short; the "
                             "order-%u filter pads %zu samples at each end and needs more than %zu",
                             n, bw->order, bw->padlen, bw->padlen);
    mrs_status st = mrs_dsp_check_finite(x, n, "zero-phase filter: input", err);
    if (st)
        return st;
    if (n > (SIZE_MAX / sizeof(double)) - 2 * bw->padlen)
        return mrs_error_set(err, MRS_ENOMEM, "zero-phase filter: %zu samples too many", n);
    double *work = mrs_malloc((n + 2 * bw->padlen) * sizeof *work);
    if (!work)
        return mrs_error_set(err, MRS_ENOMEM,
                             "zero-phase filter: out of memory for %zu work samples",
                             n + 2 * bw->padlen);
    mrs_butter_filtfilt_ws(bw, x, y, n, work);
    mrs_free(work);
    return MRS_OK;
}

mrs_status mrs_butter_response(const mrs_butter *bw, const double *f, size_t nf, double *mag,
                               double *phase, mrs_error *err)
{
    if (!bw || !f)
        return mrs_error_set(err, MRS_EINVAL, "filter response: NULL %s",
                             !bw ? "filter" : "frequency array");
    if (nf == 0)
        return mrs_error_set(err, MRS_EINVAL, "filter response: no frequencies (nf = 0)");
    mrs_status st = mrs_dsp_check_finite(f, nf, "filter response: frequency", err);
    if (st)
        return st;
    for (size_t i = 0; i < nf; i++) {
        double w = 2.0 * MRS_PI * f[i] / bw->fs;
        double complex z1 = cexp(-I * w), z2 = z1 * z1;
        double complex h = 1.0;
        for (size_t s = 0; s < bw->nsec; s++) {
            const double *c = bw->sos + 6 * s;
            h *= (c[0] + c[1] * z1 + c[2] * z2) / (c[3] + c[4] * z1 + c[5] * z2);
        }
        if (mag)
            mag[i] = cabs(h);
        if (phase)
            phase[i] = carg(h);
    }
    return MRS_OK;
}
