"""World-space transfer of one clip between two prepared rigs (``prepare.Reference``).

Per mapped source bone ``b`` at times ``t``: its world rotation ``R_s(b, t)`` (FK of the whole
source, so animated joints between mapped bones count; a VRMA is read as three-vrm reads it, each
bone relative to its humanoid parent) and its turn from the T-pose ``G(b, t) = R_s · T_s(b)⁻¹``.
The target bone gets the same turn in its own frame: ``R_t(b, t) = Q · G · Q⁻¹ · T_t(b)`` with
``Q`` the rotation from the source's character axes to the target's. Target nodes without a source
bone keep their rest local rotation; a mapped bone's local rotation is its parent's world
rotation inverted times its own (one top-down pass). On two T-posed rigs whose in-between joints
stay at rest this is VRMC_vrm_animation's normalize/denormalize exactly; with the spec's folding:
a bone the target lacks turns its children, whose world rotations carry it.
"""

from __future__ import annotations

import numpy as np

from ...model.humanoid.frame import depth_order
from ...model.retarget import normalize
from ...model.rotations import (
    matrix_to_quat,
    quat_conj,
    quat_identity,
    quat_mul,
    rigid_quat,
)
from .prepare import Reference
from .rigs import Rig

Quats = dict[str, np.ndarray]


def source_worlds(
    rig: Rig, clip_index: int, times: np.ndarray
) -> tuple[np.ndarray, dict[int, int]]:
    """World matrices ``(F, N, 4, 4)`` of the source's scene at ``times`` and node -> column."""
    assert rig.asset is not None  # every rig is read through the loader
    sk = rig.asset.scene_hierarchy()
    w = sk.world(times, clip_index)
    return w, {int(n): i for i, n in enumerate(sk.nodes)}


def source_rotations(
    rig: Rig, world: np.ndarray | None, col: dict[int, int], clip, times: np.ndarray
) -> Quats:
    """``R_s(b, t)`` per mapped bone key."""
    out: Quats = {}
    if rig.kind == "vrma":  # three-vrm: local rotations relative to the humanoid parent bone
        rest = {k: rig.world_rot(n) for k, n in rig.bones.items()}
        for key in _top_down(rig):
            smp = clip.rotation.get(key)
            q = smp.sample(times, rotation=True) if smp is not None else None
            par = rig.parent_world_rot(key)
            nrm = normalize(rest[key], par, q) if q is not None else quat_identity((len(times),))
            up = _mapped_parent(rig, key)
            base = (
                quat_mul(out[up], quat_conj(rest[up])[None])
                if up is not None
                else quat_identity((len(times),))
            )
            out[key] = quat_mul(quat_mul(base, nrm), rest[key][None])
        return out
    keys = [k for k, n in rig.bones.items() if world is not None and n in col]
    if keys and world is not None:
        q = rigid_quat(world[:, [col[rig.bones[k]] for k in keys], :3, :3])
        out.update({k: q[:, i] for i, k in enumerate(keys)})
    return out


def _mapped_parent(rig: Rig, key: str) -> str | None:
    p = rig.parent_of.get(key)
    while p is not None and p not in rig.bones:
        p = rig.parent_of.get(p)
    return p


def _top_down(rig: Rig) -> list[str]:
    order = {n: i for i, n in enumerate(depth_order(rig.parents))}
    return sorted(rig.bones, key=lambda k: order[rig.bones[k]])


def frame_rotation(ref_s: Reference, ref_t: Reference) -> np.ndarray:
    """``Q``: source world directions -> target world directions, through character axes."""
    return matrix_to_quat(ref_t.frame.axes.T @ ref_s.frame.axes)


def target_rotations(
    source: Rig,
    target: Rig,
    ref_s: Reference,
    ref_t: Reference,
    r_s: Quats,
    frames: int,
) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
    """(driven node -> local rotations (F, 4), every computed node -> world rotations)."""
    q = frame_rotation(ref_s, ref_t)
    qc = quat_conj(q)
    keys = [k for k in r_s if k in target.bones]
    nodes = [target.bones[k] for k in keys]
    driven: dict[int, np.ndarray] = {}
    if keys:  # every bone at once: (F, K, 4)
        rs = np.stack([r_s[k] for k in keys], axis=1)
        g = quat_mul(rs, quat_conj(ref_s.rotations[[source.bones[k] for k in keys]])[None])
        rt = quat_mul(quat_mul(quat_mul(q, g), qc), ref_t.rotations[nodes][None])
        driven = {n: rt[:, i] for i, n in enumerate(nodes)}
    need: set[int] = set()
    for n in driven:
        p = n
        while p >= 0 and p not in need:
            need.add(p)
            p = int(target.parents[p])
    rest = rigid_quat(target.rest_world[:, :3, :3])
    world: dict[int, np.ndarray] = {}
    local: dict[int, np.ndarray] = {}
    for n in depth_order(target.parents):
        if n not in need:
            continue
        p = int(target.parents[n])
        pw = world[p] if p >= 0 else None
        if n in driven:
            world[n] = driven[n]
            parent = pw if pw is not None else quat_identity((frames,))
            local[n] = quat_mul(quat_conj(parent), driven[n])
        elif pw is None:
            world[n] = np.repeat(rest[n][None], frames, axis=0)
        else:
            lr = quat_mul(quat_conj(rest[p]), rest[n])
            world[n] = quat_mul(pw, lr[None])
    return local, world


def target_worlds(
    target: Rig,
    local_rot: dict[int, np.ndarray],
    root: int | None,
    root_t: np.ndarray | None,
    frames: int,
    nodes: set[int],
) -> tuple[np.ndarray, dict[int, int]]:
    """World matrices of ``nodes`` and their ancestors under the new rotations (and the root's
    translation): ``(F, K, 4, 4)`` and node -> column."""
    keep: set[int] = set()
    for n in nodes:
        p = n
        while p >= 0 and p not in keep:
            keep.add(p)
            p = int(target.parents[p])
    order = [n for n in depth_order(target.parents) if n in keep]
    col = {n: i for i, n in enumerate(order)}
    w = np.empty((frames, len(order), 4, 4))
    for n in order:
        p = int(target.parents[n])
        pw_rest = target.rest_world[p] if p >= 0 else np.eye(4)
        rest_local = np.linalg.inv(pw_rest) @ target.rest_world[n]
        loc = np.repeat(rest_local[None], frames, axis=0)
        if n in local_rot:
            from ...model.rotations import quat_to_matrix

            s = np.linalg.norm(rest_local[:3, :3], axis=0)
            loc[:, :3, :3] = quat_to_matrix(local_rot[n]) * s[None, None, :]
        if n == root and root_t is not None:
            loc[:, :3, 3] = root_t
        w[:, col[n]] = w[:, col[p]] @ loc if p >= 0 else loc
    return w, col


__all__ = [
    "frame_rotation",
    "source_rotations",
    "source_worlds",
    "target_rotations",
    "target_worlds",
]
