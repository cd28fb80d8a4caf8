/* TEMPORARY stub of the spath filter (see include/mrsusp/spath.h): direct
 * form II transposed; replaced by the real module at merge. */
#include <complex.h>
#include <math.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/spath.h"

struct mrs_spath_filter {
    mrs_spath_model m;
    double z[MRS_SPATH_MAX_TAPS + 1];
    double d[MRS_SPATH_MAX_TAPS + 64];
    size_t dpos;
};

void mrs_spath_response(const mrs_spath_model *m, const double *f_hz, size_t n, double complex *H)
{
    for (size_t k = 0; k < n; k++) {
        double complex zi = cexp(-I * 2.0 * MRS_PI * f_hz[k] / m->fs), num = 0, den = 0, p = 1;
        for (size_t j = 0; j <= m->nb; j++, p *= zi)
            num += m->b[j] * p;
        p = 1;
        for (size_t j = 0; j <= m->na; j++, p *= zi)
            den += (j == 0 ? 1.0 : m->a[j]) * p;
        H[k] = num / den * cpow(zi, m->delay);
    }
}

mrs_spath_filter *mrs_spath_filter_create(const mrs_spath_model *m, mrs_error *err)
{
    mrs_spath_filter *f = mrs_calloc(1, sizeof *f);
    if (!f) {
        mrs_error_set(err, MRS_ENOMEM, "out of memory");
        return NULL;
    }
    f->m = *m;
    return f;
}

double mrs_spath_filter_step(mrs_spath_filter *f, double x)
{
    const mrs_spath_model *m = &f->m;
    /* delay line */
    size_t D = m->delay;
    if (D) {
        f->d[f->dpos] = x;
        size_t r = (f->dpos + 1) % (D + 1);
        x = f->d[r];
        f->dpos = r;
    }
    size_t n = m->nb > m->na ? m->nb : m->na;
    double y = m->b[0] * x + f->z[0];
    for (size_t j = 1; j <= n; j++) {
        double bj = j <= m->nb ? m->b[j] : 0.0, aj = j <= m->na ? m->a[j] : 0.0;
        f->z[j - 1] = bj * x - aj * y + (j < n ? f->z[j] : 0.0);
    }
    return y;
}

void mrs_spath_filter_reset(mrs_spath_filter *f)
{
    mrs_spath_model m = f->m;
    memset(f, 0, sizeof *f);
    f->m = m;
}

void mrs_spath_filter_destroy(mrs_spath_filter *f) { mrs_free(f); }
