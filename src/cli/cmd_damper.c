/* mrsusp damper loops|modulation|benchmark|fit: the MR damper studies of the
 * paper's sec. 2.3 and 3.3 (SPEC §8), the Noël–Schoukens Bouc–Wen benchmark and
 * fitting the damper model to test data (cmd_damper_fit.c). The studies, their
 * files and figures are the damper module's (damper.h); these commands parse
 * their options (option tables), call it and write a result folder. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/damper.h"
#include "options.h"

/* ---- loops -------------------------------------------------------------------- */

typedef struct loops_ctx {
    size_t samples;
    mrs_damper_sine_case cases[64];
    size_t n_cases;
    cli_model_opts mo;
    cli_output out;
} loops_ctx;

#define LCTX(f) offsetof(loops_ctx, f)

static mrs_status call_case(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    loops_ctx *x = base;
    char l[32];
    double v[3];
    char *end = NULL;
    const char *s = arg;
    size_t k = 0;
    for (; k < 3; k++) {
        v[k] = strtod(s, &end);
        if (end == s || !isfinite(v[k]))
            break;
        s = end;
        if (k < 2 && *s++ != ',')
            break;
    }
    if (k != 3 || *end)
        return mrs_error_set(err, MRS_EINVAL, "%s '%s': needs F_HZ,AMP_M,CURRENT_A",
                             cli_opt_label(o, l, sizeof l), arg);
    if (x->n_cases >= 64)
        return mrs_error_set(err, MRS_EINVAL, "%s: at most 64 cases", cli_opt_label(o, l, sizeof l));
    x->cases[x->n_cases++] = (mrs_damper_sine_case){v[0], v[1], v[2]};
    return MRS_OK;
}

static const cli_opt LOOPS_ROWS[] = {
    {.kind = CLI_CALL, .name = "case", .arg = "F,X,I", .call = call_case,
     .help = "one case: frequency [Hz], amplitude [m], current [A] (repeatable; replaces the "
             "defaults)"},
    {.kind = CLI_SIZE, .name = "samples", .offset = LCTX(samples), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 16, .hi = 1e7,
     .help = "samples per period (default 2000)"},
    {0}};

