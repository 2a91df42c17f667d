"""`skelcli motion`: the measures of each clip (``motion_report`` → ``MotionReport``).

Every length is a fraction of H, the rest height (the head joint above the lowest foot joint of
the rest pose), every speed in H/s, so the measures hold in any unit. The clip is sampled every
1/fps s over its key span (both ends included) and solved by the model's batched FK; glTF's +Y
is up.

- ``seam.rotation``: the largest angle between a rotation channel's values at the first and the
  last key time; ``seam.position``: the largest joint-position difference between those two
  poses, after the root's horizontal travel is removed (from the hips and the joints below them).
- ``root``: the hips (the humanoid map's; else the rig's top joint): ``travel`` start to end,
  ``drift`` the largest horizontal distance from the start, ``speed`` = travel / duration.
- ``feet``: each side's foot and toes joints. A joint's standing height is the lower of the two
  sides' rest heights of that joint (a BVH's zero pose has the root at the origin, not on its
  feet: there with the root at its height in the clip's first frame). ``penetration``: how far a foot joint goes below its
  standing height; ``float``: how far the foot's lowest joint stays above it at its lowest. A
  joint is in contact over a frame step when it is no higher than its standing height + 0.03 H
  in both frames; the foot skates when it is in contact and each of its joints in contact moves
  horizontally faster than 0.3 H/s (GMD's foot-skating ratio, height-normalised; a heel lifting
  about planted toes turns in place, it does not slide). ``contact`` and ``skate``: the
  fractions of frame steps in which the foot is in contact, skating.
- ``stretch``: the largest |length / rest length − 1| of a humanoid bone to its parent joint (its
  nearest joint ancestor), hips excluded (without a map: every joint below the root); bones
  shorter than 1 % of H at rest are left out (a control joint beside its bone: a ratio of
  noise).
- ``jitter``: the mean third difference of joint positions (H/s³) of the worst joint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...errors import UsageError
from ...limits import MAX_MATRICES
from .contracts import Contract, match

if TYPE_CHECKING:
    from ...model.animation import Clip
    from ...model.loader import Asset, Skeleton

UP = 1  # glTF: +Y up
CONTACT = 0.03  # H: a foot within this of its standing height touches the floor
SKATE_SPEED = 0.3  # H/s: a foot in contact moving faster slides (GMD's 2.5 cm/s at 60 fps, scaled)
SIDES = ("left", "right")
FOOT_BONES = ("Foot", "Toes")
MIN_BONE = 0.01  # H: shorter bones are not measured by stretch
GROUND = 0.1  # H: the other foot this near its standing height: the body stands on the floor
CHUNK = 2048  # frames per FK pass: the locals and worlds of a chunk stay small


@dataclass
class Foot:
    """One side's foot joints (foot, toes) and what they do over the clip."""

    side: str
    flat: list[int]  # indices in the rig
    nodes: list[int]  # glTF nodes
    names: list[str]
    standing: np.ndarray  # (J,) standing height of each joint (model units)
    contact: float = 0.0
    skate: float = 0.0
    penetration: float = 0.0  # H
    float_: float = 0.0  # H
    height: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (F,) lowest joint, H
    speed: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (F-1,) horizontal, H/s
    in_contact: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # (F-1,)
    skating: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # (F-1,)
    slid: float = 0.0  # H: the horizontal distance the foot skates over the clip
    sunk: float = 0.0  # H: penetration while the other foot is on the floor (check's SK805)


@dataclass
class ClipMotion:
    index: int
    name: str | None
    start: float
    duration: float
    times: np.ndarray  # (F,) the sampled times
    seam_rotation: float = 0.0  # degrees
    seam_position: float = 0.0  # H
    seam_joint: str | None = None
    seam_node: int | None = None
    closing_step: float | None = None  # the key step when the end pose is one key short
    root_node: int | None = None
    root_name: str | None = None
    travel: float = 0.0  # H
    speed: float = 0.0  # H/s
    drift: float = 0.0  # H
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (F, 2) hips x, z (H)
    feet: dict[str, Foot] = field(default_factory=dict)
    stretch: float = 0.0
    stretch_joint: str | None = None
    stretch_node: int | None = None
    stretch_length: float = 0.0  # model units: |length − rest length| of that bone
    stretch_ratio: float = 1.0  # length / rest length there
    jitter: float = 0.0  # H/s^3
    jitter_joint: str | None = None
    contract: Contract | None = None
    positions: np.ndarray | None = None  # (F, N, 3) model units, with keep_positions


