/* Configuration and the sample-by-sample simulator object (SPEC §3.10). */
#include <math.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/bouc_wen.h"
#include "sim_internal.h"

static const double TWO_PI = 6.283185307179586476925286766559;

void mrs_sim_config_default(mrs_sim_config *c)
{
    memset(c, 0, sizeof *c);
    c->fs = 10000.0;
    c->seed = 1;
    c->integrator = mrs_integrator_fast;
    c->rtol = 1e-6;
    c->atol = 1e-6;
    c->h_min = 1e-12;
    c->max_steps = 100000;
    c->substeps = 1;
    c->fast_max_step = 1e-4;
    c->protocol = MRS_PROTOCOL_PAPER;
    c->f_high = 15.0;
    c->t_ramp_up = 3.0;
    c->t_high = 15.0;
    c->t_ramp_down = 2.0;
    c->f_hold = 12.0;
    c->t_hold = 60.0;
    c->t_stop = 3.0;
    c->t_idle = 7.0;
    c->t_hold_ramp = 0.0;
    c->phase_offset = 0.0;
    c->sync_dip = 0.4; /* slow, shallow dips: the FM stays inside the ±0.4 Hz bands (SPEC §5.4) */
    c->sync_duration = 4.0;
    c->sync_period = 4.0;
    c->current_mean = 0.36;
    c->current_std = 0.15;
    c->current_bandwidth = 25.0;
    c->settle_time = 10.0;
    c->sensor_clip = 1;
    c->record_truth = 1;
}

mrs_status mrs_sim_config_paper_currents(mrs_sim_config *cfg, int index, mrs_error *err)
{
    /* SPEC §4: the four configurations of the paper (mean / std, A). */
    static const double tab[4][2] = {{0.12, 0.08}, {0.36, 0.15}, {0.59, 0.24}, {0.78, 0.32}};
    if (index < 1 || index > 4)
        return mrs_error_set(err, MRS_EINVAL, "config: current configuration %d is not 1..4",
                             index);
    cfg->current_mean = tab[index - 1][0];
    cfg->current_std = tab[index - 1][1];
    return MRS_OK;
}

mrs_status mrs_protocol_parse(const char *name, mrs_protocol *out, mrs_error *err)
{
    if (name && strcmp(name, "paper") == 0) {
        *out = MRS_PROTOCOL_PAPER;
        return MRS_OK;
    }
    if (name && strcmp(name, "hold") == 0) {
        *out = MRS_PROTOCOL_HOLD;
        return MRS_OK;
    }
    return mrs_error_set(err, MRS_EINVAL, "protocol: unknown protocol '%s' (paper, hold)",
                         name ? name : "(null)");
}

const char *mrs_protocol_name(mrs_protocol p)
{
    switch (p) {
    case MRS_PROTOCOL_PAPER: return "paper";
    case MRS_PROTOCOL_HOLD: return "hold";
    }
    return "?";
}

const char *mrs_sim_sensor_name(size_t k)
{
    static const char *const names[MRS_SENS_COUNT] = {"i_fr",    "i_fl",    "i_rr",
                                                      "i_rl",    "F_sa_fr", "F_sa_fl",
                                                      "z_sa_fr", "z_sa_fl", "a_sf"};
    return k < MRS_SENS_COUNT ? names[k] : "?";
}

#define CHECK(cond, name, fmt, val)                                                                \
    do {                                                                                           \
        if (!(cond))                                                                               \
            return mrs_error_set(err, MRS_EINVAL, "%s: " fmt, name, val);                          \
    } while (0)

static int finite_ge0(double x)
{
    return isfinite(x) && x >= 0.0;
}

