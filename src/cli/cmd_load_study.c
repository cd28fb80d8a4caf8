/* mrsusp load-study: unloaded vs loaded control-related paths (SPEC §7,
 * paper sec. 4.4, Figs. 13-14). */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "mrsusp/core.h"
#include "mrsusp/alloc.h"
#include "mrsusp/load_study.h"

static const char *const HELP =
    "usage: mrsusp load-study -o DIR [--mass 460[,KG...]] [options]\n\n"
    "Effect of the vehicle load on the control-related paths H_r, H_l (SPEC §7, paper\n"
    "sec. 4.4). The unloaded body is the parameter set (m_s = 300 kg by default); each\n"
    "loaded case sets m_s to a loaded mass and scales I_sp and I_sr by the same ratio.\n"
    "As in the paper the paths come from simulating the identification experiment\n"
    "(paper protocol, current configuration 2, the same seed for every load) and\n"
    "running the identification pipeline; beside them the noise-free paths of the\n"
    "linearised model. Compared over the analysed band (1.2-25 Hz without the removed\n"
    "harmonic bands and ill-conditioned bins): first resonances, the median magnitude\n"
    "ratio |H_loaded|/|H_unloaded| (vs m_unloaded/m_loaded), the largest phase change\n"
    "and where, the phase change at the loaded first resonance, and the FxLMS\n"
    "condition |phase change| < 90 deg at every analysed frequency.\n\n"
    "Writes DIR/summary.json (keys: first_resonance_hz {unloaded, loaded: [right, left]},\n"
    "magnitude_ratio, mass_ratio, inverse_mass_ratio, max_abs_phase_change_deg,\n"
    "max_abs_phase_change_at_hz, phase_change_at_loaded_resonance_deg,\n"
    "fxlms_condition_met, coherence_drops, notes; the same under linear_model; every\n"
    "mass under per_mass), DIR/paths_experiment.csv, DIR/paths_linear.csv, the figures\n"
    "magnitude (Fig. 13), phase (Fig. 14), phase_change (with the +-90 deg lines) and\n"
    "coherence (.png, .svg, .csv, .gp), the pipeline outputs of each experiment in\n"
    "DIR/ident_unloaded/ and DIR/ident_m<KG>/, DIR/params.cfg, DIR/command.txt.\n\n"
    "Load:\n"
    "  --mass KG[,KG...]     loaded body mass(es) [kg] (default 460); a list is a sweep,\n"
    "                        each mass compared with the unloaded vehicle\n"
    "  --keep-inertia        do not scale I_sp, I_sr with the mass\n\n"
    "Comparison:\n"
    "  --band LO,HI          analysed band [Hz] (default 1.2,25)\n"
    "  --resonance-from HZ   lower end of the first-resonance search (default 0.5)\n"
    "  --prominence DB       smallest prominence of a resonance (default 3)\n"
    "  --coherence-min X     report coherence drops below X (default 0.9)\n"
    "  --linear-only         only the linearised model, no simulation\n"
    "  --linear-hysteresis off|preyield  rear dampers of the linearised model: viscous\n"
    "                        part only (default) or with the pre-yield spring\n\n"
    "Experiment (as 'mrsusp simulate' and 'mrsusp identify'):\n"
    "  --protocol paper|hold (default paper); hold: --hold S at --f-hold HZ\n"
    "  --hold S              hold duration (default 60); with the hold protocol and a\n"
    "                        hold under 50 s the window defaults to the hold minus 2 s\n"
    "  --f-hold HZ           hold frequency (default 12)\n"
    "  --config 1|2|3|4      the paper's current configurations (default 2)\n"
    "  --current-mean A, --current-std A   front current mean and std\n"
    "  --seed N              seed of the currents (default 1), the same for every load\n"
    "  --fs HZ               simulation sample rate (default 10000)\n"
    "  --integrator fast|rkf45, --substeps N   integration (default fast, 1)\n"
    "  --window-start S|auto, --window-length S|all   analysis window (auto, 48)\n"
    "  --f0 HZ|exciter|auto|none   road fundamental for harmonic removal (default 11.9)\n"
    "  --band-halfwidth HZ   half-width of each removed band (default 0.4)\n\n"
    "Model:\n"
    "  --params FILE, --set KEY=VALUE   the unloaded parameter set\n\n"
    "Output:\n"
    "  -o DIR                output folder (created)\n"
    "  --no-figures          skip the figures\n"
    "  --no-render           write figure data and scripts, do not run gnuplot\n"
    "  --no-ident-outputs    do not write DIR/ident_*/\n"
    "  -h, --help            this help\n";

