"""Source positions of JSON pointers (for SARIF regions): one regex token pass per file."""
from __future__ import annotations

import re
import struct

TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[{}\[\],:]|[^\s{}\[\],:"]+', re.S)
MAX_BYTES = 64 << 20


def _unescape(tok: str) -> str:
    import json

    try:
        return json.loads(tok)
    except ValueError:
        return tok[1:-1]


def offsets(text: str, wanted: set[str]) -> dict[str, tuple[int, int]]:
    """{pointer: (start, end)} character offsets of the values the pointers name."""
    found: dict[str, tuple[int, int]] = {}
    if "" in wanted:
        found[""] = (0, len(text))
    stack: list[list] = []  # [kind, path, key-or-index, expecting_key]
    path = ""
    for m in TOKEN.finditer(text):
        tok = m.group()
        if not stack:
            if tok in "{[":
                stack.append(["{" if tok == "{" else "[", "", 0 if tok == "[" else None, tok == "{"])
            continue
        top = stack[-1]
        if tok in "}]":
            stack.pop()
            continue
        if tok == ",":
            if top[0] == "[":
                top[2] += 1
            else:
                top[3] = True
            continue
        if tok == ":":
            continue
        if top[0] == "{" and top[3]:
            top[2] = _unescape(tok).replace("~", "~0").replace("/", "~1")
            top[3] = False
            continue
        path = f"{top[1]}/{top[2]}"
        if path in wanted and path not in found:
            found[path] = (m.start(), m.end())
        if tok in "{[":
            stack.append(["{" if tok == "{" else "[", path, 0 if tok == "[" else None, tok == "{"])
        if len(found) == len(wanted):
            break
    return found


def regions(path: str, pointers: set[str]) -> dict[str, dict]:
    """SARIF region objects for the pointers of one file (whole file where unknown)."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError:
        return {}
    if len(data) > MAX_BYTES:
        return {}
    glb = len(data) >= 20 and data[:4] == b"glTF"
    if glb:
        n = struct.unpack_from("<I", data, 12)[0]
        text, base = data[20:20 + n].decode("latin-1"), 20
        whole = {"byteOffset": 0, "byteLength": len(data)}
    else:
        text, base = data.decode("utf-8", errors="replace"), 0
        whole = {"startLine": 1, "startColumn": 1, "endLine": text.count("\n") + 1,
                 "endColumn": len(text) - text.rfind("\n")}
    try:
        found = offsets(text, pointers)
    except (RecursionError, ValueError):
        found = {}
    out = {}
    for p in pointers:
        if p not in found or p == "":
            out[p] = whole
            continue
        a, b = found[p]
        if glb:
            out[p] = {"byteOffset": base + a, "byteLength": max(1, min(b - a, 200))}
        else:
            out[p] = _line_col(text, a, b)
    return out


def _line_col(text: str, a: int, b: int) -> dict:
    line = text.count("\n", 0, a) + 1
    col = a - (text.rfind("\n", 0, a) + 1) + 1
    end = min(b, a + 200)
    eline = line + text.count("\n", a, end)
    ecol = end - (text.rfind("\n", 0, end) + 1) + 1
    return {"startLine": line, "startColumn": col, "endLine": eline, "endColumn": ecol}
