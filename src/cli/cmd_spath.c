/* mrsusp spath: the secondary-path models of an identified frf.csv (SPEC
 * §10): IIR (or FIR) per path at the controller rate, their errors against
 * the FRF and against the linearised vehicle, the FxLMS verdict, the modes. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include <cjson/cJSON.h>
#include "mrsusp/alloc.h"
#include "mrsusp/frf.h"
#include "mrsusp/linearize.h"
#include "mrsusp/spath.h"
#include "options.h"

typedef struct spath_ctx {
    mrs_spath_options so;
    const char *order;
    const char *inputs[MRS_FRF_MAX_INPUTS];
    size_t n_inputs;
    cli_model_opts mo;
    cli_output out;
} spath_ctx;

#define SCTX(f) offsetof(spath_ctx, f)
_Static_assert(sizeof(mrs_spath_kind) == sizeof(int), "--kind stores an int");

static const cli_word KINDS[] = {{"iir", MRS_SPATH_IIR}, {"fir", MRS_SPATH_FIR}, {NULL, 0}};

/* The model rows the control command shares (its --fs-c, --band, ...). */
const cli_opt CLI_SPATH_ROWS[] = {
    {.kind = CLI_DOUBLE, .name = "fs-c", .offset = offsetof(mrs_spath_options, fs), .arg = "HZ",
     .help = "controller rate of the models (default 500)"},
    {.kind = CLI_PAIR, .name = "band", .offset = offsetof(mrs_spath_options, band_lo),
     .offset2 = offsetof(mrs_spath_options, band_hi), .arg = "LO,HI",
     .help = "fitted band [Hz] (default 1,25)"},
    {.kind = CLI_CHOICE, .name = "kind", .offset = offsetof(mrs_spath_options, kind),
     .arg = "iir|fir", .words = KINDS, .help = "model kind (default iir)"},
    {.kind = CLI_SIZE, .name = "n-max", .offset = offsetof(mrs_spath_options, n_max), .arg = "N",
     .help = "automatic order: the largest tried (default 12)"},
    {.kind = CLI_SIZE, .name = "taps", .offset = offsetof(mrs_spath_options, taps), .arg = "N",
     .help = "FIR length (default 1024)"},
    {.kind = CLI_DOUBLE, .name = "coherence-min", .offset = offsetof(mrs_spath_options,
                                                                      coherence_min),
     .arg = "X", .help = "the order criterion uses the bins with coherence >= X (default 0.9)"},
    {.kind = CLI_DOUBLE, .name = "max-phase-error", .offset =
                                                        offsetof(mrs_spath_options,
                                                                 max_phase_error_deg),
     .arg = "DEG", .help = "order criterion: phase error below (default 20)"},
    {.kind = CLI_DOUBLE, .name = "max-magnitude-error", .offset =
                                                            offsetof(mrs_spath_options,
                                                                     max_magnitude_error_db),
     .arg = "DB", .help = "order criterion: magnitude error below (default 2)"},
    {.kind = CLI_UINT, .name = "delay", .offset = offsetof(mrs_spath_options, delay),
     .arg = "N", .help = "pure delay of the models [samples] (default 0)"},
    {.kind = CLI_FLAG, .name = "delay-search", .offset = offsetof(mrs_spath_options,
                                                                   delay_search),
     .ival = 1, .help = "search the delay 0..10 samples"},
    {0}};

