/* Load study (SPEC §7, paper sec. 4.4): unloaded vs loaded paths from the
 * simulated experiment + pipeline and from the linearised model. */
#include "mrsusp/load_study.h"
#include "mrsusp/core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/spath.h"


void mrs_load_study_options_default(mrs_load_study_options *o)
{
    memset(o, 0, sizeof *o);
    o->masses[0] = 460.0; /* paper sec. 4.4: 300 kg + two 80 kg passengers */
    o->n_masses = 1;
    o->scale_inertia = 1;
    o->experiment = 1;
    mrs_sim_config_default(&o->sim);
    mrs_ident_settings_default(&o->ident);
    o->linear_hysteresis = MRS_LIN_HYST_OFF;
    o->band_lo = 1.2;
    o->band_hi = 25.0;
    o->resonance_lo = 0.5;
    o->resonance_hi = 5.0;
    o->resonance_prominence_db = 3.0;
    o->lin_f_lo = 0.5;
    o->lin_f_hi = 30.0;
    o->lin_df = 0.01;
    o->coherence_min = 0.9;
}

static size_t lin_grid_size(const mrs_load_study_options *o)
{
    return (size_t)floor((o->lin_f_hi - o->lin_f_lo) / o->lin_df + 1e-9) + 1;
}

mrs_status mrs_load_study_options_validate(const mrs_load_study_options *o,
                                           const mrs_params *p, mrs_error *err)
{
    mrs_error err_local; /* the prefixed errors below return the code read from err */
    err = mrs_error_or(err, &err_local);
    if (!o)
        return mrs_error_set(err, MRS_EINVAL, "NULL options");
    if (o->n_masses < 1 || o->n_masses > MRS_LOAD_STUDY_MAX_MASSES)
        return mrs_error_set(err, MRS_EINVAL, "%zu loaded masses (need 1..%d)",
                             o->n_masses, MRS_LOAD_STUDY_MAX_MASSES);
    for (size_t i = 0; i < o->n_masses; i++)
        if (!isfinite(o->masses[i]) || o->masses[i] <= 0.0 || o->masses[i] > 1e5)
            return mrs_error_set(err, MRS_EINVAL,
                                 "loaded mass %g kg (masses[%zu]) is outside "
                                 "(0, 1e5] kg", o->masses[i], i);
    for (size_t i = 0; i < o->n_masses; i++)
        for (size_t j = 0; j < i; j++)
            if (o->masses[i] == o->masses[j])
                return mrs_error_set(err, MRS_EINVAL, "loaded mass %g kg is listed "
                                     "twice", o->masses[i]);
    if (!isfinite(o->band_lo) || !isfinite(o->band_hi) || o->band_lo < 0.0 ||
        !(o->band_hi > o->band_lo))
        return mrs_error_set(err, MRS_EINVAL,
                             "analysed band [%g, %g] Hz needs 0 <= lo < hi",
                             o->band_lo, o->band_hi);
    if (!isfinite(o->resonance_lo) || o->resonance_lo <= 0.0 || o->resonance_lo >= o->band_hi)
        return mrs_error_set(err, MRS_EINVAL,
                             "resonance_lo = %g Hz must be in (0, band_hi)",
                             o->resonance_lo);
    if (!(o->resonance_hi > o->resonance_lo && o->resonance_hi <= o->band_hi))
        return mrs_error_set(err, MRS_EINVAL,
                             "resonance_hi = %g Hz must be in (resonance_lo, band_hi]",
                             o->resonance_hi);
    if (!isfinite(o->resonance_prominence_db) || o->resonance_prominence_db <= 0.0)
        return mrs_error_set(err, MRS_EINVAL,
                             "resonance_prominence_db = %g must be > 0",
                             o->resonance_prominence_db);
    if (!isfinite(o->lin_f_lo) || !isfinite(o->lin_f_hi) || !isfinite(o->lin_df) ||
        o->lin_f_lo <= 0.0 || !(o->lin_f_hi > o->lin_f_lo) || o->lin_df <= 0.0)
        return mrs_error_set(err, MRS_EINVAL,
                             "linear grid %g..%g Hz step %g needs 0 < lo < hi, "
                             "step > 0", o->lin_f_lo, o->lin_f_hi, o->lin_df);
    if ((o->lin_f_hi - o->lin_f_lo) / o->lin_df > 1e5)
        return mrs_error_set(err, MRS_EINVAL,
                             "linear grid %g..%g Hz step %g has more than 100000 "
                             "points", o->lin_f_lo, o->lin_f_hi, o->lin_df);
    if (!(o->coherence_min >= 0.0 && o->coherence_min <= 1.0))
        return mrs_error_set(err, MRS_EINVAL, "coherence_min = %g outside [0, 1]",
                             o->coherence_min);
    if (o->experiment) {
        if (o->ident.n_inputs != 2)
            return mrs_error_set(err, MRS_EINVAL,
                                 "the pipeline must have the 2 inputs (right, "
                                 "left front damper forces), not %zu", o->ident.n_inputs);
        mrs_status st = mrs_sim_config_validate(&o->sim, p, err);
        if (st)
            return mrs_error_prefix(err, "sim.");
    }
    return MRS_OK;
}

