"""A humanoid's own frame and its retarget pose: where it faces, how high its hips stand above
its feet, and the rotations that put its rest in the T-pose of vrm-specification ``tpose.md``.

Character axes (VRM 1.0's, for any rig): **X** the character's left, **Y** up, **Z** forward.
``character_frame`` reads them from the rest: left from the right thigh to the left one
(horizontal), up +Y (glTF and BVH are Y-up), forward = left × up, checked against the toes.

``retarget_pose`` measures each mapped bone's segment (the bone to the next mapped bone of its
chain) against the T-pose direction in those axes (arms along ±X, legs down, spine up, feet
forward) and, top-down, swings each bone that is off by more than ``tolerance`` onto it. The
swing turns the bone's whole subtree (like posing it), so a child's correction is measured
after its parent's. The result is one reference world rotation per node: the rotation the node
has when the rig stands in the T-pose (``T = D · W``, ``D`` the accumulated swings).

The foot and height helpers (``feet``, ``hips_height``, ``lowest_foot``) serve the retarget's
hips scaling and floor test and any command that needs ground contact (``skelcli motion``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..rotations import matrix_to_quat, quat_identity, quat_mul, quat_to_matrix

#: Segments of the T-pose: bone -> (the bones its segment may end at, first present wins;
#: direction in character axes, +1/-1 on X meaning the bone's side; the group it reports in).
_LEFT = 1.0
SEGMENTS: dict[str, tuple[tuple[str, ...], tuple[float, float, float], str]] = {
    "hips": (("spine", "chest", "upperChest", "neck", "head"), (0, 1, 0), "spine"),
    "spine": (("chest", "upperChest", "neck", "head"), (0, 1, 0), "spine"),
    "chest": (("upperChest", "neck", "head"), (0, 1, 0), "spine"),
    "upperChest": (("neck", "head"), (0, 1, 0), "spine"),
    "neck": (("head",), (0, 1, 0), "neck"),
}
for _s, _x in (("left", _LEFT), ("right", -_LEFT)):
    SEGMENTS.update(
        {
            f"{_s}UpperLeg": ((f"{_s}LowerLeg", f"{_s}Foot"), (0, -1, 0), "legs"),
            f"{_s}LowerLeg": ((f"{_s}Foot",), (0, -1, 0), "legs"),
            f"{_s}Foot": ((f"{_s}Toes",), (0, 0, 1), "feet"),
            f"{_s}Shoulder": ((f"{_s}UpperArm",), (_x, 0, 0), "shoulders"),
            f"{_s}UpperArm": ((f"{_s}LowerArm", f"{_s}Hand"), (_x, 0, 0), "arms"),
            f"{_s}LowerArm": ((f"{_s}Hand",), (_x, 0, 0), "arms"),
            f"{_s}Hand": ((f"{_s}MiddleProximal", f"{_s}IndexProximal"), (_x, 0, 0), "hands"),
        }
    )
_ORDER = ("spine", "neck", "shoulders", "arms", "hands", "legs", "feet")
#: Degrees a segment may be off before it is corrected, per group. The torso and limb segments
#: carry the motion a viewer reads (and the retarget is measured on): any measurable departure
#: is corrected. Clavicles, hands and feet are angled by each rig's build (a clavicle rises, a
#: relaxed hand bends): only a gross departure (an idle pose's hand) is.
TOLERANCE = {
    "spine": 0.5,
    "neck": 0.5,
    "arms": 0.5,
    "legs": 0.5,
    "shoulders": 30.0,
    "hands": 30.0,
    "feet": 30.0,
}
#: Bones whose correction keeps their pitch: a foot points down to the toes by its build
#: (the ankle stands above them), so only its heading is turned forward.
YAW_ONLY = frozenset({"leftFoot", "rightFoot"})
FEET = ("leftFoot", "rightFoot", "leftToes", "rightToes")


@dataclass
class Frame:
    """A rig's character axes as world directions (rows X left, Y up, Z forward) and where
    it faces, named by the nearest world axis (``+Z`` for VRM 1.0)."""

    axes: np.ndarray  # (3, 3): row k = character axis k in world coordinates
    facing: str
    from_legs: bool = True

    def to_world(self, v: np.ndarray) -> np.ndarray:
        return np.asarray(v, dtype=float) @ self.axes

    def to_char(self, v: np.ndarray) -> np.ndarray:
        return np.asarray(v, dtype=float) @ self.axes.T


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = math.sqrt(float(np.dot(v, v)))
    return v / n if n > 1e-12 else None


def _cross(a, b) -> np.ndarray:
    """``np.cross`` of two 3-vectors (without its broadcasting machinery: this runs per bone)."""
    ax, ay, az = float(a[0]), float(a[1]), float(a[2])
    bx, by, bz = float(b[0]), float(b[1]), float(b[2])
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def _axis_name(v: np.ndarray) -> str:
    k = int(np.argmax(np.abs(v)))
    return ("+" if v[k] > 0 else "−") + "XYZ"[k]


def character_frame(
    bones: Mapping[str, int], positions: np.ndarray, default_forward: Sequence[float] = (0, 0, 1)
) -> Frame:
    """The character axes of a rig from its rest joint positions ``(M, 3)`` (see module doc);
    without both thighs, facing ``default_forward`` (VRM 1.0: +Z, VRM 0.x: -Z)."""
    up = np.array([0.0, 1.0, 0.0])
    left = None
    if "leftUpperLeg" in bones and "rightUpperLeg" in bones:
        d = positions[bones["leftUpperLeg"]] - positions[bones["rightUpperLeg"]]
        left = _unit(np.array([d[0], 0.0, d[2]]))
    from_legs = left is not None
    if left is None:
        f = np.asarray(default_forward, dtype=float)
        left = np.cross(up, f)
    fwd = np.cross(left, up)
    toes = np.zeros(3)
    for s in ("left", "right"):
        if s + "Foot" in bones and s + "Toes" in bones:
            d = positions[bones[s + "Toes"]] - positions[bones[s + "Foot"]]
            toes += np.array([d[0], 0.0, d[2]])
    if from_legs and float(np.dot(toes, fwd)) < -0.5 * float(np.linalg.norm(toes)):
        # the toes point backwards: the legs' sides are named the other way round
        left, fwd = -left, -fwd
    axes = np.stack([left, up, fwd])
    return Frame(axes, _axis_name(fwd), from_legs)


def segment_end(bone: str, bones: Mapping[str, int]) -> list[int]:
    """The joints a bone's T-pose segment ends at (several: their mean), [] when none."""
    ends, _, _ = SEGMENTS[bone]
    if bone.endswith("Hand"):
        found = [bones[e] for e in ends if e in bones]
        return found
    return next(([bones[e]] for e in ends if e in bones), [])


