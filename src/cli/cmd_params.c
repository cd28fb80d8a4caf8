/* mrsusp params: print (or write) the effective parameter set. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "options.h"

typedef struct params_ctx {
    cli_model_opts mo;
    const char *out;
    int keys;
} params_ctx;

static void init(void *ctx, const void *user)
{
    (void)ctx;
    (void)user;
}

#define CTX(f) offsetof(params_ctx, f)

static const cli_opt OWN_ROWS[] = {
    {.kind = CLI_STRING, .short_name = 'o', .offset = CTX(out), .arg = "FILE",
     .help = "write to FILE (atomically) instead of standard output"},
    {.kind = CLI_FLAG, .name = "keys", .offset = CTX(keys), .ival = 1,
     .help = "list the keys with unit, range and meaning"},
    {0}};

static const cli_section SECTIONS[] = {
    {"Options:", CLI_MODEL_ROWS, CTX(mo), NULL,
     "A key without its corner/axle suffix sets all its members (k_t=80000); lists as "
     "bw_gamma=[a,b,c,d] or one member as bw_gamma_2=1100."},
    {NULL, OWN_ROWS, 0, NULL, NULL},
    {0}};

const cli_command CLI_PARAMS = {
    .name = "params",
    .usage = "params [--params FILE] [--set KEY=VALUE]... [-o FILE] [--keys]",
    .about =
        "Print the effective parameter set (built-in defaults of the paper's Tables 1-2,\n"
        "then every --params file and --set in command-line order) as a parameter file\n"
        "that --params loads back exactly.\n",
    .sections = SECTIONS,
    .ctx_size = sizeof(params_ctx),
    .init = init,
};

static int run(const params_ctx *x, int argc, char **argv)
{
    const char *cmd = "params";
    if (x->keys && x->out) /* the list goes to stdout: -o would be ignored */
        return cli_usage_error(cmd, "--keys prints the list of keys; -o %s writes a parameter "
                                    "file: give one of them",
                               x->out);
    if (x->keys) {
        for (size_t i = 0; i < mrs_params_key_count(); i++)
            printf("%-10s %s\n", mrs_params_key_name(i), mrs_params_key_doc(i));
        return CLI_EXIT_OK;
    }
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    if (!x->out) {
        if (mrs_params_write(&p, stdout, NULL, &err))
            return cli_fail(cmd, &err);
        return CLI_EXIT_OK;
    }
    if (cli_write_params_file(x->out, &p, argc, argv, &err))
        return cli_fail(cmd, &err);
    return CLI_EXIT_OK;
}

int mrs_cmd_params(int argc, char **argv)
{
    params_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp params: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_PARAMS, argc, argv, x, &P);
    if (!rc)
        rc = run(x, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
