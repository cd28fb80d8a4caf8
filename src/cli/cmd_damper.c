/* mrsusp damper loops|modulation|benchmark|fit: the MR damper studies of the
 * paper's sec. 2.3 and 3.3 (SPEC §8), the Noël–Schoukens Bouc–Wen benchmark and
 * fitting the damper model to test data (issue 4). The studies, their files
 * and figures are the damper module's (damper.h); this file parses the
 * options, calls it and reports. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/damper.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"



static const char *const HELP =
    "usage: mrsusp damper loops|modulation|benchmark|fit [OPTIONS] -o DIR\n\n"
    "MR damper characteristics of the Bouc-Wen model (paper sec. 2.3, 3.3; SPEC 8):\n"
    "  loops       force-velocity loops under sinusoidal piston motion (Fig. 4)\n"
    "  modulation  PSDs of a randomly modulated damper force (Fig. 8)\n"
    "  benchmark   the Noel-Schoukens Bouc-Wen benchmark (integration check)\n"
    "  fit         fit the damper model to test data (or to synthetic data)\n\n"
    "Each writes DIR/summary.json, CSV data, figures (PNG+SVG with their CSV and\n"
    "gnuplot script), DIR/params.cfg and DIR/command.txt. Every subcommand takes\n"
    "--no-figures (no figures) and --no-render (figure data and gnuplot scripts, but\n"
    "gnuplot is not run); a figure gnuplot cannot draw fails the command.\n"
    "`mrsusp damper SUBCOMMAND --help` lists its options.\n";

static const char *const HELP_LOOPS =
    "usage: mrsusp damper loops [--case F_HZ,AMP_M,CURRENT_A]... [--samples N]\n"
    "                           [--params FILE] [--set KEY=VALUE]... [--no-figures]\n"
    "                           [--no-render] -o DIR\n\n"
    "Steady-state force-velocity and force-displacement loops of one MR damper\n"
    "(eqs. 7-9) under x(t) = X sin(2 pi f t) at a constant current, integrated with\n"
    "GSL rkf45 (tolerance 1e-10) from rest until periodic. Default cases (Fig. 4):\n"
    "6 Hz / 5 mm at 0, 0.37, 0.5, 0.63, 0.8, 1.15, 1.4 A, and 1.4 A at\n"
    "1.5 Hz / 15 mm, 6 Hz / 5 mm, 20 Hz / 2 mm.\n\n"
    "  --case F,X,I      one case: frequency [Hz], amplitude [m], current [A]\n"
    "                    (repeatable; replaces the defaults)\n"
    "  --samples N       samples per period (default 2000)\n"
    "  --params FILE     parameter file (bw_gamma, bw_lambda, bw_c, bw_n, bw_eps,\n"
    "                    bw_s, i_max are used)\n"
    "  --set KEY=VALUE   override one parameter\n"
    "  --no-figures      write no figures\n"
    "  --no-render       figure data and scripts only (gnuplot not run)\n"
    "  -o DIR            output folder (created)\n\n"
    "Output: loops.csv (phase, then x_k [m], v_k [m/s], F_k [N], p_k per case k),\n"
    "summary.json (per case frequency_hz, amplitude_m, current_a, peak_force_n,\n"
    "loop_width_mps, force_gap_n, energy_per_cycle_j), loops_fv and loops_fx figures.\n"
    "Loop width: the velocity difference between the two branches where the force\n"
    "crosses zero (the force gap at v = 0 is 2 gamma p_sat whatever the frequency).\n";

static const char *const HELP_MOD =
    "usage: mrsusp damper modulation [--bandwidths 5,11,25] [--piston-frequency 12]\n"
    "        [--piston-amplitude 0.001] [--current-mean 0.36] [--current-std 0.15]\n"
    "        [--fs 2000] [--duration 64] [--segment 4] [--f-max 50] [--excess-db 10]\n"
    "        [--drop-db 20] [--seed 1] [--params FILE] [--set KEY=VALUE]...\n"
    "        [--no-figures] [--no-render] -o DIR\n\n"
    "The modulation effect (Fig. 8): sinusoidal piston motion (carrier) and a\n"
    "random current per bandwidth - the simulator's band-limited current (Gaussian\n"
    "noise, brick-wall FFT filter; mean and std exact after clamping to\n"
    "[0, i_max]; bandwidth k of the list uses stream k-1 of --seed) - plus the\n"
    "constant-current case. Welch PSDs (Hann, segment --segment s, 50 % overlap,\n"
    "mean removed per segment) of current and force up to --f-max Hz.\n\n"
    "  --bandwidths LIST     current bandwidths [Hz] (default 5,11,25)\n"
    "  --piston-frequency F  carrier [Hz] (12)    --piston-amplitude X  [m] (0.001)\n"
    "  --current-mean A      [A] (0.36)           --current-std A       [A] (0.15)\n"
    "  --fs HZ               simulation rate (2000) --duration S  recorded length (64)\n"
    "  --segment S           Welch segment [s] (4)  --f-max HZ   PSD range (50)\n"
    "  --excess-db DB        sideband: force PSD above the constant case by (10)\n"
    "  --drop-db DB          ... and within DB of the sideband's peak excess (20)\n"
    "  --seed N              seed of the random currents (1)\n\n"
    "Output: psd.csv, summary.json (per case: achieved mean/std, clamped samples,\n"
    "sideband_lo_hz/sideband_hi_hz, force PSD at f0, 2f0 ... 5f0), modulation figure.\n";

static const char *const HELP_BENCH =
    "usage: mrsusp damper benchmark --data DIR [--sweep-samples N]\n"
    "        [--interp bandlimited|linear] [--no-figures] [--no-render] -o DIR\n\n"
    "The Noel-Schoukens Bouc-Wen benchmark: m y'' + c y' + k y + z = u with the\n"
    "Bouc-Wen element z' = A y' - alpha |y'| |z|^(n-1) z - beta y' |z|^n\n"
    "(m 2, c 10, k 5e4, A 5e4, alpha 800, beta -1100, n 1), driven by the official\n"
    "inputs: the multisine period to periodic steady state, the sweep from rest.\n"
    "The input is interpolated band-limitedly (FFT zero padding x20) and the\n"
    "system integrated with RK4 at 7.5 kHz.\n\n"
    "  --data DIR          folder with uval_multisine.mat, yval_multisine.mat,\n"
    "                      uval_sinesweep.mat, yval_sinesweep.mat (750 Hz)\n"
    "  --sweep-samples N   use only the first N sweep samples (default all)\n"
    "  --interp MODE       bandlimited (default) or linear (for comparison)\n"
    "  --no-figures        write no figures\n"
    "  --no-render         figure data and scripts only (gnuplot not run)\n\n"
    "Output: summary.json (multisine_error_db, sweep_error_db: error RMS relative to\n"
    "the output RMS, in dB; targets -60 and -45 dB), multisine.csv, sweep.csv\n"
    "(u, y_ref, y_sim, error) and the benchmark figure.\n";

static const char *const HELP_FIT =
    "usage: mrsusp damper fit FILE... [OPTIONS] -o DIR\n"
    "       mrsusp damper fit --synthetic levels|direct [--noise 0.01] [--seed N] -o DIR\n\n"
    "Fit the MR damper model (eqs. 7-9) to force test data by least squares\n"
    "(NLopt, bounded BOBYQA; gamma and c solved linearly for each trial).\n"
    "  levels: the paper's procedure - one fit per constant-current level over all\n"
    "          its tests, then cubic polynomials in the current (>= 4 levels);\n"
    "  direct: the 12 polynomial coefficients at once (random-control data).\n"
    "A viscous + Coulomb model (c(u) v + f_c(u) sgn v, cubic in u) is fitted the same\n"
    "way for comparison. Each file (CSV or MAT) is one test; its first\n"
    "--train-fraction is fitted, the rest is held out and reported.\n\n"
    "  --method M          levels, direct or auto (default: levels when every test\n"
    "                      has a constant control and there are >= 4 levels)\n"
    "  --velocity NAME     velocity channel (default v); --velocity none: differentiate\n"
    "  --displacement NAME displacement channel (default x)\n"
    "  --control NAME      control channel (default i)\n"
    "  --current A         constant control for files without a control channel\n"
    "  --force NAME        force channel (default F)\n"
    "  --map TO=FROM,...   rename channels first (e.g. --map F=Force)\n"
    "  --fs HZ             sample rate for files that state none\n"
    "  --length-unit U     m (default), cm or mm: unit of displacement and velocity\n"
    "  --force-scale X     newtons per file unit with sign, or auto (default): the sign\n"
    "                      that makes force and velocity correlate negatively (the\n"
    "                      model's F = -gamma p - c v)\n"
    "  --control-range LO,HI  valid range of the control signal in its own unit\n"
    "                      (default 0,i_max: a current in A). The model input is\n"
    "                      u = control - LO with i_max = HI - LO (a voltage-controlled\n"
    "                      damper: e.g. --control-range -0.5,2.7). A sample outside is\n"
    "                      an error.\n"
    "  --train-fraction F  fitted share of each test (default 0.7)\n"
    "  --warmup S          seconds at the start of each test not in the loss (0.1)\n"
    "  --fit-eps           also fit epsilon      --offset  fit a constant force\n"
    "  --lag               fit a first-order lag of the control (direct only)\n"
    "  --global            global search (GN_CRS2_LM) before the local one\n"
    "  --maxeval N         local evaluations per search (1000)\n"
    "  --synthetic M       no files: make tests with the current parameters (Table 1\n"
    "                      by default) plus --noise (fraction of the force RMS, 0.01):\n"
    "                      levels = 7 currents x 3 sinusoidal cases, direct = 8 s of\n"
    "                      random control; the recovery is reported\n"
    "  --params FILE, --set KEY=VALUE  starting parameters (and i_max)\n"
    "  --no-figures        write no figures\n"
    "  --no-render         figure data and scripts only (gnuplot not run)\n\n"
    "Output: fitted.cfg (a parameter file that `mrsusp simulate --params` loads),\n"
    "summary.json (NRMS per test on the fitted and held-out parts for both models,\n"
    "parameters, levels), fit_K.csv and overlay figures fit_K_overlay.\n"
    "NRMS = RMS(model - measured) / std(measured).\n";

/* ---- what every subcommand shares ------------------------------------- */

