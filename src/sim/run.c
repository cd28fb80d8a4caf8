/* The whole simulated experiment (SPEC §3.7 settling, §4 protocol and
 * sensors, §11 channel names) into an mrs_recording. */
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/bouc_wen.h"
#include "core/alloc_internal.h"
#include "lead_in.h"
#include "sim_internal.h"
#include "sim_rng.h"

/* Sensor ranges (SPEC §4): ±2 A, ±5 kN, ±30 mm (60 mm LVDT about the settled
 * position), ±10 g. */
static double sensor_range(size_t k)
{
    if (k <= MRS_SENS_I_RL)
        return 2.0;
    if (k <= MRS_SENS_F_SA_FL)
        return 5000.0;
    if (k <= MRS_SENS_Z_SA_FL)
        return 0.030;
    return 10.0 * 9.81;
}

static double sensor_noise(const mrs_sim_config *c, size_t k)
{
    if (k <= MRS_SENS_I_RL)
        return c->noise_current;
    if (k <= MRS_SENS_F_SA_FL)
        return c->noise_force;
    if (k <= MRS_SENS_Z_SA_FL)
        return c->noise_lvdt;
    return c->noise_accel;
}

static mrs_status meta_str(mrs_recording *r, const char *key, const char *v, mrs_error *err)
{
    return mrs_recording_set_meta(r, key, v, err);
}

static mrs_status meta_d(mrs_recording *r, const char *key, double v, mrs_error *err)
{
    char buf[40];
    snprintf(buf, sizeof buf, "%.17g", v);
    return mrs_recording_set_meta(r, key, buf, err);
}

static mrs_status meta_u(mrs_recording *r, const char *key, unsigned long v, mrs_error *err)
{
    char buf[32];
    snprintf(buf, sizeof buf, "%lu", v);
    return mrs_recording_set_meta(r, key, buf, err);
}

#define TRY(x)                                                                                     \
    do {                                                                                           \
        mrs_status st_ = (x);                                                                      \
        if (st_ != MRS_OK)                                                                         \
            return st_;                                                                            \
    } while (0)

static mrs_status write_meta(mrs_recording *r, const mrs_sim_config *c, const mrs_sim_report *rep,
                             mrs_error *err)
{
    char key[64];
    TRY(meta_str(r, "mrsusp_version", mrs_version(), err));
    /* fs is the recording's own sample rate (written by every writer), not metadata. */
    TRY(mrs_sim_config_to_meta(c, r, err));
    for (int k = 0; k < 4; k++) {
        snprintf(key, sizeof key, "ext_current_%s", mrs_corner_name((size_t)k));
        TRY(meta_str(r, key, c->ext_current[k] ? "given" : "none", err));
    }
    TRY(meta_str(r, "ext_f_exc", c->ext_f_exc[0] ? "given" : "none", err));
    TRY(meta_str(r, "ext_z_r", c->ext_z_r[0] ? "given" : "none", err));
    if (c->ext_z_r[0])
        TRY(meta_d(r, "lead_in", c->lead_in, err));
    for (int k = 0; k < 4; k++) {
        snprintf(key, sizeof key, "z_sa_static_%s", mrs_corner_name((size_t)k));
        TRY(meta_d(r, key, rep->z_sa_static[k], err));
    }
    for (int k = 0; k < 4; k++) {
        snprintf(key, sizeof key, "F_sa_static_%s", mrs_corner_name((size_t)k));
        TRY(meta_d(r, key, rep->F_sa_static[k], err));
    }
    for (int k = 0; k < 4; k++) {
        snprintf(key, sizeof key, "current_clamped_%s", mrs_corner_name((size_t)k));
        TRY(meta_u(r, key, (unsigned long)rep->current_clamped[k], err));
    }
    for (size_t k = 0; k < MRS_SENS_COUNT; k++) {
        snprintf(key, sizeof key, "clipped_%s", mrs_sim_sensor_name(k));
        TRY(meta_u(r, key, (unsigned long)rep->clipped[k], err));
    }
    for (int k = 0; k < 4; k++) {
        snprintf(key, sizeof key, "lifted_%s", mrs_corner_name((size_t)k));
        TRY(meta_u(r, key, (unsigned long)rep->lifted[k], err));
    }
    TRY(meta_d(r, "settle_residual", rep->settle_residual, err));
    return MRS_OK;
}

