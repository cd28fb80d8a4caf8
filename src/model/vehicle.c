/* The 24-state vehicle + diagnostic-station model, Ẋ = F_X(X, U) (SPEC §3). */
#include "mrsusp/vehicle.h"
#include "mrsusp/core.h"

#include <math.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/bouc_wen.h"
#include "mrsusp/linearize.h"


#if defined(__GNUC__)
#define MRS_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define MRS_ALWAYS_INLINE inline
#endif

struct mrs_vehicle {
    mrs_params p;
    /* Parameter-only constants, so the right-hand side does no divisions,
     * no trigonometry and no pow(). */
    double inv_me[2];   /* 1 / m_ef */
    double inv_mu[4];   /* 1 / m_u */
    double inv_ms, inv_Isp, inv_Isr;
    double arm_p[4];    /* pitch arm of corner k in eq. 5: −l_f, −l_f, +l_r, +l_r */
    double arm_r[4];    /* roll arm of corner k in eq. 5: −w, +w, −w, +w */
    double gz[4];       /* g_z of the corner's axle */
    double gFs[4];      /* g_F sin(α) of the corner's axle (eq. 4) */
    double w2_res;      /* ω_res² (eq. 16) */
    double c_res;       /* 2 ζ_res ω_res */
    double b_res;       /* g_res g_F,f sin(α_f) */
    double g;
    double neg_kt[4];   /* −k_t, −k_sa, −c_us (negation is exact: same bits as −k·x) */
    double neg_ksa[4];
    double neg_cus[4];
    int nkind;          /* Bouc–Wen exponent: 2 (n = 2), 1 (n = 1), 0 (other: pow) */
};

mrs_vehicle *mrs_vehicle_create(const mrs_params *p, mrs_error *err)
{
    if (mrs_params_validate(p, err) != MRS_OK)
        return NULL;
    mrs_vehicle *v = mrs_calloc(1, sizeof *v);
    if (!v) {
        mrs_error_set(err, MRS_ENOMEM, "vehicle model: out of memory");
        return NULL;
    }
    v->p = *p;
    const double deg = MRS_PI / 180.0;
    for (int e = 0; e < 2; e++)
        v->inv_me[e] = 1.0 / p->m_ef[e];
    for (int k = 0; k < 4; k++) {
        const int ax = k < 2 ? MRS_FRONT : MRS_REAR;
        v->inv_mu[k] = 1.0 / p->m_u[k];
        v->arm_p[k] = ax == MRS_FRONT ? -p->l_f : p->l_r;
        v->arm_r[k] = (k == MRS_FR || k == MRS_RR) ? -p->w : p->w;
        v->gz[k] = p->g_z[ax];
        v->gFs[k] = p->g_F[ax] * sin(p->alpha[ax] * deg);
    }
    v->inv_ms = 1.0 / p->m_s;
    v->inv_Isp = 1.0 / p->I_sp;
    v->inv_Isr = 1.0 / p->I_sr;
    const double w_res = 2.0 * MRS_PI * p->f_res;
    v->w2_res = w_res * w_res;
    v->c_res = 2.0 * p->zeta_res * w_res;
    v->b_res = p->g_res * v->gFs[MRS_FR];
    v->g = p->g;
    for (int k = 0; k < 4; k++) {
        v->neg_kt[k] = -p->k_t[k];
        v->neg_ksa[k] = -p->k_sa[k];
        v->neg_cus[k] = -p->c_us[k];
    }
    v->nkind = p->bw_n == 2.0 ? 2 : (p->bw_n == 1.0 ? 1 : 0);
    return v;
}

void mrs_vehicle_destroy(mrs_vehicle *v)
{
    mrs_free(v);
}

const mrs_params *mrs_vehicle_params(const mrs_vehicle *v)
{
    return &v->p;
}

/* Bouc–Wen coefficients at the currents i (eqs. 8-9, currents clamped to
 * [0, i_max]); the same arithmetic as mrs_mr_damper_at (Horner, as
 * mrs_poly3). The coefficients in locals (d may not alias them) and loops of
 * four, so that the corners vectorise: this runs once per sample in the fast
 * integrator. */
