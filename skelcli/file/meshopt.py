"""EXT_meshopt_compression bufferView decoding (the extension's Appendix A and B).

``decode_view`` turns one compressed bufferView into its ``count * byteStride`` raw bytes.
Three bitstreams: ATTRIBUTES (header 0xa0, per-byte deltas in groups of 16), TRIANGLES (0xe1,
edge/vertex FIFOs) and INDICES (0xd1, two-baseline deltas); then an optional filter
(OCTAHEDRAL, QUATERNION, EXPONENTIAL) on ATTRIBUTES output.

Acceptance and output follow meshoptimizer's decoders exactly: a stream meshoptimizer refuses is
refused here (every length is checked before it is read, and the stream must end exactly at its
tail), and filters use the rounding of its SIMD decoders (round half to even, its float32
operation order): byte-equal to its npm/WebAssembly build 1.x. (The specification fixes filter
results to 1 unit only; meshoptimizer's own native builds differ among themselves by as much.)
The compiled
``skelcli.file._meshopt`` (optional, ``setup.py``) gives identical bytes, faster; the pure path is
numpy for the attribute codec and filters and plain Python for the sequential index codecs.

Sizes are checked before anything is allocated: the decoded size against ``MAX_DECODED_BYTES``
and against what a stream of that length can possibly encode. Errors are ``AssetError`` with
an empty pointer (the caller names the bufferView).
"""

from __future__ import annotations

import os
from array import array
from types import ModuleType

import numpy as np

from ..errors import AssetError

MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")
MAX_DECODED_BYTES = 1 << 31
HEADERS = {"ATTRIBUTES": 0xA0, "TRIANGLES": 0xE1, "INDICES": 0xD1}

_fast: ModuleType | None
try:  # the optional compiled decoder (file/_meshopt.c); the pure path below is the reference
    from . import _meshopt as _fast
except ImportError:  # pragma: no cover - depends on the build
    _fast = None
if (
    os.environ.get("SKELCLI_NO_EXT") == "1"
):  # as for the FK kernel: what a machine without a compiler gets
    _fast = None


def decode_view(
    data: bytes | bytearray | memoryview,
    count: int,
    byte_stride: int,
    mode: str,
    filter: str = "NONE",
    *,
    pure: bool = False,
) -> bytes:
    """The decoded bytes (``count * byte_stride``) of one EXT_meshopt_compression bufferView.

    ``data`` is the compressed byte range (the extension's buffer/byteOffset/byteLength).
    ``pure=True`` skips the compiled decoder (tests compare the two).
    """
    buf = bytes(data)
    check_layout(len(buf), count, byte_stride, mode, filter)
    if _fast is not None and not pure:
        return _decode_fast(buf, count, byte_stride, mode, filter)
    if mode == "ATTRIBUTES":
        rows = _decode_attributes(buf, count, byte_stride)
        return _apply_filter(rows, filter).tobytes()
    if mode == "TRIANGLES":
        return _decode_triangles(buf, count, byte_stride)
    return _decode_sequence(buf, count, byte_stride)


def check_layout(
    nbytes: int, count: int, byte_stride: int, mode: str, filter: str = "NONE"
) -> None:
    """Refuse a mode/filter/stride/count the specification forbids, a decoded size over the limit,
    or a count the ``nbytes``-long stream cannot hold (nothing is read or allocated)."""
    if mode not in MODES:
        raise AssetError(f"EXT_meshopt_compression mode {mode!r} is not one of {', '.join(MODES)}")
    if filter not in FILTERS:
        raise AssetError(
            f"EXT_meshopt_compression filter {filter!r} is not one of {', '.join(FILTERS)}"
        )
    for name, v in (("count", count), ("byteStride", byte_stride)):
        if not isinstance(v, int) or isinstance(v, bool) or v < (0 if name == "count" else 1):
            raise AssetError(
                f"EXT_meshopt_compression {name} {v!r} is not a "
                f"{'non-negative' if name == 'count' else 'positive'} integer"
            )
    _check_stride(count, byte_stride, mode, filter)
    if count * byte_stride > MAX_DECODED_BYTES:
        raise AssetError(
            f"EXT_meshopt_compression decodes to {count} x {byte_stride} bytes, "
            f"over the {MAX_DECODED_BYTES >> 20} MiB limit"
        )
    need = min_encoded_size(count, byte_stride, mode)
    if nbytes < need:
        raise AssetError(
            f"EXT_meshopt_compression {mode} data of {nbytes} bytes cannot hold {count} "
            f"elements of {byte_stride} bytes (at least {need} bytes needed)"
        )


