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

/* The value of the eight ASCII digits at p, or UINT64_MAX when one of the
 * eight bytes is not a digit (SWAR: all eight checked and combined in a few
 * 64-bit operations). */
static inline uint64_t eight_digits(const char *p)
{
    uint64_t c;
    memcpy(&c, p, 8);
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    c = __builtin_bswap64(c); /* the first digit in the lowest byte */
#endif
    const uint64_t low = c - UINT64_C(0x3030303030303030);
    /* each byte in '0'..'9': its high nibble is 3, and stays 3 when 6 is
     * added (no byte with high nibble 3 carries into the next) */
    const uint64_t hi = UINT64_C(0xF0F0F0F0F0F0F0F0), three = UINT64_C(0x3030303030303030);
    if ((c & hi) != three || ((c + UINT64_C(0x0606060606060606)) & hi) != three)
        return UINT64_MAX;
    /* pairs, then quadruples, then the eight (first digit most significant) */
    uint64_t v = (low * 10 + (low >> 8)) & UINT64_C(0x00FF00FF00FF00FF);
    v = (v * 100 + (v >> 16)) & UINT64_C(0x0000FFFF0000FFFF);
    return (v * 10000 + (v >> 32)) & UINT64_C(0xFFFFFFFF);
}

/* Decimal digits of 1 <= v < 10^8. */
static inline int digit_count8(uint64_t v)
{
    int n = 1;
    for (uint64_t t = 10; t <= v && n < 8; t *= 10)
        n++;
    return n;
}

/* A decimal number's parts as scanned: m holds its first 19 significant
 * digits, the value is ±m·10^(e10 + ex) (plus the dropped digits). */
typedef struct dec_parts {
    uint64_t m;
    long e10, ex;
    int neg, any, dropped;
} dec_parts;

/* Sign, digits, point and digits from p (not past e): the end of what was
 * read. The digit-by-digit loops and the eight-at-a-time one give the same
 * m, nd and e10. */
static inline const char *scan_mantissa(const char *p, const char *e, dec_parts *d)
{
    uint64_t m = 0;
    int nd = 0, any = 0, dropped = 0, neg = 0;
    long e10 = 0;
    if (p < e && (*p == '+' || *p == '-')) {
        neg = *p == '-';
        p++;
    }
    while (p < e && *p >= '0' && *p <= '9') {
        int dg = *p++ - '0';
        any = 1;
        if (m == 0 && dg == 0)
            continue;
        if (nd < 19) {
            m = m * 10 + (uint64_t)dg;
            nd++;
        } else {
            e10++;
            dropped |= dg != 0;
        }
    }
    if (p < e && *p == '.') {
        p++;
        /* eight digits at a time while they fit in m (the exact writers'
         * 17-digit fractions are most of a recording's bytes) */
        uint64_t v8;
        while (e - p >= 8 && nd + 8 <= 19 && (v8 = eight_digits(p)) != UINT64_MAX) {
            any = 1;
            if (m == 0)
                nd = v8 ? digit_count8(v8) : 0; /* its leading zeros are no digits */
            else
                nd += 8;
            m = m * 100000000u + v8;
            e10 -= 8;
            p += 8;
        }
        while (p < e && *p >= '0' && *p <= '9') {
            int dg = *p++ - '0';
            any = 1;
            if (m == 0 && dg == 0) {
                e10--;
                continue;
            }
            if (nd < 19) {
                m = m * 10 + (uint64_t)dg;
                nd++;
                e10--;
            } else {
                dropped |= dg != 0;
            }
        }
    }
    *d = (dec_parts){.m = m, .e10 = e10, .neg = neg, .any = any, .dropped = dropped};
    return p;
}

/* An exponent at p ('e' or 'E', sign, digits) into d->ex: the end, or NULL
 * when the 'e' has no digits; p itself when there is none. */
static inline const char *scan_exponent(const char *p, const char *e, dec_parts *d)
{
    if (p == e || (*p != 'e' && *p != 'E'))
        return p;
    p++;
    int eneg = 0;
    if (p < e && (*p == '+' || *p == '-')) {
        eneg = *p == '-';
        p++;
    }
    if (p == e || *p < '0' || *p > '9')
        return NULL;
    long ex = 0;
    while (p < e && *p >= '0' && *p <= '9') {
        if (ex < 100000)
            ex = ex * 10 + (*p - '0');
        p++;
    }
    d->ex = eneg ? -ex : ex;
    return p;
}