#define COMMON_OPTS                                                                     \
    {"params", required_argument, NULL, 'P'}, {"set", required_argument, NULL, 'S'},    \
        {"no-figures", no_argument, NULL, 'N'}, {"no-render", no_argument, NULL, 'R'},  \
        {"help", no_argument, NULL, 'h'}

/* --params/--set, --no-figures, --no-render, -o. */
typedef struct common_opts {
    cli_model_opts mo;
    const char *dir;
    mrs_output_options out;
    char *command_line; /* out.command, owned (make_output) */
    int exitc;          /* exit code when next_option() returned OPT_EXIT */
} common_opts;

enum { OPT_END = -1, OPT_EXIT = -2 };

static void common_opts_init(common_opts *co)
{
    memset(co, 0, sizeof *co);
    mrs_output_options_default(&co->out);
    optind = 0;
}

/* getopt_long over @p opts (COMMON_OPTS first), handling the shared options
 * and getopt's complaints: returns the next subcommand option, OPT_END when
 * the options are done, or OPT_EXIT with co->exitc set (0 after --help).
 * Start with common_opts_init(). */
static int next_option(const char *cmd, const char *help, int argc, char **argv,
                       const struct option *opts, common_opts *co)
{
    opterr = 0;
    for (;;) {
        const int c = getopt_long(argc, argv, ":o:h", opts, NULL);
        switch (c) {
        case -1: return OPT_END;
        case 'P':
        case 'S':
            if (cli_model_opts_add(cmd, &co->mo, optarg, c == 'P')) {
                co->exitc = CLI_EXIT_USAGE;
                return OPT_EXIT;
            }
            break;
        case 'N': co->out.figures = 0; break;
        case 'R': co->out.render = 0; break;
        case 'o': co->dir = optarg; break;
        case 'h':
            fputs(help, stdout);
            co->exitc = CLI_EXIT_OK;
            return OPT_EXIT;
        case ':':
        case '?':
            co->exitc = cli_option_error(cmd, c, argv);
            return OPT_EXIT;
        default: return c;
        }
    }
}

