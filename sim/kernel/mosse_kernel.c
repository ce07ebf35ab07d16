// SPDX-License-Identifier: BSD-2-Clause
/*
 * mosse_kernel.c -- a compiled copy of the tracker's hot bit-exact models.
 *
 * The numpy models stay the specification; this file copies them operation
 * by operation, so that every result and every flag is identical:
 *
 *   mk_fft2d   rtl/fft/model.py   fft2d / fft1d   (R2^2 SDF, DIF)
 *   mk_cmul    rtl/cmul_model.py  cmul_model      (P = F * Hc, full plane)
 *   mk_update  rtl/update_model.py update_model   (A, B running average)
 *   mk_divide  rtl/update_model.py divide_model   (Hc = A / (B + reg))
 *
 * Number ranges.  The FFT works on int64 as the model does: with at most
 * 32-bit data and 30-bit twiddles a product is below 2**60 and the sum of two
 * below 2**61, so nothing can wrap.  The coefficient path, which the model
 * computes in Python ints, uses __int128 here; the Python loader checks the
 * input ranges that make every intermediate fit (see sim/kernel/__init__.py).
 *
 * Shifts of negative values: gcc defines >> of a negative signed integer as
 * an arithmetic shift (floor), which is exactly Python's >> on ints and on
 * numpy int64.  Left shifts of possibly negative values are written as
 * multiplications by a power of two, which is defined and exact.
 */

#include <stdint.h>
#include <string.h>

#ifndef __SIZEOF_INT128__
#error "the kernel needs __int128 (gcc or clang on a 64-bit target)"
#endif

typedef int64_t i64;
typedef __int128 i128;
typedef unsigned __int128 u128;

/* Rounding modes, in the order of rtl.spec.fixed.ROUNDING_MODES. */
enum { MODE_TRUNC = 0, MODE_HALF_UP = 1, MODE_CONVERGENT = 2 };

#define MK_ABI 3
int mk_abi(void) { return MK_ABI; }

/* ------------------------------------------------------------------------ */
/* rtl.spec.fixed.round_shift, for s > 0.                                    */
/*   trunc:      floor(x / 2**s)                                             */
/*   half_up:    floor((x + 2**(s-1)) / 2**s)       ties toward +infinity    */
/*   convergent: the same, minus one where x was exactly on a tie and the    */
/*               result is odd (ties to even).  The tie test (x & mask) ==   */
/*               half reads the two's complement low bits, as Python's & on  */
/*               negative ints does.                                         */
/* ------------------------------------------------------------------------ */

static inline i64 rs64(i64 x, int s, int mode)
{
    if (s <= 0)
        return x;               /* the FFT schedules only hold 0 or 1 */
    if (mode == MODE_TRUNC)
        return x >> s;
    i64 half = (i64)1 << (s - 1);
    i64 q = (x + half) >> s;
    if (mode == MODE_CONVERGENT && (x & (((i64)1 << s) - 1)) == half)
        q -= q & 1;
    return q;
}

static inline i128 rs128(i128 x, int s, int mode)
{
    if (mode == MODE_TRUNC)
        return x >> s;
    i128 half = (i128)1 << (s - 1);
    i128 q = (x + half) >> s;
    if (mode == MODE_CONVERGENT && (x & (((i128)1 << s) - 1)) == half)
        q -= q & 1;
    return q;
}

/* rtl.spec.fixed.saturate (signed, not symmetric): clamp, and make the   */
/* sticky flag true when anything was clamped.                            */
static inline i64 sat64(i64 x, i64 lo, i64 hi, int *over)
{
    *over |= (x > hi) | (x < lo);  /* branch-free: the FFT's inner loop */
    return x > hi ? hi : x < lo ? lo : x;
}

static inline i128 sat128(i128 x, i128 lo, i128 hi, int *over)
{
    if (x > hi) { *over = 1; return hi; }
    if (x < lo) { *over = 1; return lo; }
    return x;
}

/* ------------------------------------------------------------------------ */
/* FFT                                                                       */
/* ------------------------------------------------------------------------ */

/* The stage functions take the rounding mode as an argument and are always */
/* inlined into fft_lines_mode, which fft_lines calls with a constant mode: */
/* one specialised copy per mode, without a mode test per sample.           */
#define INLINE static inline __attribute__((always_inline))

/* One transform's constants (rtl/fft/model.py: fft1d's arguments), applied
 * to `len` lines at once: sample p of line j is x[p*len + j].  Running the
 * inner loop over the lines keeps it long and contiguous for every stage
 * (the blocks of the last stages hold only 2 or 4 samples). */
