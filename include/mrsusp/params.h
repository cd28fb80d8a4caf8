/**
 * @file params.h
 * @brief The vehicle-model parameter set (SPEC §3.9, paper Tables 1 and 2).
 *
 * A plain struct of doubles in SI units (angles in degrees, as users write
 * them; the model converts). Corners are ordered fr, fl, rr, rl; exciters r, l;
 * axles f, r. Every field has a key (the same in parameter files and in
 * `--set KEY=VALUE`): corner keys take `_fr _fl _rr _rl`, axle keys `_f _r`,
 * exciter keys `_r _l`; the key without its suffix sets all of them at once.
 * Bouc–Wen polynomials (`bw_gamma`, `bw_lambda`, `bw_c`) take 4 coefficients
 * (i^0..i^3), or one at a time as `bw_gamma_0` .. `bw_gamma_3`.
 */
#ifndef MRSUSP_PARAMS_H
#define MRSUSP_PARAMS_H

#include <stddef.h>
#include <stdio.h>

#include "mrsusp/core.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mrs_params {
    /* Exciters (eqs. 1-2). */
    double A_rf;        /**< exciter (eccentric) amplitude [m], both exciters, > 0 */
    double m_ef[2];     /**< exciter plate masses [kg] (r, l), > 0 */
    double k_re;        /**< plate-to-eccentric stiffness [N/m], >= 0 */
    double c_re;        /**< plate-to-eccentric damping [N s/m], >= 0 */
    double k_ge;        /**< plate-to-ground stiffness [N/m], >= 0 */
    double c_ge;        /**< plate-to-ground damping [N s/m], >= 0 */
    /* Wheels and tires (eq. 3), corners fr fl rr rl. */
    double m_u[4];      /**< wheel (unsprung) masses [kg], > 0 */
    double k_t[4];      /**< tire stiffnesses [N/m], > 0 */
    double c_t[4];      /**< tire damping [N s/m], >= 0 */
    /* Body (eqs. 5, 10). */
    double m_s;         /**< body mass [kg], > 0 */
    double I_sp;        /**< pitch inertia [kg m^2], > 0 */
    double I_sr;        /**< roll inertia [kg m^2], > 0 */
    double l_f;         /**< CG to front axle [m], > 0 */
    double l_r;         /**< CG to rear axle [m], > 0 */
    double w;           /**< CG to suspension attachment, lateral [m], > 0 */
    double c_us[4];     /**< generalised vertical suspension damping [N s/m], >= 0 */
    /* Shock absorbers (eqs. 4, 6). */
    double k_sa[4];     /**< shock-absorber spring stiffness [N/m], >= 0 */
    double g_z[2];      /**< displacement lever ratio (f, r), > 0 */
    double g_F[2];      /**< force lever ratio (f, r), > 0 */
    double alpha[2];    /**< shock-absorber inclination [deg] (f, r), in (0, 90] */
    /* Bouc-Wen MR damper (eqs. 7-9), all four dampers. */
    double bw_gamma[4]; /**< gamma(i) coefficients of i^0..i^3 [N] */
    double bw_lambda[4];/**< lambda(i) coefficients of i^0..i^3 [-] */
    double bw_c[4];     /**< c(i) coefficients of i^0..i^3 [N s/m] */
    double bw_n;        /**< Bouc-Wen exponent n, in [1, 10] */
    double bw_eps;      /**< epsilon: alpha = lambda eps, beta = lambda (1 - eps) */
    double bw_s;        /**< velocity scale s_bw: v_h = s_bw v (1000: mm/s), > 0 */
    double i_max;       /**< upper current clamp [A], in (0, 5] */
    /* Harmonic oscillator (eq. 16). */
    double f_res;       /**< oscillator natural frequency [Hz], > 0 */
    double zeta_res;    /**< oscillator damping ratio, >= 0 */
    double g_res;       /**< oscillator gain [1/kg], >= 0 (0 switches it off) */
    double g;           /**< gravitational acceleration [m/s^2], >= 0 */
} mrs_params;

/** Fill @p p with the paper's values (SPEC §3.9). */
void mrs_params_default(mrs_params *p);

/**
 * Set one value by key. A suffixed key ("c_us_fr", "g_z_f", "m_ef_l",
 * "bw_gamma_2") sets one field; an unsuffixed group key ("c_us", "k_t") sets
 * all of its members. Unknown keys give MRS_ENOTFOUND naming the key; a list
 * key (bw_gamma) given one value gives MRS_EINVAL. Does not validate ranges
 * (see mrs_params_validate), but rejects NaN/Inf.
 */
mrs_status mrs_params_set(mrs_params *p, const char *key, double value, mrs_error *err);

/** Set a group key from @p n values (n = 4 for corners and polynomials, 2 for
 *  axles/exciters; n = 1 broadcasts). */
mrs_status mrs_params_set_list(mrs_params *p, const char *key, const double *v, size_t n,
                               mrs_error *err);

/** Read one value by suffixed (or scalar) key. */
mrs_status mrs_params_get(const mrs_params *p, const char *key, double *value, mrs_error *err);

/** Address of the field a scalar or suffixed key names (NULL if unknown);
 *  used by fitting to vary parameters by name. */
double *mrs_params_ref(mrs_params *p, const char *key);

/** Longest key, including the terminating NUL. */
#define MRS_PARAMS_KEY_SIZE 32
/** Most members of a group key (corners, polynomial coefficients). */
#define MRS_PARAMS_MAX_MEMBERS 4

/**
 * The scalar or suffixed keys that @p key stands for: the key itself for a
 * scalar or suffixed key ("m_s", "k_t_fr"), its members for a group key
 * ("c_us" → c_us_fr .. c_us_rl, "g_z" → g_z_f, g_z_r, "bw_gamma" →
 * bw_gamma_0 .. bw_gamma_3). *n receives 1..MRS_PARAMS_MAX_MEMBERS.
 * MRS_ENOTFOUND naming an unknown key.
 */
mrs_status mrs_params_members(const char *key, char members[][MRS_PARAMS_KEY_SIZE], size_t *n,
                              mrs_error *err);

/**
 * Apply "KEY=VALUE" (VALUE a number, or for list keys "a,b,c,d" or
 * "[a, b, c, d]"). Errors name the key and the offending text.
 */
mrs_status mrs_params_assign(mrs_params *p, const char *assignment, mrs_error *err);

/** Check every value against its documented range; the message names the key. */
mrs_status mrs_params_validate(const mrs_params *p, mrs_error *err);

/**
 * Load a parameter file (libconfig syntax, `key = value;`, lists as
 * `[a, b, c, d]`) on top of the current values of @p p. Unknown keys, wrong
 * types and syntax errors are reported with file and line. Validates after.
 */
mrs_status mrs_params_load(mrs_params *p, const char *path, mrs_error *err);

/**
 * Write @p p as a parameter file that mrs_params_load reads back exactly
 * (17 significant digits). @p header is written as leading comment lines
 * (may be NULL). Returns MRS_EIO on a write error.
 */
mrs_status mrs_params_write(const mrs_params *p, FILE *f, const char *header, mrs_error *err);

/** Number of file keys (group keys: one per row of SPEC §3.9). */
size_t mrs_params_key_count(void);
/** The i-th file key and its documentation ("unit; range; meaning"), for help. */
const char *mrs_params_key_name(size_t i);
const char *mrs_params_key_doc(size_t i);

#ifdef __cplusplus
}
#endif
#endif
