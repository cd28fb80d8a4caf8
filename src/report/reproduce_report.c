/* The reproduction report (issue 5): DIR/report.md, DIR/report.html and
 * DIR/summary.json from a run's result (report_internal.h). Centre: the
 * side-by-side table of SPEC §9 (quantity, paper, mrsusp, difference, note),
 * built from its row descriptors by report_table.c; the keys of
 * summary.json are data too (the *_FIELDS tables below). */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <cjson/cJSON.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/reproduce.h"
#include "report_internal.h"
#include "report_table.h"

#define PATH_CAP 4096

/* ==== figures ============================================================== */

typedef struct figure {
    const char *path;  /* relative to DIR, without extension */
    const char *title;
} figure;

static const figure FIGS[] = {
    {"figures/fig04_loops", "Fig. 4: force–velocity loops of the Bouc–Wen damper model"},
    {"figures/fig07_force", NULL}, /* titled with the zoom windows (fig_title) */
    {"figures/fig08_modulation", "Fig. 8: modulation — PSDs of current and damper force"},
    {"config2/ident/psd", "Fig. 9: PSDs with the removed harmonic bands (config 2)"},
    {"figures/fig10_coherence", "Fig. 10: multiple coherence per configuration"},
    {"figures/fig11_abs_h", "Fig. 11: |H_r|, |H_l| per configuration"},
    {"fit/fit", "Fig. 12: |H| of config 2 (target), of the start and of the fitted model"},
    {"fit/replay/replay_zoom", "Config 2 replayed by the fitted model: measured vs simulated"},
    {"load_study/magnitude", "Fig. 13: |H| unloaded vs loaded"},
    {"load_study/phase", "Fig. 14: arg H unloaded vs loaded"},
    {"load_study/phase_change", "Phase change loaded − unloaded with the ±90° FxLMS limits"},
};
#define N_FIGS (sizeof FIGS / sizeof FIGS[0])

static void fig_title(const mrs_reproduce_result *res, size_t i, char *buf, size_t cap)
{
    if (!FIGS[i].title)
        snprintf(buf, cap,
                 "Fig. 7: F_sa,fl (offset removed), constant 0.36 A vs random 0.36/0.15 A: "
                 "(a) whole experiment, (b) %.1f–%.1f s, (c) %.1f–%.1f s",
                 res->fig7_zoom[0], res->fig7_zoom[1], res->fig7_zoom[2], res->fig7_zoom[1]);
    else
        snprintf(buf, cap, "%s", FIGS[i].title);
}

/* ==== Markdown ============================================================= */

static void md_cell(FILE *f, const char *s)
{
    for (; *s; s++) {
        if (*s == '|')
            fputs("\\|", f);
        else if (*s == '\n')
            fputc(' ', f);
        else
            fputc(*s, f);
    }
}

static void md_header(FILE *f, const mrs_reproduce_result *res, const char *command)
{
    fprintf(f, "# mrsusp reproduction of Krauze (2023)\n\n");
    fprintf(f, "*Identification of Control-Related Signal Path for Semi-Active Vehicle "
               "Suspension with Magnetorheological Dampers* — every experiment of the paper run "
               "on the mrsusp simulator and through the one identification pipeline, with "
               "built-in defaults (Table 1 and 2 parameters, SPEC §3.9).\n\n");
    fprintf(f, "- mode: %s; seed %lu (case k uses seed + k); mrsusp %s\n",
            res->quick ? "**quick** (shortened protocol; numbers are indicative only)"
                       : "full (the paper's protocol)",
            res->seed, mrs_version());
    fprintf(f, "- protocol: fs %.0f Hz; spin-up %.0f s to 15 Hz, %.0f s at 15 Hz, %.0f s down, "
               "%.0f s hold at 12 Hz (from t = %.0f s), %.0f s stop, %.0f s idle; analysis "
               "window %.0f s\n",
            res->fs, res->t_ramp_up, res->t_high, res->t_ramp_down, res->t_hold, res->hold_start,
            res->t_stop, res->t_idle, res->ident_window);
    if (command)
        fprintf(f, "- command: `%s`\n", command);
    fprintf(f, "- wall time: %.1f s\n", res->time_total);
    fprintf(f, "- parameters: [params.cfg](params.cfg); machine-readable numbers: "
               "[summary.json](summary.json)\n\n");
}

