/**
 * @file dsp.h
 * @brief Signal processing for the identification pipeline (SPEC §5):
 *        Butterworth filters in second-order sections, zero-phase filtering,
 *        decimation, FFT harmonic removal, f0 estimation, correlation.
 *
 * Conventions
 * - Plain arrays of double in and out, SI units: frequencies in Hz, sample
 *   rates in Hz (samples/s), phases in rad, lags in samples.
 * - Every fallible function returns ::mrs_status and fills @p err (may be
 *   NULL). Input arrays must not contain NaN/Inf where stated (MRS_ENUMERIC
 *   naming the sample index).
 * - Objects are opaque: `_create(..., err)` validates every parameter and
 *   returns NULL on error, `_destroy` is NULL-safe, `_reset` returns the
 *   object to its just-created state, `_execute` does the work.
 *
 * FFTW and threads: objects that use FFTW plans (::mrs_harmrem,
 * ::mrs_f0est, ::mrs_xcorr) get them in `_create`, FFTW_ESTIMATE
 * (deterministic), and reuse them for every `_execute`. The plans are kept
 * for the life of the process and shared by every object of the same
 * transform, length and array alignment (the first `_create` of a length
 * plans, later ones find the plan; each object runs it on its own arrays),
 * so a kept plan computes what a fresh one would. The library keeps at most
 * 64 of them (about 1 kB each plus FFTW's twiddle tables); further lengths
 * are planned per object as before. `_create` calls mrs_library_init(),
 * which makes FFTW's planner thread-safe (fftw_make_planner_thread_safe),
 * so these objects may be created, used and destroyed from any thread; one
 * object is used by one thread at a time.
 */
#ifndef MRSUSP_DSP_H
#define MRSUSP_DSP_H

#include <stddef.h>

#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------- */
/* Butterworth filters (SPEC §5.1)                                          */
/* ------------------------------------------------------------------------- */

/** Largest supported Butterworth order. */
#define MRS_BUTTER_MAX_ORDER 20

/** Filter band type. */
typedef enum mrs_band_type {
    MRS_LOWPASS = 0, /**< pass 0 .. fc */
    MRS_HIGHPASS = 1 /**< pass fc .. fs/2 */
} mrs_band_type;

/**
 * A digital Butterworth filter as a cascade of second-order sections, with
 * the state of the causal filter (direct form II transposed per section, as
 * scipy's sosfilt, with the multiply-adds fused: y = b0 x + z0,
 * z0 = (b1 x + z1) - a1 y, z1 = b2 x - a2 y, each fused operation rounded
 * once. It agrees with scipy to rounding (1e-13 of the signal's RMS) and
 * is the same to the bit on every processor: a fused multiply-add is
 * correctly rounded in hardware and in libm's software alike; x86
 * processors with AVX2 + FMA run it about twice as fast).
 *
 * Design: analog prototype, pre-warped cut-off 2 fs tan(pi fc / fs),
 * bilinear transform, and the same pole/zero pairing, section order and gain
 * placement as scipy.signal.butter(N, fc, btype, fs=fs, output='sos')
 * (scipy's zpk2sos 'nearest': the poles closest to the unit circle go into
 * the last section, the overall gain into the first).
 * Digital magnitude: |H(f)|^2 = 1 / (1 + (tan(pi f/fs) / tan(pi fc/fs))^(2N))
 * for the low-pass, the reciprocal ratio for the high-pass.
 */
typedef struct mrs_butter mrs_butter;

/**
 * Design a Butterworth filter.
 * @param order  filter order N, 1 .. ::MRS_BUTTER_MAX_ORDER
 * @param type   ::MRS_LOWPASS or ::MRS_HIGHPASS
 * @param fc     -3.01 dB cut-off frequency [Hz], 0 < fc < fs/2
 * @param fs     sample rate [Hz], finite, > 0
 * @param err    error record (may be NULL)
 * @return the filter with zero state, or NULL (MRS_EINVAL / MRS_ERANGE /
 *         MRS_ENOMEM in @p err)
 */
mrs_butter *mrs_butter_create(unsigned order, mrs_band_type type, double fc, double fs,
                              mrs_error *err);

/** Free the filter. NULL-safe. */
void mrs_butter_destroy(mrs_butter *bw);

