/* The files and figures of `mrsusp damper loops|modulation|benchmark|fit`
 * (damper.h): CSV data, summary.json and the figures, into an existing
 * folder. reproduce draws the paper's Figs. 4 and 8 with the same figure
 * functions (mrs_damper_plot_loops, mrs_damper_plot_modulation). */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"
#include "mrsusp/recording.h"

#define PATH_CAP 4096

static void out_options(const mrs_output_options *opt, mrs_output_options *o)
{
    if (opt)
        *o = *opt;
    else
        mrs_output_options_default(o);
}

static mrs_plot *new_plot(const char *title, const mrs_output_options *o, mrs_error *err)
{
    mrs_plot *pl = mrs_plot_create(title, err);
    if (pl)
        mrs_plot_set_render(pl, o->render != 0);
    return pl;
}

/* Write the figure when everything before went well; always free it. */
static mrs_status finish_plot(mrs_plot *pl, mrs_status st, const char *dir, const char *name,
                              mrs_error *err)
{
    if (st == MRS_OK)
        st = mrs_plot_write(pl, dir, name, err);
    mrs_plot_destroy(pl);
    return st;
}

/* DIR/summary.json from the builder (a failure while building comes out here). */
static mrs_status write_summary(mrs_json_builder *j, const char *dir, mrs_error *err)
{
    char path[PATH_CAP];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
    if (st == MRS_OK)
        st = mrs_json_builder_write(j, path, err);
    return st;
}

/* DIR/name from a recording of channels (CSV, atomically). */
static mrs_status write_csv(const mrs_recording *rec, const char *dir, const char *name,
                            mrs_error *err)
{
    char path[PATH_CAP];
    mrs_status st = mrs_path_join(path, sizeof path, dir, name, err);
    if (st == MRS_OK)
        st = mrs_csv_write(rec, path, NULL, err);
    return st;
}

/* ==== loops (Fig. 4) ===================================================== */

/* The loops from the first that share its frequency and amplitude. */
static size_t first_run(const mrs_damper_loop *loops, size_t n)
{
    size_t na = 1;
    while (na < n && loops[na].sine.frequency_hz == loops[0].sine.frequency_hz &&
           loops[na].sine.amplitude_m == loops[0].sine.amplitude_m)
        na++;
    return na;
}

static int same_current(const mrs_damper_loop *loops, size_t a, size_t b)
{
    for (size_t k = a + 1; k < b; k++)
        if (loops[k].sine.current_a != loops[a].sine.current_a)
            return 0;
    return 1;
}

static mrs_status check_loops(const mrs_damper_loop *loops, size_t n, mrs_error *err)
{
    if (!loops || n == 0)
        return mrs_error_set(err, MRS_EINVAL, "no loops to write");
    for (size_t k = 0; k < n; k++)
        if (loops[k].n == 0 || !loops[k].x || !loops[k].v || !loops[k].F || !loops[k].p)
            return mrs_error_set(err, MRS_EINVAL, "loop %zu has no samples", k + 1);
    return MRS_OK;
}

/* One panel: the loops [a, b), each closed (its first point repeated). */
static mrs_status loops_panel(mrs_plot *pl, const mrs_damper_loop *loops, size_t a, size_t b,
                              mrs_damper_loop_axis axis, const char *tag, int panel_a,
                              mrs_error *err)
{
    size_t pan;
    mrs_status st = mrs_plot_add_panel(pl, &pan, err);
    const mrs_damper_sine_case *s0 = &loops[a].sine;
    const int one_current = same_current(loops, a, b);
    char ylab[128];
    if (panel_a)
        snprintf(ylab, sizeof ylab, "%s%g Hz, %g mm: F_mr [N]", tag, s0->frequency_hz,
                 s0->amplitude_m * 1e3);
    else if (one_current)
        snprintf(ylab, sizeof ylab, "%s%g A: F_mr [N]", tag, s0->current_a);
    else
        snprintf(ylab, sizeof ylab, "%sF_mr [N]", tag);
    if (st == MRS_OK)
        st = mrs_plot_set_labels(pl, pan,
                                 axis == MRS_DAMPER_LOOP_VELOCITY ? "velocity [m/s]"
                                                                  : "displacement [m]",
                                 ylab, err);
    for (size_t k = a; k < b && st == MRS_OK; k++) {
        const mrs_damper_loop *l = &loops[k];
        const mrs_damper_sine_case *s = &l->sine;
        char lab[96];
        if (panel_a)
            snprintf(lab, sizeof lab, "%g A", s->current_a);
        else if (one_current)
            snprintf(lab, sizeof lab, "%g Hz, %g mm", s->frequency_hz, s->amplitude_m * 1e3);
        else
            snprintf(lab, sizeof lab, "%g Hz, %g mm, %g A", s->frequency_hz,
                     s->amplitude_m * 1e3, s->current_a);
        double *xx = mrs_malloc((l->n + 1) * sizeof(double));
        double *yy = mrs_malloc((l->n + 1) * sizeof(double));
        if (!xx || !yy) {
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory (loop figure)");
        } else {
            const double *xs = axis == MRS_DAMPER_LOOP_VELOCITY ? l->v : l->x;
            for (size_t i = 0; i <= l->n; i++) {
                xx[i] = xs[i % l->n];
                yy[i] = l->F[i % l->n];
            }
            st = mrs_plot_add_series(pl, pan, xx, yy, l->n + 1, lab, MRS_PLOT_LINES, err);
        }
        mrs_free(xx);
        mrs_free(yy);
    }
    return st;
}

