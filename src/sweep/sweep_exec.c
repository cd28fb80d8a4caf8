/* Running a study: the result folder (checked, locked, cleaned of the
 * temporary folders of killed runs), the cases still to run, a pool of
 * worker threads that take them one at a time (cases differ in length), and
 * the results at the end. Locally the calling thread feeds the pool; under
 * MPI it talks to the other ranks (sweep_mpi.c) and feeds its own pool. */
#define _GNU_SOURCE 1 /* sched_getaffinity, CPU_COUNT */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "sweep_internal.h"

void mrs_sweep_options_default(mrs_sweep_options *o)
{
    memset(o, 0, sizeof *o);
    mrs_output_options_default(&o->output);
}

/* ---- the pool ------------------------------------------------------------------ */

typedef struct done_item {
    struct done_item *next;
    size_t index;
    mrs_sweep_outcome outcome;
} done_item;

typedef struct worker_arg {
    struct sw_pool *p;
    unsigned index;
} worker_arg;

struct sw_pool {
    const mrs_sweep *s;
    const char *dir;
    mrs_output_options oo;
    pthread_mutex_t mu;
    pthread_cond_t work, done;
    size_t *queue; /* ring of case indices, at most one per thread */
    size_t q_cap, q_head, q_len;
    done_item *done_head, *done_tail;
    unsigned threads, idle;
    atomic_int stop;
    int quit;
    pthread_t *tid;
    worker_arg *args;
};

/* Every library call of a case reports progress; the answer stops it. */
static int case_progress(const mrs_progress_info *info, void *user)
{
    (void)info;
    return atomic_load(&((sw_pool *)user)->stop);
}

static void push_done(sw_pool *p, done_item *d)
{
    if (p->done_tail)
        p->done_tail->next = d;
    else
        p->done_head = d;
    p->done_tail = d;
}

static void *worker(void *arg)
{
    worker_arg *wa = arg;
    sw_pool *p = wa->p;
    const mrs_progress prog = {case_progress, p};
    pthread_mutex_lock(&p->mu);
    for (;;) {
        while (!p->q_len && !p->quit)
            pthread_cond_wait(&p->work, &p->mu);
        if (!p->q_len)
            break;
        size_t i = p->queue[p->q_head];
        p->q_head = (p->q_head + 1) % p->q_cap;
        p->q_len--;
        pthread_mutex_unlock(&p->mu);
        done_item *d = mrs_calloc(1, sizeof *d);
        mrs_sweep_outcome o;
        memset(&o, 0, sizeof o);
        o.time_s = NAN;
        sw_worker_name(wa->index, o.worker, sizeof o.worker);
        if (!d) {
            o.status = MRS_SWEEP_FAILED;
            o.code = MRS_ENOMEM;
            snprintf(o.message, sizeof o.message, "out of memory");
        } else if (atomic_load(&p->stop)) {
            o.status = MRS_SWEEP_PENDING;
        } else {
            (void)mrs_sweep_run_case(p->s, i, p->dir, &p->oo, &prog, &o);
        }
        pthread_mutex_lock(&p->mu);
        p->idle++;
        if (d) {
            d->index = i;
            d->outcome = o;
            push_done(p, d);
        }
        pthread_cond_broadcast(&p->done);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

static void pool_free(sw_pool *p)
{
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->work);
    pthread_cond_destroy(&p->done);
    for (done_item *d = p->done_head, *n; d; d = n) {
        n = d->next;
        mrs_free(d);
    }
    mrs_free(p->queue);
    mrs_free(p->tid);
    mrs_free(p->args);
    mrs_free(p);
}

sw_pool *sw_pool_create(const mrs_sweep *s, const char *dir, const mrs_output_options *oo,
                        unsigned jobs, mrs_error *err)
{
    sw_pool *p = mrs_calloc(1, sizeof *p);
    if (!p) {
        mrs_error_set(err, MRS_ENOMEM, "out of memory");
        return NULL;
    }
    p->s = s;
    p->dir = dir;
    p->oo = *oo;
    p->q_cap = (size_t)jobs + 1;
    atomic_init(&p->stop, 0);
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->work, NULL);
    pthread_cond_init(&p->done, NULL);
    p->queue = mrs_calloc(p->q_cap, sizeof *p->queue);
    p->tid = mrs_calloc(jobs, sizeof *p->tid);
    p->args = mrs_calloc(jobs, sizeof *p->args);
    if (!p->queue || !p->tid || !p->args) {
        pool_free(p);
        mrs_error_set(err, MRS_ENOMEM, "out of memory");
        return NULL;
    }
    for (unsigned t = 0; t < jobs; t++) {
        p->args[t].p = p;
        p->args[t].index = t;
        if (pthread_create(&p->tid[t], NULL, worker, &p->args[t]) != 0)
            break;
        pthread_mutex_lock(&p->mu);
        p->threads++;
        p->idle++;
        pthread_mutex_unlock(&p->mu);
    }
    if (p->threads == 0) {
        pool_free(p);
        mrs_error_set(err, MRS_ENOMEM, "cannot start a worker thread");
        return NULL;
    }
    return p;
}