/* After the options: no operands left (unless @p operands) and -o given. */
static int end_of_options(const char *cmd, int argc, char **argv, const common_opts *co,
                          int operands)
{
    if (!operands && optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!co->dir)
        return cli_usage_error(cmd, "the output folder is missing (-o DIR)");
    return CLI_EXIT_OK;
}

/* The output folder with its run information (params.cfg, command.txt);
 * co->out.command gets the command line (freed by done()). */
static int make_output(const char *cmd, common_opts *co, int argc, char **argv,
                       const mrs_params *p)
{
    mrs_error err = {0};
    if (cli_make_dir(co->dir, &err) || cli_write_run_info(co->dir, argc, argv, p, &err))
        return cli_fail(cmd, &err);
    co->command_line = cli_command_line(argc, argv);
    co->out.command = co->command_line;
    return CLI_EXIT_OK;
}

/* The exit code for a library status; frees what make_output() made. */
static int done(const char *cmd, common_opts *co, mrs_status st, const mrs_error *err)
{
    mrs_free(co->command_line);
    co->command_line = NULL;
    return st == MRS_OK ? CLI_EXIT_OK : cli_fail(cmd, err);
}

/* ---- loops ------------------------------------------------------------ */

typedef struct loops_args {
    common_opts co;
    long nsamp;
    mrs_damper_sine_case cases[64];
    size_t nc;
} loops_args;

/* OPT_END to go on, else the exit code. */
static int parse_loops(const char *cmd, int argc, char **argv, loops_args *a)
{
    static const struct option opts[] = {COMMON_OPTS,
                                         {"case", required_argument, NULL, 'c'},
                                         {"samples", required_argument, NULL, 'n'},
                                         {NULL, 0, NULL, 0}};
    common_opts_init(&a->co);
    a->nsamp = 2000;
    a->nc = 0;
    int c, rc = 0;
    while ((c = next_option(cmd, HELP_LOOPS, argc, argv, opts, &a->co)) >= 0) {
        switch (c) {
        case 'n': rc = cli_parse_long(cmd, "--samples", optarg, 16, 10000000, &a->nsamp); break;
        case 'c': {
            double v[3];
            size_t k;
            if (a->nc >= 64)
                return cli_usage_error(cmd, "--case: at most 64 cases");
            rc = cli_parse_double_list(cmd, "--case", optarg, -1e9, 1e9, v, 3, &k);
            if (!rc && k != 3)
                return cli_usage_error(cmd, "--case '%s': needs F_HZ,AMP_M,CURRENT_A", optarg);
            if (!rc) {
                mrs_damper_sine_case sc = {v[0], v[1], v[2]};
                a->cases[a->nc++] = sc;
            }
            break;
        }
        default: return cli_option_error(cmd, c, argv);
        }
        if (rc)
            return CLI_EXIT_USAGE;
    }
    if (c == OPT_EXIT)
        return a->co.exitc;
    return end_of_options(cmd, argc, argv, &a->co, 0) ? CLI_EXIT_USAGE : OPT_END;
}

