/* mrsusp simulate: the identification experiment on the simulator (SPEC §4). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli.h"
#include "mrsusp/core.h"
#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/sim.h"

static const char *const HELP =
    "usage: mrsusp simulate -o REC.csv|REC.mat [options]\n\n"
    "Simulate the identification experiment of the paper (SPEC §4): the 24-state\n"
    "vehicle with four Bouc-Wen MR dampers on the diagnostic station, settled under\n"
    "gravity, driven by the exciter protocol and random front currents, sampled by\n"
    "the sensors. The recording (CSV or MAT by the extension) holds every channel\n"
    "of SPEC §11 with units, and as metadata the sample rate, the seed, the protocol\n"
    "and every parameter, so the run can be repeated exactly.\n\n"
    "Protocol:\n"
    "  --protocol paper|hold  paper (default): spin-up to 15 Hz, 15 s, down to the hold\n"
    "                        frequency, 60 s hold with synchronisation dips, stop, idle;\n"
    "                        hold: settle, then hold at --f-hold for --hold seconds\n"
    "  --f-hold HZ           hold frequency (default 12; the dips make the mean 11.9)\n"
    "  --hold S              hold duration (default 60)\n"
    "  --f-high HZ           paper: first plateau frequency (default 15)\n"
    "  --ramp-up S, --high S, --ramp-down S, --stop S, --idle S\n"
    "                        paper: phase durations (defaults 3, 15, 2, 3, 7)\n"
    "  --hold-ramp S         hold: ramp 0 -> f_hold before the hold (default 0)\n"
    "  --phase-offset RAD    phase of the left exciter relative to the right (default 0)\n"
    "  --sync-dip HZ         depth of the synchronisation slow-downs (default 0.4; 0: none)\n"
    "  --sync-duration S     length of one slow-down (default 4)\n"
    "  --sync-period S       time between slow-downs (default 4)\n\n"
    "Control currents (front dampers; rear passive):\n"
    "  --config 1|2|3|4      the paper's configurations, mean/std A: 0.12/0.08,\n"
    "                        0.36/0.15 (default), 0.59/0.24, 0.78/0.32\n"
    "  --current-mean A      mean front current (default 0.36)\n"
    "  --current-std A       standard deviation (default 0.15; 0: constant current)\n"
    "  --current-bandwidth HZ  band limit of the Gaussian noise (default 25)\n"
    "  --rear-current A      current of both rear dampers (default 0)\n"
    "  --seed N              seed of the currents and sensor noise (default 1)\n\n"
    "Integration (SPEC §3.10):\n"
    "  --integrator fast|rkf45  fast (default): fixed-step RK4, at least --substeps steps\n"
    "                        per sample and steps of at most 0.1 ms;\n"
    "                        rkf45: GSL adaptive Runge-Kutta-Fehlberg (the paper's)\n"
    "  --substeps N          fast: at least this many RK4 steps per sample (default 1)\n"
    "  --rtol X, --atol X    rkf45 tolerances (default 1e-6)\n"
    "  --max-steps N         rkf45: most steps per output interval (default 100000)\n"
    "  --settle S            settling under gravity before the experiment (default 10)\n\n"
    "Sensors and recording:\n"
    "  --fs HZ               sample rate (default 10000)\n"
    "  --no-clip             ideal sensors (no range clipping)\n"
    "  --noise-current A, --noise-force N, --noise-lvdt M, --noise-accel M/S2\n"
    "                        sensor noise standard deviations (default 0)\n"
    "  --quant-bits N        ADC resolution over each sensor's range (default 0: off)\n"
    "  --no-truth            leave out the simulation-only F_mr_* and rear F_sa_*\n"
    "  --tires               add the tire forces F_t_* (simulation only)\n"
    "  --digits N            CSV: significant digits (default: 17, exact)\n"
    "  --mat73               MAT: write a v7.3 (HDF5) file instead of v5\n\n"
    "Model:\n"
    "  --params FILE         parameter file (see 'mrsusp params')\n"
    "  --set KEY=VALUE       override a parameter (repeatable)\n\n"
    "  -o FILE               output recording (.csv or .mat), written atomically\n"
    "  -h, --help            this help\n";

enum {
    O_PROTOCOL = 256, O_FHOLD, O_HOLD, O_FHIGH, O_RAMPUP, O_HIGH, O_RAMPDOWN, O_STOP, O_IDLE,
    O_HOLDRAMP, O_PHASE, O_SYNCDIP, O_SYNCDUR, O_SYNCPER, O_CONFIG, O_CMEAN, O_CSTD, O_CBW,
    O_REAR, O_SEED, O_INTEG, O_SUBSTEPS, O_RTOL, O_ATOL, O_MAXSTEPS, O_SETTLE, O_FS, O_NOCLIP,
    O_NI, O_NF, O_NL, O_NA, O_QBITS, O_NOTRUTH, O_TIRES, O_DIGITS, O_MAT73, O_PARAMS, O_SET
};

/* Every parameter into the recording's metadata as param.<key>, from the
 * parameter-file text itself so the keys are exactly the file's. */