void mrs_load_study_loaded_params(const mrs_params *p, double mass, int scale_inertia,
                                  mrs_params *out)
{
    double ratio = mass / p->m_s;
    *out = *p;
    out->m_s = mass;
    if (scale_inertia) { /* paper sec. 4.4: inertias change in proportion to m_s */
        out->I_sp = p->I_sp * ratio;
        out->I_sr = p->I_sr * ratio;
    }
}

double mrs_load_phase_change_deg(double complex a, double complex b)
{
    if (a == 0.0 || b == 0.0 || !isfinite(creal(a)) || !isfinite(cimag(a)) ||
        !isfinite(creal(b)) || !isfinite(cimag(b)))
        return NAN;
    double d = carg(b * conj(a)) * MRS_DEG_PER_RAD; /* in [-180, 180] */
    if (d <= -180.0)
        d += 360.0; /* (-180, 180]: -180 is reported as +180 */
    return d;
}

/* ---- comparison --------------------------------------------------------- */

static int in_bands(double f, const mrs_harmonic_band *bands, size_t n_bands)
{
    for (size_t j = 0; j < n_bands; j++)
        if (bands[j].k > 0 && f >= bands[j].f_lo && f <= bands[j].f_hi)
            return 1;
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Quantile q of sorted x[0..n-1] by linear interpolation (n >= 1). */
static double quantile(const double *x, size_t n, double q)
{
    double pos = q * (double)(n - 1);
    size_t i = (size_t)floor(pos);
    if (i + 1 >= n)
        return x[n - 1];
    double t = pos - (double)i;
    return x[i] + t * (x[i + 1] - x[i]);
}

mrs_status mrs_load_compare_paths(const mrs_load_paths *u, const mrs_load_paths *l,
                                  double band_lo, double band_hi,
                                  const mrs_harmonic_band *bands, size_t n_bands,
                                  mrs_load_compare *out, mrs_error *err)
{
    if (!u || !l || !out || !u->f || !l->f || !u->H || !l->H || !u->valid || !l->valid)
        return mrs_error_set(err, MRS_EINVAL, "comparing the loads: NULL argument");
    if (u->nf != l->nf)
        return mrs_error_set(err, MRS_EINVAL,
                             "comparing the loads: %zu vs %zu frequencies (the loads must be "
                             "analysed on the same grid)", u->nf, l->nf);
    size_t nf = u->nf;
    for (size_t k = 0; k < nf; k++)
        if (fabs(u->f[k] - l->f[k]) > 1e-9 * (fabs(u->f[k]) + 1.0))
            return mrs_error_set(err, MRS_EINVAL,
                                 "comparing the loads: frequency %zu differs (%g vs %g Hz)", k,
                                 u->f[k], l->f[k]);
    memset(out, 0, sizeof *out);
    out->m_unloaded = u->m_s;
    out->m_loaded = l->m_s;
    out->mass_ratio = l->m_s / u->m_s;
    double *ratio = mrs_malloc((nf ? nf : 1) * sizeof *ratio);
    if (!ratio)
        return mrs_error_set(err, MRS_ENOMEM, "comparing the loads: out of memory");
    for (int b = 0; b < 2; b++) {
        const double complex *Hu = u->H + (size_t)b * nf, *Hl = l->H + (size_t)b * nf;
        size_t na = 0;
        double dmax = -1.0, fmax = NAN, cmax = NAN;
        for (size_t k = 0; k < nf; k++) {
            double f = u->f[k];
            if (!(f >= band_lo && f <= band_hi) || !u->valid[k] || !l->valid[k] ||
                in_bands(f, bands, n_bands))
                continue;
            double d = mrs_load_phase_change_deg(Hu[k], Hl[k]);
            if (isnan(d))
                continue;
            ratio[na++] = cabs(Hl[k]) / cabs(Hu[k]);
            if (fabs(d) > dmax) {
                dmax = fabs(d);
                fmax = f;
                cmax = (u->coherence && l->coherence)
                           ? fmin(u->coherence[k], l->coherence[k]) : NAN;
            }
        }
        if (na == 0) {
            mrs_free(ratio);
            return mrs_error_set(err, MRS_ESHORT,
                                 "comparing the loads: no usable frequency in the analysed band "
                                 "[%g, %g] Hz", band_lo, band_hi);
        }
        qsort(ratio, na, sizeof *ratio, cmp_double);
        out->n_analysed = na;
        out->magnitude_ratio[b] = quantile(ratio, na, 0.5);
        out->magnitude_ratio_q25[b] = quantile(ratio, na, 0.25);
        out->magnitude_ratio_q75[b] = quantile(ratio, na, 0.75);
        out->max_abs_phase_change_deg[b] = dmax;
        out->max_abs_phase_change_at_hz[b] = fmax;
        out->coherence_at_max[b] = cmax;
        out->fxlms_condition_met[b] = dmax < 90.0;
        /* |Δφ| at the loaded first resonance: the usable bin nearest to it
         * (the resonance may lie below the analysed band). */
        double fr = l->first_resonance_hz[b];
        out->loaded_resonance_hz[b] = fr;
        out->phase_change_at_loaded_resonance_deg[b] = NAN;
        out->phase_change_at_loaded_resonance_bin_hz[b] = NAN;
        if (isfinite(fr)) {
            double best = INFINITY;
            size_t kb = nf;
            for (size_t k = 0; k < nf; k++) {
                if (!u->valid[k] || !l->valid[k] || Hu[k] == 0.0 || Hl[k] == 0.0)
                    continue;
                double dist = fabs(u->f[k] - fr);
                if (dist < best) {
                    best = dist;
                    kb = k;
                }
            }
            if (kb < nf) {
                out->phase_change_at_loaded_resonance_deg[b] =
                    fabs(mrs_load_phase_change_deg(Hu[kb], Hl[kb]));
                out->phase_change_at_loaded_resonance_bin_hz[b] = u->f[kb];
            }
        }
    }
    mrs_free(ratio);
    return MRS_OK;
}

/* ---- building the cases --------------------------------------------------- */

static void paths_free(mrs_load_paths *pa)
{
    mrs_free(pa->f);
    mrs_free(pa->H);
    mrs_free(pa->coherence);
    mrs_free(pa->valid);
    mrs_ident_result_free(pa->ident);
    memset(pa, 0, sizeof *pa);
}

void mrs_load_study_result_free(mrs_load_study_result *r)
{
    if (!r)
        return;
    paths_free(&r->exp_unloaded);
    paths_free(&r->lin_unloaded);
    for (size_t i = 0; i < MRS_LOAD_STUDY_MAX_MASSES; i++) {
        paths_free(&r->exp_loaded[i]);
        paths_free(&r->lin_loaded[i]);
    }
    mrs_free(r->bands);
    mrs_free(r);
}

static mrs_status paths_alloc(mrs_load_paths *pa, size_t nf, int with_coherence, mrs_error *err)
{
    pa->nf = nf;
    pa->f = mrs_calloc(nf, sizeof *pa->f);
    pa->H = mrs_calloc(2 * nf, sizeof *pa->H);
    pa->valid = mrs_calloc(nf, 1);
    if (with_coherence)
        pa->coherence = mrs_calloc(nf, sizeof *pa->coherence);
    if (!pa->f || !pa->H || !pa->valid || (with_coherence && !pa->coherence))
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (%zu frequencies)", nf);
    return MRS_OK;
}

/* First resonance of both paths (load_study.h): the lowest mode of an IIR
 * model fitted to the complex path over [resonance_lo, resonance_hi]
 * (spath.h, automatic order, the path's coherence as weights when known), so
 * that the right and left paths of one body mode give one frequency where the
 * peak pick follows the bin noise (1.57 vs 1.37 Hz). A path no model fits to
 * the criterion (coarse or noisy bins) keeps its first peak. Only MRS_ENOMEM
 * is an error here. */
static mrs_status paths_modes(mrs_load_paths *pa, const mrs_load_study_options *o,
                              mrs_error *err)
{
    unsigned char *use = mrs_malloc(pa->nf);
    if (!use)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t k = 0; k < pa->nf; k++)
        use[k] = pa->valid[k] && pa->f[k] > 0.0;
    mrs_status st = MRS_OK;
    for (int b = 0; b < 2 && !st; b++) {
        mrs_spath_options so;
        mrs_spath_options_default(&so);
        so.name = b ? "l" : "r";
        so.band_lo = o->resonance_lo;
        so.band_hi = o->resonance_hi;
        mrs_spath_model *m = mrs_malloc(sizeof *m);
        mrs_spath_fit_report rep;
        mrs_error e;
        mrs_status fs = m ? mrs_spath_fit(pa->f, pa->H + (size_t)b * pa->nf, use, pa->coherence,
                                          pa->nf, &so, m, &rep, &e)
                          : MRS_ENOMEM;
        if (!fs)
            mrs_spath_fit_report_free(&rep);
        if (fs == MRS_ENOMEM)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        const int from_model = !fs && m->criterion_met && isfinite(m->first_resonance_hz);
        pa->first_resonance_from_model[b] = from_model;
        pa->first_resonance_hz[b] = from_model ? m->first_resonance_hz : pa->first_peak_hz[b];
        pa->first_resonance_zeta[b] = from_model ? m->first_resonance_zeta : NAN;
        mrs_free(m);
    }
    mrs_free(use);
    return st;
}

