/* Exact decimal-to-double conversion with a fast path (see io_internal.h).
 * Why not strtod alone: it was the measured bottleneck of the CSV reader
 * (bench/bench_csv.c); most cells in real files are short decimals for which
 * Clinger's fast path is exact. */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "io_internal.h"
#include "mrsusp/alloc.h"

#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
#error "the fast path needs double arithmetic evaluated in double (FLT_EVAL_METHOD == 0)"
#endif

static const double pow10_exact[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

#if (defined(__x86_64__) || defined(__i386__)) && LDBL_MANT_DIG == 64
#define MRS_HAVE_X87_LD 1
static const long double pow10_ld[28] = {
    1e0L,  1e1L,  1e2L,  1e3L,  1e4L,  1e5L,  1e6L,  1e7L,  1e8L,  1e9L,
    1e10L, 1e11L, 1e12L, 1e13L, 1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L,
    1e20L, 1e21L, 1e22L, 1e23L, 1e24L, 1e25L, 1e26L, 1e27L};
#else
#define MRS_HAVE_X87_LD 0
#endif

static int is_blank(char c) { return c == ' ' || c == '\t'; }

static int ieq(const char *s, size_t n, const char *lit)
{
    size_t k = strlen(lit);
    if (n != k)
        return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (c >= 'A' && c <= 'Z')
            c = (char)(c - 'A' + 'a');
        if (c != lit[i])
            return 0;
    }
    return 1;
}

/* m·10^e exactly rounded, for m != 0, |e| <= 27; 0 when undecided here. */
static int fast_convert(uint64_t m, int e, double *out)
{
    if (m <= (UINT64_C(1) << 53) && e >= -22 && e <= 22) {
        /* Clinger: exact operands, one correctly rounded operation */
        double v = (double)m;
        *out = e >= 0 ? v * pow10_exact[e] : v / pow10_exact[-e];
        return 1;
    }
#if MRS_HAVE_X87_LD
    /* Up to 19 digits: one x87 extended multiply/divide is correctly rounded
     * to 64 bits (m < 2^64 and 10^|e| <= 10^27 are exact); rounding that to
     * double is right unless the 64-bit result lies within one of its ulps of
     * a double halfway point (low 11 bits 0x3ff..0x401): those go to strtod. */
    long double x = (long double)m;
    x = e >= 0 ? x * pow10_ld[e] : x / pow10_ld[-e];
    uint64_t mant;
    memcpy(&mant, &x, sizeof mant); /* x86: the 64-bit significand comes first */
    unsigned low = (unsigned)(mant & 0x7ffu);
    if (low < 0x3ffu || low > 0x401u) {
        *out = (double)x;
        return 1;
    }
#endif
    return 0;
}

int mrs_io_parse_number(const char *s, size_t len, double *out)
{
    while (len && is_blank(*s)) {
        s++;
        len--;
    }
    while (len && is_blank(s[len - 1]))
        len--;
    if (!len)
        return MRS_NUM_EMPTY;
    const char *p = s, *e = s + len;
    int neg = 0;
    if (*p == '+' || *p == '-') {
        neg = *p == '-';
        p++;
    }
    uint64_t m = 0;
    int nd = 0, any = 0, dropped = 0;
    long e10 = 0;
    while (p < e && *p >= '0' && *p <= '9') {
        int d = *p++ - '0';
        any = 1;
        if (m == 0 && d == 0)
            continue;
        if (nd < 19) {
            m = m * 10 + (uint64_t)d;
            nd++;
        } else {
            e10++;
            dropped |= d != 0;
        }
    }
    if (p < e && *p == '.') {
        p++;
        while (p < e && *p >= '0' && *p <= '9') {
            int d = *p++ - '0';
            any = 1;
            if (m == 0 && d == 0) {
                e10--;
                continue;
            }
            if (nd < 19) {
                m = m * 10 + (uint64_t)d;
                nd++;
                e10--;
            } else {
                dropped |= d != 0;
            }
        }
    }
    if (!any) {
        const char *q = s + (s[0] == '+' || s[0] == '-');
        size_t ql = (size_t)(e - q);
        if (ieq(q, ql, "nan") || ieq(q, ql, "inf") || ieq(q, ql, "infinity"))
            return MRS_NUM_NONFINITE;
        return MRS_NUM_INVALID;
    }
    long ex = 0;
    if (p < e && (*p == 'e' || *p == 'E')) {
        p++;
        int eneg = 0;
        if (p < e && (*p == '+' || *p == '-')) {
            eneg = *p == '-';
            p++;
        }
        if (p == e || *p < '0' || *p > '9')
            return MRS_NUM_INVALID;
        while (p < e && *p >= '0' && *p <= '9') {
            if (ex < 100000)
                ex = ex * 10 + (*p - '0');
            p++;
        }
        if (eneg)
            ex = -ex;
    }
    if (p != e)
        return MRS_NUM_INVALID;
    if (m == 0) {
        *out = neg ? -0.0 : 0.0;
        return MRS_NUM_OK;
    }
    long et = e10 + ex;
    if (et >= -27 && et <= 27 && !dropped) {
        double v;
        if (fast_convert(m, (int)et, &v)) {
            *out = neg ? -v : v;
            return MRS_NUM_OK;
        }
    }
    /* Slow, exact path. The syntax is already validated as decimal. */
    char buf[128];
    if (len >= sizeof buf) {
        char *big = mrs_malloc(len + 1); /* rare: an absurdly long number */
        if (!big)
            return MRS_NUM_NOMEM;
        memcpy(big, s, len);
        big[len] = '\0';
        errno = 0;
        double v = strtod(big, NULL);
        int er = errno;
        mrs_free(big);
        if (er == ERANGE && isinf(v))
            return MRS_NUM_OVERFLOW;
        *out = v;
        return MRS_NUM_OK;
    }
    memcpy(buf, s, len);
    buf[len] = '\0';
    errno = 0;
    double v = strtod(buf, NULL);
    if (errno == ERANGE && isinf(v))
        return MRS_NUM_OVERFLOW;
    *out = v;
    return MRS_NUM_OK;
}

