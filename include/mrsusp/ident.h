/**
 * @file ident.h
 * @brief The identification pipeline of SPEC §5: from a recording to the
 *        control-related paths H_b(f), the multiple coherence and the
 *        correlation figures.
 *
 * One code path for every caller: `mrsusp identify`, the model fit and the
 * reproduction run all call mrs_identify() with a settings struct.
 *
 * m inputs and p outputs (the paper's case is m = 2, p = 1: both front damper
 * forces to the body acceleration a_sf): every channel is filtered, windowed,
 * cleaned of the road harmonics and Welch-transformed once, and the input
 * spectral matrix S(f) is decomposed once per bin for all p outputs
 * (mimo_h1.h), so p outputs in one run give what p one-output runs give, to
 * the bit.
 *
 * Steps (SPEC §5.1–5.7), in order:
 *  1. anti-alias low-pass (8th-order Butterworth, 100 Hz, zero-phase) and
 *     integer decimation to about fs_target (1 kHz); skipped when the
 *     recording is already at or below fs_target;
 *  2. the analysis window (48 s of the most stable hold by default);
 *  3. spring compensation F_mr = F_sa + k_sa (z_sa + z_sa_static) for every
 *     input named F_mr_<corner> when F_sa_<corner> and z_sa_<corner> exist;
 *     z_sa_static is the static deflection recorded in the metadata
 *     (`z_sa_static_<corner>`, written by `simulate`), 0 when absent — the
 *     constant it stands for is removed with the DC bin in step 4 anyway.
 *     Compensation is linear, so it is applied at the recording's rate
 *     before the filter of step 1 (one channel to filter instead of two);
 *  4. FFT removal of the bins within ±Δ of k·f0 and of DC, on inputs and
 *     output;
 *  5. correlation coefficient and maximum normalised cross-correlation of
 *     every input pair, before and after step 4;
 *  6.–7. Welch spectra and the m-input H1 with multiple coherence;
 *  8. resonance peaks and minima of |H_b| in [band_lo, band_hi]
 *     (mrs_find_extrema(), dsp.h), at the bins where input b's PSD lies
 *     within 50 dB of its largest over the band and the multiple coherence
 *     is at least 0.5 (so no peak sits where the input did not excite).
 *
 * Refused as singular (MRS_ESINGULAR, naming the channels): an input or
 * output that is constant over the window, and inputs whose spectral matrix is singular or
 * ill-conditioned at every bin of [band_lo, band_hi] (identical or
 * proportional inputs, or fewer Welch segments than inputs).
 */
#ifndef MRSUSP_IDENT_H
#define MRSUSP_IDENT_H

#include "mrsusp/cplx.h"
#include <stddef.h>

#include "mrsusp/dsp.h"
#include "mrsusp/mimo_h1.h"
#include "mrsusp/params.h"
#include "mrsusp/recording.h"
#include "mrsusp/status.h"
#include "mrsusp/welch.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Where the fundamental of the road harmonics comes from (step 4). */
typedef enum mrs_f0_source {
    MRS_F0_FIXED = 0,  /**< the value mrs_ident_settings.f0 (default 11.9 Hz) */
    MRS_F0_EXCITER,    /**< mean of the exciter-frequency channels over the window */
    MRS_F0_SPECTRUM,   /**< estimated from the first input's spectrum in 1.5–40 Hz (±0.01 Hz) */
    MRS_F0_NONE        /**< no harmonic removal (and no DC removal) */
} mrs_f0_source;

/** Largest number of inputs. */
#define MRS_IDENT_MAX_INPUTS MRS_H1_MAX_INPUTS
/** Largest number of outputs (that of an FRF table, frf.h). */
#define MRS_IDENT_MAX_OUTPUTS 8
/** Largest number of paths (input, output pairs). */
#define MRS_IDENT_MAX_PATHS (MRS_IDENT_MAX_INPUTS * MRS_IDENT_MAX_OUTPUTS)

/** Samples filtered on each side of the analysis window [s] (step 1): the
 *  result equals filtering the whole record to rounding. */
