/* Linearisation of the vehicle model: Jacobians, static equilibrium, modes,
 * force paths (SPEC §3, §7, §9). The choices are documented in linearize.h. */
#include "mrsusp/linearize.h"
#include "mrsusp/core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_complex.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_permutation.h>
#include <gsl/gsl_vector.h>

#include "mrsusp/alloc.h"
#include "mrsusp/bouc_wen.h"


void mrs_vehicle_ext_default(mrs_vehicle_ext *e)
{
    for (int k = 0; k < 4; k++) {
        e->F_ext[k] = 0.0;
        e->hyst_gain[k] = 1.0;
        e->visc_gain[k] = 1.0;
    }
}

/* ---- Jacobians -------------------------------------------------------------- */

/* Step for component value x with scale s (see linearize.h for why 1e-4). */
static double fd_step(double x, double scale)
{
    return MRS_FD_REL_STEP * fmax(fabs(x), scale);
}

/* col[i*stride] = (fp − fm) / (2h): central difference. */
static void fd_central(const double *fp, const double *fm, double h, double *col, size_t stride)
{
    const double inv = 0.5 / h;
    for (size_t i = 0; i < MRS_NX; i++)
        col[i * stride] = (fp[i] - fm[i]) * inv;
}

mrs_status mrs_linearize_jacobian(const mrs_vehicle *v, const mrs_vehicle_ext *ext,
                                  const double X0[MRS_NX], const double U0[MRS_NU], double *A,
                                  double *B, double *Bf, mrs_error *err)
{
    if (!v || !X0 || !U0)
        return mrs_error_set(err, MRS_EINVAL, "linearize: NULL argument");
    mrs_vehicle_ext e0;
    if (ext)
        e0 = *ext;
    else
        mrs_vehicle_ext_default(&e0);
    double X[MRS_NX], U[MRS_NU], fp[MRS_NX], fm[MRS_NX], f0[MRS_NX];
    memcpy(X, X0, sizeof X);
    memcpy(U, U0, sizeof U);

    if (A) {
        for (size_t j = 0; j < MRS_NX; j++) {
            const double h = fd_step(X0[j], 1.0);
            X[j] = X0[j] + h;
            mrs_vehicle_rhs_ext(v, X, U, &e0, fp);
            X[j] = X0[j] - h;
            mrs_vehicle_rhs_ext(v, X, U, &e0, fm);
            X[j] = X0[j];
            fd_central(fp, fm, h, A + j, MRS_NX);
        }
    }
    if (B) {
        const double i_max = mrs_vehicle_params(v)->i_max;
        mrs_vehicle_rhs_ext(v, X, U, &e0, f0);
        for (size_t j = 0; j < MRS_NU; j++) {
            const double h = fd_step(U0[j], 1.0);
            double dir = 0.0; /* 0: central; ±1: one-sided from inside the clamp range */
            if (j <= MRS_U_I_RL) {
                if (U0[j] < 0.0 || U0[j] > i_max) { /* clamped: F_X does not depend on i */
                    for (size_t i = 0; i < MRS_NX; i++)
                        B[i * MRS_NU + j] = 0.0;
                    continue;
                }
                if (U0[j] - h < 0.0)
                    dir = 1.0;
                else if (U0[j] + h > i_max)
                    dir = -1.0;
            }
            if (dir == 0.0) {
                U[j] = U0[j] + h;
                mrs_vehicle_rhs_ext(v, X, U, &e0, fp);
                U[j] = U0[j] - h;
                mrs_vehicle_rhs_ext(v, X, U, &e0, fm);
                fd_central(fp, fm, h, B + j, MRS_NU);
            } else { /* second-order one-sided: (−3 f0 + 4 f1 − f2) / (2h) */
                U[j] = U0[j] + dir * h;
                mrs_vehicle_rhs_ext(v, X, U, &e0, fp);
                U[j] = U0[j] + dir * 2.0 * h;
                mrs_vehicle_rhs_ext(v, X, U, &e0, fm);
                for (size_t i = 0; i < MRS_NX; i++)
                    B[i * MRS_NU + j] = dir * (-3.0 * f0[i] + 4.0 * fp[i] - fm[i]) / (2.0 * h);
            }
            U[j] = U0[j];
        }
    }
    if (Bf) {
        for (size_t k = 0; k < 4; k++) {
            mrs_vehicle_ext e = e0;
            const double h = fd_step(e0.F_ext[k], MRS_FD_FORCE_SCALE);
            e.F_ext[k] = e0.F_ext[k] + h;
            mrs_vehicle_rhs_ext(v, X, U, &e, fp);
            e.F_ext[k] = e0.F_ext[k] - h;
            mrs_vehicle_rhs_ext(v, X, U, &e, fm);
            fd_central(fp, fm, h, Bf + k, 4);
        }
    }
    /* Non-finite entries: name the state row. */
    for (size_t i = 0; i < MRS_NX; i++) {
        for (size_t j = 0; A && j < MRS_NX; j++)
            if (!isfinite(A[i * MRS_NX + j]))
                return mrs_error_set(err, MRS_ENUMERIC, "linearize: dF/dX of %s w.r.t. %s is %g",
                                     mrs_vehicle_state_name(i), mrs_vehicle_state_name(j),
                                     A[i * MRS_NX + j]);
        for (size_t j = 0; B && j < MRS_NU; j++)
            if (!isfinite(B[i * MRS_NU + j]))
                return mrs_error_set(err, MRS_ENUMERIC, "linearize: dF/dU of %s w.r.t. U[%zu] is %g",
                                     mrs_vehicle_state_name(i), j, B[i * MRS_NU + j]);
        for (size_t j = 0; Bf && j < 4; j++)
            if (!isfinite(Bf[i * 4 + j]))
                return mrs_error_set(err, MRS_ENUMERIC,
                                     "linearize: dF/dF_ext of %s w.r.t. corner %zu is %g",
                                     mrs_vehicle_state_name(i), j, Bf[i * 4 + j]);
    }
    return MRS_OK;
}

