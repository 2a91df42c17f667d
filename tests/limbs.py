"""Independent measure of a retarget on real rigs (the issue's acceptance measure): limb
segments of source and target, each in its own character frame (yaw from the rest legs),
compared at 12 times of the clip; and the lowest foot heights.

FK here is its own: glTF node TRS and animation samplers read with pygltflib-free numpy from
the JSON and the binary chunk (LINEAR/STEP only, as the files here use), BVH through the
text itself (``test_bvh_input.numpy_fk``)."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np

SEGMENTS = {
    "upper arm": [("leftUpperArm", "leftLowerArm"), ("rightUpperArm", "rightLowerArm")],
    "forearm": [("leftLowerArm", "leftHand"), ("rightLowerArm", "rightHand")],
    "thigh": [("leftUpperLeg", "leftLowerLeg"), ("rightUpperLeg", "rightLowerLeg")],
    "shin": [("leftLowerLeg", "leftFoot"), ("rightLowerLeg", "rightFoot")],
    "hips→neck": [("hips", "neck")],
    "neck→head": [("neck", "head")],
}
FEET = ("leftFoot", "rightFoot", "leftToes", "rightToes")


def _glb(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    if data[:4] != b"glTF":  # a .gltf: its one buffer, where it is a data URI
        doc = json.loads(data)
        uri = (doc.get("buffers") or [{}])[0].get("uri", "")
        return doc, base64.b64decode(uri.split(",", 1)[1]) if uri.startswith("data:") else b""
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    bn = struct.unpack_from("<I", data, 20 + n)[0] if len(data) > 28 + n else 0
    return doc, data[28 + n : 28 + n + bn]


_NCOMP = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_DT = {5126: "<f4", 5123: "<u2", 5121: "u1", 5125: "<u4", 5122: "<i2", 5120: "i1"}
_NORM = {5123: 65535.0, 5121: 255.0, 5122: 32767.0, 5120: 127.0}


def _accessor(doc: dict, binary: bytes, i: int) -> np.ndarray:
    a = doc["accessors"][i]
    v = doc["bufferViews"][a["bufferView"]]
    k = _NCOMP[a["type"]]
    dt = np.dtype(_DT[a["componentType"]])
    stride = v.get("byteStride") or dt.itemsize * k
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    rows = [np.frombuffer(binary, dt, k, start + r * stride) for r in range(a["count"])]
    out = np.array(rows, dtype=float).reshape(a["count"], k)
    if a.get("normalized"):
        out = np.maximum(out / _NORM[a["componentType"]], -1.0)
    return out


def _qmat(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _sample(times: np.ndarray, vals: np.ndarray, at: np.ndarray, interp: str, quat: bool):
    at = np.clip(at, times[0], times[-1])
    i = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 1)
    if interp == "STEP" or len(times) == 1:
        return vals[i]
    j = np.minimum(i + 1, len(times) - 1)
    span = np.where(j > i, times[j] - times[i], 1.0)
    u = ((at - times[i]) / span)[:, None]
    a, b = vals[i], vals[j]
    if not quat:
        return a + u * (b - a)
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0, -b, b)
    d = np.abs(d)
    th = np.arccos(np.clip(d, -1, 1))
    s = np.sin(th)
    small = s < 1e-9
    wa = np.where(small, 1 - u, np.sin((1 - u) * th) / np.where(small, 1, s))
    wb = np.where(small, u, np.sin(u * th) / np.where(small, 1, s))
    q = wa * a + wb * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def gltf_world(path: Path, clip: int | None, at: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Node names and world matrices (F, N, 4, 4) of a glTF/GLB at times ``at``."""
    doc, binary = _glb(path)
    nodes = doc["nodes"]
    n = len(nodes)
    f = len(at)
    t = np.array([nd.get("translation", [0, 0, 0]) for nd in nodes], float)
    r = np.array([nd.get("rotation", [0, 0, 0, 1]) for nd in nodes], float)
    s = np.array([nd.get("scale", [1, 1, 1]) for nd in nodes], float)
    T = np.repeat(t[None], f, 0)
    R = np.repeat(r[None], f, 0)
    S = np.repeat(s[None], f, 0)
    if clip is not None:
        anim = doc["animations"][clip]
        for ch in anim["channels"]:
            smp = anim["samplers"][ch["sampler"]]
            node, pth = ch["target"].get("node"), ch["target"]["path"]
            if node is None or pth == "weights":
                continue
            times = _accessor(doc, binary, smp["input"])[:, 0]
            vals = _accessor(doc, binary, smp["output"])
            v = _sample(times, vals, at, smp.get("interpolation", "LINEAR"), pth == "rotation")
            {"translation": T, "rotation": R, "scale": S}[pth][:, node] = v
    local = np.zeros((f, n, 4, 4))
    local[..., :3, :3] = _qmat(R) * S[..., None, :]
    local[..., :3, 3] = T
    local[..., 3, 3] = 1
    for i, nd in enumerate(nodes):
        if "matrix" in nd:
            local[:, i] = np.array(nd["matrix"], float).reshape(4, 4).T
    parent = [-1] * n
    for i, nd in enumerate(nodes):
        for c in nd.get("children", []):
            parent[c] = i
    world = np.array(local)
    done = [False] * n

    def solve(i):
        if done[i]:
            return
        if parent[i] >= 0:
            solve(parent[i])
            world[:, i] = world[:, parent[i]] @ local[:, i]
        done[i] = True

    for i in range(n):
        solve(i)
    return [nd.get("name", "") for nd in nodes], world


