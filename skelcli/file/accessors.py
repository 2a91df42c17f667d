"""Accessor decoding (glTF 2.0 §3.6): every component type, normalized integers,
byteStride, matrix column padding and sparse substitution.

Sizes are checked against the real buffer before any array is allocated.
"""

from __future__ import annotations

import numpy as np

from ..errors import AssetError
from .document import Document, get_int, get_str, index, opt_index
from .fp import quiet
from .views import view_bytes

COMPONENTS: dict[
    int, tuple[np.dtype, int, float | None, bool]
] = {  # componentType: (numpy dtype, size, normalization divisor, signed)
    5120: (np.dtype("i1"), 1, 127.0, True),
    5121: (np.dtype("u1"), 1, 255.0, False),
    5122: (np.dtype("<i2"), 2, 32767.0, True),
    5123: (np.dtype("<u2"), 2, 65535.0, False),
    5125: (np.dtype("<u4"), 4, None, False),
    5126: (np.dtype("<f4"), 4, None, True),
}
TYPES = {
    "SCALAR": (1, 1),
    "VEC2": (1, 2),
    "VEC3": (1, 3),
    "VEC4": (1, 4),
    "MAT2": (2, 2),
    "MAT3": (3, 3),
    "MAT4": (4, 4),
}  # (columns, rows)
INDEX_TYPES = (5121, 5123, 5125)
MAX_IMPLICIT_BYTES = 1 << 28  # an accessor without a bufferView (zeros, maybe sparse), as float64


def quantum(ctype: int) -> float:
    """The step of a normalized integer component type (1/255, 1/32767...); 0 for floats."""
    divisor = COMPONENTS[ctype][2]
    return 1.0 / divisor if divisor else 0.0


def element_layout(ctype: int, atype: str) -> tuple[int, int]:
    """(column stride, element size) in bytes, with the spec's 4-byte column padding."""
    cols, rows = TYPES[atype]
    size = COMPONENTS[ctype][1]
    col = rows * size
    if cols > 1:
        col = (col + 3) & ~3
    return col, col * cols


class AccessorInfo:
    """The validated header of one accessor (no data read)."""

    def __init__(self, doc: Document, i: int):
        self.ptr = ptr = f"/accessors/{i}"
        acc = doc.item("accessors", i)
        self.json = acc
        self.ctype = get_int(acc, "componentType", ptr)
        if self.ctype not in COMPONENTS:
            raise AssetError(f"unknown componentType {self.ctype}", f"{ptr}/componentType")
        atype = get_str(acc, "type", ptr)
        if atype is None or atype not in TYPES:
            raise AssetError(f"unknown accessor type {atype!r}", f"{ptr}/type")
        self.type: str = atype
        self.count = get_int(acc, "count", ptr, lo=1)
        self.normalized = acc.get("normalized", False)
        if not isinstance(self.normalized, bool):
            raise AssetError("'normalized' must be a boolean", f"{ptr}/normalized")
        self.byte_offset = get_int(acc, "byteOffset", ptr, default=0)
        self.view = opt_index(acc, "bufferView", ptr, len(doc.array("bufferViews")), "bufferViews")
        self.sparse = acc.get("sparse")
        cols, rows = TYPES[self.type]
        self.shape = () if rows == 1 else (rows,) if cols == 1 else (rows, cols)

    @property
    def ncomp(self) -> int:
        cols, rows = TYPES[self.type]
        return cols * rows


def accessor_info(doc: Document, i: int) -> AccessorInfo:
    """``AccessorInfo(doc, i)``, validated once per document: the reader's header checks and
    every decode of the accessor share it (a file lints dozens of accessors, each read twice)."""
    return doc.memo(("accessor", i), lambda: AccessorInfo(doc, i))


def _strided(
    data: memoryview, ctype: int, atype: str, count: int, offset: int, stride: int | None, ptr: str
) -> np.ndarray:
    """A read-only view of ``count`` elements, after checking it fits ``data``."""
    dtype, csize = COMPONENTS[ctype][0], COMPONENTS[ctype][1]
    col, elem = element_layout(ctype, atype)
    stride = stride or elem
    if offset % csize:
        raise AssetError(
            f"byteOffset {offset} is not a multiple of the component size {csize}", ptr
        )
    if stride < elem:
        raise AssetError(f"byteStride {stride} is smaller than the element size {elem}", ptr)
    need = offset + stride * (count - 1) + elem
    if need > len(data):
        raise AssetError(f"{count} elements need {need} bytes, bufferView has {len(data)}", ptr)
    cols, rows = TYPES[atype]
    arr = np.ndarray(
        (count, cols, rows), dtype=dtype, buffer=data, offset=offset, strides=(stride, col, csize)
    )
    return arr