static MRS_ALWAYS_INLINE void dampers_at(const mrs_vehicle *v, const double *i,
                                         mrs_vehicle_dampers *restrict d)
{
    const mrs_params *p = &v->p;
    const double i_max = p->i_max, eps = p->bw_eps, eps1 = 1.0 - p->bw_eps;
    const double g0 = p->bw_gamma[0], g1 = p->bw_gamma[1], g2 = p->bw_gamma[2],
                 g3 = p->bw_gamma[3];
    const double l0 = p->bw_lambda[0], l1 = p->bw_lambda[1], l2 = p->bw_lambda[2],
                 l3 = p->bw_lambda[3];
    const double c0 = p->bw_c[0], c1 = p->bw_c[1], c2 = p->bw_c[2], c3 = p->bw_c[3];
    for (int k = 0; k < 4; k++) {
        const double ic = mrs_current_clamp(i[k], i_max, NULL);
        const double lam = ((l3 * ic + l2) * ic + l1) * ic + l0;
        d->A[k] = lam;
        d->alpha[k] = lam * eps;
        d->beta[k] = lam * eps1;
        d->gamma[k] = ((g3 * ic + g2) * ic + g1) * ic + g0;
        d->c[k] = ((c3 * ic + c2) * ic + c1) * ic + c0;
    }
}

/* |p|^(n-1) and |p|^n (SPEC §3.6: no pow() for n = 1, 2). */
static MRS_ALWAYS_INLINE void bw_powers(int nkind, double n, double p, double *pn1, double *pn)
{
    const double ap = fabs(p);
    if (nkind == 2) {
        *pn1 = ap;
        *pn = p * p;
    } else if (nkind == 1) {
        *pn1 = 1.0;
        *pn = ap;
    } else {
        *pn1 = pow(ap, n - 1.0);
        *pn = *pn1 * ap;
    }
}

/*
 * The whole model in one place (eqs. 2-10, 16); every public evaluation is a
 * thin wrapper (ext and out NULL in the hot path, which the inliner folds
 * away; nkind 2 / 1 / 0 selects the n = 2, n = 1, general Bouc–Wen powers,
 * −1 leaves eq. 7 out: ṗ = 0 for an integrator that advances p itself).
 * The arithmetic is that of mrs_bouc_wen_pdot/_force, operation by operation,
 * so every wrapper gives the same bits. The corner loops are written over
 * contiguous 4-arrays (state indices 2..5, 11..14, 18..21) so that the
 * compiler can vectorise them.
 */