static void md_table(FILE *f, const table *t)
{
    fprintf(f, "## Side by side with the paper (SPEC §9)\n\n");
    fprintf(f, "Every mrsusp value is computed from this run's results; nothing is tuned to "
               "the paper. *Difference* is mrsusp − paper.\n\n");
    const char *sec = "";
    for (size_t i = 0; i < t->n; i++) {
        const row *r = &t->r[i];
        if (strcmp(sec, r->section) != 0) {
            sec = r->section;
            fprintf(f, "%s**%s**\n\n", i ? "\n" : "", sec);
            fprintf(f, "| quantity | paper | mrsusp | difference | note |\n");
            fprintf(f, "|---|---|---|---|---|\n");
        }
        const char *cells[5] = {r->quantity, r->paper, r->mrsusp, r->diff, r->note};
        for (int c = 0; c < 5; c++) {
            fputs(c ? " | " : "| ", f);
            md_cell(f, cells[c]);
        }
        fputs(" |\n", f);
    }
}

static void md_experiments(FILE *f, const mrs_reproduce_result *res, const char *dir)
{
    fprintf(f, "\n## Experiments\n\n|");
    for (size_t c = 0; c < REPORT_N_COLUMNS; c++)
        fprintf(f, " %s |", REPORT_COLUMNS[c].header);
    fprintf(f, "\n|");
    for (size_t c = 0; c < REPORT_N_COLUMNS; c++)
        fprintf(f, "---|");
    fprintf(f, "\n");
    for (int k = 0; k < REPRO_NCASES; k++) {
        row_vals v;
        report_case_values(res, k, dir, &v);
        fputs("|", f);
        for (size_t c = 0; c < REPORT_N_COLUMNS; c++) {
            char cell[512];
            report_expand(cell, sizeof cell, REPORT_COLUMNS[c].cell, &v, v.ref);
            fprintf(f, " %s |", cell);
        }
        fputs("\n", f);
    }
    fprintf(f, "\nThe constant-current case is the Fig. 7 comparison; the paper does not "
               "identify it (its damper forces carry almost nothing but road harmonics, so its "
               "paths are not meaningful).\n");
    if (res->natural_ok) {
        fprintf(f, "\nNatural frequencies of the undamped linear model of Table 2 (SPEC §9): ");
        for (int k = 0; k < 9; k++)
            fprintf(f, "%s%.2f", k ? ", " : "", res->natural_hz[k]);
        fprintf(f, " Hz.\n");
    }
    if (res->fit.ran && res->fit.n_fitted) {
        fprintf(f, "\nFitted parameters (config 2): ");
        for (size_t k = 0; k < res->fit.n_fitted; k++)
            fprintf(f, "%s%s = %.5g (start %.5g)", k ? ", " : "", res->fit.keys[k],
                    res->fit.values[k], res->fit.start[k]);
        fprintf(f, ".\n");
    }
}

