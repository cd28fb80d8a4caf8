/* Damper test data from a recording: channel choice, units, force sign and the
 * control mapping (issue 4: voltage-controlled dampers, centimetre units). */
#include <math.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "mrsusp/recording.h"

void mrs_damper_columns_default(mrs_damper_columns *c)
{
    if (!c)
        return;
    memset(c, 0, sizeof *c);
    c->velocity = "v";
    c->displacement = "x";
    c->control = "i";
    c->force = "F";
    c->length_scale = 1.0;
    c->force_scale = 0.0;
    c->control_lo = 0.0;
    c->control_hi = 1.4;
}

void mrs_damper_data_free(mrs_damper_data *d)
{
    if (!d)
        return;
    mrs_free(d->x);
    mrs_free(d->v);
    mrs_free(d->u);
    mrs_free(d->F);
    memset(d, 0, sizeof *d);
}

mrs_status mrs_damper_data_from_recording(const mrs_recording *rec, const mrs_damper_columns *c,
                                          mrs_damper_data *out, mrs_error *err)
{
    if (!rec || !c || !out)
        return mrs_error_set(err, MRS_EINVAL, "NULL recording, columns or data");
    memset(out, 0, sizeof *out);
    if (!(c->length_scale > 0.0) || !isfinite(c->length_scale) || !isfinite(c->force_scale))
        return mrs_error_set(err, MRS_EINVAL, "damper columns: length scale %g must be > 0 and the "
                             "force scale finite", c->length_scale);
    if (!(c->control_hi > c->control_lo) || !isfinite(c->control_lo) || !isfinite(c->control_hi))
        return mrs_error_set(err, MRS_EINVAL, "damper columns: control range [%g, %g] is empty",
                             c->control_lo, c->control_hi);
    const size_t n = mrs_recording_length(rec);
    const double fs = mrs_recording_fs(rec);
    if (n < 16)
        return mrs_error_set(err, MRS_ESHORT, "%s: %zu samples (need >= 16)",
                             mrs_recording_source(rec) ? mrs_recording_source(rec)
                                                       : "damper data",
                             n);
    const double *rv = NULL, *rx = NULL, *ru = NULL, *rF = NULL;
    mrs_status st;
    if (!c->force)
        return mrs_error_set(err, MRS_EINVAL, "damper columns: no force channel named");
    if ((st = mrs_recording_require(rec, c->force, &rF, err)) != MRS_OK)
        return st;
    if (c->velocity) {
        if ((st = mrs_recording_require(rec, c->velocity, &rv, err)) != MRS_OK)
            return st;
        if (c->displacement)
            rx = mrs_recording_get(rec, c->displacement);
    } else {
        if (!c->displacement)
            return mrs_error_set(err, MRS_EINVAL, "damper columns: neither a velocity nor a "
                                 "displacement channel named");
        if ((st = mrs_recording_require(rec, c->displacement, &rx, err)) != MRS_OK)
            return st;
    }
    if (c->control && (st = mrs_recording_require(rec, c->control, &ru, err)) != MRS_OK)
        return st;

    out->n = n;
    out->fs = fs;
    out->v = mrs_malloc(n * sizeof(double));
    out->u = mrs_malloc(n * sizeof(double));
    out->F = mrs_malloc(n * sizeof(double));
    out->x = rx ? mrs_malloc(n * sizeof(double)) : NULL;
    if (!out->v || !out->u || !out->F || (rx && !out->x)) {
        mrs_damper_data_free(out);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (%zu samples of damper data)", n);
    }
    const double L = c->length_scale;
    const char *src = mrs_recording_source(rec) ? mrs_recording_source(rec) : "damper data";
    for (size_t k = 0; k < n; k++) {
        const double raw = ru ? ru[k] : c->control_const;
        /* A bad value names the file, the channel, the sample and its time. */
        const char *bad = NULL;
        double bv = 0.0;
        if (rv && !isfinite(rv[k])) {
            bad = c->velocity;
            bv = rv[k];
        } else if (rx && !isfinite(rx[k])) {
            bad = c->displacement;
            bv = rx[k];
        } else if (!isfinite(rF[k])) {
            bad = c->force;
            bv = rF[k];
        } else if (!isfinite(raw)) {
            bad = c->control ? c->control : "(constant control)";
            bv = raw;
        }
        if (bad) {
            mrs_damper_data_free(out);
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: channel '%s' has a non-finite value (%g) at sample %zu "
                                 "(t = %.6g s)",
                                 src, bad, bv, k, (double)k / fs);
        }
        if (raw < c->control_lo || raw > c->control_hi) {
            mrs_damper_data_free(out);
            return mrs_error_set(err, MRS_ERANGE,
                                 "%s: control signal '%s' = %g at sample %zu (t = %.6g s) "
                                 "outside the model's range [%g, %g]",
                                 src, c->control ? c->control : "(constant)", raw, k,
                                 (double)k / fs, c->control_lo, c->control_hi);
        }
        out->u[k] = raw - c->control_lo;
        if (rx)
            out->x[k] = L * rx[k];
    }
    if (rv) {
        for (size_t k = 0; k < n; k++)
            out->v[k] = L * rv[k];
    } else {
        /* Central differences (one-sided at the ends). */
        for (size_t k = 0; k < n; k++) {
            const size_t a = k ? k - 1 : 0, b = k + 1 < n ? k + 1 : n - 1;
            out->v[k] = (out->x[b] - out->x[a]) * fs / (double)(b - a);
        }
    }
    double sign = c->force_scale;
    if (sign == 0.0) {
        double sfv = 0.0;
        for (size_t k = 0; k < n; k++)
            sfv += rF[k] * out->v[k];
        sign = sfv > 0.0 ? -1.0 : 1.0;
    }
    out->force_sign = sign;
    for (size_t k = 0; k < n; k++)
        out->F[k] = sign * rF[k];
    return MRS_OK;
}
