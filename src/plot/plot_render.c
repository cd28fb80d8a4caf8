/* Drawing figures: one script (mrs_plot_write) or every mrsusp figure script
 * of a folder tree, several gnuplot processes at a time
 * (mrs_plot_render_dir). Each figure's PNG and SVG are written by gnuplot
 * into temporary files beside their final names and renamed only when it
 * succeeded within its time limit and both are complete images (gnuplot
 * exits 0 even when a full disk cut its output short), so a figure is
 * either both new images or none. */
#define _GNU_SOURCE /* realpath, posix types */
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/plot.h"
#include "plot_internal.h"

/* Deepest folder level searched for scripts, and the most processes. */
#define RENDER_MAX_DEPTH 16
#define RENDER_MAX_JOBS 64u

/* "<base><ext>" in a new string, base without its last @p strip bytes. */
static char *name_with(const char *base, size_t strip, const char *ext)
{
    size_t nb = strlen(base) - strip, ne = strlen(ext);
    char *s = mrs_malloc(nb + ne + 1);
    if (s) {
        memcpy(s, base, nb);
        memcpy(s + nb, ext, ne + 1);
    }
    return s;
}

/* "out_png='<png>'; out_svg='<svg>'" for gnuplot -e (quotes doubled). */
static char *render_assignments(const char *png, const char *svg)
{
    size_t n = 40;
    for (const char *c = png; *c; c++)
        n += (*c == '\'') ? 2u : 1u;
    for (const char *c = svg; *c; c++)
        n += (*c == '\'') ? 2u : 1u;
    char *s = mrs_malloc(n);
    if (!s)
        return NULL;
    char *o = s;
    const char *parts[2] = {png, svg};
    const char *vars[2] = {"out_png='", "; out_svg='"};
    for (int k = 0; k < 2; k++) {
        size_t lv = strlen(vars[k]);
        memcpy(o, vars[k], lv);
        o += lv;
        for (const char *c = parts[k]; *c; c++) {
            if (*c == '\'')
                *o++ = '\'';
            *o++ = *c;
        }
        *o++ = '\'';
    }
    *o = '\0';
    return s;
}

/* The file-name part of a path (gnuplot runs inside the script's folder). */
static const char *base_name(const char *path)
{
    const char *sl = strrchr(path, '/');
    return sl ? sl + 1 : path;
}

static mrs_atomic_file *open_image(const char *dir, const char *gp_name, const char *ext,
                                   mrs_error *err)
{
    char *name = name_with(gp_name, 3, ext);
    if (!name) {
        mrs_error_set(err, MRS_ENOMEM, "out of memory for the file names of '%s'", gp_name);
        return NULL;
    }
    char path[PATH_MAX];
    mrs_atomic_file *af = NULL;
    if (mrs_path_join(path, sizeof path, dir, name, err) == MRS_OK)
        af = mrs_atomic_file_create(path, err);
    mrs_free(name);
    return af;
}

static void render_free(plotp_render *r)
{
    mrs_atomic_file_destroy(r->png); /* removes what was not committed */
    mrs_atomic_file_destroy(r->svg);
    mrs_free(r->assign);
    mrs_free(r->label);
    r->png = r->svg = NULL;
    r->assign = r->label = NULL;
}

/* Seconds on the monotonic clock (the time limit must not follow changes of
 * the wall clock). */
static double monotonic_s(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0)
        return 0.0;
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

