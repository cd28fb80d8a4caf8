/*
 * The fast integrator (SPEC §3.10, issue 11): one evaluation of F_X per step
 * instead of RK4's four, at the same 1e-4 s step and within the accuracy
 * target (≤ 1e-4 relative RMS of â_sf and F_sa against RKF45 at rtol 1e-10;
 * test_sim).
 *
 * Why RK4 needed four evaluations at every 10 kHz sample: the Bouc–Wen
 * states are stiff (s_bw = 1000: |∂ṗ/∂p| up to 2 a λ s |v| ≈ 1e4 1/s), so
 * only a method with a large stability region could take them at 1e-4 s.
 * Without them the vehicle is not stiff at all (its fastest motion, a wheel
 * on the damper's hysteretic stiffness γ λ s g_z² (1 + a), is ω h ≤ 0.16 at
 * 1e-4 s). So the state is split:
 *
 *  - the 20 mechanical states (bodies, exciters, oscillator) by 4th-order
 *    Adams–Bashforth: X_{n+1} = X_n + h/24 (55 f_n − 59 f_{n−1} + 37 f_{n−2}
 *    − 9 f_{n−3}), whose only new evaluation f_n = F_X(X_n, U_n) is also the
 *    outputs' evaluation of the sample (mrs_sim_output_step);
 *  - the four hysteretic states p by the exact flow of eq. 7 for n = 2
 *    (mrs_bouc_wen_advance_n2, in the cheaper form of bw_flow.h): over the
 *    step p depends only on θ = ∫ λ s v_sa dt = λ̄ s Δz_sa, the damper's
 *    deflection change (λ̄ the mean of λ at both ends, the currents being
 *    linear in time). When v_sa changes sign inside the step (the reversal),
 *    the step is split where the linear interpolant of v_sa vanishes, the
 *    deflection to that point taken from the cubic Hermite of z_sa, and the
 *    two parts flow one after the other (the branch of eq. 7 changes there).
 *
 * After every reset (and so after settling) Adams–Bashforth has no history:
 * the first FAST_START steps are RK4 on the mechanical states and the four
 * angles θ, p following θ through the same exact flow (stable at any step
 * this integrator allows, unlike RK4 on p itself).
 *
 * Other Bouc–Wen exponents have no closed-form flow: the classical RK4
 * (integrators.c) then does every step.
 */
#include <math.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "bw_flow.h"
#include "sim_internal.h"

enum { FAST_START = 3 }; /* RK4 steps after a reset: AB4 needs f_{n-3} */

typedef struct fast_state {
    unsigned m;              /* steps per output interval (mrs_sim_fixed_substeps) */
    void *rk4;               /* the classical RK4's state (bw_n != 2) */
    const mrs_vehicle *veh;  /* the constants below are this vehicle's */
    int exact;               /* 1: bw_n = 2, AB4 + exact hysteresis */
    double arm_p[4], arm_r[4], gz[4]; /* eq. 5 geometry of the corners */
    double s_bw, a, r;       /* s_bw; a = 2ε − 1; sqrt(a) if a > 0 */
    double kh[4];            /* s_bw (1 + max(a, 0)) g_z² / m_u: ω_h² per γ λ */
    double w2_bound;         /* ≥ ω_h² of every corner at every current (hyst_bound) */
    unsigned nhist;          /* derivatives held in f (0 after a reset) */
    unsigned head;           /* f[head] is the newest */
    double f[4][MRS_NX];     /* F_X at the last four step points */
    /* z_sa, v_sa at the state the last step ended with (the next step's
     * start: only this integrator changes X between resets) */
    double zsa[4], vsa[4];
} fast_state;

static mrs_status fast_alloc(const mrs_sim_config *cfg, void **state, mrs_error *err)
{
    fast_state *s = mrs_calloc(1, sizeof *s);
    if (!s)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory allocating the fast integrator");
    s->m = mrs_sim_fixed_substeps(cfg);
    if (mrs_integrator_rk4->alloc(cfg, &s->rk4, err) != MRS_OK) {
        mrs_free(s);
        return MRS_ENOMEM;
    }
    *state = s;
    return MRS_OK;
}

