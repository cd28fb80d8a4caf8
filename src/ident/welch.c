/* Welch auto- and cross-spectra with stored segment spectra (SPEC §5.6, §5.7). */
#include "mrsusp/welch.h"

#include <complex.h>
#include <fftw3.h> /* after complex.h: fftw_complex is then double complex */
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "dsp/dsp_internal.h"
#include "mrsusp/alloc.h"
#include "welch_internal.h"

struct mrs_welch {
    size_t n, nch, L, noverlap, step, nfft, nseg, nr, nf;
    double fs;
    mrs_welch_options opt; /* effective values; user_window points at win */
    double *win;           /* L */
    double *freq;          /* nf */
    double *scale;         /* nf: c_k · (density or spectrum factor) / K */
    double *in;            /* nfft, FFTW input */
    double complex *out;   /* nr, FFTW output */
    double complex *spec;  /* nch · nseg · nr: segment spectra, channel-major */
    unsigned char *stored; /* nch */
    fftw_plan plan;
};

void mrs_welch_options_default(mrs_welch_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->window = MRS_WINDOW_HAMMING;
    opt->user_window = NULL;
    opt->nperseg = 0;
    opt->noverlap = -1;
    opt->nfft = 0;
    opt->sides = MRS_WELCH_ONESIDED;
    opt->scaling = MRS_WELCH_DENSITY;
    opt->detrend_mean = 0;
}

static const char *window_name(mrs_window_type t)
{
    switch (t) {
    case MRS_WINDOW_HAMMING: return "hamming";
    case MRS_WINDOW_HANN: return "hann";
    case MRS_WINDOW_HANN_PERIODIC: return "hann-periodic";
    case MRS_WINDOW_RECTANGULAR: return "rectangular";
    case MRS_WINDOW_USER: return "user";
    }
    return "?";
}

/* Fill w[0..L-1]; returns MRS_OK or MRS_EINVAL for a bad user window. */
static mrs_status make_window(double *w, size_t L, const mrs_welch_options *opt, mrs_error *err)
{
    const double twopi = 6.283185307179586476925286766559;
    switch (opt->window) {
    case MRS_WINDOW_HAMMING:
        for (size_t k = 0; k < L; k++)
            w[k] = 0.54 - 0.46 * cos(twopi * (double)k / (double)(L - 1));
        return MRS_OK;
    case MRS_WINDOW_HANN:
        for (size_t k = 0; k < L; k++)
            w[k] = 0.5 - 0.5 * cos(twopi * (double)k / (double)(L - 1));
        return MRS_OK;
    case MRS_WINDOW_HANN_PERIODIC:
        for (size_t k = 0; k < L; k++)
            w[k] = 0.5 - 0.5 * cos(twopi * (double)k / (double)L);
        return MRS_OK;
    case MRS_WINDOW_RECTANGULAR:
        for (size_t k = 0; k < L; k++)
            w[k] = 1.0;
        return MRS_OK;
    case MRS_WINDOW_USER:
        if (!opt->user_window)
            return mrs_error_set(err, MRS_EINVAL,
                                 "welch: window 'user' needs user_window (%zu values)", L);
        for (size_t k = 0; k < L; k++) {
            if (!isfinite(opt->user_window[k]))
                return mrs_error_set(err, MRS_EINVAL,
                                     "welch: user window value %zu is not finite", k);
            w[k] = opt->user_window[k];
        }
        return MRS_OK;
    }
    return mrs_error_set(err, MRS_EINVAL, "welch: unknown window type %d", (int)opt->window);
}

