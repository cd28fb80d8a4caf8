/* The reproduction report (issue 5): DIR/report.md, DIR/report.html and
 * DIR/summary.json from an mrs_reproduce_result. Centre: the side-by-side
 * table of SPEC §9 (quantity, paper, mrsusp, difference, note). Every value
 * comes from the result; the notes say plainly where and why they differ. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include <cjson/cJSON.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/reproduce.h"

#define MAX_ROWS 64

typedef struct row {
    char section[48];
    char quantity[128];
    char paper[128];
    char mrsusp[512];
    char diff[400];
    char note[640];
} row;

typedef struct table {
    row *r;
    size_t n;
} table;

static const char *const SIDE[2] = {"right", "left"};

/* ---- small formatting helpers -------------------------------------------- */

/* A number with a literal format, or "n/a" when it is not finite. */
#define fmtv(buf, cap, fmt, x)                     \
    do {                                           \
        double fmtv_x_ = (x);                      \
        if (isfinite(fmtv_x_))                     \
            snprintf((buf), (cap), fmt, fmtv_x_);  \
        else                                       \
            snprintf((buf), (cap), "n/a");         \
    } while (0)

/* The mrsusp and difference cells of a right/left frequency row [Hz]:
 * "right A, left B<suffix>" and "A - paper_r, B - paper_l<diff_suffix>". */
static void right_left_hz(row *r, const double v[2], double paper_r, double paper_l,
                          const char *suffix, const char *diff_suffix)
{
    char a[64], b[64], d1[128], d2[128];
    fmtv(a, sizeof a, "%.2f Hz", v[0]);
    fmtv(b, sizeof b, "%.2f Hz", v[1]);
    snprintf(r->mrsusp, sizeof r->mrsusp, "right %s, left %s%s", a, b, suffix);
    fmtv(d1, sizeof d1, "%+.2f Hz", v[0] - paper_r);
    fmtv(d2, sizeof d2, "%+.2f Hz", v[1] - paper_l);
    snprintf(r->diff, sizeof r->diff, "%s, %s%s", d1, d2, diff_suffix);
}

