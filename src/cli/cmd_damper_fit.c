/* mrsusp damper fit: the MR damper model fitted to force test data (or to
 * synthetic data made with the model itself). Every input is read and
 * checked before the result folder exists (damper.h:
 * mrs_damper_fit_validate); the fit, its files and figures are the damper
 * module's. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "options.h"

enum { FIT_AUTO = 0, FIT_LEVELS = 1, FIT_DIRECT = 2, SYN_NONE = 0 };

typedef struct dfit_ctx {
    int method;           /* FIT_AUTO, FIT_LEVELS, FIT_DIRECT */
    int synthetic;        /* SYN_NONE, FIT_LEVELS, FIT_DIRECT */
    const char *velocity; /* NULL: default; "none": differentiate the displacement */
    mrs_damper_columns cols;
    double current;       /* NaN: none given */
    double range[2];      /* NaN: none given */
    const char *length_unit;
    const char *force_scale;
    double train, warmup, noise;
    unsigned long seed;
    mrs_damper_fit_options fo;
    cli_recording rec;    /* --fs, --map, --map-file */
    cli_model_opts mo;
    cli_output out;
} dfit_ctx;

#define DCTX(f) offsetof(dfit_ctx, f)

static const cli_word METHODS[] = {
    {"auto", FIT_AUTO}, {"levels", FIT_LEVELS}, {"direct", FIT_DIRECT}, {NULL, 0}};
static const cli_word SYNTHETIC[] = {{"levels", FIT_LEVELS}, {"direct", FIT_DIRECT}, {NULL, 0}};

static const cli_opt DATA_ROWS[] = {
    {.kind = CLI_CHOICE, .name = "method", .offset = DCTX(method), .arg = "auto|levels|direct",
     .words = METHODS,
     .help = "levels: one fit per constant-current level, then cubics in the current (the "
             "paper's); direct: the 12 polynomial coefficients at once; auto (default): "
             "levels when every test has a constant control and there are >= 4 levels"},
    {.kind = CLI_STRING, .name = "velocity", .offset = DCTX(velocity), .arg = "NAME|none",
     .help = "velocity channel (default v); none: differentiate the displacement"},
    {.kind = CLI_STRING, .name = "displacement", .offset = DCTX(cols.displacement),
     .arg = "NAME", .help = "displacement channel (default x)"},
    {.kind = CLI_STRING, .name = "control", .offset = DCTX(cols.control), .arg = "NAME",
     .help = "control channel (default i)"},
    {.kind = CLI_DOUBLE, .name = "current", .offset = DCTX(current), .arg = "A",
     .help = "constant control for files without a control channel"},
    {.kind = CLI_STRING, .name = "force-channel", .offset = DCTX(cols.force), .arg = "NAME",
     .help = "force channel (default F; --force is the output folder's)"},
    {.kind = CLI_STRING, .name = "length-unit", .offset = DCTX(length_unit), .arg = "m|cm|mm",
     .help = "unit of displacement and velocity in the files (default m)"},
    {.kind = CLI_STRING, .name = "force-scale", .offset = DCTX(force_scale), .arg = "X|auto",
     .help = "newtons per file unit, with sign, or auto (default): the sign that makes force "
             "and velocity correlate negatively (the model's F = -gamma p - c v)"},
    {.kind = CLI_PAIR, .name = "control-range", .offset = DCTX(range[0]),
     .offset2 = DCTX(range[1]), .arg = "LO,HI",
     .help = "valid range of the control in its own unit (default 0,i_max: a current in A); "
             "the model input is u = control - LO with i_max = HI - LO (a voltage-controlled "
             "damper: e.g. -0.5,2.7); a sample outside is an error"},
    {.kind = CLI_DOUBLE, .name = "train-fraction", .offset = DCTX(train), .arg = "F",
     .check = CLI_MIN | CLI_MAX, .lo = 0.05, .hi = 1.0,
     .help = "fitted share of each test (default 0.7); the rest is held out and reported"},
    {.kind = CLI_DOUBLE, .name = "warmup", .offset = DCTX(warmup), .arg = "S",
     .check = CLI_MIN, .lo = 0.0, .help = "seconds at the start of each test not in the loss "
                                          "(default 0.1)"},
    {0}};

static const cli_opt FIT_ROWS[] = {
    {.kind = CLI_FLAG, .name = "fit-eps", .offset = DCTX(fo.fit_eps), .ival = 1,
     .help = "also fit epsilon"},
    {.kind = CLI_FLAG, .name = "offset", .offset = DCTX(fo.fit_offset), .ival = 1,
     .help = "fit a constant force offset"},
    {.kind = CLI_FLAG, .name = "lag", .offset = DCTX(fo.fit_lag), .ival = 1,
     .help = "fit a first-order lag of the control (direct method only)"},
    {.kind = CLI_FLAG, .name = "global", .offset = DCTX(fo.global), .ival = 1,
     .help = "global search (GN_CRS2_LM) before the local one"},
    {.kind = CLI_INT, .name = "maxeval", .offset = DCTX(fo.maxeval), .arg = "N",
     .help = "local evaluations per search (default 1000)"},
    {0}};

