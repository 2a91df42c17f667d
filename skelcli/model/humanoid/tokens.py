"""Generic bone-name words (``tokens.json``): a side word and a part phrase make a bone.

For rigs that no convention table names (``hip``, ``l-thigh``, ``UpperArm.L``, ``Abdomen``):
a name is split into lower-case words (separators, camelCase, letters/digits), the part
phrases are matched longest first, and the bone follows from the part and the side. Chains
are ranked by depth: ``spine`` joints fill spine/chest/upperChest from the hips up, finger
joints fill metacarpal/proximal/distal (thumb) or proximal/intermediate/distal in order.
Candidates are only proposals: the automatic map keeps those the hierarchy agrees with.
"""

from __future__ import annotations

import json
import re
import unicodedata
from dataclasses import dataclass
from functools import lru_cache

from .bones import BONE_NAMES

_NAMESPACE = re.compile(r"^.*[:|]")
_BLENDER_DUP = re.compile(r"\.\d{3}$")
_WORDS = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+|[^\W\d_]+")
_FINGERS = ("Thumb", "Index", "Middle", "Ring", "Little")
_SPINE_SLOTS = ("spine", "chest", "upperChest")


@dataclass(frozen=True)
class Table:
    sides: dict[str, str]  # word -> "left" | "right"
    reject: frozenset[str]
    metacarpal: frozenset[str]
    phrases: tuple[tuple[tuple[str, ...], str], ...]  # longest first


@lru_cache(maxsize=1)
def table() -> Table:
    from importlib import resources  # here, not at import: ≈ 9 ms that only an automatic map needs

    doc = json.loads(
        resources.files(__package__).joinpath("tokens.json").read_text(encoding="utf-8")
    )
    sides = {w: s for s, words in doc["sides"].items() for w in words}
    phrases = tuple(
        sorted(((tuple(p), part) for p, part in doc["parts"]), key=lambda t: -len(t[0]))
    )
    return Table(sides, frozenset(doc["reject"]), frozenset(doc["metacarpal"]), phrases)


def words(name: object) -> list[str]:
    """Lower-case words of a bone name (``mixamorig:LeftUpLeg`` -> left, up, leg)."""
    s = unicodedata.normalize("NFKC", name if isinstance(name, str) else "")
    s = _BLENDER_DUP.sub("", _NAMESPACE.sub("", s.strip()))
    return [w.casefold() for w in _WORDS.findall(s)]


def reading(name: object) -> tuple[str | None, str | None, bool]:
    """(side, part, metacarpal) of a name: part is a tokens.json part ("Hand", "spine*",
    "UpperArm|LowerArm"...), None when the name has no part, a reject word or two parts."""
    t = table()
    ws = words(name)
    if not ws or any(w in t.reject for w in ws):
        return None, None, False
    sides = {t.sides[w] for w in ws if w in t.sides}
    parts: list[str] = []
    i = 0
    while i < len(ws):
        for phrase, part in t.phrases:
            if tuple(ws[i : i + len(phrase)]) == phrase:
                parts.append(part)
                i += len(phrase)
                break
        else:
            i += 1
    fingers = [p for p in parts if p in _FINGERS]
    if fingers:  # "LeftHandIndex1": the finger word wins over hand/arm
        parts = fingers
    if len(set(parts)) != 1 or len(sides) > 1:
        return None, None, False
    return (sides.pop() if sides else None), parts[0], any(w in t.metacarpal for w in ws)


def token_candidates(names: list[object], parents: list[int]) -> dict[str, list[int]]:
    """bone -> candidate joints (topmost first) from the names' words, chains ranked by depth.

    ``parents[j]`` precedes ``j`` (root: -1). Several candidates of one bone under the same
    parent (``Palm1.L``, ``Palm2.L``) are a guess too far and dropped."""
    n = len(parents)
    depth = [0] * n
    for j, p in enumerate(parents):
        depth[j] = depth[p] + 1 if 0 <= p < j else 0
    cands: dict[str, list[int]] = {}
    ambiguous: dict[tuple[str, str], list[int]] = {}
    spines: list[int] = []
    fingers: dict[str, list[tuple[int, bool]]] = {}
    for j, name in enumerate(names[:n]):
        side, part, meta = reading(name)
        if part is None:
            continue
        if part == "spine*":
            if side is None:
                spines.append(j)
        elif part in _FINGERS:
            if side is not None:
                fingers.setdefault(side + part, []).append((j, meta))
        elif "|" in part:
            if side is not None:
                ambiguous.setdefault((side, part), []).append(j)
        elif part[0].isupper():
            if side is not None:
                cands.setdefault(side + part, []).append(j)
        elif side is None:
            cands.setdefault(part, []).append(j)
    # "arm" / "leg": the first reading another name of that side does not already claim
    for (side, part), js in ambiguous.items():
        for choice in part.split("|"):
            if side + choice not in cands:
                cands[side + choice] = js
                break
    free = [s for s in _SPINE_SLOTS if s not in cands]
    spines.sort(key=lambda j: (depth[j], j))
    if spines and free:
        if len(spines) <= len(free):
            picks = list(zip(free, spines))
        else:  # a long (UE5) spine: first, middle, last
            idx = (
                [0, (len(spines) - 1) // 2, len(spines) - 1][: len(free)]
                if len(free) == 3
                else [0, len(spines) - 1][: len(free)]
            )
            picks = list(zip(free, [spines[i] for i in idx]))
        for slot, j in picks:
            cands[slot] = [j]
    for key, members in fingers.items():
        thumb = key.endswith("Thumb")
        chain = sorted((j for j, meta in members if thumb or not meta), key=lambda j: (depth[j], j))
        if len({depth[j] for j in chain}) != len(chain):
            continue  # two joints of one finger side by side: which is which is a guess
        slots = (
            ("Metacarpal", "Proximal", "Distal")
            if thumb
            else ("Proximal", "Intermediate", "Distal")
        )
        for slot, j in zip(slots, chain):
            cands[key + slot] = [j]
    out: dict[str, list[int]] = {}
    for bone in BONE_NAMES:
        found = cands.get(bone)
        if not found:
            continue
        by_parent: dict[int, int] = {}
        for j in found:
            by_parent[parents[j]] = by_parent.get(parents[j], 0) + 1
        keep = sorted((j for j in found if by_parent[parents[j]] == 1), key=lambda j: (depth[j], j))
        if keep:
            out[bone] = keep
    return out
