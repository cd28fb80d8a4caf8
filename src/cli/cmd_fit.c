/* mrsusp fit: model identification (SPEC §6, paper sec. 4.3, eq. 17). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/fit.h"
#include "mrsusp/io.h"
#include "options.h"

typedef struct fit_ctx {
    mrs_fit_settings s;
    cli_recording rec;
    cli_model_opts mo;
    cli_output out;
    const char *target, *fit_params;
    const char *bounds[2 * MRS_FIT_MAX_PARAMS];
    size_t n_bounds;
    int paper_bands;
} fit_ctx;

/* @p user: the simulator numerics of the recording (its metadata), which
 * the command line then overrides. */
static void init(void *ctx, const void *user)
{
    fit_ctx *x = ctx;
    mrs_fit_settings_default(&x->s);
    if (user)
        x->s.sim = *(const mrs_sim_config *)user;
    cli_recording_default(&x->rec);
    cli_output_default(&x->out);
}

/* The fitted subset first, then its bounds, then the paper's bands: the
 * order the settings need, whatever the command line's. */
static mrs_status finish(void *ctx, const cli_parsed *p, size_t skip, mrs_error *err)
{
    (void)p;
    (void)skip;
    fit_ctx *x = ctx;
    mrs_error e;
    mrs_error_clear(&e);
    if (x->fit_params && mrs_fit_set_params(&x->s, x->fit_params, &e))
        return mrs_error_set(err, MRS_EINVAL, "--fit-params: %s", e.msg);
    for (size_t k = 0; k < x->n_bounds; k++)
        if (mrs_fit_set_bounds(&x->s, x->bounds[k], &e))
            return mrs_error_set(err, MRS_EINVAL, "--bounds: %s", e.msg);
    if (x->paper_bands && mrs_fit_add_paper_bands(&x->s, &e))
        return mrs_error_set(err, MRS_EINVAL, "--paper-bands: %s", e.msg);
    return MRS_OK;
}

static mrs_status call_exclude(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_error e;
    mrs_error_clear(&e);
    if (mrs_fit_add_band(&((fit_ctx *)base)->s, arg, &e))
        return cli_refused(o, &e, err);
    return MRS_OK;
}

static mrs_status call_phase(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_fit_settings *s = &((fit_ctx *)base)->s;
    if (strcmp(arg, "auto") == 0) {
        s->phase_source = MRS_FIT_PHASE_AUTO;
        return MRS_OK;
    }
    mrs_status st = cli_opt_number(o, arg, &s->phase_offset, err);
    if (!st)
        s->phase_source = MRS_FIT_PHASE_FIXED;
    return st;
}

/* --method (ival 0) and --global (ival 1), by the library's names. */
static mrs_status call_optimiser(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_fit_settings *s = &((fit_ctx *)base)->s;
    mrs_error e;
    mrs_error_clear(&e);
    if (o->ival ? mrs_fit_global_parse(arg, &s->global, &e)
                : mrs_fit_method_parse(arg, &s->method, &e))
        return cli_refused(o, &e, err);
    return MRS_OK;
}

#define CTX(f) offsetof(fit_ctx, f)

static const cli_opt TARGET_ROWS[] = {
    {.kind = CLI_STRING, .name = "target", .offset = CTX(target), .arg = "FRF.csv",
     .help = "match the |H| of a frf.csv written by 'mrsusp identify' (default: identify REC "
             "itself with the pipeline options below)"},
    {0}};

static const cli_opt FITTED_ROWS[] = {
    {.kind = CLI_STRING, .name = "fit-params", .offset = CTX(fit_params), .arg = "K,K,...",
     .help = "default: c_ge,c_re,c_t,c_us,k_t_fr,k_t_fl,f_res,zeta_res,g_res (the paper's). A "
             "group key without its suffix (c_us, c_t, k_t) is one common factor on all its "
             "members; list the suffixed keys (c_us_fr,c_us_fl,...) to fit them one by one"},
    {.kind = CLI_REPEAT, .name = "bounds", .offset = CTX(bounds), .offset2 = CTX(n_bounds),
     .max = 2 * MRS_FIT_MAX_PARAMS, .arg = "KEY=LO:HI",
     .help = "bounds of a fitted key in its unit (repeatable; for a group every member stays "
             "inside; an empty side keeps the default)"},
    {.kind = CLI_DOUBLE, .name = "bound-factor", .offset = CTX(s.bound_factor), .arg = "F",
     .help = "default bounds start/F .. start*F (default 3)"},
    {0}};

