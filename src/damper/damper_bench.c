/* The Noël–Schoukens Bouc–Wen benchmark (data/README.md): the SDOF hysteretic
 * system m ÿ + c ẏ + k y + z = u with the general Bouc–Wen element of
 * bouc_wen.h, band-limited input interpolation; the official records are read
 * through io.h. */
#include <fftw3.h>
#include <math.h>
#include <string.h>

#include "damper_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/damper.h"
#include "mrsusp/dsp.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"

#ifndef UPSAMPLE
#define UPSAMPLE 20 /* fine grid fs·20: the benchmark's own 15 kHz for 750 Hz data */
#endif

void mrs_bw_sdof_benchmark(mrs_bw_sdof *s)
{
    const double alpha_b = 5e4, beta_b = 1e3, gamma_b = 0.8, delta_b = -1.1, nu = 1.0;
    memset(s, 0, sizeof *s);
    s->m = 2.0;
    s->c = 10.0;
    s->k = 5e4;
    s->bw.A = alpha_b;
    s->bw.alpha = beta_b * gamma_b;
    s->bw.beta = beta_b * delta_b;
    s->bw.n = nu;
    s->bw.s = 1.0;
    s->bw.gamma = -1.0; /* the benchmark adds +z to the restoring force */
    s->bw.c = 0.0;
}

void mrs_damper_error_db(size_t n, const double *y, const double *ref, double *rms_err, double *db)
{
    double se = 0.0, sr = 0.0;
    for (size_t k = 0; k < n; k++) {
        const double e = y[k] - ref[k];
        se += e * e;
        sr += ref[k] * ref[k];
    }
    const double re = n ? sqrt(se / (double)n) : NAN;
    const double rr = n ? sqrt(sr / (double)n) : NAN;
    if (rms_err)
        *rms_err = re;
    if (db)
        *db = 20.0 * log10(re / rr);
}

/* Band-limited ×L upsampling of the np-periodic sequence x (trigonometric
 * interpolation by zero-padding the spectrum; exact for a periodic input
 * band-limited below fs/2). fine gets np·L values. */
static mrs_status upsample_fft(const double *x, size_t np, size_t L, double *fine, mrs_error *err)
{
    const size_t nf = np * L;
    const size_t nc = np / 2 + 1, nfc = nf / 2 + 1;
    double *in = fftw_malloc(np * sizeof(double));
    fftw_complex *X = fftw_malloc(nfc * sizeof(fftw_complex));
    if (!in || !X) {
        fftw_free(in);
        fftw_free(X);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (input interpolation FFT of %zu)", nf);
    }
    mrs_library_init(); /* thread-safe FFTW planner */
    fftw_plan pf = fftw_plan_dft_r2c_1d((int)np, in, X, FFTW_ESTIMATE);
    fftw_plan pb = fftw_plan_dft_c2r_1d((int)nf, X, fine, FFTW_ESTIMATE);
    if (!pf || !pb) {
        if (pf)
            fftw_destroy_plan(pf);
        if (pb)
            fftw_destroy_plan(pb);
        fftw_free(in);
        fftw_free(X);
        return mrs_error_set(err, MRS_ENOMEM,
                             "FFTW plan of size %zu for the input interpolation failed", nf);
    }
    memcpy(in, x, np * sizeof(double));
    fftw_execute(pf);
    for (size_t m = nc; m < nfc; m++)
        X[m][0] = X[m][1] = 0.0;
    if (np % 2 == 0) { /* the Nyquist bin is shared by ±fs/2 */
        X[np / 2][0] *= 0.5;
        X[np / 2][1] = 0.0;
    }
    fftw_execute(pb);
    const double sc = 1.0 / (double)np;
    for (size_t j = 0; j < nf; j++)
        fine[j] *= sc;
    fftw_destroy_plan(pf);
    fftw_destroy_plan(pb);
    fftw_free(in);
    fftw_free(X);
    return MRS_OK;
}

static inline void sdof_rhs(const mrs_bw_sdof *s, double u, const double x[3], double dx[3])
{
    /* x = (y, ẏ, z): m ÿ = u − c ẏ − k y − z; ż from eq. 7 with v_h = ẏ. */
    dx[0] = x[1];
    dx[1] = (u - s->c * x[1] - s->k * x[0] - x[2]) / s->m;
    dx[2] = mrs_bouc_wen_pdot(&s->bw, x[2], x[1]);
}

