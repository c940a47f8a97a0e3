/* modelgen._core: the compiled observers as a CPython extension.
 *
 * Hand-written and small: it looks an observer up in the generated registry and runs its step
 * function over a whole measurement array in one C loop, with the GIL released and no allocation
 * per step. Arrays cross the boundary through the buffer protocol (numpy arrays, memoryviews):
 * float64, C-contiguous, exact shapes; the Python side (modelgen/runtime/core.py) converts once
 * and allocates the outputs. Every bad argument raises TypeError/ValueError naming it.
 *
 * The same source is compiled for every core: the built-in vehicles' (modelgen._core, from
 * generated/) and each vehicle built by `modelgen build` (its own module, named by
 * -DMG_MODULE_NAME=<name>, with its own generated registry).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <stdint.h>

#include "mg_convert.h"
#include "mg_registry.h"

static const mg_entry *find_entry(const char *name) {
    for (int i = 0; i < mg_registry_size; ++i)
        if (strcmp(mg_registry[i].name, name) == 0) return &mg_registry[i];
    PyErr_Format(PyExc_ValueError, "no compiled observer named '%s' (see modelgen._core.names())",
                 name);
    return NULL;
}

/* Get a C-contiguous buffer (TypeError naming the argument otherwise). */
static int get_buffer(PyObject *obj, const char *arg, int writable, Py_buffer *view) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "argument '%s' must be a %sC-contiguous float64 array",
                     arg, writable ? "writable " : "");
        return -1;
    }
    return 0;
}