mrs_status mrs_damper_plot_loops(const mrs_damper_loop *loops, size_t n,
                                 mrs_damper_loop_axis axis, const char *dir,
                                 const char *basename, const mrs_output_options *opt,
                                 mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = check_loops(loops, n, err);
    if (st != MRS_OK)
        return st;
    if (!dir || !basename)
        return mrs_error_set(err, MRS_EINVAL, "loop figure: NULL folder or file name");
    mrs_output_options o;
    out_options(opt, &o);
    mrs_plot *pl = new_plot(axis == MRS_DAMPER_LOOP_VELOCITY
                                ? "Bouc-Wen damper: force-velocity loops"
                                : "Bouc-Wen damper: force-displacement loops",
                            &o, err);
    if (!pl)
        return err->code;
    /* Panel a: the first run of one frequency and amplitude (Fig. 4a, the
     * currents); panel b: the others (Fig. 4b). */
    const size_t na = first_run(loops, n);
    const int two = na < n;
    st = two ? mrs_plot_set_size(pl, 1000, 800, err) : MRS_OK;
    if (st == MRS_OK)
        st = loops_panel(pl, loops, 0, na, axis, two ? "(a) " : "", 1, err);
    if (st == MRS_OK && two)
        st = loops_panel(pl, loops, na, n, axis, "(b) ", 0, err);
    return finish_plot(pl, st, dir, basename, err);
}

/* loops.csv: phase, then x_k, v_k, F_k, p_k per loop. */
static mrs_status loops_csv(const mrs_damper_loop *loops, size_t n, const char *dir,
                            mrs_error *err)
{
    const size_t ns = loops[0].n;
    mrs_recording *rec = mrs_recording_create((double)ns, ns, err);
    if (!rec)
        return err->code;
    double *ph = NULL;
    mrs_status st = mrs_recording_add_channel(rec, "phase", "1", NULL, &ph, err);
    for (size_t j = 0; st == MRS_OK && j < ns; j++)
        ph[j] = (double)j / (double)ns;
    static const char *const what[4] = {"x", "v", "F", "p"}, *const unit[4] = {"m", "m/s", "N",
                                                                                "1"};
    for (size_t k = 0; k < n && st == MRS_OK; k++) {
        const double *data[4] = {loops[k].x, loops[k].v, loops[k].F, loops[k].p};
        for (int q = 0; q < 4 && st == MRS_OK; q++) {
            char nm[32];
            snprintf(nm, sizeof nm, "%s_%zu", what[q], k + 1);
            st = mrs_recording_add_channel(rec, nm, unit[q], data[q], NULL, err);
        }
    }
    if (st == MRS_OK)
        st = write_csv(rec, dir, "loops.csv", err);
    mrs_recording_destroy(rec);
    return st;
}

static mrs_status loops_summary(const mrs_damper_loop *loops, size_t n, const char *dir,
                                mrs_error *err)
{
    mrs_json_builder j;
    mrs_status st = mrs_json_builder_init(&j);
    if (st != MRS_OK)
        return mrs_error_set(err, st, "out of memory (summary.json)");
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper loops");
    mrs_json_str(&j, root, "loop_width_definition",
                 "velocity difference [m/s] between the two branches of the force-velocity loop "
                 "where the force crosses zero");
    mrs_json_str(&j, root, "force_gap_definition",
                 "force difference [N] between the two branches at zero velocity");
    cJSON *arr = mrs_json_arr(&j, root, "cases");
    for (size_t k = 0; k < n; k++) {
        const mrs_damper_loop *l = &loops[k];
        cJSON *o = mrs_json_obj(&j, arr, NULL);
        mrs_json_num(&j, o, "frequency_hz", l->sine.frequency_hz);
        mrs_json_num(&j, o, "amplitude_m", l->sine.amplitude_m);
        mrs_json_num(&j, o, "current_a", l->sine.current_a);
        mrs_json_num(&j, o, "peak_force_n", l->peak_force_n);
        mrs_json_num(&j, o, "loop_width_mps", l->width_velocity);
        mrs_json_num(&j, o, "force_gap_n", l->force_gap_n);
        mrs_json_num(&j, o, "energy_per_cycle_j", l->energy_j);
        mrs_json_num(&j, o, "peak_velocity_mps",
                     l->sine.amplitude_m * 2 * MRS_PI * l->sine.frequency_hz);
        mrs_json_num(&j, o, "p_max", l->p_max);
        mrs_json_num(&j, o, "periods_to_steady_state", l->periods);
    }
    st = write_summary(&j, dir, err);
    mrs_json_builder_free(&j);
    return st;
}

