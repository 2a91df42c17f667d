/* Optional compiled EXT_meshopt_compression decoder for skelcli/meshopt.py.
 *
 * decode(out, data, count, stride, mode, filter) -> 0, or a nonzero code when the stream is
 * refused (the Python side then produces the message). Same algorithm, same acceptance and the
 * same float32 operations, in the same order, as the numpy/Python reference path: the bytes are
 * identical (tests/test_meshopt.py checks it on every vector and on fuzzed streams).
 * Layout checks (mode/filter/stride rules, size limits, minimum stream size) are done in Python
 * before this is called. Build with -ffp-contract=off (setup.py): no fused multiply-adds.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

enum { OK = 0, BAD_HEADER = 1, TRUNCATED = 2, TRAILING = 3 };

static size_t block_elements(size_t stride) {
    size_t r = (8192 / stride) & ~(size_t)15;
    return r < 256 ? r : 256;
}

/* ---------------------------------------------------------------- attributes (mode 0) */

static int decode_group(const uint8_t *d, size_t *pos, size_t limit, int mode, uint8_t *dst) {
    size_t p = *pos;
    if (mode == 0) {
        memset(dst, 0, 16);
        return OK;
    }
    if (mode == 3) {
        if (p + 16 > limit) return TRUNCATED;
        memcpy(dst, d + p, 16);
        *pos = p + 16;
        return OK;
    }
    int bits = mode == 1 ? 2 : 4;
    size_t nbytes = mode == 1 ? 4 : 8;
    unsigned sentinel = (1u << bits) - 1;
    if (p + nbytes > limit) return TRUNCATED;
    size_t extra = p + nbytes;
    for (size_t i = 0; i < 16; i++) {
        unsigned byte = d[p + (i * bits) / 8];
        unsigned shift = 8 - bits - (unsigned)((i * bits) % 8);
        unsigned v = (byte >> shift) & sentinel;
        if (v == sentinel) {
            if (extra >= limit) return TRUNCATED;
            v = d[extra++];
        }
        dst[i] = (uint8_t)v;
    }
    *pos = extra;
    return OK;
}

static int decode_attributes(uint8_t *out, const uint8_t *d, size_t n, size_t count, size_t stride) {
    if (d[0] != 0xA0) return BAD_HEADER;
    size_t tail = stride > 32 ? stride : 32;
    size_t limit = n - tail;
    uint8_t last[256];
    memcpy(last, d + n - stride, stride);
    size_t bs = block_elements(stride);
    uint8_t deltas[256];
    size_t pos = 1;
    for (size_t first = 0; first < count; first += bs) {
        size_t ne = count - first < bs ? count - first : bs;
        size_t ng = (ne + 15) >> 4;
        size_t hs = (ng + 3) >> 2;
        for (size_t k = 0; k < stride; k++) {
            if (pos + hs > limit) return TRUNCATED;
            const uint8_t *hdr = d + pos;
            pos += hs;
            for (size_t g = 0; g < ng; g++) {
                int mode = (hdr[g >> 2] >> ((g & 3) << 1)) & 3;
                int rc = decode_group(d, &pos, limit, mode, deltas + 16 * g);
                if (rc) return rc;
            }
            uint8_t p = last[k];
            uint8_t *o = out + first * stride + k;
            for (size_t i = 0; i < ne; i++) {
                uint8_t v = deltas[i];
                p = (uint8_t)(p + ((v >> 1) ^ (uint8_t)(0u - (v & 1u))));
                o[i * stride] = p;
            }
            last[k] = p;
        }
    }
    return pos == limit ? OK : TRAILING;
}

/* ---------------------------------------------------------------- filters (float32, as numpy) */

static uint32_t snap(float v, uint32_t mask) {
    float r = v + 12582912.0f; /* 3 << 22: the sum rounds to an integer, half to even */
    uint32_t bits;
    memcpy(&bits, &r, 4);
    return bits & mask;
}

static void filter_oct(uint8_t *rows, size_t count, size_t stride) {
    for (size_t i = 0; i < count; i++) {
        uint8_t *r = rows + i * stride;
        float x, y, zr, one;
        if (stride == 8) {
            int16_t c[3];
            memcpy(c, r, 6);
            x = (float)c[0], y = (float)c[1], zr = (float)((int32_t)c[2] & 0x7FFF), one = 32767.0f;
        } else {
            x = (float)(int8_t)r[0], y = (float)(int8_t)r[1], zr = (float)(int8_t)r[2], one = 127.0f;
        }
        float z = zr - (fabsf(x) + fabsf(y));
        float t = z < 0.0f ? z : 0.0f;
        x = x + (x < 0.0f ? -t : t);
        y = y + (y < 0.0f ? -t : t);
        float s = one / sqrtf(x * x + (y * y + z * z));
        if (stride == 8) {
            uint16_t o[3] = {(uint16_t)snap(x * s, 0xFFFF), (uint16_t)snap(y * s, 0xFFFF), (uint16_t)snap(z * s, 0xFFFF)};
            memcpy(r, o, 6);
        } else {
            r[0] = (uint8_t)snap(x * s, 0xFF), r[1] = (uint8_t)snap(y * s, 0xFF), r[2] = (uint8_t)snap(z * s, 0xFF);
        }
    }
}

