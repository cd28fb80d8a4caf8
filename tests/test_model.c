/* Tests of the vehicle model and its linearisation (SPEC §3, §7, §9).
 * References are assembled here independently of src/model (mass, stiffness
 * and damping matrices of the 9-DOF linear system written from the SPEC). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_complex.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_odeiv2.h>

#include "mrsusp/alloc.h"
#include "mrsusp/bouc_wen.h"
#include "mrsusp/linearize.h"
#include "mrsusp/params.h"
#include "mrsusp/vehicle.h"

#include "fail_alloc.h"

static const double PI = 3.14159265358979323846;
enum { ND = 9 }; /* mechanical DOFs = states 0..8 */

/* ---- independent reference assembly ----------------------------------------- */

typedef struct ref_geom {
    double e[4][ND]; /* suspension deflection z_sjb − z_ujb as a row over the DOFs (eq. 5) */
    double t[4][ND]; /* tire deflection (eq. 3) */
    double kv[4];    /* vertical spring rate k_sa g_z g_F sin α */
    double gFs[4];   /* g_F sin α */
    double gz[4];
} ref_geom;

static void ref_geometry(const mrs_params *p, ref_geom *G)
{
    memset(G, 0, sizeof *G);
    const double ap[4] = {-p->l_f, -p->l_f, p->l_r, p->l_r};
    const double ar[4] = {-p->w, p->w, -p->w, p->w};
    for (int k = 0; k < 4; k++) {
        const int ax = k < 2 ? 0 : 1;
        G->e[k][6] = 1.0;
        G->e[k][7] = ap[k];
        G->e[k][8] = ar[k];
        G->e[k][2 + k] = -1.0;
        G->t[k][2 + k] = 1.0;
        if (k < 2)
            G->t[k][k] = -1.0;
        G->gFs[k] = p->g_F[ax] * sin(p->alpha[ax] * PI / 180.0);
        G->gz[k] = p->g_z[ax];
        G->kv[k] = p->k_sa[k] * G->gz[k] * G->gFs[k];
    }
}

/* M (diagonal), K, C (row-major 9x9) of the linear system with tires in
 * contact; c_mr[k] is the viscous damper coefficient kept in corner k. */
static void ref_assemble(const mrs_params *p, const double c_mr[4], double M[ND * ND],
                         double K[ND * ND], double C[ND * ND])
{
    ref_geom G;
    ref_geometry(p, &G);
    memset(M, 0, sizeof(double) * ND * ND);
    memset(K, 0, sizeof(double) * ND * ND);
    memset(C, 0, sizeof(double) * ND * ND);
    const double mass[ND] = {p->m_ef[0], p->m_ef[1], p->m_u[0], p->m_u[1], p->m_u[2],
                             p->m_u[3], p->m_s, p->I_sp, p->I_sr};
    for (int i = 0; i < ND; i++)
        M[i * ND + i] = mass[i];
    for (int k = 0; k < 4; k++) {
        const double cv = p->c_us[k] + G.gFs[k] * c_mr[k] * G.gz[k];
        for (int i = 0; i < ND; i++)
            for (int j = 0; j < ND; j++) {
                K[i * ND + j] += G.kv[k] * G.e[k][i] * G.e[k][j] + p->k_t[k] * G.t[k][i] * G.t[k][j];
                C[i * ND + j] += cv * G.e[k][i] * G.e[k][j] + p->c_t[k] * G.t[k][i] * G.t[k][j];
            }
    }
    for (int e = 0; e < 2; e++) {
        K[e * ND + e] += p->k_re + p->k_ge;
        C[e * ND + e] += p->c_re + p->c_ge;
    }
}

/* Mechanical energy: kinetic + springs (a tire counts only while compressed)
 * + gravity potential. */
static double ref_energy(const mrs_params *p, const double *X)
{
    ref_geom G;
    ref_geometry(p, &G);
    const double mass[ND] = {p->m_ef[0], p->m_ef[1], p->m_u[0], p->m_u[1], p->m_u[2],
                             p->m_u[3], p->m_s, p->I_sp, p->I_sr};
    double E = 0.0;
    for (int i = 0; i < ND; i++)
        E += 0.5 * mass[i] * X[ND + i] * X[ND + i];
    for (int k = 0; k < 4; k++) {
        double dz = 0.0, dt = 0.0;
        for (int i = 0; i < ND; i++) {
            dz += G.e[k][i] * X[i];
            dt += G.t[k][i] * X[i];
        }
        E += 0.5 * G.kv[k] * dz * dz;
        if (dt < 0.0)
            E += 0.5 * p->k_t[k] * dt * dt;
    }
    for (int e = 0; e < 2; e++)
        E += 0.5 * (p->k_re + p->k_ge) * X[e] * X[e];
    for (int i = 0; i < 7; i++)
        E += mass[i] * p->g * X[i];
    return E;
}