mrs_status mrs_damper_write_loops(const mrs_damper_loop *loops, size_t n, const char *dir,
                                  const mrs_output_options *opt, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = check_loops(loops, n, err);
    if (st != MRS_OK)
        return st;
    if (!dir)
        return mrs_error_set(err, MRS_EINVAL, "loops: NULL output folder");
    for (size_t k = 1; k < n; k++)
        if (loops[k].n != loops[0].n)
            return mrs_error_set(err, MRS_EINVAL,
                                 "loop %zu has %zu samples, loop 1 %zu: loops.csv needs the "
                                 "same number",
                                 k + 1, loops[k].n, loops[0].n);
    mrs_output_options o;
    out_options(opt, &o);
    st = loops_csv(loops, n, dir, err);
    if (st == MRS_OK)
        st = loops_summary(loops, n, dir, err);
    if (st == MRS_OK && o.figures)
        st = mrs_damper_plot_loops(loops, n, MRS_DAMPER_LOOP_VELOCITY, dir, "loops_fv", &o, err);
    if (st == MRS_OK && o.figures)
        st = mrs_damper_plot_loops(loops, n, MRS_DAMPER_LOOP_DISPLACEMENT, dir, "loops_fx", &o,
                                   err);
    return st;
}

/* ==== modulation (Fig. 8) ================================================ */

static mrs_status check_mod(const mrs_damper_mod_result *r, mrs_error *err)
{
    if (!r || r->ncases == 0 || !r->cases || r->nfreq == 0 || !r->freq)
        return mrs_error_set(err, MRS_EINVAL, "empty modulation result");
    for (size_t k = 0; k < r->ncases; k++)
        if (!r->cases[k].psd_current || !r->cases[k].psd_force)
            return mrs_error_set(err, MRS_EINVAL, "modulation case %zu has no spectra", k);
    return MRS_OK;
}

/* One panel of PSDs of every case (q 0: current, 1: force). */
static mrs_status mod_panel(mrs_plot *pl, const mrs_damper_mod_result *r, int q, mrs_error *err)
{
    size_t pan;
    mrs_status st = mrs_plot_add_panel(pl, &pan, err);
    if (st == MRS_OK)
        st = mrs_plot_set_log(pl, pan, false, true, err);
    if (st == MRS_OK)
        st = mrs_plot_set_labels(pl, pan, "frequency [Hz]",
                                 q == 0 ? "(a) PSD of current [A^2/Hz]"
                                        : "(b) PSD of force [N^2/Hz]",
                                 err);
    /* Keep the axis to 8 (current) or 10 (force) decades below the largest
     * value: the constant case's spectra are ~0 (rounding) away from its
     * lines, and its current's everywhere. */
    double mx = 0.0;
    for (size_t k = 0; k < r->ncases; k++)
        for (size_t i = 0; i < r->nfreq; i++)
            mx = fmax(mx, q == 0 ? r->cases[k].psd_current[i] : r->cases[k].psd_force[i]);
    if (st == MRS_OK && mx > 0.0)
        st = mrs_plot_set_yrange(pl, pan, mx * (q == 0 ? 1e-8 : 1e-10), NAN, err);
    for (size_t k = 0; k < r->ncases && st == MRS_OK; k++) {
        const mrs_damper_mod_case *c = &r->cases[k];
        char lab[64];
        if (k == 0)
            snprintf(lab, sizeof lab, "constant %g A", r->options.current_mean_a);
        else
            snprintf(lab, sizeof lab, "bandwidth %g Hz", c->bandwidth_hz);
        st = mrs_plot_add_series(pl, pan, r->freq, q == 0 ? c->psd_current : c->psd_force,
                                 r->nfreq, lab, MRS_PLOT_LINES, err);
    }
    return st;
}

mrs_status mrs_damper_plot_modulation(const mrs_damper_mod_result *r, const char *dir,
                                      const char *basename, const mrs_output_options *opt,
                                      mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = check_mod(r, err);
    if (st != MRS_OK)
        return st;
    if (!dir || !basename)
        return mrs_error_set(err, MRS_EINVAL, "modulation figure: NULL folder or file name");
    mrs_output_options o;
    out_options(opt, &o);
    const mrs_damper_mod_options *mo = &r->options;
    char title[160];
    snprintf(title, sizeof title,
             "Modulation effect: piston %g Hz / %g mm, random current %g/%g A",
             mo->piston_frequency_hz, mo->piston_amplitude_m * 1e3, mo->current_mean_a,
             mo->current_std_a);
    mrs_plot *pl = new_plot(title, &o, err);
    if (!pl)
        return err->code;
    st = mrs_plot_set_size(pl, 1000, 800, err);
    for (int q = 0; q < 2 && st == MRS_OK; q++)
        st = mod_panel(pl, r, q, err);
    return finish_plot(pl, st, dir, basename, err);
}

/* psd.csv: f_Hz, the current PSDs, then the force PSDs. */
static mrs_status mod_csv(const mrs_damper_mod_result *r, const char *dir, mrs_error *err)
{
    mrs_recording *rec = mrs_recording_create(1.0, r->nfreq, err);
    if (!rec)
        return err->code;
    mrs_status st = mrs_recording_add_channel(rec, "f_Hz", "Hz", r->freq, NULL, err);
    for (int q = 0; q < 2 && st == MRS_OK; q++)
        for (size_t k = 0; k < r->ncases && st == MRS_OK; k++) {
            const mrs_damper_mod_case *c = &r->cases[k];
            char nm[64];
            if (k == 0)
                snprintf(nm, sizeof nm, "S_%s_const", q == 0 ? "i" : "F");
            else
                snprintf(nm, sizeof nm, "S_%s_%gHz", q == 0 ? "i" : "F", c->bandwidth_hz);
            st = mrs_recording_add_channel(rec, nm, q == 0 ? "A^2/Hz" : "N^2/Hz",
                                           q == 0 ? c->psd_current : c->psd_force, NULL, err);
        }
    if (st == MRS_OK)
        st = write_csv(rec, dir, "psd.csv", err);
    mrs_recording_destroy(rec);
    return st;
}