@dataclass
class MotionReport:
    model: str
    height: float  # H in model units
    unit: str | None  # "m" where the file's units are metres (glTF)
    humanoid: str | None  # the map's source, None where the feet are the rig's lowest joints
    rig: Skeleton
    head: int | None  # flat index of the head joint H is measured to
    fps: float
    clips: list[ClipMotion]
    joints: list[int] = field(default_factory=list)  # glTF nodes measured (seam, jitter)
    bones: list[tuple[int, int]] = field(
        default_factory=list
    )  # (bone, parent joint) nodes: stretch


@dataclass
class MotionRig:
    """The rig the measures are taken on (``motion_rig``): indices are flat, in ``sk``."""

    sk: Skeleton
    joints: np.ndarray  # flat indices of the joints measured (stretch, jitter, seam)
    feet: list[tuple[str, list[int]]]  # (side, flat joints)
    root: int | None
    head: int | None
    bones: list[tuple[int, int]]  # (joint, parent joint) pairs measured by stretch
    source: str | None
    mapped: dict[str, int] = field(default_factory=dict)  # humanoid bone -> flat index


def motion_report(
    asset: Asset,
    *,
    animations: Sequence[int | str] | None = None,
    map_file: str | None = None,
    fps: float = 60.0,
    contracts: tuple[Contract, ...] = (),
    keep_positions: bool = False,
) -> MotionReport:
    """The measures of each clip (``animations``: indices or names; default all)."""
    rig = motion_rig(asset, map_file)
    sk = rig.sk
    rest = sk.world()[0][:, :3, 3]
    height = rest_height(rig, rest)
    clips = list(asset.clips) if animations is None else [asset.animation(a) for a in animations]
    out = []
    for clip in clips:
        cm = measure_clip(asset, rig, rest, height, clip, fps, keep_positions)
        cm.contract = match(contracts, clip.name)
        out.append(cm)
    unit = None if _is_bvh(asset) else "m"  # glTF is in metres; BVH has no unit
    nodes = sk.nodes.tolist()
    return MotionReport(
        asset.path,
        height,
        unit,
        rig.source,
        sk,
        rig.head,
        fps,
        out,
        [nodes[j] for j in rig.joints],
        [(nodes[j], nodes[pj]) for j, pj in rig.bones],
    )


# ------------------------------------------------------------------ the rig
def rest_height(rig: MotionRig, rest: np.ndarray) -> float:
    """H: the head joint (else the highest joint) above the lowest foot joint, at rest; the
    skeleton's extent where that is no height."""
    if not len(rig.joints):
        return 1.0  # no joint, no height: nothing is measured
    low = min((float(rest[j, UP]) for _, js in rig.feet for j in js), default=0.0)
    top = float(rest[rig.head, UP]) if rig.head is not None else float(rest[rig.joints, UP].max())
    height = top - low
    if not height > 1e-9 * max(1.0, abs(top)):
        height = rig.sk.extent() or 1.0
    return height


