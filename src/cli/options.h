/* Declarative command-line options (private to the CLI).
 *
 * A command describes its options as tables of rows (cli_opt): long name,
 * short name, kind, target field, placeholder, one help line, and a range
 * only where the CLI itself must check one (a value that would collide with
 * a library sentinel such as "0 = default", or that the C type cannot hold).
 * Every other range is the library's: after parsing, the command runs the
 * library's validate function, and cli_settings_error() turns a refusal into
 * a usage error naming the option(s) at fault. From the same tables the
 * engine makes the getopt_long array, parses (options in command-line order,
 * matched exactly: no prefix abbreviations), and prints --help.
 *
 * Rows target fields of one struct (a group: a table of rows over, say,
 * mrs_sim_config). A command's sections place groups inside its own context
 * struct (base offset) and pick rows by name, so a group such as the
 * simulator's options is defined once (groups.c) and shared. */
#ifndef MRSUSP_CLI_OPTIONS_H
#define MRSUSP_CLI_OPTIONS_H

#include <stddef.h>
#include <stdio.h>

#include "cli.h"
#include "mrsusp/io.h"
#include "mrsusp/status.h"

/* Kinds of option values and what they store at the target field. */
typedef enum cli_kind {
    CLI_END = 0, /* ends a table */
    CLI_FLAG,    /* no value: int = ival */
    CLI_DOUBLE,  /* double: a finite number, or one of words (stores its value) */
    CLI_INT,     /* whole number into int */
    CLI_UINT,    /* ... unsigned */
    CLI_ULONG,   /* ... unsigned long */
    CLI_SIZE,    /* ... size_t */
    CLI_LONG,    /* ... long */
    CLI_STRING,  /* const char *: the text itself */
    CLI_CHOICE,  /* int (an enum): the value of one of words */
    CLI_PAIR,    /* "LO,HI": doubles at offset and offset2 */
    CLI_LIST,    /* comma-separated numbers: double[max] at offset, size_t count at offset2 */
    CLI_NAMES,   /* comma-separated names: const char *[max] at offset, size_t count at
                    offset2; empty names are skipped */
    CLI_REPEAT,  /* repeatable text: appended to const char *[max], size_t count at offset2 */
    CLI_MODEL,   /* --params (ival 1) / --set (ival 0): appended to a cli_model_opts */
    CLI_CALL     /* call() stores it (wraps a library parser) */
} cli_kind;

/* Range checks of the CLI (cli_opt.check): inclusive ends lo and/or hi. */
enum { CLI_MIN = 1u << 0, CLI_MAX = 1u << 1 };

/* A word a value may be (DOUBLE: "auto" = -1) or must be (CHOICE). */
typedef struct cli_word {
    const char *word;
    double value;
} cli_word;

typedef struct cli_opt cli_opt;

/* CLI_CALL: parse @p arg into the group struct at @p base; on failure an
 * error whose message names the option ("--protocol: ..."), MRS_EINVAL. */
typedef mrs_status (*cli_call_fn)(const cli_opt *o, const char *arg, void *base, mrs_error *err);

struct cli_opt {
    cli_kind kind;
    const char *name;      /* long name without "--"; NULL for a short-only option */
    char short_name;       /* 0: none */
    size_t offset;         /* target field inside the group's struct */
    size_t offset2;        /* PAIR: second field; LIST, NAMES, REPEAT: the count */
    const char *arg;       /* placeholder in help and messages ("HZ", "S|auto") */
    const char *help;      /* one line: meaning, unit, default (wrapped in --help) */
    unsigned check;        /* CLI_MIN, CLI_MAX */
    double lo, hi;         /* the range of check */
    const cli_word *words; /* ends with word NULL */
    size_t max;            /* LIST, NAMES, REPEAT: capacity */
    int ival;              /* FLAG: the value stored; MODEL: 1 = a file; CALL: the
                              parser's own (which of its options) */
    int required;          /* the command needs it ("missing -o DIR") */
    cli_call_fn call;      /* CLI_CALL */
};

