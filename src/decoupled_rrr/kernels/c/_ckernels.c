/* CPython glue of the C kernels (drr_kernels.h): decoupled_rrr.kernels._ckernels.
 *
 * Arrays come through the buffer protocol (float64, C-contiguous; no numpy headers, so the build
 * needs only a C compiler); the batches release the GIL. METH_FASTCALL throughout: a single
 * sample's call costs about a tenth of a microsecond.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "drr_kernels.h"

/* a read-only (writable) float64 C-contiguous buffer of exactly `count` doubles */
static int get_doubles(PyObject *obj, Py_buffer *view, Py_ssize_t count, int writable, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0 ||
        (count >= 0 && view->len != count * 8)) {
        PyErr_Format(PyExc_ValueError, "%s must be a C-contiguous float64 buffer of %zd values", name, count);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

typedef void (*batch_fn)(const double *, const double *, const double *, const double *, double *, long,
                         long, long, long *);

static void run_model(const double *k, const double *X, const double *Xd, const double *Xdd, double *out,
                      long n, long start, long stop, long *flagged) {
    drr_model_rows(k, X, Xd, Xdd, out, n, start, stop);
    *flagged = 0;
}

static void run_torques(const double *k, const double *X, const double *Xd, const double *Xdd, double *out,
                        long n, long start, long stop, long *flagged) {
    *flagged = drr_torques_batch(k, X, Xd, Xdd, out, n);
}

/* f(k, X, Xd, Xdd, out[, start, stop]): X, Xd, Xdd (n, 3); out of out_per_row * n doubles; rows
 * start <= i < stop only where given (model_batch) */
static PyObject *batch(PyObject *const *args, Py_ssize_t nargs, batch_fn fn, Py_ssize_t out_per_row,
                       const char *name, int ranged) {
    if (!(nargs == 5 || (ranged && nargs == 7))) {
        PyErr_Format(PyExc_TypeError, "%s takes 5 arguments (k, X, Xd, Xdd, out)%s", name,
                     ranged ? " and optionally start, stop" : "");
        return NULL;
    }
    long start = 0, stop = -1;
    if (nargs == 7) {
        start = PyLong_AsLong(args[5]);
        stop = PyLong_AsLong(args[6]);
        if (PyErr_Occurred()) return NULL;
    }
    Py_buffer v[5];
    int got = 0;
    PyObject *result = NULL;
    if (get_doubles(args[0], &v[0], DRR_N_CONSTANTS, 0, "k") < 0) goto done;
    got = 1;
    if (get_doubles(args[1], &v[1], -1, 0, "X") < 0) goto done;
    got = 2;
    Py_ssize_t n = v[1].len / 24;
    if (v[1].len != n * 24) {
        PyErr_SetString(PyExc_ValueError, "X must hold (n, 3) values");
        goto done;
    }
    if (get_doubles(args[2], &v[2], 3 * n, 0, "Xd") < 0) goto done;
    got = 3;
    if (get_doubles(args[3], &v[3], 3 * n, 0, "Xdd") < 0) goto done;
    got = 4;
    if (get_doubles(args[4], &v[4], out_per_row * n, 1, "out") < 0) goto done;
    got = 5;
    if (stop < 0) stop = (long)n;
    if (start < 0 || start > stop || stop > n) {
        PyErr_SetString(PyExc_ValueError, "rows start, stop out of range");
        goto done;
    }
    long flagged;
    Py_BEGIN_ALLOW_THREADS fn((const double *)v[0].buf, (const double *)v[1].buf, (const double *)v[2].buf,
                              (const double *)v[3].buf, (double *)v[4].buf, (long)n, start, stop, &flagged);
    Py_END_ALLOW_THREADS result = PyLong_FromLong(flagged);
done:
    for (int i = 0; i < got; ++i) PyBuffer_Release(&v[i]);
    return result;
}

static PyObject *model_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    return batch(args, nargs, run_model, DRR_N_OUT, "model_batch", 1);
}

static PyObject *torques_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    return batch(args, nargs, run_torques, 3, "torques_batch", 0);
}

