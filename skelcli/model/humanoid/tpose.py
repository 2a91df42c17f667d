"""T-pose measurements (VRM 1.0 tpose.md) and humanoid hierarchy checks.

Measures work on rest world matrices: ``bones`` maps a bone to the index of
its matrix in ``rest_world`` (N, 4, 4). Each measure is a :class:`Measure`
the caller sizes findings with; :func:`violations` applies the limits below.

tpose.md asks: root at the origin, grounded at Y = 0, facing +Z (-Z in 0.x),
feet, torso and head upright, arms horizontal, palms down.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from typing import NamedTuple

import numpy as np

from .bones import BONE_NAMES, NEEDS_PARENT, PARENT, REQUIRED, ancestor_bone
from .vrm import BAD_NODE, SHARED_NODE, Problem

# float32 exports reproduce positions to ~1e-6 m: shorter segments have no
# usable direction, smaller offsets are noise.
POSITION_EPS = 1e-6
# Arms are what makes a T-pose: an A-pose is 30-45 deg off, 5 deg is the
# tolerance avatar platforms typically use for "horizontal".
ARM_TOLERANCE_DEG = 5.0
# Legs stand slightly apart and sculpted spines and palms curve a little; 10
# deg passes a natural stance and still flags a lean, a splay or a turned hand.
LEG_TOLERANCE_DEG = 10.0
TORSO_TOLERANCE_DEG = 10.0
PALM_TOLERANCE_DEG = 10.0
# A wrong facing is 90 or 180 deg; 10 deg keeps a slight forward lean quiet.
FACING_TOLERANCE_DEG = 10.0
# The lowest foot/toe joint sits above the soles (an ankle ~5% of the height),
# so grounding is judged at 10% of the skeleton height.
GROUND_TOLERANCE = 0.10
# Hips this far (of the height) from the vertical axis: the root is not the origin.
HIPS_OFFSET_TOLERANCE = 0.05
# Rigs are mirrored copies: left/right segment lengths within 2% (a 10% error is flagged).
SYMMETRY_TOLERANCE = 0.02
# A left bone this far (of the height) onto the right side is mirrored.
MIRROR_TOLERANCE = 1e-5

# Hierarchy problem kinds (besides vrm.BAD_NODE / vrm.SHARED_NODE).
NOT_DESCENDANT = "not-descendant"  # node not below its parent bone's node
MISSING_PARENT = "missing-parent"  # a needs-parent bone without its parent
MISSING_REQUIRED = "missing-required"
CYCLE = "cycle"  # the node parents loop


class Measure(NamedTuple):
    """One measurement: the bone it is reported on, its name, value and unit."""

    bone: str
    name: str
    value: float
    unit: str


_UP = np.array([0.0, 1.0, 0.0])
_SIDES = ("left", "right")
_SEGMENTS = (
    ("UpperLeg", "LowerLeg"),
    ("LowerLeg", "Foot"),
    ("Foot", "Toes"),
    ("Shoulder", "UpperArm"),
    ("UpperArm", "LowerArm"),
    ("LowerArm", "Hand"),
)
_TORSO = ("hips", "spine", "chest", "upperChest", "neck", "head")


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in degrees between two vectors."""
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


class _Pose:
    def __init__(self, bones: dict[str, int], rest_world: np.ndarray) -> None:
        w = np.asarray(rest_world, dtype=np.float64)
        self.p = {
            b: w[i, :3, 3]
            for b, i in bones.items()
            if b in PARENT and isinstance(i, (int, np.integer)) and 0 <= i < len(w)
        }

    def seg(self, a: str, b: str) -> np.ndarray | None:
        if a not in self.p or b not in self.p:
            return None
        d = self.p[b] - self.p[a]
        return d if np.linalg.norm(d) > POSITION_EPS else None


def body_height(bones: dict[str, int], rest_world: np.ndarray) -> float:
    """Pose-independent size: hips-to-head chain plus the mean leg length (0 if unknown)."""
    pose = _Pose(bones, rest_world)
    torso = [b for b in _TORSO if b in pose.p]
    h = sum(float(np.linalg.norm(pose.p[b] - pose.p[a])) for a, b in itertools.pairwise(torso))
    legs = []
    for s in _SIDES:
        chain = [s + x for x in ("UpperLeg", "LowerLeg", "Foot") if s + x in pose.p]
        legs.append(
            sum(float(np.linalg.norm(pose.p[b] - pose.p[a])) for a, b in itertools.pairwise(chain))
        )
    return h + (sum(legs) / len(legs))


