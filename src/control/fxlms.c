/* FxLMS, two actuators (the front dampers), one error (â_sf), SPEC §10:
 * narrowband (sin/cos references at the harmonics of each exciter's phase)
 * and broadband (adaptive FIR filters from the road displacements). The
 * references are filtered through the models of the identified paths H_r,
 * H_l; the update is normalised (NLMS) with leakage; the asked force is
 * limited and made semi-active by the mapping. Everything is allocated in
 * init; a step allocates nothing. */
#include <math.h>
#include <string.h>

#include "control_internal.h"
#include "mrsusp/alloc.h"

/* References of the narrowband law: exciter j, harmonic k, cos/sin. */
#define NB_MAX_REFS (2 * 2 * MRS_FXLMS_MAX_HARMONICS)

/* The zero-crossing tracker of one exciter (MRS_FXLMS_FREQ_TRACK): z_r =
 * A cos Θ crosses zero upwards at Θ = −π/2; between crossings the phase
 * runs at the frequency of the last period. */
typedef struct tracker {
    double z_prev, t_prev;
    double t_cross;   /* last upward crossing [s]; NaN before the first */
    double f;         /* frequency of the last whole period [Hz]; 0 before */
} tracker;

typedef struct fxlms_state {
    int broadband;
    size_t nref;                          /* references per damper */
    size_t taps;                          /* 1 (narrowband) or the FIR length */
    double th[2];                         /* exciter phases (exciter mode) [rad] */
    double f_prev[2];
    tracker trk[2];
    /* weights w[b][r][m] and histories (r: reference, m: tap) */
    double *w;                            /* 2 × nref × taps */
    double *x;                            /* nref × taps: reference history (newest first) */
    double *xf;                           /* 2 × nref × taps: filtered references */
    mrs_spath_filter *filt[2][NB_MAX_REFS];
    double u[2];                          /* the last asked force */
    double g[2];                          /* 1: the last asked force was produced, 0: the
                                             mapping saturated (no gradient through it) */
    double *x_last;                       /* nref: the newest references of the last step */
} fxlms_state;

static fxlms_state *st_of(const mrs_controller *c) { return c->law; }

static mrs_status check_paths(const mrs_controller_config *cfg, const char *name,
                              mrs_error *err)
{
    for (int b = 0; b < 2; b++) {
        const mrs_spath_model *m = &cfg->path[b];
        if (fabs(m->fs - cfg->fs) > 1e-9 * cfg->fs)
            return mrs_error_set(err, MRS_EINVAL,
                                 "controller %s: the model of path %s is at %g Hz, the "
                                 "controller at %g Hz",
                                 name, b ? "l" : "r", m->fs, cfg->fs);
        double s = 0.0;
        for (size_t j = 0; j <= m->nb && j < MRS_SPATH_MAX_TAPS; j++)
            s += fabs(m->b[j]);
        if (!(s > 0.0) || !isfinite(s))
            return mrs_error_set(err, MRS_EINVAL,
                                 "controller %s: the model of path %s is empty or not finite "
                                 "(fit it with mrs_spath_fit first)",
                                 name, b ? "l" : "r");
    }
    return MRS_OK;
}

static mrs_status init_common(mrs_controller *c, int broadband, mrs_error *err)
{
    const mrs_controller_config *cfg = &c->com.cfg;
    fxlms_state *s = st_of(c);
    mrs_status st = check_paths(cfg, c->type->name, err);
    if (st)
        return st;
    s->broadband = broadband;
    s->nref = broadband ? 2 : 4 * cfg->n_harmonics;
    s->taps = broadband ? cfg->taps : 1;
    const size_t nw = 2 * s->nref * s->taps;
    s->w = mrs_calloc(nw, sizeof *s->w);
    s->x = mrs_calloc(s->nref * s->taps, sizeof *s->x);
    s->xf = mrs_calloc(nw, sizeof *s->xf);
    s->x_last = mrs_calloc(s->nref, sizeof *s->x_last);
    if (!s->w || !s->x || !s->xf || !s->x_last)
        return mrs_error_set(err, MRS_ENOMEM, "controller %s: out of memory", c->type->name);
    for (int b = 0; b < 2; b++)
        for (size_t r = 0; r < s->nref; r++) {
            s->filt[b][r] = mrs_spath_filter_create(&cfg->path[b], err);
            if (!s->filt[b][r])
                return err->code;
        }
    return MRS_OK;
}

