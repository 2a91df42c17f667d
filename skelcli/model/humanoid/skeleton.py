"""Place humanoid bones from the shape of a rest-pose skeleton alone.

Used where names say nothing (``joint1..jointN``). Assumptions, all in the
rest pose: +Y is up; the legs are the two chains that reach furthest down
from the hips; the arms branch sideways from the upper spine; the body faces
where the toes point (else where the eyes sit, else +Z, VRM 1.0's facing);
the character's left is up x forward (+X when facing +Z); palms are roughly
down so the thumb is the finger chain furthest forward (judged at its second
joint, as the metacarpal may start at the wrist) and index..little follow by
how far forward their first joints sit. The torso is only read where the arms
branch off it; hands get fingers only with exactly five finger chains.
"""

from __future__ import annotations

import numpy as np

# Fractions of the skeleton height (max y - min y of all joints).
SIGNIFICANT = 0.05  # a child subtree reaching less far is ignored (twist/tip leaves)
LEG_DROP = 0.3  # a leg reaches at least this far below its start
SPINE_RISE = 0.2  # the spine subtree rises at least this far above the hips
ARM_REACH = 0.15  # an arm reaches at least this far sideways from the spine
CHILD_EPS = 0.005  # children closer than this count as coincident markers

# Confidences of skeleton placements: below any name hit (>= 0.9), rougher
# the further the guess is from the robust core (hips, limbs).
CONFIDENCE = {
    "hips": 0.8,
    "leg": 0.8,
    "toes": 0.7,
    "spine": 0.75,
    "chest": 0.65,
    "upperChest": 0.6,
    "neck": 0.65,
    "head": 0.75,
    "eye": 0.6,
    "shoulder": 0.65,
    "arm": 0.8,
    "thumb": 0.55,
    "finger": 0.5,
}


class _Rig:
    def __init__(self, parents: np.ndarray, rest_world: np.ndarray) -> None:
        self.n = len(parents)
        self.parents = [int(p) for p in parents]
        self.pos = np.asarray(rest_world, dtype=np.float64)[:, :3, 3]
        self.children: list[list[int]] = [[] for _ in range(self.n)]
        self.depth = [0] * self.n
        for j, p in enumerate(self.parents):
            if 0 <= p < j:  # parents precede children; anything else is a root
                self.children[p].append(j)
                self.depth[j] = self.depth[p] + 1
            else:
                self.parents[j] = -1
        ys = self.pos[:, 1]
        self.height = float(ys.max() - ys.min()) if self.n else 0.0
        self.ymin, self.ymax, _ = self.reduce(ys)
        self.size = self.reduce(np.ones(self.n))[2]
        # subtree bounding boxes, for how far a child's subtree reaches
        lo_hi = [self.reduce(self.pos[:, k]) for k in range(3)] if self.n else []
        self.bmin = np.stack([t[0] for t in lo_hi], axis=1) if self.n else np.zeros((0, 3))
        self.bmax = np.stack([t[1] for t in lo_hi], axis=1) if self.n else np.zeros((0, 3))

    def reduce(self, v: np.ndarray) -> tuple[np.ndarray, ...]:
        """Subtree min / max (and sum) of a per-joint value."""
        # Python floats: a per-joint loop over numpy scalars costs several times as much
        lo, hi, tot = (np.asarray(v, dtype=float).tolist() for _ in range(3))
        for j in range(self.n - 1, -1, -1):
            p = self.parents[j]
            if p >= 0:
                lo[p] = min(lo[p], lo[j])
                hi[p] = max(hi[p], hi[j])
                tot[p] += tot[j]
        return np.array(lo), np.array(hi), np.array(tot)

    def dist(self, a: int, b: int) -> float:
        return float(np.linalg.norm(self.pos[a] - self.pos[b]))

    def reach(self, c: int, j: int) -> float:
        """How far the subtree of ``c`` gets from joint ``j`` (by its bounding box)."""
        p = self.pos[j]
        return float(np.linalg.norm(np.maximum(self.bmax[c] - p, p - self.bmin[c])))

    def sig_children(self, j: int) -> list[int]:
        return [c for c in self.children[j] if self.reach(c, j) > SIGNIFICANT * self.height]


