/* The semi-active mapping (SPEC §10): the damper can only choose its current,
 * so a desired force becomes the current whose model force (eqs. 7, 9) is
 * closest to it, and a request that would need energy gets the minimum. */
#include <math.h>
#include <string.h>

#include "control_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/bouc_wen.h"

/* Grid of the current search, and golden-section refinements on the best
 * cell: 28 cells of 0.05 A over 1.4 A, then 0.05·0.618^20 ≈ 3e-6 A. */
enum { SA_GRID = 29, SA_GOLDEN = 20, SA_SUBSTEPS = 16 };

struct mrs_semiactive {
    mrs_params p;
    double dt;           /* controller period [s] */
    double i_min, i_max;
    double p_hat[2];     /* hysteretic state estimates fr, fl */
    double i_last[2];    /* the currents commanded last */
};

mrs_semiactive *mrs_semiactive_create(const mrs_params *p, double fs, double i_min,
                                      double i_max, mrs_error *err)
{
    if (!p) {
        mrs_error_set(err, MRS_EINVAL, "semi-active mapping: NULL parameters");
        return NULL;
    }
    if (mrs_params_validate(p, err) != MRS_OK)
        return NULL;
    if (!(fs >= 10.0 && fs <= 1e5)) {
        mrs_error_set(err, MRS_EINVAL, "semi-active mapping: rate %g Hz outside [10, 1e5]", fs);
        return NULL;
    }
    if (!(i_min >= 0.0 && i_min < i_max && i_max <= p->i_max)) {
        mrs_error_set(err, MRS_EINVAL,
                      "semi-active mapping: currents [%g, %g] A must satisfy 0 <= i_min < "
                      "i_max <= i_max of the damper model (%g A)",
                      i_min, i_max, p->i_max);
        return NULL;
    }
    mrs_semiactive *m = mrs_calloc(1, sizeof *m);
    if (!m) {
        mrs_error_set(err, MRS_ENOMEM, "semi-active mapping: out of memory");
        return NULL;
    }
    m->p = *p;
    m->dt = 1.0 / fs;
    m->i_min = i_min;
    m->i_max = i_max;
    mrs_semiactive_reset(m);
    return m;
}

void mrs_semiactive_destroy(mrs_semiactive *m) { mrs_free(m); }

void mrs_semiactive_reset(mrs_semiactive *m)
{
    if (!m)
        return;
    for (int b = 0; b < 2; b++) {
        m->p_hat[b] = 0.0;
        m->i_last[b] = m->i_min;
    }
}

/* eq. 7 over one period at constant v and the last current: exact for n = 2,
 * RK4 substeps otherwise. */
static void advance(mrs_semiactive *m, size_t b, double v)
{
    mrs_bouc_wen bw;
    mrs_mr_damper_at(&m->p, m->i_last[b], &bw, NULL);
    double p = m->p_hat[b];
    if (m->p.bw_n == 2.0) {
        p = mrs_bouc_wen_advance_n2(p, bw.A * bw.s * v * m->dt, 2.0 * m->p.bw_eps - 1.0);
    } else {
        const double h = m->dt / SA_SUBSTEPS;
        for (int k = 0; k < SA_SUBSTEPS; k++) {
            const double k1 = mrs_bouc_wen_pdot(&bw, p, v);
            const double k2 = mrs_bouc_wen_pdot(&bw, p + 0.5 * h * k1, v);
            const double k3 = mrs_bouc_wen_pdot(&bw, p + 0.5 * h * k2, v);
            const double k4 = mrs_bouc_wen_pdot(&bw, p + h * k3, v);
            p += h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4);
        }
    }
    /* |p| <= 1 on the model's attractor; a non-finite estimate restarts at 0 */
    m->p_hat[b] = isfinite(p) ? p : 0.0;
}

double mrs_semiactive_force(const mrs_semiactive *m, size_t side, double i, double v)
{
    mrs_bouc_wen bw;
    mrs_mr_damper_at(&m->p, i, &bw, NULL);
    return mrs_bouc_wen_force(&bw, m->p_hat[side > 1 ? 1 : side], v);
}

double mrs_semiactive_state(const mrs_semiactive *m, size_t side)
{
    return m->p_hat[side > 1 ? 1 : side];
}

double mrs_semiactive_current(mrs_semiactive *m, size_t side, double F_des, double v)
{
    const size_t b = side > 1 ? 1 : side;
    if (!isfinite(v))
        v = 0.0;
    advance(m, b, v);
    double best = m->i_min;
    /* A force along the velocity would need energy: the softest the damper can be. */
    if (isfinite(F_des) && F_des * v <= 0.0) {
        const double di = (m->i_max - m->i_min) / (SA_GRID - 1);
        double e_best = INFINITY;
        size_t k_best = 0;
        for (size_t k = 0; k < SA_GRID; k++) {
            const double i = m->i_min + di * (double)k;
            const double e = fabs(mrs_semiactive_force(m, b, i, v) - F_des);
            if (e < e_best) {
                e_best = e;
                k_best = k;
            }
        }
        /* golden section on the two cells around the best grid point */
        double lo = m->i_min + di * (double)(k_best ? k_best - 1 : 0);
        double hi = m->i_min + di * (double)(k_best + 1 < SA_GRID ? k_best + 1 : k_best);
        const double g = 0.5 * (sqrt(5.0) - 1.0);
        double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
        double e1 = fabs(mrs_semiactive_force(m, b, x1, v) - F_des);
        double e2 = fabs(mrs_semiactive_force(m, b, x2, v) - F_des);
        for (int it = 0; it < SA_GOLDEN; it++) {
            if (e1 < e2) {
                hi = x2;
                x2 = x1;
                e2 = e1;
                x1 = hi - g * (hi - lo);
                e1 = fabs(mrs_semiactive_force(m, b, x1, v) - F_des);
            } else {
                lo = x1;
                x1 = x2;
                e1 = e2;
                x2 = lo + g * (hi - lo);
                e2 = fabs(mrs_semiactive_force(m, b, x2, v) - F_des);
            }
        }
        const double xm = 0.5 * (lo + hi);
        const double em = fabs(mrs_semiactive_force(m, b, xm, v) - F_des);
        best = em < e_best ? xm : m->i_min + di * (double)k_best;
    }
    if (best < m->i_min)
        best = m->i_min;
    if (best > m->i_max)
        best = m->i_max;
    m->i_last[b] = best;
    return best;
}
