/* The bindings' common core (bind.h): keyword arguments read by the CLI's
 * option engine, and the commands' steps returning their results. */
#include "bind.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"

/* ---- the call ------------------------------------------------------------------ */

mrs_status mb_start(mb_call *c, const cli_command *cmd, mrs_error *err)
{
    memset(c, 0, sizeof *c);
    c->cmd = cmd;
    c->parsed.cmd = cmd;
    mrs_status st = cli_entries(cmd, &c->entries, &c->n_entries, err);
    if (!st && !(c->ctx = mrs_calloc(1, cmd->ctx_size)))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (st)
        mb_end(c);
    return st;
}

void mb_end(mb_call *c)
{
    if (!c)
        return;
    for (size_t i = 0; i < c->parsed.n_given; i++)
        mrs_free(c->parsed.given[i].split);
    mrs_free(c->parsed.given);
    for (size_t i = 0; i < c->n_owned; i++)
        mrs_free(c->owned[i]);
    mrs_free(c->owned);
    free(c->entries); /* cli_entries allocates with malloc */
    mrs_free(c->ctx);
    memset(c, 0, sizeof *c);
}

/* A copy of @p s that the call owns. */
static char *own(mb_call *c, const char *s, mrs_error *err)
{
    char *d = mrs_strdup(s);
    if (!d || mb_keep(c, d))
        return mrs_error_set(err, MRS_ENOMEM, "out of memory"), NULL;
    return d;
}

int mb_keep(mb_call *c, char *s)
{
    if (c->n_owned == c->cap_owned) {
        size_t nc = c->cap_owned ? 2 * c->cap_owned : 16;
        char **v = mrs_realloc(c->owned, nc * sizeof *v);
        if (!v) {
            mrs_free(s);
            return -1;
        }
        c->owned = v;
        c->cap_owned = nc;
    }
    c->owned[c->n_owned++] = s;
    return 0;
}

mb_form mb_form_of(const cli_opt *o)
{
    switch (o->kind) {
    case CLI_FLAG: return MB_FLAG;
    case CLI_PAIR:
    case CLI_LIST:
    case CLI_NAMES: return MB_JOINED;
    case CLI_REPEAT:
    case CLI_MODEL: return MB_REPEATED;
    /* A CALL row's parser may append (--exclude): its help, which --help
     * shows, is the table's only word on it. */
    case CLI_CALL: return o->help && strstr(o->help, "repeatable") ? MB_REPEATED : MB_VALUE;
    default: return MB_VALUE;
    }
}

/* "f_hold" and "f-hold" are --f-hold; "o" and "out" are -o. */
static int same_name(const cli_opt *o, const char *name)
{
    if (!o->name)
        return o->short_name && ((name[0] == o->short_name && !name[1]) ||
                                 (o->short_name == 'o' && strcmp(name, "out") == 0));
    size_t i = 0;
    for (; o->name[i] && name[i]; i++)
        if (o->name[i] != name[i] && !(o->name[i] == '-' && name[i] == '_'))
            return 0;
    return !o->name[i] && !name[i];
}

const cli_opt *mb_find(const mb_call *c, const char *name)
{
    for (size_t i = 0; i < c->n_entries; i++)
        if (same_name(c->entries[i].opt, name))
            return c->entries[i].opt;
    return NULL;
}

void mb_names(const mb_call *c, const char *o_name, const char *msg, char *out, size_t cap)
{
    if (!cap)
        return;
    const size_t no = strlen(o_name);
    size_t k = 0;
    for (const char *m = msg; *m && k + 1 < cap;) {
        const int start = m == msg || m[-1] == ' ' || m[-1] == ',' || m[-1] == '(';
        if (c && start && m[0] == '-' && m[1] == '-') {
            size_t n = 2;
            while ((m[n] >= 'a' && m[n] <= 'z') || (m[n] >= '0' && m[n] <= '9') || m[n] == '-')
                n++;
            char name[64];
            if (n > 2 && n - 2 < sizeof name) {
                memcpy(name, m + 2, n - 2);
                name[n - 2] = '\0';
                const cli_opt *o = mb_find(c, name);
                if (o && strcmp(name, "help") != 0) {
                    for (size_t i = 0; i < n - 2 && k + 1 < cap; i++)
                        out[k++] = name[i] == '-' ? '_' : name[i];
                    m += n;
                    continue;
                }
            }
        }
        if (c && start && m[0] == '-' && m[1] == 'o' && (m[2] == ' ' || m[2] == ':' || !m[2]) &&
            mb_find(c, "o") && k + no < cap) {
            memcpy(out + k, o_name, no);
            k += no;
            m += 2;
            continue;
        }
        out[k++] = *m++;
    }
    out[k] = '\0';
}

