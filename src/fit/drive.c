/* The model's inputs from a recording (replay.h, issue 14): the measured
 * currents and the measured road, or the road's phase and amplitude
 * estimated from the deflections when the displacements were not recorded. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/fit.h"
#include "mrsusp/replay.h"

static const char *const SOURCE_NAMES[4] = {"auto", "road", "estimate", "protocol"};

mrs_status mrs_drive_source_parse(const char *name, mrs_drive_source *out, mrs_error *err)
{
    for (int k = 0; k < 4 && name; k++)
        if (!strcmp(name, SOURCE_NAMES[k])) {
            *out = (mrs_drive_source)k;
            return MRS_OK;
        }
    return mrs_error_set(err, MRS_EINVAL,
                         "drive: unknown road source '%s' (auto, road, estimate, protocol)",
                         name ? name : "(null)");
}

const char *mrs_drive_source_name(mrs_drive_source s)
{
    return (unsigned)s < 4 ? SOURCE_NAMES[s] : "?";
}

void mrs_drive_options_default(mrs_drive_options *o)
{
    memset(o, 0, sizeof *o);
    o->source = MRS_DRIVE_AUTO;
    o->lead_in = -1.0;
    o->decimate = 1;
    o->phase_fixed = 0;
    o->phase_offset = 0.0;
}

void mrs_drive_free(mrs_drive *d)
{
    if (!d)
        return;
    for (int k = 0; k < 4; k++)
        mrs_free(d->current[k]);
    for (int b = 0; b < 2; b++) {
        mrs_free(d->f_exc[b]);
        mrs_free(d->z_r[b]);
    }
    memset(d, 0, sizeof *d);
}

void mrs_drive_config(const mrs_drive *d, mrs_sim_config *cfg)
{
    cfg->fs = d->fs;
    cfg->ext_n = d->n;
    for (int k = 0; k < 4; k++)
        cfg->ext_current[k] = d->current[k];
    cfg->i_rear[0] = cfg->i_rear[1] = 0.0;
    for (int b = 0; b < 2; b++) {
        cfg->ext_f_exc[b] = d->f_exc[b];
        cfg->ext_z_r[b] = d->z_r[b];
    }
    cfg->lead_in = d->z_r[0] ? d->lead_in : 0.0;
    cfg->phase_offset = isfinite(d->phase_offset) ? d->phase_offset : 0.0;
}

int mrs_drive_own_start(const mrs_recording *rec)
{
    return rec && mrs_recording_meta(rec, "mrsusp_version") &&
           mrs_recording_meta(rec, "settle_time") && !mrs_recording_meta(rec, "slice_from_s") &&
           !mrs_recording_meta(rec, "replay_of") && mrs_recording_t0(rec) == 0.0;
}

static const char *src_name(const mrs_recording *rec)
{
    const char *s = mrs_recording_source(rec);
    return s ? s : "recording";
}

/* Every q-th sample of channel @p name into a new array (*out NULL when the
 * channel is absent). */
static mrs_status take(const mrs_recording *rec, const char *name, unsigned q, size_t ns,
                       double **out, mrs_error *err)
{
    *out = NULL;
    const double *x = mrs_recording_get(rec, name);
    if (!x)
        return MRS_OK;
    double *y = mrs_malloc(ns * sizeof *y);
    if (!y)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory for %zu samples", ns);
    for (size_t i = 0; i < ns; i++)
        y[i] = x[i * q];
    *out = y;
    return MRS_OK;
}

/* ---- ESTIMATE ----------------------------------------------------------------------- */

typedef struct estimator {
    const mrs_params *p;
    mrs_sim_config cfg;       /* the probes' configuration (road arrays: zr) */
    size_t ns;
    double *theta[2];         /* Θ_b(n) = 2π∫f_b, Θ_b(0) = 0 */
    unsigned char *use;       /* both exciters above 1 Hz */
    size_t n_use;
    double *zr[2];            /* the probe's road */
    double A;
} estimator;

/* Phasors of the deflections z_sa_fr, z_sa_fl at their own exciter's phase. */
static void phasors(const estimator *E, const double *z[2], double complex m[2])
{
    for (int j = 0; j < 2; j++) {
        double complex s = 0.0;
        for (size_t n = 0; n < E->ns; n++)
            if (E->use[n])
                s += z[j][n] * cexp(-I * E->theta[j][n]);
        m[j] = s / (double)E->n_use;
    }
}