static int cmd_loops(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper loops";
    loops_args a;
    int rc = parse_loops(cmd, argc, argv, &a);
    if (rc != OPT_END)
        return rc;
    if (a.nc == 0)
        a.nc = mrs_damper_default_cases(a.cases, 64);
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&a.co.mo, &p, &err))
        return cli_fail(cmd, &err);
    for (size_t k = 0; k < a.nc; k++)
        if (a.cases[k].current_a < 0.0 || a.cases[k].current_a > p.i_max)
            return cli_usage_error(cmd, "--case %zu: current %g A outside the model's range "
                                   "[0, %g] A", k + 1, a.cases[k].current_a, p.i_max);
    if ((rc = make_output(cmd, &a.co, full_argc, full_argv, &p)) != CLI_EXIT_OK)
        return rc;
    mrs_damper_loop *loops = mrs_calloc(a.nc, sizeof *loops);
    mrs_status st = loops ? MRS_OK : mrs_error_set(&err, MRS_ENOMEM, "out of memory");
    for (size_t k = 0; k < a.nc && st == MRS_OK; k++)
        if ((st = mrs_damper_sine_loop(&p, &a.cases[k], (size_t)a.nsamp, &loops[k], &err)))
            mrs_error_prefix(&err, "case %zu: ", k + 1);
    if (st == MRS_OK)
        st = mrs_damper_write_loops(loops, a.nc, a.co.dir, &a.co.out, &err);
    for (size_t k = 0; loops && k < a.nc; k++)
        mrs_damper_loop_free(&loops[k]);
    mrs_free(loops);
    return done(cmd, &a.co, st, &err);
}

/* ---- modulation ------------------------------------------------------- */

typedef struct mod_args {
    common_opts co;
    mrs_damper_mod_options o;
    double bw[16];
    size_t nbw;
} mod_args;

static int parse_modulation(const char *cmd, int argc, char **argv, mod_args *a)
{
    enum { O_BW = 256, O_PF, O_PA, O_CM, O_CS, O_FS, O_DUR, O_SEG, O_FMAX, O_EX, O_DROP, O_SEED };
    static const struct option opts[] = {COMMON_OPTS,
                                         {"bandwidths", required_argument, NULL, O_BW},
                                         {"piston-frequency", required_argument, NULL, O_PF},
                                         {"piston-amplitude", required_argument, NULL, O_PA},
                                         {"current-mean", required_argument, NULL, O_CM},
                                         {"current-std", required_argument, NULL, O_CS},
                                         {"fs", required_argument, NULL, O_FS},
                                         {"duration", required_argument, NULL, O_DUR},
                                         {"segment", required_argument, NULL, O_SEG},
                                         {"f-max", required_argument, NULL, O_FMAX},
                                         {"excess-db", required_argument, NULL, O_EX},
                                         {"drop-db", required_argument, NULL, O_DROP},
                                         {"seed", required_argument, NULL, O_SEED},
                                         {NULL, 0, NULL, 0}};
    common_opts_init(&a->co);
    mrs_damper_mod_options *o = &a->o;
    mrs_damper_mod_options_default(o);
    static const double bw_default[3] = {5.0, 11.0, 25.0};
    memcpy(a->bw, bw_default, sizeof bw_default);
    a->nbw = 3;
    int c, rc = 0;
    long lv;
    while ((c = next_option(cmd, HELP_MOD, argc, argv, opts, &a->co)) >= 0) {
        switch (c) {
        case O_BW: rc = cli_parse_double_list(cmd, "--bandwidths", optarg, 1e-6, 1e6, a->bw, 16, &a->nbw); break;
        case O_PF: rc = cli_parse_double(cmd, "--piston-frequency", optarg, 1e-3, 1e5, &o->piston_frequency_hz); break;
        case O_PA: rc = cli_parse_double(cmd, "--piston-amplitude", optarg, 1e-9, 1.0, &o->piston_amplitude_m); break;
        case O_CM: rc = cli_parse_double(cmd, "--current-mean", optarg, -1e3, 1e3, &o->current_mean_a); break;
        case O_CS: rc = cli_parse_double(cmd, "--current-std", optarg, 0.0, 1e3, &o->current_std_a); break;
        case O_FS: rc = cli_parse_double(cmd, "--fs", optarg, 10.0, 1e6, &o->fs); break;
        case O_DUR: rc = cli_parse_double(cmd, "--duration", optarg, 1e-3, 1e6, &o->duration_s); break;
        case O_SEG: rc = cli_parse_double(cmd, "--segment", optarg, 1e-3, 1e6, &o->welch_segment_s); break;
        case O_FMAX: rc = cli_parse_double(cmd, "--f-max", optarg, 1e-3, 1e6, &o->f_max_hz); break;
        case O_EX: rc = cli_parse_double(cmd, "--excess-db", optarg, 0.0, 300.0, &o->excess_db); break;
        case O_DROP: rc = cli_parse_double(cmd, "--drop-db", optarg, 0.0, 300.0, &o->sideband_drop_db); break;
        case O_SEED:
            rc = cli_parse_long(cmd, "--seed", optarg, 0, 0x7fffffffL, &lv);
            o->seed = (unsigned long)lv;
            break;
        default: return cli_option_error(cmd, c, argv);
        }
        if (rc)
            return CLI_EXIT_USAGE;
    }
    if (c == OPT_EXIT)
        return a->co.exitc;
    return end_of_options(cmd, argc, argv, &a->co, 0) ? CLI_EXIT_USAGE : OPT_END;
}

