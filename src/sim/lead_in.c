/* The lead-in of a given road: what the road was doing when the recording
 * began, continued backwards, so the simulated car meets the recording's
 * first sample already moving with it (the fit and the replay of measured
 * recordings, issue 14). */
#include "lead_in.h"

#include <math.h>

#include "mrsusp/core.h"

/* Angular frequency of z over its first n samples from the mean-crossings
 * (half periods): 0 when fewer than two are found. */
static double crossing_frequency(const double *z, size_t n, double fs)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        m += z[i];
    m /= (double)n;
    double first = -1.0, last = -1.0;
    size_t count = 0;
    for (size_t i = 1; i < n; i++) {
        const double a = z[i - 1] - m, b = z[i] - m;
        if ((a < 0.0) != (b < 0.0) && a != b) {
            const double t = ((double)(i - 1) + a / (a - b)) / fs; /* linear interpolation */
            if (first < 0.0)
                first = t;
            last = t;
            count++;
        }
    }
    if (count < 3 || !(last > first))
        return 0.0;
    return MRS_PI * (double)(count - 1) / (last - first);
}

void sim_lead_in_fit(const double *z, const double *f, size_t n, double fs, double T,
                     sim_lead_in *L)
{
    L->c = n ? z[0] : 0.0;
    L->a = L->b = L->w = 0.0;
    L->T = T;
    if (n < 4)
        return;
    /* the span: 1 s, or 4 periods of the first sample's frequency if longer */
    double w = f ? 2.0 * MRS_PI * f[0] : 0.0;
    size_t span = (size_t)fmin((double)n, fs);
    if (!(w > 0.0))
        w = crossing_frequency(z, span, fs);
    if (w > 0.0)
        span = (size_t)fmin((double)n, fmax((double)span, ceil(4.0 * 2.0 * MRS_PI / w * fs)));
    /* least squares of z ≈ c + a cos wt + b sin wt (normal equations, 3×3) */
    double A[3][3] = {{0}}, r[3] = {0};
    for (size_t i = 0; i < span; i++) {
        const double t = (double)i / fs, g[3] = {1.0, cos(w * t), sin(w * t)};
        for (int j = 0; j < 3; j++) {
            r[j] += g[j] * z[i];
            for (int k = 0; k < 3; k++)
                A[j][k] += g[j] * g[k];
        }
    }
    if (!(w > 0.0)) {
        L->c = r[0] / A[0][0];
        return;
    }
    /* Gaussian elimination with partial pivoting; a singular system (a span
     * shorter than a period) keeps the mean only */
    int piv[3] = {0, 1, 2};
    for (int c = 0; c < 3; c++) {
        int best = c;
        for (int q = c + 1; q < 3; q++)
            if (fabs(A[piv[q]][c]) > fabs(A[piv[best]][c]))
                best = q;
        const int tmp = piv[c];
        piv[c] = piv[best];
        piv[best] = tmp;
        const double d = A[piv[c]][c];
        if (!(fabs(d) > 1e-12 * A[0][0])) {
            L->c = r[0] / A[0][0];
            return;
        }
        for (int q = c + 1; q < 3; q++) {
            const double m = A[piv[q]][c] / d;
            for (int k = c; k < 3; k++)
                A[piv[q]][k] -= m * A[piv[c]][k];
            r[piv[q]] -= m * r[piv[c]];
        }
    }
    double x[3];
    for (int c = 2; c >= 0; c--) {
        double s = r[piv[c]];
        for (int k = c + 1; k < 3; k++)
            s -= A[piv[c]][k] * x[k];
        x[c] = s / A[piv[c]][c];
    }
    L->c = x[0];
    L->a = x[1];
    L->b = x[2];
    L->w = w;
}

void sim_lead_in_at(const sim_lead_in *L, double t, double *z, double *v)
{
    /* raised-cosine window 0 → 1 over [−T, −T/2], 1 after */
    const double h = 0.5 * L->T, u = t + L->T;
    double g = 1.0, dg = 0.0;
    if (h > 0.0 && u < h) {
        const double x = fmax(0.0, u) / h;
        g = 0.5 - 0.5 * cos(MRS_PI * x);
        dg = u > 0.0 ? 0.5 * MRS_PI / h * sin(MRS_PI * x) : 0.0;
    }
    const double cw = cos(L->w * t), sw = sin(L->w * t);
    const double s = L->c + L->a * cw + L->b * sw;
    const double ds = L->w * (L->b * cw - L->a * sw);
    *z = g * s;
    *v = dg * s + g * ds;
}
