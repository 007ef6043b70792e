/* inclino._kernels_ext: the compiled hot kernels of the Python package (tilt, calibration,
 * per-window sums, fused Monte Carlo), on every core with the GIL released.
 *
 * Portability: no -march=native. kernels_impl.h is compiled once for the x86-64 baseline
 * and, on x86-64, again for AVX2+FMA and for AVX-512 (`#pragma GCC target`), and the
 * widest set the CPU has is picked at import (__builtin_cpu_supports). Vector math comes
 * from glibc's libmvec (declared below with the simd attribute, so the vectoriser calls
 * its _ZGV* variants); elsewhere the loops call the scalar C library. The formulas are
 * those of the firmware core (inclino_formulas.h), one source for both.
 *
 * The Python side (inclino._kernels) checks shapes and dtypes; this module checks the byte
 * lengths of every buffer against the counts it is given, so a wrong call is refused, never
 * an out-of-bounds access. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "kernels_core.h"

/* ---- threads over blocks: each worker takes the next block not yet taken ---- */
typedef void (*block_fn)(void *ctx, size_t start, size_t stop);

typedef struct {
    block_fn fn;
    void *ctx;
    size_t n, block, n_blocks;
    size_t next; /* atomic */
} job_t;

static void *job_worker(void *arg)
{
    job_t *job = (job_t *)arg;
    for (;;) {
        const size_t i = __atomic_fetch_add(&job->next, 1, __ATOMIC_RELAXED);
        if (i >= job->n_blocks) {
            break;
        }
        const size_t s = i * job->block;
        const size_t e = s + job->block < job->n ? s + job->block : job->n;
        job->fn(job->ctx, s, e);
    }
    return NULL;
}

/* Runs fn over [0, n) in blocks on `workers` threads (the caller's included); the caller
 * must have released the GIL. Which thread runs a block never changes what it writes. */
static void run_blocks(block_fn fn, void *ctx, size_t n, size_t block, int workers)
{
    job_t job = {fn, ctx, n, block, block ? (n + block - 1) / block : 0, 0};
    pthread_t th[64];
    int started = 0;
    if (workers > 64) {
        workers = 64;
    }
    if ((size_t)workers > job.n_blocks) {
        workers = (int)job.n_blocks;
    }
    for (int t = 1; t < workers; ++t) {
        if (pthread_create(&th[started], NULL, job_worker, &job) == 0) {
            ++started;
        }
    }
    job_worker(&job);
    for (int t = 0; t < started; ++t) {
        pthread_join(th[t], NULL);
    }
}

/* ---- tilt ---- */
typedef struct {
    const void *a;
    void *pitch, *roll;
    uint8_t *flags;
    int pf, rf;
    double g, mu, cos_near;
} tilt_ctx;

static void tilt_d_block(void *c, size_t s, size_t e)
{
    const tilt_ctx *t = (const tilt_ctx *)c;
    K->tilt_d((const double *)t->a, s, e, (double *)t->pitch, (double *)t->roll, t->flags, t->pf,
              t->rf, t->g, t->mu, t->cos_near);
}

static void tilt_f_block(void *c, size_t s, size_t e)
{
    const tilt_ctx *t = (const tilt_ctx *)c;
    K->tilt_f((const float *)t->a, s, e, (float *)t->pitch, (float *)t->roll, t->flags, t->pf,
              t->rf, (float)t->g, (float)t->mu, (float)t->cos_near);
}

#define TILT_BLOCK 16384

static int check_len(const Py_buffer *b, Py_ssize_t want, const char *name)
{
    if (b->len != want) {
        PyErr_Format(PyExc_ValueError, "%s: %zd bytes, expected %zd", name, b->len, want);
        return -1;
    }
    return 0;
}

/* tilt(a, pitch, roll, flags, itemsize, pitch_asin, roll_regularized, g, mu, cos_near,
 * workers): a (n, 3) of float32 (itemsize 4) or float64 (8), C-contiguous. */
