/* mrsusp sweep: parameter studies and Monte Carlo runs on all cores or under
 * MPI (issue 13; the library's sweep.h does the work); its options are
 * sweep_options.c. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/plot.h"
#include "mrsusp/sweep.h"
#include "sweep_options.h"
#include "options.h"


static int print_outputs(const char *kind)
{
    const char *const *o = mrs_sweep_kind_outputs(kind);
    if (!o) {
        char list[128] = "";
        for (size_t i = 0; i < mrs_sweep_kind_count(); i++)
            snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", i ? ", " : "",
                     mrs_sweep_kind_name(i));
        return cli_usage_error("sweep", "--outputs: unknown kind '%s' (%s)", kind, list);
    }
    printf("# numbers of a %s case's summary.json: [#] any index, {input} an input of the "
           "pipeline, * any name\n",
           kind);
    for (; *o; o++)
        printf("%s\n", *o);
    return CLI_EXIT_OK;
}

static void csv_cell(const char *t)
{
    if (!strpbrk(t, ",\"\n")) {
        fputs(t, stdout);
        return;
    }
    putchar('"');
    for (; *t; t++) {
        if (*t == '"')
            putchar('"');
        putchar(*t);
    }
    putchar('"');
}

static int print_cases(const mrs_sweep *s)
{
    printf("id,seed");
    for (size_t k = 0; k < mrs_sweep_varied_count(s); k++) {
        putchar(',');
        csv_cell(mrs_sweep_varied_name(s, k));
    }
    putchar('\n');
    for (size_t i = 0; i < mrs_sweep_case_count(s); i++) {
        printf("%s,%lu", mrs_sweep_case_id(s, i), mrs_sweep_case_seed_of(s, i));
        for (size_t k = 0; k < mrs_sweep_varied_count(s); k++) {
            putchar(',');
            csv_cell(mrs_sweep_case_value(s, i, k));
        }
        putchar('\n');
    }
    return CLI_EXIT_OK;
}

static int cancel(void *user)
{
    (void)user;
    return cli_interrupted();
}

static int stop_drawing(void *user)
{
    (void)user;
    return cli_interrupted();
}

/* The study's figures (DIR/figures), after the numbers; a failure is a warning. */
static void draw(const char *dir)
{
    char figs[4096];
    mrs_error e;
    mrs_error_clear(&e);
    if (mrs_path_join(figs, sizeof figs, dir, "figures", &e))
        return;
    mrs_plot_render_options ro;
    mrs_plot_render_options_default(&ro);
    ro.cancel = stop_drawing;
    mrs_plot_render_report rep;
    mrs_status st = mrs_plot_render_dir(figs, &ro, &rep, &e);
    if (st && st != MRS_EINTERRUPTED)
        cli_warn("sweep",
                 "%zu of %zu figures not drawn (%s); their data and gnuplot scripts are in %s "
                 "(--no-render skips drawing)",
                 rep.failed, rep.scripts, e.msg, figs);
}

static int report(const sweep_ctx *x, const mrs_sweep_report *r, mrs_status st,
                  const mrs_error *err)
{
    if (st == MRS_EINTERRUPTED) {
        mrs_error e;
        mrs_error_set(&e, MRS_EINTERRUPTED,
                      "interrupted: %zu of %zu cases complete in %s; run the same command again "
                      "to finish",
                      r->ok, r->cases, x->dir);
        return cli_fail("sweep", &e);
    }
    if (st)
        return cli_fail("sweep", err);
    if (x->out.oo.figures && x->out.render)
        draw(x->dir);
    printf("sweep: %zu case%s: %zu ok (%zu complete from an earlier run), %zu failed, %zu "
           "pending; %u worker%s in %u process%s, %.1f s; results in %s/results.csv\n",
           r->cases, r->cases == 1 ? "" : "s", r->ok, r->resumed, r->failed, r->pending,
           r->workers, r->workers == 1 ? "" : "s", r->processes, r->processes == 1 ? "" : "es",
           r->elapsed_s, x->dir);
    if (r->failed)
        cli_warn("sweep", "%zu of %zu cases failed (their errors are in %s/results.csv)",
                 r->failed, r->cases, x->dir);
    return r->failed && r->failed == r->cases ? CLI_EXIT_FAIL : CLI_EXIT_OK;
}