/* ---- integration helpers -------------------------------------------------------- */

typedef struct ode_ctx {
    const mrs_vehicle *v;
    double U[MRS_NU]; /* currents; road filled from A, f */
    double A, f;      /* road z_r = A cos(2π f t) on both exciters */
} ode_ctx;

static void ctx_road(ode_ctx *c, double t, double *U)
{
    memcpy(U, c->U, sizeof c->U);
    const double w = 2.0 * PI * c->f;
    U[MRS_U_ZR_R] = U[MRS_U_ZR_L] = c->A * cos(w * t);
    U[MRS_U_VR_R] = U[MRS_U_VR_L] = -c->A * w * sin(w * t);
}

static int ode_f(double t, const double y[], double dydt[], void *params)
{
    ode_ctx *c = params;
    double U[MRS_NU];
    ctx_road(c, t, U);
    mrs_vehicle_rhs(c->v, y, U, dydt);
    return GSL_SUCCESS;
}

static gsl_odeiv2_driver *make_driver(gsl_odeiv2_system *sys, double tol)
{
    return gsl_odeiv2_driver_alloc_y_new(sys, gsl_odeiv2_step_rkf45, 1e-6, tol, tol);
}

static void default_U(double U[MRS_NU], double i)
{
    memset(U, 0, sizeof(double) * MRS_NU);
    for (int k = 0; k < 4; k++)
        U[k] = i;
}

/* ---- tests ------------------------------------------------------------------------- */

/* Static sag vs K x = −M g (tolerance 1e-9 m), F_X = 0 at it, sag ≈ 0.136 m. */
static void test_static_sag(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    for (int k = 0; k < 4; k++)
        p.bw_gamma[k] = 0.0;
    mrs_error err;
    mrs_vehicle *v = mrs_vehicle_create(&p, &err);
    assert_non_null(v);
    double U[MRS_NU], X[MRS_NX];
    default_U(U, 0.36);
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, U, X, &err), MRS_OK);

    double M[ND * ND], K[ND * ND], C[ND * ND], c0[4] = {0};
    ref_assemble(&p, c0, M, K, C);
    gsl_matrix_view Kv = gsl_matrix_view_array(K, ND, ND);
    double f[ND], x[ND];
    for (int i = 0; i < ND; i++)
        f[i] = i < 7 ? -M[i * ND + i] * p.g : 0.0;
    gsl_vector_view fv = gsl_vector_view_array(f, ND), xv = gsl_vector_view_array(x, ND);
    gsl_permutation *perm = gsl_permutation_alloc(ND);
    int s;
    gsl_linalg_LU_decomp(&Kv.matrix, perm, &s);
    gsl_linalg_LU_solve(&Kv.matrix, perm, &fv.vector, &xv.vector);
    gsl_permutation_free(perm);
    for (int i = 0; i < ND; i++)
        assert_true(fabs(X[i] - x[i]) < 1e-9);
    printf("# static sag: z_s = %.6f m (SPEC §9: 0.136), phi_sp = %.6f rad, z_ufr = %.6f m\n",
           X[MRS_X_ZS], X[MRS_X_PHI], X[MRS_X_ZU_FR]);
    assert_true(fabs(-X[MRS_X_ZS] - 0.136) < 0.0005);
    /* velocities and p zero, F_X ~ 0 */
    for (int i = MRS_X_VEL; i <= MRS_X_P_RL; i++)
        assert_true(X[i] == 0.0);
    double dX[MRS_NX];
    mrs_vehicle_rhs(v, X, U, dX);
    for (int i = 0; i < MRS_NX; i++)
        assert_true(fabs(dX[i]) < 1e-9);
    /* tires in contact */
    mrs_vehicle_outputs o;
    mrs_vehicle_outputs_at(v, X, U, &o);
    assert_int_equal(o.lifted, 0u);
    mrs_vehicle_destroy(v);

    /* g = 0: the tires are at the lift-off point: reported as an error. */
    p.g = 0.0;
    v = mrs_vehicle_create(&p, &err);
    assert_non_null(v);
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, U, X, &err), MRS_ERANGE);
    assert_non_null(strstr(err.msg, "tire"));
    /* road velocity != 0 refused */
    U[MRS_U_VR_R] = 0.1;
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, U, X, &err), MRS_EINVAL);
    mrs_vehicle_destroy(v);
}

/* Natural frequencies vs SPEC §9 (0.01 Hz: the transcription's resolution) and
 * vs an independent generalised symmetric eigenproblem K φ = ω² M φ (1e-6 rel). */
