/* Resonances and anti-resonances: the one extremum finder (dsp.h). */
#include <math.h>
#include <string.h>

#include "mrsusp/dsp.h"

/* Vertex of the parabola through three points (x1 the middle one), clamped
 * to [x0, x2]. */
static double parabola_vertex(double x0, double y0, double x1, double y1, double x2, double y2)
{
    double a = (x1 - x0) * (y1 - y2), b = (x1 - x2) * (y1 - y0);
    double den = a - b;
    if (!(fabs(den) > 0.0))
        return x1;
    double x = x1 - 0.5 * ((x1 - x0) * a - (x1 - x2) * b) / den;
    if (!(x >= x0))
        x = x0;
    if (!(x <= x2))
        x = x2;
    return x;
}

typedef struct curve {
    const double *f, *y;
    const unsigned char *use;
    size_t n;
    double lo, hi;
    int sign;
    int ascending; /* f non-decreasing: no usable bin beyond the first outside [lo, hi] */
} curve;

static int usable(const curve *c, size_t k)
{
    return (!c->use || c->use[k]) && c->f[k] >= c->lo && c->f[k] <= c->hi && c->y[k] > 0.0 &&
           isfinite(c->y[k]);
}

/* Level in dB; minima are searched as maxima of −dB. */
static double level(const curve *c, size_t k)
{
    return (c->sign < 0 ? -20.0 : 20.0) * log10(c->y[k]);
}

/* Topographic prominence of the local maximum at @p k (level v). */
static double prominence(const curve *c, size_t k, double v)
{
    double lmin = v, rmin = v;
    for (size_t j = k; j-- > 0;) {
        if (c->ascending && c->f[j] < c->lo)
            break; /* the rest is below the range: not usable, as the scan would find */
        if (!usable(c, j))
            continue;
        double w = level(c, j);
        if (w > v)
            break;
        if (w < lmin)
            lmin = w;
    }
    for (size_t j = k + 1; j < c->n; j++) {
        if (c->ascending && c->f[j] > c->hi)
            break;
        if (!usable(c, j))
            continue;
        double w = level(c, j);
        if (w > v)
            break;
        if (w < rmin)
            rmin = w;
    }
    return v - (lmin > rmin ? lmin : rmin);
}

/* Keep @p e among the @p max most prominent of out[0..*kept), in f order. */
static void keep_prominent(mrs_extremum *out, size_t max, size_t *kept, const mrs_extremum *e)
{
    if (max == 0)
        return; /* counting only */
    if (*kept < max) {
        out[(*kept)++] = *e;
        return;
    }
    size_t w = 0;
    for (size_t k = 1; k < max; k++)
        if (out[k].prominence_db < out[w].prominence_db)
            w = k;
    if (e->prominence_db > out[w].prominence_db) {
        memmove(&out[w], &out[w + 1], (max - w - 1) * sizeof *out);
        out[max - 1] = *e;
    }
}

size_t mrs_find_extrema(const double *f, const double *y, const unsigned char *use, size_t n,
                        double lo, double hi, int sign, double prominence_db, int refine,
                        mrs_extrema_keep keep, mrs_extremum *out, size_t max)
{
    if (!f || !y || (!out && max))
        return 0;
    int ascending = 1;
    for (size_t k = 1; k < n && ascending; k++)
        ascending = f[k] >= f[k - 1];
    const curve c = {f, y, use, n, lo, hi, sign < 0 ? -1 : 1, ascending};
    size_t found = 0, kept = 0;
    /* Walk the usable bins with a window (prev, cur, next) of usable indices. */
    size_t prev = n, cur = n;
    for (size_t next = 0; next < n; next++) {
        if (!usable(&c, next))
            continue;
        if (prev < n && cur < n) {
            double v = level(&c, cur);
            if (v > level(&c, prev) && v >= level(&c, next)) {
                double prom = prominence(&c, cur, v);
                if (prom >= prominence_db && isfinite(prom)) {
                    mrs_extremum e = {f[cur], y[cur], prom, cur};
                    if (refine)
                        e.f = parabola_vertex(f[prev], level(&c, prev), f[cur], v, f[next],
                                              level(&c, next));
                    if (keep == MRS_EXTREMA_PROMINENT)
                        keep_prominent(out, max, &kept, &e);
                    else if (kept < max)
                        out[kept++] = e;
                    found++;
                }
            }
        }
        prev = cur;
        cur = next;
    }
    return found;
}