#define MRS_IDENT_FILTER_MARGIN_S 1.0

/** Settings; mrs_ident_settings_default() gives SPEC §5's values. */
typedef struct mrs_ident_settings {
    /* Inputs and outputs (SPEC §11 channel names). */
    const char *inputs[MRS_IDENT_MAX_INPUTS]; /**< default F_mr_fr, F_mr_fl */
    size_t n_inputs;                         /**< 1..MRS_IDENT_MAX_INPUTS (default 2) */
    const char *output;                      /**< the one output when n_outputs = 0
                                                  (default a_sf) */
    const char *outputs[MRS_IDENT_MAX_OUTPUTS]; /**< the outputs when n_outputs >= 1
                                                     (then `output` is not used) */
    size_t n_outputs;                        /**< 0 (default): one output, `output`;
                                                  1..MRS_IDENT_MAX_OUTPUTS: outputs[] */
    /* 1. Anti-alias and decimation. */
    double fs_target;      /**< [Hz] decimate by q = round(fs/fs_target) when q >= 2 (1000) */
    double aa_cutoff;      /**< anti-alias cut-off [Hz], < fs/(2q) (100) */
    unsigned aa_order;     /**< Butterworth order, 1..20 (8) */
    int aa_zero_phase;     /**< 1 forward-backward (default), 0 causal */
    /* 2. Window. */
    double window_start;   /**< [s] from the start of the recording; < 0: automatic (-1) */
    double window_length;  /**< [s] (48); 0: the whole recording */
    /* 3. Spring compensation. */
    int spring_compensation; /**< 1 (default): compute F_mr_<c> from F_sa_<c>, z_sa_<c> */
    /* 4. Harmonic removal. */
    mrs_f0_source f0_source; /**< default MRS_F0_FIXED */
    double f0;               /**< [Hz] for MRS_F0_FIXED (11.9) */
    double band_halfwidth;   /**< Δ [Hz] (0.4) */
    int keep_dc;             /**< 1: keep the DC bin (default 0: removed) */
    /* 5. Cross-correlation. */
    double maxlag;           /**< largest |lag| [s] for the max normalised cross-correlation;
                                  < 0: every lag (MATLAB's default N-1) (-1) */
    /* 6.-7. Spectra and H1. */
    mrs_welch_options welch; /**< MATLAB defaults */
    mrs_h1_options h1;       /**< cond_max 1e12 */
    /* 8. Peak search band for resonances and minima of |H|. */
    double band_lo;          /**< [Hz] (1); at or above the analysis Nyquist frequency
                                  fs/2 mrs_identify() refuses the band (MRS_ERANGE) */
    double band_hi;          /**< [Hz] (25); above fs/2 the result warns and covers
                                  band_lo..fs/2 */
    double peak_prominence_db; /**< smallest prominence of a reported peak/minimum [dB] (3) */
} mrs_ident_settings;

/** Fill @p s with the defaults above. */
void mrs_ident_settings_default(mrs_ident_settings *s);

/**
 * The outputs @p s asks for: outputs[0..n_outputs-1], or `output` alone when
 * n_outputs is 0. Returns their number p (0 when there is no name at all) and
 * points @p names (MRS_IDENT_MAX_OUTPUTS entries) at them. No checks: see
 * mrs_ident_settings_validate().
 */
size_t mrs_ident_settings_outputs(const mrs_ident_settings *s,
                                  const char *names[MRS_IDENT_MAX_OUTPUTS]);

