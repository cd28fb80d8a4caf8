/* Two tasks at once (par2.h). */
#include <pthread.h>

#include "par2.h"

typedef struct run2 {
    void (*task)(void *ctx, int part);
    void *ctx;
} run2;

static void *second(void *arg)
{
    const run2 *r = arg;
    r->task(r->ctx, 1);
    return NULL;
}

void mrs_io_run2(void (*task)(void *ctx, int part), void *ctx)
{
    run2 r = {task, ctx};
    pthread_t t;
    const int threaded = pthread_create(&t, NULL, second, &r) == 0;
    task(ctx, 0);
    if (threaded)
        pthread_join(t, NULL);
    else
        task(ctx, 1);
}
