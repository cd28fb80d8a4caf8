/* Test records of a damper fit run (damper.h): their split into warm-up,
 * fitted and held-out parts, the automatic choice of the fit method, and the
 * synthetic records `damper fit --synthetic` recovers the model from. */
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"

mrs_damper_test mrs_damper_record_fitted(const mrs_damper_record *r)
{
    mrs_damper_test t = {r->name, r->ntrain, r->d.fs, r->d.v, r->d.u, r->d.F, r->warmup, 0};
    return t;
}

mrs_damper_test mrs_damper_record_whole(const mrs_damper_record *r)
{
    mrs_damper_test t = {r->name, r->d.n, r->d.fs, r->d.v, r->d.u, r->d.F, r->ntrain, 0};
    return t;
}

void mrs_damper_records_free(mrs_damper_record *r, size_t n)
{
    if (!r)
        return;
    for (size_t i = 0; i < n; i++)
        mrs_damper_data_free(&r[i].d);
    mrs_free(r);
}

mrs_status mrs_damper_record_read(const char *path, const mrs_io_options *io,
                                  const mrs_channel_map *map, const mrs_damper_columns *c,
                                  mrs_damper_record *out, mrs_error *err)
{
    if (!path || !c || !out)
        return mrs_error_set(err, MRS_EINVAL, "NULL test file name, columns or record");
    memset(out, 0, sizeof *out);
    snprintf(out->name, sizeof out->name, "%s", path);
    mrs_recording *rec = NULL;
    mrs_status st = mrs_recording_read(path, io, &rec, err);
    if (st == MRS_OK && map)
        st = mrs_channel_map_apply(map, rec, err);
    if (st == MRS_OK)
        st = mrs_damper_data_from_recording(rec, c, &out->d, err);
    if (st != MRS_OK && err && !strstr(err->msg, path))
        mrs_error_prefix(err, "%s: ", path); /* the reader's errors name the file already */
    mrs_recording_destroy(rec);
    return st;
}

static int control_constant(const mrs_damper_test *t, double tol)
{
    for (size_t k = 1; k < t->n; k++)
        if (fabs(t->u[k] - t->u[0]) > tol)
            return 0;
    return 1;
}

mrs_damper_fit_method mrs_damper_fit_choose_method(const mrs_damper_test *tests, size_t ntests,
                                                   double level_tol)
{
    if (!tests || ntests == 0 || !(level_tol >= 0.0))
        return MRS_DAMPER_FIT_DIRECT;
    size_t nlevels = 0;
    for (size_t i = 0; i < ntests; i++) {
        if (!tests[i].u || tests[i].n == 0 || !control_constant(&tests[i], level_tol))
            return MRS_DAMPER_FIT_DIRECT;
        size_t j = 0;
        while (j < i && fabs(tests[j].u[0] - tests[i].u[0]) > level_tol)
            j++;
        nlevels += j == i; /* a level no earlier test had */
    }
    return nlevels >= 4 ? MRS_DAMPER_FIT_LEVELS : MRS_DAMPER_FIT_DIRECT;
}

/* ---- synthetic records -------------------------------------------------- */

static double rms(const double *x, size_t n)
{
    double s = 0.0;
    for (size_t k = 0; k < n; k++)
        s += x[k] * x[k];
    return sqrt(s / (double)n);
}

static mrs_status data_alloc(mrs_damper_data *d, size_t n, int with_x, mrs_error *err)
{
    d->n = n;
    d->force_sign = 1.0;
    d->x = with_x ? mrs_malloc(n * sizeof(double)) : NULL;
    d->v = mrs_malloc(n * sizeof(double));
    d->u = mrs_malloc(n * sizeof(double));
    d->F = mrs_malloc(n * sizeof(double));
    if ((with_x && !d->x) || !d->v || !d->u || !d->F)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (synthetic record of %zu samples)",
                             n);
    return MRS_OK;
}

/* The paper's levels (sec. 2.3): 7 currents × 3 sine cases, two steady-state
 * periods each (the first warms the model up, the second is fitted). */