def measure_all(
    bones: dict[str, int], rest_world: np.ndarray, version: str = "1.0"
) -> list[Measure]:
    """Every T-pose measure that the mapped bones allow (see module doc).

    ``version`` picks the expected facing: "1.0" (also VRMA) +Z, "0.x"/"VRM" -Z.
    """
    pose = _Pose(bones, rest_world)
    height = body_height(bones, rest_world)
    out = [Measure("hips", "height", height, "m")]
    out += _facing(pose, version)
    if height > POSITION_EPS:
        out += _grounding(pose, height)
        out += _mirror(pose, height, version)
    for s in _SIDES:
        for a, b in ((s + "UpperLeg", s + "LowerLeg"), (s + "LowerLeg", s + "Foot")):
            d = pose.seg(a, b)
            if d is not None:
                out.append(Measure(a, "leg-tilt", _angle(d, -_UP), "deg"))
        for a, b in ((s + "UpperArm", s + "LowerArm"), (s + "LowerArm", s + "Hand")):
            d = pose.seg(a, b)
            if d is not None:  # from the nearer of +X/-X: mirroring is its own measure
                out.append(
                    Measure(
                        a,
                        "arm-tilt",
                        _angle(np.array([abs(d[0]), d[1], d[2]]), np.array([1.0, 0, 0])),
                        "deg",
                    )
                )
        palm = _palm_normal(pose, s)
        if palm is not None:
            out.append(Measure(s + "Hand", "palm-tilt", _angle(palm, -_UP), "deg"))
    torso = [b for b in _TORSO if b in pose.p]
    for a, b in itertools.pairwise(torso):
        d = pose.seg(a, b)
        if d is not None:
            out.append(Measure(a, "torso-tilt", _angle(d, _UP), "deg"))
    out += _symmetry(pose)
    return out


def _expected_forward(version: str) -> np.ndarray:
    """+Z for VRM 1.0 (and VRMA), -Z for 0.x (``"0.x"``, ``"0.0"`` or the source ``"VRM"``)."""
    return np.array([0.0, 0.0, -1.0 if version.startswith("0") or version == "VRM" else 1.0])


def _facing(pose: _Pose, version: str) -> list[Measure]:
    """Forward = (hips->head) x (left->right upper leg), against +Z (1.0) / -Z (0.x)."""
    up = pose.seg("hips", "head")
    across = pose.seg("leftUpperLeg", "rightUpperLeg")
    if up is None or across is None:
        return []
    fwd = np.cross(up, across)
    if np.linalg.norm(fwd) <= POSITION_EPS**2:
        return []
    return [Measure("hips", "facing", _angle(fwd, _expected_forward(version)), "deg")]


def _grounding(pose: _Pose, height: float) -> list[Measure]:
    feet = [b for b in ("leftFoot", "rightFoot", "leftToes", "rightToes") if b in pose.p]
    out = []
    if feet:
        low = min(feet, key=lambda b: pose.p[b][1])
        out.append(Measure(low, "ground-offset", float(pose.p[low][1]) / height, "ratio"))
    if "hips" in pose.p:
        off = float(np.hypot(pose.p["hips"][0], pose.p["hips"][2])) / height
        out.append(Measure("hips", "hips-offset", off, "ratio"))
    return out


def _palm_normal(pose: _Pose, side: str) -> np.ndarray | None:
    """Palm normal from the hand and two finger bases (tpose.md: palms face down).

    With fingers along ``f`` and ``a`` from the little towards the index
    finger, the left palm's normal is f x a and the right one's a x f
    (mirror images), -Y for both in a correct T-pose whatever the facing.
    """
    hand = side + "Hand"
    bases = [side + f + "Proximal" for f in ("Index", "Middle", "Ring", "Little")]
    bases = [b for b in bases if b in pose.p]
    if hand not in pose.p or len(bases) < 2:
        return None
    a = pose.p[bases[0]] - pose.p[bases[-1]]
    f = 0.5 * (pose.p[bases[0]] + pose.p[bases[-1]]) - pose.p[hand]
    n = np.cross(f, a) if side == "left" else np.cross(a, f)
    return n if np.linalg.norm(n) > POSITION_EPS**2 else None


def _mirror(pose: _Pose, height: float, version: str) -> list[Measure]:
    """Signed left-minus-right offset along the body's left axis (negative: mirrored).

    The body's left comes from where the toes point (left = up x forward);
    without toes, from the facing the version prescribes (+X for 1.0).
    """
    fwd = np.zeros(3)
    for s in _SIDES:
        d = pose.seg(s + "Foot", s + "Toes")
        if d is not None:
            fwd += np.array([d[0], 0.0, d[2]])
    if np.linalg.norm(fwd) <= POSITION_EPS:
        fwd = _expected_forward(version)
    left = np.cross(_UP, fwd)
    left /= np.linalg.norm(left)
    out = []
    for b in BONE_NAMES:
        if b.startswith("left") and b in pose.p and "right" + b[4:] in pose.p:
            v = float(np.dot(pose.p[b] - pose.p["right" + b[4:]], left)) / height
            out.append(Measure(b, "mirror-side", v, "ratio"))
    return out


