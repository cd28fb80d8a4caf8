/**
 * @file welch.h
 * @brief Welch auto- and cross-spectra for many channels (SPEC §5.6, §5.7).
 *
 * An ::mrs_welch object is made for one record length N, one sample rate fs
 * and one set of options. Each channel handed to mrs_welch_execute() is cut
 * into segments, windowed and transformed once (FFTW r2c, FFTW_ESTIMATE plan
 * got at create time, kept and shared per process as described in dsp.h);
 * the segment spectra are stored, so any
 * auto- or cross-spectrum between stored channels is then an average over
 * segments without another FFT: p channels cost p FFT passes, not p².
 *
 * **Defaults (MATLAB pwelch/cpsd/tfestimate/mscohere, SPEC §5.6):**
 * symmetric Hamming window w_k = 0.54 − 0.46 cos(2πk/(L−1)), k = 0..L−1;
 * segment length L = ⌊N/4.5⌋; overlap ⌊L/2⌋ (8 segments);
 * nfft = max(256, 2^⌈log2 L⌉); no detrending; one-sided density.
 * Segments start at 0, L−noverlap, 2(L−noverlap), ...; their number is
 * ⌊(N−noverlap)/(L−noverlap)⌋ (MATLAB's count; trailing samples unused).
 *
 * **Scaling.** With X_s(k) = Σ_n w_n x_{s,n} e^{−2πi kn/nfft} the DFT of
 * segment s (zero-padded to nfft) and K the number of segments:
 * density  S_xy(k) = c_k/(fs Σw²)  · (1/K) Σ_s conj(X_s(k)) Y_s(k)   [unit²/Hz]
 * spectrum S_xy(k) = c_k/(Σw)²     · (1/K) Σ_s conj(X_s(k)) Y_s(k)   [unit²]
 * with c_k = 2 for a one-sided spectrum except at DC and (nfft even) the
 * Nyquist bin, c_k = 1 otherwise. Frequencies f_k = k fs/nfft [Hz]:
 * k = 0..⌊nfft/2⌋ one-sided, k = 0..nfft−1 two-sided (bins above nfft/2 are
 * the negative frequencies f_k − fs; MATLAB's 'twosided' ordering).
 *
 * **Cross-spectrum convention (SPEC §5.7).** S_xy = ⟨conj(X) Y⟩. This is
 * scipy.signal.csd(x, y) (checked against scipy to 1e-10 in the tests).
 * MATLAB's cpsd conjugates the other factor (its documented definition is
 * P_xy(ω) = Σ_m R_xy(m) e^{−iωm} with R_xy(m) = E{x_{n+m} conj(y_n)}):
 * MATLAB cpsd(x,y) = ⟨X conj(Y)⟩ = conj(S_xy), i.e. S_xy here equals
 * MATLAB cpsd(y,x). MATLAB documents tfestimate(x,y) = P_yx/P_xx (H1 of
 * input x, output y), which is S_xy/S_xx here. With this convention
 * a delay y(t) = x(t−τ) gives arg S_xy(f) = −2πfτ, so H = S_xy/S_xx has the
 * lagging (negative) phase slope. Coherence |S_xy|²/(S_xx S_yy) is the same
 * in every convention.
 *
 * Threads: objects may be created, used and destroyed from any thread (the
 * create calls mrs_library_init(), which makes FFTW's planner thread-safe);
 * one object is used by one thread at a time.
 */
#ifndef MRSUSP_WELCH_H
#define MRSUSP_WELCH_H

#include "mrsusp/cplx.h"
#include <stddef.h>

#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Window shapes (L = segment length). */
typedef enum mrs_window_type {
    MRS_WINDOW_HAMMING = 0,     /**< symmetric Hamming, 0.54 − 0.46 cos(2πk/(L−1)) (default) */
    MRS_WINDOW_HANN,            /**< symmetric Hann, 0.5 − 0.5 cos(2πk/(L−1)) */
    MRS_WINDOW_HANN_PERIODIC,   /**< periodic Hann, 0.5 − 0.5 cos(2πk/L) (scipy's default) */
    MRS_WINDOW_RECTANGULAR,     /**< all ones */
    MRS_WINDOW_USER             /**< the array mrs_welch_options.user_window */
} mrs_window_type;

/** Spectrum sidedness for real signals. */
typedef enum mrs_welch_sides {
    MRS_WELCH_ONESIDED = 0, /**< ⌊nfft/2⌋+1 bins, power of negative frequencies folded in (default) */
    MRS_WELCH_TWOSIDED      /**< nfft bins, no folding */
} mrs_welch_sides;

/** Spectrum scaling. */
typedef enum mrs_welch_scaling {
    MRS_WELCH_DENSITY = 0, /**< spectral density, unit²/Hz, divided by fs·Σw² (default) */
    MRS_WELCH_SPECTRUM     /**< power spectrum, unit², divided by (Σw)² */
} mrs_welch_scaling;

