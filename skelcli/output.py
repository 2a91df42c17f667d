"""Renderers for hierarchies and FK results, and atomic output files."""
from __future__ import annotations

import io
import json
import os
import sys
import tempfile
from contextlib import contextmanager
from typing import IO, Iterator

import numpy as np

from .errors import SkelcliError

MAX_GUIDES = 40  # deeper levels are summarised so a 100k-node chain prints in linear size


# ------------------------------------------------------------------ joint kinds
def joint_kind(paths: set[str]) -> str | None:
    """The joint kind of the course notes from the animated paths of a node."""
    if not paths:
        return None
    kind = {frozenset({"rotation"}): "revolute", frozenset({"translation"}): "prismatic"}.get(
        frozenset(paths - {"scale"}), "revolute+prismatic" if {"rotation", "translation"} <= paths else "")
    return "+".join(k for k in (kind, "scale" if "scale" in paths else "") if k)


def display_name(name: str) -> str:
    return name if name else "<unnamed>"


# ------------------------------------------------------------------ tree
def hierarchy_title(h, asset_skin_joints: int | None = None) -> str:
    n, joints = len(h), int(h.joint.sum())
    depth = int(h.depth.max(initial=-1)) + 1
    if h.kind == "skin":
        name = f" {h.name!r}" if h.name else ""
        roots = len(h.roots)
        extra = f", {roots} roots (no common root)" if roots > 1 else ""
        return f"skin {h.skin}{name}: {_n(joints, 'joint')}, {_n(n, 'node')}, depth {depth}{extra}"
    name = f" {h.name!r}" if h.name else ""
    return f"scene{name}: {_n(n, 'node')}, depth {depth}"


def tree_lines(h, kinds: dict[int, set[str]] | None = None) -> Iterator[str]:
    """Indented box-drawing tree, iterative (no recursion limit)."""
    kids = h.children()
    stack = [(int(r), "", "", True) for r in reversed(h.roots.tolist())]
    while stack:
        i, lead, conn, _ = stack.pop()
        yield lead + conn + _label(h, i, kinds)
        if conn:
            lead = lead + ("    " if conn.startswith("└") else "│   ")
        if h.depth[i] >= MAX_GUIDES and lead and not lead.startswith("┆"):
            lead = f"┆ depth {int(h.depth[i]) + 1}: "
        ch = kids[i]
        for k in range(len(ch) - 1, -1, -1):
            stack.append((ch[k], lead, "└── " if k == len(ch) - 1 else "├── ", False))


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
    nodes = [{"index": i, "node": nd, "name": nm or None, "parent": p, "depth": d, "joint": j}
             for i, (nd, nm, p, d, j) in enumerate(zip(h.nodes.tolist(), h.names, h.parents.tolist(),
                                                        h.depth.tolist(), h.joint.tolist()))]
    for d in nodes if kinds is not None else ():
        paths = kinds.get(d["node"], set())
        d["animated"] = sorted(paths)
        d["kind"] = joint_kind(paths)
    return {"kind": h.kind, "skin": h.skin, "name": h.name, "nodes": nodes}


# ------------------------------------------------------------------ fk
def fk_json(out: IO[str], model: str | None, h, space: str, relative_to, times, mats, rows) -> None:
    """Stream the FK JSON document; ``rows`` lists (index, node, name, parent[, joint])."""
    head = {"model": model, "hierarchy": {"kind": h.kind, "skin": h.skin, "name": h.name},
            "space": space, "relative_to": relative_to}
    out.write(json.dumps(head)[:-1] + ', "frames": [')
    prefix = [json.dumps(r)[:-1] for r in _row_dicts(rows)]
    finite = bool(np.isfinite(mats).all())
    for f in range(mats.shape[0]):
        t = None if times is None else float(times[f])
        out.write(("," if f else "") + '\n{"time": ' + json.dumps(t) + ', "joints": [')
        # JSON has no NaN/Infinity: a non-finite entry (from a broken file) is written as null
        m = mats[f].tolist() if finite else np.where(np.isfinite(mats[f]), mats[f], None).tolist()
        out.write(",".join(f'{p}, "matrix": {json.dumps(mm)}}}' for p, mm in zip(prefix, m)))
        out.write("]}")
    out.write("\n]}\n")


def _row_dicts(rows):
    for r in rows:
        d = {"index": r[0], "node": r[1], "name": r[2] or None, "parent": r[3]}
        if len(r) > 4:
            d["joint"] = r[4]
        yield d


def fk_csv(out: IO[str], times, mats, rows) -> None:
    import csv

    w = csv.writer(out, lineterminator="\n")
    cols = [f"m{r}{c}" for r in range(4) for c in range(4)]
    w.writerow(["frame", "time", "index", "node", "name", "parent"] + cols)
    for f in range(mats.shape[0]):
        t = "" if times is None else repr(float(times[f]))
        flat = mats[f].reshape(len(rows), 16).tolist()
        for r, vals in zip(rows, flat):
            w.writerow([f, t, r[0], r[1], r[2], r[3]] + [repr(v) for v in vals])


def fk_table(out: IO[str], h, space: str, times, mats, rows, digits: int = 6) -> None:
    names = [display_name(r[2]) for r in rows]
    width = max([len(n) for n in names] + [4])
    num = digits + 6
    for f in range(mats.shape[0]):
        t = "rest pose" if times is None else f"t = {float(times[f]):g} s"
        out.write(f"frame {f} ({t}), {space} matrices, row-major\n")
        out.write(f"{'idx':>5} {'node':>5}  {'name':<{width}}  matrix\n")
        shown = np.round(mats[f], digits) + 0.0  # no "-0.000000"
        for k, (r, name) in enumerate(zip(rows, names)):
            for row in range(4):
                vals = " ".join(f"{v:{num}.{digits}f}" for v in shown[k, row])
                lead = f"{r[0]:>5} {r[1]:>5}  {name:<{width}}" if row == 0 else " " * (13 + width)
                out.write(f"{lead}  {vals}\n")
        if f + 1 < mats.shape[0]:
            out.write("\n")


# ------------------------------------------------------------------ files
def same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


@contextmanager
def atomic_output(path: str, binary: bool = False, protect: tuple[str, ...] = ()) -> Iterator[IO]:
    """Write to ``path`` via a temporary file renamed into place on success; '-' is stdout."""
    if path == "-":
        if binary:
            if sys.stdout.isatty():
                raise SkelcliError("refusing to write binary .npy data to a terminal (use -o FILE)")
            yield sys.stdout.buffer
            sys.stdout.buffer.flush()
        else:
            yield sys.stdout
            sys.stdout.flush()
        return
    for p in protect:
        if p and same_file(p, path):
            raise SkelcliError(f"{path}: refusing to overwrite an input file")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise SkelcliError(f"{path}: folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=".skelcli-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb" if binary else "w", encoding=None if binary else "utf-8",
                       newline=None if binary else "") as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def text_buffer() -> io.StringIO:
    return io.StringIO()


def _n(k: int, word: str) -> str:
    return f"{k} {word}" + ("" if k == 1 else "s")