enum {
    O_MASS = 256, O_KEEPI, O_BAND, O_RESFROM, O_PROM, O_COHMIN, O_LINONLY, O_LINHYST,
    O_PROTOCOL, O_HOLD, O_FHOLD, O_CONFIG, O_CMEAN, O_CSTD, O_SEED, O_FS, O_INTEG, O_SUBSTEPS,
    O_WS, O_WL, O_F0, O_BHW, O_PARAMS, O_SET, O_NOFIG, O_NORENDER, O_NOIDENT
};

/* Fail early on an output folder that cannot be created or written, without
 * creating anything: the nearest existing ancestor must be a writable folder. */
static int check_output_dir(const char *cmd, const char *dir)
{
    char buf[PATH_MAX];
    size_t len = strlen(dir);
    if (len == 0 || len >= sizeof buf)
        return cli_usage_error(cmd, "-o: bad output folder name '%s'", dir);
    memcpy(buf, dir, len + 1);
    struct stat st;
    if (stat(buf, &st) == 0) {
        if (!S_ISDIR(st.st_mode)) {
            fprintf(stderr, "mrsusp %s: '%s' exists and is not a folder\n", cmd, dir);
            return CLI_EXIT_FAIL;
        }
        if (access(buf, W_OK | X_OK) != 0) {
            fprintf(stderr, "mrsusp %s: cannot write into folder '%s': %s\n", cmd, dir,
                    strerror(errno));
            return CLI_EXIT_FAIL;
        }
        return 0;
    }
    for (;;) {
        while (len > 1 && buf[len - 1] == '/')
            buf[--len] = '\0';
        char *slash = strrchr(buf, '/');
        if (!slash) {
            snprintf(buf, sizeof buf, ".");
        } else if (slash == buf) {
            buf[1] = '\0';
        } else {
            *slash = '\0';
        }
        len = strlen(buf);
        if (stat(buf, &st) == 0) {
            if (!S_ISDIR(st.st_mode)) {
                fprintf(stderr, "mrsusp %s: cannot create folder '%s': '%s' is not a folder\n",
                        cmd, dir, buf);
                return CLI_EXIT_FAIL;
            }
            if (access(buf, W_OK | X_OK) != 0) {
                fprintf(stderr, "mrsusp %s: cannot create folder '%s': '%s': %s\n", cmd, dir,
                        buf, strerror(errno));
                return CLI_EXIT_FAIL;
            }
            return 0;
        }
        if (!strcmp(buf, ".") || !strcmp(buf, "/"))
            return 0;
    }
}

