/* Two independent pieces of work on both cores (core.h: mrs_run2). The
 * work is small (the identification's stages take milliseconds), so a
 * thread per pair (tens of microseconds) is cheaper than a pool kept alive
 * between calls; and no thread outlives a call, so a process may fork
 * after using the library (a pool left behind deadlocked such a child). */
#include "mrsusp/core.h"

#include <pthread.h>
#include <stdatomic.h>

typedef struct {
    void (*fn)(void *);
    void *arg;
} par_job;

static atomic_int par_serial;

void mrs_set_single_thread(int on)
{
    atomic_store(&par_serial, on != 0);
}

static void *par_run(void *p)
{
    const par_job *j = p;
    j->fn(j->arg);
    return NULL;
}

void mrs_run2(void (*a)(void *), void *arg_a, void (*b)(void *), void *arg_b)
{
    par_job jb = {b, arg_b};
    pthread_t t;
    const int threaded = !atomic_load(&par_serial) && pthread_create(&t, NULL, par_run, &jb) == 0;
    a(arg_a);
    if (threaded)
        pthread_join(t, NULL);
    else
        b(arg_b); /* no thread: one after the other */
}