static void test_natural_frequencies(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    double f[MRS_N_MECH_MODES];
    mrs_error err;
    assert_int_equal(mrs_linearize_natural_frequencies(&p, f, &err), MRS_OK);
    const double spec[MRS_N_MECH_MODES] = {0.56, 1.35, 1.61, 7.99, 8.03, 11.36, 11.37, 15.32, 18.25};
    printf("# natural frequencies [Hz]:");
    for (int k = 0; k < MRS_N_MECH_MODES; k++)
        printf(" %.4f", f[k]);
    printf("\n");

    double M[ND * ND], K[ND * ND], C[ND * ND], c0[4] = {0};
    ref_assemble(&p, c0, M, K, C);
    gsl_matrix_view Km = gsl_matrix_view_array(K, ND, ND), Mm = gsl_matrix_view_array(M, ND, ND);
    gsl_vector *ev = gsl_vector_alloc(ND);
    gsl_eigen_gensymm_workspace *ws = gsl_eigen_gensymm_alloc(ND);
    assert_int_equal(gsl_eigen_gensymm(&Km.matrix, &Mm.matrix, ev, ws), GSL_SUCCESS);
    double fr[ND];
    for (int k = 0; k < ND; k++)
        fr[k] = sqrt(gsl_vector_get(ev, (size_t)k)) / (2.0 * PI);
    gsl_eigen_gensymm_free(ws);
    gsl_vector_free(ev);
    for (int a = 0; a < ND; a++) /* sort */
        for (int b = a + 1; b < ND; b++)
            if (fr[b] < fr[a]) {
                double t = fr[a];
                fr[a] = fr[b];
                fr[b] = t;
            }
    int bad = 0;
    for (int k = 0; k < MRS_N_MECH_MODES; k++) {
        assert_true(fabs(f[k] - fr[k]) < 1e-6 * fr[k]);
        if (fabs(f[k] - spec[k]) > 0.01) {
            printf("# MISMATCH mode %d: %.4f Hz vs SPEC %.2f Hz\n", k, f[k], spec[k]);
            bad++;
        }
    }
    assert_int_equal(bad, 0);
}

/* Energy never increases (1e-9 of the initial excess per 1 ms sample, the
 * integration tolerance level) and decays by > 1e3 in 10 s with the hysteretic
 * part off; road off. Gravity stays on, its potential counted: with g = 0 the
 * car rests exactly at the tires' lift-off point and, once it bounces off,
 * floats away with constant kinetic energy, so "no gravity" cannot decay.
 * The initial displacement keeps every tire in contact. Full damper model:
 * motion dies out. */
static void test_energy_decay(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    for (int k = 0; k < 4; k++)
        p.bw_gamma[k] = 0.0;
    mrs_error err;
    mrs_vehicle *v = mrs_vehicle_create(&p, &err);
    assert_non_null(v);
    ode_ctx c = {.v = v, .A = 0.0, .f = 0.0};
    default_U(c.U, 0.36);
    gsl_odeiv2_system sys = {ode_f, NULL, MRS_NX, &c};
    gsl_odeiv2_driver *d = make_driver(&sys, 1e-11);
    double y[MRS_NX] = {0}, Xeq[MRS_NX];
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, c.U, Xeq, &err), MRS_OK);
    const double Eeq = ref_energy(&p, Xeq);
    memcpy(y, Xeq, sizeof y);
    y[MRS_X_ZS] += -0.02;
    y[MRS_X_PHI] += 0.01;
    y[MRS_X_THETA] += 0.02;
    y[MRS_X_ZU_FR] += -0.004;
    y[MRS_X_ZE_FL] += 0.002;
    const double E0 = ref_energy(&p, y) - Eeq;
    double Eprev = E0, t = 0.0, max_rise = 0.0;
    unsigned lifted_any = 0;
    for (int n = 1; n <= 10000; n++) {
        assert_int_equal(gsl_odeiv2_driver_apply(d, &t, n * 1e-3, y), GSL_SUCCESS);
        const double E = ref_energy(&p, y) - Eeq;
        mrs_vehicle_outputs o;
        mrs_vehicle_outputs_at(v, y, c.U, &o);
        lifted_any |= o.lifted;
        max_rise = fmax(max_rise, (E - Eprev) / E0);
        Eprev = E;
    }
    printf("# energy: E0 = %.4g J, E(10 s)/E0 = %.3g, largest rise per ms = %.3g E0\n", E0,
           Eprev / E0, max_rise);
    assert_int_equal(lifted_any, 0u);
    assert_true(E0 > 0.0);
    assert_true(max_rise < 1e-9);
    assert_true(Eprev < 1e-3 * E0);
    gsl_odeiv2_driver_free(d);
    mrs_vehicle_destroy(v);

    /* Full damper model with gravity, from a perturbed equilibrium. */
    mrs_params_default(&p);
    v = mrs_vehicle_create(&p, &err);
    assert_non_null(v);
    c.v = v;
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, c.U, y, &err), MRS_OK);
    y[MRS_X_ZS] += 0.02;
    y[MRS_X_PHI] += 0.01;
    y[MRS_X_VEL + MRS_X_THETA] = 0.2;
    d = make_driver(&sys, 1e-9);
    t = 0.0;
    /* Bouc-Wen has no true stick: at small amplitude p creeps and a slow,
     * lightly damped roll motion (period growing from ~5 s to ~20 s) decays
     * over tens of seconds; hence 30 s. Measured ratios (tol 1e-9): 0.037 in
     * the 10th second, 0.006 in the 30th. */
    double vmax0 = 0.0, vmax10 = 0.0, vmax_end = 0.0;
    for (int n = 1; n <= 30000; n++) {
        assert_int_equal(gsl_odeiv2_driver_apply(d, &t, n * 1e-3, y), GSL_SUCCESS);
        double vm = 0.0;
        for (int i = MRS_X_VEL; i < MRS_X_VEL + ND; i++)
            vm = fmax(vm, fabs(y[i]));
        if (n <= 1000)
            vmax0 = fmax(vmax0, vm);
        if (n > 9000 && n <= 10000)
            vmax10 = fmax(vmax10, vm);
        if (n > 29000)
            vmax_end = fmax(vmax_end, vm);
    }
    printf("# full damper: max |velocity| 1st s %.3g, 10th s %.3g, 30th s %.3g\n", vmax0, vmax10,
           vmax_end);
    assert_true(vmax10 < 0.1 * vmax0);
    assert_true(vmax_end < 1e-2 * vmax0);
    gsl_odeiv2_driver_free(d);
    mrs_vehicle_destroy(v);
}