/* First resonance and anti-resonances of both paths (load_study.h): the
 * lowest-frequency extrema of the usable bins, parabola-refined
 * (mrs_find_extrema, dsp.h). */
static mrs_status paths_extrema(mrs_load_paths *pa, const mrs_load_study_options *o,
                                mrs_error *err)
{
    double *a = mrs_malloc(pa->nf * sizeof *a);
    if (!a)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_extremum e[MRS_LOAD_STUDY_MAX_NOTES];
    for (int b = 0; b < 2; b++) {
        for (size_t k = 0; k < pa->nf; k++)
            a[k] = cabs(pa->H[(size_t)b * pa->nf + k]);
        size_t n = mrs_find_extrema(pa->f, a, pa->valid, pa->nf, o->resonance_lo, o->band_hi, +1,
                                    o->resonance_prominence_db, 1, MRS_EXTREMA_FIRST, e, 1);
        pa->first_peak_hz[b] = n ? e[0].f : NAN;
        n = mrs_find_extrema(pa->f, a, pa->valid, pa->nf, o->resonance_lo, o->band_hi, -1,
                             o->resonance_prominence_db, 1, MRS_EXTREMA_FIRST, e,
                             MRS_LOAD_STUDY_MAX_NOTES);
        pa->n_antiresonances[b] = n < MRS_LOAD_STUDY_MAX_NOTES ? n : MRS_LOAD_STUDY_MAX_NOTES;
        for (size_t j = 0; j < pa->n_antiresonances[b]; j++)
            pa->antiresonance_hz[b][j] = e[j].f;
    }
    mrs_free(a);
    return paths_modes(pa, o, err);
}