/* Get a C-contiguous float64 buffer of exactly `rows` x `cols` (rows < 0: 1-D of cols). */
static int get_array(PyObject *obj, const char *arg, Py_ssize_t rows, Py_ssize_t cols,
                     int writable, Py_buffer *view) {
    if (get_buffer(obj, arg, writable, view)) return -1;
    if (view->format == NULL || strcmp(view->format, "d") != 0 || view->itemsize != 8) {
        PyErr_Format(PyExc_TypeError, "argument '%s' must have dtype float64, got format '%s'",
                     arg, view->format ? view->format : "?");
        PyBuffer_Release(view);
        return -1;
    }
    int ok = rows < 0 ? (view->ndim == 1 && view->shape[0] == cols)
                      : (view->ndim == 2 && view->shape[0] == rows && view->shape[1] == cols);
    if (!ok) {
        if (rows < 0)
            PyErr_Format(PyExc_ValueError, "argument '%s' must have shape (%zd,)", arg, cols);
        else
            PyErr_Format(PyExc_ValueError, "argument '%s' must have shape (%zd, %zd)", arg, rows,
                         cols);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* A str argument as UTF-8 (TypeError naming it otherwise; no embedded NUL). */
static const char *str_arg(PyObject *obj, const char *arg) {
    if (!PyUnicode_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "argument '%s' must be str, got %.100s", arg,
                     Py_TYPE(obj)->tp_name);
        return NULL;
    }
    Py_ssize_t size;
    const char *text = PyUnicode_AsUTF8AndSize(obj, &size);
    if (text && (Py_ssize_t)strlen(text) != size) {
        PyErr_Format(PyExc_ValueError, "argument '%s' must not contain NUL characters", arg);
        return NULL;
    }
    return text;
}

/* The index of the first non-finite value of v[0:n] (doubles, or floats when `single`), or -1.
 * 64 bytes at a time (eight doubles or sixteen floats) by the exponent bits of their 32-bit
 * words in 16-byte integer vectors (all ones: inf or NaN; a double's low word never matches),
 * with one branch per block, then value by value from the block that holds one: about half
 * the time of a loop testing each value (0.13 against 0.24 ns per double on a Zen 5 core),
 * which the compiler does not vectorize because it stops at the first hit; the measurements
 * are checked on every call, eight values per sample for the full car. */
static Py_ssize_t first_non_finite_of(const void *v, Py_ssize_t n, int single) {
    const Py_ssize_t block = single ? 16 : 8;
    Py_ssize_t i = 0;
#if (defined(__GNUC__) || defined(__clang__)) && defined(__BYTE_ORDER__) && \
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    typedef unsigned int mg_v4u __attribute__((vector_size(16)));
    typedef int mg_v4i __attribute__((vector_size(16)));
    const unsigned int e = single ? 0x7f800000u : 0x7ff00000u, lo = single ? e : 0u;
    const mg_v4u mask = {lo, e, lo, e};
    const mg_v4u match = {single ? e : 1u, e, single ? e : 1u, e};
    const char *bytes = v;
    for (; i + block <= n; i += block) {
        mg_v4u a, b, c, d;
        const char *at = bytes + i * (single ? 4 : 8);
        memcpy(&a, at, sizeof a);
        memcpy(&b, at + 16, sizeof b);
        memcpy(&c, at + 32, sizeof c);
        memcpy(&d, at + 48, sizeof d);
        mg_v4i hit = ((a & mask) == match) | ((b & mask) == match) | ((c & mask) == match) |
                     ((d & mask) == match);
        if (hit[0] | hit[1] | hit[2] | hit[3]) break;
    }
#endif
    for (; i < n; ++i)
        if (single ? !isfinite(((const float *)v)[i]) : !isfinite(((const double *)v)[i]))
            return i;
    return -1;
}

static Py_ssize_t first_non_finite(const double *v, Py_ssize_t n) {
    return first_non_finite_of(v, n, 0);
}

static int check_finite(const double *v, Py_ssize_t n, const char *arg) {
    const Py_ssize_t i = first_non_finite(v, n);
    if (i < 0) return 0;
    PyErr_Format(PyExc_ValueError, "argument '%s' holds a non-finite value at index %zd", arg, i);
    return -1;
}

/* A non-finite value of a (rows x cols) row-major buffer of doubles (`single` 0) or floats
 * (1): ValueError naming sample and column (or index for rows == 1). */
static int check_finite_values(const void *v, int single, Py_ssize_t rows, Py_ssize_t cols,
                               const char *arg) {
    const Py_ssize_t i = first_non_finite_of(v, rows * cols, single);
    if (i < 0) return 0;
    PyErr_Format(PyExc_ValueError, "argument '%s' holds a non-finite value at sample %zd, "
                 "column %zd", arg, i / cols, i % cols);
    return -1;
}

static int check_finite_rows(const double *v, Py_ssize_t rows, Py_ssize_t cols,
                             const char *arg) {
    return check_finite_values(v, 0, rows, cols, arg);
}

/* An output buffer sharing memory with another argument: the loop would read what it has
 * already overwritten (ValueError naming both). */
static int check_disjoint(const Py_buffer *out, const char *out_name, const Py_buffer *other,
                          const char *other_name) {
    const char *a = out->buf, *b = other->buf;
    if (out->len > 0 && other->len > 0 && a < b + other->len && b < a + out->len) {
        PyErr_Format(PyExc_ValueError, "argument '%s' shares memory with '%s'; pass separate "
                     "arrays", out_name, other_name);
        return -1;
    }
    return 0;
}

/* Work memory of one call: CasADi's argument/result pointer arrays and work vectors (the
 * larger of setup's and fast's), the setup result c, plus float copies of every input and
 * output for the single-precision variants. Sized with a floor of 1 because CasADi reports 0
 * for some functions. */
typedef struct {
    const double **arg; double **res; mg_int *iw; double *w; double *c;
    const float **argf; float **resf; float *wf; float *buf;
} work_t;

static void work_free(work_t *m) {
    free((void *)m->arg); free(m->res); free(m->iw); free(m->w); free(m->c);
    free((void *)m->argf); free(m->resf); free(m->wf); free(m->buf);
}

static mg_int max_int(mg_int a, mg_int b) { return a > b ? a : b; }

static int work_alloc(const mg_entry *e, work_t *m) {
    mg_int sz_arg = 0, sz_res = 0, sz_iw = 0, sz_w = 0, a = 0, r = 0, i = 0, w = 0;
    memset(m, 0, sizeof(*m));
    e->setup_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    e->fast_work(&a, &r, &i, &w);
    sz_arg = max_int(max_int(sz_arg, a), 4);
    sz_res = max_int(max_int(sz_res, r), 2);
    sz_iw = max_int(max_int(sz_iw, i), 1);
    sz_w = max_int(max_int(sz_w, w), 1);
    size_t nc = (size_t)(e->nc > 0 ? e->nc : 1);
    m->iw = calloc((size_t)sz_iw, sizeof(mg_int));
    if (e->fast_f64) {
        m->arg = calloc((size_t)sz_arg, sizeof(double *));
        m->res = calloc((size_t)sz_res, sizeof(double *));
        m->w = calloc((size_t)sz_w, sizeof(double));
        m->c = calloc(nc, sizeof(double));
        if (!m->arg || !m->res || !m->w || !m->c || !m->iw) goto fail;
    } else {
        m->argf = calloc((size_t)sz_arg, sizeof(float *));
        m->resf = calloc((size_t)sz_res, sizeof(float *));
        m->wf = calloc((size_t)sz_w, sizeof(float));
        m->buf = calloc((size_t)(2 * e->nx + e->ny + e->np + 1 + e->nout) + nc, sizeof(float));
        if (!m->argf || !m->resf || !m->wf || !m->buf || !m->iw) goto fail;
    }
    return 0;
fail:
    work_free(m);
    PyErr_NoMemory();
    return -1;
}

/* Run N steps from x (nx). Y (N x ny) in; X (N x nx) receives x_next of every step and OUT
 * (N x nout) the outputs. setup(p, dt) runs once, fast(x, y, c) per sample (together equal to
 * the step function bit for bit). Returns the first failing sample index, or -1 when all
 * succeed. */
static Py_ssize_t run_loop(const mg_entry *e, work_t *m, const double *x0, const double *Y,
                           const double *p, double dt, Py_ssize_t N, double *X, double *OUT) {
    const int nx = e->nx, ny = e->ny, np = e->np, nout = e->nout;
    if (e->fast_f64) {
        m->arg[0] = p;
        m->arg[1] = &dt;
        m->res[0] = m->c;
        if (e->setup_f64(m->arg, m->res, m->iw, m->w, 0)) return 0;
        for (Py_ssize_t k = 0; k < N; ++k) {
            m->arg[0] = k ? X + (k - 1) * nx : x0;
            m->arg[1] = Y + k * ny;
            m->arg[2] = m->c;
            m->res[0] = X + k * nx;
            m->res[1] = OUT + k * nout;
            if (e->fast_f64(m->arg, m->res, m->iw, m->w, 0)) return k;
        }
        return -1;
    }
    float *xf = m->buf, *xn = xf + nx, *yf = xn + nx, *pf = yf + ny, *dtf = pf + np;
    float *of = dtf + 1, *cf = of + nout;
    const int avx2 = mg_convert_avx2();
    mg_narrow_f narrow = avx2 ? mg_narrow_avx2 : mg_narrow_base;
    mg_widen_f widen = avx2 ? mg_widen_avx2 : mg_widen_base;
    narrow(xf, x0, nx);
    narrow(pf, p, np);
    *dtf = (float)dt;
    m->argf[0] = pf; m->argf[1] = dtf; m->resf[0] = cf;
    if (e->setup_f32(m->argf, m->resf, m->iw, m->wf, 0)) return 0;
    for (Py_ssize_t k = 0; k < N; ++k) {
        narrow(yf, Y + k * ny, ny);
        m->argf[0] = xf; m->argf[1] = yf; m->argf[2] = cf;
        m->resf[0] = xn; m->resf[1] = of;
        if (e->fast_f32(m->argf, m->resf, m->iw, m->wf, 0)) return k;
        widen(X + k * nx, xn, nx);
        widen(OUT + k * nout, of, nout);
        float *t = xf; xf = xn; xn = t;  /* the next step reads this one's state */
    }
    return -1;
}

PyDoc_STRVAR(run_doc,
"run(name, x0, Y, p, dt, X, OUT)\n--\n\n"
"Run the observer `name` over the N samples of Y (N, ny) from state x0 (nx,), with parameters\n"
"p (np,) and sample interval dt (s). Fills X (N, nx) with the state after each sample and\n"
"OUT (N, nout) with the outputs. All arrays float64, C-contiguous, finite; X and OUT\n"
"writable and sharing no memory with each other or with the inputs.\n"
"The loop runs in C with the GIL released; chunked calls continuing from X[-1] equal one\n"
"long call bit for bit.");

static PyObject *core_run(PyObject *self, PyObject *args) {
    PyObject *oname, *ox0, *oY, *op, *odt, *oX, *oOUT;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOOOOOO:run", &oname, &ox0, &oY, &op, &odt, &oX, &oOUT))
        return NULL;
    const char *name = str_arg(oname, "name");
    if (!name) return NULL;
    const mg_entry *e = find_entry(name);
    if (!e) return NULL;
    double dt = PyFloat_AsDouble(odt);
    if (dt == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        return PyErr_Format(PyExc_TypeError, "argument 'dt' must be a number of seconds, got "
                            "%.100s", Py_TYPE(odt)->tp_name);
    }
    if (!(dt > 0.0) || !isfinite(dt))
        return PyErr_Format(PyExc_ValueError, "argument 'dt' must be a finite positive number "
                            "of seconds, got %R", odt);
    Py_buffer bx0, bY, bp, bX, bOUT;
    if (get_array(ox0, "x0", -1, e->nx, 0, &bx0)) return NULL;
    if (PyObject_GetBuffer(oY, &bY, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        PyBuffer_Release(&bx0);
        return PyErr_Format(PyExc_TypeError, "argument 'Y' must be a C-contiguous float64 array");
    }
    Py_ssize_t N = bY.ndim == 2 ? bY.shape[0] : -1;
    PyBuffer_Release(&bY);
    if (N < 0) {
        PyBuffer_Release(&bx0);
        return PyErr_Format(PyExc_ValueError, "argument 'Y' must be 2-D (N, %d)", e->ny);
    }
    if (get_array(oY, "Y", N, e->ny, 0, &bY)) { PyBuffer_Release(&bx0); return NULL; }
    if (get_array(op, "p", -1, e->np, 0, &bp)) goto release2;
    if (get_array(oX, "X", N, e->nx, 1, &bX)) goto release3;
    if (get_array(oOUT, "OUT", N, e->nout, 1, &bOUT)) goto release4;
    if (check_finite(bx0.buf, e->nx, "x0") || check_finite(bp.buf, e->np, "p") ||
        check_finite_rows(bY.buf, N, e->ny, "Y")) goto release5;
    if (check_disjoint(&bX, "X", &bx0, "x0") || check_disjoint(&bX, "X", &bY, "Y") ||
        check_disjoint(&bX, "X", &bp, "p") || check_disjoint(&bOUT, "OUT", &bx0, "x0") ||
        check_disjoint(&bOUT, "OUT", &bY, "Y") || check_disjoint(&bOUT, "OUT", &bp, "p") ||
        check_disjoint(&bOUT, "OUT", &bX, "X")) goto release5;

    work_t m;
    if (work_alloc(e, &m)) goto release5;
    Py_ssize_t failed;
    Py_BEGIN_ALLOW_THREADS
    failed = run_loop(e, &m, bx0.buf, bY.buf, bp.buf, dt, N, bX.buf, bOUT.buf);
    Py_END_ALLOW_THREADS
    work_free(&m);
    if (failed >= 0)
        PyErr_Format(PyExc_RuntimeError, "observer '%s' failed at sample %zd", name, failed);
release5:
    PyBuffer_Release(&bOUT);
release4:
    PyBuffer_Release(&bX);
release3:
    PyBuffer_Release(&bp);
release2:
    PyBuffer_Release(&bY);
    PyBuffer_Release(&bx0);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

#include "mg_lanes_loop.h"

PyDoc_STRVAR(run_lanes_doc,
"run_lanes(name, x0, Y, p, dt, X, OUT, columns=None, *, stream=None)\n--\n\n"
"Run the observer `name` over G groups of L drives of N samples each with its SIMD lanes\n"
"variant (L = info(name)['lanes']), every array in the lanes layout (element j of lane l at\n"
"[..., j, l]): x0 (G, nx, L), Y (G, N, ny, L), p (G L, np), dt (G L, 1) s; fills\n"
"X (G, N, nx, L) and OUT (G, N, nout, L). With `columns` (a sequence of C output indices):\n"
"X (G, nx, L) receives the state after the last sample and OUT (G, N, C, L) those outputs\n"
"only (less memory traffic). Lane l of group g equals run() of that drive bit for bit.\n"
"Arrays float64, C-contiguous, finite; X and OUT writable and sharing no memory with each\n"
"other or the inputs. A float variant (precision f32) also takes x0, Y, X and OUT float32\n"
"(p and dt stay float64): its all-float build then reads and writes them directly, half the\n"
"bytes and no conversion, and lane l equals run() of the drive's y widened from float32\n"
"(the same float values). ValueError when the observer has no lanes variant.\n"
"Y, X and OUT starting on a 64-byte boundary run fastest (each row of L lanes is then\n"
"whole cache lines: modelgen.runtime.aligned.aligned_empty). `stream`: whether the full\n"
"X and OUT are written with non-temporal stores, past the caches (True: whenever X and OUT\n"
"are 32-byte aligned, False: never, None: when a group writes more than the last-level\n"
"cache holds, where it is faster); the values are the same either way.");

/* A C-contiguous buffer of exactly the given shape (ndim <= 4) holding float64 (`single`
 * 0) or float32 (1) values. */
static int get_shaped(PyObject *obj, const char *arg, int ndim, const Py_ssize_t *shape,
                      int writable, int single, Py_buffer *view) {
    if (get_buffer(obj, arg, writable, view)) return -1;
    int ok = view->format && strcmp(view->format, single ? "f" : "d") == 0 &&
             view->ndim == ndim;
    for (int i = 0; ok && i < ndim; ++i) ok = view->shape[i] == shape[i];
    if (!ok) {
        char want[96];
        int at = 0;
        for (int i = 0; i < ndim && at < 80; ++i)
            at += snprintf(want + at, sizeof want - (size_t)at, i ? ", %zd" : "%zd", shape[i]);
        PyErr_Format(PyExc_ValueError, "argument '%s' must be %s of shape (%s)", arg,
                     single ? "float32 (as Y is)" : "float64", want);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* The output indices of run_lanes' `columns` argument: a new int array (*n of them), or NULL
 * with an exception. */
static int *lanes_columns(PyObject *ocols, const mg_entry *e, int *n) {
    PyObject *seq = PySequence_Fast(ocols, "argument 'columns' must be a sequence of output "
                                           "indices");
    if (!seq) return NULL;
    Py_ssize_t count = PySequence_Fast_GET_SIZE(seq);
    if (count < 1 || count > e->nout) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "argument 'columns' must hold 1 to %d output indices, "
                     "got %zd", e->nout, count);
        return NULL;
    }
    int *cols = malloc((size_t)count * sizeof(int));
    if (!cols) {
        Py_DECREF(seq);
        PyErr_NoMemory();
        return NULL;
    }
    for (Py_ssize_t i = 0; i < count; ++i) {
        long v = PyLong_AsLong(PySequence_Fast_GET_ITEM(seq, i));
        if (v == -1 && PyErr_Occurred()) {
            PyErr_Clear();
            PyErr_Format(PyExc_TypeError, "columns[%zd] must be an integer", i);
        } else if (v < 0 || v >= e->nout) {
            PyErr_Format(PyExc_ValueError, "columns[%zd] = %ld is not an output index "
                         "(0..%d)", i, v, e->nout - 1);
        }
        if (PyErr_Occurred()) {
            free(cols);
            Py_DECREF(seq);
            return NULL;
        }
        cols[i] = (int)v;
    }
    Py_DECREF(seq);
    *n = (int)count;
    return cols;
}

static PyObject *core_run_lanes(PyObject *self, PyObject *args, PyObject *kwargs) {
    static char *keywords[] = {"name", "x0", "Y", "p", "dt", "X", "OUT", "columns", "stream",
                               NULL};
    PyObject *oname, *ox0, *oY, *op, *odt, *oX, *oOUT, *ocols = Py_None, *ostream = Py_None;
    (void)self;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOOOOO|O$O:run_lanes", keywords, &oname,
                                     &ox0, &oY, &op, &odt, &oX, &oOUT, &ocols, &ostream))
        return NULL;
    int streamed = -1;
    if (ostream != Py_None && (streamed = PyObject_IsTrue(ostream)) < 0) return NULL;
    const char *name = str_arg(oname, "name");
    const mg_entry *e = name ? find_entry(name) : NULL;
    if (!e) return NULL;
    if (!mg_lanes_isa(e))
        return PyErr_Format(PyExc_ValueError, "observer '%s' has no SIMD lanes variant (a baked "
                            "variant, or a compiler without vector extensions): use run()", name);
    const Py_ssize_t L = mg_lanes_of(e);
    Py_buffer probe, bx0, bY, bp, bdt, bX, bOUT;
    if (PyObject_GetBuffer(oY, &probe, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        return PyErr_Format(PyExc_TypeError, "argument 'Y' must be a C-contiguous float64 "
                            "(or, for a float variant, float32) array");
    }
    Py_ssize_t G = probe.ndim == 4 ? probe.shape[0] : -1, N = G > 0 ? probe.shape[1] : -1;
    /* float32 Y: x0, X and OUT float32 too, run by the all-float build without conversion */
    const int single = probe.format && strcmp(probe.format, "f") == 0;
    PyBuffer_Release(&probe);
    if (single && !e->fast_f32)
        return PyErr_Format(PyExc_ValueError, "observer '%s' computes in double: float32 "
                            "arrays need its float variant (precision 'f32'), or pass "
                            "float64", name);
    if (G < 1 || N < 1)
        return PyErr_Format(PyExc_ValueError, "argument 'Y' must be (G, N, %d, %zd): G >= 1 "
                            "groups of %zd drives, N >= 1 samples", e->ny, L, L);
    const Py_ssize_t D = G * L;
    int ncols = 0, *cols = NULL;
    if (ocols != Py_None && !(cols = lanes_columns(ocols, e, &ncols))) return NULL;
    Py_ssize_t s_x0[] = {G, e->nx, L}, s_Y[] = {G, N, e->ny, L}, s_p[] = {D, e->np};
    Py_ssize_t s_dt[] = {D, 1}, s_X[] = {G, N, e->nx, L}, s_OUT[] = {G, N, e->nout, L};
    Py_ssize_t s_Xlast[] = {G, e->nx, L}, s_SEL[] = {G, N, ncols, L};
    if (get_shaped(ox0, "x0", 3, s_x0, 0, single, &bx0)) { free(cols); return NULL; }
    if (get_shaped(oY, "Y", 4, s_Y, 0, single, &bY)) goto r1;
    if (get_shaped(op, "p", 2, s_p, 0, 0, &bp)) goto r2;
    if (get_shaped(odt, "dt", 2, s_dt, 0, 0, &bdt)) goto r3;
    if (cols ? get_shaped(oX, "X", 3, s_Xlast, 1, single, &bX)
             : get_shaped(oX, "X", 4, s_X, 1, single, &bX))
        goto r4;
    if (get_shaped(oOUT, "OUT", 4, cols ? s_SEL : s_OUT, 1, single, &bOUT)) goto r5;
    const double *dts = bdt.buf;
    for (Py_ssize_t d = 0; d < D; ++d)
        if (!(dts[d] > 0.0) || !isfinite(dts[d])) {
            PyErr_Format(PyExc_ValueError, "dt[%zd] must be a finite positive number of "
                         "seconds", d);
            goto r6;
        }
    if (check_finite_values(bx0.buf, single, G, e->nx * L, "x0") ||
        check_finite_rows(bp.buf, D, e->np, "p") ||
        check_finite_values(bY.buf, single, G * N, e->ny * L, "Y")) goto r6;
    if (check_disjoint(&bX, "X", &bx0, "x0") || check_disjoint(&bX, "X", &bY, "Y") ||
        check_disjoint(&bX, "X", &bp, "p") || check_disjoint(&bX, "X", &bdt, "dt") ||
        check_disjoint(&bOUT, "OUT", &bx0, "x0") || check_disjoint(&bOUT, "OUT", &bY, "Y") ||
        check_disjoint(&bOUT, "OUT", &bp, "p") || check_disjoint(&bOUT, "OUT", &bdt, "dt") ||
        check_disjoint(&bOUT, "OUT", &bX, "X")) goto r6;
    {
        work_t m;
        if (work_alloc(e, &m)) goto r6;
        size_t per_lane = (size_t)(2 * e->nx + e->ny + (e->nc > 0 ? e->nc : 1) + e->nout
                                   + (cols ? ncols : 0));
        /* 64-byte aligned: every row of L lanes then starts a cache line (a vector split
         * across two lines costs the lanes about a quarter of their speed) */
        char *raw = calloc(per_lane * (size_t)L * sizeof(double) + 64, 1);
        void *buf = raw ? raw + (64 - (uintptr_t)raw % 64) % 64 : NULL;
        int status = -2;
        if (buf) {
            Py_BEGIN_ALLOW_THREADS
            status = single ? mg_lanes_run_float(e, &m, buf, G, N, bx0.buf, bY.buf, bp.buf,
                                                 bdt.buf, bX.buf, bOUT.buf, cols, ncols,
                                                 streamed)
                            : mg_lanes_run(e, &m, buf, G, N, bx0.buf, bY.buf, bp.buf, bdt.buf,
                                           bX.buf, bOUT.buf, cols, ncols, streamed);
            Py_END_ALLOW_THREADS
        }
        free(raw);
        work_free(&m);
        if (status == -2) PyErr_NoMemory();
        else if (status) PyErr_Format(PyExc_RuntimeError, "observer '%s': setup failed", name);
    }
r6:
    PyBuffer_Release(&bOUT);
r5:
    PyBuffer_Release(&bX);
r4:
    PyBuffer_Release(&bdt);
r3:
    PyBuffer_Release(&bp);
r2:
    PyBuffer_Release(&bY);
r1:
    PyBuffer_Release(&bx0);
    free(cols);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static PyObject *entry_info(const mg_entry *e) {
    const char *isa = mg_lanes_isa(e);
    return Py_BuildValue("{s:s,s:i,s:i,s:i,s:i,s:i,s:s,s:s,s:i,s:z,s:n}", "name", e->name,
                         "nx", e->nx, "ny", e->ny, "np", e->np, "nc", e->nc, "nout", e->nout,
                         "layout_hash", e->layout_hash, "precision",
                         e->fast_f64 ? "double" : "float", "lanes", isa ? mg_lanes_of(e) : 0,
                         "lanes_isa", isa, "stream_bytes", mg_stream_bytes());
}

PyDoc_STRVAR(info_doc, "info(name) -> dict\n--\n\nDimensions and layout hash of one observer, and "
"its SIMD lanes: 'lanes' (L drives per call, 0 without a lanes variant), 'lanes_isa'\n"
"('avx512', 'avx2', 'sse2' or 'base': the instruction set run_lanes uses on this CPU, or\n"
"None) and 'stream_bytes' (the last-level cache size past which run_lanes streams a group's\n"
"X and OUT by default).");

static PyObject *core_info(PyObject *self, PyObject *arg) {
    (void)self;
    const char *name = str_arg(arg, "name");
    const mg_entry *e = name ? find_entry(name) : NULL;
    return e ? entry_info(e) : NULL;
}

PyDoc_STRVAR(names_doc, "names() -> list of str\n--\n\nEvery compiled observer's name.");

static PyObject *core_names(PyObject *self, PyObject *unused) {
    (void)self; (void)unused;
    PyObject *out = PyList_New(mg_registry_size);
    if (!out) return NULL;
    for (int i = 0; i < mg_registry_size; ++i) {
        PyObject *s = PyUnicode_FromString(mg_registry[i].name);
        if (!s) { Py_DECREF(out); return NULL; }
        PyList_SET_ITEM(out, i, s);
    }
    return out;
}

PyDoc_STRVAR(model_doc,
"model(vehicle, p, out)\n--\n\n"
"Evaluate the vehicle's model at parameters p (np,) into out (nout,): M, B, K, C, D\n"
"row-major, the static tyre loads (N), then the geometry (tyre offsets m, track signs,\n"
"track width m, deflection Jacobian nu x nq, wheel rows; modelgen.model.flat).");

static PyObject *core_model(PyObject *self, PyObject *args) {
    PyObject *oname, *op, *oout;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOO:model", &oname, &op, &oout)) return NULL;
    const char *name = str_arg(oname, "vehicle");
    if (!name) return NULL;
    const mg_model *e = NULL;
    for (int i = 0; i < mg_models_size; ++i)
        if (strcmp(mg_models[i].vehicle, name) == 0) e = &mg_models[i];
    if (!e) return PyErr_Format(PyExc_ValueError, "no compiled model for vehicle '%s'", name);
    Py_ssize_t nout = e->nout;
    Py_buffer bp, bout;
    if (get_array(op, "p", -1, e->np, 0, &bp)) return NULL;
    if (get_array(oout, "out", -1, nout, 1, &bout)) { PyBuffer_Release(&bp); return NULL; }
    int failed = check_finite(bp.buf, e->np, "p") || check_disjoint(&bout, "out", &bp, "p");
    if (!failed) {
        mg_int sz_arg = 0, sz_res = 0, sz_iw = 0, sz_w = 0;
        e->work(&sz_arg, &sz_res, &sz_iw, &sz_w);
        const double **arg = calloc((size_t)(sz_arg > 1 ? sz_arg : 1), sizeof(double *));
        double **res = calloc((size_t)(sz_res > 1 ? sz_res : 1), sizeof(double *));
        mg_int *iw = calloc((size_t)(sz_iw > 1 ? sz_iw : 1), sizeof(mg_int));
        double *w = calloc((size_t)(sz_w > 1 ? sz_w : 1), sizeof(double));
        if (!arg || !res || !iw || !w) {
            PyErr_NoMemory();
            failed = 1;
        } else {
            arg[0] = bp.buf;
            res[0] = bout.buf;
            if (e->eval(arg, res, iw, w, 0)) {
                PyErr_Format(PyExc_RuntimeError, "model of '%s' failed", name);
                failed = 1;
            }
        }
        free((void *)arg); free(res); free(iw); free(w);
    }
    PyBuffer_Release(&bout);
    PyBuffer_Release(&bp);
    if (failed) return NULL;
    Py_RETURN_NONE;
}

/* Work vectors for a CasADi function, floor of 1 (CasADi reports 0 for some functions). */
typedef struct { const double **arg; double **res; mg_int *iw; double *w; } fwork_t;

static int fwork_alloc(mg_work work, fwork_t *m) {
    mg_int a = 0, r = 0, i = 0, w = 0;
    work(&a, &r, &i, &w);
    m->arg = calloc((size_t)(a > 8 ? a : 8), sizeof(double *));
    m->res = calloc((size_t)(r > 1 ? r : 1), sizeof(double *));
    m->iw = calloc((size_t)(i > 1 ? i : 1), sizeof(mg_int));
    m->w = calloc((size_t)(w > 1 ? w : 1), sizeof(double));
    if (m->arg && m->res && m->iw && m->w) return 0;
    free((void *)m->arg); free(m->res); free(m->iw); free(m->w);
    PyErr_NoMemory();
    return -1;
}

static void fwork_free(fwork_t *m) {
    free((void *)m->arg); free(m->res); free(m->iw); free(m->w);
}

static int truth_loop(const mg_truth *e, fwork_t *s, fwork_t *o, const double *x0,
                      const double *U, const double *V, const double *p, double dt,
                      Py_ssize_t N, double *X, double *OUT) {
    const int n2 = 2 * e->nq, nu = e->nu, nout = e->nout;
    memcpy(X, x0, sizeof(double) * (size_t)n2);
    for (Py_ssize_t k = 0; k + 1 < N; ++k) {
        s->arg[0] = X + k * n2;
        s->arg[1] = U + k * nu; s->arg[2] = V + k * nu;
        s->arg[3] = U + (k + 1) * nu; s->arg[4] = V + (k + 1) * nu;
        s->arg[5] = p; s->arg[6] = &dt;
        s->res[0] = X + (k + 1) * n2;
        if (e->step(s->arg, s->res, s->iw, s->w, 0)) return -1;
    }
    for (Py_ssize_t k = 0; k < N; ++k) {
        o->arg[0] = X + k * n2; o->arg[1] = X + k * n2 + e->nq;
        o->arg[2] = U + k * nu; o->arg[3] = V + k * nu; o->arg[4] = p;
        o->res[0] = OUT + k * nout;
        if (e->out(o->arg, o->res, o->iw, o->w, 0)) return -1;
    }
    return 0;
}

PyDoc_STRVAR(truth_doc,
"truth(name, x0, U, V, p, dt, X, OUT)\n--\n\n"
"Integrate the truth simulator `name` ('<vehicle>/nonlinear' or '/linear') from x0 (2 nq,)\n"
"over road heights U and rates V (N, nu) sampled every dt: fills X (N, 2 nq) with [q, q'] at\n"
"every sample and OUT (N, nout) with [q'', deflections, corner accelerations, body-point\n"
"acceleration components] (modelgen.world.simulation.Truth; nout from truth_info).");

static PyObject *core_truth(PyObject *self, PyObject *args) {
    const char *name;
    PyObject *ox0, *oU, *oV, *op, *oX, *oOUT;
    double dt;
    (void)self;
    if (!PyArg_ParseTuple(args, "sOOOOdOO:truth", &name, &ox0, &oU, &oV, &op, &dt, &oX, &oOUT))
        return NULL;
    const mg_truth *e = NULL;
    for (int i = 0; i < mg_truths_size; ++i)
        if (strcmp(mg_truths[i].name, name) == 0) e = &mg_truths[i];
    if (!e) return PyErr_Format(PyExc_ValueError, "no compiled truth simulator '%s'", name);
    if (!(dt > 0.0) || !isfinite(dt))
        return PyErr_Format(PyExc_ValueError, "argument 'dt' must be a finite positive number");
    Py_buffer bx0, bU, bV, bp, bX, bOUT;
    if (get_array(ox0, "x0", -1, 2 * e->nq, 0, &bx0)) return NULL;
    if (PyObject_GetBuffer(oU, &bU, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        PyBuffer_Release(&bx0);
        return PyErr_Format(PyExc_TypeError, "argument 'U' must be a C-contiguous float64 array");
    }
    Py_ssize_t N = bU.ndim == 2 ? bU.shape[0] : -1;
    PyBuffer_Release(&bU);
    if (N < 1) {
        PyBuffer_Release(&bx0);
        return PyErr_Format(PyExc_ValueError, "argument 'U' must be 2-D (N, %d), N >= 1", e->nu);
    }
    int ok = 0;
    if (get_array(oU, "U", N, e->nu, 0, &bU)) goto r0;
    if (get_array(oV, "V", N, e->nu, 0, &bV)) goto r1;
    if (get_array(op, "p", -1, e->np, 0, &bp)) goto r2;
    if (get_array(oX, "X", N, 2 * e->nq, 1, &bX)) goto r3;
    if (get_array(oOUT, "OUT", N, e->nout, 1, &bOUT)) goto r4;
    if (check_finite(bp.buf, e->np, "p") || check_finite(bx0.buf, 2 * e->nq, "x0") ||
        check_finite_rows(bU.buf, N, e->nu, "U") || check_finite_rows(bV.buf, N, e->nu, "V"))
        goto r5;
    if (check_disjoint(&bX, "X", &bx0, "x0") || check_disjoint(&bX, "X", &bU, "U") ||
        check_disjoint(&bX, "X", &bV, "V") || check_disjoint(&bX, "X", &bp, "p") ||
        check_disjoint(&bOUT, "OUT", &bx0, "x0") || check_disjoint(&bOUT, "OUT", &bU, "U") ||
        check_disjoint(&bOUT, "OUT", &bV, "V") || check_disjoint(&bOUT, "OUT", &bp, "p") ||
        check_disjoint(&bOUT, "OUT", &bX, "X")) goto r5;
    fwork_t s, o;
    if (fwork_alloc(e->step_work, &s)) goto r5;
    if (fwork_alloc(e->out_work, &o)) { fwork_free(&s); goto r5; }
    int failed;
    Py_BEGIN_ALLOW_THREADS
    failed = truth_loop(e, &s, &o, bx0.buf, bU.buf, bV.buf, bp.buf, dt, N, bX.buf, bOUT.buf);
    Py_END_ALLOW_THREADS
    fwork_free(&s);
    fwork_free(&o);
    if (failed) PyErr_Format(PyExc_RuntimeError, "truth simulator '%s' failed", name);
    else ok = 1;
r5: PyBuffer_Release(&bOUT);
r4: PyBuffer_Release(&bX);
r3: PyBuffer_Release(&bp);
r2: PyBuffer_Release(&bV);
r1: PyBuffer_Release(&bU);
r0: PyBuffer_Release(&bx0);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

static PyObject *core_truth_names(PyObject *self, PyObject *unused) {
    (void)self; (void)unused;
    PyObject *out = PyList_New(mg_truths_size);
    if (!out) return NULL;
    for (int i = 0; i < mg_truths_size; ++i) {
        PyObject *s = PyUnicode_FromString(mg_truths[i].name);
        if (!s) { Py_DECREF(out); return NULL; }
        PyList_SET_ITEM(out, i, s);
    }
    return out;
}

static PyMethodDef methods[] = {
    {"truth", core_truth, METH_VARARGS, truth_doc},
    {"truth_names", core_truth_names, METH_NOARGS, "truth_names() -> list of str"},
    {"model", core_model, METH_VARARGS, model_doc},
    {"run", core_run, METH_VARARGS, run_doc},
    {"run_lanes", (PyCFunction)(void (*)(void))core_run_lanes, METH_VARARGS | METH_KEYWORDS,
     run_lanes_doc},
    {"info", core_info, METH_O, info_doc},
    {"names", core_names, METH_NOARGS, names_doc},
    {NULL, NULL, 0, NULL},
};

#ifndef MG_MODULE_NAME
#define MG_MODULE_NAME _core
#endif
#define MG_CAT(a, b) a##b
#define MG_XCAT(a, b) MG_CAT(a, b)
#define MG_STR(a) #a
#define MG_XSTR(a) MG_STR(a)

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, MG_XSTR(MG_MODULE_NAME),
    "Generated observers compiled into one extension (see modelgen.runtime.core).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC MG_XCAT(PyInit_, MG_MODULE_NAME)(void) { return PyModule_Create(&module); }