static void cat(char *dst, size_t cap, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void cat(char *dst, size_t cap, const char *fmt, ...)
{
    size_t len = strlen(dst);
    if (len + 1 >= cap)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(dst + len, cap - len, fmt, ap);
    va_end(ap);
}

static row *add_row(table *t, const char *section, const char *quantity, const char *paper)
{
    if (t->n >= MAX_ROWS)
        return NULL;
    row *r = &t->r[t->n++];
    memset(r, 0, sizeof *r);
    snprintf(r->section, sizeof r->section, "%s", section);
    snprintf(r->quantity, sizeof r->quantity, "%s", quantity);
    snprintf(r->paper, sizeof r->paper, "%s", paper);
    return r;
}

/* Relative difference text "−12 N (−2.4 %)". */
static void diff_abs_rel(char *buf, size_t cap, double ours, double paper, const char *unit,
                         int decimals)
{
    if (!isfinite(ours) || !isfinite(paper)) {
        snprintf(buf, cap, "n/a");
        return;
    }
    char a[48];
    snprintf(a, sizeof a, "%.*f", decimals, ours - paper);
    if (paper != 0.0)
        snprintf(buf, cap, "%s%s%s (%+.0f %%)", ours - paper >= 0 ? "+" : "", a, unit,
                 100.0 * (ours - paper) / fabs(paper));
    else
        snprintf(buf, cap, "%s%s%s", ours - paper >= 0 ? "+" : "", a, unit);
}

static int close_rel(double ours, double paper, double tol)
{
    return isfinite(ours) && isfinite(paper) && fabs(ours - paper) <= tol * fabs(paper);
}

static const mrs_reproduce_case *cfg(const mrs_reproduce_result *res, int k)
{
    return &res->cases[k];
}

/* ---- the table ------------------------------------------------------------ */

static void rows_forces(const mrs_reproduce_result *res, table *t)
{
    const mrs_reproduce_case *c0 = cfg(res, MRS_REPRO_CONSTANT), *c2 = cfg(res, 2);
    const char *sec = "Fig. 7: shock-absorber force F_sa,fl";
    char a[64], b[64];
    row *r = add_row(t, sec, "force amplitude at the 12 Hz hold, constant 0.36 A", "≈ 500 N");
    if (r) {
        fmtv(a, sizeof a, "%.0f N", c0->force_hold_amplitude);
        fmtv(b, sizeof b, "%.0f N", c0->force_hold_p2p_half);
        snprintf(r->mrsusp, sizeof r->mrsusp, "%s (max |F|; half peak-to-peak %s)", a, b);
        diff_abs_rel(r->diff, sizeof r->diff, c0->force_hold_amplitude, 500.0, " N", 0);
        if (close_rel(c0->force_hold_amplitude, 500.0, 0.2))
            snprintf(r->note, sizeof r->note, "Agrees within 20 %%.");
        else
            snprintf(r->note, sizeof r->note,
                     "Differs by more than 20 %%: the 12 Hz force is set by the exciter "
                     "amplitude (2 mm), the wheel/exciter dynamics and the Bouc-Wen force at "
                     "0.36 A of Table 1 with s_bw = 1000 (SPEC §3.6); nothing was tuned.");
    }
    r = add_row(t, sec, "force range at the 12 Hz hold, random current (config 2)", "≈ ±800 N");
    if (r) {
        fmtv(a, sizeof a, "±%.0f N", c2->force_hold_amplitude);
        snprintf(r->mrsusp, sizeof r->mrsusp, "%s (max |F| over the hold)", a);
        diff_abs_rel(r->diff, sizeof r->diff, c2->force_hold_amplitude, 800.0, " N", 0);
        snprintf(r->note, sizeof r->note, "%s",
                 close_rel(c2->force_hold_amplitude, 800.0, 0.2)
                     ? "Agrees within 20 %."
                     : "Differs by more than 20 %: the largest force of the random case depends "
                       "on the peaks of the current realisation (clamped to [0, 1.4 A]).");
    }
    r = add_row(t, sec, "start-up resonance force, constant / random", "600 N / 800 N");
    if (r) {
        fmtv(a, sizeof a, "%.0f N", c0->force_startup_peak);
        fmtv(b, sizeof b, "%.0f N", c2->force_startup_peak);
        snprintf(r->mrsusp, sizeof r->mrsusp, "%s / %s", a, b);
        char d1[128], d2[128];
        diff_abs_rel(d1, sizeof d1, c0->force_startup_peak, 600.0, " N", 0);
        diff_abs_rel(d2, sizeof d2, c2->force_startup_peak, 800.0, " N", 0);
        snprintf(r->diff, sizeof r->diff, "%s / %s", d1, d2);
        snprintf(r->note, sizeof r->note,
                 "Largest |F| during the spin-up (%.0f s ramp to 15 Hz, +1 s). The paper gives no "
                 "ramp durations; the simulated spin-up is a linear ramp (SPEC §4), so the time "
                 "spent near each resonance, and the force reached there, depend on that choice.",
                 res->t_ramp_up);
    }
    r = add_row(t, sec, "stop resonance force, constant / random", "700 N / 800 N");
    if (r) {
        fmtv(a, sizeof a, "%.0f N", c0->force_stop_peak);
        fmtv(b, sizeof b, "%.0f N", c2->force_stop_peak);
        snprintf(r->mrsusp, sizeof r->mrsusp, "%s / %s", a, b);
        char d1[128], d2[128];
        diff_abs_rel(d1, sizeof d1, c0->force_stop_peak, 700.0, " N", 0);
        diff_abs_rel(d2, sizeof d2, c2->force_stop_peak, 800.0, " N", 0);
        snprintf(r->diff, sizeof r->diff, "%s / %s", d1, d2);
        snprintf(r->note, sizeof r->note,
                 "Largest |F| after the hold (%.0f s ramp down to 0 Hz, then idle); the same "
                 "caveat on the ramp as for the start-up.", res->t_stop);
    }
}

static const double PAPER_CORR[4][2] = {{0.37, 0.06}, {0.42, 0.06}, {0.28, 0.14}, {0.19, 0.14}};
static const double PAPER_XCORR[4][2] = {{0.71, 0.07}, {0.73, 0.08}, {0.56, 0.14}, {0.75, 0.14}};

static void rows_correlation(const mrs_reproduce_result *res, table *t)
{
    const char *sec = "Correlation of the damper forces (SPEC §5.5)";
    for (int k = 1; k <= 4; k++) {
        const mrs_reproduce_case *c = cfg(res, k);
        char q[128], p[64], a[32], b[32];
        for (int kind = 0; kind < 2; kind++) {
            const double(*P)[2] = kind ? PAPER_XCORR : PAPER_CORR;
            double ob = kind ? c->xcorr_before : c->corr_before;
            double oa = kind ? c->xcorr_after : c->corr_after;
            snprintf(q, sizeof q, "%s, config %d (%.2f/%.2f A), before → after",
                     kind ? "max normalised cross-correlation" : "correlation coefficient", k,
                     c->current_mean, c->current_std);
            snprintf(p, sizeof p, "%.2f → %.2f", P[k - 1][0], P[k - 1][1]);
            row *r = add_row(t, sec, q, p);
            if (!r)
                return;
            fmtv(a, sizeof a, "%.2f", ob);
            fmtv(b, sizeof b, "%.2f", oa);
            snprintf(r->mrsusp, sizeof r->mrsusp, "%s → %s", a, b);
            if (isfinite(ob) && isfinite(oa))
                snprintf(r->diff, sizeof r->diff, "%+.2f → %+.2f", ob - P[k - 1][0],
                         oa - P[k - 1][1]);
            else
                snprintf(r->diff, sizeof r->diff, "n/a");
            if (!c->identified) {
                snprintf(r->note, sizeof r->note, "Not identified (see the notes).");
                continue;
            }
            int drop = isfinite(ob) && isfinite(oa) && fabs(oa) < fabs(ob);
            snprintf(r->note, sizeof r->note, "%s",
                     drop ? "Harmonic removal lowers it, as in the paper."
                          : "Harmonic removal does not lower it, unlike the paper.");
            if (!kind && isfinite(oa) && oa < 0)
                cat(r->note, sizeof r->note,
                    " The sign is kept (the paper lists magnitudes only).");
            if (kind && fabs(oa - P[k - 1][1]) > 0.1) {
                double lag = fabs(c->xcorr_lag_after_s), sp = res->sync_period;
                int sync_sig = res->sync_dip > 0 && isfinite(lag) && isfinite(sp) &&
                               fabs(lag - sp) < 0.1 * sp;
                if (sync_sig)
                    cat(r->note, sizeof r->note,
                        " After removal the maximum stays higher than the paper's, at a lag of "
                        "%.2f s: the period of the simulated synchronisation slow-downs "
                        "(alternately right and left every %.3g s, the same shape each time; "
                        "SPEC §4 leaves their pattern open). They modulate both road forces "
                        "alike and leave sidebands at 11.9 ± k·%.3g Hz outside the removed "
                        "±0.4 Hz bands.",
                        c->xcorr_lag_after_s, sp, 0.5 / sp);
                else
                    cat(r->note, sizeof r->note,
                        " After removal the maximum stays higher than the paper's, at a lag of "
                        "%.2f s (not the %.3g s period of the simulated synchronisation "
                        "slow-downs). Not traced further; a broadband part common to both "
                        "forces (both dampers move with the same body) is the likely source.",
                        c->xcorr_lag_after_s, sp);
            }
            else if (!kind && (fabs(fabs(oa) - P[k - 1][1]) > 0.1 ||
                               fabs(fabs(ob) - P[k - 1][0]) > 0.15))
                cat(r->note, sizeof r->note,
                    " The values differ from the paper's: the coefficient comes from the "
                    "shared road excitation and the two random current realisations "
                    "(independent, seeded), which a simulation reproduces only in kind.");
        }
    }
}

static void rows_frf(const mrs_reproduce_result *res, table *t)
{
    const char *sec = "Identified paths (Figs. 10, 11)";
    char a[64], b[64];
    const mrs_reproduce_case *c2 = cfg(res, 2);
    row *r = add_row(t, sec, "multiple coherence ≈ 1 (γ² ≥ 0.9) from … to 25 Hz",
                     "from 2.0 Hz (config 2: from 1.4 Hz)");
    if (r) {
        r->mrsusp[0] = '\0';
        for (int k = 1; k <= 4; k++) {
            const mrs_reproduce_case *c = cfg(res, k);
            fmtv(a, sizeof a, "%.2f Hz", c->coherence_from_dips_hz);
            fmtv(b, sizeof b, "%.2f Hz", c->coherence_from_hz);
            cat(r->mrsusp, sizeof r->mrsusp, "%sc%d: %s (strictly: %s)", k > 1 ? "; " : "", k,
                a, b);
        }
        cat(r->mrsusp, sizeof r->mrsusp, "; config 2 γ² < 0.9 in");
        for (size_t i = 0; i < c2->n_dips && i < 8; i++)
            cat(r->mrsusp, sizeof r->mrsusp, "%s %.2f–%.2f Hz", i ? "," : "", c2->dip_lo[i],
                c2->dip_hi[i]);
        if (!c2->n_dips)
            cat(r->mrsusp, sizeof r->mrsusp, " no interval");
        char d[64];
        fmtv(d, sizeof d, "%+.2f Hz", c2->coherence_from_dips_hz - 1.4);
        snprintf(r->diff, sizeof r->diff, "config 2: %s", d);
        snprintf(r->note, sizeof r->note,
                 "'from': lowest frequency above which γ² ≥ 0.9 at every usable bin (removed "
                 "harmonic bands excluded) up to 25 Hz, allowing dips no wider than 0.5 Hz; "
                 "'strictly' allows none. Config 2 is ≥ 0.9 on %.0f %% of 2–25 Hz.",
                 100.0 * c2->coherence_frac_2_25);
        int any_dip = 0;
        for (int k = 1; k <= 4; k++)
            any_dip |= cfg(res, k)->n_dips > 0;
        if (any_dip)
            cat(r->note, sizeof r->note,
                " Where there are dips they sit at anti-resonances of the simulated paths (small "
                "acceleration response, e.g. the exciter anti-resonance near 7.8 Hz), as the "
                "paper's did at 13.5–19 Hz.");
        if (isfinite(c2->coherence_from_dips_hz) && c2->coherence_from_dips_hz < 1.4)
            cat(r->note, sizeof r->note,
                " The simulation has no sensor noise and no unmodelled dynamics, so its "
                "coherence stays high further down than the car's.");
    }

    r = add_row(t, sec, "coherence lower at higher currents", "yes (mean current 0.12 → 0.78 A)");
    if (r) {
        r->mrsusp[0] = '\0';
        int mono = 1;
        for (int k = 1; k <= 4; k++) {
            fmtv(a, sizeof a, "%.4f", cfg(res, k)->coherence_mean_2_25);
            cat(r->mrsusp, sizeof r->mrsusp, "%sc%d %s", k > 1 ? ", " : "mean γ² 2–25 Hz: ", k,
                a);
            if (k > 1 && !(cfg(res, k)->coherence_mean_2_25 <= cfg(res, k - 1)->coherence_mean_2_25))
                mono = 0;
        }
        double lo_c1 = cfg(res, 1)->coherence_mean_2_25, lo_c4 = cfg(res, 4)->coherence_mean_2_25;
        snprintf(r->diff, sizeof r->diff, "%s",
                 !isfinite(lo_c1) || !isfinite(lo_c4) ? "n/a"
                 : mono                                ? "same trend"
                 : lo_c4 < lo_c1                       ? "same overall trend, not monotonic"
                                                       : "opposite trend");
        snprintf(r->note, sizeof r->note,
                 "The paper attributes the drop to more nonlinearity at higher currents; in the "
                 "simulation the only nonlinearities are the Bouc-Wen dampers, the current clamp "
                 "and tire lift-off.");
    }
    r = add_row(t, sec, "peak of |H| (1–25 Hz, all configs)", "up to 7·10⁻³ m s⁻² N⁻¹");
    if (r) {
        double best = NAN, at = NAN;
        int bk = 0, bb = 0;
        for (int k = 1; k <= 4; k++)
            for (int s = 0; s < 2; s++)
                if (isfinite(cfg(res, k)->peak_abs_h[s]) &&
                    (!isfinite(best) || cfg(res, k)->peak_abs_h[s] > best)) {
                    best = cfg(res, k)->peak_abs_h[s];
                    at = cfg(res, k)->peak_abs_h_hz[s];
                    bk = k;
                    bb = s;
                }
        if (isfinite(best))
            snprintf(r->mrsusp, sizeof r->mrsusp, "%.2f·10⁻³ (config %d, %s, at %.2f Hz)",
                     best * 1e3, bk, SIDE[bb], at);
        else
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
        diff_abs_rel(r->diff, sizeof r->diff, best * 1e3, 7.0, "·10⁻³", 2);
        snprintf(r->note, sizeof r->note, "%s",
                 close_rel(best, 7e-3, 0.25) ? "Same order and size."
                                             : "Differs by more than 25 %: the level of |H| is "
                                               "set by the body mass and the oscillator gain "
                                               "g_res of Table 2.");
    }
    r = add_row(t, sec, "first resonance, identified (config 2)", "≈ 2 Hz (measured)");
    if (r) {
        right_left_hz(r, c2->first_resonance_hz, 2.0, 2.0, "", "");
        snprintf(r->note, sizeof r->note,
                 "Lowest peak (≥ 3 dB prominence) of the identified |H| in 1–4 Hz. The model "
                 "with Table 2 values has its body modes at %.2f and %.2f Hz (undamped linear "
                 "system, SPEC §9), so a first resonance near 1.5 Hz rather than 1.8–2 Hz is "
                 "expected: the paper's value is not reached by these parameters.",
                 res->natural_hz[1], res->natural_hz[2]);
    }
    r = add_row(t, sec, "second resonance", "4–7.5 Hz (oscillator at 5.5 Hz)");
    if (r) {
        right_left_hz(r, c2->second_resonance_hz, 5.5, 5.5, " (config 2)", " vs 5.5 Hz");
        int in = isfinite(c2->second_resonance_hz[0]) && c2->second_resonance_hz[0] >= 4.0 &&
                 c2->second_resonance_hz[0] <= 7.5 && isfinite(c2->second_resonance_hz[1]) &&
                 c2->second_resonance_hz[1] >= 4.0 && c2->second_resonance_hz[1] <= 7.5;
        snprintf(r->note, sizeof r->note, "%s",
                 in ? "Maximum of the smoothed identified |H_b| (±0.3 Hz) in 4–7.5 Hz: inside "
                      "the paper's band; it is the oscillator of eq. 16 (f_res = 5.5 Hz, the "
                      "mechanical model has no mode there)."
                    : "No interior maximum of the smoothed |H_b| in 4–7.5 Hz.");
    }
    r = add_row(t, sec, "wheel-related minima", "15.5 Hz (right), 17.5 Hz (left)");
    if (r) {
        right_left_hz(r, c2->wheel_minimum_hz, 15.5, 17.5, " (config 2)", "");
        snprintf(r->note, sizeof r->note,
                 "Minimum of the identified |H_b| smoothed over ±0.3 Hz (the raw estimate has "
                 "single-bin notches where the coherence dips) in 13–20 Hz. Table 2's front tires "
                 "(k_t 75 000 / 110 000 N/m) put the undamped front-wheel modes at %.2f and "
                 "%.2f Hz (SPEC §9), so the minima sit near those.",
                 res->natural_hz[7], res->natural_hz[8]);
    }
    r = add_row(t, sec, "exciter resonance", "≈ 8.5 Hz");
    if (r) {
        right_left_hz(r, c2->exciter_resonance_hz, 8.5, 8.5, " (config 2)", "");
        snprintf(r->note, sizeof r->note,
                 "Maximum of the identified |H_b| smoothed over ±0.3 Hz in 7.5–10 Hz (n/a: no "
                 "interior maximum). The undamped exciter modes of Table 2 are at %.2f and "
                 "%.2f Hz; in |H| they show as an anti-resonance near 7.9 Hz followed by a "
                 "rise.",
                 res->natural_hz[3], res->natural_hz[4]);
    }
}

static void rows_model(const mrs_reproduce_result *res, table *t)
{
    const char *sec = "Model and load study (Figs. 12–14)";
    char a[64], b[64];
    const mrs_reproduce_load *L = &res->load;
    row *r = add_row(t, sec, "model fit on config 2 (eq. 17), log-|H| error",
                     "“satisfactory” (no number given)");
    if (r) {
        if (!res->fit.available) {
            snprintf(r->mrsusp, sizeof r->mrsusp, "not run: fit.h is not in this build");
            snprintf(r->diff, sizeof r->diff, "n/a");
            snprintf(r->note, sizeof r->note, "The fit step (SPEC §6) is not available.");
        } else if (!res->fit.ran) {
            snprintf(r->mrsusp, sizeof r->mrsusp, "failed or skipped (see the notes)");
            snprintf(r->diff, sizeof r->diff, "n/a");
        } else {
            fmtv(a, sizeof a, "%.4g", res->fit.error_before);
            fmtv(b, sizeof b, "%.4g", res->fit.error_after);
            snprintf(r->mrsusp, sizeof r->mrsusp, "%s → %s (%zu parameters, %zu evaluations)",
                     a, b, res->fit.n_fitted, res->fit.evaluations);
            if (isfinite(res->fit.error_before) && res->fit.error_after > 0)
                snprintf(r->diff, sizeof r->diff, "error cut %.3g-fold",
                         res->fit.error_before / res->fit.error_after);
            else
                snprintf(r->diff, sizeof r->diff, "n/a");
            snprintf(r->note, sizeof r->note,
                     "Here the 'measurement' is the simulated config 2 (Table 2 values), so "
                     "the fit starts from Table 2 with four values put off (c_us ×1.5, k_t_fr "
                     "×0.8, ζ_res ×2, g_res ×1.3) and must find them back; the paper fitted "
                     "its model to the measured car. The fit drives the model with config 2's "
                     "currents and exciter frequencies over the analysis window plus a "
                     "lead-in (not the whole run, to save time).");
        }
    }
    for (size_t k = 0; res->fit.ran && k < res->fit.n_fitted; k++) {
        char q[96];
        snprintf(q, sizeof q, "fitted %s (start → fitted)", res->fit.keys[k]);
        r = add_row(t, sec, q, "(paper: tuned, values in Table 2)");
        if (!r)
            break;
        snprintf(r->mrsusp, sizeof r->mrsusp, "%.5g → %.5g (simulated with %.5g)",
                 res->fit.start[k], res->fit.values[k], res->fit.truth[k]);
        if (isfinite(res->fit.truth[k]) && res->fit.truth[k] != 0)
            snprintf(r->diff, sizeof r->diff, "%+.1f %% from the simulated value",
                     100.0 * (res->fit.values[k] - res->fit.truth[k]) / fabs(res->fit.truth[k]));
        else
            snprintf(r->diff, sizeof r->diff, "n/a");
        snprintf(r->note, sizeof r->note, "%s",
                 close_rel(res->fit.values[k], res->fit.truth[k], 0.05)
                     ? "Recovered within 5 %."
                     : "Not recovered within 5 %: |H| is insensitive to it at this noise "
                       "level, or the evaluation budget of the reproduction run stopped the "
                       "fit early (see fit/summary.json).");
    }
    r = add_row(t, sec, "first resonance, model unloaded", "1.8 Hz");
    if (r) {
        fmtv(a, sizeof a, "%.2f", L->first_res_unloaded[0]);
        fmtv(b, sizeof b, "%.2f", L->first_res_unloaded[1]);
        char c[64], d[64];
        fmtv(c, sizeof c, "%.2f", res->lin_first_res_hz[0]);
        fmtv(d, sizeof d, "%.2f", res->lin_first_res_hz[1]);
        snprintf(r->mrsusp, sizeof r->mrsusp,
                 "experiment %s / %s Hz; linearised model %s / %s Hz (right / left)", a, b, c, d);
        char d1[128], d2[128];
        double e0 = isfinite(L->first_res_unloaded[0]) ? L->first_res_unloaded[0]
                                                        : res->lin_first_res_hz[0];
        double e1 = isfinite(L->first_res_unloaded[1]) ? L->first_res_unloaded[1]
                                                        : res->lin_first_res_hz[1];
        fmtv(d1, sizeof d1, "%+.2f Hz", e0 - 1.8);
        fmtv(d2, sizeof d2, "%+.2f Hz", e1 - 1.8);
        snprintf(r->diff, sizeof r->diff, "%s, %s", d1, d2);
        snprintf(r->note, sizeof r->note,
                 "SPEC §9: with Table 2 as printed the undamped body modes are %.2f Hz (roll), "
                 "%.2f and %.2f Hz (heave/pitch); the paper's 1.8 Hz is not reached by these "
                 "values. The code was not tuned to hit it.",
                 res->natural_hz[0], res->natural_hz[1], res->natural_hz[2]);
    }
    r = add_row(t, sec, "first resonance, model loaded (460 kg)", "1.4 Hz");
    if (r) {
        fmtv(a, sizeof a, "%.2f", L->first_res_loaded[0]);
        fmtv(b, sizeof b, "%.2f", L->first_res_loaded[1]);
        char c[64], d[64];
        fmtv(c, sizeof c, "%.2f", L->lin_first_res_loaded[0]);
        fmtv(d, sizeof d, "%.2f", L->lin_first_res_loaded[1]);
        snprintf(r->mrsusp, sizeof r->mrsusp,
                 "experiment %s / %s Hz; linearised model %s / %s Hz", a, b, c, d);
        char d1[128], d2[128];
        fmtv(d1, sizeof d1, "%+.2f Hz", L->first_res_loaded[0] - 1.4);
        fmtv(d2, sizeof d2, "%+.2f Hz", L->first_res_loaded[1] - 1.4);
        snprintf(r->diff, sizeof r->diff, "%s, %s", d1, d2);
        double ru = L->first_res_unloaded[0], rl = L->first_res_loaded[0];
        if (isfinite(ru) && isfinite(rl))
            snprintf(r->note, sizeof r->note,
                     "Ratio loaded/unloaded %.2f (paper 1.4/1.8 = 0.78; sqrt(300/460) = 0.81 for "
                     "a mass on a spring). The resonance falls with the load as in the paper, "
                     "from a lower start (see the row above).",
                     rl / ru);
        else
            snprintf(r->note, sizeof r->note, "%s",
                     L->available ? "Not found (see the notes)."
                                  : "load_study.h is not in this build.");
    }
    r = add_row(t, sec, "largest phase change, loaded vs unloaded (1.2–25 Hz)",
                "63° (right), 61° (left), at 1.2 Hz");
    if (r) {
        snprintf(r->mrsusp, sizeof r->mrsusp,
                 "experiment %.0f° at %.2f Hz (right), %.0f° at %.2f Hz (left); linear "
                 "%.0f° at %.2f Hz, %.0f° at %.2f Hz",
                 L->max_phase_change_deg[0], L->max_phase_change_hz[0],
                 L->max_phase_change_deg[1], L->max_phase_change_hz[1],
                 L->lin_max_phase_change_deg[0], L->lin_max_phase_change_hz[0],
                 L->lin_max_phase_change_deg[1], L->lin_max_phase_change_hz[1]);
        if (!L->ran)
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
        char d1[128], d2[128];
        fmtv(d1, sizeof d1, "%+.0f°", L->max_phase_change_deg[0] - 63.0);
        fmtv(d2, sizeof d2, "%+.0f°", L->max_phase_change_deg[1] - 61.0);
        snprintf(r->diff, sizeof r->diff, "%s, %s", d1, d2);
        snprintf(r->note, sizeof r->note,
                 "The analysed band excludes the removed harmonic bands and (experiment) bins "
                 "ill-conditioned in either load. The experiment's estimate is noisy near "
                 "anti-resonances, where the coherence drops; the linearised model gives the "
                 "noise-free change. The paper's maximum sits at the band edge 1.2 Hz, below "
                 "its loaded resonance; with this model's lower resonances the largest change "
                 "moves accordingly.");
    }
    r = add_row(t, sec, "phase change at the loaded first resonance", "40° at 1.4 Hz");
    if (r) {
        if (L->ran)
            snprintf(r->mrsusp, sizeof r->mrsusp,
                     "experiment %.0f° (right, at %.2f Hz), %.0f° (left, at %.2f Hz); linear "
                     "%.0f°, %.0f°",
                     L->phase_change_at_loaded_res_deg[0], L->phase_change_at_loaded_res_hz[0],
                     L->phase_change_at_loaded_res_deg[1], L->phase_change_at_loaded_res_hz[1],
                     L->lin_phase_change_at_loaded_res_deg[0],
                     L->lin_phase_change_at_loaded_res_deg[1]);
        else
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
        char d1[128], d2[128];
        fmtv(d1, sizeof d1, "%+.0f°", L->phase_change_at_loaded_res_deg[0] - 40.0);
        fmtv(d2, sizeof d2, "%+.0f°", L->phase_change_at_loaded_res_deg[1] - 40.0);
        snprintf(r->diff, sizeof r->diff, "%s, %s", d1, d2);
        snprintf(r->note, sizeof r->note,
                 "|Δφ| at the usable bin nearest the loaded first resonance of each path.");
    }
    r = add_row(t, sec, "FxLMS condition |Δφ| < 90° everywhere", "met");
    if (r) {
        if (L->ran)
            snprintf(r->mrsusp, sizeof r->mrsusp,
                     "experiment: right %s, left %s; linear: right %s, left %s",
                     L->fxlms_ok[0] ? "met" : "NOT met", L->fxlms_ok[1] ? "met" : "NOT met",
                     L->lin_fxlms_ok[0] ? "met" : "NOT met", L->lin_fxlms_ok[1] ? "met" : "NOT met");
        else
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
        snprintf(r->diff, sizeof r->diff, "%s",
                 !L->ran ? "n/a"
                 : (L->fxlms_ok[0] && L->fxlms_ok[1]) ? "same verdict"
                                                      : "different verdict (experiment)");
        snprintf(r->note, sizeof r->note,
                 "Where the experiment fails but the linear model passes, the violation sits at "
                 "noisy bins near an anti-resonance (low coherence), not in the paths "
                 "themselves.");
    }
    r = add_row(t, sec, "magnitude with passengers", "decreases roughly in proportion to the mass");
    if (r) {
        double mr = L->m_unloaded / L->m_loaded;
        if (L->ran)
            snprintf(r->mrsusp, sizeof r->mrsusp,
                     "median |H_loaded|/|H_unloaded|: experiment %.2f / %.2f, linear %.2f / %.2f "
                     "(mass ratio %.2f)",
                     L->magnitude_ratio[0], L->magnitude_ratio[1], L->lin_magnitude_ratio[0],
                     L->lin_magnitude_ratio[1], mr);
        else
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
        char d1[48];
        fmtv(d1, sizeof d1, "%+.2f", 0.5 * (L->magnitude_ratio[0] + L->magnitude_ratio[1]) - mr);
        snprintf(r->diff, sizeof r->diff, "%s vs the mass ratio", d1);
        snprintf(r->note, sizeof r->note,
                 "Above the body resonance the acceleration per unit force scales as 1/m_s; "
                 "the median over 1.2–25 Hz is close to the mass ratio when that part "
                 "dominates the band.");
    }
}

static void rows_damper(const mrs_reproduce_result *res, table *t)
{
    const char *sec = "Damper (Figs. 4, 8)";
    const mrs_reproduce_damper *D = &res->damper;
    static const char *const paper_sb[3] = {"7–17 Hz", "1–23 Hz", "(not stated)"};
    static const double paper_lo[3] = {7.0, 1.0, NAN}, paper_hi[3] = {17.0, 23.0, NAN};
    for (size_t k = 0; k < 3; k++) {
        char q[96], p[96];
        snprintf(q, sizeof q, "modulation: %.0f Hz current band → force sidebands",
                 k < D->n_bw ? D->bandwidth_hz[k] : (k == 0 ? 5.0 : k == 1 ? 11.0 : 25.0));
        snprintf(p, sizeof p, "%s", paper_sb[k]);
        row *r = add_row(t, sec, q, p);
        if (!r)
            return;
        if (!D->ran_modulation || k >= D->n_bw) {
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
            snprintf(r->diff, sizeof r->diff, "n/a");
            snprintf(r->note, sizeof r->note, "%s",
                     D->available ? "The modulation study did not run (see the notes)."
                                  : "damper.h is not in this build.");
            continue;
        }
        snprintf(r->mrsusp, sizeof r->mrsusp, "%.1f–%.1f Hz", D->sideband_lo_hz[k],
                 D->sideband_hi_hz[k]);
        if (isfinite(paper_lo[k]))
            snprintf(r->diff, sizeof r->diff, "%+.1f / %+.1f Hz", D->sideband_lo_hz[k] - paper_lo[k],
                     D->sideband_hi_hz[k] - paper_hi[k]);
        else
            snprintf(r->diff, sizeof r->diff, "n/a");
        snprintf(r->note, sizeof r->note,
                 "Bouc-Wen damper alone, piston 12 Hz / 1 mm, 0.36/0.15 A (damper.h); the "
                 "sideband is where the random-current force PSD exceeds the constant-current "
                 "one by 10 dB, within 20 dB of its peak. Ideal modulation spreads f0 ± B.");
    }
    row *r = add_row(t, sec, "modulation: odd harmonics dominate", "36 and 60 Hz");
    if (r) {
        if (D->ran_modulation) {
            snprintf(r->mrsusp, sizeof r->mrsusp,
                     "force PSD at 24/36/48/60 Hz: %.3g / %.3g / %.3g / %.3g N²/Hz (25 Hz band)",
                     D->harmonic_psd[1], D->harmonic_psd[2], D->harmonic_psd[3],
                     D->harmonic_psd[4]);
            int odd = D->harmonic_psd[2] > D->harmonic_psd[1] &&
                      D->harmonic_psd[2] > D->harmonic_psd[3] &&
                      D->harmonic_psd[4] > D->harmonic_psd[3];
            snprintf(r->diff, sizeof r->diff, "%s", odd ? "same" : "differs");
            snprintf(r->note, sizeof r->note,
                     "The force-velocity characteristic is odd, so the even harmonics stay "
                     "small.");
        } else {
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
            snprintf(r->diff, sizeof r->diff, "n/a");
        }
    }
    r = add_row(t, sec, "loops grow with frequency at 1.4 A (Fig. 4b)", "yes");
    if (r) {
        if (D->ran_loops && D->n_loops >= 10) {
            snprintf(r->mrsusp, sizeof r->mrsusp,
                     "loop width (Δv at F = 0): %.3f / %.3f / %.3f m/s at 1.5 / 6 / 20 Hz; "
                     "peak force %.0f N at 1.4 A",
                     D->loop_width_velocity[7], D->loop_width_velocity[8],
                     D->loop_width_velocity[9], D->loop_peak_force[6]);
            int grow = D->loop_width_velocity[7] < D->loop_width_velocity[8] &&
                       D->loop_width_velocity[8] < D->loop_width_velocity[9];
            snprintf(r->diff, sizeof r->diff, "%s", grow ? "same" : "differs");
            snprintf(r->note, sizeof r->note, "With s_bw = 1000 (SPEC §3.6).");
        } else {
            snprintf(r->mrsusp, sizeof r->mrsusp, "n/a");
            snprintf(r->diff, sizeof r->diff, "n/a");
        }
    }
}

static void build_table(const mrs_reproduce_result *res, table *t)
{
    rows_forces(res, t);
    rows_correlation(res, t);
    rows_frf(res, t);
    rows_model(res, t);
    rows_damper(res, t);
}

/* ---- figures --------------------------------------------------------------- */

typedef struct figure {
    const char *path;  /* relative to DIR, without extension */
    const char *title;
} figure;

static const figure FIGS[] = {
    {"figures/fig04_loops", "Fig. 4: force–velocity loops of the Bouc–Wen damper model"},
    {"figures/fig07_force",
     "Fig. 7: F_sa,fl (offset removed), constant 0.36 A vs random 0.36/0.15 A: whole "
     "experiment, 50–52 s, 51.6–52 s"},
    {"figures/fig08_modulation", "Fig. 8: modulation — PSDs of current and damper force"},
    {"config2/ident/psd", "Fig. 9: PSDs with the removed harmonic bands (config 2)"},
    {"figures/fig10_coherence", "Fig. 10: multiple coherence per configuration"},
    {"figures/fig11_abs_h", "Fig. 11: |H_r|, |H_l| per configuration"},
    {"fit/fit", "Fig. 12: |H| of config 2 (target), of the start and of the fitted model"},
    {"load_study/magnitude", "Fig. 13: |H| unloaded vs loaded"},
    {"load_study/phase", "Fig. 14: arg H unloaded vs loaded"},
    {"load_study/phase_change", "Phase change loaded − unloaded with the ±90° FxLMS limits"},
};

static void fig_title(const mrs_reproduce_result *res, size_t i, char *buf, size_t cap)
{
    if (!strcmp(FIGS[i].path, "figures/fig07_force"))
        snprintf(buf, cap,
                 "Fig. 7: F_sa,fl (offset removed), constant 0.36 A vs random 0.36/0.15 A: "
                 "(a) whole experiment, (b) %.1f–%.1f s, (c) %.1f–%.1f s",
                 res->fig7_zoom[0], res->fig7_zoom[1], res->fig7_zoom[2], res->fig7_zoom[1]);
    else
        snprintf(buf, cap, "%s", FIGS[i].title);
}

static int file_exists(const char *dir, const char *rel, const char *ext)
{
    char p[4096];
    snprintf(p, sizeof p, "%s/%s%s", dir, rel, ext);
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

/* ---- Markdown -------------------------------------------------------------- */

static void md_cell(FILE *f, const char *s)
{
    for (; *s; s++) {
        if (*s == '|')
            fputs("\\|", f);
        else if (*s == '\n')
            fputc(' ', f);
        else
            fputc(*s, f);
    }
}

static void write_md(FILE *f, const mrs_reproduce_result *res, const table *t, const char *dir,
                     const char *command)
{
    fprintf(f, "# mrsusp reproduction of Krauze (2023)\n\n");
    fprintf(f, "*Identification of Control-Related Signal Path for Semi-Active Vehicle "
               "Suspension with Magnetorheological Dampers* — every experiment of the paper run "
               "on the mrsusp simulator and through the one identification pipeline, with "
               "built-in defaults (Table 1 and 2 parameters, SPEC §3.9).\n\n");
    fprintf(f, "- mode: %s; seed %lu (case k uses seed + k); mrsusp %s\n",
            res->quick ? "**quick** (shortened protocol; numbers are indicative only)"
                       : "full (the paper's protocol)",
            res->seed, mrs_version());
    fprintf(f, "- protocol: fs %.0f Hz; spin-up %.0f s to 15 Hz, %.0f s at 15 Hz, %.0f s down, "
               "%.0f s hold at 12 Hz (from t = %.0f s), %.0f s stop, %.0f s idle; analysis "
               "window %.0f s\n",
            res->fs, res->t_ramp_up, res->t_high, res->t_ramp_down, res->t_hold, res->hold_start,
            res->t_stop, res->t_idle, res->ident_window);
    if (command)
        fprintf(f, "- command: `%s`\n", command);
    fprintf(f, "- wall time: %.1f s\n", res->time_total);
    fprintf(f, "- parameters: [params.cfg](params.cfg); machine-readable numbers: "
               "[summary.json](summary.json)\n\n");

    fprintf(f, "## Side by side with the paper (SPEC §9)\n\n");
    fprintf(f, "Every mrsusp value is computed from this run's results; nothing is tuned to "
               "the paper. *Difference* is mrsusp − paper.\n\n");
    const char *sec = "";
    for (size_t i = 0; i < t->n; i++) {
        const row *r = &t->r[i];
        if (strcmp(sec, r->section) != 0) {
            sec = r->section;
            fprintf(f, "%s**%s**\n\n", i ? "\n" : "", sec);
            fprintf(f, "| quantity | paper | mrsusp | difference | note |\n");
            fprintf(f, "|---|---|---|---|---|\n");
        }
        fputs("| ", f);
        md_cell(f, r->quantity);
        fputs(" | ", f);
        md_cell(f, r->paper);
        fputs(" | ", f);
        md_cell(f, r->mrsusp);
        fputs(" | ", f);
        md_cell(f, r->diff);
        fputs(" | ", f);
        md_cell(f, r->note);
        fputs(" |\n", f);
    }

    fprintf(f, "\n## Experiments\n\n");
    fprintf(f, "| case | current mean/std [A] | achieved fr, fl [A] | seed | window [s] | "
               "r before → after | max xcorr before → after | γ² ≥ 0.9 from | outputs |\n");
    fprintf(f, "|---|---|---|---|---|---|---|---|---|\n");
    for (int k = 0; k < MRS_REPRO_NCASES; k++) {
        const mrs_reproduce_case *c = &res->cases[k];
        char am[2][48], ws[64], cb[48], ca[48], xb[48], xa[48], cf[48];
        for (int b = 0; b < 2; b++) {
            if (isfinite(c->achieved_mean[b]) && isfinite(c->achieved_std[b]))
                snprintf(am[b], sizeof am[b], "%.3f/%.3f", c->achieved_mean[b], c->achieved_std[b]);
            else
                snprintf(am[b], sizeof am[b], "n/a");
        }
        if (isfinite(c->window_start) && isfinite(c->window_length))
            snprintf(ws, sizeof ws, "%.1f–%.1f", c->window_start,
                     c->window_start + c->window_length);
        else
            snprintf(ws, sizeof ws, "n/a");
        fmtv(cb, sizeof cb, "%.2f", c->corr_before);
        fmtv(ca, sizeof ca, "%.2f", c->corr_after);
        fmtv(xb, sizeof xb, "%.2f", c->xcorr_before);
        fmtv(xa, sizeof xa, "%.2f", c->xcorr_after);
        fmtv(cf, sizeof cf, "%.2f Hz", c->coherence_from_dips_hz);
        fprintf(f, "| %s | %.2f / %.2f | %s, %s | %lu | %s | %s → %s | %s → %s | %s | ", c->name,
                c->current_mean, c->current_std, am[0], am[1], c->seed, ws, cb, ca, xb, xa, cf);
        if (file_exists(dir, c->name, "/recording.mat"))
            fprintf(f, "[recording](%s/recording.mat), ", c->name);
        if (file_exists(dir, c->name, "/ident/frf.csv"))
            fprintf(f, "[frf.csv](%s/ident/frf.csv), [summary](%s/ident/summary.json)", c->name,
                    c->name);
        fprintf(f, " |\n");
    }
    fprintf(f, "\nThe constant-current case is the Fig. 7 comparison; the paper does not "
               "identify it (its damper forces carry almost nothing but road harmonics, so its "
               "paths are not meaningful).\n");

    if (res->natural_ok) {
        fprintf(f, "\nNatural frequencies of the undamped linear model of Table 2 (SPEC §9): ");
        for (int k = 0; k < 9; k++)
            fprintf(f, "%s%.2f", k ? ", " : "", res->natural_hz[k]);
        fprintf(f, " Hz.\n");
    }
    if (res->fit.ran && res->fit.n_fitted) {
        fprintf(f, "\nFitted parameters (config 2): ");
        for (size_t k = 0; k < res->fit.n_fitted; k++)
            fprintf(f, "%s%s = %.5g (start %.5g)", k ? ", " : "", res->fit.keys[k],
                    res->fit.values[k], res->fit.start[k]);
        fprintf(f, ".\n");
    }

    fprintf(f, "\n## Figures\n\n");
    size_t nfig = sizeof FIGS / sizeof FIGS[0];
    for (size_t i = 0; i < nfig; i++) {
        if (!file_exists(dir, FIGS[i].path, ".png"))
            continue;
        char title[256];
        fig_title(res, i, title, sizeof title);
        fprintf(f, "### %s\n\n![%s](%s.png)\n\n", title, title, FIGS[i].path);
        if (file_exists(dir, FIGS[i].path, ".svg"))
            fprintf(f, "[SVG](%s.svg) · ", FIGS[i].path);
        fprintf(f, "[data](%s.csv) · [gnuplot script](%s.gp)\n\n", FIGS[i].path, FIGS[i].path);
    }
    fprintf(f, "Per-case figures (Bode, coherence, PSD) are in each `<case>/ident/` folder.\n");

    fprintf(f, "\n## Notes\n\n");
    if (!res->n_notes)
        fprintf(f, "None.\n");
    for (size_t i = 0; i < res->n_notes; i++)
        fprintf(f, "- %s\n", res->notes[i]);
}

/* ---- HTML ------------------------------------------------------------------ */

static void html_text(FILE *f, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '&': fputs("&amp;", f); break;
        case '"': fputs("&quot;", f); break;
        default: fputc(*s, f);
        }
    }
}