static MRS_ALWAYS_INLINE void eval_core(const mrs_vehicle *v, const double *restrict X,
                                        const mrs_vehicle_dampers *restrict d,
                                        const double *restrict road,
                                        const mrs_vehicle_ext *ext, double *restrict dX,
                                        mrs_vehicle_outputs *out, int nkind)
{
    const mrs_params *p = &v->p;
    const double *zu = X + MRS_X_ZU_FR, *vu = X + MRS_X_VEL + MRS_X_ZU_FR;
    const double *ps = X + MRS_X_P_FR;
    double F_t[4], F_us[4], F_sa[4], F_mr[4], z_sa[4], v_sa[4];

    /* Tires (eq. 3): deflection front z_u − z_e, rear z_u; no force once lifted. */
    for (int k = 0; k < 4; k++) {
        const double dz = k < 2 ? zu[k] - X[MRS_X_ZE_FR + k] : zu[k];
        const double dd = k < 2 ? vu[k] - X[MRS_X_VEL + MRS_X_ZE_FR + k] : vu[k];
        F_t[k] = dz < 0.0 ? v->neg_kt[k] * dz - p->c_t[k] * dd : 0.0;
    }

    /* Body geometry (eq. 5), shock absorbers and suspension (eqs. 4, 6, 7-9). */
    const double zs = X[MRS_X_ZS], phi = X[MRS_X_PHI], th = X[MRS_X_THETA];
    const double vzs = X[MRS_X_VEL + MRS_X_ZS], vphi = X[MRS_X_VEL + MRS_X_PHI],
                 vth = X[MRS_X_VEL + MRS_X_THETA];
    const double s_bw = p->bw_s, n_bw = p->bw_n;
    for (int k = 0; k < 4; k++) {
        const double dz = zs + v->arm_p[k] * phi + v->arm_r[k] * th - zu[k];
        const double dv = vzs + v->arm_p[k] * vphi + v->arm_r[k] * vth - vu[k];
        z_sa[k] = v->gz[k] * dz;
        v_sa[k] = v->gz[k] * dv;
        const double pk = ps[k];
        if (ext)
            F_mr[k] = ext->hyst_gain[k] * (-d->gamma[k] * pk) +
                      ext->visc_gain[k] * (-d->c[k] * v_sa[k]) + ext->F_ext[k];
        else
            F_mr[k] = -d->gamma[k] * pk - d->c[k] * v_sa[k];
        F_sa[k] = v->neg_ksa[k] * z_sa[k] + F_mr[k];
        F_us[k] = v->neg_cus[k] * dv + v->gFs[k] * F_sa[k];
        /* eq. 7, v_h = s_bw v */
        if (nkind < 0) {
            dX[MRS_X_P_FR + k] = 0.0;
            continue;
        }
        const double vh = s_bw * v_sa[k];
        double pn1, pn;
        bw_powers(nkind, n_bw, pk, &pn1, &pn);
        dX[MRS_X_P_FR + k] = -d->alpha[k] * fabs(vh) * pk * pn1 - d->beta[k] * vh * pn +
                             d->A[k] * vh;
    }

    /* Positions' derivatives are the velocities (in pairs: GCC turns the
     * plain copy loop into a call of memcpy, a tenth of this function's time). */
    _Static_assert(MRS_X_VEL == 9, "state layout");
    for (int k = 0; k < 8; k += 2) {
        const double a = X[MRS_X_VEL + k], b = X[MRS_X_VEL + k + 1];
        dX[k] = a;
        dX[k + 1] = b;
    }
    dX[8] = X[MRS_X_VEL + 8];

    /* Exciters (eq. 2) and their equations of motion (eq. 10). */
    double F_e[2];
    for (int e = 0; e < 2; e++) {
        const double ze = X[MRS_X_ZE_FR + e], ve = X[MRS_X_VEL + MRS_X_ZE_FR + e];
        F_e[e] = -p->k_re * (ze - road[e]) - p->c_re * (ve - road[2 + e]) - p->k_ge * ze -
                 p->c_ge * ve;
        dX[MRS_X_VEL + MRS_X_ZE_FR + e] = (F_e[e] - F_t[e]) * v->inv_me[e] - v->g;
    }
    /* Wheels (eq. 10). */
    for (int k = 0; k < 4; k++)
        dX[MRS_X_VEL + MRS_X_ZU_FR + k] = (F_t[k] - F_us[k]) * v->inv_mu[k] - v->g;
    /* Body (eq. 10). */
    const double F_f = F_us[MRS_FR] + F_us[MRS_FL], F_r = F_us[MRS_RR] + F_us[MRS_RL];
    dX[MRS_X_VEL + MRS_X_ZS] = (F_f + F_r) * v->inv_ms - v->g;
    dX[MRS_X_VEL + MRS_X_PHI] = (-p->l_f * F_f + p->l_r * F_r) * v->inv_Isp;
    dX[MRS_X_VEL + MRS_X_THETA] =
        p->w * (-(F_us[MRS_FR] + F_us[MRS_RR]) + (F_us[MRS_FL] + F_us[MRS_RL])) * v->inv_Isr;
    /* Oscillator (eq. 16). */
    dX[MRS_X_ZRES] = X[MRS_X_VRES];
    dX[MRS_X_VRES] = -v->c_res * X[MRS_X_VRES] - v->w2_res * X[MRS_X_ZRES] +
                     v->b_res * (F_sa[MRS_FR] + F_sa[MRS_FL]);

    if (out) {
        unsigned lifted = 0;
        for (int k = 0; k < 4; k++) {
            const double dz = k < 2 ? zu[k] - X[MRS_X_ZE_FR + k] : zu[k];
            if (!(dz < 0.0))
                lifted |= 1u << k;
            out->F_sa[k] = F_sa[k];
            out->F_mr[k] = F_mr[k];
            out->z_sa[k] = z_sa[k];
            out->v_sa[k] = v_sa[k];
            out->F_t[k] = F_t[k];
            out->F_us[k] = F_us[k];
        }
        out->F_e[0] = F_e[0];
        out->F_e[1] = F_e[1];
        out->a_sf = dX[MRS_X_VEL + MRS_X_ZS] - p->l_f * dX[MRS_X_VEL + MRS_X_PHI];
        out->a_res = dX[MRS_X_VRES];
        out->a_sf_hat = out->a_sf + out->a_res;
        out->lifted = lifted;
    }
}

