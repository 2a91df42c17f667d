"""Source positions of JSON pointers (SARIF regions, GitHub/GitLab lines): one regex token pass per file."""

from __future__ import annotations

import re

from ...errors import AssetError
from ...file import glb
from ...file.jsonspans import walk

MAX_BYTES = 64 << 20


def offsets(text: str, wanted: set[str]) -> dict[str, tuple[int, int]]:
    """{pointer: (start, end)} character offsets of where the values the pointers name start
    (a container: its opening bracket); stops once every pointer is found."""
    found: dict[str, tuple[int, int]] = {"": (0, len(text))} if "" in wanted else {}
    for ptr, start, end, _ in walk(text):
        if len(found) == len(wanted):
            break
        if ptr in wanted and ptr not in found:
            found[ptr] = (start, end)
    return found


Located = tuple[str, int, dict[str, tuple[int, int]]]

_JOINT = re.compile(r"^[ \t]*(ROOT|JOINT)\b[^\n]*", re.IGNORECASE | re.MULTILINE)
_MOTION = re.compile(r"^[ \t]*MOTION\b", re.IGNORECASE | re.MULTILINE)
_NODE = re.compile(r"^/(?:nodes|skins/0/joints)/(\d+)")


def bvh_offsets(text: str, wanted: set[str]) -> dict[str, tuple[int, int]]:
    """Where the findings of a BVH file (read as glTF: ``file.bvh_gltf``) point in its text:
    node ``i`` (and skin joint ``i``) at joint ``i``'s ROOT/JOINT line, the animation at MOTION;
    the rest (the skin, accessors) has no place in a BVH and is left out."""
    joints = [(m.start(), m.end()) for m in _JOINT.finditer(text)]
    motion = _MOTION.search(text)
    found = {}
    for p in wanted:
        m = _NODE.match(p)
        if m and int(m.group(1)) < len(joints):
            found[p] = joints[int(m.group(1))]
        elif p.startswith("/animations") and motion is not None:
            found[p] = (motion.start(), motion.end())
    return found


def _locate(path: str, pointers: set[str], glb_ok: bool = True) -> Located | None:
    """(JSON text, GLB size or 0 for a .gltf, {pointer: (start, end)}) of one file; None if
    unreadable, too large, or a GLB when not ``glb_ok`` (then only its magic is read)."""
    try:
        with open(path, "rb") as f:
            data = f.read(4)
            if data == b"glTF" and not glb_ok:
                return None
            data += f.read(MAX_BYTES + 1 - len(data))
    except OSError:
        return None
    if len(data) > MAX_BYTES:
        return None
    is_glb = len(data) >= 20 and glb.is_glb(data)
    if path.lower().endswith(".bvh") and not is_glb:
        text = data.decode("utf-8", errors="replace")
        return text, 0, bvh_offsets(text, pointers)
    if is_glb:
        text = _json_chunk(data)
    else:
        text = data.decode("utf-8", errors="replace")
    try:
        found = offsets(text, pointers)
    except (RecursionError, ValueError):
        found = {}
    return text, len(data) if is_glb else 0, found


def _json_chunk(data: bytes) -> str:
    """The first chunk of a GLB as latin-1 text (a byte per character, so offsets are the
    file's); empty where the container is broken (its findings point at the whole file)."""
    try:
        first = next(glb.chunks(data, len(data)), None)
    except AssetError:
        return ""
    return bytes(first.body).decode("latin-1") if first else ""


def regions(path: str, pointers: set[str]) -> dict[str, dict]:
    """SARIF region objects for the pointers of one file (whole file where unknown)."""
    located = _locate(path, pointers)
    if located is None:
        return {}
    text, glb, found = located
    if glb:
        whole = {"byteOffset": 0, "byteLength": glb}
    else:
        whole = {
            "startLine": 1,
            "startColumn": 1,
            "endLine": text.count("\n") + 1,
            "endColumn": len(text) - text.rfind("\n"),
        }
    out = {}
    for p in pointers:
        if p not in found or p == "":
            out[p] = whole
            continue
        a, b = found[p]
        if glb:
            out[p] = {"byteOffset": _GLB_JSON + a, "byteLength": max(1, min(b - a, 200))}
        else:
            out[p] = _line_col(text, a, b)
    return out


def lines(path: str, pointers: set[str]) -> dict[str, tuple[int, int]]:
    """{pointer: (line, column)} (1-based) where each pointer's value starts in a .gltf file.

    Only pointers found in a text glTF are present: a GLB's JSON chunk has no lines an editor
    shows, and the whole-file pointer "" has no single place."""
    located = _locate(path, pointers, glb_ok=False)
    if located is None or located[1]:
        return {}
    text, _, found = located
    out = {}
    for p, (a, b) in found.items():
        if p:
            r = _line_col(text, a, b)
            out[p] = (r["startLine"], r["startColumn"])
    return out


_GLB_JSON = 20  # GLB header (12 bytes) + JSON chunk header (8)


def _line_col(text: str, a: int, b: int) -> dict:
    line = text.count("\n", 0, a) + 1
    col = a - (text.rfind("\n", 0, a) + 1) + 1
    end = min(b, a + 200)
    eline = line + text.count("\n", a, end)
    ecol = end - (text.rfind("\n", 0, end) + 1) + 1
    return {"startLine": line, "startColumn": col, "endLine": eline, "endColumn": ecol}
