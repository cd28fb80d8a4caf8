/* Experiment inputs (SPEC §4): exciter frequency profiles and the
 * band-limited random control currents. */
#include <math.h>
#include <string.h>

#include <fftw3.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "mrsusp/alloc.h"
#include "core/alloc_internal.h"
#include "sim_internal.h"
#include "sim_rng.h"

unsigned long mrs_sim_derive_seed(unsigned long seed, unsigned stream)
{
    /* splitmix64 of (seed, stream): independent, reproducible streams */
    uint64_t z = (uint64_t)seed * 0x9E3779B97F4A7C15ull +
                 (uint64_t)(stream + 1u) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (unsigned long)(z & 0xffffffffull); /* mt19937 uses 32 seed bits */
}

static int has_ext_f(const mrs_sim_config *c)
{
    return c->ext_f_exc[0] != NULL;
}

static int has_ext(const mrs_sim_config *c)
{
    int any = has_ext_f(c) || c->ext_z_r[0] != NULL;
    for (int k = 0; k < 4; k++)
        any |= c->ext_current[k] != NULL;
    return any;
}

/* Segment boundaries (s) of the protocol; returns the total duration. */
static double protocol_times(const mrs_sim_config *c, double *hold0, double *hold1)
{
    if (c->protocol == MRS_PROTOCOL_HOLD) {
        *hold0 = c->t_hold_ramp;
        *hold1 = *hold0 + c->t_hold;
        return *hold1;
    }
    *hold0 = c->t_ramp_up + c->t_high + c->t_ramp_down;
    *hold1 = *hold0 + c->t_hold;
    return *hold1 + c->t_stop + c->t_idle;
}

double mrs_sim_config_samples_real(const mrs_sim_config *c)
{
    if (has_ext(c))
        return (double)c->ext_n;
    double h0, h1;
    return protocol_times(c, &h0, &h1) * c->fs;
}

size_t mrs_sim_config_samples(const mrs_sim_config *c)
{
    const double n = mrs_sim_config_samples_real(c);
    if (!(n >= 0.0) || n > 4e9)
        return 0;
    return (size_t)llround(n);
}

double mrs_sim_config_hold_mean(const mrs_sim_config *c)
{
    /* a raised-cosine dip averages half its depth; each exciter dips every
     * second period */
    return c->f_hold - c->sync_dip * c->sync_duration / (4.0 * c->sync_period);
}

/* Raised-cosine synchronisation dip of exciter b at time u into the hold. */
static double sync_dip(const mrs_sim_config *c, double u, int b)
{
    if (c->sync_dip <= 0.0 || u < 0.0)
        return 0.0;
    double j = floor(u / c->sync_period);
    if (((long)j & 1) != b)
        return 0.0; /* dips alternate r, l, r, ... */
    double r = u - j * c->sync_period - 0.5 * (c->sync_period - c->sync_duration);
    if (r < 0.0 || r > c->sync_duration)
        return 0.0;
    return 0.5 * c->sync_dip * (1.0 - cos(6.283185307179586 * r / c->sync_duration));
}

static double ramp(double f0, double f1, double u, double T)
{
    return T > 0.0 ? f0 + (f1 - f0) * u / T : f1;
}

/* Frequency of exciter b at time t (SPEC §4). */
static double protocol_f(const mrs_sim_config *c, double t, int b)
{
    if (c->protocol == MRS_PROTOCOL_HOLD) {
        if (t < c->t_hold_ramp)
            return ramp(0.0, c->f_hold, t, c->t_hold_ramp);
        return c->f_hold - sync_dip(c, t - c->t_hold_ramp, b);
    }
    double s = 0.0;
    if (t < (s += c->t_ramp_up))
        return ramp(0.0, c->f_high, t, c->t_ramp_up);
    if (t < (s += c->t_high))
        return c->f_high;
    if (t < (s += c->t_ramp_down))
        return ramp(c->f_high, c->f_hold, t - (s - c->t_ramp_down), c->t_ramp_down);
    if (t < (s += c->t_hold))
        return c->f_hold - sync_dip(c, t - (s - c->t_hold), b);
    if (t < (s += c->t_stop))
        return ramp(c->f_hold, 0.0, t - (s - c->t_stop), c->t_stop);
    return 0.0;
}