static void md_figures_notes(FILE *f, const mrs_reproduce_result *res, const char *dir)
{
    fprintf(f, "\n## Figures\n\n");
    for (size_t i = 0; i < N_FIGS; i++) {
        if (!report_file_exists(dir, FIGS[i].path, ".png"))
            continue;
        char title[256];
        fig_title(res, i, title, sizeof title);
        fprintf(f, "### %s\n\n![%s](%s.png)\n\n", title, title, FIGS[i].path);
        if (report_file_exists(dir, FIGS[i].path, ".svg"))
            fprintf(f, "[SVG](%s.svg) · ", FIGS[i].path);
        fprintf(f, "[data](%s.csv) · [gnuplot script](%s.gp)\n\n", FIGS[i].path, FIGS[i].path);
    }
    fprintf(f, "Per-case figures (Bode, coherence, PSD) are in each `<case>/ident/` folder.\n");
    fprintf(f, "\n## Notes\n\n");
    if (!res->n_notes)
        fprintf(f, "None.\n");
    for (size_t i = 0; i < res->n_notes; i++)
        fprintf(f, "- %s\n", res->notes[i]);
}

static void write_md(FILE *f, const mrs_reproduce_result *res, const table *t, const char *dir,
                     const char *command)
{
    md_header(f, res, command);
    md_table(f, t);
    md_experiments(f, res, dir);
    repro_control_md(f, res, dir);
    md_figures_notes(f, res, dir);
}

/* ==== HTML ================================================================== */

static void html_text(FILE *f, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '&': fputs("&amp;", f); break;
        case '"': fputs("&quot;", f); break;
        default: fputc(*s, f);
        }
    }
}

static void write_html(FILE *f, const mrs_reproduce_result *res, const table *t, const char *dir,
                       const char *command)
{
    (void)command;
    fputs("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
          "<title>mrsusp reproduction of Krauze (2023)</title>\n<style>body{font-family:sans-"
          "serif;max-width:1200px;margin:auto;padding:1em}table{border-collapse:collapse;"
          "font-size:90%}td,th{border:1px solid #bbb;padding:4px;vertical-align:top}"
          "th{background:#eee}img{max-width:100%}</style></head><body>\n", f);
    fputs("<h1>mrsusp reproduction of Krauze (2023)</h1>\n", f);
    fprintf(f, "<p>Mode: %s; seed %lu; wall time %.1f s. See also <a href=\"report.md\">"
               "report.md</a> and <a href=\"summary.json\">summary.json</a>.</p>\n",
            res->quick ? "quick (shortened protocol)" : "full", res->seed, res->time_total);
    fputs("<h2>Side by side with the paper (SPEC §9)</h2>\n<table>\n<tr><th>quantity</th>"
          "<th>paper</th><th>mrsusp</th><th>difference</th><th>note</th></tr>\n", f);
    const char *sec = "";
    for (size_t i = 0; i < t->n; i++) {
        const row *r = &t->r[i];
        if (strcmp(sec, r->section) != 0) {
            sec = r->section;
            fputs("<tr><th colspan=\"5\">", f);
            html_text(f, sec);
            fputs("</th></tr>\n", f);
        }
        const char *cells[5] = {r->quantity, r->paper, r->mrsusp, r->diff, r->note};
        fputs("<tr>", f);
        for (int c = 0; c < 5; c++) {
            fputs("<td>", f);
            html_text(f, cells[c]);
            fputs("</td>", f);
        }
        fputs("</tr>\n", f);
    }
    fputs("</table>\n<h2>Figures</h2>\n", f);
    for (size_t i = 0; i < N_FIGS; i++) {
        if (!report_file_exists(dir, FIGS[i].path, ".png"))
            continue;
        char title[256];
        fig_title(res, i, title, sizeof title);
        fputs("<h3>", f);
        html_text(f, title);
        fprintf(f, "</h3>\n<p><img src=\"%s.png\" alt=\"", FIGS[i].path);
        html_text(f, title);
        fprintf(f, "\"></p><p><a href=\"%s.svg\">SVG</a> · <a href=\"%s.csv\">data</a></p>\n",
                FIGS[i].path, FIGS[i].path);
    }
    repro_control_html(f, res, dir);
    fputs("<h2>Notes</h2>\n<ul>\n", f);
    for (size_t i = 0; i < res->n_notes; i++) {
        fputs("<li>", f);
        html_text(f, res->notes[i]);
        fputs("</li>\n", f);
    }
    fputs("</ul>\n</body></html>\n", f);
}