typedef struct {
    int n;              /* points, a power of two >= 4 */
    int len;            /* lines transformed together */
    const i64 *c, *d;   /* twiddle_table(n, tw): W_n^k = (c + j d) / 2**tf */
    const int *scaling; /* right shift of each butterfly stage */
    int inverse;        /* conjugated twiddles, +j in BF2II */
    int tf;             /* twiddle fraction bits, twiddle_width - 2 */
    i64 lo, hi;         /* fft_width signed bounds */
} line_t;

/* model._finish: round_shift(v, s, rounding), then saturate(v, width). */
#define FIN(v, s) sat64(rs64((v), (s), mode), L->lo, L->hi, &over)

/* Butterfly of sample rows u and v (all lines): u <- FIN(u + w),
 * v <- FIN(u - w), where w is v itself (rot = 0), -j*v (rot = 1: w = vi - j vr)
 * or +j*v (rot = -1: w = -vi + j vr); the rotation is exact. */
INLINE int butterfly(const line_t *L, i64 *xu, i64 *yu, i64 *xv, i64 *yv, int s, int rot,
                     int mode)
{
    int over = 0;
    for (int j = 0; j < L->len; j++) {
        i64 wr = rot == 0 ? xv[j] : rot > 0 ? yv[j] : -yv[j];
        i64 wi = rot == 0 ? yv[j] : rot > 0 ? -xv[j] : xv[j];
        i64 ur = xu[j], ui = yu[j];
        xu[j] = FIN(ur + wr, s);
        xv[j] = FIN(ur - wr, s);
        yu[j] = FIN(ui + wi, s);
        yv[j] = FIN(ui - wi, s);
    }
    return over;
}

/* BF2I on blocks of m: sample p with p + m/2; the sum goes to p. */
INLINE int bf2i(const line_t *L, i64 *x, i64 *y, int m, int s, int mode)
{
    int over = 0, h = m / 2, n = L->len;
    for (int base = 0; base < L->n; base += m)
        for (int p = base; p < base + h; p++)
            over |= butterfly(L, x + (long)p * n, y + (long)p * n, x + (long)(p + h) * n,
                              y + (long)(p + h) * n, s, 0, mode);
    return over;
}

/* BF2II on blocks of m: p with p + m/4 inside each half; in the second half
 * the lower input is first multiplied by -j (forward) or +j (inverse). */
INLINE int bf2ii(const line_t *L, i64 *x, i64 *y, int m, int s, int mode)
{
    int over = 0, q = m / 4, n = L->len;
    for (int blk = 0; blk < L->n; blk += m)
        for (int half = 0; half < 2; half++) {
            int rot = half ? (L->inverse ? -1 : 1) : 0;
            for (int u = blk + half * (m / 2); u < blk + half * (m / 2) + q; u++)
                over |= butterfly(L, x + (long)u * n, y + (long)u * n, x + (long)(u + q) * n,
                                  y + (long)(u + q) * n, s, rot, mode);
        }
    return over;
}

/* Twiddle stage on blocks of m: position k*m/4 + n3 (k = k1*2 + k2) is
 * multiplied by W_m^(n3*(k1 + 2*k2)), i.e. table entry e*(n/m) with
 * e = kk[k]*n3 mod m (m a power of two: a mask, not a division).  Both
 * partial products are summed exactly, then rounded by tf bits and
 * saturated. */
INLINE int twiddle(const line_t *L, i64 *x, i64 *y, int m, int mode)
{
    static const int kk[4] = {0, 2, 1, 3};
    int over = 0, q = m / 4, step = L->n / m;
    for (int blk = 0; blk < L->n; blk += m)
        for (int k = 0; k < 4; k++)
            for (int n3 = 0; n3 < q; n3++) {
                int idx = ((kk[k] * n3) & (m - 1)) * step;
                i64 c = L->c[idx], d = L->inverse ? -L->d[idx] : L->d[idx];
                i64 *xp = x + (long)(blk + k * q + n3) * L->len;
                i64 *yp = y + (long)(blk + k * q + n3) * L->len;
                for (int j = 0; j < L->len; j++) {
                    i64 a = xp[j], b = yp[j];
                    xp[j] = FIN(a * c - b * d, L->tf);
                    yp[j] = FIN(a * d + b * c, L->tf);
                }
            }
    return over;
}

/* model.fft1d on all lines, in place, output in bit-reversed order; the
 * stage sequence is model.stage_plan(n).  Returns the overflow flag. */
INLINE int fft_lines_mode(const line_t *L, i64 *x, i64 *y, int mode)
{
    int over = 0, stage = 0, m = L->n;
    while (m >= 4) {
        over |= bf2i(L, x, y, m, L->scaling[stage++], mode);
        over |= bf2ii(L, x, y, m, L->scaling[stage++], mode);
        if (m > 4)
            over |= twiddle(L, x, y, m, mode);
        m /= 4;
    }
    if (m == 2)
        over |= bf2i(L, x, y, 2, L->scaling[stage], mode);
    return over;
}

