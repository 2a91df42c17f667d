"""The retarget itself: source clips -> the target's rotation and hips translation tracks.

Per target bone ``b`` receiving the source bones ``s1..sk`` (fold_plan: ``b`` itself, and the
bones above it the target lacks), at times ``t`` (the union of their key times, or an
``--fps`` grid)::

    N_s(t)  = P_s · q_s(t) · W_s⁻¹                   (normalize, source rest)
    N_b(t)  = F · N_s1(t) · … · N_sk(t) · F⁻¹         (F: 180° about Y between VRM 0.x and 1.0)
    q_b(t)  = P_b⁻¹ · N_b(t) · W_b                   (denormalize, target rest)

``W`` a bone's rest world rotation, ``P`` its parent node's (three-vrm: in a VRMA, the humanoid
parent bone's). Hips: ``x_b(t) = M_b⁻¹ · (k · F · M_s · x_s(t))`` with ``M`` the hips parent's rest
world matrix and ``k`` the ratio of the target's to the source's rest hips height (1 with
--no-hips-scale), as three-vrm's createVRMAnimationClip.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...errors import AssetError, UsageError
from ...limits import MAX_MATRICES as MAX_KEYS
from ...model.retarget import fold_plan, fps_times
from ...model.rotations import quat_angle, quat_to_matrix
from .prepare import Reference, reference
from .rigs import Rig, SourceClip, clips, open_rig, pair_free, rest_trs

# A lift smaller than this fraction of the target's hips height is rounding (float32 rests
# put the lowest feet of matching rigs 1e-7 apart), not a sinking foot.
LIFT_TOL = 1e-5


@dataclass
class Track:
    node: int
    path: str  # rotation | translation
    times: np.ndarray
    values: np.ndarray
    interpolation: str = "LINEAR"


@dataclass
class Result:
    """One retargeted clip: its name and the target's tracks."""

    name: str
    source_index: int
    tracks: list[Track] = field(default_factory=list)
    bones: list[str] = field(default_factory=list)  # target keys that got a rotation track
    folded: dict[str, list[str]] = field(
        default_factory=dict
    )  # target key -> source keys folded in
    floor: dict = field(default_factory=dict)  # lowest foot heights (see _floor)
    worlds: tuple = ()  # what the report measures: source motion, target locals and root


@dataclass
class Retarget:
    source: Rig
    target: Rig
    results: list[Result]
    scale: float
    notes: list[str] = field(default_factory=list)  # one line per correction (stderr)
    refs: tuple = ()  # (source, target) prepare.Reference
    report: dict = field(default_factory=dict)  # report.build


def _float32_times(t: np.ndarray) -> np.ndarray:
    """Key times as stored (float32), strictly increasing: evaluated at exactly those."""
    t32 = np.unique(np.asarray(t, dtype=np.float32))
    return t32.astype(np.float64)


def hips_ratio(source: Rig, target: Rig, ref_s: Reference, ref_t: Reference, scale: bool):
    """(ratio, note): the target's hips height above its feet over the source's, in their
    T-poses (a BVH root at its rest origin, a VRMA without hips translation: still a height);
    without feet, the rest hips heights; 1 when neither is known (said in the note)."""
    if not scale:
        return 1.0, None
    hs, ht = ref_s.hips_height, ref_t.hips_height
    if hs and ht:
        return ht / hs, None
    try:
        ys = float(source.rest_world[source.bones[source.root], 1, 3])
        yt = float(target.rest_world[target.bones[target.root], 1, 3])
    except KeyError:
        ys = yt = 0.0
    if abs(ys) > 1e-9 and np.isfinite(ys) and np.isfinite(yt) and yt / ys > 0:
        return yt / ys, None
    return 1.0, "hips height unknown (no feet mapped): hips translation not scaled"


def _times(clip: SourceClip, fps: float | None) -> np.ndarray:
    keyed = clip.times
    if not len(keyed):
        return keyed
    if fps is None:
        return _float32_times(keyed)
    lo, hi = float(keyed[0]), float(keyed[-1])
    if (hi - lo) * fps + 1 > MAX_KEYS:
        raise UsageError(f"--fps {fps:g} over {hi - lo:g} s is more than {MAX_KEYS:,} keys")
    return _float32_times(fps_times(lo, hi, fps))


