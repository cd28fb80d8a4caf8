/* mrsusp fit: its option table, help and the settings the options fill
 * (SPEC §6; the run is cmd_fit.c). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "fit_options.h"
#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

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