/* Rows of a command: a group at @p base inside the command's context. */
typedef struct cli_section {
    const char *title; /* "Protocol:"; NULL continues the previous section */
    const cli_opt *rows;
    size_t base;       /* offset of the group's struct in the context */
    const char *only;  /* NULL: every row; else the rows to take, in this order, by long
                          name ("o" for -o), separated by spaces */
    const char *note;  /* text after the rows (wrapped), or NULL */
} cli_section;

typedef struct cli_parsed cli_parsed;

typedef struct cli_command {
    const char *name;      /* "identify" */
    const char *usage;     /* after "usage: mrsusp ", may hold "\n" + more lines */
    const char *about;     /* paragraphs, lines under 80 columns */
    const cli_section *sections; /* ends with rows NULL */
    size_t ctx_size;
    /* Defaults into the context; @p user as given to cli_rebuild (NULL when parsing). */
    void (*init)(void *ctx, const void *user);
    /* After every option: derived settings and checks that need them all
     * (may be NULL). @p skip: the option left out (cli_was_given). Errors name
     * the option, MRS_EINVAL / MRS_ENOTFOUND are usage errors. */
    mrs_status (*finish)(void *ctx, const cli_parsed *p, size_t skip, mrs_error *err);
    size_t min_operands, max_operands;
    const char *missing_operand; /* "missing the recording file" */
} cli_command;

/* One option of the command line, in order. */
typedef struct cli_given {
    const cli_opt *opt;
    size_t base;
    const char *arg; /* NULL for a flag */
    char *split;     /* NAMES: a copy of arg with every ',' a NUL */
} cli_given;

struct cli_parsed {
    const cli_command *cmd;
    cli_given *given;
    size_t n_given;
    char **operands;
    size_t n_operands;
};

/* No option left out (cli_rebuild, cli_given). */
#define CLI_NONE ((size_t)-1)
/* cli_parse() printed the help. */
#define CLI_SHOWN_HELP (-1)

/* Parse @p argv (argv[0] the command's name) into @p ctx (calloc'd,
 * @p c->ctx_size bytes): init, each option in order, finish, then the
 * operand counts and the required options. Returns 0; CLI_SHOWN_HELP after
 * printing --help; or CLI_EXIT_USAGE after the one-line usage error. @p p is
 * to be freed with cli_parsed_free() in every case. */
int cli_parse(const cli_command *c, int argc, char **argv, void *ctx, cli_parsed *p);
void cli_parsed_free(cli_parsed *p);

/* @p ctx again from scratch: init(ctx, @p user), every given option except
 * the one at index @p skip (CLI_NONE: all), finish. For commands whose
 * defaults depend on an input (fit: the recording's numerics). */
mrs_status cli_rebuild(const cli_parsed *p, void *ctx, const void *user, size_t skip,
                       mrs_error *err);

/* Whether option @p name (long name) was given, not counting index @p skip. */
int cli_was_given(const cli_parsed *p, size_t skip, const char *name);

/* The library's check of a context: MRS_OK or its status with @p err. */
typedef mrs_status (*cli_check_fn)(void *ctx, void *user, mrs_error *err);

/* @p err is what @p check said about the parsed context. For MRS_EINVAL and
 * MRS_ERANGE it finds the options at fault — those without which the check
 * passes (each tried on its own, with @p init_user's defaults) — and prints
 * "--opt VALUE: <message>" as a usage error (exit 2). Otherwise, or when no
 * single option is at fault, the message as it is: a usage error for
 * MRS_EINVAL, cli_fail() for the rest. Returns the exit code. */
int cli_settings_error(const cli_parsed *p, const void *init_user, cli_check_fn check,
                       void *check_user, const mrs_error *err);

/* The whole --help of @p c. */
void cli_help(const cli_command *c, FILE *f);

/* Every option of @p c in help order (a section's rows, then the next
 * section's), and -h/--help last: its row and the base of its group.
 * *out is malloc'd (free it). MRS_EINVAL naming the table entry when a
 * section picks a row its group does not have, or a name is used twice. */
