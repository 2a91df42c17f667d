"""Reading a glTF file: the JSON document, the GLB container and buffers.

Everything here treats the input as untrusted: sizes are checked before memory is
allocated, and buffer URIs never leave the asset's folder (unless allowed) and are
never fetched from a network.
"""

from __future__ import annotations

import base64
import binascii
import functools
import json
import math
import os
import stat
from pathlib import Path
from typing import Any
from urllib.parse import unquote

from ..errors import AssetError, plural, printable
from . import glb
from .glb import CHUNK_BIN, CHUNK_JSON

__all__ = ["CHUNK_BIN", "CHUNK_JSON", "Document", "Recorder", "pack_glb"]
DATA_MIME = ("application/octet-stream", "application/gltf-buffer")
MAX_JSON_BYTES = 1 << 30
MAX_GLB_BYTES = 1 << 32  # the GLB header's length is a u32
DENSITY_CHECK_BYTES = 1 << 26
MAX_JSON_CONTAINERS = 10_000_000  # ~1 GB of Python dicts/lists (a 2-million-node file has ~5M)
MAX_JSON_VALUES = 60_000_000  # commas: ~2 GB of Python floats at most


# ---------------------------------------------------------------- typed access
def is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def as_int(v: Any) -> int | None:
    """``v`` as an integer: a JSON integer, or a float with no fraction (``2.0``, an integer
    in JSON Schema's sense, as the glTF-Validator accepts); else None (bools never)."""
    if is_int(v):
        return v
    if type(v) is float and v.is_integer() and abs(v) < 2**53:
        return int(v)
    return None


def index(v: Any, ptr: str, count: int, what: str) -> int:
    """Validate a reference to the ``what`` array (of length ``count``)."""
    if type(v) is int and 0 <= v < count:  # the common case, without the general checks
        return v
    if as_int(v) is None:
        raise AssetError(f"expected an index into {what}, got {_show(v)}", ptr)
    v = as_int(v)
    if not 0 <= v < count:
        raise AssetError(
            f"{what} index {v if abs(v) < 10**30 else _show(v)} out of range ({count} {what})", ptr
        )
    return v


def opt_index(obj: dict, key: str, ptr: str, count: int, what: str) -> int | None:
    if key not in obj:
        return None
    return index(obj[key], f"{ptr}/{key}", count, what)


def get_list(obj: dict, key: str, ptr: str) -> list:
    v = obj.get(key, [])
    if not isinstance(v, list):
        raise AssetError(f"expected an array, got {_show(v)}", f"{ptr}/{key}")
    return v


def get_obj(container: list, i: int, ptr: str) -> dict:
    v = container[i]
    if not isinstance(v, dict):
        raise AssetError(f"expected an object, got {_show(v)}", f"{ptr}/{i}")
    return v


def get_int(obj: dict, key: str, ptr: str, default: int | None = None, lo: int = 0) -> int:
    if key not in obj:
        if default is None:
            raise AssetError(f"missing required property '{key}'", ptr)
        return default
    v = obj[key]
    if (
        type(v) is int and v >= lo
    ):  # the common case (a JSON integer), without as_int's general checks
        return v
    v = as_int(v)
    if v is None or v < lo:
        raise AssetError(f"expected an integer >= {lo}, got {_show(obj[key])}", f"{ptr}/{key}")
    return v


def get_str(obj: dict, key: str, ptr: str, default: str | None = None) -> str | None:
    v = obj.get(key, default)
    if v is not None and not isinstance(v, str):
        raise AssetError(f"expected a string, got {_show(v)}", f"{ptr}/{key}")
    return v


