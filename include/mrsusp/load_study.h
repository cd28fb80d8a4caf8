/**
 * @file load_study.h
 * @brief The load study of SPEC §7 (paper sec. 4.4, Figs. 13–14): how the
 *        control-related paths H_r, H_l change when the body is loaded.
 *
 * The unloaded vehicle is the parameter set as given (m_s = 300 kg by
 * default). Each loaded case replaces m_s by a loaded mass m and, by default,
 * scales I_sp and I_sr by the same ratio m / m_s (paper sec. 4.4: two 80 kg
 * passengers, 300 → 460 kg). Nothing else changes (the oscillator gain g_res
 * [1/kg] is a parameter of its own and is kept).
 *
 * Two sources of paths, side by side:
 *  - the experiment (as the paper): the identification experiment simulated
 *    by mrs_sim_run() with the SAME configuration and seed for every load (so
 *    the currents are the same realisations and the difference is the load),
 *    each recording run through mrs_identify() (the one pipeline);
 *  - the linearised model (linearize.h): the noise-free paths
 *    mrs_linear_model_frf() of mrs_linearize_force_paths(), the rear dampers
 *    linearised at the experiment's rear current, on a uniform grid.
 *
 * Comparison (per path b = right/left, per loaded mass, per source), over the
 * ANALYSED bins: f in [band_lo, band_hi] (1.2–25 Hz, the paper's), outside
 * every removed harmonic band (k·f0 ± Δ of the pipeline; the same bands are
 * excluded for the linear model so the figures are comparable), and, for the
 * experiment, only bins that are valid (well-conditioned) in both loads:
 *  - Δφ(f) = arg H_loaded − arg H_unloaded, wrapped to (−180°, 180°];
 *  - max |Δφ| and where; |Δφ| at the loaded first resonance;
 *  - the FxLMS condition (paper sec. 4.4, [22]): |Δφ| < 90° at every
 *    analysed bin;
 *  - magnitude ratio: the MEDIAN over the analysed bins of
 *    |H_loaded| / |H_unloaded| (robust to the noisy bins near
 *    anti-resonances), to be compared with m_unloaded / m_loaded (the paper:
 *    "decrease roughly in proportion to the mass");
 *  - the first resonance of each case: the lowest-frequency local maximum of
 *    |H_b| in [resonance_lo, band_hi] whose topographic prominence is at least
 *    resonance_prominence_db, refined by a parabola through log|H| of the
 *    peak bin and its neighbours (mrs_find_extrema(), dsp.h, over the
 *    usable bins). It is searched below band_lo too, because
 *    the loaded resonance of these parameters lies near or below 1.2 Hz.
 * Where the experiment's multiple coherence drops below coherence_min inside
 * the analysed band (near anti-resonances, where the acceleration response
 * is small and the estimate noisy) the intervals are listed with the nearest
 * anti-resonance (minimum of the linear model's |H_b|).
 */
#ifndef MRSUSP_LOAD_STUDY_H
#define MRSUSP_LOAD_STUDY_H

#include "mrsusp/cplx.h"
#include <stddef.h>

#include "mrsusp/dsp.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/linearize.h"
#include "mrsusp/params.h"
#include "mrsusp/sim.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest number of loaded masses in one study (a sweep). */
#define MRS_LOAD_STUDY_MAX_MASSES 16
/** Largest number of coherence drops / anti-resonances kept per case. */
#define MRS_LOAD_STUDY_MAX_NOTES 32

/** Settings. mrs_load_study_options_default() gives SPEC §7's defaults.
 *  The result keeps a copy of the struct; strings it points to (the
 *  pipeline's channel names) must outlive the result. */