mrs_status mrs_sim_config_validate(const mrs_sim_config *c, const mrs_params *p, mrs_error *err)
{
    const double i_max = p ? p->i_max : 1.4;
    if (!c)
        return mrs_error_set(err, MRS_EINVAL, "simulation config is NULL");
    CHECK(isfinite(c->fs) && c->fs >= 100.0 && c->fs <= 1e6, "fs",
          "sample rate %g Hz outside [100, 1e6]", c->fs);
    if (c->integrator && c->integrator != mrs_integrator_fast &&
        c->integrator != mrs_integrator_rkf45 && c->integrator != mrs_integrator_rk4)
        return mrs_error_set(err, MRS_EINVAL, "integrator: unknown integrator type");
    CHECK(isfinite(c->rtol) && c->rtol >= 1e-14 && c->rtol <= 1e-2, "rtol",
          "%g outside [1e-14, 1e-2]", c->rtol);
    CHECK(isfinite(c->atol) && c->atol >= 1e-16 && c->atol <= 1e-2, "atol",
          "%g outside [1e-16, 1e-2]", c->atol);
    CHECK(finite_ge0(c->h_min) && c->h_min < 1.0 / c->fs, "h_min", "%g s outside [0, 1/fs)",
          c->h_min);
    CHECK(c->max_steps >= 1, "max_steps", "%lu must be >= 1", c->max_steps);
    CHECK(c->substeps >= 1 && c->substeps <= 1000, "substeps", "%u outside [1, 1000]",
          c->substeps);
    CHECK(isfinite(c->fast_max_step) && c->fast_max_step >= 1e-7 && c->fast_max_step <= 1e-3,
          "fast_max_step", "%g s outside [1e-7, 1e-3]", c->fast_max_step);
    CHECK(c->protocol == MRS_PROTOCOL_PAPER || c->protocol == MRS_PROTOCOL_HOLD, "protocol",
          "unknown protocol %d", (int)c->protocol);
    CHECK(isfinite(c->f_high) && c->f_high > 0.0 && c->f_high <= 100.0, "f_high",
          "%g Hz outside (0, 100]", c->f_high);
    CHECK(isfinite(c->f_hold) && c->f_hold > 0.0 && c->f_hold <= 100.0, "f_hold",
          "%g Hz outside (0, 100]", c->f_hold);
    CHECK(finite_ge0(c->t_ramp_up), "t_ramp_up", "%g s must be >= 0", c->t_ramp_up);
    CHECK(finite_ge0(c->t_high), "t_high", "%g s must be >= 0", c->t_high);
    CHECK(finite_ge0(c->t_ramp_down), "t_ramp_down", "%g s must be >= 0", c->t_ramp_down);
    CHECK(finite_ge0(c->t_hold), "t_hold", "%g s must be >= 0", c->t_hold);
    CHECK(finite_ge0(c->t_stop), "t_stop", "%g s must be >= 0", c->t_stop);
    CHECK(finite_ge0(c->t_idle), "t_idle", "%g s must be >= 0", c->t_idle);
    CHECK(finite_ge0(c->t_hold_ramp), "t_hold_ramp", "%g s must be >= 0", c->t_hold_ramp);
    CHECK(isfinite(c->phase_offset), "phase_offset", "%g rad must be finite", c->phase_offset);
    CHECK(finite_ge0(c->sync_dip) && c->sync_dip < c->f_hold, "sync_dip",
          "%g Hz outside [0, f_hold)", c->sync_dip);
    CHECK(isfinite(c->sync_period) && c->sync_period > 0.0, "sync_period", "%g s must be > 0",
          c->sync_period);
    CHECK(isfinite(c->sync_duration) && c->sync_duration > 0.0 &&
              c->sync_duration <= c->sync_period,
          "sync_duration", "%g s outside (0, sync_period]", c->sync_duration);
    CHECK(isfinite(c->current_mean) && c->current_mean >= 0.0 && c->current_mean <= i_max,
          "current_mean", "%g A outside [0, i_max]", c->current_mean);
    CHECK(finite_ge0(c->current_std), "current_std", "%g A must be >= 0", c->current_std);
    CHECK(isfinite(c->current_bandwidth) && c->current_bandwidth > 0.0 &&
              c->current_bandwidth <= 0.5 * c->fs,
          "current_bandwidth", "%g Hz outside (0, fs/2]", c->current_bandwidth);
    for (int k = 0; k < 2; k++)
        CHECK(isfinite(c->i_rear[k]) && c->i_rear[k] >= 0.0 && c->i_rear[k] <= i_max,
              k ? "i_rear_rl" : "i_rear_rr", "%g A outside [0, i_max]", c->i_rear[k]);
    CHECK(isfinite(c->settle_time) && c->settle_time > 0.0 && c->settle_time <= 1e4,
          "settle_time", "%g s outside (0, 1e4]", c->settle_time);
    CHECK(finite_ge0(c->noise_current), "noise_current", "%g A must be >= 0", c->noise_current);
    CHECK(finite_ge0(c->noise_force), "noise_force", "%g N must be >= 0", c->noise_force);
    CHECK(finite_ge0(c->noise_lvdt), "noise_lvdt", "%g m must be >= 0", c->noise_lvdt);
    CHECK(finite_ge0(c->noise_accel), "noise_accel", "%g m/s^2 must be >= 0", c->noise_accel);
    CHECK(c->quant_bits <= 32, "quant_bits", "%u outside [0, 32]", c->quant_bits);
    if ((c->ext_f_exc[0] == NULL) != (c->ext_f_exc[1] == NULL))
        return mrs_error_set(err, MRS_EINVAL,
                             "ext_f_exc: give both exciter frequencies (r and l) or neither");
    if ((c->ext_z_r[0] == NULL) != (c->ext_z_r[1] == NULL))
        return mrs_error_set(err, MRS_EINVAL,
                             "ext_z_r: give both exciter displacements (r and l) or neither");
    CHECK(isfinite(c->lead_in) && c->lead_in >= 0.0 && c->lead_in <= 600.0, "lead_in",
          "%g s outside [0, 600]", c->lead_in);
    for (int b = 0; b < 2 && c->ext_z_r[0]; b++)
        for (size_t n = 0; n < c->ext_n; n++)
            if (!isfinite(c->ext_z_r[b][n]) || fabs(c->ext_z_r[b][n]) > 1.0)
                return mrs_error_set(err, MRS_EINVAL,
                                     "ext_z_r_%s: sample %zu (t = %.6f s) = %g m is not a finite "
                                     "displacement within 1 m",
                                     b ? "fl" : "fr", n, (double)n / c->fs, c->ext_z_r[b][n]);
    int any_ext = c->ext_f_exc[0] != NULL || c->ext_z_r[0] != NULL;
    for (int k = 0; k < 4; k++)
        any_ext |= c->ext_current[k] != NULL;
    if (any_ext) {
        CHECK(c->ext_n >= 2, "ext_n", "%zu samples: external inputs need at least 2", c->ext_n);
        for (int k = 0; k < 4; k++) {
            if (!c->ext_current[k])
                continue;
            for (size_t n = 0; n < c->ext_n; n++)
                if (!isfinite(c->ext_current[k][n]))
                    return mrs_error_set(err, MRS_EINVAL,
                                         "ext_current_%s: sample %zu (t = %.6f s) is not finite",
                                         mrs_corner_name((size_t)k), n, (double)n / c->fs);
        }
        for (int b = 0; b < 2 && c->ext_f_exc[0]; b++)
            for (size_t n = 0; n < c->ext_n; n++)
                if (!finite_ge0(c->ext_f_exc[b][n]) || c->ext_f_exc[b][n] > 100.0)
                    return mrs_error_set(err, MRS_EINVAL,
                                         "ext_f_exc_%s: sample %zu (t = %.6f s) = %g Hz outside "
                                         "[0, 100]",
                                         b ? "l" : "r", n, (double)n / c->fs, c->ext_f_exc[b][n]);
    } else if (c->ext_n != 0) {
        return mrs_error_set(err, MRS_EINVAL, "ext_n: %zu given without any external input array",
                             c->ext_n);
    }
    /* the count before rounding: a run too long to count in size_t is
     * reported as too long, not as 0 samples */
    const double nr = mrs_sim_config_samples_real(c);
    if (nr > 2147483648.0)
        return mrs_error_set(err, MRS_EINVAL,
                             "duration: %.4g s at %g Hz is %.4g samples: run too long (at most "
                             "2^31 samples)",
                             nr / c->fs, c->fs, nr);
    size_t n = mrs_sim_config_samples(c);
    CHECK(n >= 2, "duration", "%zu samples: the run must be at least 2 samples long", n);
    CHECK(n <= (size_t)1 << 31, "duration", "%zu samples: run too long", n);
    return MRS_OK;
}

