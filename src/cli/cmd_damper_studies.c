/* mrsusp damper modulation and damper benchmark: the modulation effect of
 * Fig. 8 (SPEC §8) and the Noël–Schoukens Bouc–Wen benchmark; the studies,
 * files and figures are the damper module's (damper.h). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "options.h"

/* ---- modulation ------------------------------------------------------------- */

typedef struct mod_ctx {
    mrs_damper_mod_options o;
    double bw[16];
    size_t n_bw;
    cli_model_opts mo;
    cli_output out;
} mod_ctx;

#define MCTX(f) offsetof(mod_ctx, f)

static const cli_opt MOD_ROWS[] = {
    {.kind = CLI_LIST, .name = "bandwidths", .offset = MCTX(bw), .offset2 = MCTX(n_bw),
     .max = 16, .arg = "HZ[,HZ...]", .help = "current bandwidths (default 5,11,25)"},
    {.kind = CLI_DOUBLE, .name = "piston-frequency", .offset = MCTX(o.piston_frequency_hz),
     .arg = "HZ", .help = "carrier (default 12)"},
    {.kind = CLI_DOUBLE, .name = "piston-amplitude", .offset = MCTX(o.piston_amplitude_m),
     .arg = "M", .help = "carrier amplitude (default 0.001)"},
    {.kind = CLI_DOUBLE, .name = "current-mean", .offset = MCTX(o.current_mean_a), .arg = "A",
     .help = "mean current (default 0.36)"},
    {.kind = CLI_DOUBLE, .name = "current-std", .offset = MCTX(o.current_std_a), .arg = "A",
     .help = "its standard deviation (default 0.15)"},
    {.kind = CLI_DOUBLE, .name = "fs", .offset = MCTX(o.fs), .arg = "HZ",
     .help = "simulation rate (default 2000)"},
    {.kind = CLI_DOUBLE, .name = "duration", .offset = MCTX(o.duration_s), .arg = "S",
     .help = "recorded length (default 64)"},
    {.kind = CLI_DOUBLE, .name = "segment", .offset = MCTX(o.welch_segment_s), .arg = "S",
     .help = "Welch segment (default 4)"},
    {.kind = CLI_DOUBLE, .name = "f-max", .offset = MCTX(o.f_max_hz), .arg = "HZ",
     .help = "PSD range (default 50)"},
    {.kind = CLI_DOUBLE, .name = "excess-db", .offset = MCTX(o.excess_db), .arg = "DB",
     .help = "sideband: force PSD above the constant case by (default 10)"},
    {.kind = CLI_DOUBLE, .name = "drop-db", .offset = MCTX(o.sideband_drop_db), .arg = "DB",
     .help = "... and within DB of the sideband's peak excess (default 20)"},
    {.kind = CLI_ULONG, .name = "seed", .offset = MCTX(o.seed), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 0, .hi = 2147483647.0,
     .help = "seed of the random currents (default 1)"},
    {0}};

