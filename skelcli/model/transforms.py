"""Coordinate frames: quaternions, TRS composition (T·R·S) and decomposition.

All functions are vectorised over leading dimensions. Quaternions are glTF order
``[x, y, z, w]``; matrices are row-major numpy arrays (translation in column 3).
"""

from __future__ import annotations

import contextlib

import numpy as np

from ..file.fp import quiet
from . import kernels

# Unit-length leeway for quaternions written with few digits (as the glTF-Validator allows).
UNIT_TOL = 5e-4


def unit_quaternions(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions scaled to unit length (zero ones stay zero): the one
    normalisation skelcli applies, where the spec asks for it (Appendix C) or a rule measures."""
    q = np.asarray(q, dtype=np.float64)
    with quiet():
        n = np.linalg.norm(q, axis=-1, keepdims=True)
        return np.where(n > 0, q / np.where(n > 0, n, 1.0), q)


def inverse(m: np.ndarray) -> np.ndarray:
    """Inverses of (..., 4, 4) matrices; NaN where one is singular or not finite (instead of
    numpy's LinAlgError for the whole batch): rules measure what they can and skip the rest."""
    m = np.asarray(m, dtype=np.float64)
    with quiet():
        try:
            return np.linalg.inv(m)
        except np.linalg.LinAlgError:
            pass
        flat = m.reshape(-1, *m.shape[-2:])
        out = np.full(flat.shape, np.nan)
        for i, a in enumerate(flat):
            with contextlib.suppress(np.linalg.LinAlgError):
                out[i] = np.linalg.inv(a)
        return out.reshape(m.shape)


def det3(b: np.ndarray) -> np.ndarray:
    """Determinants of (..., 3, 3) matrices by cofactors along the first row: exact zeros
    stay zero, and one elementwise pass replaces LAPACK's per-matrix LU (``linalg.det``)."""
    b = np.asarray(b, dtype=np.float64)
    r0, r1, r2 = b[..., 0, :], b[..., 1, :], b[..., 2, :]
    return (
        r0[..., 0] * (r1[..., 1] * r2[..., 2] - r1[..., 2] * r2[..., 1])
        - r0[..., 1] * (r1[..., 0] * r2[..., 2] - r1[..., 2] * r2[..., 0])
        + r0[..., 2] * (r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0])
    )


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions -> (..., 3, 3) rotation matrices (as written, not renormalised)."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty((*q.shape[:-1], 3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def compose(t: np.ndarray, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Local matrix T·R·S from translation (...,3), rotation (...,4), scale (...,3)."""
    t = np.asarray(t, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    if (
        kernels.active
        and t.ndim == 2
        and np.shape(r) == (len(t), 4)
        and s.shape == t.shape
        and t.shape[1] == 3
    ):
        out = np.empty(
            (1, len(t), 4, 4)
        )  # one rest pose: the kernel's expressions, the same numbers
        if kernels.compose(
            out, np.arange(len(t)), t[None], np.asarray(r, dtype=np.float64)[None], s[None]
        ):
            return out[0]
    rot = quat_to_matrix(r)
    shape = np.broadcast_shapes(rot.shape[:-2], t.shape[:-1], s.shape[:-1])
    out = np.zeros((*shape, 4, 4))
    out[..., :3, :3] = rot * s[..., None, :]  # scales the basis columns
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions [x, y, z, w], w >= 0."""
    m = np.asarray(m, dtype=np.float64)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack(
        [
            np.stack(
                [
                    1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
                    m[..., 0, 1] + m[..., 1, 0],
                    m[..., 0, 2] + m[..., 2, 0],
                    m[..., 2, 1] - m[..., 1, 2],
                ],
                -1,
            ),
            np.stack(
                [
                    m[..., 0, 1] + m[..., 1, 0],
                    1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
                    m[..., 1, 2] + m[..., 2, 1],
                    m[..., 0, 2] - m[..., 2, 0],
                ],
                -1,
            ),
            np.stack(
                [
                    m[..., 0, 2] + m[..., 2, 0],
                    m[..., 1, 2] + m[..., 2, 1],
                    1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
                    m[..., 1, 0] - m[..., 0, 1],
                ],
                -1,
            ),
            np.stack(
                [
                    m[..., 2, 1] - m[..., 1, 2],
                    m[..., 0, 2] - m[..., 2, 0],
                    m[..., 1, 0] - m[..., 0, 1],
                    1 + tr,
                ],
                -1,
            ),
        ],
        -2,
    )  # (..., 4 candidates, 4)
    diag = np.stack([m[..., 0, 0], m[..., 1, 1], m[..., 2, 2], tr], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split (4, 4) local matrices into T, R (quaternion), S; a mirror goes into scale x."""
    m = np.asarray(m, dtype=np.float64)
    t = m[..., :3, 3].copy()
    basis = m[..., :3, :3]
    s = np.linalg.norm(basis, axis=-2)
    det = np.linalg.det(basis)
    s[..., 0] = np.where(det < 0, -s[..., 0], s[..., 0])
    safe = np.where(s == 0, 1.0, s)
    r = matrix_to_quat(basis / safe[..., None, :])
    return t, r, s


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    rows = {
        "X": [[o, z, z], [z, c, -s], [z, s, c]],
        "Y": [[c, z, s], [z, o, z], [-s, z, c]],
        "Z": [[c, -s, z], [s, c, z], [z, z, o]],
    }[axis]
    return np.moveaxis(np.array(rows, dtype=np.float64), (0, 1), (-2, -1))


def euler_to_quat(angles, order: str = "XYZ", degrees: bool = True) -> np.ndarray:
    """Euler angles [a, b, c] for axes ``order``: R = R_order[0](a)·R_order[1](b)·R_order[2](c)."""
    a = np.asarray(angles, dtype=np.float64)
    if degrees:
        a = np.radians(a)
    values = dict(zip("XYZ", a))
    rot = np.eye(3)
    for ax in order:
        rot = rot @ axis_rotation(ax, values[ax])
    return matrix_to_quat(rot)


def compose_into(
    out: np.ndarray, cols: np.ndarray, t: np.ndarray, r: np.ndarray, s: np.ndarray
) -> None:
    """``out[:, cols] = compose(t, r, s)`` for ``out`` (F, N, 4, 4) and t/r/s (F, K, 3|4|3),
    written in place (with the compiled kernel when it is active: one pass, no temporaries)."""
    if kernels.active and kernels.compose(out, cols, t, r, s):
        return
    out[:, cols] = compose(t, r, s)
