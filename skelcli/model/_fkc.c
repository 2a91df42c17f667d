/* Optional compiled kernel for skelcli: forward kinematics, T·R·S composition, glTF sampling and
 * the frame measures of skelcli check.
 * Python reaches it only through skelcli/model/kernels.py.
 *
 * solve:   world[b, i] = world[b, parents[i]] @ local[b, i]   (-1 <= parents[i] < i)
 *          world[b, r] = root[b] @ local[b, r] for roots (parents[r] == -1), or local[b, r] without root.
 *
 * Every product is the full 4x4 product, each entry summed left to right (k = 0..3). setup.py
 * builds with -ffp-contract=off: no fused multiply-add contraction, so the results are the same
 * whichever compiler builds the file. They are not bit-equal to numpy (its matmul goes through
 * BLAS, with its own order and FMA use): the two agree to rounding, about 1e-14 relative,
 * non-affine and non-finite inputs included. Frames are the outer loop: one frame of N joints
 * (N * 128 bytes) stays in L1/L2 while its chain is walked, and local/world are each streamed once.
 *
 * Nothing here trusts its caller, although the caller is skelcli's own Python: every size is a
 * non-negative int whose products (in bytes) fit in Py_ssize_t, every buffer is checked for its
 * format (float64 'd' / int64), C-contiguity, writability (outputs), exact length against the sizes
 * given, and outputs must not overlap inputs. Index arrays (parents, cols) are range-checked before
 * anything is computed. Failures raise TypeError (not a buffer, not an int) or ValueError (the
 * rest); the GIL is released only for the arithmetic.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>
#include <math.h>

enum { F64, I64 };
#define MAXBUF 5

/* The buffers one call holds; released together (in reverse) on every exit path. */
typedef struct {
    Py_buffer v[MAXBUF];
    int n;
} Bufs;

static void release(Bufs *b)
{
    while (b->n > 0)
        PyBuffer_Release(&b->v[--b->n]);
}

/* A size argument: a Python int (or __index__), 0 <= value <= PY_SSIZE_T_MAX. */
static int get_size(const char *fn, PyObject *o, const char *what, Py_ssize_t *out)
{
    if (PyLong_CheckExact(o)) {  /* the usual case, without the general conversion below */
        const Py_ssize_t v = PyLong_AsSsize_t(o);
        if (v >= 0) {
            *out = v;
            return 0;
        }
        PyErr_Clear();  /* negative or too large: the general path says which */
    }
    if (!PyIndex_Check(o) || PyFloat_Check(o)) {
        PyErr_Format(PyExc_TypeError, "_fkc.%s: %s must be an int, not %.100s", fn, what, Py_TYPE(o)->tp_name);
        return -1;
    }
    PyObject *i = PyNumber_Index(o);
    if (i == NULL)
        return -1;
    int overflow = 0;
    const long long v = PyLong_AsLongLongAndOverflow(i, &overflow);
    Py_DECREF(i);
    if (v == -1 && PyErr_Occurred())
        return -1;
    if (overflow < 0 || (!overflow && v < 0)) {
        PyErr_Format(PyExc_ValueError, "_fkc.%s: %s must not be negative", fn, what);
        return -1;
    }
    if (overflow > 0 || v > (long long)PY_SSIZE_T_MAX) {
        PyErr_Format(PyExc_ValueError, "_fkc.%s: %s is too large", fn, what);
        return -1;
    }
    *out = (Py_ssize_t)v;
    return 0;
}

/* *out = a * b * c items; fails (ValueError) unless the product times 8 bytes fits in Py_ssize_t,
 * so every later byte count and pointer offset is in range. */
static int items(const char *fn, const char *what, Py_ssize_t a, Py_ssize_t b, Py_ssize_t c, Py_ssize_t *out)
{
    const Py_ssize_t lim = PY_SSIZE_T_MAX / 8;
    Py_ssize_t p = a;
    if ((b != 0 && p > lim / b) || (p *= b, c != 0 && p > lim / c)) {
        PyErr_Format(PyExc_ValueError, "_fkc.%s: the sizes of %s overflow", fn, what);
        return -1;
    }
    *out = p * c;
    return 0;
}

