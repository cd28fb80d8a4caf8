/* mrsusp simulate's options: the context, the option tables and the help
 * (cmd_simulate.c runs the command), and the checks of options that the
 * chosen output or --replay would ignore. */
#include <strings.h>

#include "simulate_options.h"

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
     .help = "CSV: significant digits of the channels (default: 17, exact; the time column "
             "t is always exact)"},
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

/* Non-zero when @p o is a row of the table @p rows (ends with a zero row). */
static int row_of(const cli_opt *o, const cli_opt *rows)
{
    for (const cli_opt *r = rows; r->kind || r->name || r->short_name; r++)
        if (o == r)
            return 1;
    return 0;
}

int cli_simulate_replay_options(const cli_parsed *P)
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
    return 0;
}

int cli_simulate_format_options(const simulate_ctx *x, const char *ext)
{
    const char *cmd = "simulate";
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
    return 0;
}
