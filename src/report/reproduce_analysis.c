/* The numbers and figures of the reproduction's experiments (reproduce.c
 * runs them): what the identification found in each configuration (SPEC §9:
 * correlations, coherence, resonances and minima through the one extremum
 * finder, mrs_find_extrema), the Fig. 7 forces, the overlay Figs. 7, 10, 11
 * and the linear model's reference frequencies. */
#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/dsp.h"
#include "mrsusp/ident.h"
#include "mrsusp/linearize.h"
#include "mrsusp/plot.h"
#include "mrsusp/recording.h"
#include "mrsusp/sim.h"
#include "report_internal.h"
#include "reproduce_internal.h"

/* ---- per-case analysis -------------------------------------------------------- */

void repro_frf_keep_free(frf_keep *k)
{
    mrs_free(k->f);
    mrs_free(k->absH[0]);
    mrs_free(k->absH[1]);
    mrs_free(k->coh);
    mrs_free(k->bands);
    memset(k, 0, sizeof *k);
}

static double meta_double(const mrs_recording *rec, const char *key, double dflt)
{
    const char *v = mrs_recording_meta(rec, key);
    if (!v)
        return dflt;
    char *end;
    double x = strtod(v, &end);
    return end != v ? x : dflt;
}

static int bin_usable(const mrs_ident_result *r, size_t k)
{
    return r->h1->valid[k] && !mrs_ident_bin_removed(r, k);
}

static double abs_h(const mrs_ident_result *r, size_t b, size_t k)
{
    const mrs_h1_result *h = r->h1;
    return cabs(h->H[b * h->p * h->nf + k]);
}

/* Work space of smoothed_extremum (one value per bin). */
typedef struct smooth_work {
    double *ys;         /* the smoothed |H| */
    unsigned char *use; /* bins it is defined at */
    mrs_extremum *ext;  /* its extrema */
} smooth_work;

/* The extremum of path b in [lo, hi] on log|H_b| smoothed by a ±halfwidth
 * moving average over the usable bins (sign +1 the maximum, −1 the
 * minimum): among the local extrema of the smoothed curve (mrs_find_extrema,
 * any prominence) the highest (lowest); NaN when there is none or the band's
 * first or last bin is higher (lower), i.e. the curve has no interior
 * extremum there. */
static double smoothed_extremum(const mrs_ident_result *r, size_t b, double lo, double hi,
                                double halfwidth, int sign, const smooth_work *w)
{
    const mrs_h1_result *h = r->h1;
    double *ys = w->ys;
    memset(w->use, 0, h->nf);
    size_t first = SIZE_MAX, last = 0;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] < lo || h->f[k] > hi || !bin_usable(r, k))
            continue;
        double sum = 0.0;
        size_t cnt = 0;
        for (size_t j = k; j-- > 0 && h->f[j] >= h->f[k] - halfwidth;)
            if (bin_usable(r, j) && abs_h(r, b, j) > 0) {
                sum += log(abs_h(r, b, j));
                cnt++;
            }
        for (size_t j = k; j < h->nf && h->f[j] <= h->f[k] + halfwidth; j++)
            if (bin_usable(r, j) && abs_h(r, b, j) > 0) {
                sum += log(abs_h(r, b, j));
                cnt++;
            }
        if (!cnt)
            continue;
        ys[k] = exp(sum / (double)cnt);
        w->use[k] = 1;
        if (first == SIZE_MAX)
            first = k;
        last = k;
    }
    if (first == SIZE_MAX)
        return NAN;
    const size_t n = mrs_find_extrema(h->f, ys, w->use, h->nf, lo, hi, sign, 0.0, 0,
                                      MRS_EXTREMA_FIRST, w->ext, h->nf);
    /* Levels as mrs_find_extrema compares them (dB; minima as −dB). */
#define LEVEL(k) ((double)sign * 20.0 * log10(ys[k]))
    size_t best = SIZE_MAX;
    for (size_t i = 0; i < n; i++)
        if (best == SIZE_MAX || LEVEL(w->ext[i].bin) > LEVEL(w->ext[best].bin))
            best = i;
    const int interior = best != SIZE_MAX && LEVEL(first) < LEVEL(w->ext[best].bin) &&
                         !(LEVEL(last) > LEVEL(w->ext[best].bin));
