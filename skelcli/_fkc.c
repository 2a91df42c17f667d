/* Optional compiled forward-kinematics kernel for skelcli.fk.solve_fk.
 *
 * world[b, i] = world[b, parents[i]] @ local[b, i]   (parents[i] < i, validated by the caller)
 * world[b, r] = root[b] @ local[b, r]  for roots (parents[r] == -1), or local[b, r] without root.
 *
 * Every product is the full 4x4 product, summed in the same order as numpy's own matmul
 * loop (k = 0..3, left to right, no fused multiply-add unless the compiler is told to),
 * so results equal the numpy reference to rounding, non-affine and non-finite inputs
 * included. Frames are the outer loop: one frame of N joints (N * 128 bytes) stays in
 * L1/L2 while its chain is walked, and local/world are each streamed exactly once.
 *
 * Buffers are C-contiguous float64 (world, local: B*N*16; root: B*16) and int64 parents (N);
 * the Python wrapper checks shapes, dtypes and contiguity. The GIL is released.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

static inline void mul44(const double *restrict a, const double *restrict b, double *restrict c)
{
    for (int r = 0; r < 4; r++) {
        const double a0 = a[4 * r], a1 = a[4 * r + 1], a2 = a[4 * r + 2], a3 = a[4 * r + 3];
        for (int k = 0; k < 4; k++)
            c[4 * r + k] = a0 * b[k] + a1 * b[4 + k] + a2 * b[8 + k] + a3 * b[12 + k];
    }
}

static int get_buf(PyObject *obj, Py_buffer *view, int writable, Py_ssize_t itemsize,
                   Py_ssize_t nitems, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0)
        return -1;
    if (view->itemsize != itemsize || view->len != itemsize * nitems) {
        PyErr_Format(PyExc_ValueError, "_fkc: %s has the wrong size or item size", what);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static PyObject *solve(PyObject *self, PyObject *args)
{
    PyObject *wo, *lo, *po, *ro;
    Py_ssize_t nb, n;
    if (!PyArg_ParseTuple(args, "OOOOnn", &wo, &lo, &po, &ro, &nb, &n))
        return NULL;
    if (nb < 0 || n < 0) {
        PyErr_SetString(PyExc_ValueError, "_fkc: negative size");
        return NULL;
    }
    Py_buffer wv, lv, pv, rv;
    int has_root = ro != Py_None;
    if (get_buf(wo, &wv, 1, 8, nb * n * 16, "world") < 0)
        return NULL;
    if (get_buf(lo, &lv, 0, 8, nb * n * 16, "local") < 0) {
        PyBuffer_Release(&wv);
        return NULL;
    }
    if (get_buf(po, &pv, 0, 8, n, "parents") < 0) {
        PyBuffer_Release(&wv);
        PyBuffer_Release(&lv);
        return NULL;
    }
    if (has_root && get_buf(ro, &rv, 0, 8, nb * 16, "root") < 0) {
        PyBuffer_Release(&wv);
        PyBuffer_Release(&lv);
        PyBuffer_Release(&pv);
        return NULL;
    }
    double *world = (double *)wv.buf;
    const double *local = (const double *)lv.buf;
    const int64_t *parents = (const int64_t *)pv.buf;
    const double *root = has_root ? (const double *)rv.buf : NULL;
    int bad = 0;
    for (Py_ssize_t i = 0; i < n; i++)  /* the wrapper checked this; never trust it in C */
        if (parents[i] < -1 || parents[i] >= i)
            bad = 1;
    if (!bad) {
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t b = 0; b < nb; b++) {
            double *w = world + b * n * 16;
            const double *l = local + b * n * 16;
            const double *rt = has_root ? root + b * 16 : NULL;
            for (Py_ssize_t i = 0; i < n; i++) {
                const int64_t p = parents[i];
                if (p >= 0)
                    mul44(w + p * 16, l + i * 16, w + i * 16);
                else if (rt)
                    mul44(rt, l + i * 16, w + i * 16);
                else
                    memcpy(w + i * 16, l + i * 16, 16 * sizeof(double));
            }
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&wv);
    PyBuffer_Release(&lv);
    PyBuffer_Release(&pv);
    if (has_root)
        PyBuffer_Release(&rv);
    if (bad) {
        PyErr_SetString(PyExc_ValueError, "_fkc: parents must satisfy -1 <= parents[i] < i");
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"solve", solve, METH_VARARGS,
     "solve(world, local, parents, root_or_None, batch, n): in-place FK over C-contiguous buffers."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fkc", "Compiled FK kernel.", -1, methods};

PyMODINIT_FUNC PyInit__fkc(void) { return PyModule_Create(&module); }