/** Zero the causal filter state (as just created). NULL-safe. */
void mrs_butter_reset(mrs_butter *bw);

/** Number of second-order sections, ceil(N/2). */
size_t mrs_butter_nsections(const mrs_butter *bw);

/** Filter order N. */
unsigned mrs_butter_order(const mrs_butter *bw);

/**
 * The sections, row-major nsections x 6, each row [b0 b1 b2 a0 a1 a2] with
 * a0 = 1 (scipy's sos layout). Valid while @p bw lives.
 */
const double *mrs_butter_sos(const mrs_butter *bw);

/**
 * Padding length used by mrs_butter_filtfilt(): 3 * ntaps with
 * ntaps = 2*nsections + 1 - min(#sections with b2 == 0, #sections with a2 == 0),
 * exactly as scipy.signal.sosfiltfilt computes it. [samples]
 */
size_t mrs_butter_padlen(const mrs_butter *bw);

/**
 * Causal filtering (scipy.signal.sosfilt), state carried across calls: filtering a
 * signal in several consecutive chunks gives the same result as in one call.
 * @param bw   filter (its state is updated)
 * @param x    input, @p n samples, finite
 * @param y    output, @p n samples; may equal @p x (in place)
 * @param n    number of samples, >= 1
 * @return MRS_OK; MRS_EINVAL for NULL/n = 0; MRS_ENUMERIC for NaN/Inf in @p x
 *         (state then left unchanged)
 */
mrs_status mrs_butter_execute(mrs_butter *bw, const double *x, double *y, size_t n,
                              mrs_error *err);

/**
 * Zero-phase forward-backward filtering, equal to scipy.signal.sosfiltfilt
 * with its defaults: odd extension of mrs_butter_padlen() samples at each
 * end (2 x[0] - x[padlen..1] and 2 x[n-1] - x[n-2..n-1-padlen]); each pass
 * starts from the steady-state initial conditions of scipy's sosfilt_zi
 * scaled by the first sample of the sequence it filters. Magnitude
 * response |H(f)|^2, zero phase. Does not use or change the causal state.
 * Allocates a work buffer of n + 2 padlen samples per call.
 * @param x  input, @p n samples, finite
 * @param y  output, @p n samples; may equal @p x
 * @param n  number of samples; must be > mrs_butter_padlen() (else MRS_ESHORT)
 */
mrs_status mrs_butter_filtfilt(const mrs_butter *bw, const double *x, double *y, size_t n,
                               mrs_error *err);

/**
 * Frequency response H(e^{j 2 pi f / fs}) of the designed (causal) filter.
 * @param f      frequencies [Hz], @p nf values, finite (any real value; the
 *               response is periodic in fs)
 * @param nf     number of frequencies, >= 1
 * @param mag    out: |H(f)| [-] (linear), or NULL
 * @param phase  out: arg H(f) [rad] in [-pi, pi] (carg; not unwrapped), or NULL
 */
mrs_status mrs_butter_response(const mrs_butter *bw, const double *f, size_t nf, double *mag,
                               double *phase, mrs_error *err);

/* ------------------------------------------------------------------------- */
/* Decimation (SPEC §5.1)                                                    */
/* ------------------------------------------------------------------------- */

/** Options of ::mrs_decimator; mrs_decimator_options_default() gives the defaults. */
typedef struct mrs_decimator_options {
    unsigned order; /**< Butterworth order of the anti-alias low-pass, 1..20 (default 8) */
    int zero_phase; /**< non-zero: forward-backward (default 1); 0: causal sosfilt */
} mrs_decimator_options;

/** Default options: order 8, zero-phase. */
void mrs_decimator_options_default(mrs_decimator_options *o);

/**
 * Integer decimator: anti-alias Butterworth low-pass, then every q-th sample
 * (samples 0, q, 2q, ...). One object serves any number of channels: each
 * mrs_decimator_execute() call processes one complete record of one channel
 * and carries no state to the next call (the causal mode starts each call
 * from zero state), so all channels get the same filter.
 */
typedef struct mrs_decimator mrs_decimator;