static int cmd_modulation(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper modulation";
    mod_args a;
    int rc = parse_modulation(cmd, argc, argv, &a);
    if (rc != OPT_END)
        return rc;
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&a.co.mo, &p, &err))
        return cli_fail(cmd, &err);
    /* The folder first: an unwritable -o fails before the simulations. */
    if ((rc = make_output(cmd, &a.co, full_argc, full_argv, &p)) != CLI_EXIT_OK)
        return rc;
    mrs_damper_mod_result r;
    mrs_status st = mrs_damper_modulation(&p, &a.o, a.bw, a.nbw, &r, &err);
    for (size_t k = 0; st == MRS_OK && k < r.ncases; k++)
        if (r.cases[k].clamped)
            cli_warn(cmd, "%s: %zu current samples clamped to [0, %g] A",
                     k == 0 ? "constant" : "random case", r.cases[k].clamped, p.i_max);
    if (st == MRS_OK) {
        st = mrs_damper_write_modulation(&r, a.co.dir, &a.co.out, &err);
        mrs_damper_mod_result_free(&r);
    }
    return done(cmd, &a.co, st, &err);
}

/* ---- benchmark -------------------------------------------------------- */

typedef struct bench_args {
    common_opts co;
    const char *data;
    long nsweep;
    mrs_interp interp;
} bench_args;

static int parse_benchmark(const char *cmd, int argc, char **argv, bench_args *a)
{
    enum { O_DATA = 256, O_NSW, O_INTERP };
    static const struct option opts[] = {COMMON_OPTS,
                                         {"data", required_argument, NULL, O_DATA},
                                         {"sweep-samples", required_argument, NULL, O_NSW},
                                         {"interp", required_argument, NULL, O_INTERP},
                                         {NULL, 0, NULL, 0}};
    common_opts_init(&a->co);
    a->data = NULL;
    a->nsweep = 0;
    a->interp = MRS_INTERP_BANDLIMITED;
    int c, rc = 0;
    while ((c = next_option(cmd, HELP_BENCH, argc, argv, opts, &a->co)) >= 0) {
        switch (c) {
        case O_DATA: a->data = optarg; break;
        case O_NSW:
            rc = cli_parse_long(cmd, "--sweep-samples", optarg, 0, 100000000L, &a->nsweep);
            break;
        case O_INTERP:
            if (!strcmp(optarg, "bandlimited"))
                a->interp = MRS_INTERP_BANDLIMITED;
            else if (!strcmp(optarg, "linear"))
                a->interp = MRS_INTERP_LINEAR;
            else
                return cli_usage_error(cmd, "--interp: '%s' is not bandlimited or linear", optarg);
            break;
        default: return cli_option_error(cmd, c, argv);
        }
        if (rc)
            return CLI_EXIT_USAGE;
    }
    if (c == OPT_EXIT)
        return a->co.exitc;
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!a->data)
        return cli_usage_error(cmd, "the benchmark data folder is missing (--data DIR)");
    return end_of_options(cmd, argc, argv, &a->co, 0) ? CLI_EXIT_USAGE : OPT_END;
}

static int cmd_benchmark(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper benchmark";
    bench_args a;
    int rc = parse_benchmark(cmd, argc, argv, &a);
    if (rc != OPT_END)
        return rc;
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&a.co.mo, &p, &err))
        return cli_fail(cmd, &err);
    if ((rc = make_output(cmd, &a.co, full_argc, full_argv, &p)) != CLI_EXIT_OK)
        return rc;
    mrs_bw_benchmark_result ms, sw;
    memset(&sw, 0, sizeof sw);
    mrs_status st = mrs_bw_benchmark_run(NULL, a.data, "val_multisine", 0, 1, a.interp, &ms, &err);
    if (st == MRS_OK)
        st = mrs_bw_benchmark_run(NULL, a.data, "val_sinesweep", (size_t)a.nsweep, 0, a.interp,
                                  &sw, &err);
    if (st == MRS_OK)
        st = mrs_damper_write_benchmark(&ms, &sw, a.co.dir, &a.co.out, &err);
    mrs_bw_benchmark_result_free(&ms);
    mrs_bw_benchmark_result_free(&sw);
    return done(cmd, &a.co, st, &err);
}