/* Noise, quantisation, range clip of one sensor channel (SPEC §4). */
static mrs_status apply_sensor(double *x, size_t n, const mrs_sim_config *c, size_t k,
                               size_t *clipped, mrs_error *err)
{
    const double R = sensor_range(k);
    const double sd = sensor_noise(c, k);
    if (sd > 0.0) {
        gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
        if (!rng)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory (noise of %s)",
                                 mrs_sim_sensor_name(k));
        gsl_rng_set(rng, mrs_sim_derive_seed(c->seed, 10u + (unsigned)k));
        for (size_t i = 0; i < n; i++)
            x[i] += gsl_ran_gaussian_ziggurat(rng, sd);
        gsl_rng_free(rng);
    }
    if (c->quant_bits > 0) {
        const double lsb = 2.0 * R / ldexp(1.0, (int)c->quant_bits);
        for (size_t i = 0; i < n; i++)
            x[i] = lsb * nearbyint(x[i] / lsb);
    }
    size_t cl = 0;
    if (c->sensor_clip) {
        for (size_t i = 0; i < n; i++) {
            if (x[i] > R) {
                x[i] = R;
                cl++;
            } else if (x[i] < -R) {
                x[i] = -R;
                cl++;
            }
        }
    }
    *clipped = cl;
    return MRS_OK;
}

enum {
    CH_T, CH_I_FR, CH_I_FL, CH_I_RR, CH_I_RL, CH_F_R, CH_F_L, CH_ZR_FR, CH_ZR_FL,
    CH_FSA_FR, CH_FSA_FL, CH_ZSA_FR, CH_ZSA_FL, CH_A_SF,
    CH_FMR_FR, CH_FMR_FL, CH_FMR_RR, CH_FMR_RL, CH_FSA_RR, CH_FSA_RL,
    CH_FT_FR, CH_FT_FL, CH_FT_RR, CH_FT_RL, CH_COUNT
};

static const struct {
    const char *name, *unit;
} CHANNELS[CH_COUNT] = {
    {"t", "s"},        {"i_fr", "A"},     {"i_fl", "A"},     {"i_rr", "A"},
    {"i_rl", "A"},     {"f_exc_r", "Hz"}, {"f_exc_l", "Hz"}, {"z_r_fr", "m"},
    {"z_r_fl", "m"},   {"F_sa_fr", "N"},  {"F_sa_fl", "N"},  {"z_sa_fr", "m"},
    {"z_sa_fl", "m"},  {"a_sf", "m/s^2"}, {"F_mr_fr", "N"},  {"F_mr_fl", "N"},
    {"F_mr_rr", "N"},  {"F_mr_rl", "N"},  {"F_sa_rr", "N"},  {"F_sa_rl", "N"},
    {"F_t_fr", "N"},   {"F_t_fl", "N"},   {"F_t_rr", "N"},   {"F_t_rl", "N"},
};

const char *mrs_sim_channel_name(size_t k)
{
    return k < CH_COUNT ? CHANNELS[k].name : NULL;
}

static int channel_wanted(const mrs_sim_config *c, int ch)
{
    if (ch >= CH_FT_FR)
        return c->record_tires != 0;
    if (ch >= CH_FMR_FR)
        return c->record_truth != 0;
    return 1;
}

/* Mean and std of x[0..n). */
static void stats(const double *x, size_t n, double *mean, double *std)
{
    const double m = mrs_sim_sum(x, n) / (double)n;
    double e0 = 0.0, e1 = 0.0;
    size_t k = 0;
    for (; k + 1 < n; k += 2) {
        e0 += (x[k] - m) * (x[k] - m);
        e1 += (x[k + 1] - m) * (x[k + 1] - m);
    }
    if (k < n)
        e0 += (x[k] - m) * (x[k] - m);
    *mean = m;
    *std = sqrt((e0 + e1) / (double)n);
}

