"""Renderers of a TreeReport: the box-drawing tree and the `tree --json` document."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import IO

from ...output.names import display_name, hierarchy_title
from .report import TreeReport, joint_kind

MAX_GUIDES = 40  # deeper levels are summarised so a 100k-node chain prints in linear size


def tree_lines(h, kinds: dict[int, set[str]] | None = None) -> Iterator[str]:
    """Indented box-drawing tree, iterative (no recursion limit).

    Only the last MAX_GUIDES guide columns are drawn; deeper lines start with
    ``┆+K`` (K columns elided), so every line has bounded length and the output
    of a 100k-node chain is linear in its size."""
    kids = h.children()
    stack = [(int(r), "", "", 0) for r in reversed(h.roots.tolist())]
    while stack:
        i, lead, conn, hidden = stack.pop()
        yield (f"┆+{hidden} " if hidden else "") + lead + conn + _label(h, i, kinds)
        if conn:
            lead = lead + ("    " if conn.startswith("└") else "│   ")
            if len(lead) > 4 * MAX_GUIDES:
                lead, hidden = lead[4:], hidden + 1
        ch = kids[i]
        for k in range(len(ch) - 1, -1, -1):
            stack.append((ch[k], lead, "└── " if k == len(ch) - 1 else "├── ", hidden))


def _label(h, i: int, kinds) -> str:
    s = f"{display_name(h.names[i])}  #{i} node {int(h.nodes[i])}"
    if not h.joint[i]:
        s += "  (not a joint)" if h.kind == "skin" else ""
    elif h.kind == "scene":
        s += "  [joint]"
    if kinds is not None:
        k = joint_kind(kinds.get(int(h.nodes[i]), set()))
        if k:
            s += f"  <{k}>"
    return s


def hierarchy_json(h, kinds: dict[int, set[str]] | None = None) -> dict:
    nodes = [
        {"index": i, "node": nd, "name": nm or None, "parent": p, "depth": d, "joint": j}
        for i, (nd, nm, p, d, j) in enumerate(
            zip(h.nodes.tolist(), h.names, h.parents.tolist(), h.depth.tolist(), h.joint.tolist())
        )
    ]
    if kinds is not None:
        for d in nodes:
            paths = kinds.get(d["node"], set())
            d["animated"] = sorted(paths)
            d["kind"] = joint_kind(paths)
    return {"kind": h.kind, "skin": h.skin, "name": h.name, "nodes": nodes}


def hierarchy_json_text(h) -> str:
    """``json.dumps(hierarchy_json(h))`` byte for byte, one f-string per node (3x faster)."""
    enc, tf = json.encoder.encode_basestring_ascii, ("false", "true")
    nodes = ", ".join(
        f'{{"index": {i}, "node": {nd}, "name": {enc(nm) if nm else "null"}, "parent": {p}, '
        f'"depth": {d}, "joint": {tf[j]}}}'
        for i, (nd, nm, p, d, j) in enumerate(
            zip(h.nodes.tolist(), h.names, h.parents.tolist(), h.depth.tolist(), h.joint.tolist())
        )
    )
    return (
        f'{{"kind": {json.dumps(h.kind)}, "skin": {json.dumps(h.skin)}, "name": {json.dumps(h.name)}, '
        f'"nodes": [{nodes}]}}'
    )


def tree_json(r: TreeReport) -> dict:
    return {
        "model": r.model,
        "extensions": {"used": r.extensions_used, "decoded": r.extensions_decoded},
        "hierarchies": [hierarchy_json(h, r.kinds) for h in r.hierarchies],
    }


def tree_json_text(r: TreeReport) -> str:
    """The `tree --json` document, the same text as ``json.dumps(tree_json(r))``."""
    if r.kinds is not None:
        return json.dumps(tree_json(r))
    ext = json.dumps({"used": r.extensions_used, "decoded": r.extensions_decoded})
    return (
        f'{{"model": {json.dumps(r.model)}, "extensions": {ext}, "hierarchies": ['
        + ", ".join(hierarchy_json_text(h) for h in r.hierarchies)
        + "]}"
    )


def tree_text(r: TreeReport, out: IO[str]) -> None:
    """One tree per hierarchy, a blank line between them."""
    for k, h in enumerate(r.hierarchies):
        if k:
            out.write("\n")
        out.write(hierarchy_title(h) + "\n")
        for line in tree_lines(h, r.kinds):
            out.write(line + "\n")