/* The parts' value when the fast conversions decide it: 1, else 0. */
static inline int convert_parts(const dec_parts *d, double *out)
{
    if (d->m == 0) {
        *out = d->neg ? -0.0 : 0.0;
        return 1;
    }
    const long et = d->e10 + d->ex;
    double v;
    if (et >= -27 && et <= 27 && !d->dropped && fast_convert(d->m, (int)et, &v)) {
        *out = d->neg ? -v : v;
        return 1;
    }
    return 0;
}

const char *mrs_io_parse_plain(const char *p, const char *e, double *out)
{
    dec_parts d;
    p = scan_mantissa(p, e, &d);
    if (!d.any || !(p = scan_exponent(p, e, &d)))
        return NULL;
    return convert_parts(&d, out) ? p : NULL;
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
    const char *e = s + len;
    dec_parts d;
    const char *p = scan_mantissa(s, e, &d);
    if (!d.any) {
        const char *q = s + (s[0] == '+' || s[0] == '-');
        size_t ql = (size_t)(e - q);
        if (ieq(q, ql, "nan") || ieq(q, ql, "inf") || ieq(q, ql, "infinity"))
            return MRS_NUM_NONFINITE;
        return MRS_NUM_INVALID;
    }
    if (!(p = scan_exponent(p, e, &d)) || p != e)
        return MRS_NUM_INVALID;
    if (convert_parts(&d, out))
        return MRS_NUM_OK;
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

/* The eight decimal digits of x < 10^8, zero-padded, as ASCII at out:
 * split into halves of four, pairs and digits in lanes of one 64-bit word
 * (x/100 as x·10486 >> 20 and y/10 as y·103 >> 10, exact below 10^4 and
 * 10^2), instead of eight dependent divisions by 10. */
static inline void put8(char *out, uint32_t x)
{
    uint64_t v = (uint64_t)(x / 10000) | ((uint64_t)(x % 10000) << 32);
    uint64_t h = ((v * 10486) >> 20) & UINT64_C(0x0000007F0000007F);
    v = h | ((v - h * 100) << 16);
    h = ((v * 103) >> 10) & UINT64_C(0x000F000F000F000F);
    v = h | ((v - h * 10) << 8);
    v += UINT64_C(0x3030303030303030);
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    v = __builtin_bswap64(v); /* the first digit at the lowest address */
#endif
    memcpy(out, &v, 8);
}

/* %g's layout of sign, the p <= 17 digits of q (trailing zeros dropped)
 * and decimal exponent e (value = d.ddd x 10^e): fixed for -5 <= e < 17,
 * else d.ddde±XX; put together with fixed-size copies that stay within
 * buf's 32 bytes. */
static int render_q(char *buf, int neg, uint64_t q, int p, int e)
{
    char d[48]; /* q's 24 digits, zero-padded on the left, then '0's */
    const uint64_t hi = q / 100000000;
    put8(d, (uint32_t)(hi / 100000000));
    put8(d + 8, (uint32_t)(hi % 100000000));
    put8(d + 16, (uint32_t)(q % 100000000));
    memset(d + 24, '0', 24);
    const char *D = d + 24 - p;
    int n = p;
    while (n > 1 && D[n - 1] == '0')
        n--;
    char *w = buf;
    *w = '-';
    w += neg;
    int len;
    if (e >= 0 && e < 17) { /* D[0..e], then '.' and the rest when there is one */
        memcpy(w, D, 17);
        if (n > e + 1) { /* at most 16 - e digits after the point */
            w[e + 1] = '.';
            if (neg + e + 18 <= 32)
                memcpy(w + e + 2, D + e + 1, 16);
            else
                memcpy(w + e + 2, D + e + 1, 8);
            len = n + 1;
        } else {
            len = e + 1; /* the copy's zeros pad the integer */
        }
    } else if (e < 0 && e >= -5) { /* "0.", -e - 1 zeros, the digits */
        memcpy(w, "0.000000", 8);
        memcpy(w + 1 - e, D, 17);
        len = 1 - e + n;
    } else { /* d.ddde±XX */
        w[0] = D[0];
        len = 1;
        if (n > 1) {
            w[1] = '.';
            memcpy(w + 2, D + 1, 16);
            len = n + 1;
        }
        const int ae = e < 0 ? -e : e;
        w[len++] = 'e';
        w[len++] = e < 0 ? '-' : '+';
        if (ae >= 100)
            w[len++] = (char)('0' + ae / 100);
        w[len++] = (char)('0' + ae / 10 % 10);
        w[len++] = (char)('0' + ae % 10);
    }
    w[len] = '\0';
    return len + neg;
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
        uint64_t digits = (uint64_t)(q[0] - '0'); /* d.ddd…e±XX: the prec digits */
        for (int i = 0; i < prec - 1; i++)
            digits = digits * 10 + (uint64_t)(q[2 + i] - '0');
        w = render_q(buf, neg, digits, prec, atoi(q + prec + 2));
        double back;
        if (prec == 17 || (mrs_io_parse_number(buf, (size_t)w, &back) == MRS_NUM_OK && back == v))
            return w;
    }
    return w;
}