static void fast_free(void *state)
{
    fast_state *s = state;
    if (!s)
        return;
    mrs_integrator_rk4->free(s->rk4);
    mrs_free(s);
}

static void fast_reset(void *state)
{
    fast_state *s = state;
    s->nhist = 0;
    mrs_integrator_rk4->reset(s->rk4);
}

/* The vehicle's constants the flow needs (eq. 5 as in the model: corner k's
 * deflection g_z (z_s + arm_p φ + arm_r θ − z_u)). */
static void fast_bind(fast_state *s, const mrs_vehicle *veh)
{
    const mrs_params *p = mrs_vehicle_params(veh);
    s->veh = veh;
    s->exact = p->bw_n == 2.0;
    for (int k = 0; k < 4; k++) {
        const int front = k < 2;
        s->arm_p[k] = front ? -p->l_f : p->l_r;
        s->arm_r[k] = (k == MRS_FR || k == MRS_RR) ? -p->w : p->w;
        s->gz[k] = p->g_z[front ? MRS_FRONT : MRS_REAR];
    }
    s->s_bw = p->bw_s;
    s->a = 2.0 * p->bw_eps - 1.0;
    s->r = s->a > 0.0 ? sqrt(s->a) : 0.0;
    for (int k = 0; k < 4; k++)
        s->kh[k] = s->s_bw * (1.0 + fmax(s->a, 0.0)) * s->gz[k] * s->gz[k] / p->m_u[k];
    s->w2_bound = mrs_sim_hyst_bound(p);
}

/*
 * The step's stability against the damper's hysteretic stiffness. p follows
 * the deflection exactly, so the force −γ p acts on the mechanics like a
 * spring of up to γ λ s (1 + max(a, 0)) (the reversal, p² = 1) in damper
 * coordinates; on a wheel of mass m_u that is ω_h² = γ λ kh. AB4's error
 * grows as (ω h)^4 (against rkf45 1e-10: 1.3e-5 relative RMS at the default
 * parameters, whose largest current gives ω h = 0.16; 1.6e-4 at 0.27) and it
 * is stable up to 0.43; RK4 with exact hysteresis is more accurate per step
 * and stable up to 2.8. As p is bounded, an unstable step would not blow up
 * but give bounded nonsense. So AB4 while ω_h h <= 0.2, RK4 with exact
 * hysteresis (four evaluations) up to 2.5, beyond that an error.
 * Returns (ω_h h)² for the dampers at both ends of the step.
 */
static inline double hyst_stiffness(const fast_state *s, const mrs_vehicle_dampers *dA,
                                    const mrs_vehicle_dampers *dB, double h)
{
    double w2 = 0.0; /* max without fmax's call (a NaN shows in the state anyway) */
    for (int k = 0; k < 4; k++) {
        const double a = fabs(dA->gamma[k] * dA->A[k]) * s->kh[k];
        const double b = fabs(dB->gamma[k] * dB->A[k]) * s->kh[k];
        const double m = a > b ? a : b;
        w2 = m > w2 ? m : w2;
    }
    return w2 * h * h;
}
enum { AB4_WH2_MAX_X100 = 4, RK4_WH2_MAX_X100 = 625 }; /* (ω h)² bounds × 100 */

/* An upper bound of |c(x)| for x in [m − r, m + r], c a cubic of eq. 9: the
 * Taylor coefficients at m by the triangle inequality. */
static double cubic_bound(const double c[4], double m, double r)
{
    const double t0 = mrs_poly3(c, m), t1 = c[1] + m * (2.0 * c[2] + 3.0 * c[3] * m),
                 t2 = c[2] + 3.0 * c[3] * m, t3 = c[3];
    return fabs(t0) + r * (fabs(t1) + r * (fabs(t2) + r * fabs(t3)));
}