static const cli_section LOOPS_SECTIONS[] = {
    {"Loops:", LOOPS_ROWS, 0, NULL, NULL},
    {"Model:", CLI_MODEL_ROWS, LCTX(mo), NULL,
     "bw_gamma, bw_lambda, bw_c, bw_n, bw_eps, bw_s and i_max are used."},
    {"Output:", CLI_OUTPUT, LCTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

static void loops_init(void *ctx, const void *user)
{
    (void)user;
    loops_ctx *x = ctx;
    x->samples = 2000;
    cli_output_default(&x->out);
}

const cli_command CLI_DAMPER_LOOPS = {
    .name = "damper loops",
    .usage = "damper loops [--case F,X,I]... [--samples N] [options] -o DIR",
    .about = "Steady-state force-velocity and force-displacement loops of one MR damper\n"
             "(eqs. 7-9) under x(t) = X sin(2 pi f t) at a constant current, integrated with\n"
             "GSL rkf45 (tolerance 1e-10) from rest until periodic. Default cases (Fig. 4):\n"
             "6 Hz / 5 mm at 0, 0.37, 0.5, 0.63, 0.8, 1.15, 1.4 A, and 1.4 A at\n"
             "1.5 Hz / 15 mm, 6 Hz / 5 mm, 20 Hz / 2 mm.\n\n"
             "Writes DIR/loops.csv (phase, then x_k [m], v_k [m/s], F_k [N], p_k per case k),\n"
             "DIR/summary.json (per case frequency_hz, amplitude_m, current_a, peak_force_n,\n"
             "loop_width_mps, force_gap_n, energy_per_cycle_j), the loops_fv and loops_fx\n"
             "figures, DIR/params.cfg, DIR/command.txt. Loop width: the velocity difference\n"
             "between the two branches where the force crosses zero (the force gap at v = 0\n"
             "is 2 gamma p_sat whatever the frequency).\n",
    .sections = LOOPS_SECTIONS,
    .ctx_size = sizeof(loops_ctx),
    .init = loops_init,
};

/* The damper's cases are checked by mrs_damper_sine_loop; the currents here,
 * before the folder exists, against the model's range. */
static int loops_run(void *ctx, const cli_parsed *P, int argc, char **argv)
{
    (void)P;
    loops_ctx *x = ctx;
    const char *cmd = "damper loops";
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    if (x->n_cases == 0)
        x->n_cases = mrs_damper_default_cases(x->cases, 64);
    for (size_t k = 0; k < x->n_cases; k++)
        if (!(x->cases[k].current_a >= 0.0 && x->cases[k].current_a <= p.i_max))
            return cli_usage_error(cmd, "--case %zu: current %g A outside the model's range "
                                   "[0, %g] A", k + 1, x->cases[k].current_a, p.i_max);
    mrs_output_dir *od = NULL;
    int rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (rc)
        return rc;
    char *cl = cli_command_line(argc, argv);
    const mrs_output_options oo = cli_output_writer_options(&x->out, cl);
    mrs_damper_loop *loops = mrs_calloc(x->n_cases, sizeof *loops);
    mrs_status st = loops ? MRS_OK : mrs_error_set(&err, MRS_ENOMEM, "out of memory");
    for (size_t k = 0; k < x->n_cases && !st; k++)
        if ((st = mrs_damper_sine_loop(&p, &x->cases[k], x->samples, &loops[k], &err)))
            mrs_error_prefix(&err, "case %zu: ", k + 1);
    if (!st)
        st = mrs_damper_write_loops(loops, x->n_cases, mrs_output_dir_path(od), &oo, &err);
    for (size_t k = 0; loops && k < x->n_cases; k++)
        mrs_damper_loop_free(&loops[k]);
    mrs_free(loops);
    mrs_free(cl);
    return st ? cli_output_fail(cmd, od, &err)
              : cli_output_close(cmd, &x->out, od, argc, argv, &p, 0);
}

/* ---- dispatch ------------------------------------------------------------------ */

static const char *const HELP =
    "usage: mrsusp damper loops|modulation|benchmark|fit [OPTIONS] -o DIR\n\n"
    "MR damper characteristics of the Bouc-Wen model (paper sec. 2.3, 3.3; SPEC 8):\n"
    "  loops       force-velocity loops under sinusoidal piston motion (Fig. 4)\n"
    "  modulation  PSDs of a randomly modulated damper force (Fig. 8)\n"
    "  benchmark   the Noel-Schoukens Bouc-Wen benchmark (integration check)\n"
    "  fit         fit the damper model to test data (or to synthetic data)\n\n"
    "Each writes a result folder DIR (all or nothing; --force replaces earlier\n"
    "results) with summary.json, CSV data, figures (PNG+SVG with their CSV and\n"
    "gnuplot script, drawn after the numbers), params.cfg and command.txt.\n"
    "`mrsusp damper SUBCOMMAND --help` lists its options.\n";

/* Parse subcommand @p t (argv[1..]) into a new context and run it. */
static int run_sub(const cli_command *t, cli_runner runner, int argc, char **argv)
{
    void *x = mrs_calloc(1, t->ctx_size);
    if (!x) {
        fprintf(stderr, "mrsusp %s: out of memory\n", t->name);
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(t, argc - 1, argv + 1, x, &P);
    if (!rc)
        rc = runner(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}

int mrs_cmd_damper(int argc, char **argv)
{
    if (argc < 2)
        return cli_usage_error("damper", "missing subcommand (loops, modulation, benchmark, "
                               "fit); see mrsusp damper --help");
    if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
        fputs(HELP, stdout);
        return CLI_EXIT_OK;
    }
    mrs_library_init();
    const char *sub = argv[1];
    if (!strcmp(sub, "loops"))
        return run_sub(&CLI_DAMPER_LOOPS, loops_run, argc, argv);
    if (!strcmp(sub, "modulation"))
        return run_sub(&CLI_DAMPER_MODULATION, cli_damper_modulation_run, argc, argv);
    if (!strcmp(sub, "benchmark"))
        return run_sub(&CLI_DAMPER_BENCHMARK, cli_damper_benchmark_run, argc, argv);
    if (!strcmp(sub, "fit"))
        return run_sub(&CLI_DAMPER_FIT, cli_damper_fit_run, argc, argv);
    return cli_usage_error("damper", "unknown subcommand '%s' (loops, modulation, benchmark, fit)",
                           sub);
}