/* Simulate with the road z_c = A Re(r_c e^{iΘ_c}) and return its phasors. */
static mrs_status probe(estimator *E, const double complex r[2], double complex m[2],
                        mrs_error *err)
{
    for (int c = 0; c < 2; c++)
        for (size_t n = 0; n < E->ns; n++)
            E->zr[c][n] = E->A * creal(r[c] * cexp(I * E->theta[c][n]));
    mrs_recording *sim = NULL;
    mrs_status st = mrs_sim_run(E->p, &E->cfg, NULL, &sim, NULL, err);
    if (!st) {
        const double *z[2] = {mrs_recording_get(sim, "z_sa_fr"), mrs_recording_get(sim, "z_sa_fl")};
        phasors(E, z, m);
    }
    mrs_recording_destroy(sim);
    return st ? mrs_error_prefix(err, "probe simulation: ") : MRS_OK;
}

/* x = J⁻¹ F for a 4 × 4 real J (Gaussian elimination, partial pivoting);
 * 0 when singular. */
static int solve4(double J[4][4], const double F[4], double x[4])
{
    double A[4][5];
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++)
            A[i][j] = J[i][j];
        A[i][4] = F[i];
    }
    for (int c = 0; c < 4; c++) {
        int best = c;
        for (int i = c + 1; i < 4; i++)
            if (fabs(A[i][c]) > fabs(A[best][c]))
                best = i;
        if (!(fabs(A[best][c]) > 0.0))
            return 0;
        for (int j = 0; j < 5; j++) {
            const double t = A[c][j];
            A[c][j] = A[best][j];
            A[best][j] = t;
        }
        for (int i = c + 1; i < 4; i++) {
            const double f = A[i][c] / A[c][c];
            for (int j = c; j < 5; j++)
                A[i][j] -= f * A[c][j];
        }
    }
    for (int i = 3; i >= 0; i--) {
        double v = A[i][4];
        for (int j = i + 1; j < 4; j++)
            v -= A[i][j] * x[j];
        x[i] = v / A[i][i];
    }
    return 1;
}

/* x = M⁻¹ b for a 2 × 2 complex M. */
static int solve2(double complex M[2][2], const double complex b[2], double complex x[2])
{
    const double complex det = M[0][0] * M[1][1] - M[0][1] * M[1][0];
    const double scale = cabs(M[0][0]) * cabs(M[1][1]) + cabs(M[0][1]) * cabs(M[1][0]);
    if (!(cabs(det) > 1e-9 * scale))
        return 0;
    x[0] = (M[1][1] * b[0] - M[0][1] * b[1]) / det;
    x[1] = (M[0][0] * b[1] - M[1][0] * b[0]) / det;
    return 1;
}