/*
 * An upper bound of hyst_stiffness's ω_h² (without h²) over every corner and
 * every current the model takes ([0, i_max], eq. 9 clamps): |γ(i) λ(i)| on 64
 * subintervals, each bounded by cubic_bound (within about 1 % of the maximum
 * at Table 1), times the largest kh, with a margin for rounding. When it is
 * below AB4's limit the per-step test could never fail, so fast_apply skips
 * it (the same steps, the same bits).
 */
double mrs_sim_hyst_bound(const mrs_params *p)
{
    enum { NSUB = 64 };
    const double a = 2.0 * p->bw_eps - 1.0, r = 0.5 * p->i_max / NSUB;
    double kh = 0.0, gl = 0.0;
    for (int k = 0; k < 4; k++) {
        const double gz = p->g_z[k < 2 ? MRS_FRONT : MRS_REAR];
        kh = fmax(kh, p->bw_s * (1.0 + fmax(a, 0.0)) * gz * gz / p->m_u[k]);
    }
    for (int j = 0; j < NSUB; j++) {
        const double m = (2 * j + 1) * r;
        gl = fmax(gl, cubic_bound(p->bw_gamma, m, r) * cubic_bound(p->bw_lambda, m, r));
    }
    return gl * kh * (1.0 + 1e-9);
}

/* Damper deflections z_sa and velocities v_sa of the four corners at X. */
static inline void sa_kinematics(const fast_state *s, const double *X, double z[4], double v[4])
{
    const double zs = X[MRS_X_ZS], phi = X[MRS_X_PHI], th = X[MRS_X_THETA];
    const double vzs = X[MRS_X_VEL + MRS_X_ZS], vphi = X[MRS_X_VEL + MRS_X_PHI],
                 vth = X[MRS_X_VEL + MRS_X_THETA];
    for (int k = 0; k < 4; k++) {
        z[k] = s->gz[k] * (zs + s->arm_p[k] * phi + s->arm_r[k] * th - X[MRS_X_ZU_FR + k]);
        v[k] = s->gz[k] *
               (vzs + s->arm_p[k] * vphi + s->arm_r[k] * vth - X[MRS_X_VEL + MRS_X_ZU_FR + k]);
    }
}

/* p of corner k over one step: deflection change dz, velocities v0, v1 at
 * its ends, ls = λ̄ s_bw. A sign change of v splits the step (see the top). */
static inline double flow_step(const fast_state *s, double p, double dz, double v0, double v1,
                               double ls, double h)
{
    if (!(v0 * v1 < 0.0))
        return mrs_sim_bw_flow(p, ls * dz, s->a, s->r);
    const double f = v0 / (v0 - v1), f2 = f * f, f3 = f2 * f;
    const double dz_a = (3.0 * f2 - 2.0 * f3) * dz + h * ((f3 - 2.0 * f2 + f) * v0 + (f3 - f2) * v1);
    p = mrs_sim_bw_flow(p, ls * dz_a, s->a, s->r);
    return mrs_sim_bw_flow(p, ls * (dz - dz_a), s->a, s->r);
}

/* The hysteretic rows of F_X are not used here (p follows its exact flow), so
 * F_X is mrs_vehicle_rhs_mech, also at the interval start, which the caller
 * evaluates (sim.c asks this once the state is bound to its vehicle). */
int mrs_sim_fast_mech(const void *state)
{
    const fast_state *s = state;
    return s->veh != NULL && s->exact;
}

/* The newest derivative into the history ring; returns its slot. */
static inline double *hist_push(fast_state *s)
{
    s->head = (s->head + 1) & 3u;
    if (s->nhist < 4)
        s->nhist++;
    return s->f[s->head];
}

/* The slot hist_push fills next: the caller's F_X at the interval start goes
 * straight there (mrs_integrator_type.k1_buffer). */
static double *fast_k1_buffer(void *state)
{
    fast_state *s = state;
    return s->f[(s->head + 1) & 3u];
}

