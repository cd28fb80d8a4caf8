/* The bins stage 8 reads (SPEC §5, step 8), one rule for the peaks and
 * minima of mrs_ident_result and for summary.json's max_abs_h
 * (src/frf/ident_output.c), so that both name the same frequencies. Private
 * to the library for now: a candidate for include/mrsusp/ident.h. */
#ifndef MRSUSP_IDENT_BINS_H
#define MRSUSP_IDENT_BINS_H

#include <stddef.h>

#include "mrsusp/ident.h"

/* A bin whose input PSD lies more than this below that input's largest PSD
 * over the band is not excited: H1 there is a ratio of noises, or of a stray
 * line [dB]. A broadband road or shaker input spans 20-30 dB over the band
 * (the paper protocol's damper forces: 25 dB over 1-25 Hz, 10 dB of
 * margin at each end kept for steeper inputs); the F-16 GVT multisine puts
 * every excited line of 2-15 Hz within 19 dB of the largest and everything
 * outside 45-90 dB below it, there a stray line 58 dB down at 16.46 Hz whose
 * |H| (coherent, 7 times the largest mode's) would be the maximum. The
 * Hamming window's sidelobes (-43 dB) leak a line into bins ~45 dB below it:
 * such bins carry no excitation of their own either. */
#define MRS_IDENT_PEAK_MIN_INPUT_DB 50.0
/* A bin whose multiple coherence is below this holds no measurement of |H|
 * fine enough for a peak: more than half of the output's power there is not
 * explained by the inputs, and the random error of |H1|, sqrt(1 - γ²) / (|γ|
 * sqrt(2 n_d)) with n_d Welch segments (Bendat & Piersol), is then 25 % (2
 * dB) with the default 8 segments, near the 3 dB prominence asked of a peak.
 * Resonances have high coherence (the output is large there); bins of low
 * coherence are unexcited or anti-resonances swamped by noise. */
#define MRS_IDENT_PEAK_MIN_COHERENCE 0.5

/**
 * use[k] (r->h1->nf entries) = 1 for the bins of path j = b·p + o (input b,
 * output o) that stage 8 searches: band_lo <= f <= band_hi of @p s, valid
 * (well-conditioned input spectral matrix), off the removed harmonic bands,
 * input b's PSD (after removal) at most MRS_IDENT_PEAK_MIN_INPUT_DB below its
 * largest over those bins, and output o's multiple coherence at least
 * MRS_IDENT_PEAK_MIN_COHERENCE; 0 elsewhere. MRS_EINVAL for a NULL argument
 * or j >= m·p.
 */
mrs_status mrs_ident_path_bins(const mrs_ident_result *r, const mrs_ident_settings *s, size_t j,
                               unsigned char *use, mrs_error *err);

#endif
