/* The recursions of the Butterworth filters (SPEC §5.1), written once and
 * compiled twice: in butter.c for any processor, and in butter_fma.c for
 * x86 processors with AVX2 and FMA (chosen at run time). The including file
 * defines, before including this one,
 *   KERN_FMA(a, b, c)   a*b + c rounded once, for doubles
 *   KERN_VFMA(a, b, c)  the same lane by lane, for kern_v4d
 * Each section is direct form II transposed, as scipy's _sosfilt, with its
 * multiply-adds fused:
 *   y  = b0 x + z0
 *   z0 = (b1 x + z1) - a1 y
 *   z1 = b2 x - a2 y
 * Fused, the state's path from one sample to the next is two operations
 * (y, then z0) instead of scipy's four: the recursion, which waits on that
 * path, runs twice as fast, and a fused operation rounds once, so the result
 * is at least as accurate. Both compilations give the same bits (a fused
 * multiply-add is correctly rounded in hardware and in libm's software),
 * so results do not depend on the processor. No include guard: each file
 * includes it once, with its own definitions. */

#include <stddef.h>
#include <string.h>

#include "dsp_internal.h"

#ifndef KERN_FMA
#error "define KERN_FMA and KERN_VFMA before including butter_kern.h"
#endif

/* What the recursions need of a filter (the object is butter.c's). */
typedef struct kern_filter {
    const double *sos; /* nsec x {b0, b1, b2, a0 = 1, a1, a2} */
    const double *zi;  /* nsec x 2: the steady state for a unit step */
    size_t nsec, padlen;
} kern_filter;

/* One section on a scalar: state z0, z1; xc in and out. */
#define KERN_SECTION(c, z0, z1, xc)                                                              \
    do {                                                                                       \
        const double y_ = KERN_FMA((c)[0], (xc), (z0));                                        \
        (z0) = KERN_FMA(-(c)[4], y_, KERN_FMA((c)[1], (xc), (z1)));                            \
        (z1) = KERN_FMA(-(c)[5], y_, (c)[2] * (xc));                                           \
        (xc) = y_;                                                                             \
    } while (0)

/* Causal filtering of n samples (y may be x) from the state zi, kept. */
static void kern_sosfilt(const double *sos, size_t nsec, double *zi, const double *x,
                         double *y, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        double xc = x[i];
        for (size_t s = 0; s < nsec; s++)
            KERN_SECTION(sos + 6 * s, zi[2 * s], zi[2 * s + 1], xc);
        y[i] = xc;
    }
}

/* The 8th-order case (four sections, SPEC §5.1's anti-alias filter) with
 * the eight state values in registers, in place over v[0..m) forwards
 * (dir = 1) or backwards (dir = -1): kern_sosfilt's arithmetic (the same
 * bits), without its state round trip through memory in every section of
 * every sample. */
static void kern_sosfilt4_inplace(const double *c, const double *zi0, double *v, size_t m,
                                  int dir)
{
    double a0 = zi0[0], a1 = zi0[1], b0 = zi0[2], b1 = zi0[3];
    double c0 = zi0[4], c1 = zi0[5], d0 = zi0[6], d1 = zi0[7];
    for (size_t k = 0; k < m; k++) {
        const size_t i = dir > 0 ? k : m - 1 - k;
        double xc = v[i];
        KERN_SECTION(c, a0, a1, xc);
        KERN_SECTION(c + 6, b0, b1, xc);
        KERN_SECTION(c + 12, c0, c1, xc);
        KERN_SECTION(c + 18, d0, d1, xc);
        v[i] = xc;
    }
}

/* ---- several channels in the lanes of one recursion ---------------------- */

/* One channel's 8th-order recursion is latency bound (each sample waits for
 * the previous one), so lanes that are independent recursions come almost
 * for free. Each lane does kern_sosfilt4_inplace's operations in its order,
 * so every lane equals the one-channel path to the bit. GCC/clang vector
 * extensions: without AVX the compiler splits a 4-lane operation into two
 * SSE2 ones. */
#define KERN_LANES 4
typedef double kern_v4d __attribute__((vector_size(KERN_LANES * sizeof(double))));

/* sample j of a channel: x[j] + k (z[j] + z0) when z, else x[j] */
static inline double kern_chan_at(const mrs_dsp_chan *ch, size_t j)
{
    return ch->z ? ch->x[j] + ch->k * (ch->z[j] + ch->z0) : ch->x[j];
}

/* sample i of the odd extension of a channel (n samples, e on each side) */
static inline double kern_ext_at(const mrs_dsp_chan *ch, size_t n, size_t e, size_t i)
{
    if (i < e)
        return 2.0 * kern_chan_at(ch, 0) - kern_chan_at(ch, e - i);
    if (i < e + n)
        return kern_chan_at(ch, i - e);
    return 2.0 * kern_chan_at(ch, n - 1) - kern_chan_at(ch, n - 2 - (i - e - n));
}

/* KERN_SECTION on all lanes (nc: the negated a1, a2); KERN_VFMA's
 * arguments are named values, so a lane-by-lane macro evaluates nothing twice */
#define KERN_SECTION4(cs, nc, z0, z1, xc)                                                        \
    do {                                                                                       \
        const kern_v4d y_ = KERN_VFMA((cs)[0], (xc), (z0));                                    \
        const kern_v4d t_ = KERN_VFMA((cs)[1], (xc), (z1));                                    \
        const kern_v4d u_ = (cs)[2] * (xc);                                                    \
        (z0) = KERN_VFMA((nc)[0], y_, t_);                                                     \
        (z1) = KERN_VFMA((nc)[1], y_, u_);                                                     \
        (xc) = y_;                                                                             \
    } while (0)