static int run(sweep_ctx *x, const cli_parsed *P, int argc, char **argv, int rank, int mpi)
{
    const char *cmd = "sweep";
    mrs_error err;
    mrs_error_clear(&err);
    mrs_sweep *s = mrs_sweep_load(P->operands[0], &err);
    if (!s) { /* a fault of the study file: exit 1, as for any input file */
        if (rank == 0)
            (void)cli_fail(cmd, &err);
        return err.code == MRS_EINTERRUPTED ? CLI_EXIT_INTERRUPTED : CLI_EXIT_FAIL;
    }
    if (x->list) {
        int rc = rank == 0 ? print_cases(s) : CLI_EXIT_OK;
        mrs_sweep_destroy(s);
        return rc;
    }
    char *cl = cli_command_line(argc, argv);
    mrs_sweep_options o;
    mrs_sweep_options_default(&o);
    o.jobs = x->jobs;
    o.gather_only = x->gather;
    o.replace = x->out.force;
    o.mpi = mpi;
    o.cancel = cancel;
    o.output.figures = x->out.oo.figures;
    o.output.render = x->out.render;
    o.output.command = cl;
    if (rank == 0)
        o.progress = (mrs_progress){cli_progress, (void *)"sweep"};
    unsigned want = o.jobs ? o.jobs : mpi ? 1 : mrs_sweep_usable_cpus();
    if (want > mrs_sweep_usable_cpus() && !x->gather)
        cli_warn(cmd,
                 "%u worker threads on %u CPU%s (the launcher binds this process: mpirun "
                 "--bind-to none, or srun --cpus-per-task)",
                 want, mrs_sweep_usable_cpus(), mrs_sweep_usable_cpus() == 1 ? "" : "s");
    mrs_sweep_report r;
    mrs_status st = mrs_sweep_execute(s, x->dir, &o, NULL, &r, &err);
    cli_progress_done();
    int rc = r.is_root ? report(x, &r, st, &err)
                       : st == MRS_EINTERRUPTED ? CLI_EXIT_INTERRUPTED
                                                : st ? CLI_EXIT_FAIL : CLI_EXIT_OK;
    mrs_free(cl);
    mrs_sweep_destroy(s);
    return rc;
}

/* MPI when asked or launched by mpirun/srun; *rank of this process. */
static int start_mpi(const sweep_ctx *x, int *mpi, int *rank)
{
    *mpi = 0;
    *rank = 0;
    if (!x->mpi && !mrs_sweep_mpi_launched())
        return 0;
    if (!mrs_sweep_mpi_available()) {
        fprintf(stderr,
                "mrsusp sweep: started by an MPI launcher (or --mpi), but this build has no "
                "MPI: install libopenmpi-dev and build again, or run without mpirun (--jobs N)\n");
        return CLI_EXIT_FAIL;
    }
    mrs_error e;
    mrs_error_clear(&e);
    int size = 1;
    if (mrs_sweep_mpi_begin(rank, &size, &e))
        return cli_fail("sweep", &e);
    *mpi = 1;
    return 0;
}

static int check_usage(const sweep_ctx *x, const cli_parsed *P)
{
    if (P->n_operands == 0)
        return cli_usage_error("sweep", "missing the study file");
    if (!x->dir && !x->list)
        return cli_usage_error("sweep", "missing -o DIR");
    return 0;
}

int mrs_cmd_sweep(int argc, char **argv);

int mrs_cmd_sweep(int argc, char **argv)
{
    sweep_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp sweep: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_SWEEP, argc, argv, x, &P);
    int go = 0;
    if (rc == CLI_SHOWN_HELP)
        rc = CLI_EXIT_OK;
    else if (!rc && x->outputs)
        rc = print_outputs(x->outputs);
    else if (!rc)
        go = (rc = check_usage(x, &P)) == 0;
    if (go) {
        int mpi = 0, rank = 0;
        rc = x->list ? 0 : start_mpi(x, &mpi, &rank);
        if (!rc)
            rc = run(x, &P, argc, argv, rank, mpi);
        if (mpi)
            mrs_sweep_mpi_end();
    }
    cli_parsed_free(&P);
    mrs_free(x);
    return rc;
}
