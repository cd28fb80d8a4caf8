/* The active FxLMS on the linearised car (control_study.h): the paper's
 * robustness argument (sec. 4.4: FxLMS converges while the model's phase
 * error stays below 90°) tested with an actuator that can produce any force,
 * so the semi-active constraint does not blur what the adaptation does. */
#include <complex.h>
#include <math.h>
#include <string.h>

#include "control_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/control_study.h"

/* ẋ = A x + B u (row-major, MRS_NX states, 2 inputs). */
static void lin_rhs(const mrs_linear_model *m, const double *x, const double u[2], double *dx)
{
    for (int i = 0; i < MRS_NX; i++) {
        const double *a = m->A + (size_t)i * MRS_NX;
        double s = m->B[i * 2] * u[0] + m->B[i * 2 + 1] * u[1];
        for (int j = 0; j < MRS_NX; j++)
            s += a[j] * x[j];
        dx[i] = s;
    }
}

/* One RK4 step of the linear plant with u held. */
static void lin_step(const mrs_linear_model *m, double *x, const double u[2], double h)
{
    double k1[MRS_NX], k2[MRS_NX], k3[MRS_NX], k4[MRS_NX], y[MRS_NX];
    lin_rhs(m, x, u, k1);
    for (int i = 0; i < MRS_NX; i++)
        y[i] = x[i] + 0.5 * h * k1[i];
    lin_rhs(m, y, u, k2);
    for (int i = 0; i < MRS_NX; i++)
        y[i] = x[i] + 0.5 * h * k2[i];
    lin_rhs(m, y, u, k3);
    for (int i = 0; i < MRS_NX; i++)
        y[i] = x[i] + h * k3[i];
    lin_rhs(m, y, u, k4);
    for (int i = 0; i < MRS_NX; i++)
        x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

static double lin_output(const mrs_linear_model *m, const double *x, const double u[2])
{
    double y = m->D[0] * u[0] + m->D[1] * u[1];
    for (int j = 0; j < MRS_NX; j++)
        y += m->C[j] * x[j];
    return y;
}

mrs_status mrs_control_run_linear(const mrs_linear_model *plant, const mrs_controller_config *cc,
                                  double f0, double duration, mrs_control_linear_run *out,
                                  mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!plant || !cc || !out)
        return mrs_error_set(err, MRS_EINVAL, "linearised-car run: NULL argument");
    if (!(f0 > 0.0 && f0 < 0.25 * cc->fs) || !(duration >= 1.0 && duration <= 600.0))
        return mrs_error_set(err, MRS_EINVAL,
                             "linearised-car run: fundamental %g Hz (needs (0, fs/4)) or "
                             "duration %g s (needs [1, 600])",
                             f0, duration);
    mrs_controller_config c = *cc;
    c.active = 1;
    mrs_controller *ctl = mrs_controller_create(mrs_controller_fxlms, &c, err);
    if (!ctl)
        return err->code;
    enum { SUB = 20 };
    const double T = 1.0 / c.fs, h = T / SUB;
    const size_t n = (size_t)llround(duration * c.fs), tail = n / 4;
    double x[MRS_NX] = {0}, u[2] = {0.0, 0.0}, e_max = 0.0, d_max = 0.0;
    double complex acc_e = 0.0, acc_d = 0.0;
    mrs_status st = MRS_OK;
    for (size_t i = 0; i < n && !st; i++) {
        const double t = (double)i * T, w = 2.0 * MRS_PI * f0;
        const double d = cos(w * t + 0.3) + 0.3 * cos(2.0 * w * t + 1.1) +
                         0.1 * cos(3.0 * w * t - 0.4);
        const double e = d + lin_output(plant, x, u);
        if (!isfinite(e) || fabs(e) > 1e6) {
            e_max = INFINITY;
            break;
        }
        if (i + tail >= n) {
            acc_e += e * cexp(-I * w * t);
            acc_d += d * cexp(-I * w * t);
            e_max = fmax(e_max, fabs(e));
            d_max = fmax(d_max, fabs(d));
        }
        mrs_control_input in;
        memset(&in, 0, sizeof in);
        in.t = t;
        in.a_sf = e;
        in.f_exc[0] = in.f_exc[1] = f0;
        mrs_control_output o;
        if (mrs_controller_step(ctl, &in, &o) != MRS_OK) {
            st = mrs_error_set(err, MRS_ENUMERIC, "linearised-car run: non-finite error at "
                               "t = %.3f s", t);
            break;
        }
        u[0] = o.F_des[0]; /* held over the next period (zero-order hold): it shows in */
        u[1] = o.F_des[1]; /* the error from the next sample on, as on the car */
        for (int s = 0; s < SUB; s++)
            lin_step(plant, x, u, h);
    }
    mrs_controller_destroy(ctl);
    if (st)
        return st;
    if (!out->name[0])
        snprintf(out->name, sizeof out->name, "linear");
    out->attenuation_db = isfinite(e_max) && cabs(acc_d) > 0.0
                              ? 20.0 * log10(fmax(cabs(acc_e), 1e-300) / cabs(acc_d))
                              : INFINITY;
    out->converged = isfinite(e_max) && e_max <= 2.0 * d_max && out->attenuation_db < -10.0;
    return MRS_OK;
}