def retarget_clip(
    source: Rig,
    target: Rig,
    clip: SourceClip,
    *,
    ratio: float,
    fps: float | None = None,
    refs: tuple[Reference, Reference] | None = None,
    grid: Callable[[SourceClip], np.ndarray] | None = None,
) -> Result:
    from .transfer import (
        frame_rotation,
        source_motion,
        target_rotations,
    )

    ref_s, ref_t = (
        refs if refs is not None else (reference(source, "source"), reference(target, "target"))
    )
    res = Result(clip.name, clip.index)
    # grid: a callable from the source's key times to evenly spaced frame times (a BVH OUT)
    t = grid(clip) if grid is not None else _times(clip, fps)
    if len(t) * max(len(source.names), len(target.names)) > MAX_KEYS:
        raise UsageError(
            f"{clip.name!r}: {len(t):,} keys x {len(target.names)} nodes is more than the limit "
            f"of {MAX_KEYS:,} transforms"
        )
    if not clip.rotation and clip.translation is None:
        drives = ", ".join(clip.animated[:8]) + (", …" if len(clip.animated) > 8 else "")
        raise AssetError(
            f"animation {clip.name!r} drives no mapped bone"
            + (f" (it drives {drives})" if drives else " (it has no channels)"),
            "",
            source.path,
        )
    step = fps is None and clip.step and grid is None
    motion = source_motion(source, clip, t) if len(t) else None
    local = target_rotations(source, target, ref_s, ref_t, motion) if motion is not None else {}
    key_of = {n: k for k, n in target.bones.items()}
    plan = fold_plan(list(source.bones), list(target.bones), target.parent_of)
    src_of = {target.bones[k]: source.bones[k] for k in source.bones if k in target.bones}
    stop = {n: _driven_parent(target, n, local, src_of) for n in local}
    keyed_at: dict[int, np.ndarray] = {}  # source node -> which of t it is keyed at
    order = {n: i for i, n in enumerate(target.bones.values())}
    for n in sorted(local, key=order.__getitem__):
        q = local[n]  # unit, each key on the side of the one before
        keep = _keys(source, clip, src_of[n], stop[n], t, fps if grid is None else 1, keyed_at)
        if not keep.any():  # a still source chain: one key where it departs from rest
            if quat_angle(q[:1], rest_trs(target, n)[1][None])[0] < 1e-7:
                continue
            keep[0] = True
        kt, kq = (t, q) if keep.all() else (t[keep], q[keep])
        res.tracks.append(Track(n, "rotation", kt, kq, "STEP" if step else "LINEAR"))
        b = key_of[n]
        res.bones.append(b)
        src = [k for k in plan.get(b, []) if k in clip.rotation]
        if src and src != [b]:
            res.folded[b] = src
    root = target.bones.get(target.root)
    root_t = None
    if clip.translation is not None and root is not None and source.root in source.bones:
        x = clip.translation.sample(t)
        ms = source.parent_world(source.bones[source.root])
        world = x @ ms[:3, :3].T + ms[:3, 3] + ref_s.frame.axes[1] * ref_s.drop
        qm = quat_to_matrix(frame_rotation(ref_s, ref_t))
        world = (world @ qm.T) * ratio - ref_t.frame.axes[1] * ref_t.drop
        inv = np.linalg.inv(target.parent_world(root))
        root_t = world @ inv[:3, :3].T + inv[:3, 3]
    if motion is not None and source.humanoid and target.humanoid:
        res.floor = _floor(source, target, ref_s, ref_t, motion, local, root, root_t, ratio)
    lift = res.floor.get("lift", 0.0)
    if lift > 0 and root is not None:
        up = ref_t.frame.axes[1] * lift
        if root_t is None:
            root_t = np.repeat(rest_trs(target, root)[0][None], len(t), axis=0)
        inv = np.linalg.inv(target.parent_world(root))
        root_t = root_t + up @ inv[:3, :3].T
    if root_t is not None and root is not None:
        interp = "STEP" if step else "LINEAR"
        res.tracks.insert(0, Track(root, "translation", t, root_t, interp))
    if not res.tracks:
        raise AssetError(f"animation {clip.name!r} drives no bone the target has", "", source.path)
    res.worlds = (motion, local, root, root_t)
    return res


def _driven_parent(target: Rig, n: int, local: dict, src_of: dict) -> int:
    """The source node of the nearest driven ancestor of target node ``n`` (-1: none)."""
    p = int(target.parents[n])
    while p >= 0:
        if p in local:
            return src_of[p]
        p = int(target.parents[p])
    return -1


