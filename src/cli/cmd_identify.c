/* mrsusp identify: the pipeline of SPEC §5 on a recording file. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/ident.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"

static const char *const HELP =
    "usage: mrsusp identify REC.csv|REC.mat -o DIR [options]\n\n"
    "Identify the control-related signal paths H_b(f) from damper forces to body\n"
    "acceleration, and the multiple coherence, from a recording simulated by\n"
    "'mrsusp simulate' or measured on a car (SPEC §5): anti-alias low-pass and\n"
    "decimation, analysis window, spring compensation F_mr = F_sa + k_sa z_sa,\n"
    "FFT removal of the road harmonics, input correlations before/after, Welch\n"
    "spectra, m-input H1 and multiple coherence.\n\n"
    "Writes DIR/frf.csv (f_Hz, then absH_X, argH_X_deg, reH_X, imH_X per input X,\n"
    "coherence, valid, cond_S), DIR/summary.json, the figures DIR/bode, coherence and\n"
    "psd (.png, .svg, with .csv data and .gp gnuplot script), DIR/params.cfg and\n"
    "DIR/command.txt.\n\n"
    "Channels:\n"
    "  --inputs A,B,...      input channels (default F_mr_fr,F_mr_fl; an input F_mr_<c>\n"
    "                        is computed from F_sa_<c> and z_sa_<c> when both exist)\n"
    "  --output NAME         output channel (default a_sf)\n"
    "  --map TO=FROM[,...]   rename file channels onto the names above (repeatable)\n"
    "  --map-file FILE       the same from a file of 'TO = FROM' lines\n"
    "  --fs HZ               sample rate, when the file does not state it\n"
    "  --no-spring-compensation  use F_mr_<c> channels as they are\n"
    "  --params FILE, --set KEY=VALUE   model parameters (k_sa for compensation)\n\n"
    "Processing (defaults: the paper's):\n"
    "  --fs-target HZ        decimate to about this rate (default 1000; no decimation\n"
    "                        when the recording is not above 1.5x this)\n"
    "  --aa-cutoff HZ        anti-alias Butterworth cut-off (default 100)\n"
    "  --aa-order N          its order (default 8)\n"
    "  --causal              causal instead of zero-phase anti-alias filtering\n"
    "  --window-start S|auto start of the analysis window (default auto: the most\n"
    "                        stable exciter frequency; the centre without exciter channels)\n"
    "  --window-length S|all length of the window (default 48 s)\n"
    "  --f0 HZ|exciter|auto|none  road fundamental for harmonic removal (default 11.9;\n"
    "                        exciter: mean of f_exc_r/f_exc_l; auto: from the spectrum;\n"
    "                        none: no harmonic and no DC removal)\n"
    "  --band-halfwidth HZ   half-width of each removed band (default 0.4)\n"
    "  --keep-dc             do not remove the DC bin\n"
    "  --maxlag S            largest lag of the max normalised cross-correlation\n"
    "                        (default: every lag, as MATLAB xcorr)\n"
    "  --welch-window W      hamming (default, symmetric), hann, hann-periodic, rect\n"
    "  --nperseg N           Welch segment length (default floor(N/4.5))\n"
    "  --noverlap N          overlap (default floor(nperseg/2))\n"
    "  --nfft N              FFT length (default max(256, 2^ceil(log2 nperseg)))\n"
    "  --detrend             remove each segment's mean (default: none, as MATLAB)\n"
    "  --cond-max X          flag bins whose input-spectrum condition number exceeds X\n"
    "                        (default 1e12)\n"
    "  --band LO,HI          band for peaks, minima and coherence figures (default 1,25)\n\n"
    "Output:\n"
    "  -o DIR                output folder (created)\n"
    "  --no-figures          skip the figures\n"
    "  --no-render           write figure data and scripts, do not run gnuplot\n"
    "  -h, --help            this help\n";

enum {
    O_INPUTS = 256, O_OUTPUT, O_MAP, O_MAPFILE, O_FS, O_NOCOMP, O_PARAMS, O_SET, O_FST, O_AAC,
    O_AAO, O_CAUSAL, O_WS, O_WL, O_F0, O_BHW, O_KEEPDC, O_MAXLAG, O_WWIN, O_NPERSEG,
    O_NOVERLAP, O_NFFT, O_DETREND, O_CONDMAX, O_BAND, O_NOFIG, O_NORENDER
};

int mrs_cmd_identify(int argc, char **argv)
{
    const char *cmd = "identify";
    static const struct option opts[] = {
        {"inputs", required_argument, NULL, O_INPUTS},
        {"output", required_argument, NULL, O_OUTPUT},
        {"map", required_argument, NULL, O_MAP},
        {"map-file", required_argument, NULL, O_MAPFILE},
        {"fs", required_argument, NULL, O_FS},
        {"no-spring-compensation", no_argument, NULL, O_NOCOMP},
        {"params", required_argument, NULL, O_PARAMS},
        {"set", required_argument, NULL, O_SET},
        {"fs-target", required_argument, NULL, O_FST},
        {"aa-cutoff", required_argument, NULL, O_AAC},
        {"aa-order", required_argument, NULL, O_AAO},
        {"causal", no_argument, NULL, O_CAUSAL},
        {"window-start", required_argument, NULL, O_WS},
        {"window-length", required_argument, NULL, O_WL},
        {"f0", required_argument, NULL, O_F0},
        {"band-halfwidth", required_argument, NULL, O_BHW},
        {"keep-dc", no_argument, NULL, O_KEEPDC},
        {"maxlag", required_argument, NULL, O_MAXLAG},
        {"welch-window", required_argument, NULL, O_WWIN},
        {"nperseg", required_argument, NULL, O_NPERSEG},
        {"noverlap", required_argument, NULL, O_NOVERLAP},
        {"nfft", required_argument, NULL, O_NFFT},
        {"detrend", no_argument, NULL, O_DETREND},
        {"cond-max", required_argument, NULL, O_CONDMAX},
        {"band", required_argument, NULL, O_BAND},
        {"no-figures", no_argument, NULL, O_NOFIG},
        {"no-render", no_argument, NULL, O_NORENDER},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    mrs_io_options io;
    mrs_io_options_default(&io);
    cli_model_opts mo = {0};
    const char *maps[64];
    size_t nmaps = 0;
    const char *mapfile = NULL;
    const char *outdir = NULL;
    char inbuf[1024];
    int rc = 0;
    long lv;
    double dv, band[2];
    size_t nb;

    optind = 0;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': outdir = optarg; break;
        case 'h': fputs(HELP, stdout); return CLI_EXIT_OK;
        case O_INPUTS:
            snprintf(inbuf, sizeof inbuf, "%s", optarg);
            rc = cli_split_names(cmd, inbuf, s.inputs, MRS_IDENT_MAX_INPUTS, &s.n_inputs);
            break;
        case O_OUTPUT: s.output = optarg; break;
        case O_MAP:
            if (nmaps >= sizeof maps / sizeof maps[0])
                return cli_usage_error(cmd, "too many --map options");
            maps[nmaps++] = optarg;
            break;
        case O_MAPFILE: mapfile = optarg; break;
        case O_FS: rc = cli_parse_double(cmd, "--fs", optarg, 1e-6, 1e9, &io.fs); break;
        case O_NOCOMP: s.spring_compensation = 0; break;
        case O_PARAMS:
        case O_SET: rc = cli_model_opts_add(cmd, &mo, optarg, c == O_PARAMS); break;
        case O_FST: rc = cli_parse_double(cmd, "--fs-target", optarg, 1e-3, 1e9, &s.fs_target); break;
        case O_AAC: rc = cli_parse_double(cmd, "--aa-cutoff", optarg, 1e-6, 1e9, &s.aa_cutoff); break;
        case O_AAO:
            rc = cli_parse_long(cmd, "--aa-order", optarg, 1, MRS_BUTTER_MAX_ORDER, &lv);
            s.aa_order = (unsigned)lv;
            break;
        case O_CAUSAL: s.aa_zero_phase = 0; break;
        case O_WS: rc = cli_parse_window_start(cmd, optarg, &s); break;
        case O_WL: rc = cli_parse_window_length(cmd, optarg, &s); break;
        case O_F0: rc = cli_parse_f0(cmd, optarg, &s); break;
        case O_BHW: rc = cli_parse_double(cmd, "--band-halfwidth", optarg, 0.0, 1e6, &s.band_halfwidth); break;
        case O_KEEPDC: s.keep_dc = 1; break;
        case O_MAXLAG: rc = cli_parse_double(cmd, "--maxlag", optarg, 0.0, 1e9, &s.maxlag); break;
        case O_WWIN:
            if (!strcmp(optarg, "hamming")) s.welch.window = MRS_WINDOW_HAMMING;
            else if (!strcmp(optarg, "hann")) s.welch.window = MRS_WINDOW_HANN;
            else if (!strcmp(optarg, "hann-periodic")) s.welch.window = MRS_WINDOW_HANN_PERIODIC;
            else if (!strcmp(optarg, "rect") || !strcmp(optarg, "rectangular"))
                s.welch.window = MRS_WINDOW_RECTANGULAR;
            else
                return cli_usage_error(cmd, "--welch-window: unknown window '%s'", optarg);
            break;
        case O_NPERSEG:
            rc = cli_parse_long(cmd, "--nperseg", optarg, 2, 1L << 30, &lv);
            s.welch.nperseg = (size_t)lv;
            break;
        case O_NOVERLAP:
            rc = cli_parse_long(cmd, "--noverlap", optarg, 0, 1L << 30, &lv);
            s.welch.noverlap = lv;
            break;
        case O_NFFT:
            rc = cli_parse_long(cmd, "--nfft", optarg, 2, 1L << 30, &lv);
            s.welch.nfft = (size_t)lv;
            break;
        case O_DETREND: s.welch.detrend_mean = 1; break;
        case O_CONDMAX: rc = cli_parse_double(cmd, "--cond-max", optarg, 1.0, 1e300, &s.h1.cond_max); break;
        case O_BAND:
            rc = cli_parse_double_list(cmd, "--band", optarg, 0.0, 1e9, band, 2, &nb);
            if (!rc && (nb != 2 || !(band[1] > band[0])))
                return cli_usage_error(cmd, "--band: needs LO,HI with LO < HI");
            s.band_lo = band[0];
            s.band_hi = band[1];
            break;
        case O_NOFIG: oo.figures = 0; break;
        case O_NORENDER: oo.render = 0; break;
        default: return cli_option_error(cmd, c, argv); /* ':' or unknown */
        }
        if (rc)
            return rc;
    }
    (void)dv;
    if (optind >= argc)
        return cli_usage_error(cmd, "missing the recording file");
    if (optind + 1 < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind + 1]);
    if (!outdir)
        return cli_usage_error(cmd, "missing -o DIR");
    const char *path = argv[optind];

    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&mo, &p, &err))
        return cli_fail(cmd, &err);
    mrs_recording *rec = NULL;
    if (mrs_recording_read(path, &io, &rec, &err))
        return cli_fail(cmd, &err);
    mrs_channel_map *map = NULL;
    mrs_status st = MRS_OK;
    if (nmaps || mapfile) {
        map = mrs_channel_map_create(&err);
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
    mrs_ident_result *res = NULL;
    if (!st)
        st = mrs_identify(rec, &p, &s, &res, &err);
    char *cl = NULL;
    if (!st) {
        cl = cli_command_line(argc, argv);
        oo.command = cl;
        st = cli_make_dir(outdir, &err);
    }
    if (!st)
        st = mrs_ident_write_outputs(res, &s, rec, outdir, &oo, &err);
    if (!st)
        st = cli_write_run_info(outdir, argc, argv, &p, &err);
    mrs_free(cl);
    int code = CLI_EXIT_OK;
    if (st) {
        code = cli_fail(cmd, &err);
    } else {
        if (res->h1->n_invalid)
            cli_warn(cmd, "%zu of %zu frequencies have an ill-conditioned input spectrum "
                     "(flagged invalid in frf.csv)", res->h1->n_invalid, res->h1->nf);
    }
    mrs_ident_result_free(res);
    mrs_recording_destroy(rec);
    return code;
}