mrs_status mrs_plotp_render_start(plotp_render *r, const char *dir, const char *gp_name,
                                  const char *label, const char *prog, unsigned timeout_s,
                                  int drop_old, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    memset(r, 0, sizeof *r);
    r->proc.pid = -1;
    r->proc.fd = -1;
    r->timeout_s = timeout_s;
    r->drop_old = drop_old;
    size_t ng = strlen(gp_name);
    if (ng < 4 || strcmp(gp_name + ng - 3, ".gp") != 0)
        return mrs_error_set(err, MRS_EINVAL, "%s: not a gnuplot script name (*.gp)", label);
    r->label = mrs_strdup(label);
    if (!r->label)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory to run gnuplot");
    r->png = open_image(dir, gp_name, ".png", err);
    r->svg = r->png ? open_image(dir, gp_name, ".svg", err) : NULL;
    mrs_status st = r->svg ? MRS_OK : err->code;
    if (st == MRS_OK) {
        r->assign = render_assignments(base_name(mrs_atomic_file_temp_path(r->png)),
                                       base_name(mrs_atomic_file_temp_path(r->svg)));
        if (!r->assign)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory to run gnuplot");
    }
    const char *p = prog ? prog : "gnuplot";
    /* gnuplot runs inside the script's folder: a relative program path must
     * not be resolved there, but against our working directory. */
    if (st == MRS_OK && (strchr(p, '/') == NULL || p[0] == '/' || !realpath(p, r->prog)))
        snprintf(r->prog, sizeof r->prog, "%s", p);
    if (st == MRS_OK) {
        char *argv[5] = {r->prog, (char *)"-e", r->assign, (char *)gp_name, NULL};
        mrs_error e;
        mrs_error_clear(&e);
        st = mrs_plotp_spawn(&r->proc, argv, dir, &e);
        r->t_start = monotonic_s();
        if (st != MRS_OK)
            mrs_error_set(err, st, "%s: %s", label, e.msg);
    }
    if (st != MRS_OK)
        render_free(r);
    return st;
}

int mrs_plotp_render_done(plotp_render *r)
{
    if (r->timed_out || (r->proc.fd < 0 && mrs_plotp_reap(&r->proc, 0)))
        return 1;
    if (r->timeout_s && monotonic_s() - r->t_start >= (double)r->timeout_s) {
        mrs_plotp_kill(&r->proc);
        r->timed_out = 1;
        return 1;
    }
    return 0;
}

void mrs_plotp_render_wait(plotp_render *r)
{
    while (!mrs_plotp_render_done(r)) {
        /* After end of file (fd -1) poll() only sleeps until the next check. */
        struct pollfd pfd = {.fd = r->proc.fd, .events = POLLIN, .revents = 0};
        if (poll(&pfd, 1, MRS_PLOTP_POLL_MS) > 0 && pfd.revents)
            mrs_plotp_read(&r->proc);
    }
}

/* What a complete image ends with: a PNG with its IEND chunk (length 0,
 * type, CRC), an SVG with the closing tag of its root element. */
static const unsigned char png_signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
static const unsigned char png_iend[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};

/* The temporary file of @p af holds a complete image (PNG when @p png, else
 * SVG): refused when empty or cut short, as a full disk leaves it. */
static mrs_status check_image(const plotp_render *r, const mrs_atomic_file *af, int png,
                              mrs_error *err)
{
    const char *name = base_name(mrs_atomic_file_path(af));
    FILE *f = fopen(mrs_atomic_file_temp_path(af), "rb");
    if (!f) {
        int e = errno;
        return mrs_error_set(err, MRS_EIO, "%s: cannot read the image gnuplot wrote for '%s': %s",
                             r->label, name, strerror(e));
    }
    unsigned char head[8], tail[64];
    size_t nh = fread(head, 1, sizeof head, f), nt = 0, want = 0;
    long size = -1;
    if (fseek(f, 0, SEEK_END) == 0)
        size = ftell(f);
    if (size > 0) {
        want = (unsigned long)size < sizeof tail ? (size_t)size : sizeof tail;
        if (fseek(f, size - (long)want, SEEK_SET) == 0)
            nt = fread(tail, 1, want, f);
    }
    fclose(f);
    if (size == 0)
        return mrs_error_set(err, MRS_EIO, "%s: gnuplot produced an empty file for '%s'",
                             r->label, name);
    if (size < 0 || nt != want)
        return mrs_error_set(err, MRS_EIO, "%s: cannot read the image gnuplot wrote for '%s'",
                             r->label, name);
    if (png) {
        if (nh < sizeof png_signature || memcmp(head, png_signature, sizeof png_signature) != 0)
            return mrs_error_set(err, MRS_EIO, "%s: gnuplot wrote no PNG image to '%s'",
                                 r->label, name);
        if (nt < sizeof png_iend + sizeof png_signature ||
            memcmp(tail + nt - sizeof png_iend, png_iend, sizeof png_iend) != 0)
            return mrs_error_set(err, MRS_EIO,
                                 "%s: gnuplot left '%s' unfinished (%ld bytes, no IEND chunk "
                                 "at the end; is the disk full?)",
                                 r->label, name, size);
        return MRS_OK;
    }
    while (nt > 0 && (tail[nt - 1] == '\n' || tail[nt - 1] == '\r' || tail[nt - 1] == ' ' ||
                      tail[nt - 1] == '\t'))
        nt--;
    static const char close_tag[] = "</svg>";
    const size_t nc = sizeof close_tag - 1;
    if (nt < nc || memcmp(tail + nt - nc, close_tag, nc) != 0)
        return mrs_error_set(err, MRS_EIO,
                             "%s: gnuplot left '%s' unfinished (%ld bytes, it does not end "
                             "with </svg>; is the disk full?)",
                             r->label, name, size);
    return MRS_OK;
}