/* ==== summary.json: keys as data ============================================ */

typedef enum json_kind {
    J_NUM,    /* double */
    J_NUMS,   /* double[n], or [*count] with count_off */
    J_INTS,   /* int[n] as numbers */
    J_SIZES,  /* size_t[n] as numbers */
    J_ULONG,  /* unsigned long as a number */
    J_BOOL,   /* int as true/false */
    J_STR,    /* char[] */
    J_CUSTOM  /* custom(b, obj, base) */
} json_kind;

typedef struct json_field {
    const char *group; /* sub-object (consecutive fields share it); NULL: the object */
    const char *key;
    json_kind kind;
    size_t off;        /* offsetof the field in its struct */
    size_t n;          /* array length */
    int counted;       /* 1: the length is the size_t at count_off */
    size_t count_off;
    void (*custom)(mrs_json_builder *b, struct cJSON *obj, const void *base);
} json_field;

#define JN(g, k, T, f) {g, k, J_NUM, offsetof(T, f), 1, 0, 0, NULL}
#define JA(g, k, T, f, n) {g, k, J_NUMS, offsetof(T, f), n, 0, 0, NULL}
#define JC(g, k, T, f, c) {g, k, J_NUMS, offsetof(T, f), 0, 1, offsetof(T, c), NULL}
#define JK(g, k, kind, T, f, n) {g, k, kind, offsetof(T, f), n, 0, 0, NULL}
#define JX(g, k, fn) {g, k, J_CUSTOM, 0, 0, 0, 0, fn}

static void json_fitted(mrs_json_builder *b, cJSON *obj, const void *base)
{
    const repro_fit *F = base;
    cJSON *fv = mrs_json_obj(b, obj, "fitted");
    for (size_t k = 0; fv && k < F->n_fitted; k++)
        mrs_json_num(b, fv, F->keys[k], F->values[k]);
}

static void json_natural(mrs_json_builder *b, cJSON *obj, const void *base)
{
    const mrs_reproduce_result *res = base;
    if (res->natural_ok)
        mrs_json_nums(b, obj, "natural_frequencies_undamped_hz", res->natural_hz, 9);
}

#define R mrs_reproduce_result
static const json_field TOP_FIELDS[] = {
    JK(NULL, "quick", J_BOOL, R, quick, 1),
    JK(NULL, "seed", J_ULONG, R, seed, 1),
    JN(NULL, "time_total_s", R, time_total),
    JN("protocol", "fs_hz", R, fs),
    JN("protocol", "t_ramp_up_s", R, t_ramp_up),
    JN("protocol", "t_high_s", R, t_high),
    JN("protocol", "t_ramp_down_s", R, t_ramp_down),
    JN("protocol", "t_hold_s", R, t_hold),
    JN("protocol", "hold_start_s", R, hold_start),
    JN("protocol", "t_stop_s", R, t_stop),
    JN("protocol", "t_idle_s", R, t_idle),
    JN("protocol", "analysis_window_s", R, ident_window),
    JN("protocol", "sync_dip_hz", R, sync_dip),
    JN("protocol", "sync_period_s", R, sync_period),
    JA("protocol", "fig7_zoom_s", R, fig7_zoom, 3),
};
static const json_field LINEAR_FIELDS[] = {
    JX(NULL, NULL, json_natural),
    JA(NULL, "linear_first_resonance_hz", R, lin_first_res_hz, 2),
};
#undef R