/* Bytes from one channel's start to the next's in make_recording's block:
 * whole pages, then 192 bytes (three cache lines) more, so each channel
 * starts further into its page than the one before (up to 21 channels get
 * distinct offsets: 21 x 192 < 4096). */
enum { CH_STAGGER = 192 };

static size_t channel_stride(size_t N)
{
    const size_t page = 4096, bytes = N * sizeof(double);
    return (bytes + page - 1) / page * page + CH_STAGGER;
}

/* The recording with every wanted channel uninitialised (every sample is
 * written later); ch[c] points at channel c's storage, NULL when not
 * recorded. The recording is the only large allocation (memory, not
 * arithmetic, dominates a 10 kHz run). The channels are views into one
 * block the recording holds, staggered (channel_stride): the recording loop
 * writes all of them at every sample, and channels allocated one by one all
 * started at the same offset in their pages, so the stores fought over the
 * same cache sets and 4 KiB-aliased in the store queue (12 % of the
 * stepping: 100 -> 88 ns a sample). */
static mrs_status make_recording(const mrs_sim_config *cfg, size_t N, mrs_recording **out,
                                 double **ch, mrs_error *err)
{
    mrs_recording *rec = *out = mrs_recording_create(cfg->fs, N, err);
    if (!rec)
        return err->code;
    size_t nw = 0;
    for (int c = 0; c < CH_COUNT; c++)
        nw += channel_wanted(cfg, c) != 0;
    const size_t stride = channel_stride(N);
    if (nw && stride > SIZE_MAX / nw)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory for %zu channels of %zu samples",
                             nw, N);
    char *block = mrs_malloc(nw ? nw * stride : 1);
    if (!block)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory for %zu channels of %zu samples",
                             nw, N);
    mrs_status st = mrs_recording_hold(rec, block, mrs_free, err);
    if (st != MRS_OK) {
        mrs_free(block);
        return st;
    }
    mrs_advise_hugepages(block, nw * stride);
    size_t k = 0;
    for (int c = 0; c < CH_COUNT && st == MRS_OK; c++) {
        if (!channel_wanted(cfg, c))
            continue;
        double *d = (double *)(void *)(block + k * stride);
        k++;
        st = mrs_recording_view_channel(rec, CHANNELS[c].name, CHANNELS[c].unit, d, err);
        ch[c] = d;
    }
    return st;
}

/* The inputs straight into their channels (SPEC §4): exciter frequencies of
 * the protocol, the front currents (random, or given and clamped), the rear
 * currents; their statistics into the report. */
static mrs_status make_inputs(const mrs_params *p, const mrs_sim_config *cfg, size_t N,
                              double *const *ch, mrs_sim_report *rep, mrs_error *err)
{
    double *cur[4] = {ch[CH_I_FR], ch[CH_I_FL], ch[CH_I_RR], ch[CH_I_RL]};
    double *fx[2] = {ch[CH_F_R], ch[CH_F_L]};
    size_t hold0 = 0, hold1 = 0;
    mrs_status st = mrs_sim_protocol_frequencies(cfg, fx[0], fx[1], &hold0, &hold1, err);
    if (st != MRS_OK)
        return st;
    if (!cfg->ext_current[0] || !cfg->ext_current[1]) {
        /* the random front currents (streams 0 = fr, 1 = fl), generated together */
        double *o[2];
        unsigned no = 0, first = cfg->ext_current[0] ? 1u : 0u;
        size_t cl[2] = {0, 0};
        for (unsigned k = first; k < 2; k++)
            if (!cfg->ext_current[k])
                o[no++] = cur[k];
        st = mrs_sim_random_currents(o, no, N, cfg->fs, cfg->current_mean, cfg->current_std,
                                     cfg->current_bandwidth, p->i_max, cfg->seed, first, cl, err);
        if (st != MRS_OK)
            return st;
        for (unsigned j = 0; j < no; j++)
            rep->current_clamped[first + j] = cl[j];
    }
    for (int k = 0; k < 4; k++) {
        if (cfg->ext_current[k]) {
            size_t cl = 0;
            for (size_t n = 0; n < N; n++) {
                double v = cfg->ext_current[k][n];
                int c = 0;
                cur[k][n] = mrs_current_clamp(v, p->i_max, &c);
                cl += (size_t)c;
            }
            rep->current_clamped[k] = cl;
        } else if (k >= 2) {
            for (size_t n = 0; n < N; n++)
                cur[k][n] = cfg->i_rear[k - 2];
        }
        stats(cur[k], N, &rep->current_mean[k], &rep->current_std[k]);
    }
    for (int b = 0; b < 2; b++) {
        double s = 0.0;
        for (size_t n = hold0; n < hold1; n++)
            s += fx[b][n];
        rep->f_exc_mean_hold[b] = hold1 > hold0 ? s / (double)(hold1 - hold0) : 0.0;
        if (cfg->ext_z_r[0]) /* a given road is recorded as given */
            memcpy(ch[b ? CH_ZR_FL : CH_ZR_FR], cfg->ext_z_r[b], N * sizeof(double));
    }
    return MRS_OK;
}

