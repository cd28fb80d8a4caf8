/* The MPI mode (built when CMake finds MPI: MRS_HAVE_MPI). Rank 0 hands the
 * cases out one at a time to whoever asks (cases differ in length), its own
 * worker threads included, and gathers the outcomes; every other rank asks
 * for as many cases as it has idle threads and reports each outcome. Only
 * the calling thread of each rank talks to MPI (MPI_THREAD_FUNNELED). A case
 * that fails is an outcome like any other; a rank that dies takes the job
 * with it (mpirun ends it), and the rerun finishes the rest.
 *
 * Messages (MPI_BYTE payloads, tags below):
 *   REQUEST  rank r -> 0: one idle thread
 *   ASSIGN   0 -> r: a case index, or -1 (no more cases)
 *   RESULT   r -> 0: the case index and its outcome
 *   BYE      r -> 0: r's thread count; r has nothing more to say */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/io.h"
#include "sweep_internal.h"

#ifdef MRS_HAVE_MPI
#include <mpi.h>

enum { TAG_REQUEST = 1, TAG_ASSIGN, TAG_RESULT, TAG_BYE, TAG_STATUS };

typedef struct result_msg {
    long index;
    int status, code, resumed;
    double time_s;
    char worker[64];
    char message[MRS_ERROR_MSG_SIZE];
} result_msg;

static int mpi_up(void)
{
    int ini = 0, fin = 0;
    MPI_Initialized(&ini);
    MPI_Finalized(&fin);
    return ini && !fin;
}

int mrs_sweep_mpi_available(void) { return 1; }