#undef LEVEL
    return interior ? w->ext[best].f : NAN;
}

/* Coherence dips (γ² < 0.9) in [1, 25] Hz, then the strict 'from' (no dip
 * above it) and the lenient one (only dips <= 0.5 Hz wide above it). */
static void coherence_from(const mrs_ident_result *r, repro_case *c)
{
    const mrs_h1_result *h = r->h1;
    double dlo[64], dhi[64];
    size_t nd = 0;
    int in_dip = 0;
    double first_usable = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] < 1.0 || h->f[k] > 25.0 || !bin_usable(r, k))
            continue;
        if (!isfinite(first_usable))
            first_usable = h->f[k];
        if (h->coherence[k] < 0.9) {
            if (!in_dip && nd < 64) {
                dlo[nd] = h->f[k];
                nd++;
                in_dip = 1;
            }
            if (in_dip)
                dhi[nd - 1] = h->f[k];
        } else {
            in_dip = 0;
        }
    }
    c->n_dips = nd;
    for (size_t i = 0; i < nd && i < REPRO_MAX_DIPS; i++) {
        c->dips[i][0] = dlo[i];
        c->dips[i][1] = dhi[i];
    }
    c->n_dip_values = 2 * (nd < REPRO_MAX_DIPS ? nd : REPRO_MAX_DIPS);
    /* First usable bin above a dip's end. */
    double from_strict = first_usable, from_lenient = first_usable;
    for (size_t i = 0; i < nd; i++) {
        double next = NAN;
        for (size_t k = 0; k < h->nf; k++)
            if (h->f[k] > dhi[i] && h->f[k] <= 25.0 && bin_usable(r, k)) {
                next = h->f[k];
                break;
            }
        from_strict = next;
        if (dhi[i] - dlo[i] > 0.5 || dlo[i] == first_usable)
            from_lenient = next;
    }
    c->coherence_from_hz = from_strict;
    c->coherence_from_dips_hz = from_lenient;
}

/* Share, mean and minimum of γ² over the usable bins of [2, 25] Hz. */
static void coherence_stats(const mrs_ident_result *r, repro_case *c)
{
    const mrs_h1_result *h = r->h1;
    size_t nu = 0, nab = 0;
    double sum = 0.0, mn = INFINITY, mnf = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] < 2.0 || h->f[k] > 25.0 || !bin_usable(r, k))
            continue;
        nu++;
        sum += h->coherence[k];
        if (h->coherence[k] >= 0.9)
            nab++;
        if (h->coherence[k] < mn) {
            mn = h->coherence[k];
            mnf = h->f[k];
        }
    }
    if (nu) {
        c->coherence_frac_2_25 = (double)nab / (double)nu;
        c->coherence_mean_2_25 = sum / (double)nu;
        c->coherence_min = mn;
        c->coherence_min_hz = mnf;
    }
}

/* Peak, resonances and minimum of path b. */
static void path_features(const mrs_ident_result *r, size_t b, repro_case *c,
                          const smooth_work *w)
{
    const mrs_h1_result *h = r->h1;
    double best = -1.0, at = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (h->f[k] < 1.0 || h->f[k] > 25.0 || !bin_usable(r, k))
            continue;
        if (abs_h(r, b, k) > best) {
            best = abs_h(r, b, k);
            at = h->f[k];
        }
    }
    if (best >= 0.0) {
        c->peak_abs_h[b] = best;
        c->peak_abs_h_hz[b] = at;
    }
    for (size_t i = 0; i < r->n_peaks[b]; i++) {
        const mrs_ident_extremum *e = &r->peaks[b][i];
        if (e->f >= 1.0 && e->f < 4.0 && !isfinite(c->first_resonance_hz[b]))
            c->first_resonance_hz[b] = e->f;
    }
    c->second_resonance_hz[b] = smoothed_extremum(r, b, 4.0, 7.5, 0.3, +1, w);
    c->exciter_resonance_hz[b] = smoothed_extremum(r, b, 7.5, 10.0, 0.3, +1, w);
    c->wheel_minimum_hz[b] = smoothed_extremum(r, b, 13.0, 20.0, 0.3, -1, w);
}