static void mod_options_json(mrs_json_builder *j, cJSON *root, const mrs_damper_mod_options *o)
{
    cJSON *oo = mrs_json_obj(j, root, "options");
    mrs_json_num(j, oo, "piston_frequency_hz", o->piston_frequency_hz);
    mrs_json_num(j, oo, "piston_amplitude_m", o->piston_amplitude_m);
    mrs_json_num(j, oo, "current_mean_a", o->current_mean_a);
    mrs_json_num(j, oo, "current_std_a", o->current_std_a);
    mrs_json_num(j, oo, "fs_hz", o->fs);
    mrs_json_num(j, oo, "duration_s", o->duration_s);
    mrs_json_num(j, oo, "welch_segment_s", o->welch_segment_s);
    mrs_json_str(j, oo, "welch_window", "hann, 50 % overlap, mean removed per segment, density");
    mrs_json_num(j, oo, "f_max_hz", o->f_max_hz);
    mrs_json_num(j, oo, "excess_db", o->excess_db);
    mrs_json_num(j, oo, "sideband_drop_db", o->sideband_drop_db);
    mrs_json_num(j, oo, "seed", (double)o->seed);
    mrs_json_str(j, oo, "random_current",
                 "simulator band-limited current (mean and std exact after clamping); bandwidth "
                 "k uses stream k-1 of the seed");
}

static mrs_status mod_summary(const mrs_damper_mod_result *r, const char *dir, mrs_error *err)
{
    mrs_json_builder j;
    mrs_status st = mrs_json_builder_init(&j);
    if (st != MRS_OK)
        return mrs_error_set(err, st, "out of memory (summary.json)");
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper modulation");
    mod_options_json(&j, root, &r->options);
    mrs_json_str(&j, root, "sideband_definition",
                 "contiguous bins outward from f0 +/- 1 Hz where the random-current force PSD "
                 "exceeds the constant-current one by excess_db and the excess is within "
                 "sideband_drop_db of its peak in [f0 - B, f0 + B]");
    cJSON *arr = mrs_json_arr(&j, root, "cases");
    for (size_t k = 0; k < r->ncases; k++) {
        const mrs_damper_mod_case *m = &r->cases[k];
        cJSON *o = mrs_json_obj(&j, arr, NULL);
        mrs_json_str(&j, o, "current", k == 0 ? "constant" : "random");
        mrs_json_num(&j, o, "bandwidth_hz", k == 0 ? NAN : m->bandwidth_hz);
        mrs_json_num(&j, o, "current_mean_a", m->current_mean);
        mrs_json_num(&j, o, "current_std_a", m->current_std);
        mrs_json_num(&j, o, "clamped_samples", (double)m->clamped);
        mrs_json_num(&j, o, "force_rms_n", m->force_rms);
        mrs_json_num(&j, o, "sideband_lo_hz", m->sideband_lo_hz);
        mrs_json_num(&j, o, "sideband_hi_hz", m->sideband_hi_hz);
        cJSON *ha = mrs_json_arr(&j, o, "harmonics");
        for (int h = 0; h < 5; h++) {
            cJSON *ho = mrs_json_obj(&j, ha, NULL);
            mrs_json_num(&j, ho, "frequency_hz", m->harmonic_hz[h]);
            mrs_json_num(&j, ho, "force_psd_n2_per_hz", m->harmonic_psd[h]);
            mrs_json_num(&j, ho, "force_psd_db", 10.0 * log10(m->harmonic_psd[h]));
            mrs_json_str(&j, ho, "order", (h % 2 == 0) ? "odd" : "even");
        }
    }
    st = write_summary(&j, dir, err);
    mrs_json_builder_free(&j);
    return st;
}

mrs_status mrs_damper_write_modulation(const mrs_damper_mod_result *r, const char *dir,
                                       const mrs_output_options *opt, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = check_mod(r, err);
    if (st != MRS_OK)
        return st;
    if (!dir)
        return mrs_error_set(err, MRS_EINVAL, "modulation: NULL output folder");
    mrs_output_options o;
    out_options(opt, &o);
    st = mod_csv(r, dir, err);
    if (st == MRS_OK)
        st = mod_summary(r, dir, err);
    if (st == MRS_OK && o.figures)
        st = mrs_damper_plot_modulation(r, dir, "modulation", &o, err);
    return st;
}

/* ==== benchmark ============================================================ */

static mrs_status bench_csv(const mrs_bw_benchmark_result *b, const char *dir, const char *name,
                            mrs_error *err)
{
    mrs_recording *rec = mrs_recording_create(b->fs, b->n, err);
    if (!rec)
        return err->code;
    double *e = NULL;
    mrs_status st;
    if ((st = mrs_recording_add_channel(rec, "u", "N", b->u, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "y_ref", "m", b->y_ref, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "y_sim", "m", b->y, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "error", "m", NULL, &e, err)) == MRS_OK) {
        for (size_t k = 0; k < b->n; k++)
            e[k] = b->y[k] - b->y_ref[k];
        st = write_csv(rec, dir, name, err);
    }
    mrs_recording_destroy(rec);
    return st;
}

