/* Result folders of the CLI: written into a temporary folder, the figures
 * drawn there after the numbers (in parallel), then moved into place at
 * once (io.h's mrs_output_dir); any failure or interrupt removes it. */
/* realpath: glibc declares it for the XSI extension or by default. */
#if !defined(_DEFAULT_SOURCE)
#define _DEFAULT_SOURCE 1
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/plot.h"
#include "options.h"

/* Non-zero when path @p a resolves to something inside folder @p dir
 * (resolved, @p dl bytes), not the folder itself. */
static int inside(const char *a, const char *dir, size_t dl)
{
    char *r = a[0] ? realpath(a, NULL) : NULL;
    const int in = r && strncmp(r, dir, dl) == 0 && r[dl] == '/';
    free(r); /* realpath's own allocation */
    return in;
}

/* The first argument (an operand, an option's value, or an item of a
 * comma-separated list) naming a file inside @p dir, or NULL; into @p buf. */
static const char *input_inside(const char *dir, int argc, char **argv, char *buf, size_t cap)
{
    char *d = realpath(dir, NULL);
    if (!d)
        return NULL; /* no folder yet: nothing to replace */
    const size_t dl = strlen(d);
    const char *found = NULL;
    for (int i = 1; i < argc && !found; i++) {
        const char *a = argv[i];
        const char *eq = a[0] == '-' && a[1] == '-' ? strchr(a, '=') : NULL;
        if (eq)
            a = eq + 1;
        else if (a[0] == '-')
            continue; /* an option's name */
        if (inside(a, d, dl)) {
            snprintf(buf, cap, "%s", a);
            found = buf;
        }
        for (const char *p = a; !found && strchr(p, ',');) {
            const char *c = strchr(p, ',');
            snprintf(buf, cap, "%.*s", (int)(c - p), p);
            if (inside(buf, d, dl))
                found = buf;
            p = c + 1;
            if (!found && !strchr(p, ',') && inside(p, d, dl)) {
                snprintf(buf, cap, "%s", p);
                found = buf;
            }
        }
    }
    free(d);
    return found;
}

int cli_output_open(const char *cmd, const cli_output *o, mrs_output_dir **od, int argc,
                    char **argv)
{
    mrs_error e;
    mrs_error_clear(&e);
    char in[4096];
    *od = NULL;
    if (o->force && o->dir && input_inside(o->dir, argc, argv, in, sizeof in)) {
        mrs_error_set(&e, MRS_EEXIST,
                      "'%s' lies in the output folder '%s', which --force would replace with "
                      "it: copy it elsewhere first, or give another folder",
                      in, o->dir);
        return cli_fail(cmd, &e);
    }
    *od = mrs_output_dir_create(o->dir, o->force, &e);
    if (*od)
        return 0;
    if (!strstr(e.msg, o->dir)) /* e.g. a parent that cannot be written */
        mrs_error_prefix(&e, "%s: ", o->dir);
    return cli_fail(cmd, &e);
}

mrs_output_options cli_output_writer_options(const cli_output *o, const char *command)
{
    mrs_output_options w = o->oo;
    w.render = 0;
    w.command = command;
    return w;
}

/* @p msg with every occurrence of the temporary folder's name replaced by the
 * folder the results would have had, into @p out. */
static void final_names(const mrs_output_dir *od, const char *msg, char *out, size_t cap)
{
    const char *tmp = mrs_output_dir_path(od), *fin = mrs_output_dir_final(od);
    size_t nt = tmp ? strlen(tmp) : 0, k = 0;
    out[0] = '\0';
    for (const char *m = msg; *m && k + 1 < cap;) {
        if (nt && strncmp(m, tmp, nt) == 0) {
            k += (size_t)snprintf(out + k, cap - k, "%s", fin);
            m += nt;
        } else {
            out[k++] = *m++;
            out[k] = '\0';
        }
        if (k >= cap)
            k = cap - 1;
    }
}

int cli_output_fail(const char *cmd, mrs_output_dir *od, const mrs_error *err)
{
    mrs_error e = *err;
    final_names(od, err->msg, e.msg, sizeof e.msg);
    mrs_output_dir_destroy(od); /* removes the temporary folder */
    return cli_fail(cmd, &e);
}

static int stop_drawing(void *user)
{
    const unsigned *seen = user;
    return cli_interrupt_count() > *seen;
}

/* Draw the figures of the temporary folder. 0 (drawn, or @p warning set to
 * the one line to print once the folder is in place) or MRS_EINTERRUPTED. */
static mrs_status draw(const mrs_output_dir *od, unsigned seen, unsigned timeout_s,
                       char *warning, size_t cap)
{
    mrs_plot_render_options ro;
    mrs_plot_render_options_default(&ro);
    ro.timeout_s = timeout_s;
    ro.cancel = stop_drawing;
    ro.cancel_user = &seen;
    mrs_plot_render_report rep;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st = mrs_plot_render_dir(mrs_output_dir_path(od), &ro, &rep, &e);
    if (st == MRS_EINTERRUPTED || st == MRS_OK)
        return st;
    char why[MRS_ERROR_MSG_SIZE];
    final_names(od, e.msg, why, sizeof why);
    snprintf(warning, cap,
             "%zu of %zu figures not drawn (%s); their data and gnuplot scripts are in %s "
             "(--no-render skips drawing)",
             rep.failed, rep.scripts, why, mrs_output_dir_final(od));
    return MRS_OK;
}

int cli_output_close(const char *cmd, const cli_output *o, mrs_output_dir *od, int argc,
                     char **argv, const mrs_params *p, unsigned interrupts_seen)
{
    return cli_output_close_after(cmd, o, od, argc, argv, p, interrupts_seen, NULL, NULL);
}

int cli_output_close_after(const char *cmd, const cli_output *o, mrs_output_dir *od, int argc,
                           char **argv, const mrs_params *p, unsigned interrupts_seen,
                           cli_after_draw_fn after, void *user)
{
    mrs_error e;
    mrs_error_clear(&e);
    if (p && cli_write_run_info(mrs_output_dir_path(od), argc, argv, p, &e))
        return cli_output_fail(cmd, od, &e);
    char warning[2 * MRS_ERROR_MSG_SIZE] = "";
    mrs_status st = MRS_OK;
    if (o->oo.figures && o->render)
        st = draw(od, interrupts_seen, o->render_timeout, warning, sizeof warning);
    if (st == MRS_OK && after && cli_interrupt_count() <= interrupts_seen &&
        after(user, mrs_output_dir_path(od), &e) != MRS_OK)
        return cli_output_fail(cmd, od, &e);
    if (st == MRS_EINTERRUPTED || cli_interrupt_count() > interrupts_seen) {
        mrs_error_set(&e, MRS_EINTERRUPTED, "interrupted; nothing written to %s",
                      mrs_output_dir_final(od));
        return cli_output_fail(cmd, od, &e);
    }
    if (mrs_output_dir_commit(od, &e))
        return cli_output_fail(cmd, od, &e);
    mrs_output_dir_destroy(od);
    if (warning[0])
        cli_warn(cmd, "%s", warning);
    return CLI_EXIT_OK;
}