static const cli_section MOD_SECTIONS[] = {
    {"Modulation:", MOD_ROWS, 0, NULL, NULL},
    {"Model:", CLI_MODEL_ROWS, MCTX(mo), NULL, NULL},
    {"Output:", CLI_OUTPUT, MCTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

static void mod_init(void *ctx, const void *user)
{
    (void)user;
    mod_ctx *x = ctx;
    mrs_damper_mod_options_default(&x->o);
    const double bw[3] = {5.0, 11.0, 25.0};
    memcpy(x->bw, bw, sizeof bw);
    x->n_bw = 3;
    cli_output_default(&x->out);
}

const cli_command CLI_DAMPER_MODULATION = {
    .name = "damper modulation",
    .usage = "damper modulation [--bandwidths 5,11,25] [options] -o DIR",
    .about = "The modulation effect (Fig. 8): sinusoidal piston motion (carrier) and a\n"
             "random current per bandwidth - the simulator's band-limited current (Gaussian\n"
             "noise, brick-wall FFT filter; mean and std exact after clamping to\n"
             "[0, i_max]; bandwidth k of the list uses stream k-1 of --seed) - plus the\n"
             "constant-current case. Welch PSDs (Hann, segment --segment s, 50 % overlap,\n"
             "mean removed per segment) of current and force up to --f-max Hz.\n\n"
             "Writes DIR/psd.csv, DIR/summary.json (per case: achieved mean/std, clamped\n"
             "samples, sideband_lo_hz/sideband_hi_hz, force PSD at f0, 2f0 ... 5f0), the\n"
             "modulation figure, DIR/params.cfg, DIR/command.txt.\n",
    .sections = MOD_SECTIONS,
    .ctx_size = sizeof(mod_ctx),
    .init = mod_init,
};

int cli_damper_modulation_run(void *ctx, const cli_parsed *P, int argc, char **argv)
{
    (void)P;
    mod_ctx *x = ctx;
    const char *cmd = "damper modulation";
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    mrs_output_dir *od = NULL;
    int rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (rc)
        return rc;
    mrs_damper_mod_result r;
    mrs_status st = mrs_damper_modulation(&p, &x->o, x->bw, x->n_bw, &r, &err);
    if (st == MRS_EINVAL) { /* an option out of range: a usage error naming it */
        mrs_output_dir_destroy(od);
        return cli_usage_error(cmd, "%s", err.msg);
    }
    char *cl = cli_command_line(argc, argv);
    const mrs_output_options oo = cli_output_writer_options(&x->out, cl);
    if (!st) {
        st = mrs_damper_write_modulation(&r, mrs_output_dir_path(od), &oo, &err);
        for (size_t k = 0; !st && k < r.ncases; k++)
            if (r.cases[k].clamped)
                cli_warn(cmd, "%s: %zu current samples clamped to [0, %g] A",
                         k == 0 ? "constant" : "random case", r.cases[k].clamped, p.i_max);
        mrs_damper_mod_result_free(&r);
    }
    mrs_free(cl);
    return st ? cli_output_fail(cmd, od, &err)
              : cli_output_close(cmd, &x->out, od, argc, argv, &p, 0);
}

/* ---- benchmark ---------------------------------------------------------------- */

typedef struct bench_ctx {
    const char *data;
    size_t sweep_samples;
    int interp;
    cli_model_opts mo;
    cli_output out;
} bench_ctx;

#define BCTX(f) offsetof(bench_ctx, f)
_Static_assert(sizeof(mrs_interp) == sizeof(int), "--interp stores an int");

static const cli_word INTERP[] = {
    {"bandlimited", MRS_INTERP_BANDLIMITED}, {"linear", MRS_INTERP_LINEAR}, {NULL, 0}};

static const cli_opt BENCH_ROWS[] = {
    {.kind = CLI_STRING, .name = "data", .offset = BCTX(data), .arg = "DIR", .required = 1,
     .help = "folder with uval_multisine.mat, yval_multisine.mat, uval_sinesweep.mat, "
             "yval_sinesweep.mat (750 Hz)"},
    {.kind = CLI_SIZE, .name = "sweep-samples", .offset = BCTX(sweep_samples), .arg = "N",
     .check = CLI_MAX, .hi = 1e8, .help = "use only the first N sweep samples (default all)"},
    {.kind = CLI_CHOICE, .name = "interp", .offset = BCTX(interp), .arg = "bandlimited|linear",
     .words = INTERP, .help = "input interpolation (default bandlimited; linear for comparison)"},
    {0}};

static const cli_section BENCH_SECTIONS[] = {
    {"Benchmark:", BENCH_ROWS, 0, NULL, NULL},
    {"Output:", CLI_OUTPUT, BCTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

static void bench_init(void *ctx, const void *user)
{
    (void)user;
    bench_ctx *x = ctx;
    x->interp = MRS_INTERP_BANDLIMITED;
    cli_output_default(&x->out);
}

const cli_command CLI_DAMPER_BENCHMARK = {
    .name = "damper benchmark",
    .usage = "damper benchmark --data DIR [--sweep-samples N] [options] -o DIR",
    .about = "The Noel-Schoukens Bouc-Wen benchmark: m y'' + c y' + k y + z = u with the\n"
             "Bouc-Wen element z' = A y' - alpha |y'| |z|^(n-1) z - beta y' |z|^n\n"
             "(m 2, c 10, k 5e4, A 5e4, alpha 800, beta -1100, n 1), driven by the official\n"
             "inputs: the multisine period to periodic steady state, the sweep from rest.\n"
             "The input is interpolated band-limitedly (FFT zero padding x20) and the\n"
             "system integrated with RK4 at 7.5 kHz.\n\n"
             "Writes DIR/summary.json (multisine_error_db, sweep_error_db: error RMS relative\n"
             "to the output RMS, in dB; targets -60 and -45 dB), DIR/multisine.csv,\n"
             "DIR/sweep.csv (u, y_ref, y_sim, error) and the benchmark figure.\n",
    .sections = BENCH_SECTIONS,
    .ctx_size = sizeof(bench_ctx),
    .init = bench_init,
};

int cli_damper_benchmark_run(void *ctx, const cli_parsed *P, int argc, char **argv)
{
    (void)P;
    bench_ctx *x = ctx;
    const char *cmd = "damper benchmark";
    mrs_error err = {0};
    mrs_params p;
    mrs_params_default(&p);
    mrs_output_dir *od = NULL;
    int rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (rc)
        return rc;
    mrs_bw_benchmark_result ms, sw;
    memset(&ms, 0, sizeof ms);
    memset(&sw, 0, sizeof sw);
    const mrs_interp in = (mrs_interp)x->interp;
    mrs_status st = mrs_bw_benchmark_run(NULL, x->data, "val_multisine", 0, 1, in, &ms, &err);
    if (!st)
        st = mrs_bw_benchmark_run(NULL, x->data, "val_sinesweep", x->sweep_samples, 0, in, &sw,
                                  &err);
    char *cl = cli_command_line(argc, argv);
    const mrs_output_options oo = cli_output_writer_options(&x->out, cl);
    if (!st)
        st = mrs_damper_write_benchmark(&ms, &sw, mrs_output_dir_path(od), &oo, &err);
    mrs_bw_benchmark_result_free(&ms);
    mrs_bw_benchmark_result_free(&sw);
    mrs_free(cl);
    return st ? cli_output_fail(cmd, od, &err)
              : cli_output_close(cmd, &x->out, od, argc, argv, &p, 0);
}

