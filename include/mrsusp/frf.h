/**
 * @file frf.h
 * @brief FRF tables — frequency responses H of p outputs to m inputs with
 *        their multiple coherence and validity — and their file, frf.csv
 *        (SPEC §5.8, §11); the files and figures of an identification:
 *        DIR/frf.csv, DIR/summary.json and the figures of the paper's
 *        Figs. 9–11 (PNG + SVG, each with its CSV data and gnuplot script).
 *
 * One table type for every producer and consumer: `identify` writes it
 * (mrs_frf_from_ident(), mrs_frf_write()), the fit reads its target with
 * mrs_frf_read() (fit.h), the load study writes one per identified case,
 * and a controller reads its secondary paths from it.
 *
 * **frf.csv** (UTF-8 text, comma-separated, one line per frequency bin; read
 * by io's CSV reader in table mode, io.h `csv_table`):
 *
 *  1. `# key = value` metadata lines, in the table's order (mrs_frf.meta_*).
 *     An identification writes `mrsusp_version`, `command`, `source` (the
 *     recording), `seed`, `fs` (analysis sample rate [Hz]),
 *     `window_start_s`, `window_length_s` [s], `f0_hz` (road fundamental
 *     [Hz], nan: no harmonic removal), `nperseg`, `noverlap`, `nfft`
 *     [samples]. Then the lines the writer makes from the table itself (the
 *     reader takes them back into the table, not into the metadata):
 *     `inputs = X1, X2, ...` (input channel names), `output = Y` (p = 1) or
 *     `outputs = Y1, Y2, ...` (p > 1), `input_units = ...` and
 *     `output_units = ...` (SI unit strings as the recording states them,
 *     `?` when unknown), and `units = ...`, a sentence stating the units of
 *     every column. `#` lines without `=` are comments.
 *  2. The header line, then one row per bin k, columns:
 *     - `f_Hz`: frequency f_k [Hz], finite, strictly increasing;
 *     - for each output Y (outer) and input X (inner), with S = `X` when
 *       p = 1 and S = `X_to_Y` when p > 1:
 *       `absH_S` |H| [unit of Y / unit of X], `argH_S_deg` arg H [deg] in
 *       (−180, 180], `reH_S`, `imH_S` real and imaginary parts [unit of Y /
 *       unit of X]; a magnitude-only table (has_phase = 0) has `absH_S` only;
 *     - `coherence` (p = 1) or `coherence_Y` (p > 1): multiple coherence γ²
 *       of the output with all inputs [1], in [0, 1]; empty when unknown;
 *     - `valid`: 1, or 0 where the input spectral matrix was singular or
 *       ill-conditioned (H = 0 and γ² = 0 there: not an estimate);
 *     - `cond_S`: 2-norm condition number of the input spectral matrix [1],
 *       >= 1; empty when singular (+∞);
 *     - `removed`: 1 where the bin lies inside a removed harmonic band
 *       (SPEC §5.4: the signals were zeroed there, so H is no path estimate
 *       even where valid = 1), else 0.
 *  Numbers are printed with 17 significant digits, so a table reads back
 *  exactly.
 *
 * Reading (mrs_frf_read()) also takes files written by earlier versions and
 * by hand: the inputs come from the `inputs` line, else from the `absH_*`
 * (else `reH_*`) columns in order; H is rebuilt from `reH_S` and `imH_S`
 * when both are present, else from `absH_S` and `argH_S_deg`, else from
 * `absH_S` alone (has_phase = 0); an absent `coherence` reads as unknown
 * (NaN), an absent `valid` as all 1, an absent `cond_S` as unknown (NaN), an
 * absent `removed` as all 0. Other columns are ignored.
 */
#ifndef MRSUSP_FRF_H
#define MRSUSP_FRF_H

#include "mrsusp/cplx.h"
#include <stddef.h>

#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest numbers of inputs and outputs of a table. */
#define MRS_FRF_MAX_INPUTS MRS_H1_MAX_INPUTS
#define MRS_FRF_MAX_OUTPUTS 8

/**
 * An FRF table. Caller-owned: made by mrs_frf_alloc(), mrs_frf_from_ident()
 * or mrs_frf_read(), freed with mrs_frf_free(). Index conventions (those of
 * mimo_h1.h): k the bin (0 <= k < nf), b the input (0 <= b < m), o the
 * output (0 <= o < p).
 */
