/* Private to the sim module: the integrator vtable and the input interval. */
#ifndef MRSUSP_SIM_INTERNAL_H
#define MRSUSP_SIM_INTERNAL_H

#include <math.h>

#include "mrsusp/sim.h"

/*
 * One output interval [t0, t0 + h]: inputs as functions of the local time
 * tau in [0, h] (SPEC §3.10). Currents linear; angular frequency linear;
 * phase its exact integral: th(tau) = th0 + tau (w0 + dw tau / (2h)).
 */
typedef struct mrs_sim_interval {
    const mrs_vehicle *veh;
    double t0;          /* absolute start time [s] (for messages) */
    double h;           /* interval length [s] */
    double inv_h;
    double i0[4], di[4];
    double A;           /* exciter amplitude [m] */
    double th0[2];      /* phase at tau = 0 [rad] */
    double w0[2], dw[2];/* 2π f at tau = 0 and its change over the interval [rad/s] */
    double cs0[4];      /* cos th0[0], sin th0[0], cos th0[1], sin th0[1] */
    /* Given road (SPEC §10: a measured or generated exciter displacement in
     * place of eq. 1): cubic Hermite between the samples' displacements and
     * velocities, so z_r is C1 across intervals. road_given = 0: eq. 1. */
    int road_given;
    double rz0[2], rv0[2], rz1[2], rv1[2]; /* z_r, ż_r (r, l) at tau = 0 and tau = h */
    double i1[4];       /* the currents at tau = h exactly (= i0 + di up to rounding) */
    /* fast integrator only (may be NULL): dampers at i0 (mrs_vehicle_dampers_at),
     * and F_X at (X, U(0)) already evaluated by the caller (the outputs). */
    const mrs_vehicle_dampers *d0;
    const double *k1;
    /* fast and rk4: receive the dampers at i1 (the next interval's d0) in
     * *d1 (storage of the caller's, not d0) and set have_d1 */
    mrs_vehicle_dampers *d1;
    int have_d1;
    /* counters, diagnostics */
    unsigned long steps, rhs_evals;
    int bad_rhs;        /* component of the first non-finite derivative, or -1 */
    double bad_t;
} mrs_sim_interval;

/* cos and sin of a phase increment d: Taylor polynomials for |d| <= 0.05
 * rad (truncation < 1e-19), libm otherwise. */
static inline void mrs_sim_cossin_small(double d, double *cd, double *sd)
{
    if (fabs(d) <= 0.05) {
        const double d2 = d * d;
        *cd = 1.0 + d2 * (-1.0 / 2 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320))));
        *sd = d * (1.0 + d2 * (-1.0 / 6 +
                               d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880)))));
    } else {
        *cd = cos(d);
        *sd = sin(d);
    }
}

/* The given road at local time tau: cubic Hermite through (z0, v0) at 0 and
 * (z1, v1) at h. */
static inline void mrs_sim_road_hermite(const mrs_sim_interval *iv, double tau, double road[4])
{
    const double s = tau * iv->inv_h, s2 = s * s, s3 = s2 * s, h = iv->h;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2,
                 h11 = s3 - s2;
    const double d00 = 6 * s2 - 6 * s, d10 = 3 * s2 - 4 * s + 1, d01 = -d00, d11 = 3 * s2 - 2 * s;
    for (int b = 0; b < 2; b++) {
        road[b] = h00 * iv->rz0[b] + h10 * h * iv->rv0[b] + h01 * iv->rz1[b] +
                  h11 * h * iv->rv1[b];
        road[2 + b] = (d00 * iv->rz0[b] + d01 * iv->rz1[b]) * iv->inv_h + d10 * iv->rv0[b] +
                      d11 * iv->rv1[b];
    }
}

