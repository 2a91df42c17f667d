"""`skelcli fk`: the library function (``fk_report``) and the report it returns; ``render`` and
``decompose`` format it."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...errors import AssetError, UsageError, closest
from ...limits import MAX_MATRICES, MAX_TEXT_MATRICES

if TYPE_CHECKING:
    from ...model.hierarchy import Hierarchy
    from ...model.loader import Asset


@dataclass
class FKReport:
    """What `fk` outputs: ``rows`` (index, node, name, parent[, skin joint k]) and, per
    frame, a time (or None at rest) and a 4×4 matrix per row, computed by ``matrices``."""

    model: str
    hierarchy: Hierarchy
    space: str  # world | relative | skinning
    relative_to: int | None
    times: np.ndarray | None  # (F,) one per frame
    frames: int
    rows: list[tuple]
    matrices: Callable[[slice], np.ndarray]  # (frames of the slice, len(rows), 4, 4)


def fk_report(
    asset: Asset,
    *,
    skin=None,
    scene: bool = False,
    animation=None,
    times: Sequence[float] | None = None,
    fps: float | None = None,
    pose=None,
    relative_to: str | None = None,
    skinning: bool = False,
    binary: bool = False,
) -> FKReport:
    """World (or relative, or skinning) matrices of one hierarchy at rest, in a pose, or
    sampled from an animation. ``pose`` is a PoseFile or API frames; sizes are checked
    against the output limit (``binary``: npy) before anything is computed."""
    from ...model.fk import solve_fk
    from ...model.loader import frame_count
    from ...model.pose import PoseFile
    from ...model.sampling import clip_times

    if scene:
        sk = asset.scene_hierarchy()
    elif skin is not None or asset.nskins:
        sk = asset.skeleton(0 if skin is None else skin)
    else:
        sk = asset.scene_hierarchy()
    h = sk.hierarchy
    clip = asset.animation(animation) if animation is not None else None
    limit = MAX_MATRICES if binary else MAX_TEXT_MATRICES
    t = None
    if clip is not None:
        t = np.asarray(
            times
            if times
            else clip_times(clip, fps, limit // max(len(h), 1))
            if fps
            else [clip.time_range[0]],
            dtype=np.float64,
        )
    frames_in = pose.resolve(h) if isinstance(pose, PoseFile) else None
    if pose is not None and frames_in is None:
        from ...model.pose import resolve, validate_frames

        frames_in = resolve(validate_frames(pose), h)
    frames = frame_count(
        None if t is None else len(t), None if frames_in is None else len(frames_in)
    )
    if frames * max(len(h), 1) > limit:
        raise UsageError(
            f"{frames:,} frames × {len(h):,} nodes is more than {limit:,} matrices"
            + ("" if binary else " for text output (--format npy allows more)")
        )
    rows: list[tuple] = list(zip(range(len(h)), h.nodes.tolist(), h.names, h.parents.tolist()))
    space, rel = "world", None
    if skinning:
        space = "skinning"
        joints = sk.skin_joints()
        rows = []
        for k, j in enumerate(joints):
            i = h.flat_index(j)
            assert i is not None  # a skin's hierarchy holds its joints
            rows.append((i, j, h.names[i], int(h.parents[i]), k))
    elif relative_to is not None:
        space, rel = "relative", node_by_key(asset, relative_to)
    per_frame = None if t is None else np.broadcast_to(t, (frames,)) if len(t) == 1 else t

    def matrices(sl: slice) -> np.ndarray:
        tt = None if t is None else t if len(t) == 1 else t[sl]
        pp = None if frames_in is None else frames_in if len(frames_in) == 1 else frames_in[sl]
        with np.errstate(all="ignore"):  # overflow is reported below, with the node it starts at
            world = solve_fk(h.parents, asset._pose_locals(h, tt, clip, pp))
        _check_finite(asset, h, world)
        if skinning:
            return _skinning(asset, sk, world)
        if rel is not None:
            return _relative(asset, h, world, rel, tt, clip, pp)
        return world

    return FKReport(asset.path, h, space, rel, per_frame, frames, rows, matrices)


CHUNK_BYTES = 16 << 20  # under glibc's largest mmap threshold, so chunk buffers are reused


def frame_chunks(frames: int, nodes: int):
    """Slices of at most ~CHUNK_BYTES of 4×4 float64 matrices each."""
    step = max(1, CHUNK_BYTES // (128 * max(nodes, 1)))
    for a in range(0, frames, step):
        yield slice(a, min(a + step, frames))


def _skinning(asset, sk, world: np.ndarray) -> np.ndarray:
    h, joints = sk.hierarchy, sk.skin_joints()
    with np.errstate(all="ignore"):
        mats = sk.skinning(world)
    bad = np.flatnonzero(~np.isfinite(mats).all(axis=(0, 2, 3)))
    if bad.size:
        k = int(bad[0])
        raise AssetError(
            f"the skinning matrix world·IBM of joint {k} (node {joints[k]}) overflows (not finite)",
            f"/skins/{h.skin}/joints/{k}",
            asset.path,
        )
    return mats


def _relative(asset, h, world: np.ndarray, node: int, t, clip, pose) -> np.ndarray:
    flat = h.flat_index(node)
    with np.errstate(all="ignore"):
        ref = world[:, flat] if flat is not None else asset._node_world(node, t, clip, pose)
        if len(ref) != len(world):
            ref = np.broadcast_to(ref, (len(world), 4, 4))
        det = np.linalg.det(ref) if np.isfinite(ref).all() else np.zeros(1)
    if not (np.abs(det) >= 1e-300).all():
        raise AssetError(
            f"--relative-to: the world matrix of node {node} is not invertible (zero scale?)",
            f"/nodes/{node}",
            asset.path,
        )
    with np.errstate(all="ignore"):
        mats = np.linalg.inv(ref)[:, None] @ world
    if not np.isfinite(mats).all():
        raise AssetError(
            f"--relative-to: the world matrix of node {node} is too close to singular "
            "(the relative matrices overflow)",
            f"/nodes/{node}",
            asset.path,
        )
    return mats


def _check_finite(asset, h, world: np.ndarray) -> None:
    """Finite inputs can still overflow (1e300 translations): name the first such node."""
    if np.isfinite(world).all():  # one flat pass (the per-matrix reduction is 3× slower)
        return
    ok = np.isfinite(world).all(axis=(-2, -1))
    bad = int(np.flatnonzero(~ok.all(axis=tuple(range(ok.ndim - 1))))[0])  # depth order: the first
    node = int(h.nodes[bad])
    name = f" {h.names[bad]!r}" if h.names[bad] else ""
    raise AssetError(
        f"the world matrix of node {node}{name} overflows (not finite)",
        f"/nodes/{node}",
        asset.path,
    )


def node_by_key(asset: Asset, key: str) -> int:
    """A node of the file by name (exact), else by index."""
    names = list(asset.graph.names)
    if key in names:
        return names.index(key)
    if key.isascii() and key.isdigit() and int(key) < len(names):
        return int(key)
    raise UsageError(f"{asset.path}: --relative-to: no node named {key!r}{closest(key, names)}")