typedef struct mrs_frf {
    size_t m;              /**< inputs, 1..MRS_FRF_MAX_INPUTS */
    size_t p;              /**< outputs, 1..MRS_FRF_MAX_OUTPUTS */
    size_t nf;             /**< bins, >= 1 */
    double *f;             /**< [nf] frequencies [Hz], finite, strictly increasing */
    mrs_complex *H;     /**< [m·p·nf] H[(b·p + o)·nf + k] (mrs_frf_index()): response of
                                output o to input b [unit of o / unit of b], finite */
    double *coherence;     /**< [p·nf] multiple coherence γ² of output o, coherence[o·nf + k]
                                [1]; NaN where unknown */
    unsigned char *valid;  /**< [nf] 1: the input spectral matrix was well conditioned */
    unsigned char *removed;/**< [nf] 1: inside a removed harmonic band (not a path estimate) */
    double *cond;          /**< [nf] condition number of the input spectral matrix [1];
                                +INFINITY singular, NaN unknown */
    int has_phase;         /**< 1: H is complex; 0: magnitudes only (H real, >= 0) */
    char *input_names[MRS_FRF_MAX_INPUTS];   /**< channel names, non-empty */
    char *input_units[MRS_FRF_MAX_INPUTS];   /**< SI unit strings, "" unknown */
    char *output_names[MRS_FRF_MAX_OUTPUTS]; /**< channel names ("" allowed when p = 1) */
    char *output_units[MRS_FRF_MAX_OUTPUTS];
    size_t n_meta;         /**< metadata pairs (in file order) */
    char **meta_keys, **meta_values;
    char *source;          /**< the file it was read from, or NULL */
} mrs_frf;

/** Index of H for output @p o, input @p b, bin @p k. */
static inline size_t mrs_frf_index(const mrs_frf *t, size_t o, size_t b, size_t k)
{
    return (b * t->p + o) * t->nf + k;
}

/**
 * A new table of @p m inputs (1..MRS_FRF_MAX_INPUTS), @p p outputs
 * (1..MRS_FRF_MAX_OUTPUTS) and @p nf bins (>= 1): f, H = 0, coherence NaN,
 * valid 1, removed 0, cond NaN, has_phase 1, names and units "" and no
 * metadata. MRS_EINVAL for bad sizes, MRS_ENOMEM.
 */
mrs_status mrs_frf_alloc(size_t m, size_t p, size_t nf, mrs_frf **out, mrs_error *err);

/** NULL-safe. */
void mrs_frf_free(mrs_frf *t);

/** Name and unit (NULL: "") of input @p b / output @p o (copied). */
mrs_status mrs_frf_set_input(mrs_frf *t, size_t b, const char *name, const char *unit,
                             mrs_error *err);
mrs_status mrs_frf_set_output(mrs_frf *t, size_t o, const char *name, const char *unit,
                              mrs_error *err);

/** Set metadata @p key (replaced if present) to @p value (copied). */
mrs_status mrs_frf_set_meta(mrs_frf *t, const char *key, const char *value, mrs_error *err);

/** Value of metadata @p key, or NULL. */
const char *mrs_frf_meta(const mrs_frf *t, const char *key);

/**
 * Check that @p t can be written and read back exactly: sizes, f finite and
 * strictly increasing, H finite (|H| real >= 0 without phase), coherence
 * finite or NaN, input names non-empty, distinct and
 * free of `,` `"` `[` `]`, line ends and outer blanks (the output's too,
 * where p > 1 or it is non-empty), units free of `,` and line ends,
 * metadata keys non-empty, without `=`, `#`, line ends, outer blanks, not
 * one the writer makes (inputs, output, outputs, input_units,
 * output_units, units), values without line ends. MRS_EINVAL naming what is
 * at fault.
 */
mrs_status mrs_frf_validate(const mrs_frf *t, mrs_error *err);

/**
 * The table of an identification: its bins, H, multiple coherence, valid,
 * cond_S and the removed bins (mrs_ident_bin_removed()), the channel names
 * and units, and the metadata listed above (@p rec, may be NULL, supplies
 * `source` and `seed`; @p command, may be NULL, the command line).
 */
mrs_status mrs_frf_from_ident(const mrs_ident_result *res, const mrs_recording *rec,
                              const char *command, mrs_frf **out, mrs_error *err);

/** Write @p t to @p path as frf.csv (atomically; validated first). */
mrs_status mrs_frf_write(const mrs_frf *t, const char *path, mrs_error *err);

/**
 * Read a frf.csv (as written by mrs_frf_write() or by earlier versions, see
 * above) into a new table (*out; NULL on error). Errors name the file and
 * the line and column at fault: a file that cannot be opened (MRS_ENOTFOUND
 * when it does not exist, else MRS_EIO), no header or no rows, a missing
 * `f_Hz` or path column, a non-number, an empty required cell, a negative
 * |H|, f not strictly increasing, inputs/outputs/units lines that do not
 * match the columns (all MRS_EFORMAT), MRS_ENOMEM.
 */
mrs_status mrs_frf_read(const char *path, mrs_frf **out, mrs_error *err);

/* ---- the outputs of an identification ---------------------------------- */

/** Write the table of @p res (mrs_frf_from_ident()) to @p path (atomically). */
mrs_status mrs_ident_write_frf(const mrs_ident_result *res, const mrs_recording *rec,
                               const char *path, const char *command, mrs_error *err);

/**
 * Write frf.csv, summary.json and (if asked) the figures bode, coherence and
 * psd into the existing folder @p dir. @p rec (may be NULL) supplies the
 * recording's metadata (seed, source) for the files. summary.json's
 * coherence statistics are over the valid bins of [band_lo, band_hi] off the
 * removed bands; with no such bin they are null.
 */
mrs_status mrs_ident_write_outputs(const mrs_ident_result *res, const mrs_ident_settings *s,
                                   const mrs_recording *rec, const char *dir,
                                   const mrs_output_options *opt, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
