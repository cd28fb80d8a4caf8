/* mrsusp sweep: its option table, help and the settings the options
 * fill (the run is cmd_sweep.c). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/plot.h"
#include "mrsusp/sweep.h"
#include "sweep_options.h"

static void init(void *ctx, const void *user)
{
    (void)user;
    sweep_ctx *x = ctx;
    cli_output_default(&x->out);
}

#define CTX(f) offsetof(sweep_ctx, f)

static const cli_opt RUN_ROWS[] = {
    {.kind = CLI_STRING, .short_name = 'o', .offset = CTX(dir), .arg = "DIR",
     .help = "the study's folder: new, empty, or one this sweep wrote (then only the cases "
             "not complete run)"},
    {.kind = CLI_UINT, .name = "jobs", .offset = CTX(jobs), .arg = "N", .check = CLI_MIN | CLI_MAX,
     .lo = 1, .hi = 1024,
     .help = "worker threads (default: every CPU this process may use; under MPI 1 per "
             "rank)"},
    {.kind = CLI_FLAG, .name = "mpi", .offset = CTX(mpi), .ival = 1,
     .help = "MPI mode even when no launcher is seen (mpirun, mpiexec and srun are seen)"},
    {.kind = CLI_FLAG, .name = "gather", .offset = CTX(gather), .ival = 1,
     .help = "run no case: gather what DIR holds into results.csv (the rest pending)"},
    {.kind = CLI_FLAG, .name = "list", .offset = CTX(list), .ival = 1,
     .help = "print the cases (id, seed, varied values) as CSV and stop"},
    {.kind = CLI_STRING, .name = "outputs", .offset = CTX(outputs), .arg = "KIND",
     .help = "print the key paths a kind's summary.json holds (the figures of merit it can "
             "give) and stop"},
    {0}};

static const cli_opt FORCE_ROWS[] = {
    {.kind = CLI_FLAG, .name = "force", .offset = CTX(out.force), .ival = 1,
     .help = "run again the cases whose folder another study made (refused otherwise)"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Running:", RUN_ROWS, 0, NULL,
     "Under MPI (mpirun -np N mrsusp sweep ...) rank 0 hands the cases out one at a time and "
     "writes the results; DIR must be on a file system every rank sees."},
    {"Output:", CLI_OUTPUT, CTX(out), "no-figures no-render", NULL},
    {NULL, FORCE_ROWS, 0, NULL,
     "The study's figures are drawn last, by gnuplot, from DIR/figures/*.csv and *.gp; when "
     "gnuplot is missing or fails the data and scripts stay, one warning names --no-render, "
     "and the exit status stays 0."},
    {0}};

const cli_command CLI_SWEEP = {
    .name = "sweep",
    .usage = "sweep STUDY.cfg -o DIR [--jobs N] [options]\n"
             "       mpirun -np N mrsusp sweep STUDY.cfg -o DIR\n"
             "       mrsusp sweep --outputs identify|load-study|control",
    .about =
        "Run a parameter study or a Monte Carlo study: the study file (libconfig, like\n"
        "a parameter file) names the kind of case (identify: simulate the experiment\n"
        "and identify the paths; load-study; control: the closed loop), the base\n"
        "settings, the varied keys as a grid (lists, ranges) and/or random draws, and\n"
        "the figures of merit to collect from each case's summary.json by key path.\n"
        "Every case runs through the library into DIR/cases/<id>/ with a seed derived\n"
        "from the study seed and the case number only, so its result does not depend\n"
        "on how many processes ran or in which order. A case folder appears only when\n"
        "the case is complete: a sweep stopped by Ctrl-C (exit 130), killed or lost\n"
        "with its node is finished by running the same command again. A failing case\n"
        "is recorded with its error and does not stop the others.\n\n"
        "Writes DIR/results.csv (id, seed, the varied values, the figures of merit,\n"
        "status, error: the same bytes however the sweep ran), DIR/times.csv (wall\n"
        "time and worker of each case), DIR/summary.json (counts, statistics of each\n"
        "figure of merit, failures), DIR/figures/ (each figure of merit against each\n"
        "varied key) and, for identify studies whose cases differ only in their\n"
        "seeds, DIR/frf_band.csv and its figure: per frequency the mean and the\n"
        "5-95 % band of |H| and arg H. The study file's keys are in the README and\n"
        "in mrsusp/sweep.h; examples in share/doc/mrsusp/examples/sweep/ where mrsusp\n"
        "is installed (examples/sweep/ in its source tree).\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(sweep_ctx),
    .init = init,
    .min_operands = 0,
    .max_operands = 1,
};

