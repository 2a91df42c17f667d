"""A hand-built humanoid rig (numpy) and the T-pose measures taken on it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skelcli.model.humanoid.bones import BONE_NAMES, PARENT
from skelcli.model.humanoid.tpose import (
    ARM_TOLERANCE_DEG,
    CYCLE,
    MISSING_PARENT,
    MISSING_REQUIRED,
    NOT_DESCENDANT,
    Measure,
    body_height,
    check_hierarchy,
    measure_all,
    scale_measures,
    violations,
)
from skelcli.model.humanoid.vrm import BAD_NODE, SHARED_NODE

# Rest positions of a VRM 1.0 T-pose facing +Z (the character's left is +X),
# hips at y = 1, toes on the ground.
_CENTRE = {
    "hips": (0, 1.0, 0),
    "spine": (0, 1.1, 0),
    "chest": (0, 1.25, 0),
    "upperChest": (0, 1.38, 0),
    "neck": (0, 1.5, 0),
    "head": (0, 1.6, 0),
}
_LEFT = {
    "Eye": (0.03, 1.68, 0.08),
    "UpperLeg": (0.09, 0.95, 0),
    "LowerLeg": (0.09, 0.5, 0),
    "Foot": (0.09, 0.08, 0),
    "Toes": (0.09, 0.0, 0.12),
    "Shoulder": (0.03, 1.42, 0),
    "UpperArm": (0.15, 1.42, 0),
    "LowerArm": (0.42, 1.42, 0),
    "Hand": (0.68, 1.42, 0),
}
_FINGER_Z = {"Index": 0.03, "Middle": 0.01, "Ring": -0.01, "Little": -0.03}


def _left_positions() -> dict[str, np.ndarray]:
    p = {k: np.array(v, float) for k, v in _LEFT.items()}
    for k, j in enumerate(("Metacarpal", "Proximal", "Distal")):
        p["Thumb" + j] = np.array([0.70 + 0.025 * k, 1.41, 0.03 + 0.025 * k])
    for f, z in _FINGER_Z.items():
        for k, j in enumerate(("Proximal", "Intermediate", "Distal")):
            p[f + j] = np.array([0.77 + 0.03 * k, 1.42, z])
    return p


ARM_BONES = ("UpperArm", "LowerArm", "Hand", "Thumb", "Index", "Middle", "Ring", "Little")
LEG_BONES = ("UpperLeg", "LowerLeg", "Foot", "Toes")


def rest_positions(arm_angle: float = 0.0, left_leg_scale: float = 1.0) -> dict[str, np.ndarray]:
    """bone -> position; arms lowered ``arm_angle`` degrees about the upper arm (A-pose)."""
    pos = {b: np.array(v, float) for b, v in _CENTRE.items()}
    for bone, p in _left_positions().items():
        for side, sx in (("left", 1.0), ("right", -1.0)):
            pos[side + bone] = p * np.array([sx, 1.0, 1.0])
    a = math.radians(arm_angle)
    for side, sx in (("left", 1.0), ("right", -1.0)):
        pivot = pos[side + "UpperArm"].copy()
        rot = rot_z(-sx * a)
        for b in list(pos):
            if b.startswith(side) and b[len(side) :].startswith(ARM_BONES):
                pos[b] = pivot + rot @ (pos[b] - pivot)
    pivot = pos["leftUpperLeg"].copy()
    for b in list(pos):
        if b.startswith("left") and b[4:].startswith(LEG_BONES):
            pos[b] = pivot + left_leg_scale * (pos[b] - pivot)
    return pos


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def build_rig(
    pos: dict[str, np.ndarray] | None = None,
    *,
    turn: float = 0.0,
    extras: bool = False,
    exclude: tuple[str, ...] = (),
):
    """Joint arrays for a rig: (names, parents, world (N,4,4), bone -> joint).

    The joints are the humanoid bones (named after them) under a ``root`` at
    the origin, in parent-first order; ``turn`` rotates the whole rig about
    +Y (degrees); ``extras`` adds twist leaves, tip ends and a prop leaf.
    """
    pos = dict(pos or rest_positions())
    for b in exclude:
        pos.pop(b, None)
    names, parents, points = ["root"], [-1], [np.zeros(3)]
    index: dict[str, int] = {}
    for b in BONE_NAMES:
        if b not in pos:
            continue
        up = PARENT[b]
        while up is not None and up not in index:
            up = PARENT[up]
        index[b] = len(names)
        names.append(b)
        parents.append(index[up] if up else 0)
        points.append(pos[b])
    if extras:

        def leaf(name: str, parent: str, p) -> None:
            names.append(name)
            parents.append(index[parent])
            points.append(np.asarray(p, float))

        for s in ("left", "right"):
            for a, b in (("UpperArm", "LowerArm"), ("UpperLeg", "LowerLeg"), ("LowerArm", "Hand")):
                if s + a in pos and s + b in pos:
                    leaf(f"{s}_{a}_twist", s + a, 0.5 * (pos[s + a] + pos[s + b]))
            for f in ("ThumbDistal", "IndexDistal", "LittleDistal"):
                if s + f in pos:
                    leaf(f"{s}_{f}_end", s + f, pos[s + f] + [0.02 if s == "left" else -0.02, 0, 0])
        leaf("head_end", "head", pos["head"] + [0, 0.2, 0])
        leaf("prop", "hips", pos["hips"] + [0, 0, 0.1])
    r = rot_y(math.radians(turn))
    world = np.tile(np.eye(4), (len(names), 1, 1))
    for k, p in enumerate(points):
        world[k, :3, :3] = r
        world[k, :3, 3] = r @ p
    return names, np.array(parents), world, index


def by_name(measures: list[Measure], name: str) -> dict[str, float]:
    return {m.bone: m.value for m in measures if m.name == name}


def test_tpose_is_clean():
    _names, _parents, world, index = build_rig()
    ms = measure_all(index, world)
    assert violations(ms) == []
    assert by_name(ms, "facing")["hips"] == pytest.approx(0, abs=1e-9)
    assert by_name(ms, "ground-offset")["leftToes"] == pytest.approx(0, abs=1e-12)
    tilt = by_name(ms, "arm-tilt")
    assert len(tilt) == 4 and max(tilt.values()) == pytest.approx(0, abs=1e-9)
    assert by_name(ms, "palm-tilt") == {
        "leftHand": pytest.approx(0, abs=1e-9),
        "rightHand": pytest.approx(0, abs=1e-9),
    }
    # hips->head 0.6 plus the leg hip->knee->ankle 0.45 + 0.42
    assert body_height(index, world) == pytest.approx(0.6 + 0.87)


def test_a_pose_measures_40_degrees():
    _names, _parents, world, index = build_rig(rest_positions(arm_angle=40))
    ms = measure_all(index, world)
    tilt = by_name(ms, "arm-tilt")
    assert set(tilt) == {"leftUpperArm", "leftLowerArm", "rightUpperArm", "rightLowerArm"}
    for v in tilt.values():
        assert v == pytest.approx(40, abs=1e-9)
    # the whole arm turned, the hand with it
    assert by_name(ms, "palm-tilt")["leftHand"] == pytest.approx(40, abs=1e-9)
    assert {m.bone for m in violations(ms) if m.name == "arm-tilt"} == set(tilt)
    assert ARM_TOLERANCE_DEG < 40


@pytest.mark.parametrize("angle,bad", [(4.9, False), (5.1, True)])
def test_arm_tolerance_edges(angle, bad):
    _n, _p, world, index = build_rig(rest_positions(arm_angle=angle))
    assert any(m.name == "arm-tilt" for m in violations(measure_all(index, world))) is bad


def test_rig_facing_minus_z_is_180_degrees():
    _n, _p, world, index = build_rig(turn=180)
    ms = measure_all(index, world)
    assert by_name(ms, "facing")["hips"] == pytest.approx(180, abs=1e-6)
    for version in ("0.x", "0.0", "VRM"):
        assert by_name(measure_all(index, world, version), "facing")["hips"] == pytest.approx(
            0, abs=1e-6
        )
    # turned, not mirrored: the toes turned too, so every left bone is still on the left
    assert min(by_name(ms, "mirror-side").values()) > 0


def test_rig_turned_90_degrees():
    _n, _p, world, index = build_rig(turn=90)
    assert by_name(measure_all(index, world), "facing")["hips"] == pytest.approx(90, abs=1e-6)


def test_left_leg_ten_percent_longer():
    _n, _p, world, index = build_rig(rest_positions(left_leg_scale=1.1))
    ms = measure_all(index, world)
    ratios = by_name(ms, "length-ratio")
    assert ratios["leftUpperLeg"] == pytest.approx(1.1)
    assert ratios["leftLowerLeg"] == pytest.approx(1.1)
    assert ratios["leftFoot"] == pytest.approx(1.1)
    assert ratios["leftUpperArm"] == pytest.approx(1.0)
    assert by_name(ms, "limb-ratio")["leftUpperLeg"] == pytest.approx(1.1)
    flagged = {(m.bone, m.name) for m in violations(ms)}
    assert ("leftUpperLeg", "limb-ratio") in flagged
    assert ("leftUpperArm", "limb-ratio") not in flagged


def test_mirrored_arms_are_found():
    pos = rest_positions()
    swapped = {}
    for b, p in pos.items():
        if b[4 if b.startswith("left") else 5 :].startswith(ARM_BONES) and b.startswith(
            ("left", "right")
        ):
            other = ("right" + b[4:]) if b.startswith("left") else ("left" + b[5:])
            swapped[other] = p
        else:
            swapped[b] = p
    _n, _p, world, index = build_rig(swapped)
    ms = measure_all(index, world)
    side = by_name(ms, "mirror-side")
    assert side["leftHand"] < 0 and side["leftUpperArm"] < 0
    assert side["leftUpperLeg"] > 0
    bad = {m.bone for m in violations(ms) if m.name == "mirror-side"}
    assert "leftHand" in bad and "leftUpperLeg" not in bad
    # a mirrored hand also turns its palm up
    assert by_name(ms, "palm-tilt")["leftHand"] == pytest.approx(180, abs=1e-6)


def test_palms_forward_is_90_degrees():
    pos = rest_positions()
    for side in ("left", "right"):
        pivot = pos[side + "Hand"].copy()
        for b in list(pos):
            if b.startswith(side) and b[len(side) :].startswith(
                ("Thumb", "Index", "Middle", "Ring", "Little")
            ):
                pos[b] = pivot + rot_x(math.radians(90)) @ (pos[b] - pivot)
    _n, _p, world, index = build_rig(pos)
    palms = by_name(measure_all(index, world), "palm-tilt")
    assert palms["leftHand"] == pytest.approx(90, abs=1e-6)
    assert palms["rightHand"] == pytest.approx(90, abs=1e-6)


def test_leaning_torso_and_floating_rig():
    pos = rest_positions()
    pivot = pos["hips"].copy()
    lean = rot_x(math.radians(20))
    for b in list(pos):
        if (
            not b[4 if b.startswith("left") else 5 if b.startswith("right") else 0 :].startswith(
                LEG_BONES
            )
            and b != "hips"
        ):
            pos[b] = pivot + lean @ (pos[b] - pivot)
    pos = {b: p + np.array([0.0, 0.3, 0.0]) for b, p in pos.items()}
    _n, _p, world, index = build_rig(pos)
    ms = measure_all(index, world)
    tilt = by_name(ms, "torso-tilt")
    assert tilt["spine"] == pytest.approx(20, abs=1e-6)
    assert tilt["hips"] == pytest.approx(20, abs=1e-6)
    assert by_name(ms, "ground-offset")["leftToes"] == pytest.approx(
        0.3 / body_height(index, world)
    )
    names = {m.name for m in violations(ms)}
    assert {"torso-tilt", "ground-offset", "facing"} <= names


def test_scale_measures():
    ms = scale_measures({"hips": [1, 1, 1], "spine": [1, 0, 1], "head": [-1, 1, 1]})
    assert [m.bone for m in violations(ms)] == ["spine", "head"]
    assert by_name(ms, "min-scale")["head"] == -1


def test_measures_tolerate_missing_and_degenerate_bones():
    assert measure_all({}, np.zeros((0, 4, 4))) == [Measure("hips", "height", 0.0, "m")]
    _n, _p, world, index = build_rig()
    zero = np.tile(np.eye(4), (len(world), 1, 1))
    ms = measure_all(index, zero)  # every joint at the origin: no directions, no ratios
    assert {m.name for m in ms} <= {"height"}
    assert measure_all({"hips": 999, "spine": -1}, world)[0].value == 0.0


def _parent_of_node():
    _n, parents, _w, index = build_rig()
    return [int(p) for p in parents], index


def test_check_hierarchy_clean():
    parent_of, index = _parent_of_node()
    assert check_hierarchy(index, parent_of) == []


def test_check_hierarchy_problems():
    parent_of, index = _parent_of_node()
    bones = dict(index)
    del bones["chest"]  # upperChest needs its parent
    bones["leftHand"] = index["rightLowerArm"]  # now shares a node
    ptrs = {b: f"/p/{b}" for b in bones}
    probs = check_hierarchy(bones, parent_of, ptrs)
    kinds = {(p.kind, p.params.get("bone")) for p in probs}
    assert (MISSING_PARENT, "upperChest") in kinds
    shared = [p for p in probs if p.kind == SHARED_NODE]
    # reported on the later bone in spec order, naming the earlier one
    assert [(p.pointer, p.params["other"]) for p in shared] == [("/p/rightLowerArm", "leftHand")]
    # leftHand's node is no longer below leftLowerArm
    assert (NOT_DESCENDANT, "leftHand") in kinds


def test_check_hierarchy_skips_absent_parent_bones():
    parent_of, index = _parent_of_node()
    bones = {b: n for b, n in index.items() if b not in ("upperChest", "leftShoulder", "neck")}
    # neck/shoulder/upperChest are optional and need no parent: skipped over
    assert check_hierarchy(bones, parent_of) == []
    parent_of[index["leftFoot"]] = index["rightLowerLeg"]
    probs = check_hierarchy(bones, parent_of)
    assert [(p.kind, p.params["bone"], p.params["parent"]) for p in probs] == [
        (NOT_DESCENDANT, "leftFoot", "leftLowerLeg")
    ]


def test_check_hierarchy_bad_input():
    parent_of, index = _parent_of_node()
    probs = check_hierarchy(
        {"hips": 10_000, "spine": True, "head": index["head"]}, parent_of, root_pointer="/h"
    )
    kinds = [p.kind for p in probs]
    assert kinds.count(BAD_NODE) == 2 and MISSING_REQUIRED in kinds
    loop = list(parent_of)
    loop[index["hips"]] = index["spine"]
    assert CYCLE in [p.kind for p in check_hierarchy(index, loop)]
