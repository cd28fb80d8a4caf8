/* Private to the CLI: the `fit` command's options (fit_options.c) and the
 * context they fill, which cmd_fit.c runs. */
#ifndef MRS_CLI_FIT_OPTIONS_H
#define MRS_CLI_FIT_OPTIONS_H

#include "mrsusp/fit.h"
#include "options.h"

typedef struct fit_ctx {
    mrs_fit_settings s;
    cli_recording rec;
    cli_model_opts mo;
    cli_output out;
    const char *target, *fit_params;
    const char *bounds[2 * MRS_FIT_MAX_PARAMS];
    size_t n_bounds;
    int paper_bands;
} fit_ctx;

#endif
