/* The controller object, its shared estimators, and the classical laws:
 * passive, Skyhook (on-off and continuous), groundhook, ADD (SPEC §10). */
#include <math.h>
#include <string.h>

#include "control_internal.h"
#include "mrsusp/alloc.h"

void mrs_controller_config_default(mrs_controller_config *c)
{
    memset(c, 0, sizeof *c);
    c->fs = 500.0;
    c->i_min = 0.0;
    c->i_max = 1.4;
    mrs_params_default(&c->params);
    c->ideal_states = 0;
    c->v_body_hp_hz = 0.3;
    c->v_sa_lp_hz = 40.0;
    c->i_passive = 0.36;
    c->c_sky = 4000.0;
    c->c_ground = 4000.0;
    for (int b = 0; b < 2; b++) {
        c->path[b].kind = MRS_SPATH_FIR;
        c->path[b].fs = 500.0;
    }
    c->harmonics[0] = 1;
    c->harmonics[1] = 2;
    c->harmonics[2] = 3;
    c->n_harmonics = 3;
    c->freq_source = MRS_FXLMS_FREQ_EXCITER;
    c->mu = 0.02;
    c->leakage = 1e-4;
    c->F_max = 3000.0;
    c->taps = 48;
    c->ref_gain = 1000.0;
}

#define CHECK(cond, field, ...)                                                                    \
    do {                                                                                           \
        if (!(cond))                                                                               \
            return mrs_error_set(err, MRS_EINVAL, "controller: " field " " __VA_ARGS__);         \
    } while (0)

mrs_status mrs_controller_config_validate(const mrs_controller_config *c, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!c)
        return mrs_error_set(err, MRS_EINVAL, "controller: NULL configuration");
    CHECK(c->fs >= 50.0 && c->fs <= 10000.0, "fs", "= %g Hz outside [50, 10000]", c->fs);
    mrs_status st = mrs_params_validate(&c->params, err);
    if (st)
        return mrs_error_prefix(err, "controller: design parameters: ");
    CHECK(c->i_min >= 0.0 && c->i_min < c->i_max, "i_min", "= %g A outside [0, i_max)",
          c->i_min);
    CHECK(c->i_max <= c->params.i_max, "i_max", "= %g A above the damper model's %g A",
          c->i_max, c->params.i_max);
    CHECK(c->v_body_hp_hz > 0.0 && c->v_body_hp_hz <= c->fs / 10.0, "v_body_hp_hz",
          "= %g Hz outside (0, fs/10]", c->v_body_hp_hz);
    CHECK(c->v_sa_lp_hz > 0.0 && c->v_sa_lp_hz < c->fs / 2.0, "v_sa_lp_hz",
          "= %g Hz outside (0, fs/2)", c->v_sa_lp_hz);
    CHECK(isfinite(c->i_passive) && c->i_passive >= 0.0 && c->i_passive <= c->params.i_max,
          "i_passive", "= %g A outside [0, i_max]", c->i_passive);
    CHECK(isfinite(c->c_sky) && c->c_sky >= 0.0, "c_sky", "= %g N s/m must be >= 0", c->c_sky);
    CHECK(isfinite(c->c_ground) && c->c_ground >= 0.0, "c_ground", "= %g N s/m must be >= 0",
          c->c_ground);
    CHECK(c->mu > 0.0 && c->mu <= 1.0, "mu", "= %g outside (0, 1]", c->mu);
    CHECK(c->leakage >= 0.0 && c->leakage <= 0.1, "leakage", "= %g outside [0, 0.1]",
          c->leakage);
    CHECK(isfinite(c->F_max) && c->F_max > 0.0, "F_max", "= %g N must be > 0", c->F_max);
    CHECK(c->taps >= 1 && c->taps <= MRS_FXLMS_MAX_TAPS, "taps", "= %zu outside [1, %d]",
          c->taps, MRS_FXLMS_MAX_TAPS);
    CHECK(isfinite(c->ref_gain) && c->ref_gain > 0.0, "ref_gain", "= %g must be > 0",
          c->ref_gain);
    CHECK(c->n_harmonics >= 1 && c->n_harmonics <= MRS_FXLMS_MAX_HARMONICS, "n_harmonics",
          "= %zu outside [1, %d]", c->n_harmonics, MRS_FXLMS_MAX_HARMONICS);
    for (size_t k = 0; k < c->n_harmonics; k++)
        CHECK(c->harmonics[k] >= 1 && c->harmonics[k] <= 50, "harmonics",
              "[%zu] = %u outside [1, 50]", k, c->harmonics[k]);
    CHECK(c->freq_source == MRS_FXLMS_FREQ_EXCITER || c->freq_source == MRS_FXLMS_FREQ_TRACK,
          "freq_source", "= %d is unknown", (int)c->freq_source);
    return MRS_OK;
}

/* ---- the object ----------------------------------------------------------- */