#define C repro_case
static const json_field CASE_FIELDS[] = {
    JK(NULL, "name", J_STR, C, name, 1),
    JN(NULL, "current_mean_a", C, current_mean),
    JN(NULL, "current_std_a", C, current_std),
    JK(NULL, "seed", J_ULONG, C, seed, 1),
    JA(NULL, "achieved_mean_a", C, achieved_mean, 2),
    JA(NULL, "achieved_std_a", C, achieved_std, 2),
    JK(NULL, "clamped_samples", J_SIZES, C, clamped, 2),
    JK(NULL, "simulated", J_BOOL, C, simulated, 1),
    JK(NULL, "identified", J_BOOL, C, identified, 1),
    JN(NULL, "window_start_s", C, window_start),
    JN(NULL, "window_length_s", C, window_length),
    JN("correlation", "coefficient_before", C, corr_before),
    JN("correlation", "coefficient_after", C, corr_after),
    JN("correlation", "max_normalised_xcorr_before", C, xcorr_before),
    JN("correlation", "max_normalised_xcorr_after", C, xcorr_after),
    JN("correlation", "max_normalised_xcorr_after_lag_s", C, xcorr_lag_after_s),
    JN("coherence", "above_0_9_from_hz", C, coherence_from_dips_hz),
    JN("coherence", "above_0_9_from_hz_strict", C, coherence_from_hz),
    JC("coherence", "dips_below_0_9_hz_lo_hi", C, dips, n_dip_values),
    JN("coherence", "fraction_above_0_9_2_25hz", C, coherence_frac_2_25),
    JN("coherence", "mean_2_25hz", C, coherence_mean_2_25),
    JN("coherence", "min_2_25hz", C, coherence_min),
    JN("coherence", "min_at_hz", C, coherence_min_hz),
    JA("paths", "peak_abs_h", C, peak_abs_h, 2),
    JA("paths", "peak_abs_h_hz", C, peak_abs_h_hz, 2),
    JA("paths", "first_resonance_hz", C, first_resonance_hz, 2),
    JA("paths", "second_resonance_hz", C, second_resonance_hz, 2),
    JA("paths", "exciter_resonance_hz", C, exciter_resonance_hz, 2),
    JA("paths", "wheel_minimum_hz", C, wheel_minimum_hz, 2),
    JN("force_F_sa_fl", "hold_amplitude_n", C, force_hold_amplitude),
    JN("force_F_sa_fl", "hold_half_peak_to_peak_n", C, force_hold_p2p_half),
    JN("force_F_sa_fl", "startup_peak_n", C, force_startup_peak),
    JN("force_F_sa_fl", "stop_peak_n", C, force_stop_peak),
    JA(NULL, "f_exc_mean_hold_hz", C, f_exc_mean_hold, 2),
    JN(NULL, "time_sim_s", C, time_sim),
    JN(NULL, "time_ident_s", C, time_ident),
};
#undef C

#define F repro_fit
static const json_field FIT_FIELDS[] = {
    JK(NULL, "ran", J_BOOL, F, ran, 1),
    JN(NULL, "error_before", F, error_before),
    JN(NULL, "error_after", F, error_after),
    JX(NULL, "fitted", json_fitted),
    JN(NULL, "time_s", F, time),
};
#undef F

#define L repro_load
static const json_field LOAD_FIELDS[] = {
    JK(NULL, "ran", J_BOOL, L, ran, 1),
    JN(NULL, "m_unloaded_kg", L, m_unloaded),
    JN(NULL, "m_loaded_kg", L, m_loaded),
    JA("experiment", "first_resonance_unloaded_hz", L, first_res_unloaded, 2),
    JA("experiment", "first_resonance_loaded_hz", L, first_res_loaded, 2),
    JA("experiment", "magnitude_ratio", L, magnitude_ratio, 2),
    JA("experiment", "max_abs_phase_change_deg", L, max_phase_change_deg, 2),
    JA("experiment", "max_abs_phase_change_at_hz", L, max_phase_change_hz, 2),
    JA("experiment", "phase_change_at_loaded_resonance_deg", L, phase_change_at_loaded_res_deg, 2),
    JK("experiment", "fxlms_condition_met", J_INTS, L, fxlms_ok, 2),
    JA("linear", "first_resonance_unloaded_hz", L, lin_first_res_unloaded, 2),
    JA("linear", "first_resonance_loaded_hz", L, lin_first_res_loaded, 2),
    JA("linear", "magnitude_ratio", L, lin_magnitude_ratio, 2),
    JA("linear", "max_abs_phase_change_deg", L, lin_max_phase_change_deg, 2),
    JA("linear", "max_abs_phase_change_at_hz", L, lin_max_phase_change_hz, 2),
    JA("linear", "phase_change_at_loaded_resonance_deg", L, lin_phase_change_at_loaded_res_deg, 2),
    JK("linear", "fxlms_condition_met", J_INTS, L, lin_fxlms_ok, 2),
    JN(NULL, "time_s", L, time),
};
#undef L

