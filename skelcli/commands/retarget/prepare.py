"""Each rig's retarget pose (``model.humanoid.frame``): its character axes, its T-pose reference
rotations, the bind pose when that is the T-pose, the hips height above the feet, and one line
per correction for stderr."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...model.humanoid.frame import (
    SEGMENTS,
    Frame,
    character_frame,
    hips_height,
    pelvis_drop,
    retarget_pose,
)
from ...model.rotations import matrix_to_quat, quat_identity, rigid_quat, rigid_rotation
from .rigs import Rig

# A rig's frame within this of a world axis is that axis (float noise of an export); beyond
# it the rest legs' yaw is the frame, as the retarget is measured (an idle rest turned 5°).
SNAP_DEG = 0.5
# The bind pose replaces the rest when it stands this much closer to the T-pose (mean degrees
# over the measured segments) and the rest is off by more than that.
BIND_BETTER_DEG = 5.0


@dataclass
class Reference:
    """What the retarget measures a rig against."""

    frame: Frame
    rotations: np.ndarray  # (M, 4) T-pose world rotation per node
    positions: np.ndarray  # (M, 3) T-pose world position per node
    hips_height: float | None
    notes: list[str] = field(default_factory=list)
    corrected: dict[str, float] = field(default_factory=dict)  # group -> degrees
    pose: str = "rest"  # rest | bind
    drop: float = 0.0  # the hips joint below its thighs (frame.pelvis_drop): hips translation


def _snap(frame: Frame) -> Frame:
    fwd = frame.axes[2]
    k = int(np.argmax(np.abs([fwd[0], fwd[2]]))) * 2
    axis = np.zeros(3)
    axis[k] = np.sign(fwd[k])
    if np.degrees(np.arccos(np.clip(float(fwd @ axis), -1, 1))) > SNAP_DEG:
        return frame
    up = np.array([0.0, 1.0, 0.0])
    left = np.cross(up, axis)
    return Frame(np.stack([left, up, axis]), frame.facing, frame.from_legs)


def _bind_world(rig: Rig) -> np.ndarray | None:
    """Node world matrices of the bind pose (inverse IBMs, in the space each skin's mesh was
    bound in) where the skins hold every mapped bone that has a T-pose segment; None otherwise."""
    asset = rig.asset
    if asset is None or rig.kind in ("vrma", "bvh"):
        return None
    world = np.array(rig.rest_world, copy=True)
    bound: set[int] = set()
    for s in range(len(asset.doc.json.get("skins") or [])):
        try:
            joints = asset.skin_joints(s)
            ibm = asset.inverse_bind_matrices(s)
            inv = np.linalg.inv(ibm)
        except Exception:  # a broken skin is `check`'s business: the rest pose then serves
            continue
        if not joints:
            continue
        # that space sits where the root-most joint's rest and bind agree (world times IBM)
        depth = rig.depth
        top = min(range(len(joints)), key=lambda j: depth[joints[j]])
        mesh_world = rig.rest_world[joints[top]] @ ibm[top]
        for j, n in enumerate(joints):
            if n not in bound:
                world[n] = mesh_world @ inv[j]
                bound.add(n)
    need = {n for b, n in rig.bones.items() if b in SEGMENTS}
    if not need or not need <= bound or not np.all(np.isfinite(world)):
        return None
    return world


def _first_frame_world(rig: Rig) -> np.ndarray | None:
    """Node world matrices of a BVH's standing pose: a mocap file's zero pose is whatever its
    joint axes make it (a Maya-style skeleton lies along X), its first frame stands. The
    mapped bones take that frame's local transforms; the joints between them keep their zero
    pose (a first frame is often a calibration pose: a neck joint bent 20° there would bend
    the head's whole clip)."""
    asset = rig.asset
    if asset is None or not asset.clips or not asset.clips[0].channels:
        return None
    scene = asset.scene_hierarchy()
    nodes = np.asarray(scene.nodes, dtype=int)
    t0 = np.array([float(asset.clips[0].time_range[0])])
    local = np.array(scene.local(t0, 0)[0], dtype=float)
    rest = np.array(scene.local()[0], dtype=float)
    mapped = set(rig.bones.values())
    keep = np.array([int(n) not in mapped for n in nodes])
    local[keep] = rest[keep]
    from .rigs import world_of

    parents = np.array([int(rig.parents[n]) for n in nodes])
    flat = {int(n): i for i, n in enumerate(nodes)}
    par = np.array([flat.get(p, -1) for p in parents])
    world = np.array(rig.rest_world, copy=True)
    world[nodes] = world_of(par, local)
    return world if np.all(np.isfinite(world)) else None


def _same_positions(world: np.ndarray, rig: Rig) -> bool:
    """Whether every joint of ``world`` stands where the rest has it (1e-5 of the rig's size:
    its segments then point within a few hundredths of a degree the same way, far inside
    ``BIND_BETTER_DEG``)."""
    d = np.abs(world[:, :3, 3] - rig.rest_world[:, :3, 3])
    return bool(d.max(initial=0.0) <= 1e-5 * rig.extent)


def _mean_dev(pose) -> float:
    return float(np.mean(list(pose.deviation.values()))) if pose.deviation else 0.0


def _measure(rig: Rig, world: np.ndarray, default_fwd, tol):
    pos = world[:, :3, 3]
    frame = _snap(character_frame(rig.bones, pos, default_fwd))
    rot = rig.rest_rot if world is rig.rest_world else rigid_quat(world[:, :3, :3])
    pose = retarget_pose(rig.bones, rig.parents, rot, pos, frame, tol)
    return frame, pose


def reference(rig: Rig, role: str, *, correct: bool = True) -> Reference:
    """The rig's reference (see module doc); ``correct=False``: the rest as it is."""
    n = len(rig.names)
    if not rig.humanoid or not n:  # free keys: no body to measure, the rest is the reference
        rot = (
            matrix_to_quat(rigid_rotation(rig.rest_world[:, :3, :3])) if n else quat_identity((0,))
        )
        ident = Frame(np.eye(3), "+Z", False)
        return Reference(ident, rot, rig.rest_world[:, :3, 3], None)
    default_fwd = (0, 0, -1) if rig.kind == "vrm0" else (0, 0, 1)
    tol: dict[str, float] | None = None if correct else {}
    frame, pose = _measure(rig, rig.rest_world, default_fwd, tol)
    used = "rest"
    bind = None
    if correct and _mean_dev(pose) > BIND_BETTER_DEG:
        bind = _first_frame_world(rig) if rig.kind == "bvh" else _bind_world(rig)
    if bind is not None and _same_positions(bind, rig):
        bind = None  # bound at rest: the same pose, measured already
    if bind is not None:
        _, bpose = _measure(rig, bind, default_fwd, {})
        common = set(pose.deviation) & set(bpose.deviation)
        if common:
            rest_dev = float(np.mean([pose.deviation[b] for b in common]))
            bind_dev = float(np.mean([bpose.deviation[b] for b in common]))
            if rest_dev > BIND_BETTER_DEG and bind_dev + BIND_BETTER_DEG < rest_dev:
                frame, pose = _measure(rig, bind, default_fwd, tol)
                used = "bind"
    notes = []
    if used == "bind" and rig.kind == "bvh":
        notes.append(f"{role} zero pose is not standing, its first frame is: measuring that")
    elif used == "bind":
        notes.append(f"{role} rest is not a T-pose, its bind pose (inverse IBMs) is: using it")
    label = "rest" if used == "rest" else "first frame" if rig.kind == "bvh" else "bind pose"
    notes += pose.lines(f"{role} {label}")
    if frame.facing != "+Z":
        notes.append(f"{role} faces {frame.facing}: turned")
    height = hips_height(rig.bones, pose.positions, frame)
    return Reference(
        frame,
        pose.rotations,
        pose.positions,
        height,
        notes,
        {g: v[0] for g, v in pose.corrected.items()},
        used,
        pelvis_drop(rig.bones, pose.positions, frame),
    )