def _horizontal(v: np.ndarray) -> np.ndarray:
    return np.array([v[0], 0.0, v[2]])


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else None


def skeleton_map(parents: np.ndarray, rest_world: np.ndarray) -> dict[str, tuple[int, float]]:
    """bone -> (joint index, confidence) guessed from the rest pose."""
    rig = _Rig(parents, rest_world)
    if rig.n == 0 or rig.height <= 0:
        return {}
    found = _find_hips(rig)
    if found is None:
        return {}
    hips, legs, up_child = found
    out: dict[str, tuple[int, float]] = {"hips": (hips, CONFIDENCE["hips"])}
    chains = [_leg_chain(rig, s) for s in legs]
    side = _unit(_horizontal(rig.pos[legs[1]] - rig.pos[legs[0]]))
    if side is None:
        side = _unit(
            _horizontal(rig.pos[chains[1][0][-1]] - rig.pos[chains[0][0][-1]])
        )  # the chains' ends
    if side is None:
        side = np.array([1.0, 0.0, 0.0])
    torso = _torso(rig, up_child, side)
    forward = _forward(rig, chains, torso, side)
    left = np.cross([0.0, 1.0, 0.0], forward)

    order = sorted(range(2), key=lambda k: -float(np.dot(rig.pos[legs[k]] - rig.pos[hips], left)))
    for name, k in zip(("left", "right"), order):
        for bone, j in chains[k][1].items():
            conf = CONFIDENCE["toes" if bone == "Toes" else "leg"]
            out[name + bone] = (j, conf)
    if torso is not None:
        out.update(torso["bones"])
        arms = torso["arms"]
        base = torso["branch"]
        order = sorted(
            range(len(arms)),
            key=lambda k: -float(np.dot(rig.pos[arms[k][-1]] - rig.pos[base], left)),
        )
        for name, k in zip(("left", "right"), order):
            out.update({name + b: v for b, v in _arm(rig, arms[k], forward).items()})
        eyes = torso.get("eyes")
        if eyes:
            a, b = sorted(eyes, key=lambda j: -float(np.dot(rig.pos[j], left)))
            out["leftEye"] = (a, CONFIDENCE["eye"])
            out["rightEye"] = (b, CONFIDENCE["eye"])
    return out


def _find_hips(rig: _Rig) -> tuple[int, list[int], int] | None:
    """Root-most joint with a spine going up and two legs going down."""
    h = rig.height
    for j in sorted(range(rig.n), key=lambda k: (rig.depth[k], k)):
        kids = rig.sig_children(j)
        if len(kids) < 2:
            continue
        y = rig.pos[j, 1]
        ups = [
            c
            for c in kids
            if rig.ymax[c] - y > SPINE_RISE * h and rig.ymax[c] - y > y - rig.ymin[c]
        ]
        legs: list[int] = []
        for c in kids:
            if c in ups:
                continue
            below = [g for g in rig.sig_children(c) if rig.ymin[g] < rig.pos[c, 1] - LEG_DROP * h]
            if len(below) >= 2:  # a pelvis node carrying both thighs
                legs.extend(below)
            elif rig.ymin[c] < y - LEG_DROP * h:
                legs.append(c)
        if ups and len(legs) >= 2:
            legs = sorted(legs, key=lambda c: (rig.ymin[c], c))[:2]
            up = max(ups, key=lambda c: (rig.ymax[c], -c))
            return j, legs, up
    return None


def _follow(rig: _Rig, start: int, score) -> list[int]:
    """Chain from ``start`` always stepping to the child with the best score."""
    chain = [start]
    while rig.children[chain[-1]]:
        chain.append(max(rig.children[chain[-1]], key=lambda c: (score(c), -c)))
    return chain


