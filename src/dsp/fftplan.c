/* FFTW plans shared by every object of the process (dsp_internal.h).
 * Planning a 96000-point r2c with FFTW_ESTIMATE takes milliseconds, more
 * than running it, and mrs_identify makes its xcorr, harmrem and welch
 * objects anew on each call: the plans are kept here instead, one per
 * transform, size and array layout, and run on each object's own arrays
 * (FFTW's new-array execute, which may run concurrently from several
 * threads). An ESTIMATE plan depends only on that key, so a kept plan
 * computes what a fresh one would, to the bit. */
#include <fftw3.h>
#include <pthread.h>
#include <stdint.h>

#include "dsp_internal.h"

#define KEPT_MAX 64

typedef struct {
    int c2r, n, inplace, align_in, align_out;
    fftw_plan plan;
} kept_plan;

static pthread_mutex_t kept_lock = PTHREAD_MUTEX_INITIALIZER;
static kept_plan kept[KEPT_MAX];
static size_t n_kept;

static fftw_plan lookup(int c2r, int n, void *in, void *out, int make)
{
    const int inplace = in == out;
    const int ai = fftw_alignment_of((double *)in), ao = fftw_alignment_of((double *)out);
    fftw_plan p = NULL;
    pthread_mutex_lock(&kept_lock);
    for (size_t i = 0; i < n_kept && !p; i++)
        if (kept[i].c2r == c2r && kept[i].n == n && kept[i].inplace == inplace &&
            kept[i].align_in == ai && kept[i].align_out == ao)
            p = kept[i].plan;
    if (!p && make) {
        /* FFTW_ESTIMATE does not touch the arrays while planning */
        p = c2r ? fftw_plan_dft_c2r_1d(n, in, out, FFTW_ESTIMATE)
                : fftw_plan_dft_r2c_1d(n, in, out, FFTW_ESTIMATE);
        if (p && n_kept < KEPT_MAX)
            kept[n_kept++] = (kept_plan){c2r, n, inplace, ai, ao, p};
    }
    pthread_mutex_unlock(&kept_lock);
    return p;
}

fftw_plan mrs_dsp_plan_r2c(int n, double *in, fftw_complex *out)
{
    return lookup(0, n, in, out, 1);
}

fftw_plan mrs_dsp_plan_c2r(int n, fftw_complex *in, double *out)
{
    return lookup(1, n, in, out, 1);
}

void mrs_dsp_plan_release(fftw_plan p)
{
    if (!p)
        return;
    pthread_mutex_lock(&kept_lock);
    int is_kept = 0;
    for (size_t i = 0; i < n_kept && !is_kept; i++)
        is_kept = kept[i].plan == p;
    if (!is_kept) /* made when the store was full: its object's own */
        fftw_destroy_plan(p);
    pthread_mutex_unlock(&kept_lock);
}
