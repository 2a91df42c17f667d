"""Automatic humanoid map for a rig without one: by names, then by shape.

Names are tried against every bundled convention (``conventions/*.json``);
the convention hitting the most bones wins. A name hit is kept when it agrees
with the hierarchy (the nearest mapped ancestor bone per the parent table is
an ancestor joint). Bones still missing come from :mod:`.skeleton`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .bones import BONE_NAMES, REQUIRED, ancestor_bone
from .names import EXACT, LOOSE, conventions, match_names
from .skeleton import skeleton_map

# Confidence of a name hit that agrees with the hierarchy, by tier: an exact
# table name is certain; a case/separator-insensitive or de-suffixed one is
# almost so (``Spine_01`` vs ``spine01`` can only mean one thing per table).
NAME_CONFIDENCE = {EXACT: 1.0, LOOSE: 0.95}
SUFFIX_CONFIDENCE = 0.9
# A name hit contradicting the hierarchy, used only when shape finds nothing.
INCONSISTENT_CONFIDENCE = 0.4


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
        with_bone = {**self.placed, bone: joint}
        for d, dj in self.placed.items():
            if ancestor_bone(d, with_bone) == bone and not self.is_ancestor(joint, dj):
                return False
        return True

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
    for conv_name, conv in conventions().items():
        hits = match_names(names, conv)
        score = (len(hits), sum(1 for v in hits.values() if min(v)[0] == EXACT))
        if score > best[0]:
            best = (score, conv_name, hits)
    return best[1], best[2]


def auto_map(names: list[str], parents: np.ndarray, rest_world: np.ndarray,
             nodes: list[int]) -> AutoMap:
    """Map humanoid bones onto joints ``0..N-1`` (``nodes[j]`` is joint j's node)."""
    plist = _parents_list(parents)
    n = len(plist)
    world = np.asarray(rest_world, dtype=np.float64).reshape(n, 4, 4)
    depth = [0] * n
    for j, p in enumerate(plist):
        depth[j] = depth[p] + 1 if p >= 0 else 0
    conv, hits = best_convention(list(names))
    label = f"name:{conv}"
    by_name: dict[str, list[tuple[float, int]]] = {}
    fallback: dict[str, list[tuple[float, int]]] = {}
    for bone, cands in hits.items():
        ordered = sorted(cands, key=lambda t: (t[0], depth[t[1]], t[1]))
        by_name[bone] = [(NAME_CONFIDENCE.get(t, SUFFIX_CONFIDENCE), j) for t, j in ordered]
        fallback[bone] = [(INCONSISTENT_CONFIDENCE, ordered[0][1])]
    shape = {b: [(c, j)] for b, (j, c) in (skeleton_map(np.array(plist), world) if n else {}).items()}
    steps = [(by_name, label), (shape, "skeleton"), (fallback, label)]
    placer, methods = _assemble(plist, steps)
    # Names normally win, but a table that merely shares a few words with the
    # rig (VRM's own "spine" is Rigify's hips) can wreck the required bones;
    # then the shape goes first and names only fill in.
    if any(b not in placer.placed for b in REQUIRED):
        alt = _assemble(plist, [steps[1], steps[0], steps[2]])
        if sum(b in alt[0].placed for b in REQUIRED) > sum(b in placer.placed for b in REQUIRED):
            placer, methods = alt
    result = AutoMap(convention=conv)
    for bone in BONE_NAMES:
        if bone in placer.placed:
            j = placer.placed[bone]
            conf, how = methods[bone]
            result.matches[bone] = BoneMatch(j, int(nodes[j]), conf, how)
    result.missing_required = [b for b in BONE_NAMES if b in REQUIRED and b not in result.matches]
    result.unmapped_joints = [j for j in range(n) if j not in placer.used]
    return result


def _assemble(plist: list[int], steps: list) -> tuple[_Placer, dict[str, tuple[float, str]]]:
    """Place bones from each source in turn, parents first, keeping what fits."""
    placer = _Placer(plist)
    methods: dict[str, tuple[float, str]] = {}
    for cands_by_bone, how in steps:
        for bone in BONE_NAMES:
            for conf, j in cands_by_bone.get(bone, ()):
                if placer.fits(bone, j):
                    placer.place(bone, j)
                    methods[bone] = (conf, how)
                    break
    return placer, methods