void sw_pool_stop(sw_pool *p)
{
    if (p)
        atomic_store(&p->stop, 1);
}

void sw_pool_destroy(sw_pool *p)
{
    if (!p)
        return;
    pthread_mutex_lock(&p->mu);
    p->quit = 1;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->mu);
    for (unsigned t = 0; t < p->threads; t++)
        pthread_join(p->tid[t], NULL);
    pool_free(p);
}

unsigned sw_pool_idle(sw_pool *p)
{
    pthread_mutex_lock(&p->mu);
    unsigned n = p->idle; /* a queued case has taken its thread already */
    pthread_mutex_unlock(&p->mu);
    return n;
}

unsigned sw_pool_busy(sw_pool *p)
{
    pthread_mutex_lock(&p->mu);
    unsigned n = p->threads - p->idle;
    for (const done_item *d = p->done_head; d; d = d->next)
        n++;
    pthread_mutex_unlock(&p->mu);
    return n;
}

void sw_pool_submit(sw_pool *p, size_t i)
{
    pthread_mutex_lock(&p->mu);
    if (p->q_len < p->q_cap) {
        p->queue[(p->q_head + p->q_len) % p->q_cap] = i;
        p->q_len++;
        p->idle--; /* taken by the thread that will run it */
        pthread_cond_signal(&p->work);
    }
    pthread_mutex_unlock(&p->mu);
}

int sw_pool_next_done(sw_pool *p, double timeout_s, size_t *i, mrs_sweep_outcome *o)
{
    pthread_mutex_lock(&p->mu);
    if (!p->done_head && timeout_s > 0) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        double t = (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9 + timeout_s;
        ts.tv_sec = (time_t)t;
        ts.tv_nsec = (long)((t - floor(t)) * 1e9);
        pthread_cond_timedwait(&p->done, &p->mu, &ts);
    }
    done_item *d = p->done_head;
    if (d) {
        p->done_head = d->next;
        if (!p->done_head)
            p->done_tail = NULL;
    }
    pthread_mutex_unlock(&p->mu);
    if (!d)
        return 0;
    *i = d->index;
    *o = d->outcome;
    mrs_free(d);
    return 1;
}

/* ---- the result folder ------------------------------------------------------------- */

/* DIR is new, empty, or a sweep's (it holds study.cfg, or the .lock a sweep
 * takes before it writes study.cfg: a run that failed there, on a full disk,
 * must be able to run again). */
static mrs_status check_folder(const char *dir, mrs_error *err)
{
    DIR *d = opendir(dir);
    if (!d)
        return errno == ENOENT ? MRS_OK
                               : mrs_error_set(err, MRS_EIO, "cannot use folder '%s': %s", dir,
                                               strerror(errno));
    int any = 0, ours = 0;
    for (struct dirent *e; (e = readdir(d)) != NULL;) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
            continue;
        any = 1;
        ours |= strcmp(e->d_name, "study.cfg") == 0 || strcmp(e->d_name, ".lock") == 0;
    }
    closedir(d);
    if (any && !ours)
        return mrs_error_set(err, MRS_EEXIST,
                             "folder '%s' holds files that no sweep wrote; give a new or empty "
                             "folder",
                             dir);
    return MRS_OK;
}

