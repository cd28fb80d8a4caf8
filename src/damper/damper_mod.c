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

mrs_status mrs_damper_modulation(const mrs_params *par, const mrs_damper_mod_options *opt,
                                 const double *bandwidths, size_t n_bw,
                                 mrs_damper_mod_result *out, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!par || !out || (n_bw && !bandwidths))
        return mrs_error_set(err, MRS_EINVAL, "modulation: NULL argument");
    memset(out, 0, sizeof *out);
    mrs_damper_mod_options o;
    if (opt)
        o = *opt;
    else
        mrs_damper_mod_options_default(&o);
    if (!(o.fs > 0.0 && o.fs <= 1e6))
        return mrs_error_set(err, MRS_EINVAL, "modulation: sample rate %g Hz outside (0, 1e6]",
                             o.fs);
    if (!(o.piston_frequency_hz > 0.0 && o.piston_frequency_hz < o.fs / 2.0))
        return mrs_error_set(err, MRS_EINVAL, "modulation: piston frequency %g Hz outside "
                             "(0, fs/2)", o.piston_frequency_hz);
    if (!(o.piston_amplitude_m > 0.0 && o.piston_amplitude_m <= 1.0))
        return mrs_error_set(err, MRS_EINVAL, "modulation: piston amplitude %g m outside (0, 1]",
                             o.piston_amplitude_m);
    if (!(o.current_mean_a >= 0.0 && o.current_mean_a <= par->i_max))
        return mrs_error_set(err, MRS_ERANGE,
                             "modulation: mean current %g A outside the model's range [0, %g] A",
                             o.current_mean_a, par->i_max);
    if (!(o.current_std_a >= 0.0 && o.current_std_a <= par->i_max))
        return mrs_error_set(err, MRS_EINVAL, "modulation: current std %g A outside [0, %g]",
                             o.current_std_a, par->i_max);
    if (!(o.welch_segment_s > 0.0) || !(o.duration_s >= 2.0 * o.welch_segment_s) ||
        o.duration_s * o.fs > 1e8)
        return mrs_error_set(err, MRS_EINVAL,
                             "modulation: duration %g s must hold at least two Welch segments "
                             "of %g s (and at most 1e8 samples)",
                             o.duration_s, o.welch_segment_s);
    if (!(o.f_max_hz > 0.0 && o.f_max_hz <= o.fs / 2.0))
        return mrs_error_set(err, MRS_EINVAL, "modulation: f_max %g Hz outside (0, fs/2]",
                             o.f_max_hz);
    for (size_t b = 0; b < n_bw; b++)
        if (!(bandwidths[b] > 0.0 && bandwidths[b] < o.fs / 2.0))
            return mrs_error_set(err, MRS_EINVAL, "modulation: bandwidth %g Hz outside (0, fs/2)",
                                 bandwidths[b]);
    mrs_library_init();

    const size_t nset = (size_t)llround(o.fs); /* 1 s settling, dropped */
    const size_t nrec = (size_t)llround(o.duration_s * o.fs);
    const size_t n = nset + nrec;
    const size_t L = (size_t)llround(o.welch_segment_s * o.fs);
    mrs_welch_options wo;
    mrs_welch_options_default(&wo);
    wo.window = MRS_WINDOW_HANN;
    wo.nperseg = L;
    wo.noverlap = (long)(L / 2);
    wo.nfft = L;
    wo.detrend_mean = 1; /* the mean current would leak into the lowest bins */

    double *v = mrs_malloc(n * sizeof(double)), *u = mrs_malloc(n * sizeof(double));
    double *F = mrs_malloc(n * sizeof(double));
    mrs_welch *w = NULL;
    mrs_status st = MRS_OK;
    if (!v || !u || !F) {
        st = mrs_error_set(err, MRS_ENOMEM, "modulation: out of memory (%zu samples)", n);
        goto done;
    }
    w = mrs_welch_create(nrec, o.fs, 2, &wo, err);
    if (!w) {
        st = err->code;
        goto done;
    }
    const double *fw = mrs_welch_freq(w);
    size_t nf = 0;
    while (nf < mrs_welch_nfreq(w) && fw[nf] <= o.f_max_hz + 1e-9)
        nf++;
    out->nfreq = nf;
    out->freq = mrs_malloc(nf * sizeof(double));
    out->cases = mrs_calloc(n_bw + 1, sizeof(mrs_damper_mod_case));
    double *psd = mrs_malloc(mrs_welch_nfreq(w) * sizeof(double));
    if (!out->freq || !out->cases || !psd) {
        mrs_free(psd);
        st = mrs_error_set(err, MRS_ENOMEM, "modulation: out of memory");
        goto done;
    }
    memcpy(out->freq, fw, nf * sizeof(double));
    const double om = 2.0 * MRS_PI * o.piston_frequency_hz;
    for (size_t k = 0; k < n; k++)
        v[k] = o.piston_amplitude_m * om * cos(om * (double)k / o.fs);

    for (size_t c = 0; c <= n_bw && st == MRS_OK; c++) {
        mrs_damper_mod_case *mc = &out->cases[c];
        out->ncases = c + 1;
        mc->bandwidth_hz = c == 0 ? 0.0 : bandwidths[c - 1];
        /* The recorded part is one realisation of the simulator's random
         * current (sim.h; exact mean and std after the clamp), stream c − 1;
         * the settling second before it is its periodic continuation (the
         * FFT-made noise is circular), so the record starts without a seam. */
        size_t clamped = 0;
        st = mrs_sim_random_current(u + nset, nrec, o.fs, o.current_mean_a,
                                    c == 0 ? 0.0 : o.current_std_a,
                                    c == 0 ? 1.0 : mc->bandwidth_hz, par->i_max, o.seed,
                                    (unsigned)(c == 0 ? 0 : c - 1), &clamped, err);
        if (st != MRS_OK) {
            mrs_error_prefix(err, "modulation: bandwidth %g Hz: ", mc->bandwidth_hz);
            break;
        }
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
        st = mrs_damper_simulate(par, n, o.fs, v, u, 0.0, F, NULL, NULL, err);
        if (st != MRS_OK)
            break;
        double fr = 0.0;
        for (size_t k = nset; k < n; k++)
            fr += F[k] * F[k];
        mc->force_rms = sqrt(fr / (double)nrec);
        mc->psd_current = mrs_malloc(nf * sizeof(double));
        mc->psd_force = mrs_malloc(nf * sizeof(double));
        if (!mc->psd_current || !mc->psd_force) {
            st = mrs_error_set(err, MRS_ENOMEM, "modulation: out of memory");
            break;
        }
        if ((st = mrs_welch_execute(w, 0, u + nset, err)) != MRS_OK ||
            (st = mrs_welch_execute(w, 1, F + nset, err)) != MRS_OK ||
            (st = mrs_welch_psd(w, 0, psd, err)) != MRS_OK)
            break;
        memcpy(mc->psd_current, psd, nf * sizeof(double));
        if ((st = mrs_welch_psd(w, 1, psd, err)) != MRS_OK)
            break;
        memcpy(mc->psd_force, psd, nf * sizeof(double));
        for (int h = 0; h < 5; h++) {
            const double fh = o.piston_frequency_hz * (h + 1);
            double mx = NAN; /* from the full spectrum: harmonics may lie above f_max */
            for (size_t k = 0; k < mrs_welch_nfreq(w); k++)
                if (fabs(fw[k] - fh) <= 0.5)
                    mx = isnan(mx) ? psd[k] : fmax(mx, psd[k]);
            mc->harmonic_hz[h] = fh;
            mc->harmonic_psd[h] = mx;
        }
        mc->sideband_lo_hz = mc->sideband_hi_hz = NAN;
        if (c > 0)
            sidebands(out->freq, nf, mc->psd_force, out->cases[0].psd_force,
                      o.piston_frequency_hz, mc->bandwidth_hz, o.excess_db, o.sideband_drop_db,
                      &mc->sideband_lo_hz, &mc->sideband_hi_hz);
    }
    mrs_free(psd);
done:
    mrs_welch_destroy(w);
    mrs_free(v);
    mrs_free(u);
    mrs_free(F);
    if (st != MRS_OK)
        mrs_damper_mod_result_free(out);
    return st;
}