static void estimators_init(ctl_common *m)
{
    const double fs = m->cfg.fs, wh = 2.0 * MRS_PI * m->cfg.v_body_hp_hz,
                 wl = 2.0 * MRS_PI * m->cfg.v_sa_lp_hz;
    /* body velocity: leaky integral 1/(s + ω_h) of the acceleration (a pure
     * integral would drift on any offset) */
    ctl_biquad_bilinear(&m->v_body, 0, 0, 1, 0, 1, wh, fs);
    /* deflection velocity: s/(1 + s/ω_l), a derivative without the high-frequency
     * gain of a difference quotient */
    for (int b = 0; b < 2; b++)
        ctl_biquad_bilinear(&m->v_sa[b], 0, 1, 0, 0, 1.0 / wl, 1, fs);
}

mrs_controller *mrs_controller_create(const mrs_controller_type *t,
                                      const mrs_controller_config *c, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!t || !c) {
        mrs_error_set(err, MRS_EINVAL, "controller: NULL type or configuration");
        return NULL;
    }
    if (mrs_controller_config_validate(c, err) != MRS_OK)
        return NULL;
    mrs_controller *ct = mrs_calloc(1, sizeof *ct);
    if (!ct) {
        mrs_error_set(err, MRS_ENOMEM, "controller: out of memory");
        return NULL;
    }
    ct->type = t;
    ct->com.cfg = *c;
    estimators_init(&ct->com);
    ct->com.sa = mrs_semiactive_create(&c->params, c->fs, c->i_min, c->i_max, err);
    if (!ct->com.sa) {
        mrs_free(ct);
        return NULL;
    }
    if (t->state_size) {
        ct->law = mrs_calloc(1, t->state_size);
        if (!ct->law) {
            mrs_semiactive_destroy(ct->com.sa);
            mrs_free(ct);
            mrs_error_set(err, MRS_ENOMEM, "controller %s: out of memory", t->name);
            return NULL;
        }
    }
    if (t->init && t->init(ct, err) != MRS_OK) {
        mrs_controller_destroy(ct);
        return NULL;
    }
    mrs_controller_reset(ct);
    return ct;
}

void mrs_controller_destroy(mrs_controller *c)
{
    if (!c)
        return;
    if (c->type->fini)
        c->type->fini(c);
    mrs_semiactive_destroy(c->com.sa);
    mrs_free(c->law);
    mrs_free(c);
}

void mrs_controller_reset(mrs_controller *c)
{
    if (!c)
        return;
    ctl_biquad_reset(&c->com.v_body);
    for (int b = 0; b < 2; b++)
        ctl_biquad_reset(&c->com.v_sa[b]);
    mrs_semiactive_reset(c->com.sa);
    if (c->type->reset)
        c->type->reset(c);
}

static int input_finite(const mrs_control_input *in, int ideal)
{
    double s = in->t + in->a_sf;
    for (int b = 0; b < 2; b++) {
        s += in->z_sa[b] + in->z_r[b] + in->f_exc[b];
        if (ideal)
            s += in->v_body[b] + in->v_wheel[b] + in->v_sa[b];
    }
    return isfinite(s);
}

mrs_status mrs_controller_step(mrs_controller *c, const mrs_control_input *in,
                               mrs_control_output *out)
{
    const mrs_controller_config *cfg = &c->com.cfg;
    for (int b = 0; b < 2; b++) {
        out->i_cmd[b] = cfg->i_min;
        out->F_des[b] = NAN;
        out->v_sa[b] = 0.0;
    }
    if (!input_finite(in, cfg->ideal_states))
        return MRS_ENUMERIC;
    double vb[2], vsa[2];
    const double vbe = ctl_biquad_step(&c->com.v_body, in->a_sf);
    for (int b = 0; b < 2; b++) {
        vsa[b] = ctl_biquad_step(&c->com.v_sa[b], in->z_sa[b]);
        vb[b] = vbe; /* one accelerometer (middle front) for both corners */
        if (cfg->ideal_states) {
            vb[b] = in->v_body[b];
            vsa[b] = in->v_sa[b];
        }
        out->v_sa[b] = vsa[b];
    }
    c->type->step(c, in, vb, vsa, out);
    for (int b = 0; b < 2; b++) {
        double i = out->i_cmd[b];
        out->i_cmd[b] = !(i >= cfg->i_min) ? cfg->i_min : i > cfg->i_max ? cfg->i_max : i;
    }
    return MRS_OK;
}

const mrs_controller_type *mrs_controller_type_of(const mrs_controller *c)
{
    return c ? c->type : NULL;
}

size_t mrs_controller_weights(const mrs_controller *c, double *w, size_t max)
{
    return c && c->type->weights ? c->type->weights(c, w, max) : 0;
}

/* ---- the classical laws ---------------------------------------------------- */