static PyObject *py_tilt(PyObject *self, PyObject *args)
{
    Py_buffer a, p, r, f;
    int itemsize, pf, rf, workers;
    double g, mu, cos_near;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*w*w*w*iiidddi", &a, &p, &r, &f, &itemsize, &pf, &rf, &g, &mu,
                          &cos_near, &workers)) {
        return NULL;
    }
    PyObject *ret = NULL;
    if (itemsize != 4 && itemsize != 8) {
        PyErr_SetString(PyExc_ValueError, "itemsize must be 4 or 8");
        goto done;
    }
    const Py_ssize_t n = a.len / (3 * itemsize);
    if (check_len(&a, 3 * n * itemsize, "a") || check_len(&p, n * itemsize, "pitch") ||
        check_len(&r, n * itemsize, "roll") || check_len(&f, n, "flags")) {
        goto done;
    }
    tilt_ctx t = {a.buf, p.buf, r.buf, (uint8_t *)f.buf, pf != 0, rf != 0, g, mu, cos_near};
    Py_BEGIN_ALLOW_THREADS;
    run_blocks(itemsize == 8 ? tilt_d_block : tilt_f_block, &t, (size_t)n, TILT_BLOCK, workers);
    Py_END_ALLOW_THREADS;
    ret = Py_NewRef(Py_None);
done:
    PyBuffer_Release(&a);
    PyBuffer_Release(&p);
    PyBuffer_Release(&r);
    PyBuffer_Release(&f);
    return ret;
}

/* ---- calibration ---- */
typedef struct {
    const void *a;
    void *out;
    double md[9], bd[3];
    float mf[9], bf[3];
} cal_ctx;

static void cal_d_block(void *c, size_t s, size_t e)
{
    const cal_ctx *t = (const cal_ctx *)c;
    K->cal_d((const double *)t->a, s, e, t->md, t->bd, (double *)t->out);
}

static void cal_f_block(void *c, size_t s, size_t e)
{
    const cal_ctx *t = (const cal_ctx *)c;
    K->cal_f((const float *)t->a, s, e, t->mf, t->bf, (float *)t->out);
}

/* cal_apply(a, out, matrix, bias, itemsize, workers): matrix 9 and bias 3 float64. */
static PyObject *py_cal_apply(PyObject *self, PyObject *args)
{
    Py_buffer a, o, m, b;
    int itemsize, workers;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*w*y*y*ii", &a, &o, &m, &b, &itemsize, &workers)) {
        return NULL;
    }
    PyObject *ret = NULL;
    if (itemsize != 4 && itemsize != 8) {
        PyErr_SetString(PyExc_ValueError, "itemsize must be 4 or 8");
        goto done;
    }
    const Py_ssize_t n = a.len / (3 * itemsize);
    if (check_len(&a, 3 * n * itemsize, "a") || check_len(&o, 3 * n * itemsize, "out") ||
        check_len(&m, 9 * 8, "matrix") || check_len(&b, 3 * 8, "bias")) {
        goto done;
    }
    cal_ctx t;
    t.a = a.buf;
    t.out = o.buf;
    memcpy(t.md, m.buf, sizeof t.md);
    memcpy(t.bd, b.buf, sizeof t.bd);
    for (int i = 0; i < 9; ++i) t.mf[i] = (float)t.md[i];
    for (int i = 0; i < 3; ++i) t.bf[i] = (float)t.bd[i];
    Py_BEGIN_ALLOW_THREADS;
    run_blocks(itemsize == 8 ? cal_d_block : cal_f_block, &t, (size_t)n, TILT_BLOCK, workers);
    Py_END_ALLOW_THREADS;
    ret = Py_NewRef(Py_None);
done:
    PyBuffer_Release(&a);
    PyBuffer_Release(&o);
    PyBuffer_Release(&m);
    PyBuffer_Release(&b);
    return ret;
}

/* ---- per-segment sums ---- */
typedef struct {
    const void *x;
    size_t stride, n;
    const int64_t *starts;
    size_t nw;
    double *out;
} wsum_ctx;

static void wsum_d_block(void *c, size_t s, size_t e)
{
    const wsum_ctx *t = (const wsum_ctx *)c;
    K->wsum_d((const double *)t->x, t->stride, t->n, t->starts, t->nw, s, e, t->out);
}