#define D repro_damper
static const json_field DAMPER_FIELDS[] = {
    JK(NULL, "loops_ran", J_BOOL, D, ran_loops, 1),
    JK(NULL, "modulation_ran", J_BOOL, D, ran_modulation, 1),
    JC(NULL, "loop_frequency_hz", D, loop_frequency, n_loops),
    JC(NULL, "loop_amplitude_m", D, loop_amplitude, n_loops),
    JC(NULL, "loop_current_a", D, loop_current, n_loops),
    JC(NULL, "loop_peak_force_n", D, loop_peak_force, n_loops),
    JC(NULL, "loop_width_velocity_m_s", D, loop_width_velocity, n_loops),
    JC(NULL, "modulation_bandwidth_hz", D, bandwidth_hz, n_bw),
    JC(NULL, "sideband_lo_hz", D, sideband_lo_hz, n_bw),
    JC(NULL, "sideband_hi_hz", D, sideband_hi_hz, n_bw),
    JA(NULL, "harmonic_hz", D, harmonic_hz, 5),
    JA(NULL, "harmonic_psd_random_n2_hz", D, harmonic_psd, 5),
    JA(NULL, "harmonic_psd_constant_n2_hz", D, harmonic_psd_const, 5),
    JN(NULL, "time_s", D, time),
};
#undef D

/* One field of @p base into @p obj. */
static void json_field_add(mrs_json_builder *b, cJSON *obj, const json_field *f,
                           const void *base)
{
    const char *p = (const char *)base + f->off;
    const size_t n = f->counted ? *(const size_t *)((const char *)base + f->count_off) : f->n;
    double x[16];
    switch (f->kind) {
    case J_NUM: mrs_json_num(b, obj, f->key, *(const double *)(const void *)p); break;
    case J_NUMS: mrs_json_nums(b, obj, f->key, (const double *)(const void *)p, n); break;
    case J_INTS:
    case J_SIZES:
        for (size_t i = 0; i < n && i < 16; i++)
            x[i] = f->kind == J_INTS ? (double)((const int *)(const void *)p)[i]
                                     : (double)((const size_t *)(const void *)p)[i];
        mrs_json_nums(b, obj, f->key, x, n < 16 ? n : 16);
        break;
    case J_ULONG: mrs_json_num(b, obj, f->key, (double)*(const unsigned long *)(const void *)p); break;
    case J_BOOL: mrs_json_bool(b, obj, f->key, *(const int *)(const void *)p); break;
    case J_STR: mrs_json_str(b, obj, f->key, p); break;
    case J_CUSTOM: f->custom(b, obj, base); break;
    }
}

/* The fields into @p obj, consecutive ones with a group into one sub-object. */
static void json_fields(mrs_json_builder *b, cJSON *obj, const json_field *fields, size_t n,
                        const void *base)
{
    const char *group = NULL;
    cJSON *sub = NULL;
    for (size_t i = 0; i < n; i++) {
        const json_field *f = &fields[i];
        if (f->group && (!group || strcmp(group, f->group) != 0)) {
            group = f->group;
            sub = mrs_json_obj(b, obj, group);
        } else if (!f->group) {
            group = NULL;
        }
        json_field_add(b, f->group ? sub : obj, f, base);
    }
}

