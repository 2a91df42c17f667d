"""Quaternion and Euler helpers on plain numpy arrays.

Quaternions are glTF order ``(x, y, z, w)``, Hamilton product, acting on column
vectors: ``quat_mul(a, b)`` rotates by ``b`` first, then by ``a`` (same as the
matrix product ``A @ B``).  Every function broadcasts over leading axes.

Euler orders are strings such as ``"ZXY"``: the angles compose as *intrinsic*
rotations in the listed order, ``R = R_first @ R_second @ R_third`` (BVH channel
semantics).  Only the six Tait-Bryan orders are supported.
"""

from __future__ import annotations

import numpy as np

# one implementation of the matrix <-> quaternion conversions and the axis rotations:
# transforms' (the reader's and FK's), re-exported here
from .transforms import axis_rotation, matrix_to_quat, quat_of_entries, quat_to_matrix

__all__ = [
    "EULER_ORDERS",
    "euler_to_matrix",
    "euler_to_quat",
    "matrix_to_euler",
    "matrix_to_quat",
    "quat_angle",
    "quat_canonical",
    "quat_conj",
    "quat_from_axis_angle",
    "quat_identity",
    "quat_mul",
    "quat_normalize",
    "quat_rotate",
    "quat_to_euler",
    "quat_to_matrix",
    "rigid_quat",
    "rigid_rotation",
    "slerp",
]

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
_AXIS = {"X": 0, "Y": 1, "Z": 2}


def quat_identity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Identity quaternions of the given leading shape."""
    q = np.zeros((*shape, 4))
    q[..., 3] = 1.0
    return q


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))  # written in place: no stack
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def quat_products(left: np.ndarray, q: np.ndarray, right: np.ndarray) -> np.ndarray:
    """``left[k] * q[k, ...] * right[k]`` for constant ``left`` and ``right`` ``(K, 4)`` and
    ``q (K, ..., 4)``: each pair of fixed factors is one 4x4 matrix acting on ``q``, and the
    products are one batched matrix product instead of two component-wise Hamilton products."""
    left = np.asarray(left, dtype=float)
    right = np.asarray(right, dtype=float)
    q = np.asarray(q, dtype=float)
    basis = np.eye(4)[None, :, :]  # [k, j] = e_j
    # m[k, j] = left_k * e_j * right_k, the image of e_j: the row vector q times m[k] is the
    # product (it is linear in q)
    m = quat_mul(quat_mul(left[:, None, :], basis), right[:, None, :])
    flat = q.reshape(len(q), -1, 4)
    return np.matmul(flat, m).reshape(q.shape)


def quat_continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """The same rotations ``(..., 4)`` in place, each on the side of the one before it along
    ``axis`` (no sign flips between keys); returns ``q``."""
    n = q.shape[axis]
    if n > 1:
        a = np.moveaxis(q, axis, 0)
        s = np.where(np.einsum("...i,...i->...", a[1:], a[:-1]) < 0, -1.0, 1.0)
        a[1:] *= np.cumprod(s, axis=0)[..., None]
    return q


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate, the inverse of a unit quaternion."""
    q = np.array(q, dtype=float)
    q[..., :3] *= -1.0
    return q


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions; raises ValueError on zero or non-finite input."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(n)) or np.any(n < 1e-12):
        raise ValueError("quaternion with zero or non-finite norm")
    return q / n


