"""Real rigs turned into the shapes users meet (for tests/test_retarget_rigs.py): an idle frame
stored as the nodes' rest while the IBMs keep the T-pose; the whole rig facing another way;
a VRM 1.0 avatar rewritten as an A-posed VRM 0.x (arms 40° down, bound there, facing -Z); and
joint names scrambled to ``joint000``…"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
from gltfgen import glb
from limbs import _accessor, _qmat, _sample, gltf_world

V1_TO_V0 = {
    "leftThumbMetacarpal": "leftThumbProximal",
    "leftThumbProximal": "leftThumbIntermediate",
    "rightThumbMetacarpal": "rightThumbProximal",
    "rightThumbProximal": "rightThumbIntermediate",
}


def read(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    bn = struct.unpack_from("<I", data, 20 + n)[0] if len(data) > 28 + n else 0
    return doc, data[28 + n : 28 + n + bn]


def _quat(m: np.ndarray) -> np.ndarray:
    from skelcli.model.rotations import matrix_to_quat, rigid_rotation

    return matrix_to_quat(rigid_rotation(m))


def _set_local(node: dict, m: np.ndarray) -> None:
    node.pop("matrix", None)
    s = np.linalg.norm(m[:3, :3], axis=0)
    node["translation"] = [float(v) for v in m[:3, 3]]
    node["rotation"] = [float(v) for v in _quat(m[:3, :3] / s)]
    node["scale"] = [float(v) for v in s]


def _parents(doc: dict) -> list[int]:
    p = [-1] * len(doc["nodes"])
    for i, nd in enumerate(doc["nodes"]):
        for c in nd.get("children", []):
            p[c] = i
    return p


def idle_rest(src: Path, out: Path, clip: int, t: float) -> Path:
    """The clip's pose at ``t`` written as every node's rest TRS (IBMs untouched: the bind pose
    stays the T-pose), as an exporter that bakes the current frame does."""
    doc, binary = read(src)
    anim = doc["animations"][clip]
    for ch in anim["channels"]:
        smp = anim["samplers"][ch["sampler"]]
        node, path = ch["target"].get("node"), ch["target"]["path"]
        if node is None or path == "weights":
            continue
        times = _accessor(doc, binary, smp["input"])[:, 0]
        vals = _accessor(doc, binary, smp["output"])
        v = _sample(
            times, vals, np.array([t]), smp.get("interpolation", "LINEAR"), path == "rotation"
        )
        doc["nodes"][node].pop("matrix", None)
        doc["nodes"][node][path] = [float(x) for x in v[0]]
    out.write_bytes(glb(doc, binary))
    return out


def turned(src: Path, out: Path, degrees: float) -> Path:
    """The whole scene turned about +Y (every scene root premultiplied)."""
    doc, binary = read(src)
    a = np.radians(degrees)
    r = np.eye(4)
    r[0, 0], r[0, 2], r[2, 0], r[2, 2] = np.cos(a), np.sin(a), -np.sin(a), np.cos(a)
    _, w = gltf_world(src, None, np.zeros(1))
    par = _parents(doc)
    for i in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        assert par[i] < 0
        _set_local(doc["nodes"][i], r @ w[0, i])
    _rebind(doc, binary, out, r)
    return out


def _rebind(doc: dict, binary: bytes, out: Path, pre: np.ndarray | None = None, worlds=None):
    """IBMs recomputed from ``worlds`` (node -> world matrix), else turned by ``pre``; the new
    matrices appended to the binary chunk."""
    blob = bytearray(binary)
    for skin in doc.get("skins", []):
        joints = skin["joints"]
        if "inverseBindMatrices" in skin:
            old = _accessor(doc, binary, skin["inverseBindMatrices"]).reshape(-1, 4, 4)
            old = np.transpose(old, (0, 2, 1))
        else:
            old = np.tile(np.eye(4), (len(joints), 1, 1))
        if worlds is not None:
            new = np.array([np.linalg.inv(worlds[j]) for j in joints])
        else:
            new = old @ np.linalg.inv(pre)
        while len(blob) % 4:
            blob.append(0)
        raw = np.transpose(new, (0, 2, 1)).astype("<f4").tobytes()
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw)})
        blob += raw
        doc["accessors"].append(
            {
                "bufferView": len(doc["bufferViews"]) - 1,
                "componentType": 5126,
                "count": len(joints),
                "type": "MAT4",
            }
        )
        skin["inverseBindMatrices"] = len(doc["accessors"]) - 1
    doc["buffers"][0]["byteLength"] = len(blob)
    out.write_bytes(glb(doc, bytes(blob)))


def vrm0_apose(src: Path, out: Path, arm_down: float = 40.0) -> Path:
    """A VRM 1.0 avatar as an A-posed VRM 0.x: upper arms turned ``arm_down`` degrees down (the
    skin bound there), the scene turned to face -Z, the humanoid map in the 0.x form."""
    doc, binary = read(src)
    bones = {
        b: v["node"] for b, v in doc["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"].items()
    }
    _, w = gltf_world(src, None, np.zeros(1))
    w = w[0]
    par = _parents(doc)
    a = np.radians(arm_down)
    for side, sign in (("left", -1.0), ("right", 1.0)):
        n = bones[side + "UpperArm"]
        turn = np.eye(4)
        c, s = np.cos(sign * a), np.sin(sign * a)
        turn[:2, :2] = [[c, -s], [s, c]]  # about +Z, through the shoulder joint
        piv = np.eye(4)
        piv[:3, 3] = w[n][:3, 3]
        delta = piv @ turn @ np.linalg.inv(piv)
        pw = w[par[n]] if par[n] >= 0 else np.eye(4)
        _set_local(doc["nodes"][n], np.linalg.inv(pw) @ delta @ w[n])
    half = np.eye(4)
    half[0, 0] = half[2, 2] = -1.0
    for i in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        local = np.eye(4)
        nd = doc["nodes"][i]
        local[:3, :3] = _qmat(np.array(nd.get("rotation", [0, 0, 0, 1]), float)) * np.array(
            nd.get("scale", [1, 1, 1]), float
        )
        local[:3, 3] = nd.get("translation", [0, 0, 0])
        _set_local(nd, half @ local)
    del doc["extensions"]["VRMC_vrm"]
    doc["extensions"]["VRM"] = {
        "specVersion": "0.0",
        "humanoid": {
            "humanBones": [{"bone": V1_TO_V0.get(b, b), "node": n} for b, n in bones.items()]
        },
    }
    doc["extensionsUsed"] = [e for e in doc["extensionsUsed"] if e != "VRMC_vrm"] + ["VRM"]
    tmp = out.with_suffix(".tmp.glb")
    tmp.write_bytes(glb(doc, binary))
    _, w2 = gltf_world(tmp, None, np.zeros(1))
    tmp.unlink()
    _rebind(doc, binary, out, worlds={i: w2[0, i] for i in range(len(doc["nodes"]))})
    return out


def scrambled(src: Path, out: Path) -> tuple[Path, dict[int, str]]:
    """Every node renamed ``joint000``…; returns the old names by node."""
    doc, binary = read(src)
    old = {i: nd.get("name", "") for i, nd in enumerate(doc["nodes"])}
    for i, nd in enumerate(doc["nodes"]):
        nd["name"] = f"joint{i:03d}"
    doc.pop("extensions", None)
    doc["extensionsUsed"] = [
        e for e in doc.get("extensionsUsed", []) if e not in ("VRMC_vrm", "VRM")
    ]
    out.write_bytes(glb(doc, binary))
    return out, old


def bound_at_rest(src: Path, out: Path) -> Path:
    """A copy whose every node is a joint of one skin bound at the current rest (for a
    file without skins: its rest is then also its bind pose)."""
    doc, binary = read(src)
    n = len(doc["nodes"])
    doc["skins"] = [{"joints": list(range(n))}]
    doc.setdefault("buffers", [{"byteLength": 0}])
    doc.setdefault("bufferViews", [])
    doc.setdefault("accessors", [])
    _, w = gltf_world(src, None, np.zeros(1))
    _rebind(doc, binary, out, worlds={i: w[0, i] for i in range(n)})
    return out


def _zyx_degrees(m: np.ndarray) -> np.ndarray:
    """(F, 3, 3) -> (F, 3) degrees (z, y, x) with m = Rz · Ry · Rx."""
    y = np.arcsin(np.clip(-m[:, 2, 0], -1, 1))
    z = np.arctan2(m[:, 1, 0], m[:, 0, 0])
    x = np.arctan2(m[:, 2, 1], m[:, 2, 2])
    return np.degrees(np.stack([z, y, x], -1))


def _bvh_rot(axis: int, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    m = np.tile(np.eye(3), (len(a), 1, 1))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[:, i, i], m[:, j, j], m[:, i, j], m[:, j, i] = c, c, -s, s
    return m


def joint_oriented_bvh(src: Path, out: Path, orient_deg: float = 90.0) -> Path:
    """The same motion with every joint's axes turned ``orient_deg`` about its Z (as a Maya
    skeleton's joint orients make them): OFFSET' = C_parent⁻¹·OFFSET, R' = C_parent⁻¹·R·C, so
    every world position is the source's at every frame while the zero pose lies along X.
    Rotations written Z Y X; the root keeps its position channels."""
    from skelcli.file.bvh import read_bvh

    b = read_bvh(src.read_text())
    nf = b.frames.shape[0]
    a = np.radians(orient_deg)
    c = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    ident = np.eye(3)
    rows = []
    col = 0
    for j, cs in enumerate(b.channels):
        r = np.tile(np.eye(3), (nf, 1, 1))
        pos = np.zeros((nf, 3))
        for ch in cs:
            v = b.frames[:, col]
            col += 1
            if ch.endswith("rotation"):
                r = r @ _bvh_rot("XYZ".index(ch[0]), v)
            else:
                pos[:, "XYZ".index(ch[0])] = v
        cp = ident if b.parents[j] < 0 else c
        r2 = cp.T @ r @ c
        part = [pos @ cp] if any(ch.endswith("position") for ch in cs) else []
        rows.append(np.concatenate([*part, _zyx_degrees(r2)], axis=1))
    frames = np.concatenate(rows, axis=1)
    kids: dict[int, list[int]] = {}
    for j, p in enumerate(b.parents):
        kids.setdefault(int(p), []).append(j)
    ends = dict(b.end_sites)
    lines = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        pad = "  " * depth
        cp = ident if b.parents[j] < 0 else c
        o = cp.T @ b.offsets[j]
        lines.append(f"{pad}{'ROOT' if b.parents[j] < 0 else 'JOINT'} {b.names[j]}")
        lines.extend([f"{pad}{{", f"{pad}  OFFSET {o[0]:.6f} {o[1]:.6f} {o[2]:.6f}"])
        pos = any(ch.endswith("position") for ch in b.channels[j])
        lines.append(
            f"{pad}  CHANNELS {6 if pos else 3} "
            + ("Xposition Yposition Zposition " if pos else "")
            + "Zrotation Yrotation Xrotation"
        )
        for k in kids.get(j, []):
            emit(k, depth + 1)
        if j in ends:
            e = c.T @ np.asarray(ends[j], float)
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {e[0]:.6f} {e[1]:.6f} {e[2]:.6f}", f"{pad}  }}"])  # fmt: skip
        lines.append(f"{pad}}}")

    emit(kids[-1][0], 0)
    lines += ["MOTION", f"Frames: {nf}", f"Frame Time: {b.frame_time:.6f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in frames]
    out.write_text("\n".join(lines) + "\n")
    return out
