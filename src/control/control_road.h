/* Private: the exciter motion of a closed-loop scenario. */
#ifndef MRS_CONTROL_ROAD_H
#define MRS_CONTROL_ROAD_H

#include "mrsusp/control.h"

/* n samples at the plant rate. given = 0: a[j] = exciter frequency [Hz] (eq.
 * 1 drives the exciters); given = 1: a[j] = z_r [m], b[j] = ż_r [m/s]. */
typedef struct ctl_road {
    size_t n;
    int given;
    double *a[2], *b[2];
} ctl_road;

mrs_status ctl_scenario_validate(const mrs_control_scenario *s, mrs_error *err);
mrs_status ctl_scenario_road(const mrs_control_scenario *s, ctl_road *road, mrs_error *err);
void ctl_road_free(ctl_road *road);

#endif