static const cli_opt ERROR_ROWS[] = {
    {.kind = CLI_PAIR, .name = "band", .offset = CTX(s.f_lo), .offset2 = CTX(s.f_hi),
     .arg = "LO,HI", .help = "band of the error [Hz] (default 1,25)"},
    {.kind = CLI_CALL, .name = "exclude", .arg = "LO:HI[@r|@l]", .call = call_exclude,
     .help = "leave a band out [Hz], on both paths or on the right (r) or left (l) path only; "
             "HI may be 'inf' (repeatable)"},
    {.kind = CLI_FLAG, .name = "paper-bands", .offset = CTX(paper_bands), .ival = 1,
     .help = "the paper's exclusions: above 21.5 Hz on the right and 14.5-18 Hz on the left"},
    {.kind = CLI_FLAG, .name = "keep-harmonic-bands", .offset = CTX(s.exclude_harmonics),
     .ival = 0, .help = "do not leave out the removed harmonic bands"},
    {0}};

static const cli_word DRIVES[] = {{"auto", MRS_DRIVE_AUTO},
                                  {"road", MRS_DRIVE_ROAD},
                                  {"estimate", MRS_DRIVE_ESTIMATE},
                                  {"protocol", MRS_DRIVE_PROTOCOL},
                                  {NULL, 0}};

static const cli_opt DRIVE_ROWS[] = {
    {.kind = CLI_CHOICE, .name = "drive", .offset = CTX(s.drive),
     .arg = "auto|road|estimate|protocol", .words = DRIVES,
     .help = "the model's road: road (the recording's z_r_fr, z_r_fl), estimate (each "
             "exciter's phase and amplitude from z_sa at the start parameters), protocol (eq. 1 "
             "from f_exc with --phase-offset: v0.1), auto (default: road with z_r, else "
             "estimate)"},
    {.kind = CLI_DOUBLE, .name = "lead-in", .offset = CTX(s.lead_in), .arg = "S|auto",
     .words = (const cli_word[]){{"auto", -1.0}, {NULL, 0}},
     .help = "road, estimate: lead-in before the first sample in phase with the road (default "
             "auto: 0 for mrsusp's own uncut recordings, else 5)"},
    {.kind = CLI_CALL, .name = "phase-offset", .arg = "RAD|auto", .call = call_phase,
     .help = "protocol: exciter phase shift (default auto: from z_r, else the metadata "
             "'phase_offset', else 0)"},
    {.kind = CLI_UINT, .name = "sim-decimate", .offset = CTX(s.sim_decimate), .arg = "Q",
     .help = "simulate at fs/Q, taking every Q-th measured input sample (default auto: twice "
             "the analysis rate, 5 for a 10 kHz recording; 1: the recording's rate)"},
    {0}};

/* Seeds are recorded and read back as 31-bit numbers; 0 threads stands for
 * the OpenMP default. */