/* Whether a buffer format string is one native-or-explicit-byte-order item of the kind asked. */
static int format_ok(const char *f, int kind, Py_ssize_t itemsize)
{
    if (f == NULL || itemsize != 8)
        return 0;
#if PY_LITTLE_ENDIAN
    if (*f == '@' || *f == '=' || *f == '<')
#else
    if (*f == '@' || *f == '=' || *f == '>' || *f == '!')
#endif
        f++;
    if (f[0] == '\0' || f[1] != '\0')
        return 0;
    return kind == F64 ? f[0] == 'd' : (f[0] == 'q' || f[0] == 'l' || f[0] == 'n');
}

/* Why obj cannot be taken as asked (the slow path, after a contiguous/writable request failed):
 * sets the exception. */
static void refuse(const char *fn, PyObject *obj, const char *what, int kind, int writable)
{
    Py_buffer v;
    PyErr_Clear();
    if (PyObject_GetBuffer(obj, &v, PyBUF_RECORDS_RO) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "_fkc.%s: %s must be a buffer of %s, not %.100s", fn, what,
                     kind == F64 ? "float64" : "int64", Py_TYPE(obj)->tp_name);
        return;
    }
    const char *err = !PyBuffer_IsContiguous(&v, 'C') ? "must be C-contiguous"
                      : writable && v.readonly ? "must be writable" : "cannot be read";
    PyErr_Format(PyExc_ValueError, "_fkc.%s: %s %s", fn, what, err);
    PyBuffer_Release(&v);
}

/* Acquire obj's buffer into b->v[b->n]: nitems float64/int64 values, C-contiguous, writable
 * when asked. On failure nothing new is held and an exception is set. */