static void write_html(FILE *f, const mrs_reproduce_result *res, const table *t, const char *dir)
{
    fputs("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
          "<title>mrsusp reproduction of Krauze (2023)</title>\n<style>body{font-family:sans-"
          "serif;max-width:1200px;margin:auto;padding:1em}table{border-collapse:collapse;"
          "font-size:90%}td,th{border:1px solid #bbb;padding:4px;vertical-align:top}"
          "th{background:#eee}img{max-width:100%}</style></head><body>\n", f);
    fputs("<h1>mrsusp reproduction of Krauze (2023)</h1>\n", f);
    fprintf(f, "<p>Mode: %s; seed %lu; wall time %.1f s. See also <a href=\"report.md\">"
               "report.md</a> and <a href=\"summary.json\">summary.json</a>.</p>\n",
            res->quick ? "quick (shortened protocol)" : "full", res->seed, res->time_total);
    fputs("<h2>Side by side with the paper (SPEC §9)</h2>\n<table>\n<tr><th>quantity</th>"
          "<th>paper</th><th>mrsusp</th><th>difference</th><th>note</th></tr>\n", f);
    const char *sec = "";
    for (size_t i = 0; i < t->n; i++) {
        const row *r = &t->r[i];
        if (strcmp(sec, r->section) != 0) {
            sec = r->section;
            fputs("<tr><th colspan=\"5\">", f);
            html_text(f, sec);
            fputs("</th></tr>\n", f);
        }
        const char *cells[5] = {r->quantity, r->paper, r->mrsusp, r->diff, r->note};
        fputs("<tr>", f);
        for (int c = 0; c < 5; c++) {
            fputs("<td>", f);
            html_text(f, cells[c]);
            fputs("</td>", f);
        }
        fputs("</tr>\n", f);
    }
    fputs("</table>\n<h2>Figures</h2>\n", f);
    size_t nfig = sizeof FIGS / sizeof FIGS[0];
    for (size_t i = 0; i < nfig; i++) {
        if (!file_exists(dir, FIGS[i].path, ".png"))
            continue;
        char title[256];
        fig_title(res, i, title, sizeof title);
        fputs("<h3>", f);
        html_text(f, title);
        fprintf(f, "</h3>\n<p><img src=\"%s.png\" alt=\"", FIGS[i].path);
        html_text(f, title);
        fprintf(f, "\"></p><p><a href=\"%s.svg\">SVG</a> · <a href=\"%s.csv\">data</a></p>\n",
                FIGS[i].path, FIGS[i].path);
    }
    fputs("<h2>Notes</h2>\n<ul>\n", f);
    for (size_t i = 0; i < res->n_notes; i++) {
        fputs("<li>", f);
        html_text(f, res->notes[i]);
        fputs("</li>\n", f);
    }
    fputs("</ul>\n</body></html>\n", f);
}