static inline void mrs_sim_interval_input(const mrs_sim_interval *iv, double tau,
                                          double U[MRS_NU])
{
    const double s = tau * iv->inv_h;
    for (int k = 0; k < 4; k++)
        U[k] = iv->i0[k] + iv->di[k] * s;
    if (iv->road_given) {
        mrs_sim_road_hermite(iv, tau, U + MRS_U_ZR_R);
        return;
    }
    for (int b = 0; b < 2; b++) {
        const double w = iv->w0[b] + iv->dw[b] * s;
        const double th = iv->th0[b] + tau * (iv->w0[b] + 0.5 * iv->dw[b] * s);
        U[MRS_U_ZR_R + b] = iv->A * cos(th);
        U[MRS_U_VR_R + b] = -iv->A * w * sin(th);
    }
}

/* Road (z_r r, l, ż_r r, l) at local time tau of the interval (SPEC §3.2):
 * cos/sin of the phase at tau = 0 (cs0, once per sample) rotated by the phase
 * increment, whose cos/sin are Taylor polynomials: the values of
 * mrs_sim_interval_input up to rounding, without two sincos per stage time. */
static inline void mrs_sim_interval_road(const mrs_sim_interval *iv, double tau, double road[4])
{
    if (iv->road_given) {
        mrs_sim_road_hermite(iv, tau, road);
        return;
    }
    const double s = tau * iv->inv_h;
    for (int b = 0; b < 2; b++) {
        const double w = iv->w0[b] + iv->dw[b] * s;
        const double d = tau * (iv->w0[b] + 0.5 * iv->dw[b] * s);
        double cd, sd;
        mrs_sim_cossin_small(d, &cd, &sd);
        const double c = iv->cs0[2 * b] * cd - iv->cs0[2 * b + 1] * sd;
        const double sn = iv->cs0[2 * b + 1] * cd + iv->cs0[2 * b] * sd;
        road[b] = iv->A * c;
        road[2 + b] = -iv->A * w * sn;
    }
}

/* Dampers at local time tau; at the end of the interval the given i1 exactly,
 * so that they equal the next interval's d0 bit for bit. */
static inline void mrs_sim_interval_dampers(const mrs_sim_interval *iv, double tau, int at_end,
                                            mrs_vehicle_dampers *d)
{
    if (at_end) { /* i1 itself, not a copy: once per sample in the fast integrator */
        mrs_vehicle_dampers_at(iv->veh, iv->i1, d);
        return;
    }
    double i[4];
    const double s = tau * iv->inv_h;
    for (int k = 0; k < 4; k++)
        i[k] = iv->i0[k] + iv->di[k] * s;
    mrs_vehicle_dampers_at(iv->veh, i, d);
}

struct mrs_integrator_type {
    const char *name;
    /* allocate per-run state; cfg gives tolerances etc. */
    mrs_status (*alloc)(const mrs_sim_config *cfg, void **state, mrs_error *err);
    void (*free)(void *state);
    /* forget step-size history (after a reset or a jump in the inputs) */
    void (*reset)(void *state);
    /* advance X over the interval; MRS_ENUMERIC with time + component on failure */
    mrs_status (*apply)(void *state, mrs_sim_interval *iv, double X[MRS_NX], mrs_error *err);
    /* may be NULL: where the caller may evaluate F_X(X, U(0)) for the next
     * apply (then passed as iv->k1), so that the integrator keeps it without
     * a copy */
    double *(*k1_buffer)(void *state);
};

/* The fast integrator's vtable (fast.c). */
extern const mrs_integrator_type mrs_sim_fast_type;

/* Non-zero if the fast integrator's state (bound to its vehicle, Bouc–Wen
 * n = 2) takes its first F_X of an interval without the four ṗ
 * (mrs_vehicle_rhs_mech). */
int mrs_sim_fast_mech(const void *state);

/* An upper bound of the fast integrator's (ω_h)²/h² (the damper's
 * hysteretic stiffness on a wheel, fast.c) over all corners and currents. */
double mrs_sim_hyst_bound(const mrs_params *p);