/* ------------------------------------------------------------------------ */

struct mrs_sim {
    mrs_params params;
    mrs_vehicle *veh;
    const mrs_integrator_type *type;
    void *istate;
    double fs, h;
    double phase_offset;
    size_t n;           /* sample index: t = n / fs (no accumulated rounding) */
    double X[MRS_NX];
    double i[4], f[2], th[2];
    double cs[4];       /* cos/sin of th[0], th[1] (rotated sample to sample, see
                           mrs_sim_step) */
    /* the dampers at the currents i (eq. 9) in dbuf[dcur]; the integrator
     * leaves those at the next sample's currents in the other one */
    mrs_vehicle_dampers dbuf[2];
    unsigned dcur;
    unsigned long steps, rhs_evals;
    int road_given;     /* 1: the road is given sample by sample (mrs_sim_reset_road) */
    double road[4];     /* then: z_r r, l [m], ż_r r, l [m/s] at the present sample */
};

/* cs is advanced by rotation (two multiplications per exciter instead of a
 * sincos) and recomputed from th every CS_RESYNC samples, so the rounding
 * drift of the rotation stays below 1e-13. */
enum { CS_RESYNC = 1024 };

static void update_cs(mrs_sim *s)
{
    for (int b = 0; b < 2; b++) {
        s->cs[2 * b] = cos(s->th[b]);
        s->cs[2 * b + 1] = sin(s->th[b]);
    }
}

