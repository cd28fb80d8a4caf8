/* Private to the CLI: the `damper fit` command's options (damper_fit_options.c)
 * and the context they fill, which cmd_damper_fit.c runs. */
#ifndef MRS_CLI_DAMPER_FIT_OPTIONS_H
#define MRS_CLI_DAMPER_FIT_OPTIONS_H

#include "mrsusp/damper.h"
#include "options.h"

enum { FIT_AUTO = 0, FIT_LEVELS = 1, FIT_DIRECT = 2, SYN_NONE = 0 };

typedef struct dfit_ctx {
    int method;           /* FIT_AUTO, FIT_LEVELS, FIT_DIRECT */
    int synthetic;        /* SYN_NONE, FIT_LEVELS, FIT_DIRECT */
    const char *velocity; /* NULL: default; "none": differentiate the displacement */
    mrs_damper_columns cols;
    double current;       /* NaN: none given */
    double range[2];      /* NaN: none given */
    const char *length_unit;
    const char *force_scale;
    double train, warmup, noise;
    unsigned long seed;
    mrs_damper_fit_options fo;
    cli_recording rec;    /* --fs, --map, --map-file */
    cli_model_opts mo;
    cli_output out;
} dfit_ctx;

#endif