mrs_status mrs_sim_protocol_frequencies(const mrs_sim_config *c, double *f_r, double *f_l,
                                        size_t *hold_begin, size_t *hold_end, mrs_error *err)
{
    size_t n = mrs_sim_config_samples(c);
    if (n == 0)
        return mrs_error_set(err, MRS_EINVAL, "duration: the protocol has no samples");
    if (has_ext_f(c) || c->ext_z_r[0]) { /* a given road without frequencies: 0 (unknown) */
        for (size_t k = 0; k < n; k++) {
            f_r[k] = has_ext_f(c) ? c->ext_f_exc[0][k] : 0.0;
            f_l[k] = has_ext_f(c) ? c->ext_f_exc[1][k] : 0.0;
        }
        if (hold_begin)
            *hold_begin = 0;
        if (hold_end)
            *hold_end = n;
        return MRS_OK;
    }
    double h0 = 0, h1 = 0;
    (void)protocol_times(c, &h0, &h1);
    for (size_t k = 0; k < n; k++) {
        double t = (double)k / c->fs;
        f_r[k] = protocol_f(c, t, 0);
        f_l[k] = protocol_f(c, t, 1);
    }
    size_t b0 = (size_t)ceil(h0 * c->fs - 1e-9), b1 = (size_t)ceil(h1 * c->fs - 1e-9);
    if (b0 > n)
        b0 = n;
    if (b1 > n)
        b1 = n;
    if (hold_begin)
        *hold_begin = b0;
    if (hold_end)
        *hold_end = b1;
    return MRS_OK;
}

static void clamp_stats(const double *u, size_t n, double m, double s, double lo, double hi,
                        double *mean, double *std)
{
    /* two partial sums each (even, odd samples): independent addition
     * chains instead of one serial chain over 10^6 samples */
    double a0 = 0.0, a1 = 0.0, b0 = 0.0, b1 = 0.0;
    size_t k = 0;
    for (; k + 1 < n; k += 2) {
        double x = m + s * u[k], y = m + s * u[k + 1];
        x = x < lo ? lo : (x > hi ? hi : x);
        y = y < lo ? lo : (y > hi ? hi : y);
        a0 += x;
        a1 += y;
        b0 += x * x;
        b1 += y * y;
    }
    if (k < n) {
        double x = m + s * u[k];
        x = x < lo ? lo : (x > hi ? hi : x);
        a0 += x;
        b0 += x * x;
    }
    double mu = (a0 + a1) / (double)n;
    double var = (b0 + b1) / (double)n - mu * mu;
    *mean = mu;
    *std = var > 0.0 ? sqrt(var) : 0.0;
}

/* One realisation into out[0..n): x and X are the FFT buffers of the plans. */
static void random_current_one(double *out, size_t n, double fs, double mean, double std,
                               double bandwidth, double i_max, gsl_rng *rng, double *x,
                               fftw_complex *X, fftw_plan fwd, fftw_plan inv, size_t *n_clamped)
{
    const size_t nc = n / 2 + 1;
    for (size_t k = 0; k < n; k++)
        x[k] = gsl_ran_gaussian_ziggurat(rng, 1.0);
    fftw_execute(fwd);
    /* brick-wall band limit (SPEC §4: 25 Hz band); DC removed, the mean is set below */
    X[0][0] = X[0][1] = 0.0;
    /* bins k with k fs / n > bandwidth (monotone in k: the first such bin,
     * then everything above it, without a division per bin) */
    const double k_est = bandwidth / fs * (double)n;
    size_t k_cut = k_est < (double)nc ? (size_t)k_est : nc;
    while (k_cut > 1 && (double)(k_cut - 1) * fs / (double)n > bandwidth)
        k_cut--;
    while (k_cut < nc && !((double)k_cut * fs / (double)n > bandwidth))
        k_cut++;
    for (size_t k = k_cut > 1 ? k_cut : 1; k < nc; k++)
        X[k][0] = X[k][1] = 0.0;
    fftw_execute(inv);
    const double s1 = mrs_sim_sum(x, n) / (double)n;
    for (size_t k = 0; k < n; k++)
        x[k] -= s1;
    double sd = sqrt(mrs_sim_sum_sq(x, n) / (double)n);
    if (!(sd > 0.0)) {
        for (size_t k = 0; k < n; k++)
            x[k] = 0.0;
        sd = 1.0;
    }
    for (size_t k = 0; k < n; k++)
        x[k] /= sd;
    /* Offset and scale before the clamp so that the clamped signal has the
     * requested mean and std (fixed point; the clamp only shrinks the std). */
    double m1 = mean, sc = std;
    for (int it = 0; it < 200; it++) {
        double mc, scl;
        clamp_stats(x, n, m1, sc, 0.0, i_max, &mc, &scl);
        if (fabs(mc - mean) < 1e-12 && fabs(scl - std) < 1e-12)
            break;
        m1 += mean - mc;
        if (scl > 0.0)
            sc *= std / scl;
        if (!isfinite(sc) || sc > 1e3 * (std + i_max))
            break; /* unreachable target (clamp): keep the best effort */
    }
    size_t cl = 0;
    for (size_t k = 0; k < n; k++) {
        double v = m1 + sc * x[k];
        if (v < 0.0) {
            v = 0.0;
            cl++;
        } else if (v > i_max) {
            v = i_max;
            cl++;
        }
        out[k] = v;
    }
    if (n_clamped)
        *n_clamped = cl;
}