static mrs_status nb_init(mrs_controller *c, mrs_error *err) { return init_common(c, 0, err); }
static mrs_status bb_init(mrs_controller *c, mrs_error *err) { return init_common(c, 1, err); }

static void fx_fini(mrs_controller *c)
{
    fxlms_state *s = st_of(c);
    if (!s)
        return;
    for (int b = 0; b < 2; b++)
        for (size_t r = 0; r < NB_MAX_REFS; r++)
            mrs_spath_filter_destroy(s->filt[b][r]);
    mrs_free(s->w);
    mrs_free(s->x);
    mrs_free(s->xf);
    mrs_free(s->x_last);
}

static void fx_reset(mrs_controller *c)
{
    fxlms_state *s = st_of(c);
    const size_t nw = 2 * s->nref * s->taps;
    memset(s->w, 0, nw * sizeof *s->w);
    memset(s->x, 0, s->nref * s->taps * sizeof *s->x);
    memset(s->xf, 0, nw * sizeof *s->xf);
    memset(s->x_last, 0, s->nref * sizeof *s->x_last);
    for (int b = 0; b < 2; b++) {
        for (size_t r = 0; r < s->nref; r++)
            mrs_spath_filter_reset(s->filt[b][r]);
        s->th[b] = 0.0;
        s->f_prev[b] = 0.0;
        s->trk[b] = (tracker){0.0, 0.0, NAN, 0.0};
        s->u[b] = 0.0;
        s->g[b] = 0.0;
    }
}

/* The phase of exciter j at this sample (SPEC §3.2: the integral of the
 * frequency), from the frequency channel or the zero-crossing tracker;
 * returns 0 while no frequency is known. */
static int exciter_phase(fxlms_state *s, const mrs_controller_config *cfg,
                         const mrs_control_input *in, int j, double *th)
{
    if (cfg->freq_source == MRS_FXLMS_FREQ_EXCITER) {
        const double f = in->f_exc[j];
        s->th[j] = fmod(s->th[j] + MRS_PI * (f + s->f_prev[j]) / cfg->fs, 2.0 * MRS_PI);
        s->f_prev[j] = f;
        *th = s->th[j];
        return f > 0.0;
    }
    tracker *t = &s->trk[j];
    const double z = in->z_r[j];
    if (t->z_prev < 0.0 && z >= 0.0) {
        const double tc = t->t_prev + (in->t - t->t_prev) * (-t->z_prev) / (z - t->z_prev);
        if (!isnan(t->t_cross)) {
            const double f = 1.0 / (tc - t->t_cross);
            t->f = f >= 0.5 && f <= 100.0 ? f : 0.0;
        }
        t->t_cross = tc;
    }
    t->z_prev = z;
    t->t_prev = in->t;
    if (!(t->f > 0.0))
        return 0;
    *th = -0.5 * MRS_PI + 2.0 * MRS_PI * t->f * (in->t - t->t_cross);
    return 1;
}

