/* The bindings' common core (Python module and Octave/MATLAB MEX functions):
 * a call such as mrsusp.identify(rec, outputs=["a", "b"], nperseg=2048) or
 * mrsusp_identify(rec, 'outputs', {'a', 'b'}, 'nperseg', 2048) is the
 * command line `mrsusp identify REC --outputs a,b --nperseg 2048`, and is
 * read by the CLI's own option engine (src/cli/options.h) with the command's
 * own tables: the keyword arguments are the CLI's options by construction —
 * the same names ('-' or '_'), kinds, words, ranges, order of application
 * and messages, and a new CLI option is a new keyword argument. The front
 * ends only turn their values into option arguments (mb_form() says how).
 *
 * Then the same steps as the CLI's commands, returning the results instead
 * of printing them: the parameters (--params, --set), the recording (read
 * with --fs and mapped with --map), the library call, and the result folder
 * (-o DIR: written as the CLI writes it; without -o a temporary one, read for
 * its summary.json and removed). Nothing here touches a front end's objects,
 * so a front end may run it without its interpreter lock.
 *
 * Not part of libmrsusp: compiled into the bindings with the CLI's sources. */
#ifndef MRSUSP_BIND_H
#define MRSUSP_BIND_H

#include <stddef.h>

#include "cli.h"
#include "mrsusp/fit.h"
#include "mrsusp/ident.h"
#include "mrsusp/load_study.h"
#include "mrsusp/sim.h"
#include "options.h"

/* One call: the command, the options given so far, the context they fill. */
typedef struct mb_call {
    const cli_command *cmd;
    cli_parsed parsed;   /* the given options, in order */
    size_t cap;          /* of parsed.given */
    cli_entry *entries;  /* the command's options (cli_entries) */
    size_t n_entries;
    char **owned;        /* copies of every argument and name */
    size_t n_owned, cap_owned;
    void *ctx;           /* cmd->ctx_size bytes, filled by mb_apply() */
} mb_call;

/* Start a call of @p cmd (CLI_SIMULATE, CLI_IDENTIFY, CLI_FIT, CLI_LOAD_STUDY). */
mrs_status mb_start(mb_call *c, const cli_command *cmd, mrs_error *err);
/* NULL-safe; frees everything the call holds. */
void mb_end(mb_call *c);

/* How a front end turns a value into the arguments of option @p o. */
typedef enum mb_form {
    MB_FLAG,     /* no value: true gives the option, false leaves it out */
    MB_VALUE,    /* one value: a number or a word; a list is refused (the CLI
                    would let the last one win) */
    MB_JOINED,   /* several values in one argument, joined with ',' (--inputs a,b) */
    MB_REPEATED  /* one option per value (--set k=v --set k2=v2; a mapping gives
                    "key=value" each): the REPEAT and MODEL rows, and the CALL
                    rows whose help says "repeatable" (fit's --exclude) */
} mb_form;
mb_form mb_form_of(const cli_opt *o);

/* The row of option @p name: its long name with '-' or '_' ("f_hold",
 * "f-hold"), or "o"/"out" for -o. NULL when the command has none. */
const cli_opt *mb_find(const mb_call *c, const char *name);

/* @p msg with the options of @p c named as a front end's users write them:
 * "--f-hold" as "f_hold" and "-o" as @p o_name ("out" in Python, "o" in
 * Octave), when @p c has that option; --help stays as it is (no keyword of
 * the bindings: "see 'mrsusp identify --help'" is a command to run). @p c
 * NULL: unchanged. Truncated to @p cap bytes. */
void mb_names(const mb_call *c, const char *o_name, const char *msg, char *out, size_t cap);
/* The same on @p err's message, in place (NULL-safe). */
void mb_error_names(const mb_call *c, const char *o_name, mrs_error *err);

/* The sample rate of a recording given in memory: its own @p rec_fs (0 or
 * NaN: it states none) or the call's fs option (after mb_apply), which must
 * agree with it when both are given (@p c NULL: no option). MRS_EINVAL
 * naming fs otherwise. */
mrs_status mb_recording_fs(const mb_call *c, double rec_fs, double *fs, mrs_error *err);

/* Give option @p name with the argument @p arg (copied; NULL: a flag), as
 * the next one on the command line. MRS_EINVAL naming it when the command
 * has no such option, and for a value given to a flag or none to an option
 * that takes one. */
mrs_status mb_give(mb_call *c, const char *name, const char *arg, mrs_error *err);

/* The call takes over @p s (mrs_malloc'd; freed by mb_end(), also when
 * this fails): for strings the context points to. 0 or -1 (out of memory). */
int mb_keep(mb_call *c, char *s);

/* Read every option given into the context (the command's init with
 * @p user, each option in order, its finish): the CLI's rules and messages. */
mrs_status mb_apply(mb_call *c, const void *user, mrs_error *err);

/* The struct of the section whose rows are @p rows inside the context, or
 * NULL (e.g. mb_group(c, CLI_PIPELINE) is the mrs_ident_settings). */
void *mb_group(const mb_call *c, const cli_opt *rows);

/* The argument the option @p name was given last, or NULL. */
const char *mb_given(const mb_call *c, const char *name);

/* ---- the commands ------------------------------------------------------------- */

/* Progress and stopping (Ctrl-C in a front end): a non-zero answer stops. */
typedef struct mb_hooks {
    mrs_progress progress;
} mb_hooks;

/* What a result folder gave back. */
typedef struct mb_folder {
    char *summary;       /* summary.json's text (malloc'd), or NULL */
    char warning[1024];  /* figures not drawn, or "" */
} mb_folder;
void mb_folder_free(mb_folder *f);

/* simulate: the parameters and the configuration checked, then the run
 * (*out NULL on error). */
mrs_status mb_simulate(mb_call *c, const mb_hooks *h, mrs_recording **out, mrs_sim_report *rep,
                       mrs_error *err);

/* Read @p path with the call's --fs and --map options (cli_recording_read). */
mrs_status mb_read(mb_call *c, const char *path, mrs_recording **out, mrs_error *err);
/* The call's --map options applied to @p rec (already read). */
mrs_status mb_map(mb_call *c, mrs_recording *rec, mrs_error *err);

/* identify @p rec (as given, or read from @p path when @p rec is NULL; then
 * *read holds it, to be destroyed by the caller). */
mrs_status mb_identify(mb_call *c, const char *path, const mrs_recording *rec,
                       mrs_recording **read, mrs_ident_result **out, mb_folder *folder,
                       mrs_error *err);

/* fit @p rec (or @p path), as `mrsusp fit`: its numerics from the
 * recording's metadata unless given, --target read. */
mrs_status mb_fit(mb_call *c, const char *path, const mrs_recording *rec, const mb_hooks *h,
                  mrs_recording **read, mrs_fit_result **out, mrs_params *start,
                  mb_folder *folder, mrs_error *err);

/* load-study, as `mrsusp load-study`. On error every result is NULL. */
mrs_status mb_load_study(mb_call *c, const mb_hooks *h, mrs_load_study_result **out,
                         mb_folder *folder, mrs_error *err);

#endif
