/* The modulation effect of the paper's sec. 3.3 / Fig. 8: a harmonic piston
 * motion (the carrier) and a band-limited random current (the baseband) give
 * force sidebands around the carrier and its odd harmonics. */
#include <math.h>
#include <string.h>

#include "damper_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "mrsusp/sim.h"
#include "mrsusp/welch.h"

void mrs_damper_mod_options_default(mrs_damper_mod_options *o)
{
    if (!o)
        return;
    o->piston_frequency_hz = 12.0;
    o->piston_amplitude_m = 0.001;
    o->current_mean_a = 0.36;
    o->current_std_a = 0.15;
    o->fs = 2000.0;
    o->duration_s = 64.0;
    o->welch_segment_s = 4.0;
    o->f_max_hz = 50.0;
    o->excess_db = 10.0;
    o->sideband_drop_db = 20.0;
    o->seed = 1;
}

void mrs_damper_mod_result_free(mrs_damper_mod_result *r)
{
    if (!r)
        return;
    for (size_t k = 0; k < r->ncases; k++) {
        mrs_free(r->cases[k].psd_current);
        mrs_free(r->cases[k].psd_force);
    }
    mrs_free(r->cases);
    mrs_free(r->freq);
    memset(r, 0, sizeof *r);
}

/* Sideband extent around f0 (definition in damper.h). */
static void sidebands(const double *f, size_t nf, const double *Sr, const double *Sc, double f0,
                      double B, double excess_db, double drop_db, double *lo, double *hi)
{
    double peak = 0.0;
    for (size_t k = 0; k < nf; k++)
        if (fabs(f[k] - f0) >= 1.0 && fabs(f[k] - f0) <= B)
            peak = fmax(peak, Sr[k] - Sc[k]);
    const double ex = pow(10.0, excess_db / 10.0), dr = peak * pow(10.0, -drop_db / 10.0);
    *lo = *hi = NAN;
    if (!(peak > 0.0))
        return;
    size_t kc = 0;
    for (size_t k = 0; k < nf; k++)
        if (fabs(f[k] - f0) < fabs(f[kc] - f0))
            kc = k;
    /* Upward from f0 + 1 Hz. */
    size_t k = kc;
    while (k < nf && f[k] < f0 + 1.0)
        k++;
    double edge = NAN;
    for (; k < nf; k++) {
        if (!(Sr[k] >= Sc[k] * ex && Sr[k] - Sc[k] >= dr))
            break;
        edge = f[k];
    }
    *hi = edge;
    /* Downward from f0 − 1 Hz. */
    edge = NAN;
    long j = (long)kc;
    while (j >= 0 && f[j] > f0 - 1.0)
        j--;
    for (; j >= 0; j--) {
        if (!(Sr[j] >= Sc[j] * ex && Sr[j] - Sc[j] >= dr))
            break;
        edge = f[j];
    }
    *lo = edge;
}

/* The options' ranges (damper.h); messages name the option at fault. */
static mrs_status mod_validate(const mrs_params *par, const mrs_damper_mod_options *o,
                               const double *bandwidths, size_t n_bw, mrs_error *err)
{
    if (!(o->fs > 0.0 && o->fs <= 1e6))
        return mrs_error_set(err, MRS_EINVAL,
                             "modulation options: sample rate %g Hz outside (0, 1e6]", o->fs);
    if (!(o->piston_frequency_hz > 0.0 && o->piston_frequency_hz < o->fs / 2.0))
        return mrs_error_set(err, MRS_EINVAL,
                             "modulation options: piston frequency %g Hz outside (0, fs/2)",
                             o->piston_frequency_hz);
    if (!(o->piston_amplitude_m > 0.0 && o->piston_amplitude_m <= 1.0))
        return mrs_error_set(err, MRS_EINVAL,
                             "modulation options: piston amplitude %g m outside (0, 1]",
                             o->piston_amplitude_m);
    if (!(o->current_mean_a >= 0.0 && o->current_mean_a <= par->i_max))
        return mrs_error_set(err, MRS_ERANGE,
                             "modulation options: mean current %g A outside the model's range "
                             "[0, %g] A",
                             o->current_mean_a, par->i_max);
    if (!(o->current_std_a >= 0.0 && o->current_std_a <= par->i_max))
        return mrs_error_set(err, MRS_EINVAL,
                             "modulation options: current std %g A outside [0, %g]",
                             o->current_std_a, par->i_max);
    if (!(o->welch_segment_s > 0.0) || !(o->duration_s >= 2.0 * o->welch_segment_s) ||
        o->duration_s * o->fs > 1e8)
        return mrs_error_set(err, MRS_EINVAL,
                             "modulation options: duration %g s must hold at least two Welch "
                             "segments of %g s (and at most 1e8 samples)",
                             o->duration_s, o->welch_segment_s);
    if (!(o->f_max_hz > 0.0 && o->f_max_hz <= o->fs / 2.0))
        return mrs_error_set(err, MRS_EINVAL, "modulation options: f_max %g Hz outside (0, fs/2]",
                             o->f_max_hz);
    for (size_t b = 0; b < n_bw; b++)
        if (!(bandwidths[b] > 0.0 && bandwidths[b] < o->fs / 2.0))
            return mrs_error_set(err, MRS_EINVAL, "current bandwidth %g Hz outside (0, fs/2)",
                                 bandwidths[b]);
    return MRS_OK;
}