/* Resolve the automatic values and validate every option (SPEC §5.6). */
static mrs_status resolve_options(size_t n, const mrs_welch_options *in, mrs_welch_options *o,
                                  size_t *L, size_t *nov, size_t *nfft, mrs_error *err)
{
    if (in)
        *o = *in;
    else
        mrs_welch_options_default(o);
    if ((int)o->window < (int)MRS_WINDOW_HAMMING || (int)o->window > (int)MRS_WINDOW_USER)
        return mrs_error_set(err, MRS_EINVAL, "welch: unknown window type %d", (int)o->window);
    if (o->sides != MRS_WELCH_ONESIDED && o->sides != MRS_WELCH_TWOSIDED)
        return mrs_error_set(err, MRS_EINVAL, "welch: unknown sides option %d", (int)o->sides);
    if (o->scaling != MRS_WELCH_DENSITY && o->scaling != MRS_WELCH_SPECTRUM)
        return mrs_error_set(err, MRS_EINVAL, "welch: unknown scaling option %d",
                             (int)o->scaling);

    if (o->nperseg == 0) {
        /* MATLAB: L = fix(N/4.5) = floor(2N/9), 8 segments at 50 % overlap. */
        if (n > SIZE_MAX / 2)
            return mrs_error_set(err, MRS_ERANGE, "welch: record length %zu too large", n);
        *L = 2 * n / 9;
        if (*L < 2)
            return mrs_error_set(err, MRS_ESHORT,
                                 "welch: record of N = %zu samples is too short: default "
                                 "segment length floor(N/4.5) = %zu < 2 (need N >= 9)",
                                 n, *L);
    } else {
        *L = o->nperseg;
        if (*L < 2)
            return mrs_error_set(err, MRS_EINVAL, "welch: segment length L = %zu < 2", *L);
        if (*L > n)
            return mrs_error_set(err, MRS_ESHORT,
                                 "welch: record of N = %zu samples is shorter than one "
                                 "segment of L = %zu samples",
                                 n, *L);
    }
    if (o->noverlap < 0) {
        *nov = *L / 2;
    } else {
        *nov = (size_t)o->noverlap;
        if (*nov >= *L)
            return mrs_error_set(err, MRS_EINVAL,
                                 "welch: overlap %zu must be smaller than the segment length "
                                 "L = %zu",
                                 *nov, *L);
    }
    if (o->nfft == 0) {
        size_t p = 256;
        while (p < *L) {
            if (p > SIZE_MAX / 2)
                return mrs_error_set(err, MRS_ERANGE, "welch: segment length %zu too large",
                                     *L);
            p *= 2;
        }
        *nfft = p;
    } else {
        *nfft = o->nfft;
        if (*nfft < *L)
            return mrs_error_set(err, MRS_EINVAL,
                                 "welch: nfft = %zu is smaller than the segment length L = %zu",
                                 *nfft, *L);
    }
    if (*nfft > (size_t)INT_MAX)
        return mrs_error_set(err, MRS_ERANGE, "welch: nfft = %zu too large for FFTW", *nfft);
    o->nperseg = *L;
    o->noverlap = (long)*nov;
    o->nfft = *nfft;
    return MRS_OK;
}

mrs_welch *mrs_welch_create(size_t n, double fs, size_t nchannels, const mrs_welch_options *opt,
                            mrs_error *err)
{
    mrs_library_init(); /* thread-safe FFTW planner */
    if (!(fs > 0.0) || !isfinite(fs)) {
        mrs_error_set(err, MRS_EINVAL, "welch: sample rate fs = %g Hz must be finite and > 0",
                      fs);
        return NULL;
    }
    if (nchannels == 0) {
        mrs_error_set(err, MRS_EINVAL, "welch: number of channels must be >= 1");
        return NULL;
    }
    mrs_welch_options o;
    size_t L = 0, nov = 0, nfft = 0;
    if (resolve_options(n, opt, &o, &L, &nov, &nfft, err) != MRS_OK)
        return NULL;

    mrs_welch *w = mrs_calloc(1, sizeof *w);
    if (!w) {
        mrs_error_set(err, MRS_ENOMEM, "welch: out of memory");
        return NULL;
    }
    w->n = n;
    w->nch = nchannels;
    w->L = L;
    w->noverlap = nov;
    w->step = L - nov;
    w->nfft = nfft;
    w->nseg = (n - nov) / w->step; /* MATLAB's count, >= 1 since n >= L */
    w->nr = nfft / 2 + 1;
    w->nf = o.sides == MRS_WELCH_ONESIDED ? w->nr : nfft;
    w->fs = fs;
    w->opt = o;

    size_t per_ch = w->nseg * w->nr;
    int too_big = per_ch / w->nr != w->nseg ||
                  nchannels > SIZE_MAX / sizeof *w->spec / per_ch; /* per_ch >= 1 */
    w->win = mrs_malloc(L * sizeof *w->win);
    w->freq = mrs_malloc(w->nf * sizeof *w->freq);
    w->scale = mrs_malloc(w->nf * sizeof *w->scale);
    w->in = mrs_malloc(nfft * sizeof *w->in);
    w->out = mrs_malloc(w->nr * sizeof *w->out);
    w->spec = too_big ? NULL : mrs_malloc(nchannels * per_ch * sizeof *w->spec);
    w->stored = mrs_calloc(nchannels, 1);
    if (!w->win || !w->freq || !w->scale || !w->in || !w->out || !w->spec || !w->stored) {
        mrs_error_set(err, MRS_ENOMEM,
                      "welch: out of memory (%zu channels x %zu segments x %zu bins)", nchannels,
                      w->nseg, w->nr);
        mrs_welch_destroy(w);
        return NULL;
    }
    if (make_window(w->win, L, &o, err) != MRS_OK) {
        mrs_welch_destroy(w);
        return NULL;
    }
    w->opt.user_window = w->win;

    double s1 = 0.0, s2 = 0.0;
    for (size_t k = 0; k < L; k++) {
        s1 += w->win[k];
        s2 += w->win[k] * w->win[k];
    }
    if (!(s2 > 0.0) || (o.scaling == MRS_WELCH_SPECTRUM && s1 == 0.0)) {
        mrs_error_set(err, MRS_EINVAL, "welch: %s window has %s = 0", window_name(o.window),
                      s2 > 0.0 ? "sum(w)" : "sum(w^2)");
        mrs_welch_destroy(w);
        return NULL;
    }
    double base = o.scaling == MRS_WELCH_DENSITY ? 1.0 / (fs * s2) : 1.0 / (s1 * s1);
    base /= (double)w->nseg;
    for (size_t k = 0; k < w->nf; k++) {
        w->freq[k] = (double)k * fs / (double)nfft;
        /* One-sided: fold the negative frequencies in, except DC and Nyquist. */
        int twice = o.sides == MRS_WELCH_ONESIDED && k > 0 && !(nfft % 2 == 0 && k == nfft / 2);
        w->scale[k] = twice ? 2.0 * base : base;
    }

    w->plan = mrs_dsp_plan_r2c((int)nfft, w->in, w->out); /* kept plans (fftplan.c) */
    if (!w->plan) {
        mrs_error_set(err, MRS_ENOMEM, "welch: FFTW could not make a plan for nfft = %zu", nfft);
        mrs_welch_destroy(w);
        return NULL;
    }
    return w;
}