mrs_status repro_analyse_ident(const mrs_ident_result *r, repro_case *c, mrs_error *err)
{
    c->window_start = r->window_start;
    c->window_length = r->window_length;
    if (r->m >= 2) {
        c->corr_before = r->corr_before[0 * r->m + 1];
        c->corr_after = r->corr_after[0 * r->m + 1];
        c->xcorr_before = r->xcorr_before[0 * r->m + 1];
        c->xcorr_after = r->xcorr_after[0 * r->m + 1];
        c->xcorr_lag_after_s = (double)r->xcorr_lag_after[0 * r->m + 1] / r->fs;
    }
    coherence_from(r, c);
    coherence_stats(r, c);
    const size_t nf = r->h1->nf ? r->h1->nf : 1;
    smooth_work w = {mrs_malloc(nf * sizeof *w.ys), mrs_malloc(nf), mrs_malloc(nf * sizeof *w.ext)};
    mrs_status st = MRS_OK;
    if (!w.ys || !w.use || !w.ext)
        st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory analysing the paths", c->name);
    for (size_t b = 0; b < 2 && b < r->m && !st; b++)
        path_features(r, b, c, &w);
    mrs_free(w.ys);
    mrs_free(w.use);
    mrs_free(w.ext);
    return st;
}

mrs_status repro_keep_frf(const mrs_ident_result *r, frf_keep *k, mrs_error *err)
{
    const mrs_h1_result *h = r->h1;
    size_t n = 0;
    while (n < h->nf && h->f[n] <= 30.0)
        n++;
    k->nf = n;
    k->f = mrs_malloc((n ? n : 1) * sizeof *k->f);
    k->absH[0] = mrs_malloc((n ? n : 1) * sizeof(double));
    k->absH[1] = mrs_malloc((n ? n : 1) * sizeof(double));
    k->coh = mrs_malloc((n ? n : 1) * sizeof(double));
    k->bands = mrs_malloc((r->n_bands ? r->n_bands : 1) * 2 * sizeof(double));
    if (!k->f || !k->absH[0] || !k->absH[1] || !k->coh || !k->bands) {
        repro_frf_keep_free(k);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory keeping the FRF");
    }
    for (size_t i = 0; i < n; i++) {
        int use = bin_usable(r, i);
        k->f[i] = h->f[i];
        for (size_t b = 0; b < 2; b++)
            k->absH[b][i] = (use && b < r->m) ? abs_h(r, b, i) : NAN;
        k->coh[i] = use ? h->coherence[i] : NAN;
    }
    for (size_t i = 0; i < r->n_bands; i++)
        if (r->bands[i].k > 0 && r->bands[i].f_lo < 30.0) {
            k->bands[2 * k->nbands] = r->bands[i].f_lo;
            k->bands[2 * k->nbands + 1] = r->bands[i].f_hi;
            k->nbands++;
        }
    return MRS_OK;
}

void repro_force_keep_free(force_keep *k)
{
    mrs_free(k->t_env);
    mrs_free(k->F_env);
    mrs_free(k->t_b);
    mrs_free(k->F_b);
    mrs_free(k->t_c);
    mrs_free(k->F_c);
    memset(k, 0, sizeof *k);
}

static double max_abs(const double *x, size_t a, size_t b, double off)
{
    double m = NAN;
    for (size_t i = a; i < b; i++) {
        double v = fabs(x[i] - off);
        if (!(v <= m))
            m = v;
    }
    return m;
}

/* Sample index of time t, clamped to [0, n]. */
static size_t time_index(double t, double fs, size_t n)
{
    return (size_t)fmin((double)n, fmax(0.0, floor(t * fs + 0.5)));
}