/* Lift-off: exactly zero tire force, no tire term in the wheel equation. */
static void test_tire_lift_off(void **state)
{
    (void)state;
    mrs_params p, q;
    mrs_params_default(&p);
    q = p;
    q.k_t[MRS_FR] *= 2.0;
    q.c_t[MRS_FR] *= 3.0;
    q.k_t[MRS_RR] *= 2.0;
    q.c_t[MRS_RR] *= 3.0;
    mrs_error err;
    mrs_vehicle *v = mrs_vehicle_create(&p, &err), *w = mrs_vehicle_create(&q, &err);
    assert_non_null(v);
    assert_non_null(w);
    double U[MRS_NU], X[MRS_NX];
    default_U(U, 0.5);
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, U, X, &err), MRS_OK);
    X[MRS_X_ZU_FR] = X[MRS_X_ZE_FR] + 0.001;
    X[MRS_X_VEL + MRS_X_ZU_FR] = 0.3;
    X[MRS_X_ZU_RR] = 0.0; /* exactly at the boundary: lifted (>= 0) */
    X[MRS_X_VEL + MRS_X_ZU_RR] = -0.2;
    mrs_vehicle_outputs o;
    mrs_vehicle_outputs_at(v, X, U, &o);
    assert_true(o.F_t[MRS_FR] == 0.0);
    assert_true(o.F_t[MRS_RR] == 0.0);
    assert_int_equal(o.lifted, (1u << MRS_FR) | (1u << MRS_RR));
    assert_true(o.F_t[MRS_FL] != 0.0);
    double d1[MRS_NX], d2[MRS_NX];
    mrs_vehicle_rhs(v, X, U, d1);
    mrs_vehicle_rhs(w, X, U, d2);
    for (int i = 0; i < MRS_NX; i++)
        assert_true(d1[i] == d2[i]); /* the lifted tires' k_t, c_t play no role */
    assert_true(fabs(d1[MRS_X_VEL + MRS_X_ZU_FR] - (-o.F_us[MRS_FR] / p.m_u[MRS_FR] - p.g)) < 1e-9);
    /* in contact they do */
    X[MRS_X_ZU_FR] = X[MRS_X_ZE_FR] - 0.001;
    mrs_vehicle_rhs(v, X, U, d1);
    mrs_vehicle_rhs(w, X, U, d2);
    assert_true(d1[MRS_X_VEL + MRS_X_ZU_FR] != d2[MRS_X_VEL + MRS_X_ZU_FR]);
    mrs_vehicle_destroy(w);

    /* Large exciter amplitude (0.03 m, 12 Hz) from the static equilibrium, 2 s. */
    ode_ctx c = {.v = v, .A = 0.03, .f = 12.0};
    default_U(c.U, 0.36);
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, c.U, X, &err), MRS_OK);
    gsl_odeiv2_system sys = {ode_f, NULL, MRS_NX, &c};
    gsl_odeiv2_driver *d = make_driver(&sys, 1e-8);
    double t = 0.0;
    int lifted[2] = {0, 0};
    for (int n = 1; n <= 20000; n++) {
        assert_int_equal(gsl_odeiv2_driver_apply(d, &t, n * 1e-4, X), GSL_SUCCESS);
        double Ur[MRS_NU];
        ctx_road(&c, t, Ur);
        mrs_vehicle_outputs_at(v, X, Ur, &o);
        for (int k = 0; k < 2; k++) {
            const double defl = X[MRS_X_ZU_FR + k] - X[MRS_X_ZE_FR + k];
            if (defl >= 0.0) {
                lifted[k]++;
                assert_true(o.F_t[k] == 0.0);
                assert_true(o.lifted & (1u << k));
            } else {
                assert_false(o.lifted & (1u << k));
            }
        }
    }
    printf("# 0.03 m / 12 Hz: lifted samples fr %d, fl %d of 20000\n", lifted[0], lifted[1]);
    assert_true(lifted[0] > 0 || lifted[1] > 0);
    gsl_odeiv2_driver_free(d);
    mrs_vehicle_destroy(v);
}