/* X += c (55 f0 − 59 f1 + 37 f2 − 9 f3) for the mechanical states (all but
 * the four p): separate arrays, so it vectorises. */
static inline void ab4_sum(double *restrict X, const double *restrict f0,
                           const double *restrict f1, const double *restrict f2,
                           const double *restrict f3, double c)
{
    _Static_assert(MRS_X_P_FR == 18 && MRS_X_ZRES == 22 && MRS_NX == 24, "state layout");
    for (int k = 0; k < MRS_X_P_FR; k++)
        X[k] += c * (55.0 * f0[k] - 59.0 * f1[k] + 37.0 * f2[k] - 9.0 * f3[k]);
    for (int k = MRS_X_ZRES; k < MRS_NX; k++)
        X[k] += c * (55.0 * f0[k] - 59.0 * f1[k] + 37.0 * f2[k] - 9.0 * f3[k]);
}

/* One AB4 step of length h from X with the history f (f[head] = F_X(X)),
 * dampers dA at its start and dB at its end; s->zsa, s->vsa at X on entry,
 * at the new X on return. */
static void ab4_step(fast_state *s, double h, double X[MRS_NX], const mrs_vehicle_dampers *dA,
                     const mrs_vehicle_dampers *dB)
{
    const unsigned q = s->head;
    double z1[4], v1[4], p0[4];
    memcpy(p0, X + MRS_X_P_FR, sizeof p0);
    ab4_sum(X, s->f[q], s->f[(q + 3) & 3u], s->f[(q + 2) & 3u], s->f[(q + 1) & 3u], h / 24.0);
    sa_kinematics(s, X, z1, v1);
    for (int k = 0; k < 4; k++) {
        const double ls = 0.5 * (dA->A[k] + dB->A[k]) * s->s_bw;
        X[MRS_X_P_FR + k] = flow_step(s, p0[k], z1[k] - s->zsa[k], s->vsa[k], v1[k], ls, h);
    }
    memcpy(s->zsa, z1, sizeof z1);
    memcpy(s->vsa, v1, sizeof v1);
}

/* RK4 with exact hysteresis (the start-up steps): the mechanical states and
 * θ_k = ∫ λ s v_sa dt by RK4, p_k = flow(p_k(0), θ_k) at every stage. f0 =
 * F_X at the start; dampers dA, dM, dB at the start, middle and end; roads
 * rM, rB at the middle and end. */
#if defined(__GNUC__)
#define FAST_COLD __attribute__((noinline, cold))
#else
#define FAST_COLD
#endif

/* Out of line (FAST_COLD): four evaluations inlined would crowd the AB4 step's
 * registers and stack frame (fast_apply's 2.4 kB frame, its prologue ~40
 * instructions per sample). */
