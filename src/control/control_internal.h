/* Private to the control module: second-order sections from analogue
 * prototypes, the controller vtable and the state every law shares. */
#ifndef MRS_CONTROL_INTERNAL_H
#define MRS_CONTROL_INTERNAL_H

#include <complex.h>

#include "mrsusp/control.h"

/* One section b(z)/a(z), a0 = 1, direct form II transposed. */
typedef struct ctl_biquad {
    double b0, b1, b2, a1, a2;
    double z1, z2;
} ctl_biquad;

/* Bilinear transform (s = 2 fs (1 − z⁻¹)/(1 + z⁻¹), no pre-warping) of the
 * analogue section (B2 s² + B1 s + B0)/(A2 s² + A1 s + A0). */
void ctl_biquad_bilinear(ctl_biquad *q, double B2, double B1, double B0, double A2, double A1,
                         double A0, double fs);

static inline double ctl_biquad_step(ctl_biquad *q, double x)
{
    const double y = q->b0 * x + q->z1;
    q->z1 = q->b1 * x - q->a1 * y + q->z2;
    q->z2 = q->b2 * x - q->a2 * y;
    return y;
}

static inline void ctl_biquad_reset(ctl_biquad *q) { q->z1 = q->z2 = 0.0; }

/* H(e^{j2πf/fs}) of one section. */
double complex ctl_biquad_response(const ctl_biquad *q, double f, double fs);

/* The state every control law shares: the configuration, the velocity
 * estimators and the semi-active mapping. */
typedef struct ctl_common {
    mrs_controller_config cfg;
    double sin_alpha_gF[2];  /* force lever of the front axle (unused but for docs) */
    ctl_biquad v_body;       /* leaky integrator of a_sf */
    ctl_biquad v_sa[2];      /* filtered derivative of z_sa fr, fl */
    mrs_semiactive *sa;
} ctl_common;

struct mrs_controller_type {
    const char *name;
    size_t state_size;       /* bytes of the law's own state after ctl_common */
    /* allocate and initialise the law's own state (called once, in create) */
    mrs_status (*init)(mrs_controller *c, mrs_error *err);
    void (*fini)(mrs_controller *c);
    void (*reset)(mrs_controller *c);
    /* one step with the estimated signals: v_body (corner), v_sa */
    void (*step)(mrs_controller *c, const mrs_control_input *in, const double v_body[2],
                 const double v_sa[2], mrs_control_output *out);
    size_t (*weights)(const mrs_controller *c, double *w, size_t max);
};

struct mrs_controller {
    const mrs_controller_type *type;
    ctl_common com;
    void *law; /* the law's own state (state_size bytes), or NULL */
};

/* The laws' vtables (controllers.c, fxlms.c). */
extern const mrs_controller_type ctl_type_passive, ctl_type_skyhook_onoff, ctl_type_skyhook,
    ctl_type_groundhook, ctl_type_add, ctl_type_fxlms, ctl_type_fxlms_broadband;

#endif
