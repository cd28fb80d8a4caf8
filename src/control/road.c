/* The exciter motion of the closed-loop scenarios (SPEC §10): the station
 * hold and a sweep as exciter frequencies (eq. 1), a multitone and a random
 * displacement as a given road (displacement and velocity per sample). */
#include <fftw3.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <string.h>

#include "control_road.h"
#include "mrsusp/alloc.h"

void mrs_control_scenario_default(mrs_control_scenario *s)
{
    memset(s, 0, sizeof *s);
    s->kind = MRS_SCENARIO_HOLD;
    mrs_sim_config_default(&s->sim);
    s->sim.protocol = MRS_PROTOCOL_HOLD;
    s->sim.t_hold_ramp = 2.0;
    s->duration = 40.0;
    s->sweep_f0 = 5.0;
    s->sweep_f1 = 20.0;
    const double tones[4] = {2.0, 5.0, 8.0, 12.0};
    memcpy(s->tones, tones, sizeof tones);
    s->n_tones = 4;
    s->road_rms = 0.001;
    s->road_band[0] = 0.5;
    s->road_band[1] = 20.0;
    s->seed = 1;
}

static const char *const SCENARIO_NAMES[4] = {"hold", "sweep", "multitone", "random"};

mrs_status mrs_scenario_parse(const char *name, mrs_scenario_kind *out, mrs_error *err)
{
    for (int k = 0; k < 4; k++)
        if (name && strcmp(name, SCENARIO_NAMES[k]) == 0) {
            *out = (mrs_scenario_kind)k;
            return MRS_OK;
        }
    return mrs_error_set(err, MRS_EINVAL,
                         "unknown scenario '%s' (hold, sweep, multitone, random)",
                         name ? name : "");
}

const char *mrs_scenario_name(mrs_scenario_kind k)
{
    return (unsigned)k < 4 ? SCENARIO_NAMES[k] : "?";
}

mrs_status ctl_scenario_validate(const mrs_control_scenario *s, mrs_error *err)
{
    if ((unsigned)s->kind > MRS_SCENARIO_RANDOM)
        return mrs_error_set(err, MRS_EINVAL, "scenario: unknown kind %d", (int)s->kind);
    if (!(s->duration >= 1.0 && s->duration <= 3600.0))
        return mrs_error_set(err, MRS_EINVAL, "scenario: duration %g s outside [1, 3600]",
                             s->duration);
    if (s->kind == MRS_SCENARIO_HOLD && !(s->sim.t_hold_ramp >= 0.0 &&
                                          s->sim.t_hold_ramp < s->duration))
        return mrs_error_set(err, MRS_EINVAL,
                             "scenario: hold ramp %g s must be shorter than the duration %g s",
                             s->sim.t_hold_ramp, s->duration);
    if (s->kind == MRS_SCENARIO_SWEEP &&
        !(s->sweep_f0 > 0.0 && s->sweep_f0 <= 100.0 && s->sweep_f1 > 0.0 && s->sweep_f1 <= 100.0))
        return mrs_error_set(err, MRS_EINVAL, "scenario: sweep %g → %g Hz outside (0, 100]",
                             s->sweep_f0, s->sweep_f1);
    if (s->kind == MRS_SCENARIO_MULTITONE) {
        if (s->n_tones < 1 || s->n_tones > MRS_SCENARIO_MAX_TONES)
            return mrs_error_set(err, MRS_EINVAL, "scenario: %zu tones outside [1, %d]",
                                 s->n_tones, MRS_SCENARIO_MAX_TONES);
        for (size_t k = 0; k < s->n_tones; k++)
            if (!(s->tones[k] > 0.0 && s->tones[k] < 0.5 * s->sim.fs))
                return mrs_error_set(err, MRS_EINVAL, "scenario: tone %zu = %g Hz outside (0, fs/2)",
                                     k, s->tones[k]);
    }
    if ((s->kind == MRS_SCENARIO_MULTITONE || s->kind == MRS_SCENARIO_RANDOM) &&
        !(s->road_rms > 0.0 && s->road_rms <= 0.01))
        return mrs_error_set(err, MRS_EINVAL, "scenario: road RMS %g m outside (0, 0.01]",
                             s->road_rms);
    if (s->kind == MRS_SCENARIO_RANDOM &&
        !(s->road_band[0] >= 0.0 && s->road_band[0] < s->road_band[1] &&
          s->road_band[1] < 0.5 * s->sim.fs))
        return mrs_error_set(err, MRS_EINVAL, "scenario: road band [%g, %g] Hz is not inside "
                             "[0, fs/2)", s->road_band[0], s->road_band[1]);
    return MRS_OK;
}

/* A raised-cosine fade-in over the first second: the given road starts from
 * rest, as the settled car does. z ← e·z, v ← e'·z + e·v. */
static void fade_in(double *z, double *v, size_t n, double fs)
{
    const size_t m = (size_t)fs < n ? (size_t)fs : n;
    for (size_t i = 0; i < m; i++) {
        const double t = (double)i / fs;
        const double e = 0.5 * (1.0 - cos(MRS_PI * t)), de = 0.5 * MRS_PI * sin(MRS_PI * t);
        v[i] = de * z[i] + e * v[i];
        z[i] *= e;
    }
}

