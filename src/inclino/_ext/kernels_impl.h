/* The loops of the compiled kernels, included once per instruction set by kernels.c with
 * KSFX(name) naming this instance (name_base, name_avx2, name_avx512) and the matching
 * `#pragma GCC target` in force, so that the vectoriser uses that set's registers and calls
 * that set's variant of the vector math library. Not a header of its own. */

#undef KSFX_FMA
#undef KSFX_FMAF
#ifdef __FMA__
#define KSFX_FMA(a, b, c) __builtin_fma(a, b, c)
#define KSFX_FMAF(a, b, c) __builtin_fmaf(a, b, c)
#else
#define KSFX_FMA(a, b, c) ((a) * (b) + (c))
#define KSFX_FMAF(a, b, c) ((a) * (b) + (c))
#endif

/* A float32 atan2 evaluated in double and rounded once: the float32 kernels' atan2 before
 * atan2f_p below, built instead of it with -DINCLINO_ATAN2F_DOUBLE (to compare speeds).
 * Within 2 ulp of float32 (glibc's AVX2 atan2f is up to 2.7 ulp off). With t = min / max
 * of |y|, |x| in [0, 1] (a float32 quotient, 0.5 ulp) and s = t^2: atan t = t + t s P(s), P
 * the degree-10 least-squares fit on Chebyshev nodes of (atan t - t) / t^3, relative error
 * 3.2e-10 on [0, 1] (0.005 ulp of float32); then pi/2 - (.) if |y| > |x|, pi - (.) if
 * x < 0 (or -0), the sign of y: 1.2 ulp of float32 at most on the tests' sphere and edges
 * (the quotient's rounding and the final one; tests/test_kernels.py). */
static inline __attribute__((always_inline)) float KSFX(atan2f_d)(float yf, float xf)
{
    const float ayf = fabsf(yf), axf = fabsf(xf);
    const int swap = ayf > axf;
    const float mn = swap ? axf : ayf, mx = swap ? ayf : axf;
    const double t = (double)(mx > 0.0f ? mn / mx : 0.0f);
    const double s = t * t;
    double p = -0.0009605419518689081;
    p = KSFX_FMA(p, s, 0.0063294375920288);
    p = KSFX_FMA(p, s, -0.019523064673945892);
    p = KSFX_FMA(p, s, 0.038638824642993494);
    p = KSFX_FMA(p, s, -0.057831137191812265);
    p = KSFX_FMA(p, s, 0.07427486385107457);
    p = KSFX_FMA(p, s, -0.09039460931658128);
    p = KSFX_FMA(p, s, 0.11105133014235925);
    p = KSFX_FMA(p, s, -0.14285352033987217);
    p = KSFX_FMA(p, s, 0.19999991338081813);
    p = KSFX_FMA(p, s, -0.3333333329880771);
    double r = KSFX_FMA(t * s, p, t);
    r = swap ? 1.5707963267948966 - r : r;
    r = copysignf(1.0f, xf) < 0.0f ? 3.141592653589793 - r : r;
    return (float)copysign(r, (double)yf);
}

