/* The compiled kernels of inclino._kernels_ext without Python, for another architecture
 * (tests/test_kernels_aarch64.py builds it for AArch64 and runs it under qemu-aarch64).
 *
 *   kernels_driver KIND IN OUT
 *
 * reads one call's arguments from the file IN, runs the kernel of the widest instruction
 * set the CPU has (one thread, the whole range as one block) and writes its outputs to OUT.
 * Little-endian binary files; int64 header words, then float64 parameters, then arrays:
 *
 *   tilt: {itemsize, pitch_asin, roll_regularized, n} {g, mu, cos_near} a[n][3]
 *         -> pitch[n] roll[n] (itemsize each) flags[n] (uint8)
 *   cal:  {itemsize, n} {M[9], b[3]} a[n][3]               -> out[n][3]
 *   wsum: {itemsize, stride, n, n_segments, n_x} starts[n_segments] (int64) x[n_x]
 *         -> sums[n_segments] (float64)
 *   mc:   {n_points, samples, key0, key1, pitch_asin, roll_regularized} {g, mu}
 *         mean[n_points][3] chol[9] cos_p[n_points] sin_p cos_r sin_r
 *         -> sums[10][n_points] (float64)
 *
 * Prints the instruction set's name on stdout. Exit status 2 on a bad call. */
#include "kernels_core.h"

#include <stdio.h>
#include <stdlib.h>

static FILE *in_file;

static void read_into(void *dst, size_t n)
{
    if (fread(dst, 1, n, in_file) != n) {
        fprintf(stderr, "short input (%zu bytes wanted)\n", n);
        exit(2);
    }
}

static void *read_bytes(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (p == NULL) exit(2);
    read_into(p, n);
    return p;
}

static int64_t read_i64(void)
{
    int64_t v;
    read_into(&v, sizeof v);
    return v;
}

static double read_f64(void)
{
    double v;
    read_into(&v, sizeof v);
    return v;
}

static void write_bytes(FILE *out, const void *p, size_t n)
{
    if (fwrite(p, 1, n, out) != n) {
        fprintf(stderr, "short write\n");
        exit(2);
    }
}

static void run_tilt(FILE *out)
{
    const int64_t itemsize = read_i64(), pf = read_i64(), rf = read_i64(), n = read_i64();
    const double g = read_f64(), mu = read_f64(), cos_near = read_f64();
    if ((itemsize != 4 && itemsize != 8) || n < 0) exit(2);
    void *a = read_bytes((size_t)(3 * n * itemsize));
    void *pitch = malloc((size_t)(n * itemsize) + 1), *roll = malloc((size_t)(n * itemsize) + 1);
    uint8_t *flags = malloc((size_t)n + 1);
    if (itemsize == 8) {
        K->tilt_d(a, 0, (size_t)n, pitch, roll, flags, pf != 0, rf != 0, g, mu, cos_near);
    } else {
        K->tilt_f(a, 0, (size_t)n, pitch, roll, flags, pf != 0, rf != 0, (float)g, (float)mu,
                  (float)cos_near);
    }
    write_bytes(out, pitch, (size_t)(n * itemsize));
    write_bytes(out, roll, (size_t)(n * itemsize));
    write_bytes(out, flags, (size_t)n);
}

static void run_cal(FILE *out)
{
    const int64_t itemsize = read_i64(), n = read_i64();
    double md[9], bd[3];
    float mf[9], bf[3];
    for (int i = 0; i < 9; ++i) mf[i] = (float)(md[i] = read_f64());
    for (int i = 0; i < 3; ++i) bf[i] = (float)(bd[i] = read_f64());
    if ((itemsize != 4 && itemsize != 8) || n < 0) exit(2);
    void *a = read_bytes((size_t)(3 * n * itemsize));
    void *o = malloc((size_t)(3 * n * itemsize) + 1);
    if (itemsize == 8) {
        K->cal_d(a, 0, (size_t)n, md, bd, o);
    } else {
        K->cal_f(a, 0, (size_t)n, mf, bf, o);
    }
    write_bytes(out, o, (size_t)(3 * n * itemsize));
}

static void run_wsum(FILE *out)
{
    const int64_t itemsize = read_i64(), stride = read_i64(), n = read_i64();
    const int64_t nw = read_i64(), nx = read_i64();
    if ((itemsize != 4 && itemsize != 8) || stride < 1 || n < 0 || nw < 0 ||
        (n > 0 && (n - 1) * stride + 1 > nx)) {
        exit(2);
    }
    const int64_t *starts = read_bytes((size_t)(8 * nw));
    for (int64_t w = 0; w < nw; ++w) {
        if (starts[w] < 0 || starts[w] >= n || (w > 0 && starts[w] <= starts[w - 1])) exit(2);
    }
    void *x = read_bytes((size_t)(nx * itemsize));
    double *sums = malloc((size_t)(8 * nw) + 1);
    if (itemsize == 8) {
        K->wsum_d(x, (size_t)stride, (size_t)n, starts, (size_t)nw, 0, (size_t)nw, sums);
    } else {
        K->wsum_f(x, (size_t)stride, (size_t)n, starts, (size_t)nw, 0, (size_t)nw, sums);
    }
    write_bytes(out, sums, (size_t)(8 * nw));
}

static void run_mc(FILE *out)
{
    const int64_t np_ = read_i64(), samples = read_i64(), key0 = read_i64(), key1 = read_i64();
    const int64_t pf = read_i64(), rf = read_i64();
    const double g = read_f64(), mu = read_f64();
    if (np_ < 0 || samples < 0) exit(2);
    const double *mean = read_bytes((size_t)(24 * np_));
    const double *chol = read_bytes(72);
    const double *cp = read_bytes((size_t)(8 * np_)), *sp = read_bytes((size_t)(8 * np_));
    const double *cr = read_bytes((size_t)(8 * np_)), *sr = read_bytes((size_t)(8 * np_));
    double *sums = malloc((size_t)(80 * np_) + 1);
    mc_args A = {mean, chol, cp, sp, cr, sr, sums, (size_t)np_, (uint64_t)samples,
                 (uint32_t)key0, (uint32_t)key1, pf != 0, rf != 0, g, mu};
    K->mc(&A, 0, (size_t)np_);
    write_bytes(out, sums, (size_t)(80 * np_));
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: %s tilt|cal|wsum|mc IN OUT\n", argv[0]);
        return 2;
    }
    init_tables();
    in_file = fopen(argv[2], "rb");
    FILE *out = fopen(argv[3], "wb");
    if (in_file == NULL || out == NULL) {
        fprintf(stderr, "cannot open %s or %s\n", argv[2], argv[3]);
        return 2;
    }
    const char *kind = argv[1];
    if (strcmp(kind, "tilt") == 0) {
        run_tilt(out);
    } else if (strcmp(kind, "cal") == 0) {
        run_cal(out);
    } else if (strcmp(kind, "wsum") == 0) {
        run_wsum(out);
    } else if (strcmp(kind, "mc") == 0) {
        run_mc(out);
    } else {
        fprintf(stderr, "unknown kind %s\n", kind);
        return 2;
    }
    if (fclose(out) != 0) return 2;
    printf("%s\n", K->name);
    return 0;
}
