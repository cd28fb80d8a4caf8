/* mrsusp fit: model identification (SPEC §6, paper sec. 4.3, eq. 17). */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/fit.h"
#include "mrsusp/io.h"

static const char *const HELP[] = {
    "usage: mrsusp fit REC.csv|REC.mat -o DIR [options]\n\n"
    "Fit vehicle-model parameters so that the simulated control-related paths |H_r|,\n"
    "|H_l| match the measured ones over 1-25 Hz (SPEC §6, paper sec. 4.3, eq. 17).\n"
    "The model is driven like the experiment: the recording's measured front currents\n"
    "i_fr, i_fl (rear i_rr, i_rl if present, else 0 A), its exciter frequencies\n"
    "f_exc_r, f_exc_l and the phase shift between the exciters (from z_r_fr, z_r_fl\n"
    "when present, else the metadata 'phase_offset', else --phase-offset). Every\n"
    "simulated recording goes through the same identification pipeline, with the same\n"
    "settings, as the target. The error is the mean squared difference of log10|H|\n"
    "over both paths and the band, leaving out the removed road-harmonic bands, bins\n"
    "where either estimate is invalid, and the bands given with --exclude.\n\n"
    "Writes DIR/fitted.cfg (the fitted parameter set: load it with --params),\n"
    "DIR/summary.json (error_before, error_after, fitted: key -> value, start values,\n"
    "factors, bounds, evaluations, time), the overlay figure DIR/fit.png/.svg (with\n"
    "fit.csv and fit.gp; the paper's Fig. 12), DIR/params.cfg (the start parameters)\n"
    "and DIR/command.txt. Ctrl-C stops the fit and writes the best point so far\n"
    "(exit status 130).\n\n",
    "Target:\n"
    "  --target FRF.csv      match the |H| of a frf.csv written by 'mrsusp identify'\n"
    "                        (default: identify REC itself with the options below)\n\n"
    "Fitted parameters (keys as in 'mrsusp params --keys'):\n"
    "  --fit-params K,K,...  default: c_ge,c_re,c_t,c_us,k_t_fr,k_t_fl,f_res,zeta_res,g_res\n"
    "                        (the paper's). A group key without its suffix (c_us, c_t,\n"
    "                        k_t) is one common factor on all its members; list the\n"
    "                        suffixed keys (c_us_fr,c_us_fl,...) to fit them one by one\n"
    "  --bounds KEY=LO:HI    bounds of a fitted key in its unit (repeatable; for a group\n"
    "                        every member stays inside; an empty side keeps the default)\n"
    "  --bound-factor F      default bounds start/F .. start*F (default 3)\n\n"
    "Error:\n"
    "  --band LO,HI          band of the error [Hz] (default 1,25)\n"
    "  --exclude LO:HI[@r|@l]  leave a band out, on both paths or on the right (r) or\n"
    "                        left (l) path only; HI may be 'inf' (repeatable)\n"
    "  --paper-bands         the paper's exclusions: above 21.5 Hz on the right and\n"
    "                        14.5-18 Hz on the left\n"
    "  --keep-harmonic-bands do not leave out the removed harmonic bands\n\n"
    "Driving the model:\n"
    "  --phase-offset RAD|auto  exciter phase shift (default auto, see above)\n"
    "  --sim-decimate Q      simulate at fs/Q, taking every Q-th measured input sample\n"
    "                        (default 1; e.g. 5 for a 10 kHz recording)\n"
    "  --settle S            settling before the experiment (default: the recording's\n"
    "                        'settle_time' metadata, else 10)\n"
    "  --integrator fast|rkf45, --substeps N   as for simulate (default: the recording's\n"
    "                        metadata, else fast with 1 substep)\n\n"
    "Identification pipeline (as for 'mrsusp identify'; defaults: the paper's):\n"
    "  --inputs A,B          inputs (default F_mr_fr,F_mr_fl), --output NAME (a_sf)\n"
    "  --map TO=FROM[,...], --map-file FILE, --fs HZ, --no-spring-compensation\n"
    "  --fs-target HZ, --window-start S|auto, --window-length S|all, --f0 HZ|exciter|\n"
    "  auto|none, --band-halfwidth HZ, --nperseg N, --noverlap N, --nfft N\n\n",
    "Optimiser (NLopt, in log-parameter space, bounded):\n"
    "  --method M            bobyqa (default), sbplx, neldermead, cobyla (derivative-\n"
    "                        free, sequential), lbfgs, mma (finite-difference gradient,\n"
    "                        its n+1 evaluations in parallel)\n"
    "  --global G            none (default), crs2, isres, direct: a global stage first\n"
    "  --global-evals N      evaluations of the global stage (default 200)\n"
    "  --starts N            local runs in parallel: the start point, then N-1 random\n"
    "                        points inside the bounds (default 1)\n"
    "  --max-evals N         evaluations per local run (default 400)\n"
    "  --max-time S          stop after S seconds with the best point (default: none)\n"
    "  --xtol X              tolerance on ln(value/start) (default 1e-4)\n"
    "  --ftol X              relative tolerance on the error (default 1e-10)\n"
    "  --seed N              random starts and global stage (default 1)\n"
    "  --threads N           OpenMP threads (default: all)\n\n"
    "Model:\n"
    "  --params FILE, --set KEY=VALUE   the start parameters\n\n"
    "Output:\n"
    "  -o DIR                output folder (created)\n"
    "  --no-figures, --no-render   skip the figure / do not run gnuplot\n"
    "  -h, --help            this help\n",
    NULL};

