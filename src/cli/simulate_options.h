/* Private to the CLI: the `simulate` command's options (simulate_options.c)
 * and the context they fill, which cmd_simulate.c runs. */
#ifndef MRS_CLI_SIMULATE_OPTIONS_H
#define MRS_CLI_SIMULATE_OPTIONS_H

#include "mrsusp/io.h"
#include "mrsusp/replay.h"
#include "mrsusp/sim.h"
#include "options.h"

typedef struct simulate_ctx {
    mrs_sim_config cfg;
    mrs_io_options io;
    cli_model_opts mo;
    const char *out;
    /* --replay */
    const char *replay;
    cli_recording rec;
    mrs_replay_options ro;
    double zoom[2];
    cli_output of; /* --no-figures, --no-render, --force of the replay's folder */
    int compress; /* --compress */
} simulate_ctx;

/* The options that would do nothing with the output -o has (its extension
 * @p ext, ".csv" or ".mat"): --compress or --mat73 with CSV, --digits with
 * MAT, --compress with --mat73. 0, or the exit code after the usage error. */
int cli_simulate_format_options(const simulate_ctx *x, const char *ext);

/* With --replay: the protocol, current, sensor and file-format options
 * given, which the recording replaces. 0, or the exit code after the usage
 * error naming the first. */
int cli_simulate_replay_options(const cli_parsed *P);

#endif
