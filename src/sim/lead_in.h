/* The lead-in of a given road (sim.h, mrs_sim_config.lead_in): the road's
 * start continued backwards as a sinusoid and raised from rest. Private to
 * the sim module. */
#ifndef MRSUSP_SIM_LEAD_IN_H
#define MRSUSP_SIM_LEAD_IN_H

#include <stddef.h>

typedef struct sim_lead_in {
    double c, a, b; /* z ≈ c + a cos φ + b sin φ near the start [m] */
    double w;       /* φ = w t [rad/s]; 0: no oscillation found (a = b = 0) */
    double T;       /* lead-in length [s] */
} sim_lead_in;

/* Fit the start of @p z (n samples at fs; @p f its frequencies [Hz] or NULL:
 * from the zero crossings) for a lead-in of length T. */
void sim_lead_in_fit(const double *z, const double *f, size_t n, double fs, double T,
                     sim_lead_in *L);

/* Road displacement and velocity at time t in [−T, 0] before the start. */
void sim_lead_in_at(const sim_lead_in *L, double t, double *z, double *v);

#endif