/* ---- fit -------------------------------------------------------------- */

typedef struct fit_args {
    common_opts co;
    const char *method, *synthetic, *mapspec;
    int vel_none, have_current, have_range, force_auto;
    double noise, train, warmup, fs, current, fscale, range[2];
    long seed, maxeval;
    mrs_damper_columns cols;
    mrs_damper_fit_options fo;
    int nfiles;
    char **files;
} fit_args;

enum {
    F_METHOD = 256, F_VEL, F_DISP, F_CTRL, F_CUR, F_FORCE, F_MAP, F_FS, F_LU, F_FSC, F_CR,
    F_TRAIN, F_WARM, F_EPS, F_OFF, F_LAG, F_GLOB, F_MAXEV, F_SYN, F_NOISE, F_SEED
};

/* One option of `damper fit` (its value in optarg): 0, the exit code, or
 * -1 for an option it does not know. */
static int fit_option(const char *cmd, int c, fit_args *a)
{
    size_t nr;
    int rc = 0;
    switch (c) {
    case F_METHOD:
        if (strcmp(optarg, "levels") && strcmp(optarg, "direct") && strcmp(optarg, "auto"))
            return cli_usage_error(cmd, "--method: '%s' is not levels, direct or auto", optarg);
        a->method = optarg;
        break;
    case F_VEL:
        a->vel_none = !strcmp(optarg, "none");
        a->cols.velocity = a->vel_none ? NULL : optarg;
        break;
    case F_DISP: a->cols.displacement = optarg; break;
    case F_CTRL: a->cols.control = optarg; break;
    case F_CUR:
        rc = cli_parse_double(cmd, "--current", optarg, -1e6, 1e6, &a->current);
        a->have_current = 1;
        break;
    case F_FORCE: a->cols.force = optarg; break;
    case F_MAP: a->mapspec = optarg; break;
    case F_FS: rc = cli_parse_double(cmd, "--fs", optarg, 1e-6, 1e9, &a->fs); break;
    case F_LU:
        if (!strcmp(optarg, "m"))
            a->cols.length_scale = 1.0;
        else if (!strcmp(optarg, "cm"))
            a->cols.length_scale = 0.01;
        else if (!strcmp(optarg, "mm"))
            a->cols.length_scale = 0.001;
        else
            return cli_usage_error(cmd, "--length-unit: '%s' is not m, cm or mm", optarg);
        break;
    case F_FSC:
        a->force_auto = !strcmp(optarg, "auto");
        if (!a->force_auto) {
            rc = cli_parse_double(cmd, "--force-scale", optarg, -1e9, 1e9, &a->fscale);
            if (!rc && a->fscale == 0.0)
                return cli_usage_error(cmd, "--force-scale: must not be 0");
        }
        break;
    case F_CR:
        rc = cli_parse_double_list(cmd, "--control-range", optarg, -1e9, 1e9, a->range, 2, &nr);
        if (!rc && (nr != 2 || !(a->range[1] > a->range[0])))
            return cli_usage_error(cmd, "--control-range '%s': needs LO,HI with LO < HI", optarg);
        a->have_range = 1;
        break;
    case F_TRAIN:
        rc = cli_parse_double(cmd, "--train-fraction", optarg, 0.05, 1.0, &a->train);
        break;
    case F_WARM: rc = cli_parse_double(cmd, "--warmup", optarg, 0.0, 1e6, &a->warmup); break;
    case F_EPS: a->fo.fit_eps = 1; break;
    case F_OFF: a->fo.fit_offset = 1; break;
    case F_LAG: a->fo.fit_lag = 1; break;
    case F_GLOB: a->fo.global = 1; break;
    case F_MAXEV: rc = cli_parse_long(cmd, "--maxeval", optarg, 1, 10000000L, &a->maxeval); break;
    case F_SYN:
        if (strcmp(optarg, "levels") && strcmp(optarg, "direct"))
            return cli_usage_error(cmd, "--synthetic: '%s' is not levels or direct", optarg);
        a->synthetic = optarg;
        break;
    case F_NOISE: rc = cli_parse_double(cmd, "--noise", optarg, 0.0, 10.0, &a->noise); break;
    case F_SEED: rc = cli_parse_long(cmd, "--seed", optarg, 0, 0x7fffffffL, &a->seed); break;
    default: return -1;
    }
    return rc ? CLI_EXIT_USAGE : 0;
}