mrs_status mrs_bw_sdof_simulate(const mrs_bw_sdof *s, size_t n, double fs, const double *u,
                                int periodic, mrs_interp interp, double *y, int *periods_run,
                                mrs_error *err)
{
    if (!s || !u || !y)
        return mrs_error_set(err, MRS_EINVAL, "NULL system, input or output");
    if (n < 4)
        return mrs_error_set(err, MRS_ESHORT, "input of %zu samples (need >= 4)", n);
    if (!(fs > 0.0) || !isfinite(fs))
        return mrs_error_set(err, MRS_EINVAL, "input sample rate %g Hz not > 0", fs);
    if (!(s->m > 0.0) || !(s->bw.n >= 1.0))
        return mrs_error_set(err, MRS_EINVAL, "SDOF system: mass %g must be > 0 and n %g >= 1",
                             s->m, s->bw.n);
    for (size_t k = 0; k < n; k++)
        if (!isfinite(u[k]))
            return mrs_error_set(err, MRS_EFORMAT,
                                 "input not finite at sample %zu (t = %.6g s)", k,
                                 (double)k / fs);

    const size_t L = UPSAMPLE;
    /* Non-periodic: extend by a cosine taper to zero and zeros, so that the
     * periodic extension the FFT implies is smooth and starts at rest. */
    const size_t np = periodic ? n : mrs_dsp_fft_size(n + 1024);
    const size_t ntaper = 256;
    double *ext = mrs_malloc(np * sizeof(double));
    double *fine = fftw_malloc((np * L + 1) * sizeof(double));
    if (!ext || !fine) {
        mrs_free(ext);
        fftw_free(fine);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory (%zu samples)", np * L);
    }
    memcpy(ext, u, n * sizeof(double));
    for (size_t k = n; k < np; k++) {
        const size_t j = k - n + 1;
        ext[k] = j < ntaper ? u[n - 1] * 0.5 * (1.0 + cos(MRS_PI * (double)j / (double)ntaper))
                            : 0.0;
    }
    mrs_status st = MRS_OK;
    if (interp == MRS_INTERP_BANDLIMITED) {
        st = upsample_fft(ext, np, L, fine, err);
    } else {
        for (size_t k = 0; k < np; k++) {
            const double a = ext[k], b = ext[(k + 1) % np];
            for (size_t j = 0; j < L; j++)
                fine[k * L + j] = a + (b - a) * (double)j / (double)L;
        }
    }
    mrs_free(ext);
    if (st != MRS_OK) {
        fftw_free(fine);
        return st;
    }
    fine[np * L] = fine[0]; /* cyclic closure for the last RK stage */

    /* Classical RK4, step 2/(fs L): the stages fall on fine-grid samples. */
    const double h = 2.0 / (fs * (double)L);
    const size_t steps_per_sample = L / 2;
    double x[3] = {0.0, 0.0, 0.0};
    double *prev = NULL;
    int periods = 0;
    const int max_periods = periodic ? 50 : 1;
    if (periodic) {
        prev = mrs_malloc(n * sizeof(double));
        if (!prev) {
            fftw_free(fine);
            return mrs_error_set(err, MRS_ENOMEM, "out of memory (periodic state of %zu samples)",
                                 n);
        }
    }
    int converged = !periodic;
    while (periods < max_periods) {
        for (size_t k = 0; k < n; k++) {
            y[k] = x[0];
            for (size_t j = 0; j < steps_per_sample; j++) {
                const size_t i0 = k * L + 2 * j;
                double k1[3], k2[3], k3[3], k4[3], t[3];
                sdof_rhs(s, fine[i0], x, k1);
                for (int q = 0; q < 3; q++)
                    t[q] = x[q] + 0.5 * h * k1[q];
                sdof_rhs(s, fine[i0 + 1], t, k2);
                for (int q = 0; q < 3; q++)
                    t[q] = x[q] + 0.5 * h * k2[q];
                sdof_rhs(s, fine[i0 + 1], t, k3);
                for (int q = 0; q < 3; q++)
                    t[q] = x[q] + h * k3[q];
                sdof_rhs(s, fine[i0 + 2], t, k4);
                for (int q = 0; q < 3; q++)
                    x[q] += h / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q]);
            }
            if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2])) {
                mrs_free(prev);
                fftw_free(fine);
                return mrs_error_set(err, MRS_ENUMERIC,
                                     "SDOF state %s not finite at t = %.6g s",
                                     !isfinite(x[0]) ? "y" : (!isfinite(x[1]) ? "ydot" : "z"),
                                     (double)(k + 1) / fs);
            }
        }
        periods++;
        if (periodic) {
            double d = 0.0, r = 0.0;
            for (size_t k = 0; k < n; k++) {
                d = fmax(d, fabs(y[k] - prev[k]));
                r += y[k] * y[k];
            }
            r = sqrt(r / (double)n);
            if (periods >= 3 && d <= 1e-12 * r) {
                converged = 1;
                break;
            }
            memcpy(prev, y, n * sizeof(double));
        }
    }
    mrs_free(prev);
    fftw_free(fine);
    if (periods_run)
        *periods_run = periods;
    if (!converged)
        return mrs_error_set(err, MRS_ENOCONV,
                             "no periodic steady state of the SDOF system after %d periods",
                             periods);
    return MRS_OK;
}