/**
 * @param fs    input sample rate [Hz], finite, > 0
 * @param q     decimation factor, >= 1 (output rate fs/q)
 * @param fc    anti-alias cut-off [Hz], 0 < fc < fs/(2 q) (below the new
 *              Nyquist frequency; SPEC default 100 Hz for 10 kHz -> 1 kHz)
 * @param opts  options, NULL for mrs_decimator_options_default()
 */
mrs_decimator *mrs_decimator_create(double fs, unsigned q, double fc,
                                    const mrs_decimator_options *opts, mrs_error *err);
/** NULL-safe. */
void mrs_decimator_destroy(mrs_decimator *d);
/** Release the work buffer (kept between calls to avoid reallocation). NULL-safe. */
void mrs_decimator_reset(mrs_decimator *d);
/** The anti-alias filter (for its response or padlen). */
const mrs_butter *mrs_decimator_filter(const mrs_decimator *d);
/** Output length for @p n input samples: ceil(n / q). */
size_t mrs_decimator_output_length(const mrs_decimator *d, size_t n);

/**
 * Filter and decimate one channel.
 * @param x      input, @p n samples at fs, finite
 * @param n      input length, >= 1; zero-phase mode needs n > padlen of the
 *               filter (MRS_ESHORT)
 * @param y      output, capacity @p y_cap >= mrs_decimator_output_length()
 *               (MRS_ERANGE otherwise); must not overlap @p x
 * @param ny     out: number of samples written (may be NULL)
 */
mrs_status mrs_decimator_execute(mrs_decimator *d, const double *x, size_t n, double *y,
                                 size_t y_cap, size_t *ny, mrs_error *err);

/* ------------------------------------------------------------------------- */
/* Harmonic removal (SPEC §5.4)                                              */
/* ------------------------------------------------------------------------- */

/** One removed band: bins bin_lo..bin_hi (inclusive; nbins = 0 when no bin
 *  falls within the band) of the length-n real FFT, bin i at i fs/n Hz. */
typedef struct mrs_harmonic_band {
    unsigned k;      /**< harmonic number; 0 = the DC bin */
    double f_center; /**< k f0 [Hz] */
    double f_lo;     /**< band edge k f0 - halfwidth [Hz] (0 for DC) */
    double f_hi;     /**< band edge k f0 + halfwidth [Hz] (0 for DC) */
    size_t bin_lo;   /**< first zeroed bin */
    size_t bin_hi;   /**< last zeroed bin */
    size_t nbins;    /**< number of zeroed bins (0: none inside the band) */
} mrs_harmonic_band;

/**
 * FFT harmonic remover for windows of a fixed length n at fs: one real FFT
 * of the whole window, every bin i (0 <= i <= n/2) with
 * |i fs/n - k f0| <= halfwidth (evaluated in double precision, so a bin
 * exactly on a band edge is in or out by rounding) for k = 1, 2, ... while
 * k f0 - halfwidth <= fs/2 set to zero, the DC bin too unless kept, inverse
 * FFT scaled by 1/n.
 *
 * No taper is applied (as in the paper): a tone that does not complete an
 * integer number of periods in the window leaks outside its band, so its
 * residual is limited by that leakage, not by this code.
 */
typedef struct mrs_harmrem mrs_harmrem;

/**
 * @param n   window length [samples], >= 2
 * @param fs  sample rate [Hz], finite, > 0
 */
mrs_harmrem *mrs_harmrem_create(size_t n, double fs, mrs_error *err);
/** NULL-safe. */
void mrs_harmrem_destroy(mrs_harmrem *h);
/** Forget the band list of the last execute. NULL-safe. */
void mrs_harmrem_reset(mrs_harmrem *h);

/**
 * Remove the harmonics of @p f0 from one window.
 * @param x          input, n samples, finite
 * @param y          output, n samples; may equal @p x
 * @param f0         fundamental [Hz], fs/n <= f0 <= fs/2
 * @param halfwidth  band half-width Delta [Hz], 0 <= halfwidth < f0/2
 *                   (SPEC default 0.4 Hz)
 * @param keep_dc    non-zero: keep the DC bin; 0: zero it (SPEC default)
 */
mrs_status mrs_harmrem_execute(mrs_harmrem *h, const double *x, double *y, double f0,
                               double halfwidth, int keep_dc, mrs_error *err);

