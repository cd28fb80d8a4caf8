/* The closed loop on the simulator (SPEC §10): the plant sample by sample at
 * its rate, the controller at its own with zero-order hold, a first-order
 * current driver between them, and the metrics of the run. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "control_internal.h"
#include "control_road.h"
#include "mrsusp/alloc.h"

void mrs_control_loop_options_default(mrs_control_loop_options *o)
{
    memset(o, 0, sizeof *o);
    o->tau_driver = 0.005;
    o->i_rear = 0.0;
    o->eval_start = -1.0;
    o->running_window = 4.0;
    o->record = 1;
}

void mrs_control_run_result_free(mrs_control_run_result *r)
{
    if (!r)
        return;
    mrs_recording_destroy(r->rec);
    mrs_free(r->running_rms);
    mrs_free(r->weights);
    memset(r, 0, sizeof *r);
}

/* The recorded channels (SPEC §11 names, so `identify` reads a run). */
enum {
    RC_T, RC_I_FR, RC_I_FL, RC_I_RR, RC_I_RL, RC_F_R, RC_F_L, RC_ZR_FR, RC_ZR_FL, RC_FSA_FR,
    RC_FSA_FL, RC_ZSA_FR, RC_ZSA_FL, RC_A_SF, RC_FMR_FR, RC_FMR_FL, RC_FMR_RR, RC_FMR_RL,
    RC_FT_FR, RC_FT_FL, RC_ICMD_FR, RC_ICMD_FL, RC_FDES_FR, RC_FDES_FL, RC_COUNT
};
static const struct {
    const char *name, *unit;
} RCH[RC_COUNT] = {{"t", "s"},           {"i_fr", "A"},       {"i_fl", "A"},
                   {"i_rr", "A"},        {"i_rl", "A"},       {"f_exc_r", "Hz"},
                   {"f_exc_l", "Hz"},    {"z_r_fr", "m"},     {"z_r_fl", "m"},
                   {"F_sa_fr", "N"},     {"F_sa_fl", "N"},    {"z_sa_fr", "m"},
                   {"z_sa_fl", "m"},     {"a_sf", "m/s^2"},   {"F_mr_fr", "N"},
                   {"F_mr_fl", "N"},     {"F_mr_rr", "N"},    {"F_mr_rl", "N"},
                   {"F_t_fr", "N"},      {"F_t_fl", "N"},     {"i_cmd_fr", "A"},
                   {"i_cmd_fl", "A"},    {"F_des_fr", "N"},   {"F_des_fl", "N"}};

typedef struct loop_ctx {
    const mrs_params *plant;
    const mrs_control_scenario *sc;
    const mrs_controller_config *cc;
    const mrs_control_loop_options *lo;
    ctl_road road;
    mrs_sim *sim;
    mrs_controller *ctl;
    mrs_recording *rec;
    double *ch[RC_COUNT];
    size_t n, R;             /* plant samples, plant samples per controller sample */
    double z_sa_static[2];
    size_t requests, violations;
    double *w_snap;
    size_t n_w, n_snap, cap_snap;
} loop_ctx;

static mrs_status validate(const loop_ctx *x, mrs_error *err)
{
    const mrs_control_loop_options *lo = x->lo;
    mrs_status st = ctl_scenario_validate(x->sc, err);
    if (st)
        return st;
    if (!(lo->tau_driver >= 0.0 && lo->tau_driver <= 1.0))
        return mrs_error_set(err, MRS_EINVAL, "control loop: tau_driver %g s outside [0, 1]",
                             lo->tau_driver);
    if (!(lo->i_rear >= 0.0 && lo->i_rear <= x->plant->i_max))
        return mrs_error_set(err, MRS_EINVAL, "control loop: i_rear %g A outside [0, i_max]",
                             lo->i_rear);
    if (!(lo->running_window > 0.0 && lo->running_window < x->sc->duration))
        return mrs_error_set(err, MRS_EINVAL,
                             "control loop: running_window %g s outside (0, duration)",
                             lo->running_window);
    if (lo->eval_start >= x->sc->duration)
        return mrs_error_set(err, MRS_EINVAL,
                             "control loop: eval_start %g s is not before the end (%g s)",
                             lo->eval_start, x->sc->duration);
    const double r = x->sc->sim.fs / x->cc->fs;
    if (!(fabs(r - round(r)) < 1e-9 * r) || round(r) < 1.0)
        return mrs_error_set(err, MRS_EINVAL,
                             "control loop: the plant rate %g Hz is not a whole multiple of the "
                             "controller rate %g Hz",
                             x->sc->sim.fs, x->cc->fs);
    return MRS_OK;
}

