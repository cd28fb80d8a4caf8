/* Phase shift between the exciters from the eccentric displacements
 * (SPEC §3.2 eq. 1; paper sec. 4.3: "measurements of the phase shift"). */
#include <math.h>
#include <stdio.h>

#include "fit_internal.h"
#include "mrsusp/fit.h"

/* Phase e of z ≈ A cos(Θ0 + e) with Θ0 = −π/2 + 2π∫f dt, by least squares on
 * z ≈ a cos Θ0 + b sin Θ0 (a = A cos e, b = −A sin e). */
static mrs_status exciter_phase(const double *z, const double *f, size_t n, double fs,
                                const char *name, const char *src, double *e, mrs_error *err)
{
    double theta = -MRS_PI / 2.0;
    double scc = 0, sss = 0, scs = 0, szc = 0, szs = 0;
    size_t used = 0;
    for (size_t i = 0; i < n; i++) {
        if (i > 0)
            theta += 2.0 * MRS_PI * 0.5 * (f[i - 1] + f[i]) / fs; /* exact for linear f */
        if (!(f[i] > 1.0) || !isfinite(z[i]))
            continue;
        double c = cos(theta), s = sin(theta);
        scc += c * c;
        sss += s * s;
        scs += c * s;
        szc += z[i] * c;
        szs += z[i] * s;
        used++;
    }
    if (used < 16)
        return mrs_error_set(err, MRS_ESHORT,
                             "%s: cannot estimate the exciter phase from '%s': only %zu samples "
                             "with the exciter above 1 Hz",
                             src, name, used);
    double det = scc * sss - scs * scs;
    if (!(det > 0.0))
        return mrs_error_set(err, MRS_ESINGULAR, "%s: exciter phase of '%s': singular fit", src,
                             name);
    double a = (szc * sss - szs * scs) / det;
    double b = (szs * scc - szc * scs) / det;
    if (!(hypot(a, b) > 0.0))
        return mrs_error_set(err, MRS_ESINGULAR,
                             "%s: '%s' has no component at the exciter phase (zero amplitude)", src,
                             name);
    *e = atan2(-b, a);
    return MRS_OK;
}

mrs_status mrs_fit_estimate_phase_offset(const mrs_recording *rec, double *delta, mrs_error *err)
{
    if (!rec || !delta)
        return mrs_error_set(err, MRS_EINVAL, "phase offset: NULL argument");
    const char *src = mrs_recording_source(rec) ? mrs_recording_source(rec) : "recording";
    static const char *const Z[2] = {"z_r_fr", "z_r_fl"};
    static const char *const F[2] = {"f_exc_r", "f_exc_l"};
    double e[2];
    for (int b = 0; b < 2; b++) {
        const double *z, *f;
        mrs_status st = mrs_recording_require(rec, Z[b], &z, err);
        if (!st)
            st = mrs_recording_require(rec, F[b], &f, err);
        if (!st)
            st = exciter_phase(z, f, mrs_recording_length(rec), mrs_recording_fs(rec), Z[b], src,
                               &e[b], err);
        if (st)
            return st;
    }
    double d = remainder(e[1] - e[0], 2.0 * MRS_PI); /* (−π, π] up to the tie */
    if (d <= -MRS_PI)
        d += 2.0 * MRS_PI;
    *delta = d;
    return MRS_OK;
}
