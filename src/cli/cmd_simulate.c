/* mrsusp simulate: the identification experiment on the simulator (SPEC §4). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/io.h"
#include "mrsusp/replay.h"
#include "mrsusp/sim.h"
#include "options.h"

typedef struct simulate_ctx {
    mrs_sim_config cfg;
    mrs_io_options io;
    cli_model_opts mo;
    const char *out;
    /* --replay */
    const char *replay;
    cli_recording rec;
    mrs_replay_options ro;
    double zoom[2];
    cli_output of; /* --no-figures, --no-render, --force of the replay's folder */
    int compress; /* --compress */
} simulate_ctx;

static void init(void *ctx, const void *user)
{
    (void)user;
    simulate_ctx *x = ctx;
    mrs_sim_config_default(&x->cfg);
    mrs_io_options_default(&x->io);
    cli_recording_default(&x->rec);
    mrs_replay_options_default(&x->ro);
    x->zoom[0] = -1.0;
    x->zoom[1] = x->ro.zoom_length;
    cli_output_default(&x->of);
}

#define CTX(f) offsetof(simulate_ctx, f)

_Static_assert(sizeof(mrs_mat_version) == sizeof(int), "--mat73 stores an int");

/* The writer has no validate function and 0 means exact: the CLI checks. */
static const cli_opt RECORDING_ROWS[] = {
    {.kind = CLI_INT, .name = "digits", .offset = CTX(io.significant_digits), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 1, .hi = 17,
     .help = "CSV: significant digits of the channels (default: 17, exact; the time column t is always exact)"},
    {.kind = CLI_FLAG, .name = "compress", .offset = CTX(compress), .ival = 1,
     .help = "MAT: compress the v5 file with zlib (a third of the size, several times the "
             "time; default: uncompressed, which MATLAB and scipy read as well)"},
    {.kind = CLI_FLAG, .name = "mat73", .offset = CTX(io.mat_version), .ival = MRS_MAT_V73,
     .help = "MAT: write a v7.3 (HDF5) file instead of v5"},
    {0}};

static const cli_opt OUTPUT_ROWS[] = {
    {.kind = CLI_STRING, .short_name = 'o', .offset = CTX(out), .arg = "REC.csv|REC.mat|DIR",
     .required = 1,
     .help = "output recording (.csv or .mat), written atomically; with --replay a result "
             "folder"},
    {0}};

static const cli_word DRIVES[] = {{"auto", MRS_DRIVE_AUTO},
                                  {"road", MRS_DRIVE_ROAD},
                                  {"estimate", MRS_DRIVE_ESTIMATE},
                                  {"protocol", MRS_DRIVE_PROTOCOL},
                                  {NULL, 0}};

