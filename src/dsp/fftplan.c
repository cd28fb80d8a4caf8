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
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include "dsp_internal.h"
#include "mrsusp/alloc.h"
#include "mrsusp/dsp.h"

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

/* ---- wisdom (dsp.h) ---------------------------------------------------------- */

static uint64_t fnv1a(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) {
        h ^= b[i];
        h *= UINT64_C(1099511628211);
    }
    return h;
}

/* What decides which of FFTW's codelets may run here: the processor's
 * identity and features, and the vector state the OS saves (XCR0). */
static uint64_t hash_cpu(uint64_t h)
{
#if defined(__x86_64__) || defined(__i386__)
    unsigned r[4] = {0, 0, 0, 0};
    /* (clang declares it int, GCC unsigned) */
    const unsigned max = (unsigned)__get_cpuid_max(0, NULL);
    static const unsigned leaves[] = {0, 1, 7};
    for (size_t i = 0; i < sizeof leaves / sizeof leaves[0]; i++) {
        if (leaves[i] > max)
            break;
        __cpuid_count(leaves[i], 0, r[0], r[1], r[2], r[3]);
        if (leaves[i] == 1)
            r[1] &= 0x00ffffffu; /* ebx: drop the APIC id of the core we run on */
        h = fnv1a(h, r, sizeof r);
        if (leaves[i] == 1 && (r[2] & (1u << 27))) { /* OSXSAVE: XCR0 is readable */
            unsigned lo, hi;
            __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
            h = fnv1a(h, &lo, sizeof lo);
            h = fnv1a(h, &hi, sizeof hi);
        }
    }
#else
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (f) {
        char buf[4096];
        size_t got = fread(buf, 1, sizeof buf, f); /* the first processor's lines */
        fclose(f);
        h = fnv1a(h, buf, got);
    }
#endif
    return h;
}

void mrs_dsp_wisdom_key(char key[MRS_DSP_WISDOM_KEY_SIZE])
{
    uint64_t h = UINT64_C(14695981039346656037);
    h = fnv1a(h, fftw_version, strlen(fftw_version) + 1);
    h = fnv1a(h, fftw_cc, strlen(fftw_cc) + 1);
    h = hash_cpu(h);
    snprintf(key, MRS_DSP_WISDOM_KEY_SIZE, "%016llx", (unsigned long long)h);
}

char *mrs_dsp_wisdom_export(mrs_error *err)
{
    mrs_library_init();
    pthread_mutex_lock(&kept_lock);
    char *w = fftw_export_wisdom_to_string(); /* FFTW's malloc */
    pthread_mutex_unlock(&kept_lock);
    const size_t n = w ? strlen(w) : 0;
    char *out = w ? mrs_malloc(n + 1) : NULL;
    if (out)
        memcpy(out, w, n + 1);
    free(w);
    if (!out)
        mrs_error_set(err, MRS_ENOMEM, "FFTW wisdom: out of memory");
    return out;
}

mrs_status mrs_dsp_wisdom_import(const char *text, mrs_error *err)
{
    if (!text)
        return mrs_error_set(err, MRS_EINVAL, "FFTW wisdom: NULL text");
    mrs_library_init();
    pthread_mutex_lock(&kept_lock);
    const int ok = fftw_import_wisdom_from_string(text);
    pthread_mutex_unlock(&kept_lock);
    return ok ? MRS_OK
              : mrs_error_set(err, MRS_EINVAL,
                              "FFTW wisdom: refused (not FFTW %s wisdom, or truncated)",
                              fftw_version);
}
