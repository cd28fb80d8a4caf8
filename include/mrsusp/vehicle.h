/**
 * @file vehicle.h
 * @brief The 24-state vehicle + diagnostic-station model, Ẋ = F_X(X, U)
 *        (SPEC §3, paper eqs. 1–13 and 16).
 *
 * State X (SPEC §3.1, indices below), input U = [i_fr, i_fl, i_rr, i_rl,
 * z_rfr, z_rfl, ż_rfr, ż_rfl]. Displacements from the unloaded position.
 * The object precomputes what depends only on the parameters (sin α, ω_res²,
 * 1/m, ...) so the right-hand side touches nothing else: many vehicles can be
 * simulated in parallel.
 */
#ifndef MRSUSP_VEHICLE_H
#define MRSUSP_VEHICLE_H

#include <stddef.h>

#include "mrsusp/params.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { MRS_NX = 24, MRS_NU = 8 };

/** State indices (SPEC §3.1 eq. 11). Velocities are at position index + MRS_X_VEL. */
enum {
    MRS_X_ZE_FR = 0, MRS_X_ZE_FL = 1,
    MRS_X_ZU_FR = 2, MRS_X_ZU_FL = 3, MRS_X_ZU_RR = 4, MRS_X_ZU_RL = 5,
    MRS_X_ZS = 6, MRS_X_PHI = 7, MRS_X_THETA = 8,
    MRS_X_VEL = 9,
    MRS_X_P_FR = 18, MRS_X_P_FL = 19, MRS_X_P_RR = 20, MRS_X_P_RL = 21,
    MRS_X_ZRES = 22, MRS_X_VRES = 23
};

/** Input indices (SPEC §3.1 eq. 12). */
enum {
    MRS_U_I_FR = 0, MRS_U_I_FL = 1, MRS_U_I_RR = 2, MRS_U_I_RL = 3,
    MRS_U_ZR_R = 4, MRS_U_ZR_L = 5, MRS_U_VR_R = 6, MRS_U_VR_L = 7
};

/** Everything measurable at one instant (SI units, corners fr fl rr rl). */
typedef struct mrs_vehicle_outputs {
    double F_sa[4];   /**< shock-absorber forces, eq. 6 [N] */
    double F_mr[4];   /**< MR damper forces, eq. 7 [N] */
    double z_sa[4];   /**< shock-absorber deflections, eq. 6 [m] */
    double v_sa[4];   /**< shock-absorber velocities [m/s] */
    double F_t[4];    /**< tire forces, eq. 3 [N] (0 when lifted) */
    double F_us[4];   /**< vertical suspension forces, eq. 4 [N] */
    double F_e[2];    /**< exciter forces, eq. 2 [N] */
    double a_sf;      /**< z̈_s − l_f φ̈_sp, mechanical part [m/s²] */
    double a_res;     /**< z̈_res, oscillator acceleration [m/s²] */
    double a_sf_hat;  /**< a_sf + a_res, the simulated accelerometer [m/s²] */
    unsigned lifted;  /**< bit k set: tire k has lifted off */
} mrs_vehicle_outputs;

typedef struct mrs_vehicle mrs_vehicle;

/** Build the model from @p p (validated: errors name the key). NULL on error. */
mrs_vehicle *mrs_vehicle_create(const mrs_params *p, mrs_error *err);
/** NULL-safe. */
void mrs_vehicle_destroy(mrs_vehicle *v);
/** The parameters the model was built from. */
const mrs_params *mrs_vehicle_params(const mrs_vehicle *v);

/**
 * F_X (eq. 13): dX = Ẋ at state @p X and input @p U. Currents are clamped to
 * [0, i_max] (eq. 9 validity). Pure function of its arguments.
 */
void mrs_vehicle_rhs(const mrs_vehicle *v, const double X[MRS_NX], const double U[MRS_NU],
                     double dX[MRS_NX]);

/** Name of state component @p k ("z_ufr", "p_safl", ...; "?" out of range),
 *  for error messages that name the component at fault. */
const char *mrs_vehicle_state_name(size_t k);

/** The measurable quantities at (X, U); consistent with mrs_vehicle_rhs. */
void mrs_vehicle_outputs_at(const mrs_vehicle *v, const double X[MRS_NX], const double U[MRS_NU],
                            mrs_vehicle_outputs *out);

/* ---- hot-path variants (the integrators); same bits as the functions above ---- */

/** F_X and the outputs at (X, U) in one evaluation: dX as mrs_vehicle_rhs,
 *  *out as mrs_vehicle_outputs_at, bit for bit. */
void mrs_vehicle_rhs_outputs(const mrs_vehicle *v, const double X[MRS_NX],
                             const double U[MRS_NU], double dX[MRS_NX],
                             mrs_vehicle_outputs *out);

/** Bouc–Wen coefficients of the four dampers (fr fl rr rl) at given currents
 *  (eqs. 8-9, currents clamped to [0, i_max]), so that several evaluations at
 *  the same currents (Runge–Kutta stages at one time) share the polynomials. */
typedef struct mrs_vehicle_dampers {
    double A[4];     /**< λ(i) */
    double alpha[4]; /**< λ ε */
    double beta[4];  /**< λ (1 − ε) */
    double gamma[4]; /**< γ(i) [N] */
    double c[4];     /**< c(i) [N s/m] */
} mrs_vehicle_dampers;

/** Fill @p d for the currents @p i [A] (fr fl rr rl). */
void mrs_vehicle_dampers_at(const mrs_vehicle *v, const double i[4], mrs_vehicle_dampers *d);

/** F_X with the dampers of mrs_vehicle_dampers_at(U[0..3]) and @p road =
 *  U[4..7] (z_r r, l, ż_r r, l): the same bits as mrs_vehicle_rhs(X, U). If
 *  @p out is not NULL it also receives the outputs (as mrs_vehicle_outputs_at,
 *  except that padding is not cleared). */
void mrs_vehicle_rhs_dampers(const mrs_vehicle *v, const double X[MRS_NX],
                             const mrs_vehicle_dampers *d, const double road[4],
                             double dX[MRS_NX], mrs_vehicle_outputs *out);

/** mrs_vehicle_rhs_dampers without the hysteresis rows (eq. 7): dX[18..21] = 0,
 *  every other component and *out the same bits. For an integrator that
 *  advances the Bouc–Wen states by their exact flow (the fast one). */
void mrs_vehicle_rhs_mech(const mrs_vehicle *v, const double X[MRS_NX],
                          const mrs_vehicle_dampers *d, const double road[4], double dX[MRS_NX],
                          mrs_vehicle_outputs *out);

#ifdef __cplusplus
}
#endif
#endif
