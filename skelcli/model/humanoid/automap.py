"""Automatic humanoid map for a rig without one: by names, then by shape.

Names are tried against every bundled convention (``conventions/*.json``);
the convention hitting the most bones wins. A name hit is kept when it agrees
with the hierarchy (the nearest mapped ancestor bone per the parent table is
an ancestor joint). Bones still missing come from :mod:`.skeleton`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .bones import BONE_NAMES, PARENT, REQUIRED, ancestor_bone
from .names import EXACT, LOOSE, base_key, conventions, match_names
from .skeleton import skeleton_map
from .tokens import token_candidates

# Confidence of a name hit that agrees with the hierarchy, by tier: an exact
# table name is certain; a case/separator-insensitive or de-suffixed one is
# almost so (``Spine_01`` vs ``spine01`` can only mean one thing per table).
NAME_CONFIDENCE = {EXACT: 1.0, LOOSE: 0.95}
SUFFIX_CONFIDENCE = 0.9
# A name hit contradicting the hierarchy, used only when shape finds nothing.
INCONSISTENT_CONFIDENCE = 0.4
# A bone read from the generic words of a name (tokens.json) that agrees with the hierarchy:
# below a convention's own names, above any shape guess (<= 0.8).
TOKEN_CONFIDENCE = 0.85
# The hips placed above named thighs when the joint named hips is not (a structural guess).
SHAPE_HIPS_CONFIDENCE = 0.75


@dataclass
class BoneMatch:
    """Where one bone was placed, how sure, and how (``name:<conv>``/``skeleton``)."""

    joint: int
    node: int
    confidence: float
    method: str


@dataclass
class AutoMap:
    """Result of :func:`auto_map`."""

    matches: dict[str, BoneMatch] = field(default_factory=dict)
    convention: str | None = None
    missing_required: list[str] = field(default_factory=list)
    unmapped_joints: list[int] = field(default_factory=list)

    @property
    def bones(self) -> dict[str, int]:
        """bone -> node index, in spec order."""
        return {b: self.matches[b].node for b in BONE_NAMES if b in self.matches}


def _above(bone: str) -> frozenset[str]:
    out = []
    p = PARENT.get(bone)
    while p is not None:
        out.append(p)
        p = PARENT.get(p)
    return frozenset(out)


_ABOVE = {b: _above(b) for b in BONE_NAMES}


class _Placer:
    def __init__(self, parents: list[int]) -> None:
        self.parents = parents
        self.placed: dict[str, int] = {}
        self.used: set[int] = set()

    def is_ancestor(self, a: int, b: int) -> bool:
        """Whether joint ``a`` is a proper ancestor of joint ``b``."""
        p, steps = self.parents[b], 0
        while p >= 0 and steps <= len(self.parents):
            if p == a:
                return True
            p, steps = self.parents[p], steps + 1
        return False

    def fits(self, bone: str, joint: int) -> bool:
        if bone in self.placed or joint in self.used:
            return False
        up = ancestor_bone(bone, self.placed)
        if up is not None and not self.is_ancestor(self.placed[up], joint):
            return False
        for d, dj in self.placed.items():
            # only bones below it in the parent table can have it as their nearest placed one
            if (
                bone in _ABOVE[d]
                and self._nearest_above(d, bone)
                and not self.is_ancestor(joint, dj)
            ):
                return False
        return True

    def _nearest_above(self, d: str, bone: str) -> bool:
        """Whether ``bone`` (above ``d`` in the parent table, not placed) would be the nearest
        placed bone above ``d``: no placed bone lies between them."""
        p = PARENT[d]
        while p is not None and p != bone and p not in self.placed:
            p = PARENT[p]
        return p == bone

    def place(self, bone: str, joint: int) -> None:
        self.placed[bone] = joint
        self.used.add(joint)


def _parents_list(parents: np.ndarray) -> list[int]:
    out = [int(p) for p in np.asarray(parents).reshape(-1)]
    # Parents must precede children; anything else is treated as a root so
    # that ancestor walks always end.
    return [p if 0 <= p < j else -1 for j, p in enumerate(out)]


def best_convention(names: list[str]) -> tuple[str | None, dict[str, list[tuple[int, int]]]]:
    """The convention whose table names the most bones, with its hits."""
    best: tuple[tuple[int, int], str | None, dict] = ((0, 0), None, {})
    bases = [base_key(n) for n in names]  # the conventions' shared part of each key, once
    for conv_name, conv in conventions().items():
        hits = match_names(names, conv, bases)
        score = (len(hits), sum(1 for v in hits.values() if min(v)[0] == EXACT))
        if score > best[0]:
            best = (score, conv_name, hits)
    return best[1], best[2]


def auto_map(
    names: list[str], parents: np.ndarray, rest_world: np.ndarray, nodes: list[int]
) -> AutoMap:
    """Map humanoid bones onto joints ``0..N-1`` (``nodes[j]`` is joint j's node)."""
    plist = _parents_list(parents)
    n = len(plist)
    world = np.asarray(rest_world, dtype=np.float64).reshape(n, 4, 4)
    depth = [0] * n
    for j, p in enumerate(plist):
        depth[j] = depth[p] + 1 if p >= 0 else 0
    conv, hits = best_convention(list(names))
    label = f"name:{conv}"
    by_name: dict[str, list[tuple[float, int, str]]] = {}
    fallback: dict[str, list[tuple[float, int, str]]] = {}
    for bone, cands in hits.items():
        ordered = sorted(cands, key=lambda t: (t[0], depth[t[1]], t[1]))
        by_name[bone] = [(NAME_CONFIDENCE.get(t, SUFFIX_CONFIDENCE), j, label) for t, j in ordered]
        fallback[bone] = [(INCONSISTENT_CONFIDENCE, ordered[0][1], label)]
    words = {
        b: [(TOKEN_CONFIDENCE, j, "name:tokens") for j in js]
        for b, js in token_candidates(list(names), plist).items()
    }
    said = {j: b for b, c in words.items() for _, j, _ in c}  # what each joint's words say
    _hips_above_legs(plist, by_name, words)
    shape = {
        b: [(c, j, "skeleton")]
        for b, (j, c) in (skeleton_map(np.array(plist), world) if n else {}).items()
    }
    named = {j: b for b, c in by_name.items() for _, j, _ in c}
    # names first: a joint the convention names is not read by its words as another bone
    names_first = {
        b: by_name.get(b, []) + [c for c in words.get(b, []) if named.get(c[1], b) == b]
        for b in BONE_NAMES
    }
    words_first = {
        b: words.get(b, []) + [c for c in by_name.get(b, []) if said.get(c[1], b) == b]
        for b in BONE_NAMES
    }
    # Names normally win, but a table that merely shares a few words with the rig (VRM's
    # own "spine" is Rigify's hips) can wreck the required bones; the words of the names,
    # or the shape, may place more. The best of the three orders wins, a bone placed on a
    # joint whose words name another limb bone counting against it.
    best = None
    # no order places a bone no source names, nor more bones than joints: an order reaching
    # that with every required bone and nothing against it cannot be beaten (ties keep the first)
    named_somewhere = {
        b for src in (names_first, words_first, shape, fallback) for b in src if src[b]
    }
    ceiling = (len(REQUIRED), min(len(named_somewhere), n))
    for steps in (
        [names_first, shape, fallback],
        [words_first, shape, fallback],
        [shape, by_name, words, fallback],
    ):
        placer, methods = _assemble(plist, steps)
        _drop_fingers_without_hand(placer, methods)
        against = sum(1 for b, j in placer.placed.items() if _contradicts(said.get(j), b))
        score = (sum(b in placer.placed for b in REQUIRED) - against, len(placer.placed) - against)
        if best is None or score > best[0]:
            best = (score, placer, methods)
        if score >= ceiling:
            break
    assert best is not None  # the loop above ran
    _, placer, methods = best
    result = AutoMap(convention=conv)
    for bone in BONE_NAMES:
        if bone in placer.placed:
            j = placer.placed[bone]
            conf, how = methods[bone]
            result.matches[bone] = BoneMatch(j, int(nodes[j]), conf, how)
    result.missing_required = [b for b in BONE_NAMES if b in REQUIRED and b not in result.matches]
    result.unmapped_joints = [j for j in range(n) if j not in placer.used]
    return result


def _chain(plist: list[int], j: int) -> list[int]:
    """``j`` and its ancestors, nearest first."""
    out = []
    while 0 <= j < len(plist) and j not in out:
        out.append(j)
        j = plist[j]
    return out


def _hips_above_legs(plist: list[int], *sources: dict) -> None:
    """The hips are where the legs branch off: when the joint named hips is not above both
    named thighs (a Quaternius ``Body`` carrying ``Hips`` and the legs), the lowest joint
    above the hips and both thighs is proposed first, as the skeleton would place it."""

    def first(bone: str) -> int | None:
        return next((c[1] for src in sources for c in src.get(bone, ())), None)

    hips, left, right = first("hips"), first("leftUpperLeg"), first("rightUpperLeg")
    if hips is None or left is None or right is None:
        return
    legs = [left, right]
    above = [set(_chain(plist, j)) for j in legs]
    if all(hips in a for a in above):
        return
    lca = next(
        (a for a in _chain(plist, hips) if all(a in s and a not in legs for s in above)), None
    )
    if lca is not None:
        src = sources[-1]
        src["hips"] = [(SHAPE_HIPS_CONFIDENCE, lca, "skeleton"), *src.get("hips", [])]
        for other in sources[:-1]:
            other["hips"] = [c for c in other.get("hips", []) if c[1] != hips]


_TRUNK = frozenset({"hips", "spine", "chest", "upperChest"})


def _contradicts(said: str | None, bone: str) -> bool:
    """A joint whose words name a limb, neck or head bone, placed as another bone (the trunk
    words are conventions' own: Rigify's "spine" is the hips)."""
    return said is not None and said != bone and said not in _TRUNK


def _drop_fingers_without_hand(placer: _Placer, methods: dict) -> None:
    """A finger is a humanoid bone of its hand: without the hand (a rig whose fingers hang
    off the forearm) the fingers are left out."""
    for bone in list(placer.placed):
        if any(f in bone for f in ("Thumb", "Index", "Middle", "Ring", "Little")):
            hand = ("left" if bone.startswith("left") else "right") + "Hand"
            if hand not in placer.placed:
                placer.used.discard(placer.placed.pop(bone))
                methods.pop(bone, None)


def _assemble(plist: list[int], steps: list) -> tuple[_Placer, dict[str, tuple[float, str]]]:
    """Place bones from each source in turn, parents first, keeping what fits."""
    placer = _Placer(plist)
    methods: dict[str, tuple[float, str]] = {}
    for cands_by_bone in steps:
        for bone in BONE_NAMES:
            for conf, j, how in cands_by_bone.get(bone, ()):
                if placer.fits(bone, j):
                    placer.place(bone, j)
                    methods[bone] = (conf, how)
                    break
    return placer, methods