static mrs_status bench_summary(const mrs_bw_benchmark_result *ms,
                                const mrs_bw_benchmark_result *sw, const char *dir,
                                mrs_error *err)
{
    mrs_json_builder j;
    mrs_status st = mrs_json_builder_init(&j);
    if (st != MRS_OK)
        return mrs_error_set(err, st, "out of memory (summary.json)");
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper benchmark");
    mrs_json_str(&j, root, "interpolation",
                 ms->interp == MRS_INTERP_LINEAR ? "linear" : "bandlimited");
    mrs_json_str(&j, root, "integrator", "RK4, step 1/7500 s (stages on the x20 fine input grid)");
    mrs_json_num(&j, root, "multisine_error_db", ms->err_db);
    mrs_json_num(&j, root, "multisine_error_rms_m", ms->err_rms);
    mrs_json_num(&j, root, "multisine_output_rms_m", ms->out_rms);
    mrs_json_num(&j, root, "multisine_samples", (double)ms->n);
    mrs_json_num(&j, root, "multisine_periods_run", ms->periods);
    mrs_json_num(&j, root, "sweep_error_db", sw->err_db);
    mrs_json_num(&j, root, "sweep_error_rms_m", sw->err_rms);
    mrs_json_num(&j, root, "sweep_output_rms_m", sw->out_rms);
    mrs_json_num(&j, root, "sweep_samples", (double)sw->n);
    mrs_json_num(&j, root, "multisine_target_db", -60.0);
    mrs_json_num(&j, root, "sweep_target_db", -45.0);
    mrs_json_bool(&j, root, "targets_met", ms->err_db < -60.0 && sw->err_db < -45.0);
    st = write_summary(&j, dir, err);
    mrs_json_builder_free(&j);
    return st;
}

/* One panel: the official output and the simulation error of record @p b. */
static mrs_status bench_panel(mrs_plot *pl, const mrs_bw_benchmark_result *b, const char *ylab,
                              mrs_error *err)
{
    const size_t dec = b->n > 20000 ? 10 : 1; /* figure only: every 10th sample */
    const size_t m = (b->n + dec - 1) / dec;
    double *t = mrs_malloc(m * sizeof(double)), *y0 = mrs_malloc(m * sizeof(double));
    double *e = mrs_malloc(m * sizeof(double));
    mrs_status st = (t && y0 && e) ? MRS_OK
                                   : mrs_error_set(err, MRS_ENOMEM, "out of memory (benchmark "
                                                                    "figure)");
    for (size_t k = 0; k < m && st == MRS_OK; k++) {
        t[k] = (double)(k * dec) / b->fs;
        y0[k] = b->y_ref[k * dec];
        e[k] = b->y[k * dec] - b->y_ref[k * dec];
    }
    size_t pan;
    char lab[64];
    snprintf(lab, sizeof lab, "error (%.1f dB)", b->err_db);
    if (st == MRS_OK && (st = mrs_plot_add_panel(pl, &pan, err)) == MRS_OK &&
        (st = mrs_plot_set_labels(pl, pan, "time [s]", ylab, err)) == MRS_OK &&
        (st = mrs_plot_add_series(pl, pan, t, y0, m, "official output", MRS_PLOT_LINES, err)) ==
            MRS_OK)
        st = mrs_plot_add_series(pl, pan, t, e, m, lab, MRS_PLOT_LINES, err);
    mrs_free(t);
    mrs_free(y0);
    mrs_free(e);
    return st;
}

static mrs_status check_bench(const mrs_bw_benchmark_result *b, const char *what,
                              mrs_error *err)
{
    if (!b || b->n == 0 || !b->u || !b->y || !b->y_ref || !(b->fs > 0.0))
        return mrs_error_set(err, MRS_EINVAL, "empty %s benchmark result", what);
    return MRS_OK;
}

mrs_status mrs_damper_write_benchmark(const mrs_bw_benchmark_result *multisine,
                                      const mrs_bw_benchmark_result *sweep, const char *dir,
                                      const mrs_output_options *opt, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = check_bench(multisine, "multisine", err);
    if (st == MRS_OK)
        st = check_bench(sweep, "sweep", err);
    if (st != MRS_OK)
        return st;
    if (!dir)
        return mrs_error_set(err, MRS_EINVAL, "benchmark: NULL output folder");
    mrs_output_options o;
    out_options(opt, &o);
    st = bench_csv(multisine, dir, "multisine.csv", err);
    if (st == MRS_OK)
        st = bench_csv(sweep, dir, "sweep.csv", err);
    if (st == MRS_OK)
        st = bench_summary(multisine, sweep, dir, err);
    if (st != MRS_OK || !o.figures)
        return st;
    mrs_plot *pl = new_plot("Bouc-Wen benchmark: official output and simulation error", &o, err);
    if (!pl)
        return err->code;
    st = bench_panel(pl, multisine, "multisine y [m]", err);
    if (st == MRS_OK)
        st = bench_panel(pl, sweep, "sweep y [m]", err);
    return finish_plot(pl, st, dir, "benchmark", err);
}