static void filter_quat(uint8_t *rows, size_t count) {
    const float scale_k = (1.0f / sqrtf(2.0f)) * 32767.0f;
    for (size_t i = 0; i < count; i++) {
        int16_t c[4];
        memcpy(c, rows + 8 * i, 8);
        float one = (float)((int32_t)c[3] | 3);
        float sk = scale_k / one;
        float cx = (float)c[0], cy = (float)c[1], cz = (float)c[2];
        float ww = one * one * 2.0f - (cx * cx + (cy * cy + cz * cz));
        float w = sqrtf(ww > 0.0f ? ww : 0.0f) * sk;
        uint16_t v[4] = {(uint16_t)snap(w, 0xFFFF), (uint16_t)snap(cx * sk, 0xFFFF),
                         (uint16_t)snap(cy * sk, 0xFFFF), (uint16_t)snap(cz * sk, 0xFFFF)};
        int qc = c[3] & 3;
        uint16_t o[4];
        for (int j = 0; j < 4; j++) o[(qc + j) & 3] = v[j];
        memcpy(rows + 8 * i, o, 8);
    }
}

static void filter_exp(uint8_t *rows, size_t n32) {
    for (size_t i = 0; i < n32; i++) {
        uint32_t u;
        memcpy(&u, rows + 4 * i, 4);
        int32_t v = (int32_t)u;
        int32_t e = v >> 24;                                 /* arithmetic, as numpy's >> */
        int32_t m = (int32_t)(u << 8) >> 8;
        uint32_t sb = ((uint32_t)(e + 127)) << 23;           /* 2^e from its exponent bits */
        float scale, r;
        memcpy(&scale, &sb, 4);
        r = scale * (float)m;
        memcpy(rows + 4 * i, &r, 4);
    }
}

/* ---------------------------------------------------------------- indices (modes 1, 2) */

static uint32_t varint(const uint8_t *d, size_t *p) {
    uint8_t b = d[(*p)++];
    if (b < 128) return b;
    uint32_t v = b & 127u;
    unsigned shift = 7;
    for (int i = 0; i < 4; i++) {
        b = d[(*p)++];
        v |= (uint32_t)(b & 127u) << shift;
        shift += 7;
        if (b < 128) break;
    }
    return v;
}

static uint32_t unzig(uint32_t v) { return (v >> 1) ^ (0u - (v & 1u)); }

static void put(uint8_t *out, size_t i, size_t stride, uint32_t v) {
    if (stride == 2) {
        uint16_t s = (uint16_t)v;
        memcpy(out + 2 * i, &s, 2);
    } else {
        memcpy(out + 4 * i, &v, 4);
    }
}