static mrs_status linear_case(const mrs_params *p, const mrs_load_study_options *o,
                              mrs_load_paths *pa, mrs_error *err)
{
    mrs_force_path_options fo;
    mrs_force_path_options_default(&fo);
    /* Operating point of the experiment: front dampers removed (their total
     * forces are the inputs), rear dampers at the experiment's rear current. */
    fo.i_op[MRS_FR] = fo.i_op[MRS_FL] = o->sim.current_mean;
    fo.i_op[MRS_RR] = o->sim.i_rear[0];
    fo.i_op[MRS_RL] = o->sim.i_rear[1];
    fo.hysteresis = o->linear_hysteresis;
    mrs_linear_model *lm = mrs_malloc(sizeof *lm);
    if (!lm)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    size_t nf = lin_grid_size(o);
    double *hr = mrs_malloc(2 * nf * sizeof *hr), *hi = mrs_malloc(2 * nf * sizeof *hi);
    mrs_status st = (!hr || !hi) ? mrs_error_set(err, MRS_ENOMEM, "out of memory")
                                 : paths_alloc(pa, nf, 0, err);
    if (!st)
        st = mrs_linearize_force_paths(p, &fo, lm, err);
    if (!st) {
        for (size_t k = 0; k < nf; k++)
            pa->f[k] = o->lin_f_lo + (double)k * o->lin_df;
        st = mrs_linear_model_frf(lm, pa->f, nf, hr, hi, err);
    }
    if (!st) {
        for (size_t k = 0; k < nf; k++) {
            pa->valid[k] = 1;
            for (size_t b = 0; b < 2; b++)
                pa->H[b * nf + k] = hr[k * 2 + b] + I * hi[k * 2 + b];
        }
        pa->m_s = p->m_s;
        pa->I_sp = p->I_sp;
        pa->I_sr = p->I_sr;
        st = paths_extrema(pa, o, err);
    }
    mrs_free(lm);
    mrs_free(hr);
    mrs_free(hi);
    if (st)
        mrs_error_prefix(err, "linear model, m_s = %g kg: ", p->m_s);
    return st;
}