mrs_sim *mrs_sim_create(const mrs_params *p, const mrs_sim_config *cfg, mrs_error *err)
{
    mrs_library_init();
    if (!p || !cfg) {
        mrs_error_set(err, MRS_EINVAL, "mrs_sim_create: NULL parameters or config");
        return NULL;
    }
    if (mrs_sim_config_validate(cfg, p, err) != MRS_OK)
        return NULL;
    mrs_sim *s = mrs_calloc(1, sizeof *s);
    if (!s) {
        mrs_error_set(err, MRS_ENOMEM, "out of memory creating the simulator");
        return NULL;
    }
    s->params = *p;
    s->veh = mrs_vehicle_create(p, err);
    if (!s->veh) {
        mrs_free(s);
        return NULL;
    }
    s->type = cfg->integrator ? cfg->integrator : mrs_integrator_fast;
    if (s->type->alloc(cfg, &s->istate, err) != MRS_OK) {
        mrs_vehicle_destroy(s->veh);
        mrs_free(s);
        return NULL;
    }
    s->fs = cfg->fs;
    s->h = 1.0 / cfg->fs;
    s->phase_offset = cfg->phase_offset;
    (void)mrs_sim_reset(s, NULL, NULL, NULL, NULL);
    return s;
}

void mrs_sim_destroy(mrs_sim *s)
{
    if (!s)
        return;
    if (s->istate)
        s->type->free(s->istate);
    mrs_vehicle_destroy(s->veh);
    mrs_free(s);
}

mrs_status mrs_sim_reset(mrs_sim *s, const double X0[MRS_NX], const double i0[4],
                         const double f0[2], mrs_error *err)
{
    if (!s)
        return mrs_error_set(err, MRS_EINVAL, "mrs_sim_reset: NULL simulator");
    if (X0) {
        int k = mrs_sim_first_nonfinite(X0, MRS_NX);
        if (k >= 0)
            return mrs_error_set(err, MRS_EINVAL, "initial state component %s is not finite",
                                 mrs_vehicle_state_name((size_t)k));
        memcpy(s->X, X0, sizeof s->X);
    } else {
        memset(s->X, 0, sizeof s->X);
    }
    for (int k = 0; k < 4; k++)
        s->i[k] = i0 ? i0[k] : 0.0;
    for (int b = 0; b < 2; b++)
        s->f[b] = f0 ? f0[b] : 0.0;
    /* Θ_r(0) = −π/2: the eccentric starts (and settles) at mid stroke, z_r = 0,
     * so settling with the road at rest and spinning up join without a step. */
    s->th[0] = -0.5 * MRS_PI;
    s->th[1] = -0.5 * MRS_PI + s->phase_offset;
    update_cs(s);
    mrs_vehicle_dampers_at(s->veh, s->i, &s->dbuf[s->dcur]);
    s->n = 0;
    s->steps = s->rhs_evals = 0;
    s->road_given = 0;
    memset(s->road, 0, sizeof s->road);
    s->type->reset(s->istate);
    return MRS_OK;
}