typedef struct mrs_load_study_options {
    double masses[MRS_LOAD_STUDY_MAX_MASSES]; /**< loaded body masses [kg], each finite, in
                                                   (0, 1e5]; default {460} */
    size_t n_masses;          /**< 1..MRS_LOAD_STUDY_MAX_MASSES (default 1) */
    int scale_inertia;        /**< 1 (default): I_sp, I_sr × m/m_s; 0: inertias kept */
    int experiment;           /**< 1 (default): simulate + identify; 0: linear model only */
    mrs_sim_config sim;       /**< the experiment: mrs_sim_config_default() (paper protocol,
                                   config 2: 0.36/0.15 A, seed 1) */
    mrs_ident_settings ident; /**< the pipeline: mrs_ident_settings_default() */
    mrs_lin_hysteresis linear_hysteresis; /**< rear dampers of the linear model (OFF) */
    double band_lo;           /**< analysed band, lower end [Hz], >= 0 (1.2) */
    double band_hi;           /**< analysed band, upper end [Hz], > band_lo (25) */
    double resonance_lo;      /**< lower end of the first-resonance search [Hz], > 0,
                                   < band_hi (0.5) */
    double resonance_prominence_db; /**< smallest prominence of the first resonance [dB],
                                         > 0 (3) */
    double resonance_hi;      /**< upper end of the band the first-resonance model is fitted
                                   over [Hz], in (resonance_lo, band_hi] (5: the body modes,
                                   clear of the wheel-hop anti-resonances whose poor
                                   coherence would steer a wider fit) */
    double lin_f_lo;          /**< linear-model grid: first frequency [Hz], > 0 (0.5) */
    double lin_f_hi;          /**< last frequency [Hz], > lin_f_lo (30) */
    double lin_df;            /**< step [Hz], > 0, at most 100000 points (0.01) */
    double coherence_min;     /**< γ² below this is reported as a drop, in [0, 1] (0.9) */
} mrs_load_study_options;

/** Fill @p o with the defaults documented above. */
void mrs_load_study_options_default(mrs_load_study_options *o);

/** Check every field (the message names it); @p p supplies i_max and m_s. */
mrs_status mrs_load_study_options_validate(const mrs_load_study_options *o,
                                           const mrs_params *p, mrs_error *err);

/** An interval of low multiple coherence inside the analysed band. */
typedef struct mrs_load_coherence_drop {
    double f_lo, f_hi;          /**< first and last analysed bin with γ² < coherence_min [Hz] */
    double min_coherence;       /**< smallest γ² in it */
    double f_min;               /**< where [Hz] */
    double antiresonance_hz[2]; /**< nearest anti-resonance of the linear model's |H_r|,
                                     |H_l| within 1 Hz of the interval [Hz]; NaN if none */
} mrs_load_coherence_drop;

/** The paths of one load case from one source. */
typedef struct mrs_load_paths {
    double m_s, I_sp, I_sr;       /**< body mass [kg] and inertias [kg m²] of this case */
    size_t nf;                    /**< number of frequencies */
    double *f;                    /**< [nf] frequencies [Hz] */
    mrs_complex *H;            /**< [2·nf] H[b·nf + k], b = 0 right (fr), 1 left (fl)
                                       [m s⁻² N⁻¹] */
    double *coherence;            /**< [nf] multiple coherence γ² (experiment); NULL (linear) */
    unsigned char *valid;         /**< [nf] 1: H usable (experiment: well conditioned and not
                                       in a removed band; linear: always 1) */
    double first_resonance_hz[2]; /**< right, left: the lowest mode (ζ <= 0.3) of an IIR
                                       model of the path fitted over [resonance_lo,
                                       resonance_hi] (spath.h; robust to the bin noise a
                                       peak pick follows); the first peak where no model
                                       meets the fit criterion (20°, 2 dB); NaN when
                                       neither qualifies */
    double first_resonance_zeta[2]; /**< damping ratio of that mode; NaN for a peak */
    int first_resonance_from_model[2]; /**< 1: from the model's modes; 0: the first peak */
    double first_peak_hz[2];      /**< lowest peak of |H| in [resonance_lo, band_hi] with
                                       the prominence below, parabola-refined; NaN if none */
    double antiresonance_hz[2][MRS_LOAD_STUDY_MAX_NOTES]; /**< minima of |H_b| in
                                       [resonance_lo, band_hi], prominence as for peaks */
    size_t n_antiresonances[2];
    mrs_load_coherence_drop drops[MRS_LOAD_STUDY_MAX_NOTES]; /**< experiment only */
    size_t n_drops;
    mrs_ident_result *ident;      /**< the pipeline's result (experiment); NULL (linear) */
    mrs_sim_report sim_report;    /**< the simulation's report (experiment) */
} mrs_load_paths;