/** Bands removed by the last successful execute (DC first, if removed, then
 *  k = 1, 2, ...); *count gets their number. NULL before any execute. */
const mrs_harmonic_band *mrs_harmrem_bands(const mrs_harmrem *h, size_t *count);

/**
 * f0 estimator for windows of a fixed length n at fs.
 *
 * Method: mean removed, periodic Hann window, FFT zero-padded to at least
 * pad * n points; the largest magnitude bin in [fmin, fmax] is refined by a
 * parabola through the log magnitudes of it and its two neighbours
 * (residual bias of this interpolation on an 8x padded Hann spectrum is
 * below 1e-4 bins). With nharm > 1 the peaks near k f1 (k = 2..nharm,
 * below Nyquist) are located the same way within +-f1/4 and f0 is the
 * weighted least-squares fit of f_k = k f0 with weights |X(f_k)|^2.
 * The fundamental must be the dominant peak in [fmin, fmax].
 */
typedef struct mrs_f0est mrs_f0est;

/**
 * @param n    window length [samples], >= 16
 * @param fs   sample rate [Hz], finite, > 0
 * @param pad  zero-padding factor 1..64 (0 selects 8)
 */
mrs_f0est *mrs_f0est_create(size_t n, double fs, unsigned pad, mrs_error *err);
/** NULL-safe. */
void mrs_f0est_destroy(mrs_f0est *e);
/** Nothing to forget; present for the object convention. NULL-safe. */
void mrs_f0est_reset(mrs_f0est *e);

/**
 * @param x      n samples, finite
 * @param fmin   lower end of the search range [Hz], >= 0
 * @param fmax   upper end [Hz], fmin < fmax <= fs/2
 * @param nharm  harmonics used, 1..64 (1: fundamental only)
 * @param f0     out: estimated fundamental [Hz]
 * @return MRS_OK, or MRS_ENOTFOUND when the range holds no interior peak
 *         (e.g. a zero signal or a maximum at the range edge)
 */
mrs_status mrs_f0est_execute(mrs_f0est *e, const double *x, double fmin, double fmax,
                             unsigned nharm, double *f0, mrs_error *err);

/* ------------------------------------------------------------------------- */
/* Correlation (SPEC §5.5)                                                   */
/* ------------------------------------------------------------------------- */

/**
 * Pearson correlation coefficient r = sum(dx dy) / sqrt(sum(dx^2) sum(dy^2)),
 * dx = x - mean(x), dy = y - mean(y).
 * @param n  >= 2
 * @param r  out: r in [-1, 1]
 * @return MRS_ESINGULAR naming x or y when it has zero variance
 */
mrs_status mrs_pearson(const double *x, const double *y, size_t n, double *r, mrs_error *err);

/**
 * Normalised cross-correlation via FFT (plans for one length made once).
 * The MEAN IS REMOVED from both signals first; then, as MATLAB
 * xcorr(x, y, maxlag, 'coeff'):
 *     rho(m) = sum_i dx(i+m) dy(i) / sqrt(sum dx^2 * sum dy^2),  |m| <= maxlag
 * (a positive lag m means x lags y: x(i) = y(i - m) peaks at m).
 * rho(0) equals mrs_pearson().
 */
typedef struct mrs_xcorr mrs_xcorr;

/**
 * @param n       signal length [samples], >= 2
 * @param maxlag  largest |lag| [samples], 0 .. n-1
 */
mrs_xcorr *mrs_xcorr_create(size_t n, size_t maxlag, mrs_error *err);
/** NULL-safe. */
void mrs_xcorr_destroy(mrs_xcorr *xc);
/** Nothing to forget; present for the object convention. NULL-safe. */
void mrs_xcorr_reset(mrs_xcorr *xc);

/**
 * @param x, y    n samples each, finite
 * @param rho     out (may be NULL): 2 maxlag + 1 values, rho[j] at lag j - maxlag
 * @param maxabs  out (may be NULL): max over |m| <= maxlag of |rho(m)|
 * @param lag     out (may be NULL): the lag of that maximum (the most
 *                negative one on exact ties)
 * @return MRS_ESINGULAR naming x or y when it has zero variance
 */
mrs_status mrs_xcorr_execute(mrs_xcorr *xc, const double *x, const double *y, double *rho,
                             double *maxabs, long *lag, mrs_error *err);