static mrs_status check_road(const double road[4], const char *what, mrs_error *err)
{
    static const char *const N[4] = {"z_r_fr", "z_r_fl", "dz_r_fr", "dz_r_fl"};
    for (int k = 0; k < 4; k++)
        if (!isfinite(road[k]))
            return mrs_error_set(err, MRS_EINVAL, "%s: road input %s = %g is not finite", what,
                                 N[k], road[k]);
    return MRS_OK;
}

mrs_status mrs_sim_reset_road(mrs_sim *s, const double X0[MRS_NX], const double i0[4],
                              const double road0[4], mrs_error *err)
{
    if (!s || !road0)
        return mrs_error_set(err, MRS_EINVAL, "mrs_sim_reset_road: NULL simulator or road");
    mrs_status st = check_road(road0, "mrs_sim_reset_road", err);
    if (!st)
        st = mrs_sim_reset(s, X0, i0, NULL, err);
    if (st)
        return st;
    s->road_given = 1;
    memcpy(s->road, road0, sizeof s->road);
    return MRS_OK;
}

static void interval_setup(mrs_sim *s, mrs_sim_interval *iv, const double i_next[4],
                           const double f_next[2])
{
    iv->veh = s->veh;
    iv->t0 = (double)s->n / s->fs;
    iv->h = s->h;
    iv->inv_h = s->fs;
    iv->A = s->params.A_rf;
    for (int k = 0; k < 4; k++) {
        iv->i0[k] = s->i[k];
        iv->di[k] = i_next ? i_next[k] - s->i[k] : 0.0;
    }
    for (int b = 0; b < 2; b++) {
        iv->th0[b] = s->th[b];
        iv->w0[b] = TWO_PI * s->f[b];
        iv->dw[b] = f_next ? TWO_PI * (f_next[b] - s->f[b]) : 0.0;
    }
    memcpy(iv->cs0, s->cs, sizeof iv->cs0);
    iv->road_given = s->road_given;
    for (int b = 0; b < 2 && s->road_given; b++) {
        iv->rz0[b] = iv->rz1[b] = s->road[b];
        iv->rv0[b] = iv->rv1[b] = s->road[2 + b];
    }
    memcpy(iv->i1, i_next ? i_next : s->i, sizeof iv->i1);
    iv->d0 = &s->dbuf[s->dcur];
    iv->d1 = &s->dbuf[s->dcur ^ 1u];
    iv->k1 = NULL;
    iv->have_d1 = 0;
    iv->steps = iv->rhs_evals = 0;
    iv->bad_rhs = -1;
    iv->bad_t = 0.0;
}

mrs_status mrs_sim_settle(mrs_sim *s, double duration, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local); /* the status comes back through err->code */
    if (!s || !isfinite(duration) || duration < 0.0)
        return mrs_error_set(err, MRS_EINVAL, "settle_time: %g s must be >= 0", duration);
    const size_t n = (size_t)llround(duration * s->fs);
    mrs_sim_interval iv;
    interval_setup(s, &iv, NULL, NULL);
    for (int b = 0; b < 2; b++) {
        iv.w0[b] = iv.dw[b] = 0.0; /* exciters at rest at their present phase */
        iv.rv0[b] = iv.rv1[b] = 0.0; /* a given road held at its present value */
    }
    for (size_t k = 0; k < n; k++) {
        iv.t0 = -duration + (double)k / s->fs; /* settling runs before t = 0 */
        mrs_status st = s->type->apply(s->istate, &iv, s->X, err);
        if (st != MRS_OK)
            return mrs_error_prefix(err, "settling: ");
    }
    s->type->reset(s->istate);
    return MRS_OK;
}