FAST_COLD
static void rk4x_step(const fast_state *s, const mrs_vehicle *veh, double h, double X[MRS_NX],
                      const double *f0, const mrs_vehicle_dampers *dA,
                      const mrs_vehicle_dampers *dM, const mrs_vehicle_dampers *dB,
                      const double rM[4], const double rB[4])
{
    double Y[MRS_NX], k[4][MRS_NX], th[4][4], p0[4], z[4], v[4];
    const mrs_vehicle_dampers *d[4] = {dA, dM, dM, dB};
    const double *r[4] = {NULL, rM, rM, rB};
    static const double cs[4] = {0.0, 0.5, 0.5, 1.0};
    memcpy(p0, X + MRS_X_P_FR, sizeof p0);
    memcpy(k[0], f0, sizeof k[0]);
    sa_kinematics(s, X, z, v);
    for (int c = 0; c < 4; c++)
        th[0][c] = dA->A[c] * s->s_bw * v[c];
    for (int st = 1; st < 4; st++) {
        for (int q = 0; q < MRS_NX; q++)
            Y[q] = X[q] + cs[st] * h * k[st - 1][q];
        for (int c = 0; c < 4; c++) /* θ(0) = 0: the stage's θ is its increment */
            Y[MRS_X_P_FR + c] = mrs_sim_bw_flow(p0[c], cs[st] * h * th[st - 1][c], s->a, s->r);
        mrs_vehicle_rhs_mech(veh, Y, d[st], r[st], k[st], NULL);
        sa_kinematics(s, Y, z, v);
        for (int c = 0; c < 4; c++)
            th[st][c] = d[st]->A[c] * s->s_bw * v[c];
    }
    double z0[4], v0[4];
    sa_kinematics(s, X, z0, v0);
    for (int q = 0; q < MRS_NX; q++)
        X[q] += h / 6.0 * (k[0][q] + 2.0 * (k[1][q] + k[2][q]) + k[3][q]);
    /* the step's end as AB4's: the flow over the deflection, split at a
     * reversal inside the step */
    sa_kinematics(s, X, z, v);
    for (int c = 0; c < 4; c++) {
        const double ls = 0.5 * (dA->A[c] + dB->A[c]) * s->s_bw;
        X[MRS_X_P_FR + c] = flow_step(s, p0[c], z[c] - z0[c], v0[c], v[c], ls, h);
    }
}

/* The hysteretic stiffness too large for the step (hyst_stiffness): the
 * corner, the time and what to change. */
static mrs_status hyst_error(const mrs_sim_interval *iv, double tau, double wh2,
                             const mrs_vehicle_dampers *dA, const mrs_vehicle_dampers *dB,
                             double h, mrs_error *err)
{
    int worst = 0;
    for (int k = 1; k < 4; k++)
        if (fmax(fabs(dA->gamma[k] * dA->A[k]), fabs(dB->gamma[k] * dB->A[k])) >
            fmax(fabs(dA->gamma[worst] * dA->A[worst]), fabs(dB->gamma[worst] * dB->A[worst])))
            worst = k;
    return mrs_error_set(err, MRS_ENUMERIC,
                         "integration failed at t = %.6f s: state component %s (X[%d]): the "
                         "damper's hysteretic stiffness (gamma lambda = %.3g) needs steps "
                         "shorter than the %.3g s step (omega h = %.3g > 2.5; lower "
                         "fast_max_step or use rkf45)",
                         iv->t0 + tau, mrs_vehicle_state_name((size_t)(MRS_X_P_FR + worst)),
                         MRS_X_P_FR + worst,
                         fmax(fabs(dA->gamma[worst] * dA->A[worst]),
                              fabs(dB->gamma[worst] * dB->A[worst])),
                         h, sqrt(wh2));
}

/* Only on failure: the first non-finite component of the last derivative
 * (the culprit) or else of the state. */
static mrs_status fast_diagnose(const double *f, double t_f, const mrs_sim_interval *iv,
                                const double X[MRS_NX], mrs_error *err)
{
    int bad = f ? mrs_sim_first_nonfinite(f, MRS_NX) : -1;
    if (bad >= 0)
        return mrs_error_set(err, MRS_ENUMERIC,
                             "integration failed at t = %.6f s: the derivative of state "
                             "component %s (X[%d]) is not finite",
                             t_f, mrs_vehicle_state_name((size_t)bad), bad);
    bad = mrs_sim_first_nonfinite(X, MRS_NX);
    return mrs_sim_nonfinite_error(err, iv->t0 + iv->h, bad < 0 ? 0 : bad);
}