/**
 * Options. Zero-initialised (or mrs_welch_options_default()) means the
 * MATLAB defaults, except @c noverlap, whose "automatic" value is −1: use
 * mrs_welch_options_default() to get every default right.
 */
typedef struct mrs_welch_options {
    mrs_window_type window;     /**< window shape (default MRS_WINDOW_HAMMING) */
    const double *user_window;  /**< MRS_WINDOW_USER only: nperseg finite values, Σw² > 0; copied */
    size_t nperseg;             /**< segment length L [samples], >= 2; 0: ⌊N/4.5⌋ */
    long noverlap;              /**< overlap [samples], 0 <= noverlap < L; < 0: ⌊L/2⌋ */
    size_t nfft;                /**< FFT length >= L (zero padding); 0: max(256, 2^⌈log2 L⌉) */
    mrs_welch_sides sides;      /**< default one-sided */
    mrs_welch_scaling scaling;  /**< default density */
    int detrend_mean;           /**< non-zero: subtract each segment's mean before windowing
                                     (scipy detrend='constant'); default 0 (MATLAB) */
} mrs_welch_options;

/** Fill @p opt with the MATLAB defaults listed above. NULL-safe. */
void mrs_welch_options_default(mrs_welch_options *opt);

typedef struct mrs_welch mrs_welch;

/**
 * New Welch estimator for records of @p n samples at @p fs [Hz] (> 0,
 * finite) holding up to @p nchannels channels (>= 1). @p opt may be NULL
 * (defaults). Errors: MRS_EINVAL (fs, nchannels, L < 2, noverlap >= L,
 * nfft < L, MRS_WINDOW_USER without an array or with non-finite values or
 * Σw² = 0, unknown enum), MRS_ESHORT (n < L, message gives both numbers),
 * MRS_ENOMEM. Memory: nchannels · K · (⌊nfft/2⌋+1) complex doubles.
 */
mrs_welch *mrs_welch_create(size_t n, double fs, size_t nchannels, const mrs_welch_options *opt,
                            mrs_error *err);
/** NULL-safe. */
void mrs_welch_destroy(mrs_welch *w);
/** Forget all stored channels (settings and buffers are kept). NULL-safe. */
void mrs_welch_reset(mrs_welch *w);

/**
 * Transform channel number @p channel (< nchannels) from the @p n samples in
 * @p x, replacing what that channel held. MRS_ENUMERIC when x holds NaN/Inf
 * (message names the channel and the sample index); MRS_EINVAL for a bad
 * index or NULL x. On error the channel is left unset.
 */
mrs_status mrs_welch_execute(mrs_welch *w, size_t channel, const double *x, mrs_error *err);

/** 1 when @p channel holds a transformed signal, else 0. */
int mrs_welch_has_channel(const mrs_welch *w, size_t channel);

size_t mrs_welch_length(const mrs_welch *w);    /**< N [samples] */
double mrs_welch_fs(const mrs_welch *w);        /**< fs [Hz] */
size_t mrs_welch_channels(const mrs_welch *w);  /**< channel capacity */
size_t mrs_welch_nperseg(const mrs_welch *w);   /**< L [samples] */
size_t mrs_welch_noverlap(const mrs_welch *w);  /**< overlap [samples] */
size_t mrs_welch_nfft(const mrs_welch *w);      /**< FFT length */
size_t mrs_welch_nsegments(const mrs_welch *w); /**< K, number of averaged segments */
size_t mrs_welch_nfreq(const mrs_welch *w);     /**< output bins: ⌊nfft/2⌋+1 or nfft */
const mrs_welch_options *mrs_welch_get_options(const mrs_welch *w); /**< effective options */
/** Frequencies f_k = k fs/nfft [Hz], mrs_welch_nfreq() values. */
const double *mrs_welch_freq(const mrs_welch *w);
/** The window, mrs_welch_nperseg() values. */
const double *mrs_welch_window(const mrs_welch *w);

/** Auto-spectrum S_aa [unit²/Hz or unit²] into @p pxx (nfreq values, >= 0). */
mrs_status mrs_welch_psd(const mrs_welch *w, size_t a, double *pxx, mrs_error *err);

/** Cross-spectrum S_ab = ⟨conj(A) B⟩ (see the convention above; equals
 *  scipy csd(a,b) and MATLAB cpsd(b,a)) into @p sab (nfreq values). */
mrs_status mrs_welch_csd(const mrs_welch *w, size_t a, size_t b, mrs_complex *sab,
                         mrs_error *err);

/** Ordinary (magnitude-squared) coherence |S_ab|²/(S_aa S_bb) in [0,1]
 *  (MATLAB mscohere, scipy coherence) into @p coh (nfreq values); 0 where
 *  S_aa or S_bb is 0. */
mrs_status mrs_welch_coherence(const mrs_welch *w, size_t a, size_t b, double *coh,
                               mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
