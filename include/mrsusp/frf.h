/**
 * @file frf.h
 * @brief Files and figures of an identification (SPEC §5.8, §11):
 *        DIR/frf.csv, DIR/summary.json and the figures of the paper's
 *        Figs. 9–11 (PNG + SVG, each with its CSV data and gnuplot script).
 *
 * frf.csv: `#` metadata lines, then columns f_Hz; for each input X in order
 * absH_X, argH_X_deg, reH_X, imH_X; then coherence (multiple coherence γ²);
 * then, after the SPEC's columns, valid (1/0: the input spectral matrix was
 * well conditioned at that bin) and cond_S (its 2-norm condition number,
 * empty when singular). Invalid bins carry H = 0 and γ² = 0.
 */
#ifndef MRSUSP_FRF_H
#define MRSUSP_FRF_H

#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Write DIR/frf.csv (atomically). */
mrs_status mrs_ident_write_frf(const mrs_ident_result *res, const mrs_recording *rec,
                               const char *path, const char *command, mrs_error *err);

/**
 * Write frf.csv, summary.json and (if asked) the figures bode, coherence and
 * psd into the existing folder @p dir. @p rec (may be NULL) supplies the
 * recording's metadata (seed, source) for the files.
 */
mrs_status mrs_ident_write_outputs(const mrs_ident_result *res, const mrs_ident_settings *s,
                                   const mrs_recording *rec, const char *dir,
                                   const mrs_output_options *opt, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