void mb_error_names(const mb_call *c, const char *o_name, mrs_error *err)
{
    if (!err || !c || !err->msg[0])
        return;
    char msg[sizeof err->msg];
    mb_names(c, o_name, err->msg, msg, sizeof msg);
    memcpy(err->msg, msg, sizeof msg);
}

mrs_status mb_recording_fs(const mb_call *c, double rec_fs, double *fs, mrs_error *err)
{
    const cli_recording *r = c ? mb_group(c, CLI_RECORDING) : NULL;
    const double given = r ? r->io.fs : 0.0;
    const int has = rec_fs > 0.0 || rec_fs < 0.0; /* 0 and NaN: none */
    if (!has && !(given > 0.0))
        return mrs_error_set(err, MRS_EINVAL,
                             r ? "recording: no sample rate: it has no fs, and the option fs "
                                 "[Hz] is not given"
                               : "recording: no sample rate: it has no fs");
    if (has && given > 0.0 && fabs(rec_fs - given) > 1e-9 * fmax(fabs(rec_fs), given))
        return mrs_error_set(err, MRS_EINVAL,
                             "fs: %.17g Hz, but the recording's fs is %.17g Hz (the option is "
                             "for a recording that states none)",
                             given, rec_fs);
    *fs = has ? rec_fs : given;
    return MRS_OK;
}

mrs_status mb_give(mb_call *c, const char *name, const char *arg, mrs_error *err)
{
    const cli_entry *e = NULL;
    for (size_t i = 0; i < c->n_entries && !e; i++)
        if (same_name(c->entries[i].opt, name))
            e = &c->entries[i];
    if (!e || (e->opt->name && strcmp(e->opt->name, "help") == 0))
        return mrs_error_set(err, MRS_EINVAL, "%s: %s has no such option (see 'mrsusp %s --help')",
                             name, c->cmd->name, c->cmd->name);
    char label[64];
    cli_opt_label(e->opt, label, sizeof label);
    if ((e->opt->kind == CLI_FLAG) != (arg == NULL))
        return mrs_error_set(err, MRS_EINVAL, "%s: %s", label,
                             arg ? "takes no value (true or false)" : "needs a value");
    const char *a = arg ? own(c, arg, err) : NULL;
    if (arg && !a)
        return MRS_ENOMEM;
    if (c->parsed.n_given == c->cap) {
        size_t nc = c->cap ? 2 * c->cap : 16;
        cli_given *g = mrs_realloc(c->parsed.given, nc * sizeof *g);
        if (!g)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        c->parsed.given = g;
        c->cap = nc;
    }
    cli_given *g = &c->parsed.given[c->parsed.n_given];
    *g = (cli_given){e->opt, e->base, a, NULL};
    if (e->opt->kind == CLI_NAMES) { /* the engine reads the names NUL-separated */
        if (!(g->split = mrs_strdup(a)))
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (char *s = g->split; *s; s++)
            if (*s == ',')
                *s = '\0';
    }
    c->parsed.n_given++;
    return MRS_OK;
}

mrs_status mb_apply(mb_call *c, const void *user, mrs_error *err)
{
    return cli_rebuild(&c->parsed, c->ctx, user, CLI_NONE, err);
}

void *mb_group(const mb_call *c, const cli_opt *rows)
{
    for (const cli_section *s = c->cmd->sections; s->rows; s++)
        if (s->rows == rows)
            return (char *)c->ctx + s->base;
    return NULL;
}

const char *mb_given(const mb_call *c, const char *name)
{
    const char *a = NULL;
    for (size_t i = 0; i < c->parsed.n_given; i++)
        if (same_name(c->parsed.given[i].opt, name))
            a = c->parsed.given[i].arg;
    return a;
}

