"""Bone-name conventions (the JSON tables in ``conventions/``) and name matching."""

from __future__ import annotations

import json
import re
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache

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
        return self.strip_prefixes(base_key(name))

    @cached_property
    def _own_keys(self) -> dict[str, str]:
        """The keys of the table's own names (base and variants): the same for every rig."""
        own = [*self.bones]
        for v in self.variants:
            own += [*v.when, *v.unless, *v.bones]
        return {n: self.key(n) for n in own}

    def own_key(self, name: str) -> str:
        """``key`` of one of the table's own names (looked up, not recomputed)."""
        k = self._own_keys.get(name)
        return self.key(name) if k is None else k

    def strip_prefixes(self, s: str) -> str:
        """A ``base_key`` with the convention's prefixes removed."""
        for pat in self.strip:
            s = pat.sub("", s)
        return s

    def table(self, names: Iterable[object]) -> dict[str, str | None]:
        """The bone table for a rig with these names (variants applied)."""
        return self.table_for({loose(self.key(n)) for n in names})

    def table_for(self, present: set[str]) -> dict[str, str | None]:
        """``table`` of a rig whose names' loose keys are ``present``."""
        table = dict(self.bones)
        for v in self.variants:
            if self._applies(v, present):
                table.update(v.bones)
        return table

    def _applies(self, v: Variant, present: set[str]) -> bool:
        hit = any(loose(self.own_key(w)) in present for w in v.when) if v.when else True
        if v.unless and any(loose(self.own_key(u)) in present for u in v.unless):
            hit = False
        return hit

    @cached_property
    def _lookups(self) -> dict[tuple[bool, ...], tuple[dict, dict]]:
        return {}

    def lookup(self, present: set[str]) -> tuple[dict[str, str | None], dict[str, str | None]]:
        """(own key -> bone, loose key -> bone) of ``table_for(present)``; loose keys that two
        entries share with different bones are left out (they would guess). Kept per set of
        variants that apply: every rig of a convention shares them."""
        which = tuple(self._applies(v, present) for v in self.variants)
        if which not in self._lookups:
            exact: dict[str, str | None] = {}
            for name, bone in self.table_for(present).items():
                exact[self.own_key(name)] = bone
            lo: dict[str, str | None] = {}
            clash: set[str] = set()
            for k, bone in exact.items():
                lk = loose(k)
                if lk in lo and lo[lk] != bone:
                    clash.add(lk)
                lo[lk] = bone
            for lk in clash:
                del lo[lk]
            self._lookups[which] = (exact, lo)
        return self._lookups[which]


def base_key(name: object) -> str:
    """``name`` normalized (NFKC, trimmed), namespace removed: what every convention keys."""
    s = unicodedata.normalize("NFKC", name if isinstance(name, str) else "")
    return _NAMESPACE.sub("", s.strip())


@lru_cache(maxsize=8192)
def loose(key: str) -> str:
    """Case- and separator-insensitive form of a key (``Spine_01`` -> ``spine01``); kept per
    key: every convention asks it of the same names."""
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


def match_names(
    names: Sequence[object], conv: Convention, bases: Sequence[str] | None = None
) -> dict[str, list[tuple[int, int]]]:
    """bone -> [(tier, joint index), ...] for every joint whose name hits ``conv``
    (``bases``: the names' ``base_key``, when already computed for other conventions)."""
    keys = [conv.strip_prefixes(b) for b in (bases or [base_key(n) for n in names])]
    looses = [loose(k) for k in keys]
    exact, lo = conv.lookup(set(looses))
    hits: dict[str, list[tuple[int, int]]] = {}
    for j, (k, lk) in enumerate(zip(keys, looses)):
        tier, bone = (EXACT, exact[k]) if k in exact else (LOOSE, lo.get(lk))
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