static void wsum_f_block(void *c, size_t s, size_t e)
{
    const wsum_ctx *t = (const wsum_ctx *)c;
    K->wsum_f((const float *)t->x, t->stride, t->n, t->starts, t->nw, s, e, t->out);
}

/* segment_sums(x, offset, stride, n, starts, out, itemsize, workers): out[w] (float64) =
 * sum of x[offset + i * stride] over starts[w] <= i < starts[w + 1] (the last to n);
 * starts int64, strictly increasing, starts[0] >= 0, the last < n (checked). */
static PyObject *py_segment_sums(PyObject *self, PyObject *args)
{
    Py_buffer x, st, o;
    Py_ssize_t offset, stride, n;
    int itemsize, workers;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*nnny*w*ii", &x, &offset, &stride, &n, &st, &o, &itemsize,
                          &workers)) {
        return NULL;
    }
    PyObject *ret = NULL;
    const Py_ssize_t nw = st.len / 8;
    const int64_t *starts = (const int64_t *)st.buf;
    if ((itemsize != 4 && itemsize != 8) || stride < 1 || offset < 0 || n < 0 ||
        st.len != nw * 8) {
        PyErr_SetString(PyExc_ValueError, "bad segment_sums arguments");
        goto done;
    }
    if (check_len(&o, nw * 8, "out")) {
        goto done;
    }
    if (n > 0 && (offset + (n - 1) * stride + 1) * itemsize > x.len) {
        PyErr_SetString(PyExc_ValueError, "x is too short for n, offset and stride");
        goto done;
    }
    for (Py_ssize_t w = 0; w < nw; ++w) {
        if (starts[w] < 0 || starts[w] >= n || (w > 0 && starts[w] <= starts[w - 1])) {
            PyErr_SetString(PyExc_ValueError, "starts must increase strictly within [0, n)");
            goto done;
        }
    }
    const char *base = (const char *)x.buf + offset * itemsize;
    wsum_ctx t = {base, (size_t)stride, (size_t)n, starts, (size_t)nw, (double *)o.buf};
    /* blocks of segments holding about TILT_BLOCK samples on average */
    size_t block = nw > 0 ? (size_t)((double)TILT_BLOCK * (double)nw / (double)n) : 1;
    if (block < 1) block = 1;
    Py_BEGIN_ALLOW_THREADS;
    run_blocks(itemsize == 8 ? wsum_d_block : wsum_f_block, &t, (size_t)nw, block, workers);
    Py_END_ALLOW_THREADS;
    ret = Py_NewRef(Py_None);
done:
    PyBuffer_Release(&x);
    PyBuffer_Release(&st);
    PyBuffer_Release(&o);
    return ret;
}

/* ---- Monte Carlo ---- */
static void mc_block(void *c, size_t s, size_t e)
{
    K->mc((const mc_args *)c, s, e);
}

/* monte_carlo(mean, chol, cos_p, sin_p, cos_r, sin_r, out, samples, key0, key1,
 * pitch_asin, roll_regularized, g, mu, workers). */
static PyObject *py_monte_carlo(PyObject *self, PyObject *args)
{
    Py_buffer bm, bl, b1, b2, b3, b4, bo;
    unsigned long long samples;
    unsigned long key0, key1;
    int pf, rf, workers;
    double g, mu;
    (void)self;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*w*Kkkiiddi", &bm, &bl, &b1, &b2, &b3, &b4, &bo,
                          &samples, &key0, &key1, &pf, &rf, &g, &mu, &workers)) {
        return NULL;
    }
    PyObject *ret = NULL;
    const Py_ssize_t np_ = bm.len / 24;
    if (check_len(&bm, np_ * 24, "mean") || check_len(&bl, 72, "chol") ||
        check_len(&b1, np_ * 8, "cos_p") || check_len(&b2, np_ * 8, "sin_p") ||
        check_len(&b3, np_ * 8, "cos_r") || check_len(&b4, np_ * 8, "sin_r") ||
        check_len(&bo, 10 * np_ * 8, "out")) {
        goto done;
    }
    mc_args A = {(const double *)bm.buf, (const double *)bl.buf, (const double *)b1.buf,
                 (const double *)b2.buf, (const double *)b3.buf, (const double *)b4.buf,
                 (double *)bo.buf, (size_t)np_, (uint64_t)samples, (uint32_t)key0,
                 (uint32_t)key1, pf != 0, rf != 0, g, mu};
    /* blocks of points of about 2^16 samples each (at least one point) */
    size_t block = samples ? (size_t)((1u << 16) / samples) : 1;
    if (block < 1) block = 1;
    Py_BEGIN_ALLOW_THREADS;
    run_blocks(mc_block, &A, (size_t)np_, block, workers);
    Py_END_ALLOW_THREADS;
    ret = Py_NewRef(Py_None);
