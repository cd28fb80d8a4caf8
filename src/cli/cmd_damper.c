/* mrsusp damper loops|modulation|benchmark|fit: the MR damper studies of the
 * paper's sec. 2.3 and 3.3 (SPEC §8), the Noël–Schoukens Bouc–Wen benchmark and
 * fitting the damper model to test data (issue 4). */
#include <cjson/cJSON.h>
#include <getopt.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/core.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"
#include "mrsusp/recording.h"


static const char *const HELP =
    "usage: mrsusp damper loops|modulation|benchmark|fit [OPTIONS] -o DIR\n\n"
    "MR damper characteristics of the Bouc-Wen model (paper sec. 2.3, 3.3; SPEC 8):\n"
    "  loops       force-velocity loops under sinusoidal piston motion (Fig. 4)\n"
    "  modulation  PSDs of a randomly modulated damper force (Fig. 8)\n"
    "  benchmark   the Noel-Schoukens Bouc-Wen benchmark (integration check)\n"
    "  fit         fit the damper model to test data (or to synthetic data)\n\n"
    "Each writes DIR/summary.json, CSV data, figures (PNG+SVG with their CSV and\n"
    "gnuplot script), DIR/params.cfg and DIR/command.txt.\n"
    "`mrsusp damper SUBCOMMAND --help` lists its options.\n";

static const char *const HELP_LOOPS =
    "usage: mrsusp damper loops [--case F_HZ,AMP_M,CURRENT_A]... [--samples N]\n"
    "                           [--params FILE] [--set KEY=VALUE]... [--no-figures] -o DIR\n\n"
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
    "        [--no-figures] -o DIR\n\n"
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
    "        [--interp bandlimited|linear] [--no-figures] -o DIR\n\n"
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
    "  --no-figures        write no figures\n\n"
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
    "  --no-figures        write no figures\n\n"
    "Output: fitted.cfg (a parameter file that `mrsusp simulate --params` loads),\n"
    "summary.json (NRMS per test on the fitted and held-out parts for both models,\n"
    "parameters, levels), fit_K.csv and overlay figures fit_K.\n"
    "NRMS = RMS(model - measured) / std(measured).\n";

/* ---- small helpers ---------------------------------------------------- */

/* cli_fail without the library's own "damper fit: " (or similar) prefix, which
 * would repeat the command name. */
static int fail_noprefix(const char *cmd, mrs_error *err, const char *prefix)
{
    const size_t lp = strlen(prefix);
    if (!strncmp(err->msg, prefix, lp))
        memmove(err->msg, err->msg + lp, strlen(err->msg + lp) + 1);
    return cli_fail(cmd, err);
}

/* Write summary.json and free the builder; one-line error on failure. */
static int write_summary(const char *cmd, const char *dir, mrs_json_builder *j)
{
    mrs_error err = {0};
    char path[4096];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    mrs_status st = mrs_json_builder_write(j, path, &err);
    mrs_json_builder_free(j);
    return st == MRS_OK ? CLI_EXIT_OK : cli_fail(cmd, &err);
}

/* A figure failure (e.g. gnuplot missing) is a warning: the data are written. */
static void finish_plot(const char *cmd, mrs_plot *pl, const char *dir, const char *name,
                        mrs_status st, mrs_error *err)
{
    if (st == MRS_OK && pl)
        st = mrs_plot_write(pl, dir, name, err);
    if (st != MRS_OK)
        cli_warn(cmd, "figure %s not written: %s", name, err->msg);
    mrs_plot_destroy(pl);
}

/* Common start of a subcommand: parameters, output folder, run info. */
static int setup(const char *cmd, const cli_model_opts *mo, const char *dir, int argc, char **argv,
                 mrs_params *p)
{
    mrs_error err = {0};
    if (!dir)
        return cli_usage_error(cmd, "the output folder is missing (-o DIR)");
    if (cli_model_params(mo, p, &err))
        return cli_fail(cmd, &err);
    if (cli_make_dir(dir, &err) || cli_write_run_info(dir, argc, argv, p, &err))
        return cli_fail(cmd, &err);
    return CLI_EXIT_OK;
}

#define COMMON_OPTS                                                                     \
    {"params", required_argument, NULL, 'P'}, {"set", required_argument, NULL, 'S'},    \
        {"no-figures", no_argument, NULL, 'N'}, {"help", no_argument, NULL, 'h'}

/* What every subcommand shares: --params/--set, --no-figures, -o. */
typedef struct common_opts {
    cli_model_opts mo;
    const char *dir;
    int figures;
    int exitc; /* exit code when next_option() returned OPT_EXIT */
} common_opts;

enum { OPT_END = -1, OPT_EXIT = -2 };

/* getopt_long over @p opts (COMMON_OPTS first), handling the shared options
 * and getopt's complaints: returns the next subcommand option, OPT_END when
 * the options are done, or OPT_EXIT with co->exitc set (0 after --help).
 * Start with optind = 0 (co zeroed, figures 1: common_opts_init). */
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
        case 'N': co->figures = 0; break;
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

static void common_opts_init(common_opts *co)
{
    memset(co, 0, sizeof *co);
    co->figures = 1;
    optind = 0;
}

/* ---- loops ------------------------------------------------------------ */