def get_numbers(obj: dict, key: str, ptr: str, length: int) -> list[float] | None:
    """A fixed-length number array (``translation``, ``matrix``...), or None if absent."""
    if key not in obj:
        return None
    v = obj[key]
    if not isinstance(v, list) or len(v) != length or not all(is_number(x) for x in v):
        raise AssetError(f"expected an array of {length} numbers, got {_show(v)}", f"{ptr}/{key}")
    out = []
    for k, x in enumerate(v):
        f = float(x) if isinstance(x, float) or abs(x) < 1 << 1000 else math.inf
        if not math.isfinite(f):
            raise AssetError(f"expected finite numbers, element {k} is {_show(x)}", f"{ptr}/{key}")
        out.append(f)
    return out


def _show(v: Any) -> str:
    if is_int(v) and abs(v) >= 10**30:
        return f"an integer of {len(str(abs(v)))} digits"
    s = json.dumps(v, allow_nan=True) if not isinstance(v, (dict, list)) else type(v).__name__
    if isinstance(v, dict):
        s = "an object"
    elif isinstance(v, list):
        s = f"an array of {len(v)}"
    return s if len(s) <= 40 else s[:37] + "..."


# ---------------------------------------------------------------- the document
class Document:
    """The glTF JSON plus lazily loaded, size-checked buffers."""

    def __init__(
        self, path: str | os.PathLike, allow_outside: bool = False, record: Recorder | None = None
    ):
        self.path = Path(path)
        self.file = str(path)
        self.allow_outside = allow_outside
        self.record = record  # the check result cache: the hashes of what this document reads
        self.bin: memoryview | None = None
        self.raw = b""  # the file's bytes as read: what an editor writes from
        self._regular = False
        self._buffers: dict[int, memoryview] = {}
        self._cache: dict = {}
        self._memo: dict = {}
        try:
            self.json = self._read()
        except AssetError as e:
            e.file = e.file or self.file
            raise
        if not isinstance(self.json, dict):
            raise AssetError("the glTF JSON must be an object", "", self.file)

    @functools.cached_property
    def folder(self) -> Path:
        """The asset's folder, symlinks resolved (what a URI may not leave). Resolved when a
        URI is first read: a self-contained file never needs it, and resolving costs an
        lstat per path component."""
        return self.path.resolve().parent

    # ------------------------------------------------------------ container
    def _read(self) -> Any:
        try:
            with open(self.path, "rb") as f:
                regular = self._regular = stat.S_ISREG(os.fstat(f.fileno()).st_mode)
                data = read_bounded(f, 4)
                if data == b"glTF":  # a GLB is at most 4 GiB (u32 length); read what it holds
                    data += f.read() if regular else read_bounded(f, MAX_GLB_BYTES)
                    self.raw = data
                    if self.record is not None and regular:
                        self.record.digest = digest(data)
                    return self._read_glb(data)
                size = os.fstat(f.fileno()).st_size
                if regular and size > MAX_JSON_BYTES:
                    raise AssetError(
                        f"file of {size} bytes is larger than the 1 GiB limit for glTF JSON"
                    )
                data += f.read() if regular else read_bounded(f, MAX_JSON_BYTES + 1)
                self.raw = data
                if self.record is not None and regular:
                    self.record.digest = digest(data)
                if self.path.suffix.lower() == ".bvh":
                    return self._read_bvh(data)
                if self.path.suffix.lower() == ".glb":
                    if len(data) < 4:
                        raise AssetError(
                            f"not a GLB file: only {plural(len(data), 'byte')}, shorter than the 12-byte header"
                        )
                    raise AssetError(f"not a GLB file: magic {bytes(data[:4])!r}, expected b'glTF'")
        except FileNotFoundError:
            raise AssetError("no such file") from None
        except IsADirectoryError:
            raise AssetError("is a directory, not a glTF file") from None
        except OSError as e:
            raise AssetError(f"cannot read: {e.strerror or e}") from None
        if len(data) > MAX_JSON_BYTES:
            raise AssetError("larger than the 1 GiB limit for glTF JSON")
        return parse_json(data)

    def _read_bvh(self, data: bytes) -> Any:
        """A BVH file as glTF (``bvh_gltf``): its nodes, rest pose and one animation."""
        from .bvh import BvhError, read_bvh
        from .bvh_gltf import bvh_document

        if len(data) > MAX_JSON_BYTES:
            raise AssetError("larger than the 1 GiB limit for a BVH file")
        try:
            bvh = read_bvh(data.decode("utf-8", errors="replace"))
        except BvhError as e:
            raise AssetError(f"not a valid BVH file: {e}") from None
        doc, binary = bvh_document(bvh, self.path.stem)
        if binary:
            self.bin = memoryview(binary)
        return doc

    def _read_glb(self, data: bytes) -> Any:
        parts = glb.split(data)
        self.bin = parts.bin
        return parse_json(bytes(parts.json))

    def verify_unchanged(self) -> None:
        """Raise a one-line :class:`AssetError` when the file on disk no longer holds the bytes
        this document was read from: offsets found in those bytes would land elsewhere in the
        new ones. (A FIFO or device read once has nothing to compare.)"""
        if not self._regular:
            return
        why = _differs(self.path, self.raw)
        if why:
            raise AssetError(f"{why}: nothing written (run the command again)", "", self.file)

    # ------------------------------------------------------------ arrays
    def array(self, key: str) -> list:
        return get_list(self.json, key, "")

    def item(self, key: str, i: int) -> dict:
        return get_obj(self.array(key), i, f"/{key}")

    # ------------------------------------------------------------ buffers
    def buffer(self, i: int) -> memoryview:
        """Bytes of buffer ``i``, exactly ``byteLength`` long."""
        if i not in self._buffers:
            try:
                self._buffers[i] = self._load_buffer(i)
            except AssetError as e:
                e.file = e.file or self.file
                raise
        return self._buffers[i]

    def cached(self, key, build):
        """``build()`` once per key (decoded bufferViews); errors get the file name."""
        if key not in self._cache:
            try:
                self._cache[key] = build()
            except AssetError as e:
                e.file = e.file or self.file
                raise
        return self._cache[key]

    def memo(self, key, build):
        """``build()`` once per key, for what follows from the JSON alone (accessor headers,
        bufferView ranges): the JSON never changes once read. Errors are raised as they are
        and not kept (a broken header is built and refused again)."""
        hit = self._memo.get(key)
        if hit is None:
            hit = self._memo[key] = build()
        return hit

    def buffer_length(self, i: int) -> int:
        buf = self.item("buffers", i)
        return get_int(buf, "byteLength", f"/buffers/{i}", lo=1)

    def _load_buffer(self, i: int) -> memoryview:
        ptr = f"/buffers/{i}"
        buf = self.item("buffers", i)
        length = get_int(buf, "byteLength", ptr, lo=1)
        uri = get_str(buf, "uri", ptr)
        if uri is None:
            ext = buf.get("extensions")
            if isinstance(ext, dict) and isinstance(ext.get("EXT_meshopt_compression"), dict):
                raise AssetError(
                    "EXT_meshopt_compression fallback buffer: it holds no data, and a bufferView "
                    "reads it without the extension",
                    ptr,
                )
            if i != 0 or self.bin is None:
                raise AssetError("buffer has no uri and there is no GLB BIN chunk", ptr)
            data = self.bin
        elif uri.startswith("data:"):
            data = memoryview(decode_data_uri(uri, f"{ptr}/uri", length))
        else:
            data = memoryview(self.read_uri(uri, f"{ptr}/uri", length))
        if len(data) < length:
            raise AssetError(
                f"buffer holds {plural(len(data), 'byte')}, byteLength says {length}", ptr
            )
        return data[:length]

    def check_uris(self) -> list[Path]:
        """Validate every buffer URI without reading anything (remote, escaping and
        unsupported URIs are refused here); returns the local files they name."""
        files = []
        try:
            for i in range(len(self.array("buffers"))):
                ptr = f"/buffers/{i}"
                uri = get_str(self.item("buffers", i), "uri", ptr)
                if uri is None:
                    continue
                if uri.startswith("data:"):
                    head = uri[:200].partition(",")[0]
                    if not head.endswith(";base64") or head[5:-7] not in DATA_MIME:
                        decode_data_uri(head + ",", f"{ptr}/uri")  # raises the precise error
                    continue
                files.append(self.resolve_uri(uri, f"{ptr}/uri"))
        except AssetError as e:
            e.file = e.file or self.file
            raise
        return files

    def resolve_uri(self, uri: str, ptr: str) -> Path:
        """The local file a relative URI names, refusing anything outside the asset folder."""
        return resolve_uri(uri, ptr, self.folder, self.allow_outside)

    def read_uri(self, uri: str, ptr: str, max_bytes: int) -> bytes:
        if self.record is None:
            return read_uri_bytes(uri, ptr, self.folder, self.allow_outside, max_bytes)
        try:
            data = read_uri_bytes(uri, ptr, self.folder, self.allow_outside, max_bytes)
        except AssetError as e:
            self.record.reads.append((uri, max_bytes, "error:" + e.message))
            raise
        self.record.reads.append((uri, max_bytes, digest(data)))
        return data