/* ---- static equilibrium ------------------------------------------------------- */

enum { NEQ = 10 };
/* Unknowns: the 9 positions and z_res; equations: their accelerations. */
static const size_t EQ_X[NEQ] = {0, 1, 2, 3, 4, 5, 6, 7, 8, MRS_X_ZRES};
static const size_t EQ_F[NEQ] = {9, 10, 11, 12, 13, 14, 15, 16, 17, MRS_X_VRES};

mrs_status mrs_linearize_equilibrium(const mrs_vehicle *v, const mrs_vehicle_ext *ext,
                                     const double U0[MRS_NU], double X_eq[MRS_NX],
                                     mrs_error *err)
{
    if (!v || !U0 || !X_eq)
        return mrs_error_set(err, MRS_EINVAL, "equilibrium: NULL argument");
    if (U0[MRS_U_VR_R] != 0.0 || U0[MRS_U_VR_L] != 0.0)
        return mrs_error_set(err, MRS_EINVAL,
                             "equilibrium: road velocities must be 0 (got %g, %g m/s)",
                             U0[MRS_U_VR_R], U0[MRS_U_VR_L]);
    mrs_library_init();
    mrs_vehicle_ext e0;
    if (ext)
        e0 = *ext;
    else
        mrs_vehicle_ext_default(&e0);

    double *A = mrs_malloc(sizeof(double) * MRS_NX * MRS_NX);
    gsl_matrix *J = gsl_matrix_alloc(NEQ, NEQ);
    gsl_vector *r = gsl_vector_alloc(NEQ);
    gsl_vector *dx = gsl_vector_alloc(NEQ);
    gsl_permutation *perm = gsl_permutation_alloc(NEQ);
    mrs_status st = MRS_OK;
    if (!A || !J || !r || !dx || !perm) {
        st = mrs_error_set(err, MRS_ENOMEM, "equilibrium: out of memory");
        goto done;
    }

    /* Start with every tire compressed by 1 cm, so the Jacobian has the tire
     * stiffnesses (at X = 0 the tires are exactly at the lift-off point). */
    double X[MRS_NX] = {0};
    X[MRS_X_ZU_FR] = X[MRS_X_ZU_FL] = X[MRS_X_ZU_RR] = X[MRS_X_ZU_RL] = -0.01;
    X[MRS_X_ZS] = -0.01;
    int converged = 0;
    for (int it = 0; it < 30 && !converged; it++) {
        double f[MRS_NX];
        mrs_vehicle_rhs_ext(v, X, U0, &e0, f);
        st = mrs_linearize_jacobian(v, &e0, X, U0, A, NULL, NULL, err);
        if (st)
            goto done;
        for (size_t a = 0; a < NEQ; a++) {
            gsl_vector_set(r, a, -f[EQ_F[a]]);
            for (size_t b = 0; b < NEQ; b++)
                gsl_matrix_set(J, a, b, A[EQ_F[a] * MRS_NX + EQ_X[b]]);
        }
        int sgn;
        if (gsl_linalg_LU_decomp(J, perm, &sgn) != GSL_SUCCESS || gsl_linalg_LU_det(J, sgn) == 0.0
            || gsl_linalg_LU_solve(J, perm, r, dx) != GSL_SUCCESS) {
            st = mrs_error_set(err, MRS_ESINGULAR,
                               "equilibrium: singular stiffness matrix at Newton iteration %d", it);
            goto done;
        }
        double step = 0.0;
        for (size_t a = 0; a < NEQ; a++) {
            const double d = gsl_vector_get(dx, a);
            if (!isfinite(d)) {
                st = mrs_error_set(err, MRS_ENUMERIC, "equilibrium: Newton step for %s is %g",
                                   mrs_vehicle_state_name(EQ_X[a]), d);
                goto done;
            }
            X[EQ_X[a]] += d;
            step = fmax(step, fabs(d));
        }
        if (step < 1e-12)
            converged = 1;
    }
    if (!converged) {
        st = mrs_error_set(err, MRS_ENOCONV, "equilibrium: Newton did not converge in 30 iterations");
        goto done;
    }
    mrs_vehicle_outputs out;
    mrs_vehicle_outputs_at(v, X, U0, &out);
    for (int k = 0; k < 4; k++) {
        if (out.lifted & (1u << k)) {
            const double d = k < 2 ? X[MRS_X_ZU_FR + k] - X[MRS_X_ZE_FR + k] : X[MRS_X_ZU_FR + k];
            st = mrs_error_set(err, MRS_ERANGE,
                               "equilibrium: tire %s lifted off at the static equilibrium "
                               "(deflection %g m >= 0; g = %g)",
                               mrs_corner_name((size_t)k), d, mrs_vehicle_params(v)->g);
            goto done;
        }
    }
    memcpy(X_eq, X, sizeof X);
done:
    gsl_permutation_free(perm);
    gsl_vector_free(dx);
    gsl_vector_free(r);
    gsl_matrix_free(J);
    mrs_free(A);
    return st;
}