/* the bits of a float32, and back */
static inline __attribute__((always_inline)) uint32_t KSFX(f2u)(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

static inline __attribute__((always_inline)) float KSFX(u2f)(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* The float32 kernels' atan2, all in float32 (8 lanes under AVX2): t = min / max of |y|,
 * |x| in [0, 1]; atan t = t + t s P(s), s = t^2, P of degree 8 with float32 coefficients
 * (minimax of the relative error by Lawson iterations, each coefficient rounded to float32
 * and the rest refitted: 0.044 ulp on [0, 1]). The quotient's rounding (up to half an ulp
 * of t) stays: taking it back costs a second division, about 8% of the float32 tilt, and
 * the error is within the stated 2 ulp without it. Then base +/- (t + c), base 0, pi/2, pi
 * (pi/2 as two floats), with the first sum's rounding recovered exactly (Fast2Sum), and the
 * sign of y. Error: at most 1.51 ulp, measured on 2.1e7 random float32 pairs (exponents
 * -30 to 30, a third of them with |y| near |x|) against the double atan2, and within 2 ulp
 * of mpmath on the tests' sphere and edges (tests/test_kernels.py). Branch-free: the
 * vectoriser if-converts every select.
 * careful (a constant): inf, NaN and signed zeros as atan2's (C99 Annex F). Without it the
 * same arithmetic, valid only where 0 < max(|y|, |x|) < inf and neither is NaN (the tilt
 * loop's first pass, whose runs are proven to hold only such inputs; a run that is not
 * proven is computed again with careful = 1). The two agree bit for bit on those inputs:
 * careful only adds selects for the others. */
static inline __attribute__((always_inline)) float KSFX(atan2f_core)(float y, float x,
                                                                     const int careful)
{
    const float ay = fabsf(y), ax = fabsf(x);
    const int swap = ay > ax;
    const float mn = swap ? ax : ay, mx = swap ? ay : ax;
    float t = mn / mx;
    if (careful) {
        /* inf/inf: t = 1; 0/0: t = 0; NaN propagates through the quotient */
        t = mx > 0.0f ? t : 0.0f;
        t = mn == INFINITY ? 1.0f : t;
        t = (mn != mn) | (mx != mx) ? x + y : t;
    }
    const float s = t * t;
    float p = -1.790125505e-03f;
    p = KSFX_FMAF(p, s, 1.089856680e-02f);
    p = KSFX_FMAF(p, s, -3.114709258e-02f);
    p = KSFX_FMAF(p, s, 5.792567506e-02f);
    p = KSFX_FMAF(p, s, -8.401510864e-02f);
    p = KSFX_FMAF(p, s, 1.095148996e-01f);
    p = KSFX_FMAF(p, s, -1.426410079e-01f);
    p = KSFX_FMAF(p, s, 1.999853402e-01f);
    p = KSFX_FMAF(p, s, -3.333329856e-01f);
    const float c = (t * s) * p;     /* atan t - t */
    /* result = base + sgn (t + c): base 0, pi/2 (swap), pi (x < 0), pi/2 (both); the sign
     * flips and the base selects on the bits (sign of x: x < 0 or -0, or a NaN's) */
    const uint32_t xb = KSFX(f2u)(x);
    const uint32_t negm = 0u - (xb >> 31); /* all ones where x has its sign bit */
    const uint32_t flip = (xb & 0x80000000u) ^ (swap ? 0x80000000u : 0u);
    const float hpi_hi = 1.57079637e+00f, hpi_lo = -4.37113883e-08f;
    const float bhi = swap ? hpi_hi : KSFX(u2f)(KSFX(f2u)(2.0f * hpi_hi) & negm);
    const float blo = swap ? hpi_lo : KSFX(u2f)(KSFX(f2u)(2.0f * hpi_lo) & negm);
    const float st = KSFX(u2f)(KSFX(f2u)(t) ^ flip), sc = KSFX(u2f)(KSFX(f2u)(c) ^ flip);
    const float h = bhi + st;
    const float err = (bhi - h) + st;      /* exact (Fast2Sum: |bhi| >= |st| or bhi = 0) */
    const float r = h + ((blo + sc) + err);
    return copysignf(r, y);
}

/* atan2 of any float32 pair (see atan2f_core) */
static inline __attribute__((always_inline)) float KSFX(atan2f_p)(float y, float x)
{
    return KSFX(atan2f_core)(y, x, 1);
}

/* atan2 where 0 < max(|y|, |x|) < inf, no NaN (see atan2f_core) */
static inline __attribute__((always_inline)) float KSFX(atan2f_finite)(float y, float x)
{
    return KSFX(atan2f_core)(y, x, 0);
}

/* The float32 kernels' asin: the double one (vector math library), rounded once. */
static inline __attribute__((always_inline)) float KSFX(asinf_d)(float u)
{
    return (float)asin((double)u);
}

/* The float instance of the shared formulas for this instruction set, with the two above. */
#define INCLINO_T float
#define INCLINO_SFX(name) KSFX(name##_f)
#define INCLINO_SQRT sqrtf
#ifdef INCLINO_ATAN2F_DOUBLE
#define INCLINO_ATAN2 KSFX(atan2f_d)
#else
#define INCLINO_ATAN2 KSFX(atan2f_p)
#endif
#define INCLINO_ASIN KSFX(asinf_d)
#define INCLINO_TMAX 3.40282347e+38f
#include "inclino_formulas_t.h"
#undef INCLINO_T
#undef INCLINO_SFX
#undef INCLINO_SQRT
#undef INCLINO_ATAN2
#undef INCLINO_ASIN
#undef INCLINO_TMAX

/* Again with the atan2 for finite, non-zero arguments (only its angles are used: the tilt
 * loop's first pass); without INCLINO_ATAN2F_DOUBLE. */
#ifndef INCLINO_ATAN2F_DOUBLE
#define INCLINO_T float
#define INCLINO_SFX(name) KSFX(name##_ffin)
#define INCLINO_SQRT sqrtf
#define INCLINO_ATAN2 KSFX(atan2f_finite)
#define INCLINO_ASIN KSFX(asinf_d)
#define INCLINO_TMAX 3.40282347e+38f
#include "inclino_formulas_t.h"
#undef INCLINO_T
#undef INCLINO_SFX
#undef INCLINO_SQRT
#undef INCLINO_ATAN2
#undef INCLINO_ASIN
#undef INCLINO_TMAX
#endif

/* The first pass's float32 loads under AVX2: n (a multiple of 8) vectors a[3 i + k] into
 * x[i], y[i], z[i], by 128-bit loads and in-lane shuffles (the vectoriser's stride-3 loads
 * take lane-crossing permutes, which compete with the atan2 for the same ports). */
#if KSFX_AVX2_INTRINSICS
#define KSFX_TILT_SOA 1
static inline __attribute__((always_inline)) void KSFX(deint3_f)(const float *restrict p,
                                                                 size_t n, float *restrict x,
                                                                 float *restrict y,
                                                                 float *restrict z)
{
    for (size_t i = 0; i < n; i += 8, p += 24) {
        /* lanes: x0 y0 z0 x1 | x4 y4 z4 x5, y1 z1 x2 y2 | y5 z5 x6 y6, z2 x3 y3 z3 | z6 x7 y7 z7 */
        const __m256 m03 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p)),
                                                _mm_loadu_ps(p + 12), 1);
        const __m256 m14 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 4)),
                                                _mm_loadu_ps(p + 16), 1);
        const __m256 m25 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 8)),
                                                _mm_loadu_ps(p + 20), 1);
        const __m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2)); /* x2 y2 x3 y3 */
        const __m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1)); /* y0 z0 y1 z1 */
        _mm256_storeu_ps(x + i, _mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0)));
        _mm256_storeu_ps(y + i, _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0)));
        _mm256_storeu_ps(z + i, _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1)));
    }
}
#else
#define KSFX_TILT_SOA 0
static inline void KSFX(deint3_f)(const float *restrict p, size_t n, float *restrict x,
                                  float *restrict y, float *restrict z)
{
    for (size_t i = 0; i < n; ++i) {
        x[i] = p[3 * i];
        y[i] = p[3 * i + 1];
        z[i] = p[3 * i + 2];
    }
}
#endif

