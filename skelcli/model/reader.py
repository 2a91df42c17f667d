"""The one reader of a glTF document: tolerant, it returns arrays plus diagnostics.

Every command reads through it. ``skelcli check`` reports every diagnostic as a
finding; the loader (``tree``, ``fk``, the Python API) raises the first fatal
diagnostic of the part it uses, as a one-line :class:`AssetError` with the same
JSON pointer. Parts are read on first use and cached (ozz's ``RawSkeleton::Validate``
beside its runtime skeleton; trimesh's one reader with ``ignore_broken``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..errors import AssetError
from ..file.document import Document, _show, as_int
from .diagnostics import Diagnostic, detail, diagnostic, reference

if TYPE_CHECKING:
    import numpy as np

    from ..file.accessors import AccessorInfo
    from .animation import Clip
    from .hierarchy import NodeGraph
    from .rest import RestPose

# Required extensions that cannot change a skeleton's numbers: they pass (README lists them).
HARMLESS_EXTENSIONS = frozenset(
    {
        "KHR_draco_mesh_compression",
        "KHR_mesh_quantization",
        "KHR_texture_transform",
        "KHR_texture_basisu",
        "EXT_texture_webp",
        "EXT_texture_avif",
        "KHR_materials_pbrSpecularGlossiness",
        "KHR_materials_unlit",
        "KHR_materials_clearcoat",
        "KHR_materials_transmission",
        "KHR_materials_volume",
        "KHR_materials_ior",
        "KHR_materials_specular",
        "KHR_materials_sheen",
        "KHR_materials_emissive_strength",
        "KHR_materials_iridescence",
        "KHR_materials_anisotropy",
        "KHR_materials_dispersion",
        "KHR_materials_variants",
        "KHR_lights_punctual",
        "KHR_xmp_json_ld",
        "EXT_lights_image_based",
        "EXT_mesh_gpu_instancing",
        # VRM: the humanoid maps skelcli reads (they change no transform); spring bones and
        # node constraints move nodes at runtime, after the stored rest pose and keys, which
        # are read as written (fk shows the skeleton without that runtime layer)
        "VRM",
        "VRMC_vrm",
        "VRMC_vrm_animation",
        "VRMC_springBone",
        "VRMC_springBone_extended_collider",
        "VRMC_node_constraint",
    }
)
HARMLESS_PREFIXES = (
    "KHR_materials_",
    "KHR_texture_",
    "EXT_texture_",
    "VRMC_materials_",
)  # materials and textures only
# What skelcli itself decodes (reported by `tree --json` / check JSON).
DECODED_EXTENSIONS = frozenset(
    {"KHR_mesh_quantization", "EXT_meshopt_compression", "KHR_animation_pointer"}
)


_ACCESSORS = None


def _accessors():
    """``file.accessors`` (it imports numpy), imported on first use: a relative import in a
    function costs microseconds per call, and a file decodes dozens of accessors."""
    global _ACCESSORS
    if _ACCESSORS is None:
        from ..file import accessors

        _ACCESSORS = accessors
    return _ACCESSORS


def _np():
    import numpy

    return numpy


def harmless(ext: str) -> bool:
    """A required extension skelcli reads correctly without implementing it, or decodes."""
    return (
        ext in HARMLESS_EXTENSIONS or ext in DECODED_EXTENSIONS or ext.startswith(HARMLESS_PREFIXES)
    )


# ------------------------------------------------------------------ the reader
class Reader:
    """A tolerant view of one document; every part is read once, with its diagnostics."""

    def __init__(self, doc: Document):
        self.doc = doc
        self.json: dict = doc.json
        self._parts: dict[Any, tuple[Any, list[Diagnostic]]] = {}
        self._arrays: dict[str, list] = {}
        # (accessor, as floats) -> decoded data; ("finite", accessor) -> all finite
        self._decoded: dict[tuple[int | str, bool | int], tuple[Any, AssetError | None]] = {}

    # ------------------------------------------------------------ parts
    def part(self, key: Any, build: Callable[[list[Diagnostic]], Any]) -> Any:
        """``build(diags)`` once per key; its diagnostics stay with the part."""
        if key not in self._parts:
            diags: list[Diagnostic] = []
            self._parts[key] = (build(diags), diags)
        return self._parts[key][0]

    def strict(self, key: Any, build: Callable[[list[Diagnostic]], Any]) -> Any:
        """The part, raising its first fatal diagnostic (the loader's view)."""
        value = self.part(key, build)
        self.raise_first(key)
        return value

    def raise_first(self, key: Any) -> None:
        """Raise the first fatal diagnostic of part ``key`` (read already)."""
        for d in self.diagnostics_of(key):
            if d.fatal:
                raise d.error(self.doc.file)

    def diagnostics_of(self, key: Any) -> list[Diagnostic]:
        return self._parts[key][1] if key in self._parts else []

    def label(self, i: int | None) -> str:
        """``node 3 'Arm'`` (how messages name a node)."""
        if i is None:
            return "an unresolved node"
        names = self._names
        return f"node {i} {names[i]!r}" if 0 <= i < len(names) and names[i] else f"node {i}"

    @property
    def diagnostics(self) -> list[Diagnostic]:
        """Every diagnostic of the parts read so far, without repeats."""
        seen, out = set(), []
        for _, diags in self._parts.values():
            for d in diags:
                if d not in seen:
                    seen.add(d)
                    out.append(d)
        return out

    def read_all(self) -> list[Diagnostic]:
        """Read every part check needs and return all diagnostics."""
        self.header()
        _ = self.graph, self.rest  # reading a part records its diagnostics
        for s in range(len(self.array("skins"))):
            self.skin_joints(s)
        _ = self.clips
        return self.diagnostics

    # ------------------------------------------------------------ JSON access (never raises)
    def array(self, key: str, obj: Any = None) -> list:
        if obj is None and key in self._arrays:  # top-level arrays: looked up once
            return self._arrays[key]
        src = self.json if obj is None else obj
        v = src.get(key, []) if isinstance(src, dict) else []
        v = v if isinstance(v, list) else []
        if obj is None:
            self._arrays[key] = v
        return v

    def item(self, key: str, i: int) -> dict:
        a = self.array(key)
        v = a[i] if 0 <= i < len(a) else None
        return v if isinstance(v, dict) else {}

    def count(self, key: str) -> int:
        return len(self.array(key))

    def ref(self, v: Any, key: str) -> int | None:
        """``v`` as a valid index into the top-level array ``key``, else None."""
        i = v if type(v) is int else as_int(v)
        return i if i is not None and 0 <= i < len(self.array(key)) else None

    # ------------------------------------------------------------ sections
    def header(self) -> None:
        """asset.version and extensionsRequired (fatal: the numbers could be wrong)."""
        self.part("header", self._header)

    def _header(self, diags: list[Diagnostic]) -> None:
        asset = self.json.get("asset")
        version = asset.get("version") if isinstance(asset, dict) else None
        if not isinstance(version, str) or version.split(".")[0] != "2" or not version[2:3]:
            got = "missing" if version is None else _show(version)
            diags.append(
                diagnostic(
                    "SK110", "/asset/version" if isinstance(asset, dict) else "/asset", version=got
                )
            )
        for k, ext in enumerate(self.array("extensionsRequired")):
            if isinstance(ext, str) and not harmless(ext):
                diags.append(diagnostic("SK109", f"/extensionsRequired/{k}", ext=ext))

    def extensions(self) -> tuple[list[str], list[str]]:
        """(extensionsUsed, those of them skelcli decodes)."""
        import importlib.util

        used = [e for e in self.array("extensionsUsed") if isinstance(e, str)]
        decoded = set(DECODED_EXTENSIONS)
        if "KHR_draco_mesh_compression" in used and importlib.util.find_spec("DracoPy") is not None:
            decoded.add("KHR_draco_mesh_compression")  # the optional extra is installed
        return used, [e for e in used if e in decoded]

    def require_header(self) -> None:
        self.strict("header", self._header)

    @functools.cached_property
    def graph(self) -> NodeGraph:
        from .hierarchy import NodeGraph

        return self.part("graph", lambda d: NodeGraph(self, d))

    @functools.cached_property
    def _names(self) -> list[str]:
        return self.graph.names

    @functools.cached_property
    def rest(self) -> RestPose:
        from .rest import RestPose

        return self.part("rest", lambda d: RestPose(self, d))

    def skin_joints(self, s: int) -> list[int | None]:
        """Joint nodes of skin ``s`` (None where a reference is invalid)."""
        return self.part(("skin", s), lambda d: self._skin_joints(s, d))

    def _skin_joints(self, s: int, diags: list[Diagnostic]) -> list[int | None]:
        p = f"/skins/{s}"
        raw = self.array("skins")[s] if 0 <= s < self.count("skins") else None
        if not isinstance(raw, dict):
            diags.append(diagnostic("SK102", p, expected="an object", got=_show(raw)))
            return []
        if "name" in raw and not isinstance(raw["name"], str):
            diags.append(
                diagnostic("SK102", f"{p}/name", expected="a string", got=_show(raw["name"]))
            )
        joints = raw.get("joints")
        if not isinstance(joints, list) or not joints:
            expected, got = (
                ("an array", _show(joints))
                if not isinstance(joints, list)
                else ("at least one joint", "an empty array")
            )
            diags.append(diagnostic("SK102", f"{p}/joints", expected=expected, got=got))
            return []
        n = self.count("nodes")
        out: list[int | None] = []
        for k, j in enumerate(joints):
            if type(j) is int and 0 <= j < n:
                out.append(j)
                continue
            i, d = reference(j, f"{p}/joints/{k}", n, "nodes")
            if d:
                diags.append(d)
            out.append(i)
        return out

    @functools.cached_property
    def joint_nodes(self) -> set[int]:
        return {j for s in range(self.count("skins")) for j in self.skin_joints(s) if j is not None}

    @property
    def clips(self) -> list[Clip]:
        hit = self._parts.get(
            "clips"
        )  # every animation rule asks: parsed once, no import when read
        if hit is not None:
            return hit[0]
        from .animation import parse_clips

        return self.part("clips", lambda d: parse_clips(self, d))

    # ------------------------------------------------------------ accessors
    def accessor(self, i: int | None) -> AccessorInfo | None:
        """The validated header of accessor ``i``, or None (an SK002 diagnostic)."""
        if i is None:
            return None
        hit = self._parts.get(
            ("accessor", i)
        )  # looked up per channel and rule: no closure when read
        if hit is not None:
            return hit[0]
        return self.part(("accessor", i), lambda d: self._accessor(i, d))

    def _accessor(self, i: int, diags: list[Diagnostic]):
        try:
            return _accessors().accessor_info(self.doc, i)
        except AssetError as e:
            diags.append(self._data_error(e, i))
            return None

    def read(self, i: int | None, as_float: bool = True) -> np.ndarray | None:
        """Decoded data of accessor ``i``; None when it has no data to check or fails."""
        info = self.accessor(i)
        if i is None or info is None:
            return None
        if info.view is None and info.sparse is None and not self._compressed(i):
            return None
        return self.part(("data", i, as_float), lambda d: self._read(i, as_float, d))

    def _compressed(self, i: int) -> bool:
        """Accessor ``i`` holds KHR_draco_mesh_compression data (no bufferView of its own)."""
        if "KHR_draco_mesh_compression" not in self.array("extensionsUsed"):
            return False
        from ..file.draco import sources

        return i in sources(self.doc)

    def decode(self, i: int, as_float: bool = True) -> np.ndarray:
        """``read_accessor(doc, i)``, decoded once per file: every part that reads accessor ``i``
        (a sampler's keys, a family's check of them) shares the array, or the AssetError again.
        The array is shared: callers copy before changing it."""
        key = (i, as_float)
        hit = self._decoded.get(key)
        if hit is None:
            try:
                hit = (_accessors().read_accessor(self.doc, i, as_float=as_float), None)
            except AssetError as e:
                hit = (None, e)
            self._decoded[key] = hit
        if hit[1] is not None:
            raise hit[1]
        return hit[0]

    def finite(self, i: int) -> bool:
        """Every value of accessor ``i`` (decoded already, as floats) is finite; tested once."""
        key = ("finite", i)
        hit = self._decoded.get(key)
        if hit is None:
            hit = self._decoded[key] = (bool(_np().isfinite(self.decode(i)).all()), None)
        return hit[0]

    def _read(self, i: int, as_float: bool, diags: list[Diagnostic]):
        try:
            return self.decode(i, as_float)
        except AssetError as e:
            from ..file.draco import (
                DecoderMissing,
            )  # imported on this path only: most reads succeed

            if isinstance(
                e, DecoderMissing
            ):  # one info per file: what was not decoded, and how to get it
                diags.append(diagnostic("SK003", "/extensionsUsed", fatal=False, detail=e.message))
            else:
                diags.append(self._data_error(e, i))
            return None

    @staticmethod
    def _data_error(e: AssetError, i: int) -> Diagnostic:
        ptr = e.pointer or f"/accessors/{i}"
        msg = e.message if not ptr.startswith("/accessors/") else f"accessor {i}: {e.message}"
        return detail(ptr, msg)