/* ---- modes ---------------------------------------------------------------------- */

static int cmp_mode(const void *a, const void *b)
{
    const double fa = ((const mrs_mode *)a)->f_n, fb = ((const mrs_mode *)b)->f_n;
    return (fa > fb) - (fa < fb);
}

enum { NMECH = 2 * MRS_N_MECH_MODES };

mrs_status mrs_linearize_modes(const mrs_vehicle *v, const mrs_vehicle_ext *ext,
                               const double X0[MRS_NX], const double U0[MRS_NU],
                               mrs_mode modes[MRS_N_MECH_MODES], size_t *n_modes, mrs_error *err)
{
    if (!v || !X0 || !U0 || !modes || !n_modes)
        return mrs_error_set(err, MRS_EINVAL, "modes: NULL argument");
    mrs_library_init();
    *n_modes = 0;
    double *A = mrs_malloc(sizeof(double) * MRS_NX * MRS_NX);
    gsl_matrix *M = gsl_matrix_alloc(NMECH, NMECH);
    gsl_vector_complex *ev = gsl_vector_complex_alloc(NMECH);
    gsl_matrix_complex *evec = gsl_matrix_complex_alloc(NMECH, NMECH);
    gsl_eigen_nonsymmv_workspace *ws = gsl_eigen_nonsymmv_alloc(NMECH);
    mrs_status st = MRS_OK;
    if (!A || !M || !ev || !evec || !ws) {
        st = mrs_error_set(err, MRS_ENOMEM, "modes: out of memory");
        goto done;
    }
    st = mrs_linearize_jacobian(v, ext, X0, U0, A, NULL, NULL, err);
    if (st)
        goto done;
    for (size_t i = 0; i < NMECH; i++)
        for (size_t j = 0; j < NMECH; j++)
            gsl_matrix_set(M, i, j, A[i * MRS_NX + j]);
    if (gsl_eigen_nonsymmv(M, ev, evec, ws) != GSL_SUCCESS) {
        st = mrs_error_set(err, MRS_ENOCONV, "modes: eigenvalue iteration did not converge");
        goto done;
    }
    size_t n = 0;
    for (size_t i = 0; i < NMECH; i++) {
        const gsl_complex l = gsl_vector_complex_get(ev, i);
        const double re = GSL_REAL(l), im = GSL_IMAG(l);
        if (im > 0.0 && n < MRS_N_MECH_MODES) {
            const double mag = hypot(re, im);
            modes[n].f_n = mag / (2.0 * MRS_PI);
            modes[n].f_d = im / (2.0 * MRS_PI);
            modes[n].zeta = -re / mag;
            n++;
        }
    }
    qsort(modes, n, sizeof modes[0], cmp_mode);
    *n_modes = n;
done:
    gsl_eigen_nonsymmv_free(ws);
    gsl_matrix_complex_free(evec);
    gsl_vector_complex_free(ev);
    gsl_matrix_free(M);
    mrs_free(A);
    return st;
}