/* One sweep at a time on a folder: an advisory lock on DIR/.lock, held
 * until the run ends (flock; the kernel drops it when the process dies). */
static mrs_status lock_folder(const char *dir, int *fd, mrs_error *err)
{
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, ".lock", err);
    if (st)
        return st;
    *fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (*fd < 0)
        return mrs_error_set(err, MRS_EIO, "%s: %s", path, strerror(errno));
    if (flock(*fd, LOCK_EX | LOCK_NB) != 0) {
        int e = errno;
        close(*fd);
        *fd = -1;
        if (e == EWOULDBLOCK)
            return mrs_error_set(err, MRS_EEXIST,
                                 "another sweep is running on '%s' (wait for it, or give "
                                 "another folder)",
                                 dir);
        return mrs_error_set(err, MRS_EIO, "%s: cannot lock: %s", path, strerror(e));
    }
    return MRS_OK;
}

int sw_ends_with(const char *s, const char *end)
{
    size_t n = strlen(s), m = strlen(end);
    return n >= m && strcmp(s + n - m, end) == 0;
}

/* The temporary folders of runs that were killed (SIGKILL, a lost node):
 * DIR/cases/<id>.XXXXXX.tmp and .old, which no live run owns (the lock). */
static void clean_stale(const char *dir)
{
    char cases[4096];
    if (snprintf(cases, sizeof cases, "%s/cases", dir) >= (int)sizeof cases)
        return;
    DIR *d = opendir(cases);
    if (!d)
        return;
    for (struct dirent *e; (e = readdir(d)) != NULL;) {
        if (!sw_ends_with(e->d_name, ".tmp") && !sw_ends_with(e->d_name, ".old"))
            continue;
        char p[4096 + 256];
        snprintf(p, sizeof p, "%s/%s", cases, e->d_name);
        (void)sw_remove_tree(p);
    }
    closedir(d);
}

static mrs_status write_file(const char *dir, const char *name, const char *text, size_t len,
                             mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, name, err);
    mrs_atomic_file *af = st ? NULL : mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    if (fwrite(text, 1, len, f) != len)
        st = mrs_error_set(err, MRS_EIO, "%s: cannot write", path);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

/* The cases to run now: every case without a complete folder. A folder of
 * another study is refused, or run again when asked. */
static mrs_status plan(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                       mrs_sweep_outcome *out, size_t *todo, size_t *n_todo,
                       mrs_sweep_report *rep, mrs_error *err)
{
    *n_todo = 0;
    for (size_t i = 0; i < s->n_cases; i++) {
        memset(&out[i], 0, sizeof out[i]);
        out[i].time_s = NAN;
        if (sw_case_present(dir, s->ids[i])) {
            char *text = NULL;
            size_t len;
            mrs_status st = sw_case_text(s, i, &text, &len, err);
            if (st)
                return st;
            char why[512] = "";
            int m = sw_case_matches(dir, s->ids[i], text, why, sizeof why);
            mrs_free(text);
            if (m == 0) {
                out[i].status = MRS_SWEEP_OK;
                out[i].resumed = 1;
                sw_read_run_info(dir, s->ids[i], &out[i]);
                rep->resumed++;
                continue;
            }
            if (!o->replace)
                return mrs_error_set(err, MRS_EEXIST,
                                     "%s/cases/%s holds a case of another study (%s); give "
                                     "another folder, or --force to run such cases again",
                                     dir, s->ids[i], m < 0 ? "no readable case.cfg" : why);
        }
        if (!o->gather_only)
            todo[(*n_todo)++] = i;
    }
    return MRS_OK;
}

