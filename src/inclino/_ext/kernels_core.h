/* The compiled kernels without Python: the vector math declarations, the shared formulas,
 * one instance of kernels_impl.h per instruction set and the table of the one in use
 * (init_tables, K). kernels.c wraps it for Python; tests/kernels_driver.c runs it alone,
 * on another architecture (AArch64, emulated: tests/test_kernels_aarch64.py). */
#ifndef INCLINO_KERNELS_CORE_H
#define INCLINO_KERNELS_CORE_H

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <string.h>

/* glibc's vector math library: the simd attribute lets the vectoriser call the _ZGV*
 * variants (glibc declares them itself only under -ffast-math, which would also drop the
 * NaN and infinity handling the flags need). */
#if defined(__GNUC__) && !defined(__clang__) && defined(__GLIBC__) && \
    (defined(__x86_64__) || defined(__aarch64__))
#if __GLIBC_PREREQ(2, 35) && defined(__x86_64__)
#define INCLINO_LIBMVEC 1
#define INCLINO_SIMD __attribute__((__simd__("notinbranch")))
extern double atan2(double, double) INCLINO_SIMD;
extern float atan2f(float, float) INCLINO_SIMD;
extern double asin(double) INCLINO_SIMD;
extern float asinf(float) INCLINO_SIMD;
extern float logf(float) INCLINO_SIMD;
extern float cosf(float) INCLINO_SIMD;
#endif
#endif
#ifndef INCLINO_LIBMVEC
#define INCLINO_LIBMVEC 0
#endif

/* after the declarations above: the shared formulas call the vector variants */
#include "inclino_formulas.h"
#include "philox.h"


#define INCLINO_MC_BATCH 64 /* samples a batch (divides 2^6: the counter layout) */
#define INCLINO_MC_CALLS 48 /* Philox calls a batch: 4 words a call, 3 normals a sample */
#define INCLINO_TILT_RUN 512 /* vectors a run of the two tilt passes (a multiple of PAD) */
#define INCLINO_TILT_PAD 64 /* a multiple of every vector length, uint8 lanes included */

typedef struct {
    const double *mean; /* (n_points, 3) mean reading m, g_n */
    const double *chol; /* (3, 3) L, Sigma = L L^T, row-major */
    const double *cos_p, *sin_p, *cos_r, *sin_r; /* (n_points) of the sums' centres */
    double *out;                                 /* (10, n_points) */
    size_t n_points;
    uint64_t samples;
    uint32_t key0, key1;
    int asin_pitch, regularized_roll;
    double g, mu;
} mc_args;

typedef struct {
    const char *name;
    void (*tilt_d)(const double *, size_t, size_t, double *, double *, uint8_t *, int, int,
                   double, double, double);
    void (*tilt_f)(const float *, size_t, size_t, float *, float *, uint8_t *, int, int, float,
                   float, float);
    void (*cal_d)(const double *, size_t, size_t, const double[9], const double[3], double *);
    void (*cal_f)(const float *, size_t, size_t, const float[9], const float[3], float *);
    void (*wsum_d)(const double *, size_t, size_t, const int64_t *, size_t, size_t, size_t,
                   double *);
    void (*wsum_f)(const float *, size_t, size_t, const int64_t *, size_t, size_t, size_t,
                   double *);
    void (*mc)(const mc_args *, size_t, size_t);
} kernel_table;

/* ---- one instance per instruction set ---- */
#define KSFX(name) name##_base
#define KSFX_NAME "baseline"
#define KSFX_AVX2_INTRINSICS 0
#include "kernels_impl.h"
#undef KSFX
#undef KSFX_NAME

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#include <immintrin.h>
#define INCLINO_X86_DISPATCH 1
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#undef KSFX_AVX2_INTRINSICS
#define KSFX(name) name##_avx2
#define KSFX_NAME "avx2"
#define KSFX_AVX2_INTRINSICS 1
#include "kernels_impl.h"
#undef KSFX
#undef KSFX_NAME
#undef KSFX_AVX2_INTRINSICS
#define KSFX_AVX2_INTRINSICS 0
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")
#define KSFX(name) name##_avx512
#define KSFX_NAME "avx512"
#include "kernels_impl.h"
#undef KSFX
#undef KSFX_NAME
#pragma GCC pop_options
#else
#define INCLINO_X86_DISPATCH 0
#endif

static const kernel_table *TABLES[3];
static int N_TABLES = 0;
static const kernel_table *K = NULL; /* the one in use */

static void init_tables(void)
{
    N_TABLES = 0;
    TABLES[N_TABLES++] = &table_base;
#if INCLINO_X86_DISPATCH
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
        TABLES[N_TABLES++] = &table_avx2;
        if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
            __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw")) {
            TABLES[N_TABLES++] = &table_avx512;
        }
    }
#endif
    K = TABLES[N_TABLES - 1];
}

#endif /* INCLINO_KERNELS_CORE_H */
