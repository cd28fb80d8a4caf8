/* Shared helpers of the mrsusp command-line tool (not part of the library).
 *
 * Exit codes: 0 success, 1 the command failed (bad input file, numerical
 * failure, I/O error), 2 usage error (bad option or value), 130 interrupted.
 * Every failure prints exactly one line "mrsusp CMD: message" on stderr. */
#ifndef MRSUSP_CLI_H
#define MRSUSP_CLI_H

#include <stddef.h>

#include "mrsusp/ident.h"
#include "mrsusp/params.h"
#include "mrsusp/sim.h"
#include "mrsusp/status.h"

enum { CLI_EXIT_OK = 0, CLI_EXIT_FAIL = 1, CLI_EXIT_USAGE = 2, CLI_EXIT_INTERRUPTED = 130 };

/* Print "mrsusp CMD: <err->msg>" and return the exit code for err->code. */
int cli_fail(const char *cmd, const mrs_error *err);
/* Print "mrsusp CMD: <message>" (printf-style) and return CLI_EXIT_USAGE. */
int cli_usage_error(const char *cmd, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Print a warning line "mrsusp CMD: warning: ..." on stderr. */
void cli_warn(const char *cmd, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* The usage error for a getopt_long result no case handled: ':' (an option
 * without its value) or anything else (an unknown option). Call it right
 * away: the option is argv[optind - 1]. Returns CLI_EXIT_USAGE. */
int cli_option_error(const char *cmd, int c, char **argv);

/* --params FILE and --set KEY=VALUE, applied in command-line order on top
 * of the defaults. */
typedef struct cli_model_opts {
    const char *items[256];
    int is_file[256];
    size_t n;
} cli_model_opts;
/* Defaults + every item in order, then validation. */
mrs_status cli_model_params(const cli_model_opts *o, mrs_params *p, mrs_error *err);

/* Progress on stderr (the stage, or @p label when the report names none,
 * the fraction and the stage's counters), only when stderr is a terminal.
 * Returns nonzero when SIGINT was received (the library then stops with
 * MRS_EINTERRUPTED). */
int cli_progress(const mrs_progress_info *info, void *label);
void cli_progress_done(void);
/* Install the SIGINT/SIGTERM handler that sets the interrupt flag. */
void cli_install_signals(void);

/* FFTW's wisdom from the cache file before a command and back after it when
 * it grew (wisdom.c; MRSUSP_FFTW_WISDOM=0 and MRSUSP_CACHE_DIR: --help). */
typedef struct cli_wisdom {
    int on;             /* loaded (or tried): save at the end */
    char path[4096];    /* the cache file */
    char dir[4096];     /* its folder */
    char *loaded;       /* the text imported, or NULL */
} cli_wisdom;
void cli_wisdom_load(cli_wisdom *w);
void cli_wisdom_save(cli_wisdom *w);
int cli_interrupted(void);
/* How many SIGINT/SIGTERM arrived so far (fit: a second one after the fit
 * was stopped also stops the drawing of its figures). */
unsigned cli_interrupt_count(void);

/* The command line as one shell-quoted string (for result files). */
char *cli_command_line(int argc, char **argv);

/* Write DIR/params.cfg (the effective parameters, with the command line as
 * header) and DIR/command.txt, atomically. */
mrs_status cli_write_run_info(const char *dir, int argc, char **argv, const mrs_params *p,
                              mrs_error *err);

/* Write the parameter set to PATH atomically, the command line as header. */
mrs_status cli_write_params_file(const char *path, const mrs_params *p, int argc, char **argv,
                                 mrs_error *err);

/* Subcommands. Each parses its own options (argv[0] is the command name). */
int mrs_cmd_params(int argc, char **argv);
int mrs_cmd_simulate(int argc, char **argv);
int mrs_cmd_identify(int argc, char **argv);
int mrs_cmd_damper(int argc, char **argv);
int mrs_cmd_fit(int argc, char **argv);
int mrs_cmd_load_study(int argc, char **argv);
int mrs_cmd_reproduce(int argc, char **argv);
int mrs_cmd_spath(int argc, char **argv);
int mrs_cmd_control(int argc, char **argv);
int mrs_cmd_sweep(int argc, char **argv);

#endif