static int cmd_loops(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper loops";
    common_opts co;
    long nsamp = 2000;
    mrs_damper_sine_case cases[64];
    size_t nc = 0;
    static const struct option opts[] = {COMMON_OPTS,
                                         {"case", required_argument, NULL, 'c'},
                                         {"samples", required_argument, NULL, 'n'},
                                         {NULL, 0, NULL, 0}};
    common_opts_init(&co);
    int c, rc = 0;
    while ((c = next_option(cmd, HELP_LOOPS, argc, argv, opts, &co)) >= 0) {
        switch (c) {
        case 'n': rc = cli_parse_long(cmd, "--samples", optarg, 16, 10000000, &nsamp); break;
        case 'c': {
            double v[3];
            size_t k;
            if (nc >= 64)
                return cli_usage_error(cmd, "--case: at most 64 cases");
            rc = cli_parse_double_list(cmd, "--case", optarg, -1e9, 1e9, v, 3, &k);
            if (!rc && k != 3)
                return cli_usage_error(cmd, "--case '%s': needs F_HZ,AMP_M,CURRENT_A", optarg);
            if (!rc) {
                cases[nc].frequency_hz = v[0];
                cases[nc].amplitude_m = v[1];
                cases[nc].current_a = v[2];
                nc++;
            }
            break;
        }
        default: return cli_option_error(cmd, c, argv);
        }
        if (rc)
            return CLI_EXIT_USAGE;
    }
    if (c == OPT_EXIT)
        return co.exitc;
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (nc == 0)
        nc = mrs_damper_default_cases(cases, 64);
    mrs_params p;
    if ((rc = setup(cmd, &co.mo, co.dir, full_argc, full_argv, &p)) != 0)
        return rc;
    mrs_error err = {0};
    for (size_t k = 0; k < nc; k++)
        if (cases[k].current_a < 0.0 || cases[k].current_a > p.i_max)
            return cli_usage_error(cmd, "--case %zu: current %g A outside the model's range "
                                   "[0, %g] A", k + 1, cases[k].current_a, p.i_max);
    mrs_damper_loop *loops = mrs_calloc(nc, sizeof *loops);
    const size_t n = (size_t)nsamp;
    mrs_recording *rec = mrs_recording_create((double)n, n, &err);
    if (!loops || !rec) {
        mrs_free(loops);
        mrs_recording_destroy(rec);
        mrs_error_set(&err, MRS_ENOMEM, "out of memory");
        return cli_fail(cmd, &err);
    }
    int exitc = CLI_EXIT_OK;
    double *ph = NULL;
    mrs_status st = mrs_recording_add_channel(rec, "phase", "1", NULL, &ph, &err);
    for (size_t j = 0; st == MRS_OK && j < n; j++)
        ph[j] = (double)j / (double)n;
    for (size_t k = 0; k < nc && st == MRS_OK; k++) {
        st = mrs_damper_sine_loop(&p, &cases[k], n, &loops[k], &err);
        if (st != MRS_OK) {
            mrs_error_prefix(&err, "case %zu: ", k + 1);
            break;
        }
        char nm[4][32];
        snprintf(nm[0], 32, "x_%zu", k + 1);
        snprintf(nm[1], 32, "v_%zu", k + 1);
        snprintf(nm[2], 32, "F_%zu", k + 1);
        snprintf(nm[3], 32, "p_%zu", k + 1);
        if ((st = mrs_recording_add_channel(rec, nm[0], "m", loops[k].x, NULL, &err)) ||
            (st = mrs_recording_add_channel(rec, nm[1], "m/s", loops[k].v, NULL, &err)) ||
            (st = mrs_recording_add_channel(rec, nm[2], "N", loops[k].F, NULL, &err)) ||
            (st = mrs_recording_add_channel(rec, nm[3], "1", loops[k].p, NULL, &err)))
            break;
    }
    char path[4096];
    if (st == MRS_OK) {
        snprintf(path, sizeof path, "%s/loops.csv", co.dir);
        st = mrs_csv_write(rec, path, NULL, &err);
    }
    if (st != MRS_OK) {
        exitc = cli_fail(cmd, &err);
        goto out;
    }
    mrs_json_builder j;
    mrs_json_builder_init(&j); /* a failure shows when writing */
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper loops");
    mrs_json_str(&j, root, "loop_width_definition",
         "velocity difference [m/s] between the two branches of the force-velocity loop "
         "where the force crosses zero");
    mrs_json_str(&j, root, "force_gap_definition",
         "force difference [N] between the two branches at zero velocity");
    cJSON *arr = mrs_json_arr(&j, root, "cases");
    for (size_t k = 0; k < nc; k++) {
        cJSON *o = mrs_json_obj(&j, arr, NULL);
        mrs_json_num(&j, o, "frequency_hz", cases[k].frequency_hz);
        mrs_json_num(&j, o, "amplitude_m", cases[k].amplitude_m);
        mrs_json_num(&j, o, "current_a", cases[k].current_a);
        mrs_json_num(&j, o, "peak_force_n", loops[k].peak_force_n);
        mrs_json_num(&j, o, "loop_width_mps", loops[k].width_velocity);
        mrs_json_num(&j, o, "force_gap_n", loops[k].force_gap_n);
        mrs_json_num(&j, o, "energy_per_cycle_j", loops[k].energy_j);
        mrs_json_num(&j, o, "peak_velocity_mps",
                     cases[k].amplitude_m * 2 * MRS_PI * cases[k].frequency_hz);
        mrs_json_num(&j, o, "p_max", loops[k].p_max);
        mrs_json_num(&j, o, "periods_to_steady_state", loops[k].periods);
    }
    if ((exitc = write_summary(cmd, co.dir, &j)) != CLI_EXIT_OK)
        goto out;
    if (co.figures) {
        /* Panel a: the first run of cases with one frequency and amplitude
         * (Fig. 4a); panel b: the others (Fig. 4b). */
        size_t na = 1;
        while (na < nc && cases[na].frequency_hz == cases[0].frequency_hz &&
               cases[na].amplitude_m == cases[0].amplitude_m)
            na++;
        for (int fig = 0; fig < 2; fig++) {
            mrs_plot *pl = mrs_plot_create(fig == 0 ? "Bouc-Wen damper: force-velocity loops"
                                                    : "Bouc-Wen damper: force-displacement loops",
                                           &err);
            st = pl ? MRS_OK : MRS_ENOMEM;
            const size_t npan = na < nc ? 2 : 1;
            for (size_t q = 0; q < npan && st == MRS_OK; q++) {
                size_t pan;
                st = mrs_plot_add_panel(pl, &pan, &err);
                if (st == MRS_OK)
                    st = mrs_plot_set_labels(pl, pan, fig == 0 ? "velocity [m/s]" : "displacement [m]",
                                             "force [N]", &err);
                for (size_t k = q == 0 ? 0 : na; k < (q == 0 ? na : nc) && st == MRS_OK; k++) {
                    char lab[96];
                    snprintf(lab, sizeof lab, "%g Hz, %g mm, %g A", cases[k].frequency_hz,
                             cases[k].amplitude_m * 1e3, cases[k].current_a);
                    /* close the loop */
                    double *xx = mrs_malloc((n + 1) * sizeof(double));
                    double *yy = mrs_malloc((n + 1) * sizeof(double));
                    if (!xx || !yy) {
                        mrs_free(xx);
                        mrs_free(yy);
                        st = mrs_error_set(&err, MRS_ENOMEM, "out of memory");
                        break;
                    }
                    for (size_t i = 0; i <= n; i++) {
                        xx[i] = fig == 0 ? loops[k].v[i % n] : loops[k].x[i % n];
                        yy[i] = loops[k].F[i % n];
                    }
                    st = mrs_plot_add_series(pl, pan, xx, yy, n + 1, lab, MRS_PLOT_LINES, &err);
                    mrs_free(xx);
                    mrs_free(yy);
                }
            }
            finish_plot(cmd, pl, co.dir, fig == 0 ? "loops_fv" : "loops_fx", st, &err);
        }
    }
out:
    for (size_t k = 0; k < nc; k++)
        mrs_damper_loop_free(&loops[k]);
    mrs_free(loops);
    mrs_recording_destroy(rec);
    return exitc;
}

/* ---- modulation ------------------------------------------------------- */