/* the eight states are named variables, not an array: GCC kept an array in
 * memory and stored all of it at every sample, which bound the loop */
#define KERN_CASCADE4(xc)                                                                      \
    do {                                                                                       \
        KERN_SECTION4(C[0], N[0], z0, z1, xc);                                                 \
        KERN_SECTION4(C[1], N[1], z2, z3, xc);                                                 \
        KERN_SECTION4(C[2], N[2], z4, z5, xc);                                                 \
        KERN_SECTION4(C[3], N[3], z6, z7, xc);                                                 \
    } while (0)

/* nl = 1..KERN_LANES channels of the four-section case (a constant where it
 * is inlined); work holds KERN_LANES (n + 2e) doubles, of which the forward
 * pass fills nl (n + 2e), lane-interleaved: only the channels' lanes are
 * stored (fewer pages to fault in), a vector load takes the next sample's
 * first lanes into the unused ones, whose results are never kept. */
static inline __attribute__((always_inline)) void
kern_filtfilt4_lanes(const kern_filter *bw, size_t nl, const mrs_dsp_chan *x, size_t n, size_t q,
                     size_t first, size_t count, double *const *y, double *work)
{
    const size_t e = bw->padlen, m = n + 2 * e;
    const mrs_dsp_chan *xs[KERN_LANES];
    for (size_t c = 0; c < KERN_LANES; c++)
        xs[c] = &x[c < nl ? c : 0];
    kern_v4d C[4][3], N[4][2], Z[8], v;
    for (size_t s = 0; s < 4; s++)
        for (size_t c = 0; c < KERN_LANES; c++) {
            for (size_t k = 0; k < 3; k++)
                C[s][k][c] = bw->sos[6 * s + k];
            N[s][0][c] = -bw->sos[6 * s + 4];
            N[s][1][c] = -bw->sos[6 * s + 5];
        }
    for (size_t k = 0; k < 8; k++)
        for (size_t c = 0; c < KERN_LANES; c++)
            Z[k][c] = bw->zi[k];

    /* forward pass from the steady state scaled by ext[0] */
    for (size_t c = 0; c < KERN_LANES; c++)
        v[c] = kern_ext_at(xs[c], n, e, 0);
    kern_v4d z0 = Z[0] * v, z1 = Z[1] * v, z2 = Z[2] * v, z3 = Z[3] * v;
    kern_v4d z4 = Z[4] * v, z5 = Z[5] * v, z6 = Z[6] * v, z7 = Z[7] * v;
    /* in blocks: the block's extended input is first written interleaved
     * into work (in cache), then filtered in place. Gathering the lanes
     * inside the recursion instead made the compiler merge the loads into
     * the register of the previous sample's output: a false dependency that
     * doubled the time. */
    for (size_t i0 = 0; i0 < m; i0 += 256) {
        const size_t i1 = m - i0 < 256 ? m : i0 + 256;
        const size_t a = i0 > e ? i0 : e, b = i1 < e + n ? i1 : e + n;
        for (size_t i = i0; i < i1; i++)
            if (i < a || i >= b)
                for (size_t c = 0; c < nl; c++)
                    work[nl * i + c] = kern_ext_at(xs[c], n, e, i);
        for (size_t c = 0; c < nl && a < b; c++) {
            const double *xc = xs[c]->x, *zc = xs[c]->z;
            const double k = xs[c]->k, zs = xs[c]->z0;
            double *o = work + c;
            if (zc)
                for (size_t i = a; i < b; i++)
                    o[nl * i] = xc[i - e] + k * (zc[i - e] + zs); /* as kern_chan_at */
            else
                for (size_t i = a; i < b; i++)
                    o[nl * i] = xc[i - e];
        }
        for (size_t i = i0; i < i1; i++) {
            kern_v4d xv; /* not v: a variable whose address memcpy takes stays in memory */
            memcpy(&xv, work + nl * i, sizeof xv);
            KERN_CASCADE4(xv);
            for (size_t c = 0; c < nl; c++) /* lane by lane from the register */
                work[nl * i + c] = xv[c];
        }
    }

    /* backward pass from the steady state scaled by its first sample (the
     * forward pass's last), down to the first sample kept */
    memcpy(&v, work + nl * (m - 1), sizeof v);
    z0 = Z[0] * v, z1 = Z[1] * v, z2 = Z[2] * v, z3 = Z[3] * v;
    z4 = Z[4] * v, z5 = Z[5] * v, z6 = Z[6] * v, z7 = Z[7] * v;
    if (count == 0)
        return;
    size_t j = count - 1, keep = e + first + j * q;
    for (size_t i = m; i-- > 0;) {
        kern_v4d xv;
        memcpy(&xv, work + nl * i, sizeof xv);
        KERN_CASCADE4(xv);
        if (i == keep) {
            for (size_t c = 0; c < nl; c++)
                y[c][j] = xv[c];
            if (j == 0)
                break;
            j--;
            keep -= q;
        }
    }
}

/* kern_filtfilt4_lanes for nl = 1..4, each a constant. */
static void kern_filtfilt4(const kern_filter *bw, size_t nl, const mrs_dsp_chan *x, size_t n,
                           size_t q, size_t first, size_t count, double *const *y, double *work)
{
    switch (nl) {
    case 1: kern_filtfilt4_lanes(bw, 1, x, n, q, first, count, y, work); break;
    case 2: kern_filtfilt4_lanes(bw, 2, x, n, q, first, count, y, work); break;
    case 3: kern_filtfilt4_lanes(bw, 3, x, n, q, first, count, y, work); break;
    default: kern_filtfilt4_lanes(bw, 4, x, n, q, first, count, y, work); break;
    }
}