static int parse_fit(const char *cmd, int argc, char **argv, fit_args *a)
{
    static const struct option opts[] = {COMMON_OPTS,
                                         {"method", required_argument, NULL, F_METHOD},
                                         {"velocity", required_argument, NULL, F_VEL},
                                         {"displacement", required_argument, NULL, F_DISP},
                                         {"control", required_argument, NULL, F_CTRL},
                                         {"current", required_argument, NULL, F_CUR},
                                         {"force", required_argument, NULL, F_FORCE},
                                         {"map", required_argument, NULL, F_MAP},
                                         {"fs", required_argument, NULL, F_FS},
                                         {"length-unit", required_argument, NULL, F_LU},
                                         {"force-scale", required_argument, NULL, F_FSC},
                                         {"control-range", required_argument, NULL, F_CR},
                                         {"train-fraction", required_argument, NULL, F_TRAIN},
                                         {"warmup", required_argument, NULL, F_WARM},
                                         {"fit-eps", no_argument, NULL, F_EPS},
                                         {"offset", no_argument, NULL, F_OFF},
                                         {"lag", no_argument, NULL, F_LAG},
                                         {"global", no_argument, NULL, F_GLOB},
                                         {"maxeval", required_argument, NULL, F_MAXEV},
                                         {"synthetic", required_argument, NULL, F_SYN},
                                         {"noise", required_argument, NULL, F_NOISE},
                                         {"seed", required_argument, NULL, F_SEED},
                                         {NULL, 0, NULL, 0}};
    memset(a, 0, sizeof *a);
    common_opts_init(&a->co);
    a->method = "auto";
    a->force_auto = 1;
    a->noise = 0.01;
    a->train = 0.7;
    a->warmup = 0.1;
    a->fscale = 1.0;
    a->seed = 1;
    a->maxeval = 1000;
    mrs_damper_columns_default(&a->cols);
    mrs_damper_fit_options_default(&a->fo);
    int c, rc;
    while ((c = next_option(cmd, HELP_FIT, argc, argv, opts, &a->co)) >= 0)
        if ((rc = fit_option(cmd, c, a)) != 0)
            return rc < 0 ? cli_option_error(cmd, c, argv) : rc;
    if (c == OPT_EXIT)
        return a->co.exitc;
    a->nfiles = argc - optind;
    a->files = argv + optind;
    if (a->synthetic && a->nfiles > 0)
        return cli_usage_error(cmd, "--synthetic takes no data files ('%s')", a->files[0]);
    if (!a->synthetic && a->nfiles == 0)
        return cli_usage_error(cmd, "no test data files (or --synthetic levels|direct)");
    if (a->nfiles > 256)
        return cli_usage_error(cmd, "at most 256 data files");
    if (a->vel_none && !a->cols.displacement)
        return cli_usage_error(cmd, "--velocity none needs --displacement");
    if (a->have_range && !(a->range[1] - a->range[0] <= 5.0))
        return cli_usage_error(cmd, "--control-range: width %g exceeds the model's largest "
                               "i_max (5)", a->range[1] - a->range[0]);
    a->fo.maxeval = (int)a->maxeval;
    return end_of_options(cmd, argc, argv, &a->co, 1) ? CLI_EXIT_USAGE : OPT_END;
}

/* The control range and the force factor into the columns (and i_max). */
static void fit_columns(fit_args *a, mrs_params *p)
{
    if (a->have_range) {
        a->cols.control_lo = a->range[0];
        a->cols.control_hi = a->range[1];
        p->i_max = a->range[1] - a->range[0];
    } else {
        a->cols.control_lo = 0.0;
        a->cols.control_hi = p->i_max;
    }
    a->cols.force_scale = a->force_auto ? 0.0 : a->fscale;
    if (a->have_current) {
        a->cols.control = NULL;
        a->cols.control_const = a->current;
    }
}

/* Each data file read, renamed by --map and converted into a record. */
static mrs_status read_records(const fit_args *a, mrs_damper_record *rec, mrs_error *err)
{
    mrs_channel_map *map = a->mapspec ? mrs_channel_map_create(err) : NULL;
    mrs_status st = a->mapspec && !map ? err->code : MRS_OK;
    if (st == MRS_OK && map)
        st = mrs_channel_map_parse(map, a->mapspec, err);
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.fs = a->fs;
    for (int f = 0; f < a->nfiles && st == MRS_OK; f++)
        st = mrs_damper_record_read(a->files[f], &io, map, &a->cols, &rec[f], err);
    mrs_channel_map_destroy(map);
    return st;
}

/* The records: synthetic (made with @p p, the truth) or read from the files. */
static mrs_status fit_records(const fit_args *a, const mrs_params *p, mrs_damper_record **rec,
                              size_t *n, mrs_error *err)
{
    if (a->synthetic)
        return mrs_damper_synthetic_records(p, strcmp(a->synthetic, "levels")
                                                   ? MRS_DAMPER_FIT_DIRECT
                                                   : MRS_DAMPER_FIT_LEVELS,
                                            a->noise, (unsigned long)a->seed, rec, n, err);
    *n = (size_t)a->nfiles;
    *rec = mrs_calloc(*n, sizeof **rec);
    if (!*rec)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    return read_records(a, *rec, err);
}

/* The fitted share and the warm-up of each record: the synthetic levels
 * come split (one warm-up period, one fitted); the rest by the options. */
