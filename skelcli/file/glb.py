"""The GLB container (glTF 2.0 § 4.4): a 12-byte header, then chunks, each an 8-byte header
(length, type) and its 4-byte aligned body. The one chunk iterator every reader and writer
of GLB files uses.

The first chunk is the JSON, an optional BIN chunk follows; chunks of other types are kept by
writers and skipped by readers, as the specification asks of clients (extensions may define
them).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from typing import NamedTuple

from ..errors import AssetError, plural

MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
HEADER = 12  # magic, version, length
CHUNK_HEADER = 8  # length, type


class Chunk(NamedTuple):
    """One chunk: its type, where its 8-byte header starts in the file, and its body."""

    type: int
    offset: int
    body: memoryview

    @property
    def end(self) -> int:
        """The offset just after the body (where the next chunk starts)."""
        return self.offset + CHUNK_HEADER + len(self.body)


class Container(NamedTuple):
    """A GLB split into its parts: the JSON chunk's body, the BIN chunk's (or None), and every
    chunk in file order (unknown types included)."""

    json: memoryview
    bin: memoryview | None
    chunks: list[Chunk]


def is_glb(data: bytes | memoryview) -> bool:
    return bytes(data[:4]) == MAGIC


def length(data: bytes | memoryview) -> int:
    """The header's total length, validated against the data (version 2, 4-byte aligned, room
    for a JSON chunk)."""
    if len(data) < HEADER:
        raise AssetError("GLB header truncated (file shorter than 12 bytes)")
    _, version, total = struct.unpack_from("<III", data, 0)
    if version != 2:
        raise AssetError(f"unsupported GLB version {version} (expected 2)")
    if total > len(data):
        raise AssetError(f"GLB header length {total} exceeds the file size {len(data)}")
    if total % 4:
        raise AssetError(f"GLB length {total} is not a multiple of 4")
    if total < HEADER + CHUNK_HEADER:
        raise AssetError(f"GLB header length {total} leaves no room for a JSON chunk")
    return total


def chunks(data: bytes | memoryview, end: int | None = None) -> Iterator[Chunk]:
    """Every chunk from byte 12 up to ``end`` (default: the validated header length), in file
    order. A chunk header cut short, a body running past ``end`` or a length that is not a
    multiple of 4 raises :class:`AssetError` when the iteration reaches it."""
    end = length(data) if end is None else end
    view = memoryview(data)
    offset = HEADER
    while offset < end:
        if offset + CHUNK_HEADER > end:
            raise AssetError(f"GLB chunk header at byte {offset} truncated")
        clen, ctype = struct.unpack_from("<II", view, offset)
        start = offset + CHUNK_HEADER
        if clen > end - start:
            raise AssetError(
                f"GLB chunk at byte {offset} claims {plural(clen, 'byte')}, only {end - start} left"
            )
        if clen % 4:
            raise AssetError(f"GLB chunk at byte {offset} length {clen} is not a multiple of 4")
        yield Chunk(ctype, offset, view[start : start + clen])
        offset = start + clen


def split(data: bytes | memoryview) -> Container:
    """The GLB's JSON and BIN chunks (every framing and ordering rule checked: the JSON chunk
    first and alone, at most one BIN chunk); chunks of other types are skipped."""
    every = list(chunks(data))
    if not every or every[0].type != CHUNK_JSON:
        raise AssetError("GLB first chunk is not a JSON chunk")
    binary = None
    for c in every[1:]:
        if c.type == CHUNK_JSON:
            raise AssetError(f"GLB has a second JSON chunk at byte {c.offset}")
        if c.type == CHUNK_BIN:
            if binary is not None:
                raise AssetError(f"GLB has a second BIN chunk at byte {c.offset}")
            binary = c.body
    return Container(every[0].body, binary, every)


def chunk_bytes(ctype: int, body: bytes, pad: bytes = b"\0") -> bytes:
    """A chunk's 8-byte header and its body padded to 4 bytes with ``pad`` (the JSON chunk with
    spaces, others with zeros)."""
    body = body + pad * (-len(body) % 4)
    return struct.pack("<II", len(body), ctype) + body


def pack(parts: list[bytes], version: int = 2) -> bytes:
    """A GLB of already framed chunks (:func:`chunk_bytes`)."""
    total = HEADER + sum(len(c) for c in parts)
    return struct.pack("<4sII", MAGIC, version, total) + b"".join(parts)