/* The whole experiment as a min/max envelope of ~3000 blocks (a 90 s run has
 * 900 000 samples; the envelope draws the same picture) and the two zoom
 * windows at full rate. */
static mrs_status keep_force(const double *F, size_t n, double fs, double off,
                             const double zw[3], force_keep *keep, const char *name,
                             mrs_error *err)
{
    size_t blk = n / 3000 + 1, nb = (n + blk - 1) / blk;
    keep->t_env = mrs_malloc(2 * nb * sizeof(double));
    keep->F_env = mrs_malloc(2 * nb * sizeof(double));
    size_t ib0 = time_index(zw[0], fs, n), ib1 = time_index(zw[1], fs, n);
    size_t ic0 = time_index(zw[2], fs, n);
    keep->n_b = ib1 > ib0 ? ib1 - ib0 : 0;
    keep->n_c = ib1 > ic0 ? ib1 - ic0 : 0;
    keep->t_b = mrs_malloc((keep->n_b + 1) * sizeof(double));
    keep->F_b = mrs_malloc((keep->n_b + 1) * sizeof(double));
    keep->t_c = mrs_malloc((keep->n_c + 1) * sizeof(double));
    keep->F_c = mrs_malloc((keep->n_c + 1) * sizeof(double));
    if (!keep->t_env || !keep->F_env || !keep->t_b || !keep->F_b || !keep->t_c || !keep->F_c) {
        repro_force_keep_free(keep);
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory for the Fig. 7 data", name);
    }
    for (size_t j = 0; j < nb; j++) {
        size_t i0 = j * blk, i1 = i0 + blk < n ? i0 + blk : n;
        double lo = INFINITY, hi = -INFINITY;
        size_t ilo = i0, ihi = i0;
        for (size_t i = i0; i < i1; i++) {
            if (F[i] < lo) {
                lo = F[i];
                ilo = i;
            }
            if (F[i] > hi) {
                hi = F[i];
                ihi = i;
            }
        }
        /* In time order, so the line zigzags like the signal. */
        size_t first = ilo < ihi ? ilo : ihi, second = ilo < ihi ? ihi : ilo;
        keep->t_env[2 * j] = (double)first / fs;
        keep->F_env[2 * j] = F[first] - off;
        keep->t_env[2 * j + 1] = (double)second / fs;
        keep->F_env[2 * j + 1] = F[second] - off;
    }
    keep->n_env = 2 * nb;
    for (size_t i = 0; i < keep->n_b; i++) {
        keep->t_b[i] = (double)(ib0 + i) / fs;
        keep->F_b[i] = F[ib0 + i] - off;
    }
    for (size_t i = 0; i < keep->n_c; i++) {
        keep->t_c[i] = (double)(ic0 + i) / fs;
        keep->F_c[i] = F[ic0 + i] - off;
    }
    return MRS_OK;
}

/* The Fig. 7 numbers of a case (and, with @p keep, its figure data). */
mrs_status repro_analyse_force(const mrs_recording *rec, const mrs_sim_config *cfg,
                                const mrs_reproduce_result *res, repro_case *c,
                                force_keep *keep, mrs_error *err)
{
    const double *F = mrs_recording_get(rec, "F_sa_fl");
    if (!F)
        return mrs_error_set(err, MRS_ENOTFOUND, "%s: recording has no channel F_sa_fl", c->name);
    size_t n = mrs_recording_length(rec);
    double fs = mrs_recording_fs(rec);
    double off = meta_double(rec, "F_sa_static_fl", F[0]);
    double hs = res->hold_start, he = res->hold_start + cfg->t_hold;
    size_t a = time_index(hs + fmin(5.0, 0.25 * cfg->t_hold), fs, n), b = time_index(he, fs, n);
    c->force_hold_amplitude = max_abs(F, a, b, off);
    double mx = -INFINITY, mn = INFINITY;
    for (size_t i = a; i < b; i++) {
        mx = fmax(mx, F[i]);
        mn = fmin(mn, F[i]);
    }
    if (b > a)
        c->force_hold_p2p_half = 0.5 * (mx - mn);
    c->force_startup_peak = max_abs(F, 0, time_index(cfg->t_ramp_up + 1.0, fs, n), off);
    c->force_stop_peak = max_abs(F, b, n, off);
    if (!keep)
        return MRS_OK;
    double zw[3];
    repro_fig7_windows(cfg, hs, zw);
    return keep_force(F, n, fs, off, zw, keep, c->name, err);
}