static int cmd_modulation(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper modulation";
    common_opts co;
    mrs_damper_mod_options o;
    mrs_damper_mod_options_default(&o);
    double bw[16] = {5.0, 11.0, 25.0};
    size_t nbw = 3;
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
    common_opts_init(&co);
    int c, rc = 0;
    long lv;
    while ((c = next_option(cmd, HELP_MOD, argc, argv, opts, &co)) >= 0) {
        switch (c) {
        case O_BW: rc = cli_parse_double_list(cmd, "--bandwidths", optarg, 1e-6, 1e6, bw, 16, &nbw); break;
        case O_PF: rc = cli_parse_double(cmd, "--piston-frequency", optarg, 1e-3, 1e5, &o.piston_frequency_hz); break;
        case O_PA: rc = cli_parse_double(cmd, "--piston-amplitude", optarg, 1e-9, 1.0, &o.piston_amplitude_m); break;
        case O_CM: rc = cli_parse_double(cmd, "--current-mean", optarg, -1e3, 1e3, &o.current_mean_a); break;
        case O_CS: rc = cli_parse_double(cmd, "--current-std", optarg, 0.0, 1e3, &o.current_std_a); break;
        case O_FS: rc = cli_parse_double(cmd, "--fs", optarg, 10.0, 1e6, &o.fs); break;
        case O_DUR: rc = cli_parse_double(cmd, "--duration", optarg, 1e-3, 1e6, &o.duration_s); break;
        case O_SEG: rc = cli_parse_double(cmd, "--segment", optarg, 1e-3, 1e6, &o.welch_segment_s); break;
        case O_FMAX: rc = cli_parse_double(cmd, "--f-max", optarg, 1e-3, 1e6, &o.f_max_hz); break;
        case O_EX: rc = cli_parse_double(cmd, "--excess-db", optarg, 0.0, 300.0, &o.excess_db); break;
        case O_DROP: rc = cli_parse_double(cmd, "--drop-db", optarg, 0.0, 300.0, &o.sideband_drop_db); break;
        case O_SEED:
            rc = cli_parse_long(cmd, "--seed", optarg, 0, 0x7fffffffL, &lv);
            o.seed = (unsigned long)lv;
            break;
        default: return cli_option_error(cmd, c, argv);
        }
        if (rc)
            return CLI_EXIT_USAGE;
    }
    if (c == OPT_EXIT)
        return co.exitc;
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    mrs_params p;
    if ((rc = setup(cmd, &co.mo, co.dir, full_argc, full_argv, &p)) != 0)
        return rc;
    mrs_error err = {0};
    mrs_damper_mod_result r;
    mrs_status st = mrs_damper_modulation(&p, &o, bw, nbw, &r, &err);
    if (st != MRS_OK)
        return cli_fail(cmd, &err);
    for (size_t k = 0; k < r.ncases; k++)
        if (r.cases[k].clamped)
            cli_warn(cmd, "%s: %zu current samples clamped to [0, %g] A",
                     k == 0 ? "constant" : "random case", r.cases[k].clamped, p.i_max);
    int exitc = CLI_EXIT_OK;
    char path[4096], nm[64];
    mrs_recording *rec = mrs_recording_create(1.0, r.nfreq, &err);
    st = rec ? MRS_OK : MRS_ENOMEM;
    if (st == MRS_OK)
        st = mrs_recording_add_channel(rec, "f_Hz", "Hz", r.freq, NULL, &err);
    for (int q = 0; q < 2 && st == MRS_OK; q++)
        for (size_t k = 0; k < r.ncases && st == MRS_OK; k++) {
            if (k == 0)
                snprintf(nm, sizeof nm, "S_%s_const", q == 0 ? "i" : "F");
            else
                snprintf(nm, sizeof nm, "S_%s_%gHz", q == 0 ? "i" : "F", r.cases[k].bandwidth_hz);
            st = mrs_recording_add_channel(rec, nm, q == 0 ? "A^2/Hz" : "N^2/Hz",
                                           q == 0 ? r.cases[k].psd_current : r.cases[k].psd_force,
                                           NULL, &err);
        }
    if (st == MRS_OK) {
        snprintf(path, sizeof path, "%s/psd.csv", co.dir);
        st = mrs_csv_write(rec, path, NULL, &err);
    }
    mrs_recording_destroy(rec);
    if (st != MRS_OK) {
        exitc = cli_fail(cmd, &err);
        mrs_damper_mod_result_free(&r);
        return exitc;
    }
    mrs_json_builder j;
    mrs_json_builder_init(&j); /* a failure shows when writing */
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper modulation");
    cJSON *oo = mrs_json_obj(&j, root, "options");
    mrs_json_num(&j, oo, "piston_frequency_hz", o.piston_frequency_hz);
    mrs_json_num(&j, oo, "piston_amplitude_m", o.piston_amplitude_m);
    mrs_json_num(&j, oo, "current_mean_a", o.current_mean_a);
    mrs_json_num(&j, oo, "current_std_a", o.current_std_a);
    mrs_json_num(&j, oo, "fs_hz", o.fs);
    mrs_json_num(&j, oo, "duration_s", o.duration_s);
    mrs_json_num(&j, oo, "welch_segment_s", o.welch_segment_s);
    mrs_json_str(&j, oo, "welch_window", "hann, 50 % overlap, mean removed per segment, density");
    mrs_json_num(&j, oo, "f_max_hz", o.f_max_hz);
    mrs_json_num(&j, oo, "excess_db", o.excess_db);
    mrs_json_num(&j, oo, "sideband_drop_db", o.sideband_drop_db);
    mrs_json_num(&j, oo, "seed", (double)o.seed);
    mrs_json_str(&j, oo, "random_current",
         "simulator band-limited current (mean and std exact after clamping); bandwidth k "
         "uses stream k-1 of the seed");
    mrs_json_str(&j, root, "sideband_definition",
         "contiguous bins outward from f0 +/- 1 Hz where the random-current force PSD exceeds "
         "the constant-current one by excess_db and the excess is within sideband_drop_db of "
         "its peak in [f0 - B, f0 + B]");
    cJSON *arr = mrs_json_arr(&j, root, "cases");
    for (size_t k = 0; k < r.ncases; k++) {
        const mrs_damper_mod_case *m = &r.cases[k];
        cJSON *o2 = mrs_json_obj(&j, arr, NULL);
        mrs_json_str(&j, o2, "current", k == 0 ? "constant" : "random");
        mrs_json_num(&j, o2, "bandwidth_hz", k == 0 ? NAN : m->bandwidth_hz);
        mrs_json_num(&j, o2, "current_mean_a", m->current_mean);
        mrs_json_num(&j, o2, "current_std_a", m->current_std);
        mrs_json_num(&j, o2, "clamped_samples", (double)m->clamped);
        mrs_json_num(&j, o2, "force_rms_n", m->force_rms);
        mrs_json_num(&j, o2, "sideband_lo_hz", m->sideband_lo_hz);
        mrs_json_num(&j, o2, "sideband_hi_hz", m->sideband_hi_hz);
        cJSON *ha = mrs_json_arr(&j, o2, "harmonics");
        for (int h = 0; h < 5; h++) {
            cJSON *ho = mrs_json_obj(&j, ha, NULL);
            mrs_json_num(&j, ho, "frequency_hz", m->harmonic_hz[h]);
            mrs_json_num(&j, ho, "force_psd_n2_per_hz", m->harmonic_psd[h]);
            mrs_json_num(&j, ho, "force_psd_db", 10.0 * log10(m->harmonic_psd[h]));
            mrs_json_str(&j, ho, "order", (h % 2 == 0) ? "odd" : "even");
        }
    }
    exitc = write_summary(cmd, co.dir, &j);
    if (exitc == CLI_EXIT_OK && co.figures) {
        mrs_plot *pl = mrs_plot_create("Modulation effect (Fig. 8)", &err);
        st = pl ? MRS_OK : MRS_ENOMEM;
        for (int q = 0; q < 2 && st == MRS_OK; q++) {
            size_t pan;
            if ((st = mrs_plot_add_panel(pl, &pan, &err)) ||
                (st = mrs_plot_set_log(pl, pan, false, true, &err)) ||
                (st = mrs_plot_set_labels(pl, pan, "frequency [Hz]",
                                          q == 0 ? "PSD of current [A^2/Hz]"
                                                 : "PSD of force [N^2/Hz]",
                                          &err)))
                break;
            /* The constant case's current PSD is ~0 (rounding): keep the axis to
             * 8 (current) or 10 (force) decades below the largest value. */
            double mx = 0.0;
            for (size_t k = 0; k < r.ncases; k++)
                for (size_t i = 0; i < r.nfreq; i++)
                    mx = fmax(mx, q == 0 ? r.cases[k].psd_current[i] : r.cases[k].psd_force[i]);
            if (mx > 0.0 && (st = mrs_plot_set_yrange(pl, pan, mx * (q == 0 ? 1e-8 : 1e-10), NAN,
                                                       &err)) != MRS_OK)
                break;
            for (size_t k = 0; k < r.ncases && st == MRS_OK; k++) {
                char lab[64];
                if (k == 0)
                    snprintf(lab, sizeof lab, "constant %g A", o.current_mean_a);
                else
                    snprintf(lab, sizeof lab, "bandwidth %g Hz", r.cases[k].bandwidth_hz);
                st = mrs_plot_add_series(pl, pan, r.freq,
                                         q == 0 ? r.cases[k].psd_current : r.cases[k].psd_force,
                                         r.nfreq, lab, MRS_PLOT_LINES, &err);
            }
        }
        finish_plot(cmd, pl, co.dir, "modulation", st, &err);
    }
    mrs_damper_mod_result_free(&r);
    return exitc;
}

