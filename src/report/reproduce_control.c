/* Beyond the paper (issue 10): the paths identified from configuration 2 —
 * the paper's own identification, DIR/config2/ident/frf.csv — modelled at
 * the controller rate and every control law run in closed loop on the
 * station hold (control_study.h); the report's comparison table, verdict and
 * figures. A step that fails is a note; the run goes on. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "mrsusp/control_study.h"
#include "mrsusp/core.h"
#include "report_table.h"
#include "reproduce_internal.h"

#define PATH_CAP 4096

static void control_numbers(const mrs_control_study_result *r, double duration,
                            repro_control *C)
{
    C->ran = 1;
    C->duration = duration;
    C->n = r->n_entries < REPRO_CONTROL_MAX ? r->n_entries : REPRO_CONTROL_MAX;
    for (size_t k = 0; k < C->n; k++) {
        const mrs_control_entry *e = &r->entries[k];
        snprintf(C->name[k], sizeof C->name[k], "%s", e->name);
        C->m_s[k] = e->plant_m_s;
        C->rms_wk[k] = e->metrics.rms_a_sf_wk;
        C->rms[k] = e->metrics.rms_a_sf;
        C->harmonic[k] = e->metrics.harmonic_a_sf;
        C->vs_passive_db[k] = e->wk_vs_passive_db;
        C->i_mean[k] = e->metrics.i_mean[0];
        C->converged[k] = e->metrics.converged;
    }
    const size_t nv = mrs_control_study_verdict(r, 0, NULL, 0);
    C->n_verdict = nv < REPRO_VERDICT_MAX ? nv : REPRO_VERDICT_MAX;
    for (size_t i = 0; i < C->n_verdict; i++)
        mrs_control_study_verdict(r, i, C->verdict[i], sizeof C->verdict[i]);
}

void repro_step_control(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                        mrs_reproduce_result *res, progress *pg)
{
    const double t0 = mrs_clock_seconds();
    mrs_error e = {0};
    char frf[PATH_CAP], sub[PATH_CAP];
    mrs_control_study_options co;
    mrs_control_study_options_default(&co);
    if (o->quick) { /* every law and figure, indicative numbers */
        co.scenario.duration = 12.0;
        co.passive_step = 0.35;
        co.linear_duration = 10.0;
    }
    co.progress.fn = repro_progress_cb;
    co.progress.user = pg;
    mrs_control_study_result *r = NULL;
    mrs_status st = mrs_path_join(frf, sizeof frf, dir, "config2/ident/frf.csv", &e);
    if (!st)
        st = repro_sub_dir(sub, sizeof sub, dir, "control", &e);
    co.frf_path = frf;
    if (!st)
        st = mrs_control_study_run(p, &co, sub, &r, &e);
    if (!st) {
        mrs_output_options oo;
        repro_step_output(o, &oo);
        st = mrs_control_study_write(r, sub, &oo, &e);
    }
    if (!st)
        control_numbers(r, co.scenario.duration, &res->control);
    else if (!pg->stopped)
        repro_note(res, "closed-loop control (beyond the paper) failed: %s", e.msg);
    mrs_control_study_result_free(r);
    res->control.time = mrs_clock_seconds() - t0;
}

/* ---- the report's section ---------------------------------------------------------- */

static const struct {
    const char *path, *title;
} CONTROL_FIGS[] = {
    {"control/psd", "PSD of a_sf per controller (station hold)"},
    {"control/running_rms", "Running RMS of a_sf: convergence"},
    {"control/currents", "Commanded currents over one second of the hold"},
    {"control/weights", "FxLMS weights"},
    {"control/spath/spath_fit", "Path models at 500 Hz against the identified FRF"},
};
#define N_CONTROL_FIGS (sizeof CONTROL_FIGS / sizeof CONTROL_FIGS[0])

static const char *const CONTROL_INTRO =
    "The paper identifies H_r, H_l for an FxLMS controller (its sec. 1 and 5). Here the paths "
    "identified from configuration 2 (config2/ident/frf.csv) are modelled as IIR filters at "
    "500 Hz and every control law runs in closed loop on the simulator, on the station hold "
    "(12 Hz with the synchronisation slow-downs; metrics over the second half of each run). "
    "The semi-active laws ask the dampers for forces; a request that would need energy gets the "
    "lowest current. `passive_loaded`, `fxlms_loaded`: the loaded car (460 kg) with the "
    "controller designed on the unloaded one; `fxlms_delayed`: a model delayed past 120 deg of "
    "phase error at the road fundamental. The same study alone: `mrsusp control -o DIR --frf "
    "config2/ident/frf.csv`.";

static void row_text(const repro_control *C, size_t k, char cells[7][64])
{
    snprintf(cells[0], 64, "%s", C->name[k]);
    snprintf(cells[1], 64, "%.0f", C->m_s[k]);
    snprintf(cells[2], 64, "%.4f", C->rms_wk[k]);
    snprintf(cells[3], 64, "%.4f", C->rms[k]);
    snprintf(cells[4], 64, "%.4f", C->harmonic[k]);
    snprintf(cells[5], 64, "%+.2f", C->vs_passive_db[k]);
    snprintf(cells[6], 64, "%.3f", C->i_mean[k]);
}