/**
 * Check every field of @p s that can be judged without a recording (the
 * record length, the sample rate and the channels are checked by
 * mrs_identify()): MRS_EINVAL with a message that starts with the field's
 * name ("aa_order: ...", "welch.noverlap = ...", "inputs[1]: ...").
 * Ranges: n_inputs 1..MRS_IDENT_MAX_INPUTS with distinct non-empty names, an
 * output name (n_outputs = 0) or n_outputs <= MRS_IDENT_MAX_OUTPUTS distinct
 * non-empty names ("outputs[2]: ..."), fs_target > 0, aa_cutoff > 0, aa_order 1..MRS_BUTTER_MAX_ORDER,
 * window_start finite, window_length finite >= 0, a known f0_source, f0 > 0
 * (MRS_F0_FIXED), band_halfwidth >= 0, maxlag not NaN, known Welch enums,
 * welch.nperseg 0 or >= 2 with noverlap and nfft consistent with it,
 * h1.cond_max finite >= 1, 0 <= band_lo < band_hi finite,
 * peak_prominence_db finite >= 0. mrs_identify() runs it first.
 */
mrs_status mrs_ident_settings_validate(const mrs_ident_settings *s, mrs_error *err);

/** A resonance peak or a minimum of |H| of one path in [band_lo, band_hi]. */
typedef struct mrs_ident_extremum {
    double f;             /**< [Hz] */
    double abs_h;         /**< |H| at f */
    double prominence_db; /**< height above (depth below) the surrounding [dB] */
} mrs_ident_extremum;

#define MRS_IDENT_MAX_EXTREMA 16
/** Most warnings one identification gives (mrs_ident_result.warnings). */
#define MRS_IDENT_MAX_WARNINGS 8

/**
 * Everything the pipeline found. Free with mrs_ident_result_free().
 * Paths are numbered as H is (mimo_h1.h): path j = b·p + o of input b and
 * output o; with one output, path b is input b's.
 */
typedef struct mrs_ident_result {
    size_t m;                                 /**< inputs */
    size_t p;                                 /**< outputs */
    char *input_names[MRS_IDENT_MAX_INPUTS];  /**< as given */
    char *output_names[MRS_IDENT_MAX_OUTPUTS];
    const char *output_name;                  /**< output_names[0] (one-output callers) */
    /* Units of the channels as the recording states them ("" when it does
     * not; a compensated input has the unit of its F_sa channel). */
    char *input_units[MRS_IDENT_MAX_INPUTS];
    char *output_units[MRS_IDENT_MAX_OUTPUTS];
    const char *output_unit;                  /**< output_units[0] */
    /* Processing actually applied. */
    double fs_in;          /**< recording's sample rate [Hz] */
    unsigned q;            /**< decimation factor (1: none) */
    double fs;             /**< analysis sample rate fs_in/q [Hz] */
    double window_start;   /**< [s] */
    double window_length;  /**< [s] */
    size_t n;              /**< samples in the window (at fs) */
    int compensated[MRS_IDENT_MAX_INPUTS]; /**< 1: input b was spring-compensated */
    double f0;             /**< fundamental used [Hz] (NaN: no removal) */
    mrs_harmonic_band *bands; /**< removed bands (DC first if removed) */
    size_t n_bands;
    /* Correlation between inputs a < b (row-major m×m, diagonal 1). */
    double corr_before[MRS_IDENT_MAX_INPUTS * MRS_IDENT_MAX_INPUTS];
    double corr_after[MRS_IDENT_MAX_INPUTS * MRS_IDENT_MAX_INPUTS];
    double xcorr_before[MRS_IDENT_MAX_INPUTS * MRS_IDENT_MAX_INPUTS]; /**< max |ρ(lag)| */
    double xcorr_after[MRS_IDENT_MAX_INPUTS * MRS_IDENT_MAX_INPUTS];
    long xcorr_lag_before[MRS_IDENT_MAX_INPUTS * MRS_IDENT_MAX_INPUTS]; /**< [samples at fs] */
    long xcorr_lag_after[MRS_IDENT_MAX_INPUTS * MRS_IDENT_MAX_INPUTS];
    /* Welch settings used. */
    size_t nperseg, noverlap, nfft, nsegments;
    /* H1 result (frequencies, H of every path, the multiple coherence of
     * every output, condition numbers, validity, PSDs of the processed inputs
     * and outputs). */
    mrs_h1_result *h1;
    /* PSDs before harmonic removal (same bins as h1->f): inputs then outputs,
     * psd_before[c * nf + k], c = 0..m+p-1 (output o at c = m + o). */
    double *psd_before;
    /* Spring compensation check (simulated recordings carry the true F_mr):
     * RMS of (compensated − true) over the window at the recording's rate,
     * means removed, relative to the RMS of the true force; NaN when no truth
     * channel. */
    double compensation_error[MRS_IDENT_MAX_INPUTS];
    /* Peaks (resonances) and minima of |H| of path j = b·p + o in the band,
     * by frequency. */
    mrs_ident_extremum peaks[MRS_IDENT_MAX_PATHS][MRS_IDENT_MAX_EXTREMA];
    size_t n_peaks[MRS_IDENT_MAX_PATHS];
    mrs_ident_extremum minima[MRS_IDENT_MAX_PATHS][MRS_IDENT_MAX_EXTREMA];
    size_t n_minima[MRS_IDENT_MAX_PATHS];
    /* The processed window (at fs): inputs then outputs, after harmonic
     * removal, signal[c * n + i]. For figures and for users. */
    double *signal;
    /* Settings that ran but look implausible for this recording, one
     * sentence each (summary.json "warnings"; the CLI prints them): f0
     * against the exciter channels or the spectrum, a harmonic removal that
     * took little of the inputs' power, Welch segments too short for the
     * band, a band reaching above the Nyquist frequency. */
    char warnings[MRS_IDENT_MAX_WARNINGS][320];
    size_t n_warnings;
    /* Wall time of the stages [s] (CLOCK_MONOTONIC), for benchmarks. */
    double time_filter;      /**< anti-alias filtering, decimation, compensation */
    double time_correlation; /**< both correlation passes */
    double time_harmonic;    /**< f0 estimation and harmonic removal */
    double time_spectra;     /**< Welch passes, H1, coherence, peaks */
} mrs_ident_result;