/* ---- benchmark -------------------------------------------------------- */

static mrs_status bench_csv(const mrs_bw_benchmark_result *b, const char *path, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_recording *rec = mrs_recording_create(b->fs, b->n, err);
    if (!rec)
        return err->code;
    double *e = NULL;
    mrs_status st;
    if ((st = mrs_recording_add_channel(rec, "u", "N", b->u, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "y_ref", "m", b->y_ref, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "y_sim", "m", b->y, NULL, err)) == MRS_OK &&
        (st = mrs_recording_add_channel(rec, "error", "m", NULL, &e, err)) == MRS_OK) {
        for (size_t k = 0; k < b->n; k++)
            e[k] = b->y[k] - b->y_ref[k];
        st = mrs_csv_write(rec, path, NULL, err);
    }
    mrs_recording_destroy(rec);
    return st;
}

static int cmd_benchmark(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper benchmark";
    common_opts co;
    const char *data = NULL;
    long nsweep = 0;
    mrs_interp interp = MRS_INTERP_BANDLIMITED;
    enum { O_DATA = 256, O_NSW, O_INTERP };
    static const struct option opts[] = {COMMON_OPTS,
                                         {"data", required_argument, NULL, O_DATA},
                                         {"sweep-samples", required_argument, NULL, O_NSW},
                                         {"interp", required_argument, NULL, O_INTERP},
                                         {NULL, 0, NULL, 0}};
    common_opts_init(&co);
    int c, rc = 0;
    while ((c = next_option(cmd, HELP_BENCH, argc, argv, opts, &co)) >= 0) {
        switch (c) {
        case O_DATA: data = optarg; break;
        case O_NSW: rc = cli_parse_long(cmd, "--sweep-samples", optarg, 0, 100000000L, &nsweep); break;
        case O_INTERP:
            if (!strcmp(optarg, "bandlimited"))
                interp = MRS_INTERP_BANDLIMITED;
            else if (!strcmp(optarg, "linear"))
                interp = MRS_INTERP_LINEAR;
            else
                return cli_usage_error(cmd, "--interp: '%s' is not bandlimited or linear", optarg);
            break;
        default: return cli_option_error(cmd, c, argv);
        }
        if (rc)
            return CLI_EXIT_USAGE;
    }
    if (c == OPT_EXIT)
        return co.exitc;
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!data)
        return cli_usage_error(cmd, "the benchmark data folder is missing (--data DIR)");
    mrs_params p;
    if ((rc = setup(cmd, &co.mo, co.dir, full_argc, full_argv, &p)) != 0)
        return rc;
    mrs_error err = {0};
    mrs_bw_benchmark_result ms, sw;
    memset(&sw, 0, sizeof sw);
    mrs_status st = mrs_bw_benchmark_run(NULL, data, "val_multisine", 0, 1, interp, &ms, &err);
    if (st == MRS_OK)
        st = mrs_bw_benchmark_run(NULL, data, "val_sinesweep", (size_t)nsweep, 0, interp, &sw,
                                  &err);
    char path[4096];
    if (st == MRS_OK) {
        snprintf(path, sizeof path, "%s/multisine.csv", co.dir);
        st = bench_csv(&ms, path, &err);
    }
    if (st == MRS_OK) {
        snprintf(path, sizeof path, "%s/sweep.csv", co.dir);
        st = bench_csv(&sw, path, &err);
    }
    int exitc = CLI_EXIT_OK;
    if (st != MRS_OK) {
        exitc = cli_fail(cmd, &err);
        goto out;
    }
    mrs_json_builder j;
    mrs_json_builder_init(&j); /* a failure shows when writing */
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper benchmark");
    mrs_json_str(&j, root, "interpolation", interp == MRS_INTERP_LINEAR ? "linear" : "bandlimited");
    mrs_json_str(&j, root, "integrator", "RK4, step 1/7500 s (stages on the x20 fine input grid)");
    mrs_json_num(&j, root, "multisine_error_db", ms.err_db);
    mrs_json_num(&j, root, "multisine_error_rms_m", ms.err_rms);
    mrs_json_num(&j, root, "multisine_output_rms_m", ms.out_rms);
    mrs_json_num(&j, root, "multisine_samples", (double)ms.n);
    mrs_json_num(&j, root, "multisine_periods_run", ms.periods);
    mrs_json_num(&j, root, "sweep_error_db", sw.err_db);
    mrs_json_num(&j, root, "sweep_error_rms_m", sw.err_rms);
    mrs_json_num(&j, root, "sweep_output_rms_m", sw.out_rms);
    mrs_json_num(&j, root, "sweep_samples", (double)sw.n);
    mrs_json_num(&j, root, "multisine_target_db", -60.0);
    mrs_json_num(&j, root, "sweep_target_db", -45.0);
    mrs_json_bool(&j, root, "targets_met", ms.err_db < -60.0 && sw.err_db < -45.0);
    if ((exitc = write_summary(cmd, co.dir, &j)) != CLI_EXIT_OK)
        goto out;
    if (co.figures) {
        mrs_plot *pl = mrs_plot_create("Bouc-Wen benchmark: official output and simulation error",
                                       &err);
        st = pl ? MRS_OK : MRS_ENOMEM;
        const mrs_bw_benchmark_result *runs[2] = {&ms, &sw};
        for (int r = 0; r < 2 && st == MRS_OK; r++) {
            const mrs_bw_benchmark_result *b = runs[r];
            const size_t dec = b->n > 20000 ? 10 : 1; /* figure only: every 10th sample */
            const size_t m = (b->n + dec - 1) / dec;
            double *t = mrs_malloc(m * sizeof(double)), *y0 = mrs_malloc(m * sizeof(double));
            double *e = mrs_malloc(m * sizeof(double));
            if (!t || !y0 || !e)
                st = mrs_error_set(&err, MRS_ENOMEM, "out of memory");
            for (size_t k = 0; k < m && st == MRS_OK; k++) {
                t[k] = (double)(k * dec) / b->fs;
                y0[k] = b->y_ref[k * dec];
                e[k] = b->y[k * dec] - b->y_ref[k * dec];
            }
            size_t pan;
            char lab[64];
            snprintf(lab, sizeof lab, "error (%.1f dB)", b->err_db);
            if (st == MRS_OK &&
                (st = mrs_plot_add_panel(pl, &pan, &err)) == MRS_OK &&
                (st = mrs_plot_set_labels(pl, pan, "time [s]",
                                          r == 0 ? "multisine y [m]" : "sweep y [m]", &err)) ==
                    MRS_OK &&
                (st = mrs_plot_add_series(pl, pan, t, y0, m, "official output", MRS_PLOT_LINES,
                                          &err)) == MRS_OK)
                st = mrs_plot_add_series(pl, pan, t, e, m, lab, MRS_PLOT_LINES, &err);
            mrs_free(t);
            mrs_free(y0);
            mrs_free(e);
        }
        finish_plot(cmd, pl, co.dir, "benchmark", st, &err);
    }