static mrs_status make_recording(loop_ctx *x, mrs_error *err)
{
    x->rec = mrs_recording_create(x->sc->sim.fs, x->n, err);
    if (!x->rec)
        return err->code;
    for (int c = 0; c < RC_COUNT; c++) {
        double *d = mrs_malloc(x->n * sizeof *d);
        if (!d)
            return mrs_error_set(err, MRS_ENOMEM, "control loop: out of memory for %zu samples",
                                 x->n);
        mrs_status st = mrs_recording_adopt_channel(x->rec, RCH[c].name, RCH[c].unit, d, err);
        if (st)
            return st;
        x->ch[c] = d;
    }
    return MRS_OK;
}

/* The road's next sample for the plant: frequencies, or z and ż. */
static void road_at(const loop_ctx *x, size_t i, double f[2], double road[4])
{
    for (int j = 0; j < 2; j++) {
        if (x->road.given) {
            road[j] = x->road.a[j][i];
            road[2 + j] = x->road.b[j][i];
            f[j] = 0.0;
        } else {
            f[j] = x->road.a[j][i];
        }
    }
}

/* Settle (SPEC §3.7) at the first currents, then start at t = 0. */
static mrs_status start(loop_ctx *x, const double i0[4], mrs_error *err)
{
    double f[2], road[4] = {0, 0, 0, 0};
    road_at(x, 0, f, road);
    const double f_rest[2] = {0.0, 0.0};
    mrs_status st = x->road.given ? mrs_sim_reset_road(x->sim, NULL, i0, road, err)
                                  : mrs_sim_reset(x->sim, NULL, i0, f_rest, err);
    if (!st)
        st = mrs_sim_settle(x->sim, x->sc->sim.settle_time, err);
    if (st)
        return st;
    double X[MRS_NX];
    memcpy(X, mrs_sim_state(x->sim), sizeof X);
    mrs_vehicle_outputs o;
    mrs_sim_outputs(x->sim, &o);
    x->z_sa_static[0] = o.z_sa[MRS_FR]; /* the LVDTs are zeroed at the settled car (SPEC §4) */
    x->z_sa_static[1] = o.z_sa[MRS_FL];
    return x->road.given ? mrs_sim_reset_road(x->sim, X, i0, road, err)
                         : mrs_sim_reset(x->sim, X, i0, f, err);
}

static mrs_status snapshot(loop_ctx *x, mrs_error *err)
{
    if (!x->n_w)
        return MRS_OK;
    if (x->n_snap == x->cap_snap) {
        size_t cap = x->cap_snap ? 2 * x->cap_snap : 64;
        double *w = mrs_realloc(x->w_snap, cap * x->n_w * sizeof *w);
        if (!w)
            return mrs_error_set(err, MRS_ENOMEM, "control loop: out of memory (weights)");
        x->w_snap = w;
        x->cap_snap = cap;
    }
    mrs_controller_weights(x->ctl, x->w_snap + x->n_snap * x->n_w, x->n_w);
    x->n_snap++;
    return MRS_OK;
}