def motion_rig(asset: Asset, map_file: str | None) -> MotionRig:
    """The hierarchy the humanoid map is made on, its feet, root, head and measured bones: the
    file's map (or ``map_file``), else the automatic one; feet from the rig's lowest joints
    where no map gives any."""
    from ...model.humanoid.resolve import humanoid, rig
    from ...model.humanoid.vrm import read_map

    sk = rig(asset)
    h = sk.hierarchy
    joints = np.flatnonzero(np.asarray(h.joint, dtype=bool))
    if not len(joints):
        joints = np.arange(len(h))
    flat = {int(n): k for k, n in enumerate(h.nodes.tolist())}
    hm = humanoid(asset, map_file=map_file, auto=read_map(asset.doc.json) is None)
    bones = {b: flat[v.node] for b, v in (hm.bones.items() if hm else ()) if v.node in flat}
    feet = [
        (s, [bones[s + p] for p in FOOT_BONES if s + p in bones])
        for s in SIDES
        if s + "Foot" in bones or s + "Toes" in bones
    ]
    source = hm.source if hm is not None and bones else None
    rest = sk.world()[0][:, :3, 3]
    if not feet:
        feet = _lowest(h.parents, rest, joints)
    parent_joint = parent_joints(h.parents, joints, len(h))
    root = bones.get("hips")
    if root is None:
        root = int(joints[0]) if len(joints) else None
    if bones and "hips" in bones:
        measured = [j for name, j in bones.items() if name != "hips"]
    else:
        below = _below(h.parents, root) if root is not None else set()
        measured = [int(j) for j in joints if int(j) in below]
    pairs = [(j, int(parent_joint[j])) for j in measured if parent_joint[j] >= 0]
    return MotionRig(sk, joints, feet, root, bones.get("head"), pairs, source, bones)


def parent_joints(parents: np.ndarray, joints: np.ndarray, n: int) -> np.ndarray:
    """The nearest joint ancestor of every node (-1: none)."""
    is_joint = np.zeros(n, dtype=bool)
    is_joint[joints] = True
    out = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        p = int(parents[i])
        if p >= 0:
            out[i] = p if is_joint[p] else out[p]
    return out


def _below(parents: np.ndarray, root: int) -> set[int]:
    """The strict descendants of ``root`` (parents precede children)."""
    inside = {root}
    out = set()
    for i in range(root + 1, len(parents)):
        if int(parents[i]) in inside:
            inside.add(i)
            out.add(i)
    return out


def _lowest(parents: np.ndarray, rest: np.ndarray, joints: np.ndarray) -> list:
    """Without a humanoid map: the lowest joint at rest and the lowest joint on another branch
    (neither above nor below it), left the one on +X (glTF characters face +Z)."""
    if not len(joints):
        return []
    order = sorted(joints.tolist(), key=lambda j: (float(rest[j, UP]), j))
    first = order[0]
    line = set(_ancestors(parents, first)) | _below(parents, first) | {first}
    second = next((j for j in order[1:] if j not in line), None)
    if second is None:
        return [("left", [first])]
    a, b = sorted((first, second), key=lambda j: -float(rest[j, 0]))
    return [("left", [a]), ("right", [b])]


def _ancestors(parents: np.ndarray, j: int) -> list[int]:
    out = []
    p = int(parents[j])
    while p >= 0:
        out.append(p)
        p = int(parents[p])
    return out


# ------------------------------------------------------------------ one clip
def positions(asset: Asset, sk: Skeleton, clip: Clip, times: np.ndarray) -> np.ndarray:
    """(F, N, 3) joint positions at ``times``: batched FK, a chunk of frames at a time."""
    from ...model.fk import solve_fk

    h = sk.hierarchy
    if len(times) * max(len(h), 1) > MAX_MATRICES:
        raise UsageError(
            f"{len(times):,} frames × {len(h):,} nodes is more than {MAX_MATRICES:,} matrices"
        )
    out = np.empty((len(times), len(h), 3))
    for a in range(0, len(times), CHUNK):
        t = times[a : a + CHUNK]
        with np.errstate(all="ignore"):
            world = solve_fk(h.parents, asset.local_pose(h, t, clip))
        out[a : a + len(t)] = world[:, :, :3, 3]
    return out


