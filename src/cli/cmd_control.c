/* mrsusp control: the identified paths feeding semi-active controllers in
 * closed loop on the simulator (SPEC §10): the whole chain of
 * control_study.h with built-in defaults. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/control_study.h"
#include "options.h"

typedef struct control_ctx {
    mrs_control_study_options o;
    cli_model_opts mo;
    cli_output out;
} control_ctx;

#define CCTX(f) offsetof(control_ctx, f)
#define CO(f) offsetof(mrs_controller_config, f)
_Static_assert(sizeof(mrs_fxlms_frequency) == sizeof(int), "--reference stores an int");

static mrs_status call_scenario(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_error e;
    mrs_error_clear(&e);
    if (mrs_scenario_parse(arg, &((mrs_control_scenario *)base)->kind, &e))
        return cli_refused(o, &e, err);
    return MRS_OK;
}

static mrs_status call_harmonics(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_controller_config *c = base;
    char l[32];
    size_t n = 0;
    const char *s = arg;
    while (*s) {
        char *end;
        const long h = strtol(s, &end, 10);
        if (end == s || h < 1 || h > 50 || n >= MRS_FXLMS_MAX_HARMONICS)
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s '%s': up to %d whole numbers in 1..50, comma-separated",
                                 cli_opt_label(o, l, sizeof l), arg, MRS_FXLMS_MAX_HARMONICS);
        c->harmonics[n++] = (unsigned)h;
        s = *end == ',' ? end + 1 : end;
        if (*end && *end != ',')
            return mrs_error_set(err, MRS_EINVAL, "%s '%s': not a list of whole numbers",
                                 cli_opt_label(o, l, sizeof l), arg);
    }
    if (!n)
        return mrs_error_set(err, MRS_EINVAL, "%s: empty list", cli_opt_label(o, l, sizeof l));
    c->n_harmonics = n;
    return MRS_OK;
}

static const cli_opt STUDY_ROWS[] = {
    {.kind = CLI_STRING, .name = "frf", .offset = CCTX(o.frf_path), .arg = "FILE",
     .help = "the paths from a measured frf.csv (inputs F_mr_fr, F_mr_fl or its first two) "
             "instead of the simulated identification experiment"},
    {.kind = CLI_STRING, .name = "controllers", .offset = CCTX(o.controllers), .arg = "LIST",
     .help = "controllers to run: passive, skyhook_onoff, skyhook, groundhook, add, fxlms, "
             "fxlms_broadband (default: all that apply)"},
    {.kind = CLI_DOUBLE, .name = "passive-step", .offset = CCTX(o.passive_step), .arg = "A",
     .help = "step of the passive sweep (default 0.1)"},
    {.kind = CLI_DOUBLE, .name = "loaded-mass", .offset = CCTX(o.loaded_mass), .arg = "KG",
     .help = "robustness: body mass of the loaded car (default 460; 0: no loaded runs)"},
    {.kind = CLI_UINT, .name = "delayed-model", .offset = CCTX(o.delayed_samples), .arg = "N",
     .help = "robustness: extra delay of the wrong model [controller samples] (default: the "
             "smallest beyond 120 deg at the road fundamental)"},
    {.kind = CLI_DOUBLE, .name = "linear-duration", .offset = CCTX(o.linear_duration),
     .arg = "S", .help = "robustness runs on the linearised car (default 30; 0: none)"},
    {.kind = CLI_DOUBLE, .name = "record-fs", .offset = CCTX(o.record_fs), .arg = "HZ",
     .help = "rate of the written recordings (default 2000; 0: the plant rate)"},
    {0}};

static const cli_opt SCENARIO_ROWS[] = {
    {.kind = CLI_CALL, .name = "scenario", .arg = "hold|sweep|multitone|random",
     .call = call_scenario,
     .help = "hold (default): the paper's station hold at 12 Hz with the synchronisation "
             "slow-downs; sweep: exciter frequency swept; multitone, random: a given "
             "exciter displacement"},
    {.kind = CLI_DOUBLE, .name = "duration", .offset = offsetof(mrs_control_scenario, duration),
     .arg = "S", .help = "length of each run (default 40; metrics over the second half)"},
    {.kind = CLI_PAIR, .name = "sweep", .offset = offsetof(mrs_control_scenario, sweep_f0),
     .offset2 = offsetof(mrs_control_scenario, sweep_f1), .arg = "F0,F1",
     .help = "sweep: from F0 to F1 [Hz] (default 5,20)"},
    {.kind = CLI_LIST, .name = "tones", .offset = offsetof(mrs_control_scenario, tones),
     .offset2 = offsetof(mrs_control_scenario, n_tones), .max = MRS_SCENARIO_MAX_TONES,
     .arg = "HZ[,HZ...]", .help = "multitone: frequencies (default 2,5,8,12)"},
    {.kind = CLI_DOUBLE, .name = "road-rms", .offset = offsetof(mrs_control_scenario, road_rms),
     .arg = "M", .help = "multitone, random: RMS displacement per exciter (default 0.001)"},
    {.kind = CLI_PAIR, .name = "road-band", .offset = offsetof(mrs_control_scenario, road_band),
     .offset2 = offsetof(mrs_control_scenario, road_band) + sizeof(double), .arg = "LO,HI",
     .help = "random: band [Hz] (default 0.5,20)"},
    {.kind = CLI_ULONG, .name = "road-seed", .offset = offsetof(mrs_control_scenario, seed),
     .arg = "N", .check = CLI_MIN | CLI_MAX, .lo = 0, .hi = 2147483647.0,
     .help = "seed of the random road and tone phases (default 1)"},
    {0}};

static const cli_opt LAW_ROWS[] = {
    {.kind = CLI_DOUBLE, .name = "mu", .offset = CO(mu), .arg = "X",
     .help = "FxLMS normalised step size (default 0.002; the linearised-car runs use 0.02)"},
    {.kind = CLI_DOUBLE, .name = "leakage", .offset = CO(leakage), .arg = "X",
     .help = "FxLMS leakage per update (default 1e-3, the anti-windup of the clipped requests; the linearised-car runs use 1e-4)"},
    {.kind = CLI_CALL, .name = "harmonics", .arg = "K[,K...]", .call = call_harmonics,
     .help = "narrowband FxLMS: harmonics of the road fundamental (default 1,2,3)"},
    {.kind = CLI_CHOICE, .name = "reference", .offset = CO(freq_source), .arg = "exciter|track",
     .words = (const cli_word[]){{"exciter", MRS_FXLMS_FREQ_EXCITER},
                                 {"track", MRS_FXLMS_FREQ_TRACK},
                                 {NULL, 0}},
     .help = "narrowband FxLMS: phase from the exciter-frequency channels (default) or "
             "tracked from the road displacement"},
    {.kind = CLI_SIZE, .name = "taps", .offset = CO(taps), .arg = "N",
     .help = "broadband FxLMS: FIR taps per damper and reference (default 48)"},
    {.kind = CLI_DOUBLE, .name = "f-max", .offset = CO(F_max), .arg = "N",
     .help = "FxLMS: limit of the asked force (default 3000)"},
    {.kind = CLI_DOUBLE, .name = "c-sky", .offset = CO(c_sky), .arg = "NS/M",
     .help = "Skyhook gain (default 4000)"},
    {.kind = CLI_DOUBLE, .name = "c-ground", .offset = CO(c_ground), .arg = "NS/M",
     .help = "groundhook gain (default 4000)"},
    {.kind = CLI_DOUBLE, .name = "bias", .offset = CO(i_min), .arg = "A",
     .help = "lowest current any law commands (a bias current; default 0)"},
    {.kind = CLI_DOUBLE, .name = "i-max", .offset = CO(i_max), .arg = "A",
     .help = "highest current (default 1.4)"},
    {.kind = CLI_FLAG, .name = "ideal-states", .offset = CO(ideal_states), .ival = 1,
     .help = "give the laws the true velocities instead of the estimates (comparison only)"},
    {0}};

static const cli_opt LOOP_ROWS[] = {
    {.kind = CLI_DOUBLE, .name = "tau", .offset = offsetof(mrs_control_loop_options, tau_driver),
     .arg = "S", .help = "current-driver time constant (default 0.005)"},
    {.kind = CLI_DOUBLE, .name = "i-rear", .offset = offsetof(mrs_control_loop_options, i_rear),
     .arg = "A", .help = "rear damper currents (default 0)"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Study:", STUDY_ROWS, 0, NULL, NULL},
    {"Identification experiment (without --frf; as 'mrsusp simulate'):", CLI_SIM_CURRENTS,
     CCTX(o.ident_sim), "config current-mean current-std seed", NULL},
    {"Path models (as 'mrsusp spath'):", CLI_SPATH_ROWS, CCTX(o.spath), "fs-c band n-max",
     NULL},
    {"Scenario:", SCENARIO_ROWS, CCTX(o.scenario), NULL, NULL},
    {NULL, CLI_SIM_PROTOCOL, CCTX(o.scenario.sim),
     "f-hold hold-ramp phase-offset sync-dip sync-duration sync-period", NULL},
    {NULL, CLI_SIM_INTEGRATION, CCTX(o.scenario.sim), "integrator", NULL},
    {"Controllers:", LAW_ROWS, CCTX(o.controller), NULL, NULL},
    {NULL, LOOP_ROWS, CCTX(o.loop), NULL, NULL},
    {"Model:", CLI_MODEL_ROWS, CCTX(mo), NULL, "The design parameters; also the plant of every "
                                              "run except the loaded one."},
    {"Output:", CLI_OUTPUT, CCTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

static void init(void *ctx, const void *user)
{
    (void)user;
    control_ctx *x = ctx;
    mrs_control_study_options_default(&x->o);
    cli_output_default(&x->out);
}

const cli_command CLI_CONTROL = {
    .name = "control",
    .usage = "control -o DIR [--frf FILE] [--scenario S] [options]",
    .about = "The identified paths feeding semi-active controllers in closed loop (SPEC §10).\n"
             "With no other option: the paper's config-2 experiment simulated and identified\n"
             "(or --frf from a measured car), IIR models of H_r, H_l fitted at 500 Hz, and\n"
             "every law run on the station hold - a passive sweep of constant currents,\n"
             "on-off and continuous Skyhook, groundhook, ADD, narrowband and broadband FxLMS\n"
             "(desired force -> current through the inverse Bouc-Wen model; a request that\n"
             "would need energy gets the lowest current) - with the plant at 10 kHz and the\n"
             "controllers at 500 Hz. Robustness: the FxLMS designed on the unloaded car on\n"
             "the loaded one, and with a model delayed past 90 deg of phase error; the same\n"
             "on the linearised car with an active actuator.\n\n"
             "Writes DIR/summary.json (controllers keyed by name: rms_a_sf, rms_a_sf_wk (ISO\n"
             "2631-1 Wk), harmonic_a_sf, rms_deflection_fr, rms_tire_force_fr, i_min, i_max,\n"
             "converged, wk_vs_passive_db, ...; passive_sweep; paths; robustness; linear_car;\n"
             "verdict), DIR/<controller>/recording.mat (SPEC §11 channels, readable by\n"
             "'mrsusp identify'), DIR/spath/ (the models, their errors and the FRF they fit),\n"
             "DIR/identification/ (without --frf), and the figures psd, running_rms,\n"
             "currents, weights.\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(control_ctx),
    .init = init,
};

static mrs_status check_options(void *ctx, void *user, mrs_error *err)
{
    return mrs_control_study_options_validate(user, &((control_ctx *)ctx)->o, err);
}

static int run(control_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    /* with --frf there is no identification experiment: its options would
     * be ignored without a word */
    for (size_t k = 0; x->o.frf_path && k < P->n_given; k++)
        if (P->given[k].base == CCTX(o.ident_sim)) {
            char l[64];
            return cli_usage_error("control",
                                   "%s is an option of the identification experiment, which "
                                   "--frf replaces",
                                   cli_opt_label(P->given[k].opt, l, sizeof l));
        }
    const char *cmd = "control";
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    if (check_options(x, &p, &err)) /* naming the options given, before anything runs */
        return cli_settings_error(P, NULL, check_options, &p, &err);
    mrs_output_dir *od = NULL;
    int rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (rc)
        return rc;
    x->o.progress.fn = cli_progress;
    x->o.progress.user = (void *)"control";
    mrs_control_study_result *res = NULL;
    mrs_status st = mrs_control_study_run(&p, &x->o, mrs_output_dir_path(od), &res, &err);
    cli_progress_done();
    if (st == MRS_EINVAL) {
        mrs_output_dir_destroy(od);
        return cli_usage_error(cmd, "%s", err.msg);
    }
    char *cl = cli_command_line(argc, argv);
    const mrs_output_options oo = cli_output_writer_options(&x->out, cl);
    if (!st)
        st = mrs_control_study_write(res, mrs_output_dir_path(od), &oo, &err);
    rc = st ? cli_output_fail(cmd, od, &err)
            : cli_output_close(cmd, &x->out, od, argc, argv, &p, 0);
    if (!rc)
        printf("control: %s/summary.json (%.1f s)\n", x->out.dir, res->time_s);
    mrs_control_study_result_free(res);
    mrs_free(cl);
    return rc;
}

int mrs_cmd_control(int argc, char **argv)
{
    control_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp control: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_CONTROL, argc, argv, x, &P);
    if (!rc)
        rc = run(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
