"""Motion to and from BVH (``skelcli.file.bvh`` holds the text format): local rotations as Euler
channels in any order, ``R = R_first · R_second · R_third`` (intrinsic, degrees), and back, as
three.js' BVHLoader composes them (position = OFFSET + channel values)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import UsageError, plural
from ..file.bvh import POSITIONS, Bvh, write_bvh
from ..limits import MAX_TEXT_MATRICES
from .rotations import (
    EULER_ORDERS,
    matrix_to_euler,
    quat_from_axis_angle,
    quat_identity,
    quat_mul,
    quat_to_matrix,
)

DEFAULT_FPS = 30.0  # BVH frames per second where nothing else says


def frame_times(lo: float, hi: float, fps: float, joints: int) -> np.ndarray:
    """``lo + k/fps`` for k = 0.. until ``hi`` is reached (the last frame at or past it)."""
    frames = (hi - lo) * fps + 2
    if not np.isfinite(frames) or frames * max(joints, 1) > MAX_TEXT_MATRICES:
        raise UsageError(
            f"--fps {fps:g} over the clip's {hi - lo:g} s is {frames:.4g} frames of "
            f"{plural(max(joints, 1), 'joint')}: "
            f"more than the limit of {MAX_TEXT_MATRICES:,} joint transforms of a BVH text"
        )
    n = int(np.ceil((hi - lo) * fps - 1e-6)) + 1 if hi > lo else 1
    return lo + np.arange(n) / fps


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
    channels: Sequence[Sequence[str]] | None = None,
) -> str:
    """BVH text from per-frame local rotations ``(F, N, 4)`` quats or ``(F, N, 3, 3)`` matrices.

    OFFSET is each joint's rest translation (the root's: its rest position), so the
    zero pose is the rest pose.  The root gets ``X/Y/Zposition`` + three rotations in
    ``order``; other joints three rotations, plus position channels where ``moved``
    (default: where ``translations`` departs from rest), valued ``translation - OFFSET``.
    ``channels`` instead gives each joint's channels as a file lists them (canonical
    spelling): its rotation decomposed in the order of its rotation channels (three, or none
    for a joint that never turns), positions valued as above, columns in that order.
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
    if channels is not None:
        layout = [list(c) for c in channels]
        if len(layout) != n:
            raise ValueError(f"channels must list {n} joints, got {len(layout)}")
        frames = _given_layout(layout, mats, trans, rest)
    else:
        rot_names = [f"{c}rotation" for c in order.upper()]
        angles = _angles(mats, order)
        layout, cols = [], []
        for j in range(n):
            if parents[j] < 0 or mask[j]:
                layout.append(POSITIONS + rot_names)
                cols += [trans[:, j] - rest[j], angles[:, j]]
            else:
                layout.append(rot_names)
                cols.append(angles[:, j])
        frames = np.concatenate(cols, axis=1) if cols else np.zeros((nf, 0))
    return write_bvh(
        names,
        parents,
        rest,
        layout,
        frames,
        frame_time,
        end_sites=end_sites,
        precision=precision,
        float32=float32,
    )


def _angles(mats: np.ndarray, order: str) -> np.ndarray:
    """Degrees ``(F, N, 3)`` in ``order``; unwrapped along the frames so each channel stays
    continuous (same rotations, no 360 jumps)."""
    if not len(mats):
        return np.zeros((0, mats.shape[1], 3))
    return np.degrees(np.unwrap(matrix_to_euler(mats, order), axis=0))


def _given_layout(
    layout: list[list[str]], mats: np.ndarray, trans: np.ndarray, rest: np.ndarray
) -> np.ndarray:
    """Frame columns for each joint's own channels (see ``bvh_from_local``)."""
    orders = []
    for j, cs in enumerate(layout):
        axes = "".join(c[0].upper() for c in cs if c.lower().endswith("rotation"))
        if axes and axes not in EULER_ORDERS:
            raise ValueError(f"joint {j}: rotation channels {axes!r} are not three distinct axes")
        if not axes and not np.allclose(mats[:, j], np.eye(3), atol=1e-9):
            raise ValueError(f"joint {j} turns but has no rotation channels")
        orders.append(axes)
    angles = np.zeros((len(mats), len(layout), 3))
    for o in set(orders) - {""}:  # one decomposition per order the file uses
        js = [j for j, x in enumerate(orders) if x == o]
        angles[:, js] = _angles(mats[:, js], o)
    cols = []
    for j, cs in enumerate(layout):
        for c in cs:
            a = "XYZ".index(c[0].upper())
            if c.lower().endswith("position"):
                cols.append(trans[:, j, a] - rest[j, a])
            else:
                cols.append(angles[:, j, orders[j].index(c[0].upper())])
    return np.stack(cols, axis=1) if cols else np.zeros((len(mats), 0))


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