def read_accessor(doc: Document, i: int, *, as_float: bool = True) -> np.ndarray:
    """Decode accessor ``i`` to ``(count,)+shape``; matrices as row-major ``(count, r, c)``.

    With ``as_float`` the result is float64 (normalized integers mapped per the spec),
    else the raw integer values (for JOINTS_n / indices).
    """
    info = accessor_info(doc, i)
    cols, rows = TYPES[info.type]
    dtype, _, _divisor, _ = COMPONENTS[info.ctype]
    used = doc.json.get("extensionsUsed")
    if info.view is None and isinstance(used, list) and "KHR_draco_mesh_compression" in used:
        from . import draco

        src = draco.sources(doc).get(i)
        if src is not None:
            raw = (
                draco.attribute(doc, *src, info.count, cols * rows)
                .astype(dtype)
                .reshape(info.count, cols, rows)
            )
            return np.swapaxes(_convert(raw, info, as_float), 1, 2).reshape(
                (info.count, *info.shape)
            )
    if info.view is None:  # all zeros by the spec: bounded, since no buffer bounds it
        if info.count * cols * rows * 8 > MAX_IMPLICIT_BYTES:
            raise AssetError(
                f"accessor without a bufferView claims {info.count} elements, more than "
                f"{MAX_IMPLICIT_BYTES >> 20} MiB of zeros (refused)",
                f"{info.ptr}/count",
            )
        raw = np.zeros((info.count, cols, rows), dtype=dtype)
    else:
        data, stride, _ = doc.memo(("view", info.view), lambda: view_bytes(doc, info.view))
        raw = _strided(data, info.ctype, info.type, info.count, info.byte_offset, stride, info.ptr)
    if info.sparse is not None:
        raw = _apply_sparse(doc, info, raw)
    out = _convert(raw, info, as_float)
    if cols > 1:
        out = np.swapaxes(out, 1, 2)  # stored column-major
    return out.reshape((info.count, *info.shape))


def _convert(raw: np.ndarray, info: AccessorInfo, as_float: bool) -> np.ndarray:
    dtype, _, divisor, signed = COMPONENTS[info.ctype]
    if not as_float:
        return np.array(raw, dtype=np.int64 if dtype.kind != "f" else np.float64)
    with quiet():  # a signalling NaN in the data: NaN, checked by the callers
        out = np.array(raw, dtype=np.float64)
    if info.normalized and divisor is not None:
        out /= divisor
        if signed:
            np.maximum(out, -1.0, out=out)
    return out


def _apply_sparse(doc: Document, info: AccessorInfo, raw: np.ndarray) -> np.ndarray:
    ptr = f"{info.ptr}/sparse"
    sp = info.sparse
    if not isinstance(sp, dict):
        raise AssetError("sparse must be an object", ptr)
    n = get_int(sp, "count", ptr, lo=1)
    if n > info.count:
        raise AssetError(f"sparse count {n} exceeds accessor count {info.count}", f"{ptr}/count")
    ind, val = sp.get("indices"), sp.get("values")
    if not isinstance(ind, dict) or not isinstance(val, dict):
        raise AssetError("sparse needs 'indices' and 'values' objects", ptr)
    nviews = len(doc.array("bufferViews"))
    iptr, vptr = f"{ptr}/indices", f"{ptr}/values"
    ictype = get_int(ind, "componentType", iptr)
    if ictype not in INDEX_TYPES:
        raise AssetError(
            f"sparse indices componentType {ictype} must be 5121, 5123 or 5125",
            f"{iptr}/componentType",
        )
    idata, _, _ = view_bytes(
        doc, index(ind.get("bufferView"), f"{iptr}/bufferView", nviews, "bufferViews")
    )
    idx = _strided(
        idata, ictype, "SCALAR", n, get_int(ind, "byteOffset", iptr, default=0), None, iptr
    )
    idx = idx.reshape(n).astype(np.int64)
    if idx.size and (idx.max() >= info.count or (np.diff(idx) <= 0).any()):
        raise AssetError(
            "sparse indices must be strictly increasing and below the accessor count", iptr
        )
    vdata, _, _ = view_bytes(
        doc, index(val.get("bufferView"), f"{vptr}/bufferView", nviews, "bufferViews")
    )
    vals = _strided(
        vdata, info.ctype, info.type, n, get_int(val, "byteOffset", vptr, default=0), None, vptr
    )
    out = np.array(raw)
    out[idx] = vals
    return out


__all__ = ["COMPONENTS", "TYPES", "AccessorInfo", "accessor_info", "read_accessor"]