/* orientation_sine_batch(k, X, sine): X (n, 3) poses, sine (n,) written; the GIL is released */
static PyObject *orientation_sine_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "orientation_sine_batch takes 3 arguments (k, X, sine)");
        return NULL;
    }
    Py_buffer v[3];
    int got = 0;
    PyObject *result = NULL;
    if (get_doubles(args[0], &v[0], DRR_N_CONSTANTS, 0, "k") < 0) goto done;
    got = 1;
    if (get_doubles(args[1], &v[1], -1, 0, "X") < 0) goto done;
    got = 2;
    Py_ssize_t n = v[1].len / 24;
    if (v[1].len != n * 24) {
        PyErr_SetString(PyExc_ValueError, "X must hold (n, 3) values");
        goto done;
    }
    if (get_doubles(args[2], &v[2], n, 1, "sine") < 0) goto done;
    got = 3;
    Py_BEGIN_ALLOW_THREADS drr_orientation_sine_batch((const double *)v[0].buf, (const double *)v[1].buf,
                                                      (double *)v[2].buf, (long)n);
    Py_END_ALLOW_THREADS Py_INCREF(Py_None);
    result = Py_None;
done:
    for (int i = 0; i < got; ++i) PyBuffer_Release(&v[i]);
    return result;
}

/* three floats from a tuple, a list or a float64 buffer of shape (3,); 0 on success, -1 (no error set) else */
static int three(PyObject *obj, double *out) {
    if (PyTuple_CheckExact(obj) || PyList_CheckExact(obj)) {
        if (PySequence_Fast_GET_SIZE(obj) != 3) return -1;
        PyObject **items = PySequence_Fast_ITEMS(obj);
        for (int j = 0; j < 3; ++j) {
            PyObject *o = items[j];
            out[j] = PyFloat_CheckExact(o) ? PyFloat_AS_DOUBLE(o) : PyFloat_AsDouble(o);
            if (out[j] == -1.0 && PyErr_Occurred()) {
                PyErr_Clear();
                return -1;
            }
        }
        return 0;
    }
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyErr_Clear();
        return -1;
    }
    /* shape (3,) only: a (1, 3) batch is three doubles too, and keeps its batch shape */
    int ok = view.ndim == 1 && view.len == 24 && view.itemsize == 8 && view.format != NULL &&
             strcmp(view.format, "d") == 0;
    if (ok) memcpy(out, view.buf, 24);
    PyBuffer_Release(&view);
    return ok ? 0 : -1;
}

/* torques_sample(k, x, xd, xdd) -> (tau1, tau2, tau3), or None where the sample is not regular, an
 * input is not three floats, or an |input| is above INPUT_LIMIT (the caller then runs the full model,
 * which gives the limit or names the error) */
static PyObject *torques_sample(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "torques_sample takes 4 arguments (k, x, xd, xdd)");
        return NULL;
    }
    Py_buffer kv;
    if (get_doubles(args[0], &kv, DRR_N_CONSTANTS, 0, "k") < 0) return NULL;
    double k[DRR_N_CONSTANTS], s[DRR_N_SAMPLE], tau[3];
    memcpy(k, kv.buf, sizeof k);
    PyBuffer_Release(&kv);
    if (three(args[1], s) < 0 || three(args[2], s + 3) < 0 || three(args[3], s + 6) < 0) Py_RETURN_NONE;
    int ok = drr_torques_sample(k, s, tau);
    for (int j = 0; j < DRR_N_SAMPLE; ++j) ok &= fabs(s[j]) <= DRR_INPUT_LIMIT;
    if (!ok) Py_RETURN_NONE;
    PyObject *t = PyTuple_New(3);
    if (t == NULL) return NULL;
    for (int j = 0; j < 3; ++j) PyTuple_SET_ITEM(t, j, PyFloat_FromDouble(tau[j]));
    return t;
}