/* Fixed steps per output interval of rk4 and fast: max(substeps,
 * ceil(1/(fs·fast_max_step))), at most 10^6. */
unsigned mrs_sim_fixed_substeps(const mrs_sim_config *cfg);

/* The recorded samples before rounding (protocol duration x fs, or ext_n):
 * mrs_sim_config_samples gives 0 beyond 4e9, which validation must not
 * take for a run too short. */
double mrs_sim_config_samples_real(const mrs_sim_config *cfg);

/* MRS_ENUMERIC "integration failed at t = ...: state component NAME (X[k]) is
 * not finite". */
mrs_status mrs_sim_nonfinite_error(mrs_error *err, double t, int k);

/* First non-finite component of X, or -1. */
int mrs_sim_first_nonfinite(const double *X, size_t n);

/* Non-zero if any component of the state X is NaN or infinite: x·0 is ±0
 * for finite x and NaN otherwise, so four independent branch-free sums per
 * step instead of MRS_NX tests (one serial chain of additions would cost more
 * than the rest of the step's bookkeeping). */
_Static_assert(MRS_NX % 4 == 0, "mrs_sim_state_nonfinite sums in fours");
static inline int mrs_sim_state_nonfinite(const double X[MRS_NX])
{
    double z0 = 0.0, z1 = 0.0, z2 = 0.0, z3 = 0.0;
    for (int k = 0; k < MRS_NX; k += 4) {
        z0 += X[k] * 0.0;
        z1 += X[k + 1] * 0.0;
        z2 += X[k + 2] * 0.0;
        z3 += X[k + 3] * 0.0;
    }
    const double t = (z0 + z1) + (z2 + z3);
    return t != t;
}

/* Sum and sum of squares of x[0..n) with two partial sums (even and odd
 * samples): two independent addition chains instead of one serial chain
 * over 10^6 samples (a fixed order: deterministic). */
static inline double mrs_sim_sum(const double *x, size_t n)
{
    double a0 = 0.0, a1 = 0.0;
    size_t k = 0;
    for (; k + 1 < n; k += 2) {
        a0 += x[k];
        a1 += x[k + 1];
    }
    if (k < n)
        a0 += x[k];
    return a0 + a1;
}

static inline double mrs_sim_sum_sq(const double *x, size_t n)
{
    double a0 = 0.0, a1 = 0.0;
    size_t k = 0;
    for (; k + 1 < n; k += 2) {
        a0 += x[k] * x[k];
        a1 += x[k + 1] * x[k + 1];
    }
    if (k < n)
        a0 += x[k] * x[k];
    return a0 + a1;
}

/* Road input (z_r r, l, ż_r r, l) from cos/sin of the phases and the angular
 * frequencies: the one formula used at sample instants (mrs_sim_input, the
 * fast integrator's first stage), so both give the same bits. */
static inline void mrs_sim_road0(double A, const double cs[4], const double w[2],
                                 double road[4])
{
    road[0] = A * cs[0];
    road[1] = A * cs[2];
    road[2] = -A * w[0] * cs[1];
    road[3] = -A * w[1] * cs[3];
}

/* Outputs at the present sample (exactly mrs_sim_input + mrs_sim_outputs),
 * then, if i_next is not NULL, mrs_sim_step: with the fast integrator the
 * outputs' evaluation is the first Runge–Kutta stage (one evaluation fewer
 * per sample). U (may be NULL) receives mrs_sim_input. */
mrs_status mrs_sim_output_step(mrs_sim *s, mrs_vehicle_outputs *out, double U[MRS_NU],
                               const double i_next[4], const double f_next[2], mrs_error *err);
/* The same for the given road (mrs_sim_step_road). */
mrs_status mrs_sim_output_step_road(mrs_sim *s, mrs_vehicle_outputs *out, double U[MRS_NU],
                                    const double i_next[4], const double road_next[4],
                                    mrs_error *err);

#endif