static const cli_opt OPTIMISER_ROWS[] = {
    {.kind = CLI_CALL, .name = "method", .arg = "M", .call = call_optimiser, .ival = 0,
     .help = "bobyqa (default), sbplx, neldermead, cobyla (derivative-free, sequential), "
             "lbfgs, mma (finite-difference gradient, its n+1 evaluations in parallel)"},
    {.kind = CLI_CALL, .name = "global", .arg = "G", .call = call_optimiser, .ival = 1,
     .help = "none (default), crs2, isres, direct: a global stage first"},
    {.kind = CLI_SIZE, .name = "global-evals", .offset = CTX(s.global_maxeval), .arg = "N",
     .help = "evaluations of the global stage (default 200)"},
    {.kind = CLI_SIZE, .name = "starts", .offset = CTX(s.starts), .arg = "N",
     .help = "local runs in parallel: the start point, then N-1 random points inside the "
             "bounds (default 1)"},
    {.kind = CLI_SIZE, .name = "max-evals", .offset = CTX(s.maxeval), .arg = "N",
     .help = "evaluations per local run (default 400)"},
    {.kind = CLI_DOUBLE, .name = "max-time", .offset = CTX(s.maxtime), .arg = "S",
     .help = "stop after S seconds with the best point (default 0: no limit)"},
    {.kind = CLI_DOUBLE, .name = "xtol", .offset = CTX(s.xtol), .arg = "X",
     .help = "tolerance on ln(value/start) (default 1e-4)"},
    {.kind = CLI_DOUBLE, .name = "ftol", .offset = CTX(s.ftol), .arg = "X",
     .help = "relative tolerance on the error (default 1e-10)"},
    {.kind = CLI_ULONG, .name = "seed", .offset = CTX(s.seed), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 0, .hi = 2147483647.0,
     .help = "random starts and global stage (default 1)"},
    {.kind = CLI_INT, .name = "threads", .offset = CTX(s.threads), .arg = "N",
     .check = CLI_MIN, .lo = 1, .help = "OpenMP threads (default: all)"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Target:", TARGET_ROWS, 0, NULL, NULL},
    {"Fitted parameters (keys as in 'mrsusp params --keys'):", FITTED_ROWS, 0, NULL, NULL},
    {"Error:", ERROR_ROWS, 0, NULL, NULL},
    {"Driving the model:", DRIVE_ROWS, 0, NULL, NULL},
    {NULL, CLI_SIM_INTEGRATION, CTX(s.sim), NULL,
     "Integration and settling default to the recording's metadata (as 'mrsusp simulate' "
     "wrote it), else to simulate's defaults."},
    {"Identification pipeline (as for 'mrsusp identify'; defaults: the paper's):",
     CLI_PIPELINE, CTX(s.ident), "inputs output", NULL},
    {NULL, CLI_RECORDING, CTX(rec), NULL, NULL},
    {NULL, CLI_PIPELINE, CTX(s.ident), "no-spring-compensation fs-target", NULL},
    {NULL, CLI_WINDOW, CTX(s.ident), NULL, NULL},
    {NULL, CLI_PIPELINE, CTX(s.ident), "f0 band-halfwidth nperseg noverlap nfft", NULL},
    {"Optimiser (NLopt, in log-parameter space, bounded):", OPTIMISER_ROWS, 0, NULL, NULL},
    {"Model:", CLI_MODEL_ROWS, CTX(mo), NULL, "The parameters are the start point."},
    {"Output:", CLI_OUTPUT, CTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

const cli_command CLI_FIT = {
    .name = "fit",
    .usage = "fit REC.csv|REC.mat -o DIR [options]",
    .about =
        "Fit vehicle-model parameters so that the simulated control-related paths\n"
        "|H_r|, |H_l| match the measured ones over 1-25 Hz (SPEC §6, paper sec. 4.3,\n"
        "eq. 17). The model is driven by the recording's own inputs: its measured\n"
        "front currents i_fr, i_fl (rear i_rr, i_rl if present, else 0 A) and its\n"
        "measured road, the exciter displacements z_r_fr, z_r_fl (when the recording\n"
        "lacks them: the exciter frequencies with each exciter's phase and amplitude\n"
        "estimated from the deflections z_sa_fr, z_sa_fl at the start parameters;\n"
        "summary.json's 'drive' says which), after a lead-in in phase with that road.\n"
        "Every simulated recording goes through the same identification pipeline, with\n"
        "the same settings, as the target. The error is the mean squared difference\n"
        "of log10|H| over both paths and the band, leaving out the removed\n"
        "road-harmonic bands, bins where either estimate is invalid, and the bands\n"
        "given with --exclude.\n\n"
        "Writes DIR/fitted.cfg (the fitted parameter set: load it with --params),\n"
        "DIR/summary.json (error_before, error_after, fitted: key -> value, start\n"
        "values, factors, bounds, evaluations, time), the overlay figure\n"
        "DIR/fit.png/.svg (with fit.csv and fit.gp; the paper's Fig. 12),\n"
        "DIR/params.cfg (the start parameters) and DIR/command.txt. The time-domain\n"
        "check of the result: 'mrsusp simulate --replay REC --params DIR/fitted.cfg'.\n"
        "Ctrl-C stops the fit and writes DIR with the best point so far (exit status\n"
        "130); a second Ctrl-C while its figure is drawn removes DIR.\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(fit_ctx),
    .init = init,
    .finish = finish,
    .min_operands = 1,
    .max_operands = 1,
    .missing_operand = "missing the recording file",
};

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
        rc = cli_output_open(cmd, &x->out, &od);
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