def quat_canonical(q: np.ndarray) -> np.ndarray:
    """Same rotations with ``w >= 0`` (sign-free comparison in tests and output)."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in radians of the rotation taking ``b`` to ``a`` (sign-insensitive)."""
    d = quat_mul(quat_conj(b), a)
    v = np.linalg.norm(d[..., :3], axis=-1)
    # atan2 keeps precision for tiny angles, where acos(w) would lose half the digits
    return 2.0 * np.arctan2(v, np.abs(d[..., 3]))


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    u, w = q[..., :3], q[..., 3:4]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` over the last axis (the same products and differences, without its
    axis handling: this runs once per depth level of a batched FK)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def quat_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions rotating by ``angle`` radians about ``axis`` (normalised here)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Shortest-path spherical interpolation, ``t`` broadcast against ``q0[..., 0]``."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0.0, -q1, q1)  # shortest arc, as glTF viewers (three.js) interpolate
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(theta)
    small = s < 1e-9
    safe = np.where(small, 1.0, s)
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w1 = np.where(small, t, np.sin(t * theta) / safe)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def _order(order: str) -> tuple[int, int, int, float]:
    o = order.upper()
    if o not in EULER_ORDERS:
        raise ValueError(f"unsupported euler order {order!r} (one of {', '.join(EULER_ORDERS)})")
    i, j, k = (_AXIS[c] for c in o)
    # +1 when (i, j, k) is a cyclic permutation of (x, y, z), i.e. k = i x j
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    return i, j, k, sign


def _axis_matrix(axis: int, angle: np.ndarray) -> np.ndarray:
    return axis_rotation("XYZ"[axis], np.asarray(angle, dtype=float))


def euler_to_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Matrices of intrinsic Euler angles (radians, ``(..., 3)`` in ``order``'s order)."""
    i, j, k, _ = _order(order)
    a = np.asarray(angles, dtype=float)
    return _axis_matrix(i, a[..., 0]) @ _axis_matrix(j, a[..., 1]) @ _axis_matrix(k, a[..., 2])


def euler_to_quat(angles: np.ndarray, order: str) -> np.ndarray:
    """Quaternions of intrinsic Euler angles: ``q_first * q_second * q_third``."""
    _order(order)
    a = np.asarray(angles, dtype=float)
    axes = np.eye(3)
    q = quat_identity(a.shape[:-1])
    for n, c in enumerate(order.upper()):
        q = quat_mul(q, quat_from_axis_angle(axes[_AXIS[c]], a[..., n]))
    return q


def matrix_to_euler(m: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles (radians, ``(..., 3)``) of rotation matrices.

    The middle angle lies in [-pi/2, pi/2].  At and near gimbal lock the first angle
    is ill-conditioned, so the third is solved from the residual
    ``R_first(a)^T @ R``: whatever error the first angle has, the third absorbs it and
    the angles still reproduce ``m`` to rounding.
    """
    i, j, k, s = _order(order)
    m = np.asarray(m, dtype=float)
    # R[i,k] = s*sin(b); |cos b| from the two other entries of row i keeps atan2 accurate at +-90
    b = np.arctan2(s * m[..., i, k], np.hypot(m[..., i, i], m[..., i, j]))
    # at exact lock both entries vanish and atan2 gives 0 (any first angle is valid there)
    a = np.arctan2(-s * m[..., j, k], m[..., k, k])
    r = np.swapaxes(_axis_matrix(i, a), -1, -2) @ m  # = R_j(b) @ R_k(c); its row j is R_k(c)'s
    c = np.arctan2(s * r[..., j, i], r[..., j, j])
    return np.stack([a, b, c], axis=-1)


def quat_to_euler(q: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles (radians) of unit quaternions; see matrix_to_euler."""
    return matrix_to_euler(quat_to_matrix(q), order)


def _soa(m: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` -> ``(3, 3, K)`` contiguous: each entry one flat array, so the 3×3
    products below are nine vector expressions instead of K tiny matrix products."""
    return np.moveaxis(m.reshape(-1, 3, 3), 0, -1).copy()  # a copy even for one matrix


def _mul(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    return np.einsum("ijn,jkn->ikn", a, b, out=out)


def _gram(a: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    return np.einsum("jin,jkn->ikn", a, a, out=out)  # aᵀ a


def _step(xtx: np.ndarray) -> np.ndarray:
    """``(3I - XᵀX) / 2``, in place (fresh temporaries of this size cost page faults)."""
    xtx *= -0.5
    for i in range(3):
        xtx[i, i] += 1.5
    return xtx


def _det3(m: np.ndarray) -> np.ndarray:
    """Determinants of ``(3, 3, K)`` matrices."""
    return (
        m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
        - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
        + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])
    )


def _polar_soa(m: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Björck's polar factors ``(3, 3, K)`` of the matrices near a scaled rotation, and which
    those are (None: all of them); the others are left to the SVD."""
    a = _soa(m)
    # near a rotation times a uniform scale (what rigs hold, float32 quaternions a little off
    # unit length): Björck's iteration X <- X (3I - X^T X) / 2 from m / scale converges
    # quadratically to the polar factor (1e-7 -> 1e-14 -> exact; 1e-4 -> 1e-8 -> 1e-16), matrix
    # products only, no SVD; FK worlds of a clip are tens of thousands of matrices
    # (few fresh arrays, updated in place: first touches of new pages cost more than the math)
    g = _gram(a)
    s2 = (g[0, 0] + g[1, 1] + g[2, 2]) / 3.0
    dev = g - s2 * np.eye(3)[..., None]
    dev = np.abs(dev, out=dev).reshape(9, -1).max(axis=0)
    fast = (dev <= 1e-4 * s2) & (s2 > 0) & (_det3(a) > 0)
    every = bool(fast.all())
    x, xtx = (a, g) if every else (a[..., fast], g[..., fast])
    inv = 1.0 / s2 if every else 1.0 / s2[fast]
    x *= np.sqrt(inv)
    xtx *= inv  # the first iteration's XᵀX: the Gram matrix already computed
    y = _mul(x, _step(xtx))
    x = _mul(y, _step(_gram(y, out=xtx)), out=x)
    return x, None if every else fast


def rigid_quat(m: np.ndarray) -> np.ndarray:
    """``matrix_to_quat(rigid_rotation(m))``, the same numbers, without leaving the
    component-major layout when every matrix is near a scaled rotation (FK worlds)."""
    m = np.asarray(m, dtype=float)
    x, fast = _polar_soa(m)
    if fast is not None:
        return matrix_to_quat(rigid_rotation(m))
    return quat_of_entries(*x.reshape(9, -1)).reshape(*m.shape[:-2], 4)


def rigid_rotation(m: np.ndarray) -> np.ndarray:
    """Nearest rotation (polar factor) of ``(..., 3, 3)`` matrices that may carry scale/shear.

    A negative determinant (mirroring) keeps the rotation closest to the mirrored
    frame; the reflection itself cannot be represented and is dropped.
    """
    m = np.asarray(m, dtype=float)
    shape = m.shape
    x, fast = _polar_soa(m)
    if fast is None:
        out = np.moveaxis(x, -1, 0)
    else:
        out = np.empty((len(fast), 3, 3))
        out[fast] = np.moveaxis(x, -1, 0)
        slow = ~fast
        u, _, vt = np.linalg.svd(m.reshape(-1, 3, 3)[slow])
        d = np.sign(np.linalg.det(u @ vt))
        d = np.where(d == 0, 1.0, d)
        u = u.copy()
        u[..., :, 2] *= d[..., None]
        out[slow] = u @ vt
    return np.ascontiguousarray(out).reshape(shape)
