"""Renderers for hierarchies and FK results, and atomic output files."""
from __future__ import annotations

import json
import os
import stat
import sys
from contextlib import contextmanager
from typing import IO, Iterator

import numpy as np

from .errors import SkelcliError, printable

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
    return printable(name) if name else "<unnamed>"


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
    nodes = [{"index": i, "node": nd, "name": nm or None, "parent": p, "depth": d, "joint": j}
             for i, (nd, nm, p, d, j) in enumerate(zip(h.nodes.tolist(), h.names, h.parents.tolist(),
                                                        h.depth.tolist(), h.joint.tolist()))]
    for d in nodes if kinds is not None else ():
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
        for i, (nd, nm, p, d, j) in enumerate(zip(h.nodes.tolist(), h.names, h.parents.tolist(),
                                                   h.depth.tolist(), h.joint.tolist())))
    return (f'{{"kind": {json.dumps(h.kind)}, "skin": {json.dumps(h.skin)}, "name": {json.dumps(h.name)}, '
            f'"nodes": [{nodes}]}}')


def tree_json_text(model: str, hierarchies, kinds=None) -> str:
    """The `tree --json` document, the same text as ``json.dumps`` of it."""
    if kinds is not None:
        return json.dumps({"model": model, "hierarchies": [hierarchy_json(h, kinds) for h in hierarchies]})
    return (f'{{"model": {json.dumps(model)}, "hierarchies": ['
            + ", ".join(hierarchy_json_text(h) for h in hierarchies) + "]}")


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
        with np.errstate(all="ignore"):  # np.round overflows near 1e308: keep such values as they are
            m = mats[f]
            shown = np.where(np.abs(m) < 1e300, np.round(m, digits), m) + 0.0  # no "-0.000000"
        for k, (r, name) in enumerate(zip(rows, names)):
            for row in range(4):
                vals = " ".join(_cell(v, num, digits) for v in shown[k, row])
                lead = f"{r[0]:>5} {r[1]:>5}  {name:<{width}}" if row == 0 else " " * (13 + width)
                out.write(f"{lead}  {vals}\n")
        if f + 1 < mats.shape[0]:
            out.write("\n")


def _cell(v: float, width: int, digits: int) -> str:
    """Fixed point where it fits the column, else exponent form (same width, aligned)."""
    s = f"{v:{width}.{digits}f}"
    return s if len(s) <= width else f"{v:{width}.{digits - 2}e}"


# ------------------------------------------------------------------ files
def same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


@contextmanager
def atomic_output(path: str, binary: bool = False, protect: tuple[str, ...] = ()) -> Iterator[IO]:
    """Write to ``path`` via a temporary file renamed into place on success; '-' is stdout.

    A failure (an exception, a full disk) leaves any previous file untouched and no
    temporary file behind. A symlink is written through (the link stays); an existing
    device, FIFO or socket (/dev/null, a pipe) is written in place, never replaced.
    Refuses to write over any file in ``protect`` (the inputs). Errors: SkelcliError."""
    if path == "-":
        try:
            if binary:
                if sys.stdout.isatty():
                    raise SkelcliError("refusing to write binary .npy data to a terminal (use -o FILE)")
                yield sys.stdout.buffer
                sys.stdout.buffer.flush()
            else:
                yield sys.stdout
                sys.stdout.flush()
        except BrokenPipeError:
            raise
        except OSError as e:
            raise SkelcliError(f"cannot write to standard output: {e.strerror or e}") from None
        return
    if not path:
        raise SkelcliError("-o: empty file name")
    for p in protect:
        if p and same_file(p, path):
            raise SkelcliError(f"{path}: refusing to overwrite an input file")
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
    mode_w = "wb" if binary else "w"
    enc = {} if binary else {"encoding": "utf-8", "newline": ""}
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise SkelcliError(f"{path}: is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):  # a device or pipe: nothing to replace
        try:
            with open(real, mode_w, **enc) as f:
                yield f
        except OSError as e:
            raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
        return
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        raise SkelcliError(f"{path}: folder {os.path.dirname(os.path.abspath(path))} does not exist")
    try:
        import tempfile  # only for -o FILE

        fd, tmp = tempfile.mkstemp(prefix=".skelcli-", suffix=".tmp", dir=folder)
    except OSError as e:
        raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
    try:
        with os.fdopen(fd, mode_w, **enc) as f:
            yield f
        os.chmod(tmp, stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask())
        os.replace(tmp, real)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError) and not isinstance(e, BrokenPipeError):
            raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask



def _n(k: int, word: str) -> str:
    return f"{k} {word}" + ("" if k == 1 else "s")