/* ---- summary.json ---------------------------------------------------------- */

/* Fills @p b (initialised by the caller); a failure stays in b->status and
 * comes out of mrs_json_builder_write. */
static void build_json(mrs_json_builder *b, const mrs_reproduce_result *res, const table *t,
                       const char *command)
{
    cJSON *root = b->root;
    mrs_json_str(b, root, "mrsusp_version", mrs_version());
    if (command)
        mrs_json_str(b, root, "command", command);
    mrs_json_bool(b, root, "quick", res->quick);
    mrs_json_num(b, root, "seed", (double)res->seed);
    mrs_json_num(b, root, "time_total_s", res->time_total);
    cJSON *pr = mrs_json_obj(b, root, "protocol");
    if (pr) {
        mrs_json_num(b, pr, "fs_hz", res->fs);
        mrs_json_num(b, pr, "t_ramp_up_s", res->t_ramp_up);
        mrs_json_num(b, pr, "t_high_s", res->t_high);
        mrs_json_num(b, pr, "t_ramp_down_s", res->t_ramp_down);
        mrs_json_num(b, pr, "t_hold_s", res->t_hold);
        mrs_json_num(b, pr, "hold_start_s", res->hold_start);
        mrs_json_num(b, pr, "t_stop_s", res->t_stop);
        mrs_json_num(b, pr, "t_idle_s", res->t_idle);
        mrs_json_num(b, pr, "analysis_window_s", res->ident_window);
        mrs_json_num(b, pr, "sync_dip_hz", res->sync_dip);
        mrs_json_num(b, pr, "sync_period_s", res->sync_period);
        mrs_json_nums(b, pr, "fig7_zoom_s", res->fig7_zoom, 3);
    }
    cJSON *cases = mrs_json_arr(b, root, "cases");
    for (int k = 0; k < MRS_REPRO_NCASES && cases; k++) {
        const mrs_reproduce_case *c = &res->cases[k];
        cJSON *o = mrs_json_obj(b, cases, NULL);
        if (!o)
            break;
        mrs_json_str(b, o, "name", c->name);
        mrs_json_num(b, o, "current_mean_a", c->current_mean);
        mrs_json_num(b, o, "current_std_a", c->current_std);
        mrs_json_num(b, o, "seed", (double)c->seed);
        mrs_json_nums(b, o, "achieved_mean_a", c->achieved_mean, 2);
        mrs_json_nums(b, o, "achieved_std_a", c->achieved_std, 2);
        double cl[2] = {(double)c->clamped[0], (double)c->clamped[1]};
        mrs_json_nums(b, o, "clamped_samples", cl, 2);
        mrs_json_bool(b, o, "simulated", c->simulated);
        mrs_json_bool(b, o, "identified", c->identified);
        mrs_json_num(b, o, "window_start_s", c->window_start);
        mrs_json_num(b, o, "window_length_s", c->window_length);
        cJSON *co = mrs_json_obj(b, o, "correlation");
        if (co) {
            mrs_json_num(b, co, "coefficient_before", c->corr_before);
            mrs_json_num(b, co, "coefficient_after", c->corr_after);
            mrs_json_num(b, co, "max_normalised_xcorr_before", c->xcorr_before);
            mrs_json_num(b, co, "max_normalised_xcorr_after", c->xcorr_after);
            mrs_json_num(b, co, "max_normalised_xcorr_after_lag_s", c->xcorr_lag_after_s);
        }
        cJSON *ch = mrs_json_obj(b, o, "coherence");
        if (ch) {
            mrs_json_num(b, ch, "above_0_9_from_hz", c->coherence_from_dips_hz);
            mrs_json_num(b, ch, "above_0_9_from_hz_strict", c->coherence_from_hz);
            double dl[16];
            size_t nd = c->n_dips < 8 ? c->n_dips : 8;
            for (size_t i = 0; i < nd; i++) {
                dl[2 * i] = c->dip_lo[i];
                dl[2 * i + 1] = c->dip_hi[i];
            }
            mrs_json_nums(b, ch, "dips_below_0_9_hz_lo_hi", dl, 2 * nd);
            mrs_json_num(b, ch, "fraction_above_0_9_2_25hz", c->coherence_frac_2_25);
            mrs_json_num(b, ch, "mean_2_25hz", c->coherence_mean_2_25);
            mrs_json_num(b, ch, "min_2_25hz", c->coherence_min);
            mrs_json_num(b, ch, "min_at_hz", c->coherence_min_hz);
        }
        cJSON *h = mrs_json_obj(b, o, "paths");
        if (h) {
            mrs_json_nums(b, h, "peak_abs_h", c->peak_abs_h, 2);
            mrs_json_nums(b, h, "peak_abs_h_hz", c->peak_abs_h_hz, 2);
            mrs_json_nums(b, h, "first_resonance_hz", c->first_resonance_hz, 2);
            mrs_json_nums(b, h, "second_resonance_hz", c->second_resonance_hz, 2);
            mrs_json_nums(b, h, "exciter_resonance_hz", c->exciter_resonance_hz, 2);
            mrs_json_nums(b, h, "wheel_minimum_hz", c->wheel_minimum_hz, 2);
        }
        cJSON *fo = mrs_json_obj(b, o, "force_F_sa_fl");
        if (fo) {
            mrs_json_num(b, fo, "hold_amplitude_n", c->force_hold_amplitude);
            mrs_json_num(b, fo, "hold_half_peak_to_peak_n", c->force_hold_p2p_half);
            mrs_json_num(b, fo, "startup_peak_n", c->force_startup_peak);
            mrs_json_num(b, fo, "stop_peak_n", c->force_stop_peak);
        }
        mrs_json_nums(b, o, "f_exc_mean_hold_hz", c->f_exc_mean_hold, 2);
        mrs_json_num(b, o, "time_sim_s", c->time_sim);
        mrs_json_num(b, o, "time_ident_s", c->time_ident);
    }
    if (res->natural_ok)
        mrs_json_nums(b, root, "natural_frequencies_undamped_hz", res->natural_hz, 9);
    mrs_json_nums(b, root, "linear_first_resonance_hz", res->lin_first_res_hz, 2);
    cJSON *fit = mrs_json_obj(b, root, "fit");
    if (fit) {
        mrs_json_bool(b, fit, "available", res->fit.available);
        mrs_json_bool(b, fit, "ran", res->fit.ran);
        mrs_json_num(b, fit, "error_before", res->fit.error_before);
        mrs_json_num(b, fit, "error_after", res->fit.error_after);
        cJSON *fv = mrs_json_obj(b, fit, "fitted");
        for (size_t k = 0; fv && k < res->fit.n_fitted; k++)
            mrs_json_num(b, fv, res->fit.keys[k], res->fit.values[k]);
        mrs_json_num(b, fit, "time_s", res->fit.time);
    }
    const mrs_reproduce_load *L = &res->load;
    cJSON *ld = mrs_json_obj(b, root, "load_study");
    if (ld) {
        mrs_json_bool(b, ld, "available", L->available);
        mrs_json_bool(b, ld, "ran", L->ran);
        mrs_json_num(b, ld, "m_unloaded_kg", L->m_unloaded);
        mrs_json_num(b, ld, "m_loaded_kg", L->m_loaded);
        cJSON *e = mrs_json_obj(b, ld, "experiment");
        if (e) {
            mrs_json_nums(b, e, "first_resonance_unloaded_hz", L->first_res_unloaded, 2);
            mrs_json_nums(b, e, "first_resonance_loaded_hz", L->first_res_loaded, 2);
            mrs_json_nums(b, e, "magnitude_ratio", L->magnitude_ratio, 2);
            mrs_json_nums(b, e, "max_abs_phase_change_deg", L->max_phase_change_deg, 2);
            mrs_json_nums(b, e, "max_abs_phase_change_at_hz", L->max_phase_change_hz, 2);
            mrs_json_nums(b, e, "phase_change_at_loaded_resonance_deg",
                 L->phase_change_at_loaded_res_deg, 2);
            double ok[2] = {L->fxlms_ok[0], L->fxlms_ok[1]};
            mrs_json_nums(b, e, "fxlms_condition_met", ok, 2);
        }
        cJSON *l = mrs_json_obj(b, ld, "linear");
        if (l) {
            mrs_json_nums(b, l, "first_resonance_unloaded_hz", L->lin_first_res_unloaded, 2);
            mrs_json_nums(b, l, "first_resonance_loaded_hz", L->lin_first_res_loaded, 2);
            mrs_json_nums(b, l, "magnitude_ratio", L->lin_magnitude_ratio, 2);
            mrs_json_nums(b, l, "max_abs_phase_change_deg", L->lin_max_phase_change_deg, 2);
            mrs_json_nums(b, l, "max_abs_phase_change_at_hz", L->lin_max_phase_change_hz, 2);
            mrs_json_nums(b, l, "phase_change_at_loaded_resonance_deg",
                 L->lin_phase_change_at_loaded_res_deg, 2);
            double ok[2] = {L->lin_fxlms_ok[0], L->lin_fxlms_ok[1]};
            mrs_json_nums(b, l, "fxlms_condition_met", ok, 2);
        }
        mrs_json_num(b, ld, "time_s", L->time);
    }
    const mrs_reproduce_damper *D = &res->damper;
    cJSON *dm = mrs_json_obj(b, root, "damper");
    if (dm) {
        mrs_json_bool(b, dm, "available", D->available);
        mrs_json_bool(b, dm, "loops_ran", D->ran_loops);
        mrs_json_bool(b, dm, "modulation_ran", D->ran_modulation);
        mrs_json_nums(b, dm, "loop_frequency_hz", D->loop_frequency, D->n_loops);
        mrs_json_nums(b, dm, "loop_amplitude_m", D->loop_amplitude, D->n_loops);
        mrs_json_nums(b, dm, "loop_current_a", D->loop_current, D->n_loops);
        mrs_json_nums(b, dm, "loop_peak_force_n", D->loop_peak_force, D->n_loops);
        mrs_json_nums(b, dm, "loop_width_velocity_m_s", D->loop_width_velocity, D->n_loops);
        mrs_json_nums(b, dm, "modulation_bandwidth_hz", D->bandwidth_hz, D->n_bw);
        mrs_json_nums(b, dm, "sideband_lo_hz", D->sideband_lo_hz, D->n_bw);
        mrs_json_nums(b, dm, "sideband_hi_hz", D->sideband_hi_hz, D->n_bw);
        mrs_json_nums(b, dm, "harmonic_hz", D->harmonic_hz, 5);
        mrs_json_nums(b, dm, "harmonic_psd_random_n2_hz", D->harmonic_psd, 5);
        mrs_json_nums(b, dm, "harmonic_psd_constant_n2_hz", D->harmonic_psd_const, 5);
        mrs_json_num(b, dm, "time_s", D->time);
    }
    cJSON *tab = mrs_json_arr(b, root, "table");
    for (size_t i = 0; i < t->n && tab; i++) {
        cJSON *o = mrs_json_obj(b, tab, NULL);
        if (!o)
            break;
        mrs_json_str(b, o, "section", t->r[i].section);
        mrs_json_str(b, o, "quantity", t->r[i].quantity);
        mrs_json_str(b, o, "paper", t->r[i].paper);
        mrs_json_str(b, o, "mrsusp", t->r[i].mrsusp);
        mrs_json_str(b, o, "difference", t->r[i].diff);
        mrs_json_str(b, o, "note", t->r[i].note);
    }
    cJSON *notes = mrs_json_arr(b, root, "notes");
    for (size_t i = 0; i < res->n_notes && notes; i++)
        mrs_json_str(b, notes, NULL, res->notes[i]);
}