static int take(Bufs *b, const char *fn, PyObject *obj, const char *what, int kind, int writable,
                Py_ssize_t nitems)
{
    Py_buffer *v = &b->v[b->n];
    /* the exporter checks contiguity and writability itself (numpy: a flag test) */
    if (PyObject_GetBuffer(obj, v, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0) {
        refuse(fn, obj, what, kind, writable);
        return -1;
    }
    if (!format_ok(v->format, kind, v->itemsize)) {
        PyErr_Format(PyExc_TypeError, "_fkc.%s: %s must hold %s (format '%.20s', item size %zd)", fn, what,
                     kind == F64 ? "float64" : "int64", v->format ? v->format : "B", v->itemsize);
        PyBuffer_Release(v);
        return -1;
    }
    if (v->len != nitems * 8) {
        PyErr_Format(PyExc_ValueError, "_fkc.%s: %s holds %zd values, the sizes given need %zd", fn, what,
                     v->len / 8, nitems);
        PyBuffer_Release(v);
        return -1;
    }
    b->n++;
    return 0;
}

/* An output must not share memory with an input (the loops read inputs after writing outputs). */
static int disjoint(const char *fn, const Py_buffer *out, const Py_buffer *in, const char *what)
{
    const char *o = (const char *)out->buf, *i = (const char *)in->buf;
    if (out->len > 0 && in->len > 0 && o < i + in->len && i < o + out->len) {
        PyErr_Format(PyExc_ValueError, "_fkc.%s: the output overlaps %s", fn, what);
        return -1;
    }
    return 0;
}

static inline void mul44(const double *restrict a, const double *restrict b, double *restrict c)
{
    for (int r = 0; r < 4; r++) {
        const double a0 = a[4 * r], a1 = a[4 * r + 1], a2 = a[4 * r + 2], a3 = a[4 * r + 3];
        for (int k = 0; k < 4; k++)
            c[4 * r + k] = a0 * b[k] + a1 * b[4 + k] + a2 * b[8 + k] + a3 * b[12 + k];
    }
}

/* solve(world, local, parents, root_or_None, batch, n): world, local (batch, n, 4, 4) float64,
 * parents (n,) int64 with -1 <= parents[i] < i, root (batch, 4, 4) float64 or None. */
static PyObject *solve(PyObject *self, PyObject *args)
{
    static const char *fn = "solve";
    PyObject *wo, *lo, *po, *ro, *bo, *no;
    Py_ssize_t nb, n, nm, nr = 0;
    if (!PyArg_ParseTuple(args, "OOOOOO:solve", &wo, &lo, &po, &ro, &bo, &no))
        return NULL;
    const int has_root = ro != Py_None;
    if (get_size(fn, bo, "batch", &nb) < 0 || get_size(fn, no, "n", &n) < 0
            || items(fn, "world/local", nb, n, 16, &nm) < 0
            || (has_root && items(fn, "root", nb, 16, 1, &nr) < 0))
        return NULL;
    Bufs b = {.n = 0};
    if (take(&b, fn, wo, "world", F64, 1, nm) < 0 || take(&b, fn, lo, "local", F64, 0, nm) < 0
            || take(&b, fn, po, "parents", I64, 0, n) < 0
            || (has_root && take(&b, fn, ro, "root", F64, 0, nr) < 0)
            || disjoint(fn, &b.v[0], &b.v[1], "local") < 0 || disjoint(fn, &b.v[0], &b.v[2], "parents") < 0
            || (has_root && disjoint(fn, &b.v[0], &b.v[3], "root") < 0)) {
        release(&b);
        return NULL;
    }
    double *world = (double *)b.v[0].buf;
    const double *local = (const double *)b.v[1].buf;
    const int64_t *parents = (const int64_t *)b.v[2].buf;
    const double *root = has_root ? (const double *)b.v[3].buf : NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (parents[i] < -1 || parents[i] >= i) {
            release(&b);
            PyErr_SetString(PyExc_ValueError, "_fkc.solve: parents must satisfy -1 <= parents[i] < i");
            return NULL;
        }
    }
    if (n > 0) {  /* n == 0: nothing to do, however large batch is */
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t f = 0; f < nb; f++) {
            double *w = world + f * n * 16;
            const double *l = local + f * n * 16;
            const double *rt = root ? root + f * 16 : NULL;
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
    release(&b);
    Py_RETURN_NONE;
}

/* compose(out, t, r, s, cols, F, N, K): out[f, cols[j]] = T(t[f,j]) R(r[f,j]) S(s[f,j]) for the
 * (F, K) rows of t (3), r (4, quaternion x y z w, used as written) and s (3); out is (F, N, 4, 4)
 * float64, cols (K,) int64 in [0, N). The same expressions as transforms.quat_to_matrix / compose. */
static PyObject *compose(PyObject *self, PyObject *args)
{
    static const char *fn = "compose";
    PyObject *oo, *to, *ro, *so, *co, *fo, *no, *ko;
    Py_ssize_t nf, n, nk, no_, n3, n4;
    if (!PyArg_ParseTuple(args, "OOOOOOOO:compose", &oo, &to, &ro, &so, &co, &fo, &no, &ko))
        return NULL;
    if (get_size(fn, fo, "F", &nf) < 0 || get_size(fn, no, "N", &n) < 0 || get_size(fn, ko, "K", &nk) < 0
            || items(fn, "out", nf, n, 16, &no_) < 0 || items(fn, "t/s", nf, nk, 3, &n3) < 0
            || items(fn, "r", nf, nk, 4, &n4) < 0)
        return NULL;
    Bufs b = {.n = 0};
    if (take(&b, fn, oo, "out", F64, 1, no_) < 0 || take(&b, fn, to, "t", F64, 0, n3) < 0
            || take(&b, fn, ro, "r", F64, 0, n4) < 0 || take(&b, fn, so, "s", F64, 0, n3) < 0
            || take(&b, fn, co, "cols", I64, 0, nk) < 0
            || disjoint(fn, &b.v[0], &b.v[1], "t") < 0 || disjoint(fn, &b.v[0], &b.v[2], "r") < 0
            || disjoint(fn, &b.v[0], &b.v[3], "s") < 0 || disjoint(fn, &b.v[0], &b.v[4], "cols") < 0) {
        release(&b);
        return NULL;
    }
    double *out = (double *)b.v[0].buf;
    const double *T = (const double *)b.v[1].buf, *R = (const double *)b.v[2].buf;
    const double *S = (const double *)b.v[3].buf;
    const int64_t *cols = (const int64_t *)b.v[4].buf;
    for (Py_ssize_t j = 0; j < nk; j++) {
        if (cols[j] < 0 || cols[j] >= n) {
            release(&b);
            PyErr_SetString(PyExc_ValueError, "_fkc.compose: cols must satisfy 0 <= cols[j] < N");
            return NULL;
        }
    }
    if (nk > 0) {  /* nk == 0: nothing to write, however large F is */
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
    release(&b);
    Py_RETURN_NONE;
}

/* sample(times, values, t, out, interp, rotation, n, c, nt): glTF Appendix C sampling of one
 * sampler, the same steps and expressions as sampling._sample (numpy): key search as
 * searchsorted(side="right") - 1 clipped to [0, n-2], u clipped to [0, 1], STEP / LINEAR (slerp
 * along the shortest arc for rotations) / CUBICSPLINE (Hermite, rotations normalised), then
 * the first key before the clip and the last key from its end on. interp: 0 LINEAR, 1 STEP,
 * 2 CUBICSPLINE; rotation 0/1 (then c == 4); times (n,), values (n or 3n, c), t (nt,), out (nt, c),
 * all float64. Key times out of order are memory-safe (every key index is clipped to [0, n-1]);
 * only strictly increasing ones give the glTF result, which the Python side checks. */
static PyObject *sample(PyObject *self, PyObject *args)
{
    static const char *fn = "sample";
    PyObject *ko, *vo, *to, *oo, *io, *rto, *nobj, *cobj, *nto;
    Py_ssize_t interp, rotation, n, c, nt, nv, nout;
    if (!PyArg_ParseTuple(args, "OOOOOOOOO:sample", &ko, &vo, &to, &oo, &io, &rto, &nobj, &cobj, &nto))
        return NULL;
    if (get_size(fn, io, "interp", &interp) < 0 || get_size(fn, rto, "rotation", &rotation) < 0
            || get_size(fn, nobj, "n", &n) < 0 || get_size(fn, cobj, "c", &c) < 0
            || get_size(fn, nto, "nt", &nt) < 0)
        return NULL;
    if (interp > 2 || rotation > 1 || n < 1 || c < 1 || (rotation && c != 4)) {
        PyErr_SetString(PyExc_ValueError, "_fkc.sample: needs interp 0-2, rotation 0/1, n >= 1, c >= 1 "
                                          "(c == 4 for rotations)");
        return NULL;
    }
    if (items(fn, "values", interp == 2 ? 3 : 1, n, c, &nv) < 0 || items(fn, "out", nt, c, 1, &nout) < 0)
        return NULL;
    Bufs b = {.n = 0};
    if (take(&b, fn, ko, "times", F64, 0, n) < 0 || take(&b, fn, vo, "values", F64, 0, nv) < 0
            || take(&b, fn, to, "t", F64, 0, nt) < 0 || take(&b, fn, oo, "out", F64, 1, nout) < 0
            || disjoint(fn, &b.v[3], &b.v[0], "times") < 0 || disjoint(fn, &b.v[3], &b.v[1], "values") < 0
            || disjoint(fn, &b.v[3], &b.v[2], "t") < 0) {
        release(&b);
        return NULL;
    }
    const double *K = (const double *)b.v[0].buf, *V = (const double *)b.v[1].buf;
    const double *T = (const double *)b.v[2].buf;
    double *O = (double *)b.v[3].buf;
    const int cubic = interp == 2;
    const Py_ssize_t ks = cubic ? 3 * c : c;          /* stride between keys */
    const double *keys = cubic ? V + c : V;          /* values[1::3] for CUBICSPLINE */
    Py_BEGIN_ALLOW_THREADS
    /* Strictly increasing keys and times that do not decrease (a clip sampled at a frame rate):
     * searchsorted's answer is found by walking on from the previous time's (the same index). */
    int increasing = 1;
    for (Py_ssize_t m = 1; m < n && increasing; m++)
        increasing = K[m] > K[m - 1];
    Py_ssize_t last = 0;
    double last_t = 0.0;
    int have_last = 0;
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
            } else if (increasing && have_last && ti >= last_t) {
                lo = last;
                while (lo < n && K[lo] <= ti)
                    lo++;
            } else {
                while (lo < hi) {
                    Py_ssize_t mid = lo + (hi - lo) / 2;
                    if (K[mid] <= ti)
                        lo = mid + 1;
                    else
                        hi = mid;
                }
            }
            if (ti == ti) {
                last = lo;
                last_t = ti;
                have_last = 1;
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
    release(&b);
    Py_RETURN_NONE;
}

/* frames(m, out, n): per (4, 4) matrix of m (n, 4, 4), out[i] = (finite, shear, det, |col0|, |col1|,
 * |col2|) of its 3x3 basis (check/frames.measures_numpy's measures, equal to rounding: the
 * column norms, the largest |cos| between two unit columns, the determinant by cofactors of the
 * first row). finite is 1.0 when all 16 entries are finite (else 0.0, and the basis reads as
 * zeros). m, out float64; out (n, 6). */
/* The arguments (in, out, n) of a function per 4x4 matrix: n float64 matrices in (named `what`
 * in messages), n rows of `width` float64 out, not overlapping. On success b holds them (v[0]
 * in, v[1] out); on failure nothing is held and an exception is set. */
static int per_matrix(const char *fn, PyObject *args, const char *format, const char *what,
                      Py_ssize_t width, Bufs *b, Py_ssize_t *n)
{
    PyObject *io, *oo, *no;
    Py_ssize_t nin, nout;
    if (!PyArg_ParseTuple(args, format, &io, &oo, &no))
        return -1;
    if (get_size(fn, no, "n", n) < 0 || items(fn, what, *n, 16, 1, &nin) < 0
            || items(fn, "out", *n, width, 1, &nout) < 0)
        return -1;
    if (take(b, fn, io, what, F64, 0, nin) < 0 || take(b, fn, oo, "out", F64, 1, nout) < 0
            || disjoint(fn, &b->v[1], &b->v[0], what) < 0) {
        release(b);
        return -1;
    }
    return 0;
}

static PyObject *frames(PyObject *self, PyObject *args)
{
    Py_ssize_t n;
    Bufs b = {.n = 0};
    if (per_matrix("frames", args, "OOO:frames", "m", 6, &b, &n) < 0)
        return NULL;
    const double *M = (const double *)b.v[0].buf;
    double *out = (double *)b.v[1].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; i++) {
        const double *m = M + 16 * i;
        double *o = out + 6 * i;
        int fin = 1;
        for (int k = 0; k < 16; k++)
            fin &= isfinite(m[k]) != 0;
        double a[3][3];  /* a[row][col] */
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                a[r][c] = fin ? m[4 * r + c] : 0.0;
        double nrm[3], big;
        for (int c = 0; c < 3; c++)
            nrm[c] = sqrt((a[0][c] * a[0][c] + a[1][c] * a[1][c]) + a[2][c] * a[2][c]);
        big = nrm[0] >= nrm[1] ? nrm[0] : nrm[1];
        big = big >= nrm[2] ? big : nrm[2];
        const double floor_ = 1e-12 * (big >= 1e-300 ? big : 1e-300);
        int ok[3];
        double u[3][3];  /* u[col][row]: the normalised columns */
        for (int c = 0; c < 3; c++) {
            ok[c] = nrm[c] > floor_;
            const double d = ok[c] ? nrm[c] : 1.0;
            for (int r = 0; r < 3; r++)
                u[c][r] = a[r][c] / d;
        }
        static const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
        double shear = 0.0;
        for (int p = 0; p < 3; p++) {
            const int x = pairs[p][0], y = pairs[p][1];
            const double g = fabs((u[x][0] * u[y][0] + u[x][1] * u[y][1]) + u[x][2] * u[y][2]);
            const double v = ok[x] && ok[y] ? g : 0.0;
            shear = shear >= v ? shear : v;
        }
        o[0] = fin ? 1.0 : 0.0;
        o[1] = shear;
        o[2] = (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]))
               + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
        o[3] = nrm[0];
        o[4] = nrm[1];
        o[5] = nrm[2];
    }
    Py_END_ALLOW_THREADS
    release(&b);
    Py_RETURN_NONE;
}

