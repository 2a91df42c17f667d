"""Synthetic benchmark inputs (written to a temporary folder, never committed).

    python benchmarks/gen.py [FOLDER]      # default: benchmarks/_data (git-ignored)

- scene_{1k,10k,20k,100k}.gltf  scene graphs: names + TRS on every node, parents in a
  shuffled node order, deep chains (parent = one of the 8 previous nodes), no buffers.
- clip_100.gltf (+ .bin)  a 100-joint skin with a 2 s clip: 61 LINEAR rotation and
  translation keys per joint (30 fps keys; sampled at 5000 fps it is 10,001 frames).
- rig_200_mesh_50k.glb  a 200-joint skin + a 50,000-vertex skinned mesh (POSITION, NORMAL,
  JOINTS_0, WEIGHTS_0, indices); rig_200.glb is the same rig without the mesh.
- lib_{1000,10000}/ (``library(folder, n)``, made on demand by run.py target 9)  an asset
  library of n small files: the lint fixtures (fixtures/lint/*.gltf, self-contained, most
  with a finding) copied round-robin into folders of 100.
Deterministic (seeded): the same files every time.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
from gltfgen import Buffer, glb  # noqa: E402  (the one glTF writer of tests, fixtures and benchmarks)

DEFAULT = HERE / "_data"
SCENES = {"1k": 1_000, "10k": 10_000, "20k": 20_000, "100k": 100_000}


def _quats(rng, shape, spread=0.4):
    axis = rng.normal(size=(*shape, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    ang = rng.uniform(-spread, spread, size=(*shape, 1))
    return np.concatenate([axis * np.sin(ang / 2), np.cos(ang / 2)], -1)


def tree_parents(rng, n: int, window: int = 8, roots_every: int = 2000) -> np.ndarray:
    """A valid, deep tree in creation order: parent of i among the ``window`` previous nodes."""
    p = np.maximum(np.arange(n) - 1 - rng.integers(0, window, size=n), -1)
    p[::roots_every] = -1
    return p


def scene_doc(n: int, seed: int = 1) -> dict:
    rng = np.random.default_rng(seed)
    p = tree_parents(rng, n)
    perm = rng.permutation(n)  # file index of creation-order node i
    t = np.round(rng.normal(size=(n, 3)), 4)
    q = _quats(rng, (n,))
    nodes = [None] * n
    kids = [[] for _ in range(n)]
    for i in range(n):
        if p[i] >= 0:
            kids[perm[p[i]]].append(int(perm[i]))
    for i in range(n):
        f = int(perm[i])
        node = {"name": f"node_{i}", "translation": t[i].tolist(), "rotation": q[i].tolist()}
        if kids[f]:
            node["children"] = kids[f]
        nodes[f] = node
    roots = [int(perm[i]) for i in np.flatnonzero(p < 0)]
    return {
        "asset": {"version": "2.0", "generator": "skelcli benchmarks/gen.py"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
    }


class Bin(Buffer):
    def add(
        self, arr: np.ndarray, atype: str, ctype: int, target: int | None = None, minmax=False
    ) -> int:
        return self.accessor(
            arr, atype, ctype, bounds=minmax, view_props={"target": target} if target else None
        )


def rig(nj: int, rng, b: Bin, name: str) -> tuple[list[dict], dict]:
    """A humanoid-ish rig: a spine of 8, limbs of chains hanging off it (level order varies)."""
    parent = [-1] + [0] * 0
    spine = 8
    parent = [-1, *range(spine - 1)]
    while len(parent) < nj:
        start = int(rng.integers(0, spine))
        chain = min(int(rng.integers(3, 7)), nj - len(parent))
        prev = start
        for _ in range(chain):
            parent.append(prev)
            prev = len(parent) - 1
    parent = np.array(parent[:nj])
    t = np.c_[np.zeros(nj), np.full(nj, 0.1), np.zeros(nj)]
    q = _quats(rng, (nj,), 0.2)
    nodes = []
    for j in range(nj):
        kids = np.flatnonzero(parent == j).tolist()
        node = {"name": f"{name}_{j}", "translation": t[j].tolist(), "rotation": q[j].tolist()}
        if kids:
            node["children"] = kids
        nodes.append(node)
    world = np.tile(np.eye(4), (nj, 1, 1))
    for j in range(nj):
        loc = np.eye(4)
        loc[:3, 3] = t[j]
        if parent[j] >= 0:
            world[j] = world[parent[j]] @ loc
        else:
            world[j] = loc
    ibm = np.linalg.inv(world)  # bind pose = translation-only rest (rest != bind: realistic)
    ibm_acc = b.add(np.swapaxes(ibm, 1, 2).astype("<f4").reshape(nj, 16), "MAT4", 5126)
    return nodes, {
        "joints": list(range(nj)),
        "inverseBindMatrices": ibm_acc,
        "skeleton": 0,
        "name": name,
    }


def clip_files(folder: Path, nj: int = 100, seconds: float = 2.0, key_fps: int = 30):
    rng = np.random.default_rng(2)
    b = Bin()
    nodes, skin = rig(nj, rng, b, "joint")
    nk = int(seconds * key_fps) + 1
    times = (np.arange(nk) / key_fps).astype("<f4")
    tin = b.add(times, "SCALAR", 5126, minmax=True)
    samplers, channels = [], []
    for j in range(nj):
        q = _quats(rng, (nk,), 1.0).astype("<f4")
        samplers.append({"input": tin, "output": b.add(q, "VEC4", 5126), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": "rotation"}})
        tr = (np.array(nodes[j]["translation"]) + 0.01 * rng.normal(size=(nk, 3))).astype("<f4")
        samplers.append(
            {"input": tin, "output": b.add(tr, "VEC3", 5126), "interpolation": "LINEAR"}
        )
        channels.append(
            {"sampler": len(samplers) - 1, "target": {"node": j, "path": "translation"}}
        )
    doc = {
        "asset": {"version": "2.0", "generator": "skelcli benchmarks/gen.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "skins": [skin],
        "animations": [{"name": "clip", "samplers": samplers, "channels": channels}],
        "buffers": [{"uri": "clip_100.bin", "byteLength": len(b.data)}],
        "bufferViews": b.views,
        "accessors": b.accessors,
    }
    (folder / "clip_100.bin").write_bytes(bytes(b.data))
    (folder / "clip_100.gltf").write_text(json.dumps(doc))


def rig_files(folder: Path, nj: int = 200, nverts: int = 50_000):
    for with_mesh in (True, False):
        rng = np.random.default_rng(3)
        b = Bin()
        nodes, skin = rig(nj, rng, b, "bone")
        doc = {
            "asset": {"version": "2.0", "generator": "skelcli benchmarks/gen.py"},
            "scene": 0,
            "skins": [skin],
            "nodes": nodes,
        }
        roots = [0]
        if with_mesh:
            pos = rng.normal(size=(nverts, 3)).astype("<f4")
            nrm = pos / np.linalg.norm(pos, axis=1, keepdims=True)
            jts = np.sort(rng.choice(nj, size=(nverts, 4)), axis=1).astype(
                "<u1" if nj < 256 else "<u2"
            )
            jts[:, 1:][jts[:, 1:] == jts[:, :-1]] = 0  # duplicates get weight 0 below
            w = rng.random((nverts, 4)).astype("<f4")
            w[:, 1:][np.sort(jts, 1)[:, 1:] == np.sort(jts, 1)[:, :-1]] = 0
            w /= w.sum(1, keepdims=True)
            idx = rng.integers(0, nverts, size=(nverts * 2 // 3) * 3).astype("<u4")
            attrs = {
                "POSITION": b.add(pos, "VEC3", 5126, 34962, minmax=True),
                "NORMAL": b.add(nrm, "VEC3", 5126, 34962),
                "JOINTS_0": b.add(jts, "VEC4", 5121 if nj < 256 else 5123, 34962),
                "WEIGHTS_0": b.add(w, "VEC4", 5126, 34962),
            }
            doc["meshes"] = [
                {
                    "primitives": [
                        {"attributes": attrs, "indices": b.add(idx, "SCALAR", 5125, 34963)}
                    ]
                }
            ]
            nodes.append({"name": "body", "mesh": 0, "skin": 0})
            roots.append(len(nodes) - 1)
        doc["scenes"] = [{"nodes": roots}]
        doc["buffers"] = [{"byteLength": len(b.data)}]
        doc["bufferViews"], doc["accessors"] = b.views, b.accessors
        name = f"rig_{nj}_mesh_{nverts // 1000}k.glb" if with_mesh else f"rig_{nj}.glb"
        (folder / name).write_bytes(glb(doc, bytes(b.data)))


def library(folder: Path, n: int) -> Path:
    """``folder/lib_<n>``: n small glTF files, the lint fixtures copied round-robin."""
    out = folder / f"lib_{n}"
    stamp = out / ".complete"
    if stamp.exists():
        return out
    src = sorted((HERE.parent / "fixtures" / "lint").glob("*.gltf"))
    texts = [p.read_bytes() for p in src]
    for k in range(n):
        d = out / f"d{k // 100:04d}"
        d.mkdir(parents=True, exist_ok=True)
        (d / f"f{k:05d}_{src[k % len(src)].name}").write_bytes(texts[k % len(texts)])
    stamp.write_text(str(n))
    return out


def main(folder: Path = DEFAULT) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    stamp = folder / ".complete"
    if stamp.exists() and stamp.read_text() == Path(__file__).read_text():
        return folder
    for key, n in SCENES.items():
        (folder / f"scene_{key}.gltf").write_text(json.dumps(scene_doc(n)))
    clip_files(folder)
    rig_files(folder)
    stamp.write_text(Path(__file__).read_text())
    return folder


if __name__ == "__main__":
    print(main(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT))