static int decode_triangles(uint8_t *out, const uint8_t *d, size_t n, size_t count, size_t stride) {
    if (d[0] != 0xE1) return BAD_HEADER;
    uint32_t ea[16], eb[16], vf[16];
    for (int i = 0; i < 16; i++) ea[i] = eb[i] = vf[i] = 0xFFFFFFFFu;
    unsigned eo = 0, vo = 0;
    uint32_t next = 0, last = 0;
    size_t ntri = count / 3, code = 1, data = 1 + ntri, safe_end = n - 16;
    const uint8_t *aux = d + safe_end;
    for (size_t t = 0; t < ntri; t++) {
        if (data > safe_end) return TRUNCATED;
        unsigned ct = d[code++];
        uint32_t a, b, c;
        if (ct < 0xF0) {
            unsigned fe = (eo - 1 - (ct >> 4)) & 15;
            a = ea[fe], b = eb[fe];
            unsigned fec = ct & 15;
            if (fec < 13) {
                if (fec == 0) {
                    c = next++;
                    vf[vo] = c, vo = (vo + 1) & 15;
                } else {
                    c = vf[(vo - 1 - fec) & 15];
                }
            } else {
                c = last = fec == 15 ? last + unzig(varint(d, &data)) : last + (fec == 13 ? 0xFFFFFFFFu : 1u);
                vf[vo] = c, vo = (vo + 1) & 15;
            }
            ea[eo] = c, eb[eo] = b, eo = (eo + 1) & 15;
            ea[eo] = a, eb[eo] = c, eo = (eo + 1) & 15;
        } else {
            unsigned feb, fec;
            int pb, pc;
            if (ct < 0xFE) {
                unsigned ca = aux[ct & 15];
                feb = ca >> 4, fec = ca & 15;
                a = next++;
                b = feb == 0 ? next++ : vf[(vo - feb) & 15];
                c = fec == 0 ? next++ : vf[(vo - fec) & 15];
                pb = feb == 0, pc = fec == 0;
            } else {
                unsigned ca = d[data++];
                feb = ca >> 4, fec = ca & 15;
                if (ca == 0) next = 0;
                a = ct == 0xFE ? next++ : 0;
                b = feb == 0 ? next++ : vf[(vo - feb) & 15];
                c = fec == 0 ? next++ : vf[(vo - fec) & 15];
                if (ct == 0xFF) a = last = last + unzig(varint(d, &data));
                if (feb == 15) b = last = last + unzig(varint(d, &data));
                if (fec == 15) c = last = last + unzig(varint(d, &data));
                pb = feb == 0 || feb == 15, pc = fec == 0 || fec == 15;
            }
            vf[vo] = a, vo = (vo + 1) & 15;
            vf[vo] = b, vo = (vo + (unsigned)pb) & 15;
            vf[vo] = c, vo = (vo + (unsigned)pc) & 15;
            ea[eo] = b, eb[eo] = a, eo = (eo + 1) & 15;
            ea[eo] = c, eb[eo] = b, eo = (eo + 1) & 15;
            ea[eo] = a, eb[eo] = c, eo = (eo + 1) & 15;
        }
        put(out, 3 * t, stride, a);
        put(out, 3 * t + 1, stride, b);
        put(out, 3 * t + 2, stride, c);
    }
    return data == safe_end ? OK : TRAILING;
}

static int decode_sequence(uint8_t *out, const uint8_t *d, size_t n, size_t count, size_t stride) {
    if (d[0] != 0xD1) return BAD_HEADER;
    uint32_t last[2] = {0, 0};
    size_t p = 1, safe_end = n - 4;
    for (size_t i = 0; i < count; i++) {
        if (p >= safe_end) return TRUNCATED;
        uint32_t v = varint(d, &p);
        unsigned base = v & 1u;
        v >>= 1;
        last[base] += unzig(v);
        put(out, i, stride, last[base]);
    }
    return p == safe_end ? OK : TRAILING;
}

/* ---------------------------------------------------------------- Python entry point */

static PyObject *py_decode(PyObject *self, PyObject *args) {
    Py_buffer out, data;
    Py_ssize_t count, stride;
    int mode, filter, rc;
    (void)self;
    if (!PyArg_ParseTuple(args, "w*y*nnii", &out, &data, &count, &stride, &mode, &filter)) return NULL;
    if (count < 0 || stride <= 0 || out.len != count * stride || data.len < 1 || stride > 256 ||
        (mode == 0 && (size_t)data.len < 1 + (size_t)(stride > 32 ? stride : 32)) ||
        (mode == 1 && (size_t)data.len < 1 + (size_t)count / 3 + 16) ||
        (mode == 2 && (size_t)data.len < 1 + (size_t)count + 4) || mode < 0 || mode > 2) {
        PyBuffer_Release(&out);
        PyBuffer_Release(&data);
        PyErr_SetString(PyExc_ValueError, "_meshopt.decode: layout not checked");
        return NULL;
    }
    uint8_t *o = (uint8_t *)out.buf;
    const uint8_t *d = (const uint8_t *)data.buf;
    size_t n = (size_t)data.len;
    Py_BEGIN_ALLOW_THREADS
    if (mode == 0) {
        rc = decode_attributes(o, d, n, (size_t)count, (size_t)stride);
        if (rc == OK && filter == 1) filter_oct(o, (size_t)count, (size_t)stride);
        if (rc == OK && filter == 2) filter_quat(o, (size_t)count);
        if (rc == OK && filter == 3) filter_exp(o, (size_t)count * (size_t)stride / 4);
    } else if (mode == 1) {
        rc = decode_triangles(o, d, n, (size_t)count, (size_t)stride);
    } else {
        rc = decode_sequence(o, d, n, (size_t)count, (size_t)stride);
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&out);
    PyBuffer_Release(&data);
    return PyLong_FromLong(rc);
}

static PyMethodDef methods[] = {
    {"decode", py_decode, METH_VARARGS, "decode(out, data, count, stride, mode, filter) -> 0 or an error code"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_meshopt", "Compiled EXT_meshopt_compression decoder.",
                                     -1, methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__meshopt(void) { return PyModule_Create(&module); }
