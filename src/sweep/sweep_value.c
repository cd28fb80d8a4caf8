/* Values of varied keys, their text form, and the case seeds. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "sweep_internal.h"

void sw_value_free(sw_value *v)
{
    if (!v)
        return;
    mrs_free(v->s);
    mrs_free(v->v);
    for (size_t i = 0; v->names && i < v->n; i++)
        mrs_free(v->names[i]);
    mrs_free(v->names);
    memset(v, 0, sizeof *v);
}

mrs_status sw_value_copy(sw_value *dst, const sw_value *src, mrs_error *err)
{
    *dst = *src;
    dst->s = NULL;
    dst->v = NULL;
    dst->names = NULL;
    int fail = src->s && !(dst->s = mrs_strdup(src->s));
    if (!fail && src->v && src->n) {
        dst->v = mrs_malloc(src->n * sizeof *dst->v);
        fail = !dst->v;
        if (dst->v)
            memcpy(dst->v, src->v, src->n * sizeof *dst->v);
    }
    if (!fail && src->names) {
        dst->names = mrs_calloc(src->n, sizeof *dst->names);
        fail = !dst->names;
        for (size_t i = 0; !fail && i < src->n; i++)
            fail = !(dst->names[i] = mrs_strdup(src->names[i]));
    }
    if (fail) {
        if (!dst->names)
            dst->n = 0;
        sw_value_free(dst);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    return MRS_OK;
}

/* The fewest digits that read back: results.csv must be the same bytes on
 * every run, and short enough to read (0.1, not 0.10000000000000001). */
void sw_format_number(double x, char *buf, size_t cap)
{
    if (isnan(x)) {
        snprintf(buf, cap, "nan");
        return;
    }
    if (isinf(x)) {
        snprintf(buf, cap, x > 0 ? "inf" : "-inf");
        return;
    }
    int prec = 1;
    for (; prec < 17; prec++) {
        snprintf(buf, cap, "%.*g", prec, x);
        if (strtod(buf, NULL) == x)
            break;
    }
    /* 460, not 4.6e+02: whole digits up to 1e17 are written out */
    int e10 = x != 0.0 ? (int)floor(log10(fabs(x))) : 0;
    if (e10 >= prec && e10 < 17)
        prec = e10 + 1;
    snprintf(buf, cap, "%.*g", prec, x);
}

void sw_value_format(const sw_value *v, char *buf, size_t cap)
{
    if (cap == 0)
        return;
    buf[0] = '\0';
    switch (v->type) {
    case SW_NUM: sw_format_number(v->x, buf, cap); return;
    case SW_STR:
    case SW_NAMES: snprintf(buf, cap, "%s", v->s ? v->s : ""); return;
    case SW_LIST: {
        size_t k = (size_t)snprintf(buf, cap, "[");
        for (size_t i = 0; i < v->n && k + 1 < cap; i++) {
            char num[40];
            sw_format_number(v->v[i], num, sizeof num);
            k += (size_t)snprintf(buf + k, cap - k, "%s%s", i ? ", " : "", num);
        }
        if (k + 1 < cap)
            snprintf(buf + k, cap - k, "]");
        return;
    }
    }
}

unsigned long long sw_mix64(unsigned long long z)
{
    z ^= z >> 30;
    z *= 0xBF58476D1CE4E5B9ULL;
    z ^= z >> 27;
    z *= 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return z;
}

/* SplitMix64 (Steele, Lea, Flood 2014) of the study seed's stream at
 * position k + 1: neighbouring cases get unrelated seeds, and the seed of a
 * case depends on nothing but the study seed and k. */
unsigned long mrs_sweep_case_seed(unsigned long study_seed, size_t k)
{
    unsigned long long z =
        (unsigned long long)study_seed + 0x9E3779B97F4A7C15ULL * ((unsigned long long)k + 1ULL);
    return (unsigned long)(sw_mix64(z) >> 33);
}
