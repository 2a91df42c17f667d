"""The VRM humanoid tables against humanoid.md."""

from __future__ import annotations

from skelcli.model.humanoid.bones import (
    BONE_NAMES,
    NEEDS_PARENT,
    PARENT,
    REQUIRED,
    V0_BONE_NAMES,
    V0_TO_V1,
    V1_TO_V0,
    ancestor_bone,
    mirror,
    side_of,
)


def test_counts_and_order():
    assert len(BONE_NAMES) == 55 == len(set(BONE_NAMES))
    assert BONE_NAMES[:9] == (
        "hips",
        "spine",
        "chest",
        "upperChest",
        "neck",
        "head",
        "leftEye",
        "rightEye",
        "jaw",
    )
    assert BONE_NAMES[25:28] == ("leftThumbMetacarpal", "leftThumbProximal", "leftThumbDistal")
    assert BONE_NAMES[-1] == "rightLittleDistal"
    assert len(REQUIRED) == 15 and set(BONE_NAMES) >= REQUIRED


def test_parents_precede_children_and_match_the_spec():
    for i, b in enumerate(BONE_NAMES):
        p = PARENT[b]
        assert p is None if b == "hips" else BONE_NAMES.index(p) < i
    assert PARENT["neck"] == "upperChest" and PARENT["leftShoulder"] == "upperChest"
    assert PARENT["leftUpperLeg"] == "hips" and PARENT["rightToes"] == "rightFoot"
    assert PARENT["leftThumbMetacarpal"] == "leftHand"
    assert PARENT["leftThumbProximal"] == "leftThumbMetacarpal"
    assert PARENT["rightLittleDistal"] == "rightLittleIntermediate"


def test_needs_parent_column():
    assert "upperChest" in NEEDS_PARENT
    assert {
        "neck",
        "head",
        "leftUpperArm",
        "leftShoulder",
        "leftThumbMetacarpal",
        "leftIndexProximal",
        "hips",
    }.isdisjoint(NEEDS_PARENT)
    assert {
        "leftThumbProximal",
        "leftThumbDistal",
        "rightIndexIntermediate",
        "rightLittleDistal",
    } <= NEEDS_PARENT
    assert len(NEEDS_PARENT) == 1 + 2 * 5 * 2


def test_v0_thumb_renames():
    assert V0_TO_V1["leftThumbProximal"] == "leftThumbMetacarpal"
    assert V0_TO_V1["leftThumbIntermediate"] == "leftThumbProximal"
    assert V0_TO_V1["rightThumbDistal"] == "rightThumbDistal"
    assert V0_TO_V1["leftIndexIntermediate"] == "leftIndexIntermediate"
    assert "leftThumbMetacarpal" not in V0_BONE_NAMES
    assert len(V0_TO_V1) == 55 and set(V0_TO_V1.values()) == set(BONE_NAMES)
    assert all(V0_TO_V1[V1_TO_V0[b]] == b for b in BONE_NAMES)


def test_helpers():
    assert ancestor_bone("neck", {"hips", "spine", "chest"}) == "chest"
    assert ancestor_bone("leftUpperArm", {"hips", "spine"}) == "spine"
    assert ancestor_bone("hips", {"hips"}) is None
    assert mirror("leftHand") == "rightHand" and mirror("rightEye") == "leftEye"
    assert mirror("head") == "head"
    assert (side_of("leftToes"), side_of("rightToes"), side_of("spine")) == (1, -1, 0)
