/* Private to the ident module: the work struct the stages of the
 * identification pipeline share (SPEC §5), and the stages that live outside
 * pipeline.c, which runs them in order (mrs_identify). Each stage reports
 * through w->err unless it takes its own error record. */
#ifndef MRSUSP_IDENT_WORK_H
#define MRSUSP_IDENT_WORK_H

#include <stddef.h>

#include "mrsusp/ident.h"
#include "dsp/dsp_internal.h"

/* ---- the work struct -------------------------------------------------------- */

/* Everything the stages share: the inputs, what each stage decided, the
 * objects and buffers (freed once, in work_free), the result being built. */
typedef struct ident_work {
    const mrs_recording *rec;
    const mrs_params *p;
    mrs_ident_settings s;
    mrs_error *err;
    const char *src; /* the recording's source, for messages */
    size_t m, n_out, nch; /* inputs, outputs; channels = inputs then outputs */
    const char *outputs[MRS_IDENT_MAX_OUTPUTS]; /* the outputs' names */
    double fs_in;    /* recording rate [Hz] */
    size_t n_in;     /* recording length [samples] */
    /* Channels (stage 3 decides which inputs are compensated). */
    const double *in_main[MRS_IDENT_MAX_INPUTS]; /* F_mr_<c> itself, or F_sa_<c> */
    const double *in_z[MRS_IDENT_MAX_INPUTS];    /* z_sa_<c> when compensated */
    const double *in_truth[MRS_IDENT_MAX_INPUTS];/* the simulator's true F_mr_<c>, or NULL */
    const char *in_unit[MRS_IDENT_MAX_INPUTS];
    double k_sa[MRS_IDENT_MAX_INPUTS], z_static[MRS_IDENT_MAX_INPUTS];
    int comp[MRS_IDENT_MAX_INPUTS];
    const double *y_in[MRS_IDENT_MAX_OUTPUTS];
    const char *y_unit[MRS_IDENT_MAX_OUTPUTS];
    const double *fex_r, *fex_l; /* exciter frequencies, or NULL */
    /* Stage 1 and 2: rates and the window. */
    unsigned q;    /* decimation factor */
    double fs;     /* analysis rate fs_in / q [Hz] */
    size_t n_all;  /* record length at fs */
    size_t n, i0;  /* window length and start [samples at fs] */
    size_t a, b_end, off, span, n_dec; /* filtered span [a, b_end) at fs_in and its output */
    /* Objects and buffers. */
    mrs_decimator *dec;
    mrs_xcorr *xc;
    mrs_welch *w;
    mrs_harmrem *hr;
    /* Made on a second thread while the channels are filtered (make_objects);
     * a failure is reported where the serial pipeline would have made it. */
    mrs_status st_xc, st_w, st_hr;
    mrs_error err_xc, err_w, err_hr;
    double *sig2;  /* stage 4's output, then the signals before it (analyse) */
    double f0_exc; /* exciters_mean, when have_f0_exc */
    int have_f0_exc;
    mrs_ident_result *r;
    /* A given f0's check: the file's own estimate and where it came from. */
    double f0_check;
    const char *f0_check_what;
} ident_work;

/* ident_window.c: stages 1-3 (SPEC §5.1-5.3) and the result they start. */

/* The decimation factor q and the analysis rate fs_in / q (stage 1). */
mrs_status mrs_ident_plan_decimation(ident_work *w);
/* The analysis rate as messages name it, into buf: "the recording's sample
 * rate X Hz", with " (decimated to Y Hz)" when q >= 2. Returns buf. */
const char *mrs_ident_rate_text(const ident_work *w, char *buf, size_t size);
/* Channel c's name (inputs, then outputs). */
const char *mrs_ident_channel_name(const ident_work *w, size_t c);
/* MRS_ENUMERIC: channel c's values overflow the spectra. The message names
 * the channel, @p what was found, and the channel's largest value over the
 * filtered span of the recording with its time (the outlier, if one is). */
mrs_status mrs_ident_overflow_error(ident_work *w, size_t c, const char *what);
/* The input and output channels, finite, and which inputs are compensated. */
mrs_status mrs_ident_find_channels(ident_work *w);
/* The analysis window (given, or the stable hold found in the exciters). */
mrs_status mrs_ident_choose_window(ident_work *w);
/* The span [a, b_end) at the recording's rate the filter must cover. */
void mrs_ident_plan_span(ident_work *w);
/* The result with its names, units and the windowed signals' buffer. */
mrs_status mrs_ident_start_result(ident_work *w);
/* Input b's compensation error against the simulator's true force. */
void mrs_ident_compensation_check(ident_work *w, size_t b);
/* Compensate, anti-alias filter, decimate and window every channel. */
mrs_status mrs_ident_filter_channels(ident_work *w);

/* ident_harmonic.c: stage 4 (SPEC §5.4). */

/* The mean exciter frequency over the window (one or both channels). */
double mrs_ident_exciters_mean(const ident_work *w);
/* f0 as the settings say, then the road harmonics removed into w->sig2. */
mrs_status mrs_ident_remove_harmonics(ident_work *w);

/* ident_checks.c: stage 8 and the plausibility warnings. */

/* MRS_ERANGE when the peak-search band starts at or above the analysis
 * Nyquist frequency (stage 1's rate: nothing of it can be analysed). */
mrs_status mrs_ident_check_band_rate(ident_work *w);
/* MRS_ENUMERIC, naming the channel, when a spectrum, H or the coherence of
 * the result is not finite (stages 6-7 overflowed). */
mrs_status mrs_ident_check_spectra_finite(ident_work *w);
/* The same for the correlation figures of stage 5. */
mrs_status mrs_ident_check_correlations_finite(ident_work *w);

/* MRS_ESINGULAR, naming the inputs, when no bin of the band is usable. */
mrs_status mrs_ident_check_band_valid(ident_work *w);
/* Warnings (the result stands): a given f0 against the file's evidence, a
 * removal that took little power, Welch segments too short for the band. */
void mrs_ident_check_f0(ident_work *w);
void mrs_ident_check_removal(ident_work *w);
void mrs_ident_check_segments(ident_work *w);
/* Warning: the band reaches above the analysis Nyquist frequency. */
void mrs_ident_check_band_nyquist(ident_work *w);
/* Peaks and minima of |H| of every path (stage 8). */
mrs_status mrs_ident_find_peaks(ident_work *w);

#endif