static mrs_status estimate(const mrs_recording *rec, const mrs_params *p,
                           const mrs_sim_config *base, const mrs_drive_options *o, mrs_drive *d,
                           mrs_error *err)
{
    const char *src = src_name(rec);
    double *zsa[2] = {NULL, NULL};
    static const char *const ZSA[2] = {"z_sa_fr", "z_sa_fl"};
    mrs_status st = MRS_OK;
    for (int j = 0; j < 2 && !st; j++) {
        st = take(rec, ZSA[j], o->decimate, d->n, &zsa[j], err);
        if (!st && !zsa[j])
            st = mrs_error_set(err, MRS_ENOTFOUND,
                               "%s: no z_r_fr, z_r_fl, so the exciters' phase and amplitude are "
                               "estimated from the deflections, but there is no channel '%s'",
                               src, ZSA[j]);
    }
    estimator E;
    memset(&E, 0, sizeof E);
    E.p = p;
    E.ns = d->n;
    E.A = p->A_rf;
    for (int b = 0; b < 2 && !st; b++) {
        E.theta[b] = mrs_malloc(d->n * sizeof *E.theta[b]);
        E.zr[b] = mrs_malloc(d->n * sizeof *E.zr[b]);
        d->z_r[b] = mrs_malloc(d->n * sizeof *d->z_r[b]);
        if (!E.theta[b] || !E.zr[b] || !d->z_r[b])
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory for %zu samples", d->n);
    }
    E.use = st ? NULL : mrs_malloc(d->n);
    if (!st && !E.use)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory for %zu samples", d->n);
    if (!st) {
        for (int b = 0; b < 2; b++) { /* trapezoidal phase of the linearly interpolated f */
            E.theta[b][0] = 0.0;
            for (size_t n = 1; n < d->n; n++)
                E.theta[b][n] = E.theta[b][n - 1] +
                                MRS_PI * (d->f_exc[b][n - 1] + d->f_exc[b][n]) / d->fs;
        }
        for (size_t n = 0; n < d->n; n++) {
            E.use[n] = d->f_exc[0][n] > 1.0 && d->f_exc[1][n] > 1.0;
            E.n_use += E.use[n];
        }
        if ((double)E.n_use < d->fs)
            st = mrs_error_set(err, MRS_ESHORT,
                               "%s: no z_r_fr, z_r_fl to drive the model, and only %.3g s with "
                               "both exciters above 1 Hz to estimate their phase from z_sa_fr, "
                               "z_sa_fl (at least 1 s needed)",
                               src, (double)E.n_use / d->fs);
    }
    if (!st) {
        if (base)
            E.cfg = *base;
        else
            mrs_sim_config_default(&E.cfg);
        E.cfg.record_truth = 0;
        E.cfg.record_tires = 0;
        E.cfg.noise_current = E.cfg.noise_force = E.cfg.noise_lvdt = E.cfg.noise_accel = 0.0;
        E.cfg.quant_bits = 0;
        d->lead_in = o->lead_in;
        mrs_drive_config(d, &E.cfg);
        E.cfg.ext_z_r[0] = E.zr[0];
        E.cfg.ext_z_r[1] = E.zr[1];
    }
    /* the Jacobian: one exciter at a time at A_rf, phase 0 */
    double complex meas[2], M[2][2], r[2], m[2];
    if (!st) {
        const double *z[2] = {zsa[0], zsa[1]};
        phasors(&E, z, meas);
    }
    for (int c = 0; c < 2 && !st; c++) {
        const double complex unit[2] = {c == 0 ? 1.0 : 0.0, c == 1 ? 1.0 : 0.0};
        st = probe(&E, unit, m, err);
        M[0][c] = m[0];
        M[1][c] = m[1];
    }
    if (!st && !solve2(M, meas, r))
        st = mrs_error_set(err, MRS_ESINGULAR,
                           "%s: the deflections z_sa_fr, z_sa_fl do not respond to the two "
                           "exciters separately (singular probe gains): their phase cannot be "
                           "estimated",
                           src);
    if (!st && !(cabs(meas[0]) > 0.0 && cabs(meas[1]) > 0.0))
        st = mrs_error_set(err, MRS_ESINGULAR,
                           "%s: z_sa_fr, z_sa_fl have no component at the exciter phases: the "
                           "exciters' phase cannot be estimated",
                           src);
    /* Gauss-Newton on the four real unknowns (Re, Im of both road phasors):
     * the damper is nonlinear and the two sides interact through the body, so
     * the probes' linear answer is only the start; forward-difference
     * Jacobians, steps halved until the residual falls */
    double res_norm = INFINITY;
    const double meas_norm = hypot(cabs(meas[0]), cabs(meas[1]));
    double complex mr[2];
    if (!st)
        st = probe(&E, r, mr, err);
    if (!st)
        res_norm = hypot(cabs(mr[0] - meas[0]), cabs(mr[1] - meas[1]));
    for (int it = 0; it < 10 && !st && res_norm > 1e-6 * meas_norm; it++) {
        double J[4][4], F[4] = {creal(mr[0] - meas[0]), cimag(mr[0] - meas[0]),
                                creal(mr[1] - meas[1]), cimag(mr[1] - meas[1])};
        const double h = 1e-3 * fmax(hypot(cabs(r[0]), cabs(r[1])), 0.1);
        for (int q = 0; q < 4 && !st; q++) {
            double complex rq[2] = {r[0], r[1]};
            rq[q / 2] += q % 2 ? I * h : h;
            st = probe(&E, rq, m, err);
            const double Fq[4] = {creal(m[0] - meas[0]), cimag(m[0] - meas[0]),
                                  creal(m[1] - meas[1]), cimag(m[1] - meas[1])};
            for (int k = 0; k < 4; k++)
                J[k][q] = (Fq[k] - F[k]) / h;
        }
        double dx[4];
        if (st || !solve4(J, F, dx))
            break;
        int improved = 0;
        for (double lam = 1.0; lam > 1.0 / 64.0 && !st && !improved; lam *= 0.5) {
            double complex rt[2] = {r[0] - lam * (dx[0] + I * dx[1]),
                                    r[1] - lam * (dx[2] + I * dx[3])};
            st = probe(&E, rt, m, err);
            const double nn = hypot(cabs(m[0] - meas[0]), cabs(m[1] - meas[1]));
            if (!st && nn < res_norm) {
                r[0] = rt[0];
                r[1] = rt[1];
                mr[0] = m[0];
                mr[1] = m[1];
                res_norm = nn;
                improved = 1;
            }
        }
        if (!improved)
            break;
    }
    if (!st) {
        for (int c = 0; c < 2; c++) {
            for (size_t n = 0; n < d->n; n++)
                d->z_r[c][n] = E.A * creal(r[c] * cexp(I * E.theta[c][n]));
            d->amplitude_m[c] = E.A * cabs(r[c]);
            d->phase_rad[c] = carg(r[c]);
        }
        snprintf(d->note, sizeof d->note,
                 "no z_r_fr, z_r_fl in %s: each exciter's phase and amplitude estimated from "
                 "z_sa_fr, z_sa_fl with the model at the start parameters (r: %.4g mm at "
                 "%.1f deg, l: %.4g mm at %.1f deg at t = 0; lead-in %g s)",
                 src, 1e3 * d->amplitude_m[0], d->phase_rad[0] * 180.0 / MRS_PI,
                 1e3 * d->amplitude_m[1], d->phase_rad[1] * 180.0 / MRS_PI, d->lead_in);
    }
    for (int b = 0; b < 2; b++) {
        mrs_free(E.theta[b]);
        mrs_free(E.zr[b]);
        mrs_free(zsa[b]);
    }
    mrs_free(E.use);
    return st;
}