#define FIELDS(t) t, sizeof t / sizeof t[0]

/* Fills @p b (initialised by the caller); a failure stays in b->status and
 * comes out of mrs_json_builder_write. */
static void build_json(mrs_json_builder *b, const mrs_reproduce_result *res, const table *t,
                       const char *command)
{
    cJSON *root = b->root;
    mrs_json_str(b, root, "mrsusp_version", mrs_version());
    if (command)
        mrs_json_str(b, root, "command", command);
    json_fields(b, root, FIELDS(TOP_FIELDS), res);
    cJSON *cases = mrs_json_arr(b, root, "cases");
    for (int k = 0; k < REPRO_NCASES && cases; k++)
        json_fields(b, mrs_json_obj(b, cases, NULL), FIELDS(CASE_FIELDS), &res->cases[k]);
    json_fields(b, root, FIELDS(LINEAR_FIELDS), res);
    json_fields(b, mrs_json_obj(b, root, "fit"), FIELDS(FIT_FIELDS), &res->fit);
    json_fields(b, mrs_json_obj(b, root, "load_study"), FIELDS(LOAD_FIELDS), &res->load);
    json_fields(b, mrs_json_obj(b, root, "damper"), FIELDS(DAMPER_FIELDS), &res->damper);
    repro_control_json(b, root, res);
    cJSON *tab = mrs_json_arr(b, root, "table");
    for (size_t i = 0; i < t->n && tab; i++) {
        cJSON *o = mrs_json_obj(b, tab, NULL);
        mrs_json_str(b, o, "section", t->r[i].section);
        mrs_json_str(b, o, "quantity", t->r[i].quantity);
        mrs_json_str(b, o, "paper", t->r[i].paper);
        mrs_json_str(b, o, "mrsusp", t->r[i].mrsusp);
        mrs_json_str(b, o, "difference", t->r[i].diff);
        mrs_json_str(b, o, "note", t->r[i].note);
    }
    cJSON *notes = mrs_json_arr(b, root, "notes");
    for (size_t i = 0; i < res->n_notes && notes; i++)
        mrs_json_str(b, notes, NULL, res->notes[i]);
}

/* ==== entry ================================================================= */

typedef void (*writer_fn)(FILE *f, const mrs_reproduce_result *res, const table *t,
                          const char *dir, const char *command);

static mrs_status write_text(const char *dir, const char *name, writer_fn fn,
                             const mrs_reproduce_result *res, const table *t, const char *command,
                             mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[PATH_CAP];
    mrs_status st = mrs_path_join(path, sizeof path, dir, name, err);
    if (st)
        return st;
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    fn(mrs_atomic_file_stream(af), res, t, dir, command);
    st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

mrs_status mrs_reproduce_write_report(const mrs_reproduce_result *res, const char *dir,
                                      const char *command, mrs_error *err)
{
    if (!res || !dir || !*dir)
        return mrs_error_set(err, MRS_EINVAL, "report: NULL result or empty folder name");
    const size_t cap = report_table_capacity();
    table t = {mrs_calloc(cap, sizeof(row)), 0, cap};
    if (!t.r)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (report table)");
    report_build_table(res, &t);
    mrs_status st = write_text(dir, "report.md", write_md, res, &t, command, err);
    if (!st)
        st = write_text(dir, "report.html", write_html, res, &t, command, err);
    if (!st) {
        mrs_json_builder b;
        st = mrs_json_builder_init(&b);
        if (st)
            st = mrs_error_set(err, st, "out of memory (summary.json)");
        if (!st) {
            build_json(&b, res, &t, command);
            char path[PATH_CAP];
            st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
            if (!st)
                st = mrs_json_builder_write(&b, path, err);
        }
        mrs_json_builder_free(&b);
    }
    mrs_free(t.r);
    return st;
}
