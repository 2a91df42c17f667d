"""An independent computation of `skelcli motion`'s measures, for the tests: pygltflib parsing
(``reference.Reference``), per-time sampling straight from Appendix C, recursive FK, and the
issue's definitions written out plainly; plus ``Planted``, which edits key values of a
self-contained .gltf copy (planted defects)."""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path

import numpy as np
from reference import Reference, sample_one

CONTACT, SKATE = 0.03, 0.3


def sample_times(t0: float, t1: float, fps: float) -> np.ndarray:
    out, k = [], 0
    while t0 + k / fps <= t1 + 1e-9:
        out.append(t0 + k / fps)
        k += 1
    if t1 - out[-1] > 1e-9:
        out.append(t1)
    return np.array(out)


class Ref:
    """One file: tracks decoded once, worlds by recursion."""

    def __init__(self, path: str | Path):
        self.r = Reference(str(path))
        g = self.r.g
        self.names = [n.name or "" for n in g.nodes]
        self.tracks = {}
        for a, anim in enumerate(g.animations or []):
            out = []
            for ch in anim.channels:
                if ch.target.node is None or ch.target.path not in (
                    "translation",
                    "rotation",
                    "scale",
                ):
                    continue
                s = anim.samplers[ch.sampler]
                times = [x[0] for x in self.r.accessor(s.input)]
                out.append(
                    (
                        ch.target.node,
                        ch.target.path,
                        times,
                        self.r.accessor(s.output),
                        s.interpolation or "LINEAR",
                    )
                )
            self.tracks[a] = out

    def span(self, a: int) -> tuple[float, float]:
        ts = [t for tr in self.tracks[a] for t in (tr[2][0], tr[2][-1])]
        return min(ts), max(ts)

    def over(self, a: int | None, t: float) -> dict:
        over: dict = {}
        for node, path, times, vals, interp in self.tracks.get(a, []) if a is not None else []:
            over.setdefault(node, {})[path] = sample_one(times, vals, interp, t, path == "rotation")
        return over

    def positions(self, nodes: list[int], a: int | None, times) -> np.ndarray:
        out = np.empty((len(times), len(nodes), 3))
        for f, t in enumerate(times):
            over, memo = self.over(a, t), {}

            def world(i, over=over, memo=memo):
                if i not in memo:
                    p = self.r.parent.get(i)
                    loc = self.r.local(i, over)
                    memo[i] = loc if p is None else world(p) @ loc
                return memo[i]

            out[f] = [world(n)[:3, 3] for n in nodes]
        return out


