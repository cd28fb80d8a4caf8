/* One case into its folder: DIR/cases/<id>/ through io.h's mrs_output_dir,
 * so the folder appears only when the case is complete (the resume rule
 * rests on it); and the small folder helpers around it. */
#define _GNU_SOURCE 1 /* nftw's FTW_PHYS */
#include <cjson/cJSON.h>
#include <errno.h>
#include <ftw.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"
#include "sweep_internal.h"

/* ---- folders ------------------------------------------------------------------ */

static int rm_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)sb;
    (void)ftw;
    return (flag == FTW_DP ? rmdir(p) : unlink(p)) != 0 && errno != ENOENT ? -1 : 0;
}

int sw_remove_tree(const char *path) { return nftw(path, rm_entry, 16, FTW_DEPTH | FTW_PHYS); }

static int case_dir(const char *dir, const char *id, char *out, size_t cap)
{
    int n = snprintf(out, cap, "%s/cases/%s", dir, id);
    return n < 0 || (size_t)n >= cap ? -1 : 0;
}

int sw_case_present(const char *dir, const char *id)
{
    char p[4096];
    struct stat sb;
    return case_dir(dir, id, p, sizeof p) == 0 && stat(p, &sb) == 0 && S_ISDIR(sb.st_mode);
}

/* The whole of a small file (malloc'd, NUL-terminated), or NULL. */
static char *slurp(const char *path, size_t *len, size_t max)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *buf = mrs_malloc(max + 1);
    size_t n = buf ? fread(buf, 1, max + 1, f) : 0;
    int bad = ferror(f) || n > max;
    fclose(f);
    if (!buf || bad) {
        mrs_free(buf);
        return NULL;
    }
    buf[n] = '\0';
    if (len)
        *len = n;
    return buf;
}

int sw_case_matches(const char *dir, const char *id, const char *text, char *why, size_t cap)
{
    char p[4096];
    if (snprintf(p, sizeof p, "%s/cases/%s/case.cfg", dir, id) >= (int)sizeof p)
        return -1;
    size_t n;
    char *old = slurp(p, &n, 16u << 20);
    if (!old)
        return -1;
    int same = strcmp(old, text) == 0;
    if (!same && why && cap) {
        /* the first line that differs, both versions */
        const char *a = old, *b = text;
        int line = 1;
        while (*a && *a == *b) {
            line += *a == '\n';
            a++;
            b++;
        }
        while (a > old && a[-1] != '\n') {
            a--;
            b--;
        }
        int na = (int)strcspn(a, "\n"), nb = (int)strcspn(b, "\n");
        snprintf(why, cap, "case.cfg line %d is '%.*s', this study's is '%.*s'", line,
                 na > 80 ? 80 : na, a, nb > 80 ? 80 : nb, b);
    }
    mrs_free(old);
    return same ? 0 : 1;
}

void sw_replace_all(char *msg, size_t cap, const char *from, const char *to)
{
    size_t nf = strlen(from), nt = strlen(to);
    if (!nf)
        return;
    for (char *p = strstr(msg, from); p; p = strstr(p + nt, from)) {
        size_t rest = strlen(p + nf), at = (size_t)(p - msg);
        if (at + nt + rest + 1 > cap)
            rest = cap > at + nt + 1 ? cap - at - nt - 1 : 0;
        if (at + nt + 1 > cap)
            return;
        memmove(p + nt, p + nf, rest);
        p[nt + rest] = '\0';
        memcpy(p, to, nt);
    }
}

void sw_worker_name(unsigned thread, char *buf, size_t cap)
{
    char host[64] = "?";
    if (gethostname(host, sizeof host) != 0)
        snprintf(host, sizeof host, "?");
    host[sizeof host - 1] = '\0';
    snprintf(buf, cap, "%s:%ld/%u", host, (long)getpid(), thread);
}

/* ---- the files of a case besides the kind's own -------------------------------------- */

static mrs_status write_text(const char *dir, const char *name, const char *text, size_t len,
                             mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, name, err);
    mrs_atomic_file *af = st ? NULL : mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    if (len && fwrite(text, 1, len, mrs_atomic_file_stream(af)) != len) {
        mrs_atomic_file_destroy(af);
        return mrs_error_set(err, MRS_EIO, "%s: cannot write", path);
    }
    st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