/* ------------------------------------------------------------------------- */
/* Extrema of a sampled curve (resonances and anti-resonances of |H|)        */
/* ------------------------------------------------------------------------- */

/** A local maximum or minimum of y(f). */
typedef struct mrs_extremum {
    double f;             /**< frequency [Hz]: of the bin, or parabola-refined */
    double y;             /**< y at the bin */
    double prominence_db; /**< topographic prominence [dB], > 0 */
    size_t bin;           /**< index of the bin */
} mrs_extremum;

/** Which extrema mrs_find_extrema() keeps when there are more than fit. */
typedef enum mrs_extrema_keep {
    MRS_EXTREMA_FIRST = 0,     /**< the lowest-frequency ones */
    MRS_EXTREMA_PROMINENT = 1  /**< the most prominent ones (still in frequency order) */
} mrs_extrema_keep;

/**
 * The one extremum finder of the library: local maxima (@p sign = +1) or
 * minima (@p sign = −1) of 20·log10 y over the usable bins — use[k] (NULL:
 * all), lo <= f[k] <= hi, y[k] > 0 and finite — whose topographic
 * prominence is at least @p prominence_db [dB]. A usable bin is an extremum
 * when its level is above the previous usable bin's and not below the
 * next's; its prominence is its level minus the higher of the lowest levels
 * reached on each side before a higher usable bin or the end of the range
 * (levels of minima counted as −dB). With @p refine the frequency is the
 * vertex of the parabola through the extremum and its two usable neighbours
 * in dB (clamped between them), else the bin's. @p f increasing, @p n bins.
 * At most @p max are written to @p out (may be NULL when @p max is 0),
 * chosen by @p keep and written in increasing frequency. Returns how many
 * qualify (possibly more than @p max).
 */
size_t mrs_find_extrema(const double *f, const double *y, const unsigned char *use, size_t n,
                        double lo, double hi, int sign, double prominence_db, int refine,
                        mrs_extrema_keep keep, mrs_extremum *out, size_t max);

/* ---- FFT sizes ---- */

/** Smallest m >= @p n whose only prime factors are 2, 3, 5 and 7, the sizes
 *  FFTW transforms fastest (1 for n = 0): the length to zero-pad a signal of
 *  @p n samples to. */
size_t mrs_dsp_fft_size(size_t n);

/* ---- FFTW wisdom kept between processes ---- */

/*
 * Planning is most of the time FFTW costs a short run: `identify` plans
 * 48000- and 96000-point transforms anew in every process (about 25 ms,
 * more than it spends transforming). FFTW's wisdom is the record of the
 * plans chosen; imported, the same requests get the same plans without the
 * search, so the results stay the same to the bit (every plan of the
 * library is FFTW_ESTIMATE, whose choice depends only on the request and
 * the machine). Wisdom is valid only for the FFTW build and the processor
 * that made it: keep it under the name mrs_dsp_wisdom_key() gives. The
 * mrsusp program keeps it in a cache file (mrsusp --help, Environment).
 * Call these while no other thread plans (at a program's start and end).
 */

/** Bytes of the key mrs_dsp_wisdom_key() writes, its NUL included. */
#define MRS_DSP_WISDOM_KEY_SIZE 17

/** A 16-hex-digit name for this machine's wisdom: a hash of FFTW's version
 *  and compiler and of the processor (x86: vendor, model and the feature
 *  bits cpuid and the OS report; elsewhere /proc/cpuinfo where it exists),
 *  into @p key of ::MRS_DSP_WISDOM_KEY_SIZE bytes. */
void mrs_dsp_wisdom_key(char key[MRS_DSP_WISDOM_KEY_SIZE]);

/** FFTW's wisdom as text (free it with mrs_free), or NULL with MRS_ENOMEM. */
char *mrs_dsp_wisdom_export(mrs_error *err);

/** Add the wisdom in @p text (as mrs_dsp_wisdom_export() wrote it on this
 *  machine). MRS_EINVAL when FFTW refuses it (not wisdom, truncated, or of
 *  another FFTW build): FFTW then keeps the wisdom it had. */
mrs_status mrs_dsp_wisdom_import(const char *text, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