static mrs_status prepare(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                          int *lock_fd, mrs_sweep_outcome *out, size_t *todo, size_t *n_todo,
                          mrs_sweep_report *rep, mrs_error *err)
{
    char cases[4096];
    mrs_status st = check_folder(dir, err);
    if (!st)
        st = mrs_make_dir(dir, err);
    if (!st)
        st = mrs_path_join(cases, sizeof cases, dir, "cases", err);
    if (!st)
        st = mrs_make_dir(cases, err);
    if (!st)
        st = lock_folder(dir, lock_fd, err);
    if (st)
        return st;
    clean_stale(dir);
    st = write_file(dir, "study.cfg", s->text, s->text_len, err);
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "%s\n", o->output.command ? o->output.command : "mrsusp sweep");
    if (!st)
        st = write_file(dir, "command.txt", cmd, strlen(cmd), err);
    if (!st)
        st = plan(s, dir, o, out, todo, n_todo, rep, err);
    return st;
}

/* ---- the local loop ------------------------------------------------------------------ */

typedef struct tally {
    size_t done, failed;
} tally;

static void record(mrs_sweep_outcome *out, size_t i, const mrs_sweep_outcome *o, tally *t)
{
    out[i] = *o;
    if (o->status != MRS_SWEEP_PENDING)
        t->done++;
    if (o->status == MRS_SWEEP_FAILED)
        t->failed++;
}

/* Whether to stop, from the caller's cancel and progress (calling thread only). */
static int should_stop(const mrs_sweep *s, const mrs_sweep_options *o, size_t resumed,
                       const tally *t)
{
    if (o->cancel && o->cancel(o->cancel_user))
        return 1;
    mrs_progress_info info = {0};
    info.done = resumed + t->done;
    info.total = s->n_cases;
    info.fraction = s->n_cases ? (double)info.done / (double)s->n_cases : 1.0;
    info.stage = "sweep";
    info.value = NAN; /* (the failed cases are in the outcomes) */
    info.reference = NAN;
    return mrs_progress_report_info(&o->progress, &info) != 0;
}

static mrs_status run_local(const mrs_sweep *s, const mrs_sweep_options *o, sw_pool *pool,
                            const size_t *todo, size_t n_todo, mrs_sweep_outcome *out,
                            size_t resumed)
{
    size_t next = 0, collected = 0;
    tally t = {0, 0};
    int stopping = 0;
    double last = 0.0;
    while (collected < n_todo) {
        while (!stopping && next < n_todo && sw_pool_idle(pool) > 0)
            sw_pool_submit(pool, todo[next++]);
        size_t i;
        mrs_sweep_outcome oc;
        if (sw_pool_next_done(pool, 0.05, &i, &oc)) {
            record(out, i, &oc, &t);
            collected++;
            /* the caller's stop after every case (cases of a few ms finish
             * many to one 50 ms tick); the progress report stays on the tick */
            if (!stopping && o->cancel && o->cancel(o->cancel_user)) {
                stopping = 1;
                sw_pool_stop(pool);
            }
        }
        double now = mrs_clock_seconds();
        if (!stopping && now - last >= 0.05) {
            last = now;
            if (should_stop(s, o, resumed, &t)) {
                stopping = 1;
                sw_pool_stop(pool);
            }
        }
        if (stopping && sw_pool_busy(pool) == 0)
            break;
    }
    /* pending: what was never handed out; a stop also makes running cases pending */
    if (!stopping)
        (void)should_stop(s, o, resumed, &t);
    return stopping ? MRS_EINTERRUPTED : MRS_OK;
}

/* The CPUs this process may run on (taskset, cgroups, a launcher's binding),
 * else the online ones. */
static unsigned usable_cpus(void)
{
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0)
        return (unsigned)CPU_COUNT(&set);
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 && n < 1024 ? (unsigned)n : 1;
}

unsigned mrs_sweep_usable_cpus(void) { return usable_cpus(); }

static void count(const mrs_sweep *s, const mrs_sweep_outcome *out, mrs_sweep_report *rep)
{
    rep->ok = rep->failed = rep->pending = rep->ran = 0;
    for (size_t i = 0; i < s->n_cases; i++) {
        rep->ok += out[i].status == MRS_SWEEP_OK;
        rep->failed += out[i].status == MRS_SWEEP_FAILED;
        rep->pending += out[i].status == MRS_SWEEP_PENDING;
        rep->ran += out[i].status != MRS_SWEEP_PENDING && !out[i].resumed;
    }
}

