"""Forward kinematics of the rigid part alone: world rotations as unit quaternions and world
positions, for hierarchies whose scales are uniform.

With a uniform scale ``s`` per node, world(n) = world(p) · local(n) has the linear part
``(R_p s_p)(R_n s_n) = (R_p R_n)(s_p s_n)``: the world rotation is the product of the local unit
quaternions and the position is ``x_p + s_p R_p t_n``. That is the polar factor of the FK
matrix without forming the matrix or decomposing it (two quaternion products per node and
frame instead of a 4x4 product and a polar iteration). Non-uniform scales shear the children's
frames: :func:`uniform` says when this applies, the matrix FK serves the rest.
"""

from __future__ import annotations

import numpy as np

from . import bulk
from .rotations import matrix_to_quat, quat_mul, quat_rotate
from .transforms import unit_quaternions

# Relative spread of a node's scale factors (and of a basis's column lengths and angles)
# below which the scale is uniform: float32 storage of 1.0 or of a rotation matrix is
# within 1e-7.
UNIFORM_TOL = 1e-6


def uniform(scale: np.ndarray) -> bool:
    """Whether every scale ``(..., 3)`` is uniform and positive (within ``UNIFORM_TOL``)."""
    s = np.asarray(scale, dtype=np.float64).reshape(-1, 3)
    if not len(s):
        return True
    lo, hi = s.min(axis=1), s.max(axis=1)
    return bool(np.all(lo > 0) and np.all(hi - lo <= UNIFORM_TOL * hi))


def similarity(basis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(quaternions (N, 4), scales (N,), ok (N,))`` of bases ``(N, 3, 3)``: ``ok`` where a
    basis is a rotation times a positive uniform scale (not a shear, a mirror, a non-uniform
    scale); the others' rotations and scales are meaningless."""
    b = np.asarray(basis, dtype=np.float64)
    if not len(b):
        return np.zeros((0, 4)), np.zeros(0), np.zeros(0, dtype=bool)
    gram = np.swapaxes(b, -1, -2) @ b
    s2 = np.trace(gram, axis1=-2, axis2=-1) / 3.0
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        off = np.abs(gram - s2[:, None, None] * np.eye(3)).max(axis=(1, 2))
        ok = np.isfinite(s2) & (s2 > 0) & (off <= 2 * UNIFORM_TOL * s2)
        ok &= np.linalg.det(np.where(ok[:, None, None], b, np.eye(3))) > 0
        s = np.sqrt(np.where(ok, s2, 1.0))
        q = matrix_to_quat(np.where(ok[:, None, None], b / s[:, None, None], np.eye(3)))
    return q, s, ok


def levels(parents: np.ndarray) -> list[np.ndarray]:
    """Node indices by depth, for parents in any order (acyclic; -1 a root)."""
    p = np.asarray(parents, dtype=np.int64)
    depth = bulk.depths(p)
    if depth is None:
        raise ValueError("parents form a loop")
    order = np.argsort(depth, kind="stable")
    cuts = np.searchsorted(depth[order], np.arange(1, int(depth.max(initial=0)) + 1))
    return [g for g in np.split(order, cuts) if len(g)]


def rigid_fk(
    parents: np.ndarray, t: np.ndarray, r: np.ndarray, s: np.ndarray, *, unit: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(world rotations (F, N, 4), world positions (F, N, 3))`` from local translations
    ``(F, N, 3)``, rotations ``(F, N, 4)`` (normalised here unless ``unit`` says they are) and
    uniform scales ``(F, N)``; roots' locals are their worlds. One pass per depth level,
    batched over frames."""
    p = np.asarray(parents, dtype=np.int64)
    rot = np.array(r, dtype=np.float64, copy=True) if unit else unit_quaternions(r)
    pos = np.array(t, dtype=np.float64, copy=True)
    scl = np.array(s, dtype=np.float64, copy=True)
    for group in levels(p)[1:]:
        up = p[group]
        qp = rot[:, up]
        pos[:, group] = pos[:, up] + scl[:, up, None] * quat_rotate(qp, pos[:, group])
        rot[:, group] = quat_mul(qp, rot[:, group])
        scl[:, group] *= scl[:, up]
    return rot, pos


__all__ = ["UNIFORM_TOL", "levels", "rigid_fk", "similarity", "uniform"]