def _symmetry(pose: _Pose) -> list[Measure]:
    out = []
    for a, b in _SEGMENTS:
        dl, dr = pose.seg("left" + a, "left" + b), pose.seg("right" + a, "right" + b)
        if dl is not None and dr is not None:
            out.append(
                Measure(
                    "left" + a,
                    "length-ratio",
                    float(np.linalg.norm(dl) / np.linalg.norm(dr)),
                    "ratio",
                )
            )
    for limb in (("UpperLeg", "LowerLeg", "Foot"), ("UpperArm", "LowerArm", "Hand")):
        lengths: list[float | None] = []
        for s in _SIDES:
            segs = [pose.seg(s + x, s + y) for x, y in itertools.pairwise(limb)]
            found = [float(np.linalg.norm(d)) for d in segs if d is not None]
            lengths.append(sum(found) if len(found) == len(segs) else None)
        left, right = lengths
        if left is not None and right is not None:
            out.append(Measure("left" + limb[0], "limb-ratio", left / right, "ratio"))
    return out


def scale_measures(scales: dict[str, Sequence[float]]) -> list[Measure]:
    """Smallest local scale component per bone (humanoid.md: must be > 0)."""
    out = []
    for bone, s in scales.items():
        vals = [float(x) for x in s]
        if vals:
            out.append(Measure(bone, "min-scale", min(vals), ""))
    return out


def violations(measures: Iterable[Measure]) -> list[Measure]:
    """The measures outside the limits above."""

    def bad(m: Measure) -> bool:
        v = m.value
        if m.name == "facing":
            return v > FACING_TOLERANCE_DEG
        if m.name == "arm-tilt":
            return v > ARM_TOLERANCE_DEG
        if m.name == "leg-tilt":
            return v > LEG_TOLERANCE_DEG
        if m.name == "torso-tilt":
            return v > TORSO_TOLERANCE_DEG
        if m.name == "palm-tilt":
            return v > PALM_TOLERANCE_DEG
        if m.name == "ground-offset":
            return abs(v) > GROUND_TOLERANCE
        if m.name == "hips-offset":
            return v > HIPS_OFFSET_TOLERANCE
        if m.name in ("length-ratio", "limb-ratio"):
            return abs(math.log(v)) > math.log1p(SYMMETRY_TOLERANCE) if v > 0 else True
        if m.name == "mirror-side":
            return v < -MIRROR_TOLERANCE
        if m.name == "min-scale":
            return not v > 0
        return False

    return [m for m in measures if bad(m)]


def check_hierarchy(
    bones: dict[str, int],
    parent_of_node: Sequence[int],
    pointers: dict[str, str] | None = None,
    root_pointer: str = "",
) -> list[Problem]:
    """Humanoid structure: parent bones above their children, needs-parent, one bone a node.

    ``parent_of_node[i]`` is node i's parent (-1 for roots). Non-humanoid
    nodes between bones are allowed; a missing parent bone is skipped to the
    nearest present ancestor bone of the table (humanoid.md).
    """
    pointers = pointers or {}
    n = len(parent_of_node)
    out: list[Problem] = []
    valid: dict[str, int] = {}
    seen: dict[int, str] = {}
    for bone in BONE_NAMES:
        if bone not in bones:
            continue
        node, ptr = bones[bone], pointers.get(bone, root_pointer)
        if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 0 <= node < n:
            out.append(Problem(BAD_NODE, ptr, {"bone": bone, "node": node, "count": n}))
            continue
        if node in seen:
            out.append(
                Problem(SHARED_NODE, ptr, {"node": int(node), "bone": bone, "other": seen[node]})
            )
        seen.setdefault(node, bone)
        valid[bone] = int(node)
    for bone in REQUIRED:
        if bone not in bones:
            out.append(Problem(MISSING_REQUIRED, root_pointer, {"bone": bone}))
    for bone, node in valid.items():
        ptr = pointers.get(bone, root_pointer)
        if bone in NEEDS_PARENT and PARENT[bone] not in bones:
            out.append(Problem(MISSING_PARENT, ptr, {"bone": bone, "parent": PARENT[bone]}))
        up = ancestor_bone(bone, valid)
        if up is None:
            continue
        chain, cyc = _ancestors(node, parent_of_node)
        if cyc:
            out.append(Problem(CYCLE, ptr, {"bone": bone, "node": node}))
        elif valid[up] not in chain:
            out.append(
                Problem(
                    NOT_DESCENDANT,
                    ptr,
                    {"bone": bone, "node": node, "parent": up, "parent_node": valid[up]},
                )
            )
    return out


def _ancestors(node: int, parent_of_node: Sequence[int]) -> tuple[set[int], bool]:
    """Proper ancestors of ``node`` and whether the walk looped."""
    seen: set[int] = set()
    p = parent_of_node[node]
    while isinstance(p, (int, np.integer)) and 0 <= p < len(parent_of_node):
        if p in seen or p == node:
            return seen, True
        seen.add(int(p))
        p = parent_of_node[p]
    return seen, False