#if defined(__SIZEOF_INT128__)
#define MRS_HAVE_U128 1
__extension__ typedef unsigned __int128 u128; /* GCC and clang on 64-bit targets */

/* 5^k for k = 0..27 (5^27 < 2^63); 5^28 is 5·5^27. */
static const uint64_t pow5_u64[28] = {
    1ULL,
    5ULL,
    25ULL,
    125ULL,
    625ULL,
    3125ULL,
    15625ULL,
    78125ULL,
    390625ULL,
    1953125ULL,
    9765625ULL,
    48828125ULL,
    244140625ULL,
    1220703125ULL,
    6103515625ULL,
    30517578125ULL,
    152587890625ULL,
    762939453125ULL,
    3814697265625ULL,
    19073486328125ULL,
    95367431640625ULL,
    476837158203125ULL,
    2384185791015625ULL,
    11920928955078125ULL,
    59604644775390625ULL,
    298023223876953125ULL,
    1490116119384765625ULL,
    7450580596923828125ULL,
};

static u128 pow5(int k)
{
    return k < 28 ? (u128)pow5_u64[k] : (u128)pow5_u64[27] * 5;
}

static const uint64_t pow10_u64[19] = {1ULL,
                                       10ULL,
                                       100ULL,
                                       1000ULL,
                                       10000ULL,
                                       100000ULL,
                                       1000000ULL,
                                       10000000ULL,
                                       100000000ULL,
                                       1000000000ULL,
                                       10000000000ULL,
                                       100000000000ULL,
                                       1000000000000ULL,
                                       10000000000000ULL,
                                       100000000000000ULL,
                                       1000000000000000ULL,
                                       10000000000000000ULL,
                                       100000000000000000ULL,
                                       1000000000000000000ULL};

/* The p-digit form of a·10^k = ip + fp/2^t rounded half to even, in *q,
 * when it reads back (within [nlo, nhi] over 2^t, the ends included when M
 * is even); U = 10^(17 - p). Inlined with U a constant: no division. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline int round_to(uint64_t ip, u128 fp, int t, uint64_t U, u128 nlo, u128 nhi, int even,
                           uint64_t *q)
{
    uint64_t r = ip / U;
    const u128 rem = ((u128)(ip - r * U) << t) + fp; /* over 2^t, < U·2^t */
    const u128 half = (u128)U << t;                  /* twice rem compares with it */
    if (2 * rem > half || (2 * rem == half && (r & 1)))
        r++;
    const u128 c = ((u128)(r * U)) << t;
    *q = r;
    return !(c < nlo || c > nhi || (!even && (c == nlo || c == nhi)));
}

