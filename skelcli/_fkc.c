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
#include <math.h>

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

/* compose(out, t, r, s, cols, F, N, K): out[f, cols[j]] = T(t[f,j]) R(r[f,j]) S(s[f,j]) for the
 * (F, K) rows of t (3), r (4, quaternion x y z w, used as written) and s (3); out is (F, N, 4, 4).
 * The same expressions as transforms.quat_to_matrix / compose, so the numbers are the same. */
static PyObject *compose(PyObject *self, PyObject *args)
{
    PyObject *oo, *to, *ro, *so, *co;
    Py_ssize_t nf, n, nk;
    if (!PyArg_ParseTuple(args, "OOOOOnnn", &oo, &to, &ro, &so, &co, &nf, &n, &nk))
        return NULL;
    if (nf < 0 || n < 0 || nk < 0) {
        PyErr_SetString(PyExc_ValueError, "_fkc: negative size");
        return NULL;
    }
    Py_buffer ov, tv, rv, sv, cv;
    if (get_buf(oo, &ov, 1, 8, nf * n * 16, "out") < 0)
        return NULL;
    if (get_buf(to, &tv, 0, 8, nf * nk * 3, "t") < 0)
        goto e1;
    if (get_buf(ro, &rv, 0, 8, nf * nk * 4, "r") < 0)
        goto e2;
    if (get_buf(so, &sv, 0, 8, nf * nk * 3, "s") < 0)
        goto e3;
    if (get_buf(co, &cv, 0, 8, nk, "cols") < 0)
        goto e4;
    const int64_t *cols = (const int64_t *)cv.buf;
    int bad = 0;
    for (Py_ssize_t j = 0; j < nk; j++)
        if (cols[j] < 0 || cols[j] >= n)
            bad = 1;
    if (!bad) {
        double *out = (double *)ov.buf;
        const double *T = (const double *)tv.buf, *R = (const double *)rv.buf, *S = (const double *)sv.buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t f = 0; f < nf; f++) {
            for (Py_ssize_t j = 0; j < nk; j++) {
                const Py_ssize_t q = f * nk + j;
                const double *t = T + 3 * q, *r = R + 4 * q, *sc = S + 3 * q;
                const double x = r[0], y = r[1], z = r[2], w = r[3];
                double *m = out + (f * n + cols[j]) * 16;
                m[0] = (1 - 2 * (y * y + z * z)) * sc[0];
                m[1] = (2 * (x * y - z * w)) * sc[1];
                m[2] = (2 * (x * z + y * w)) * sc[2];
                m[3] = t[0];
                m[4] = (2 * (x * y + z * w)) * sc[0];
                m[5] = (1 - 2 * (x * x + z * z)) * sc[1];
                m[6] = (2 * (y * z - x * w)) * sc[2];
                m[7] = t[1];
                m[8] = (2 * (x * z - y * w)) * sc[0];
                m[9] = (2 * (y * z + x * w)) * sc[1];
                m[10] = (1 - 2 * (x * x + y * y)) * sc[2];
                m[11] = t[2];
                m[12] = 0.0;
                m[13] = 0.0;
                m[14] = 0.0;
                m[15] = 1.0;
            }
        }
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&cv);
    PyBuffer_Release(&sv);
    PyBuffer_Release(&rv);
    PyBuffer_Release(&tv);
    PyBuffer_Release(&ov);
    if (bad) {
        PyErr_SetString(PyExc_ValueError, "_fkc: column index out of range");
        return NULL;
    }
    Py_RETURN_NONE;
e4:
    PyBuffer_Release(&sv);
e3:
    PyBuffer_Release(&rv);
e2:
    PyBuffer_Release(&tv);
e1:
    PyBuffer_Release(&ov);
    return NULL;
}

/* sample(times, values, t, out, interp, rotation, n, c, nt): glTF Appendix C sampling of one
 * sampler, the same steps and expressions as animation._sample (numpy): key search as
 * searchsorted(side="right") - 1 clipped to [0, n-2], u clipped to [0, 1], STEP / LINEAR (slerp
 * along the shortest arc for rotations) / CUBICSPLINE (Hermite, rotations normalised), then
 * the first key before the clip and the last key from its end on. interp: 0 LINEAR, 1 STEP,
 * 2 CUBICSPLINE; values (n or 3n, c); out (nt, c). */