/* mrs_sim_step with the interval already set up (iv->k1 possibly given). */
static mrs_status step_interval(mrs_sim *s, mrs_sim_interval *iv, const double i_next[4],
                                const double f_next[2], mrs_error *err)
{
    mrs_status st = s->type->apply(s->istate, iv, s->X, err);
    s->steps += iv->steps;
    s->rhs_evals += iv->rhs_evals;
    if (st != MRS_OK)
        return st;
    for (int b = 0; b < 2; b++) {
        /* exact integral of the linear frequency (eq. 1), wrapped to keep Θ small */
        const double dth = iv->h * (iv->w0[b] + 0.5 * iv->dw[b]);
        double th = iv->th0[b] + dth;
        /* fmod(th, 2π) without the libm call in the usual case: for th in
         * [2π, 4π) the subtraction is exact (Sterbenz), i.e. equal to fmod */
        if (th >= TWO_PI && th < 2.0 * TWO_PI)
            th -= TWO_PI;
        else if (th <= -TWO_PI && th > -2.0 * TWO_PI)
            th += TWO_PI;
        else if (!(fabs(th) < TWO_PI))
            th = fmod(th, TWO_PI);
        s->th[b] = th;
        double cd, sd;
        mrs_sim_cossin_small(dth, &cd, &sd);
        const double c = s->cs[2 * b], sn = s->cs[2 * b + 1];
        s->cs[2 * b] = c * cd - sn * sd;
        s->cs[2 * b + 1] = sn * cd + c * sd;
        if (f_next)
            s->f[b] = f_next[b];
    }
    s->n++;
    if (s->n % CS_RESYNC == 0)
        update_cs(s);
    if (i_next) {
        memcpy(s->i, i_next, sizeof s->i);
        if (iv->have_d1)
            s->dcur ^= 1u; /* = mrs_vehicle_dampers_at(i_next), already computed */
        else
            mrs_vehicle_dampers_at(s->veh, s->i, &s->dbuf[s->dcur]);
    }
    return MRS_OK;
}

/* Interval set-up for the given road: from the present sample to road_next. */
static void interval_road(const mrs_sim *s, mrs_sim_interval *iv, const double road_next[4])
{
    for (int b = 0; b < 2; b++) {
        iv->rz1[b] = road_next[b];
        iv->rv1[b] = road_next[2 + b];
    }
    (void)s;
}

mrs_status mrs_sim_step(mrs_sim *s, const double i_next[4], const double f_next[2], mrs_error *err)
{
    if (s->road_given)
        return mrs_error_set(err, MRS_EINVAL,
                             "mrs_sim_step: the simulator is driven by a given road "
                             "(mrs_sim_step_road)");
    mrs_sim_interval iv;
    interval_setup(s, &iv, i_next, f_next);
    return step_interval(s, &iv, i_next, f_next, err);
}

mrs_status mrs_sim_step_road(mrs_sim *s, const double i_next[4], const double road_next[4],
                             mrs_error *err)
{
    if (!s || !road_next)
        return mrs_error_set(err, MRS_EINVAL, "mrs_sim_step_road: NULL simulator or road");
    if (!s->road_given)
        return mrs_error_set(err, MRS_EINVAL,
                             "mrs_sim_step_road: start the given road with mrs_sim_reset_road");
    mrs_status st = check_road(road_next, "mrs_sim_step_road", err);
    if (st)
        return st;
    mrs_sim_interval iv;
    interval_setup(s, &iv, i_next, NULL);
    interval_road(s, &iv, road_next);
    st = step_interval(s, &iv, i_next, NULL, err);
    if (!st)
        memcpy(s->road, road_next, sizeof s->road);
    return st;
}

/* F_X at the present sample into k1 with the outputs: without the
 * hysteresis rows when the fast integrator advances p by its exact flow. */
static void rhs_k1(const mrs_sim *s, const double road[4], double *k1, mrs_vehicle_outputs *out)
{
    const mrs_vehicle_dampers *d = &s->dbuf[s->dcur];
    if (s->type == &mrs_sim_fast_type && mrs_sim_fast_mech(s->istate))
        mrs_vehicle_rhs_mech(s->veh, s->X, d, road, k1, out);
    else
        mrs_vehicle_rhs_dampers(s->veh, s->X, d, road, k1, out);
}