static void split_records(const fit_args *a, int levels, mrs_damper_record *rec, size_t n)
{
    const int synth_levels = a->synthetic && !strcmp(a->synthetic, "levels");
    for (size_t i = 0; i < n; i++) {
        if (!synth_levels)
            rec[i].ntrain = (size_t)(a->train * (double)rec[i].d.n);
        if (!(synth_levels && levels))
            rec[i].warmup = (size_t)(a->warmup * rec[i].d.fs);
    }
}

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

/* Parameters, records (read or made), the method, the split, and every check
 * of mrs_damper_fit_validate: 0 or the exit code. */
static int fit_prepare(const char *cmd, fit_args *a, fit_inputs *in, mrs_error *err)
{
    memset(in, 0, sizeof *in);
    if (cli_model_params(&a->co.mo, &in->given, err))
        return cli_fail(cmd, err);
    in->truth = in->given;
    fit_columns(a, &in->truth);
    in->start = in->truth;
    if (a->synthetic) {
        /* Start the search away from the truth: λ flat at 5. */
        static const double lam0[4] = {5.0, 0.0, 0.0, 0.0};
        memcpy(in->start.bw_lambda, lam0, sizeof lam0);
    }
    mrs_status st = fit_records(a, &in->truth, &in->rec, &in->n, err);
    if (st == MRS_OK && !(in->tests = mrs_calloc(in->n, sizeof *in->tests)))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (st != MRS_OK)
        return cli_fail(cmd, err);
    for (size_t i = 0; i < in->n; i++)
        in->tests[i] = mrs_damper_record_whole(&in->rec[i]);
    in->levels = strcmp(a->method, "auto")
                     ? !strcmp(a->method, "levels")
                     : mrs_damper_fit_choose_method(in->tests, in->n, a->fo.level_tol) ==
                           MRS_DAMPER_FIT_LEVELS;
    a->fo.method = in->levels ? MRS_DAMPER_FIT_LEVELS : MRS_DAMPER_FIT_DIRECT;
    if (a->fo.fit_lag && in->levels)
        return cli_usage_error(cmd, "--lag needs the direct method (random control)");
    split_records(a, in->levels, in->rec, in->n);
    for (size_t i = 0; i < in->n; i++)
        in->tests[i] = mrs_damper_record_fitted(&in->rec[i]);
    if (mrs_damper_fit_validate(in->tests, in->n, &in->start, &a->fo, err))
        return cli_fail(cmd, err);
    return CLI_EXIT_OK;
}

/* Both models fitted, then every file. */
static mrs_status fit_run(fit_args *a, const fit_inputs *in, mrs_error *err)
{
    mrs_damper_fit_result res;
    double vc[MRS_DAMPER_VC_NCOEF] = {0};
    a->fo.progress.fn = cli_progress;
    a->fo.progress.user = (void *)"fitting";
    mrs_status st = mrs_damper_fit(in->tests, in->n, &in->start, &a->fo, &res, err);
    cli_progress_done();
    if (st != MRS_OK)
        return st;
    st = mrs_damper_fit_viscous_coulomb(in->tests, in->n, &a->fo, vc, err);
    if (st == MRS_OK) {
        const mrs_damper_fit_report rep = {in->rec, in->n, &res, vc, &a->cols,
                                           a->synthetic && in->levels ? 1.0 : a->train,
                                           a->synthetic ? &in->truth : NULL, a->noise};
        st = mrs_damper_write_fit(&rep, a->co.dir, &a->co.out, err);
    }
    mrs_damper_fit_result_free(&res);
    return st;
}

static int cmd_fit(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper fit";
    fit_args a;
    int rc = parse_fit(cmd, argc, argv, &a);
    if (rc != OPT_END)
        return rc;
    mrs_error err = {0};
    fit_inputs in;
    /* Every input is checked before the output folder is made. */
    rc = fit_prepare(cmd, &a, &in, &err);
    if (rc == CLI_EXIT_OK)
        rc = make_output(cmd, &a.co, full_argc, full_argv, &in.given);
    if (rc == CLI_EXIT_OK)
        rc = done(cmd, &a.co, fit_run(&a, &in, &err), &err);
    fit_inputs_free(&in);
    return rc;
}

/* ---- dispatch --------------------------------------------------------- */

int mrs_cmd_damper(int argc, char **argv)
{
    if (argc < 2)
        return cli_usage_error("damper", "missing subcommand (loops, modulation, benchmark, "
                               "fit); see mrsusp damper --help");
    if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
        fputs(HELP, stdout);
        return CLI_EXIT_OK;
    }
    mrs_library_init();
    const char *sub = argv[1];
    if (!strcmp(sub, "loops"))
        return cmd_loops(argc - 1, argv + 1, argc, argv);
    if (!strcmp(sub, "modulation"))
        return cmd_modulation(argc - 1, argv + 1, argc, argv);
    if (!strcmp(sub, "benchmark"))
        return cmd_benchmark(argc - 1, argv + 1, argc, argv);
    if (!strcmp(sub, "fit"))
        return cmd_fit(argc - 1, argv + 1, argc, argv);
    return cli_usage_error("damper", "unknown subcommand '%s' (loops, modulation, benchmark, fit)",
                           sub);
}
