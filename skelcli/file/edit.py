"""Byte-preserving edits of a glTF file: JSON values spliced into the original text, buffer
bytes overwritten in place, new data appended (a new bufferView and accessor), and the file
re-assembled — every byte no edit touches stays as it was.

The JSON text is handled as latin-1, so character offsets are byte offsets (UTF-8 multi-byte
sequences never contain a quote, bracket or backslash byte, so the tokenizer is unaffected).
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import os
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SkelcliError
from . import glb
from .accessors import COMPONENTS, TYPES, AccessorInfo, element_layout
from .document import CHUNK_BIN, CHUNK_JSON, Document
from .jsonspans import spans


class Refused(SkelcliError):
    """A repair that cannot be written exactly (the reason names the part)."""


def dumps(v: Any) -> str:
    """JSON text of a value: floats as the shortest repr that round-trips, integers as integers."""
    text = json.dumps(v, allow_nan=False)  # the C encoder writes every float as repr does
    if "-0.0" not in text:  # ...but negative zero, which is written "0.0" here
        return text
    return _dumps(v)


def _dumps(v: Any) -> str:
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError("non-finite number")
        return repr(int(v)) + ".0" if v.is_integer() and abs(v) < 1e16 else repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_dumps(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)}: {_dumps(x)}" for k, x in v.items()) + "}"
    return json.dumps(v)


@dataclass
class Span:
    """One splice of the original JSON text: [start, end) replaced by ``text``."""

    start: int
    end: int
    text: str
    seq: int = 0


class JsonText:
    """The original JSON text and where its values are."""

    def __init__(self, text: str):
        self.text = text
        self._index: dict[str, tuple[int, int, int | None]] | None = None

    def where(self, ptr: str) -> tuple[int, int, int | None]:
        if self._index is None:
            self._index = spans(self.text)
        if ptr not in self._index:
            raise Refused(f"{ptr}: not found in the JSON text")
        return self._index[ptr]

    def last_member_end(self, ptr: str) -> tuple[int, bool]:
        """(offset after the last member of the container at ``ptr``, container is empty)."""
        start, end, _ = self.where(ptr)
        inner = self.text[start + 1 : end - 1]
        stripped = inner.rstrip()
        return start + 1 + len(stripped), not stripped.strip()


@dataclass
class Change:
    """What one repair changed, for --diff and the report."""

    code: str
    where: str  # a JSON pointer
    before: str
    after: str


class Editor:
    """Edits of one document, rendered as the bytes of the output file(s)."""

    def __init__(self, doc: Document):
        self.doc = doc
        self.json = doc.json
        self.glb = glb.is_glb(doc.raw)
        self.text = JsonText(_json_text(doc))
        self.spans: list[Span] = []
        self._inserts: dict[str, list[tuple[str | None, str]]] = {}  # container -> [(key, text)]
        self._buffers: dict[int, bytearray] = {}  # changed buffers (whole, possibly grown)
        self.buffer_spans: dict[int, list[tuple[int, int]]] = {}
        self._counts: dict[str, int] = {}
        self._seq = 0
        self._new_arrays: dict[str, list[str]] = {}
        self._new_buffer: int | None = None
        self._written: dict[
            int, tuple[AccessorInfo, np.ndarray]
        ] = {}  # accessor -> its new raw data

    # ------------------------------------------------------------ JSON
    def replace(self, ptr: str, value: Any) -> None:
        """Set the existing value at ``ptr``."""
        start, end, _ = self.text.where(ptr)
        self._span(start, end, dumps(value))

    def set(self, ptr: str, value: Any) -> None:
        """Set ``ptr`` (an object member): replaced where it exists, else inserted."""
        parent, key = ptr.rsplit("/", 1)
        obj = _resolve(self.json, parent)
        if isinstance(obj, dict) and _unptr(key) in obj:
            self.replace(ptr, value)
        else:
            self._inserts.setdefault(parent, []).append((_unptr(key), dumps(value)))

    def replace_member(self, obj_ptr: str, key: str, members: dict[str, Any]) -> None:
        """Replace the member ``key`` of an object (key and value) by ``members``."""
        _vstart, vend, kstart = self.text.where(f"{obj_ptr}/{key}")
        assert kstart is not None  # an object's member has a key
        text = ", ".join(f"{json.dumps(k)}: {dumps(v)}" for k, v in members.items())
        self._span(kstart, vend, text)

    def append(self, array: str, value: Any) -> int:
        """Append to a top-level array (created where missing); returns the new index."""
        n = self._counts.get(array)
        if n is None:
            n = len(self.json.get(array, [])) if isinstance(self.json.get(array), list) else 0
        self._counts[array] = n + 1
        if isinstance(self.json.get(array), list):
            self._inserts.setdefault(f"/{array}", []).append((None, dumps(value)))
        else:
            self._new_arrays.setdefault(array, []).append(dumps(value))
        return n

    def _span(self, start: int, end: int, text: str) -> None:
        self._seq += 1
        for s in self.spans:
            if start < s.end and s.start < end:
                raise Refused(f"two repairs edit the same JSON text at offset {start}")
        self.spans.append(Span(start, end, text, self._seq))

    def json_spans(self) -> list[Span]:
        """Every splice of the original text (inserts included)."""
        spans = list(self.spans)
        inserts = {k: list(v) for k, v in self._inserts.items()}
        for name, items in self._new_arrays.items():
            inserts.setdefault("", []).append((name, "[" + ", ".join(items) + "]"))
        for ptr, members in inserts.items():
            at, empty = self.text.last_member_end(ptr)
            body = ", ".join(
                text if key is None else f"{json.dumps(key)}: {text}" for key, text in members
            )
            spans.append(Span(at, at, body if empty else ", " + body, 10**9))
        return sorted(spans, key=lambda s: (s.start, s.seq))

    def new_json_text(self) -> str:
        text, out, pos = self.text.text, [], 0
        for s in self.json_spans():
            out.append(text[pos : s.start])
            out.append(s.text)
            pos = s.end
        out.append(text[pos:])
        return "".join(out)

    # ------------------------------------------------------------ buffers
    def buffer(self, i: int) -> bytearray:
        """The (mutable) bytes of buffer ``i``."""
        if i not in self._buffers:
            self._buffers[i] = bytearray(self.doc.buffer(i))
        return self._buffers[i]

    def writable(self, acc: int) -> str | None:
        """Why accessor ``acc`` cannot be edited in place (sparse, no bufferView, compressed), or None."""
        info = AccessorInfo(self.doc, acc)
        ptr = f"/accessors/{acc}"
        if info.sparse is not None:
            return f"{ptr}: a sparse accessor is not edited in place"
        if info.view is None:
            return f"{ptr}: the accessor has no bufferView (compressed or implicit zeros)"
        bv = self.doc.item("bufferViews", info.view)
        if isinstance(bv.get("extensions"), dict) and bv["extensions"]:
            return f"/bufferViews/{info.view}: a compressed bufferView is not edited in place"
        return None

    def write_accessor(self, acc: int, raw: np.ndarray, rows: np.ndarray | None = None) -> None:
        """Overwrite elements of accessor ``acc`` in place with ``raw`` (its component type,
        shape (count, components) in glTF element order); only ``rows`` if given."""
        why = self.writable(acc)
        if why:
            raise Refused(why)
        info = AccessorInfo(self.doc, acc)
        assert info.view is not None  # writable() refuses an accessor without a bufferView
        bv = self.doc.item("bufferViews", info.view)
        b = int(bv["buffer"])
        dtype, csize = COMPONENTS[info.ctype][0], COMPONENTS[info.ctype][1]
        cols, nrows = TYPES[info.type]
        col, elem = element_layout(info.ctype, info.type)
        stride = int(bv.get("byteStride") or elem)
        base = int(bv.get("byteOffset", 0)) + info.byte_offset
        data = self.buffer(b)
        view = np.ndarray(
            (info.count, cols, nrows),
            dtype=dtype,
            buffer=data,
            offset=base,
            strides=(stride, col, csize),
        )
        new = np.asarray(raw).reshape(info.count, cols, nrows).astype(dtype)
        rows = np.arange(info.count) if rows is None else np.asarray(rows, dtype=np.int64)
        view[rows] = new[rows]
        spans = self.buffer_spans.setdefault(b, [])
        spans.extend((base + int(r) * stride, base + int(r) * stride + elem) for r in rows)
        self._written[acc] = (info, np.array(view).reshape(info.count, -1))

    def trim(self, acc: int, count: int) -> None:
        """The accessor keeps only its first ``count`` elements (its count is edited by the caller):
        its min/max are computed over those."""
        info, data = self._written[acc]
        self._written[acc] = (info, data[:count])

    def current(self, acc: int, raw: np.ndarray) -> np.ndarray:
        """Accessor ``acc``'s raw values as the edits so far left them (``raw``: as read)."""
        return (
            self._written[acc][1].reshape(raw.shape).astype(raw.dtype)
            if acc in self._written
            else raw
        )

    def _bounds(self, acc: int, info: AccessorInfo, data: np.ndarray) -> None:
        """Keep an accessor's min/max true to its new data, written as the file writes them
        (stored values, or normalized ones where the old bounds were normalized)."""
        old = info.json
        div = COMPONENTS[info.ctype][2]
        for key, fn in (("min", np.min), ("max", np.max)):
            bound = old.get(key)
            if not isinstance(bound, list) or len(bound) != data.shape[1]:
                continue
            stored = fn(data, axis=0)
            values = stored.astype(np.float64)
            if info.normalized and div:
                was = np.asarray(bound, dtype=np.float64)
                if np.abs(was - values).max() > np.abs(was - values / div).max():
                    values = np.maximum(values / div, -1.0)
            new = [
                int(v)
                if info.ctype != 5126 and float(v).is_integer() and not info.normalized
                else float(v)
                for v in values
            ]
            if any(
                not math.isclose(float(a), float(b), rel_tol=0, abs_tol=0)
                for a, b in zip(bound, new)
            ):
                self.replace(f"/accessors/{acc}/{key}", new)

    def add_accessor(
        self, raw: np.ndarray, ctype: int, atype: str, extra: dict | None = None
    ) -> int:
        """Append ``raw`` as a new bufferView + accessor in buffer 0 (created where missing)."""
        dtype = COMPONENTS[ctype][0]
        data = np.ascontiguousarray(np.asarray(raw, dtype=dtype)).tobytes()
        nbuf = (
            len(self.json.get("buffers", [])) if isinstance(self.json.get("buffers"), list) else 0
        )
        if self._new_buffer is not None:  # a file without buffers: the one made below
            b = self._new_buffer
        elif nbuf == 0:
            b = self.append("buffers", {"byteLength": 0})
            self._buffers[b] = bytearray()
            self._new_buffer = b
        else:
            b = 0
        buf = self.buffer(b)
        buf.extend(b"\0" * (-len(buf) % 4))
        off = len(buf)
        buf.extend(data)
        view = self.append("bufferViews", {"buffer": b, "byteOffset": off, "byteLength": len(data)})
        acc = {"bufferView": view, "componentType": ctype, "count": len(raw), "type": atype}
        acc.update(extra or {})
        return self.append("accessors", acc)

    # ------------------------------------------------------------ output
    def changed_buffers(self) -> dict[int, bytes]:
        """Buffers whose bytes differ from the input's (or are new)."""
        out = {}
        for i, data in self._buffers.items():
            if i == self._new_buffer or bytes(data) != bytes(self.doc.buffer(i)):
                out[i] = bytes(data)
        return out

    def render(self, output: str) -> tuple[bytes, dict[str, bytes]]:
        """(bytes of the output file, {path: bytes} of new external buffer files next to it).

        Built from the bytes the document was read from; refused (:class:`AssetError`) when the
        file on disk no longer holds them, since every offset was found in those bytes."""
        self.doc.verify_unchanged()
        for acc, (info, raw) in sorted(self._written.items()):
            self._bounds(acc, info, raw)
        changed = self.changed_buffers()
        extra: dict[str, bytes] = {}
        stem = os.path.splitext(os.path.basename(output))[0] if output != "-" else "fixed"
        folder = os.path.dirname(os.path.abspath(output)) if output != "-" else os.getcwd()
        bin_data = None
        for i, data in sorted(changed.items()):
            bp = f"/buffers/{i}"
            new_buffer = i == self._new_buffer
            buf = {} if new_buffer else self.doc.item("buffers", i)
            if not new_buffer and len(data) != int(buf.get("byteLength", 0)):
                self.replace(f"{bp}/byteLength", len(data))
            uri = buf.get("uri")
            if self.glb and i == 0 and uri is None:
                bin_data = data
                if new_buffer:
                    self._patch_new_buffer(i, {"byteLength": len(data)})
            elif isinstance(uri, str) and uri.startswith("data:"):
                head = uri.partition(",")[0]
                self.replace(f"{bp}/uri", f"{head},{base64.b64encode(data).decode('ascii')}")
            else:
                from urllib.parse import quote

                name = f"{stem}.{hashlib.sha256(data).hexdigest()[:8]}.bin"
                extra[os.path.join(folder, name)] = data
                if new_buffer:
                    self._patch_new_buffer(i, {"byteLength": len(data), "uri": quote(name)})
                else:
                    self.replace(f"{bp}/uri", quote(name))
        text = self.new_json_text()
        if not self.glb:
            return text.encode("latin-1"), extra
        return self._glb(text.encode("latin-1"), bin_data), extra

    def _patch_new_buffer(self, i: int, value: dict) -> None:
        """The appended buffer object's final value (its length is known only now)."""
        if "buffers" in self._new_arrays:
            self._new_arrays["buffers"][-1] = dumps(value)
        else:
            self._inserts["/buffers"][-1] = (None, dumps(value))

    def _glb(self, js: bytes, bin_data: bytes | None) -> bytes:
        """The GLB re-packed: new JSON chunk (space padded), BIN (zero padded), other chunks as they were."""
        raw = self.doc.raw
        parts = [glb.chunk_bytes(CHUNK_JSON, js.rstrip(b" "), b" ")]
        had_bin = False
        for c in glb.chunks(raw):
            if c.type == CHUNK_BIN and not had_bin:
                had_bin = True
                body = bytes(c.body)
                if bin_data is not None:  # keep the input's padding bytes where the size holds
                    body = bin_data + (
                        body[len(bin_data) :]
                        if len(bin_data) <= len(body)
                        else b"\0" * (-len(bin_data) % 4)
                    )
                parts.append(struct.pack("<II", len(body), CHUNK_BIN) + body)
            elif c.type != CHUNK_JSON:
                parts.append(raw[c.offset : c.end])
        if bin_data is not None and not had_bin:
            parts.insert(1, glb.chunk_bytes(CHUNK_BIN, bin_data))
        return glb.pack(parts)


def _json_text(doc: Document) -> str:
    """The JSON text as read (a GLB's JSON chunk), latin-1: one character per byte."""
    raw = doc.raw
    return bytes(glb.split(raw).json if glb.is_glb(raw) else raw).decode("latin-1")


def _unptr(tok: str) -> str:
    return tok.replace("~1", "/").replace("~0", "~")


def _resolve(obj: Any, ptr: str) -> Any:
    for tok in ptr.split("/")[1:] if ptr else []:
        tok = _unptr(tok)
        obj = (
            obj[int(tok)]
            if isinstance(obj, list)
            else obj.get(tok)
            if isinstance(obj, dict)
            else None
        )
    return obj
