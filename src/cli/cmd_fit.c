/* mrsusp fit: model identification (SPEC §6, paper sec. 4.3, eq. 17); its
 * options are fit_options.c. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "fit_options.h"
#include "mrsusp/alloc.h"
#include "mrsusp/fit.h"
#include "mrsusp/io.h"
#include "options.h"

/* What the fit's check needs besides the settings. */
typedef struct fit_inputs {
    const mrs_recording *rec;
    const mrs_params *p;
    const mrs_fit_target *target;
} fit_inputs;

static mrs_status check(void *ctx, void *user, mrs_error *err)
{
    const fit_inputs *in = user;
    return mrs_fit_validate(in->rec, in->p, in->target, &((fit_ctx *)ctx)->s, err);
}

static void warn_result(const mrs_fit_result *res)
{
    if (res->drive == MRS_DRIVE_ESTIMATE) /* say what is assumed */
        cli_warn("fit", "%s", res->drive_note);
    if (res->failed_evaluations)
        cli_warn("fit", "%zu of %zu evaluations failed and were penalised (first: %s)",
                 res->failed_evaluations, res->evaluations, res->failure_msg);
    for (size_t i = 0; i < res->n_vars; i++)
        if (res->vars[i].at_bound)
            cli_warn("fit",
                     "'%s' ended at its %s bound (factor %.4g of the start): widen --bounds "
                     "or --bound-factor",
                     res->vars[i].key, res->vars[i].at_bound < 0 ? "lower" : "upper",
                     res->vars[i].factor);
}

/* The fit itself into the open folder @p od, its outputs, the end. */
static int fit_and_write(fit_ctx *x, const fit_inputs *in, mrs_output_dir *od, int argc,
                         char **argv)
{
    const char *cmd = "fit";
    mrs_error err = {0};
    x->s.progress.fn = cli_progress;
    x->s.progress.user = (void *)"fit";
    mrs_fit_result *res = NULL;
    mrs_status st = mrs_fit_run(in->rec, in->p, in->target, &x->s, &res, &err);
    cli_progress_done();
    if ((st != MRS_OK && st != MRS_EINTERRUPTED) || !res) {
        mrs_fit_result_free(res);
        return cli_output_fail(cmd, od, &err);
    }
    /* A stopped fit still writes its best point; a later interrupt stops that. */
    const unsigned seen = st == MRS_EINTERRUPTED ? cli_interrupt_count() : 0;
    char *cl = cli_command_line(argc, argv);
    mrs_output_options oo = cli_output_writer_options(&x->out, cl);
    mrs_error err2 = {0};
    int rc;
    if (mrs_fit_write_outputs(res, &x->s, mrs_output_dir_path(od), &oo, &err2))
        rc = cli_output_fail(cmd, od, &err2);
    else
        rc = cli_output_close(cmd, &x->out, od, argc, argv, in->p, seen);
    if (!rc && st == MRS_EINTERRUPTED) {
        mrs_error_prefix(&err, "best point so far written to %s/fitted.cfg; ", x->out.dir);
        rc = cli_fail(cmd, &err);
    } else if (!rc) {
        warn_result(res);
    }
    mrs_free(cl);
    mrs_fit_result_free(res);
    return rc;
}

static int run(fit_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "fit";
    mrs_error err = {0};
    mrs_params p;
    mrs_recording *rec = NULL;
    mrs_fit_target *target = NULL;
    int rc = 0;
    cli_recording_know_ident(&x->rec, &x->s.ident);
    if (cli_model_params(&x->mo, &p, &err) ||
        cli_recording_read(&x->rec, P->operands[0], &rec, &err))
        rc = cli_fail(cmd, &err);
    /* The recording's numerics are the defaults the options override. */
    mrs_sim_config meta = x->s.sim;
    if (!rc && (mrs_sim_config_from_meta(&meta, rec, MRS_SIM_META_NUMERICS, &err) ||
                cli_rebuild(P, x, &meta, CLI_NONE, &err)))
        rc = cli_fail(cmd, &err);
    if (!rc)
        rc = cli_window_in_file_time(cmd, &x->s.ident, rec);
    if (!rc && x->target && mrs_fit_target_read(x->target, &x->s, &target, &err))
        rc = cli_fail(cmd, &err);
    fit_inputs in = {rec, &p, target};
    /* Everything that can be refused is refused before DIR is started. */
    if (!rc && check(x, &in, &err))
        rc = cli_settings_error(P, &meta, check, &in, &err);
    mrs_output_dir *od = NULL;
    if (!rc)
        rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (!rc)
        rc = fit_and_write(x, &in, od, argc, argv);
    if (!rc)
        cli_recording_notes(cmd, rec);
    mrs_fit_target_free(target);
    mrs_recording_destroy(rec);
    return rc;
}

int mrs_cmd_fit(int argc, char **argv)
{
    fit_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp fit: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_FIT, argc, argv, x, &P);
    if (!rc)
        rc = run(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