void mrs_welch_destroy(mrs_welch *w)
{
    if (!w)
        return;
    if (w->plan)
        mrs_dsp_plan_release(w->plan);
    mrs_free(w->win);
    mrs_free(w->freq);
    mrs_free(w->scale);
    mrs_free(w->in);
    mrs_free(w->out);
    mrs_free(w->spec);
    mrs_free(w->stored);
    mrs_free(w);
}

void mrs_welch_reset(mrs_welch *w)
{
    if (w)
        memset(w->stored, 0, w->nch);
}

mrs_status mrs_welch_execute(mrs_welch *w, size_t channel, const double *x, mrs_error *err)
{
    if (!w || !x)
        return mrs_error_set(err, MRS_EINVAL, "welch: NULL %s", w ? "signal" : "object");
    if (channel >= w->nch)
        return mrs_error_set(err, MRS_EINVAL, "welch: channel %zu out of range (%zu channels)",
                             channel, w->nch);
    w->stored[channel] = 0;
    for (size_t i = 0; i < w->n; i++)
        if (!isfinite(x[i]))
            return mrs_error_set(err, MRS_ENUMERIC, "welch: channel %zu, sample %zu is %s",
                                 channel, i, isnan(x[i]) ? "NaN" : "infinite");

    double complex *dst = w->spec + channel * w->nseg * w->nr;
    for (size_t s = 0; s < w->nseg; s++) {
        const double *seg = x + s * w->step;
        double mean = 0.0;
        if (w->opt.detrend_mean) {
            for (size_t i = 0; i < w->L; i++)
                mean += seg[i];
            mean /= (double)w->L;
        }
        for (size_t i = 0; i < w->L; i++)
            w->in[i] = w->win[i] * (seg[i] - mean);
        for (size_t i = w->L; i < w->nfft; i++)
            w->in[i] = 0.0; /* zero padding; FFTW r2c may not preserve its input */
        /* straight into the stored spectra when FFTW allows (the same
         * alignment as the planned output), else through w->out */
        double complex *seg_out = dst + s * w->nr;
        if (fftw_alignment_of((double *)seg_out) == fftw_alignment_of((double *)w->out)) {
            fftw_execute_dft_r2c(w->plan, w->in, seg_out);
        } else {
            fftw_execute_dft_r2c(w->plan, w->in, w->out);
            memcpy(seg_out, w->out, w->nr * sizeof *dst);
        }
    }
    w->stored[channel] = 1;
    return MRS_OK;
}

int mrs_welch_has_channel(const mrs_welch *w, size_t channel)
{
    return w && channel < w->nch && w->stored[channel];
}