/*
 * The formatter's exact path, in integers (no rounding anywhere), for a
 * normal a = M·2^e > 0 with 1e-12 <= a < 1e17. With k = 16 - floor(log10 a)
 * the scaled value a·10^k = M·5^k·2^(e+k) lies in [1e16, 1e17); it and the
 * bounds of the interval that reads back to a, a ± half the gap to each
 * neighbour, are numerators over one power of two 2^t (fit in 128 bits:
 * 4M·5^28 < 2^121, t <= 68). For p = 15, 16, 17 the value rounded to p
 * digits (half to even, as printf) is the answer when it lies in that
 * interval (its ends included when M is even: strtod rounds a halfway
 * decimal to the even neighbour): the shortest of printf's correctly
 * rounded forms that reads back, with no strtod check. Why: printf and a
 * check per candidate made the frf.csv of `identify` cost 150 ns a number.
 * Returns 0 outside the range (the caller's other paths).
 */
static int format_u128(char *buf, int neg, uint64_t bits)
{
    const int ef = (int)((bits >> 52) & 0x7ffu);
    const uint64_t frac = bits & ((UINT64_C(1) << 52) - 1);
    if (ef == 0)
        return 0; /* subnormal: far outside the range */
    const uint64_t M = frac | (UINT64_C(1) << 52);
    const int e = ef - 1075; /* a = M·2^e */
    /* floor(log10 a) or one less, from a in [2^(ef-1023), 2^(ef-1022))
     * (78913 / 2^18 = log10 2 to 6 digits: exact over the range), then one
     * more when a >= 10^(E+1) by a comparison (inexact below 1, so only a
     * first guess: the loop below checks it) */
    int E = ((ef - 1023) * 78913) >> 18;
    {
        double a;
        memcpy(&a, &bits, sizeof a);
        const int up = E + 1;
        if (up >= 0 ? up <= 22 && a >= pow10_exact[up]
                    : up >= -22 && a * pow10_exact[-up] >= 1.0)
            E = up;
    }
    for (int tries = 0; tries < 2; tries++) {
        const int k = 16 - E;
        if (k < 0 || k > 28)
            return 0;
        const int sh = e + k; /* a·10^k = M·5^k·2^sh */
        /* numerators over 2^t: value 4M·5^k, bounds (4M ± 2)·5^k, the lower
         * one (4M - 1)·5^k at a power of two (the gap below is half) */
        const u128 f5 = pow5(k);
        u128 nv = k < 28 ? (u128)(4 * M) * pow5_u64[k] : (u128)(4 * M) * pow5_u64[27] * 5;
        u128 nhi = nv + 2 * f5;
        u128 nlo = nv - (frac == 0 && ef > 1 ? 1 : 2) * f5;
        int t = 2 - sh;
        if (t < 0) {
            nv <<= -t, nhi <<= -t, nlo <<= -t;
            t = 0;
        }
        if (t > 68)
            return 0;
        const uint64_t ip = (uint64_t)(nv >> t); /* integer part of a·10^k */
        const u128 fp = nv & (((u128)1 << t) - 1);
        if (ip >= pow10_u64[17]) {
            E++;
            continue;
        }
        if (ip < pow10_u64[16]) {
            E--;
            continue;
        }
        const int even = (M & 1) == 0;
        uint64_t q;
        int p = 15;
        if (!round_to(ip, fp, t, 100, nlo, nhi, even, &q)) {
            p = 16; /* 15 digits round to another double */
            if (!round_to(ip, fp, t, 10, nlo, nhi, even, &q)) {
                p = 17;
                if (!round_to(ip, fp, t, 1, nlo, nhi, even, &q))
                    return 0; /* unreachable: 17 digits always read back */
            }
        }
        int ee = E;
        if (q == pow10_u64[p]) { /* 9.99..→10.0: one digit more, exponent up */
            q = pow10_u64[p - 1];
            ee++;
        }
        return render_q(buf, neg, q, p, ee);
    }
    return 0;
}
#else
#define MRS_HAVE_U128 0
#endif

int mrs_io_format_exact(char *buf, double v)
{
    if (v == 0.0) {
        memcpy(buf, signbit(v) ? "-0" : "0", signbit(v) ? 3 : 2);
        return signbit(v) ? 2 : 1;
    }
    if (!isfinite(v))
        return snprintf(buf, 32, "%g", v);
#if MRS_HAVE_U128
    {
        uint64_t bits;
        memcpy(&bits, &v, sizeof bits);
        const int w = format_u128(buf, signbit(v) != 0, bits & ~(UINT64_C(1) << 63));
        if (w)
            return w;
    }
#endif
    return format_printf(buf, v);
}
