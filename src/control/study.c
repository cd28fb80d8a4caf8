/* From a recording to working controllers (control_study.h, SPEC §10): the
 * paths, their models, every law in closed loop, and the robustness runs. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "control_study_internal.h"
#include "mrsusp/alloc.h"

void mrs_control_study_options_default(mrs_control_study_options *o)
{
    memset(o, 0, sizeof *o);
    mrs_sim_config_default(&o->ident_sim);
    mrs_ident_settings_default(&o->ident);
    mrs_spath_options_default(&o->spath);
    mrs_control_scenario_default(&o->scenario);
    mrs_controller_config_default(&o->controller);
    /* the semi-active FxLMS: a tenth of the active step and ten times the
     * leakage — the leak is its anti-windup, the weights otherwise grow
     * towards forces the damper cannot give (the clipped part of the request
     * never shows in the error) */
    o->controller.mu = 0.002;
    o->controller.leakage = 1e-3;
    mrs_control_loop_options_default(&o->loop);
    o->passive_step = 0.1;
    o->loaded_mass = 460.0;
    o->delayed_samples = 0;
    o->linear_duration = 30.0;
    o->record_fs = 2000.0;
}

void ctl_entry_free(mrs_control_entry *e)
{
    mrs_free(e->running_rms);
    mrs_free(e->psd_f);
    mrs_free(e->psd);
    mrs_free(e->i_zoom[0]);
    mrs_free(e->i_zoom[1]);
    mrs_free(e->weights);
    memset(e, 0, sizeof *e);
}

void mrs_control_study_result_free(mrs_control_study_result *r)
{
    if (!r)
        return;
    mrs_frf_free(r->frf);
    for (int b = 0; b < 2; b++) {
        mrs_spath_fit_report_free(&r->reports[b]);
        mrs_spath_errors_free(&r->vs_linear[b]);
    }
    for (size_t k = 0; k < r->n_entries; k++)
        ctl_entry_free(&r->entries[k]);
    mrs_free(r);
}

mrs_status mrs_control_study_options_validate(const mrs_params *p,
                                              const mrs_control_study_options *o,
                                              mrs_error *err)
{
    mrs_control_study_options def;
    if (!o) {
        mrs_control_study_options_default(&def);
        o = &def;
    }
    if (!p)
        return mrs_error_set(err, MRS_EINVAL, "control study: NULL parameters");
    mrs_status st = mrs_params_validate(p, err);
    if (st)
        return st;
    if (!(o->passive_step > 0.0 && o->passive_step <= 1.4))
        return mrs_error_set(err, MRS_EINVAL, "passive_step: %g A outside (0, 1.4]",
                             o->passive_step);
    if (!(o->loaded_mass >= 0.0 && o->loaded_mass <= 1e5))
        return mrs_error_set(err, MRS_EINVAL, "loaded_mass: %g kg outside [0, 1e5]",
                             o->loaded_mass);
    if (!(o->linear_duration == 0.0 ||
          (o->linear_duration >= 1.0 && o->linear_duration <= 600.0)))
        return mrs_error_set(err, MRS_EINVAL, "linear_duration: %g s: 0 or in [1, 600]",
                             o->linear_duration);
    if (!(o->record_fs >= 0.0))
        return mrs_error_set(err, MRS_EINVAL, "record_fs: %g Hz must be >= 0", o->record_fs);
    if (o->record_fs > 0.0) {
        const double q = o->scenario.sim.fs / o->record_fs;
        if (!(q >= 1.0 && fabs(q - round(q)) < 1e-9 * q))
            return mrs_error_set(err, MRS_EINVAL,
                                 "record_fs: %g Hz does not divide the plant rate %g Hz",
                                 o->record_fs, o->scenario.sim.fs);
    }
    if (!o->frf_path) {
        st = mrs_sim_config_validate(&o->ident_sim, p, err);
        if (st)
            return mrs_error_prefix(err, "ident_sim.");
    }
    st = mrs_ident_settings_validate(&o->ident, err);
    if (st)
        return mrs_error_prefix(err, "ident.");
    st = ctl_scenario_validate(&o->scenario, err);
    if (st)
        return st;
    /* the loop's windows against the scenario here, before the
     * identification runs (found by the first loop, it cost the whole
     * identification's time) */
    if (!(o->loop.running_window > 0.0 && o->loop.running_window < o->scenario.duration))
        return mrs_error_set(err, MRS_EINVAL,
                             "duration: %g s must exceed the running RMS window of %g s",
                             o->scenario.duration, o->loop.running_window);
    if (!(o->loop.eval_start < o->scenario.duration))
        return mrs_error_set(err, MRS_EINVAL,
                             "duration: %g s must exceed the start of the evaluation, %g s",
                             o->scenario.duration, o->loop.eval_start);
    mrs_controller_config cc = o->controller;
    cc.fs = o->spath.fs; /* the laws run at the models' rate */
    st = mrs_controller_config_validate(&cc, err);
    if (st)
        return st;
    /* the controller names: a list that names none would run nothing */
    const char *s = o->controllers;
    if (s && !s[strspn(s, ", ")])
        return mrs_error_set(err, MRS_EINVAL,
                             "controllers: '%s' names no controller (leave it out to run them "
                             "all)",
                             s);
    while (s && *s) {
        const char *e = strchr(s, ',');
        const size_t len = e ? (size_t)(e - s) : strlen(s);
        char name[64];
        if (len && len < sizeof name) {
            memcpy(name, s, len);
            name[len] = '\0';
            if (!mrs_controller_lookup(name))
                return mrs_error_set(err, MRS_EINVAL,
                                     "controllers: unknown controller '%s' (passive, "
                                     "skyhook_onoff, skyhook, groundhook, add, fxlms, "
                                     "fxlms_broadband)",
                                     name);
        } else if (len) {
            return mrs_error_set(err, MRS_EINVAL, "controllers: unknown controller '%.*s'",
                                 (int)len, s);
        }
        s = e ? e + 1 : NULL;
    }
    return MRS_OK;
}