/** NULL-safe. */
void mrs_ident_result_free(mrs_ident_result *res);

/**
 * Run the pipeline on @p rec. @p p gives k_sa for spring compensation (may be
 * NULL when no input needs it; defaults are then used). Errors name the
 * channel, the setting or the sizes at fault: missing channels
 * (MRS_ENOTFOUND), a window outside the record or too short for the Welch
 * settings (MRS_ESHORT), bad settings (MRS_EINVAL, as
 * mrs_ident_settings_validate()), NaN/Inf samples (MRS_EFORMAT), a value
 * beyond 1e70 in the filtered window or any non-finite spectrum, H,
 * coherence or correlation (MRS_ENUMERIC, naming the channel, the outlier
 * and its time), a band_lo at or above the analysis Nyquist frequency or an
 * f0 outside (fs/n, fs/2] (MRS_ERANGE, naming the recording's rate), a
 * constant input or output or an input spectral matrix singular at every bin
 * of the band (MRS_ESINGULAR, naming the channels), MRS_ENOMEM. Ill-conditioned
 * frequencies among well-conditioned ones are not an error: res->h1->valid
 * flags them. The status does not depend on whether @p err is NULL. On
 * error *out is NULL.
 *
 * Threads: independent stages (the filter beside the FFT planning, the
 * correlations beside the Welch spectra, the two halves of the H1 bins) run
 * on a second POSIX thread made and joined within the call, so up to two
 * cores are busy; when no thread can be made they run one after the other.
 * The result is the same to the bit either way. Calls from several threads
 * at once are safe (each with its own result).
 */
mrs_status mrs_identify(const mrs_recording *rec, const mrs_params *p,
                        const mrs_ident_settings *s, mrs_ident_result **out, mrs_error *err);

/** Index of the bin nearest to @p f [Hz] in res->h1->f. */
size_t mrs_ident_bin(const mrs_ident_result *res, double f);

/** 1 when bin @p k lies inside a removed harmonic band, else 0. */
int mrs_ident_bin_removed(const mrs_ident_result *res, size_t k);

#ifdef __cplusplus
}
#endif
#endif