/* Rank 0 (or the only process) prepares; under MPI the others learn how. */
static mrs_status begin(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                        int root, int *lock_fd, mrs_sweep_outcome *out, size_t *todo,
                        size_t *n_todo, mrs_sweep_report *rep, mrs_error *err)
{
    mrs_status st = root ? prepare(s, dir, o, lock_fd, out, todo, n_todo, rep, err) : MRS_OK;
    if (o->mpi)
        st = sw_mpi_share_status(st, err);
    return st;
}

mrs_status mrs_sweep_execute(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                             mrs_sweep_outcome *outcomes, mrs_sweep_report *rep,
                             mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_sweep_report r;
    memset(&r, 0, sizeof r);
    mrs_sweep_options def;
    mrs_sweep_options_default(&def);
    if (!o)
        o = &def;
    if (rep)
        *rep = r;
    if (!s || !dir || !dir[0])
        return mrs_error_set(err, MRS_EINVAL, "sweep: no study or no folder");
    if (o->mpi && !mrs_sweep_mpi_available())
        return mrs_error_set(err, MRS_EUNSUPPORTED, "sweep: this build has no MPI");
    const double t0 = mrs_clock_seconds();
    const int root = !o->mpi || sw_mpi_rank() == 0;
    unsigned jobs = o->jobs ? o->jobs : o->mpi ? 1 : usable_cpus();
    if (jobs > 1024)
        return mrs_error_set(err, MRS_EINVAL, "sweep: %u worker threads (at most 1024)", jobs);
    r.is_root = root;
    r.cases = s->n_cases;
    mrs_sweep_outcome *out = mrs_calloc(s->n_cases ? s->n_cases : 1, sizeof *out);
    size_t *todo = mrs_calloc(s->n_cases ? s->n_cases : 1, sizeof *todo);
    size_t n_todo = 0;
    int lock_fd = -1;
    mrs_status st = out && todo ? MRS_OK : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (!st)
        st = begin(s, dir, o, root, &lock_fd, out, todo, &n_todo, &r, err);
    sw_pool *pool = NULL;
    if (!o->mpi && jobs > n_todo) /* no thread without a case */
        jobs = n_todo ? (unsigned)n_todo : 1;
    if (!st && (n_todo || o->mpi) && !(o->mpi && o->gather_only)) {
        pool = sw_pool_create(s, dir, &o->output, jobs, err);
        st = pool ? MRS_OK : err->code;
    }
    mrs_status run = MRS_OK;
    const double t_run = mrs_clock_seconds();
    if (!st && pool)
        run = o->mpi ? sw_mpi_dispatch(s, dir, o, pool, todo, n_todo, out, &r, err)
                     : run_local(s, o, pool, todo, n_todo, out, r.resumed);
    r.run_s = mrs_clock_seconds() - t_run;
    sw_pool_destroy(pool);
    r.processes = o->mpi ? (unsigned)sw_mpi_size() : 1;
    if (!o->mpi)
        r.workers = jobs;
    if (!st && run != MRS_OK && run != MRS_EINTERRUPTED)
        st = run;
    if (!st && root) {
        count(s, out, &r);
        r.elapsed_s = mrs_clock_seconds() - t0;
        const double t_res = mrs_clock_seconds();
        st = sw_write_results(s, dir, out, o, &r, run == MRS_OK, &r.band_groups, err);
        r.results_s = mrs_clock_seconds() - t_res;
        if (!st)
            st = run;
        if (outcomes)
            memcpy(outcomes, out, s->n_cases * sizeof *out);
    } else if (!st) {
        st = run;
    }
    r.elapsed_s = mrs_clock_seconds() - t0;
    if (lock_fd >= 0)
        close(lock_fd);
    mrs_free(todo);
    mrs_free(out);
    if (rep)
        *rep = r;
    return st;
}