done:
    PyBuffer_Release(&bm);
    PyBuffer_Release(&bl);
    PyBuffer_Release(&b1);
    PyBuffer_Release(&b2);
    PyBuffer_Release(&b3);
    PyBuffer_Release(&b4);
    PyBuffer_Release(&bo);
    return ret;
}

/* philox(c0, c1, c2, c3, k0, k1) -> 4 ints: the generator itself, for the known answers. */
static PyObject *py_philox(PyObject *self, PyObject *args)
{
    unsigned long c0, c1, c2, c3, k0, k1;
    (void)self;
    if (!PyArg_ParseTuple(args, "kkkkkk", &c0, &c1, &c2, &c3, &k0, &k1)) {
        return NULL;
    }
    uint32_t x0 = (uint32_t)c0, x1 = (uint32_t)c1, x2 = (uint32_t)c2, x3 = (uint32_t)c3;
    INCLINO_PHILOX4X32_10(x0, x1, x2, x3, (uint32_t)k0, (uint32_t)k1);
    return Py_BuildValue("(kkkk)", (unsigned long)x0, (unsigned long)x1, (unsigned long)x2,
                         (unsigned long)x3);
}

static PyObject *py_isa(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    return PyUnicode_FromString(K->name);
}

static PyObject *py_available_isas(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    PyObject *t = PyTuple_New(N_TABLES);
    if (t == NULL) return NULL;
    for (int i = 0; i < N_TABLES; ++i) {
        PyTuple_SET_ITEM(t, i, PyUnicode_FromString(TABLES[i]->name));
    }
    return t;
}

static PyObject *py_set_isa(PyObject *self, PyObject *args)
{
    const char *name;
    (void)self;
    if (!PyArg_ParseTuple(args, "s", &name)) return NULL;
    for (int i = 0; i < N_TABLES; ++i) {
        if (strcmp(TABLES[i]->name, name) == 0) {
            K = TABLES[i];
            Py_RETURN_NONE;
        }
    }
    PyErr_Format(PyExc_ValueError, "instruction set %s is not available on this CPU", name);
    return NULL;
}

static PyMethodDef methods[] = {
    {"tilt", py_tilt, METH_VARARGS, "pitch, roll and flags of (n, 3) vectors into outputs"},
    {"cal_apply", py_cal_apply, METH_VARARGS, "a_cal = M (a - b) of (n, 3) vectors"},
    {"segment_sums", py_segment_sums, METH_VARARGS, "float64 sums of consecutive segments"},
    {"monte_carlo", py_monte_carlo, METH_VARARGS, "the fused Monte Carlo's ten sums a point"},
    {"philox", py_philox, METH_VARARGS, "Philox4x32-10 of one counter and key"},
    {"isa", py_isa, METH_NOARGS, "the instruction set in use"},
    {"available_isas", py_available_isas, METH_NOARGS, "instruction sets this CPU can run"},
    {"set_isa", py_set_isa, METH_VARARGS, "use the kernels of one available instruction set"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "_kernels_ext", "inclino's compiled kernels (see inclino._kernels)",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernels_ext(void)
{
    init_tables();
    PyObject *m = PyModule_Create(&moduledef);
    if (m == NULL) return NULL;
    PyModule_AddIntConstant(m, "LIBMVEC", INCLINO_LIBMVEC);
    PyModule_AddIntConstant(m, "MC_BATCH", INCLINO_MC_BATCH);
    return m;
}