void mrs_bw_benchmark_result_free(mrs_bw_benchmark_result *r)
{
    if (!r)
        return;
    mrs_free(r->u);
    mrs_free(r->y_ref);
    mrs_free(r->y);
    memset(r, 0, sizeof *r);
}

/* The only channel of a benchmark file (io.h reader, fs given: the files state none). */
static mrs_status read_vector(const char *path, double **out, size_t *n, mrs_error *err)
{
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.fs = MRS_BW_BENCHMARK_FS;
    mrs_recording *rec = NULL;
    mrs_status st = mrs_mat_read(path, &io, &rec, err);
    if (st != MRS_OK)
        return st;
    const size_t nch = mrs_recording_channel_count(rec), len = mrs_recording_length(rec);
    if (nch != 1) {
        st = mrs_error_set(err, MRS_EFORMAT, "%s: %zu channels; a benchmark file holds one vector",
                           path, nch);
    } else if (!(*out = mrs_malloc((len ? len : 1) * sizeof(double)))) {
        st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory (%zu values)", path, len);
    } else {
        if (len)
            memcpy(*out, mrs_recording_channel_data_const(rec, 0), len * sizeof(double));
        *n = len;
    }
    mrs_recording_destroy(rec);
    return st;
}

mrs_status mrs_bw_benchmark_run(const mrs_bw_sdof *s, const char *dir, const char *record,
                                size_t nmax, int periodic, mrs_interp interp,
                                mrs_bw_benchmark_result *out, mrs_error *err)
{
    if (!dir || !record || !out)
        return mrs_error_set(err, MRS_EINVAL, "NULL benchmark folder, record or result");
    memset(out, 0, sizeof *out);
    out->interp = interp;
    mrs_bw_sdof sys;
    if (s)
        sys = *s;
    else
        mrs_bw_sdof_benchmark(&sys);
    char pu[4096], py[4096];
    snprintf(pu, sizeof pu, "%s/u%s.mat", dir, record);
    snprintf(py, sizeof py, "%s/y%s.mat", dir, record);
    size_t n = 0, ny = 0;
    out->fs = MRS_BW_BENCHMARK_FS;
    out->periodic = periodic != 0;
    mrs_status st = read_vector(pu, &out->u, &n, err);
    if (st == MRS_OK)
        st = read_vector(py, &out->y_ref, &ny, err);
    if (st == MRS_OK && ny != n)
        st = mrs_error_set(err, MRS_EFORMAT, "%s: %zu samples, but %s has %zu", py, ny, pu, n);
    if (st == MRS_OK && nmax && nmax < n)
        n = nmax;
    out->n = n;
    if (st == MRS_OK && !(out->y = mrs_malloc((n ? n : 1) * sizeof(double))))
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory (%zu samples)", n);
    if (st == MRS_OK &&
        (st = mrs_bw_sdof_simulate(&sys, n, out->fs, out->u, periodic, interp, out->y,
                                   &out->periods, err)) != MRS_OK)
        mrs_error_prefix(err, "%s: ", pu); /* the file errors name their file already */
    if (st == MRS_OK) {
        mrs_damper_error_db(n, out->y, out->y_ref, &out->err_rms, &out->err_db);
        double sr = 0.0;
        for (size_t k = 0; k < n; k++)
            sr += out->y_ref[k] * out->y_ref[k];
        out->out_rms = sqrt(sr / (double)n);
    }
    if (st != MRS_OK)
        mrs_bw_benchmark_result_free(out);
    return st;
}
