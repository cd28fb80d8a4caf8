/**
 * @file bouc_wen.h
 * @brief The Bouc–Wen hysteresis element and the MR damper built on it
 *        (SPEC §3.6, paper eqs. 7–9).
 *
 * General element, at one operating point:
 *
 *     ṗ = −α |v_h| p |p|^(n−1) − β v_h |p|^n + A v_h,    v_h = s · v      (7)
 *     F = −γ p − c v
 *
 * The MR damper of the paper ties α, β, A to λ and ε (eq. 8) and makes γ, λ, c
 * cubic polynomials in the control current (eq. 9, Table 1). Other Bouc–Wen
 * parametrisations (e.g. the Noël–Schoukens benchmark: A = α_b, α = β_b γ_b,
 * β = β_b δ_b, n = ν, force +p) use the same element with their own numbers.
 *
 * The functions here are the hot path of the vehicle model: inline, no pow()
 * for n = 1 or n = 2 (SPEC §3.6).
 */
#ifndef MRSUSP_BOUC_WEN_H
#define MRSUSP_BOUC_WEN_H

#include <math.h>

#include "mrsusp/params.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Bouc–Wen coefficients at one operating point. */
typedef struct mrs_bouc_wen {
    double A;      /**< linear hysteresis gain [1/(unit of v_h · s)]·s, i.e. ṗ per v_h */
    double alpha;  /**< coefficient of |v_h| p |p|^(n-1) */
    double beta;   /**< coefficient of v_h |p|^n */
    double n;      /**< exponent, >= 1 */
    double gamma;  /**< hysteretic force gain [N per unit p] */
    double c;      /**< viscous coefficient [N s/m] */
    double s;      /**< velocity scale: v_h = s v (SPEC: s_bw = 1000, v_h in mm/s) */
} mrs_bouc_wen;

/** Rate of the hysteretic variable, eq. 7, for velocity @p v [m/s]. */
static inline double mrs_bouc_wen_pdot(const mrs_bouc_wen *bw, double p, double v)
{
    const double vh = bw->s * v;
    const double ap = fabs(p);
    double pn1, pn; /* |p|^(n-1) and |p|^n */
    if (bw->n == 2.0) {
        pn1 = ap;
        pn = p * p;
    } else if (bw->n == 1.0) {
        pn1 = 1.0;
        pn = ap;
    } else {
        pn1 = pow(ap, bw->n - 1.0);
        pn = pn1 * ap;
    }
    return -bw->alpha * fabs(vh) * p * pn1 - bw->beta * vh * pn + bw->A * vh;
}

/** Damper force F = −γ p − c v [N] (eq. 7, second line). */
static inline double mrs_bouc_wen_force(const mrs_bouc_wen *bw, double p, double v)
{
    return -bw->gamma * p - bw->c * v;
}

/** Evaluate a cubic c0 + c1 i + c2 i² + c3 i³ (eq. 9) by Horner's rule. */
static inline double mrs_poly3(const double c[4], double i)
{
    return ((c[3] * i + c[2]) * i + c[1]) * i + c[0];
}

/**
 * Exact step of eq. 7 for n = 2 with the MR damper's coefficients (eq. 8:
 * α = λε, β = λ(1−ε), A = λ): ṗ = w(t)·g(p), w = λ s v, with g = 1 − p²
 * while p v >= 0 (p saturating towards ±1) and g = 1 + (2ε − 1) p² while
 * p v < 0 (the reversal). The equation is separable, so over a stretch where
 * v keeps its sign p depends only on @p theta = ∫ λ s v dt: tanh/tan closed
 * forms, exact and unconditionally stable however stiff the reversal is.
 * @p a = 2ε − 1. A finite-time blow-up (possible only for ε < 1/2) gives NaN.
 */
static inline double mrs_bouc_wen_advance_n2(double p, double theta, double a)
{
    if (theta == 0.0)
        return p;
    if (p * theta < 0.0) { /* reversal: towards zero, then saturating the other way */
        if (a > 0.0) {
            const double r = sqrt(a), f0 = atan(r * p), f = f0 + r * theta;
            if (f * f0 <= 0.0)
                return tanh(theta + f0 / r);
            return tan(f) / r;
        }
        if (a == 0.0) {
            if ((p + theta) * p <= 0.0)
                return tanh(theta + p);
            return p + theta;
        }
        const double r = sqrt(-a), y0 = r * p;
        if (fabs(y0) < 1.0) {
            const double f0 = atanh(y0), f = f0 + r * theta;
            if (f * f0 <= 0.0)
                return tanh(theta + f0 / r);
            return tanh(f) / r;
        }
        const double q = atanh(1.0 / y0) + r * theta;
        return q * atanh(1.0 / y0) > 0.0 ? 1.0 / (r * tanh(q)) : NAN;
    }
    const double ap = fabs(p);
    if (ap < 1.0)
        return tanh(atanh(p) + theta);
    if (ap == 1.0)
        return p;
    return 1.0 / tanh(atanh(1.0 / p) + theta);
}

/** Clamp a control current to [0, i_max] (SPEC §3.6). Returns the clamped value
 *  and sets *clamped to 1 when the request was outside (if clamped != NULL). */
static inline double mrs_current_clamp(double i, double i_max, int *clamped)
{
    double r = i < 0.0 ? 0.0 : (i > i_max ? i_max : i);
    if (clamped)
        *clamped = (r != i);
    return r;
}

/**
 * The MR damper of the paper at control current @p i [A] (eqs. 8–9): fills
 * @p bw from the polynomials and n, ε, s_bw of @p p. The current is clamped to
 * [0, p->i_max]; *clamped (if non-NULL) tells whether it had to be.
 */
static inline void mrs_mr_damper_at(const mrs_params *p, double i, mrs_bouc_wen *bw, int *clamped)
{
    const double ic = mrs_current_clamp(i, p->i_max, clamped);
    const double lam = mrs_poly3(p->bw_lambda, ic);
    bw->A = lam;
    bw->alpha = lam * p->bw_eps;
    bw->beta = lam * (1.0 - p->bw_eps);
    bw->n = p->bw_n;
    bw->gamma = mrs_poly3(p->bw_gamma, ic);
    bw->c = mrs_poly3(p->bw_c, ic);
    bw->s = p->bw_s;
}

#ifdef __cplusplus
}
#endif
#endif