/* ==== fit ================================================================== */

/* The predictions of both models for every record (whole), in one block. */
typedef struct fit_pred {
    double *block;
    double **bw, **vc; /* per record: Bouc-Wen, viscous + Coulomb force */
} fit_pred;

static void fit_pred_free(fit_pred *p)
{
    mrs_free(p->block);
    mrs_free(p->bw);
    mrs_free(p->vc);
    memset(p, 0, sizeof *p);
}

static mrs_status fit_predict_all(const mrs_damper_fit_report *rep, fit_pred *p, mrs_error *err)
{
    memset(p, 0, sizeof *p);
    size_t total = 0;
    for (size_t i = 0; i < rep->nrecords; i++)
        total += rep->records[i].d.n;
    p->block = mrs_malloc((total > 0 ? 2 * total : 1) * sizeof(double));
    p->bw = mrs_calloc(rep->nrecords, sizeof(double *));
    p->vc = mrs_calloc(rep->nrecords, sizeof(double *));
    if (!p->block || !p->bw || !p->vc)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (fit predictions of %zu samples)",
                             total);
    double *q = p->block;
    mrs_status st = MRS_OK;
    for (size_t i = 0; i < rep->nrecords && st == MRS_OK; i++) {
        const mrs_damper_test t = mrs_damper_record_whole(&rep->records[i]);
        p->bw[i] = q;
        p->vc[i] = q + t.n;
        q += 2 * t.n;
        st = mrs_damper_fit_predict(rep->fit, &t, p->bw[i], err);
        if (st == MRS_OK)
            st = mrs_damper_viscous_coulomb_predict(rep->vc, &t, p->vc[i], err);
        if (st != MRS_OK)
            mrs_error_prefix(err, "%s: ", rep->records[i].name);
    }
    return st;
}

/* DIR/fit_K.csv of record i. */
static mrs_status fit_record_csv(const mrs_damper_record *r, const double *Fb, const double *Fv,
                                 const char *dir, size_t i, mrs_error *err)
{
    const size_t n = r->d.n;
    mrs_recording *rec = mrs_recording_create(r->d.fs, n, err);
    if (!rec)
        return err->code;
    double *tt = NULL, *part = NULL;
    mrs_status st;
    if ((st = mrs_recording_add_channel(rec, "t", "s", NULL, &tt, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "v", "m/s", r->d.v, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "u", "model input", r->d.u, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "F_measured", "N", r->d.F, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "F_bouc_wen", "N", Fb, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "F_viscous_coulomb", "N", Fv, NULL, err)) ==
            MRS_OK &&
        (st = mrs_recording_add_channel(rec, "heldout", "1", NULL, &part, err)) == MRS_OK) {
        for (size_t k = 0; k < n; k++) {
            tt[k] = (double)k / r->d.fs;
            part[k] = k >= r->ntrain ? 1.0 : 0.0;
        }
        char name[48];
        snprintf(name, sizeof name, "fit_%zu.csv", i + 1);
        st = write_csv(rec, dir, name, err);
    }
    mrs_recording_destroy(rec);
    return st;
}

/* Overlay figure fit_K_overlay of record i (its own name: the figure's data
 * file must not replace fit_K.csv): up to 2 s of the held-out part (of the
 * fitted part if none is held out), force over time and over velocity. */
static mrs_status fit_record_plot(const mrs_damper_record *r, const double *Fb, const double *Fv,
                                  const char *dir, size_t i, const mrs_output_options *o,
                                  mrs_error *err)
{
    const size_t n = r->d.n, b = r->ntrain;
    const size_t s0 = n > b + 10 ? b : r->warmup;
    size_t m = n - s0;
    if (m > (size_t)(2.0 * r->d.fs))
        m = (size_t)(2.0 * r->d.fs);
    double *x = mrs_malloc((m ? m : 1) * sizeof(double));
    mrs_plot *pl = x ? new_plot(r->name, o, err) : NULL;
    mrs_status st = pl ? MRS_OK
                       : x ? err->code
                           : mrs_error_set(err, MRS_ENOMEM, "out of memory (fit figure)");
    for (size_t k = 0; x && k < m; k++)
        x[k] = (double)(s0 + k) / r->d.fs;
    const double *F = r->d.F + s0, *v = r->d.v + s0;
    size_t pan;
    if (st == MRS_OK && (st = mrs_plot_add_panel(pl, &pan, err)) == MRS_OK &&
        (st = mrs_plot_set_labels(pl, pan, "time [s]", "force [N]", err)) == MRS_OK &&
        (st = mrs_plot_add_series(pl, pan, x, F, m, "measured", MRS_PLOT_LINES, err)) == MRS_OK &&
        (st = mrs_plot_add_series(pl, pan, x, Fb + s0, m, "Bouc-Wen", MRS_PLOT_LINES, err)) ==
            MRS_OK)
        st = mrs_plot_add_series(pl, pan, x, Fv + s0, m, "viscous+Coulomb", MRS_PLOT_DASHED,
                                 err);
    if (st == MRS_OK && (st = mrs_plot_add_panel(pl, &pan, err)) == MRS_OK &&
        (st = mrs_plot_set_labels(pl, pan, "velocity [m/s]", "force [N]", err)) == MRS_OK &&
        (st = mrs_plot_add_series(pl, pan, v, F, m, "measured", MRS_PLOT_LINES, err)) == MRS_OK)
        st = mrs_plot_add_series(pl, pan, v, Fb + s0, m, "Bouc-Wen", MRS_PLOT_LINES, err);
    char name[48];
    snprintf(name, sizeof name, "fit_%zu_overlay", i + 1);
    if (pl)
        st = finish_plot(pl, st, dir, name, err);
    mrs_free(x);
    return st;
}