out:
    mrs_bw_benchmark_result_free(&ms);
    mrs_bw_benchmark_result_free(&sw);
    return exitc;
}

/* ---- fit -------------------------------------------------------------- */

typedef struct fit_test {
    char name[256];
    mrs_damper_data d;
    size_t ntrain;
} fit_test;

/* Synthetic tests made with the parameters p (the "truth"). */
static mrs_status synth_levels(const mrs_params *p, double noise, unsigned long seed,
                               fit_test *ft, size_t *nt, mrs_error *err)
{
    static const double cur[7] = {0.0, 0.37, 0.5, 0.63, 0.8, 1.15, 1.4};
    static const double fr[3] = {1.5, 6.0, 20.0}, am[3] = {0.015, 0.005, 0.002};
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    if (!r)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    gsl_rng_set(r, seed);
    mrs_status st = MRS_OK;
    *nt = 0;
    for (int i = 0; i < 7 && st == MRS_OK; i++)
        for (int k = 0; k < 3 && st == MRS_OK; k++) {
            const double ic = cur[i] * p->i_max / 1.4; /* the paper's levels over [0, i_max] */
            mrs_damper_sine_case c = {fr[k], am[k], ic};
            const size_t np = (size_t)(8000.0 / fr[k]);
            mrs_damper_loop l;
            if ((st = mrs_damper_sine_loop(p, &c, np, &l, err)) != MRS_OK)
                break;
            fit_test *t = &ft[(*nt)++];
            memset(t, 0, sizeof *t);
            snprintf(t->name, sizeof t->name, "synthetic %g Hz %g mm %g A", fr[k], am[k] * 1e3, ic);
            /* Two steady-state periods: the first warms the model up, the
             * second is fitted (train fraction does not apply). */
            const size_t n = 2 * np;
            t->d.n = n;
            t->d.fs = fr[k] * (double)np;
            t->d.force_sign = 1.0;
            t->d.x = mrs_malloc(n * sizeof(double));
            t->d.v = mrs_malloc(n * sizeof(double));
            t->d.u = mrs_malloc(n * sizeof(double));
            t->d.F = mrs_malloc(n * sizeof(double));
            if (!t->d.x || !t->d.v || !t->d.u || !t->d.F) {
                mrs_damper_loop_free(&l);
                st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
                break;
            }
            double rms = 0.0;
            for (size_t q = 0; q < np; q++)
                rms += l.F[q] * l.F[q];
            rms = sqrt(rms / (double)np);
            for (size_t q = 0; q < n; q++) {
                t->d.x[q] = l.x[q % np];
                t->d.v[q] = l.v[q % np];
                t->d.u[q] = ic;
                t->d.F[q] = l.F[q % np] + noise * rms * gsl_ran_gaussian(r, 1.0);
            }
            t->ntrain = n;
            mrs_damper_loop_free(&l);
        }
    gsl_rng_free(r);
    return st;
}

static mrs_status synth_direct(const mrs_params *p, double noise, unsigned long seed, fit_test *t,
                               mrs_error *err)
{
    const size_t D = 4, n = 40000, nf = n * D; /* 8 s at 5 kHz, made at 20 kHz */
    const double fsf = 20000.0;
    memset(t, 0, sizeof *t);
    snprintf(t->name, sizeof t->name, "synthetic random control");
    double *vf = mrs_malloc(nf * sizeof(double)), *uf = mrs_malloc(nf * sizeof(double));
    double *Ff = mrs_malloc(nf * sizeof(double));
    t->d.n = n;
    t->d.fs = fsf / (double)D;
    t->d.force_sign = 1.0;
    t->d.v = mrs_malloc(n * sizeof(double));
    t->d.u = mrs_malloc(n * sizeof(double));
    t->d.F = mrs_malloc(n * sizeof(double));
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    mrs_status st = MRS_OK;
    if (!vf || !uf || !Ff || !t->d.v || !t->d.u || !t->d.F || !r) {
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        goto done;
    }
    gsl_rng_set(r, seed);
    /* Piston motion: three sines; control: slow sum of sines over [0, i_max]. */
    static const double xa[3] = {0.004, 0.0015, 0.0006}, xf[3] = {1.7, 6.3, 14.1};
    const double im = p->i_max;
    for (size_t k = 0; k < nf; k++) {
        const double tt = (double)k / fsf;
        double vv = 0.0;
        for (int q = 0; q < 3; q++)
            vv += xa[q] * 2 * MRS_PI * xf[q] * cos(2 * MRS_PI * xf[q] * tt + q);
        vf[k] = vv;
        double uu = im * (0.5 + 0.32 * sin(2 * MRS_PI * 0.9 * tt) + 0.21 * sin(2 * MRS_PI * 2.3 * tt + 1.0) +
                          0.11 * sin(2 * MRS_PI * 5.1 * tt + 2.0));
        uf[k] = uu < 0.0 ? 0.0 : (uu > im ? im : uu);
    }
    if ((st = mrs_damper_simulate(p, nf, fsf, vf, uf, 0.0, Ff, NULL, NULL, err)) != MRS_OK)
        goto done;
    double rms = 0.0;
    for (size_t k = 0; k < nf; k++)
        rms += Ff[k] * Ff[k];
    rms = sqrt(rms / (double)nf);
    for (size_t k = 0; k < n; k++) {
        t->d.v[k] = vf[k * D];
        t->d.u[k] = uf[k * D];
        t->d.F[k] = Ff[k * D] + noise * rms * gsl_ran_gaussian(r, 1.0);
    }
done:
    mrs_free(vf);
    mrs_free(uf);
    mrs_free(Ff);
    gsl_rng_free(r);
    return st;
}

static int is_constant(const double *u, size_t n)
{
    for (size_t k = 1; k < n; k++)
        if (fabs(u[k] - u[0]) > 1e-6)
            return 0;
    return 1;
}

