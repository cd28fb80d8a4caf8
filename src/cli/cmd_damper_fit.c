/* mrsusp damper fit: the MR damper model fitted to force test data (or to
 * synthetic data made with the model itself). Every input is read and
 * checked before the result folder exists (damper.h:
 * mrs_damper_fit_validate); the fit, its files and figures are the damper
 * module's. Its options are damper_fit_options.c. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "damper_fit_options.h"
#include "options.h"


/* What a fit needs, checked before anything is written. */
typedef struct fit_inputs {
    mrs_params given; /* as --params/--set gave them (params.cfg) */
    mrs_params truth; /* with the control range applied (synthetic data's) */
    mrs_params start; /* the search's start */
    mrs_damper_record *rec;
    size_t n;
    mrs_damper_test *tests; /* the records' fitted parts */
    int levels;
} fit_inputs;

static void fit_inputs_free(fit_inputs *in)
{
    mrs_damper_records_free(in->rec, in->n);
    mrs_free(in->tests);
    memset(in, 0, sizeof *in);
}

/* The control range and the constant control into the columns (and i_max). */
static void apply_control(dfit_ctx *x, mrs_params *p)
{
    if (!isnan(x->range[0])) {
        x->cols.control_lo = x->range[0];
        x->cols.control_hi = x->range[1];
        p->i_max = x->range[1] - x->range[0];
    } else {
        x->cols.control_lo = 0.0;
        x->cols.control_hi = p->i_max;
    }
    if (!isnan(x->current)) {
        x->cols.control = NULL;
        x->cols.control_const = x->current;
    }
}

/* Each data file read, renamed by --map/--map-file and made a record. */
static mrs_status read_records(const dfit_ctx *x, char **files, size_t n, mrs_damper_record *rec,
                               mrs_error *err)
{
    mrs_channel_map *map = NULL;
    mrs_status st = cli_recording_map(&x->rec, &map, err);
    for (size_t f = 0; f < n && !st; f++)
        st = mrs_damper_record_read(files[f], &x->rec.io, map, &x->cols, &rec[f], err);
    mrs_channel_map_destroy(map);
    return st;
}

/* The fitted share and the warm-up of each record: synthetic levels come
 * split (one warm-up period, one fitted); the rest by the options. */
static void split_records(const dfit_ctx *x, int levels, mrs_damper_record *rec, size_t n)
{
    const int synth_levels = x->synthetic == FIT_LEVELS;
    for (size_t i = 0; i < n; i++) {
        if (!synth_levels)
            rec[i].ntrain = (size_t)(x->train * (double)rec[i].d.n);
        if (!(synth_levels && levels))
            rec[i].warmup = (size_t)(x->warmup * rec[i].d.fs);
    }
}

/* Parameters, records (read or made), the method, the split and every check
 * of mrs_damper_fit_validate: 0 or the exit code. */
static int prepare(const char *cmd, dfit_ctx *x, char **files, size_t nfiles, fit_inputs *in,
                   mrs_error *err)
{
    memset(in, 0, sizeof *in);
    if (cli_model_params(&x->mo, &in->given, err))
        return cli_fail(cmd, err);
    in->truth = in->given;
    apply_control(x, &in->truth);
    in->start = in->truth;
    mrs_status st;
    if (x->synthetic) {
        /* Start the search away from the truth: λ flat at 5. */
        static const double lam0[4] = {5.0, 0.0, 0.0, 0.0};
        memcpy(in->start.bw_lambda, lam0, sizeof lam0);
        st = mrs_damper_synthetic_records(&in->truth,
                                          x->synthetic == FIT_LEVELS ? MRS_DAMPER_FIT_LEVELS
                                                                     : MRS_DAMPER_FIT_DIRECT,
                                          x->noise, x->seed, &in->rec, &in->n, err);
    } else {
        in->n = nfiles;
        in->rec = mrs_calloc(nfiles, sizeof *in->rec);
        st = in->rec ? read_records(x, files, nfiles, in->rec, err)
                     : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    if (!st && !(in->tests = mrs_calloc(in->n, sizeof *in->tests)))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (st)
        return cli_fail(cmd, err);
    for (size_t i = 0; i < in->n; i++)
        in->tests[i] = mrs_damper_record_whole(&in->rec[i]);
    in->levels = x->method != FIT_AUTO ? x->method == FIT_LEVELS
                                       : mrs_damper_fit_choose_method(in->tests, in->n,
                                                                      x->fo.level_tol) ==
                                             MRS_DAMPER_FIT_LEVELS;
    x->fo.method = in->levels ? MRS_DAMPER_FIT_LEVELS : MRS_DAMPER_FIT_DIRECT;
    if (x->fo.fit_lag && in->levels)
        return cli_usage_error(cmd, "--lag needs the direct method (random control)");
    split_records(x, in->levels, in->rec, in->n);
    for (size_t i = 0; i < in->n; i++)
        in->tests[i] = mrs_damper_record_fitted(&in->rec[i]);
    if (mrs_damper_fit_validate(in->tests, in->n, &in->start, &x->fo, err))
        return err->code == MRS_EINVAL ? cli_usage_error(cmd, "%s", err->msg)
                                       : cli_fail(cmd, err);
    return CLI_EXIT_OK;
}

/* Both models fitted, then every file, into @p dir. */
static mrs_status fit(dfit_ctx *x, const fit_inputs *in, const char *dir,
                      const mrs_output_options *oo, mrs_error *err)
{
    mrs_damper_fit_result res;
    double vc[MRS_DAMPER_VC_NCOEF] = {0};
    x->fo.progress.fn = cli_progress;
    x->fo.progress.user = (void *)"fitting";
    mrs_status st = mrs_damper_fit(in->tests, in->n, &in->start, &x->fo, &res, err);
    cli_progress_done();
    if (st)
        return st;
    st = mrs_damper_fit_viscous_coulomb(in->tests, in->n, &x->fo, vc, err);
    if (!st) {
        const mrs_damper_fit_report rep = {in->rec, in->n, &res, vc, &x->cols,
                                           x->synthetic && in->levels ? 1.0 : x->train,
                                           x->synthetic ? &in->truth : NULL, x->noise};
        st = mrs_damper_write_fit(&rep, dir, oo, err);
    }
    mrs_damper_fit_result_free(&res);
    return st;
}

int cli_damper_fit_run(void *ctx, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "damper fit";
    dfit_ctx *x = ctx;
    char **files = P->operands; /* the test data files */
    const size_t nfiles = P->n_operands;
    mrs_error err = {0};
    fit_inputs in;
    /* Every input is checked before the output folder is made. */
    int rc = prepare(cmd, x, files, nfiles, &in, &err);
    mrs_output_dir *od = NULL;
    if (!rc)
        rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (!rc) {
        char *cl = cli_command_line(argc, argv);
        const mrs_output_options oo = cli_output_writer_options(&x->out, cl);
        mrs_status st = fit(x, &in, mrs_output_dir_path(od), &oo, &err);
        rc = st ? cli_output_fail(cmd, od, &err)
                : cli_output_close(cmd, &x->out, od, argc, argv, &in.given, 0);
        mrs_free(cl);
    }
    fit_inputs_free(&in);
    return rc;
}