static void multitone(const mrs_control_scenario *s, size_t n, double *z[2], double *v[2])
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, s->seed);
    const double a = s->road_rms * sqrt(2.0 / (double)s->n_tones), fs = s->sim.fs;
    for (int j = 0; j < 2; j++) {
        double ph[MRS_SCENARIO_MAX_TONES];
        for (size_t k = 0; k < s->n_tones; k++)
            ph[k] = 2.0 * MRS_PI * gsl_rng_uniform(r);
        for (size_t i = 0; i < n; i++) {
            const double t = (double)i / fs;
            double zz = 0.0, vv = 0.0;
            for (size_t k = 0; k < s->n_tones; k++) {
                const double w = 2.0 * MRS_PI * s->tones[k];
                zz += a * sin(w * t + ph[k]);
                vv += a * w * cos(w * t + ph[k]);
            }
            z[j][i] = zz;
            v[j][i] = vv;
        }
        fade_in(z[j], v[j], n, fs);
    }
    gsl_rng_free(r);
}

/* Gaussian noise limited to the band by the FFT (brick wall), its exact
 * derivative from the same spectrum, scaled to the RMS. */
static mrs_status random_road(const mrs_control_scenario *s, size_t n, double *z[2],
                              double *v[2], mrs_error *err)
{
    const size_t nc = n / 2 + 1;
    double *x = fftw_malloc(n * sizeof *x);
    fftw_complex *X = fftw_malloc(nc * sizeof *X), *V = fftw_malloc(nc * sizeof *V);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fftw_plan fwd = NULL, inv = NULL;
    mrs_status st = MRS_OK;
    mrs_library_init(); /* thread-safe planner */
    if (x && X && V && r) {
        fwd = fftw_plan_dft_r2c_1d((int)n, x, X, FFTW_ESTIMATE);
        inv = fftw_plan_dft_c2r_1d((int)n, X, x, FFTW_ESTIMATE);
    }
    if (!fwd || !inv) {
        st = mrs_error_set(err, MRS_ENOMEM, "scenario: out of memory for the random road (%zu)",
                           n);
        goto done;
    }
    gsl_rng_set(r, s->seed);
    const double fs = s->sim.fs, df = fs / (double)n;
    for (int j = 0; j < 2; j++) {
        for (size_t i = 0; i < n; i++)
            x[i] = gsl_ran_gaussian_ziggurat(r, 1.0);
        fftw_execute(fwd);
        for (size_t k = 0; k < nc; k++) {
            const double f = (double)k * df;
            if (f < s->road_band[0] || f > s->road_band[1] || k == 0)
                X[k][0] = X[k][1] = 0.0;
            const double w = 2.0 * MRS_PI * f; /* V = jω X */
            V[k][0] = -w * X[k][1];
            V[k][1] = w * X[k][0];
        }
        fftw_execute_dft_c2r(inv, X, z[j]);
        memcpy(X, V, nc * sizeof *X);
        fftw_execute_dft_c2r(inv, X, v[j]);
        double ss = 0.0;
        for (size_t i = 0; i < n; i++)
            ss += z[j][i] * z[j][i];
        const double g = ss > 0.0 ? s->road_rms / sqrt(ss / (double)n) : 0.0;
        for (size_t i = 0; i < n; i++) {
            z[j][i] *= g;
            v[j][i] *= g;
        }
        fade_in(z[j], v[j], n, fs);
    }
done:
    if (fwd)
        fftw_destroy_plan(fwd);
    if (inv)
        fftw_destroy_plan(inv);
    fftw_free(x);
    fftw_free(X);
    fftw_free(V);
    gsl_rng_free(r);
    return st;
}

mrs_status ctl_scenario_road(const mrs_control_scenario *s, ctl_road *road, mrs_error *err)
{
    memset(road, 0, sizeof *road);
    const double fs = s->sim.fs;
    mrs_status st = MRS_OK;
    if (s->kind == MRS_SCENARIO_HOLD) {
        mrs_sim_config c = s->sim;
        c.protocol = MRS_PROTOCOL_HOLD;
        c.t_hold = s->duration - c.t_hold_ramp;
        road->n = mrs_sim_config_samples(&c);
    } else {
        road->n = (size_t)llround(s->duration * fs) + 1;
    }
    const size_t n = road->n;
    road->given = s->kind == MRS_SCENARIO_MULTITONE || s->kind == MRS_SCENARIO_RANDOM;
    for (int j = 0; j < 2; j++) {
        road->a[j] = mrs_malloc(n * sizeof(double));
        road->b[j] = mrs_malloc(n * sizeof(double));
        if (!road->a[j] || !road->b[j]) {
            ctl_road_free(road);
            return mrs_error_set(err, MRS_ENOMEM, "scenario: out of memory (%zu samples)", n);
        }
    }
    switch (s->kind) {
    case MRS_SCENARIO_HOLD: {
        mrs_sim_config c = s->sim;
        c.protocol = MRS_PROTOCOL_HOLD;
        c.t_hold = s->duration - c.t_hold_ramp;
        st = mrs_sim_protocol_frequencies(&c, road->a[0], road->a[1], NULL, NULL, err);
        break;
    }
    case MRS_SCENARIO_SWEEP:
        for (size_t i = 0; i < n; i++)
            road->a[0][i] = road->a[1][i] =
                s->sweep_f0 + (s->sweep_f1 - s->sweep_f0) * (double)i / (double)(n - 1);
        break;
    case MRS_SCENARIO_MULTITONE: multitone(s, n, road->a, road->b); break;
    case MRS_SCENARIO_RANDOM: st = random_road(s, n, road->a, road->b, err); break;
    }
    if (st)
        ctl_road_free(road);
    return st;
}

void ctl_road_free(ctl_road *road)
{
    for (int j = 0; j < 2; j++) {
        mrs_free(road->a[j]);
        mrs_free(road->b[j]);
        road->a[j] = road->b[j] = NULL;
    }
}
