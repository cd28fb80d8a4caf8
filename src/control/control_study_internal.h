/* Private to the control module: the steps of the control study. */
#ifndef MRS_CONTROL_STUDY_INTERNAL_H
#define MRS_CONTROL_STUDY_INTERNAL_H

#include "control_road.h"
#include "mrsusp/control_study.h"

typedef struct ctl_study {
    const mrs_params *p;
    const mrs_control_study_options *o;
    const char *dir;
    mrs_control_study_result *r;
    mrs_controller_config cc;  /* the design: models filled in by ctl_study_models */
    mrs_control_loop_options lo;
    double passive_wk_at_min;  /* Wk RMS of the passive run at i_min (reductions) */
    double loaded_wk_at_min;
} ctl_study;

typedef int (*ctl_wanted_fn)(const mrs_control_study_options *o, const char *name);

/* Free an entry's arrays and zero it. */
void ctl_entry_free(mrs_control_entry *e);

/* 1. the paths: identified (DIR/identification/) or read */
mrs_status ctl_study_paths(ctl_study *s, mrs_error *err);
/* 2. the models and their errors against the linearised vehicle */
mrs_status ctl_study_models(ctl_study *s, mrs_error *err);
/* 3. every law on the scenario */
mrs_status ctl_study_laws(ctl_study *s, ctl_wanted_fn wanted, mrs_error *err);
/* 4. the loaded car, the delayed model, the linearised car */
mrs_status ctl_study_robustness(ctl_study *s, ctl_wanted_fn wanted, mrs_error *err);

#endif
