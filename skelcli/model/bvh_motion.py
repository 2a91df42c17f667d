"""Motion to and from BVH (``skelcli.file.bvh`` holds the text format): local rotations as Euler
channels in any order, ``R = R_first · R_second · R_third`` (intrinsic, degrees), and back, as
three.js' BVHLoader composes them (position = OFFSET + channel values)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..file.bvh import POSITIONS, Bvh, write_bvh
from .rotations import (
    EULER_ORDERS,
    matrix_to_euler,
    quat_from_axis_angle,
    quat_identity,
    quat_mul,
    quat_to_matrix,
)


def bvh_from_local(
    names: Sequence[str],
    parents: Sequence[int],
    rest_translations: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray | None = None,
    *,
    order: str = "ZXY",
    moved: Sequence[bool] | None = None,
    frame_time: float = 1.0 / 30.0,
    end_sites: Mapping[int, Sequence[float]] | None = None,
    precision: int | None = None,
    float32: bool = False,
) -> str:
    """BVH text from per-frame local rotations ``(F, N, 4)`` quats or ``(F, N, 3, 3)`` matrices.

    OFFSET is each joint's rest translation (the root's: its rest position), so the
    zero pose is the rest pose.  The root gets ``X/Y/Zposition`` + three rotations in
    ``order``; other joints three rotations, plus position channels where ``moved``
    (default: where ``translations`` departs from rest), valued ``translation - OFFSET``.
    Euler angles are unwrapped along the frames so channels do not jump by 360.
    """
    if order.upper() not in EULER_ORDERS:
        raise ValueError(f"unsupported euler order {order!r}")
    rest = np.asarray(rest_translations, dtype=float)
    rot = np.asarray(rotations, dtype=float)
    n = len(names)
    mats = rot if rot.shape[-2:] == (3, 3) else quat_to_matrix(rot)
    if mats.ndim != 4 or mats.shape[1] != n:
        raise ValueError(f"rotations must be (F, {n}, 4) or (F, {n}, 3, 3), got {rot.shape}")
    nf = mats.shape[0]
    trans = (
        np.broadcast_to(rest, (nf, n, 3))
        if translations is None
        else np.asarray(translations, float)
    )
    if rest.shape != (n, 3) or trans.shape != (nf, n, 3):
        raise ValueError("rest_translations must be (N, 3) and translations (F, N, 3)")
    if moved is None:
        tol = 1e-9 * max(1.0, float(np.abs(rest).max(initial=0.0)))
        mask = np.any(np.abs(trans - rest) > tol, axis=(0, 2))
    else:
        mask = np.asarray(moved, dtype=bool)
    rot_names = [f"{c}rotation" for c in order.upper()]
    # unwrap keeps each channel continuous across frames (same rotations, no 360 jumps)
    angles = (
        np.degrees(np.unwrap(matrix_to_euler(mats, order), axis=0)) if nf else np.zeros((0, n, 3))
    )
    channels, cols = [], []
    for j in range(n):
        if parents[j] < 0 or mask[j]:
            channels.append(POSITIONS + rot_names)
            cols += [trans[:, j] - rest[j], angles[:, j]]
        else:
            channels.append(rot_names)
            cols.append(angles[:, j])
    frames = np.concatenate(cols, axis=1) if cols else np.zeros((nf, 0))
    return write_bvh(
        names,
        parents,
        rest,
        channels,
        frames,
        frame_time,
        end_sites=end_sites,
        precision=precision,
        float32=float32,
    )


# ---- reading ----------------------------------------------------------------------------


def bvh_local(bvh: Bvh) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations ``(F, N, 4)`` and translations ``(F, N, 3)`` per frame, as BVHLoader."""
    nf, n = bvh.frames.shape[0], len(bvh.names)
    rot = quat_identity((nf, n))
    trans = bvh.local_translations()
    axes = np.eye(3)
    for j, (cs, start) in enumerate(zip(bvh.channels, bvh.channel_starts())):
        for k, c in enumerate(cs):
            v = bvh.frames[:, start + k]
            a = "XYZ".index(c[0])
            if not c.endswith("position"):  # post-multiply: channels compose in the order listed
                rot[:, j] = quat_mul(rot[:, j], quat_from_axis_angle(axes[a], np.radians(v)))
    return rot, trans
