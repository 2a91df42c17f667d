"""How every command names joints and hierarchies in text (tree, fk, diff share these)."""

from __future__ import annotations

from ..errors import plural, printable


def display_name(name: str) -> str:
    return printable(name) if name else "<unnamed>"


def hierarchy_title(h) -> str:
    n, joints = len(h), int(h.joint.sum())
    depth = int(h.depth.max(initial=-1)) + 1
    if h.kind == "skin":
        name = f" {h.name!r}" if h.name else ""
        roots = len(h.roots)
        extra = f", {roots} roots (no common root)" if roots > 1 else ""
        return f"skin {h.skin}{name}: {plural(joints, 'joint')}, {plural(n, 'node')}, depth {depth}{extra}"
    name = f" {h.name!r}" if h.name else ""
    return f"scene{name}: {plural(n, 'node')}, depth {depth}"