/* ---------------- exact shortest formatting ---------------- */

/* Render sign, digits d[0..q-1] (no trailing zeros) and decimal exponent e
 * (value = d.ddd x 10^e) like %g: fixed for -5 <= e < 17, else d.ddde+XX. */
static int render(char *buf, int neg, const char *d, int q, int e)
{
    char *p = buf;
    if (neg)
        *p++ = '-';
    if (e >= -5 && e < 17) {
        if (e >= 0) {
            for (int i = 0; i <= e; i++)
                *p++ = i < q ? d[i] : '0';
            if (q > e + 1) {
                *p++ = '.';
                for (int i = e + 1; i < q; i++)
                    *p++ = d[i];
            }
        } else {
            *p++ = '0';
            *p++ = '.';
            for (int i = 0; i < -e - 1; i++)
                *p++ = '0';
            for (int i = 0; i < q; i++)
                *p++ = d[i];
        }
    } else {
        *p++ = d[0];
        if (q > 1) {
            *p++ = '.';
            for (int i = 1; i < q; i++)
                *p++ = d[i];
        }
        int ae = e < 0 ? -e : e;
        *p++ = 'e';
        *p++ = e < 0 ? '-' : '+';
        if (ae >= 100)
            *p++ = (char)('0' + ae / 100);
        *p++ = (char)('0' + ae / 10 % 10);
        *p++ = (char)('0' + ae % 10);
    }
    *p = '\0';
    return (int)(p - buf);
}

/* Slow path: the shortest of printf's correctly rounded 15/16/17 digits that
 * reads back (rounding the 17-digit string instead would round twice). */
static int format_printf(char *buf, double v)
{
    int w = 0;
    for (int prec = 15; prec <= 17; prec++) {
        char t[40];
        snprintf(t, sizeof t, "%.*e", prec - 1, v);
        int neg = t[0] == '-';
        const char *q = t + neg;
        char d[18];
        d[0] = q[0];
        memcpy(d + 1, q + 2, (size_t)prec - 1);
        int e = atoi(q + prec + 2);
        int n = prec;
        while (n > 1 && d[n - 1] == '0')
            n--;
        w = render(buf, neg, d, n, e);
        double back;
        if (prec == 17 || (mrs_io_parse_number(buf, (size_t)w, &back) == MRS_NUM_OK && back == v))
            return w;
    }
    return w;
}

int mrs_io_format_exact(char *buf, double v)
{
    if (v == 0.0) {
        memcpy(buf, signbit(v) ? "-0" : "0", signbit(v) ? 3 : 2);
        return signbit(v) ? 2 : 1;
    }
    if (!isfinite(v))
        return snprintf(buf, 32, "%g", v);
#if MRS_HAVE_X87_LD
    /* Fast path: digits m = round(|v|·10^(p-1-E)) in extended precision for
     * p = 15, 16, 17, each candidate checked to read back to v exactly (with
     * the exact converter above); why: glibc's printf costs ~650 ns per double
     * here, which made the writer 10x slower than the reader. */
    double a = fabs(v);
    /* E = floor(log10 a) or one less, from the binary exponent (a in
     * [2^(e2-1), 2^e2)): the loop below corrects an E one too small, and
     * this costs no log10 call (a fifth of the formatter's time) */
    uint64_t bits;
    memcpy(&bits, &a, sizeof bits);
    const int e2 = (int)((bits >> 52) & 0x7ffu) - 1022;
    int E = (int)floor((double)(e2 - 1) * 0.30102999566398119521);
    if (E >= -10 && E <= 10) {
        for (int p = 15; p <= 17; p++) {
            int k = p - 1 - E; /* in 4..27 */
            long double x = (long double)a * pow10_ld[k];
            uint64_t m = (uint64_t)(x + 0.5L);
            int ee = E;
            if (m >= (uint64_t)pow10_ld[p]) { /* E was one too small */
                m = (uint64_t)((long double)a * pow10_ld[k - 1] + 0.5L);
                ee = E + 1;
            } else if (m < (uint64_t)pow10_ld[p - 1]) { /* one too large */
                if (k + 1 > 27)
                    break;
                m = (uint64_t)((long double)a * pow10_ld[k + 1] + 0.5L);
                ee = E - 1;
            }
            int found = 0;
            uint64_t cand[3] = {m, m - 1, m + 1};
            for (int c = 0; c < (p == 17 ? 3 : 1) && !found; c++) {
                double back;
                if (!fast_convert(cand[c], ee - (p - 1), &back)) {
                    /* undecided near a halfway point: ask strtod */
                    char t[40];
                    snprintf(t, sizeof t, "%llue%d", (unsigned long long)cand[c], ee - (p - 1));
                    back = strtod(t, NULL);
                }
                if (back == a) {
                    m = cand[c];
                    found = 1;
                }
            }
            if (!found)
                continue;
            char d[20];
            for (int i = p - 1; i >= 0; i--) {
                d[i] = (char)('0' + m % 10);
                m /= 10;
            }
            if (m != 0)
                break; /* p+1 digits after rounding up: use the reference */
            int q = p;
            while (q > 1 && d[q - 1] == '0')
                q--;
            return render(buf, v < 0, d, q, ee);
        }
    }
#endif
    return format_printf(buf, v);
}