/* Simulation @p run of @p nruns: its share of the whole study's progress. */
static mrs_status experiment_case(const mrs_params *p, const mrs_load_study_options *o,
                                  const mrs_progress *progress, size_t run, size_t nruns,
                                  mrs_load_paths *pa, mrs_error *err)
{
    mrs_progress_part part;
    const mrs_progress *cb = mrs_progress_part_init(&part, progress, (double)run / (double)nruns,
                                                    1.0 / (double)nruns, "load-study: simulate");
    mrs_recording *rec = NULL;
    mrs_status st = mrs_sim_run(p, &o->sim, cb, &rec, &pa->sim_report, err);
    if (!st)
        st = mrs_identify(rec, p, &o->ident, &pa->ident, err);
    mrs_recording_destroy(rec);
    if (!st && pa->ident->m != 2)
        st = mrs_error_set(err, MRS_EINVAL, "the pipeline returned %zu paths, not 2",
                           pa->ident->m);
    if (!st) {
        const mrs_h1_result *h = pa->ident->h1;
        st = paths_alloc(pa, h->nf, 1, err);
        if (!st) {
            for (size_t k = 0; k < h->nf; k++) {
                pa->f[k] = h->f[k];
                pa->coherence[k] = h->coherence[k];
                pa->valid[k] = (unsigned char)(h->valid[k] && !mrs_ident_bin_removed(pa->ident, k));
                for (size_t b = 0; b < 2; b++)
                    pa->H[b * h->nf + k] = h->H[b * h->p * h->nf + k];
            }
            pa->m_s = p->m_s;
            pa->I_sp = p->I_sp;
            pa->I_sr = p->I_sr;
            st = paths_extrema(pa, o, err);
        }
    }
    if (st && st != MRS_EINTERRUPTED)
        mrs_error_prefix(err, "experiment, m_s = %g kg: ", p->m_s);
    return st;
}