static mrs_status synth_levels(const mrs_params *p, double noise, gsl_rng *rng,
                               mrs_damper_record *rec, size_t *nrec, mrs_error *err)
{
    static const double cur[7] = {0.0, 0.37, 0.5, 0.63, 0.8, 1.15, 1.4};
    static const double fr[3] = {1.5, 6.0, 20.0}, am[3] = {0.015, 0.005, 0.002};
    mrs_status st = MRS_OK;
    for (int i = 0; i < 7 && st == MRS_OK; i++)
        for (int k = 0; k < 3 && st == MRS_OK; k++) {
            const double ic = cur[i] * p->i_max / 1.4; /* the paper's levels over [0, i_max] */
            mrs_damper_sine_case c = {fr[k], am[k], ic};
            const size_t np = (size_t)(8000.0 / fr[k]);
            mrs_damper_loop l;
            if ((st = mrs_damper_sine_loop(p, &c, np, &l, err)) != MRS_OK)
                break;
            mrs_damper_record *r = &rec[(*nrec)++];
            snprintf(r->name, sizeof r->name, "synthetic %g Hz %g mm %g A", fr[k], am[k] * 1e3,
                     ic);
            const size_t n = 2 * np;
            r->d.fs = fr[k] * (double)np;
            r->warmup = np;
            r->ntrain = n;
            st = data_alloc(&r->d, n, 1, err);
            const double frms = rms(l.F, np);
            for (size_t q = 0; q < n && st == MRS_OK; q++) {
                r->d.x[q] = l.x[q % np];
                r->d.v[q] = l.v[q % np];
                r->d.u[q] = ic;
                r->d.F[q] = l.F[q % np] + noise * frms * gsl_ran_gaussian(rng, 1.0);
            }
            mrs_damper_loop_free(&l);
        }
    return st;
}

/* One record of random control: three-sine piston motion, a slow control
 * over [0, i_max]; simulated at 20 kHz and kept at 5 kHz. */
static mrs_status synth_direct(const mrs_params *p, double noise, gsl_rng *rng,
                               mrs_damper_record *r, mrs_error *err)
{
    const size_t D = 4, n = 40000, nf = n * D;
    const double fsf = 20000.0;
    snprintf(r->name, sizeof r->name, "synthetic random control");
    r->d.fs = fsf / (double)D;
    r->warmup = 0;
    r->ntrain = n;
    double *vf = mrs_malloc(nf * sizeof(double)), *uf = mrs_malloc(nf * sizeof(double));
    double *Ff = mrs_malloc(nf * sizeof(double));
    mrs_status st = data_alloc(&r->d, n, 0, err);
    if (st == MRS_OK && (!vf || !uf || !Ff))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory (synthetic record of %zu samples)",
                           nf);
    static const double xa[3] = {0.004, 0.0015, 0.0006}, xf[3] = {1.7, 6.3, 14.1};
    const double im = p->i_max, w = 2 * MRS_PI;
    for (size_t k = 0; k < nf && st == MRS_OK; k++) {
        const double tt = (double)k / fsf;
        double vv = 0.0;
        for (int q = 0; q < 3; q++)
            vv += xa[q] * w * xf[q] * cos(w * xf[q] * tt + q);
        vf[k] = vv;
        const double uu = im * (0.5 + 0.32 * sin(w * 0.9 * tt) + 0.21 * sin(w * 2.3 * tt + 1.0) +
                                0.11 * sin(w * 5.1 * tt + 2.0));
        uf[k] = uu < 0.0 ? 0.0 : (uu > im ? im : uu);
    }
    if (st == MRS_OK)
        st = mrs_damper_simulate(p, nf, fsf, vf, uf, 0.0, Ff, NULL, NULL, err);
    if (st == MRS_OK) {
        const double frms = rms(Ff, nf);
        for (size_t k = 0; k < n; k++) {
            r->d.v[k] = vf[k * D];
            r->d.u[k] = uf[k * D];
            r->d.F[k] = Ff[k * D] + noise * frms * gsl_ran_gaussian(rng, 1.0);
        }
    }
    mrs_free(vf);
    mrs_free(uf);
    mrs_free(Ff);
    return st;
}

mrs_status mrs_damper_synthetic_records(const mrs_params *truth, mrs_damper_fit_method kind,
                                        double noise, unsigned long seed,
                                        mrs_damper_record **out, size_t *n, mrs_error *err)
{
    if (!out || !n)
        return mrs_error_set(err, MRS_EINVAL, "NULL synthetic records or count");
    *out = NULL;
    *n = 0;
    if (!truth)
        return mrs_error_set(err, MRS_EINVAL, "NULL parameters of the synthetic records");
    if (!(noise >= 0.0 && noise <= 10.0))
        return mrs_error_set(err, MRS_EINVAL,
                             "synthetic records: noise %g (fraction of the force RMS) outside "
                             "[0, 10]",
                             noise);
    const size_t cap = kind == MRS_DAMPER_FIT_LEVELS ? 21 : 1;
    mrs_damper_record *rec = mrs_calloc(cap, sizeof *rec);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    mrs_status st = MRS_OK;
    size_t nrec = 0;
    if (!rec || !rng) {
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory (synthetic records)");
    } else {
        gsl_rng_set(rng, seed);
        if (kind == MRS_DAMPER_FIT_LEVELS) {
            st = synth_levels(truth, noise, rng, rec, &nrec, err);
        } else {
            nrec = 1;
            st = synth_direct(truth, noise, rng, &rec[0], err);
        }
    }
    if (rng)
        gsl_rng_free(rng);
    if (st != MRS_OK) {
        mrs_damper_records_free(rec, nrec);
        return st;
    }
    *out = rec;
    *n = nrec;
    return MRS_OK;
}