void mrs_params_undamped(const mrs_params *p, mrs_params *out)
{
    if (out != p)
        *out = *p;
    out->c_re = out->c_ge = 0.0;
    for (int k = 0; k < 4; k++) {
        out->c_t[k] = 0.0;
        out->c_us[k] = 0.0;
        out->bw_c[k] = 0.0;
        out->bw_gamma[k] = 0.0;
    }
    out->zeta_res = 0.0;
    out->g_res = 0.0;
}

mrs_status mrs_linearize_natural_frequencies(const mrs_params *p, double f_hz[MRS_N_MECH_MODES],
                                             mrs_error *err)
{
    if (!p || !f_hz)
        return mrs_error_set(err, MRS_EINVAL, "natural frequencies: NULL argument");
    mrs_params q;
    mrs_params_undamped(p, &q);
    mrs_error local;
    if (!err)
        err = &local;
    mrs_vehicle *v = mrs_vehicle_create(&q, err);
    if (!v)
        return err->code;
    double U0[MRS_NU] = {0}, X0[MRS_NX];
    mrs_mode modes[MRS_N_MECH_MODES];
    size_t n = 0;
    mrs_status st = mrs_linearize_equilibrium(v, NULL, U0, X0, err);
    if (!st)
        st = mrs_linearize_modes(v, NULL, X0, U0, modes, &n, err);
    if (!st && n != MRS_N_MECH_MODES)
        st = mrs_error_set(err, MRS_ENUMERIC,
                           "natural frequencies: %zu oscillatory modes instead of %d", n,
                           (int)MRS_N_MECH_MODES);
    if (!st)
        for (size_t k = 0; k < n; k++)
            f_hz[k] = modes[k].f_n;
    mrs_vehicle_destroy(v);
    return st;
}

/* ---- force paths ------------------------------------------------------------------ */

void mrs_force_path_options_default(mrs_force_path_options *o)
{
    for (int k = 0; k < 4; k++)
        o->i_op[k] = 0.36;
    o->keep_front_dampers = 0;
    o->hysteresis = MRS_LIN_HYST_OFF;
}

mrs_status mrs_linearize_force_paths(const mrs_params *p, const mrs_force_path_options *o,
                                     mrs_linear_model *lm, mrs_error *err)
{
    if (!p || !lm)
        return mrs_error_set(err, MRS_EINVAL, "force paths: NULL argument");
    mrs_force_path_options opt;
    if (o)
        opt = *o;
    else
        mrs_force_path_options_default(&opt);
    if (opt.hysteresis != MRS_LIN_HYST_OFF && opt.hysteresis != MRS_LIN_HYST_PREYIELD)
        return mrs_error_set(err, MRS_EINVAL, "force paths: unknown hysteresis option %d",
                             (int)opt.hysteresis);
    for (int k = 0; k < 4; k++)
        if (!isfinite(opt.i_op[k]))
            return mrs_error_set(err, MRS_EINVAL, "force paths: operating current i_op_%s is %g",
                                 mrs_corner_name((size_t)k), opt.i_op[k]);
    mrs_error local;
    if (!err)
        err = &local;
    mrs_vehicle *v = mrs_vehicle_create(p, err);
    if (!v)
        return err->code;

    mrs_vehicle_ext e;
    mrs_vehicle_ext_default(&e);
    for (int k = 0; k < 4; k++) {
        const int removed = k < 2 && !opt.keep_front_dampers;
        e.visc_gain[k] = removed ? 0.0 : 1.0;
        e.hyst_gain[k] = (removed || opt.hysteresis == MRS_LIN_HYST_OFF) ? 0.0 : 1.0;
    }
    memset(lm, 0, sizeof *lm);
    for (int k = 0; k < 4; k++)
        lm->U0[MRS_U_I_FR + k] = mrs_current_clamp(opt.i_op[k], p->i_max, NULL);

    double *Bf = mrs_malloc(sizeof(double) * MRS_NX * 4);
    mrs_status st = MRS_OK;
    if (!Bf) {
        st = mrs_error_set(err, MRS_ENOMEM, "force paths: out of memory");
        goto done;
    }
    st = mrs_linearize_equilibrium(v, &e, lm->U0, lm->X0, err);
    if (!st)
        st = mrs_linearize_jacobian(v, &e, lm->X0, lm->U0, lm->A, NULL, Bf, err);
    if (st)
        goto done;
    if (opt.hysteresis == MRS_LIN_HYST_OFF) /* p frozen (linearize.h) */
        for (size_t i = MRS_X_P_FR; i <= MRS_X_P_RL; i++)
            for (size_t j = 0; j < MRS_NX; j++)
                lm->A[i * MRS_NX + j] = 0.0;
    for (size_t i = 0; i < MRS_NX; i++)
        for (size_t j = 0; j < 2; j++)
            lm->B[i * 2 + j] = Bf[i * 4 + j];
    /* y = â_sf = z̈_s − l_f φ̈_sp + z̈_res: rows of the linear model (eqs. 5, 16). */
    const size_t rz = MRS_X_VEL + MRS_X_ZS, rp = MRS_X_VEL + MRS_X_PHI, rr = MRS_X_VRES;
    for (size_t j = 0; j < MRS_NX; j++)
        lm->C[j] = lm->A[rz * MRS_NX + j] - p->l_f * lm->A[rp * MRS_NX + j] + lm->A[rr * MRS_NX + j];
    for (size_t j = 0; j < 2; j++)
        lm->D[j] = lm->B[rz * 2 + j] - p->l_f * lm->B[rp * 2 + j] + lm->B[rr * 2 + j];
done:
    mrs_free(Bf);
    mrs_vehicle_destroy(v);
    return st;
}