def frame_of(pos: dict[str, np.ndarray]) -> np.ndarray:
    """Rows: the character's left, up, forward, from the rest thighs (the issue's yaw)."""
    d = pos["leftUpperLeg"] - pos["rightUpperLeg"]
    left = np.array([d[0], 0, d[2]]) / np.hypot(d[0], d[2])
    up = np.array([0.0, 1, 0])
    return np.stack([left, up, np.cross(left, up)])


def segment_errors(
    src: dict[str, np.ndarray], tgt: dict[str, np.ndarray], fs: np.ndarray, ft: np.ndarray
) -> dict[str, np.ndarray]:
    """Per segment kind, angles (degrees) at every time: ``src``/``tgt`` bone -> (F, 3)."""
    out = {}
    for name, pairs in SEGMENTS.items():
        angs = []
        for a, b in pairs:
            if not all(k in src and k in tgt for k in (a, b)):
                continue
            u = (src[b] - src[a]) @ fs.T
            v = (tgt[b] - tgt[a]) @ ft.T
            c = np.sum(u * v, -1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
            angs.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
        if angs:
            out[name] = np.concatenate(angs)
    return out


def lowest_foot(pos: dict[str, np.ndarray]) -> float:
    return float(min(pos[b][:, 1].min() for b in FEET if b in pos))


def bvh_rest(path: Path) -> np.ndarray:
    """World positions ``(N, 3)`` of a BVH's joints in its zero pose: the OFFSETs summed."""
    from skelcli.file.bvh import read_bvh

    b = read_bvh(path.read_text())
    pos = np.zeros((len(b.names), 3))
    for j, p in enumerate(b.parents):
        pos[j] = b.offsets[j] + (pos[p] if p >= 0 else 0)
    return pos


def standing(rest: dict[str, np.ndarray]) -> bool:
    """The thighs side by side (horizontally) and the spine up."""
    d = rest["leftUpperLeg"] - rest["rightUpperLeg"]
    up = rest.get("head", rest.get("neck", rest["hips"])) - rest["hips"]
    return bool(np.hypot(d[0], d[2]) > 0.5 * np.linalg.norm(d) and up[1] > 0.5 * np.linalg.norm(up))


def positions(path: Path, clip: int | None, at: np.ndarray, bones: dict[str, int]):
    """bone -> (F, 3) world positions at ``at`` and bone -> rest position, by this module's
    FK (a BVH's by tests/test_bvh_input.numpy_fk, straight from its text; a zero pose that
    does not stand, Maya joints along X, gives way to the first frame)."""
    if path.suffix.lower() == ".bvh":
        from test_bvh_input import numpy_fk

        import skelcli

        names, pos = numpy_fk(path)
        asset = skelcli.load(path)
        c = asset.clips[0]
        times = c.track(c.channels[0]).times
        ft = float(times[1] - times[0]) if len(times) > 1 else 1.0
        k = np.clip(np.round(at / ft).astype(int), 0, len(pos) - 1)
        node_names = [str(n) for n in asset.graph.names]
        idx = {b: names.index(node_names[n]) for b, n in bones.items()}
        rest = bvh_rest(path)
        if not standing({b: rest[i] for b, i in idx.items()}):
            rest = pos[0]
        return {b: pos[k, i] for b, i in idx.items()}, {b: rest[i] for b, i in idx.items()}
    _, w = gltf_world(path, clip, at)
    _, w0 = gltf_world(path, None, at[:1])
    return (
        {b: w[:, n, :3, 3] for b, n in bones.items()},
        {b: w0[0, n, :3, 3] for b, n in bones.items()},
    )


def verdict(ps, rs, pt, rt) -> dict:
    """How a retarget held, from source and target positions over the clip (``ps``, ``pt``:
    bone -> (F, 3)) and at rest (``rs``, ``rt``): median and 90th percentile of the limb
    segments' angles in each rig's own frame, per segment kind, and how far the target's
    lowest foot sinks below the source's (scaled by the hips heights), over its height."""
    err = segment_errors(ps, pt, frame_of(rs), frame_of(rt))
    every = np.concatenate(list(err.values()))

    def hips_h(rest):
        return rest["hips"][1] - min(rest[f][1] for f in FEET if f in rest)

    height = max(v[1] for v in rt.values()) - min(v[1] for v in rt.values())
    src_low = lowest_foot(ps) * hips_h(rt) / hips_h(rs)
    return {
        "median": float(np.median(every)),
        "p90": float(np.percentile(every, 90)),
        "sink": float((src_low - lowest_foot(pt)) / height),
        "segments": {k: float(np.median(v)) for k, v in err.items()},
    }


__all__ = [
    "SEGMENTS",
    "bvh_rest",
    "frame_of",
    "gltf_world",
    "lowest_foot",
    "positions",
    "segment_errors",
    "standing",
    "verdict",
]