typedef struct cli_entry {
    const cli_opt *opt;
    size_t base;
    const cli_section *section;
} cli_entry;
mrs_status cli_entries(const cli_command *c, cli_entry **out, size_t *n, mrs_error *err);

/* "--name" or "-o" into @p buf. */
const char *cli_opt_label(const cli_opt *o, char *buf, size_t cap);

/* For CLI_CALL parsers: a strict number (a whole number) with the row's own
 * range, errors naming the option. */
mrs_status cli_opt_number(const cli_opt *o, const char *arg, double *out, mrs_error *err);
mrs_status cli_opt_whole(const cli_opt *o, const char *arg, long *out, mrs_error *err);

/* "--opt: <@p e's message>" as MRS_EINVAL: a library parser's refusal. */
mrs_status cli_refused(const cli_opt *o, const mrs_error *e, mrs_error *err);

/* @p msg without a leading "field_name: " (the option names the field). */
const char *cli_strip_key(const char *msg);

/* The commands' tables (each in its cmd_*.c; the tests check them all). */
extern const cli_command CLI_SIMULATE, CLI_IDENTIFY, CLI_FIT, CLI_LOAD_STUDY, CLI_PARAMS,
    CLI_DAMPER_LOOPS, CLI_DAMPER_MODULATION, CLI_DAMPER_BENCHMARK, CLI_DAMPER_FIT, CLI_REPRODUCE,
    CLI_SPATH, CLI_CONTROL, CLI_SWEEP;
/* The path-model rows of spath (over mrs_spath_options), shared by control. */
extern const cli_opt CLI_SPATH_ROWS[];

/* A command's work after its options are parsed into @p ctx (argv: the whole
 * command line, for the files that record it). Returns the exit code. */
typedef int (*cli_runner)(void *ctx, const cli_parsed *P, int argc, char **argv);
int cli_damper_fit_run(void *ctx, const cli_parsed *P, int argc, char **argv);
int cli_damper_modulation_run(void *ctx, const cli_parsed *P, int argc, char **argv);
int cli_damper_benchmark_run(void *ctx, const cli_parsed *P, int argc, char **argv);

/* ---- shared groups (groups.c) ------------------------------------------- */

/* The simulator (mrs_sim_config): the exciter protocol; the control currents
 * and the seed; integration and settling; sensors and the sample rate. */
extern const cli_opt CLI_SIM_PROTOCOL[];
extern const cli_opt CLI_SIM_CURRENTS[];
extern const cli_opt CLI_SIM_INTEGRATION[];
extern const cli_opt CLI_SIM_SENSORS[];

/* The identification pipeline (mrs_ident_settings): channels, processing,
 * and the analysis window. */
extern const cli_opt CLI_PIPELINE[];
extern const cli_opt CLI_WINDOW[];

/* --window-start counts in the recording's own time (its t column may start
 * anywhere): the settings' start from the record's first sample. A start
 * before the record is a usage error (the exit code; 0 otherwise). */
struct mrs_ident_settings;
int cli_window_in_file_time(const char *cmd, struct mrs_ident_settings *s,
                            const mrs_recording *rec);

/* Reading a recording (cli_recording): --fs, --map, --map-file, --units,
 * --keep-units, --delimiter, --decimal, --nan, --split-matrix. */
typedef struct cli_recording {
    mrs_io_options io;
    const char *maps[64];
    size_t n_maps;
    const char *map_file;
    /* Channel names the command uses beyond SPEC §11's (--inputs,
     * --outputs), which --map may target; set before cli_recording_read. */
    const char *known[32];
    size_t n_known;
    /* 1: --map targets must be known channels (commands that read channels
     * by name; a plain reader such as the bindings' read_recording may map
     * onto any name). */
    int strict_map;
    /* The file's names of the channels the command reads (io.channels). */
    char channels[1024];
} cli_recording;
extern const cli_opt CLI_RECORDING[];
void cli_recording_default(cli_recording *r);
/* Read @p path and apply the --map options (a map target t=NAME also names
 * the time column for the reader). With r->strict_map, a target that is
 * neither a channel of SPEC §11 nor in r->known is MRS_EINVAL naming it. */
