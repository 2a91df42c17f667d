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
_TOP = ("head", "neck", "upperChest", "chest")


def not_humanoid(bones: Mapping[str, int], rest_world: np.ndarray) -> str | None:
    """Why the mapped skeleton is no humanoid, or None when nothing says so."""
    pos = {b: np.asarray(rest_world[n])[:3, 3] for b, n in bones.items()}
    reasons = []
    top = next((b for b in _TOP if b in pos), None)
    spine_deg = None
    if "hips" in pos and top is not None:
        d = pos[top] - pos["hips"]
        n = float(np.linalg.norm(d))
        if n > 1e-9:
            spine_deg = math.degrees(math.acos(max(-1.0, min(1.0, d[1] / n))))
            if spine_deg > SPINE_DEG:
                reasons.append(f"its spine runs horizontal (hips→{top} {spine_deg:.0f}° from up)")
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