static void fit_params_json(mrs_json_builder *j, cJSON *root, const mrs_damper_fit_result *f,
                            const double *vc)
{
    cJSON *pp = mrs_json_obj(j, root, "bouc_wen");
    mrs_json_nums(j, pp, "bw_gamma", f->params.bw_gamma, 4);
    mrs_json_nums(j, pp, "bw_lambda", f->params.bw_lambda, 4);
    mrs_json_nums(j, pp, "bw_c", f->params.bw_c, 4);
    mrs_json_num(j, pp, "bw_eps", f->params.bw_eps);
    mrs_json_num(j, pp, "bw_n", f->params.bw_n);
    mrs_json_num(j, pp, "bw_s", f->params.bw_s);
    mrs_json_num(j, pp, "i_max", f->params.i_max);
    mrs_json_num(j, pp, "offset_n", f->offset_n);
    mrs_json_num(j, pp, "control_lag_s", f->lag_s);
    cJSON *vo = mrs_json_obj(j, root, "viscous_coulomb");
    mrs_json_nums(j, vo, "c", vc, 4);
    mrs_json_nums(j, vo, "f_c", vc + 4, 4);
    mrs_json_num(j, vo, "offset_n", vc[8]);
    mrs_json_num(j, vo, "control_lag_s", vc[9]);
    if (f->method != MRS_DAMPER_FIT_LEVELS)
        return;
    cJSON *la = mrs_json_arr(j, root, "levels");
    for (size_t L = 0; L < f->nlevels; L++) {
        cJSON *o = mrs_json_obj(j, la, NULL);
        mrs_json_num(j, o, "u", f->levels[L].u);
        mrs_json_num(j, o, "gamma", f->levels[L].gamma);
        mrs_json_num(j, o, "lambda", f->levels[L].lambda);
        mrs_json_num(j, o, "c", f->levels[L].c);
        mrs_json_num(j, o, "eps", f->levels[L].eps);
        mrs_json_num(j, o, "nrms", f->levels[L].nrms);
    }
}

/* Synthetic data: γ, λ, c of the fit against the truth at 0, 0.5 and 1 A
 * (scaled by i_max/1.4, as the synthetic levels are). */
static void fit_recovery_json(mrs_json_builder *j, cJSON *root, const mrs_params *fit,
                              const mrs_params *truth, double noise)
{
    cJSON *ra = mrs_json_arr(j, root, "recovery");
    static const double at[3] = {0.0, 0.5, 1.0};
    static const char *const nm[3] = {"gamma", "lambda", "c"};
    const double *fitc[3] = {fit->bw_gamma, fit->bw_lambda, fit->bw_c};
    const double *truc[3] = {truth->bw_gamma, truth->bw_lambda, truth->bw_c};
    for (int q = 0; q < 3; q++) {
        const double ia = at[q] * truth->i_max / 1.4;
        cJSON *o = mrs_json_obj(j, ra, NULL);
        mrs_json_num(j, o, "current_a", ia);
        for (int k = 0; k < 3; k++) {
            char key[64];
            const double fv = mrs_poly3(fitc[k], ia), tv = mrs_poly3(truc[k], ia);
            snprintf(key, sizeof key, "%s_fit", nm[k]);
            mrs_json_num(j, o, key, fv);
            snprintf(key, sizeof key, "%s_true", nm[k]);
            mrs_json_num(j, o, key, tv);
            snprintf(key, sizeof key, "%s_rel_error", nm[k]);
            mrs_json_num(j, o, key, (fv - tv) / tv);
        }
    }
    mrs_json_num(j, root, "noise_fraction", noise);
}

/* The per-record entries: NRMS of both models on the fitted and (when more
 * than 10 samples are held out) the held-out part; the worst held-out
 * values (NaN, null, when nothing is held out) go to *worst. */
static void fit_tests_json(mrs_json_builder *j, cJSON *root, const mrs_damper_fit_report *rep,
                           const fit_pred *p, double worst[2])
{
    cJSON *ta = mrs_json_arr(j, root, "tests");
    worst[0] = worst[1] = NAN;
    for (size_t i = 0; i < rep->nrecords; i++) {
        const mrs_damper_record *r = &rep->records[i];
        const size_t a = r->warmup, b = r->ntrain, n = r->d.n;
        const double *F = r->d.F, *Fb = p->bw[i], *Fv = p->vc[i];
        cJSON *o = mrs_json_obj(j, ta, NULL);
        mrs_json_str(j, o, "name", r->name);
        mrs_json_num(j, o, "samples", (double)n);
        mrs_json_num(j, o, "fs_hz", r->d.fs);
        mrs_json_num(j, o, "force_factor", r->d.force_sign);
        mrs_json_num(j, o, "nrms_train", mrs_damper_nrms(b - a, Fb + a, F + a));
        mrs_json_num(j, o, "vc_nrms_train", mrs_damper_nrms(b - a, Fv + a, F + a));
        if (n > b + 10) {
            const double hb = mrs_damper_nrms(n - b, Fb + b, F + b);
            const double hv = mrs_damper_nrms(n - b, Fv + b, F + b);
            mrs_json_num(j, o, "nrms_heldout", hb);
            mrs_json_num(j, o, "vc_nrms_heldout", hv);
            worst[0] = fmax(worst[0], hb);
            worst[1] = fmax(worst[1], hv);
        }
    }
}