/* Whether @p name is to run. */
static int wanted(const mrs_control_study_options *o, const char *name)
{
    if (!o->controllers)
        return 1;
    const size_t n = strlen(name);
    for (const char *s = o->controllers; s && *s;) {
        const char *e = strchr(s, ',');
        const size_t len = e ? (size_t)(e - s) : strlen(s);
        if (len == n && strncmp(s, name, n) == 0)
            return 1;
        s = e ? e + 1 : NULL;
    }
    return 0;
}

/* The road fundamental the narrowband FxLMS follows and the wrong model's
 * delay is measured at: the hold's mean frequency; NaN without one. */
static double fundamental(const mrs_control_scenario *sc)
{
    if (sc->kind == MRS_SCENARIO_HOLD)
        return mrs_sim_config_hold_mean(&sc->sim);
    if (sc->kind == MRS_SCENARIO_SWEEP)
        return 0.5 * (sc->sweep_f0 + sc->sweep_f1);
    return NAN;
}

mrs_status mrs_control_study_run(const mrs_params *p, const mrs_control_study_options *o,
                                 const char *dir, mrs_control_study_result **out,
                                 mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (out)
        *out = NULL;
    if (!p || !dir || !out)
        return mrs_error_set(err, MRS_EINVAL, "control study: NULL argument");
    mrs_control_study_options od;
    if (!o) {
        mrs_control_study_options_default(&od);
        o = &od;
    }
    mrs_status st = mrs_control_study_options_validate(p, o, err);
    if (st)
        return st;
    mrs_control_study_result *r = mrs_calloc(1, sizeof *r);
    if (!r)
        return mrs_error_set(err, MRS_ENOMEM, "control study: out of memory");
    const double t0 = mrs_clock_seconds();
    ctl_study job;
    memset(&job, 0, sizeof job);
    job.p = p;
    job.o = o;
    job.dir = dir;
    job.r = r;
    r->scenario = o->scenario;
    r->f0_hz = fundamental(&o->scenario);
    job.cc = o->controller;
    job.cc.fs = o->spath.fs;
    job.lo = o->loop;
    job.lo.record = 1;
    st = ctl_study_paths(&job, err);
    if (!st)
        st = ctl_study_models(&job, err);
    if (!st)
        st = ctl_study_laws(&job, wanted, err);
    if (!st)
        st = ctl_study_robustness(&job, wanted, err);
    r->time_s = mrs_clock_seconds() - t0;
    if (st) {
        mrs_control_study_result_free(r);
        return st;
    }
    *out = r;
    return MRS_OK;
}
