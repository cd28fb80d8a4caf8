/* mrsusp load-study: unloaded vs loaded control-related paths (SPEC §7,
 * paper sec. 4.4, Figs. 13-14). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/load_study.h"
#include "options.h"

typedef struct load_study_ctx {
    mrs_load_study_options o;
    cli_model_opts mo;
    cli_output out;
} load_study_ctx;

_Static_assert(sizeof(mrs_lin_hysteresis) == sizeof(int), "--linear-hysteresis stores an int");

static void init(void *ctx, const void *user)
{
    (void)user;
    load_study_ctx *x = ctx;
    mrs_load_study_options_default(&x->o);
    cli_output_default(&x->out);
}

/* A short hold: a window that fits, unless the user chose one. */
static mrs_status finish(void *ctx, const cli_parsed *p, size_t skip, mrs_error *err)
{
    (void)err;
    mrs_load_study_options *o = &((load_study_ctx *)ctx)->o;
    if (o->sim.protocol == MRS_PROTOCOL_HOLD && !cli_was_given(p, skip, "window-start") &&
        !cli_was_given(p, skip, "window-length") && o->sim.t_hold < 50.0 && o->sim.t_hold > 2.0)
        o->ident.window_length = o->sim.t_hold - 2.0;
    return MRS_OK;
}

#define CTX(f) offsetof(load_study_ctx, f)

static const cli_word HYSTERESIS[] = {
    {"off", MRS_LIN_HYST_OFF}, {"preyield", MRS_LIN_HYST_PREYIELD}, {NULL, 0}};

static const cli_opt LOAD_ROWS[] = {
    {.kind = CLI_LIST, .name = "mass", .offset = CTX(o.masses), .offset2 = CTX(o.n_masses),
     .max = MRS_LOAD_STUDY_MAX_MASSES, .arg = "KG[,KG...]",
     .help = "loaded body mass(es) [kg] (default 460); a list is a sweep, each mass compared "
             "with the unloaded vehicle"},
    {.kind = CLI_FLAG, .name = "keep-inertia", .offset = CTX(o.scale_inertia), .ival = 0,
     .help = "do not scale I_sp, I_sr with the mass"},
    {0}};

static const cli_opt COMPARISON_ROWS[] = {
    {.kind = CLI_PAIR, .name = "band", .offset = CTX(o.band_lo), .offset2 = CTX(o.band_hi),
     .arg = "LO,HI", .help = "analysed band [Hz] (default 1.2,25)"},
    {.kind = CLI_DOUBLE, .name = "resonance-from", .offset = CTX(o.resonance_lo), .arg = "HZ",
     .help = "lower end of the first-resonance search (default 0.5)"},
    {.kind = CLI_DOUBLE, .name = "resonance-to", .offset = CTX(o.resonance_hi), .arg = "HZ",
     .help = "upper end of the band the first-resonance model is fitted over (default 5; "
             "the first peak of |H| is searched up to the band's end)"},
    {.kind = CLI_DOUBLE, .name = "prominence", .offset = CTX(o.resonance_prominence_db),
     .arg = "DB", .help = "smallest prominence of a resonance (default 3)"},
    {.kind = CLI_DOUBLE, .name = "coherence-min", .offset = CTX(o.coherence_min), .arg = "X",
     .help = "report coherence drops below X (default 0.9)"},
    {.kind = CLI_FLAG, .name = "linear-only", .offset = CTX(o.experiment), .ival = 0,
     .help = "only the linearised model, no simulation"},
    {.kind = CLI_CHOICE, .name = "linear-hysteresis", .offset = CTX(o.linear_hysteresis),
     .arg = "off|preyield", .words = HYSTERESIS,
     .help = "rear dampers of the linearised model: viscous part only (default) or with the "
             "pre-yield spring"},
    {0}};

