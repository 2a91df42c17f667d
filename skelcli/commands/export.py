"""`skelcli export`: a skeleton and one clip as BVH (mocap and DCC pipelines).

Joints are the skin's joints (every node of the scene hierarchy when there is no skin); non-joint
nodes between them fold into their children (``model.fold.fold_nonjoint``: world positions
exact, world rotations' rigid part). OFFSETs are the rest translations, the root's its rest
position, so the zero pose is the rest pose; the root has 6 channels, every other joint 3
rotations, plus position channels where `tree --animation` calls it prismatic (the same "moved"
test) or the clip changes its offset (scale, which BVH lacks, reaches the children through
theirs). Names are reduced to ``[A-Za-z0-9_]`` (``file.bvh.safe_names``), numbers written in the
shortest form that reads back to the same float32. Frame ``k`` is the clip at
``start + k / fps``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import UsageError
from ..model.bvh_motion import DEFAULT_FPS, frame_times


@dataclass
class Export:
    text: str
    joints: int
    frames: int
    fps: float
    clip: str | None
    start: float
    times: np.ndarray  # the clip time of each frame
    names: list[str] = field(default_factory=list)  # the BVH joints, in file order
    positions: list[str] = field(default_factory=list)  # joints with position channels
    folded: list[str] = field(default_factory=list)  # non-joint nodes folded into children


def world_aligned(
    jpar: list[int], rot: np.ndarray, trans: np.ndarray, rest_r: np.ndarray, rest_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint frames turned to the world axes at rest, BVH's convention (rest rotations all
    identity): with ``R0`` the rest world rotations, ``q' = R0(parent) · q · R0(joint)⁻¹`` and
    ``t' = R0(parent) · t``. World positions are unchanged; the zero pose is the rest pose."""
    from ..model.rotations import quat_conj, quat_identity, quat_mul, quat_rotate

    r0 = np.empty_like(rest_r)
    for j, p in enumerate(jpar):  # parents first (depth-sorted hierarchy)
        r0[j] = rest_r[j] if p < 0 else quat_mul(r0[p], rest_r[j])
    rp = np.array([r0[p] if p >= 0 else quat_identity() for p in jpar])
    return (
        quat_mul(quat_mul(rp, rot), quat_conj(r0)),
        quat_rotate(rp, trans),
        quat_rotate(rp, rest_t),
    )


def _prismatic(asset, sk, clip, joints, mask, extra_root: int) -> np.ndarray:
    """Which exported joints get position channels: those `tree --animation` calls prismatic
    (``Asset.moved``, the same "moved" test), and those whose offset the clip changes through
    what BVH folds into it (a moving non-joint node between it and its parent joint, or the
    parent joint's scale). The root always has them (``bvh_from_local``)."""
    out = np.zeros(extra_root + len(joints), dtype=bool)
    if clip is None:
        return out
    kinds = asset.moved(clip, [sk])
    parents = np.asarray(sk.parents, dtype=int)
    for k, h in enumerate(joints):
        paths = kinds.get(int(sk.nodes[h]), set())
        hit = "translation" in paths
        p = int(parents[h])
        while not hit and p >= 0:
            pk = kinds.get(int(sk.nodes[p]), set())
            if mask[p]:  # the parent joint: only its scale reaches this joint's offset
                hit = "scale" in pk
                break
            hit = bool(pk)  # a folded non-joint node that moves at all
            p = int(parents[p])
        out[extra_root + k] = hit
    return out


def export_bvh(
    asset, *, animation=None, skin=None, fps: float | None = None, euler: str = "ZXY"
) -> Export:
    from ..file.bvh import safe_names
    from ..model.bvh_motion import bvh_from_local
    from ..model.fold import fold_nonjoint
    from ..model.loader import hierarchies

    sk = hierarchies(asset, skin)[0]
    if len(sk) == 0:
        raise UsageError(f"{asset.path}: no nodes to export")
    clip = (
        asset.animation(animation)
        if animation is not None
        else (asset.clips[0] if asset.clips else None)
    )
    fps = float(fps or DEFAULT_FPS)
    lo, hi = clip.time_range if clip is not None else (0.0, 0.0)
    times = frame_times(lo, hi, fps, len(sk))
    mask = np.asarray(sk.joint, dtype=bool) if sk.skin is not None else np.ones(len(sk), dtype=bool)
    parents = np.asarray(sk.parents, dtype=int)
    rest = sk.local()  # (1, N, 4, 4)
    local = sk.local(times, clip) if clip is not None else rest
    try:
        joints, joint_parents, rot, trans = fold_nonjoint(parents, local, mask)
        _, _, rest_r, rest_t = fold_nonjoint(parents, rest, mask)
    except ValueError as e:
        raise UsageError(f"{asset.path}: cannot export: {e}") from None
    names = [sk.names[i] or f"node{int(sk.nodes[i])}" for i in joints]
    jpar = [int(p) for p in joint_parents]
    jpar_in = list(jpar)
    rot, trans, offsets = world_aligned(jpar, rot, trans, rest_r[0], rest_t[0])
    roots = [j for j, p in enumerate(jpar) if p < 0]
    if len(roots) > 1:  # BVH has one root: a still one at the origin above them
        names.insert(0, "Root")
        jpar = [-1] + [p + 1 if p >= 0 else 0 for p in jpar]
        offsets = np.vstack([np.zeros(3), offsets])
        rot = np.concatenate([np.tile([0.0, 0.0, 0.0, 1.0], (*rot.shape[:-2], 1, 1)), rot], axis=-2)
        trans = np.concatenate([np.zeros((*trans.shape[:-2], 1, 3)), trans], axis=-2)
    ends = {}
    kids = {p for p in jpar if p >= 0}
    for j in range(len(names)):
        if j not in kids:
            o = offsets[j]
            ends[j] = (o * 0.25).tolist() if np.linalg.norm(o) > 0 else [0.0, 0.0, 0.0]
    moved = _prismatic(asset, sk, clip, joints, mask, len(names) - len(jpar_in))
    text = bvh_from_local(
        safe_names(names),
        jpar,
        offsets,
        rot,
        trans,
        order=euler,
        moved=moved.tolist(),
        frame_time=1.0 / fps,
        end_sites=ends,
        float32=True,
    )
    bvh_names = safe_names(names)
    kept = {int(i) for i in joints}
    return Export(
        text,
        len(names),
        len(times),
        fps,
        clip.name if clip is not None else None,
        lo,
        times,
        names=list(bvh_names),
        positions=[n for j, n in enumerate(bvh_names) if jpar[j] < 0 or moved[j]],
        folded=[sk.names[i] or f"node {int(sk.nodes[i])}" for i in range(len(sk)) if i not in kept],
    )


def export_json(e: Export, model: str, output: str) -> str:
    """``export --json``: the writers' shape; a change per BVH joint (its channels), a skipped
    entry per node folded away."""
    from ..output.report import writer_json

    pos = set(e.positions)
    changes = [{"joint": n, "channels": 6 if n in pos else 3} for n in e.names]
    skipped = [{"node": n, "reason": "not a joint: folded into its children"} for n in e.folded]
    summary = {
        "joints": e.joints,
        "frames": e.frames,
        "fps": e.fps,
        "animation": e.clip,
        "start": e.start,
        "position_channels": len(pos),
    }
    return writer_json("export", [model], [output], summary, changes, skipped)
