"""The one glTF writer of the tests, the fixture builders and the benchmarks.

Primitives: ``Buffer`` packs numpy arrays into one binary buffer and writes the
bufferViews and accessors that point into it (4-byte aligned, matrices column-major);
``data_uri``, ``glb`` (GLB container) and ``write_gltf`` write documents. ``Builder`` adds
nodes on top for small hand-made documents; ``rig``, ``chain`` and ``flat`` are ready ones.

Used by the hostile-input and fuzz tests, ``fixtures/build.py``, ``fixtures/lint/build.py``,
``fixtures/hostile/build.py`` and ``benchmarks/gen.py`` (which import it via ``sys.path``).
Nothing here validates; it writes exactly what it is told (hostile files included).
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np

CTYPE = {
    np.dtype("i1"): 5120,
    np.dtype("u1"): 5121,
    np.dtype("<i2"): 5122,
    np.dtype("<u2"): 5123,
    np.dtype("<u4"): 5125,
    np.dtype("<f4"): 5126,
}
DTYPE = {v: k for k, v in CTYPE.items()}
ATYPE = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
DATA_URI = "data:application/octet-stream;base64,"


def data_uri(data: bytes) -> str:
    return DATA_URI + base64.b64encode(bytes(data)).decode()


class Buffer:
    """One binary buffer (``data``) with its ``views`` and ``accessors`` (lists of dicts)."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def pad(self) -> None:
        while len(self.data) % 4:
            self.data.append(0)

    def view(self, raw: bytes, **props) -> int:
        """Append ``raw`` (4-byte aligned) as a bufferView with extra ``props`` (byteStride, target)."""
        self.pad()
        self.views.append(
            {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw), **props}
        )
        self.data += raw
        return len(self.views) - 1

    def accessor(
        self,
        data,
        atype: str | None = None,
        ctype: int | str | None = None,
        bounds: bool = False,
        view_props: dict | None = None,
        **props,
    ) -> int:
        """Append ``data`` as a bufferView + accessor; returns the accessor index.

        ``ctype``: a componentType or dtype; by default float32 for floats, the array's own
        dtype for integers (uint16 when glTF has none). (n, 4, 4) arrays are row-major
        matrices, stored column-major. ``bounds`` adds min/max of the stored values;
        ``props`` are set on the accessor last (they may replace min/max)."""
        a = np.asarray(data)
        if ctype is not None:
            a = a.astype(
                DTYPE[ctype] if isinstance(ctype, int) else np.dtype(ctype).newbyteorder("<")
            )
        elif a.dtype.kind == "f":
            a = a.astype("<f4")
        elif a.dtype not in CTYPE:
            a = a.astype("<u2")
        width = int(np.prod(a.shape[1:])) if a.ndim > 1 else 1
        if a.ndim == 3:  # (n, 4, 4) row-major matrices -> column-major
            a = np.swapaxes(a, 1, 2)
        a = np.ascontiguousarray(a)
        v = self.view(a.tobytes(), **(view_props or {}))
        acc = {
            "bufferView": v,
            "componentType": CTYPE[a.dtype],
            "count": int(a.shape[0]),
            "type": atype or ATYPE[width],
        }
        if bounds:
            acc["min"] = np.atleast_1d(a.min(axis=0)).tolist()
            acc["max"] = np.atleast_1d(a.max(axis=0)).tolist()
        acc.update(props)
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def buffer(self, uri: str | None = "data") -> dict:
        """buffer 0: ``{"byteLength", "uri"}``, the data as a data: URI (``'data'``), a file
        name, or no uri (GLB)."""
        self.pad()
        buf: dict = {"byteLength": len(self.data)}
        if uri == "data":
            buf["uri"] = data_uri(self.data)
        elif uri is not None:
            buf["uri"] = uri
        return buf