/* mismatch(d, out, n): per (4, 4) matrix of d (n, 4, 4), out[i] = (|translation|, cos, linear error)
 * of the bind-pose test (model/skinning.mismatch_numpy's, equal to rounding): |t|, cos as
 * (trace(u) - 1) / 2 clamped to [-1, 1] (u: the basis with unit columns, NaN kept), the linear
 * error as max |b - I| over the 3x3 basis (NaN if any entry is). d, out float64. */
static inline double clamp_nan(double x, double lo, double hi)
{
    if (x < lo)
        return lo;
    return x > hi ? hi : x;  /* NaN compares false both ways: it stays NaN, as np.clip keeps it */
}

static PyObject *mismatch(PyObject *self, PyObject *args)
{
    Py_ssize_t n;
    Bufs b = {.n = 0};
    if (per_matrix("mismatch", args, "OOO:mismatch", "d", 3, &b, &n) < 0)
        return NULL;
    const double *D = (const double *)b.v[0].buf;
    double *out = (double *)b.v[1].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; i++) {
        const double *m = D + 16 * i;
        double *o = out + 3 * i;
        o[0] = sqrt((m[3] * m[3] + m[7] * m[7]) + m[11] * m[11]);
        double diag[3];
        for (int c = 0; c < 3; c++) {
            const double nc = sqrt((m[c] * m[c] + m[4 + c] * m[4 + c]) + m[8 + c] * m[8 + c]);
            diag[c] = m[5 * c] / (nc > 0 ? nc : 1.0);
        }
        o[1] = clamp_nan(((diag[0] + diag[1]) + diag[2] - 1.0) / 2.0, -1.0, 1.0);
        double lin = 0.0;
        int first = 1;
        for (int r = 0; r < 3 && !isnan(lin); r++)
            for (int c = 0; c < 3; c++) {
                const double v = fabs(m[4 * r + c] - (r == c ? 1.0 : 0.0));
                if (first || isnan(v) || v > lin) {
                    lin = v;
                    first = 0;
                    if (isnan(v))
                        break;
                }
            }
        o[2] = lin;
    }
    Py_END_ALLOW_THREADS
    release(&b);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"mismatch", mismatch, METH_VARARGS,
     "mismatch(d, out, n): (|translation|, cos angle, linear error) of n 4x4 matrices against identity."},
    {"frames", frames, METH_VARARGS,
     "frames(m, out, n): (finite, shear, det, column norms) of n 4x4 matrices' bases into out (n, 6)."},
    {"sample", sample, METH_VARARGS,
     "sample(times, values, t, out, interp, rotation, n, c, nt): one glTF sampler at times t."},
    {"compose", compose, METH_VARARGS,
     "compose(out, t, r, s, cols, F, N, K): T*R*S local matrices written into out[:, cols]."},
    {"solve", solve, METH_VARARGS,
     "solve(world, local, parents, root_or_None, batch, n): FK into world over C-contiguous buffers."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fkc", "Compiled FK kernel (use skelcli.kernels).",
                                    -1, methods};

PyMODINIT_FUNC PyInit__fkc(void) { return PyModule_Create(&module); }