def _swing(d: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    """The shortest rotation (quaternion) taking unit ``d`` onto unit ``c``, and its angle."""
    cos = min(1.0, max(-1.0, float(np.dot(d, c))))
    axis = _cross(d, c)
    s = math.sqrt(float(np.dot(axis, axis)))
    angle = math.atan2(s, cos)
    if s < 1e-12:
        if cos > 0:
            return quat_identity(), 0.0
        axis = _cross(d, [1.0, 0.0, 0.0])
        if math.sqrt(float(np.dot(axis, axis))) < 1e-6:
            axis = _cross(d, [0.0, 1.0, 0.0])
        s = math.sqrt(float(np.dot(axis, axis)))
    axis = axis / s
    return np.append(axis * math.sin(angle / 2), math.cos(angle / 2)), angle


@dataclass
class RetargetPose:
    """Reference world rotations ``(M, 4)`` (the T-pose's) and positions ``(M, 3)`` per node,
    and what was corrected: group -> (mean angle in degrees, a word of where it was)."""

    rotations: np.ndarray
    positions: np.ndarray
    corrected: dict[str, tuple[float, str]] = field(default_factory=dict)
    deviation: dict[str, float] = field(default_factory=dict)  # bone -> degrees off, before

    def lines(self, label: str) -> list[str]:
        """One sentence per corrected group, ``label`` naming the pose measured:
        ``source rest: arms 41° below the T-pose, corrected``."""
        out = []
        for g in _ORDER:
            if g in self.corrected:
                deg, where = self.corrected[g]
                out.append(f"{label}: {g} {deg:.0f}° {where} the T-pose, corrected")
        return out


def _where(group: str, d: np.ndarray) -> str:
    """How a segment (character axes) departs from its T-pose direction, in a word or two."""
    if group in ("arms", "shoulders", "hands"):
        return "below" if d[1] < 0 else "above"
    if group == "feet":
        return "turned from"
    return "off"


def retarget_pose(
    bones: Mapping[str, int],
    parents: Sequence[int] | np.ndarray,
    world_rot: np.ndarray,
    positions: np.ndarray,
    frame: Frame,
    tolerance: Mapping[str, float] | None = None,
) -> RetargetPose:
    """The rig's T-pose from its rest (see module doc). ``parents`` per node (any order,
    -1 a root), ``world_rot (M, 4)`` and ``positions (M, 3)`` the rest worlds; ``tolerance``
    degrees per group (default ``TOLERANCE``; ``{}``: nothing is corrected)."""
    tols = TOLERANCE if tolerance is None else tolerance
    m = len(parents)
    order = depth_order(parents)
    node_bone = {int(n): b for b, n in bones.items()}
    rot = np.array(world_rot, dtype=float, copy=True)
    pos = np.array(positions, dtype=float, copy=True)
    positions = np.asarray(positions, dtype=float)
    # the accumulated swings as 3x3 matrices: one small product per node (quaternions at the end)
    acc = np.tile(np.eye(3), (m, 1, 1))
    dev: dict[str, float] = {}
    groups: dict[str, list[tuple[float, np.ndarray]]] = {}
    # positions are re-derived top-down: a node's offset from its parent turns with the
    # parent's accumulated swing
    for n in order:
        p = int(parents[n])
        if p >= 0:
            pos[n] = pos[p] + acc[p] @ (positions[n] - positions[p])
            acc[n] = acc[p]
        b = node_bone.get(n)
        if b is None or b not in SEGMENTS:
            continue
        ends = segment_end(b, bones)
        if not ends:
            continue
        rel = (
            positions[ends[0]] - positions[n]
            if len(ends) == 1
            else np.mean([positions[e] - positions[n] for e in ends], axis=0)
        )
        d = _unit(acc[n] @ rel)
        if d is None:
            continue
        dc = frame.to_char(d)
        d0 = _unit(frame.to_char(rel))  # as it stands at rest, before any correction
        canon = _canon(b, dc)
        if canon is None or d0 is None:
            continue
        q, angle = _swing(dc, canon)
        group = SEGMENTS[b][2]
        c0 = _canon(b, d0) if b in YAW_ONLY else canon
        dev[b] = math.degrees(_swing(d0, c0)[1]) if c0 is not None else 0.0
        if math.degrees(angle) > tols.get(group, 1e9):
            acc[n] = quat_to_matrix(_conj_frame(q, frame)) @ acc[n]
            if dev[b] > tols.get(group, 1e9):
                groups.setdefault(group, []).append((dev[b], d0))
    rot = quat_mul(matrix_to_quat(acc), rot)
    corrected = {
        g: (float(np.mean([a for a, _ in v])), _where(g, np.mean([d for _, d in v], axis=0)))
        for g, v in groups.items()
    }
    return RetargetPose(rot, pos, corrected, dev)


def _canon(bone: str, dc: np.ndarray) -> np.ndarray | None:
    """The T-pose direction of a bone's segment (character axes); a foot keeps its pitch and
    only its heading goes forward (None for a foot pointing straight down)."""
    if bone in YAW_ONLY:
        if math.hypot(dc[0], dc[2]) < 1e-9:
            return None
        return np.array([0.0, dc[1], math.sqrt(max(0.0, 1 - dc[1] ** 2))])
    return np.array(SEGMENTS[bone][1], dtype=float)


def _conj_frame(q_char: np.ndarray, frame: Frame) -> np.ndarray:
    """A rotation given in character axes, as a world rotation."""
    axis = frame.to_world(q_char[:3])
    return np.append(axis, q_char[3])


def depth_order(parents: Sequence[int] | np.ndarray) -> list[int]:
    """Node indices by depth (then index) for parents in any order; a loop is cut."""
    par = [int(p) for p in parents]
    depth = [-1] * len(par)
    for i in range(len(par)):
        path: list[int] = []
        k = i
        while k >= 0 and depth[k] < 0 and len(path) <= len(par):
            path.append(k)
            k = par[k]
        d = depth[k] if k >= 0 else -1
        for k in reversed(path):
            d += 1
            depth[k] = d
    return sorted(range(len(par)), key=lambda i: (depth[i], i))


def feet(bones: Mapping[str, int]) -> list[int]:
    """The nodes that touch the ground: feet (ankles) and toes that are mapped."""
    return [bones[b] for b in FEET if b in bones]


def pelvis_drop(bones: Mapping[str, int], positions: np.ndarray, frame: Frame) -> float:
    """How far (character up) the hips joint sits below its thighs' mean where that is more
    than half a thigh (a rig whose legs hang from a root at the floor, its spine from a
    ``Hips`` child); 0 for a hips joint at the thighs' level or above, as nearly every rig
    (and three-vrm's hips scaling) has it."""
    legs = [s for s in ("left", "right") if s + "UpperLeg" in bones]
    if "hips" not in bones or not legs:
        return 0.0
    up = frame.axes[1]
    level = float(np.mean([positions[bones[s + "UpperLeg"]] @ up for s in legs]))
    drop = level - float(positions[bones["hips"]] @ up)
    thigh = [
        float(np.linalg.norm(positions[bones[s + "LowerLeg"]] - positions[bones[s + "UpperLeg"]]))
        for s in legs
        if s + "LowerLeg" in bones
    ]
    return drop if thigh and drop > 0.5 * max(thigh) else 0.0


def hips_height(bones: Mapping[str, int], positions: np.ndarray, frame: Frame) -> float | None:
    """Height of the hips above the lowest foot joint (character up), None without both; of
    the thighs where the hips joint sits below them (``pelvis_drop``)."""
    fs = feet(bones)
    if "hips" not in bones or not fs:
        return None
    up = frame.axes[1]
    hips = float(positions[bones["hips"]] @ up) + pelvis_drop(bones, positions, frame)
    h = hips - min(float(positions[f] @ up) for f in fs)
    return h if h > 0 else None


def lowest_foot(bones: Mapping[str, int], positions: np.ndarray, frame: Frame) -> np.ndarray:
    """Per frame, the height (character up) of the lowest foot joint: ``positions (F, M, 3)``
    -> ``(F,)``; empty when the rig has no feet mapped."""
    fs = feet(bones)
    if not fs:
        return np.zeros(0)
    return (np.asarray(positions)[:, fs] @ frame.axes[1]).min(axis=1)


__all__ = [
    "FEET",
    "SEGMENTS",
    "TOLERANCE",
    "Frame",
    "RetargetPose",
    "character_frame",
    "feet",
    "hips_height",
    "lowest_foot",
    "pelvis_drop",
    "retarget_pose",
    "segment_end",
]
