"""Bone-name conventions (the JSON tables in ``conventions/``) and name matching."""

from __future__ import annotations

import json
import re
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache

from .bones import BONE_NAMES

# Tiers of a name hit, best first; automap turns them into confidences.
EXACT, LOOSE, SUFFIX = 0, 1, 2

_NAMESPACE = re.compile(r"^.*[:|]")  # mixamorig:, Armature|, any namespace
_BLENDER_DUP = re.compile(r"\.\d{3}$")  # Blender's .001 duplicate suffix
_SEPARATORS = re.compile(r"[\s_.\-]+")


@dataclass(frozen=True)
class Variant:
    """Overrides applied when any ``when`` name is present / all ``unless`` absent."""

    when: tuple[str, ...]
    unless: tuple[str, ...]
    bones: dict[str, str | None]


@dataclass(frozen=True)
class Convention:
    """One naming convention: its name -> VRM 1.0 bone table."""

    name: str
    source: str
    strip: tuple[re.Pattern[str], ...]
    bones: dict[str, str | None]
    variants: tuple[Variant, ...] = ()

    def key(self, name: object) -> str:
        """``name`` with namespace and the convention's prefixes removed."""
        s = unicodedata.normalize("NFKC", name if isinstance(name, str) else "")
        s = _NAMESPACE.sub("", s.strip())
        for pat in self.strip:
            s = pat.sub("", s)
        return s

    def table(self, names: Iterable[object]) -> dict[str, str | None]:
        """The bone table for a rig with these names (variants applied)."""
        present = {loose(self.key(n)) for n in names}
        table = dict(self.bones)
        for v in self.variants:
            hit = any(loose(self.key(w)) in present for w in v.when) if v.when else True
            if v.unless and any(loose(self.key(u)) in present for u in v.unless):
                hit = False
            if hit:
                table.update(v.bones)
        return table


def loose(key: str) -> str:
    """Case- and separator-insensitive form of a key (``Spine_01`` -> ``spine01``)."""
    return _SEPARATORS.sub("", key).casefold()


def _parse(doc: dict) -> Convention:
    known = set(BONE_NAMES)

    def bones(d: dict) -> dict[str, str | None]:
        bad = [b for b in d.values() if b is not None and b not in known]
        if bad:
            raise ValueError(f"{doc.get('name')}: not VRM 1.0 bone names: {bad}")
        return dict(d)

    strip = tuple(re.compile(p, re.IGNORECASE) for p in doc.get("strip", ()))
    variants = tuple(
        Variant(tuple(v.get("when", ())), tuple(v.get("unless", ())), bones(v["bones"]))
        for v in doc.get("variants", ())
    )
    return Convention(doc["name"], doc["source"], strip, bones(doc["bones"]), variants)


@lru_cache(maxsize=1)
def conventions() -> dict[str, Convention]:
    """All bundled conventions by name (read once from the package data)."""
    from importlib import resources  # here, not at import: ≈ 9 ms that only an automatic map needs

    out: dict[str, Convention] = {}
    folder = resources.files(__package__).joinpath("conventions")
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".json"):
            conv = _parse(json.loads(entry.read_text(encoding="utf-8")))
            out[conv.name] = conv
    return out


def match_names(names: Sequence[object], conv: Convention) -> dict[str, list[tuple[int, int]]]:
    """bone -> [(tier, joint index), ...] for every joint whose name hits ``conv``."""
    table = conv.table(names)
    exact: dict[str, str | None] = {}
    for name, bone in table.items():
        exact[conv.key(name)] = bone
    # Loose keys that two table entries share (with different bones) would
    # guess; those only match exactly.
    lo: dict[str, str | None] = {}
    clash: set[str] = set()
    for k, bone in exact.items():
        lk = loose(k)
        if lk in lo and lo[lk] != bone:
            clash.add(lk)
        lo[lk] = bone
    for lk in clash:
        del lo[lk]
    hits: dict[str, list[tuple[int, int]]] = {}
    for j, raw in enumerate(names):
        k = conv.key(raw)
        tier, bone = _lookup(k, exact, lo)
        if bone is None:
            k2 = _BLENDER_DUP.sub("", k)
            if k2 != k:
                _, bone = _lookup(k2, exact, lo)
                tier = SUFFIX
        if bone is not None:
            hits.setdefault(bone, []).append((tier, j))
    return hits


def _lookup(k: str, exact: dict, lo: dict) -> tuple[int, str | None]:
    if k in exact:
        return EXACT, exact[k]
    return LOOSE, lo.get(loose(k))


def reverse_table(conv: Convention) -> dict[str, str]:
    """VRM bone -> the convention's first name for it (base table, no variants)."""
    out: dict[str, str] = {}
    for name, bone in conv.bones.items():
        if bone is not None:
            out.setdefault(bone, name)
    return out