mrs_status mrs_sim_output_step(mrs_sim *s, mrs_vehicle_outputs *out, double U[MRS_NU],
                               const double i_next[4], const double f_next[2], mrs_error *err)
{
    double Ul[MRS_NU];
    double *u = U ? U : Ul;
    mrs_sim_input(s, u);
    if (s->road_given)
        return mrs_error_set(err, MRS_EINVAL, "mrs_sim_output_step: given road: use "
                             "mrs_sim_output_step_road");
    if (s->type == mrs_integrator_rkf45 || !i_next) { /* rkf45 evaluates its own stages */
        mrs_vehicle_outputs_at(s->veh, s->X, u, out);
        return i_next ? mrs_sim_step(s, i_next, f_next, err) : MRS_OK;
    }
    /* F_X at (X, U) is both the outputs' evaluation and RK4's first stage:
     * the same bits as mrs_vehicle_outputs_at (mrs_sim_input's road is
     * mrs_sim_road0, dbuf[dcur] the dampers at its currents). */
    double k1_local[MRS_NX];
    double *k1 = s->type->k1_buffer ? s->type->k1_buffer(s->istate) : k1_local;
    rhs_k1(s, u + MRS_U_ZR_R, k1, out);
    mrs_sim_interval iv;
    interval_setup(s, &iv, i_next, f_next);
    iv.k1 = k1;
    return step_interval(s, &iv, i_next, f_next, err);
}

mrs_status mrs_sim_output_step_road(mrs_sim *s, mrs_vehicle_outputs *out, double U[MRS_NU],
                                    const double i_next[4], const double road_next[4],
                                    mrs_error *err)
{
    double Ul[MRS_NU];
    double *u = U ? U : Ul;
    mrs_sim_input(s, u);
    if (s->type == mrs_integrator_rkf45 || !i_next) { /* rkf45 evaluates its own stages */
        mrs_vehicle_outputs_at(s->veh, s->X, u, out);
        return i_next ? mrs_sim_step_road(s, i_next, road_next, err) : MRS_OK;
    }
    mrs_status st = check_road(road_next, "mrs_sim_step_road", err);
    if (st)
        return st;
    double k1_local[MRS_NX];
    double *k1 = s->type->k1_buffer ? s->type->k1_buffer(s->istate) : k1_local;
    rhs_k1(s, u + MRS_U_ZR_R, k1, out);
    mrs_sim_interval iv;
    interval_setup(s, &iv, i_next, NULL);
    interval_road(s, &iv, road_next);
    iv.k1 = k1;
    st = step_interval(s, &iv, i_next, NULL, err);
    if (!st)
        memcpy(s->road, road_next, sizeof s->road);
    return st;
}

double mrs_sim_time(const mrs_sim *s)
{
    return (double)s->n / s->fs;
}

const double *mrs_sim_state(const mrs_sim *s)
{
    return s->X;
}

void mrs_sim_input(const mrs_sim *s, double U[MRS_NU])
{
    for (int k = 0; k < 4; k++)
        U[k] = mrs_current_clamp(s->i[k], s->params.i_max, NULL);
    if (s->road_given) {
        memcpy(U + MRS_U_ZR_R, s->road, sizeof s->road);
        return;
    }
    const double w[2] = {TWO_PI * s->f[0], TWO_PI * s->f[1]}; /* as interval_setup's w0 */
    mrs_sim_road0(s->params.A_rf, s->cs, w, U + MRS_U_ZR_R);
}

void mrs_sim_outputs(const mrs_sim *s, mrs_vehicle_outputs *out)
{
    double U[MRS_NU];
    mrs_sim_input(s, U);
    mrs_vehicle_outputs_at(s->veh, s->X, U, out);
}

const mrs_vehicle *mrs_sim_vehicle(const mrs_sim *s)
{
    return s->veh;
}

void mrs_sim_counters(const mrs_sim *s, unsigned long *steps, unsigned long *rhs_evals)
{
    if (steps)
        *steps = s->steps;
    if (rhs_evals)
        *rhs_evals = s->rhs_evals;
}