mrs_status cli_recording_read(const cli_recording *r, const char *path, mrs_recording **out,
                              mrs_error *err);
/* The channel map of the --map and --map-file options (*out NULL when none
 * was given; destroy it with mrs_channel_map_destroy). */
mrs_status cli_recording_map(const cli_recording *r, mrs_channel_map **out, mrs_error *err);
/* One warning line each for unit conversions and missing samples the
 * reader handled (recorded in the recording's metadata). */
void cli_recording_notes(const char *cmd, const mrs_recording *rec);
/* The channels @p s names (inputs, outputs) join r->known; strict_map on. */
struct mrs_ident_settings;
void cli_recording_know_ident(cli_recording *r, const struct mrs_ident_settings *s);
/* Read only the channels @p s uses (MAT files: the others are skipped),
 * named as in the file through the --map items; nothing with --map-file. */
void cli_recording_need_ident(cli_recording *r, const struct mrs_ident_settings *s);
/* @p name is "t", a channel of SPEC §11 or one of @p extra. */
int cli_channel_known(const char *name, const char *const *extra, size_t n_extra);

/* The model (cli_model_opts): --params FILE, --set KEY=VALUE, in order. */
extern const cli_opt CLI_MODEL_ROWS[];

/* A result folder (cli_output): -o DIR, --no-figures, --no-render, --force. */
typedef struct cli_output {
    const char *dir;
    mrs_output_options oo; /* oo.figures from --no-figures */
    int render;            /* 0: --no-render */
    int force;             /* --force */
    unsigned render_timeout; /* --render-timeout [s] per figure, 0: none */
} cli_output;
extern const cli_opt CLI_OUTPUT[];
/* The note of the output section: how figures are drawn and what a gnuplot
 * failure does. */
extern const char CLI_OUTPUT_NOTE[];
void cli_output_default(cli_output *o);

/* ---- result folders (output.c) ------------------------------------------ */

/* Refuse or prepare @p o->dir: a temporary folder beside it (see
 * mrs_output_dir). 0, or the exit code after the one-line message. */
/* ... and before that, with --force, refuses a file the command line
 * (argc, argv) names inside the folder the commit would replace: it would be
 * deleted with the old results. */
int cli_output_open(const char *cmd, const cli_output *o, mrs_output_dir **od, int argc,
                    char **argv);
/* The writers' options: figures as asked, never drawn by the writers (the
 * CLI draws them all at the end, in parallel). */
mrs_output_options cli_output_writer_options(const cli_output *o, const char *command);
/* A failure while computing or writing: the message (with the temporary
 * folder's name replaced by the final one), the folder removed, the exit
 * code. */
int cli_output_fail(const char *cmd, mrs_output_dir *od, const mrs_error *err);
/* The end of a folder command: DIR/params.cfg and DIR/command.txt (when
 * @p p), the figures (unless --no-figures or --no-render; a gnuplot that is
 * missing or fails is one warning, the run still succeeds), then the folder
 * moved into place. An interrupt (SIGINT/SIGTERM) received after the first
 * @p interrupts_seen ones removes everything and returns 130. Returns the
 * exit code; messages printed; @p od is destroyed. */
int cli_output_close(const char *cmd, const cli_output *o, mrs_output_dir *od, int argc,
                     char **argv, const mrs_params *p, unsigned interrupts_seen);
/* The same, calling @p after (with the folder being written) once the figures
 * are drawn and before the folder moves into place: for files that refer to
 * the drawn images (reproduce's report). A failure of @p after fails the
 * command. */
typedef mrs_status (*cli_after_draw_fn)(void *user, const char *dir, mrs_error *err);
int cli_output_close_after(const char *cmd, const cli_output *o, mrs_output_dir *od, int argc,
                           char **argv, const mrs_params *p, unsigned interrupts_seen,
                           cli_after_draw_fn after, void *user);

#endif