/* A given road at sample n: z_r r, l and their central-difference velocities
 * (one-sided at the ends). */
static void road_at(const mrs_sim_config *cfg, size_t N, size_t n, double road[4])
{
    for (int b = 0; b < 2; b++) {
        const double *z = cfg->ext_z_r[b];
        const size_t lo = n > 0 ? n - 1 : n, hi = n + 1 < N ? n + 1 : n;
        road[b] = z[n];
        road[2 + b] = hi > lo ? (z[hi] - z[lo]) * cfg->fs / (double)(hi - lo) : 0.0;
    }
}

/* The lead-in of a given road (sim.h): from the settled state at rest to the
 * road's first sample, cfg->lead_in seconds at fs, the currents held at
 * their first values. */
static mrs_status lead_in(mrs_sim *sim, const mrs_sim_config *cfg, size_t N, const double i0[4],
                          mrs_error *err)
{
    sim_lead_in L[2];
    for (int b = 0; b < 2; b++)
        sim_lead_in_fit(cfg->ext_z_r[b], cfg->ext_f_exc[0] ? cfg->ext_f_exc[b] : NULL, N,
                        cfg->fs, cfg->lead_in, &L[b]);
    const size_t n_lead = (size_t)llround(cfg->lead_in * cfg->fs);
    mrs_status st = MRS_OK;
    for (size_t k = 1; k <= n_lead && !st; k++) {
        double road[4];
        if (k == n_lead) {
            road_at(cfg, N, 0, road);
        } else {
            const double t = -(double)(n_lead - k) / cfg->fs;
            for (int b = 0; b < 2; b++)
                sim_lead_in_at(&L[b], t, &road[b], &road[2 + b]);
        }
        st = mrs_sim_step_road(sim, i0, road, err);
    }
    return st ? mrs_error_prefix(err, "lead-in of the given road: ") : MRS_OK;
}

/* Settling (SPEC §3.7): X = 0, exciters at rest, mean currents; then the
 * settled state at the first sample's inputs. */