/* rhs vs outputs_at, rhs_ext default, names, create errors. */
static void test_consistency_and_api(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_error err;
    mrs_vehicle *v = mrs_vehicle_create(&p, &err);
    assert_non_null(v);
    assert_memory_equal(mrs_vehicle_params(v), &p, sizeof p);
    srand(7);
    for (int trial = 0; trial < 50; trial++) {
        double X[MRS_NX], U[MRS_NU], dX[MRS_NX], dE[MRS_NX];
        for (int i = 0; i < MRS_NX; i++)
            X[i] = 0.02 * ((double)rand() / RAND_MAX - 0.5) * (i >= 18 && i < 22 ? 50.0 : 1.0);
        for (int i = 0; i < MRS_NU; i++)
            U[i] = 2.0 * (double)rand() / RAND_MAX - 0.2; /* some outside the clamp */
        mrs_vehicle_rhs(v, X, U, dX);
        mrs_vehicle_outputs o;
        mrs_vehicle_outputs_at(v, X, U, &o);
        const double a = dX[MRS_X_VEL + MRS_X_ZS] - p.l_f * dX[MRS_X_VEL + MRS_X_PHI];
        assert_true(fabs(o.a_sf - a) <= 1e-12 * (1.0 + fabs(a)));
        assert_true(fabs(o.a_sf_hat - (a + dX[MRS_X_VRES])) <= 1e-12 * (1.0 + fabs(a)));
        assert_true(o.a_res == dX[MRS_X_VRES]);
        /* body equation from the reported forces */
        const double Fs = o.F_us[0] + o.F_us[1] + o.F_us[2] + o.F_us[3];
        assert_true(fabs(Fs / p.m_s - p.g - dX[MRS_X_VEL + MRS_X_ZS]) < 1e-9 * (1.0 + fabs(Fs)));
        /* eq. 6 from the reported quantities; F_mr from bouc_wen.h with clamped current */
        for (int k = 0; k < 4; k++) {
            assert_true(fabs(o.F_sa[k] - (-p.k_sa[k] * o.z_sa[k] + o.F_mr[k])) < 1e-9);
            mrs_bouc_wen bw;
            mrs_mr_damper_at(&p, U[k], &bw, NULL);
            assert_true(fabs(o.F_mr[k] - (-bw.gamma * X[18 + k] - bw.c * o.v_sa[k])) < 1e-9);
            assert_true(fabs(dX[18 + k] - mrs_bouc_wen_pdot(&bw, X[18 + k], o.v_sa[k])) < 1e-9);
        }
        mrs_vehicle_ext e;
        mrs_vehicle_ext_default(&e);
        mrs_vehicle_rhs_ext(v, X, U, &e, dE);
        for (int i = 0; i < MRS_NX; i++)
            assert_true(dE[i] == dX[i]);
        /* without the hysteresis rows (the fast integrator's F_X): the same
         * bits elsewhere and the same outputs, ṗ = 0 */
        mrs_vehicle_dampers d;
        mrs_vehicle_dampers_at(v, U, &d);
        mrs_vehicle_outputs om;
        memset(&om, 0, sizeof om);
        mrs_vehicle_rhs_mech(v, X, &d, U + MRS_U_ZR_R, dE, &om);
        for (int i = 0; i < MRS_NX; i++)
            assert_true(i >= MRS_X_P_FR && i < MRS_X_P_FR + 4 ? dE[i] == 0.0 : dE[i] == dX[i]);
        assert_memory_equal(&om, &o, sizeof o);
        mrs_vehicle_rhs_mech(v, X, &d, U + MRS_U_ZR_R, dE, NULL);
        for (int i = 0; i < MRS_NX; i++)
            assert_true(i >= MRS_X_P_FR && i < MRS_X_P_FR + 4 ? dE[i] == 0.0 : dE[i] == dX[i]);
    }
    /* names */
    for (size_t a = 0; a < MRS_NX; a++) {
        assert_string_not_equal(mrs_vehicle_state_name(a), "?");
        for (size_t b = a + 1; b < MRS_NX; b++)
            assert_string_not_equal(mrs_vehicle_state_name(a), mrs_vehicle_state_name(b));
    }
    assert_string_equal(mrs_vehicle_state_name(0), "z_efr");
    assert_string_equal(mrs_vehicle_state_name(3), "z_ufl");
    assert_string_equal(mrs_vehicle_state_name(7), "phi_sp");
    assert_string_equal(mrs_vehicle_state_name(9), "dz_efr");
    assert_string_equal(mrs_vehicle_state_name(19), "p_safl");
    assert_string_equal(mrs_vehicle_state_name(23), "dz_res");
    assert_string_equal(mrs_vehicle_state_name(24), "?");
    mrs_vehicle_destroy(v);
    mrs_vehicle_destroy(NULL);

    p.m_s = -1.0;
    assert_null(mrs_vehicle_create(&p, &err));
    assert_int_not_equal(err.code, MRS_OK);
    assert_non_null(strstr(err.msg, "m_s"));
    assert_null(mrs_vehicle_create(&p, NULL));
    mrs_params_default(&p);
    p.m_u[MRS_RL] = 0.0;
    assert_null(mrs_vehicle_create(&p, &err));
    assert_non_null(strstr(err.msg, "m_u_rl"));
}