static const char *const HEADERS[7] = {"controller",     "m_s [kg]",     "Wk RMS a_sf [m/s²]",
                                       "RMS a_sf [m/s²]", "a_sf at f0 [m/s²]",
                                       "Wk vs 0 A [dB]", "mean i_fr [A]"};

void repro_control_md(FILE *f, const mrs_reproduce_result *res, const char *dir)
{
    const repro_control *C = &res->control;
    fprintf(f, "\n## Beyond the paper: the identified paths in closed loop\n\n%s\n\n",
            CONTROL_INTRO);
    if (!C->ran) {
        fprintf(f, "Not run (see the notes).\n");
        return;
    }
    fprintf(f, "Each run %.0f s.\n\n|", C->duration);
    for (int c = 0; c < 7; c++)
        fprintf(f, " %s |", HEADERS[c]);
    fprintf(f, "\n|---|---|---|---|---|---|---|\n");
    for (size_t k = 0; k < C->n; k++) {
        char cells[7][64];
        row_text(C, k, cells);
        fputs("|", f);
        for (int c = 0; c < 7; c++)
            fprintf(f, " %s |", cells[c]);
        fputs("\n", f);
    }
    fprintf(f, "\n");
    for (size_t i = 0; i < C->n_verdict; i++)
        fprintf(f, "- %s\n", C->verdict[i]);
    fprintf(f, "\n");
    for (size_t i = 0; i < N_CONTROL_FIGS; i++) {
        if (!report_file_exists(dir, CONTROL_FIGS[i].path, ".png"))
            continue;
        fprintf(f, "### %s\n\n![%s](%s.png)\n\n[data](%s.csv)\n\n", CONTROL_FIGS[i].title,
                CONTROL_FIGS[i].title, CONTROL_FIGS[i].path, CONTROL_FIGS[i].path);
    }
}

static void html_esc(FILE *f, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '&': fputs("&amp;", f); break;
        default: fputc(*s, f);
        }
    }
}

void repro_control_html(FILE *f, const mrs_reproduce_result *res, const char *dir)
{
    const repro_control *C = &res->control;
    fputs("<h2>Beyond the paper: the identified paths in closed loop</h2>\n<p>", f);
    html_esc(f, CONTROL_INTRO);
    fputs("</p>\n", f);
    if (!C->ran) {
        fputs("<p>Not run (see the notes).</p>\n", f);
        return;
    }
    fputs("<table>\n<tr>", f);
    for (int c = 0; c < 7; c++) {
        fputs("<th>", f);
        html_esc(f, HEADERS[c]);
        fputs("</th>", f);
    }
    fputs("</tr>\n", f);
    for (size_t k = 0; k < C->n; k++) {
        char cells[7][64];
        row_text(C, k, cells);
        fputs("<tr>", f);
        for (int c = 0; c < 7; c++) {
            fputs("<td>", f);
            html_esc(f, cells[c]);
            fputs("</td>", f);
        }
        fputs("</tr>\n", f);
    }
    fputs("</table>\n<ul>\n", f);
    for (size_t i = 0; i < C->n_verdict; i++) {
        fputs("<li>", f);
        html_esc(f, C->verdict[i]);
        fputs("</li>\n", f);
    }
    fputs("</ul>\n", f);
    for (size_t i = 0; i < N_CONTROL_FIGS; i++) {
        if (!report_file_exists(dir, CONTROL_FIGS[i].path, ".png"))
            continue;
        fputs("<h3>", f);
        html_esc(f, CONTROL_FIGS[i].title);
        fprintf(f, "</h3>\n<p><img src=\"%s.png\" alt=\"", CONTROL_FIGS[i].path);
        html_esc(f, CONTROL_FIGS[i].title);
        fprintf(f, "\"></p>\n");
    }
}

void repro_control_json(mrs_json_builder *b, cJSON *root, const mrs_reproduce_result *res)
{
    const repro_control *C = &res->control;
    cJSON *o = mrs_json_obj(b, root, "control");
    mrs_json_bool(b, o, "ran", C->ran);
    mrs_json_num(b, o, "time_s", C->time);
    if (!C->ran)
        return;
    mrs_json_num(b, o, "duration_s", C->duration);
    cJSON *cs = mrs_json_obj(b, o, "controllers");
    for (size_t k = 0; k < C->n; k++) {
        cJSON *e = mrs_json_obj(b, cs, C->name[k]);
        mrs_json_num(b, e, "m_s_kg", C->m_s[k]);
        mrs_json_num(b, e, "rms_a_sf_wk", C->rms_wk[k]);
        mrs_json_num(b, e, "rms_a_sf", C->rms[k]);
        mrs_json_num(b, e, "harmonic_a_sf", C->harmonic[k]);
        mrs_json_num(b, e, "wk_vs_passive_db", C->vs_passive_db[k]);
        mrs_json_num(b, e, "i_mean_fr", C->i_mean[k]);
        mrs_json_bool(b, e, "converged", C->converged[k]);
    }
    cJSON *v = mrs_json_arr(b, o, "verdict");
    for (size_t i = 0; i < C->n_verdict; i++)
        mrs_json_str(b, v, NULL, C->verdict[i]);
}