int mrs_cmd_load_study(int argc, char **argv)
{
    const char *cmd = "load-study";
    static const struct option opts[] = {
        {"mass", required_argument, NULL, O_MASS},
        {"keep-inertia", no_argument, NULL, O_KEEPI},
        {"band", required_argument, NULL, O_BAND},
        {"resonance-from", required_argument, NULL, O_RESFROM},
        {"prominence", required_argument, NULL, O_PROM},
        {"coherence-min", required_argument, NULL, O_COHMIN},
        {"linear-only", no_argument, NULL, O_LINONLY},
        {"linear-hysteresis", required_argument, NULL, O_LINHYST},
        {"protocol", required_argument, NULL, O_PROTOCOL},
        {"hold", required_argument, NULL, O_HOLD},
        {"f-hold", required_argument, NULL, O_FHOLD},
        {"config", required_argument, NULL, O_CONFIG},
        {"current-mean", required_argument, NULL, O_CMEAN},
        {"current-std", required_argument, NULL, O_CSTD},
        {"seed", required_argument, NULL, O_SEED},
        {"fs", required_argument, NULL, O_FS},
        {"integrator", required_argument, NULL, O_INTEG},
        {"substeps", required_argument, NULL, O_SUBSTEPS},
        {"window-start", required_argument, NULL, O_WS},
        {"window-length", required_argument, NULL, O_WL},
        {"f0", required_argument, NULL, O_F0},
        {"band-halfwidth", required_argument, NULL, O_BHW},
        {"params", required_argument, NULL, O_PARAMS},
        {"set", required_argument, NULL, O_SET},
        {"no-figures", no_argument, NULL, O_NOFIG},
        {"no-render", no_argument, NULL, O_NORENDER},
        {"no-ident-outputs", no_argument, NULL, O_NOIDENT},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    mrs_load_study_options o;
    mrs_load_study_options_default(&o);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    cli_model_opts mo = {0};
    const char *outdir = NULL;
    int window_given = 0, rc = 0;
    double band[2];
    size_t nb;
    mrs_error err = {0};

    optind = 0;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': outdir = optarg; break;
        case 'h': fputs(HELP, stdout); return CLI_EXIT_OK;
        case O_MASS:
            rc = cli_parse_double_list(cmd, "--mass", optarg, -1e300, 1e300, o.masses,
                                       MRS_LOAD_STUDY_MAX_MASSES, &o.n_masses);
            for (size_t i = 0; !rc && i < o.n_masses; i++)
                if (!(o.masses[i] > 0.0) || o.masses[i] > 1e5)
                    return cli_usage_error(cmd, "--mass: %g kg is not a body mass (needs 0 < "
                                           "m <= 1e5 kg)", o.masses[i]);
            if (!rc && o.n_masses == 0)
                return cli_usage_error(cmd, "--mass: needs at least one mass");
            break;
        case O_KEEPI: o.scale_inertia = 0; break;
        case O_BAND:
            rc = cli_parse_double_list(cmd, "--band", optarg, 0.0, 1e9, band, 2, &nb);
            if (!rc && (nb != 2 || !(band[1] > band[0])))
                return cli_usage_error(cmd, "--band: needs LO,HI with LO < HI");
            o.band_lo = band[0];
            o.band_hi = band[1];
            break;
        case O_RESFROM: rc = cli_parse_double(cmd, "--resonance-from", optarg, 1e-6, 1e9, &o.resonance_lo); break;
        case O_PROM: rc = cli_parse_double(cmd, "--prominence", optarg, 1e-6, 1e3, &o.resonance_prominence_db); break;
        case O_COHMIN: rc = cli_parse_double(cmd, "--coherence-min", optarg, 0.0, 1.0, &o.coherence_min); break;
        case O_LINONLY: o.experiment = 0; break;
        case O_LINHYST:
            if (!strcmp(optarg, "off"))
                o.linear_hysteresis = MRS_LIN_HYST_OFF;
            else if (!strcmp(optarg, "preyield"))
                o.linear_hysteresis = MRS_LIN_HYST_PREYIELD;
            else
                return cli_usage_error(cmd, "--linear-hysteresis: '%s' is not off or preyield",
                                       optarg);
            break;
        case O_PROTOCOL: rc = cli_parse_protocol(cmd, optarg, &o.sim.protocol); break;
        case O_HOLD: rc = cli_parse_double(cmd, "--hold", optarg, 0, 1e6, &o.sim.t_hold); break;
        case O_FHOLD: rc = cli_parse_double(cmd, "--f-hold", optarg, 1e-3, 100, &o.sim.f_hold); break;
        case O_CONFIG: rc = cli_parse_config(cmd, optarg, &o.sim); break;
        case O_CMEAN: rc = cli_parse_double(cmd, "--current-mean", optarg, 0, 1e6, &o.sim.current_mean); break;
        case O_CSTD: rc = cli_parse_double(cmd, "--current-std", optarg, 0, 1e6, &o.sim.current_std); break;
        case O_SEED: rc = cli_parse_seed(cmd, optarg, &o.sim.seed); break;
        case O_FS: rc = cli_parse_double(cmd, "--fs", optarg, 100, 1e6, &o.sim.fs); break;
        case O_INTEG: rc = cli_parse_integrator(cmd, optarg, &o.sim.integrator); break;
        case O_SUBSTEPS: rc = cli_parse_substeps(cmd, optarg, &o.sim.substeps); break;
        case O_WS:
            window_given = 1;
            rc = cli_parse_window_start(cmd, optarg, &o.ident);
            break;
        case O_WL:
            window_given = 1;
            rc = cli_parse_window_length(cmd, optarg, &o.ident);
            break;
        case O_F0: rc = cli_parse_f0(cmd, optarg, &o.ident); break;
        case O_BHW: rc = cli_parse_double(cmd, "--band-halfwidth", optarg, 0.0, 1e6, &o.ident.band_halfwidth); break;
        case O_PARAMS:
        case O_SET: rc = cli_model_opts_add(cmd, &mo, optarg, c == O_PARAMS); break;
        case O_NOFIG: oo.figures = 0; break;
        case O_NORENDER: oo.render = 0; break;
        case O_NOIDENT: oo.details = 0; break;
        default: return cli_option_error(cmd, c, argv); /* ':' or unknown */
        }
        if (rc)
            return rc;
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!outdir)
        return cli_usage_error(cmd, "missing -o DIR");
    /* A short hold: a window that fits, unless the user chose one. */
    if (o.sim.protocol == MRS_PROTOCOL_HOLD && !window_given && o.sim.t_hold < 50.0 &&
        o.sim.t_hold > 2.0)
        o.ident.window_length = o.sim.t_hold - 2.0;

    mrs_params p;
    if (cli_model_params(&mo, &p, &err))
        return cli_fail(cmd, &err);
    if (mrs_load_study_options_validate(&o, &p, &err))
        return cli_usage_error(cmd, "%s", err.msg);
    rc = check_output_dir(cmd, outdir);
    if (rc)
        return rc;

    mrs_progress cb = {cli_progress, (void *)"load-study"};
    mrs_load_study_result *res = NULL;
    mrs_status st = mrs_load_study_run(&p, &o, &cb, &res, &err);
    cli_progress_done();
    char *cl = NULL;
    if (!st) {
        cl = cli_command_line(argc, argv);
        oo.command = cl;
        st = cli_make_dir(outdir, &err);
    }
    if (!st)
        st = mrs_load_study_write(res, outdir, &oo, &err);
    if (!st)
        st = cli_write_run_info(outdir, argc, argv, &p, &err);
    mrs_free(cl);
    if (st) {
        mrs_load_study_result_free(res);
        return cli_fail(cmd, &err);
    }
    if (res->has_experiment) {
        for (size_t c2 = 0; c2 <= res->n_masses; c2++) {
            const mrs_load_paths *pa = c2 == 0 ? &res->exp_unloaded : &res->exp_loaded[c2 - 1];
            for (size_t k = 0; k < MRS_SENS_COUNT; k++)
                if (pa->sim_report.clipped[k])
                    cli_warn(cmd, "m_s = %g kg: %zu samples of sensor channel %s clipped at its "
                             "range", pa->m_s, pa->sim_report.clipped[k],
                             mrs_sim_sensor_name(k));
            for (int k = 0; k < 2; k++)
                if (pa->sim_report.lifted[k])
                    cli_warn(cmd, "m_s = %g kg: the %s tire lifted off in %zu samples", pa->m_s,
                             mrs_corner_name((size_t)k), pa->sim_report.lifted[k]);
        }
    }
    mrs_load_study_result_free(res);
    return CLI_EXIT_OK;
}