mrs_status mrs_plotp_render_finish(plotp_render *r, mrs_error *err)
{
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st;
    if (r->timed_out) {
        st = mrs_error_set(err, MRS_EIO, "%s: %s timed out after %u s and was killed", r->label,
                           r->prog, r->timeout_s);
    } else {
        st = mrs_plotp_result(&r->proc, r->prog, &e);
        if (st != MRS_OK)
            mrs_error_set(err, st, "%s: %s", r->label, e.msg);
    }
    /* Both images are checked before either moves, so a figure is never
     * half drawn. */
    if (st == MRS_OK)
        st = check_image(r, r->png, 1, err);
    if (st == MRS_OK)
        st = check_image(r, r->svg, 0, err);
    int png_placed = 0;
    if (st == MRS_OK) {
        st = mrs_atomic_file_commit(r->png, err);
        png_placed = st == MRS_OK;
    }
    if (st == MRS_OK)
        st = mrs_atomic_file_commit(r->svg, err);
    if (st != MRS_OK && (png_placed || r->drop_old)) {
        /* No image of a figure that failed: neither a new PNG without its
         * SVG, nor (render_dir) what gnuplot or an earlier run left under the
         * final names. */
        (void)unlink(mrs_atomic_file_path(r->png));
        if (r->drop_old)
            (void)unlink(mrs_atomic_file_path(r->svg));
    }
    render_free(r);
    return st;
}

void mrs_plotp_render_cancel(plotp_render *r)
{
    mrs_plotp_kill(&r->proc);
    render_free(r);
}

/* ---- every figure script of a folder tree ------------------------------- */

typedef struct script_list {
    char **rel; /* paths relative to the root, "sub/name.gp" */
    size_t n, cap;
} script_list;

static void script_list_free(script_list *l)
{
    for (size_t i = 0; i < l->n; i++)
        mrs_free(l->rel[i]);
    mrs_free(l->rel);
    l->rel = NULL;
    l->n = l->cap = 0;
}

/* 1 when @p path starts with the mark mrs_plot_write() puts in its scripts. */
static int is_figure_script(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char head[sizeof MRS_PLOTP_SCRIPT_MARK];
    size_t n = fread(head, 1, sizeof head - 1, f);
    fclose(f);
    head[n] = '\0';
    return strcmp(head, MRS_PLOTP_SCRIPT_MARK) == 0;
}

static mrs_status add_script(script_list *l, const char *rel, mrs_error *err)
{
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 16;
        char **p = mrs_realloc(l->rel, cap * sizeof *p);
        if (!p)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory listing the figure scripts");
        l->rel = p;
        l->cap = cap;
    }
    l->rel[l->n] = mrs_strdup(rel);
    if (!l->rel[l->n])
        return mrs_error_set(err, MRS_ENOMEM, "out of memory listing the figure scripts");
    l->n++;
    return MRS_OK;
}

/* The scripts under @p root/@p rel (rel "" for the root), depth-first; no
 * symbolic link is followed. */
