#include "mrsusp/core.h"

#include <math.h>
#include <string.h>
#include <time.h>

static const char *const CORNER_NAMES[MRS_CORNERS] = {"fr", "fl", "rr", "rl"};

const char *mrs_corner_name(size_t corner)
{
    return corner < MRS_CORNERS ? CORNER_NAMES[corner] : "?";
}

const char *mrs_side_name(size_t side)
{
    return side == 0 ? "r" : side == 1 ? "l" : "?";
}

int mrs_corner_index(const char *name)
{
    for (int k = 0; name && k < MRS_CORNERS; k++)
        if (strcmp(name, CORNER_NAMES[k]) == 0)
            return k;
    return -1;
}

int mrs_all_finite(const double *x, size_t n)
{
    double z0 = 0.0, z1 = 0.0, z2 = 0.0, z3 = 0.0;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) { /* four sums: independent, so they pipeline */
        z0 += x[i] * 0.0;
        z1 += x[i + 1] * 0.0;
        z2 += x[i + 2] * 0.0;
        z3 += x[i + 3] * 0.0;
    }
    for (; i < n; i++)
        z0 += x[i] * 0.0;
    const double z = (z0 + z1) + (z2 + z3);
    return z == z;
}

double mrs_clock_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int mrs_progress_report_info(const mrs_progress *p, const mrs_progress_info *info)
{
    if (!p || !p->fn)
        return 0;
    return p->fn(info, p->user);
}

int mrs_progress_report(const mrs_progress *p, double fraction, const char *stage)
{
    if (!p || !p->fn)
        return 0;
    mrs_progress_info info = {fraction, stage ? stage : "", 0, 0, NAN, NAN};
    return p->fn(&info, p->user);
}

static int part_forward(const mrs_progress_info *info, void *user)
{
    const mrs_progress_part *part = user;
    mrs_progress_info up = *info;
    double f = info->fraction < 0 ? 0 : info->fraction > 1 ? 1 : info->fraction;
    up.fraction = part->base + part->span * f;
    if (part->stage)
        up.stage = part->stage;
    return mrs_progress_report_info(part->parent, &up);
}

const mrs_progress *mrs_progress_part_init(mrs_progress_part *part, const mrs_progress *parent,
                                           double base, double span, const char *stage)
{
    part->progress.fn = part_forward;
    part->progress.user = part;
    part->parent = parent;
    part->base = base;
    part->span = span;
    part->stage = stage;
    return &part->progress;
}
