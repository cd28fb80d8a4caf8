/* mrsusp reproduce: the paper end to end with the reproduction report (SPEC §9). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/reproduce.h"
#include "options.h"

typedef struct reproduce_ctx {
    mrs_reproduce_options o;
    int no_recordings, no_fit, no_load, no_damper, no_control;
    cli_model_opts mo;
    cli_output out;
} reproduce_ctx;

#define RCTX(f) offsetof(reproduce_ctx, f)

static const cli_opt ROWS[] = {
    {.kind = CLI_FLAG, .name = "quick", .offset = RCTX(o.quick), .ival = 1,
     .help = "shortened chain (2 kHz, 30 s runs, 20 s windows, shorter fit): every figure and "
             "number in under a minute, indicative only"},
    {.kind = CLI_ULONG, .name = "seed", .offset = RCTX(o.seed), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 0, .hi = 2147483647.0,
     .help = "base seed (default 1; case k uses N + k)"},
    {.kind = CLI_FLAG, .name = "no-recordings", .offset = RCTX(no_recordings), .ival = 1,
     .help = "do not keep the recordings (.mat, 144 MB each in a full run)"},
    {.kind = CLI_FLAG, .name = "compress", .offset = RCTX(o.compress_recordings), .ival = 1,
     .help = "zlib-compress the kept recordings: a third smaller (98 MB), but a full run takes "
             "about 1.7 times as long"},
    {.kind = CLI_FLAG, .name = "no-fit", .offset = RCTX(no_fit), .ival = 1,
     .help = "skip the model fit (Fig. 12)"},
    {.kind = CLI_FLAG, .name = "no-load-study", .offset = RCTX(no_load), .ival = 1,
     .help = "skip the load study (Figs. 13, 14)"},
    {.kind = CLI_FLAG, .name = "no-damper", .offset = RCTX(no_damper), .ival = 1,
     .help = "skip the damper figures (Figs. 4, 8)"},
    {.kind = CLI_FLAG, .name = "no-control", .offset = RCTX(no_control), .ival = 1,
     .help = "skip the closed-loop control study (beyond the paper)"},
    {0}};

/* -o with a default (the README's main job writes out/paper). */
static const cli_opt OUT_ROWS[] = {
    {.kind = CLI_STRING, .short_name = 'o', .offset = offsetof(cli_output, dir), .arg = "DIR",
     .help = "output folder (default out/paper)"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Run:", ROWS, 0, NULL, NULL},
    {"Model:", CLI_MODEL_ROWS, RCTX(mo), NULL, NULL},
    {"Output:", OUT_ROWS, RCTX(out), NULL, NULL},
    {NULL, CLI_OUTPUT, RCTX(out), "no-figures no-render force",
     "DIR appears only when everything is written; an existing DIR is replaced only with "
     "--force, and only if mrsusp wrote it. The figures are drawn after the numbers, then the "
     "report links "
     "those that exist. A gnuplot that is missing or fails is one warning; the run still "
     "succeeds (--no-render skips drawing)."},
    {0}};

static void init(void *ctx, const void *user)
{
    (void)user;
    reproduce_ctx *x = ctx;
    mrs_reproduce_options_default(&x->o);
    cli_output_default(&x->out);
    x->out.dir = "out/paper";
}

const cli_command CLI_REPRODUCE = {
    .name = "reproduce",
    .usage = "reproduce [-o DIR] [--quick] [options]",
    .about = "Run the whole paper (Krauze 2023) with built-in defaults and write a report\n"
             "that sets every reported quantity beside the paper's value (SPEC §9):\n"
             "  * the constant-current case (0.36 A) and the current configurations 1-4\n"
             "    (0.12/0.08, 0.36/0.15, 0.59/0.24, 0.78/0.32 A) simulated with the paper's\n"
             "    protocol and identified by the one pipeline (as 'simulate' + 'identify');\n"
             "  * the correlation table, coherence and |H| per configuration (Figs. 10, 11),\n"
             "    the force time series (Fig. 7), the model fit on configuration 2 (Fig. 12),\n"
             "    the load study (Figs. 13, 14) and the damper figures (Figs. 4, 8);\n"
             "  * beyond the paper: config 2's identified paths in closed loop (as 'mrsusp\n"
             "    control --frf DIR/config2/ident/frf.csv'): the passive sweep, Skyhook,\n"
             "    groundhook, ADD and FxLMS compared, and the 90 deg claim tested.\n\n"
             "Writes DIR/report.md (and report.html): the side-by-side table (quantity,\n"
             "paper, mrsusp, difference, note) and the figures; DIR/summary.json with the\n"
             "same numbers; DIR/params.cfg and DIR/command.txt; one folder per case\n"
             "(DIR/config2/recording.mat, DIR/config2/ident/frf.csv, ...), DIR/fit/,\n"
             "DIR/load_study/, DIR/control/ and DIR/figures/.\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(reproduce_ctx),
    .init = init,
};

typedef struct report_job {
    const mrs_reproduce_result *res;
    const char *command;
} report_job;

/* The report, once the figures it links are drawn. */
static mrs_status write_report(void *user, const char *dir, mrs_error *err)
{
    const report_job *j = user;
    return mrs_reproduce_write_report(j->res, dir, j->command, err);
}

static int run(reproduce_ctx *x, int argc, char **argv)
{
    const char *cmd = "reproduce";
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    x->o.keep_recordings = !x->no_recordings;
    x->o.fit = !x->no_fit;
    x->o.load_study = !x->no_load;
    x->o.damper = !x->no_damper;
    x->o.control = !x->no_control;
    x->o.render = 0; /* drawn all at once at the end, in parallel */
    mrs_output_dir *od = NULL;
    int rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (rc)
        return rc;
    char *cl = cli_command_line(argc, argv);
    x->o.command = cl;
    x->o.progress.fn = cli_progress;
    x->o.progress.user = (void *)"reproduce";
    mrs_reproduce_result *res = NULL;
    mrs_status st = mrs_reproduce_run(&p, &x->o, mrs_output_dir_path(od), &res, &err);
    cli_progress_done();
    if (st) {
        rc = cli_output_fail(cmd, od, &err);
    } else {
        report_job job = {res, cl};
        rc = cli_output_close_after(cmd, &x->out, od, argc, argv, &p, 0, write_report, &job);
    }
    if (!rc) {
        printf("report: %s/report.md (%.1f s%s)\n", x->out.dir, mrs_reproduce_result_time(res),
               x->o.quick ? ", quick" : "");
        const size_t nn = mrs_reproduce_result_note_count(res);
        if (nn)
            printf("%zu notes in the report (skipped steps, warnings)\n", nn);
    }
    mrs_reproduce_result_free(res);
    mrs_free(cl);
    return rc;
}

int mrs_cmd_reproduce(int argc, char **argv)
{
    reproduce_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp reproduce: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_REPRODUCE, argc, argv, x, &P);
    if (!rc)
        rc = run(x, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