static const cli_opt SYNTH_ROWS[] = {
    {.kind = CLI_CHOICE, .name = "synthetic", .offset = DCTX(synthetic), .arg = "levels|direct",
     .words = SYNTHETIC,
     .help = "no files: tests made with the current parameters (Table 1 by default) plus "
             "--noise; levels = 7 currents x 3 sinusoidal cases, direct = 8 s of random "
             "control; the recovery is reported"},
    {.kind = CLI_DOUBLE, .name = "noise", .offset = DCTX(noise), .arg = "X",
     .check = CLI_MIN | CLI_MAX, .lo = 0.0, .hi = 10.0,
     .help = "synthetic noise, a fraction of the force RMS (default 0.01)"},
    {.kind = CLI_ULONG, .name = "seed", .offset = DCTX(seed), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 0, .hi = 2147483647.0,
     .help = "seed of the synthetic tests (default 1)"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Data:", DATA_ROWS, 0, NULL, NULL},
    {NULL, CLI_RECORDING, DCTX(rec), NULL, NULL},
    {"Fit:", FIT_ROWS, 0, NULL, NULL},
    {"Synthetic data:", SYNTH_ROWS, 0, NULL, NULL},
    {"Model:", CLI_MODEL_ROWS, DCTX(mo), NULL, "The starting parameters (and i_max)."},
    {"Output:", CLI_OUTPUT, DCTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

static void init(void *ctx, const void *user)
{
    (void)user;
    dfit_ctx *x = ctx;
    mrs_damper_columns_default(&x->cols);
    mrs_damper_fit_options_default(&x->fo);
    x->current = NAN;
    x->range[0] = x->range[1] = NAN;
    x->train = 0.7;
    x->warmup = 0.1;
    x->noise = 0.01;
    x->seed = 1;
    cli_recording_default(&x->rec);
    cli_output_default(&x->out);
}

/* The options that need each other. */
static mrs_status finish(void *ctx, const cli_parsed *p, size_t skip, mrs_error *err)
{
    (void)skip;
    dfit_ctx *x = ctx;
    if (x->velocity)
        x->cols.velocity = strcmp(x->velocity, "none") ? x->velocity : NULL;
    if (x->velocity && !strcmp(x->velocity, "none") && !cli_was_given(p, skip, "displacement"))
        return mrs_error_set(err, MRS_EINVAL, "--velocity none needs --displacement");
    if (x->length_unit) {
        const double s = !strcmp(x->length_unit, "m")    ? 1.0
                         : !strcmp(x->length_unit, "cm") ? 0.01
                         : !strcmp(x->length_unit, "mm") ? 0.001
                                                         : 0.0;
        if (s == 0.0)
            return mrs_error_set(err, MRS_EINVAL, "--length-unit: '%s' is not m, cm or mm",
                                 x->length_unit);
        x->cols.length_scale = s;
    }
    x->cols.force_scale = 0.0; /* auto */
    if (x->force_scale && strcmp(x->force_scale, "auto")) {
        char *end;
        const double f = strtod(x->force_scale, &end);
        if (*end || end == x->force_scale || !isfinite(f) || f == 0.0)
            return mrs_error_set(err, MRS_EINVAL,
                                 "--force-scale: '%s' is not a non-zero number or auto",
                                 x->force_scale);
        x->cols.force_scale = f;
    }
    if (!isnan(x->range[0]) && !(x->range[1] > x->range[0] && x->range[1] - x->range[0] <= 5.0))
        return mrs_error_set(err, MRS_EINVAL,
                             "--control-range %g,%g: needs LO < HI and HI - LO <= 5 (the "
                             "model's largest i_max)",
                             x->range[0], x->range[1]);
    if (x->synthetic && p->n_operands)
        return mrs_error_set(err, MRS_EINVAL, "--synthetic takes no data files ('%s')",
                             p->operands[0]);
    if (!x->synthetic && !p->n_operands)
        return mrs_error_set(err, MRS_EINVAL, "no test data files (or --synthetic levels|direct)");
    return MRS_OK;
}

const cli_command CLI_DAMPER_FIT = {
    .name = "damper fit",
    .usage = "damper fit FILE... [options] -o DIR\n"
             "       mrsusp damper fit --synthetic levels|direct [--noise X] -o DIR",
    .about = "Fit the MR damper model (eqs. 7-9) to force test data by least squares\n"
             "(NLopt, bounded BOBYQA; gamma and c solved linearly for each trial). A\n"
             "viscous + Coulomb model (c(u) v + f_c(u) sgn v, cubic in u) is fitted the same\n"
             "way for comparison. Each file (CSV or MAT) is one test; its first\n"
             "--train-fraction is fitted, the rest is held out and reported. Every file and\n"
             "option is checked before DIR is made.\n\n"
             "Writes DIR/fitted.cfg (a parameter file that `mrsusp simulate --params`\n"
             "loads), DIR/summary.json (NRMS per test on the fitted and held-out parts for\n"
             "both models, parameters, levels), DIR/fit_K.csv and the overlay figures\n"
             "fit_K_overlay, DIR/params.cfg, DIR/command.txt.\n"
             "NRMS = RMS(model - measured) / std(measured).\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(dfit_ctx),
    .init = init,
    .finish = finish,
    .min_operands = 0,
    .max_operands = 256,
};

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
        rc = cli_output_open(cmd, &x->out, &od);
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
