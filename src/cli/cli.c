/* Shared CLI helpers: one-line errors, strict option parsing, model options,
 * progress and interruption. */
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

static int isalnum_ascii(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

/* Signals received so far (SIGINT, SIGTERM, SIGHUP); the handler only counts. */
static volatile sig_atomic_t g_interrupted = 0;

static void on_signal(int sig)
{
    (void)sig;
    if (g_interrupted < 1000)
        g_interrupted = g_interrupted + 1;
}

void cli_install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    /* SIGHUP too (the terminal closed): killed by it, a run left its
     * temporary files behind. Ignored when mrsusp started (nohup), it stays
     * ignored. */
    struct sigaction old;
    if (sigaction(SIGHUP, NULL, &old) != 0 || old.sa_handler != SIG_IGN)
        sigaction(SIGHUP, &sa, NULL);
}

int cli_interrupted(void) { return g_interrupted != 0; }

unsigned cli_interrupt_count(void) { return (unsigned)g_interrupted; }

int cli_fail(const char *cmd, const mrs_error *err)
{
    cli_progress_done();
    const char *msg = (err && err->msg[0]) ? err->msg : mrs_strerror(err ? err->code : MRS_EINVAL);
    /* One line: fold any newline the message might carry. */
    fprintf(stderr, "mrsusp %s: ", cmd);
    for (const char *s = msg; *s; s++)
        fputc(*s == '\n' ? ' ' : *s, stderr);
    fputc('\n', stderr);
    if (err && err->code == MRS_EINTERRUPTED)
        return CLI_EXIT_INTERRUPTED;
    return (err && err->code == MRS_EINVAL) ? CLI_EXIT_USAGE : CLI_EXIT_FAIL;
}

int cli_usage_error(const char *cmd, const char *fmt, ...)
{
    cli_progress_done();
    fprintf(stderr, "mrsusp %s: ", cmd);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (see 'mrsusp %s --help')\n", cmd);
    return CLI_EXIT_USAGE;
}

void cli_warn(const char *cmd, const char *fmt, ...)
{
    cli_progress_done();
    fprintf(stderr, "mrsusp %s: warning: ", cmd);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

int cli_option_error(const char *cmd, int c, char **argv)
{
    if (c == ':')
        return cli_usage_error(cmd, "option '%s' needs a value", argv[optind - 1]);
    return cli_usage_error(cmd, "unknown option '%s'", argv[optind - 1]);
}

mrs_status cli_model_params(const cli_model_opts *o, mrs_params *p, mrs_error *err)
{
    mrs_params_default(p);
    for (size_t k = 0; k < o->n; k++) {
        mrs_status st = o->is_file[k] ? mrs_params_load(p, o->items[k], err)
                                      : mrs_params_assign(p, o->items[k], err);
        if (st) {
            if (!o->is_file[k]) {
                /* A --set that cannot be applied is a usage error. */
                mrs_error_prefix(err, "--set %s: ", o->items[k]);
                if (err)
                    err->code = MRS_EINVAL;
                return MRS_EINVAL;
            }
            return st;
        }
    }
    mrs_status st = mrs_params_validate(p, err);
    if (st == MRS_OK)
        return MRS_OK;
    /* An out-of-range value from --set is a bad option value like one that
     * is no number (exit 2, naming the --set): find the first --set after
     * which the set no longer validates; a file's value stays a failure. */
    mrs_params q;
    mrs_params_default(&q);
    int valid = mrs_params_validate(&q, NULL) == MRS_OK;
    for (size_t k = 0; k < o->n; k++) {
        mrs_status sk = o->is_file[k] ? mrs_params_load(&q, o->items[k], NULL)
                                      : mrs_params_assign(&q, o->items[k], NULL);
        if (sk)
            break;
        const int now_valid = mrs_params_validate(&q, NULL) == MRS_OK;
        if (valid && !now_valid && !o->is_file[k]) {
            mrs_error_prefix(err, "--set %s: ", o->items[k]);
            if (err)
                err->code = MRS_EINVAL;
            return MRS_EINVAL;
        }
        valid = now_valid;
    }
    return st;
}

/* ---- progress ------------------------------------------------------------- */

static int g_progress_shown = 0;
static int g_last_permille = -1;

int cli_progress(const mrs_progress_info *info, void *label)
{
    if (isatty(STDERR_FILENO)) {
        int pm = (int)(info->fraction * 1000.0);
        if (pm != g_last_permille) {
            g_last_permille = pm;
            char extra[96] = "";
            if (info->total)
                snprintf(extra, sizeof extra, ", %zu/%zu", info->done, info->total);
            size_t k = strlen(extra);
            if (!isnan(info->value))
                snprintf(extra + k, sizeof extra - k, ", best %.4g", info->value);
            k = strlen(extra);
            if (!isnan(info->reference))
                snprintf(extra + k, sizeof extra - k, " (start %.4g)", info->reference);
            const char *what = info->stage && info->stage[0] ? info->stage
                               : label                      ? (const char *)label
                                                            : "progress";
            fprintf(stderr, "\r\033[K%s %5.1f %%%s", what, info->fraction * 100.0, extra);
            fflush(stderr);
            g_progress_shown = 1;
        }
    }
    return cli_interrupted();
}

void cli_progress_done(void)
{
    if (g_progress_shown) {
        fprintf(stderr, "\r\033[K");
        fflush(stderr);
        g_progress_shown = 0;
        g_last_permille = -1;
    }
}

/* ---- files -------------------------------------------------------------- */


char *cli_command_line(int argc, char **argv)
{
    size_t cap = 32;
    for (int i = 0; i < argc; i++)
        cap += 4 * strlen(argv[i]) + 3;
    char *s = mrs_malloc(cap);
    if (!s)
        return NULL;
    memcpy(s, "mrsusp ", 7);
    size_t n = 7;
    for (int i = 0; i < argc; i++) {
        if (i)
            s[n++] = ' ';
        const char *a = argv[i];
        int plain = a[0] != '\0';
        for (const char *c = a; *c; c++)
            if (!(isalnum_ascii(*c) || strchr("-_./=,:+@%", *c)))
                plain = 0;
        if (plain) {
            size_t l = strlen(a);
            memcpy(s + n, a, l);
            n += l;
        } else {
            s[n++] = '\'';
            for (const char *c = a; *c; c++) {
                if (*c == '\'') {
                    memcpy(s + n, "'\\''", 4);
                    n += 4;
                } else {
                    s[n++] = *c;
                }
            }
            s[n++] = '\'';
        }
    }
    s[n] = '\0';
    return s;
}

mrs_status cli_write_params_file(const char *path, const mrs_params *p, int argc, char **argv,
                                 mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    char *cl = cli_command_line(argc, argv);
    char header[8192];
    snprintf(header, sizeof header, "written by mrsusp %s\ncommand: %s", mrs_version(),
             cl ? cl : "?");
    mrs_free(cl);
    mrs_status st = mrs_params_write(p, mrs_atomic_file_stream(af), header, err);
    if (st == MRS_OK)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

mrs_status cli_write_run_info(const char *dir, int argc, char **argv, const mrs_params *p,
                              mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096];
    snprintf(path, sizeof path, "%s/params.cfg", dir);
    mrs_status st = cli_write_params_file(path, p, argc, argv, err);
    if (st)
        return st;
    snprintf(path, sizeof path, "%s/command.txt", dir);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    char *cl = cli_command_line(argc, argv);
    fprintf(mrs_atomic_file_stream(af), "%s\n# mrsusp version %s\n", cl ? cl : "?",
            mrs_version());
    mrs_free(cl);
    st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}