static int cmd_fit(int argc, char **argv, int full_argc, char **full_argv)
{
    const char *cmd = "damper fit";
    common_opts co;
    const char *method = "auto", *synthetic = NULL, *mapspec = NULL;
    int vel_none = 0, have_current = 0, have_range = 0, force_auto = 1;
    double noise = 0.01, train = 0.7, warmup = 0.1, fs_opt = 0.0, current = 0.0, fscale = 1.0;
    double range[2] = {0.0, 0.0};
    long seed = 1, maxeval = 1000;
    mrs_damper_columns cols;
    mrs_damper_columns_default(&cols);
    mrs_damper_fit_options fo;
    mrs_damper_fit_options_default(&fo);
    enum {
        O_METHOD = 256, O_VEL, O_DISP, O_CTRL, O_CUR, O_FORCE, O_MAP, O_FS, O_LU, O_FSC, O_CR,
        O_TRAIN, O_WARM, O_EPS, O_OFF, O_LAG, O_GLOB, O_MAXEV, O_SYN, O_NOISE, O_SEED
    };
    static const struct option opts[] = {COMMON_OPTS,
                                         {"method", required_argument, NULL, O_METHOD},
                                         {"velocity", required_argument, NULL, O_VEL},
                                         {"displacement", required_argument, NULL, O_DISP},
                                         {"control", required_argument, NULL, O_CTRL},
                                         {"current", required_argument, NULL, O_CUR},
                                         {"force", required_argument, NULL, O_FORCE},
                                         {"map", required_argument, NULL, O_MAP},
                                         {"fs", required_argument, NULL, O_FS},
                                         {"length-unit", required_argument, NULL, O_LU},
                                         {"force-scale", required_argument, NULL, O_FSC},
                                         {"control-range", required_argument, NULL, O_CR},
                                         {"train-fraction", required_argument, NULL, O_TRAIN},
                                         {"warmup", required_argument, NULL, O_WARM},
                                         {"fit-eps", no_argument, NULL, O_EPS},
                                         {"offset", no_argument, NULL, O_OFF},
                                         {"lag", no_argument, NULL, O_LAG},
                                         {"global", no_argument, NULL, O_GLOB},
                                         {"maxeval", required_argument, NULL, O_MAXEV},
                                         {"synthetic", required_argument, NULL, O_SYN},
                                         {"noise", required_argument, NULL, O_NOISE},
                                         {"seed", required_argument, NULL, O_SEED},
                                         {NULL, 0, NULL, 0}};
    common_opts_init(&co);
    int c, rc = 0;
    size_t nr;
    while ((c = next_option(cmd, HELP_FIT, argc, argv, opts, &co)) >= 0) {
        switch (c) {
        case O_METHOD:
            if (strcmp(optarg, "levels") && strcmp(optarg, "direct") && strcmp(optarg, "auto"))
                return cli_usage_error(cmd, "--method: '%s' is not levels, direct or auto", optarg);
            method = optarg;
            break;
        case O_VEL:
            vel_none = !strcmp(optarg, "none");
            cols.velocity = vel_none ? NULL : optarg;
            break;
        case O_DISP: cols.displacement = optarg; break;
        case O_CTRL: cols.control = optarg; break;
        case O_CUR:
            rc = cli_parse_double(cmd, "--current", optarg, -1e6, 1e6, &current);
            have_current = 1;
            break;
        case O_FORCE: cols.force = optarg; break;
        case O_MAP: mapspec = optarg; break;
        case O_FS: rc = cli_parse_double(cmd, "--fs", optarg, 1e-6, 1e9, &fs_opt); break;
        case O_LU:
            if (!strcmp(optarg, "m"))
                cols.length_scale = 1.0;
            else if (!strcmp(optarg, "cm"))
                cols.length_scale = 0.01;
            else if (!strcmp(optarg, "mm"))
                cols.length_scale = 0.001;
            else
                return cli_usage_error(cmd, "--length-unit: '%s' is not m, cm or mm", optarg);
            break;
        case O_FSC:
            if (!strcmp(optarg, "auto")) {
                force_auto = 1;
            } else {
                rc = cli_parse_double(cmd, "--force-scale", optarg, -1e9, 1e9, &fscale);
                if (!rc && fscale == 0.0)
                    return cli_usage_error(cmd, "--force-scale: must not be 0");
                force_auto = 0;
            }
            break;
        case O_CR:
            rc = cli_parse_double_list(cmd, "--control-range", optarg, -1e9, 1e9, range, 2, &nr);
            if (!rc && (nr != 2 || !(range[1] > range[0])))
                return cli_usage_error(cmd, "--control-range '%s': needs LO,HI with LO < HI", optarg);
            have_range = 1;
            break;
        case O_TRAIN: rc = cli_parse_double(cmd, "--train-fraction", optarg, 0.05, 1.0, &train); break;
        case O_WARM: rc = cli_parse_double(cmd, "--warmup", optarg, 0.0, 1e6, &warmup); break;
        case O_EPS: fo.fit_eps = 1; break;
        case O_OFF: fo.fit_offset = 1; break;
        case O_LAG: fo.fit_lag = 1; break;
        case O_GLOB: fo.global = 1; break;
        case O_MAXEV: rc = cli_parse_long(cmd, "--maxeval", optarg, 1, 10000000L, &maxeval); break;
        case O_SYN:
            if (strcmp(optarg, "levels") && strcmp(optarg, "direct"))
                return cli_usage_error(cmd, "--synthetic: '%s' is not levels or direct", optarg);
            synthetic = optarg;
            break;
        case O_NOISE: rc = cli_parse_double(cmd, "--noise", optarg, 0.0, 10.0, &noise); break;
        case O_SEED: rc = cli_parse_long(cmd, "--seed", optarg, 0, 0x7fffffffL, &seed); break;
        default: return cli_option_error(cmd, c, argv);
        }
        if (rc)
            return CLI_EXIT_USAGE;
    }
    if (c == OPT_EXIT)
        return co.exitc;
    const int nfiles = argc - optind;
    if (synthetic && nfiles > 0)
        return cli_usage_error(cmd, "--synthetic takes no data files ('%s')", argv[optind]);
    if (!synthetic && nfiles == 0)
        return cli_usage_error(cmd, "no test data files (or --synthetic levels|direct)");
    if (nfiles > 256)
        return cli_usage_error(cmd, "at most 256 data files");
    if (vel_none && !cols.displacement)
        return cli_usage_error(cmd, "--velocity none needs --displacement");
    fo.maxeval = (int)maxeval;
    mrs_params p;
    if ((rc = setup(cmd, &co.mo, co.dir, full_argc, full_argv, &p)) != 0)
        return rc;
    mrs_error err = {0};
    if (have_range) {
        cols.control_lo = range[0];
        cols.control_hi = range[1];
        const double w = range[1] - range[0];
        if (!(w <= 5.0))
            return cli_usage_error(cmd, "--control-range: width %g exceeds the model's largest "
                                   "i_max (5)", w);
        p.i_max = w;
    } else {
        cols.control_lo = 0.0;
        cols.control_hi = p.i_max;
    }
    cols.force_scale = force_auto ? 0.0 : fscale;
    if (have_current) {
        cols.control = NULL;
        cols.control_const = current;
    }

    const size_t cap = synthetic ? 21 : (size_t)nfiles;
    fit_test *ft = mrs_calloc(cap, sizeof *ft);
    mrs_damper_test *tr = mrs_calloc(cap, sizeof *tr), *ho = mrs_calloc(cap, sizeof *ho);
    size_t nt = 0;
    int exitc = CLI_EXIT_OK;
    mrs_damper_fit_result res;
    memset(&res, 0, sizeof res);
    double vc[MRS_DAMPER_VC_NCOEF] = {0};
    double *Fb = NULL, *Fv = NULL;
    mrs_status st = (ft && tr && ho) ? MRS_OK : mrs_error_set(&err, MRS_ENOMEM, "out of memory");
    mrs_params truth = p;
    if (st == MRS_OK && synthetic) {
        if (!strcmp(synthetic, "levels")) {
            st = synth_levels(&p, noise, (unsigned long)seed, ft, &nt, &err);
        } else {
            st = synth_direct(&p, noise, (unsigned long)seed, &ft[0], &err);
            ft[0].ntrain = (size_t)(train * (double)ft[0].d.n);
            nt = 1;
        }
        /* Start the search away from the truth: λ flat at 5. */
        const double lam0[4] = {5.0, 0.0, 0.0, 0.0};
        memcpy(p.bw_lambda, lam0, sizeof lam0);
    }
    for (int f = 0; f < nfiles && st == MRS_OK; f++) {
        const char *path = argv[optind + f];
        mrs_io_options io;
        mrs_io_options_default(&io);
        io.fs = fs_opt;
        mrs_recording *rec = NULL;
        st = mrs_recording_read(path, &io, &rec, &err);
        if (st == MRS_OK && mapspec) {
            mrs_channel_map *map = mrs_channel_map_create(&err);
            st = map ? mrs_channel_map_parse(map, mapspec, &err) : MRS_ENOMEM;
            if (st == MRS_OK)
                st = mrs_channel_map_apply(map, rec, &err);
            mrs_channel_map_destroy(map);
        }
        if (st == MRS_OK) {
            st = mrs_damper_data_from_recording(rec, &cols, &ft[nt].d, &err);
            if (st != MRS_OK && !strstr(err.msg, path))
                mrs_error_prefix(&err, "%s: ", path);
        }
        mrs_recording_destroy(rec);
        if (st == MRS_OK) {
            snprintf(ft[nt].name, sizeof ft[nt].name, "%s", path);
            ft[nt].ntrain = (size_t)(train * (double)ft[nt].d.n);
            nt++;
        }
    }
    if (st != MRS_OK) {
        exitc = cli_fail(cmd, &err);
        goto out;
    }
    int levels;
    if (!strcmp(method, "auto")) {
        int allc = 1;
        double lv[256];
        size_t nlv = 0;
        for (size_t i = 0; i < nt && allc; i++) {
            allc = is_constant(ft[i].d.u, ft[i].d.n);
            size_t q = 0;
            while (q < nlv && fabs(lv[q] - ft[i].d.u[0]) > 1e-6)
                q++;
            if (q == nlv && nlv < 256)
                lv[nlv++] = ft[i].d.u[0];
        }
        levels = allc && nlv >= 4;
    } else {
        levels = !strcmp(method, "levels");
    }
    fo.method = levels ? MRS_DAMPER_FIT_LEVELS : MRS_DAMPER_FIT_DIRECT;
    if (fo.fit_lag && levels) {
        exitc = cli_usage_error(cmd, "--lag needs the direct method (random control)");
        goto out;
    }
    for (size_t i = 0; i < nt; i++) {
        const fit_test *t = &ft[i];
        const size_t wu = synthetic && levels ? t->d.n / 2 : (size_t)(warmup * t->d.fs);
        mrs_damper_test a = {t->name, t->ntrain, t->d.fs, t->d.v, t->d.u, t->d.F, wu, 0};
        tr[i] = a;
        mrs_damper_test b = {t->name, t->d.n, t->d.fs, t->d.v, t->d.u, t->d.F, t->ntrain, 0};
        ho[i] = b;
        if (t->ntrain < wu + 10) {
            mrs_error_set(&err, MRS_ESHORT,
                          "%s: the fitted part (%zu samples) is shorter than the warm-up (%zu) "
                          "plus 10",
                          t->name, t->ntrain, wu);
            exitc = cli_fail(cmd, &err);
            goto out;
        }
    }
    fo.progress.fn = cli_progress;
    fo.progress.user = (void *)"fitting";
    st = mrs_damper_fit(tr, nt, &p, &fo, &res, &err);
    cli_progress_done();
    if (st == MRS_OK)
        st = mrs_damper_fit_viscous_coulomb(tr, nt, &fo, vc, &err);
    if (st != MRS_OK) {
        exitc = fail_noprefix(cmd, &err, "damper fit: ");
        goto out;
    }
    {
        char path[4096];
        snprintf(path, sizeof path, "%s/fitted.cfg", co.dir);
        if ((st = cli_write_params_file(path, &res.params, full_argc, full_argv, &err)) != MRS_OK) {
            exitc = cli_fail(cmd, &err);
            goto out;
        }
    }
    mrs_json_builder j;
    mrs_json_builder_init(&j); /* a failure shows when writing */
    cJSON *root = j.root;
    mrs_json_str(&j, root, "command", "damper fit");
    mrs_json_str(&j, root, "method", levels ? "levels" : "direct");
    mrs_json_str(&j, root, "nrms_definition", "RMS(model - measured) / std(measured)");
    mrs_json_str(&j, root, "control_to_model", "u = control - control_range[0]; i_max = width");
    double cr[2] = {cols.control_lo, cols.control_hi};
    mrs_json_nums(&j, root, "control_range", cr, 2);
    mrs_json_num(&j, root, "length_scale_m_per_unit", cols.length_scale);
    mrs_json_num(&j, root, "train_fraction", synthetic && levels ? 1.0 : train);
    mrs_json_num(&j, root, "evaluations", res.evaluations);
    mrs_json_num(&j, root, "nlopt_result", res.nlopt_result);
    mrs_json_num(&j, root, "nrms_train_all", res.nrms_all);
    cJSON *pp = mrs_json_obj(&j, root, "bouc_wen");
    mrs_json_nums(&j, pp, "bw_gamma", res.params.bw_gamma, 4);
    mrs_json_nums(&j, pp, "bw_lambda", res.params.bw_lambda, 4);
    mrs_json_nums(&j, pp, "bw_c", res.params.bw_c, 4);
    mrs_json_num(&j, pp, "bw_eps", res.params.bw_eps);
    mrs_json_num(&j, pp, "bw_n", res.params.bw_n);
    mrs_json_num(&j, pp, "bw_s", res.params.bw_s);
    mrs_json_num(&j, pp, "i_max", res.params.i_max);
    mrs_json_num(&j, pp, "offset_n", res.offset_n);
    mrs_json_num(&j, pp, "control_lag_s", res.lag_s);
    cJSON *vo = mrs_json_obj(&j, root, "viscous_coulomb");
    mrs_json_nums(&j, vo, "c", vc, 4);
    mrs_json_nums(&j, vo, "f_c", vc + 4, 4);
    mrs_json_num(&j, vo, "offset_n", vc[8]);
    mrs_json_num(&j, vo, "control_lag_s", vc[9]);
    if (levels) {
        cJSON *la = mrs_json_arr(&j, root, "levels");
        for (size_t L = 0; L < res.nlevels; L++) {
            cJSON *o = mrs_json_obj(&j, la, NULL);
            mrs_json_num(&j, o, "u", res.levels[L].u);
            mrs_json_num(&j, o, "gamma", res.levels[L].gamma);
            mrs_json_num(&j, o, "lambda", res.levels[L].lambda);
            mrs_json_num(&j, o, "c", res.levels[L].c);
            mrs_json_num(&j, o, "eps", res.levels[L].eps);
            mrs_json_num(&j, o, "nrms", res.levels[L].nrms);
        }
    }
    if (synthetic) {
        cJSON *ra = mrs_json_arr(&j, root, "recovery");
        const double at[3] = {0.0, 0.5, 1.0};
        for (int q = 0; q < 3; q++) {
            const double ia = at[q] * p.i_max / 1.4;
            cJSON *o = mrs_json_obj(&j, ra, NULL);
            mrs_json_num(&j, o, "current_a", ia);
            const double *fitc[3] = {res.params.bw_gamma, res.params.bw_lambda, res.params.bw_c};
            const double *truc[3] = {truth.bw_gamma, truth.bw_lambda, truth.bw_c};
            const char *nm[3] = {"gamma", "lambda", "c"};
            for (int k = 0; k < 3; k++) {
                char key[64];
                const double fv = mrs_poly3(fitc[k], ia), tv = mrs_poly3(truc[k], ia);
                snprintf(key, sizeof key, "%s_fit", nm[k]);
                mrs_json_num(&j, o, key, fv);
                snprintf(key, sizeof key, "%s_true", nm[k]);
                mrs_json_num(&j, o, key, tv);
                snprintf(key, sizeof key, "%s_rel_error", nm[k]);
                mrs_json_num(&j, o, key, (fv - tv) / tv);
            }
        }
        mrs_json_num(&j, root, "noise_fraction", noise);
    }
    cJSON *ta = mrs_json_arr(&j, root, "tests");
    size_t maxn = 0;
    for (size_t i = 0; i < nt; i++)
        maxn = ft[i].d.n > maxn ? ft[i].d.n : maxn;
    Fb = mrs_malloc(maxn * sizeof(double));
    Fv = mrs_malloc(maxn * sizeof(double));
    if (!Fb || !Fv) {
        mrs_json_builder_free(&j);
        mrs_error_set(&err, MRS_ENOMEM, "out of memory");
        exitc = cli_fail(cmd, &err);
        goto out;
    }
    double worst_bw = NAN, worst_vc = NAN; /* NaN (null) when nothing is held out */
    for (size_t i = 0; i < nt && st == MRS_OK; i++) {
        const fit_test *t = &ft[i];
        if ((st = mrs_damper_fit_predict(&res, &ho[i], Fb, &err)) != MRS_OK ||
            (st = mrs_damper_viscous_coulomb_predict(vc, &ho[i], Fv, &err)) != MRS_OK)
            break;
        const size_t a = tr[i].eval_from, b = t->ntrain, n = t->d.n;
        cJSON *o = mrs_json_obj(&j, ta, NULL);
        mrs_json_str(&j, o, "name", t->name);
        mrs_json_num(&j, o, "samples", (double)n);
        mrs_json_num(&j, o, "fs_hz", t->d.fs);
        mrs_json_num(&j, o, "force_factor", t->d.force_sign);
        mrs_json_num(&j, o, "nrms_train", mrs_damper_nrms(b - a, Fb + a, t->d.F + a));
        mrs_json_num(&j, o, "vc_nrms_train", mrs_damper_nrms(b - a, Fv + a, t->d.F + a));
        if (n > b + 10) {
            const double hb = mrs_damper_nrms(n - b, Fb + b, t->d.F + b);
            const double hv = mrs_damper_nrms(n - b, Fv + b, t->d.F + b);
            mrs_json_num(&j, o, "nrms_heldout", hb);
            mrs_json_num(&j, o, "vc_nrms_heldout", hv);
            worst_bw = fmax(worst_bw, hb);
            worst_vc = fmax(worst_vc, hv);
        }
        /* Data and overlay figure of this test. */
        char path[4096], base[32];
        snprintf(base, sizeof base, "fit_%zu", i + 1);
        snprintf(path, sizeof path, "%s/%s.csv", co.dir, base);
        mrs_recording *rec = mrs_recording_create(t->d.fs, n, &err);
        st = rec ? MRS_OK : MRS_ENOMEM;
        double *tt = NULL, *part = NULL;
        if (st == MRS_OK &&
            (st = mrs_recording_add_channel(rec, "t", "s", NULL, &tt, &err)) == MRS_OK &&
            (st = mrs_recording_add_channel(rec, "v", "m/s", t->d.v, NULL, &err)) == MRS_OK &&
            (st = mrs_recording_add_channel(rec, "u", "model input", t->d.u, NULL, &err)) == MRS_OK &&
            (st = mrs_recording_add_channel(rec, "F_measured", "N", t->d.F, NULL, &err)) == MRS_OK &&
            (st = mrs_recording_add_channel(rec, "F_bouc_wen", "N", Fb, NULL, &err)) == MRS_OK &&
            (st = mrs_recording_add_channel(rec, "F_viscous_coulomb", "N", Fv, NULL, &err)) == MRS_OK &&
            (st = mrs_recording_add_channel(rec, "heldout", "1", NULL, &part, &err)) == MRS_OK) {
            for (size_t k = 0; k < n; k++) {
                tt[k] = (double)k / t->d.fs;
                part[k] = k >= b ? 1.0 : 0.0;
            }
            st = mrs_csv_write(rec, path, NULL, &err);
        }
        mrs_recording_destroy(rec);
        if (st == MRS_OK && co.figures) {
            /* Up to 2 s of the held-out part (or of the fitted part if none). */
            const size_t s0 = n > b + 10 ? b : a;
            size_t m = n - s0;
            if (m > (size_t)(2.0 * t->d.fs))
                m = (size_t)(2.0 * t->d.fs);
            double *x = mrs_malloc(m * sizeof(double));
            mrs_plot *pl = x ? mrs_plot_create(t->name, &err) : NULL;
            mrs_status ps = pl ? MRS_OK : MRS_ENOMEM;
            for (size_t k = 0; x && k < m; k++)
                x[k] = (double)(s0 + k) / t->d.fs;
            size_t pan;
            char lab[64];
            if (ps == MRS_OK && (ps = mrs_plot_add_panel(pl, &pan, &err)) == MRS_OK &&
                (ps = mrs_plot_set_labels(pl, pan, "time [s]", "force [N]", &err)) == MRS_OK &&
                (ps = mrs_plot_add_series(pl, pan, x, t->d.F + s0, m, "measured", MRS_PLOT_LINES,
                                          &err)) == MRS_OK) {
                snprintf(lab, sizeof lab, "Bouc-Wen");
                ps = mrs_plot_add_series(pl, pan, x, Fb + s0, m, lab, MRS_PLOT_LINES, &err);
            }
            if (ps == MRS_OK)
                ps = mrs_plot_add_series(pl, pan, x, Fv + s0, m, "viscous+Coulomb",
                                         MRS_PLOT_DASHED, &err);
            if (ps == MRS_OK && (ps = mrs_plot_add_panel(pl, &pan, &err)) == MRS_OK &&
                (ps = mrs_plot_set_labels(pl, pan, "velocity [m/s]", "force [N]", &err)) == MRS_OK &&
                (ps = mrs_plot_add_series(pl, pan, t->d.v + s0, t->d.F + s0, m, "measured",
                                          MRS_PLOT_LINES, &err)) == MRS_OK)
                ps = mrs_plot_add_series(pl, pan, t->d.v + s0, Fb + s0, m, "Bouc-Wen",
                                         MRS_PLOT_LINES, &err);
            finish_plot(cmd, pl, co.dir, base, ps, &err);
            mrs_free(x);
        }
    }
    if (st != MRS_OK) {
        mrs_json_builder_free(&j);
        exitc = cli_fail(cmd, &err);
        goto out;
    }
    mrs_json_num(&j, root, "worst_nrms_heldout", worst_bw);
    mrs_json_num(&j, root, "worst_vc_nrms_heldout", worst_vc);
    exitc = write_summary(cmd, co.dir, &j);
out:
    mrs_free(Fb);
    mrs_free(Fv);
    mrs_damper_fit_result_free(&res);
    for (size_t i = 0; ft && i < nt; i++)
        mrs_damper_data_free(&ft[i].d);
    mrs_free(ft);
    mrs_free(tr);
    mrs_free(ho);
    return exitc;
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
