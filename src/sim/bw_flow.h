/* Private to the sim module: the exact flow of the n = 2 Bouc–Wen state of
 * the MR damper (SPEC §3.6, eqs. 7–8) in the form the fast integrator calls
 * once per corner and step. mrs_bouc_wen_advance_n2 (bouc_wen.h) is the
 * definition; this is the same map without its atanh/atan/tanh calls in the
 * cases a step of 1e-4 s meets (tested against it in test_sim). */
#ifndef MRSUSP_SIM_BW_FLOW_H
#define MRSUSP_SIM_BW_FLOW_H

#include <math.h>

#include "mrsusp/bouc_wen.h"

/*
 * tanh(x) and tan(x) for |x| <= 1 as x·N(y)/D(y), y = ±x²: the 8th convergent
 * of Lambert's continued fraction x/(1 + y/(3 + y/(5 + ...))) (tan: y = −x²),
 * the 5th for |x| <= 1/4 (most steps: θ ≈ λ s v h ≈ v [m/s]). Relative
 * truncation error below 7e-16 over |x| <= 1 and 3e-16 over |x| <= 1/4
 * (checked with 50-digit arithmetic when the coefficients were derived), i.e.
 * rounding level.
 * Returned as numerator x·N and denominator D so that the caller folds the
 * division into its own.
 */
static inline void mrs_sim_lambert8(double x, double y, double *num, double *den)
{
    if (fabs(y) <= 1.0 / 16.0) { /* |x| <= 1/4: the 5th convergent, error < 3e-16 */
        *num = x * ((21.0 * y + 1260.0) * y + 10395.0);
        *den = ((y + 210.0) * y + 4725.0) * y + 10395.0;
        return;
    }
    *num = x * ((((y + 990.0) * y + 135135.0) * y + 4729725.0) * y + 34459425.0);
    *den = (((45.0 * y + 13860.0) * y + 945945.0) * y + 16216200.0) * y + 34459425.0;
}

/*
 * p after the hysteresis angle theta = ∫ λ s v dt (the damper's velocity of
 * one sign over the stretch), for the MR damper's n = 2 Bouc–Wen element with
 * a = 2ε − 1 and r = sqrt(a) (a > 0 for the fast path):
 *  - p θ >= 0 (saturating): p' = tanh(atanh p + θ) = (p + T)/(1 + p T),
 *    T = tanh θ, which also holds for |p| >= 1 (the coth branch);
 *  - p θ < 0 (reversal, a > 0): r p' = tan(atan(r p) + r θ) = (y + τ)/(1 − y τ),
 *    y = r p, τ = tan(r θ), while p keeps its sign.
 * Crossing zero, |θ| or |r θ| > 1, or a <= 0: mrs_bouc_wen_advance_n2 itself.
 */
static inline double mrs_sim_bw_flow(double p, double theta, double a, double r)
{
    if (theta == 0.0)
        return p;
    double num, den;
    if (p * theta >= 0.0) {
        if (fabs(theta) <= 1.0) {
            mrs_sim_lambert8(theta, theta * theta, &num, &den); /* T = num/den */
            return (p * den + num) / (den + p * num);
        }
    } else if (a > 0.0) {
        const double x = r * theta, y = r * p;
        if (fabs(x) <= 1.0) {
            mrs_sim_lambert8(x, -(x * x), &num, &den); /* τ = num/den */
            const double y1 = (y * den + num) / (den - y * num);
            if (y1 * y > 0.0)
                return y1 / r;
        }
    }
    return mrs_bouc_wen_advance_n2(p, theta, a);
}

#endif
