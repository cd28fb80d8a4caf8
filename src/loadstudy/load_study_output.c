/* Files and figures of the load study (SPEC §7, paper Figs. 13–14):
 * summary.json, paths_experiment.csv, paths_linear.csv, figures. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"
#include "mrsusp/load_study.h"
#include "mrsusp/plot.h"


static const char *const SIDE[2] = {"right", "left"};
static const char *const SIDE_CH[2] = {"r", "l"};

static void mass_tag(char *buf, size_t n, double m)
{
    snprintf(buf, n, "m%g", m);
}

static int in_bands(double f, const mrs_load_study_result *r)
{
    for (size_t j = 0; j < r->n_bands; j++)
        if (f >= r->bands[j].f_lo && f <= r->bands[j].f_hi)
            return 1;
    return 0;
}

/* Bin k of case pair (u, l) is analysed (the definition of load_study.h). */
static int analysed(const mrs_load_study_result *r, const mrs_load_paths *u,
                    const mrs_load_paths *l, size_t k)
{
    double f = u->f[k];
    return f >= r->options.band_lo && f <= r->options.band_hi && u->valid[k] && l->valid[k] &&
           !in_bands(f, r);
}

/* ---- summary.json ---------------------------------------------------------- */

/* [x, y] of two booleans under @p name. */
static void bool_pair(mrs_json_builder *b, cJSON *o, const char *name, int x, int y)
{
    cJSON *a = mrs_json_arr(b, o, name);
    mrs_json_bool(b, a, NULL, x);
    mrs_json_bool(b, a, NULL, y);
}

/* The SPEC §7 figures of one comparison into @p o. */
static void add_metrics(mrs_json_builder *b, cJSON *o, const mrs_load_study_result *r,
                        const mrs_load_paths *u, const mrs_load_paths *l,
                        const mrs_load_compare *c, int with_coherence)
{
    cJSON *fr = mrs_json_obj(b, o, "first_resonance_hz");
    mrs_json_nums(b, fr, "unloaded", u->first_resonance_hz, 2);
    mrs_json_nums(b, fr, "loaded", l->first_resonance_hz, 2);
    double shift[2] = {l->first_resonance_hz[0] - u->first_resonance_hz[0],
                       l->first_resonance_hz[1] - u->first_resonance_hz[1]};
    mrs_json_nums(b, o, "first_resonance_shift_hz", shift, 2);
    cJSON *fz = mrs_json_obj(b, o, "first_resonance_zeta");
    mrs_json_nums(b, fz, "unloaded", u->first_resonance_zeta, 2);
    mrs_json_nums(b, fz, "loaded", l->first_resonance_zeta, 2);
    cJSON *fp = mrs_json_obj(b, o, "first_peak_hz");
    mrs_json_nums(b, fp, "unloaded", u->first_peak_hz, 2);
    mrs_json_nums(b, fp, "loaded", l->first_peak_hz, 2);
    mrs_json_nums(b, o, "magnitude_ratio", c->magnitude_ratio, 2);
    cJSON *iqr = mrs_json_arr(b, o, "magnitude_ratio_quartiles");
    for (int s = 0; s < 2; s++) {
        double q[2] = {c->magnitude_ratio_q25[s], c->magnitude_ratio_q75[s]};
        mrs_json_nums(b, iqr, NULL, q, 2);
    }
    mrs_json_num(b, o, "mass_ratio", c->mass_ratio);
    mrs_json_num(b, o, "inverse_mass_ratio", 1.0 / c->mass_ratio);
    mrs_json_nums(b, o, "max_abs_phase_change_deg", c->max_abs_phase_change_deg, 2);
    mrs_json_nums(b, o, "max_abs_phase_change_at_hz", c->max_abs_phase_change_at_hz, 2);
    if (with_coherence)
        mrs_json_nums(b, o, "coherence_at_max_phase_change", c->coherence_at_max, 2);
    mrs_json_nums(b, o, "phase_change_at_loaded_resonance_deg",
                  c->phase_change_at_loaded_resonance_deg, 2);
    mrs_json_nums(b, o, "phase_change_at_loaded_resonance_bin_hz",
                  c->phase_change_at_loaded_resonance_bin_hz, 2);
    int inb[2];
    for (int s = 0; s < 2; s++)
        inb[s] = isfinite(c->loaded_resonance_hz[s]) &&
                 c->loaded_resonance_hz[s] >= r->options.band_lo &&
                 c->loaded_resonance_hz[s] <= r->options.band_hi;
    bool_pair(b, o, "loaded_resonance_in_analysed_band", inb[0], inb[1]);
    mrs_json_bool(b, o, "fxlms_condition_met",
                  c->fxlms_condition_met[0] && c->fxlms_condition_met[1]);
    bool_pair(b, o, "fxlms_condition_met_per_path", c->fxlms_condition_met[0],
              c->fxlms_condition_met[1]);
    mrs_json_num(b, o, "analysed_bins", (double)c->n_analysed);
}

