"""Humanoid pose retargeting between rigs with different rest rotations (pure numpy core).

Follows the VRMC_vrm_animation-1.0 note *how_to_transform_human_pose.md*: a pose is
carried through the intermediate *NormalizedLocalRotation* (the pose as seen on a
model whose rest rotations are all identity, three-vrm's normalized humanoid).

With ``W`` the bone node's rest *world* rotation and ``L`` its rest *local* rotation
(so ``W * L^-1 = P``, the rest world rotation of the node's parent)::

    source -> normalized:  N = W_a * L_a^-1 * local_a * W_a^-1 = P_a * local_a * W_a^-1
    normalized -> target:  local_b = L_b * W_b^-1 * N * W_b    = P_b^-1 * N * W_b

Quaternions are glTF ``(x, y, z, w)``.  Bones are addressed by humanoid bone name
(VRM 1.0 names such as ``"hips"``, ``"leftUpperArm"``); ``parent_of`` is the humanoid
parent table (bone -> parent bone, ``None`` for ``hips``).

Assumptions: nodes between a humanoid bone and its humanoid parent (non-humanoid
intermediates) keep their rest transform in the source clip, and humanoid
ancestry agrees with node ancestry, as VRM requires.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from skelcli.model.rotations import (
    matrix_to_quat,
    quat_conj,
    quat_identity,
    quat_mul,
    quat_normalize,
    rigid_rotation,
    slerp,
)

__all__ = [
    "HumanoidRest",
    "denormalize",
    "fold_plan",
    "fps_times",
    "hips_scale",
    "humanoid_rest",
    "normalize",
    "resample_tracks",
    "retarget_hips_translation",
    "retarget_rotations",
    "retarget_tracks",
    "sample_linear",
    "sample_quat",
    "union_times",
]

Track = tuple[np.ndarray, np.ndarray]  # (times (K,), values (K, 4) or (K, 3))


@dataclass(frozen=True)
class HumanoidRest:
    """Rest (T-pose) rotations of one rig's humanoid bones, one row per bone in ``bones``.

    ``world_rot[b]`` is the rest world rotation of bone ``b``'s node;
    ``parent_world_rot[b]`` that of the node's *actual* parent node (identity for a
    scene root) -- not of the humanoid parent, so static non-humanoid nodes in
    between are accounted for.
    """

    bones: tuple[str, ...]
    world_rot: np.ndarray
    parent_world_rot: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.bones)
        if len(set(self.bones)) != n:
            raise ValueError("duplicate humanoid bone names")
        for name in ("world_rot", "parent_world_rot"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n, 4):
                raise ValueError(f"{name} must have shape ({n}, 4), got {a.shape}")
            object.__setattr__(self, name, quat_normalize(a))

    def index(self) -> dict[str, int]:
        """Bone name -> row."""
        return {b: i for i, b in enumerate(self.bones)}

    @property
    def local_rot(self) -> np.ndarray:
        """Rest local rotations ``L = P^-1 * W``."""
        return quat_mul(quat_conj(self.parent_world_rot), self.world_rot)


def humanoid_rest(
    bones: Mapping[str, int], parents: Sequence[int], rest_world: np.ndarray
) -> HumanoidRest:
    """HumanoidRest from node rest world matrices ``(M, 4, 4)`` and node parents (-1: scene root).

    ``bones`` maps humanoid bone name -> node index.  Rotations are the polar (rigid)
    part of the world matrices, so scaled ancestors do not skew them.
    """
    w = np.asarray(rest_world, dtype=float)
    names = tuple(bones)
    nodes = [int(bones[b]) for b in names]
    if w.ndim != 3 or w.shape[1:] != (4, 4) or any(not 0 <= i < len(w) for i in nodes):
        raise ValueError("rest_world must be (M, 4, 4) and bone nodes index it")
    rot = matrix_to_quat(rigid_rotation(w[:, :3, :3]))
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    par = [rot[parents[i]] if parents[i] >= 0 else ident for i in nodes]
    return HumanoidRest(names, rot[nodes].reshape(-1, 4), np.array(par).reshape(-1, 4))


def normalize(
    rest_world_rot: np.ndarray, rest_parent_world_rot: np.ndarray, local_rot: np.ndarray
) -> np.ndarray:
    """Source local rotations ``(..., B, 4)`` -> normalized local rotations.

    ``N = P * local * W^-1`` with ``W`` the rest world rotation ``(B, 4)`` and ``P`` the
    parent's rest world rotation ``(B, 4)``; the spec writes it
    ``W * L^-1 * local * W^-1`` (C#: ``InitialGlobalRotation * Inverse(InitialLocalRotation)
    * localRotation * Inverse(InitialGlobalRotation)``), and ``W * L^-1 = P``.
    The rest pose maps to identity.
    """
    return quat_mul(quat_mul(rest_parent_world_rot, local_rot), quat_conj(rest_world_rot))


def denormalize(
    rest_world_rot: np.ndarray, rest_parent_world_rot: np.ndarray, normalized_rot: np.ndarray
) -> np.ndarray:
    """Normalized local rotations ``(..., B, 4)`` -> the target's local rotations.

    ``local = P^-1 * N * W`` (spec: ``L * W^-1 * N * W``), the inverse of normalize().
    """
    return quat_mul(quat_mul(quat_conj(rest_parent_world_rot), normalized_rot), rest_world_rot)


def _chain(bone: str, parent_of: Mapping[str, str | None]) -> list[str]:
    """``bone`` and its humanoid ancestors, bottom-up."""
    out, seen = [], set()
    b: str | None = bone
    while b is not None:
        if b in seen:
            raise ValueError(f"humanoid parent table has a cycle through {b!r}")
        if b not in parent_of:
            raise ValueError(f"bone {b!r} is missing from the humanoid parent table")
        seen.add(b)
        out.append(b)
        b = parent_of[b]
    return out


def fold_plan(
    source_bones: Sequence[str], target_bones: Sequence[str], parent_of: Mapping[str, str | None]
) -> dict[str, list[str]]:
    """For each target bone, the source bones whose normalized rotations it receives, top-down.

    The spec: *"If the destination model has few bones, it is recommended to apply the
    rotation of the target bone to all child bones that would otherwise be affected by
    the rotation of the target bone"* (upperChest missing -> neck and both shoulders
    get ``upperChest * own``).  So a target bone takes the source bones on its humanoid
    chain strictly below its nearest target ancestor, itself included.  Bones the
    source lacks contribute nothing (*"apply only the bones contained in the source"*):
    an empty list means the bone stays at the target's rest.
    """
    src, tgt = set(source_bones), set(target_bones)
    for b in src:
        _chain(b, parent_of)  # validate: every source bone is in the table
    plan: dict[str, list[str]] = {}
    for b in target_bones:
        path = []
        for a in _chain(b, parent_of):
            if a != b and a in tgt:
                break
            path.append(a)
        plan[b] = [a for a in reversed(path) if a in src]
    return plan


def retarget_rotations(
    source: HumanoidRest,
    target: HumanoidRest,
    parent_of: Mapping[str, str | None],
    source_local: np.ndarray,
) -> np.ndarray:
    """Source local rotations ``(..., Bs, 4)`` (rows as ``source.bones``) -> target ``(..., Bt, 4)``.

    Source bones without animation should carry their rest local rotation (normalized
    identity).  Folding and missing bones as in fold_plan().
    """
    q = np.asarray(source_local, dtype=float)
    if q.shape[-2:] != (len(source.bones), 4):
        raise ValueError(f"source_local must end in ({len(source.bones)}, 4), got {q.shape}")
    n_src = normalize(source.world_rot, source.parent_world_rot, q)
    si = source.index()
    plan = fold_plan(source.bones, target.bones, parent_of)
    n_tgt = quat_identity((*q.shape[:-2], len(target.bones)))
    for t, b in enumerate(target.bones):
        for s in plan[b]:
            # top-down product: the folded ancestor's rotation applies before the bone's own
            n_tgt[..., t, :] = quat_mul(n_tgt[..., t, :], n_src[..., si[s], :])
    return denormalize(target.world_rot, target.parent_world_rot, n_tgt)


def hips_scale(
    source_hips_world: np.ndarray,
    target_hips_world: np.ndarray,
    *,
    scale: bool = True,
    up_axis: int = 1,
) -> float:
    """``target hips height / source hips height`` at rest (glTF is Y-up); 1.0 with ``scale=False``."""
    if not scale:
        return 1.0
    hs = float(np.asarray(source_hips_world, dtype=float)[up_axis])
    ht = float(np.asarray(target_hips_world, dtype=float)[up_axis])
    if not (np.isfinite(hs) and np.isfinite(ht)) or abs(hs) < 1e-9:
        raise ValueError(f"cannot scale hips translation: source rest hips height is {hs!r}")
    return ht / hs


def retarget_hips_translation(
    source_local: np.ndarray,
    source_parent_world: np.ndarray,
    target_parent_world: np.ndarray,
    scale: float = 1.0,
) -> np.ndarray:
    """Source hips local translations ``(..., 3)`` -> target hips local translations.

    World through the source hips parent's rest world matrix ``(4, 4)`` (as three-vrm's
    VRMA loader does), scaled about the origin by ``scale`` (see hips_scale), then local
    through the inverse of the target hips parent's rest world matrix.
    """
    t = np.asarray(source_local, dtype=float)
    ms = np.asarray(source_parent_world, dtype=float)
    mt = np.asarray(target_parent_world, dtype=float)
    world = t @ ms[:3, :3].T + ms[:3, 3]
    world = world * float(scale)
    inv = np.linalg.inv(mt)
    return world @ inv[:3, :3].T + inv[:3, 3]


def union_times(times: Sequence[np.ndarray]) -> np.ndarray:
    """Sorted union of key times (exact duplicates merged)."""
    ts = [np.asarray(t, dtype=float).ravel() for t in times]
    return np.unique(np.concatenate(ts)) if ts else np.zeros(0)


def fps_times(start: float, end: float, fps: float) -> np.ndarray:
    """Times ``start, start + 1/fps, ...`` up to and including ``end`` (end always present)."""
    if not (fps > 0 and np.isfinite(fps)) or not end >= start:
        raise ValueError(f"bad resampling range [{start}, {end}] at {fps} fps")
    n = int(np.floor((end - start) * fps + 1e-9))
    t = start + np.arange(n + 1) / fps
    return t if np.isclose(t[-1], end, rtol=0, atol=1e-9) else np.append(t, end)


def _segments(times: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size == 0 or np.any(np.diff(times) <= 0):
        raise ValueError("key times must be a non-empty strictly increasing 1-D array")
    at = np.clip(np.asarray(at, dtype=float), times[0], times[-1])  # clamp like glTF players
    if times.size == 1:
        return np.zeros(at.shape, int), np.zeros(at.shape)
    i = np.clip(np.searchsorted(times, at, side="right") - 1, 0, times.size - 2)
    u = (at - times[i]) / (times[i + 1] - times[i])
    return i, u


def sample_linear(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """LINEAR interpolation of vector keys ``(K, D)`` at times ``at``."""
    v = np.asarray(values, dtype=float)
    i, u = _segments(times, at)
    if v.shape[0] == 1:
        return np.repeat(v, len(i), axis=0)
    return v[i] + u[:, None] * (v[i + 1] - v[i])


def sample_quat(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """LINEAR (slerp) interpolation of quaternion keys ``(K, 4)`` at times ``at``."""
    v = np.asarray(values, dtype=float)
    i, u = _segments(times, at)
    if v.shape[0] == 1:
        return np.repeat(quat_normalize(v), len(i), axis=0)
    return slerp(v[i], v[i + 1], u)


def resample_tracks(
    tracks: Sequence[Track],
    at: np.ndarray | None = None,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Sample quaternion tracks at common times: ``at`` or, when None, the union of their keys."""
    t = union_times([tr[0] for tr in tracks]) if at is None else np.asarray(at, dtype=float)
    return t, [sample_quat(tr[0], tr[1], t) for tr in tracks]


