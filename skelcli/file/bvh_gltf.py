"""A BVH file as the glTF document every command reads (``Document`` calls it for ``.bvh``).

One node per joint, all joints of one skin bound at rest (End Sites are not joints: their OFFSET is kept in the parent node's
``extras.bvhEndSite``), rest translation = OFFSET, rest rotation identity, so the all-zero frame
is the rest pose, as three.js' ``BVHLoader`` reads it. The motion becomes one animation named
after the file: per joint a LINEAR rotation channel (the Euler channels composed in the order
listed, ``R = R_first · R_second · R_third``, degrees) and, where it has position channels, a
translation channel ``OFFSET + (Xposition, Yposition, Zposition)`` (the channels alone where
every joint's hold its whole translation: ``Bvh.positions_replace_offsets``); frame ``k`` at
``k · Frame Time``. Key data go to a binary buffer (the GLB ``BIN`` chunk's place), float32 as
glTF stores them. ``extras.bvh`` on each node holds the line its JOINT starts on (for findings)
and its channels as listed (what a retarget onto the BVH writes back).
"""

from __future__ import annotations

import numpy as np

from .bvh import Bvh

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def joint_rotations(bvh: Bvh, j: int, start: int) -> np.ndarray:
    """(F, 4) quaternions ``(x, y, z, w)`` of joint ``j``'s rotation channels."""
    nf = bvh.frames.shape[0]
    q = np.zeros((nf, 4))
    q[:, 3] = 1.0
    for k, c in enumerate(bvh.channels[j]):
        if c.endswith("rotation"):
            half = np.radians(bvh.frames[:, start + k]) / 2.0
            r = np.zeros((nf, 4))
            r[:, _AXES[c[0]]] = np.sin(half)
            r[:, 3] = np.cos(half)
            q = _qmul(q, r)
    return q


def bvh_document(bvh: Bvh, name: str) -> tuple[dict, bytes]:
    """The glTF JSON and binary buffer of a parsed BVH file (``name``: the clip's name)."""
    n = len(bvh.names)
    kids: list[list[int]] = [[] for _ in range(n)]
    for j, p in enumerate(bvh.parents):
        if p >= 0:
            kids[int(p)].append(j)
    ends = dict(bvh.end_sites)
    nodes = []
    for j in range(n):
        node: dict = {"name": bvh.names[j], "translation": [float(v) for v in bvh.offsets[j]]}
        if kids[j]:
            node["children"] = kids[j]
        extras: dict = {"bvh": {"line": bvh.lines[j]}} if bvh.lines else {}
        extras.setdefault("bvh", {})["channels"] = list(bvh.channels[j])
        if j in ends:
            extras["bvhEndSite"] = [float(v) for v in ends[j]]
        if extras:
            node["extras"] = extras
        nodes.append(node)
    doc: dict = {
        "asset": {"version": "2.0", "generator": "skelcli BVH reader"},
        "scene": 0,
        "scenes": [{"nodes": [j for j in range(n) if bvh.parents[j] < 0]}],
        "nodes": nodes,
    }
    nf = bvh.frames.shape[0]
    blobs: list[bytes] = []
    views: list[dict] = []
    accessors: list[dict] = []
    offset = 0

    def add(data: np.ndarray, kind: str, bounds: bool = False) -> int:
        nonlocal offset
        raw = np.ascontiguousarray(data, dtype="<f4").tobytes()
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(raw)})
        blobs.append(raw)
        offset += len(raw)
        acc: dict = {"bufferView": len(views) - 1, "componentType": 5126, "count": len(data)}
        acc["type"] = kind
        if bounds:
            acc["min"] = [float(np.min(data))]
            acc["max"] = [float(np.max(data))]
        accessors.append(acc)
        return len(accessors) - 1

    # every joint is a skin joint, bound at rest (BVH's zero pose): IBM = translate(-position)
    pos = np.zeros((n, 3))
    for j in range(n):  # file order: parents first
        p = int(bvh.parents[j])
        pos[j] = bvh.offsets[j] + (pos[p] if p >= 0 else 0.0)
    ibm = np.tile(np.eye(4), (n, 1, 1))
    ibm[:, :3, 3] = -pos
    root = next(j for j in range(n) if bvh.parents[j] < 0)
    skin = {"name": name, "joints": list(range(n)), "skeleton": root}
    skin["inverseBindMatrices"] = add(ibm.transpose(0, 2, 1).reshape(n, 16), "MAT4")
    doc["skins"] = [skin]
    doc["buffers"] = [{"byteLength": offset}]
    doc["bufferViews"] = views
    doc["accessors"] = accessors
    if nf == 0 or not any(bvh.channels):
        return doc, b"".join(blobs)
    times = (np.arange(nf) * float(bvh.frame_time)).astype(np.float32)
    t_acc = add(times, "SCALAR", bounds=True)
    channels, samplers = [], []
    trans = bvh.local_translations()
    for j, start in enumerate(bvh.channel_starts()):
        cs = bvh.channels[j]
        if any(c.endswith("rotation") for c in cs):
            out = add(joint_rotations(bvh, j, int(start)), "VEC4")
            samplers.append({"input": t_acc, "output": out, "interpolation": "LINEAR"})
            channels.append(
                {"sampler": len(samplers) - 1, "target": {"node": j, "path": "rotation"}}
            )
        if any(c.endswith("position") for c in cs):
            out = add(trans[:, j], "VEC3")
            samplers.append({"input": t_acc, "output": out, "interpolation": "LINEAR"})
            channels.append(
                {"sampler": len(samplers) - 1, "target": {"node": j, "path": "translation"}}
            )
    doc["buffers"] = [{"byteLength": offset}]
    doc["animations"] = [{"name": name, "channels": channels, "samplers": samplers}]
    return doc, b"".join(blobs)


__all__ = ["bvh_document", "joint_rotations"]