/* ---- tilt: (n, 3) vectors -> pitch, roll, flags (inclino_tilt1, inclino_formulas.h) ---- */
/* Two passes over runs of INCLINO_TILT_RUN vectors, the run staying in L1 cache: the angles
 * (the vector math calls, with few values live across them), then the flags and their NaNs
 * (inclino_tilt_flags, no calls). The first pass also proves, with a margin, that no
 * vector of the run can carry a flag; then the second is a memset. The proof, for every
 * vector: lo <= |a|^2 <= hi (non-zero, finite, no under- or overflow below), a_y^2 + a_z^2
 * > K |a|^2 with K = cos_near^2 (1 + 1e-5) (so sqrt((a_y^2 + a_z^2) / |a|^2), rounded twice,
 * is still >= cos_near: the margin is far above the few roundings; and a_y, a_z are not
 * both 0), and for the asin pitch -1 <= -a_x / g <= 1. A NaN fails every comparison.
 * The first pass's ANGLES may assume what the proof gives: every atan2 argument finite and
 * not both 0 (pitch: |a|^2 >= lo; roll: a_y^2 + a_z^2 > 0; the regularised roll's
 * sqrt(a_z^2 + mu a_x^2) finite since 0 <= mu <= 1e8, else no run is proven, fin_ok). In a
 * run that is not proven, the second pass computes the angles again with REDO (the
 * formulas for any input; bit for bit the same values where ANGLES was valid). */