class Builder:
    """Accumulates a small glTF document; buffer 0 is ``buf`` (its bytes: ``bin``)."""

    def __init__(self) -> None:
        self.json: dict = {
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": []}],
            "nodes": [],
        }
        self.buf = Buffer()

    @property
    def bin(self) -> bytearray:
        return self.buf.data

    def node(self, name: str, **props) -> int:
        self.json["nodes"].append({"name": name, **props})
        return len(self.json["nodes"]) - 1

    def child(self, parent: int, child: int) -> None:
        self.json["nodes"][parent].setdefault("children", []).append(child)

    def accessor(self, data, atype: str | None = None) -> int:
        """Append ``data`` (float32 unless integer; float SCALARs get min/max)."""
        self.json.setdefault("bufferViews", self.buf.views)
        self.json.setdefault("accessors", self.buf.accessors)
        a = np.asarray(data)
        width = int(np.prod(a.shape[1:])) if a.ndim > 1 else 1
        return self.buf.accessor(
            a, atype, bounds=a.dtype.kind == "f" and (atype or ATYPE[width]) == "SCALAR"
        )

    def finish(self, uri: str | None = "data") -> dict:
        """A copy of the JSON with buffer 0 as a data: URI (``uri='data'``), a file name, or none (GLB)."""
        self.buf.pad()
        doc = json.loads(json.dumps(self.json))
        if self.buf.data:
            doc["buffers"] = [self.buf.buffer(uri)]
        return doc


def glb(doc: dict, binary: bytes | None = None) -> bytes:
    """Pack a GLB 2.0 container (JSON chunk padded with spaces, BIN padded with zeros)."""
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
    if binary is not None:
        b = bytes(binary) + b"\0" * (-len(binary) % 4)
        chunks += struct.pack("<II", len(b), 0x004E4942) + b
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def rig(joints: int = 4, animated: bool = True, uri: str | None = "data") -> tuple[dict, bytes]:
    """A skinned chain: a non-joint root, ``joints`` joints, a skinned mesh node, a clip."""
    b = Builder()
    root = b.node("Armature", rotation=[0.0, 0.0, 0.7071067811865476, 0.7071067811865476])
    b.json["scenes"][0]["nodes"].append(root)
    prev = root
    js = []
    for k in range(joints):
        j = b.node(f"joint{k}", translation=[0.0, 1.0 if k else 0.0, 0.0])
        b.child(prev, j)
        js.append(j)
        prev = j
    ibm = np.tile(np.eye(4), (joints, 1, 1))
    for k in range(joints):
        ibm[k, 1, 3] = -float(k)
    skin = {"joints": js, "inverseBindMatrices": b.accessor(ibm, "MAT4"), "name": "rig"}
    b.json["skins"] = [skin]
    mesh_node = b.node("body", skin=0)
    b.json["scenes"][0]["nodes"].append(mesh_node)
    if animated:
        t = b.accessor(np.array([0.0, 0.5, 1.0]))
        ang = np.array([0.0, 0.4, 0.8])
        rot = np.stack([np.zeros(3), np.zeros(3), np.sin(ang / 2), np.cos(ang / 2)], -1)
        r = b.accessor(rot)
        tr = b.accessor(np.array([[0.0, 1.0, 0.0], [0.0, 1.5, 0.0], [0.0, 1.0, 0.0]]))
        b.json["animations"] = [
            {
                "name": "bend",
                "samplers": [
                    {"input": t, "output": r},
                    {"input": t, "output": tr, "interpolation": "STEP"},
                ],
                "channels": [
                    {"sampler": 0, "target": {"node": js[1 % joints], "path": "rotation"}},
                    {"sampler": 1, "target": {"node": js[-1], "path": "translation"}},
                ],
            }
        ]
    return b.finish(uri), bytes(b.bin)


def write_gltf(path: Path, doc: dict) -> Path:
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def chain(n: int) -> dict:
    """A single chain of ``n`` nodes, listed leaf first (file order must not matter)."""
    nodes = [{"name": f"n{i}"} for i in range(n)]
    for i in range(n - 1):
        nodes[i]["children"] = [i + 1]
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes}


def flat(n: int) -> dict:
    """One root with ``n - 1`` children."""
    nodes = [{"name": "root", "children": list(range(1, n))}] + [
        {"name": f"n{i}"} for i in range(1, n)
    ]
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes}
