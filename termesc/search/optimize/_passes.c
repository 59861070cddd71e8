/* The two passes over a DAG that the split chances repeat hundreds of times, compiled: the
 * same sums in the same order as the Python loops in termesc/search/optimize/chances.py (the
 * specification; a test holds the three ways, numpy by layer, Python and this, to the same
 * bits). Built with -ffp-contract=off, so no multiply-add is fused and every product is
 * rounded as Python rounds it.
 *
 * Buffers are int64/float64 arrays that Python owns (the buffer protocol: no numpy headers).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

typedef int64_t i64;

/* Take four C-contiguous buffers of 8-byte items, the last one writable. */
static int take(PyObject *args, Py_buffer views[4]) {
    PyObject *items[4];
    if (!PyArg_ParseTuple(args, "OOOO", &items[0], &items[1], &items[2], &items[3])) return -1;
    for (int i = 0; i < 4; i++) {
        int flags = PyBUF_C_CONTIGUOUS | (i == 3 ? PyBUF_WRITABLE : 0);
        if (PyObject_GetBuffer(items[i], &views[i], flags) < 0) {
            for (int j = 0; j < i; j++) PyBuffer_Release(&views[j]);
            return -1;
        }
        if (views[i].itemsize != 8) {
            for (int j = 0; j <= i; j++) PyBuffer_Release(&views[j]);
            PyErr_SetString(PyExc_ValueError, "items of 8 bytes expected");
            return -1;
        }
    }
    i64 edges = (i64)(views[0].len / 8);
    if ((i64)(views[1].len / 8) != edges || (i64)(views[2].len / 8) != edges) {
        for (int j = 0; j < 4; j++) PyBuffer_Release(&views[j]);
        PyErr_SetString(PyExc_ValueError, "tails, heads and shares must have one item per edge");
        return -1;
    }
    return 0;
}

/* forward(tails, heads, shares, pi): pi[head] += pi[tail] * share, edge by edge. */
static PyObject *forward(PyObject *self, PyObject *args) {
    Py_buffer v[4];
    if (take(args, v) < 0) return NULL;
    const i64 *tails = v[0].buf, *heads = v[1].buf;
    const double *shares = v[2].buf;
    double *pi = v[3].buf;
    i64 edges = (i64)(v[0].len / 8);
    Py_BEGIN_ALLOW_THREADS
    for (i64 i = 0; i < edges; i++) pi[heads[i]] += pi[tails[i]] * shares[i];
    Py_END_ALLOW_THREADS
    for (int j = 0; j < 4; j++) PyBuffer_Release(&v[j]);
    Py_RETURN_NONE;
}

/* backward(tails, heads, shares, grad): for the edges of each tail (they stand together), their
 * shares times the heads' values summed in order, then added to the tail's value. */
static PyObject *backward(PyObject *self, PyObject *args) {
    Py_buffer v[4];
    if (take(args, v) < 0) return NULL;
    const i64 *tails = v[0].buf, *heads = v[1].buf;
    const double *shares = v[2].buf;
    double *grad = v[3].buf;
    i64 edges = (i64)(v[0].len / 8);
    Py_BEGIN_ALLOW_THREADS
    i64 current = -1;
    double total = 0.0;
    for (i64 i = 0; i < edges; i++) {
        if (tails[i] != current) {
            if (current >= 0) grad[current] += total;
            current = tails[i];
            total = 0.0;
        }
        total += shares[i] * grad[heads[i]];
    }
    if (current >= 0) grad[current] += total;
    Py_END_ALLOW_THREADS
    for (int j = 0; j < 4; j++) PyBuffer_Release(&v[j]);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"forward", forward, METH_VARARGS,
     "forward(tails, heads, shares, pi): pi[head] += pi[tail] * share, edge by edge."},
    {"backward", backward, METH_VARARGS,
     "backward(tails, heads, shares, grad): each tail's edges summed, then added to it."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_passes",
    "The split chances' passes over a DAG, compiled (termesc.search.optimize.chances has the "
    "Python twins).",
    -1, methods,
};

PyMODINIT_FUNC PyInit__passes(void) { return PyModule_Create(&module); }