static mrs_status settle(mrs_sim *sim, const mrs_params *p, const mrs_sim_config *cfg,
                         double *const *ch, mrs_sim_report *rep, mrs_error *err)
{
    const double f_rest[2] = {0.0, 0.0};
    double i_settle[4];
    for (int k = 0; k < 4; k++) {
        if (cfg->ext_current[k] && !((cfg->ext_settle_nominal >> k) & 1u))
            i_settle[k] = rep->current_mean[k];
        else if (k < 2)
            i_settle[k] = mrs_current_clamp(cfg->current_mean, p->i_max, NULL);
        else
            i_settle[k] = cfg->i_rear[k - 2];
    }
    /* the exciters rest where the recorded road starts: at z_r(0) for a given
     * road without lead-in (as the eccentric of eq. 1 rests at its first
     * phase), at 0 before a lead-in (which rises from rest) */
    mrs_status st;
    const size_t N = mrs_sim_config_samples(cfg);
    double road0[4] = {0.0, 0.0, 0.0, 0.0};
    if (cfg->ext_z_r[0]) {
        if (!(cfg->lead_in > 0.0))
            road_at(cfg, N, 0, road0);
        road0[2] = road0[3] = 0.0;
        st = mrs_sim_reset_road(sim, NULL, i_settle, road0, err);
    } else {
        st = mrs_sim_reset(sim, NULL, i_settle, f_rest, err);
    }
    if (st == MRS_OK)
        st = mrs_sim_settle(sim, cfg->settle_time, err);
    if (st != MRS_OK)
        return st;
    memcpy(rep->X_settled, mrs_sim_state(sim), sizeof rep->X_settled);
    mrs_vehicle_outputs o;
    mrs_sim_outputs(sim, &o);
    for (int k = 0; k < 4; k++) {
        rep->z_sa_static[k] = o.z_sa[k];
        rep->F_sa_static[k] = o.F_sa[k];
    }
    double r = 0.0;
    for (int k = MRS_X_VEL; k < 2 * MRS_X_VEL; k++)
        r = fmax(r, fabs(rep->X_settled[k]));
    rep->settle_residual = r;
    const double i0[4] = {ch[CH_I_FR][0], ch[CH_I_FL][0], ch[CH_I_RR][0], ch[CH_I_RL][0]};
    const double f0[2] = {ch[CH_F_R][0], ch[CH_F_L][0]};
    if (!cfg->ext_z_r[0])
        return mrs_sim_reset(sim, rep->X_settled, i0, f0, err);
    /* a given road: from rest (the lead-in), or from its first value */
    double road[4] = {0.0, 0.0, 0.0, 0.0};
    if (!(cfg->lead_in > 0.0))
        road_at(cfg, N, 0, road);
    st = mrs_sim_reset_road(sim, rep->X_settled, i0, road, err);
    if (st == MRS_OK && cfg->lead_in > 0.0)
        st = lead_in(sim, cfg, N, i0, err);
    return st;
}

/* The recorded experiment: sample n, then step to n + 1. */
static mrs_status record(mrs_sim *sim, const mrs_sim_config *cfg, const mrs_progress *progress,
                         size_t N, double *const *ch, mrs_sim_report *rep, mrs_error *err)
{
    const double *cur[4] = {ch[CH_I_FR], ch[CH_I_FL], ch[CH_I_RR], ch[CH_I_RL]};
    const double *fx[2] = {ch[CH_F_R], ch[CH_F_L]};
    const size_t chunk = N / 100 > 0 ? N / 100 : 1;
    size_t next_report = 0; /* a count, not n % chunk: a division per sample cost ~10 ns */
    for (size_t n = 0; n < N; n++) {
        if (n == next_report) {
            next_report += chunk;
            if (mrs_progress_report(progress, (double)n / (double)N, "simulate"))
                return mrs_error_set(err, MRS_EINTERRUPTED,
                                     "simulation interrupted at t = %.3f s", (double)n / cfg->fs);
        }
        mrs_vehicle_outputs o;
        double U[MRS_NU];
        const int more = n + 1 < N;
        const double i1[4] = {cur[0][more ? n + 1 : n], cur[1][more ? n + 1 : n],
                              cur[2][more ? n + 1 : n], cur[3][more ? n + 1 : n]};
        const double f1[2] = {fx[0][more ? n + 1 : n], fx[1][more ? n + 1 : n]};
        /* outputs at sample n, then the step to n + 1 (one fused evaluation) */
        mrs_status st;
        if (cfg->ext_z_r[0]) {
            double road1[4];
            road_at(cfg, N, more ? n + 1 : n, road1);
            st = mrs_sim_output_step_road(sim, &o, U, more ? i1 : NULL, road1, err);
        } else {
            st = mrs_sim_output_step(sim, &o, U, more ? i1 : NULL, f1, err);
        }
        if (st != MRS_OK)
            return st;
        ch[CH_T][n] = (double)n / cfg->fs; /* i_*, f_exc_* (a given z_r) hold the inputs */
        if (!cfg->ext_z_r[0]) {
            ch[CH_ZR_FR][n] = U[MRS_U_ZR_R];
            ch[CH_ZR_FL][n] = U[MRS_U_ZR_L];
        }
        ch[CH_FSA_FR][n] = o.F_sa[MRS_FR];
        ch[CH_FSA_FL][n] = o.F_sa[MRS_FL];
        ch[CH_ZSA_FR][n] = o.z_sa[MRS_FR] - rep->z_sa_static[MRS_FR]; /* LVDT zeroed when settled */
        ch[CH_ZSA_FL][n] = o.z_sa[MRS_FL] - rep->z_sa_static[MRS_FL];
        ch[CH_A_SF][n] = o.a_sf_hat;
        if (cfg->record_truth) {
            for (int k = 0; k < 4; k++)
                ch[CH_FMR_FR + k][n] = o.F_mr[k];
            ch[CH_FSA_RR][n] = o.F_sa[MRS_RR];
            ch[CH_FSA_RL][n] = o.F_sa[MRS_RL];
        }
        if (cfg->record_tires)
            for (int k = 0; k < 4; k++)
                ch[CH_FT_FR + k][n] = o.F_t[k];
        for (int k = 0; k < 4; k++)
            rep->lifted[k] += (o.lifted >> k) & 1u;
    }
    mrs_sim_counters(sim, &rep->steps, &rep->rhs_evals);
    return MRS_OK;
}

