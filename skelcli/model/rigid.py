"""When world rotations are products of local rotations.

With a uniform scale ``s`` per node, world(n) = world(p) · local(n) has the linear part
``(R_p s_p)(R_n s_n) = (R_p R_n)(s_p s_n)``: a node's world rotation (the polar factor of its
FK matrix) is the product of the local unit quaternions down to it, and its rotation relative
to an ancestor the product of those in between — no FK matrix formed, no polar iteration.
Non-uniform scales shear the children's frames: :func:`uniform` and :func:`similarity` say
when a hierarchy qualifies (the matrix FK and its polar factors serve the rest).
"""

from __future__ import annotations

import numpy as np

from .rotations import matrix_to_quat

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


__all__ = ["UNIFORM_TOL", "similarity", "uniform"]