static mrs_status fit_summary(const mrs_damper_fit_report *rep, const fit_pred *p,
                              const char *dir, mrs_error *err)
{
    mrs_json_builder j;
    mrs_status st = mrs_json_builder_init(&j);
    if (st != MRS_OK)
        return mrs_error_set(err, st, "out of memory (summary.json)");
    mrs_damper_columns cdef;
    mrs_damper_columns_default(&cdef);
    const mrs_damper_columns *cols = rep->columns ? rep->columns : &cdef;
    const mrs_damper_fit_result *f = rep->fit;
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper fit");
    mrs_json_str(&j, root, "method", f->method == MRS_DAMPER_FIT_LEVELS ? "levels" : "direct");
    mrs_json_str(&j, root, "nrms_definition", "RMS(model - measured) / std(measured)");
    mrs_json_str(&j, root, "control_to_model", "u = control - control_range[0]; i_max = width");
    const double cr[2] = {cols->control_lo, cols->control_hi};
    mrs_json_nums(&j, root, "control_range", cr, 2);
    mrs_json_num(&j, root, "length_scale_m_per_unit", cols->length_scale);
    mrs_json_num(&j, root, "train_fraction", rep->train_fraction);
    mrs_json_num(&j, root, "evaluations", f->evaluations);
    mrs_json_num(&j, root, "nlopt_result", f->nlopt_result);
    mrs_json_num(&j, root, "nrms_train_all", f->nrms_all);
    fit_params_json(&j, root, f, rep->vc);
    if (rep->truth)
        fit_recovery_json(&j, root, &f->params, rep->truth, rep->noise_fraction);
    double worst[2];
    fit_tests_json(&j, root, rep, p, worst);
    mrs_json_num(&j, root, "worst_nrms_heldout", worst[0]);
    mrs_json_num(&j, root, "worst_vc_nrms_heldout", worst[1]);
    st = write_summary(&j, dir, err);
    mrs_json_builder_free(&j);
    return st;
}

/* DIR/fitted.cfg: a parameter file headed by the version and the command. */
static mrs_status fit_params_file(const mrs_params *p, const char *dir, const char *command,
                                  mrs_error *err)
{
    char path[PATH_CAP];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "fitted.cfg", err);
    if (st != MRS_OK)
        return st;
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    char header[8192];
    snprintf(header, sizeof header, "written by mrsusp %s\ncommand: %s", mrs_version(),
             command ? command : "?");
    st = mrs_params_write(p, mrs_atomic_file_stream(af), header, err);
    if (st == MRS_OK)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

static mrs_status check_fit_report(const mrs_damper_fit_report *rep, mrs_error *err)
{
    if (!rep || !rep->fit || !rep->vc || !rep->records || rep->nrecords == 0)
        return mrs_error_set(err, MRS_EINVAL,
                             "fit report: NULL fit, viscous+Coulomb coefficients or records");
    if (rep->fit->ntests != rep->nrecords)
        return mrs_error_set(err, MRS_EINVAL, "fit report: the fit has %zu tests, but %zu records",
                             rep->fit->ntests, rep->nrecords);
    for (size_t i = 0; i < rep->nrecords; i++) {
        const mrs_damper_record *r = &rep->records[i];
        if (!r->d.v || !r->d.u || !r->d.F || !(r->d.fs > 0.0) || r->warmup > r->ntrain ||
            r->ntrain > r->d.n)
            return mrs_error_set(err, MRS_EINVAL,
                                 "fit report: record %s lacks data or its split (warm-up %zu, "
                                 "fitted to %zu of %zu samples) is not ordered",
                                 r->name, r->warmup, r->ntrain, r->d.n);
    }
    return MRS_OK;
}

mrs_status mrs_damper_write_fit(const mrs_damper_fit_report *rep, const char *dir,
                                const mrs_output_options *opt, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = check_fit_report(rep, err);
    if (st != MRS_OK)
        return st;
    if (!dir)
        return mrs_error_set(err, MRS_EINVAL, "fit report: NULL output folder");
    mrs_output_options o;
    out_options(opt, &o);
    fit_pred p;
    st = fit_predict_all(rep, &p, err);
    if (st == MRS_OK)
        st = fit_params_file(&rep->fit->params, dir, o.command, err);
    for (size_t i = 0; i < rep->nrecords && st == MRS_OK; i++)
        st = fit_record_csv(&rep->records[i], p.bw[i], p.vc[i], dir, i, err);
    if (st == MRS_OK)
        st = fit_summary(rep, &p, dir, err);
    for (size_t i = 0; i < rep->nrecords && st == MRS_OK && o.figures; i++)
        st = fit_record_plot(&rep->records[i], p.bw[i], p.vc[i], dir, i, &o, err);
    fit_pred_free(&p);
    return st;
}