/* Coherence drops of an experiment case inside the analysed band, with the
 * nearest anti-resonance of the matching linear case. */
static void coherence_drops(mrs_load_paths *ex, const mrs_load_paths *lin,
                            const mrs_load_study_result *r)
{
    const mrs_load_study_options *o = &r->options;
    ex->n_drops = 0;
    mrs_load_coherence_drop cur;
    memset(&cur, 0, sizeof cur);
    int open = 0;
    for (size_t k = 0; k <= ex->nf; k++) {
        int analysed = 0, low = 0;
        if (k < ex->nf) {
            double f = ex->f[k];
            analysed = f >= o->band_lo && f <= o->band_hi && ex->valid[k] &&
                       !in_bands(f, r->bands, r->n_bands);
            low = analysed && ex->coherence[k] < o->coherence_min;
        }
        if (low) {
            if (!open) {
                open = 1;
                cur.f_lo = ex->f[k];
                cur.min_coherence = INFINITY;
            }
            cur.f_hi = ex->f[k];
            if (ex->coherence[k] < cur.min_coherence) {
                cur.min_coherence = ex->coherence[k];
                cur.f_min = ex->f[k];
            }
        } else if (open && (analysed || k == ex->nf)) {
            open = 0;
            for (int b = 0; b < 2; b++) {
                cur.antiresonance_hz[b] = NAN;
                double best = 1.0; /* within 1 Hz of the interval */
                for (size_t j = 0; lin && j < lin->n_antiresonances[b]; j++) {
                    double fa = lin->antiresonance_hz[b][j];
                    double d = fa < cur.f_lo ? cur.f_lo - fa : (fa > cur.f_hi ? fa - cur.f_hi : 0);
                    if (d <= best) {
                        best = d;
                        cur.antiresonance_hz[b] = fa;
                    }
                }
            }
            if (ex->n_drops < MRS_LOAD_STUDY_MAX_NOTES)
                ex->drops[ex->n_drops++] = cur;
        }
    }
}

/* Union of the removed bands of every experiment case (no DC). */
static mrs_status collect_bands(mrs_load_study_result *r, mrs_error *err)
{
    const mrs_load_study_options *o = &r->options;
    double f_top = fmax(o->band_hi, o->lin_f_hi);
    r->f0 = NAN;
    r->n_bands = 0;
    if (!r->has_experiment) {
        /* Without an experiment: the bands the pipeline would remove at the
         * configured f0 (for f0 = exciter/auto, the nominal f0 setting). */
        if (o->ident.f0_source == MRS_F0_NONE || !(o->ident.f0 > 0.0))
            return MRS_OK;
        r->f0 = o->ident.f0;
        size_t nb = (size_t)floor((f_top + o->ident.band_halfwidth) / r->f0) + 1;
        r->bands = mrs_calloc(nb, sizeof *r->bands);
        if (!r->bands)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (unsigned k = 1; k < nb + 1 && r->n_bands < nb; k++) {
            double fc = k * r->f0;
            if (fc - o->ident.band_halfwidth > f_top)
                break;
            mrs_harmonic_band *b = &r->bands[r->n_bands++];
            memset(b, 0, sizeof *b);
            b->k = k;
            b->f_center = fc;
            b->f_lo = fc - o->ident.band_halfwidth;
            b->f_hi = fc + o->ident.band_halfwidth;
        }
        return MRS_OK;
    }
    r->f0 = r->exp_unloaded.ident->f0;
    size_t cap = 0;
    const mrs_ident_result *cases[1 + MRS_LOAD_STUDY_MAX_MASSES];
    size_t nc = 0;
    cases[nc++] = r->exp_unloaded.ident;
    for (size_t i = 0; i < r->n_masses; i++)
        cases[nc++] = r->exp_loaded[i].ident;
    for (size_t c = 0; c < nc; c++)
        cap += cases[c]->n_bands;
    r->bands = mrs_calloc(cap ? cap : 1, sizeof *r->bands);
    if (!r->bands)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t c = 0; c < nc; c++) {
        for (size_t j = 0; j < cases[c]->n_bands; j++) {
            const mrs_harmonic_band *b = &cases[c]->bands[j];
            if (b->k == 0 || b->f_lo > f_top)
                continue;
            int dup = 0;
            for (size_t q = 0; q < r->n_bands && !dup; q++)
                dup = r->bands[q].f_lo == b->f_lo && r->bands[q].f_hi == b->f_hi;
            if (!dup)
                r->bands[r->n_bands++] = *b;
        }
    }
    return MRS_OK;
}