static mrs_status write_params(const char *dir, const mrs_params *p, const char *id,
                               mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096], header[128];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "params.cfg", err);
    mrs_atomic_file *af = st ? NULL : mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    snprintf(header, sizeof header, "mrsusp sweep: the parameters of case %s", id);
    st = mrs_params_write(p, mrs_atomic_file_stream(af), header, err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

static mrs_status write_run_info(const char *dir, const char *id, const mrs_sweep_outcome *o,
                                 mrs_error *err)
{
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "run.json", err);
    mrs_json_builder b;
    if (!st && mrs_json_builder_init(&b) != MRS_OK)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (st)
        return st;
    mrs_json_str(&b, b.root, "id", id);
    mrs_json_num(&b, b.root, "time_s", o->time_s);
    mrs_json_str(&b, b.root, "worker", o->worker);
    st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

void sw_read_run_info(const char *dir, const char *id, mrs_sweep_outcome *o)
{
    char path[4096];
    o->time_s = NAN;
    o->worker[0] = '\0';
    if (snprintf(path, sizeof path, "%s/cases/%s/run.json", dir, id) >= (int)sizeof path)
        return;
    char *t = slurp(path, NULL, 1u << 16);
    cJSON *j = t ? cJSON_Parse(t) : NULL;
    const cJSON *ts = cJSON_GetObjectItemCaseSensitive(j, "time_s");
    const cJSON *w = cJSON_GetObjectItemCaseSensitive(j, "worker");
    if (cJSON_IsNumber(ts))
        o->time_s = ts->valuedouble;
    if (cJSON_IsString(w) && w->valuestring)
        snprintf(o->worker, sizeof o->worker, "%s", w->valuestring);
    cJSON_Delete(j);
    mrs_free(t);
}

/* ---- one case ------------------------------------------------------------------------ */

typedef struct draw_cancel {
    const mrs_progress *progress;
} draw_cancel;

static int stop_drawing(void *user)
{
    const draw_cancel *d = user;
    return d->progress ? mrs_progress_report(d->progress, 1.0, "figures") : 0;
}

/* The case's figures, drawn in its worker (gnuplot, one process at a time:
 * the other workers draw theirs). A figure that cannot be drawn does not fail
 * the case: its data and script stay. */
static mrs_status draw(const char *tmp, const mrs_progress *progress)
{
    mrs_plot_render_options ro;
    mrs_plot_render_options_default(&ro);
    ro.jobs = 1;
    draw_cancel dc = {progress};
    ro.cancel = stop_drawing;
    ro.cancel_user = &dc;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st = mrs_plot_render_dir(tmp, &ro, NULL, &e);
    return st == MRS_EINTERRUPTED ? st : MRS_OK;
}

static mrs_status case_body(const mrs_sweep *s, size_t i, const char *tmp,
                            const mrs_output_options *oo, const mrs_progress *progress,
                            mrs_error *err)
{
    sw_inputs *in = NULL;
    char *text = NULL;
    size_t len = 0;
    mrs_status st = sw_case_inputs(s, i, &in, err);
    if (!st)
        st = sw_case_text(s, i, &text, &len, err);
    char command[512];
    snprintf(command, sizeof command, "mrsusp sweep %s (case %s)", s->path, s->ids[i]);
    mrs_output_options w = *oo;
    w.figures = s->case_figures;
    w.render = 0;
    w.command = command;
    if (!st)
        st = s->kind->run(in, tmp, &w, s->keep_recording, progress, err);
    if (!st)
        st = write_text(tmp, "case.cfg", text, len, err);
    if (!st)
        st = write_params(tmp, &in->params, s->ids[i], err);
    if (!st)
        st = write_text(tmp, "command.txt", command, strlen(command), err);
    if (!st && s->case_figures && oo->render)
        st = draw(tmp, progress);
    mrs_free(text);
    mrs_free(in);
    return st;
}

mrs_status mrs_sweep_run_case(const mrs_sweep *s, size_t i, const char *dir,
                              const mrs_output_options *oo, const mrs_progress *progress,
                              mrs_sweep_outcome *out)
{
    mrs_sweep_outcome o;
    memset(&o, 0, sizeof o);
    if (out && out->worker[0])
        snprintf(o.worker, sizeof o.worker, "%s", out->worker);
    else
        sw_worker_name(0, o.worker, sizeof o.worker);
    mrs_error e;
    mrs_error_clear(&e);
    mrs_output_options def;
    mrs_output_options_default(&def);
    if (!oo)
        oo = &def;
    const double t0 = mrs_clock_seconds();
    char final[4096];
    mrs_status st = MRS_OK;
    mrs_output_dir *od = NULL;
    if (!s || !dir || i >= s->n_cases)
        st = mrs_error_set(&e, MRS_EINVAL, "sweep: no such case");
    else if (case_dir(dir, s->ids[i], final, sizeof final))
        st = mrs_error_set(&e, MRS_EINVAL, "%s: path too long", dir);
    else if (!(od = mrs_output_dir_create(final, 1, &e)))
        st = e.code;
    if (!st)
        st = case_body(s, i, mrs_output_dir_path(od), oo, progress, &e);
    o.time_s = mrs_clock_seconds() - t0;
    if (!st)
        st = write_run_info(mrs_output_dir_path(od), s->ids[i], &o, &e);
    if (!st)
        st = mrs_output_dir_commit(od, &e);
    if (st && od) {
        /* the message names the case's folder as it would have been, and
         * every path relative to DIR (results.csv does not depend on DIR) */
        sw_replace_all(e.msg, sizeof e.msg, mrs_output_dir_path(od), final);
    }
    mrs_output_dir_destroy(od);
    if (st && dir) {
        char prefix[4096];
        snprintf(prefix, sizeof prefix, "%s/", dir);
        sw_replace_all(e.msg, sizeof e.msg, prefix, "");
    }
    o.status = st == MRS_OK ? MRS_SWEEP_OK : st == MRS_EINTERRUPTED ? MRS_SWEEP_PENDING
                                                                      : MRS_SWEEP_FAILED;
    o.code = st;
    snprintf(o.message, sizeof o.message, "%s", st ? e.msg : "");
    if (out)
        *out = o;
    return st;
}
