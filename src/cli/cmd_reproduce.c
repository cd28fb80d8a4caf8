/* mrsusp reproduce: the paper end to end with the reproduction report (issue 5). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/reproduce.h"

static const char *const HELP =
    "usage: mrsusp reproduce [-o DIR] [--quick] [options]\n\n"
    "Run the whole paper (Krauze 2023) with built-in defaults and write a report that\n"
    "sets every reported quantity beside the paper's value (SPEC §9):\n"
    "  - the constant-current case (0.36 A) and the current configurations 1-4\n"
    "    (0.12/0.08, 0.36/0.15, 0.59/0.24, 0.78/0.32 A) simulated with the paper's\n"
    "    protocol and identified by the one pipeline (as 'simulate' + 'identify');\n"
    "  - the correlation table, coherence and |H| per configuration (Figs. 10, 11),\n"
    "    the force time series (Fig. 7), the model fit on configuration 2 (Fig. 12),\n"
    "    the load study (Figs. 13, 14) and the damper figures (Figs. 4, 8).\n\n"
    "Writes DIR/report.md (and report.html): the side-by-side table (quantity, paper,\n"
    "mrsusp, difference, note) and the figures; DIR/summary.json with the same numbers;\n"
    "DIR/params.cfg and DIR/command.txt; one folder per case (DIR/config2/recording.mat,\n"
    "DIR/config2/ident/frf.csv, ...), DIR/load_study/ and DIR/figures/.\n\n"
    "Options:\n"
    "  -o DIR                output folder (default out/paper; created)\n"
    "  --quick               shortened chain (2 kHz, 30 s runs, 20 s windows, shorter\n"
    "                        fit): every figure and number in under a minute,\n"
    "                        indicative only\n"
    "  --seed N              base seed (default 1; case k uses N + k)\n"
    "  --params FILE         parameter file (see 'mrsusp params')\n"
    "  --set KEY=VALUE       override a parameter (repeatable)\n"
    "  --no-recordings       do not keep the recordings (.mat, ~100 MB each in a full run)\n"
    "  --no-fit, --no-load-study, --no-damper   skip that step\n"
    "  --no-render           write figure data and scripts, do not run gnuplot\n"
    "  -h, --help            this help\n";

enum { O_QUICK = 256, O_SEED, O_PARAMS, O_SET, O_NOREC, O_NOFIT, O_NOLOAD, O_NODAMPER, O_NORENDER };

int mrs_cmd_reproduce(int argc, char **argv)
{
    const char *cmd = "reproduce";
    static const struct option opts[] = {
        {"quick", no_argument, NULL, O_QUICK},
        {"seed", required_argument, NULL, O_SEED},
        {"params", required_argument, NULL, O_PARAMS},
        {"set", required_argument, NULL, O_SET},
        {"no-recordings", no_argument, NULL, O_NOREC},
        {"no-fit", no_argument, NULL, O_NOFIT},
        {"no-load-study", no_argument, NULL, O_NOLOAD},
        {"no-damper", no_argument, NULL, O_NODAMPER},
        {"no-render", no_argument, NULL, O_NORENDER},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    mrs_reproduce_options o;
    mrs_reproduce_options_default(&o);
    cli_model_opts mo = {0};
    const char *outdir = "out/paper";
    long lv;
    int rc = 0, c;
    optind = 0;
    opterr = 0;
    while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': outdir = optarg; break;
        case 'h': fputs(HELP, stdout); return CLI_EXIT_OK;
        case O_QUICK: o.quick = 1; break;
        case O_SEED:
            rc = cli_parse_long(cmd, "--seed", optarg, 0, 2147483647L, &lv);
            o.seed = (unsigned long)lv;
            break;
        case O_PARAMS:
        case O_SET: rc = cli_model_opts_add(cmd, &mo, optarg, c == O_PARAMS); break;
        case O_NOREC: o.keep_recordings = 0; break;
        case O_NOFIT: o.fit = 0; break;
        case O_NOLOAD: o.load_study = 0; break;
        case O_NODAMPER: o.damper = 0; break;
        case O_NORENDER: o.render = 0; break;
        default: return cli_option_error(cmd, c, argv); /* ':' or unknown */
        }
        if (rc)
            return rc;
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!*outdir)
        return cli_usage_error(cmd, "-o: empty folder name");

    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&mo, &p, &err))
        return cli_fail(cmd, &err);
    if (cli_make_dir(outdir, &err))
        return cli_fail(cmd, &err);
    /* The run information first: an unwritable folder fails before minutes of work. */
    if (cli_write_run_info(outdir, argc, argv, &p, &err))
        return cli_fail(cmd, &err);
    char *cl = cli_command_line(argc, argv);
    o.command = cl;
    o.progress.fn = cli_progress;
    o.progress.user = (void *)"reproduce";
    cli_install_signals();

    mrs_reproduce_result *res = NULL;
    mrs_status st = mrs_reproduce_run(&p, &o, outdir, &res, &err);
    cli_progress_done();
    if (!st)
        st = mrs_reproduce_write_report(res, outdir, cl, &err);
    int code = CLI_EXIT_OK;
    if (st) {
        code = cli_fail(cmd, &err);
    } else {
        printf("report: %s/report.md (%.1f s%s)\n", outdir, mrs_reproduce_result_time(res),
               o.quick ? ", quick" : "");
        const size_t nn = mrs_reproduce_result_note_count(res);
        if (nn)
            printf("%zu notes in the report (skipped steps, warnings)\n", nn);
    }
    mrs_reproduce_result_free(res);
    mrs_free(cl);
    return code;
}