static int fft_lines(const line_t *L, i64 *x, i64 *y, int mode)
{
    switch (mode) {
    case MODE_TRUNC: return fft_lines_mode(L, x, y, MODE_TRUNC);
    case MODE_HALF_UP: return fft_lines_mode(L, x, y, MODE_HALF_UP);
    default: return fft_lines_mode(L, x, y, MODE_CONVERGENT);
    }
}

/* model.bitrev: br[k] = k with its log2(n) bits reversed. */
static void bitrev(int *br, int n)
{
    for (int k = 0; k < n; k++) {
        int r = 0, v = k;
        for (int b = 1; b < n; b <<= 1) {
            r = (r << 1) | (v & 1);
            v >>= 1;
        }
        br[k] = r;
    }
}

#define MAXN 1024   /* FixedParams: windows of 8 .. 1024 */

/*
 * model.fft2d: rows (w points, row schedule), each written back at its
 * bit-reversed address so the row result is in natural order; then columns
 * (h points, column schedule) the same way.
 *   rows:    the input is transposed into tx/ty (w samples x h lines), all
 *            rows are transformed together, and transposed back into
 *            ore/oim with the bit reversal;
 *   columns: ore/oim already hold h samples x w lines; transformed in
 *            place, then the sample rows are copied back in bit-reversed
 *            order through tx/ty.
 * scratch: 2*h*w int64.  Returns the overflow flag (0/1), -1 if an input is
 * outside the fft_width signed range (the model raises ValueError there),
 * or -2 if a size is not a power of two in 4 .. MAXN.
 */
int mk_fft2d(int h, int w, const i64 *re, const i64 *im, i64 *ore, i64 *oim,
             const i64 *cw, const i64 *dw, const int *srow,
             const i64 *ch, const i64 *dh, const int *scol,
             int width, int twiddle_width, int mode, int inverse, i64 *scratch)
{
    if (h < 4 || w < 4 || h > MAXN || w > MAXN || (h & (h - 1)) || (w & (w - 1)))
        return -2;
    i64 lo = -((i64)1 << (width - 1)), hi = ((i64)1 << (width - 1)) - 1;
    long hw = (long)h * w;
    for (long i = 0; i < hw; i++)
        if (re[i] < lo || re[i] > hi || im[i] < lo || im[i] > hi)
            return -1;
    int over = 0, brw[MAXN], brh[MAXN];
    i64 *tx = scratch, *ty = scratch + hw;
    bitrev(brw, w);
    bitrev(brh, h);
    line_t row = {w, h, cw, dw, srow, inverse, twiddle_width - 2, lo, hi};
    line_t col = {h, w, ch, dh, scol, inverse, twiddle_width - 2, lo, hi};
    for (int r = 0; r < h; r++)
        for (int u = 0; u < w; u++) {
            tx[(long)u * h + r] = re[(long)r * w + u];
            ty[(long)u * h + r] = im[(long)r * w + u];
        }
    over |= fft_lines(&row, tx, ty, mode);
    for (int r = 0; r < h; r++)
        for (int k = 0; k < w; k++) {
            ore[(long)r * w + k] = tx[(long)brw[k] * h + r];
            oim[(long)r * w + k] = ty[(long)brw[k] * h + r];
        }
    over |= fft_lines(&col, ore, oim, mode);
    memcpy(tx, ore, hw * sizeof(i64));
    memcpy(ty, oim, hw * sizeof(i64));
    for (int k = 0; k < h; k++) {
        memcpy(ore + (long)k * w, tx + (long)brh[k] * w, w * sizeof(i64));
        memcpy(oim + (long)k * w, ty + (long)brh[k] * w, w * sizeof(i64));
    }
    return over;
}

/* ------------------------------------------------------------------------ */
/* Correlation product                                                       */
/* ------------------------------------------------------------------------ */

/* round_shift by s (s <= 0: exact left shift by -s), then saturate to      */
/* [lo, hi].  For s < 0 the value is first clamped to +-2*hi: anything      */
/* beyond saturates to the same bound after the shift as before it, and the */
/* clamp keeps the shifted value inside 128 bits.                           */
static inline i64 shift_sat(i128 x, int s, int mode, i64 lo, i64 hi, int *over)
{
    if (s > 0)
        return (i64)sat128(rs128(x, s, mode), lo, hi, over);
    i128 big = (i128)hi * 2 + 2;
    if (x > big) x = big;
    if (x < -big) x = -big;
    return (i64)sat128(x * ((i128)1 << -s), lo, hi, over);
}

/*
 * cmul_model over the full h x w plane.  Hc is stored for u = 0 .. w/2
 * (hw = w/2 + 1 columns); for u > w/2 it reads conj(Hc(w - u, (h - v) % h)).
 * The conjugate is folded into the signs of the 128-bit sums, so it is exact
 * for any stored value, -2**63 included (the model's Python ints are).
 *   P = sat(round_shift(F * Hc, s, mode), fft_width), per component, with
 *   the two partial products summed exactly first.
 * Returns the overflow flag.
 */