static const cli_opt ORDER_ROWS[] = {
    {.kind = CLI_STRING, .name = "order", .offset = SCTX(order), .arg = "auto|N",
     .help = "IIR order na = nb, or auto (default): the smallest meeting the criterion"},
    {.kind = CLI_NAMES, .name = "inputs", .offset = SCTX(inputs), .offset2 = SCTX(n_inputs),
     .max = MRS_FRF_MAX_INPUTS, .arg = "X[,X...]",
     .help = "the paths to fit (inputs of the table; default all)"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Models:", CLI_SPATH_ROWS, SCTX(so), NULL, NULL},
    {NULL, ORDER_ROWS, 0, NULL, NULL},
    {"Model (for the linearised vehicle the models are also compared with):", CLI_MODEL_ROWS,
     SCTX(mo), NULL, NULL},
    {"Output:", CLI_OUTPUT, SCTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

static void init(void *ctx, const void *user)
{
    (void)user;
    spath_ctx *x = ctx;
    mrs_spath_options_default(&x->so);
    cli_output_default(&x->out);
}

static mrs_status finish(void *ctx, const cli_parsed *p, size_t skip, mrs_error *err)
{
    (void)p;
    (void)skip;
    spath_ctx *x = ctx;
    if (x->order && strcmp(x->order, "auto")) {
        char *end;
        const long n = strtol(x->order, &end, 10);
        if (*end || end == x->order || n < 1 || n > MRS_SPATH_MAX_ORDER)
            return mrs_error_set(err, MRS_EINVAL, "--order: '%s' is not auto or 1..%d", x->order,
                                 MRS_SPATH_MAX_ORDER);
        x->so.auto_order = 0;
        x->so.na = x->so.nb = (size_t)n;
    }
    return MRS_OK;
}

const cli_command CLI_SPATH = {
    .name = "spath",
    .usage = "spath FRF.csv -o DIR [options]",
    .about = "Secondary-path models of identified control-related paths (SPEC §10): per\n"
             "path a discrete-time IIR b/a at the controller rate fitted to the complex FRF\n"
             "(Levy, then Sanathanan-Koerner iterations; poles inside the unit circle; the\n"
             "smallest order whose phase error stays under 20 deg and magnitude error under\n"
             "2 dB), or a regularised FIR. Reported per frequency and as maxima: the errors\n"
             "of each model against the FRF and against the linearised vehicle of the same\n"
             "parameters (the honest error, the FRF being noisy), the FxLMS verdict (|phase\n"
             "error| < 90 deg at every fitted bin) and the model's modes.\n\n"
             "Writes DIR/spath.json (paths: per path fs_hz, b, a (or h), delay, errors,\n"
             "modes), DIR/spath_errors.csv, DIR/vs_linear.json, the figure spath_fit (FRF vs\n"
             "model: magnitude, phase, phase error with the +-90 deg lines), DIR/frf.csv (the\n"
             "table fitted), DIR/params.cfg, DIR/command.txt.\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(spath_ctx),
    .init = init,
    .finish = finish,
    .min_operands = 1,
    .max_operands = 1,
    .missing_operand = "missing the frf.csv file",
};

typedef struct fitted {
    size_t n;
    mrs_spath_model models[MRS_FRF_MAX_INPUTS];
    mrs_spath_fit_report reports[MRS_FRF_MAX_INPUTS];
    mrs_spath_errors vs_linear[MRS_FRF_MAX_INPUTS];
} fitted;

/* Input b of the table: fit, and compare with the linearised vehicle when
 * the input is a front damper force it models. */
static mrs_status fit_one(const mrs_frf *t, size_t b, const mrs_spath_options *so,
                          const mrs_linear_model *lm, fitted *F, mrs_error *err)
{
    const int side = !strcmp(t->input_names[b], "F_mr_fr") ? 0
                     : !strcmp(t->input_names[b], "F_mr_fl") ? 1
                                                              : -1;
    mrs_status st = mrs_spath_fit_frf(t, 0, b, so, side >= 0 ? lm : NULL, side,
                                      &F->models[F->n], &F->reports[F->n],
                                      &F->vs_linear[F->n], err);
    if (!st)
        F->n++;
    return st;
}

static mrs_status write_vs_linear(const fitted *F, const char *dir, const char *cl,
                                  mrs_error *err)
{
    mrs_json_builder b;
    mrs_status st = mrs_json_builder_init(&b);
    if (st)
        return mrs_error_set(err, st, "out of memory");
    mrs_json_str(&b, b.root, "command", cl);
    mrs_json_str(&b, b.root, "what", "each model against the linearised vehicle of the same "
                                    "parameters (front damper paths only)");
    cJSON *paths = mrs_json_obj(&b, b.root, "paths");
    for (size_t i = 0; i < F->n; i++) {
        const mrs_spath_errors *e = &F->vs_linear[i];
        if (!e->n)
            continue;
        cJSON *o = mrs_json_obj(&b, paths, F->models[i].name);
        mrs_json_num(&b, o, "max_phase_error_deg", e->max_phase_error_all_deg);
        mrs_json_num(&b, o, "max_phase_error_at_hz", e->max_phase_error_all_at_hz);
        mrs_json_num(&b, o, "max_magnitude_error_db", e->max_magnitude_error_all_db);
        mrs_json_num(&b, o, "rms_phase_error_deg", e->rms_phase_error_deg);
        mrs_json_bool(&b, o, "fxlms_condition_met", e->fxlms_condition_met);
    }
    char path[4096];
    st = mrs_path_join(path, sizeof path, dir, "vs_linear.json", err);
    if (!st)
        st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

static int run(spath_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "spath";
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    mrs_frf *t = NULL;
    if (mrs_frf_read(P->operands[0], &t, &err))
        return cli_fail(cmd, &err);
    mrs_linear_model lm;
    const int have_lm = mrs_linearize_force_paths(&p, NULL, &lm, NULL) == MRS_OK;
    fitted *F = mrs_calloc(1, sizeof *F);
    mrs_status st = F ? MRS_OK : mrs_error_set(&err, MRS_ENOMEM, "out of memory");
    for (size_t b = 0; !st && b < t->m; b++) {
        int take = x->n_inputs == 0;
        for (size_t k = 0; k < x->n_inputs; k++)
            take |= !strcmp(x->inputs[k], t->input_names[b]);
        if (take)
            st = fit_one(t, b, &x->so, have_lm ? &lm : NULL, F, &err);
    }
    for (size_t k = 0; !st && k < x->n_inputs; k++) {
        int found = 0;
        for (size_t b = 0; b < t->m; b++)
            found |= !strcmp(x->inputs[k], t->input_names[b]);
        if (!found)
            st = mrs_error_set(&err, MRS_ENOTFOUND, "--inputs: '%s' is not an input of %s",
                               x->inputs[k], P->operands[0]);
    }
    int rc = 0;
    mrs_output_dir *od = NULL;
    if (st)
        rc = cli_fail(cmd, &err);
    else
        rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (!rc) {
        char *cl = cli_command_line(argc, argv);
        const mrs_output_options oo = cli_output_writer_options(&x->out, cl);
        const char *dir = mrs_output_dir_path(od);
        const mrs_spath_model *models[MRS_FRF_MAX_INPUTS];
        const mrs_spath_fit_report *reports[MRS_FRF_MAX_INPUTS];
        for (size_t i = 0; i < F->n; i++) {
            models[i] = &F->models[i];
            reports[i] = &F->reports[i];
        }
        char path[4096];
        st = mrs_spath_write(dir, models, reports, F->n, &oo, &err);
        if (!st)
            st = write_vs_linear(F, dir, cl, &err);
        if (!st)
            st = mrs_path_join(path, sizeof path, dir, "frf.csv", &err);
        if (!st)
            st = mrs_frf_write(t, path, &err);
        rc = st ? cli_output_fail(cmd, od, &err)
                : cli_output_close(cmd, &x->out, od, argc, argv, &p, 0);
        /* a verdict only in spath.json went unseen: say it here */
        for (size_t i = 0; !rc && i < F->n; i++)
            if (!F->models[i].criterion_met)
                cli_warn(cmd, "path %s: no model meets the order criterion (phase error below "
                         "%g deg, magnitude error below %g dB): the one kept has %.1f deg, "
                         "%.1f dB (--n-max, --kind fir or a narrower --band may help)",
                         F->models[i].name, x->so.max_phase_error_deg,
                         x->so.max_magnitude_error_db, F->models[i].max_phase_error_deg,
                         F->models[i].max_magnitude_error_db);
        if (!rc)
            for (size_t i = 0; i < F->n; i++)
                if (!F->models[i].fxlms_condition_met)
                    cli_warn(cmd, "path %s: the model's phase error reaches %.0f deg: above "
                             "90 deg the FxLMS does not converge there",
                             F->models[i].name, F->models[i].max_phase_error_all_deg);
        mrs_free(cl);
    }
    for (size_t i = 0; F && i < MRS_FRF_MAX_INPUTS; i++) {
        mrs_spath_fit_report_free(&F->reports[i]);
        mrs_spath_errors_free(&F->vs_linear[i]);
    }
    mrs_free(F);
    mrs_frf_free(t);
    return rc;
}

int mrs_cmd_spath(int argc, char **argv)
{
    spath_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp spath: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_SPATH, argc, argv, x, &P);
    if (!rc)
        rc = run(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