size_t mrs_welch_length(const mrs_welch *w) { return w ? w->n : 0; }
double mrs_welch_fs(const mrs_welch *w) { return w ? w->fs : 0.0; }
size_t mrs_welch_channels(const mrs_welch *w) { return w ? w->nch : 0; }
size_t mrs_welch_nperseg(const mrs_welch *w) { return w ? w->L : 0; }
size_t mrs_welch_noverlap(const mrs_welch *w) { return w ? w->noverlap : 0; }
size_t mrs_welch_nfft(const mrs_welch *w) { return w ? w->nfft : 0; }
size_t mrs_welch_nsegments(const mrs_welch *w) { return w ? w->nseg : 0; }
size_t mrs_welch_nfreq(const mrs_welch *w) { return w ? w->nf : 0; }
const mrs_welch_options *mrs_welch_get_options(const mrs_welch *w) { return w ? &w->opt : NULL; }
const double *mrs_welch_freq(const mrs_welch *w) { return w ? w->freq : NULL; }
const double *mrs_welch_window(const mrs_welch *w) { return w ? w->win : NULL; }

mrs_status mrs_welch_check_channel(const mrs_welch *w, size_t a, mrs_error *err)
{
    if (!w)
        return mrs_error_set(err, MRS_EINVAL, "welch: NULL object");
    if (a >= w->nch)
        return mrs_error_set(err, MRS_EINVAL, "welch: channel %zu out of range (%zu channels)",
                             a, w->nch);
    if (!w->stored[a])
        return mrs_error_set(err, MRS_EINVAL, "welch: channel %zu has not been transformed", a);
    return MRS_OK;
}

double complex mrs_welch_cross_bin(const mrs_welch *w, size_t a, size_t b, size_t k)
{
    /* Two-sided bins above nfft/2 are the negative frequencies of a real
     * signal: X(nfft−k) = conj(X(k)), so the product is conjugated. */
    int mirror = k >= w->nr;
    size_t kk = mirror ? w->nfft - k : k;
    const double complex *A = w->spec + a * w->nseg * w->nr + kk;
    const double complex *B = w->spec + b * w->nseg * w->nr + kk;
    double complex acc = 0.0;
    for (size_t s = 0; s < w->nseg; s++)
        acc += conj(A[s * w->nr]) * B[s * w->nr]; /* SPEC §5.7: ⟨conj(U_a) U_b⟩ */
    acc *= w->scale[k];
    return mirror ? conj(acc) : acc;
}

double mrs_welch_auto_bin(const mrs_welch *w, size_t a, size_t k)
{
    size_t kk = k >= w->nr ? w->nfft - k : k;
    const double complex *A = w->spec + a * w->nseg * w->nr + kk;
    double acc = 0.0;
    for (size_t s = 0; s < w->nseg; s++) {
        double complex v = A[s * w->nr];
        acc += creal(v) * creal(v) + cimag(v) * cimag(v);
    }
    return acc * w->scale[k];
}

mrs_status mrs_welch_psd(const mrs_welch *w, size_t a, double *pxx, mrs_error *err)
{
    mrs_status st = mrs_welch_check_channel(w, a, err);
    if (st != MRS_OK)
        return st;
    if (!pxx)
        return mrs_error_set(err, MRS_EINVAL, "welch: NULL output array");
    for (size_t k = 0; k < w->nf; k++)
        pxx[k] = mrs_welch_auto_bin(w, a, k);
    return MRS_OK;
}

mrs_status mrs_welch_csd(const mrs_welch *w, size_t a, size_t b, double complex *sab,
                         mrs_error *err)
{
    mrs_status st = mrs_welch_check_channel(w, a, err);
    if (st == MRS_OK)
        st = mrs_welch_check_channel(w, b, err);
    if (st != MRS_OK)
        return st;
    if (!sab)
        return mrs_error_set(err, MRS_EINVAL, "welch: NULL output array");
    for (size_t k = 0; k < w->nf; k++)
        sab[k] = mrs_welch_cross_bin(w, a, b, k);
    return MRS_OK;
}

mrs_status mrs_welch_coherence(const mrs_welch *w, size_t a, size_t b, double *coh,
                               mrs_error *err)
{
    mrs_status st = mrs_welch_check_channel(w, a, err);
    if (st == MRS_OK)
        st = mrs_welch_check_channel(w, b, err);
    if (st != MRS_OK)
        return st;
    if (!coh)
        return mrs_error_set(err, MRS_EINVAL, "welch: NULL output array");
    for (size_t k = 0; k < w->nf; k++) {
        double saa = mrs_welch_auto_bin(w, a, k), sbb = mrs_welch_auto_bin(w, b, k);
        double complex sab = mrs_welch_cross_bin(w, a, b, k);
        double den = saa * sbb;
        double num = creal(sab) * creal(sab) + cimag(sab) * cimag(sab);
        coh[k] = den > 0.0 ? num / den : 0.0;
    }
    return MRS_OK;
}