static PyObject *sample(PyObject *self, PyObject *args)
{
    PyObject *ko, *vo, *to, *oo;
    int interp, rotation;
    Py_ssize_t n, c, nt;
    if (!PyArg_ParseTuple(args, "OOOOiinnn", &ko, &vo, &to, &oo, &interp, &rotation, &n, &c, &nt))
        return NULL;
    if (n < 1 || c < 1 || nt < 0 || interp < 0 || interp > 2 || (rotation && c != 4)) {
        PyErr_SetString(PyExc_ValueError, "_fkc: bad sampler arguments");
        return NULL;
    }
    const Py_ssize_t m = interp == 2 ? 3 * n : n;
    Py_buffer kv, vv, tv, ov;
    if (get_buf(ko, &kv, 0, 8, n, "times") < 0)
        return NULL;
    if (get_buf(vo, &vv, 0, 8, m * c, "values") < 0)
        goto s1;
    if (get_buf(to, &tv, 0, 8, nt, "t") < 0)
        goto s2;
    if (get_buf(oo, &ov, 1, 8, nt * c, "out") < 0)
        goto s3;
    const double *K = (const double *)kv.buf, *V = (const double *)vv.buf, *T = (const double *)tv.buf;
    double *O = (double *)ov.buf;
    const int cubic = interp == 2;
    const Py_ssize_t ks = cubic ? 3 * c : c;          /* stride between keys */
    const double *keys = cubic ? V + c : V;          /* values[1::3] for CUBICSPLINE */
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t j = 0; j < nt; j++) {
        const double ti = T[j];
        double *o = O + j * c;
        const double *src = NULL;
        if (n == 1) {
            src = keys;
        } else {
            Py_ssize_t lo = 0, hi = n;               /* searchsorted(side="right"); NaN sorts last */
            if (ti != ti) {
                lo = n;
            } else {
                while (lo < hi) {
                    Py_ssize_t mid = lo + (hi - lo) / 2;
                    if (K[mid] <= ti)
                        lo = mid + 1;
                    else
                        hi = mid;
                }
            }
            Py_ssize_t k = lo - 1;
            if (k < 0)
                k = 0;
            if (k > n - 2)
                k = n - 2;
            const double t0 = K[k], t1 = K[k + 1], td = t1 - t0;
            double u = td > 0 ? (ti - t0) / td : 0.0;
            if (u < 0.0)
                u = 0.0;
            else if (u > 1.0)
                u = 1.0;
            if (ti < K[0]) {
                src = keys;
            } else if (ti >= K[n - 1]) {
                src = keys + (n - 1) * ks;
            } else if (interp == 1) {
                src = u >= 1.0 ? keys + (k + 1) * ks : keys + k * ks;
            } else if (cubic) {
                const double *v0 = V + (3 * k + 1) * c, *b0 = V + (3 * k + 2) * c;
                const double *a1 = V + (3 * (k + 1)) * c, *v1 = V + (3 * (k + 1) + 1) * c;
                const double u2 = u * u, u3 = u * u * u;
                const double h0 = 2 * u3 - 3 * u2 + 1, h1 = td * (u3 - 2 * u2 + u);
                const double h2 = -2 * u3 + 3 * u2, h3 = td * (u3 - u2);
                for (Py_ssize_t i = 0; i < c; i++)
                    o[i] = h0 * v0[i] + h1 * b0[i] + h2 * v1[i] + h3 * a1[i];
                if (rotation) {
                    const double nn = sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3]);
                    const double d = nn > 0 ? nn : 1.0;
                    for (int i = 0; i < 4; i++)
                        o[i] = o[i] / d;
                }
                continue;
            } else if (rotation) {
                const double *q0 = keys + k * ks, *q1 = keys + (k + 1) * ks;
                const double d = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3];
                const double sg = d < 0 ? -1.0 : 1.0;
                if (q0[0] == q1[0] && q0[1] == q1[1] && q0[2] == q1[2] && q0[3] == q1[3]) {
                    for (int i = 0; i < 4; i++)  /* equal keys: the key itself */
                        o[i] = q0[i];
                    continue;
                }
                double ad = fabs(d);
                if (ad > 1.0)
                    ad = 1.0;
                const double a = acos(ad), sa = sin(a);
                double w0, w1;
                const int small = sa * sa <= 2.220446049250313e-16;
                if (small) {
                    w0 = 1.0 - u;
                    w1 = u;
                } else {
                    w0 = sin(a * (1.0 - u)) / sa;
                    w1 = sin(a * u) / sa;
                }
                const double sw1 = sg * w1;
                for (int i = 0; i < 4; i++)
                    o[i] = w0 * q0[i] + sw1 * q1[i];
                if (small) {  /* a lerp: renormalise */
                    const double nn = sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3]);
                    if (nn > 0)
                        for (int i = 0; i < 4; i++)
                            o[i] = o[i] / nn;
                }
                continue;
            } else {
                const double *p0 = keys + k * ks, *p1 = keys + (k + 1) * ks;
                for (Py_ssize_t i = 0; i < c; i++)
                    o[i] = p0[i] * (1.0 - u) + p1[i] * u;
                continue;
            }
        }
        for (Py_ssize_t i = 0; i < c; i++)
            o[i] = src[i];
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&ov);
    PyBuffer_Release(&tv);
    PyBuffer_Release(&vv);
    PyBuffer_Release(&kv);
    Py_RETURN_NONE;
s3:
    PyBuffer_Release(&tv);
s2:
    PyBuffer_Release(&vv);
s1:
    PyBuffer_Release(&kv);
    return NULL;
}

static PyMethodDef methods[] = {
    {"sample", sample, METH_VARARGS,
     "sample(times, values, t, out, interp, rotation, n, c, nt): one glTF sampler at times t."},
    {"compose", compose, METH_VARARGS,
     "compose(out, t, r, s, cols, F, N, K): T*R*S local matrices written into out[:, cols]."},
    {"solve", solve, METH_VARARGS,
     "solve(world, local, parents, root_or_None, batch, n): in-place FK over C-contiguous buffers."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fkc", "Compiled FK kernel.", -1, methods};

PyMODINIT_FUNC PyInit__fkc(void) { return PyModule_Create(&module); }