class Recorder:
    """What one Document read, for the check result cache: the hash of the file's bytes and
    (URI, byte count, hash of the bytes or the error) of every external buffer."""

    def __init__(self):
        self.digest: str | None = None
        self.reads: list[tuple[str, int, str]] = []


def digest(data) -> str:
    import hashlib

    return hashlib.blake2b(data, digest_size=20).hexdigest()


def read_uri_bytes(uri: str, ptr: str, folder: Path, allow_outside: bool, max_bytes: int) -> bytes:
    """The first ``max_bytes`` bytes of the local file a buffer URI names (refusals as AssetError)."""
    path = resolve_uri(uri, ptr, folder, allow_outside)
    try:
        # the resolved path, opened without following a link swapped in since and without
        # blocking on a FIFO; fstat then decides on the file actually opened
        fd = os.open(
            path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
        )
        with open(fd, "rb") as f:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode):
                raise AssetError(f"'{_cut(unquote(uri))}' is not a regular file", ptr)
            size = st.st_size
            if size < max_bytes:
                raise AssetError(
                    f"file '{_cut(unquote(uri))}' holds {plural(size, 'byte')}, byteLength says {max_bytes}",
                    ptr,
                )
            return f.read(max_bytes)
    except FileNotFoundError:
        raise AssetError(f"referenced file '{_cut(unquote(uri))}' not found", ptr) from None
    except OSError as e:
        raise AssetError(f"cannot read '{_cut(unquote(uri))}': {e.strerror or e}", ptr) from None