/* The work space of one study: signals over the settling second and the
 * record, and the Welch estimator of current and force. */
typedef struct mod_work {
    const mrs_params *par;
    const mrs_damper_mod_options *o;
    size_t nset, nrec, n; /* settling, recorded, total samples */
    double *v, *u, *F;    /* piston velocity, current, force (n each) */
    double *psd;          /* one PSD over every Welch bin */
    mrs_welch *w;
} mod_work;

/* Current, force, PSDs and harmonics of case @p c (0: constant current)
 * into mc; the sidebands are the caller's (they need the constant case). */
static mrs_status mod_case(mod_work *wk, size_t c, double bandwidth, size_t nf,
                           mrs_damper_mod_case *mc, mrs_error *err)
{
    const mrs_damper_mod_options *o = wk->o;
    const size_t nset = wk->nset, nrec = wk->nrec, n = wk->n;
    double *u = wk->u, *F = wk->F;
    mc->bandwidth_hz = bandwidth;
    /* The recorded part is one realisation of the simulator's random
     * current (sim.h; exact mean and std after the clamp), stream c − 1;
     * the settling second before it is its periodic continuation (the
     * FFT-made noise is circular), so the record starts without a seam. */
    size_t clamped = 0;
    mrs_status st = mrs_sim_random_current(u + nset, nrec, o->fs, o->current_mean_a,
                                           c == 0 ? 0.0 : o->current_std_a,
                                           c == 0 ? 1.0 : bandwidth, wk->par->i_max, o->seed,
                                           (unsigned)(c == 0 ? 0 : c - 1), &clamped, err);
    if (st != MRS_OK)
        return mrs_error_prefix(err, "random current of bandwidth %g Hz: ", bandwidth);
    for (size_t k = 0; k < nset; k++)
        u[k] = u[nset + (k + nrec - nset % nrec) % nrec];
    double m1 = 0.0, m2 = 0.0;
    for (size_t k = nset; k < n; k++)
        m1 += u[k];
    m1 /= (double)nrec;
    for (size_t k = nset; k < n; k++)
        m2 += (u[k] - m1) * (u[k] - m1);
    mc->clamped = clamped;
    mc->current_mean = m1;
    mc->current_std = sqrt(m2 / (double)nrec);
    st = mrs_damper_simulate(wk->par, n, o->fs, wk->v, u, 0.0, F, NULL, NULL, err);
    if (st != MRS_OK)
        return st;
    double fr = 0.0;
    for (size_t k = nset; k < n; k++)
        fr += F[k] * F[k];
    mc->force_rms = sqrt(fr / (double)nrec);
    mc->psd_current = mrs_malloc(nf * sizeof(double));
    mc->psd_force = mrs_malloc(nf * sizeof(double));
    if (!mc->psd_current || !mc->psd_force)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (modulation spectra)");
    if ((st = mrs_welch_execute(wk->w, 0, u + nset, err)) != MRS_OK ||
        (st = mrs_welch_execute(wk->w, 1, F + nset, err)) != MRS_OK ||
        (st = mrs_welch_psd(wk->w, 0, wk->psd, err)) != MRS_OK)
        return st;
    memcpy(mc->psd_current, wk->psd, nf * sizeof(double));
    if ((st = mrs_welch_psd(wk->w, 1, wk->psd, err)) != MRS_OK)
        return st;
    memcpy(mc->psd_force, wk->psd, nf * sizeof(double));
    const double *fw = mrs_welch_freq(wk->w);
    for (int h = 0; h < 5; h++) {
        const double fh = o->piston_frequency_hz * (h + 1);
        double mx = NAN; /* from the full spectrum: harmonics may lie above f_max */
        for (size_t k = 0; k < mrs_welch_nfreq(wk->w); k++)
            if (fabs(fw[k] - fh) <= 0.5)
                mx = isnan(mx) ? wk->psd[k] : fmax(mx, wk->psd[k]);
        mc->harmonic_hz[h] = fh;
        mc->harmonic_psd[h] = mx;
    }
    mc->sideband_lo_hz = mc->sideband_hi_hz = NAN;
    return MRS_OK;
}