/* Sensors (SPEC §4): noise, quantisation and range of each sensor channel. */
static mrs_status sense(const mrs_sim_config *cfg, size_t N, double *const *ch,
                        mrs_sim_report *rep, mrs_error *err)
{
    static const int sens_ch[MRS_SENS_COUNT] = {CH_I_FR,   CH_I_FL,   CH_I_RR,
                                                CH_I_RL,   CH_FSA_FR, CH_FSA_FL,
                                                CH_ZSA_FR, CH_ZSA_FL, CH_A_SF};
    for (size_t k = 0; k < MRS_SENS_COUNT; k++) {
        mrs_status st = apply_sensor(ch[sens_ch[k]], N, cfg, k, &rep->clipped[k], err);
        if (st != MRS_OK)
            return st;
    }
    return MRS_OK;
}

mrs_status mrs_sim_run(const mrs_params *p, const mrs_sim_config *cfg,
                       const mrs_progress *progress, mrs_recording **out,
                       mrs_sim_report *report, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_library_init();
    if (!out)
        return mrs_error_set(err, MRS_EINVAL, "mrs_sim_run: NULL output pointer");
    *out = NULL;
    if (!p || !cfg)
        return mrs_error_set(err, MRS_EINVAL, "mrs_sim_run: NULL parameters or config");
    mrs_status st = mrs_params_validate(p, err);
    if (st != MRS_OK)
        return st;
    st = mrs_sim_config_validate(cfg, p, err);
    if (st != MRS_OK)
        return st;

    mrs_sim_report rep;
    memset(&rep, 0, sizeof rep);
    const size_t N = mrs_sim_config_samples(cfg);
    rep.n_samples = N;
    mrs_sim *sim = NULL;
    mrs_recording *rec = NULL;
    double *ch[CH_COUNT] = {0};
    st = make_recording(cfg, N, &rec, ch, err);
    if (st == MRS_OK)
        st = make_inputs(p, cfg, N, ch, &rep, err);
    if (st == MRS_OK && !(sim = mrs_sim_create(p, cfg, err)))
        st = err->code;
    if (st == MRS_OK)
        st = settle(sim, p, cfg, ch, &rep, err);
    if (st == MRS_OK)
        st = record(sim, cfg, progress, N, ch, &rep, err);
    if (st == MRS_OK)
        st = sense(cfg, N, ch, &rep, err);
    if (st == MRS_OK)
        st = write_meta(rec, cfg, &rep, err);
    mrs_sim_destroy(sim);
    if (st != MRS_OK) {
        mrs_recording_destroy(rec);
        return st;
    }
    (void)mrs_progress_report(progress, 1.0, "simulate");
    *out = rec;
    if (report)
        *report = rep;
    return MRS_OK;
}