def _check_stride(count: int, stride: int, mode: str, filter: str) -> None:
    """The specification's byteStride / count / filter rules for each mode."""
    bad = None
    if mode == "ATTRIBUTES":
        if stride % 4 or stride > 256:
            bad = "byteStride must be a multiple of 4 and at most 256 in ATTRIBUTES mode"
        elif filter == "OCTAHEDRAL" and stride not in (4, 8):
            bad = "byteStride must be 4 or 8 with the OCTAHEDRAL filter"
        elif filter == "QUATERNION" and stride != 8:
            bad = "byteStride must be 8 with the QUATERNION filter"
    else:
        if stride not in (2, 4):
            bad = f"byteStride must be 2 or 4 in {mode} mode"
        elif mode == "TRIANGLES" and count % 3:
            bad = "count must be a multiple of 3 in TRIANGLES mode"
        elif filter != "NONE":
            bad = f"filter must be NONE in {mode} mode"
    if bad:
        raise AssetError(
            f"EXT_meshopt_compression {bad} (byteStride {stride}, count {count}, filter {filter})"
        )


def block_elements(stride: int) -> int:
    """Elements per attribute block (Appendix A, mode 0)."""
    return min((8192 // stride) & ~15, 256)


def min_encoded_size(count: int, stride: int, mode: str) -> int:
    """The shortest stream that can encode ``count`` elements: every group all-zero (attributes),
    one code byte per triangle, one byte per index; plus header and tail."""
    if mode == "TRIANGLES":
        return 1 + count // 3 + 16
    if mode == "INDICES":
        return 1 + count + 4
    bs = block_elements(stride)
    full, rem = divmod(count, bs)

    def header_bytes(n: int) -> int:
        return stride * ((((n + 15) >> 4) + 3) >> 2)

    return 1 + max(32, stride) + full * header_bytes(bs) + (header_bytes(rem) if rem else 0)


def _fail(what: str) -> AssetError:
    return AssetError(f"EXT_meshopt_compression {what}")


def _check_header(buf: bytes, mode: str) -> None:
    want = HEADERS[mode]
    if buf[0] != want:
        extra = (
            " (a newer codec version EXT_meshopt_compression does not allow)"
            if buf[0] & 0xF0 == want & 0xF0 and buf[0] > want
            else ""
        )
        raise _fail(f"{mode} data starts with byte 0x{buf[0]:02x}, not 0x{want:02x}{extra}")


# ---------------------------------------------------------------- attributes (mode 0)


def _count_table(bits: int) -> bytes:
    """byte -> how many of its ``bits``-wide fields are the sentinel (all ones)."""
    sentinel, per = (1 << bits) - 1, 8 // bits
    return bytes(
        sum(((b >> (bits * j)) & sentinel) == sentinel for j in range(per)) for b in range(256)
    )


_SENT2, _SENT4 = _count_table(2), _count_table(4)
_FIELD_SHIFTS = {1: np.array([6, 4, 2, 0], np.uint8), 2: np.array([4, 0], np.uint8)}


def _group_offsets(buf: bytes, count: int, stride: int) -> tuple[array, bytearray]:
    """Walk the block/byte/group structure: the start and mode of every 16-element group.

    Inherently sequential (a group's length depends on its sentinels); every length is checked
    against the start of the tail before the group is counted, so a lying stream stops here.
    """
    limit = len(buf) - max(32, stride)
    s2, s4 = buf.translate(_SENT2), buf.translate(_SENT4)
    starts = array("q")  # 8 bytes a group, not a Python int: the walk's memory stays small
    modes = bytearray()
    push_s, push_m = starts.append, modes.append
    bs = block_elements(stride)
    pos = 1
    for first in range(0, count, bs):
        ng = (min(bs, count - first) + 15) >> 4
        hs = (ng + 3) >> 2
        for _ in range(stride):
            if pos + hs > limit:
                raise _fail(f"ATTRIBUTES data is truncated (group header at byte {pos})")
            hdr = buf[pos : pos + hs]
            pos += hs
            for g in range(ng):
                m = (hdr[g >> 2] >> ((g & 3) << 1)) & 3
                push_s(pos)
                push_m(m)
                if m == 3:
                    pos += 16
                elif m == 1:
                    pos += 4 + (sum(s2[pos : pos + 4]) if pos + 4 <= limit else 0)
                elif m == 2:
                    pos += 8 + (sum(s4[pos : pos + 8]) if pos + 8 <= limit else 0)
                if pos > limit:
                    raise _fail(f"ATTRIBUTES data is truncated (delta group at byte {starts[-1]})")
    if pos != limit:
        raise _fail(f"ATTRIBUTES data has {limit - pos} bytes before its tail that no group uses")
    return starts, modes


_CHUNK = 1 << 15  # groups expanded at once: bounds the index temporaries (about 4 MiB)


def _expand_groups(arr: np.ndarray, starts: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """(groups, 16) zigzagged byte deltas, vectorised per group mode, in bounded chunks."""
    out = np.empty((len(starts), 16), np.uint8)
    for i in range(0, len(starts), _CHUNK):
        _expand_chunk(arr, starts[i : i + _CHUNK], modes[i : i + _CHUNK], out[i : i + _CHUNK])
    return out


def _expand_chunk(arr: np.ndarray, starts: np.ndarray, modes: np.ndarray, out: np.ndarray) -> None:
    out[modes == 0] = 0
    sel = modes == 3
    if sel.any():
        out[sel] = arr[starts[sel, None] + np.arange(16)]
    for m, bits in ((1, 2), (2, 4)):
        sel = modes == m
        if not sel.any():
            continue
        st = starts[sel]
        nfield = 8 // bits
        packed = arr[st[:, None] + np.arange(16 // nfield)]
        vals = ((packed[:, :, None] >> _FIELD_SHIFTS[m]) & ((1 << bits) - 1)).reshape(len(st), 16)
        sentinel = vals == (1 << bits) - 1
        extra = st[:, None] + (16 // nfield - 1) + np.cumsum(sentinel, axis=1)
        out[sel] = np.where(sentinel, arr[np.where(sentinel, extra, 0)], vals)


def _decode_attributes(buf: bytes, count: int, stride: int) -> np.ndarray:
    """(count, stride) uint8 rows of an ATTRIBUTES stream (version 0)."""
    _check_header(buf, "ATTRIBUTES")
    starts, modes = _group_offsets(buf, count, stride)
    arr = np.frombuffer(buf, np.uint8)
    baseline = arr[len(buf) - stride :]
    if count == 0:
        return np.zeros((0, stride), np.uint8)
    groups = _expand_groups(arr, np.frombuffer(starts, np.int64), np.frombuffer(modes, np.uint8))
    deltas = (groups >> 1) ^ (np.uint8(0) - (groups & 1))  # unzigzag in 8-bit wrap-around
    bs = block_elements(stride)
    full, rem = divmod(count, bs)
    ngb = bs >> 4
    parts = []
    if full:
        parts.append(
            deltas[: full * stride * ngb]
            .reshape(full, stride, bs)
            .transpose(0, 2, 1)
            .reshape(full * bs, stride)
        )
    if rem:
        ngr = (rem + 15) >> 4
        parts.append(deltas[full * stride * ngb :].reshape(stride, ngr * 16)[:, :rem].T)
    rows = np.concatenate(parts) if len(parts) > 1 else np.ascontiguousarray(parts[0])
    rows = np.cumsum(rows, axis=0, dtype=np.uint8)  # wraps modulo 256, like the codec
    rows += baseline
    return np.ascontiguousarray(rows)


# ---------------------------------------------------------------- filters (Appendix B)

_F32 = np.float32
_SNAP = _F32(3 << 22)  # adding it rounds to an integer (half to even) in the low mantissa bits


def _snap(v: np.ndarray, mask: int) -> np.ndarray:
    """Round float32 ``v`` to an integer's low bits exactly as meshoptimizer's SIMD filters do."""
    return (v + _SNAP).astype(np.float32).view(np.uint32) & mask


def _apply_filter(rows: np.ndarray, filter: str) -> np.ndarray:
    if filter == "NONE" or len(rows) == 0:
        return rows
    if filter == "EXPONENTIAL":
        return _filter_exp(rows)
    if filter == "QUATERNION":
        return _filter_quat(rows)
    return _filter_oct(rows)


def _filter_oct(rows: np.ndarray) -> np.ndarray:
    """Octahedral unit vectors: 4 x int8 (stride 4) or 4 x int16 (stride 8); w passes through."""
    wide = rows.shape[1] == 8
    comp = rows.view("<i2" if wide else "i1")
    one, mask = (32767, 0xFFFF) if wide else (127, 0xFF)
    with np.errstate(all="ignore"):
        x = comp[:, 0].astype(_F32)
        y = comp[:, 1].astype(_F32)
        zraw = (
            (comp[:, 2].astype(np.int32) & 0x7FFF) if wide else comp[:, 2]
        )  # as the SIMD code unpacks z
        z = zraw.astype(_F32) - (np.abs(x) + np.abs(y))
        t = np.minimum(z, _F32(0))
        x = x + np.where(x < 0, -t, t)
        y = y + np.where(y < 0, -t, t)
        s = _F32(one) / np.sqrt(x * x + (y * y + z * z))
        out = comp.copy()
        dt = out.dtype
        out[:, 0] = _snap(x * s, mask).astype(np.uint16 if wide else np.uint8).view(dt)
        out[:, 1] = _snap(y * s, mask).astype(np.uint16 if wide else np.uint8).view(dt)
        out[:, 2] = _snap(z * s, mask).astype(np.uint16 if wide else np.uint8).view(dt)
    return out.view(np.uint8).reshape(rows.shape)


def _filter_quat(rows: np.ndarray) -> np.ndarray:
    """Max-component-dropped quaternions: 3 x int16 + (1.0 | index of the dropped component).

    Worked in units of the encoded 1.0 (``one``): x = c * ((32767 / sqrt 2) / one) and
    w = sqrt(2 one² - (cx² + cy² + cz²)) * the same factor. This float32 sequence reproduces
    meshoptimizer 1.x (npm) bit for bit (found by testing candidates against 400,000 of its
    decodes); the specification's own formula differs from it by at most 1 unit, as it allows.
    """
    comp = rows.view("<i2")
    scale_k = (_F32(1) / np.sqrt(_F32(2))) * _F32(32767)
    with np.errstate(all="ignore"):
        one = (comp[:, 3].astype(np.int32) | 3).astype(_F32)
        sk = scale_k / one
        cx, cy, cz = (comp[:, j].astype(_F32) for j in range(3))
        ww = one * one * _F32(2) - (cx * cx + (cy * cy + cz * cz))
        w = np.sqrt(np.where(ww > 0, ww, _F32(0))) * sk
        vals = np.stack(
            [_snap(w, 0xFFFF)] + [_snap(v * sk, 0xFFFF) for v in (cx, cy, cz)], axis=1
        ).astype(np.uint16)
    qc = (comp[:, 3] & 3).astype(np.intp)
    out = np.empty_like(vals)
    n = np.arange(len(rows))
    for j in range(4):  # component j of (w, x, y, z) goes to slot (qc + j) % 4
        out[n, (qc + j) & 3] = vals[:, j]
    return out.view(np.uint8).reshape(rows.shape)


def _filter_exp(rows: np.ndarray) -> np.ndarray:
    """Each 32-bit value: 8-bit signed exponent, 24-bit signed mantissa -> float32 m * 2^e."""
    v = rows.view("<i4").ravel()
    e = v >> 24
    m = (v << 8) >> 8
    scale = (((e + 127) << 23).astype(np.uint32)).view(_F32)  # 2^e built from its exponent bits
    with np.errstate(all="ignore"):
        out = scale * m.astype(_F32)
    return out.view(np.uint8).reshape(rows.shape)


# ---------------------------------------------------------------- indices (modes 1 and 2)


def _varint(buf: bytes, p: int) -> tuple[int, int]:
    """Unsigned LEB128 of at most 5 bytes (as meshoptimizer reads it) -> (value, next position)."""
    b = buf[p]
    if b < 128:
        return b, p + 1
    v, shift = b & 127, 7
    for i in range(1, 5):
        b = buf[p + i]
        v |= (b & 127) << shift
        shift += 7
        if b < 128:
            return v & 0xFFFFFFFF, p + i + 1
    return v & 0xFFFFFFFF, p + 5


def _pack(values: array, stride: int) -> bytes:
    out = np.frombuffer(values, np.uint32) if values.itemsize == 4 else np.array(values, np.uint32)
    return (out.astype("<u2") if stride == 2 else out.astype("<u4")).tobytes()


def _decode_triangles(buf: bytes, count: int, stride: int) -> bytes:
    """A TRIANGLES stream (version 1, header 0xe1), step for step as meshoptimizer decodes it."""
    _check_header(buf, "TRIANGLES")
    ntri = count // 3
    M = 0xFFFFFFFF
    efa = [M] * 16  # edge FIFO (a, b) and vertex FIFO, initialised to ~0 like meshoptimizer
    efb = [M] * 16
    vf = [M] * 16
    eo = vo = 0
    nxt = last = 0
    out = array("I", bytes(4 * count)) if array("I").itemsize == 4 else array("L", [0] * count)
    code = 1
    data = 1 + ntri
    safe_end = len(buf) - 16
    aux = buf[safe_end:]
    o = 0
    for _ in range(ntri):
        if data > safe_end:
            raise _fail(f"TRIANGLES data is truncated (triangle {o // 3})")
        ct = buf[code]
        code += 1
        if ct < 0xF0:
            fe = (eo - 1 - (ct >> 4)) & 15
            a, b = efa[fe], efb[fe]
            fec = ct & 15
            if fec < 13:
                if fec == 0:
                    c = nxt
                    nxt = (nxt + 1) & M
                    vf[vo] = c
                    vo = (vo + 1) & 15
                else:
                    c = vf[(vo - 1 - fec) & 15]
            else:
                if fec == 15:
                    v, data = _varint(buf, data)
                    c = last = (last + ((v >> 1) ^ -(v & 1))) & M
                else:
                    c = last = (last + (-1 if fec == 13 else 1)) & M
                vf[vo] = c
                vo = (vo + 1) & 15
            efa[eo], efb[eo] = c, b
            eo = (eo + 1) & 15
            efa[eo], efb[eo] = a, c
            eo = (eo + 1) & 15
        else:
            if ct < 0xFE:
                ca = aux[ct & 15]
                feb, fec = ca >> 4, ca & 15
                a = nxt
                nxt = (nxt + 1) & M
                if feb == 0:
                    b = nxt
                    nxt = (nxt + 1) & M
                else:
                    b = vf[(vo - feb) & 15]
                if fec == 0:
                    c = nxt
                    nxt = (nxt + 1) & M
                else:
                    c = vf[(vo - fec) & 15]
                pb, pc = feb == 0, fec == 0
            else:
                ca = buf[data]
                data += 1
                feb, fec = ca >> 4, ca & 15
                if ca == 0:
                    nxt = 0
                if ct == 0xFE:
                    a = nxt
                    nxt = (nxt + 1) & M
                else:
                    a = 0
                if feb == 0:
                    b = nxt
                    nxt = (nxt + 1) & M
                else:
                    b = vf[(vo - feb) & 15]
                if fec == 0:
                    c = nxt
                    nxt = (nxt + 1) & M
                else:
                    c = vf[(vo - fec) & 15]
                if ct == 0xFF:
                    v, data = _varint(buf, data)
                    a = last = (last + ((v >> 1) ^ -(v & 1))) & M
                if feb == 15:
                    v, data = _varint(buf, data)
                    b = last = (last + ((v >> 1) ^ -(v & 1))) & M
                if fec == 15:
                    v, data = _varint(buf, data)
                    c = last = (last + ((v >> 1) ^ -(v & 1))) & M
                pb, pc = feb == 0 or feb == 15, fec == 0 or fec == 15
            vf[vo] = a
            vo = (vo + 1) & 15
            vf[vo] = b
            vo = (vo + pb) & 15
            vf[vo] = c
            vo = (vo + pc) & 15
            efa[eo], efb[eo] = b, a
            eo = (eo + 1) & 15
            efa[eo], efb[eo] = c, b
            eo = (eo + 1) & 15
            efa[eo], efb[eo] = a, c
            eo = (eo + 1) & 15
        out[o] = a
        out[o + 1] = b
        out[o + 2] = c
        o += 3
    if data != safe_end:
        raise _fail(
            f"TRIANGLES data has {safe_end - data} bytes no triangle reads"
            if data < safe_end
            else "TRIANGLES data reads into its code table"
        )
    return _pack(out, stride)


def _decode_sequence(buf: bytes, count: int, stride: int) -> bytes:
    """An INDICES stream (header 0xd1): varint deltas against one of two baselines."""
    _check_header(buf, "INDICES")
    M = 0xFFFFFFFF
    last = [0, 0]
    out = array("I", bytes(4 * count)) if array("I").itemsize == 4 else array("L", [0] * count)
    p = 1
    safe_end = len(buf) - 4
    for i in range(count):
        if p >= safe_end:
            raise _fail(f"INDICES data is truncated (index {i})")
        b = buf[p]
        if b < 128:
            v = b
            p += 1
        else:
            v, p = _varint(buf, p)
        base = v & 1
        v >>= 1
        last[base] = idx = (last[base] + ((v >> 1) ^ -(v & 1))) & M
        out[i] = idx
    if p != safe_end:
        raise _fail(
            f"INDICES data has {safe_end - p} bytes no index reads"
            if p < safe_end
            else "INDICES data reads into its tail"
        )
    return _pack(out, stride)


# ---------------------------------------------------------------- compiled path


def _decode_fast(buf: bytes, count: int, stride: int, mode: str, filter: str) -> bytes:
    """The same decode in C; its error codes become the pure path's messages (by re-running it)."""
    assert _fast is not None  # called only where the compiled decoder is loaded
    code = {"ATTRIBUTES": 0, "TRIANGLES": 1, "INDICES": 2}[mode]
    out = bytearray(count * stride)
    rc = _fast.decode(out, buf, count, stride, code, FILTERS.index(filter))
    if rc != 0:  # rare: let the reference path produce its precise message
        decode_view(buf, count, stride, mode, filter, pure=True)
        raise _fail(f"{mode} data is corrupt")  # pragma: no cover - the pure path raises first
    return bytes(out)