def measure_clip(
    asset: Asset,
    rig: MotionRig,
    rest: np.ndarray,
    height: float,
    clip: Clip,
    fps: float,
    keep: bool = False,
    times: np.ndarray | None = None,
) -> ClipMotion:
    """The measures of one clip sampled every 1/fps s; at ``times`` instead (check's default
    rules: the key times), only the root, feet and stretch."""
    from ...model.sampling import clip_times

    sk = rig.sk
    lo, hi = clip.time_range
    light = times is not None
    if times is None:
        times = clip_times(clip, fps, MAX_MATRICES // max(len(sk.hierarchy), 1))
    p = positions(asset, sk, clip, times)
    if not np.isfinite(p).all():
        raise UsageError(
            f"{asset.path}: animation {clip.index}: forward kinematics is not finite "
            "(see skelcli check)"
        )
    cm = ClipMotion(clip.index, clip.name, lo, hi - lo, times, positions=p if keep else None)
    names = joint_names(sk)
    if not light:
        _seam(cm, asset, rig, clip, p, height)
    if rig.root is not None:
        r = p[:, rig.root][:, [0, 2]]
        d = np.linalg.norm(r - r[0], axis=-1)
        cm.root_node, cm.root_name = int(sk.nodes[rig.root]), names[rig.root]
        cm.travel, cm.drift = float(d[-1]) / height, float(d.max()) / height
        cm.speed = cm.travel / cm.duration if cm.duration > 0 else 0.0
        cm.path = (r - r[0]) / height
    standing = _standing(rig, rest)
    if rig.root is not None and _is_bvh(asset):
        # a BVH's zero pose holds the root at its OFFSET (mocap: the origin), not on its feet:
        # the standing heights are taken with the root at its height in the clip's first frame
        lift = float(p[0, rig.root, UP] - rest[rig.root, UP])
        standing = {j: h + lift for j, h in standing.items()}
    for side, js in rig.feet:
        cm.feet[side] = _foot(sk, side, js, standing, p, times, height)
    for side, f in cm.feet.items():
        others = [g.height for s, g in cm.feet.items() if s != side]
        grounded = (others[0] <= GROUND) if others else np.ones(len(f.height), dtype=bool)
        f.sunk = max(0.0, -float(f.height[grounded].min())) if grounded.any() else 0.0
    for j, pj in rig.bones:
        l0 = float(np.linalg.norm(rest[j] - rest[pj]))
        if l0 < MIN_BONE * height:
            continue
        ratio = np.linalg.norm(p[:, j] - p[:, pj], axis=-1) / l0
        k = int(np.argmax(np.abs(ratio - 1.0)))
        s = abs(float(ratio[k]) - 1.0)
        if s > cm.stretch:
            cm.stretch, cm.stretch_joint, cm.stretch_node = s, names[j], int(sk.nodes[j])
            cm.stretch_length, cm.stretch_ratio = s * l0, float(ratio[k])
    uniform = p if len(times) < 2 or _uniform(times, fps) else p[:-1]
    if not light and len(uniform) >= 4 and len(rig.joints):
        d3 = np.diff(uniform[:, rig.joints], n=3, axis=0) * fps**3
        mean = np.linalg.norm(d3, axis=-1).mean(axis=0) / height
        k = int(np.argmax(mean))
        cm.jitter, cm.jitter_joint = float(mean[k]), names[int(rig.joints[k])]
    return cm


def _is_bvh(asset: Asset) -> bool:
    return str(asset.path).lower().endswith(".bvh")


def _uniform(times: np.ndarray, fps: float) -> bool:
    return abs(float(times[-1] - times[-2]) * fps - 1.0) < 1e-6


def _standing(rig: MotionRig, rest: np.ndarray) -> dict[int, float]:
    """Each foot joint's standing height: the lower of both sides' rest heights of that joint
    (the foot of either side with the other's foot, toes with toes)."""
    out = {}
    for k in range(max((len(js) for _, js in rig.feet), default=0)):
        same = [js[k] for _, js in rig.feet if len(js) > k]
        h = min(float(rest[j, UP]) for j in same)
        out.update(dict.fromkeys(same, h))
    return out


def _foot(sk, side, js, standing, p, times, height) -> Foot:
    st = np.array([standing[j] for j in js])
    f = Foot(side, js, [int(sk.nodes[j]) for j in js], [joint_names(sk)[j] for j in js], st)
    rel = (p[:, js, UP] - st) / height  # (F, J) above standing, in H
    lowest = rel.min(axis=1)
    f.height = lowest
    f.penetration = max(0.0, -float(lowest.min()))
    f.float_ = max(0.0, float(lowest.min()))
    if len(times) < 2:
        return f
    dt = np.diff(times)
    near = rel <= CONTACT
    contact = near[1:] & near[:-1]  # (F-1, J)
    speed = np.linalg.norm(np.diff(p[:, js][:, :, [0, 2]], axis=0), axis=-1) / dt[:, None] / height
    # a foot skates when every joint of it in contact slides: a heel lifting about planted toes
    # (or the toes about the heel) turns in place
    slowest = np.where(contact, speed, np.inf).min(axis=1)
    f.in_contact = contact.any(axis=1)
    f.skating = f.in_contact & (slowest > SKATE_SPEED)
    # the speed plotted: the lowest joint's, at each step
    low = np.argmin(rel[1:] + rel[:-1], axis=1)
    f.speed = speed[np.arange(len(low)), low]
    f.contact, f.skate = float(f.in_contact.mean()), float(f.skating.mean())
    f.slid = float((f.speed * dt)[f.skating].sum())
    return f


def _seam(cm: ClipMotion, asset: Asset, rig: MotionRig, clip: Clip, p: np.ndarray, height) -> None:
    """The wrap from the last key back to the first: rotation channels and joint positions."""
    sk = rig.sk
    lo, hi = clip.time_range
    ends = np.array([lo, hi])
    nodes = set(sk.nodes.tolist())
    flat = {int(n): k for k, n in enumerate(sk.nodes.tolist())}
    best = 0.0
    for ch in clip.channels:
        if ch.path != "rotation" or ch.node not in nodes:
            continue
        tr = clip.track(ch)
        if tr is None:
            continue
        q = tr.sample(ends, rotation=True)
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
        ang = math.degrees(2.0 * math.acos(min(1.0, abs(float(q[0] @ q[1])))))
        if ang > best:
            best, cm.seam_rotation = ang, ang
            rot_node = ch.node
    pose = positions(asset, sk, clip, ends)
    move = pose[1] - pose[0]
    if rig.root is not None:  # the hips and what hangs from them travel; the joints above do not
        travel = move[rig.root].copy()
        travel[UP] = 0.0
        carried = np.array(sorted(_below(sk.parents, rig.root) | {rig.root}))
        move[carried] -= travel
    d = np.linalg.norm(move[rig.joints], axis=-1) / height
    k = int(np.argmax(d)) if len(d) else 0
    cm.seam_position = float(d[k]) if len(d) else 0.0
    # the joint named: whichever measure is the larger part of its loop-seam threshold
    if best > 0 and best / 2.0 >= cm.seam_position / 0.01:
        cm.seam_node = rot_node
    elif len(d):
        cm.seam_node = int(sk.nodes[int(rig.joints[k])])
    if cm.seam_node is not None:
        cm.seam_joint = joint_names(sk)[flat[cm.seam_node]]
    cm.closing_step = _closing_step(asset, rig, clip, pose, height)


def _closing_step(asset, rig: MotionRig, clip: Clip, pose: np.ndarray, height: float):
    """The key step when the end pose is one key short of the start: the pose one key step after
    the last key, continued at the last step's velocity, is closer to the first pose than the
    last pose is (a closing key equal to the first would close the loop)."""
    steps = []
    for ch in clip.channels:
        tr = clip.track(ch)
        t = tr.times if tr is not None else np.zeros(0)
        if len(t) >= 3:
            steps.append(float(t[-1] - t[-2]))
    if not steps:
        return None
    dt = float(np.median(steps))
    lo, hi = clip.time_range
    if not dt > 0 or hi - dt <= lo:
        return None
    before = positions(asset, rig.sk, clip, np.array([hi - dt]))[0]
    gap = np.linalg.norm(pose[1] - pose[0], axis=-1)[rig.joints].max()
    ahead = np.linalg.norm(2 * pose[1] - before - pose[0], axis=-1)[rig.joints].max()
    if gap > 0 and ahead < 0.5 * gap:
        return dt
    return None


def joint_names(sk) -> list[str]:
    """Each joint's name, ``node N`` (its glTF index) for an unnamed one, as every command says it."""
    return [nm or f"node {int(n)}" for nm, n in zip(sk.names, sk.nodes.tolist())]
