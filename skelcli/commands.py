"""Command bodies that are more than a few lines (the CLI stays declarative)."""
from __future__ import annotations

import numpy as np

from .errors import AssetError, UsageError, closest

MAX_TEXT_MATRICES = 1_000_000  # table/json/csv print ~10-25 µs per matrix; npy goes to MAX_MATRICES


def run_fk(*, model, pose_path, skin, scene, animation, times, fps, relative_to, skinning, fmt,
           output, allow_outside, decompose=None) -> None:
    from .animation import clip_times
    from .loader import load
    from .output import atomic_output, fk_csv, fk_json, fk_table
    from .pose import read_pose

    pose_file = read_pose(pose_path) if pose_path else None
    if model is None:
        if pose_file is None or pose_file.model is None:
            raise UsageError("give a MODEL, or a --pose file with a \"model\" entry")
        model = pose_file.model
    if skin is None and not scene and pose_file is not None:
        skin = pose_file.skin
    asset = load(model, allow_outside=allow_outside)
    if scene:
        sk = asset.scene_hierarchy()
    elif skin is not None or asset.nskins:
        sk = asset.skeleton(0 if skin is None else skin)
    else:
        sk = asset.scene_hierarchy()
    h = sk.hierarchy
    clip = asset.animation(animation) if animation is not None else None
    t = None
    from .loader import MAX_MATRICES

    limit = MAX_MATRICES if fmt == "npy" else MAX_TEXT_MATRICES
    if clip is not None:
        t = np.asarray(times if times else clip_times(clip, fps, limit // max(len(h), 1)) if fps
                       else [clip.time_range[0]])
    frames = max(1 if t is None else len(t), len(pose_file.frames) if pose_file is not None else 1)
    if frames * max(len(h), 1) > limit:
        raise UsageError(f"{frames:,} frames × {len(h):,} nodes is more than {limit:,} matrices"
                         + ("" if fmt == "npy" else " for text output (--format npy allows more)"))
    pose = None
    if pose_file is not None:
        pose = pose_file.resolve(list(asset.graph.names), h.nodes.tolist())
    rows = list(zip(range(len(h)), h.nodes.tolist(), h.names, h.parents.tolist()))
    space, rel = "world", None
    if skinning:
        space = "skinning"
        flat = [h.flat_index(j) for j in sk.skin_joints()]
        rows = [(i, j, h.names[i], int(h.parents[i]), k) for k, (i, j) in enumerate(zip(flat, sk.skin_joints()))]
    elif relative_to is not None:
        space, rel = "relative", _node(asset, relative_to)

    def matrices(sl: slice) -> np.ndarray:
        """The output matrices of frames ``sl``."""
        tt = t if t is None or len(t) == 1 else t[sl]
        pp = pose if pose is None or len(pose) == 1 else pose[sl]
        with np.errstate(all="ignore"):  # overflow is reported below, with the node it starts at
            world = sk.state(tt, clip, pp).solve()
        _check_finite(asset, h, world)
        if skinning:
            return _skinning(asset, sk, world)
        if rel is not None:
            return _relative(asset, h, world, rel, tt, clip, pp)
        return world

    protect = (model, pose_path or "", *map(str, getattr(asset, "input_files", ())))
    if fmt == "npy":  # streamed in chunks: bounded memory, buffers reused (no fresh pages per frame)
        with atomic_output(output, binary=True, protect=protect) as out:
            from numpy.lib import format as npformat

            npformat.write_array_header_1_0(out, {"descr": "<f8", "fortran_order": False,
                                                  "shape": (frames, len(rows), 4, 4)})
            for sl in frame_chunks(frames, len(rows)):
                out.write(np.ascontiguousarray(matrices(sl), dtype="<f8").data)
        return
    mats = matrices(slice(0, frames))  # text: everything is checked before anything is printed
    with atomic_output(output, protect=protect) as out:
        if decompose:  # `fk --decompose ORDER` (issue 11): TRS columns instead of matrices
            from .decompose import write as write_decomposed

            write_decomposed(out, fmt, model, h, space, rel, t, mats, rows, decompose)
        elif fmt == "json":
            fk_json(out, model, h, space, rel, t, mats, rows)
        elif fmt == "csv":
            fk_csv(out, t, mats, rows)
        else:
            fk_table(out, h, space, t, mats, rows)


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
        raise AssetError(f"the skinning matrix world·IBM of joint {k} (node {joints[k]}) overflows "
                         "(not finite)", f"/skins/{h.skin}/joints/{k}", asset.path)
    return mats


def _relative(asset, h, world: np.ndarray, node: int, t, clip, pose) -> np.ndarray:
    flat = h.flat_index(node)
    with np.errstate(all="ignore"):
        ref = world[:, flat] if flat is not None else asset_node_world(asset, node, t, clip, pose)
        if len(ref) != len(world):
            ref = np.broadcast_to(ref, (len(world), 4, 4))
        det = np.linalg.det(ref) if np.isfinite(ref).all() else np.zeros(1)
    if not (np.abs(det) >= 1e-300).all():
        raise AssetError(f"--relative-to: the world matrix of node {node} is not invertible "
                         "(zero scale?)", f"/nodes/{node}", asset.path)
    with np.errstate(all="ignore"):
        mats = np.linalg.inv(ref)[:, None] @ world
    if not np.isfinite(mats).all():
        raise AssetError(f"--relative-to: the world matrix of node {node} is too close to singular "
                         "(the relative matrices overflow)", f"/nodes/{node}", asset.path)
    return mats


def _check_finite(asset, h, world: np.ndarray) -> None:
    """Finite inputs can still overflow (1e300 translations): name the first such node."""
    ok = np.isfinite(world).all(axis=(-2, -1))
    if ok.all():
        return
    bad = int(np.flatnonzero(~ok.all(axis=tuple(range(ok.ndim - 1))))[0])  # depth order: the first
    node = int(h.nodes[bad])
    name = f" {h.names[bad]!r}" if h.names[bad] else ""
    raise AssetError(f"the world matrix of node {node}{name} overflows (not finite)", f"/nodes/{node}",
                     asset.path)


def asset_node_world(asset, node: int, t, clip, pose) -> np.ndarray:
    """Global transform of any glTF node, (F, 4, 4), under the same animation and pose."""
    from .fk import solve_fk
    from .hierarchy import ancestor_hierarchy

    anc = ancestor_hierarchy(asset.graph, np.array([node]))
    w = solve_fk(anc.parents, asset.local_pose(anc, t, clip, pose))
    return w[:, anc.flat_index(node)]


def _node(asset, key: str) -> int:
    names = list(asset.graph.names)
    if key in names:
        return names.index(key)
    if key.isascii() and key.isdigit() and int(key) < len(names):
        return int(key)
    raise UsageError(f"--relative-to: no node named {key!r}{closest(key, names)}")