#define INCLINO_TILT_LOOP(T, SOA, ANGLES, REDO, FLAGS, PF, RF)                              \
    for (size_t r0 = s; r0 < e; r0 += INCLINO_TILT_RUN) {                                   \
        const size_t r1 = r0 + INCLINO_TILT_RUN < e ? r0 + INCLINO_TILT_RUN : e;            \
        int clear = fin_ok;                                                                 \
        if (SOA) {                                                                          \
            KSFX(deint3_f)((const float *)(const void *)(a + 3 * r0), r1 - r0,              \
                           (float *)(void *)sx, (float *)(void *)sy, (float *)(void *)sz);  \
        }                                                                                   \
        _Pragma("omp simd reduction(& : clear)") for (size_t i = r0; i < r1; ++i)           \
        {                                                                                   \
            const T ax = (SOA) ? sx[i - r0] : a[3 * i];                                     \
            const T ay = (SOA) ? sy[i - r0] : a[3 * i + 1];                                 \
            const T az = (SOA) ? sz[i - r0] : a[3 * i + 2];                                 \
            const T yz2 = ay * ay + az * az, norm2 = (ax * ax + ay * ay) + az * az;         \
            const T u = -ax / g;                                                            \
            clear &= (norm2 >= lo) & (norm2 <= hi) & (yz2 > k_near * norm2) &               \
                     (!(PF) | ((u >= (T)-1) & (u <= (T)1)));                                \
            ANGLES(ax, ay, az, PF, RF, g, mu, pitch + i, roll + i);                         \
        }                                                                                   \
        if (clear) {                                                                        \
            memset(flags + r0, 0, r1 - r0);                                                 \
            continue;                                                                       \
        }                                                                                   \
        _Pragma("omp simd") for (size_t i = r0; i < r1; ++i)                                \
        {                                                                                   \
            const T ax = a[3 * i], ay = a[3 * i + 1], az = a[3 * i + 2];                    \
            REDO(ax, ay, az, PF, RF, g, mu, pitch + i, roll + i);                           \
            flags[i] = FLAGS(ax, ay, az, PF, RF, g, mu, cos_near, pitch + i, roll + i);     \
        }                                                                                   \
    }

/* REDO where ANGLES is valid for any input */
#define INCLINO_TILT_NO_REDO(ax, ay, az, pf, rf, g, mu, pitch, roll) ((void)0)

/* tilt of vectors [s, e): runs of whole INCLINO_TILT_PAD vectors in place; the last
 * (e - s) % INCLINO_TILT_PAD through a padded copy, so that every vector goes through the
 * same vector code (a scalar remainder loop would call the scalar libm, whose last bit can
 * differ): a vector's result never depends on where it sits in the array. */