/** Loaded vs unloaded, one source, one loaded mass. */
typedef struct mrs_load_compare {
    double m_unloaded, m_loaded;        /**< [kg] */
    double mass_ratio;                  /**< m_loaded / m_unloaded */
    size_t n_analysed;                  /**< analysed bins */
    double magnitude_ratio[2];          /**< median of |H_loaded|/|H_unloaded| */
    double magnitude_ratio_q25[2];      /**< its lower quartile */
    double magnitude_ratio_q75[2];      /**< its upper quartile */
    double max_abs_phase_change_deg[2]; /**< max |Δφ| over the analysed bins */
    double max_abs_phase_change_at_hz[2];
    double coherence_at_max[2];         /**< min(γ²_unloaded, γ²_loaded) there (NaN: linear) */
    double loaded_resonance_hz[2];      /**< the loaded first resonance (NaN if none) */
    double phase_change_at_loaded_resonance_deg[2]; /**< |Δφ| at the usable bin nearest to
                                                         it (NaN if none) */
    double phase_change_at_loaded_resonance_bin_hz[2]; /**< that bin [Hz] */
    int fxlms_condition_met[2];         /**< |Δφ| < 90° at every analysed bin */
} mrs_load_compare;

/** Everything the study found. Free with mrs_load_study_result_free(). */
typedef struct mrs_load_study_result {
    mrs_load_study_options options;   /**< as run */
    mrs_params params_unloaded;
    mrs_params params_loaded[MRS_LOAD_STUDY_MAX_MASSES];
    size_t n_masses;
    int has_experiment;
    mrs_load_paths exp_unloaded, exp_loaded[MRS_LOAD_STUDY_MAX_MASSES];
    mrs_load_paths lin_unloaded, lin_loaded[MRS_LOAD_STUDY_MAX_MASSES];
    mrs_load_compare exp_cmp[MRS_LOAD_STUDY_MAX_MASSES];
    mrs_load_compare lin_cmp[MRS_LOAD_STUDY_MAX_MASSES];
    mrs_harmonic_band *bands;         /**< excluded bands (union over the loads; no DC) */
    size_t n_bands;
    double f0;                        /**< road fundamental of the bands [Hz] (NaN: none) */
} mrs_load_study_result;

/** NULL-safe. */
void mrs_load_study_result_free(mrs_load_study_result *r);

/**
 * Run the study for the unloaded parameter set @p p (validated) with options
 * @p o (NULL: defaults). @p progress (may be NULL) gets the overall fraction done
 * over all simulations; a non-zero return stops the study (MRS_EINTERRUPTED).
 * Errors: bad options (MRS_EINVAL naming the field), anything mrs_sim_run,
 * mrs_identify or mrs_linearize_force_paths report (prefixed with the load
 * case, e.g. "m_s = 460 kg: ..."), pipeline results on different frequency
 * grids (MRS_EINVAL), MRS_ENOMEM. On error *out is NULL.
 */
mrs_status mrs_load_study_run(const mrs_params *p, const mrs_load_study_options *o,
                              const mrs_progress *progress, mrs_load_study_result **out,
                              mrs_error *err);

/** Params of the loaded case: m_s = @p mass, I_sp, I_sr × mass/p->m_s when
 *  @p scale_inertia. */
void mrs_load_study_loaded_params(const mrs_params *p, double mass, int scale_inertia,
                                  mrs_params *out);

/**
 * Compare two cases on the same grid (same nf and f, else MRS_EINVAL) over
 * [band_lo, band_hi] without @p bands and without bins invalid in either
 * case. MRS_ESHORT when no bin is left. The loaded first resonance is taken
 * from @p loaded->first_resonance_hz.
 */
mrs_status mrs_load_compare_paths(const mrs_load_paths *unloaded, const mrs_load_paths *loaded,
                                  double band_lo, double band_hi,
                                  const mrs_harmonic_band *bands, size_t n_bands,
                                  mrs_load_compare *out, mrs_error *err);

/** arg(@p b) − arg(@p a) in degrees, wrapped to (−180, 180] (computed as
 *  arg(b·conj a), so no unwrapping is involved); NaN if either is 0. */
double mrs_load_phase_change_deg(mrs_complex a, mrs_complex b);

/* ---- files and figures -------------------------------------------------- */

/**
 * Write into the existing folder @p dir: summary.json (SPEC §7; keys in
 * docs and in the CLI help), paths_experiment.csv (when run),
 * paths_linear.csv, and the figures magnitude (Fig. 13), phase (Fig. 14),
 * phase_change (Δφ with the ±90° lines) and, with the experiment,
 * coherence — each .png, .svg, .csv, .gp. Every file atomically.
 */
mrs_status mrs_load_study_write(const mrs_load_study_result *r, const char *dir,
                                const mrs_output_options *o, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