enum {
    O_TARGET = 256, O_FITP, O_BOUNDS, O_BFACT, O_BAND, O_EXCL, O_PAPERB, O_KEEPH, O_PHASE,
    O_SIMDEC, O_SETTLE, O_INTEG, O_SUBST, O_INPUTS, O_OUTPUT, O_MAP, O_MAPFILE, O_FS, O_NOCOMP,
    O_FST, O_WS, O_WL, O_F0, O_BHW, O_NPERSEG, O_NOVERLAP, O_NFFT, O_METHOD, O_GLOBAL, O_GEVALS,
    O_STARTS, O_MAXEV, O_MAXT, O_XTOL, O_FTOL, O_SEED, O_THREADS, O_PARAMS, O_SET, O_NOFIG,
    O_NORENDER
};

int mrs_cmd_fit(int argc, char **argv)
{
    const char *cmd = "fit";
    static const struct option opts[] = {
        {"target", required_argument, NULL, O_TARGET},
        {"fit-params", required_argument, NULL, O_FITP},
        {"bounds", required_argument, NULL, O_BOUNDS},
        {"bound-factor", required_argument, NULL, O_BFACT},
        {"band", required_argument, NULL, O_BAND},
        {"exclude", required_argument, NULL, O_EXCL},
        {"paper-bands", no_argument, NULL, O_PAPERB},
        {"keep-harmonic-bands", no_argument, NULL, O_KEEPH},
        {"phase-offset", required_argument, NULL, O_PHASE},
        {"sim-decimate", required_argument, NULL, O_SIMDEC},
        {"settle", required_argument, NULL, O_SETTLE},
        {"integrator", required_argument, NULL, O_INTEG},
        {"substeps", required_argument, NULL, O_SUBST},
        {"inputs", required_argument, NULL, O_INPUTS},
        {"output", required_argument, NULL, O_OUTPUT},
        {"map", required_argument, NULL, O_MAP},
        {"map-file", required_argument, NULL, O_MAPFILE},
        {"fs", required_argument, NULL, O_FS},
        {"no-spring-compensation", no_argument, NULL, O_NOCOMP},
        {"fs-target", required_argument, NULL, O_FST},
        {"window-start", required_argument, NULL, O_WS},
        {"window-length", required_argument, NULL, O_WL},
        {"f0", required_argument, NULL, O_F0},
        {"band-halfwidth", required_argument, NULL, O_BHW},
        {"nperseg", required_argument, NULL, O_NPERSEG},
        {"noverlap", required_argument, NULL, O_NOVERLAP},
        {"nfft", required_argument, NULL, O_NFFT},
        {"method", required_argument, NULL, O_METHOD},
        {"global", required_argument, NULL, O_GLOBAL},
        {"global-evals", required_argument, NULL, O_GEVALS},
        {"starts", required_argument, NULL, O_STARTS},
        {"max-evals", required_argument, NULL, O_MAXEV},
        {"max-time", required_argument, NULL, O_MAXT},
        {"xtol", required_argument, NULL, O_XTOL},
        {"ftol", required_argument, NULL, O_FTOL},
        {"seed", required_argument, NULL, O_SEED},
        {"threads", required_argument, NULL, O_THREADS},
        {"params", required_argument, NULL, O_PARAMS},
        {"set", required_argument, NULL, O_SET},
        {"no-figures", no_argument, NULL, O_NOFIG},
        {"no-render", no_argument, NULL, O_NORENDER},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    mrs_fit_settings *s = mrs_malloc(sizeof *s);
    if (!s) {
        fprintf(stderr, "mrsusp fit: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    mrs_fit_settings_default(s);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    mrs_io_options io;
    mrs_io_options_default(&io);
    cli_model_opts mo = {0};
    const char *maps[64], *bounds[MRS_FIT_MAX_PARAMS * 2];
    size_t nmaps = 0, nbounds = 0;
    const char *mapfile = NULL, *outdir = NULL, *target_path = NULL, *fitp = NULL;
    char inbuf[1024];
    int rc = 0, paper_bands = 0;
    int have_settle = 0, have_integ = 0, have_subst = 0;
    double settle = 0, band[2], dv;
    const mrs_integrator_type *integ = NULL;
    unsigned substeps = 1;
    long lv;
    size_t nb;
    mrs_error err = {0};

    optind = 0;
    opterr = 0;
    int c;
    while (!rc && (c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': outdir = optarg; break;
        case 'h':
            for (size_t k = 0; HELP[k]; k++)
                fputs(HELP[k], stdout);
            mrs_free(s);
            return CLI_EXIT_OK;
        case O_TARGET: target_path = optarg; break;
        case O_FITP: fitp = optarg; break;
        case O_BOUNDS:
            if (nbounds >= sizeof bounds / sizeof bounds[0])
                rc = cli_usage_error(cmd, "too many --bounds options");
            else
                bounds[nbounds++] = optarg;
            break;
        case O_BFACT: rc = cli_parse_double(cmd, "--bound-factor", optarg, 1.000001, 1e6, &s->bound_factor); break;
        case O_BAND:
            rc = cli_parse_double_list(cmd, "--band", optarg, 0.0, 1e6, band, 2, &nb);
            if (!rc && (nb != 2 || !(band[1] > band[0])))
                rc = cli_usage_error(cmd, "--band: needs LO,HI with LO < HI");
            if (!rc) {
                s->f_lo = band[0];
                s->f_hi = band[1];
            }
            break;
        case O_EXCL:
            if (mrs_fit_add_band(s, optarg, &err))
                rc = cli_usage_error(cmd, "--exclude: %s", err.msg);
            break;
        case O_PAPERB: paper_bands = 1; break;
        case O_KEEPH: s->exclude_harmonics = 0; break;
        case O_PHASE:
            if (!strcmp(optarg, "auto")) {
                s->phase_source = MRS_FIT_PHASE_AUTO;
            } else {
                rc = cli_parse_double(cmd, "--phase-offset", optarg, -1e6, 1e6, &s->phase_offset);
                s->phase_source = MRS_FIT_PHASE_FIXED;
            }
            break;
        case O_SIMDEC:
            rc = cli_parse_long(cmd, "--sim-decimate", optarg, 1, 1000, &lv);
            s->sim_decimate = (unsigned)lv;
            break;
        case O_SETTLE:
            rc = cli_parse_double(cmd, "--settle", optarg, 1e-6, 1e4, &settle);
            have_settle = 1;
            break;
        case O_INTEG:
            rc = cli_parse_integrator(cmd, optarg, &integ);
            have_integ = 1;
            break;
        case O_SUBST:
            rc = cli_parse_substeps(cmd, optarg, &substeps);
            have_subst = 1;
            break;
        case O_INPUTS:
            snprintf(inbuf, sizeof inbuf, "%s", optarg);
            rc = cli_split_names(cmd, inbuf, s->ident.inputs, MRS_IDENT_MAX_INPUTS, &s->ident.n_inputs);
            break;
        case O_OUTPUT: s->ident.output = optarg; break;
        case O_MAP:
            if (nmaps >= sizeof maps / sizeof maps[0])
                rc = cli_usage_error(cmd, "too many --map options");
            else
                maps[nmaps++] = optarg;
            break;
        case O_MAPFILE: mapfile = optarg; break;
        case O_FS: rc = cli_parse_double(cmd, "--fs", optarg, 1e-6, 1e9, &io.fs); break;
        case O_NOCOMP: s->ident.spring_compensation = 0; break;
        case O_FST: rc = cli_parse_double(cmd, "--fs-target", optarg, 1e-3, 1e9, &s->ident.fs_target); break;
        case O_WS: rc = cli_parse_window_start(cmd, optarg, &s->ident); break;
        case O_WL: rc = cli_parse_window_length(cmd, optarg, &s->ident); break;
        case O_F0: rc = cli_parse_f0(cmd, optarg, &s->ident); break;
        case O_BHW: rc = cli_parse_double(cmd, "--band-halfwidth", optarg, 0.0, 1e6, &s->ident.band_halfwidth); break;
        case O_NPERSEG:
            rc = cli_parse_long(cmd, "--nperseg", optarg, 2, 1L << 30, &lv);
            s->ident.welch.nperseg = (size_t)lv;
            break;
        case O_NOVERLAP:
            rc = cli_parse_long(cmd, "--noverlap", optarg, 0, 1L << 30, &lv);
            s->ident.welch.noverlap = lv;
            break;
        case O_NFFT:
            rc = cli_parse_long(cmd, "--nfft", optarg, 2, 1L << 30, &lv);
            s->ident.welch.nfft = (size_t)lv;
            break;
        case O_METHOD:
            if (mrs_fit_method_parse(optarg, &s->method, &err))
                rc = cli_usage_error(cmd, "--method: %s", err.msg);
            break;
        case O_GLOBAL:
            if (mrs_fit_global_parse(optarg, &s->global, &err))
                rc = cli_usage_error(cmd, "--global: %s", err.msg);
            break;
        case O_GEVALS:
            rc = cli_parse_long(cmd, "--global-evals", optarg, 1, 100000000L, &lv);
            s->global_maxeval = (size_t)lv;
            break;
        case O_STARTS:
            rc = cli_parse_long(cmd, "--starts", optarg, 1, 256, &lv);
            s->starts = (size_t)lv;
            break;
        case O_MAXEV:
            rc = cli_parse_long(cmd, "--max-evals", optarg, 1, 100000000L, &lv);
            s->maxeval = (size_t)lv;
            break;
        case O_MAXT: rc = cli_parse_double(cmd, "--max-time", optarg, 0.0, 1e9, &s->maxtime); break;
        case O_XTOL: rc = cli_parse_double(cmd, "--xtol", optarg, 1e-15, 10, &s->xtol); break;
        case O_FTOL: rc = cli_parse_double(cmd, "--ftol", optarg, 0.0, 1, &s->ftol); break;
        case O_SEED: rc = cli_parse_seed(cmd, optarg, &s->seed); break;
        case O_THREADS:
            rc = cli_parse_long(cmd, "--threads", optarg, 1, 1024, &lv);
            s->threads = (int)lv;
            break;
        case O_PARAMS:
        case O_SET: rc = cli_model_opts_add(cmd, &mo, optarg, c == O_PARAMS); break;
        case O_NOFIG: oo.figures = 0; break;
        case O_NORENDER: oo.render = 0; break;
        default: rc = cli_option_error(cmd, c, argv); break; /* ':' or unknown */
        }
    }
    (void)dv;
    if (!rc && optind >= argc)
        rc = cli_usage_error(cmd, "missing the recording file");
    if (!rc && optind + 1 < argc)
        rc = cli_usage_error(cmd, "unexpected argument '%s'", argv[optind + 1]);
    if (!rc && !outdir)
        rc = cli_usage_error(cmd, "missing -o DIR");
    if (!rc && fitp && mrs_fit_set_params(s, fitp, &err))
        rc = cli_usage_error(cmd, "--fit-params: %s", err.msg);
    for (size_t k = 0; !rc && k < nbounds; k++)
        if (mrs_fit_set_bounds(s, bounds[k], &err))
            rc = cli_usage_error(cmd, "--bounds: %s", err.msg);
    if (!rc && paper_bands && mrs_fit_add_paper_bands(s, &err))
        rc = cli_usage_error(cmd, "--paper-bands: %s", err.msg);
    if (rc) {
        mrs_free(s);
        return rc;
    }
    const char *path = argv[optind];

    mrs_params p;
    mrs_recording *rec = NULL;
    mrs_fit_target *target = NULL;
    mrs_fit_result *res = NULL;
    char *cl = NULL;
    mrs_status st = cli_model_params(&mo, &p, &err);
    if (!st)
        st = mrs_recording_read(path, &io, &rec, &err);
    if (!st && (nmaps || mapfile)) {
        mrs_channel_map *map = mrs_channel_map_create(&err);
        if (!map)
            st = err.code;
        for (size_t k = 0; k < nmaps && !st; k++)
            st = mrs_channel_map_parse(map, maps[k], &err);
        if (!st && mapfile)
            st = mrs_channel_map_load(map, mapfile, &err);
        if (!st)
            st = mrs_channel_map_apply(map, rec, &err);
        mrs_channel_map_destroy(map);
    }
    if (!st)
        st = mrs_sim_config_from_meta(&s->sim, rec, MRS_SIM_META_NUMERICS, &err);
    if (!st) {
        if (have_settle)
            s->sim.settle_time = settle;
        if (have_integ)
            s->sim.integrator = integ;
        if (have_subst)
            s->sim.substeps = substeps;
    }
    if (!st && target_path)
        st = mrs_fit_target_read(target_path, s, &target, &err);
    /* Everything that can be refused is refused before DIR exists. */
    if (!st)
        st = mrs_fit_validate(rec, &p, target, s, &err);
    if (!st)
        st = cli_make_dir(outdir, &err);
    if (!st) {
        s->progress.fn = cli_progress;
        s->progress.user = (void *)"fit";
        st = mrs_fit_run(rec, &p, target, s, &res, &err);
        cli_progress_done();
    }
    int code = CLI_EXIT_OK;
    if ((st == MRS_OK || st == MRS_EINTERRUPTED) && res) {
        mrs_error err2 = {0};
        cl = cli_command_line(argc, argv);
        oo.command = cl;
        mrs_status st2 = mrs_fit_write_outputs(res, s, outdir, &oo, &err2);
        if (!st2)
            st2 = cli_write_run_info(outdir, argc, argv, &p, &err2);
        if (st2) {
            code = cli_fail(cmd, &err2);
        } else if (st == MRS_EINTERRUPTED) {
            mrs_error_prefix(&err, "best point so far written to %s/fitted.cfg; ", outdir);
            code = cli_fail(cmd, &err);
        } else {
            if (res->failed_evaluations)
                cli_warn(cmd, "%zu of %zu evaluations failed and were penalised (first: %s)",
                         res->failed_evaluations, res->evaluations, res->failure_msg);
            for (size_t i = 0; i < res->n_vars; i++)
                if (res->vars[i].at_bound)
                    cli_warn(cmd, "'%s' ended at its %s bound (factor %.4g of the start): widen "
                             "--bounds or --bound-factor",
                             res->vars[i].key, res->vars[i].at_bound < 0 ? "lower" : "upper",
                             res->vars[i].factor);
        }
    } else if (st) {
        code = cli_fail(cmd, &err);
    }
    mrs_free(cl);
    mrs_fit_result_free(res);
    mrs_fit_target_free(target);
    mrs_recording_destroy(rec);
    mrs_free(s);
    return code;
}