def retarget_tracks(
    source: HumanoidRest,
    target: HumanoidRest,
    parent_of: Mapping[str, str | None],
    tracks: Mapping[str, Track],
    *,
    fps: float | None = None,
) -> dict[str, Track]:
    """Per-bone source rotation tracks (bone -> (times, quats)) -> target rotation tracks.

    Each target bone is keyed at the source key times of the bones it receives (their
    union when several fold into it), or on an ``fps`` grid over the whole clip.  Values
    are exact at those times; between keys the output is meant to be played LINEAR.
    For a one-to-one bone that is exact everywhere (normalize/denormalize are fixed
    left/right rotations, which commute with slerp); a folded product is exact only
    at its keys.  Target bones that receive no animated source bone get no track
    (they stay at rest).
    """
    si = source.index()
    unknown = sorted(set(tracks) - set(si))
    if unknown:
        raise ValueError(f"tracks for bones the source rest data lacks: {', '.join(unknown)}")
    grid = None
    if fps is not None and tracks:
        ts = union_times([tr[0] for tr in tracks.values()])
        grid = fps_times(float(ts[0]), float(ts[-1]), fps)
    ti = target.index()
    plan = fold_plan(source.bones, target.bones, parent_of)
    out: dict[str, Track] = {}
    for b in target.bones:
        animated = [s for s in plan[b] if s in tracks]
        if not animated:
            continue
        t = grid if grid is not None else union_times([tracks[s][0] for s in animated])
        n = quat_identity((len(t),))
        for s in animated:  # un-animated contributors sit at rest: normalized identity
            q = sample_quat(tracks[s][0], tracks[s][1], t)
            n = quat_mul(n, normalize(source.world_rot[si[s]], source.parent_world_rot[si[s]], q))
        out[b] = (t, denormalize(target.world_rot[ti[b]], target.parent_world_rot[ti[b]], n))
    return out
