"""Whether a mapped skeleton has a humanoid's shape at all, whatever its joints are named (an
animal rig's forelegs are often named ``LeftUpperArm``…): a humanoid's spine stands up and its
hands do not reach the ground. Judged on the rest pose (Y up), from the mapped bones."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

# A spine this far from up runs horizontal (a humanoid leaning 60° at rest is not one).
SPINE_DEG = 60.0
# Hands this close to the lowest foot (of the body's height) reach the ground.
GROUND = 0.2
# The torso above the hips; the steepest departure from up counts (an animal's chest bone
# may sit just above its pelvis, its neck runs forward).
_TOP = ("chest", "upperChest", "neck", "head")


def not_humanoid(bones: Mapping[str, int], rest_world: np.ndarray) -> str | None:
    """Why the mapped skeleton is no humanoid, or None when nothing says so. Without a hips
    bone (a quadruped's names map its hind legs and neck, not its pelvis) the thighs' midpoint
    stands for it."""
    pos = {b: np.asarray(rest_world[n])[:3, 3] for b, n in bones.items()}
    reasons = []
    base, base_name = pos.get("hips"), "hips"
    if base is None and "leftUpperLeg" in pos and "rightUpperLeg" in pos:
        base, base_name = (pos["leftUpperLeg"] + pos["rightUpperLeg"]) / 2, "thighs"
    worst: tuple[float, str] | None = None
    for top in (b for b in _TOP if b in pos and base is not None):
        d = pos[top] - base
        n = float(np.linalg.norm(d))
        if n > 1e-9:
            deg = math.degrees(math.acos(max(-1.0, min(1.0, d[1] / n))))
            worst = max(worst or (deg, top), (deg, top))
    if worst is not None and worst[0] > SPINE_DEG:
        reasons.append(
            f"its spine runs horizontal ({base_name}→{worst[1]} {worst[0]:.0f}° from up)"
        )
    feet = [
        pos[b][1] for b in ("leftFoot", "rightFoot", "leftLowerLeg", "rightLowerLeg") if b in pos
    ]
    hands = [
        pos[b][1] for b in ("leftHand", "rightHand", "leftLowerArm", "rightLowerArm") if b in pos
    ]
    ys = np.array([p[1] for p in pos.values()])
    height = float(ys.max() - ys.min()) if len(ys) else 0.0
    if feet and len(hands) >= 2 and height > 0:
        ground = min(feet)
        if max(hands) - ground < GROUND * height and "hips" in pos and max(hands) < pos["hips"][1]:
            reasons.append("all four limbs reach the ground")
    return " and ".join(reasons) if reasons else None


__all__ = ["not_humanoid"]
