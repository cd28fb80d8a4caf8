/* The pieces of a reproduction run shared by reproduce.c (the options, the
 * experiments and the run's order), reproduce_analysis.c (the experiments'
 * numbers and figures), reproduce_steps.c (the fit, the load study, the
 * damper figures) and reproduce_control.c (beyond the paper: closed loop).
 * Private to the report module. */
#ifndef MRSUSP_REPRODUCE_INTERNAL_H
#define MRSUSP_REPRODUCE_INTERNAL_H

#include <stddef.h>

#include "mrsusp/ident.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"
#include "mrsusp/reproduce.h"
#include "mrsusp/sim.h"
#include "report_internal.h"

/* ---- the run's frame (reproduce.c) ---------------------------------------- */

/* Progress over the whole run: each step has a weight. */
typedef struct progress {
    const mrs_reproduce_options *o;
    double done;   /* weight done before the current step */
    double weight; /* weight of the current step */
    double total;
    const char *step;
    int stopped;   /* the callback asked to stop */
} progress;

/* Report @p frac of the current step; 1 when the run is to stop. */
int repro_progress_report(progress *pg, double frac);
/* mrs_progress callback (user: a progress) mapping a callee's fraction into the step. */
int repro_progress_cb(const mrs_progress_info *info, void *user);
void repro_progress_begin(progress *pg, const char *step, double weight);
void repro_progress_end(progress *pg);

/* The simulator configuration and pipeline settings of the paper (or of the
 * quick chain), and the output options of the steps' own writers. */
void repro_base_config(const mrs_reproduce_options *o, mrs_sim_config *cfg);
void repro_ident_settings(const mrs_reproduce_options *o, mrs_ident_settings *s);
void repro_step_output(const mrs_reproduce_options *o, mrs_output_options *oo);
/* Fig. 7's zoom windows in the hold: (b) start, end, (c) start [s]. */
void repro_fig7_windows(const mrs_sim_config *cfg, double hold_start, double out[3]);
/* DIR/name made (mkdir -p) into @p out. */
mrs_status repro_sub_dir(char *out, size_t cap, const char *dir, const char *name,
                         mrs_error *err);

/* ---- the experiments' numbers and figures (reproduce_analysis.c) ----------- */

/* FRF data kept for the overlay figures (Figs. 10, 11). */
typedef struct frf_keep {
    size_t nf;
    double *f;
    double *absH[2];
    double *coh;
    double *bands; /* pairs f_lo, f_hi of removed bands below 30 Hz */
    size_t nbands;
} frf_keep;

/* Fig. 7 data of one case: F_sa_fl minus its static value. */
typedef struct force_keep {
    size_t n_env;      /* envelope points (2 per block) */
    double *t_env, *F_env;
    size_t n_b, n_c;   /* zoom windows at full rate */
    double *t_b, *F_b, *t_c, *F_c;
} force_keep;

void repro_frf_keep_free(frf_keep *k);
void repro_force_keep_free(force_keep *k);
/* The SPEC §9 numbers of one identification into @p c (MRS_ENOMEM). */
mrs_status repro_analyse_ident(const mrs_ident_result *r, repro_case *c, mrs_error *err);
/* The identified |H| and γ² up to 30 Hz for Figs. 10, 11. */
mrs_status repro_keep_frf(const mrs_ident_result *r, frf_keep *k, mrs_error *err);
/* The Fig. 7 numbers of a case (and, with @p keep, its figure data). */
mrs_status repro_analyse_force(const mrs_recording *rec, const mrs_sim_config *cfg,
                               const mrs_reproduce_result *res, repro_case *c,
                               force_keep *keep, mrs_error *err);
/* DIR/figures/fig07_force (constant @p kc vs random @p kr), fig10_coherence
 * and fig11_abs_h (configurations 1–4 of @p keep). */
mrs_status repro_fig07(const mrs_reproduce_options *o, const char *figdir,
                       const force_keep *kc, const force_keep *kr, mrs_error *err);
mrs_status repro_fig10_11(const mrs_reproduce_options *o, const char *figdir,
                          const mrs_reproduce_result *res, const frf_keep *keep,
                          mrs_error *err);
/* Natural frequencies and the linearised paths' first resonances (SPEC §9). */
void repro_linear_reference(const mrs_params *p, mrs_reproduce_result *res);

/* ---- the optional steps (reproduce_steps.c) -------------------------------- */

/* Each records its numbers in @p res, or a note when it fails. */
void repro_step_fit(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                    const mrs_recording *rec, mrs_reproduce_result *res, progress *pg);
void repro_step_load_study(const mrs_params *p, const mrs_reproduce_options *o,
                           const char *dir, mrs_reproduce_result *res, progress *pg);
void repro_step_damper(const mrs_params *p, const mrs_reproduce_options *o, const char *figdir,
                       mrs_reproduce_result *res, progress *pg);
/* reproduce_control.c: config 2's paths (DIR/config2/ident/frf.csv) in closed loop */
void repro_step_control(const mrs_params *p, const mrs_reproduce_options *o, const char *dir,
                        mrs_reproduce_result *res, progress *pg);

#endif