def _keys(
    source: Rig, clip: SourceClip, node: int, stop: int, t: np.ndarray, fps, keyed_at: dict
) -> np.ndarray:
    """Which of the times ``t`` a target bone is keyed at: the keys of the source joints from
    its own up to (not including) ``stop``, the source joint of its driven target parent — its
    local rotation depends on nothing else, and between those keys it turns as they do — or
    every time of an --fps grid. ``keyed_at`` keeps each joint's keys as found (chains share
    joints)."""
    if fps is not None:
        return np.ones(len(t), dtype=bool)
    chain: list[int] = []
    p = node
    while p >= 0 and p != stop and len(chain) <= len(source.parents):
        chain.append(p)
        p = int(source.parents[p])
    masks = []
    for c in chain:
        if c in clip.node_times:
            if c not in keyed_at:
                keys = clip.node_times[c]
                same = keys is clip.times and fps is None and len(t) == len(keys)
                keyed_at[c] = (
                    np.ones(len(t), dtype=bool) if same else _members(t, _float32_times(keys))
                )
            masks.append(keyed_at[c])
    if not masks:
        return np.zeros(len(t), dtype=bool)
    return np.logical_or.reduce(masks)  # a new array: the caller may set keys in it


def _members(t: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """``np.isin(t, keys)`` for sorted, unique ``t``: a binary search per key."""
    if len(keys) == len(t) and np.array_equal(keys, t):  # keyed at every time (the usual clip)
        return np.ones(len(t), dtype=bool)
    out = np.zeros(len(t), dtype=bool)
    at = np.searchsorted(t, keys)
    inside = at < len(t)
    at = at[inside]
    out[at[t[at] == keys[inside]]] = True
    return out


def _floor(source, target, ref_s, ref_t, motion, local, root, root_t, ratio) -> dict:
    """Lowest foot height over the clip, source (in target units) and target (as written, after
    the lift), and how far the target's hips are lifted so its feet sink no lower than the
    source's."""
    from ...model.humanoid.frame import feet
    from .transfer import target_worlds

    fs, ft = feet(source.bones), feet(target.bones)
    if not (fs and ft and motion.frames):
        return {}
    sw = motion.positions(fs)
    tw = target_worlds(target, local, root, root_t, motion.frames, set(ft))
    if not all(n in sw.col for n in fs) or not all(n in tw.col for n in ft):
        return {}
    src_low = float((sw.pos[:, [sw.col[n] for n in fs]] @ ref_s.frame.axes[1]).min()) * ratio
    tgt_low = float((tw.pos[:, [tw.col[n] for n in ft]] @ ref_t.frame.axes[1]).min())
    size = ref_t.hips_height or target.extent
    lift = src_low - tgt_low if src_low - tgt_low > LIFT_TOL * size else 0.0
    return {"source": src_low, "target": tgt_low + lift, "lift": lift}  # as written: lifted


def run_retarget(
    source_path: str,
    target_path: str,
    *,
    animations: tuple[str, ...] = (),
    source_map: str | None = None,
    target_map: str | None = None,
    hips_scale: bool = True,
    fps: float | None = None,
    allow_outside: bool = False,
    grid: Callable[[SourceClip], np.ndarray] | None = None,
) -> Retarget:
    """Read both rigs and retarget the source's clips (all, or ``animations``) onto the target."""
    source = open_rig(source_path, map_file=source_map, allow_outside=allow_outside, role="source")
    target = open_rig(target_path, map_file=target_map, allow_outside=allow_outside, role="target")
    if not (source.humanoid and target.humanoid):
        pair_free(source, target)
    refs = (reference(source, "source"), reference(target, "target"))
    ratio, note = hips_ratio(source, target, *refs, hips_scale)
    results = [
        retarget_clip(source, target, c, ratio=ratio, fps=fps, refs=refs, grid=grid)
        for c in clips(source, animations)
    ]
    notes = refs[0].notes + refs[1].notes + ([note] if note else [])
    lacks = [b for b in target.bones if b not in source.bones] if source.humanoid else []
    if lacks:
        shown = ", ".join(lacks[:5]) + (f", … ({len(lacks)})" if len(lacks) > 5 else "")
        req = [b for b in source.missing if b in target.bones]
        notes.append(
            f"source has no {shown}"
            + (f" (required: {', '.join(req)})" if req else "")
            + ": the target's keep their rest"
        )
    return Retarget(source, target, results, ratio, notes, refs)
