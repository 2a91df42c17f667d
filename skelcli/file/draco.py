"""KHR_draco_mesh_compression: the attributes of Draco-compressed primitives, decoded with
Google's Draco library through DracoPy (the optional extra ``pip install skelcli[draco]``).

Such accessors have no bufferView of their own; the reader gets their values from here.
Without DracoPy, reading one raises :class:`DecoderMissing` (check: one info finding)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import AssetError

if TYPE_CHECKING:
    from .document import Document

EXT = "KHR_draco_mesh_compression"
INSTALL = "pip install 'skelcli[draco]'"


class DecoderMissing(AssetError):
    """Compressed data skelcli can read only with an optional decoder."""


def sources(doc: Document) -> dict[int, tuple[int, int, str]]:
    """accessor -> (compressed bufferView, Draco attribute id, pointer) for every attribute of
    every Draco primitive."""
    return doc.cached(("draco-sources",), lambda: _sources(doc))


def _sources(doc: Document) -> dict[int, tuple[int, int, str]]:
    out: dict[int, tuple[int, int, str]] = {}
    meshes = doc.json.get("meshes")
    for m, mesh in enumerate(meshes if isinstance(meshes, list) else []):
        prims = mesh.get("primitives") if isinstance(mesh, dict) else None
        for k, prim in enumerate(prims if isinstance(prims, list) else []):
            ext = (
                prim.get("extensions", {}).get(EXT)
                if isinstance(prim, dict) and isinstance(prim.get("extensions"), dict)
                else None
            )
            attrs = prim.get("attributes") if isinstance(prim, dict) else None
            if (
                not isinstance(ext, dict)
                or not isinstance(attrs, dict)
                or not isinstance(ext.get("attributes"), dict)
            ):
                continue
            ptr = f"/meshes/{m}/primitives/{k}/extensions/{EXT}"
            for name, uid in ext["attributes"].items():
                acc = attrs.get(name)
                if type(acc) is int and type(uid) is int and type(ext.get("bufferView")) is int:
                    out.setdefault(acc, (ext["bufferView"], uid, ptr))
    return out


def attribute(doc: Document, view: int, uid: int, ptr: str, count: int, width: int) -> np.ndarray:
    """(count, width) values of Draco attribute ``uid`` in compressed bufferView ``view``."""
    mesh = doc.cached(("draco", view), lambda: _decode(doc, view, ptr))
    att = mesh.get_attribute_by_unique_id(uid)
    if att is None:
        raise AssetError(f"the Draco data has no attribute with id {uid}", ptr)
    data = np.asarray(att["data"])
    data = data.reshape(len(data), -1) if data.ndim else data.reshape(0, width)
    if data.shape != (count, width):
        raise AssetError(
            f"Draco attribute {uid} holds {data.shape[0]}×{data.shape[1] if data.ndim > 1 else 0} "
            f"values, the accessor says {count}×{width}",
            ptr,
        )
    return data


def _decode(doc: Document, view: int, ptr: str):
    try:
        import DracoPy
    except ImportError:
        raise DecoderMissing(
            f"{EXT}: mesh data not decoded (DracoPy is not installed: {INSTALL})", ptr
        ) from None
    from .views import view_bytes

    data, _, _ = view_bytes(doc, view)
    try:
        return DracoPy.decode(bytes(data))
    except Exception as e:  # the library's own error types vary between versions
        raise AssetError(
            f"{EXT}: cannot decode bufferView {view}: {type(e).__name__}: {e}", ptr
        ) from None


def grid_step(values: np.ndarray) -> float:
    """The quantisation step of Draco-decoded values (0.0: not on a grid).

    Draco's quantizer maps each component from its minimum over the data to integers
    0 .. 2^bits - 1, one range (the largest component span) for all components; the minima and
    that range are the data's own, so the step range / (2^bits - 1) follows from the decoded
    values: the fewest bits whose grid holds every value (within float32 rounding). The bits
    are in the bitstream only after the entropy-coded values, which DracoPy does not expose."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2 or not len(v) or not np.isfinite(v).all():
        return 0.0
    lo = v.min(axis=0)
    span = float((v.max(axis=0) - lo).max())
    if span <= 0.0:
        return 0.0
    # float32 decoding rounds each value by half a unit in its last place; two units allowed
    eps = 2.0 * float(np.finfo(np.float32).eps) * float(np.abs(v).max())
    q = v - lo
    for bits in range(1, 31):
        step = span / (2**bits - 1)
        if eps > 0.25 * step:
            return 0.0  # finer than float32 tells apart: any values would fit
        k = q / step
        if float(np.abs(k - np.round(k)).max()) * step <= max(0.01 * step, eps):
            return step
    return 0.0