static void mod_work_free(mod_work *wk)
{
    mrs_welch_destroy(wk->w);
    mrs_free(wk->v);
    mrs_free(wk->u);
    mrs_free(wk->F);
    mrs_free(wk->psd);
}

/* Signals, the Welch estimator (Hann, 50 %, mean removed) and the result's
 * frequency axis up to f_max. */
static mrs_status mod_work_init(mod_work *wk, const mrs_params *par,
                                const mrs_damper_mod_options *o, size_t n_bw,
                                mrs_damper_mod_result *out, mrs_error *err)
{
    memset(wk, 0, sizeof *wk);
    wk->par = par;
    wk->o = o;
    wk->nset = (size_t)llround(o->fs); /* 1 s settling, dropped */
    wk->nrec = (size_t)llround(o->duration_s * o->fs);
    wk->n = wk->nset + wk->nrec;
    const size_t L = (size_t)llround(o->welch_segment_s * o->fs);
    mrs_welch_options wo;
    mrs_welch_options_default(&wo);
    wo.window = MRS_WINDOW_HANN;
    wo.nperseg = L;
    wo.noverlap = (long)(L / 2);
    wo.nfft = L;
    wo.detrend_mean = 1; /* the mean current would leak into the lowest bins */
    wk->v = mrs_malloc(wk->n * sizeof(double));
    wk->u = mrs_malloc(wk->n * sizeof(double));
    wk->F = mrs_malloc(wk->n * sizeof(double));
    if (!wk->v || !wk->u || !wk->F)
        return mrs_error_set(err, MRS_ENOMEM,
                             "out of memory (%zu samples of the modulation study)", wk->n);
    wk->w = mrs_welch_create(wk->nrec, o->fs, 2, &wo, err);
    if (!wk->w)
        return err->code;
    const double *fw = mrs_welch_freq(wk->w);
    size_t nf = 0;
    while (nf < mrs_welch_nfreq(wk->w) && fw[nf] <= o->f_max_hz + 1e-9)
        nf++;
    out->nfreq = nf;
    out->freq = mrs_malloc(nf * sizeof(double));
    out->cases = mrs_calloc(n_bw + 1, sizeof(mrs_damper_mod_case));
    wk->psd = mrs_malloc(mrs_welch_nfreq(wk->w) * sizeof(double));
    if (!out->freq || !out->cases || !wk->psd)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (modulation spectra)");
    memcpy(out->freq, fw, nf * sizeof(double));
    const double om = 2.0 * MRS_PI * o->piston_frequency_hz;
    for (size_t k = 0; k < wk->n; k++)
        wk->v[k] = o->piston_amplitude_m * om * cos(om * (double)k / o->fs);
    return MRS_OK;
}

mrs_status mrs_damper_modulation(const mrs_params *par, const mrs_damper_mod_options *opt,
                                 const double *bandwidths, size_t n_bw,
                                 mrs_damper_mod_result *out, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!par || !out || (n_bw && !bandwidths))
        return mrs_error_set(err, MRS_EINVAL, "NULL parameters, bandwidths or result");
    memset(out, 0, sizeof *out);
    mrs_damper_mod_options o;
    if (opt)
        o = *opt;
    else
        mrs_damper_mod_options_default(&o);
    mrs_status st = mod_validate(par, &o, bandwidths, n_bw, err);
    if (st != MRS_OK)
        return st;
    mrs_library_init();
    out->options = o;
    mod_work wk;
    st = mod_work_init(&wk, par, &o, n_bw, out, err);
    for (size_t c = 0; c <= n_bw && st == MRS_OK; c++) {
        mrs_damper_mod_case *mc = &out->cases[c];
        out->ncases = c + 1;
        st = mod_case(&wk, c, c == 0 ? 0.0 : bandwidths[c - 1], out->nfreq, mc, err);
        if (st == MRS_OK && c > 0)
            sidebands(out->freq, out->nfreq, mc->psd_force, out->cases[0].psd_force,
                      o.piston_frequency_hz, mc->bandwidth_hz, o.excess_db, o.sideband_drop_db,
                      &mc->sideband_lo_hz, &mc->sideband_hi_hz);
    }
    mod_work_free(&wk);
    if (st != MRS_OK)
        mrs_damper_mod_result_free(out);
    return st;
}