/* Dispatch on the Bouc–Wen exponent once per evaluation, not per corner. */
static MRS_ALWAYS_INLINE void eval_dampers(const mrs_vehicle *v, const double *X,
                                           const mrs_vehicle_dampers *d, const double *road,
                                           const mrs_vehicle_ext *ext, double *dX,
                                           mrs_vehicle_outputs *out)
{
    if (v->nkind == 2)
        eval_core(v, X, d, road, ext, dX, out, 2);
    else if (v->nkind == 1)
        eval_core(v, X, d, road, ext, dX, out, 1);
    else
        eval_core(v, X, d, road, ext, dX, out, 0);
}

static MRS_ALWAYS_INLINE void eval(const mrs_vehicle *v, const double *X, const double *U,
                                   const mrs_vehicle_ext *ext, double *dX,
                                   mrs_vehicle_outputs *out)
{
    mrs_vehicle_dampers d;
    dampers_at(v, U + MRS_U_I_FR, &d);
    eval_dampers(v, X, &d, U + MRS_U_ZR_R, ext, dX, out);
}

void mrs_vehicle_rhs(const mrs_vehicle *v, const double X[MRS_NX], const double U[MRS_NU],
                     double dX[MRS_NX])
{
    eval(v, X, U, NULL, dX, NULL);
}

void mrs_vehicle_rhs_ext(const mrs_vehicle *v, const double X[MRS_NX], const double U[MRS_NU],
                         const mrs_vehicle_ext *ext, double dX[MRS_NX])
{
    eval(v, X, U, ext, dX, NULL);
}

void mrs_vehicle_outputs_at(const mrs_vehicle *v, const double X[MRS_NX], const double U[MRS_NU],
                            mrs_vehicle_outputs *out)
{
    double dX[MRS_NX];
    memset(out, 0, sizeof *out);
    eval(v, X, U, NULL, dX, out);
}

void mrs_vehicle_rhs_outputs(const mrs_vehicle *v, const double X[MRS_NX],
                             const double U[MRS_NU], double dX[MRS_NX],
                             mrs_vehicle_outputs *out)
{
    eval(v, X, U, NULL, dX, out);
}

void mrs_vehicle_dampers_at(const mrs_vehicle *v, const double i[4], mrs_vehicle_dampers *d)
{
    dampers_at(v, i, d);
}

void mrs_vehicle_rhs_dampers(const mrs_vehicle *v, const double X[MRS_NX],
                             const mrs_vehicle_dampers *d, const double road[4],
                             double dX[MRS_NX], mrs_vehicle_outputs *out)
{
    if (out)
        eval_dampers(v, X, d, road, NULL, dX, out);
    else
        eval_dampers(v, X, d, road, NULL, dX, NULL);
}

void mrs_vehicle_rhs_mech(const mrs_vehicle *v, const double X[MRS_NX],
                          const mrs_vehicle_dampers *d, const double road[4], double dX[MRS_NX],
                          mrs_vehicle_outputs *out)
{
    if (out)
        eval_core(v, X, d, road, NULL, dX, out, -1);
    else
        eval_core(v, X, d, road, NULL, dX, NULL, -1);
}

static const char *const STATE_NAMES[MRS_NX] = {
    "z_efr",   "z_efl",   "z_ufr",   "z_ufl",   "z_urr",  "z_url",  "z_s",    "phi_sp",
    "theta_sr", "dz_efr", "dz_efl",  "dz_ufr",  "dz_ufl", "dz_urr", "dz_url", "dz_s",
    "dphi_sp", "dtheta_sr", "p_safr", "p_safl", "p_sarr", "p_sarl", "z_res",  "dz_res"};

const char *mrs_vehicle_state_name(size_t k)
{
    return k < MRS_NX ? STATE_NAMES[k] : "?";
}