/* The call as the command line that repeats it (command.txt, params.cfg):
 * argv[0] the command, then the operand, then the options in order. Every
 * string is the call's own (own()), the array the caller's to free. */
static char **call_argv(mb_call *c, const char *operand, int *argc, mrs_error *err)
{
    char **v = mrs_calloc(2 + 2 * c->parsed.n_given, sizeof *v);
    if (!v)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory"), NULL;
    int n = 0;
    v[n++] = (char *)c->cmd->name;
    if (operand)
        v[n++] = (char *)operand;
    for (size_t i = 0; i < c->parsed.n_given; i++) {
        char label[64];
        cli_opt_label(c->parsed.given[i].opt, label, sizeof label);
        if (!(v[n++] = own(c, label, err))) {
            mrs_free(v);
            return NULL;
        }
        if (c->parsed.given[i].arg)
            v[n++] = (char *)c->parsed.given[i].arg;
    }
    *argc = n;
    return v;
}

/* ---- parameters, recordings ------------------------------------------------------- */

static mrs_status call_params(const mb_call *c, mrs_params *p, mrs_error *err)
{
    const cli_model_opts *mo = mb_group(c, CLI_MODEL_ROWS);
    if (!mo) {
        mrs_params_default(p);
        return MRS_OK;
    }
    return cli_model_params(mo, p, err);
}

mrs_status mb_read(mb_call *c, const char *path, mrs_recording **out, mrs_error *err)
{
    const cli_recording *r = mb_group(c, CLI_RECORDING);
    if (!r) {
        mrs_io_options io;
        mrs_io_options_default(&io);
        return mrs_recording_read(path, &io, out, err);
    }
    return cli_recording_read(r, path, out, err);
}

mrs_status mb_map(mb_call *c, mrs_recording *rec, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const cli_recording *r = mb_group(c, CLI_RECORDING);
    mrs_channel_map *map = NULL;
    mrs_status st = r ? cli_recording_map(r, &map, err) : MRS_OK; /* the CLI's --map/--map-file */
    if (!st && map)
        st = mrs_channel_map_apply(map, rec, err);
    mrs_channel_map_destroy(map);
    return st;
}

/* ---- result folders ---------------------------------------------------------------- */

void mb_folder_free(mb_folder *f)
{
    if (f) {
        mrs_free(f->summary);
        f->summary = NULL;
        f->warning[0] = '\0';
    }
}

static mrs_status read_text(const char *path, char **out, mrs_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return mrs_error_set(err, MRS_EIO, "%s: cannot be read back", path);
    size_t cap = 1 << 16, n = 0;
    char *s = mrs_malloc(cap);
    mrs_status st = s ? MRS_OK : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    while (!st) {
        n += fread(s + n, 1, cap - n - 1, f);
        if (n < cap - 1)
            break;
        char *t = mrs_realloc(s, 2 * cap);
        if (!t)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        else
            s = t, cap *= 2;
    }
    fclose(f);
    if (st) {
        mrs_free(s);
        return st;
    }
    s[n] = '\0';
    *out = s;
    return MRS_OK;
}

/* Writes a result's files into @p dir (@p rec: the recording, may be NULL). */
typedef mrs_status (*mb_writer)(const void *result, const void *settings,
                                const mrs_recording *rec, const char *dir,
                                const mrs_output_options *oo, mrs_error *err);

/* The result folder of a call: -o DIR as the CLI makes it (a temporary
 * folder beside DIR; the results, params.cfg and command.txt; the figures
 * drawn; moved into place), or without -o a temporary folder for
 * summary.json alone, removed. */