static void passive_step(mrs_controller *c, const mrs_control_input *in, const double vb[2],
                         const double vsa[2], mrs_control_output *out)
{
    (void)in;
    (void)vb;
    (void)vsa;
    out->i_cmd[0] = out->i_cmd[1] = c->com.cfg.i_passive;
}

/* On-off Skyhook: the damper can push against the body's motion exactly when
 * the body and the deflection move the same way (F = −c v opposes v_sa, the
 * sky force −c_sky v_body has its sign when v_body·v_sa > 0). */
static void skyhook_onoff_step(mrs_controller *c, const mrs_control_input *in, const double vb[2],
                               const double vsa[2], mrs_control_output *out)
{
    (void)in;
    for (int b = 0; b < 2; b++)
        out->i_cmd[b] = vb[b] * vsa[b] > 0.0 ? c->com.cfg.i_max : c->com.cfg.i_min;
}

/* Continuous Skyhook: ask for the sky force; the mapping makes it semi-active. */
static void skyhook_step(mrs_controller *c, const mrs_control_input *in, const double vb[2],
                         const double vsa[2], mrs_control_output *out)
{
    (void)in;
    for (int b = 0; b < 2; b++) {
        out->F_des[b] = -c->com.cfg.c_sky * vb[b];
        out->i_cmd[b] = mrs_semiactive_current(c->com.sa, (size_t)b, out->F_des[b], vsa[b]);
    }
}

/* On-off groundhook: the wheel velocity follows from v_sa = g_z (v_body −
 * v_wheel) (eq. 4); the damper pushes against the wheel's motion when
 * v_wheel·v_sa < 0. */
static void groundhook_step(mrs_controller *c, const mrs_control_input *in, const double vb[2],
                            const double vsa[2], mrs_control_output *out)
{
    const double gz = c->com.cfg.params.g_z[MRS_FRONT];
    for (int b = 0; b < 2; b++) {
        const double vw = c->com.cfg.ideal_states ? in->v_wheel[b] : vb[b] - vsa[b] / gz;
        out->i_cmd[b] = vw * vsa[b] < 0.0 ? c->com.cfg.i_max : c->com.cfg.i_min;
    }
}

/* Acceleration-driven damping (Savaresi et al.): hard when the body
 * accelerates in the direction of the deflection. */
static void add_step(mrs_controller *c, const mrs_control_input *in, const double vb[2],
                     const double vsa[2], mrs_control_output *out)
{
    (void)vb;
    for (int b = 0; b < 2; b++)
        out->i_cmd[b] = in->a_sf * vsa[b] > 0.0 ? c->com.cfg.i_max : c->com.cfg.i_min;
}

const mrs_controller_type ctl_type_passive = {"passive", 0, NULL, NULL, NULL, passive_step, NULL};
const mrs_controller_type ctl_type_skyhook_onoff = {"skyhook_onoff", 0,    NULL, NULL,
                                                    NULL,            skyhook_onoff_step, NULL};
const mrs_controller_type ctl_type_skyhook = {"skyhook", 0, NULL, NULL, NULL, skyhook_step, NULL};
const mrs_controller_type ctl_type_groundhook = {"groundhook", 0,    NULL, NULL,
                                                 NULL,         groundhook_step, NULL};
const mrs_controller_type ctl_type_add = {"add", 0, NULL, NULL, NULL, add_step, NULL};

const mrs_controller_type *mrs_controller_passive = &ctl_type_passive;
const mrs_controller_type *mrs_controller_skyhook_onoff = &ctl_type_skyhook_onoff;
const mrs_controller_type *mrs_controller_skyhook = &ctl_type_skyhook;
const mrs_controller_type *mrs_controller_groundhook = &ctl_type_groundhook;
const mrs_controller_type *mrs_controller_add = &ctl_type_add;
const mrs_controller_type *mrs_controller_fxlms = &ctl_type_fxlms;
const mrs_controller_type *mrs_controller_fxlms_broadband = &ctl_type_fxlms_broadband;

static const mrs_controller_type *const ALL[] = {
    &ctl_type_passive, &ctl_type_skyhook_onoff, &ctl_type_skyhook, &ctl_type_groundhook,
    &ctl_type_add,     &ctl_type_fxlms,         &ctl_type_fxlms_broadband};

size_t mrs_controller_type_count(void) { return sizeof ALL / sizeof ALL[0]; }

const mrs_controller_type *mrs_controller_type_at(size_t i)
{
    return i < mrs_controller_type_count() ? ALL[i] : NULL;
}

const mrs_controller_type *mrs_controller_lookup(const char *name)
{
    for (size_t i = 0; name && i < mrs_controller_type_count(); i++)
        if (strcmp(ALL[i]->name, name) == 0)
            return ALL[i];
    return NULL;
}

const char *mrs_controller_type_name(const mrs_controller_type *t) { return t ? t->name : "?"; }