#define INCLINO_TILT_FN(T, SUF, SOA, ANGLES, REDO, FLAGS)                                   \
    static void KSFX(tilt_runs_##SUF)(const T *restrict a, size_t s, size_t e,                \
                                      T *restrict pitch, T *restrict roll,                    \
                                      uint8_t *restrict flags, int pf, int rf, T g, T mu,     \
                                      T cos_near)                                             \
    {                                                                                         \
        const T lo = (T)(sizeof(T) == 8 ? 1e-290 : 1e-30);                                    \
        const T hi = (T)(sizeof(T) == 8 ? 1e290 : 1e30);                                      \
        const T k_near = cos_near * cos_near * (T)1.00001;                                    \
        const int fin_ok = !rf || ((mu >= (T)0) & (mu <= (T)1e8));                            \
        T sx[(SOA) ? INCLINO_TILT_RUN : 1], sy[(SOA) ? INCLINO_TILT_RUN : 1];                 \
        T sz[(SOA) ? INCLINO_TILT_RUN : 1];                                                   \
        if (!pf && !rf) {                                                                     \
            INCLINO_TILT_LOOP(T, SOA, ANGLES, REDO, FLAGS, 0, 0)                                         \
        } else if (pf && !rf) {                                                               \
            INCLINO_TILT_LOOP(T, SOA, ANGLES, REDO, FLAGS, 1, 0)                                         \
        } else if (!pf && rf) {                                                               \
            INCLINO_TILT_LOOP(T, SOA, ANGLES, REDO, FLAGS, 0, 1)                                         \
        } else {                                                                              \
            INCLINO_TILT_LOOP(T, SOA, ANGLES, REDO, FLAGS, 1, 1)                                         \
        }                                                                                     \
    }                                                                                         \
    static void KSFX(tilt_##SUF)(const T *restrict a, size_t s, size_t e, T *restrict pitch,  \
                                 T *restrict roll, uint8_t *restrict flags, int pf, int rf,   \
                                 T g, T mu, T cos_near)                                       \
    {                                                                                         \
        enum { P = INCLINO_TILT_PAD };                                                        \
        const size_t m = s + (e - s) / P * P, k = e - m;                                      \
        if (m > s) {                                                                          \
            KSFX(tilt_runs_##SUF)(a, s, m, pitch, roll, flags, pf, rf, g, mu, cos_near);      \
        }                                                                                     \
        if (k > 0) {                                                                          \
            T ab[3 * P], pb[P], rb[P];                                                        \
            uint8_t fb[P];                                                                    \
            for (size_t i = 0; i < 3 * (size_t)P; ++i) ab[i] = (T)(i % 3 == 2);               \
            memcpy(ab, a + 3 * m, 3 * k * sizeof(T));                                         \
            KSFX(tilt_runs_##SUF)(ab, 0, P, pb, rb, fb, pf, rf, g, mu, cos_near);             \
            memcpy(pitch + m, pb, k * sizeof(T));                                             \
            memcpy(roll + m, rb, k * sizeof(T));                                              \
            memcpy(flags + m, fb, k);                                                         \
        }                                                                                     \
    }

INCLINO_TILT_FN(double, d, 0, inclino_tilt_angles_d, INCLINO_TILT_NO_REDO, inclino_tilt_flags_d)
#ifdef INCLINO_ATAN2F_DOUBLE
INCLINO_TILT_FN(float, f, KSFX_TILT_SOA, KSFX(inclino_tilt_angles_f), INCLINO_TILT_NO_REDO,
                KSFX(inclino_tilt_flags_f))
#else
INCLINO_TILT_FN(float, f, KSFX_TILT_SOA, KSFX(inclino_tilt_angles_ffin),
                KSFX(inclino_tilt_angles_f), KSFX(inclino_tilt_flags_f))
#endif
#undef KSFX_TILT_SOA

/* ---- calibration: a_cal = M (a_raw - b) (inclino_cal_apply1, inclino_formulas.h) ---- */
#define INCLINO_CAL_FN(T, SUF)                                                             \
    static void KSFX(cal_##SUF)(const T *restrict a, size_t s, size_t e, const T m[9],     \
                                const T b[3], T *restrict out)                             \
    {                                                                                      \
        _Pragma("omp simd") for (size_t i = s; i < e; ++i)                                 \
        {                                                                                  \
            inclino_cal_apply1_##SUF(m, b, a + 3 * i, out + 3 * i);                        \
        }                                                                                  \
    }

INCLINO_CAL_FN(double, d)
INCLINO_CAL_FN(float, f)

/* ---- per-segment sums: out[w] = sum of x[i * stride], starts[w] <= i < starts[w + 1]
 * (the last to n), float64 sums (np.add.reduceat of increasing starts) ---- */
#define INCLINO_WSUM_FN(T, SUF)                                                                \
    static void KSFX(wsum_##SUF)(const T *restrict x, size_t stride, size_t n,                 \
                                 const int64_t *restrict starts, size_t nw, size_t w0,         \
                                 size_t w1, double *restrict out)                              \
    {                                                                                          \
        for (size_t w = w0; w < w1; ++w) {                                                     \
            const size_t i0 = (size_t)starts[w];                                               \
            const size_t i1 = w + 1 < nw ? (size_t)starts[w + 1] : n;                          \
            double acc = 0.0;                                                                  \
            _Pragma("omp simd reduction(+ : acc)") for (size_t i = i0; i < i1; ++i) acc +=      \
                (double)x[i * stride];                                                         \
            out[w] = acc;                                                                      \
        }                                                                                      \
    }

INCLINO_WSUM_FN(double, d)
INCLINO_WSUM_FN(float, f)

/* ---- fused Monte Carlo: draw, error model, tilt error, ten shifted sums, per point ---- */
/* Philox4x32-10 of the INCLINO_MC_CALLS counters (base + c, c1, c2, c3), c < CALLS, as
 * uniforms in (0, 1): the top 24 bits of each word, centred (never 0, for the log).
 * u[q * CALLS + c] is word q of call c. */
#if KSFX_AVX2_INTRINSICS
/* AVX2: the 32 x 32 -> 64-bit products of the even and odd lanes, recombined by blends
 * (the compiler's own widening multiply shuffles far more). */
static inline __attribute__((always_inline)) __m256i KSFX(mulhilo)(__m256i a, __m256i m,
                                                                   __m256i *lo)
{
    const __m256i even = _mm256_mul_epu32(a, m);
    const __m256i odd = _mm256_mul_epu32(_mm256_srli_epi64(a, 32), m);
    *lo = _mm256_blend_epi32(even, _mm256_slli_epi64(odd, 32), 0xAA);
    return _mm256_blend_epi32(_mm256_srli_epi64(even, 32), odd, 0xAA);
}

static inline __attribute__((always_inline)) void KSFX(philox_uniforms)(
    uint32_t base, uint32_t c1v, uint32_t c2v, uint32_t c3v, uint32_t k0, uint32_t k1,
    float *restrict u)
{
    const __m256i m0 = _mm256_set1_epi32((int)INCLINO_PHILOX_M0);
    const __m256i m1 = _mm256_set1_epi32((int)INCLINO_PHILOX_M1);
    const __m256 half = _mm256_set1_ps(0.5f), scale = _mm256_set1_ps(0x1p-24f);
    for (int v = 0; v < INCLINO_MC_CALLS; v += 8) {
        __m256i c0 = _mm256_add_epi32(_mm256_set1_epi32((int)(base + (uint32_t)v)),
                                      _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
        __m256i c1 = _mm256_set1_epi32((int)c1v), c2 = _mm256_set1_epi32((int)c2v);
        __m256i c3 = _mm256_set1_epi32((int)c3v);
        uint32_t kk0 = k0, kk1 = k1;
        for (int r = 0; r < 10; ++r) {
            __m256i lo0, lo1;
            const __m256i hi0 = KSFX(mulhilo)(c0, m0, &lo0);
            const __m256i hi1 = KSFX(mulhilo)(c2, m1, &lo1);
            c0 = _mm256_xor_si256(_mm256_xor_si256(hi1, c1), _mm256_set1_epi32((int)kk0));
            c2 = _mm256_xor_si256(_mm256_xor_si256(hi0, c3), _mm256_set1_epi32((int)kk1));
            c1 = lo1;
            c3 = lo0;
            kk0 += INCLINO_PHILOX_W0;
            kk1 += INCLINO_PHILOX_W1;
        }
        const __m256i w[4] = {c0, c1, c2, c3};
        for (int q = 0; q < 4; ++q) {
            const __m256 f = _mm256_cvtepi32_ps(_mm256_srli_epi32(w[q], 8));
            _mm256_storeu_ps(u + q * INCLINO_MC_CALLS + v,
                             _mm256_mul_ps(_mm256_add_ps(f, half), scale));
        }
    }
}
#else
static inline __attribute__((always_inline)) void KSFX(philox_uniforms)(
    uint32_t base, uint32_t c1v, uint32_t c2v, uint32_t c3v, uint32_t k0, uint32_t k1,
    float *restrict u)
{
#pragma omp simd
    for (int c = 0; c < INCLINO_MC_CALLS; ++c) {
        uint32_t c0 = base + (uint32_t)c, c1 = c1v, c2 = c2v, c3 = c3v;
        INCLINO_PHILOX4X32_10(c0, c1, c2, c3, k0, k1);
        u[c] = ((float)(int32_t)(c0 >> 8) + 0.5f) * 0x1p-24f;
        u[INCLINO_MC_CALLS + c] = ((float)(int32_t)(c1 >> 8) + 0.5f) * 0x1p-24f;
        u[2 * INCLINO_MC_CALLS + c] = ((float)(int32_t)(c2 >> 8) + 0.5f) * 0x1p-24f;
        u[3 * INCLINO_MC_CALLS + c] = ((float)(int32_t)(c3 >> 8) + 0.5f) * 0x1p-24f;
    }
}
#endif

/* One point's ten sums over its samples (see kernels.c, mc_args). The draws of batch b
 * (INCLINO_MC_BATCH samples) of point p come from Philox4x32-10 at the counters
 * (64 b + c, b >> 26, p, p >> 32), c < INCLINO_MC_CALLS (= 3/4 of the batch: 4 words a
 * call, 3 normals a sample), under the run's key: they never depend on the thread or the
 * block. Per batch: uniforms (24 bits) -> standard normals by Box-Muller, two from each
 * pair (float32) -> reading a = m + L z (float64) -> the pitch and roll errors as one
 * atan2 each of the reading rotated by the point's centre (float64 rotation, float32
 * atan2 of the small difference) -> per-lane float64 accumulators, summed in a fixed
 * order at the end. */
INCLINO_INLINE void KSFX(mc_point)(const mc_args *A, size_t p, const int asin_pitch,
                                   const int reg_roll, double *restrict out)
{
    enum { B = INCLINO_MC_BATCH, C = INCLINO_MC_CALLS };
    const double m0 = A->mean[3 * p], m1 = A->mean[3 * p + 1], m2 = A->mean[3 * p + 2];
    const double *L = A->chol;
    const double l00 = L[0], l01 = L[1], l02 = L[2], l10 = L[3], l11 = L[4], l12 = L[5];
    const double l20 = L[6], l21 = L[7], l22 = L[8];
    const double cpc = A->cos_p[p], cps = A->sin_p[p], crc = A->cos_r[p], crs = A->sin_r[p];
    const double g = A->g, mu = A->mu;
    const uint32_t k0 = A->key0, k1 = A->key1;
    const uint32_t pl = (uint32_t)p, ph = (uint32_t)((uint64_t)p >> 32);
    const uint64_t samples = A->samples;
    double acc[10][B];
    float u[4 * C];
    float z[3 * B]; /* = 4 C normals: sample j takes z[j], z[B + j], z[2 B + j] */

    for (int q = 0; q < 10; ++q)
        for (int j = 0; j < B; ++j) acc[q][j] = 0.0;

    for (uint64_t s0 = 0; s0 < samples; s0 += B) {
        const uint64_t left = samples - s0;
        const int rem = left < (uint64_t)B ? (int)left : B;
        const uint64_t b = s0 / B;
        KSFX(philox_uniforms)((uint32_t)(b << 6), (uint32_t)(b >> 26), pl, ph, k0, k1, u);
#pragma omp simd
        for (int c = 0; c < C; ++c) {
            /* Box-Muller: sqrt(-2 ln u0) (cos, sin)(2 pi u1) from words 0, 1 and from 2, 3;
             * sin(2 pi u) written cos(2 pi (u - 1/4)), which keeps the compiler from
             * fusing the pair into a sincos that has no vector variant */
            const float two_pi = 6.28318530717958648f;
            const float r1 = sqrtf(-2.0f * logf(u[c]));
            const float r2 = sqrtf(-2.0f * logf(u[2 * C + c]));
            z[c] = r1 * cosf(two_pi * u[C + c]);
            z[C + c] = r1 * cosf(two_pi * (u[C + c] - 0.25f));
            z[2 * C + c] = r2 * cosf(two_pi * u[3 * C + c]);
            z[3 * C + c] = r2 * cosf(two_pi * (u[3 * C + c] - 0.25f));
        }
#pragma omp simd
        for (int j = 0; j < B; ++j) {
            const double w0 = (double)z[j], w1 = (double)z[B + j], w2 = (double)z[2 * B + j];
            const double ax = m0 + l00 * w0 + l01 * w1 + l02 * w2;
            const double ay = m1 + l10 * w0 + l11 * w1 + l12 * w2;
            const double az = m2 + l20 * w0 + l21 * w1 + l22 * w2;
            const double yz2 = ay * ay + az * az;
            const double norm2 = ax * ax + yz2;
            const int zero = !((norm2 > 0.0) & (norm2 <= 1.7976931348623157e+308));
            double sp, cp; /* sin and cos of (pitch - centre), up to a positive factor */
            int bad_pitch = 0;
            if (asin_pitch) {
                const double u = -ax / g; /* paper Eq. 3: sin(pitch) */
                const double cu = sqrt((1.0 - u) * (1.0 + u));
                bad_pitch = !((u >= -1.0) & (u <= 1.0));
                sp = u * cpc - cu * cps;
                cp = cu * cpc + u * cps;
            } else {
                const double q = sqrt(yz2); /* NXP AN3461 Eq. 26: atan2(-ax, q) */
                sp = -ax * cpc - q * cps;
                cp = q * cpc - ax * cps;
            }
            double den = az;
            if (reg_roll) { /* NXP AN3461 Eq. 37 */
                const double q = sqrt(az * az + mu * ax * ax);
                den = az < 0.0 ? -q : q;
            }
            const double sr = ay * crc - den * crs, cr = den * crc + ay * crs;
            const float dp = atan2f((float)sp, (float)cp);
            const float dr = atan2f((float)sr, (float)cr);
            const int ok = (j < rem) & !zero & !bad_pitch & !((ay == 0.0) & (den == 0.0)) &
                           (dp == dp) & (dr == dr);
            const double x = ok ? (double)dp : 0.0, y = ok ? (double)dr : 0.0;
            const double x2 = x * x, y2 = y * y;
            acc[0][j] += ok ? 1.0 : 0.0;
            acc[1][j] += x;
            acc[2][j] += x2;
            acc[3][j] += y;
            acc[4][j] += y2;
            acc[5][j] += x * y;
            acc[6][j] += x2 * x;
            acc[7][j] += x2 * x2;
            acc[8][j] += y2 * y;
            acc[9][j] += y2 * y2;
        }
    }
    for (int q = 0; q < 10; ++q) {
        double s = 0.0;
        for (int j = 0; j < B; ++j) s += acc[q][j];
        out[q] = s;
    }
}

static void KSFX(mc)(const mc_args *A, size_t p0, size_t p1)
{
    double sums[10];
    for (size_t p = p0; p < p1; ++p) {
        /* the formula switches as constants: one specialised loop each */
        if (!A->asin_pitch && !A->regularized_roll) {
            KSFX(mc_point)(A, p, 0, 0, sums);
        } else if (A->asin_pitch && !A->regularized_roll) {
            KSFX(mc_point)(A, p, 1, 0, sums);
        } else if (!A->asin_pitch) {
            KSFX(mc_point)(A, p, 0, 1, sums);
        } else {
            KSFX(mc_point)(A, p, 1, 1, sums);
        }
        for (int q = 0; q < 10; ++q) A->out[(size_t)q * A->n_points + p] = sums[q];
    }
}

static const kernel_table KSFX(table) = {
    KSFX_NAME,     KSFX(tilt_d), KSFX(tilt_f), KSFX(cal_d), KSFX(cal_f),
    KSFX(wsum_d),  KSFX(wsum_f), KSFX(mc),
};