/* The sample loop. */
static mrs_status run_loop(loop_ctx *x, mrs_error *err)
{
    const mrs_controller_config *cc = x->cc;
    const double fs = x->sc->sim.fs, tau = x->lo->tau_driver;
    const double alpha = tau > 0.0 ? 1.0 - exp(-1.0 / (fs * tau)) : 1.0;
    const size_t R = x->R, snap_every = (size_t)llround(0.1 * fs);
    const mrs_params *P = x->plant;
    mrs_control_output out = {{cc->i_min, cc->i_min}, {NAN, NAN}, {0, 0}};
    if (x->ctl->type == mrs_controller_passive)
        out.i_cmd[0] = out.i_cmd[1] = cc->i_passive;
    double i_act[2] = {out.i_cmd[0], out.i_cmd[1]};
    const double i0[4] = {i_act[0], i_act[1], x->lo->i_rear, x->lo->i_rear};
    mrs_status st = start(x, i0, err);
    double acc_a = 0.0, acc_z[2] = {0.0, 0.0};
    size_t acc_n = 0;
    const size_t chunk = x->n / 100 > 0 ? x->n / 100 : 1;
    char stage[64];
    snprintf(stage, sizeof stage, "control: %s", x->ctl->type->name);
    for (size_t i = 0; i < x->n && !st; i++) {
        if (i % chunk == 0 &&
            mrs_progress_report(&x->lo->progress, (double)i / (double)x->n, stage))
            return mrs_error_set(err, MRS_EINTERRUPTED, "control run interrupted at t = %.3f s",
                                 (double)i / fs);
        mrs_vehicle_outputs o;
        double U[MRS_NU];
        mrs_sim_input(x->sim, U);
        mrs_sim_outputs(x->sim, &o);
        const double *X = mrs_sim_state(x->sim);
        double f[2], road[4];
        road_at(x, i, f, road);
        /* the sensors the controller reads, averaged over its period (a simple
         * anti-alias filter of its input stage) */
        acc_a += o.a_sf_hat;
        acc_z[0] += o.z_sa[MRS_FR] - x->z_sa_static[0];
        acc_z[1] += o.z_sa[MRS_FL] - x->z_sa_static[1];
        acc_n++;
        if (i % R == 0) {
            mrs_control_input in;
            in.t = (double)i / fs;
            in.a_sf = acc_a / (double)acc_n;
            for (int b = 0; b < 2; b++) {
                in.z_sa[b] = acc_z[b] / (double)acc_n;
                in.z_r[b] = U[MRS_U_ZR_R + b];
                in.f_exc[b] = f[b];
                /* ideal states (comparison only): corner body velocity (eq. 5),
                 * wheel and shock-absorber velocities */
                const double sgn = b == 0 ? -1.0 : 1.0;
                in.v_body[b] = X[MRS_X_VEL + MRS_X_ZS] - P->l_f * X[MRS_X_VEL + MRS_X_PHI] +
                               sgn * P->w * X[MRS_X_VEL + MRS_X_THETA];
                in.v_wheel[b] = X[MRS_X_VEL + MRS_X_ZU_FR + b];
                in.v_sa[b] = o.v_sa[b];
            }
            acc_a = acc_z[0] = acc_z[1] = 0.0;
            acc_n = 0;
            st = mrs_controller_step(x->ctl, &in, &out);
            if (st) {
                st = mrs_error_set(err, st, "controller %s: non-finite input at t = %.6g s",
                                   x->ctl->type->name, in.t);
                break;
            }
            for (int b = 0; b < 2; b++)
                if (isfinite(out.F_des[b]) && out.F_des[b] * out.v_sa[b] > 0.0) {
                    x->requests++;
                    if (out.i_cmd[b] > cc->i_min + 1e-12)
                        x->violations++;
                }
        }
        if (i % snap_every == 0)
            st = snapshot(x, err);
        if (x->ch[0]) {
            double *const *ch = x->ch;
            ch[RC_T][i] = (double)i / fs;
            for (int k = 0; k < 4; k++)
                ch[RC_I_FR + k][i] = U[MRS_U_I_FR + k];
            ch[RC_F_R][i] = f[0];
            ch[RC_F_L][i] = f[1];
            ch[RC_ZR_FR][i] = U[MRS_U_ZR_R];
            ch[RC_ZR_FL][i] = U[MRS_U_ZR_L];
            ch[RC_FSA_FR][i] = o.F_sa[MRS_FR];
            ch[RC_FSA_FL][i] = o.F_sa[MRS_FL];
            ch[RC_ZSA_FR][i] = o.z_sa[MRS_FR] - x->z_sa_static[0];
            ch[RC_ZSA_FL][i] = o.z_sa[MRS_FL] - x->z_sa_static[1];
            ch[RC_A_SF][i] = o.a_sf_hat;
            for (int k = 0; k < 4; k++)
                ch[RC_FMR_FR + k][i] = o.F_mr[k];
            ch[RC_FT_FR][i] = o.F_t[MRS_FR];
            ch[RC_FT_FL][i] = o.F_t[MRS_FL];
            ch[RC_ICMD_FR][i] = out.i_cmd[0];
            ch[RC_ICMD_FL][i] = out.i_cmd[1];
            ch[RC_FDES_FR][i] = out.F_des[0];
            ch[RC_FDES_FL][i] = out.F_des[1];
        }
        if (i + 1 == x->n || st)
            break;
        /* the current driver: a first-order lag towards the held command */
        for (int b = 0; b < 2; b++)
            i_act[b] += alpha * (out.i_cmd[b] - i_act[b]);
        const double i1[4] = {i_act[0], i_act[1], x->lo->i_rear, x->lo->i_rear};
        double f1[2], road1[4];
        road_at(x, i + 1, f1, road1);
        st = x->road.given ? mrs_sim_step_road(x->sim, i1, road1, err)
                           : mrs_sim_step(x->sim, i1, f1, err);
    }
    return st;
}