static mrs_status params_to_meta(const mrs_params *p, mrs_recording *rec, mrs_error *err)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_status st = mrs_params_write(p, f, NULL, err);
    fclose(f);
    for (char *line = buf; !st && line && *line;) {
        char *nl = strchr(line, '\n');
        if (nl)
            *nl = '\0';
        char *eq = strstr(line, " = ");
        if (line[0] != '#' && eq) {
            *eq = '\0';
            char *val = eq + 3;
            size_t vl = strlen(val);
            if (vl && val[vl - 1] == ';')
                val[vl - 1] = '\0';
            char key[96];
            snprintf(key, sizeof key, "param.%s", line);
            st = mrs_recording_set_meta(rec, key, val, err);
        }
        line = nl ? nl + 1 : NULL;
    }
    free(buf);
    return st;
}

int mrs_cmd_simulate(int argc, char **argv)
{
    const char *cmd = "simulate";
    static const struct option opts[] = {
        {"protocol", required_argument, NULL, O_PROTOCOL},
        {"f-hold", required_argument, NULL, O_FHOLD},
        {"hold", required_argument, NULL, O_HOLD},
        {"f-high", required_argument, NULL, O_FHIGH},
        {"ramp-up", required_argument, NULL, O_RAMPUP},
        {"high", required_argument, NULL, O_HIGH},
        {"ramp-down", required_argument, NULL, O_RAMPDOWN},
        {"stop", required_argument, NULL, O_STOP},
        {"idle", required_argument, NULL, O_IDLE},
        {"hold-ramp", required_argument, NULL, O_HOLDRAMP},
        {"phase-offset", required_argument, NULL, O_PHASE},
        {"sync-dip", required_argument, NULL, O_SYNCDIP},
        {"sync-duration", required_argument, NULL, O_SYNCDUR},
        {"sync-period", required_argument, NULL, O_SYNCPER},
        {"config", required_argument, NULL, O_CONFIG},
        {"current-mean", required_argument, NULL, O_CMEAN},
        {"current-std", required_argument, NULL, O_CSTD},
        {"current-bandwidth", required_argument, NULL, O_CBW},
        {"rear-current", required_argument, NULL, O_REAR},
        {"seed", required_argument, NULL, O_SEED},
        {"integrator", required_argument, NULL, O_INTEG},
        {"substeps", required_argument, NULL, O_SUBSTEPS},
        {"rtol", required_argument, NULL, O_RTOL},
        {"atol", required_argument, NULL, O_ATOL},
        {"max-steps", required_argument, NULL, O_MAXSTEPS},
        {"settle", required_argument, NULL, O_SETTLE},
        {"fs", required_argument, NULL, O_FS},
        {"no-clip", no_argument, NULL, O_NOCLIP},
        {"noise-current", required_argument, NULL, O_NI},
        {"noise-force", required_argument, NULL, O_NF},
        {"noise-lvdt", required_argument, NULL, O_NL},
        {"noise-accel", required_argument, NULL, O_NA},
        {"quant-bits", required_argument, NULL, O_QBITS},
        {"no-truth", no_argument, NULL, O_NOTRUTH},
        {"tires", no_argument, NULL, O_TIRES},
        {"digits", required_argument, NULL, O_DIGITS},
        {"mat73", no_argument, NULL, O_MAT73},
        {"params", required_argument, NULL, O_PARAMS},
        {"set", required_argument, NULL, O_SET},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    mrs_sim_config cfg;
    mrs_sim_config_default(&cfg);
    mrs_io_options io;
    mrs_io_options_default(&io);
    cli_model_opts mo = {0};
    const char *out = NULL;
    int rc = 0;
    long lv;
    double dv;
    mrs_error err = {0};

    optind = 0;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'h': fputs(HELP, stdout); return CLI_EXIT_OK;
        case O_PROTOCOL: rc = cli_parse_protocol(cmd, optarg, &cfg.protocol); break;
        case O_FHOLD: rc = cli_parse_double(cmd, "--f-hold", optarg, 1e-3, 100, &cfg.f_hold); break;
        case O_HOLD: rc = cli_parse_double(cmd, "--hold", optarg, 0, 1e6, &cfg.t_hold); break;
        case O_FHIGH: rc = cli_parse_double(cmd, "--f-high", optarg, 1e-3, 100, &cfg.f_high); break;
        case O_RAMPUP: rc = cli_parse_double(cmd, "--ramp-up", optarg, 0, 1e6, &cfg.t_ramp_up); break;
        case O_HIGH: rc = cli_parse_double(cmd, "--high", optarg, 0, 1e6, &cfg.t_high); break;
        case O_RAMPDOWN: rc = cli_parse_double(cmd, "--ramp-down", optarg, 0, 1e6, &cfg.t_ramp_down); break;
        case O_STOP: rc = cli_parse_double(cmd, "--stop", optarg, 0, 1e6, &cfg.t_stop); break;
        case O_IDLE: rc = cli_parse_double(cmd, "--idle", optarg, 0, 1e6, &cfg.t_idle); break;
        case O_HOLDRAMP: rc = cli_parse_double(cmd, "--hold-ramp", optarg, 0, 1e6, &cfg.t_hold_ramp); break;
        case O_PHASE: rc = cli_parse_double(cmd, "--phase-offset", optarg, -1e6, 1e6, &cfg.phase_offset); break;
        case O_SYNCDIP: rc = cli_parse_double(cmd, "--sync-dip", optarg, 0, 100, &cfg.sync_dip); break;
        case O_SYNCDUR: rc = cli_parse_double(cmd, "--sync-duration", optarg, 1e-6, 1e6, &cfg.sync_duration); break;
        case O_SYNCPER: rc = cli_parse_double(cmd, "--sync-period", optarg, 1e-6, 1e6, &cfg.sync_period); break;
        case O_CONFIG: rc = cli_parse_config(cmd, optarg, &cfg); break;
        case O_CMEAN: rc = cli_parse_double(cmd, "--current-mean", optarg, -1e6, 1e6, &cfg.current_mean); break;
        case O_CSTD: rc = cli_parse_double(cmd, "--current-std", optarg, -1e6, 1e6, &cfg.current_std); break;
        case O_CBW: rc = cli_parse_double(cmd, "--current-bandwidth", optarg, 1e-6, 1e9, &cfg.current_bandwidth); break;
        case O_REAR:
            rc = cli_parse_double(cmd, "--rear-current", optarg, -1e6, 1e6, &dv);
            cfg.i_rear[0] = cfg.i_rear[1] = dv;
            break;
        case O_SEED: rc = cli_parse_seed(cmd, optarg, &cfg.seed); break;
        case O_INTEG: rc = cli_parse_integrator(cmd, optarg, &cfg.integrator); break;
        case O_SUBSTEPS: rc = cli_parse_substeps(cmd, optarg, &cfg.substeps); break;
        case O_RTOL: rc = cli_parse_double(cmd, "--rtol", optarg, 1e-14, 1e-2, &cfg.rtol); break;
        case O_ATOL: rc = cli_parse_double(cmd, "--atol", optarg, 1e-16, 1e-2, &cfg.atol); break;
        case O_MAXSTEPS:
            rc = cli_parse_long(cmd, "--max-steps", optarg, 1, 1000000000L, &lv);
            cfg.max_steps = (unsigned long)lv;
            break;
        case O_SETTLE: rc = cli_parse_double(cmd, "--settle", optarg, 1e-6, 1e6, &cfg.settle_time); break;
        case O_FS: rc = cli_parse_double(cmd, "--fs", optarg, 100, 1e6, &cfg.fs); break;
        case O_NOCLIP: cfg.sensor_clip = 0; break;
        case O_NI: rc = cli_parse_double(cmd, "--noise-current", optarg, 0, 1e3, &cfg.noise_current); break;
        case O_NF: rc = cli_parse_double(cmd, "--noise-force", optarg, 0, 1e9, &cfg.noise_force); break;
        case O_NL: rc = cli_parse_double(cmd, "--noise-lvdt", optarg, 0, 1e3, &cfg.noise_lvdt); break;
        case O_NA: rc = cli_parse_double(cmd, "--noise-accel", optarg, 0, 1e6, &cfg.noise_accel); break;
        case O_QBITS:
            rc = cli_parse_long(cmd, "--quant-bits", optarg, 0, 32, &lv);
            cfg.quant_bits = (unsigned)lv;
            break;
        case O_NOTRUTH: cfg.record_truth = 0; break;
        case O_TIRES: cfg.record_tires = 1; break;
        case O_DIGITS:
            rc = cli_parse_long(cmd, "--digits", optarg, 1, 17, &lv);
            io.significant_digits = (int)lv;
            break;
        case O_MAT73: io.mat_version = MRS_MAT_V73; break;
        case O_PARAMS:
        case O_SET: rc = cli_model_opts_add(cmd, &mo, optarg, c == O_PARAMS); break;
        default: return cli_option_error(cmd, c, argv); /* ':' or unknown */
        }
        if (rc)
            return rc;
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!out)
        return cli_usage_error(cmd, "missing -o REC.csv|REC.mat");
    const char *ext = strrchr(out, '.');
    if (!ext || (strcasecmp(ext, ".csv") != 0 && strcasecmp(ext, ".mat") != 0))
        return cli_usage_error(cmd, "-o %s: the output must end in .csv or .mat", out);

    mrs_params p;
    if (cli_model_params(&mo, &p, &err))
        return cli_fail(cmd, &err);
    if (mrs_sim_config_validate(&cfg, &p, &err))
        return cli_usage_error(cmd, "%s", err.msg);
    /* Fail on an unwritable destination before a long simulation. */
    mrs_atomic_file *probe = mrs_atomic_file_create(out, &err);
    if (!probe)
        return cli_fail(cmd, &err);
    mrs_atomic_file_destroy(probe);

    mrs_progress cb = {cli_progress, (void *)"simulate"};
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    mrs_status st = mrs_sim_run(&p, &cfg, &cb, &rec, &rep, &err);
    cli_progress_done();
    char *cl = NULL;
    if (!st)
        st = params_to_meta(&p, rec, &err);
    if (!st) {
        cl = cli_command_line(argc, argv);
        st = mrs_recording_set_meta(rec, "command", cl ? cl : "?", &err);
    }
    if (!st)
        st = mrs_recording_write(rec, out, &io, &err);
    mrs_free(cl);
    if (st) {
        mrs_recording_destroy(rec);
        return cli_fail(cmd, &err);
    }
    for (int k = 0; k < 4; k++)
        if (rep.current_clamped[k])
            cli_warn(cmd, "%zu samples of the %s current were clamped to [0, %g A] (the model's "
                     "range)", rep.current_clamped[k], mrs_corner_name((size_t)k), p.i_max);
    for (size_t k = 0; k < MRS_SENS_COUNT; k++)
        if (rep.clipped[k])
            cli_warn(cmd, "%zu samples of sensor channel %s clipped at its range", rep.clipped[k],
                     mrs_sim_sensor_name(k));
    mrs_recording_destroy(rec);
    return CLI_EXIT_OK;
}
