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

from dataclasses import dataclass, field

import numpy as np

from ...errors import AssetError, UsageError
from ...limits import MAX_MATRICES as MAX_KEYS
from ...model.retarget import denormalize, fold_plan, fps_times, normalize
from ...model.rotations import quat_identity, quat_mul
from .rigs import Rig, SourceClip, clips, open_rig, pair_free

FLIP = np.array([0.0, 1.0, 0.0, 0.0])  # 180° about +Y: VRM 0.x faces -Z, VRM 1.0 +Z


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


@dataclass
class Retarget:
    source: Rig
    target: Rig
    results: list[Result]
    scale: float


def _float32_times(t: np.ndarray) -> np.ndarray:
    """Key times as stored (float32), strictly increasing: evaluated at exactly those."""
    t32 = np.unique(np.asarray(t, dtype=np.float32))
    return t32.astype(np.float64)


def _continuous(q: np.ndarray) -> np.ndarray:
    """Same rotations, each key on the side of the previous one (no sign flips between keys)."""
    q = q.copy()
    if len(q) > 1:
        s = np.sign(np.sum(q[1:] * q[:-1], axis=-1))
        s[s == 0] = 1
        q[1:] *= np.cumprod(s)[:, None]
    return q


def hips_ratio(source: Rig, target: Rig, scale: bool) -> float:
    if not scale:
        return 1.0
    hs = float(source.rest_world[source.bones[source.root], 1, 3])
    ht = float(target.rest_world[target.bones[target.root], 1, 3])
    if not (np.isfinite(hs) and abs(hs) > 1e-9 and np.isfinite(ht)):
        raise UsageError(
            f"{source.path}: the source's rest hips height is {hs:g}: the hips translation "
            "cannot be scaled by it (use --no-hips-scale)"
        )
    return ht / hs


def retarget_clip(
    source: Rig, target: Rig, clip: SourceClip, *, ratio: float, fps: float | None = None
) -> Result:
    flip = (source.kind == "vrm0") != (target.kind == "vrm0")
    plan = fold_plan(list(source.bones), list(target.bones), target.parent_of)
    res = Result(clip.name, clip.index)
    grid = None
    if fps is not None:
        keyed = [s.times for s in clip.rotation.values()] + (
            [clip.translation.times] if clip.translation else []
        )
        if keyed:
            lo = min(float(t[0]) for t in keyed)
            hi = max(float(t[-1]) for t in keyed)
            if (hi - lo) * fps + 1 > MAX_KEYS:
                raise UsageError(f"--fps {fps:g} over {hi - lo:g} s is more than {MAX_KEYS:,} keys")
            grid = _float32_times(fps_times(lo, hi, fps))
    for b in target.bones:
        src = [s for s in plan.get(b, []) if s in clip.rotation]
        if not src:
            continue
        samplers = [clip.rotation[s] for s in src]
        t = (
            grid
            if grid is not None
            else _float32_times(np.concatenate([s.times for s in samplers]))
        )
        n = quat_identity((len(t),))
        for s, smp in zip(src, samplers):
            q = smp.sample(t, rotation=True)
            node = source.bones[s]
            n = quat_mul(n, normalize(source.world_rot(node), source.parent_world_rot(s), q))
        if flip:
            n = quat_mul(quat_mul(FLIP, n), FLIP * np.array([-1, -1, -1, 1.0]))
        node = target.bones[b]
        q = denormalize(target.world_rot(node), target.parent_world_rot(b), n)
        q = _continuous(q / np.linalg.norm(q, axis=-1, keepdims=True))
        step = grid is None and all(smp.interpolation == "STEP" for smp in samplers)
        res.tracks.append(Track(node, "rotation", t, q, "STEP" if step else "LINEAR"))
        res.bones.append(b)
        if src != [b]:
            res.folded[b] = src
    if clip.translation is not None and target.root in target.bones:
        smp = clip.translation
        t = grid if grid is not None else _float32_times(smp.times)
        x = smp.sample(t)
        ms = source.parent_world(source.bones[source.root])
        world = x @ ms[:3, :3].T + ms[:3, 3]
        if flip:
            world = world * np.array([-1.0, 1.0, -1.0])
        inv = np.linalg.inv(target.parent_world(target.bones[target.root]))
        local = (world * ratio) @ inv[:3, :3].T + inv[:3, 3]
        interp = "STEP" if grid is None and smp.interpolation == "STEP" else "LINEAR"
        res.tracks.insert(0, Track(target.bones[target.root], "translation", t, local, interp))
    if not res.tracks:
        drives = ", ".join(clip.animated[:8]) + (", …" if len(clip.animated) > 8 else "")
        raise AssetError(
            f"animation {clip.name!r} drives no mapped bone"
            + (f" (it drives {drives})" if drives else " (it has no channels)"),
            "",
            source.path,
        )
    return res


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
) -> Retarget:
    """Read both rigs and retarget the source's clips (all, or ``animations``) onto the target."""
    source = open_rig(source_path, map_file=source_map, allow_outside=allow_outside, role="source")
    target = open_rig(target_path, map_file=target_map, allow_outside=allow_outside, role="target")
    if not (source.humanoid and target.humanoid):
        pair_free(source, target)
    ratio = hips_ratio(source, target, hips_scale)
    results = [
        retarget_clip(source, target, c, ratio=ratio, fps=fps) for c in clips(source, animations)
    ]
    return Retarget(source, target, results, ratio)