/* ---- metrics ----------------------------------------------------------------- */

static double rms_about_mean(const double *x, size_t a, size_t b)
{
    double m = 0.0, s = 0.0;
    for (size_t i = a; i < b; i++)
        m += x[i];
    m /= (double)(b - a);
    for (size_t i = a; i < b; i++)
        s += (x[i] - m) * (x[i] - m);
    return sqrt(s / (double)(b - a));
}

/* Amplitude at the road fundamental: lock-in on the phase of exciter r (the
 * integral of its frequency, SPEC §3.2). */
static double harmonic_amplitude(const double *a, const double *f, size_t i0, size_t n, double fs)
{
    double th = 0.0;
    double complex acc = 0.0;
    for (size_t i = 1; i < n; i++) {
        th += MRS_PI * (f[i] + f[i - 1]) / fs;
        if (i >= i0)
            acc += a[i] * cexp(-I * th);
    }
    return 2.0 * cabs(acc) / (double)(n - i0);
}

static mrs_status metrics(loop_ctx *x, mrs_control_run_result *r, mrs_error *err)
{
    mrs_control_metrics *m = &r->metrics;
    const double fs = x->sc->sim.fs, T = (double)(x->n - 1) / fs;
    double t0 = x->lo->eval_start >= 0.0 ? x->lo->eval_start : 0.5 * T;
    size_t i0 = (size_t)llround(t0 * fs), n = x->n;
    if (i0 + 2 > n)
        i0 = n - 2;
    const double *a = x->ch[RC_A_SF];
    double ss = 0.0;
    for (size_t i = i0; i < n; i++)
        ss += a[i] * a[i];
    m->rms_a_sf = sqrt(ss / (double)(n - i0));
    mrs_status st = mrs_wk_rms(a, n, fs, i0, &m->rms_a_sf_wk, err);
    if (st)
        return st;
    m->harmonic_a_sf = x->road.given ? NAN : harmonic_amplitude(a, x->ch[RC_F_R], i0, n, fs);
    m->rms_deflection_fr = rms_about_mean(x->ch[RC_ZSA_FR], i0, n);
    m->rms_tire_force_fr = rms_about_mean(x->ch[RC_FT_FR], i0, n);
    m->i_min = INFINITY;
    m->i_max = -INFINITY;
    for (int b = 0; b < 2; b++) {
        const double *ic = x->ch[RC_ICMD_FR + b];
        double s = 0.0;
        for (size_t i = i0; i < n; i++) {
            s += ic[i];
            m->i_min = fmin(m->i_min, ic[i]);
            m->i_max = fmax(m->i_max, ic[i]);
        }
        m->i_mean[b] = s / (double)(n - i0);
    }
    m->energy_requests = x->requests;
    m->energy_violations = x->violations;
    /* running RMS at the controller samples */
    const size_t W = (size_t)llround(x->lo->running_window * fs), R = x->R;
    r->n_running = (n + R - 1) / R;
    r->running_dt = (double)R / fs;
    r->running_rms = mrs_malloc(r->n_running * sizeof *r->running_rms);
    if (!r->running_rms)
        return mrs_error_set(err, MRS_ENOMEM, "control loop: out of memory");
    double s = 0.0;
    for (size_t i = 0, k = 0; i < n; i++) {
        s += a[i] * a[i];
        if (i >= W)
            s -= a[i - W] * a[i - W];
        if (i % R == 0) {
            const size_t cnt = i + 1 < W ? i + 1 : W;
            r->running_rms[k++] = sqrt(fmax(s, 0.0) / (double)cnt);
        }
    }
    /* convergence: the running RMS stays within 10 % of its final value (the
     * mean of the last tenth of the run) from some time on */
    const size_t nr = r->n_running, tail = nr / 10 > 0 ? nr / 10 : 1;
    double fin = 0.0;
    for (size_t k = nr - tail; k < nr; k++)
        fin += r->running_rms[k];
    fin /= (double)tail;
    size_t kc = nr;
    while (kc > 0 && fabs(r->running_rms[kc - 1] - fin) <= 0.1 * fin)
        kc--;
    m->convergence_time = (double)kc * r->running_dt;
    const size_t k1 = (size_t)llround(x->lo->running_window / r->running_dt);
    const double first = r->running_rms[k1 < nr ? k1 : nr - 1];
    m->converged = m->convergence_time <= 0.75 * T && fin <= first * 1.05;
    return MRS_OK;
}