mrs_status mrs_linear_model_frf(const mrs_linear_model *lm, const double *f_hz, size_t nf,
                                double *H_re, double *H_im, mrs_error *err)
{
    if (!lm || (nf && (!f_hz || !H_re || !H_im)))
        return mrs_error_set(err, MRS_EINVAL, "frf: NULL argument");
    for (size_t k = 0; k < nf; k++)
        if (!(f_hz[k] > 0.0) || !isfinite(f_hz[k]))
            return mrs_error_set(err, MRS_EINVAL, "frf: frequency %zu is %g Hz (must be > 0)", k,
                                 f_hz[k]);
    mrs_library_init();
    gsl_matrix_complex *M = gsl_matrix_complex_alloc(MRS_NX, MRS_NX);
    gsl_vector_complex *b = gsl_vector_complex_alloc(MRS_NX);
    gsl_vector_complex *x = gsl_vector_complex_alloc(MRS_NX);
    gsl_permutation *perm = gsl_permutation_alloc(MRS_NX);
    mrs_status st = MRS_OK;
    if (!M || !b || !x || !perm) {
        st = mrs_error_set(err, MRS_ENOMEM, "frf: out of memory");
        goto done;
    }
    for (size_t k = 0; k < nf; k++) {
        const double w = 2.0 * MRS_PI * f_hz[k];
        for (size_t i = 0; i < MRS_NX; i++)
            for (size_t j = 0; j < MRS_NX; j++)
                gsl_matrix_complex_set(M, i, j,
                                       gsl_complex_rect(-lm->A[i * MRS_NX + j], i == j ? w : 0.0));
        int sgn;
        if (gsl_linalg_complex_LU_decomp(M, perm, &sgn) != GSL_SUCCESS) {
            st = mrs_error_set(err, MRS_ESINGULAR, "frf: (jwI - A) singular at %g Hz", f_hz[k]);
            goto done;
        }
        const gsl_complex det = gsl_linalg_complex_LU_det(M, sgn);
        if (GSL_REAL(det) == 0.0 && GSL_IMAG(det) == 0.0) {
            st = mrs_error_set(err, MRS_ESINGULAR, "frf: (jwI - A) singular at %g Hz", f_hz[k]);
            goto done;
        }
        for (size_t j = 0; j < 2; j++) {
            for (size_t i = 0; i < MRS_NX; i++)
                gsl_vector_complex_set(b, i, gsl_complex_rect(lm->B[i * 2 + j], 0.0));
            if (gsl_linalg_complex_LU_solve(M, perm, b, x) != GSL_SUCCESS) {
                st = mrs_error_set(err, MRS_ESINGULAR, "frf: solve failed at %g Hz", f_hz[k]);
                goto done;
            }
            double hr = lm->D[j], hi = 0.0;
            for (size_t i = 0; i < MRS_NX; i++) {
                const gsl_complex xi = gsl_vector_complex_get(x, i);
                hr += lm->C[i] * GSL_REAL(xi);
                hi += lm->C[i] * GSL_IMAG(xi);
            }
            H_re[k * 2 + j] = hr;
            H_im[k * 2 + j] = hi;
        }
    }
done:
    gsl_permutation_free(perm);
    gsl_vector_complex_free(x);
    gsl_vector_complex_free(b);
    gsl_matrix_complex_free(M);
    return st;
}