mrs_status mrs_sweep_mpi_begin(int *rank, int *size, mrs_error *err)
{
    if (!mpi_up()) {
        int provided = 0;
        if (MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
            return mrs_error_set(err, MRS_EIO, "sweep: MPI_Init_thread failed");
    }
    /* errors come back as codes: the library never aborts the process */
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    if (rank)
        MPI_Comm_rank(MPI_COMM_WORLD, rank);
    if (size)
        MPI_Comm_size(MPI_COMM_WORLD, size);
    return MRS_OK;
}

void mrs_sweep_mpi_end(void)
{
    if (mpi_up())
        MPI_Finalize();
}

int sw_mpi_rank(void)
{
    int r = 0;
    if (mpi_up())
        MPI_Comm_rank(MPI_COMM_WORLD, &r);
    return r;
}

int sw_mpi_size(void)
{
    int n = 1;
    if (mpi_up())
        MPI_Comm_size(MPI_COMM_WORLD, &n);
    return n;
}

mrs_status sw_mpi_share_status(mrs_status st, mrs_error *err)
{
    struct {
        int code;
        char msg[MRS_ERROR_MSG_SIZE];
    } b;
    memset(&b, 0, sizeof b);
    b.code = (int)st;
    if (st && err)
        memcpy(b.msg, err->msg, sizeof b.msg);
    if (MPI_Bcast(&b, (int)sizeof b, MPI_BYTE, 0, MPI_COMM_WORLD) != MPI_SUCCESS)
        return mrs_error_set(err, MRS_EIO, "sweep: MPI_Bcast failed");
    if (b.code && sw_mpi_rank() != 0)
        mrs_error_set(err, (mrs_status)b.code, "%s", b.msg);
    return (mrs_status)b.code;
}

/* Sleep between polls: 50 µs after activity, doubling to 0.5 ms when idle.
 * A blocking receive would spin a core (OpenMPI polls), which the workers
 * need; 0.5 ms bounds a case's hand-out round trip to about 1 ms (2000
 * probes a second cost the rank's main thread well under 1 % of a core). */
typedef struct backoff {
    double wait;
} backoff;

static double backoff_next(backoff *b, int active)
{
    b->wait = active ? 5e-5 : fmin(b->wait * 2.0, 5e-4);
    return b->wait;
}

static int stop_asked(const mrs_sweep_options *o)
{
    return o->cancel && o->cancel(o->cancel_user);
}

static mrs_status send_bytes(const void *buf, size_t n, int to, int tag, mrs_error *err)
{
    if (MPI_Send(buf, (int)n, MPI_BYTE, to, tag, MPI_COMM_WORLD) != MPI_SUCCESS)
        return mrs_error_set(err, MRS_EIO, "sweep: MPI_Send to rank %d failed", to);
    return MRS_OK;
}

static void to_msg(size_t i, const mrs_sweep_outcome *o, result_msg *m)
{
    memset(m, 0, sizeof *m);
    m->index = (long)i;
    m->status = (int)o->status;
    m->code = (int)o->code;
    m->time_s = o->time_s;
    memcpy(m->worker, o->worker, sizeof m->worker);
    memcpy(m->message, o->message, sizeof m->message);
}

static void from_msg(const result_msg *m, mrs_sweep_outcome *o)
{
    memset(o, 0, sizeof *o);
    o->status = (mrs_sweep_status)m->status;
    o->code = (mrs_status)m->code;
    o->time_s = m->time_s;
    memcpy(o->worker, m->worker, sizeof o->worker);
    o->worker[sizeof o->worker - 1] = '\0';
    memcpy(o->message, m->message, sizeof o->message);
    o->message[sizeof o->message - 1] = '\0';
}

/* ---- a worker rank ---------------------------------------------------------------- */

static mrs_status worker_rank(const mrs_sweep_options *o, sw_pool *pool, unsigned jobs,
                              mrs_error *err)
{
    unsigned asked = 0;
    int no_more = 0, stopping = 0;
    backoff bo = {5e-5};
    mrs_status st = MRS_OK;
    double last = 0.0;
    while (!st) {
        int active = 0;
        while (!no_more && !stopping && asked < sw_pool_idle(pool) && !st) {
            int one = 1;
            st = send_bytes(&one, sizeof one, 0, TAG_REQUEST, err);
            asked++;
            active = 1;
        }
        int flag = 0;
        MPI_Status ms;
        while (!st && MPI_Iprobe(0, TAG_ASSIGN, MPI_COMM_WORLD, &flag, &ms) == MPI_SUCCESS &&
               flag) {
            long idx = -1;
            MPI_Recv(&idx, 1, MPI_LONG, 0, TAG_ASSIGN, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            asked--;
            active = 1;
            if (idx >= 0)
                sw_pool_submit(pool, (size_t)idx); /* a stopped pool makes it pending */
            else
                no_more = 1;
        }
        size_t i;
        mrs_sweep_outcome oc;
        while (!st && sw_pool_next_done(pool, 0.0, &i, &oc)) {
            result_msg m;
            to_msg(i, &oc, &m);
            st = send_bytes(&m, sizeof m, 0, TAG_RESULT, err);
            active = 1;
        }
        if (st)
            break;
        if ((no_more || stopping) && asked == 0 && sw_pool_busy(pool) == 0) {
            int n = (int)jobs;
            st = send_bytes(&n, sizeof n, 0, TAG_BYE, err);
            break;
        }
        double now = mrs_clock_seconds();
        if (!stopping && now - last > 0.05) {
            last = now;
            if (stop_asked(o)) {
                stopping = 1;
                sw_pool_stop(pool);
            }
        }
        if (sw_pool_next_done(pool, backoff_next(&bo, active), &i, &oc)) {
            result_msg m;
            to_msg(i, &oc, &m);
            st = send_bytes(&m, sizeof m, 0, TAG_RESULT, err);
        }
    }
    if (!st && stopping)
        st = MRS_EINTERRUPTED;
    return st;
}

/* ---- rank 0 -------------------------------------------------------------------------- */

typedef struct root_state {
    const size_t *todo;
    size_t n_todo, next, received;
    int byes, stopping;
    unsigned workers;
    mrs_sweep_outcome *out;
} root_state;

static mrs_status root_messages(root_state *r, int *active, mrs_error *err)
{
    int flag = 0;
    MPI_Status ms;
    while (MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &ms) == MPI_SUCCESS &&
           flag) {
        *active = 1;
        const int from = ms.MPI_SOURCE;
        if (ms.MPI_TAG == TAG_REQUEST) {
            int one;
            MPI_Recv(&one, (int)sizeof one, MPI_BYTE, from, TAG_REQUEST, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE);
            long idx = !r->stopping && r->next < r->n_todo ? (long)r->todo[r->next++] : -1;
            if (MPI_Send(&idx, 1, MPI_LONG, from, TAG_ASSIGN, MPI_COMM_WORLD) != MPI_SUCCESS)
                return mrs_error_set(err, MRS_EIO, "sweep: MPI_Send to rank %d failed", from);
        } else if (ms.MPI_TAG == TAG_RESULT) {
            result_msg m;
            MPI_Recv(&m, (int)sizeof m, MPI_BYTE, from, TAG_RESULT, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE);
            if (m.index >= 0)
                from_msg(&m, &r->out[m.index]);
            r->received++;
        } else if (ms.MPI_TAG == TAG_BYE) {
            int n = 0;
            MPI_Recv(&n, (int)sizeof n, MPI_BYTE, from, TAG_BYE, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE);
            r->workers += (unsigned)n;
            r->byes++;
        } else {
            char junk[8];
            MPI_Recv(junk, (int)sizeof junk, MPI_BYTE, from, ms.MPI_TAG, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE);
        }
    }
    return MRS_OK;
}

static mrs_status root_rank(const mrs_sweep_options *o, sw_pool *pool, unsigned jobs,
                            root_state *r, mrs_error *err)
{
    const int others = sw_mpi_size() - 1;
    backoff bo = {5e-5};
    double last = 0.0;
    mrs_status st = MRS_OK;
    r->workers = jobs;
    while (!st && (r->received < r->n_todo || r->byes < others || sw_pool_busy(pool))) {
        int active = 0;
        while (!r->stopping && r->next < r->n_todo && sw_pool_idle(pool) > 0) {
            sw_pool_submit(pool, r->todo[r->next++]);
            active = 1;
        }
        size_t i;
        mrs_sweep_outcome oc;
        while (sw_pool_next_done(pool, 0.0, &i, &oc)) {
            r->out[i] = oc;
            r->received++;
            active = 1;
        }
        st = root_messages(r, &active, err);
        double now = mrs_clock_seconds();
        if (!r->stopping && now - last > 0.05) {
            last = now;
            if (stop_asked(o)) {
                r->stopping = 1;
                sw_pool_stop(pool);
            }
        }
        /* after a stop the cases never handed out are pending: they count as received */
        if (r->stopping && r->next < r->n_todo) {
            r->received += r->n_todo - r->next;
            r->next = r->n_todo;
        }
        if (!st && sw_pool_next_done(pool, backoff_next(&bo, active), &i, &oc)) {
            r->out[i] = oc;
            r->received++;
        }
    }
    if (!st && r->stopping)
        st = MRS_EINTERRUPTED;
    return st;
}

mrs_status sw_mpi_dispatch(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                           sw_pool *pool, const size_t *todo, size_t n_todo,
                           mrs_sweep_outcome *out, mrs_sweep_report *rep, mrs_error *err)
{
    (void)s;
    (void)dir;
    unsigned jobs = sw_pool_idle(pool);
    if (sw_mpi_rank() != 0)
        return worker_rank(o, pool, jobs, err);
    root_state r;
    memset(&r, 0, sizeof r);
    r.todo = todo;
    r.n_todo = n_todo;
    r.out = out;
    mrs_status st = root_rank(o, pool, jobs, &r, err);
    rep->workers = r.workers;
    return st;
}

#else /* no MPI in this build */

int mrs_sweep_mpi_available(void) { return 0; }

mrs_status mrs_sweep_mpi_begin(int *rank, int *size, mrs_error *err)
{
    if (rank)
        *rank = 0;
    if (size)
        *size = 1;
    return mrs_error_set(err, MRS_EUNSUPPORTED,
                         "sweep: this build has no MPI (install OpenMPI, libopenmpi-dev, and "
                         "build again)");
}

void mrs_sweep_mpi_end(void) {}
int sw_mpi_rank(void) { return 0; }
int sw_mpi_size(void) { return 1; }

mrs_status sw_mpi_share_status(mrs_status st, mrs_error *err)
{
    (void)err;
    return st;
}

mrs_status sw_mpi_dispatch(const mrs_sweep *s, const char *dir, const mrs_sweep_options *o,
                           sw_pool *pool, const size_t *todo, size_t n_todo,
                           mrs_sweep_outcome *out, mrs_sweep_report *rep, mrs_error *err)
{
    (void)s;
    (void)dir;
    (void)o;
    (void)pool;
    (void)todo;
    (void)n_todo;
    (void)out;
    (void)rep;
    return mrs_error_set(err, MRS_EUNSUPPORTED, "sweep: this build has no MPI");
}

#endif

int mrs_sweep_mpi_launched(void)
{
    static const char *const VARS[] = {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK",
                                       "PMI_SIZE", NULL};
    for (size_t k = 0; VARS[k]; k++)
        if (getenv(VARS[k]))
            return 1;
    return 0;
}
