/* Private to the CLI: the `sweep` command's options (sweep_options.c)
 * and the context they fill, which cmd_sweep.c runs. */
#ifndef MRS_CLI_SWEEP_OPTIONS_H
#define MRS_CLI_SWEEP_OPTIONS_H

#include "cli.h"
#include "options.h"

typedef struct sweep_ctx {
    const char *dir;
    cli_output out; /* --no-figures, --no-render; force: --force (another study's cases) */
    unsigned jobs;
    int mpi, gather, list;
    const char *outputs; /* --outputs KIND */
} sweep_ctx;

#endif