static mrs_status results(mb_call *c, const char *operand, const mrs_params *p, mb_writer write,
                          const void *result, const void *settings, const mrs_recording *rec,
                          mb_folder *f, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const cli_output *o = mb_group(c, CLI_OUTPUT);
    const int keep = o && o->dir;
    /* Without -o: a folder of our own in $TMPDIR, holding the (never
     * committed) result folder, so no other file can be in the way. */
    char tmpd[4096] = "", tmpl[4200];
    if (!keep) {
        const char *t = getenv("TMPDIR");
        snprintf(tmpd, sizeof tmpd, "%s/mrsusp-XXXXXX", t && *t ? t : "/tmp");
        if (!mkdtemp(tmpd))
            return mrs_error_set(err, MRS_EIO, "%s: cannot make a temporary folder", tmpd);
        snprintf(tmpl, sizeof tmpl, "%s/results", tmpd);
    }
    mrs_output_dir *od = mrs_output_dir_create(keep ? o->dir : tmpl, keep ? o->force : 0, err);
    if (!od) {
        if (tmpd[0])
            rmdir(tmpd);
        return err->code;
    }
    int argc = 0;
    char **argv = call_argv(c, operand, &argc, err);
    char *cl = argv ? cli_command_line(argc, argv) : NULL;
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    if (keep)
        oo = o->oo;
    oo.figures = keep && o->oo.figures;
    oo.render = 0; /* drawn below, all at once */
    oo.command = cl;
    const char *dir = mrs_output_dir_path(od);
    mrs_status st = (argv && cl) ? write(result, settings, rec, dir, &oo, err)
                                 : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    char path[4096];
    if (!st)
        st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
    if (!st)
        st = read_text(path, &f->summary, err);
    if (!st && keep)
        st = cli_write_run_info(dir, argc, argv, p, err);
    if (!st && keep && oo.figures && o->render) {
        mrs_plot_render_options ro;
        mrs_plot_render_options_default(&ro);
        ro.timeout_s = o->render_timeout; /* render_timeout, as the CLI's */
        mrs_plot_render_report rep;
        mrs_error e;
        mrs_error_clear(&e);
        if (mrs_plot_render_dir(dir, &ro, &rep, &e))
            snprintf(f->warning, sizeof f->warning,
                     "%zu of %zu figures not drawn (%s); their data and gnuplot scripts are "
                     "kept",
                     rep.failed, rep.scripts, e.msg);
    }
    if (!st && keep)
        st = mrs_output_dir_commit(od, err);
    mrs_output_dir_destroy(od); /* removes the temporary folder when not committed */
    if (tmpd[0])
        rmdir(tmpd);
    mrs_free(cl);
    mrs_free(argv);
    return st;
}

/* ---- the commands ---------------------------------------------------------------------- */

mrs_status mb_simulate(mb_call *c, const mb_hooks *h, mrs_recording **out, mrs_sim_report *rep,
                       mrs_error *err)
{
    *out = NULL;
    mrs_params p;
    const mrs_sim_config *cfg = mb_group(c, CLI_SIM_PROTOCOL);
    if (!cfg)
        return mrs_error_set(err, MRS_EINVAL, "simulate: no simulator options");
    mrs_status st = call_params(c, &p, err);
    if (!st)
        st = mrs_sim_config_validate(cfg, &p, err);
    if (!st)
        st = mrs_sim_run(&p, cfg, h ? &h->progress : NULL, out, rep, err);
    return st;
}

static mrs_status write_ident(const void *r, const void *s, const mrs_recording *rec,
                              const char *dir, const mrs_output_options *oo, mrs_error *err)
{
    return mrs_ident_write_outputs(r, s, rec, dir, oo, err);
}

mrs_status mb_identify(mb_call *c, const char *path, const mrs_recording *rec,
                       mrs_recording **read, mrs_ident_result **out, mb_folder *folder,
                       mrs_error *err)
{
    *read = NULL;
    *out = NULL;
    mrs_params p;
    const mrs_ident_settings *s = mb_group(c, CLI_PIPELINE);
    if (!s)
        return mrs_error_set(err, MRS_EINVAL, "identify: no pipeline options");
    mrs_status st = call_params(c, &p, err);
    if (!st) /* the settings on their own first, as `mrsusp identify` */
        st = mrs_ident_settings_validate(s, err);
    if (!st && !rec) {
        /* As `mrsusp identify` reads it: --map onto the channels it uses,
         * and only those read. */
        cli_recording *r = mb_group(c, CLI_RECORDING);
        if (r) {
            cli_recording_know_ident(r, s);
            cli_recording_need_ident(r, s);
        }
        st = mb_read(c, path, read, err);
        rec = *read;
    }
    if (!st)
        st = mrs_identify(rec, &p, s, out, err);
    if (!st)
        st = results(c, path ? path : mrs_recording_source(rec), &p, write_ident, *out, s, rec,
                     folder, err);
    if (st) {
        mrs_ident_result_free(*out);
        *out = NULL;
    }
    return st;
}