/* The references of this sample into s->x (newest first for the FIR). */
static void references(fxlms_state *s, const mrs_controller_config *cfg,
                       const mrs_control_input *in)
{
    if (s->broadband) {
        const size_t L = s->taps;
        for (size_t j = 0; j < 2; j++) {
            double *h = s->x + j * L;
            memmove(h + 1, h, (L - 1) * sizeof *h);
            h[0] = cfg->ref_gain * in->z_r[j];
        }
        return;
    }
    for (int j = 0; j < 2; j++) {
        double th = 0.0;
        const int on = exciter_phase(s, cfg, in, j, &th);
        for (size_t k = 0; k < cfg->n_harmonics; k++) {
            const double a = th * (double)cfg->harmonics[k];
            double *xr = s->x + 4 * k + 2 * (size_t)j;
            xr[0] = on ? cos(a) : 0.0;
            xr[1] = on ? sin(a) : 0.0;
        }
    }
}

/*
 * One step. The filtered references are the gradient of e with respect to
 * the weights through the path and through the semi-active mapping: the
 * reference enters the model filter of damper b times g_b, 1 when the force
 * asked of b was produced and 0 when the mapping saturated (the force then
 * does not depend on the weights). The filters take the previous step's
 * references: the force asked now reaches the error from the next sample on
 * (zero-order hold and the sensors' averaging, one controller period).
 */
static void fx_step(mrs_controller *c, const mrs_control_input *in, const double vb[2],
                    const double vsa[2], mrs_control_output *out)
{
    (void)vb;
    const mrs_controller_config *cfg = &c->com.cfg;
    fxlms_state *s = st_of(c);
    const size_t R = s->nref, L = s->taps, RL = R * L;
    double power = 0.0;
    for (int b = 0; b < 2; b++) {
        double *xf = s->xf + (size_t)b * RL;
        for (size_t r = 0; r < R; r++) {
            double *h = xf + r * L;
            if (L > 1)
                memmove(h + 1, h, (L - 1) * sizeof *h);
            h[0] = mrs_spath_filter_step(s->filt[b][r], s->g[b] * s->x_last[r]);
        }
        for (size_t q = 0; q < RL; q++)
            power += xf[q] * xf[q];
    }
    /* NLMS update with leakage: e = d + Σ H_b F_b, so −μ e x'_b descends e² */
    const double e = in->a_sf;
    if (power > 0.0) {
        const double g = cfg->mu * e / (power + 1e-30), keep = 1.0 - cfg->leakage;
        for (size_t q = 0; q < 2 * RL; q++)
            s->w[q] = keep * s->w[q] - g * s->xf[q];
    }
    references(s, cfg, in);
    for (size_t r = 0; r < R; r++)
        s->x_last[r] = s->x[r * L];
    for (int b = 0; b < 2; b++) {
        const double *w = s->w + (size_t)b * RL;
        double u = 0.0;
        for (size_t q = 0; q < RL; q++)
            u += w[q] * s->x[q];
        u = u > cfg->F_max ? cfg->F_max : u < -cfg->F_max ? -cfg->F_max : u;
        s->u[b] = u;
        out->F_des[b] = u;
        if (cfg->active) {
            s->g[b] = 1.0;
            continue;
        }
        const double i = mrs_semiactive_current(c->com.sa, (size_t)b, u, vsa[b]);
        out->i_cmd[b] = i;
        /* produced within 10 % (or 5 N): the mapping is not saturated */
        const double F = mrs_semiactive_force(c->com.sa, (size_t)b, i, vsa[b]);
        s->g[b] = fabs(F - u) <= 0.1 * fabs(u) + 5.0 ? 1.0 : 0.0;
    }
}

static size_t fx_weights(const mrs_controller *c, double *w, size_t max)
{
    const fxlms_state *s = c->law;
    const size_t n = 2 * s->nref * s->taps;
    if (w)
        memcpy(w, s->w, (n < max ? n : max) * sizeof *w);
    return n;
}

const mrs_controller_type ctl_type_fxlms = {"fxlms",   sizeof(fxlms_state), nb_init, fx_fini,
                                            fx_reset,  fx_step,             fx_weights};
const mrs_controller_type ctl_type_fxlms_broadband = {
    "fxlms_broadband", sizeof(fxlms_state), bb_init, fx_fini, fx_reset, fx_step, fx_weights};