static mrs_status find_scripts(const char *root, const char *rel, int depth, script_list *l,
                               mrs_error *err)
{
    char dirpath[PATH_MAX];
    if (mrs_path_join(dirpath, sizeof dirpath, root, rel, err) != MRS_OK)
        return MRS_EINVAL;
    DIR *d = opendir(dirpath);
    if (!d) {
        int e = errno;
        return mrs_error_set(err, MRS_EIO, "cannot read folder '%s': %s", dirpath, strerror(e));
    }
    mrs_status st = MRS_OK;
    struct dirent *de;
    while (st == MRS_OK && (de = readdir(d)) != NULL) {
        const char *nm = de->d_name;
        if (nm[0] == '.')
            continue; /* ".", "..", and hidden files are never ours */
        char sub[PATH_MAX], full[PATH_MAX];
        if (rel[0])
            st = mrs_path_join(sub, sizeof sub, rel, nm, err);
        else
            snprintf(sub, sizeof sub, "%s", nm);
        if (st == MRS_OK)
            st = mrs_path_join(full, sizeof full, root, sub, err);
        struct stat sb;
        if (st != MRS_OK || lstat(full, &sb) != 0)
            continue;
        size_t n = strlen(nm);
        if (S_ISDIR(sb.st_mode) && depth < RENDER_MAX_DEPTH)
            st = find_scripts(root, sub, depth + 1, l, err);
        else if (S_ISREG(sb.st_mode) && n > 3 && strcmp(nm + n - 3, ".gp") == 0 &&
                 is_figure_script(full))
            st = add_script(l, sub, err);
    }
    closedir(d);
    return st;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

void mrs_plot_render_options_default(mrs_plot_render_options *o)
{
    if (!o)
        return;
    o->jobs = 0;
    o->gnuplot = NULL;
    o->cancel = NULL;
    o->cancel_user = NULL;
    o->timeout_s = MRS_PLOT_RENDER_TIMEOUT_DEFAULT;
}

static unsigned default_jobs(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 2)
        return 2u;
    return n > (long)RENDER_MAX_JOBS ? RENDER_MAX_JOBS : (unsigned)n;
}

/* One slot of the scheduler: a figure being drawn, or free. */
typedef struct render_slot {
    plotp_render r;
    size_t script; /* index into the sorted list */
    int busy;
} render_slot;

typedef struct render_run {
    const char *root;
    script_list scripts;
    render_slot *slots;
    unsigned nslots;
    size_t next;    /* next script to start */
    size_t running; /* busy slots */
    size_t failed, rendered;
    size_t first_failed; /* lowest index of a failed script (its message in first) */
    mrs_error first;
    unsigned char *ran_failed; /* per script: gnuplot ran and failed */
} render_run;

static void note_failure(render_run *run, size_t script, const mrs_error *e)
{
    run->failed++;
    if (run->failed == 1 || script < run->first_failed) {
        run->first_failed = script;
        run->first = *e;
    }
}

/* Start the next script in a free slot; a start failure counts as a failed figure. */
static void start_next(render_run *run, const mrs_plot_render_options *o, render_slot *slot)
{
    size_t k = run->next++;
    const char *rel = run->scripts.rel[k];
    char dir[PATH_MAX];
    mrs_error e;
    mrs_error_clear(&e);
    const char *sl = strrchr(rel, '/');
    mrs_status st = MRS_OK;
    if (sl) {
        char sub[PATH_MAX];
        snprintf(sub, sizeof sub, "%.*s", (int)(sl - rel), rel);
        st = mrs_path_join(dir, sizeof dir, run->root, sub, &e);
    } else {
        snprintf(dir, sizeof dir, "%s", run->root);
    }
    if (st == MRS_OK)
        st = mrs_plotp_render_start(&slot->r, dir, sl ? sl + 1 : rel, rel, o->gnuplot,
                                    o->timeout_s, 1, &e);
    if (st != MRS_OK) {
        note_failure(run, k, &e);
        return;
    }
    slot->script = k;
    slot->busy = 1;
    run->running++;
}

static void finish_slot(render_run *run, render_slot *slot)
{
    mrs_error e;
    mrs_error_clear(&e);
    if (mrs_plotp_render_finish(&slot->r, &e) != MRS_OK) {
        note_failure(run, slot->script, &e);
        run->ran_failed[slot->script] = 1;
    } else
        run->rendered++;
    slot->busy = 0;
    run->running--;
}

/* Wait up to MRS_PLOTP_POLL_MS for output of the running figures, drain it,
 * and finish those whose gnuplot has exited or ran out of time. */
static void service(render_run *run)
{
    struct pollfd pfd[RENDER_MAX_JOBS];
    unsigned idx[RENDER_MAX_JOBS];
    nfds_t n = 0;
    for (unsigned s = 0; s < run->nslots; s++)
        if (run->slots[s].busy && run->slots[s].r.proc.fd >= 0) {
            pfd[n].fd = run->slots[s].r.proc.fd;
            pfd[n].events = POLLIN;
            pfd[n].revents = 0;
            idx[n++] = s;
        }
    int rc = poll(pfd, n, MRS_PLOTP_POLL_MS);
    for (nfds_t i = 0; rc > 0 && i < n; i++)
        if (pfd[i].revents)
            mrs_plotp_read(&run->slots[idx[i]].r.proc);
    for (unsigned s = 0; s < run->nslots; s++) {
        render_slot *slot = &run->slots[s];
        if (slot->busy && mrs_plotp_render_done(&slot->r))
            finish_slot(run, slot);
    }
}