def pack_glb(doc: dict, binary: bytes) -> bytes:
    """A new GLB: the JSON chunk (space padded) and the BIN chunk (zero padded). ``file.edit``
    re-packs an existing GLB instead, keeping its other chunks."""
    js = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    return glb.pack([glb.chunk_bytes(CHUNK_JSON, js, b" "), glb.chunk_bytes(CHUNK_BIN, binary)])


def _differs(path: Path, raw: bytes, block: int = 1 << 20) -> str | None:
    """How the file at ``path`` differs from ``raw`` (None: same bytes), read in blocks."""
    try:
        with open(path, "rb") as f:
            st = os.fstat(f.fileno())
            if not stat.S_ISREG(st.st_mode):
                return "no longer a regular file"
            same = st.st_size == len(raw)
            view = memoryview(raw)
            for at in range(0, len(raw), block) if same else ():
                if f.read(block) != view[at : at + block]:
                    same = False
                    break
            if not same or f.read(1):
                return "changed on disk since it was read"
    except FileNotFoundError:
        return "removed since it was read"
    except OSError as e:
        return f"cannot be read again: {e.strerror or e}"
    return None


def read_bounded(f, limit: int, chunk: int = 1 << 20) -> bytes:
    """At most ``limit`` bytes of a stream (FIFO, device) without allocating ``limit`` up front."""
    parts, n = [], 0
    while n < limit:
        b = f.read(min(chunk, limit - n))
        if not b:
            break
        parts.append(b)
        n += len(b)
    return b"".join(parts)


