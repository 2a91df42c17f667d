"""VRM humanoid bone tables: names, required set, parent table, 0.x renames.

Sources: vrm-specification ``specification/VRMC_vrm-1.0/humanoid.md`` (the
"Parent Bone" and "Needs Parent Bone" columns) and three-vrm's
``VRMHumanBoneParentMap.ts`` / ``VRMRequiredHumanBoneName.ts``, which agree.
"""

from __future__ import annotations

from collections.abc import Container

_FINGERS = ("Thumb", "Index", "Middle", "Ring", "Little")
_THUMB_JOINTS = ("Metacarpal", "Proximal", "Distal")
_FINGER_JOINTS = ("Proximal", "Intermediate", "Distal")


def _finger_names(side: str) -> list[str]:
    out: list[str] = []
    for finger in _FINGERS:
        joints = _THUMB_JOINTS if finger == "Thumb" else _FINGER_JOINTS
        out.extend(f"{side}{finger}{j}" for j in joints)
    return out


#: VRM 1.0 humanoid bone names in the order of humanoid.md's tables.
BONE_NAMES: tuple[str, ...] = (
    "hips",
    "spine",
    "chest",
    "upperChest",
    "neck",
    "head",
    "leftEye",
    "rightEye",
    "jaw",
    "leftUpperLeg",
    "leftLowerLeg",
    "leftFoot",
    "leftToes",
    "rightUpperLeg",
    "rightLowerLeg",
    "rightFoot",
    "rightToes",
    "leftShoulder",
    "leftUpperArm",
    "leftLowerArm",
    "leftHand",
    "rightShoulder",
    "rightUpperArm",
    "rightLowerArm",
    "rightHand",
    *_finger_names("left"),
    *_finger_names("right"),
)

REQUIRED: frozenset[str] = frozenset(
    {
        "hips",
        "spine",
        "head",
        "leftUpperLeg",
        "leftLowerLeg",
        "leftFoot",
        "rightUpperLeg",
        "rightLowerLeg",
        "rightFoot",
        "leftUpperArm",
        "leftLowerArm",
        "leftHand",
        "rightUpperArm",
        "rightLowerArm",
        "rightHand",
    }
)


def _parents() -> dict[str, str | None]:
    p: dict[str, str | None] = {
        "hips": None,
        "spine": "hips",
        "chest": "spine",
        "upperChest": "chest",
        "neck": "upperChest",
        "head": "neck",
        "leftEye": "head",
        "rightEye": "head",
        "jaw": "head",
    }
    for side in ("left", "right"):
        p[f"{side}UpperLeg"] = "hips"
        p[f"{side}LowerLeg"] = f"{side}UpperLeg"
        p[f"{side}Foot"] = f"{side}LowerLeg"
        p[f"{side}Toes"] = f"{side}Foot"
        # The spec hangs the shoulders on upperChest even though upperChest
        # is optional; the nearest present ancestor stands in (see ancestor_bone).
        p[f"{side}Shoulder"] = "upperChest"
        p[f"{side}UpperArm"] = f"{side}Shoulder"
        p[f"{side}LowerArm"] = f"{side}UpperArm"
        p[f"{side}Hand"] = f"{side}LowerArm"
        for finger in _FINGERS:
            joints = _THUMB_JOINTS if finger == "Thumb" else _FINGER_JOINTS
            prev = f"{side}Hand"
            for j in joints:
                p[f"{side}{finger}{j}"] = prev
                prev = f"{side}{finger}{j}"
    return {b: p[b] for b in BONE_NAMES}


#: bone -> parent bone (None for hips), humanoid.md's "Parent Bone" column.
PARENT: dict[str, str | None] = _parents()

#: Bones whose table parent MUST be present ("Needs Parent Bone: Yes"):
#: upperChest and the 2nd/3rd joint of every finger.
NEEDS_PARENT: frozenset[str] = frozenset(
    ["upperChest"]
    + [
        b
        for b in BONE_NAMES
        if any(f in b for f in _FINGERS)
        and not b.endswith(("Metacarpal",))
        and not (b.endswith("Proximal") and "Thumb" not in b)
    ]
)

#: VRM 0.x humanoid bone names (VRM/schema/vrm.humanoid.bone.schema.json).
V0_TO_V1: dict[str, str] = {b: b for b in BONE_NAMES if "Thumb" not in b}
for _side in ("left", "right"):
    # 0.x followed Unity's thumb naming, one joint shifted against 1.0.
    V0_TO_V1[f"{_side}ThumbProximal"] = f"{_side}ThumbMetacarpal"
    V0_TO_V1[f"{_side}ThumbIntermediate"] = f"{_side}ThumbProximal"
    V0_TO_V1[f"{_side}ThumbDistal"] = f"{_side}ThumbDistal"
V1_TO_V0: dict[str, str] = {v: k for k, v in V0_TO_V1.items()}
V0_BONE_NAMES: frozenset[str] = frozenset(V0_TO_V1)


def ancestor_bone(bone: str, present: Container[str]) -> str | None:
    """Nearest bone up the parent table that is in ``present`` (None if none)."""
    p = PARENT.get(bone)
    while p is not None and p not in present:
        p = PARENT[p]
    return p


def mirror(bone: str) -> str:
    """The other side's bone (``leftHand`` <-> ``rightHand``); others unchanged."""
    if bone.startswith("left"):
        return "right" + bone[4:]
    if bone.startswith("right"):
        return "left" + bone[5:]
    return bone


def side_of(bone: str) -> int:
    """+1 for left bones, -1 for right bones, 0 for the centre line."""
    return 1 if bone.startswith("left") else -1 if bone.startswith("right") else 0
