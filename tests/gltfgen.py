"""A tiny glTF writer for tests: build JSON + one binary buffer from numpy arrays.

Used by the hostile-input tests, the fuzz suite and ``fixtures/hostile/build.py``.
Nothing here validates; it writes exactly what it is told (hostile files included).
"""
from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np

CTYPE = {np.dtype("i1"): 5120, np.dtype("u1"): 5121, np.dtype("<i2"): 5122,
         np.dtype("<u2"): 5123, np.dtype("<u4"): 5125, np.dtype("<f4"): 5126}
ATYPE = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}


class Builder:
    """Accumulates a glTF document; ``bin`` is buffer 0."""

    def __init__(self) -> None:
        self.json: dict = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": []}],
                           "nodes": []}
        self.bin = bytearray()

    def node(self, name: str, **props) -> int:
        self.json["nodes"].append({"name": name, **props})
        return len(self.json["nodes"]) - 1

    def child(self, parent: int, child: int) -> None:
        self.json["nodes"][parent].setdefault("children", []).append(child)

    def accessor(self, data, atype: str | None = None) -> int:
        """Append ``data`` (float32 unless integer) as a bufferView + accessor."""
        a = np.asarray(data)
        if a.dtype.kind == "f":
            a = a.astype("<f4")
        elif a.dtype not in CTYPE:
            a = a.astype("<u2")
        width = int(np.prod(a.shape[1:])) if a.ndim > 1 else 1
        if a.ndim == 3:  # (n, 4, 4) row-major matrices -> column-major
            a = np.ascontiguousarray(np.swapaxes(a, 1, 2))
        while len(self.bin) % 4:
            self.bin.append(0)
        raw = np.ascontiguousarray(a).tobytes()
        views = self.json.setdefault("bufferViews", [])
        views.append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(raw)})
        self.bin += raw
        acc = {"bufferView": len(views) - 1, "componentType": CTYPE[a.dtype], "count": int(a.shape[0]),
               "type": atype or ATYPE[width]}
        if acc["type"] == "SCALAR" and a.dtype.kind == "f":
            acc["min"], acc["max"] = [float(a.min())], [float(a.max())]
        accs = self.json.setdefault("accessors", [])
        accs.append(acc)
        return len(accs) - 1

    def finish(self, uri: str | None = "data") -> dict:
        """The JSON with buffer 0 as a data: URI (``uri='data'``), a file name, or none (GLB)."""
        doc = json.loads(json.dumps(self.json))
        while len(self.bin) % 4:
            self.bin.append(0)
        if self.bin:
            buf: dict = {"byteLength": len(self.bin)}
            if uri == "data":
                buf["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.bin)).decode()
            elif uri is not None:
                buf["uri"] = uri
            doc["buffers"] = [buf]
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
        b.json["animations"] = [{"name": "bend", "samplers": [
            {"input": t, "output": r}, {"input": t, "output": tr, "interpolation": "STEP"}],
            "channels": [{"sampler": 0, "target": {"node": js[1 % joints], "path": "rotation"}},
                         {"sampler": 1, "target": {"node": js[-1], "path": "translation"}}]}]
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
    nodes = [{"name": "root", "children": list(range(1, n))}] + [{"name": f"n{i}"} for i in range(1, n)]
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes}
