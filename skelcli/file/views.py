"""The bytes of a bufferView: bounds and stride checked, decoded first where
EXT_meshopt_compression compresses it (accessors and Draco read views through this)."""

from __future__ import annotations

from ..errors import AssetError
from .document import Document, get_int, get_str, index


def view_bytes(doc: Document, v: int) -> tuple[memoryview, int | None, str]:
    """The bytes of bufferView ``v`` (decoded when EXT_meshopt_compression compresses it)
    and its byteStride."""
    ptr = f"/bufferViews/{v}"
    bv = doc.item("bufferViews", v)
    buf = index(bv.get("buffer"), f"{ptr}/buffer", len(doc.array("buffers")), "buffers")
    off = get_int(bv, "byteOffset", ptr, default=0)
    length = get_int(bv, "byteLength", ptr, lo=1)
    stride = bv.get("byteStride")
    if stride is not None:
        stride = get_int(bv, "byteStride", ptr, lo=4)
        if stride > 252 or stride % 4:
            raise AssetError(
                f"byteStride {stride} must be a multiple of 4 in 4..252", f"{ptr}/byteStride"
            )
    blen = doc.buffer_length(buf)
    if off + length > blen:
        raise AssetError(
            f"bufferView [{off}, {off + length}) exceeds buffer {buf} ({blen} bytes)", ptr
        )
    ext = bv.get("extensions", {}).get(MESHOPT) if isinstance(bv.get("extensions"), dict) else None
    if ext is not None:  # never read the fallback buffer: decode lazily, once per view
        return doc.cached(("meshopt", v), lambda: _meshopt_view(doc, v, ext, length)), stride, ptr
    data = doc.buffer(buf)
    return data[off : off + length], stride, ptr


MESHOPT = "EXT_meshopt_compression"


def _meshopt_view(doc: Document, v: int, ext, length: int) -> memoryview:
    """The decoded bytes of a compressed view: sizes checked against the view before decoding."""
    from . import meshopt

    ptr = f"/bufferViews/{v}/extensions/{MESHOPT}"
    if not isinstance(ext, dict):
        raise AssetError("expected an object", ptr)
    buf = index(ext.get("buffer"), f"{ptr}/buffer", len(doc.array("buffers")), "buffers")
    off = get_int(ext, "byteOffset", ptr, default=0)
    size = get_int(ext, "byteLength", ptr, lo=1)
    stride = get_int(ext, "byteStride", ptr, lo=1)
    count = get_int(ext, "count", ptr, lo=1)
    mode = get_str(ext, "mode", ptr)
    filt = get_str(ext, "filter", ptr, "NONE")
    if mode not in meshopt.MODES:
        raise AssetError(
            f"unknown mode {mode!r} (expected {', '.join(meshopt.MODES)})", f"{ptr}/mode"
        )
    if filt not in meshopt.FILTERS:
        raise AssetError(
            f"unknown filter {filt!r} (expected {', '.join(meshopt.FILTERS)})", f"{ptr}/filter"
        )
    if count * stride != length:
        raise AssetError(
            f"count {count} × byteStride {stride} = {count * stride} bytes, but the bufferView's "
            f"byteLength is {length}",
            ptr,
        )
    blen = doc.buffer_length(buf)
    if off + size > blen:
        raise AssetError(
            f"compressed range [{off}, {off + size}) exceeds buffer {buf} ({blen} bytes)", ptr
        )
    try:
        out = meshopt.decode_view(doc.buffer(buf)[off : off + size], count, stride, mode, filt)
    except AssetError as e:
        raise AssetError(f"{MESHOPT}: cannot decode: {e.message}", ptr) from None
    return memoryview(out)