/* ---- entry ----------------------------------------------------------------- */

typedef void (*writer_fn)(FILE *f, const mrs_reproduce_result *res, const table *t,
                          const char *dir, const char *command);

static void write_html_adapter(FILE *f, const mrs_reproduce_result *res, const table *t,
                               const char *dir, const char *command)
{
    (void)command;
    write_html(f, res, t, dir);
}

static mrs_status write_text(const char *dir, const char *name, writer_fn fn,
                             const mrs_reproduce_result *res, const table *t, const char *command,
                             mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    fn(mrs_atomic_file_stream(af), res, t, dir, command);
    mrs_status st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

mrs_status mrs_reproduce_write_report(const mrs_reproduce_result *res, const char *dir,
                                      const char *command, mrs_error *err)
{
    if (!res || !dir || !*dir)
        return mrs_error_set(err, MRS_EINVAL, "reproduce report: NULL result or folder");
    table t = {mrs_calloc(MAX_ROWS, sizeof(row)), 0};
    if (!t.r)
        return mrs_error_set(err, MRS_ENOMEM, "reproduce report: out of memory");
    build_table(res, &t);
    mrs_status st = write_text(dir, "report.md", write_md, res, &t, command, err);
    if (!st)
        st = write_text(dir, "report.html", write_html_adapter, res, &t, command, err);
    if (!st) {
        mrs_json_builder b;
        mrs_json_builder_init(&b);
        build_json(&b, res, &t, command);
        char path[4096];
        snprintf(path, sizeof path, "%s/summary.json", dir);
        st = mrs_json_builder_write(&b, path, err);
        mrs_json_builder_free(&b);
    }
    mrs_free(t.r);
    return st;
}