int mk_cmul(int h, int w, const i64 *fr, const i64 *fi, const i64 *hr, const i64 *hi_,
            i64 *pr, i64 *pi, int s, int mode, int width)
{
    int over = 0, hw = w / 2 + 1;
    i64 lo = -((i64)1 << (width - 1)), hi = ((i64)1 << (width - 1)) - 1;
    for (int v = 0; v < h; v++) {
        for (int u = 0; u < w; u++) {
            int conj = u > w / 2;
            int vh = conj ? (h - v) % h : v, uh = conj ? w - u : u;
            i64 c = hr[(long)vh * hw + uh], d = hi_[(long)vh * hw + uh];
            long i = (long)v * w + u;
            i64 a = fr[i], b = fi[i];
            /* 64 x 64 -> 128-bit products (one multiply each) */
            i128 ac = (i128)a * c, bd = (i128)b * d, ad = (i128)a * d, bc = (i128)b * c;
            /* with conj, Hc = c - j d: re = a c + b d, im = b c - a d */
            pr[i] = shift_sat(conj ? ac + bd : ac - bd, s, mode, lo, hi, &over);
            pi[i] = shift_sat(conj ? bc - ad : ad + bc, s, mode, lo, hi, &over);
        }
    }
    return over;
}

/* ------------------------------------------------------------------------ */
/* Update and division                                                       */
/* ------------------------------------------------------------------------ */

/*
 * update_model over n entries (out-of-place):
 *   TA = (G*Fr << sa) - j (G*Fi << sa),  TB = (Fr**2 + Fi**2) << sb
 *   X' = sat(X - (X >> e) + (T >> e), coef_width)   for X in A_re, A_im, B
 * >> is floor, as in the model.  Returns the overflow flag.
 */
int mk_update(long n, const i64 *are, const i64 *aim, const i64 *b,
              const i64 *fr, const i64 *fi, const i64 *g,
              i64 *nre, i64 *nim, i64 *nb, int sa, int sb, int e, int coef_width)
{
    int over = 0;
    i128 lo = -((i128)1 << (coef_width - 1)), hi = ((i128)1 << (coef_width - 1)) - 1;
    i128 ka = (i128)1 << sa, kb = (i128)1 << sb;
    for (long i = 0; i < n; i++) {
        i128 f_r = fr[i], f_i = fi[i], gg = g[i];
        i128 ta_r = gg * f_r * ka;
        i128 ta_i = -(gg * f_i * ka);
        i128 tb = (f_r * f_r + f_i * f_i) * kb;
        i128 x;
        x = are[i];
        nre[i] = (i64)sat128(x - (x >> e) + (ta_r >> e), lo, hi, &over);
        x = aim[i];
        nim[i] = (i64)sat128(x - (x >> e) + (ta_i >> e), lo, hi, &over);
        x = b[i];
        nb[i] = (i64)sat128(x - (x >> e) + (tb >> e), lo, hi, &over);
    }
    return over;
}

/* update_model._div: sign(a) * min((|a| << h_frac) // d, top), d > 0; the */
/* quotient of two non-negative numbers, so truncation and floor agree.    */
static inline i64 div1(i64 a, u128 d, int h_frac, i64 top)
{
    u128 mag = a < 0 ? (u128)(-(i128)a) : (u128)a;
    u128 num = mag << h_frac;
    u128 q;
    if ((num >> 64) == 0 && (d >> 64) == 0)
        q = (uint64_t)num / (uint64_t)d;   /* same quotient, much cheaper */
    else
        q = num / d;
    i64 r = q > (u128)top ? top : (i64)q;
    return a < 0 ? -r : r;
}

/*
 * divide_model over n entries: D = B + reg_q (exact, 128 bits); D <= 0
 * gives 0 and the divide-by-zero flag; otherwise each component is
 * div1(A, D), i.e. truncated toward zero and saturated symmetrically to
 * h_width bits.  Returns the divide-by-zero flag.
 */
int mk_divide(long n, const i64 *are, const i64 *aim, const i64 *b,
              i64 *hr, i64 *hi, i64 reg_q, int h_frac, int h_width)
{
    int div0 = 0;
    i64 top = (i64)(((u128)1 << (h_width - 1)) - 1);
    for (long i = 0; i < n; i++) {
        i128 d = (i128)b[i] + reg_q;
        if (d <= 0) {
            hr[i] = 0;
            hi[i] = 0;
            div0 = 1;
            continue;
        }
        hr[i] = div1(are[i], (u128)d, h_frac, top);
        hi[i] = div1(aim[i], (u128)d, h_frac, top);
    }
    return div0;
}