static const cli_opt DETAIL_ROWS[] = {
    {.kind = CLI_FLAG, .name = "no-ident-outputs", .offset = CTX(out.oo.details), .ival = 0,
     .help = "do not write DIR/ident_*/"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Load:", LOAD_ROWS, 0, NULL, NULL},
    {"Comparison:", COMPARISON_ROWS, 0, NULL, NULL},
    {"Experiment (as 'mrsusp simulate' and 'mrsusp identify'):", CLI_SIM_PROTOCOL, CTX(o.sim),
     "protocol hold f-hold", NULL},
    {NULL, CLI_SIM_CURRENTS, CTX(o.sim), "config current-mean current-std seed", NULL},
    {NULL, CLI_SIM_SENSORS, CTX(o.sim), "fs", NULL},
    {NULL, CLI_SIM_INTEGRATION, CTX(o.sim), "integrator substeps", NULL},
    {NULL, CLI_WINDOW, CTX(o.ident), NULL, NULL},
    {NULL, CLI_PIPELINE, CTX(o.ident), "f0 band-halfwidth",
     "The seed is the same for every load. With the hold protocol and a hold under 50 s the "
     "window length defaults to the hold minus 2 s."},
    {"Model:", CLI_MODEL_ROWS, CTX(mo), NULL, "The parameter set is the unloaded vehicle."},
    {"Output:", CLI_OUTPUT, CTX(out), NULL, NULL},
    {NULL, DETAIL_ROWS, 0, NULL, CLI_OUTPUT_NOTE},
    {0}};

const cli_command CLI_LOAD_STUDY = {
    .name = "load-study",
    .usage = "load-study -o DIR [--mass 460[,KG...]] [options]",
    .about =
        "Effect of the vehicle load on the control-related paths H_r, H_l (SPEC §7,\n"
        "paper sec. 4.4). The unloaded body is the parameter set (m_s = 300 kg by\n"
        "default); each loaded case sets m_s to a loaded mass and scales I_sp and I_sr\n"
        "by the same ratio. As in the paper the paths come from simulating the\n"
        "identification experiment (paper protocol, current configuration 2, the same\n"
        "seed for every load) and running the identification pipeline; beside them the\n"
        "noise-free paths of the linearised model. Compared over the analysed band\n"
        "(1.2-25 Hz without the removed harmonic bands and ill-conditioned bins): first\n"
        "resonances, the median magnitude ratio |H_loaded|/|H_unloaded| (vs\n"
        "m_unloaded/m_loaded), the largest phase change and where, the phase change at\n"
        "the loaded first resonance, and the FxLMS condition |phase change| < 90 deg at\n"
        "every analysed frequency.\n\n"
        "Writes DIR/summary.json (keys: first_resonance_hz {unloaded, loaded: [right,\n"
        "left]}, magnitude_ratio, mass_ratio, inverse_mass_ratio,\n"
        "max_abs_phase_change_deg, max_abs_phase_change_at_hz,\n"
        "phase_change_at_loaded_resonance_deg, fxlms_condition_met, coherence_drops,\n"
        "notes; the same under linear_model; every mass under per_mass),\n"
        "DIR/paths_experiment.csv, DIR/paths_linear.csv, the figures magnitude\n"
        "(Fig. 13), phase (Fig. 14), phase_change (with the +-90 deg lines) and\n"
        "coherence (.png, .svg, .csv, .gp), the pipeline outputs of each experiment in\n"
        "DIR/ident_unloaded/ and DIR/ident_m<KG>/, DIR/params.cfg, DIR/command.txt.\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(load_study_ctx),
    .init = init,
    .finish = finish,
};

static mrs_status check(void *ctx, void *user, mrs_error *err)
{
    return mrs_load_study_options_validate(&((load_study_ctx *)ctx)->o, user, err);
}

static void warn_experiment(const mrs_load_study_result *res)
{
    for (size_t c = 0; res->has_experiment && c <= res->n_masses; c++) {
        const mrs_load_paths *pa = c == 0 ? &res->exp_unloaded : &res->exp_loaded[c - 1];
        /* the identification's own warnings (a window too short for the
         * band, ...): the verdicts rest on it */
        for (size_t k = 0; pa->ident && k < pa->ident->n_warnings; k++)
            cli_warn("load-study", "m_s = %g kg: %s", pa->m_s, pa->ident->warnings[k]);
        for (size_t k = 0; k < MRS_SENS_COUNT; k++)
            if (pa->sim_report.clipped[k])
                cli_warn("load-study",
                         "m_s = %g kg: %zu samples of sensor channel %s clipped at its range",
                         pa->m_s, pa->sim_report.clipped[k], mrs_sim_sensor_name(k));
        for (int k = 0; k < 2; k++)
            if (pa->sim_report.lifted[k])
                cli_warn("load-study", "m_s = %g kg: the %s tire lifted off in %zu samples",
                         pa->m_s, mrs_corner_name((size_t)k), pa->sim_report.lifted[k]);
    }
}

static int run(load_study_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "load-study";
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    if (check(x, &p, &err))
        return cli_settings_error(P, NULL, check, &p, &err);
    mrs_output_dir *od = NULL;
    int rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (rc)
        return rc;
    mrs_progress cb = {cli_progress, (void *)"load-study"};
    mrs_load_study_result *res = NULL;
    mrs_status st = mrs_load_study_run(&p, &x->o, &cb, &res, &err);
    cli_progress_done();
    char *cl = cli_command_line(argc, argv);
    mrs_output_options oo = cli_output_writer_options(&x->out, cl);
    if (!st)
        st = mrs_load_study_write(res, mrs_output_dir_path(od), &oo, &err);
    if (st)
        rc = cli_output_fail(cmd, od, &err);
    else
        rc = cli_output_close(cmd, &x->out, od, argc, argv, &p, 0);
    if (!rc)
        warn_experiment(res);
    mrs_free(cl);
    mrs_load_study_result_free(res);
    return rc;
}

int mrs_cmd_load_study(int argc, char **argv)
{
    load_study_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp load-study: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_LOAD_STUDY, argc, argv, x, &P);
    if (!rc)
        rc = run(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