def measures(ref: Ref, a: int, joints, head, feet, root, bones, fps: float) -> dict:
    """The issue's definitions. ``joints``: glTF nodes measured; ``head``; ``feet``
    {side: [foot, toes]}; ``root``: the hips; ``bones``: (bone, parent joint) node pairs."""
    t0, t1 = ref.span(a)
    times = sample_times(t0, t1, fps)
    allnodes = sorted(set(joints) | {head, root} | {n for js in feet.values() for n in js})
    col = {n: k for k, n in enumerate(allnodes)}
    rest = ref.positions(allnodes, None, [0.0])[0]
    p = ref.positions(allnodes, a, times)
    low = min(rest[col[n], 1] for js in feet.values() for n in js)
    H = rest[col[head], 1] - low
    out: dict = {"height": H, "frames": len(times)}
    # seam
    best = 0.0
    for node, path, ts, vals, interp in ref.tracks[a]:
        if path == "rotation" and node in joints:
            q0 = np.array(sample_one(ts, vals, interp, t0, True))
            q1 = np.array(sample_one(ts, vals, interp, t1, True))
            q0, q1 = q0 / np.linalg.norm(q0), q1 / np.linalg.norm(q1)
            best = max(best, math.degrees(2 * math.acos(min(1.0, abs(float(q0 @ q1))))))
    out["seam_rotation"] = best
    travel = p[-1, col[root]] - p[0, col[root]]
    travel[1] = 0.0

    def below_root(j):
        while j is not None:
            if j == root:
                return True
            j = ref.r.parent.get(j)
        return False

    out["seam_position"] = (
        max(
            float(np.linalg.norm(p[-1, col[j]] - p[0, col[j]] - (travel if below_root(j) else 0)))
            for j in joints
        )
        / H
    )
    # root
    r = p[:, col[root]][:, [0, 2]]
    out["travel"] = float(np.linalg.norm(r[-1] - r[0])) / H
    out["drift"] = max(float(np.linalg.norm(x - r[0])) for x in r) / H
    out["speed"] = out["travel"] / (t1 - t0) if t1 > t0 else 0.0
    # feet
    standing = {}
    for k in range(2):
        same = [js[k] for js in feet.values() if len(js) > k]
        for n in same:
            standing[n] = min(rest[col[m], 1] for m in same)
    out["feet"] = {}
    for side, js in feet.items():
        rel = np.array(
            [[(p[f, col[n], 1] - standing[n]) / H for n in js] for f in range(len(times))]
        )
        lowest = rel.min()
        steps = len(times) - 1
        contact = skate = 0
        for f in range(steps):
            speeds = []  # of the joints in contact
            for k, n in enumerate(js):
                if rel[f, k] <= CONTACT and rel[f + 1, k] <= CONTACT:
                    d = p[f + 1, col[n]][[0, 2]] - p[f, col[n]][[0, 2]]
                    speeds.append(np.linalg.norm(d) / (times[f + 1] - times[f]) / H)
            contact += bool(speeds)
            skate += bool(speeds) and min(speeds) > SKATE
        out["feet"][side] = {
            "contact": contact / steps if steps else 0.0,
            "skate": skate / steps if steps else 0.0,
            "penetration": max(0.0, -lowest),
            "float": max(0.0, lowest),
        }
    # stretch
    worst = 0.0
    for b, pb in bones:
        l0 = np.linalg.norm(rest[col[b]] - rest[col[pb]])
        if l0 < 0.01 * H:
            continue
        for f in range(len(times)):
            worst = max(worst, abs(np.linalg.norm(p[f, col[b]] - p[f, col[pb]]) / l0 - 1))
    out["stretch"] = worst
    # jitter: uniform frames only
    u = p if len(times) < 2 or abs((times[-1] - times[-2]) * fps - 1) < 1e-6 else p[:-1]
    jit = 0.0
    for j in joints:
        x = u[:, col[j]]
        d3 = [
            np.linalg.norm(x[f + 3] - 3 * x[f + 2] + 3 * x[f + 1] - x[f]) * fps**3
            for f in range(len(x) - 3)
        ]
        if d3:
            jit = max(jit, float(np.mean(d3)) / H)
    out["jitter"] = jit
    return out


class Planted:
    """A self-contained .gltf (one data: buffer) whose key values can be edited in place."""

    def __init__(self, path: str | Path):
        self.doc = json.loads(Path(path).read_text())
        self.blob = bytearray(base64.b64decode(self.doc["buffers"][0]["uri"].split(",", 1)[1]))

    def _acc(self, i: int):
        a = self.doc["accessors"][i]
        v = self.doc["bufferViews"][a["bufferView"]]
        n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a["type"]]
        assert a["componentType"] == 5126 and v.get("byteStride", 4 * n) == 4 * n
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        return start, a["count"], n

    def channel(self, anim: int, node: int, path: str) -> tuple[np.ndarray, np.ndarray, int]:
        """(times, values, output accessor) of the channel on ``node``/``path``."""
        an = self.doc["animations"][anim]
        for ch in an["channels"]:
            if ch["target"].get("node") == node and ch["target"]["path"] == path:
                s = an["samplers"][ch["sampler"]]
                return self.read(s["input"])[:, 0], self.read(s["output"]), s["output"]
        raise KeyError((anim, node, path))

    def read(self, i: int) -> np.ndarray:
        start, count, n = self._acc(i)
        return (
            np.frombuffer(bytes(self.blob[start : start + 4 * n * count]), "<f4")
            .reshape(count, n)
            .astype(float)
        )

    def write_values(self, i: int, values: np.ndarray) -> None:
        start, count, n = self._acc(i)
        v = np.asarray(values, "<f4").reshape(count, n)
        self.blob[start : start + v.nbytes] = v.tobytes()
        a = self.doc["accessors"][i]
        if "min" in a:
            a["min"], a["max"] = v.min(0).tolist(), v.max(0).tolist()

    def node(self, name: str) -> int:
        return next(i for i, n in enumerate(self.doc["nodes"]) if n.get("name") == name)

    def save(self, path: Path) -> Path:
        self.doc["buffers"][0]["uri"] = (
            "data:application/octet-stream;base64," + base64.b64encode(bytes(self.blob)).decode()
        )
        self.doc["buffers"][0]["byteLength"] = len(self.blob)
        path.write_text(json.dumps(self.doc))
        return path