mrs_status mrs_control_run(const mrs_params *plant, const mrs_control_scenario *sc,
                           const mrs_controller_type *type, const mrs_controller_config *cc,
                           const mrs_control_loop_options *lo, mrs_control_run_result *out,
                           mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (out)
        memset(out, 0, sizeof *out);
    if (!plant || !sc || !type || !cc || !out)
        return mrs_error_set(err, MRS_EINVAL, "control run: NULL argument");
    mrs_control_loop_options lod;
    if (!lo) {
        mrs_control_loop_options_default(&lod);
        lo = &lod;
    }
    loop_ctx x;
    memset(&x, 0, sizeof x);
    x.plant = plant;
    x.sc = sc;
    x.cc = cc;
    x.lo = lo;
    mrs_status st = mrs_params_validate(plant, err);
    if (!st)
        st = validate(&x, err);
    if (st)
        return st;
    x.R = (size_t)llround(sc->sim.fs / cc->fs);
    st = ctl_scenario_road(sc, &x.road, err);
    if (st)
        return st;
    x.n = x.road.n;
    x.ctl = mrs_controller_create(type, cc, err);
    mrs_sim_config simc = sc->sim;
    simc.protocol = MRS_PROTOCOL_HOLD; /* the sim object needs only the numerics */
    x.sim = x.ctl ? mrs_sim_create(plant, &simc, err) : NULL;
    st = x.sim ? MRS_OK : err->code;
    if (!st) {
        x.n_w = mrs_controller_weights(x.ctl, NULL, 0);
        st = make_recording(&x, err);
    }
    if (!st)
        st = run_loop(&x, err);
    if (!st)
        st = metrics(&x, out, err);
    if (!st) {
        snprintf(out->name, sizeof out->name, "%s", type->name);
        out->n_weights = x.n_w;
        out->n_snapshots = x.n_snap;
        out->weights = x.w_snap;
        x.w_snap = NULL;
        if (lo->record) {
            out->rec = x.rec;
            x.rec = NULL;
        }
        (void)mrs_progress_report(&lo->progress, 1.0, "control");
    } else {
        mrs_control_run_result_free(out);
    }
    mrs_free(x.w_snap);
    mrs_recording_destroy(x.rec);
    mrs_sim_destroy(x.sim);
    mrs_controller_destroy(x.ctl);
    ctl_road_free(&x.road);
    return st;
}