/* ---- PROTOCOL (v0.1's drive) ---------------------------------------------------------- */

static mrs_status protocol_phase(const mrs_recording *rec, const mrs_drive_options *o,
                                 mrs_drive *d, mrs_error *err)
{
    d->phase_offset = o->phase_offset;
    d->phase_source = "setting";
    if (!o->phase_fixed) {
        const char *meta = mrs_recording_meta(rec, "phase_offset");
        if (mrs_recording_find(rec, "z_r_fr") >= 0 && mrs_recording_find(rec, "z_r_fl") >= 0) {
            mrs_status st = mrs_fit_estimate_phase_offset(rec, &d->phase_offset, err);
            if (st)
                return mrs_error_prefix(err, "exciter phase from z_r_fr, z_r_fl: ");
            d->phase_source = "z_r";
        } else if (meta) {
            char *end;
            const double v = strtod(meta, &end);
            if (end == meta || *end != '\0' || !isfinite(v))
                return mrs_error_set(err, MRS_EFORMAT,
                                     "%s: metadata 'phase_offset' = '%s' is not a number",
                                     src_name(rec), meta);
            d->phase_offset = v;
            d->phase_source = "metadata";
        }
    }
    snprintf(d->note, sizeof d->note,
             "exciters rebuilt from f_exc_r, f_exc_l by eq. 1 with the right exciter at "
             "-90 deg at the first sample and the phase shift %.4g rad (from %s)",
             d->phase_offset, d->phase_source);
    return MRS_OK;
}