static const cli_opt REPLAY_ROWS[] = {
    {.kind = CLI_STRING, .name = "replay", .offset = CTX(replay), .arg = "REC",
     .help = "run the model with the inputs of recording REC (its currents and road) on its "
             "time axis and compare it with REC channel by channel, into the folder -o DIR"},
    {.kind = CLI_CHOICE, .name = "drive", .offset = CTX(ro.drive.source),
     .arg = "auto|road|estimate|protocol", .words = DRIVES,
     .help = "the model's road: road (REC's z_r_fr, z_r_fl), estimate (phase and amplitude from "
             "z_sa at the given parameters), protocol (eq. 1 from f_exc, v0.1), auto (default: "
             "road when REC has z_r, else estimate)"},
    {.kind = CLI_DOUBLE, .name = "lead-in", .offset = CTX(ro.drive.lead_in), .arg = "S|auto",
     .words = (const cli_word[]){{"auto", -1.0}, {NULL, 0}},
     .help = "lead-in before REC's first sample in phase with its road (default auto: 0 for "
             "mrsusp's own uncut recordings, else 5)"},
    {.kind = CLI_DOUBLE, .name = "skip", .offset = CTX(ro.skip), .arg = "S",
     .help = "leave the first S seconds out of the comparison (default 0)"},
    {.kind = CLI_PAIR, .name = "zoom", .offset = CTX(zoom[0]), .offset2 = CTX(zoom[1]),
     .arg = "START,LEN", .help = "the zoomed overlay [s] (default: 0.5 s in the middle)"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Protocol:", CLI_SIM_PROTOCOL, CTX(cfg), NULL, NULL},
    {"Control currents (front dampers; rear passive):", CLI_SIM_CURRENTS, CTX(cfg), NULL, NULL},
    {"Integration (SPEC §3.10):", CLI_SIM_INTEGRATION, CTX(cfg), NULL, NULL},
    {"Sensors and recording:", CLI_SIM_SENSORS, CTX(cfg), NULL, NULL},
    {NULL, RECORDING_ROWS, 0, NULL, NULL},
    {"Replay (time-domain validation of a model against a recording):", REPLAY_ROWS, 0, NULL,
     NULL},
    {NULL, CLI_RECORDING, CTX(rec), "map map-file units keep-units delimiter decimal nan split-matrix",
     "--map and --map-file name REC's channels (its sample rate from the file: fs metadata or "
     "its time column). The integration options apply to the replay; a "
     "recording mrsusp simulated replays with its own integrator and settle time. Writes "
     "DIR/recording.mat (the simulated channels on REC's time axis), DIR/comparison.json and "
     "comparison.csv (per channel present in both: offset, rms_residual, nrmse, "
     "correlation, max_abs_residual), the figures replay and replay_zoom (measured vs "
     "simulated), DIR/params.cfg and DIR/command.txt."},
    {NULL, CLI_OUTPUT, CTX(of), "no-figures no-render force", NULL},
    {"Model:", CLI_MODEL_ROWS, CTX(mo), NULL, NULL},
    {"Output:", OUTPUT_ROWS, 0, NULL, NULL},
    {0}};

const cli_command CLI_SIMULATE = {
    .name = "simulate",
    .usage = "simulate -o REC.csv|REC.mat [options]\n"
             "       mrsusp simulate --replay REC -o DIR [--params FILE] [options]",
    .about =
        "Simulate the identification experiment of the paper (SPEC §4): the 24-state\n"
        "vehicle with four Bouc-Wen MR dampers on the diagnostic station, settled under\n"
        "gravity, driven by the exciter protocol and random front currents, sampled by\n"
        "the sensors. The recording (CSV or MAT by the extension) holds every channel\n"
        "of SPEC §11 with units, and as metadata the sample rate, the seed, the\n"
        "protocol and every parameter, so the run can be repeated exactly.\n\n"
        "With --replay REC: the model driven by a recording's own inputs (its measured\n"
        "currents and road) and compared with it, the time-domain check beside the\n"
        "fit's |H| (after 'mrsusp fit', --params fit/fitted.cfg shows how much closer\n"
        "the fitted model is, channel by channel).\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(simulate_ctx),
    .init = init,
    .max_operands = 0,
};

static mrs_status check(void *ctx, void *user, mrs_error *err)
{
    return mrs_sim_config_validate(&((simulate_ctx *)ctx)->cfg, user, err);
}

static void warn_report(const mrs_sim_report *rep, const mrs_params *p)
{
    for (int k = 0; k < 4; k++)
        if (rep->current_clamped[k])
            cli_warn("simulate",
                     "%zu samples of the %s current were clamped to [0, %g A] (the model's "
                     "range)",
                     rep->current_clamped[k], mrs_corner_name((size_t)k), p->i_max);
    for (size_t k = 0; k < MRS_SENS_COUNT; k++)
        if (rep->clipped[k])
            cli_warn("simulate", "%zu samples of sensor channel %s clipped at its range",
                     rep->clipped[k], mrs_sim_sensor_name(k));
}

/* Non-zero when @p o is a row of the table @p rows (ends with a zero row). */
static int row_of(const cli_opt *o, const cli_opt *rows)
{
    for (const cli_opt *r = rows; r->kind || r->name || r->short_name; r++)
        if (o == r)
            return 1;
    return 0;
}

/* --replay REC -o DIR */
static int run_replay(simulate_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "simulate";
    /* the replay takes its inputs from REC: the protocol, the currents and
     * the sensors of the options would be ignored without a word */
    for (size_t k = 0; k < P->n_given; k++) {
        const cli_opt *o = P->given[k].opt;
        if (row_of(o, CLI_SIM_PROTOCOL) || row_of(o, CLI_SIM_CURRENTS) ||
            row_of(o, CLI_SIM_SENSORS) || row_of(o, RECORDING_ROWS)) {
            char l[64];
            return cli_usage_error(cmd,
                                   "%s does not apply to --replay: the protocol, currents and "
                                   "sensors are the recording's (only the model and the "
                                   "integration options are)",
                                   cli_opt_label(o, l, sizeof l));
        }
    }
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    mrs_recording *rec = NULL;
    x->rec.strict_map = 1;
    if (cli_recording_read(&x->rec, x->replay, &rec, &err))
        return cli_fail(cmd, &err);
    x->ro.sim = x->cfg; /* the integration options (the sensors are the model's own) */
    x->ro.zoom_start = x->zoom[0];
    x->ro.zoom_length = x->zoom[1];
    x->ro.progress = (mrs_progress){cli_progress, (void *)"replay"};
    cli_output out = x->of;
    out.dir = x->out;
    mrs_output_dir *od = NULL;
    int rc = cli_output_open(cmd, &out, &od, argc, argv);
    if (rc) {
        mrs_recording_destroy(rec);
        return rc;
    }
    char *cl = cli_command_line(argc, argv);
    mrs_output_options oo = cli_output_writer_options(&out, cl);
    mrs_recording *sim = NULL;
    mrs_replay_result res;
    mrs_status st = mrs_replay_run(rec, &p, &x->ro, &sim, &res, &err);
    cli_progress_done();
    char path[4096];
    if (!st)
        st = mrs_path_join(path, sizeof path, mrs_output_dir_path(od), "recording.mat", &err);
    if (!st)
        st = mrs_recording_set_meta(sim, "command", cl ? cl : "?", &err);
    x->io.progress = (mrs_progress){cli_progress, (void *)"write"};
    if (!st)
        st = mrs_recording_write(sim, path, &x->io, &err);
    cli_progress_done();
    if (!st)
        st = mrs_replay_write(rec, sim, &res, mrs_output_dir_path(od), &oo, &err);
    rc = st ? cli_output_fail(cmd, od, &err) : cli_output_close(cmd, &out, od, argc, argv, &p, 0);
    if (!rc)
        cli_recording_notes(cmd, rec);
    if (!rc && res.drive.source == MRS_DRIVE_ESTIMATE)
        cli_warn(cmd, "%s", res.drive.note);
    /* a zoom the record cannot hold was moved: say where to */
    if (!rc && x->zoom[0] >= 0.0 &&
        (fabs(res.zoom_from - (mrs_recording_t0(rec) + x->zoom[0])) > 1e-9 ||
         res.zoom_to - res.zoom_from < x->zoom[1] - 1e-9))
        cli_warn(cmd, "--zoom %g,%g lies beyond the compared record (%g to %g s): the zoomed "
                 "overlay shows %g to %g s",
                 x->zoom[0], x->zoom[1], res.t_from, res.t_to, res.zoom_from, res.zoom_to);
    mrs_free(cl);
    mrs_replay_result_free(&res);
    mrs_recording_destroy(sim);
    mrs_recording_destroy(rec);
    return rc;
}

static int run(simulate_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "simulate";
    if (x->replay)
        return run_replay(x, P, argc, argv);
    const char *ext = strrchr(x->out, '.');
    if (!ext || (strcasecmp(ext, ".csv") != 0 && strcasecmp(ext, ".mat") != 0))
        return cli_usage_error(cmd, "-o %s: the output must end in .csv or .mat", x->out);
    if (x->compress && x->io.mat_version == MRS_MAT_V73)
        return cli_usage_error(cmd, "--compress is for v5 files; v7.3 (--mat73) is HDF5");
    /* an option for the other format would be ignored without a word */
    const int csv = strcasecmp(ext, ".csv") == 0;
    if (csv && (x->compress || x->io.mat_version == MRS_MAT_V73))
        return cli_usage_error(cmd, "%s is for MAT files; -o %s is CSV",
                               x->compress ? "--compress" : "--mat73", x->out);
    if (!csv && x->io.significant_digits)
        return cli_usage_error(cmd, "--digits is for CSV files; -o %s is MAT (exact doubles)",
                               x->out);
    if (x->compress)
        x->io.mat_version = MRS_MAT_V5;
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    if (check(x, &p, &err))
        return cli_settings_error(P, NULL, check, &p, &err);
    /* Fail on an unwritable destination before a long simulation. */
    mrs_atomic_file *probe = mrs_atomic_file_create(x->out, &err);
    if (!probe)
        return cli_fail(cmd, &err);
    mrs_atomic_file_destroy(probe);

    mrs_progress cb = {cli_progress, (void *)"simulate"};
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    mrs_status st = mrs_sim_run(&p, &x->cfg, &cb, &rec, &rep, &err);
    cli_progress_done();
    char *cl = NULL;
    if (!st)
        st = mrs_params_to_meta(&p, rec, &err);
    if (!st) {
        cl = cli_command_line(argc, argv);
        st = mrs_recording_set_meta(rec, "command", cl ? cl : "?", &err);
    }
    /* The write stops on Ctrl-C too (exit 130, no file). */
    x->io.progress = (mrs_progress){cli_progress, (void *)"write"};
    if (!st)
        st = mrs_recording_write(rec, x->out, &x->io, &err);
    cli_progress_done();
    mrs_free(cl);
    mrs_recording_destroy(rec);
    if (st)
        return cli_fail(cmd, &err);
    warn_report(&rep, &p);
    return CLI_EXIT_OK;
}

int mrs_cmd_simulate(int argc, char **argv)
{
    simulate_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp simulate: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_SIMULATE, argc, argv, x, &P);
    if (!rc)
        rc = run(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