def parse_json(data: bytes) -> Any:
    if data[:3] == b"\xef\xbb\xbf":
        raise AssetError("JSON must not start with a byte order mark")
    if (
        len(data) > DENSITY_CHECK_BYTES
    ):  # Python objects cost 10-25x their JSON text: bound them first
        containers, values = data.count(b"{") + data.count(b"["), data.count(b",")
        if containers > MAX_JSON_CONTAINERS or values > MAX_JSON_VALUES:
            raise AssetError(
                f"JSON too dense to parse safely ({containers:,} objects/arrays, {values:,} "
                f"values; limits {MAX_JSON_CONTAINERS:,} and {MAX_JSON_VALUES:,})"
            )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise AssetError(f"invalid UTF-8 at byte {e.start}") from None
    try:
        return json.loads(
            text
        )  # NaN/Infinity tokens parse; get_numbers refuses them with a pointer
    except json.JSONDecodeError as e:
        raise AssetError(f"invalid JSON: {e.msg} (line {e.lineno}, column {e.colno})") from None
    except RecursionError:
        raise AssetError("invalid JSON: nested too deeply") from None
    except ValueError as e:  # e.g. an integer of more than 4300 digits
        raise AssetError(f"invalid JSON: {str(e).split(';')[0]}") from None


def decode_data_uri(uri: str, ptr: str, max_bytes: int | None = None) -> bytes:
    head, sep, payload = uri.partition(",")
    if not sep or not head.endswith(";base64"):
        raise AssetError("data: URI is not base64-encoded", ptr)
    mime = head[5:-7]
    if mime not in DATA_MIME:
        raise AssetError(
            f"data: URI has MIME type '{mime}', expected one of {', '.join(DATA_MIME)}", ptr
        )
    if max_bytes is not None and len(payload) > 4 * (max_bytes // 3 + 2) + 64:
        payload = payload[: 4 * (max_bytes // 3 + 2)]  # decode only what byteLength can use
    try:
        return base64.b64decode(payload + "=" * (-len(payload) % 4), validate=True)
    except (binascii.Error, ValueError):
        raise AssetError("data: URI holds invalid base64", ptr) from None


def resolve_uri(uri: str, ptr: str, folder: Path, allow_outside: bool = False) -> Path:
    scheme = uri.split(":", 1)[0] if ":" in uri else ""
    if (
        scheme
        and scheme.replace("+", "").replace("-", "").replace(".", "").isalnum()
        and len(scheme) > 1
    ):
        if scheme.lower() in ("http", "https", "ftp", "ws", "wss"):
            raise AssetError(f"remote URI '{_cut(uri)}' is never fetched", ptr)
        raise AssetError(
            f"URI scheme '{scheme}:' is not supported (only relative paths and data:)", ptr
        )
    rel = unquote(uri)
    if "\x00" in rel:
        raise AssetError("URI contains a NUL byte", ptr)
    if not rel:
        raise AssetError("empty URI", ptr)
    if not allow_outside and (rel.startswith(("/", "\\")) or (len(rel) > 1 and rel[1] == ":")):
        raise AssetError(f"absolute path '{_cut(uri)}' refused (outside the asset's folder)", ptr)
    target = (folder / rel).resolve()
    if not allow_outside and not (target == folder or folder in target.parents):
        raise AssetError(
            f"'{_cut(uri)}' points outside the asset's folder (refused; --allow-outside lifts this)",
            ptr,
        )
    return target


def _cut(s: str, n: int = 60) -> str:
    s = printable(s)
    return s if len(s) <= n else s[: n - 3] + "..."
