/* mrsusp damper fit: its option table, help and the settings the options
 * fill (the run is cmd_damper_fit.c). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "damper_fit_options.h"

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

