/* Two independent pieces of work on both cores (par_internal.h). The
 * identification's stages are small (milliseconds), so a thread per pair
 * (tens of microseconds) is cheaper than a pool to keep alive between calls
 * of a library that owns no other global state. */
#include "par_internal.h"

#include <pthread.h>
#include <stdatomic.h>

typedef struct {
    void (*fn)(void *);
    void *arg;
} par_job;

static atomic_int par_serial;

void mrs_par_set_serial(int on)
{
    atomic_store(&par_serial, on != 0);
}

static void *par_run(void *p)
{
    const par_job *j = p;
    j->fn(j->arg);
    return NULL;
}

void mrs_par2(void (*a)(void *), void *arg_a, void (*b)(void *), void *arg_b)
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