/* Jacobian B against the analytic road and injection columns. */
static void test_jacobian_inputs(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_error err;
    mrs_vehicle *v = mrs_vehicle_create(&p, &err);
    double U[MRS_NU], X[MRS_NX], A[MRS_NX * MRS_NX], B[MRS_NX * MRS_NU], Bf[MRS_NX * 4];
    default_U(U, 0.0); /* at the lower clamp: one-sided differences for the currents */
    assert_int_equal(mrs_linearize_equilibrium(v, NULL, U, X, &err), MRS_OK);
    X[MRS_X_VEL + MRS_X_ZS] = 0.05; /* v_sa != 0 so dF/di != 0 */
    assert_int_equal(mrs_linearize_jacobian(v, NULL, X, U, A, B, Bf, &err), MRS_OK);
    const size_t ve = MRS_X_VEL + MRS_X_ZE_FR;
    assert_true(fabs(B[ve * MRS_NU + MRS_U_ZR_R] - p.k_re / p.m_ef[0]) < 1e-6 * p.k_re / p.m_ef[0]);
    assert_true(fabs(B[ve * MRS_NU + MRS_U_VR_R] - p.c_re / p.m_ef[0]) < 1e-6);
    assert_true(B[ve * MRS_NU + MRS_U_ZR_L] == 0.0);
    /* dF/di_fr at i = 0: d/di (−c(i) v_sa) g_F sin α / m_s = −c'(0) v_sa gFs / m_s (one-sided
     * second-order difference at the clamp: truncation ~ c''' h² ≈ 1e-5 relative) */
    ref_geom G;
    ref_geometry(&p, &G);
    const double vsa = G.gz[0] * 0.05;
    const double ana = -p.bw_c[1] * vsa * G.gFs[0] / p.m_s;
    assert_true(fabs(B[(MRS_X_VEL + MRS_X_ZS) * MRS_NU + MRS_U_I_FR] - ana) < 1e-5 * fabs(ana));
    /* central at 0.7 A: c'(0.7) = c1 + 2 c2 i + 3 c3 i² */
    U[MRS_U_I_FR] = 0.7;
    assert_int_equal(mrs_linearize_jacobian(v, NULL, X, U, NULL, B, NULL, &err), MRS_OK);
    const double ana2 = -(p.bw_c[1] + 2.0 * p.bw_c[2] * 0.7 + 3.0 * p.bw_c[3] * 0.49) * vsa
                        * G.gFs[0] / p.m_s;
    assert_true(fabs(B[(MRS_X_VEL + MRS_X_ZS) * MRS_NU + MRS_U_I_FR] - ana2) < 1e-6 * fabs(ana2));
    /* clamped (2 A > i_max): no dependence */
    U[MRS_U_I_FR] = 2.0;
    assert_int_equal(mrs_linearize_jacobian(v, NULL, X, U, NULL, B, NULL, &err), MRS_OK);
    assert_true(B[(MRS_X_VEL + MRS_X_ZS) * MRS_NU + MRS_U_I_FR] == 0.0);
    /* injected force at fr: body heave gFs/m_s, wheel −gFs/m_u, oscillator g_res gFs */
    assert_true(fabs(Bf[(MRS_X_VEL + MRS_X_ZS) * 4 + 0] - G.gFs[0] / p.m_s) < 1e-9);
    assert_true(fabs(Bf[(MRS_X_VEL + MRS_X_ZU_FR) * 4 + 0] + G.gFs[0] / p.m_u[0]) < 1e-8);
    assert_true(fabs(Bf[MRS_X_VRES * 4 + 0] - p.g_res * G.gFs[0]) < 1e-9);
    assert_true(fabs(Bf[(MRS_X_VEL + MRS_X_THETA) * 4 + 0] + p.w * G.gFs[0] / p.I_sr) < 1e-9);
    mrs_vehicle_destroy(v);
}