static mrs_status fast_apply(void *state, mrs_sim_interval *iv, double X[MRS_NX], mrs_error *err)
{
    fast_state *s = state;
    if (s->veh != iv->veh)
        fast_bind(s, iv->veh);
    if (!s->exact)
        return mrs_integrator_rk4->apply(s->rk4, iv, X, err);
    const unsigned m = s->m;
    const double hs = m == 1 ? iv->h : iv->h / (double)m; /* (no division at 10 kHz) */
    const mrs_vehicle *veh = iv->veh;
    const int ab4_always = s->w2_bound * hs * hs <= AB4_WH2_MAX_X100 / 100.0;
    const int const_i = iv->di[0] == 0.0 && iv->di[1] == 0.0 && iv->di[2] == 0.0 &&
                        iv->di[3] == 0.0;
    mrs_vehicle_dampers dbuf[3];
    const mrs_vehicle_dampers *dA;
    double rA[4];
    const double *fl = NULL;
    double t_fl = iv->t0;
    if (iv->d0) {
        dA = iv->d0;
    } else {
        mrs_sim_interval_dampers(iv, 0.0, 0, &dbuf[0]);
        dA = &dbuf[0];
    }
    if (!iv->k1) { /* else the caller has evaluated the first step's F_X */
        if (iv->road_given) /* exactly the given sample, as mrs_sim_input reports it */
            memcpy(rA, (const double[4]){iv->rz0[0], iv->rz0[1], iv->rv0[0], iv->rv0[1]},
                   sizeof rA);
        else
            mrs_sim_road0(iv->A, iv->cs0, iv->w0, rA);
    }
    for (unsigned j = 0; j < m; j++) {
        const double tau = hs * (double)j;
        const int last = j + 1 == m;
        const mrs_vehicle_dampers *dB;
        if (const_i && iv->d0) {
            dB = dA; /* settling and constant currents: the polynomials once */
        } else {
            mrs_vehicle_dampers *nb = last ? iv->d1 : (dA == &dbuf[0] ? &dbuf[2] : &dbuf[0]);
            mrs_sim_interval_dampers(iv, last ? iv->h : tau + hs, last, nb);
            dB = nb;
        }
        double *f = hist_push(s);
        if (j > 0 || !iv->k1)
            mrs_vehicle_rhs_mech(veh, X, dA, rA, f, NULL);
        else if (iv->k1 != f)
            memcpy(f, iv->k1, sizeof s->f[0]);
        fl = f;
        t_fl = iv->t0 + tau;
        double wh2 = 0.0; /* below AB4's limit at every current: no test needed */
        if (!ab4_always) {
            wh2 = hyst_stiffness(s, dA, dB, hs);
            if (wh2 > RK4_WH2_MAX_X100 / 100.0)
                return hyst_error(iv, tau, wh2, dA, dB, hs, err);
        }
        if (s->nhist <= FAST_START || wh2 > AB4_WH2_MAX_X100 / 100.0) {
            /* start-up after a reset, or a stiffness AB4 would not take */
            mrs_vehicle_dampers dmid;
            const mrs_vehicle_dampers *dM = dA;
            double rM[4], rB[4];
            if (!(const_i && iv->d0)) {
                mrs_sim_interval_dampers(iv, tau + 0.5 * hs, 0, &dmid);
                dM = &dmid;
            }
            mrs_sim_interval_road(iv, tau + 0.5 * hs, rM);
            mrs_sim_interval_road(iv, last ? iv->h : tau + hs, rB);
            rk4x_step(s, veh, hs, X, f, dA, dM, dB, rM, rB);
            sa_kinematics(s, X, s->zsa, s->vsa);
            iv->rhs_evals += 4;
        } else {
            ab4_step(s, hs, X, dA, dB);
            iv->rhs_evals += 1;
        }
        if (!last) /* the next step's first evaluation (at the end: the caller's) */
            mrs_sim_interval_road(iv, tau + hs, rA);
        dA = dB;
    }
    if (dA != iv->d1)
        *iv->d1 = *dA; /* constant currents: the start's dampers */
    iv->have_d1 = 1;
    iv->steps += m;
    if (mrs_sim_state_nonfinite(X))
        return fast_diagnose(fl, t_fl, iv, X, err);
    return MRS_OK;
}

const mrs_integrator_type mrs_sim_fast_type = {"fast",     fast_alloc, fast_free,
                                               fast_reset, fast_apply, fast_k1_buffer};
