"""auto_map on hand-built rigs: by every convention's names, and by shape alone."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from test_humanoid_rig import build_rig

from skelcli.model.humanoid import auto_map
from skelcli.model.humanoid.bones import BONE_NAMES, REQUIRED
from skelcli.model.humanoid.names import conventions, match_names, reverse_table
from skelcli.model.humanoid.skeleton import skeleton_map

CONVENTIONS = sorted(conventions())
BODY = [b for b in BONE_NAMES if b != "jaw"]  # the hand-built rig has no jaw


MOCAP = {"cmu", "cmu_max", "cmu_asf"}  # mocap skeletons: no finger chains, >= 26 bones


def test_all_conventions_load():
    assert CONVENTIONS == [
        "biped", "cc", "cmu", "cmu_asf", "cmu_max", "mixamo", "mmd", "poser", "rigify", "rokoko",
        "unity", "unreal",
    ]  # fmt: skip
    for name, conv in conventions().items():
        named = {b for b in conv.bones.values() if b}
        assert conv.source and len(named) >= (26 if name in MOCAP else 52), name


@pytest.mark.parametrize("conv", CONVENTIONS)
def test_convention_names_map_exactly(conv):
    names, parents, world, index = build_rig()
    rev = reverse_table(conventions()[conv])
    renamed = [rev.get(n, f"x{k}") for k, n in enumerate(names)]
    am = auto_map(renamed, parents, world, list(range(100, 100 + len(names))))
    assert am.convention == conv
    for bone in BODY:
        assert am.matches[bone].joint == index[bone], bone
        assert am.matches[bone].node == 100 + index[bone]
        if bone in rev:
            assert (am.matches[bone].method, am.matches[bone].confidence) == (f"name:{conv}", 1.0)
        else:
            assert am.matches[bone].method == "skeleton"
    assert am.missing_required == [] and am.unmapped_joints == [0]


def test_skeleton_only_rig_maps_every_bone():
    names, parents, world, index = build_rig()
    am = auto_map([f"joint{k}" for k in range(len(names))], parents, world, list(range(len(names))))
    assert am.convention is None
    assert {b: m.joint for b, m in am.matches.items()} == {b: index[b] for b in BODY}
    assert {m.method for m in am.matches.values()} == {"skeleton"}
    assert all(0.5 <= m.confidence <= 0.8 for m in am.matches.values())


@pytest.mark.parametrize("turn", [180, 90, -90, 30])
def test_skeleton_follows_the_facing(turn):
    # a rig facing -Z has its left leg at -X: the toes say which way it faces
    _names, parents, world, index = build_rig(turn=turn)
    got = {b: j for b, (j, _c) in skeleton_map(parents, world).items()}
    assert got == {b: index[b] for b in BODY}


def test_skeleton_with_twist_leaves_tips_and_props():
    _names, parents, world, index = build_rig(extras=True)
    got = {b: j for b, (j, _c) in skeleton_map(parents, world).items()}
    assert got == {b: index[b] for b in BODY}


def test_skeleton_without_optional_bones():
    drop = (
        "chest",
        "upperChest",
        "neck",
        "leftShoulder",
        "rightShoulder",
        "leftToes",
        "rightToes",
        "leftEye",
        "rightEye",
    )
    names, parents, world, index = build_rig(exclude=drop)
    am = auto_map([""] * len(names), parents, world, list(range(len(names))))
    assert am.missing_required == []
    for b in REQUIRED:
        assert am.matches[b].joint == index[b], b


def test_no_arms_reports_missing_required():
    arms = tuple(
        b
        for b in BONE_NAMES
        if any(
            k in b
            for k in ("Shoulder", "Arm", "Hand", "Thumb", "Index", "Middle", "Ring", "Little")
        )
    )
    names, parents, world, _index = build_rig(exclude=arms)
    am = auto_map(names, parents, world, list(range(len(names))))
    assert am.missing_required == [
        "leftUpperArm",
        "leftLowerArm",
        "leftHand",
        "rightUpperArm",
        "rightLowerArm",
        "rightHand",
    ]


def test_empty_and_degenerate_input():
    am = auto_map([], np.zeros(0, int), np.zeros((0, 4, 4)), [])
    assert am.matches == {} and len(am.missing_required) == 15 and am.unmapped_joints == []
    am = auto_map(["a", "b"], np.array([-1, 0]), np.tile(np.eye(4), (2, 1, 1)), [0, 1])
    assert am.matches == {} and am.unmapped_joints == [0, 1]
    # a parent after its child is treated as a root, so cycles never loop
    am = auto_map(["Hips", "Spine"], np.array([1, 0]), np.tile(np.eye(4), (2, 1, 1)), [5, 6])
    assert am.bones == {"hips": 5, "spine": 6}
    am = auto_map(["Spine", "Hips"], np.array([1, 0]), np.tile(np.eye(4), (2, 1, 1)), [5, 6])
    assert am.bones == {"hips": 6}


def test_normalised_names():
    names, parents, world, index = build_rig()
    rev = reverse_table(conventions()["mixamo"])
    styles = ["Armature|mixamorig:{}", "mixamorig1:{}", "mixamorig{}", "{}.001"]
    renamed = []
    for k, n in enumerate(names):
        base = rev.get(n, f"x{k}").split(":")[-1]
        renamed.append(styles[k % len(styles)].format(base) if n in rev else base)
    am = auto_map(renamed, parents, world, list(range(len(names))))
    assert am.convention == "mixamo"
    for b in rev:
        assert am.matches[b].joint == index[b], (b, renamed[index[b]])
        assert am.matches[b].method == "name:mixamo"
    suffixed = [b for b in rev if renamed[index[b]].endswith(".001")]
    assert suffixed and {am.matches[b].confidence for b in suffixed} == {0.9}


def test_loose_names_case_and_separators():
    conv = conventions()["unreal"]
    hits = match_names(["Pelvis", "SPINE-01", "Thigh L", "upperarm.l", "neck_01"], conv)
    assert {b: v[0] for b, v in hits.items()} == {
        "hips": (1, 0),
        "spine": (1, 1),
        "leftUpperLeg": (1, 2),
        "leftUpperArm": (1, 3),
        "neck": (0, 4),
    }
    mmd = conventions()["mmd"]
    # full-width digits (NFKC) are the same name
    assert match_names(["左親指0", "左人指1", "右小指３"], mmd) == {
        "leftThumbMetacarpal": [(0, 0)],
        "leftIndexProximal": [(0, 1)],
        "rightLittleDistal": [(0, 2)],
    }


def test_unity_thumb_variant():
    conv = conventions()["unity"]
    godot = match_names(["LeftThumbMetacarpal", "LeftThumbProximal", "LeftThumbDistal"], conv)
    unity = match_names(["LeftThumbProximal", "LeftThumbIntermediate", "LeftThumbDistal"], conv)
    assert {b: v[0][1] for b, v in godot.items()} == {
        "leftThumbMetacarpal": 0,
        "leftThumbProximal": 1,
        "leftThumbDistal": 2,
    }
    assert {b: v[0][1] for b, v in unity.items()} == {
        "leftThumbMetacarpal": 0,
        "leftThumbProximal": 1,
        "leftThumbDistal": 2,
    }
    # VRM 1.0 bone names are the Godot profile's, case aside
    assert set(match_names(list(BONE_NAMES), conv)) == set(BONE_NAMES)


def test_unreal_ue5_spine_variant():
    conv = conventions()["unreal"]
    ue5 = match_names(["pelvis", "spine_01", "spine_02", "spine_03", "spine_04", "spine_05"], conv)
    assert {b: v[0][1] for b, v in ue5.items()} == {
        "hips": 0,
        "spine": 1,
        "chest": 3,
        "upperChest": 5,
    }
    ue4 = match_names(["pelvis", "spine_01", "spine_02", "spine_03"], conv)
    assert {b: v[0][1] for b, v in ue4.items()} == {
        "hips": 0,
        "spine": 1,
        "chest": 2,
        "upperChest": 3,
    }


def test_mmd_two_bone_thumb_variant():
    conv = conventions()["mmd"]
    hits = match_names(["左親指１", "左親指２"], conv)
    assert {b: v[0][1] for b, v in hits.items()} == {
        "leftThumbMetacarpal": 0,
        "leftThumbProximal": 1,
    }


def test_rigify_deform_bones_and_twist_segments():
    names, parents, world, index = build_rig()
    rev = reverse_table(conventions()["rigify"])
    renamed = ["DEF-" + rev[n] if n in rev else f"x{k}" for k, n in enumerate(names)]
    # a twist segment between upper arm and forearm, as Rigify's DEF chain has
    k = index["leftUpperArm"]
    renamed.append("DEF-upper_arm.L.001")
    parents = np.append(parents, k)
    world = np.concatenate([world, world[k : k + 1]])
    world[-1, 0, 3] += 0.1
    am = auto_map(renamed, parents, world, list(range(len(renamed))))
    assert am.convention == "rigify"
    assert am.matches["leftUpperArm"].joint == k
    assert am.unmapped_joints == [0, len(renamed) - 1]


def test_inconsistent_name_loses_to_the_hierarchy():
    names, parents, world, index = build_rig()
    rev = reverse_table(conventions()["mixamo"])
    renamed = [rev.get(n, f"x{k}") for k, n in enumerate(names)]
    # the left hand's name on a node off the arm (under the head)
    renamed[index["leftHand"]] = "hand_thing"
    renamed[index["leftEye"]] = "mixamorig:LeftHand"
    am = auto_map(renamed, parents, world, list(range(len(names))))
    assert am.matches["leftHand"].joint == index["leftHand"]
    assert am.matches["leftHand"].method == "skeleton"
    assert am.matches["leftEye"].method == "skeleton"


def test_vrm_style_names_not_hijacked_by_rigify():
    # VRM's own "spine" is Rigify's hips; the shape must win then
    names, parents, world, index = build_rig()
    pretty = {
        "leftUpperArm": "upper_arm.L",
        "rightUpperArm": "upper_arm.R",
        "leftHand": "hand.L",
        "rightHand": "hand.R",
        "leftShoulder": "shoulder.L",
        "rightShoulder": "shoulder.R",
        "leftFoot": "foot.L",
        "rightFoot": "foot.R",
        "leftUpperLeg": "upper_leg.L",
        "rightUpperLeg": "upper_leg.R",
    }
    renamed = [pretty.get(n, n) for n in names]
    am = auto_map(renamed, parents, world, list(range(len(names))))
    assert am.missing_required == []
    assert {b: m.joint for b, m in am.matches.items() if b in REQUIRED} == {
        b: index[b] for b in REQUIRED
    }


def _with_pelvis(names, parents, world, index):
    """Insert a non-humanoid ``pelvis`` joint between the hips and both thighs (CC/MMD style)."""
    hips = index["hips"]
    new_parent = [int(p) for p in parents] + [hips]
    for leg in ("leftUpperLeg", "rightUpperLeg"):
        new_parent[index[leg]] = len(names)
    names = [*names, "pelvis"]
    world = np.concatenate([world, world[hips : hips + 1]])
    world[-1, 1, 3] -= 0.05
    # parents must precede children: reorder depth-first
    kids = {}
    for j, p in enumerate(new_parent):
        kids.setdefault(p, []).append(j)
    order, stack = [], list(reversed(kids[-1]))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(kids.get(j, [])))
    pos = {j: k for k, j in enumerate(order)}
    parents = np.array([pos[new_parent[j]] if new_parent[j] >= 0 else -1 for j in order])
    return [names[j] for j in order], parents, world[order], {b: pos[j] for b, j in index.items()}


@pytest.mark.parametrize("conv", ["cc", "mmd", None])
def test_pelvis_node_between_hips_and_legs(conv):
    names, parents, world, index = _with_pelvis(*build_rig())
    pelvis = names.index("pelvis")
    if conv:
        rev = reverse_table(conventions()[conv])
        names = [rev.get(n, f"x{k}") for k, n in enumerate(names)]
    else:
        names = [f"n{k}" for k in range(len(names))]
    am = auto_map(names, parents, world, list(range(len(names))))
    assert {b: m.joint for b, m in am.matches.items()} == {b: index[b] for b in BODY}
    assert am.unmapped_joints == [0, pelvis]


@pytest.mark.parametrize("turn", [0, 180])
def test_skeleton_on_an_a_pose(turn):
    from test_humanoid_rig import rest_positions

    _names, parents, world, index = build_rig(rest_positions(arm_angle=40), turn=turn)
    got = {b: j for b, (j, _c) in skeleton_map(parents, world).items()}
    assert got == {b: index[b] for b in BODY}


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(
    st.lists(
        st.tuples(
            st.floats(0, 1),
            st.floats(-1, 1),
            st.floats(-1, 2),
            st.floats(-1, 1),
            st.sampled_from(["Hips", "spine_01", "thigh_l", "LeftHand", "x", ""]),
        ),
        min_size=0,
        max_size=40,
    )
)
# found by a random run: two legs from the hips whose first joints sit on one vertical line
@example(
    rows=[
        (0.0, 0.0, 1.0, 0.0, "Hips"),
        (0.0, 0.0, 0.0, 0.0, "Hips"),
        (0.0, 0.0, 0.0, 0.0, "Hips"),
        (0.0, 0.0, 2.0, 0.0, "Hips"),
    ]
)
def test_auto_map_never_raises_on_random_trees(rows):
    n = len(rows)
    parents = np.array([int(r[0] * k) if k else -1 for k, r in enumerate(rows)])
    world = np.tile(np.eye(4), (n, 1, 1))
    for k, r in enumerate(rows):
        world[k, :3, 3] = r[1:4]
    am = auto_map([r[4] for r in rows], parents, world, list(range(n)))
    joints = [m.joint for m in am.matches.values()]
    assert len(joints) == len(set(joints))
    assert sorted(joints + am.unmapped_joints) == list(range(n))
    assert all(0 <= m.confidence <= 1 for m in am.matches.values())
