/* ISO 2631-1 Wk weighting (SPEC §10) and the bilinear sections the
 * controllers' estimators also use. */
#include <complex.h>
#include <math.h>

#include "control_internal.h"
#include "mrsusp/alloc.h"

void ctl_biquad_bilinear(ctl_biquad *q, double B2, double B1, double B0, double A2, double A1,
                         double A0, double fs)
{
    /* s = K (1 − z⁻¹)/(1 + z⁻¹): multiply through by (1 + z⁻¹)². */
    const double K = 2.0 * fs, K2 = K * K;
    const double n0 = B2 * K2 + B1 * K + B0, n1 = 2.0 * (B0 - B2 * K2),
                 n2 = B2 * K2 - B1 * K + B0;
    const double d0 = A2 * K2 + A1 * K + A0, d1 = 2.0 * (A0 - A2 * K2),
                 d2 = A2 * K2 - A1 * K + A0;
    q->b0 = n0 / d0;
    q->b1 = n1 / d0;
    q->b2 = n2 / d0;
    q->a1 = d1 / d0;
    q->a2 = d2 / d0;
    q->z1 = q->z2 = 0.0;
}

double complex ctl_biquad_response(const ctl_biquad *q, double f, double fs)
{
    const double complex z1 = cexp(-I * 2.0 * MRS_PI * f / fs), z2 = z1 * z1;
    return (q->b0 + q->b1 * z1 + q->b2 * z2) / (1.0 + q->a1 * z1 + q->a2 * z2);
}

/* The Wk parameters of ISO 2631-1 (SPEC §10). */
static const double WK_F1 = 0.4, WK_F2 = 100.0, WK_F3 = 12.5, WK_F4 = 12.5, WK_Q4 = 0.63,
                    WK_F5 = 2.37, WK_Q5 = 0.91, WK_F6 = 3.35, WK_Q6 = 0.91;

double mrs_wk_magnitude(double f_hz)
{
    const double complex s = I * 2.0 * MRS_PI * f_hz;
    const double w1 = 2 * MRS_PI * WK_F1, w2 = 2 * MRS_PI * WK_F2, w3 = 2 * MRS_PI * WK_F3,
                 w4 = 2 * MRS_PI * WK_F4, w5 = 2 * MRS_PI * WK_F5, w6 = 2 * MRS_PI * WK_F6;
    const double complex hh = s * s / (s * s + sqrt(2.0) * w1 * s + w1 * w1);
    const double complex hl = w2 * w2 / (s * s + sqrt(2.0) * w2 * s + w2 * w2);
    const double complex ht = (1.0 + s / w3) / (1.0 + s / (WK_Q4 * w4) + s * s / (w4 * w4));
    const double complex hs =
        (s * s + w5 * s / WK_Q5 + w5 * w5) / (s * s + w6 * s / WK_Q6 + w6 * w6);
    return cabs(hh * hl * ht * hs);
}

struct mrs_wk_filter {
    double fs;
    ctl_biquad q[4];
};

mrs_wk_filter *mrs_wk_filter_create(double fs, mrs_error *err)
{
    if (!(fs >= 400.0 && fs <= 1e6)) {
        mrs_error_set(err, MRS_EINVAL, "Wk filter: sample rate %g Hz outside [400, 1e6]", fs);
        return NULL;
    }
    mrs_wk_filter *w = mrs_calloc(1, sizeof *w);
    if (!w) {
        mrs_error_set(err, MRS_ENOMEM, "Wk filter: out of memory");
        return NULL;
    }
    const double w1 = 2 * MRS_PI * WK_F1, w2 = 2 * MRS_PI * WK_F2, w3 = 2 * MRS_PI * WK_F3,
                 w4 = 2 * MRS_PI * WK_F4, w5 = 2 * MRS_PI * WK_F5, w6 = 2 * MRS_PI * WK_F6;
    w->fs = fs;
    /* band limiting: high-pass s²/(s² + √2 ω1 s + ω1²), low-pass ω2²/(s² + √2 ω2 s + ω2²) */
    ctl_biquad_bilinear(&w->q[0], 1, 0, 0, 1, sqrt(2.0) * w1, w1 * w1, fs);
    ctl_biquad_bilinear(&w->q[1], 0, 0, w2 * w2, 1, sqrt(2.0) * w2, w2 * w2, fs);
    /* acceleration–velocity transition (1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²) */
    ctl_biquad_bilinear(&w->q[2], 0, 1.0 / w3, 1, 1.0 / (w4 * w4), 1.0 / (WK_Q4 * w4), 1, fs);
    /* upward step (s² + ω5 s/Q5 + ω5²)/(s² + ω6 s/Q6 + ω6²) */
    ctl_biquad_bilinear(&w->q[3], 1, w5 / WK_Q5, w5 * w5, 1, w6 / WK_Q6, w6 * w6, fs);
    return w;
}

void mrs_wk_filter_destroy(mrs_wk_filter *w) { mrs_free(w); }

void mrs_wk_filter_reset(mrs_wk_filter *w)
{
    if (!w)
        return;
    for (int k = 0; k < 4; k++)
        ctl_biquad_reset(&w->q[k]);
}

double mrs_wk_filter_step(mrs_wk_filter *w, double x)
{
    for (int k = 0; k < 4; k++)
        x = ctl_biquad_step(&w->q[k], x);
    return x;
}

double complex mrs_wk_filter_response(const mrs_wk_filter *w, double f_hz)
{
    double complex h = 1.0;
    for (int k = 0; k < 4; k++)
        h *= ctl_biquad_response(&w->q[k], f_hz, w->fs);
    return h;
}

mrs_status mrs_wk_rms(const double *x, size_t n, double fs, size_t skip, double *rms,
                      mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!x || !rms)
        return mrs_error_set(err, MRS_EINVAL, "Wk RMS: NULL argument");
    if (skip >= n)
        return mrs_error_set(err, MRS_ESHORT, "Wk RMS: nothing after the first %zu of %zu samples",
                             skip, n);
    mrs_wk_filter *w = mrs_wk_filter_create(fs, err);
    if (!w)
        return err->code;
    double s = 0.0;
    for (size_t i = 0; i < n; i++) {
        const double y = mrs_wk_filter_step(w, x[i]);
        if (i >= skip)
            s += y * y;
    }
    mrs_wk_filter_destroy(w);
    *rms = sqrt(s / (double)(n - skip));
    if (!isfinite(*rms))
        return mrs_error_set(err, MRS_ENUMERIC, "Wk RMS: the signal is not finite");
    return MRS_OK;
}
