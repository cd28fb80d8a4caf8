/* Two tasks at once (par2.h), through the library's one way of running
 * two (mrs_run2, core.h). */
#include "par2.h"

#include "mrsusp/core.h"

typedef struct run2 {
    void (*task)(void *ctx, int part);
    void *ctx;
} run2;

static void part0(void *arg)
{
    const run2 *r = arg;
    r->task(r->ctx, 0);
}

static void part1(void *arg)
{
    const run2 *r = arg;
    r->task(r->ctx, 1);
}

void mrs_io_run2(void (*task)(void *ctx, int part), void *ctx)
{
    run2 r = {task, ctx};
    mrs_run2(part0, &r, part1, &r);
}