static void drops_into(mrs_json_builder *b, cJSON *arr, const mrs_load_paths *ex, const char *load)
{
    for (size_t j = 0; j < ex->n_drops; j++) {
        const mrs_load_coherence_drop *d = &ex->drops[j];
        cJSON *o = mrs_json_obj(b, arr, NULL);
        mrs_json_str(b, o, "load", load);
        mrs_json_num(b, o, "m_s_kg", ex->m_s);
        mrs_json_num(b, o, "f_lo_hz", d->f_lo);
        mrs_json_num(b, o, "f_hi_hz", d->f_hi);
        mrs_json_num(b, o, "min_coherence", d->min_coherence);
        mrs_json_num(b, o, "at_hz", d->f_min);
        mrs_json_nums(b, o, "nearest_antiresonance_hz", d->antiresonance_hz, 2);
    }
}

static void note(mrs_json_builder *b, cJSON *notes, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void note(mrs_json_builder *b, cJSON *notes, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    mrs_json_str(b, notes, NULL, buf);
}

/* Plain-language remarks where the figures need care (SPEC §7). */
static void add_notes(mrs_json_builder *b, cJSON *notes, const mrs_load_study_result *r)
{
    const mrs_load_study_options *o = &r->options;
    for (size_t i = 0; i < r->n_masses; i++) {
        const mrs_load_compare *cl = &r->lin_cmp[i];
        const mrs_load_compare *ce = r->has_experiment ? &r->exp_cmp[i] : NULL;
        const mrs_load_compare *c = ce ? ce : cl;
        for (int s = 0; s < 2; s++) {
            double f = c->loaded_resonance_hz[s];
            if (isfinite(f) && f < o->band_lo)
                note(b, notes,
                     "%g kg, %s path: the loaded first resonance (%.3g Hz) lies below the "
                     "analysed band (from %g Hz); the phase change there (%.3g deg) is reported "
                     "but is not part of the FxLMS verdict.",
                     r->options.masses[i], SIDE[s], f, o->band_lo,
                     c->phase_change_at_loaded_resonance_deg[s]);
            if (!isfinite(f))
                note(b, notes, "%g kg, %s path: no first resonance with a prominence of %g dB "
                     "was found in [%g, %g] Hz.", r->options.masses[i], SIDE[s],
                     o->resonance_prominence_db, o->resonance_lo, o->band_hi);
        }
        if (!ce)
            continue;
        for (int s = 0; s < 2; s++) {
            double fe = r->exp_loaded[i].first_resonance_hz[s];
            double fl = r->lin_loaded[i].first_resonance_hz[s];
            if (isfinite(fe) && isfinite(fl) && fabs(fe - fl) > 0.3)
                note(b, notes,
                     "%g kg, %s path: the experiment's first resonance (%.3g Hz) is far from "
                     "the linearised model's (%.3g Hz): the low-frequency peak of the "
                     "experiment may be unresolved or below the search band (from %g Hz).",
                     r->options.masses[i], SIDE[s], fe, fl, o->resonance_lo);
        }
        for (int s = 0; s < 2; s++) {
            if (isfinite(ce->coherence_at_max[s]) && ce->coherence_at_max[s] < o->coherence_min)
                note(b, notes,
                     "%g kg, %s path: the largest experiment-based phase change (%.3g deg at "
                     "%.3g Hz) falls where the multiple coherence is only %.3g, so that estimate "
                     "is noisy; the linearised model gives %.3g deg at %.3g Hz.",
                     r->options.masses[i], SIDE[s], ce->max_abs_phase_change_deg[s],
                     ce->max_abs_phase_change_at_hz[s], ce->coherence_at_max[s],
                     cl->max_abs_phase_change_deg[s], cl->max_abs_phase_change_at_hz[s]);
            if (ce->fxlms_condition_met[s] != cl->fxlms_condition_met[s])
                note(b, notes,
                     "%g kg, %s path: the FxLMS verdicts differ (experiment: max %.3g deg, "
                     "linearised model: max %.3g deg).", r->options.masses[i], SIDE[s],
                     ce->max_abs_phase_change_deg[s], cl->max_abs_phase_change_deg[s]);
        }
    }
    if (!r->has_experiment)
        return;
    const mrs_h1_result *h = r->exp_unloaded.ident->h1;
    double df = h->nf > 1 ? h->f[1] - h->f[0] : NAN;
    if (df > 0.1)
        note(b, notes,
             "the experiment's frequency resolution is %.3g Hz (a %.3g s analysis window): the "
             "first resonances near 1-1.5 Hz are poorly resolved; the paper's 48 s window gives "
             "0.061 Hz.", df, r->exp_unloaded.ident->window_length);
    for (size_t c = 0; c <= r->n_masses; c++) {
        const mrs_load_paths *ex = c == 0 ? &r->exp_unloaded : &r->exp_loaded[c - 1];
        for (size_t j = 0; j < ex->n_drops; j++) {
            const mrs_load_coherence_drop *d = &ex->drops[j];
            char near[160] = "";
            if (isfinite(d->antiresonance_hz[0]) || isfinite(d->antiresonance_hz[1]))
                snprintf(near, sizeof near,
                         ", near the anti-resonance of the linearised model at %.3g Hz (right) / "
                         "%.3g Hz (left)", d->antiresonance_hz[0], d->antiresonance_hz[1]);
            note(b, notes,
                 "%g kg: multiple coherence below %g from %.3g to %.3g Hz (lowest %.3g at "
                 "%.3g Hz)%s; the experiment's |H| and phase are less reliable there.",
                 ex->m_s, o->coherence_min, d->f_lo, d->f_hi, d->min_coherence, d->f_min, near);
        }
    }
    /* The pipeline's warnings (also in each ident_<case>/summary.json): the verdicts
     * above rest on its result. */
    for (size_t c = 0; c <= r->n_masses; c++) {
        const mrs_load_paths *ex = c == 0 ? &r->exp_unloaded : &r->exp_loaded[c - 1];
        for (size_t k = 0; ex->ident && k < ex->ident->n_warnings; k++)
            note(b, notes, "%g kg: identification: %s", ex->m_s, ex->ident->warnings[k]);
    }
}

static void case_params(mrs_json_builder *b, cJSON *parent, const char *name,
                        const mrs_load_paths *pa)
{
    cJSON *o = mrs_json_obj(b, parent, name);
    mrs_json_num(b, o, "m_s_kg", pa->m_s);
    mrs_json_num(b, o, "I_sp_kg_m2", pa->I_sp);
    mrs_json_num(b, o, "I_sr_kg_m2", pa->I_sr);
}

/* What was studied: the source, the cases, the band, the definitions. */
static void summary_setup(mrs_json_builder *b, cJSON *root, const mrs_load_study_result *r,
                          const mrs_output_options *oo)
{
    const mrs_load_study_options *o = &r->options;
    mrs_json_str(b, root, "mrsusp_version", mrs_version());
    if (oo->command)
        mrs_json_str(b, root, "command", oo->command);
    mrs_json_str(b, root, "source", r->has_experiment ? "experiment" : "linear_model");
    mrs_json_str(b, root, "source_description",
             r->has_experiment
                 ? "top-level figures: the simulated identification experiment through the "
                   "identification pipeline (as the paper), for the first loaded mass; the "
                   "noise-free linearised model under linear_model; every mass under per_mass"
                 : "top-level figures: the linearised model (no experiment was run), for the "
                   "first loaded mass; every mass under per_mass");
    case_params(b, root, "unloaded", &r->lin_unloaded);
    case_params(b, root, "loaded", &r->lin_loaded[0]);
    mrs_json_nums(b, root, "masses_kg", o->masses, r->n_masses);
    mrs_json_bool(b, root, "inertia_scaled", o->scale_inertia != 0);
    double band[2] = {o->band_lo, o->band_hi};
    mrs_json_nums(b, root, "analysed_band_hz", band, 2);
    cJSON *ex = mrs_json_arr(b, root, "excluded_bands_hz");
    for (size_t j = 0; j < r->n_bands; j++) {
        if (r->bands[j].f_lo > o->band_hi || r->bands[j].f_hi < o->band_lo)
            continue;
        double e[2] = {r->bands[j].f_lo, r->bands[j].f_hi};
        mrs_json_nums(b, ex, NULL, e, 2);
    }
    mrs_json_num(b, root, "harmonic_f0_hz", r->f0);
    double rs[2] = {o->resonance_lo, o->band_hi};
    mrs_json_nums(b, root, "resonance_search_band_hz", rs, 2);
    mrs_json_num(b, root, "resonance_prominence_db", o->resonance_prominence_db);
    mrs_json_str(b, root, "magnitude_ratio_definition",
             "median over the analysed bins of |H_loaded|/|H_unloaded| (quartiles in "
             "magnitude_ratio_quartiles); compare with inverse_mass_ratio = "
             "m_unloaded/m_loaded");
    mrs_json_str(b, root, "phase_change_definition",
             "arg H_loaded - arg H_unloaded, wrapped to (-180, 180] deg; FxLMS condition: "
             "|phase change| < 90 deg at every analysed bin");
}

/* The linearised model's figures for the first loaded mass. */
static void summary_linear(mrs_json_builder *b, cJSON *root, const mrs_load_study_result *r)
{
    const mrs_load_study_options *o = &r->options;
    cJSON *lin = mrs_json_obj(b, root, "linear_model");
    mrs_json_str(b, lin, "description",
             "noise-free paths C (j2 pi f I - A)^-1 B + D of the model linearised at its static "
             "equilibrium; front dampers removed (the inputs are their total forces), rear "
             "dampers at the experiment's rear current");
    mrs_json_str(b, lin, "rear_damper_hysteresis",
             o->linear_hysteresis == MRS_LIN_HYST_PREYIELD ? "preyield" : "off");
    double grid[3] = {o->lin_f_lo, o->lin_f_hi, o->lin_df};
    mrs_json_nums(b, lin, "grid_hz", grid, 3);
    add_metrics(b, lin, r, &r->lin_unloaded, &r->lin_loaded[0], &r->lin_cmp[0], 0);
}

/* The experiment: protocol, pipeline, resolution, coherence drops (also at
 * the top, where SPEC §7 asks for them). */
static void summary_experiment(mrs_json_builder *b, cJSON *root, const mrs_load_study_result *r)
{
    const mrs_load_study_options *o = &r->options;
    const mrs_ident_result *id = r->exp_unloaded.ident;
    const mrs_sim_config *sc = &o->sim;
    cJSON *e = mrs_json_obj(b, root, "experiment");
    mrs_json_str(b, e, "protocol", mrs_protocol_name(sc->protocol));
    mrs_json_num(b, e, "seed", (double)sc->seed);
    mrs_json_num(b, e, "current_mean_a", sc->current_mean);
    mrs_json_num(b, e, "current_std_a", sc->current_std);
    mrs_json_num(b, e, "current_bandwidth_hz", sc->current_bandwidth);
    mrs_json_num(b, e, "fs_hz", sc->fs);
    mrs_json_num(b, e, "t_hold_s", sc->t_hold);
    mrs_json_num(b, e, "window_start_s", id->window_start);
    mrs_json_num(b, e, "window_length_s", id->window_length);
    mrs_json_num(b, e, "analysis_fs_hz", id->fs);
    mrs_json_num(b, e, "nfft", (double)id->nfft);
    mrs_json_num(b, e, "nsegments", (double)id->nsegments);
    mrs_json_num(b, e, "df_hz", id->h1->nf > 1 ? id->h1->f[1] - id->h1->f[0] : NAN);
    mrs_json_num(b, e, "coherence_min", o->coherence_min);
    cJSON *drops = mrs_json_arr(b, e, "coherence_drops");
    drops_into(b, drops, &r->exp_unloaded, "unloaded");
    for (size_t i = 0; i < r->n_masses; i++) {
        char tag[64];
        mass_tag(tag, sizeof tag, o->masses[i]);
        drops_into(b, drops, &r->exp_loaded[i], tag);
    }
    mrs_json_item(b, root, "coherence_drops", drops ? cJSON_Duplicate(drops, 1) : NULL);
}

/* Every loaded mass, both sources. */
static void summary_per_mass(mrs_json_builder *b, cJSON *root, const mrs_load_study_result *r)
{
    const mrs_load_study_options *o = &r->options;
    cJSON *pm = mrs_json_arr(b, root, "per_mass");
    for (size_t i = 0; i < r->n_masses; i++) {
        cJSON *m = mrs_json_obj(b, pm, NULL);
        char tag[64];
        mass_tag(tag, sizeof tag, o->masses[i]);
        mrs_json_num(b, m, "mass_kg", o->masses[i]);
        mrs_json_str(b, m, "tag", tag);
        case_params(b, m, "loaded", &r->lin_loaded[i]);
        if (r->has_experiment)
            add_metrics(b, mrs_json_obj(b, m, "experiment"), r, &r->exp_unloaded,
                        &r->exp_loaded[i], &r->exp_cmp[i], 1);
        add_metrics(b, mrs_json_obj(b, m, "linear_model"), r, &r->lin_unloaded,
                    &r->lin_loaded[i], &r->lin_cmp[i], 0);
    }
}

/* The paper's figures for the same quantities (sec. 4.4, SPEC §9). */
static void summary_paper(mrs_json_builder *b, cJSON *root)
{
    cJSON *pp = mrs_json_obj(b, root, "paper");
    cJSON *pfr = mrs_json_obj(b, pp, "first_resonance_hz");
    double p_u[2] = {1.8, 1.8}, p_l[2] = {1.4, 1.4}, p_d[2] = {63.0, 61.0},
           p_f[2] = {1.2, 1.2}, p_r[2] = {40.0, 40.0};
    mrs_json_nums(b, pfr, "unloaded", p_u, 2);
    mrs_json_nums(b, pfr, "loaded", p_l, 2);
    mrs_json_nums(b, pp, "max_abs_phase_change_deg", p_d, 2);
    mrs_json_nums(b, pp, "max_abs_phase_change_at_hz", p_f, 2);
    mrs_json_nums(b, pp, "phase_change_at_loaded_resonance_deg", p_r, 2);
    mrs_json_bool(b, pp, "fxlms_condition_met", 1);
    mrs_json_str(b, pp, "magnitude", "decreases roughly in proportion to the mass");
}

static mrs_status write_summary(const mrs_load_study_result *r, const char *path,
                                const mrs_output_options *oo, mrs_error *err)
{
    mrs_json_builder b;
    if (mrs_json_builder_init(&b) != MRS_OK)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    cJSON *root = b.root;
    summary_setup(&b, root, r, oo);
    const mrs_load_paths *u = r->has_experiment ? &r->exp_unloaded : &r->lin_unloaded;
    const mrs_load_paths *l0 = r->has_experiment ? &r->exp_loaded[0] : &r->lin_loaded[0];
    const mrs_load_compare *c0 = r->has_experiment ? &r->exp_cmp[0] : &r->lin_cmp[0];
    add_metrics(&b, root, r, u, l0, c0, r->has_experiment);
    summary_linear(&b, root, r);
    if (r->has_experiment)
        summary_experiment(&b, root, r);
    summary_per_mass(&b, root, r);
    add_notes(&b, mrs_json_arr(&b, root, "notes"), r);
    summary_paper(&b, root);
    mrs_status st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

/* ---- CSV ------------------------------------------------------------------- */

static void put_num(FILE *f, double x)
{
    if (isfinite(x))
        fprintf(f, ",%.17g", x);
    else
        fputs(",", f);
}

static mrs_status write_paths_csv(const mrs_load_study_result *r, int experiment,
                                  const char *path, const char *command, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const mrs_load_paths *u = experiment ? &r->exp_unloaded : &r->lin_unloaded;
    const mrs_load_paths *ls = experiment ? r->exp_loaded : r->lin_loaded;
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    fprintf(f, "# mrsusp_version = %s\n", mrs_version());
    if (command)
        fprintf(f, "# command = %s\n", command);
    fprintf(f, "# source = %s\n", experiment ? "experiment (simulation + identification pipeline)"
                                             : "linearised model (noise-free)");
    fprintf(f, "# m_s_unloaded_kg = %.17g\n", u->m_s);
    fprintf(f, "# analysed_band_hz = %.17g, %.17g\n", r->options.band_lo, r->options.band_hi);
    fprintf(f, "# empty cells: not usable (ill-conditioned or removed harmonic band)\n");
    fprintf(f, "f_Hz");
    for (int s = 0; s < 2; s++)
        fprintf(f, ",absH_%s_unloaded,argH_%s_unloaded_deg", SIDE_CH[s], SIDE_CH[s]);
    if (experiment)
        fprintf(f, ",coherence_unloaded");
    for (size_t i = 0; i < r->n_masses; i++) {
        char t[64];
        mass_tag(t, sizeof t, r->options.masses[i]);
        for (int s = 0; s < 2; s++)
            fprintf(f, ",absH_%s_%s,argH_%s_%s_deg", SIDE_CH[s], t, SIDE_CH[s], t);
        if (experiment)
            fprintf(f, ",coherence_%s", t);
        fprintf(f, ",dphase_r_%s_deg,dphase_l_%s_deg,analysed_%s", t, t, t);
    }
    fputc('\n', f);
    for (size_t k = 0; k < u->nf; k++) {
        fprintf(f, "%.17g", u->f[k]);
        for (int s = 0; s < 2; s++) {
            double complex z = u->H[(size_t)s * u->nf + k];
            put_num(f, u->valid[k] ? cabs(z) : NAN);
            put_num(f, u->valid[k] ? carg(z) * MRS_DEG_PER_RAD : NAN);
        }
        if (experiment)
            put_num(f, u->coherence[k]);
        for (size_t i = 0; i < r->n_masses; i++) {
            const mrs_load_paths *l = &ls[i];
            for (int s = 0; s < 2; s++) {
                double complex z = l->H[(size_t)s * l->nf + k];
                put_num(f, l->valid[k] ? cabs(z) : NAN);
                put_num(f, l->valid[k] ? carg(z) * MRS_DEG_PER_RAD : NAN);
            }
            if (experiment)
                put_num(f, l->coherence[k]);
            for (int s = 0; s < 2; s++)
                put_num(f, (u->valid[k] && l->valid[k])
                               ? mrs_load_phase_change_deg(u->H[(size_t)s * u->nf + k],
                                                           l->H[(size_t)s * l->nf + k])
                               : NAN);
            fprintf(f, ",%d", analysed(r, u, l, k));
        }
        fputc('\n', f);
    }
    mrs_status st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

/* ---- figures ----------------------------------------------------------------- */

/* Number of leading bins up to f_max (inclusive of one bin beyond). */
static size_t plot_count(const mrs_load_paths *pa, double f_max)
{
    size_t n = 0;
    while (n < pa->nf && pa->f[n] <= f_max)
        n++;
    return n < pa->nf ? n + 1 : n;
}

enum { Q_MAG, Q_PHASE, Q_DPHASE };

/* Fill y with quantity q of path s of case l (vs unloaded u for Q_DPHASE). */
static void quantity(const mrs_load_paths *u, const mrs_load_paths *l, int s, int q, size_t n,
                     double *y)
{
    for (size_t k = 0; k < n; k++) {
        double complex zl = l->H[(size_t)s * l->nf + k];
        if (!l->valid[k] || (q == Q_DPHASE && !u->valid[k])) {
            y[k] = NAN;
            continue;
        }
        switch (q) {
        case Q_MAG: y[k] = cabs(zl); break;
        case Q_PHASE: y[k] = carg(zl) * MRS_DEG_PER_RAD; break;
        default: y[k] = mrs_load_phase_change_deg(u->H[(size_t)s * u->nf + k], zl); break;
        }
    }
}

static mrs_status add_bands(mrs_plot *pl, size_t panel, const mrs_load_study_result *r,
                            double f_max, mrs_error *err)
{
    mrs_status st = MRS_OK;
    size_t nb = 0;
    for (size_t j = 0; j < r->n_bands && !st; j++) {
        if (r->bands[j].f_lo > f_max)
            continue;
        st = mrs_plot_add_band(pl, panel, r->bands[j].f_lo, r->bands[j].f_hi, err);
        nb++;
    }
    if (!st && nb)
        st = mrs_plot_set_band_label(pl, panel, "removed harmonic bands (excluded)", err);
    return st;
}

/* One series per case and source; q selects the quantity. */
static mrs_status add_case_series(mrs_plot *pl, size_t panel, const mrs_load_study_result *r,
                                  int s, int q, double f_max, double *y, mrs_error *err)
{
    mrs_status st = MRS_OK;
    char label[160];
    for (int src = 0; src < 2 && !st; src++) {
        int exp = src == 0;
        if (exp && !r->has_experiment)
            continue;
        const mrs_load_paths *u = exp ? &r->exp_unloaded : &r->lin_unloaded;
        const mrs_load_paths *ls = exp ? r->exp_loaded : r->lin_loaded;
        size_t n = plot_count(u, f_max);
        unsigned style = exp ? MRS_PLOT_LINES : MRS_PLOT_DASHED;
        const char *name = exp ? "experiment" : "linearised model";
        if (q != Q_DPHASE) {
            quantity(u, u, s, q, n, y);
            snprintf(label, sizeof label, "%s, unloaded (%g kg)", name, u->m_s);
            st = mrs_plot_add_series(pl, panel, u->f, y, n, label, style, err);
        }
        for (size_t i = 0; i < r->n_masses && !st; i++) {
            quantity(u, &ls[i], s, q, n, y);
            if (q == Q_DPHASE)
                snprintf(label, sizeof label, "%s, %g kg vs %g kg", name, ls[i].m_s, u->m_s);
            else
                snprintf(label, sizeof label, "%s, loaded (%g kg)", name, ls[i].m_s);
            st = mrs_plot_add_series(pl, panel, u->f, y, n, label, style, err);
        }
    }
    return st;
}

static mrs_status figure_paths(const mrs_load_study_result *r, const char *dir, int q,
                               const mrs_output_options *o, double *y,
                               mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    static const char *const title[3] = {
        "Load study: |H_r|, |H_l| unloaded vs loaded (paper Fig. 13)",
        "Load study: arg H_r, arg H_l unloaded vs loaded (paper Fig. 14)",
        "Load study: phase change arg H_loaded - arg H_unloaded (FxLMS limit +-90 deg)"};
    static const char *const base[3] = {"magnitude", "phase", "phase_change"};
    static const char *const ylab[3] = {"|H| [m s^-2 N^-1]", "arg H [deg]",
                                        "phase change [deg]"};
    mrs_plot *pl = mrs_plot_create(title[q], err);
    if (!pl)
        return err->code;
    mrs_status st = MRS_OK;
    double f_max = o->f_max_plot;
    for (int s = 0; s < 2 && !st; s++) {
        size_t panel = 0;
        char yl[96];
        snprintf(yl, sizeof yl, "%s path: %s", SIDE[s], ylab[q]);
        st = mrs_plot_add_panel(pl, &panel, err);
        if (!st) st = mrs_plot_set_labels(pl, panel, "frequency [Hz]", yl, err);
        if (!st && q == Q_MAG) st = mrs_plot_set_log(pl, panel, false, true, err);
        if (!st) st = mrs_plot_set_xrange(pl, panel, 0.0, f_max, err);
        if (!st && q != Q_MAG) st = mrs_plot_set_yrange(pl, panel, -180.0, 180.0, err);
        if (!st) st = add_bands(pl, panel, r, f_max, err);
        if (!st && q == Q_DPHASE) st = mrs_plot_add_hline(pl, panel, 90.0, err);
        if (!st && q == Q_DPHASE) st = mrs_plot_add_hline(pl, panel, -90.0, err);
        if (!st && q == Q_DPHASE && r->options.band_lo > 0.0)
            st = mrs_plot_add_vline(pl, panel, r->options.band_lo, err);
        if (!st) st = add_case_series(pl, panel, r, s, q, f_max, y, err);
    }
    if (!st) mrs_plot_set_shared_x(pl, true);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, base[q], err);
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status figure_coherence(const mrs_load_study_result *r, const char *dir,
                                   const mrs_output_options *o, double *y,
                                   mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_plot *pl = mrs_plot_create("Load study: multiple coherence of the experiment", err);
    if (!pl)
        return err->code;
    size_t panel = 0;
    char label[96];
    mrs_status st = mrs_plot_add_panel(pl, &panel, err);
    if (!st) st = mrs_plot_set_labels(pl, panel, "frequency [Hz]", "coherence gamma^2 [-]", err);
    if (!st) st = mrs_plot_set_xrange(pl, panel, 0.0, o->f_max_plot, err);
    if (!st) st = mrs_plot_set_yrange(pl, panel, 0.0, 1.05, err);
    if (!st) st = add_bands(pl, panel, r, o->f_max_plot, err);
    if (!st) st = mrs_plot_add_hline(pl, panel, r->options.coherence_min, err);
    for (size_t c = 0; c <= r->n_masses && !st; c++) {
        const mrs_load_paths *pa = c == 0 ? &r->exp_unloaded : &r->exp_loaded[c - 1];
        size_t n = plot_count(pa, o->f_max_plot);
        for (size_t k = 0; k < n; k++)
            y[k] = pa->valid[k] ? pa->coherence[k] : NAN;
        snprintf(label, sizeof label, "%s (%g kg)", c == 0 ? "unloaded" : "loaded", pa->m_s);
        st = mrs_plot_add_series(pl, panel, pa->f, y, n, label, MRS_PLOT_LINES, err);
    }
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "coherence", err);
    mrs_plot_destroy(pl);
    return st;
}

/* ---- everything ---------------------------------------------------------------- */

static mrs_status write_ident_dir(const mrs_load_study_result *r, const mrs_load_paths *pa,
                                  const char *dir, const char *name,
                                  const mrs_output_options *o, mrs_error *err)
{
    char sub[4096], leaf[128];
    snprintf(leaf, sizeof leaf, "ident_%s", name);
    mrs_status st = mrs_path_join(sub, sizeof sub, dir, leaf, err);
    if (!st)
        st = mrs_make_dir(sub, err);
    if (st)
        return st;
    mrs_output_options io;
    mrs_output_options_default(&io);
    io.figures = 0;
    io.command = o->command;
    return mrs_ident_write_outputs(pa->ident, &r->options.ident, NULL, sub, &io, err);
}

mrs_status mrs_load_study_write(const mrs_load_study_result *r, const char *dir,
                                const mrs_output_options *o, mrs_error *err)
{
    if (!r || !dir)
        return mrs_error_set(err, MRS_EINVAL, "load study files: NULL argument");
    mrs_output_options def;
    if (o)
        def = *o;
    else
        mrs_output_options_default(&def);
    if (def.f_max_plot == 0.0)
        def.f_max_plot = 25.0; /* the load study's own default (io.h) */
    o = &def;
    if (!(o->f_max_plot > 0.0) || !isfinite(o->f_max_plot))
        return mrs_error_set(err, MRS_EINVAL, "load study files: f_max_plot = %g must be > 0",
                             o->f_max_plot);
    char path[4096];
    int len = snprintf(path, sizeof path, "%s/summary.json", dir);
    if (len < 0 || (size_t)len >= sizeof path)
        return mrs_error_set(err, MRS_EINVAL, "output folder name too long: %s", dir);
    mrs_status st = write_summary(r, path, o, err);
    if (!st) {
        snprintf(path, sizeof path, "%s/paths_linear.csv", dir);
        st = write_paths_csv(r, 0, path, o->command, err);
    }
    if (!st && r->has_experiment) {
        snprintf(path, sizeof path, "%s/paths_experiment.csv", dir);
        st = write_paths_csv(r, 1, path, o->command, err);
    }
    if (!st && r->has_experiment && o->details) {
        st = write_ident_dir(r, &r->exp_unloaded, dir, "unloaded", o, err);
        for (size_t i = 0; i < r->n_masses && !st; i++) {
            char tag[64];
            mass_tag(tag, sizeof tag, r->options.masses[i]);
            st = write_ident_dir(r, &r->exp_loaded[i], dir, tag, o, err);
        }
    }
    if (!st && o->figures) {
        size_t nmax = r->lin_unloaded.nf;
        if (r->has_experiment && r->exp_unloaded.nf > nmax)
            nmax = r->exp_unloaded.nf;
        double *y = mrs_malloc((nmax ? nmax : 1) * sizeof *y);
        if (!y)
            return mrs_error_set(err, MRS_ENOMEM, "load study files: out of memory");
        for (int q = Q_MAG; q <= Q_DPHASE && !st; q++)
            st = figure_paths(r, dir, q, o, y, err);
        if (!st && r->has_experiment)
            st = figure_coherence(r, dir, o, y, err);
        mrs_free(y);
    }
    return st;
}