mrs_status mrs_drive_from_recording(const mrs_recording *rec, const mrs_params *p,
                                    const mrs_sim_config *base, const mrs_drive_options *o_in,
                                    mrs_drive *d, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!d)
        return mrs_error_set(err, MRS_EINVAL, "drive: NULL output");
    memset(d, 0, sizeof *d);
    d->amplitude_m[0] = d->amplitude_m[1] = d->phase_rad[0] = d->phase_rad[1] = NAN;
    d->phase_offset = NAN;
    if (!rec || !p)
        return mrs_error_set(err, MRS_EINVAL, "drive: NULL recording or parameters");
    mrs_drive_options o;
    if (o_in)
        o = *o_in;
    else
        mrs_drive_options_default(&o);
    if ((unsigned)o.source > MRS_DRIVE_PROTOCOL)
        return mrs_error_set(err, MRS_EINVAL, "drive: unknown road source %d", (int)o.source);
    if (!(isfinite(o.lead_in) && o.lead_in <= 600.0))
        return mrs_error_set(err, MRS_EINVAL, "drive: lead_in = %g s: at most 600 (< 0: automatic)",
                             o.lead_in);
    if (o.lead_in < 0.0) /* automatic: reproduce a known start, else 5 s */
        o.lead_in = mrs_drive_own_start(rec) ? 0.0 : 5.0;
    if (o.decimate < 1 || o.decimate > 1000)
        return mrs_error_set(err, MRS_EINVAL, "drive: decimate = %u outside 1..1000", o.decimate);
    if (!isfinite(o.phase_offset))
        return mrs_error_set(err, MRS_EINVAL, "drive: phase_offset is not finite");
    const char *src = src_name(rec);
    const size_t N = mrs_recording_length(rec);
    if (N < 2)
        return mrs_error_set(err, MRS_ESHORT, "%s: %zu samples are too few to drive the model",
                             src, N);
    const unsigned q = o.decimate;
    d->n = (N - 1) / q + 1;
    d->fs = mrs_recording_fs(rec) / q;
    static const char *const CUR[4] = {"i_fr", "i_fl", "i_rr", "i_rl"};
    static const char *const FEX[2] = {"f_exc_r", "f_exc_l"};
    static const char *const ZR[2] = {"z_r_fr", "z_r_fl"};
    mrs_status st = MRS_OK;
    for (int k = 0; k < 4 && !st; k++) {
        st = take(rec, CUR[k], q, d->n, &d->current[k], err);
        if (!st && k < 2 && !d->current[k])
            st = mrs_error_set(err, MRS_ENOTFOUND,
                               "%s: no channel '%s': the model is driven by the measured front "
                               "currents i_fr, i_fl",
                               src, CUR[k]);
    }
    for (int b = 0; b < 2 && !st; b++)
        st = take(rec, FEX[b], q, d->n, &d->f_exc[b], err);
    if (!st && (!d->f_exc[0]) != (!d->f_exc[1]))
        st = mrs_error_set(err, MRS_ENOTFOUND, "%s: '%s' without '%s': give both exciter "
                           "frequencies or neither", src, FEX[d->f_exc[0] ? 0 : 1],
                           FEX[d->f_exc[0] ? 1 : 0]);
    const int have_z = mrs_recording_find(rec, ZR[0]) >= 0 && mrs_recording_find(rec, ZR[1]) >= 0;
    mrs_drive_source s = o.source;
    if (!st && s == MRS_DRIVE_AUTO) {
        s = have_z ? MRS_DRIVE_ROAD : MRS_DRIVE_ESTIMATE;
        if (!have_z && !d->f_exc[0])
            st = mrs_error_set(err, MRS_ENOTFOUND,
                               "%s: neither the exciter displacements z_r_fr, z_r_fl nor the "
                               "exciter frequencies f_exc_r, f_exc_l: the road that drove the "
                               "car is unknown (name the channels with --map)",
                               src);
    }
    d->source = s;
    if (!st && s == MRS_DRIVE_ROAD) {
        for (int b = 0; b < 2 && !st; b++) {
            st = take(rec, ZR[b], q, d->n, &d->z_r[b], err);
            if (!st && !d->z_r[b])
                st = mrs_error_set(err, MRS_ENOTFOUND,
                                   "%s: no channel '%s': the road source 'road' drives the model "
                                   "with the measured exciter displacements",
                                   src, ZR[b]);
        }
        d->lead_in = o.lead_in;
        if (d->lead_in > 0.0)
            snprintf(d->note, sizeof d->note,
                     "the measured exciter displacements z_r_fr, z_r_fl of %s (lead-in %g s)",
                     src, d->lead_in);
        else
            snprintf(d->note, sizeof d->note,
                     "the measured exciter displacements z_r_fr, z_r_fl of %s, from rest at its "
                     "first sample%s",
                     src, mrs_drive_own_start(rec) ? " (a simulation by mrsusp: its own start)" : "");
    } else if (!st && (s == MRS_DRIVE_ESTIMATE || s == MRS_DRIVE_PROTOCOL)) {
        if (!d->f_exc[0])
            st = mrs_error_set(err, MRS_ENOTFOUND,
                               "%s: no channels f_exc_r, f_exc_l: the road source '%s' rebuilds "
                               "the exciter motion from the exciter frequencies",
                               src, mrs_drive_source_name(s));
        else if (s == MRS_DRIVE_ESTIMATE)
            st = estimate(rec, p, base, &o, d, err);
        else
            st = protocol_phase(rec, &o, d, err);
    }
    if (st)
        mrs_drive_free(d);
    return st;
}
