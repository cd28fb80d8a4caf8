/* Private helpers of the plot module: running gnuplot (files go through io.h). */
#ifndef MRS_PLOT_INTERNAL_H
#define MRS_PLOT_INTERNAL_H

#include "mrsusp/status.h"

/* Run @p argv (argv[0] looked up in PATH unless it contains '/') with working
 * directory @p dir, stdin from /dev/null, stdout+stderr captured. MRS_EIO if
 * it cannot be started or exits non-zero; the message then quotes the first
 * error line of its output. */
mrs_status mrs_plotp_run_program(char *const argv[], const char *dir, mrs_error *err);

#endif