/* ---- figures ----------------------------------------------------------------- */

static mrs_plot *new_plot(const mrs_reproduce_options *o, const char *title, size_t panels,
                          mrs_error *err)
{
    mrs_plot *pl = mrs_plot_create(title, err);
    if (!pl)
        return NULL;
    mrs_plot_set_render(pl, o->render != 0);
    for (size_t i = 0; i < panels; i++)
        if (mrs_plot_add_panel(pl, NULL, err)) {
            mrs_plot_destroy(pl);
            return NULL;
        }
    return pl;
}

#define TRY(x)                   \
    do {                         \
        st = (x);                \
        if (st)                  \
            goto done;           \
    } while (0)

mrs_status repro_fig07(const mrs_reproduce_options *o, const char *figdir,
                        const force_keep *kc, const force_keep *kr, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = MRS_OK;
    mrs_plot *pl = new_plot(o, "Fig. 7: F_sa,fl with the static offset removed, constant 0.36 A "
                               "vs random 0.36/0.15 A",
                            3, err);
    if (!pl)
        return err->code;
    TRY(mrs_plot_set_size(pl, 1100, 1000, err));
    TRY(mrs_plot_set_labels(pl, 0, "t [s]", "(a) F_sa,fl [N]", err));
    TRY(mrs_plot_set_labels(pl, 1, "t [s]", "(b) F_sa,fl [N]", err));
    TRY(mrs_plot_set_labels(pl, 2, "t [s]", "(c) F_sa,fl [N]", err));
    const force_keep *k2[2] = {kr, kc};
    static const char *const lab[2] = {"random current", "constant current"};
    for (int s = 0; s < 2; s++) {
        const force_keep *k = k2[s];
        if (!k || !k->n_env)
            continue;
        TRY(mrs_plot_add_series(pl, 0, k->t_env, k->F_env, k->n_env, lab[s], MRS_PLOT_LINES, err));
        if (k->n_b)
            TRY(mrs_plot_add_series(pl, 1, k->t_b, k->F_b, k->n_b, lab[s], MRS_PLOT_LINES, err));
        if (k->n_c)
            TRY(mrs_plot_add_series(pl, 2, k->t_c, k->F_c, k->n_c, lab[s], MRS_PLOT_LINES, err));
    }
    TRY(mrs_plot_write(pl, figdir, "fig07_force", err));
done:
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status add_bands(mrs_plot *pl, size_t panel, const frf_keep *k, double fmax,
                            mrs_error *err)
{
    mrs_status st = MRS_OK;
    for (size_t i = 0; i < k->nbands && !st; i++)
        if (k->bands[2 * i] < fmax)
            st = mrs_plot_add_band(pl, panel, k->bands[2 * i], k->bands[2 * i + 1], err);
    if (!st && k->nbands)
        st = mrs_plot_set_band_label(pl, panel, "removed harmonic bands", err);
    return st;
}

static void case_label(const repro_case *c, int k, char *buf, size_t cap)
{
    snprintf(buf, cap, "config %d: %.2f/%.2f A", k, c->current_mean, c->current_std);
}

mrs_status repro_fig10_11(const mrs_reproduce_options *o, const char *figdir,
                           const mrs_reproduce_result *res, const frf_keep *keep,
                           mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_status st = MRS_OK;
    const frf_keep *ref = NULL;
    for (int k = 1; k <= 4; k++)
        if (keep[k].nf)
            ref = &keep[k];
    if (!ref)
        return MRS_OK;
    mrs_plot *pl = new_plot(o, "Fig. 10: multiple coherence, inputs F_mr,fr and F_mr,fl, output a_sf",
                            1, err);
    if (!pl)
        return err->code;
    char lab[96];
    TRY(mrs_plot_set_labels(pl, 0, "f [Hz]", "coherence γ²", err));
    TRY(mrs_plot_set_xrange(pl, 0, 0.0, 25.0, err));
    TRY(mrs_plot_set_yrange(pl, 0, 0.0, 1.05, err));
    TRY(add_bands(pl, 0, ref, 25.0, err));
    for (int k = 1; k <= 4; k++) {
        if (!keep[k].nf)
            continue;
        case_label(&res->cases[k], k, lab, sizeof lab);
        TRY(mrs_plot_add_series(pl, 0, keep[k].f, keep[k].coh, keep[k].nf, lab, MRS_PLOT_LINES,
                                err));
    }
    TRY(mrs_plot_write(pl, figdir, "fig10_coherence", err));
    mrs_plot_destroy(pl);
    pl = new_plot(o, "Fig. 11: |H_r| (a) and |H_l| (b) identified per configuration", 2, err);
    if (!pl)
        return err->code;
    TRY(mrs_plot_set_labels(pl, 0, "f [Hz]", "(a) |H_r| [m s^-2 N^-1]", err));
    TRY(mrs_plot_set_labels(pl, 1, "f [Hz]", "(b) |H_l| [m s^-2 N^-1]", err));
    for (size_t p = 0; p < 2; p++) {
        TRY(mrs_plot_set_xrange(pl, p, 0.0, 25.0, err));
        TRY(add_bands(pl, p, ref, 25.0, err));
        for (int k = 1; k <= 4; k++) {
            if (!keep[k].nf)
                continue;
            case_label(&res->cases[k], k, lab, sizeof lab);
            TRY(mrs_plot_add_series(pl, p, keep[k].f, keep[k].absH[p], keep[k].nf, lab,
                                    MRS_PLOT_LINES, err));
        }
    }
    TRY(mrs_plot_write(pl, figdir, "fig11_abs_h", err));
done:
    mrs_plot_destroy(pl);
    return st;
}

/* ---- the linear model reference ------------------------------------------------ */

void repro_linear_reference(const mrs_params *p, mrs_reproduce_result *res)
{
    mrs_error e = {0};
    if (mrs_linearize_natural_frequencies(p, res->natural_hz, &e) == MRS_OK)
        res->natural_ok = 1;
    else
        repro_note(res, "natural frequencies of the linear model: %s", e.msg);
    /* First resonance of the linearised force paths at the paper's mean
     * current (noise-free): the first peak of >= 3 dB prominence in
     * 0.8–25 Hz, parabola-refined (mrs_find_extrema). */
    mrs_linear_model *lm = mrs_malloc(sizeof *lm);
    size_t nf = 2401;
    double *f = mrs_malloc(nf * sizeof *f), *re = mrs_malloc(2 * nf * sizeof *re),
           *im = mrs_malloc(2 * nf * sizeof *im), *mag = mrs_malloc(nf * sizeof *mag);
    if (lm && f && re && im && mag) {
        for (size_t k = 0; k < nf; k++)
            f[k] = 0.5 + 0.01 * (double)k;
        if (mrs_linearize_force_paths(p, NULL, lm, &e) == MRS_OK &&
            mrs_linear_model_frf(lm, f, nf, re, im, &e) == MRS_OK) {
            for (int b = 0; b < 2; b++) {
                for (size_t k = 0; k < nf; k++)
                    mag[k] = hypot(re[2 * k + (size_t)b], im[2 * k + (size_t)b]);
                mrs_extremum peak;
                if (mrs_find_extrema(f, mag, NULL, nf, 0.8, 25.0, +1, 3.0, 1, MRS_EXTREMA_FIRST,
                                     &peak, 1))
                    res->lin_first_res_hz[b] = peak.f;
            }
        } else {
            repro_note(res, "linearised force paths: %s", e.msg);
        }
    } else {
        repro_note(res, "linearised force paths: out of memory");
    }
    mrs_free(lm);
    mrs_free(f);
    mrs_free(re);
    mrs_free(im);
    mrs_free(mag);
}