/* Remove NAME.png and NAME.svg of every figure whose gnuplot ran and failed,
 * once all are done: another gnuplot of the run (one that ignores out_png
 * and out_svg) may have written them after that figure finished. */
static void drop_failed_images(const render_run *run)
{
    for (size_t k = 0; k < run->scripts.n; k++) {
        char path[PATH_MAX];
        if (!run->ran_failed[k] ||
            mrs_path_join(path, sizeof path, run->root, run->scripts.rel[k], NULL) != MRS_OK)
            continue;
        size_t n = strlen(path); /* ends in ".gp"; ".png" takes one byte more */
        if (n + 2 > sizeof path)
            continue;
        memcpy(path + n - 2, "png", 4);
        (void)unlink(path);
        memcpy(path + n - 2, "svg", 4);
        (void)unlink(path);
    }
}

static void cancel_all(render_run *run)
{
    for (unsigned s = 0; s < run->nslots; s++)
        if (run->slots[s].busy) {
            mrs_plotp_render_cancel(&run->slots[s].r);
            run->slots[s].busy = 0;
        }
    run->running = 0;
}

static int cancelled(const mrs_plot_render_options *o)
{
    return o->cancel && o->cancel(o->cancel_user);
}

mrs_status mrs_plot_render_dir(const char *dir, const mrs_plot_render_options *opt,
                               mrs_plot_render_report *rep, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_plot_render_options o;
    mrs_plot_render_options_default(&o);
    if (opt)
        o = *opt;
    if (rep)
        memset(rep, 0, sizeof *rep);
    if (!dir || !dir[0])
        return mrs_error_set(err, MRS_EINVAL, "plot: empty folder to render");
    if (o.timeout_s > MRS_PLOT_RENDER_TIMEOUT_MAX)
        return mrs_error_set(err, MRS_EINVAL,
                             "plot: time limit per figure %u s out of range 0..%u (0 = none)",
                             o.timeout_s, MRS_PLOT_RENDER_TIMEOUT_MAX);
    render_run run;
    memset(&run, 0, sizeof run);
    run.root = dir;
    mrs_status st = find_scripts(dir, "", 0, &run.scripts, err);
    if (st == MRS_OK && run.scripts.n > 1)
        qsort(run.scripts.rel, run.scripts.n, sizeof *run.scripts.rel, cmp_str);
    unsigned jobs = o.jobs ? (o.jobs > RENDER_MAX_JOBS ? RENDER_MAX_JOBS : o.jobs) : default_jobs();
    if (st == MRS_OK && run.scripts.n) {
        run.nslots = run.scripts.n < jobs ? (unsigned)run.scripts.n : jobs;
        run.slots = mrs_calloc(run.nslots, sizeof *run.slots);
        run.ran_failed = mrs_calloc(run.scripts.n, 1);
        if (!run.slots || !run.ran_failed)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory to run gnuplot");
    }
    while (st == MRS_OK && (run.next < run.scripts.n || run.running)) {
        if (cancelled(&o)) {
            cancel_all(&run);
            st = mrs_error_set(err, MRS_EINTERRUPTED, "drawing the figures was interrupted");
            break;
        }
        for (unsigned s = 0; s < run.nslots && run.next < run.scripts.n; s++)
            if (!run.slots[s].busy)
                start_next(&run, &o, &run.slots[s]);
        if (run.running)
            service(&run);
    }
    /* A cancel that came while the last figures finished: those a signal
     * killed are not failures. */
    if (st == MRS_OK && cancelled(&o))
        st = mrs_error_set(err, MRS_EINTERRUPTED, "drawing the figures was interrupted");
    if (rep) {
        rep->scripts = run.scripts.n;
        rep->failed = run.failed;
        rep->rendered = run.rendered;
    }
    if (st == MRS_OK && run.failed)
        st = mrs_error_set(err, MRS_EIO, "%s", run.first.msg);
    if (run.ran_failed)
        drop_failed_images(&run);
    mrs_free(run.ran_failed);
    mrs_free(run.slots);
    script_list_free(&run.scripts);
    return st;
}