mrs_status mrs_load_study_run(const mrs_params *p, const mrs_load_study_options *o,
                              const mrs_progress *progress, mrs_load_study_result **out,
                              mrs_error *err)
{
    mrs_error err_local; /* prefixed callee errors return the code read from err */
    err = mrs_error_or(err, &err_local);
    mrs_library_init();
    if (!out || !p)
        return mrs_error_set(err, MRS_EINVAL, "NULL argument");
    *out = NULL;
    mrs_load_study_options def;
    if (!o) {
        mrs_load_study_options_default(&def);
        o = &def;
    }
    mrs_status st = mrs_params_validate(p, err);
    if (st)
        return st;
    st = mrs_load_study_options_validate(o, p, err);
    if (st)
        return st;
    mrs_load_study_result *r = mrs_calloc(1, sizeof *r);
    if (!r)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    r->options = *o;
    r->params_unloaded = *p;
    r->n_masses = o->n_masses;
    r->has_experiment = o->experiment != 0;
    for (size_t i = 0; i < o->n_masses; i++)
        mrs_load_study_loaded_params(p, o->masses[i], o->scale_inertia, &r->params_loaded[i]);

    /* Linear model first: cheap, and it catches bad loaded parameter sets
     * (e.g. a lifted tire at the equilibrium) before a long simulation. */
    st = linear_case(&r->params_unloaded, o, &r->lin_unloaded, err);
    for (size_t i = 0; i < o->n_masses && !st; i++)
        st = linear_case(&r->params_loaded[i], o, &r->lin_loaded[i], err);

    if (!st && r->has_experiment) {
        const size_t nruns = 1 + o->n_masses;
        st = experiment_case(&r->params_unloaded, o, progress, 0, nruns, &r->exp_unloaded, err);
        for (size_t i = 0; i < o->n_masses && !st; i++)
            st = experiment_case(&r->params_loaded[i], o, progress, i + 1, nruns,
                                 &r->exp_loaded[i], err);
        if (!st && mrs_progress_report(progress, 1.0, "load-study"))
            st = mrs_error_set(err, MRS_EINTERRUPTED, "interrupted");
    }
    if (!st)
        st = collect_bands(r, err);
    for (size_t i = 0; i < o->n_masses && !st; i++) {
        st = mrs_load_compare_paths(&r->lin_unloaded, &r->lin_loaded[i], o->band_lo, o->band_hi,
                                    r->bands, r->n_bands, &r->lin_cmp[i], err);
        if (!st && r->has_experiment)
            st = mrs_load_compare_paths(&r->exp_unloaded, &r->exp_loaded[i], o->band_lo,
                                        o->band_hi, r->bands, r->n_bands, &r->exp_cmp[i], err);
        if (st)
            mrs_error_prefix(err, "m_s = %g kg: ", o->masses[i]);
    }
    if (!st && r->has_experiment) {
        coherence_drops(&r->exp_unloaded, &r->lin_unloaded, r);
        for (size_t i = 0; i < o->n_masses; i++)
            coherence_drops(&r->exp_loaded[i], &r->lin_loaded[i], r);
    }
    if (st) {
        mrs_load_study_result_free(r);
        return st;
    }
    *out = r;
    return MRS_OK;
}