/* model_sample(k, x, y, phi, xd, yd, phid, xdd, ydd, phidd) -> the N_OUT floats of source.Output */
static PyObject *model_sample(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 1 + DRR_N_SAMPLE) {
        PyErr_SetString(PyExc_TypeError, "model_sample takes 10 arguments (k and the 9 floats of a sample)");
        return NULL;
    }
    Py_buffer kv;
    if (get_doubles(args[0], &kv, DRR_N_CONSTANTS, 0, "k") < 0) return NULL;
    double k[DRR_N_CONSTANTS], s[DRR_N_SAMPLE], out[DRR_N_OUT];
    memcpy(k, kv.buf, sizeof k);
    PyBuffer_Release(&kv);
    for (int j = 0; j < DRR_N_SAMPLE; ++j) {
        s[j] = PyFloat_AsDouble(args[1 + j]);
        if (s[j] == -1.0 && PyErr_Occurred()) return NULL;
    }
    drr_model_sample(k, s, out);
    PyObject *t = PyTuple_New(DRR_N_OUT);
    if (t == NULL) return NULL;
    for (int m = 0; m < DRR_N_OUT; ++m) PyTuple_SET_ITEM(t, m, PyFloat_FromDouble(out[m]));
    return t;
}

/* model_into(k, x, xd, xdd, out) -> bool: source.model at one sample given as three triples (as for
 * torques_sample) into out (N_OUT doubles); True where the sample is regular and every |input| is at
 * most INPUT_LIMIT, False (out then undefined) where it is not, or an input is not three floats */
static PyObject *model_into(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "model_into takes 5 arguments (k, x, xd, xdd, out)");
        return NULL;
    }
    double k[DRR_N_CONSTANTS], s[DRR_N_SAMPLE];
    Py_buffer kv, ov;
    if (get_doubles(args[0], &kv, DRR_N_CONSTANTS, 0, "k") < 0) return NULL;
    memcpy(k, kv.buf, sizeof k);
    PyBuffer_Release(&kv);
    if (three(args[1], s) < 0 || three(args[2], s + 3) < 0 || three(args[3], s + 6) < 0) Py_RETURN_FALSE;
    if (get_doubles(args[4], &ov, DRR_N_OUT, 1, "out") < 0) return NULL;
    double *out = (double *)ov.buf;
    drr_model_sample(k, s, out);
    int ok = out[DRR_OUT_REGULAR] != 0.0;
    PyBuffer_Release(&ov);
    for (int j = 0; j < DRR_N_SAMPLE; ++j) ok &= fabs(s[j]) <= DRR_INPUT_LIMIT;
    return PyBool_FromLong(ok);
}

static PyMethodDef methods[] = {
    {"model_batch", (PyCFunction)(void (*)(void))model_batch, METH_FASTCALL,
     "model_batch(k, X, Xd, Xdd, out[, start, stop]): source.model at each row of X, Xd, Xdd (n, 3) "
     "(or rows start..stop-1) into out (N_OUT, n); the GIL is released. Returns 0."},
    {"torques_batch", (PyCFunction)(void (*)(void))torques_batch, METH_FASTCALL,
     "torques_batch(k, X, Xd, Xdd, out): source.torques_only at each row into out (n, 3), NaN where "
     "a row is not regular; the GIL is released. Returns the number of such rows."},
    {"torques_sample", (PyCFunction)(void (*)(void))torques_sample, METH_FASTCALL,
     "torques_sample(k, x, xd, xdd): (tau1, tau2, tau3) at one sample, or None where it is not "
     "regular."},
    {"model_sample", (PyCFunction)(void (*)(void))model_sample, METH_FASTCALL,
     "model_sample(k, x, y, phi, xd, yd, phid, xdd, ydd, phidd): source.model at one sample, as a "
     "tuple of N_OUT floats in Output order."},
    {"model_into", (PyCFunction)(void (*)(void))model_into, METH_FASTCALL,
     "model_into(k, x, xd, xdd, out): source.model at one sample into out (N_OUT,); True where the "
     "sample is regular with every |input| at most INPUT_LIMIT (else out is not to be read)."},
    {"orientation_sine_batch", (PyCFunction)(void (*)(void))orientation_sine_batch, METH_FASTCALL,
     "orientation_sine_batch(k, X, sine): source.orientation_sine at each row of X (n, 3) into sine "
     "(n,); the GIL is released."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ckernels",
    "The kernels of decoupled_rrr.kernels.source, generated as C (kernels/c/drr_kernels.h).", -1, methods,
};

PyMODINIT_FUNC PyInit__ckernels(void) {
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    if (PyModule_AddIntConstant(m, "N_OUT", DRR_N_OUT) < 0 ||
        PyModule_AddIntConstant(m, "N_CONSTANTS", DRR_N_CONSTANTS) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