/* H(jω) vs the independent assembly (−ω²M + jωC + K) x = F, 1e-6 relative. */
static void check_frf(const mrs_params *p0, int keep_front, mrs_lin_hysteresis hyst)
{
    mrs_force_path_options o;
    mrs_force_path_options_default(&o);
    o.keep_front_dampers = keep_front;
    o.hysteresis = hyst;
    o.i_op[MRS_RR] = 0.8;
    mrs_linear_model *lm = malloc(sizeof *lm);
    mrs_error err;
    assert_int_equal(mrs_linearize_force_paths(p0, &o, lm, &err), MRS_OK);
    /* Reference: pre-yield Bouc-Wen (p = λ s_bw z_sa from ṗ = λ s_bw v) adds γ λ s_bw
     * to k_sa of every damper that stays. */
    mrs_params pr = *p0;
    const mrs_params *p = &pr;
    for (int k = 0; k < 4; k++)
        if (hyst == MRS_LIN_HYST_PREYIELD && !(k < 2 && !keep_front))
            pr.k_sa[k] += mrs_poly3(p0->bw_gamma, o.i_op[k]) * mrs_poly3(p0->bw_lambda, o.i_op[k])
                          * p0->bw_s;
    enum { NF = 60 };
    double f[NF], Hr[2 * NF], Hi[2 * NF];
    for (int k = 0; k < NF; k++)
        f[k] = 0.5 + 0.5 * k;
    assert_int_equal(mrs_linear_model_frf(lm, f, NF, Hr, Hi, &err), MRS_OK);

    double cmr[4];
    for (int k = 0; k < 4; k++)
        cmr[k] = (k < 2 && !keep_front) ? 0.0 : mrs_poly3(p->bw_c, o.i_op[k]);
    double M[ND * ND], K[ND * ND], C[ND * ND];
    ref_assemble(p, cmr, M, K, C);
    ref_geom G;
    ref_geometry(p, &G);
    gsl_matrix_complex *Z = gsl_matrix_complex_alloc(ND, ND);
    gsl_vector_complex *F = gsl_vector_complex_alloc(ND), *x = gsl_vector_complex_alloc(ND);
    gsl_permutation *perm = gsl_permutation_alloc(ND);
    const double wr = 2.0 * PI * p->f_res;
    double peak = 0.0;
    for (int k = 0; k < NF; k++) {
        const double w = 2.0 * PI * f[k];
        for (int i = 0; i < ND; i++)
            for (int j = 0; j < ND; j++)
                gsl_matrix_complex_set(Z, (size_t)i, (size_t)j,
                                       gsl_complex_rect(K[i * ND + j] - w * w * M[i * ND + j],
                                                        w * C[i * ND + j]));
        int s;
        gsl_linalg_complex_LU_decomp(Z, perm, &s);
        for (int j = 0; j < 2; j++) {
            for (int i = 0; i < ND; i++)
                gsl_vector_complex_set(F, (size_t)i, gsl_complex_rect(G.gFs[j] * G.e[j][i], 0.0));
            gsl_linalg_complex_LU_solve(Z, perm, F, x);
            /* mechanical a_sf = −ω² (x_s − l_f x_φ) */
            gsl_complex xs = gsl_vector_complex_get(x, 6), xp = gsl_vector_complex_get(x, 7);
            gsl_complex asf = gsl_complex_mul_real(
                gsl_complex_sub(xs, gsl_complex_mul_real(xp, p->l_f)), -w * w);
            /* F_sa,fr + F_sa,fl = Σ (−k_sa g_z − jω c g_z) Δz + F_inj (eq. 6) */
            gsl_complex Fsum = gsl_complex_rect(1.0, 0.0);
            for (int c = 0; c < 2; c++) {
                gsl_complex dz = gsl_complex_rect(0.0, 0.0);
                for (int i = 0; i < ND; i++)
                    dz = gsl_complex_add(dz, gsl_complex_mul_real(gsl_vector_complex_get(x, (size_t)i),
                                                                  G.e[c][i]));
                Fsum = gsl_complex_add(
                    Fsum, gsl_complex_mul(dz, gsl_complex_rect(-p->k_sa[c] * G.gz[c],
                                                               -w * cmr[c] * G.gz[c])));
            }
            gsl_complex zres = gsl_complex_div(
                gsl_complex_mul_real(Fsum, p->g_res * G.gFs[0]),
                gsl_complex_rect(wr * wr - w * w, 2.0 * p->zeta_res * wr * w));
            gsl_complex H = gsl_complex_add(asf, gsl_complex_mul_real(zres, -w * w));
            const double dr = Hr[k * 2 + j] - GSL_REAL(H), di = Hi[k * 2 + j] - GSL_IMAG(H);
            /* relative to the size of the two terms of â_sf, which nearly cancel
             * near anti-resonances */
            const double scale = gsl_complex_abs(asf) + w * w * gsl_complex_abs(zres);
            if (!(hypot(dr, di) <= 1e-6 * scale))
                printf("# f=%g j=%d H=%g%+gi ref=%g%+gi scale %g\n", f[k], j, Hr[k * 2 + j],
                       Hi[k * 2 + j], GSL_REAL(H), GSL_IMAG(H), scale);
            assert_true(hypot(dr, di) <= 1e-6 * scale);
            peak = fmax(peak, gsl_complex_abs(H));
        }
    }
    printf("# linear path (keep_front=%d, hyst=%d): peak |H| = %.3g m/s^2/N\n", keep_front,
           (int)hyst, peak);
    gsl_permutation_free(perm);
    gsl_vector_complex_free(x);
    gsl_vector_complex_free(F);
    gsl_matrix_complex_free(Z);
    /* invalid frequency */
    double bad = 0.0;
    assert_int_equal(mrs_linear_model_frf(lm, &bad, 1, Hr, Hi, &err), MRS_EINVAL);
    free(lm);
}

