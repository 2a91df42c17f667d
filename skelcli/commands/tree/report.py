"""`skelcli tree`: the library function (``tree_report``) and the report it returns; ``render``
formats it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ...model.loader import hierarchies

if TYPE_CHECKING:
    from ...model.hierarchy import Hierarchy
    from ...model.loader import Asset


@dataclass
class TreeReport:
    model: str
    hierarchies: list[Hierarchy]
    kinds: dict[int, set[str]] | None  # animated paths per node (with --animation)
    extensions_used: list[str]
    extensions_decoded: list[str]


def joint_kind(paths: set[str]) -> str | None:
    """The joint kind from the animated paths of a node: revolute (rotation), prismatic
    (translation), revolute+prismatic, and +scale."""
    if not paths:
        return None
    kind = {frozenset({"rotation"}): "revolute", frozenset({"translation"}): "prismatic"}.get(
        frozenset(paths - {"scale"}),
        "revolute+prismatic" if {"rotation", "translation"} <= paths else "",
    )
    return "+".join(k for k in (kind, "scale" if "scale" in paths else "") if k)


def tree_report(asset: Asset, skin=None, scene: bool = False, animation=None) -> TreeReport:
    sks = hierarchies(asset, skin, scene)
    hs = [sk.hierarchy for sk in sks]
    kinds = asset.moved(asset.animation(animation), sks) if animation is not None else None
    used, decoded = asset.reader.extensions()
    return TreeReport(asset.path, hs, kinds, used, decoded)