static mrs_status write_fit(const void *r, const void *s, const mrs_recording *rec,
                            const char *dir, const mrs_output_options *oo, mrs_error *err)
{
    (void)rec;
    return mrs_fit_write_outputs(r, s, dir, oo, err);
}

/* The fit's settings inside its context: the struct whose member `sim` the
 * integration rows fill and whose `ident` the pipeline rows fill. */
static mrs_fit_settings *fit_settings(const mb_call *c)
{
    char *sim = mb_group(c, CLI_SIM_INTEGRATION);
    char *ident = mb_group(c, CLI_PIPELINE);
    if (!sim || !ident)
        return NULL;
    mrs_fit_settings *s = (mrs_fit_settings *)(void *)(sim - offsetof(mrs_fit_settings, sim));
    return (char *)&s->ident == ident ? s : NULL;
}

mrs_status mb_fit(mb_call *c, const char *path, const mrs_recording *rec, const mb_hooks *h,
                  mrs_recording **read, mrs_fit_result **out, mrs_params *start,
                  mb_folder *folder, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    *read = NULL;
    *out = NULL;
    mrs_fit_settings *s = fit_settings(c);
    if (!s)
        return mrs_error_set(err, MRS_EINVAL, "fit: the option table has changed shape");
    mrs_status st = call_params(c, start, err);
    if (!st && !rec) {
        st = mb_read(c, path, read, err);
        rec = *read;
    }
    /* As `mrsusp fit`: the recording's numerics are the defaults the options
     * override. */
    mrs_sim_config meta = s->sim;
    if (!st)
        st = mrs_sim_config_from_meta(&meta, rec, MRS_SIM_META_NUMERICS, err);
    if (!st)
        st = mb_apply(c, &meta, err);
    s = fit_settings(c);
    mrs_fit_target *target = NULL;
    const char *tpath = mb_given(c, "target");
    if (!st && tpath)
        st = mrs_fit_target_read(tpath, s, &target, err);
    if (!st)
        st = mrs_fit_validate(rec, start, target, s, err);
    if (!st) {
        if (h)
            s->progress = h->progress;
        st = mrs_fit_run(rec, start, target, s, out, err);
        s->progress.fn = NULL;
    }
    if (!st)
        st = results(c, path ? path : mrs_recording_source(rec), start, write_fit, *out, s,
                     NULL, folder, err);
    mrs_fit_target_free(target);
    if (st) {
        mrs_fit_result_free(*out);
        *out = NULL;
    }
    return st;
}

static mrs_status write_study(const void *r, const void *s, const mrs_recording *rec,
                              const char *dir, const mrs_output_options *oo, mrs_error *err)
{
    (void)s;
    (void)rec;
    return mrs_load_study_write(r, dir, oo, err);
}

/* The study's options: the struct whose `sim` the simulator rows fill. */
static mrs_load_study_options *study_options(const mb_call *c)
{
    char *sim = mb_group(c, CLI_SIM_PROTOCOL);
    char *ident = mb_group(c, CLI_PIPELINE);
    if (!sim || !ident)
        return NULL;
    mrs_load_study_options *o =
        (mrs_load_study_options *)(void *)(sim - offsetof(mrs_load_study_options, sim));
    return (char *)&o->ident == ident ? o : NULL;
}

mrs_status mb_load_study(mb_call *c, const mb_hooks *h, mrs_load_study_result **out,
                         mb_folder *folder, mrs_error *err)
{
    *out = NULL;
    const mrs_load_study_options *o = study_options(c);
    if (!o)
        return mrs_error_set(err, MRS_EINVAL, "load-study: the option table has changed shape");
    mrs_params p;
    mrs_status st = call_params(c, &p, err);
    if (!st)
        st = mrs_load_study_options_validate(o, &p, err);
    if (!st)
        st = mrs_load_study_run(&p, o, h ? &h->progress : NULL, out, err);
    if (!st)
        st = results(c, NULL, &p, write_study, *out, o, NULL, folder, err);
    if (st) {
        mrs_load_study_result_free(*out);
        *out = NULL;
    }
    return st;
}