static void test_force_path_frf(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    check_frf(&p, 0, MRS_LIN_HYST_OFF);
    check_frf(&p, 1, MRS_LIN_HYST_OFF);
    check_frf(&p, 0, MRS_LIN_HYST_PREYIELD);
    check_frf(&p, 1, MRS_LIN_HYST_PREYIELD);
    /* loaded car (SPEC §7) */
    const double r = 460.0 / 300.0;
    p.m_s *= r;
    p.I_sp *= r;
    p.I_sr *= r;
    check_frf(&p, 0, MRS_LIN_HYST_OFF);
}

/* Allocation failures: every N-th allocation, no leak (ASan), clean status. */
static void test_alloc_failure(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_error err;
    int ok_v = 0, ok_f = 0, ok_l = 0, failures = 0;
    for (int n = 0; n < 50 && !(ok_v && ok_f && ok_l); n++) {
        fail_alloc_begin(n, FAIL_FROM);
        mrs_vehicle *v = mrs_vehicle_create(&p, &err);
        fail_alloc_end();
        if (v)
            ok_v = 1;
        else {
            assert_int_equal(err.code, MRS_ENOMEM);
            failures++;
        }
        mrs_vehicle_destroy(v);
        fail_alloc_begin(n, FAIL_FROM);
        double f[MRS_N_MECH_MODES];
        mrs_status st = mrs_linearize_natural_frequencies(&p, f, &err);
        fail_alloc_end();
        if (st == MRS_OK)
            ok_f = 1;
        else {
            assert_int_equal(st, MRS_ENOMEM);
            failures++;
        }
        fail_alloc_begin(n, FAIL_FROM);
        mrs_linear_model lm;
        st = mrs_linearize_force_paths(&p, NULL, &lm, &err);
        fail_alloc_end();
        if (st == MRS_OK)
            ok_l = 1;
        else {
            assert_int_equal(st, MRS_ENOMEM);
            failures++;
        }
    }
    assert_true(ok_v && ok_f && ok_l);
    assert_true(failures >= 3);
}

int main(void)
{
    gsl_set_error_handler_off();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_static_sag),
        cmocka_unit_test(test_natural_frequencies),
        cmocka_unit_test(test_energy_decay),
        cmocka_unit_test(test_tire_lift_off),
        cmocka_unit_test(test_consistency_and_api),
        cmocka_unit_test(test_jacobian_inputs),
        cmocka_unit_test(test_force_path_frf),
        cmocka_unit_test(test_alloc_failure),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