def _leg_chain(rig: _Rig, start: int) -> tuple[list[int], dict[str, int]]:
    chain = _follow(rig, start, lambda c: -rig.ymin[c])
    # the foot is the ankle (humanoid.md), the first joint below the knee standing near the
    # ground (a fifth of the leg's drop: an ankle stands ~7 % of the height up, a knee ~28 %);
    # the toes are the joint after it
    low = min(float(rig.pos[j, 1]) for j in chain)
    drop = float(rig.pos[chain[0], 1]) - low
    foot = next(
        (k for k in range(2, len(chain)) if float(rig.pos[chain[k], 1]) - low <= 0.2 * drop),
        len(chain) - 1,
    )
    bones: dict[str, int] = {}
    if foot >= 2:
        mid = 0.5 * (rig.pos[chain[0], 1] + rig.pos[chain[foot], 1])
        knee = min(chain[1:foot], key=lambda j: abs(rig.pos[j, 1] - mid))
        bones = {"UpperLeg": chain[0], "LowerLeg": knee, "Foot": chain[foot]}
        if foot + 1 < len(chain):
            bones["Toes"] = chain[foot + 1]
    return chain, bones


def _torso(rig: _Rig, start: int, side: np.ndarray) -> dict | None:
    """Spine chain, the joint where the arms branch, neck, head and eyes."""
    h = rig.height
    sidep = rig.pos @ side
    smin, smax, _ = rig.reduce(sidep)
    chain, branch, arms = [], None, []
    cur = start
    while True:
        chain.append(cur)
        kids = rig.sig_children(cur)
        s0 = sidep[cur]
        wide = [
            c
            for c in kids
            if max(smax[c] - s0, s0 - smin[c]) > ARM_REACH * h
            and max(smax[c] - s0, s0 - smin[c]) > rig.ymax[c] - rig.pos[cur, 1]
        ]
        if len({np.sign(smax[c] + smin[c] - 2 * s0) for c in wide}) >= 2:
            branch = cur
            lo = min(wide, key=lambda c: smin[c])
            hi = max(wide, key=lambda c: smax[c])
            # each arm follows the child reaching furthest out on its side
            arms = [_follow(rig, lo, lambda g: -smin[g]), _follow(rig, hi, lambda g: smax[g])]
            rest = [c for c in kids if c not in (lo, hi)]
            break
        if not kids:
            return None
        cur = max(kids, key=lambda c: (rig.ymax[c], -c))
    bones: dict[str, tuple[int, float]] = {"spine": (chain[0], CONFIDENCE["spine"])}
    if len(chain) >= 2:
        ci = max(1, (len(chain) - 1) // 2)  # the middle of a long (UE5) spine
        bones["chest"] = (chain[ci], CONFIDENCE["chest"])
    if len(chain) >= 3:
        bones["upperChest"] = (chain[-1], CONFIDENCE["upperChest"])
    out = {"bones": bones, "branch": branch, "arms": arms}
    ups = [c for c in rest if rig.ymax[c] - rig.pos[branch, 1] > SIGNIFICANT * h]
    if not ups:
        return out
    neck = _follow(rig, max(ups, key=lambda c: (rig.ymax[c], -c)), lambda c: rig.ymax[c])
    head_i = next(
        (
            k
            for k, j in enumerate(neck)
            if len([c for c in rig.children[j] if rig.dist(c, j) > CHILD_EPS * h]) >= 2
        ),
        None,
    )
    if head_i is None:
        head_i = 1 if len(neck) >= 2 else 0
    if head_i > 0:
        bones["neck"] = (neck[0], CONFIDENCE["neck"])
    head = neck[head_i]
    bones["head"] = (head, CONFIDENCE["head"])
    # eyes are leaves (or carry only markers): a pair of chains (ears, antennae) is not
    kids = [
        c
        for c in rig.children[head]
        if rig.dist(c, head) > CHILD_EPS * h and rig.reach(c, c) <= CHILD_EPS * h
    ]
    pairs = [
        (a, b)
        for a in kids
        for b in kids
        if a < b
        and (sidep[a] - sidep[head]) * (sidep[b] - sidep[head]) < 0
        and abs(rig.pos[a, 1] - rig.pos[b, 1]) < 0.02 * h
        and abs(abs(sidep[a] - sidep[head]) - abs(sidep[b] - sidep[head])) < 0.02 * h
    ]
    if len(pairs) == 1:
        out["eyes"] = pairs[0]
    return out


def _forward(rig: _Rig, legs: list, torso: dict | None, side: np.ndarray) -> np.ndarray:
    """Facing: toes first, then eyes, else the +Z-most of the two horizontals."""
    v = np.zeros(3)
    for _chain, bones in legs:
        if "Toes" in bones:
            v += _horizontal(rig.pos[bones["Toes"]] - rig.pos[bones["Foot"]])
    if _unit(v) is None and torso and torso.get("eyes"):
        a, b = torso["eyes"]
        head = torso["bones"]["head"][0]
        v = _horizontal(0.5 * (rig.pos[a] + rig.pos[b]) - rig.pos[head])
    perp = np.cross(side, [0.0, 1.0, 0.0])  # a horizontal normal to the sideways axis
    if _unit(v) is None:
        v = perp if perp[2] >= 0 else -perp
    f = perp if float(np.dot(perp, v)) >= 0 else -perp
    return f / np.linalg.norm(f)


def _thumb(rig: _Rig, hand: int, chains: list[list[int]], fwd) -> list[int]:
    """The thumb opposes the fingers: the chain whose direction (its base to its tip) departs
    most from the others' mean; where no chain stands out by 10°, the one furthest forward."""
    dirs = []
    for ch in chains:
        d = rig.pos[ch[-1]] - rig.pos[hand]
        n = float(np.linalg.norm(d))
        dirs.append(d / n if n > 0 else d)
    away = []
    for k in range(len(chains)):
        rest = np.mean([dirs[i] for i in range(len(chains)) if i != k], axis=0)
        c = float(np.dot(dirs[k], rest) / max(float(np.linalg.norm(rest)), 1e-12))
        away.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
    order = np.argsort(away)[::-1]
    if away[order[0]] - away[order[1]] > 10.0:
        return chains[int(order[0])]
    return max(chains, key=lambda ch: fwd(ch[min(1, len(ch) - 1)]))


def _arm(rig: _Rig, chain: list[int], forward: np.ndarray) -> dict[str, tuple[int, float]]:
    h = rig.height

    def is_finger(c: int) -> bool:
        return bool(rig.children[c])

    hand_i = next(
        (
            k
            for k, j in enumerate(chain)
            if k >= 2 and sum(is_finger(c) for c in rig.children[j]) >= 3
        ),
        None,
    )
    fingers = hand_i is not None
    if hand_i is None:
        hand_i = len(chain) - 1
    if hand_i < 1:
        return {}
    hand = chain[hand_i]
    before = chain[:hand_i]
    out: dict[str, tuple[int, float]] = {}
    # the clavicle is the short link first: shorter than 0.4 of the shoulder-to-wrist reach
    # (an upper arm is half of it)
    if len(before) >= 3 and rig.dist(before[0], before[1]) < 0.4 * rig.dist(before[1], hand):
        out["Shoulder"] = (before[0], CONFIDENCE["shoulder"])
        before = before[1:]
    out["UpperArm"] = (before[0], CONFIDENCE["arm"])
    if len(before) >= 2:
        lower = min(before[1:], key=lambda j: abs(rig.dist(j, before[0]) - rig.dist(j, hand)))
        out["LowerArm"] = (lower, CONFIDENCE["arm"])
    out["Hand"] = (hand, CONFIDENCE["arm"] if fingers else CONFIDENCE["arm"] - 0.1)
    if not fingers:
        return out
    starts = [c for c in rig.children[hand] if is_finger(c) and rig.dist(c, hand) < 0.25 * h]
    if len(starts) != 5:
        return out  # with four or six chains which is which is a guess too far
    chains = [_follow(rig, c, lambda g: rig.size[g]) for c in starts]

    def fwd(j: int) -> float:
        return float(np.dot(rig.pos[j] - rig.pos[hand], forward))

    thumb = _thumb(rig, hand, chains, fwd)
    others = sorted((ch for ch in chains if ch is not thumb), key=lambda ch: -fwd(ch[0]))
    for j, part in zip(thumb, ("Metacarpal", "Proximal", "Distal")):
        out["Thumb" + part] = (j, CONFIDENCE["thumb"])
    for ch, finger in zip(others, ("Index", "Middle", "Ring", "Little")):
        if len(ch) >= 4 and rig.dist(ch[0], ch[1]) > 1.8 * rig.dist(ch[1], ch[2]):
            ch = ch[1:]  # a long metacarpal (UE5) is not a humanoid bone
        for j, part in zip(ch, ("Proximal", "Intermediate", "Distal")):
            out[finger + part] = (j, CONFIDENCE["finger"])
    return out
