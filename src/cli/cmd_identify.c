/* mrsusp identify: the pipeline of SPEC §5 on a recording file. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/frf.h"
#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "options.h"

typedef struct identify_ctx {
    mrs_ident_settings s;
    cli_recording rec;
    cli_model_opts mo;
    cli_output out;
} identify_ctx;

static void init(void *ctx, const void *user)
{
    (void)user;
    identify_ctx *x = ctx;
    mrs_ident_settings_default(&x->s);
    cli_recording_default(&x->rec);
    cli_output_default(&x->out);
}

#define CTX(f) offsetof(identify_ctx, f)
#define IDENT(f) offsetof(mrs_ident_settings, f)

/* Only identify takes several outputs (fit and load-study match one). */
static const cli_opt OUTPUTS_ROWS[] = {
    {.kind = CLI_NAMES, .name = "outputs", .offset = IDENT(outputs), .offset2 = IDENT(n_outputs),
     .max = MRS_IDENT_MAX_OUTPUTS, .arg = "A,B,...",
     .help = "several output channels in one run (the spectra shared; instead of --output)"},
    {0}};

/* --output names the one output, --outputs several: not both. */
static mrs_status finish(void *ctx, const cli_parsed *p, size_t skip, mrs_error *err)
{
    (void)ctx;
    if (cli_was_given(p, skip, "output") && cli_was_given(p, skip, "outputs"))
        return mrs_error_set(err, MRS_EINVAL,
                             "--output and --outputs: give one (--outputs A takes one too)");
    return MRS_OK;
}

static const cli_section SECTIONS[] = {
    {"Channels:", CLI_PIPELINE, CTX(s), "inputs output", NULL},
    {NULL, OUTPUTS_ROWS, CTX(s), NULL, NULL},
    {NULL, CLI_RECORDING, CTX(rec), NULL, NULL},
    {NULL, CLI_PIPELINE, CTX(s), "no-spring-compensation", NULL},
    {NULL, CLI_MODEL_ROWS, CTX(mo), NULL,
     "The model parameters give k_sa for the spring compensation."},
    {"Processing (defaults: the paper's):", CLI_PIPELINE, CTX(s),
     "fs-target aa-cutoff aa-order causal", NULL},
    {NULL, CLI_WINDOW, CTX(s), NULL, NULL},
    {NULL, CLI_PIPELINE, CTX(s),
     "f0 band-halfwidth keep-dc maxlag welch-window nperseg noverlap nfft detrend cond-max band",
     NULL},
    {"Output:", CLI_OUTPUT, CTX(out), NULL, CLI_OUTPUT_NOTE},
    {0}};

const cli_command CLI_IDENTIFY = {
    .name = "identify",
    .usage = "identify REC.csv|REC.mat -o DIR [options]",
    .about =
        "Identify the control-related signal paths H_b(f) from damper forces to body\n"
        "acceleration, and the multiple coherence, from a recording simulated by\n"
        "'mrsusp simulate' or measured on a car (SPEC §5): anti-alias low-pass and\n"
        "decimation, analysis window, spring compensation F_mr = F_sa + k_sa z_sa,\n"
        "FFT removal of the road harmonics, input correlations before/after, Welch\n"
        "spectra, m-input H1 and multiple coherence. Any recording with m inputs and\n"
        "p outputs works the same way (--inputs, --outputs).\n\n"
        "Writes DIR/frf.csv (f_Hz, then absH_X, argH_X_deg, reH_X, imH_X per input X,\n"
        "coherence, valid (1: the H1 estimate is usable), cond_S (the input spectral\n"
        "matrix's condition number), removed (1: the bin lies in a removed harmonic\n"
        "band); with several outputs absH_X_to_Y... per output Y and input X, and\n"
        "coherence_Y per output), DIR/summary.json, the figures\n"
        "DIR/bode, coherence and psd (.png, .svg, with .csv data and .gp gnuplot\n"
        "script) labelled with the recording's channel names and units, DIR/params.cfg\n"
        "and DIR/command.txt.\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(identify_ctx),
    .init = init,
    .finish = finish,
    .min_operands = 1,
    .max_operands = 1,
    .missing_operand = "missing the recording file",
};

/* The settings on their own (cli_settings_error's check): a message that
 * names a library field (fs_target, h1.cond_max, band_lo) then names the
 * options given that cause it. */
static mrs_status check_settings(void *ctx, void *user, mrs_error *err)
{
    (void)user;
    return mrs_ident_settings_validate(&((identify_ctx *)ctx)->s, err);
}

/* The pipeline checks what depends on the recording when it runs
 * (mrs_identify: MRS_EINVAL naming the setting). */
static int run(identify_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "identify";
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    if (check_settings(x, NULL, &err))
        return cli_settings_error(P, NULL, check_settings, NULL, &err);
    mrs_recording *rec = NULL;
    cli_recording_know_ident(&x->rec, &x->s);
    cli_recording_need_ident(&x->rec, &x->s);
    if (cli_recording_read(&x->rec, P->operands[0], &rec, &err))
        return cli_fail(cmd, &err);
    int rc = cli_window_in_file_time(cmd, &x->s, rec);
    if (rc) {
        mrs_recording_destroy(rec);
        return rc;
    }
    mrs_output_dir *od = NULL;
    rc = cli_output_open(cmd, &x->out, &od, argc, argv);
    if (rc) {
        mrs_recording_destroy(rec);
        return rc;
    }
    mrs_ident_result *res = NULL;
    char *cl = cli_command_line(argc, argv);
    mrs_output_options oo = cli_output_writer_options(&x->out, cl);
    mrs_status st = mrs_identify(rec, &p, &x->s, &res, &err);
    if (!st)
        st = mrs_ident_write_outputs(res, &x->s, rec, mrs_output_dir_path(od), &oo, &err);
    if (st)
        rc = cli_output_fail(cmd, od, &err);
    else
        rc = cli_output_close(cmd, &x->out, od, argc, argv, &p, 0);
    if (!rc)
        cli_recording_notes(cmd, rec);
    for (size_t k = 0; !rc && k < res->n_warnings; k++)
        cli_warn(cmd, "%s", res->warnings[k]);
    if (!rc && res->h1->n_invalid)
        cli_warn(cmd,
                 "%zu of %zu frequencies have an ill-conditioned input spectrum (flagged "
                 "invalid in frf.csv)",
                 res->h1->n_invalid, res->h1->nf);
    mrs_free(cl);
    mrs_ident_result_free(res);
    mrs_recording_destroy(rec);
    return rc;
}

int mrs_cmd_identify(int argc, char **argv)
{
    identify_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp identify: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_IDENTIFY, argc, argv, x, &P);
    if (!rc)
        rc = run(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