mrs_status mrs_sim_random_currents(double *const out[], unsigned count, size_t n, double fs,
                                   double mean, double std, double bandwidth, double i_max,
                                   unsigned long seed, unsigned first_stream, size_t n_clamped[],
                                   mrs_error *err)
{
    for (unsigned j = 0; j < count; j++)
        if (n_clamped)
            n_clamped[j] = 0;
    if (n == 0 || count == 0)
        return MRS_OK;
    if (!(std >= 0.0) || !isfinite(std))
        return mrs_error_set(err, MRS_EINVAL, "current_std: %g A must be >= 0", std);
    if (!(i_max > 0.0))
        return mrs_error_set(err, MRS_EINVAL, "i_max: %g A must be > 0", i_max);
    if (std == 0.0 || n < 4) {
        double c = mean < 0.0 ? 0.0 : (mean > i_max ? i_max : mean);
        for (unsigned j = 0; j < count; j++) {
            for (size_t k = 0; k < n; k++)
                out[j][k] = c;
            if (n_clamped && c != mean)
                n_clamped[j] = n;
        }
        return MRS_OK;
    }
    if (!(bandwidth > 0.0) || !(fs > 0.0))
        return mrs_error_set(err, MRS_EINVAL, "current_bandwidth: %g Hz must be > 0", bandwidth);
    mrs_library_init();
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    size_t nc = n / 2 + 1;
    double *x = fftw_malloc(n * sizeof *x);
    fftw_complex *X = fftw_malloc(nc * sizeof *X);
    fftw_plan fwd = NULL, inv = NULL;
    mrs_advise_hugepages(x, n * sizeof *x);
    mrs_advise_hugepages(X, nc * sizeof *X);
    if (rng && x && X && n <= (size_t)0x7fffffff) {
        /* planned once for all channels (planning costs as much as executing) */
        fwd = fftw_plan_dft_r2c_1d((int)n, x, X, FFTW_ESTIMATE);
        inv = fftw_plan_dft_c2r_1d((int)n, X, x, FFTW_ESTIMATE);
    }
    mrs_status st = MRS_OK;
    if (!fwd || !inv) {
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory generating the random current");
    } else {
        for (unsigned j = 0; j < count; j++) {
            gsl_rng_set(rng, mrs_sim_derive_seed(seed, first_stream + j));
            random_current_one(out[j], n, fs, mean, std, bandwidth, i_max, rng, x, X, fwd, inv,
                               n_clamped ? &n_clamped[j] : NULL);
        }
    }
    if (fwd)
        fftw_destroy_plan(fwd);
    if (inv)
        fftw_destroy_plan(inv);
    fftw_free(x);
    fftw_free(X);
    if (rng)
        gsl_rng_free(rng);
    return st;
}

mrs_status mrs_sim_random_current(double *out, size_t n, double fs, double mean, double std,
                                  double bandwidth, double i_max, unsigned long seed,
                                  unsigned stream, size_t *n_clamped, mrs_error *err)
{
    double *const o[1] = {out};
    return mrs_sim_random_currents(o, 1, n, fs, mean, std, bandwidth, i_max, seed, stream,
                                   n_clamped, err);
}
