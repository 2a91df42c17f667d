"""An independent, deliberately simple glTF reference for tests.

Parses with pygltflib's object model (not skelcli's loader), decodes float/normalized
accessors with struct, samples animations one time at a time straight from the spec
formulas, and computes global transforms recursively. Slow and obvious on purpose.
"""

from __future__ import annotations

import base64
import math
import struct

import numpy as np
import pygltflib

FMT = {
    5120: ("b", 1),
    5121: ("B", 1),
    5122: ("h", 2),
    5123: ("H", 2),
    5125: ("I", 4),
    5126: ("f", 4),
}
NORM = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Reference:
    def __init__(self, path: str):
        self.g = pygltflib.GLTF2().load(path)
        self.parent = {}
        for i, n in enumerate(self.g.nodes):
            for c in n.children or []:
                self.parent[c] = i

    def buffer(self, i: int) -> bytes:
        uri = self.g.buffers[i].uri
        if uri is None:
            return self.g.binary_blob()
        return base64.b64decode(uri.split(",", 1)[1])

    def accessor(self, i: int) -> list[list[float]]:
        a = self.g.accessors[i]
        v = self.g.bufferViews[a.bufferView]
        data = self.buffer(v.buffer)
        fmt, size = FMT[a.componentType]
        n = NCOMP[a.type]
        stride = v.byteStride or size * n
        base = (v.byteOffset or 0) + (a.byteOffset or 0)
        out = []
        for k in range(a.count):
            vals = list(struct.unpack_from("<" + fmt * n, data, base + k * stride))
            if a.normalized:
                vals = [max(x / NORM[a.componentType], -1.0) for x in vals]
            out.append([float(x) for x in vals])
        return out

    # ---------------------------------------------------------- transforms
    def trs(self, i: int):
        n = self.g.nodes[i]
        return (
            list(n.translation or [0, 0, 0]),
            list(n.rotation or [0, 0, 0, 1]),
            list(n.scale or [1, 1, 1]),
        )

    def local(self, i: int, over: dict | None = None) -> np.ndarray:
        n = self.g.nodes[i]
        over = (over or {}).get(i, {})
        if n.matrix and not over:
            return np.array(n.matrix, dtype=float).reshape(4, 4).T
        t, r, s = self.trs(i)
        if n.matrix:
            t, r, s = decompose(np.array(n.matrix, dtype=float).reshape(4, 4).T)
        t, r, s = over.get("translation", t), over.get("rotation", r), over.get("scale", s)
        x, y, z, w = r
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        m = np.eye(4)
        m[:3, :3] = rot @ np.diag(s)
        m[:3, 3] = t
        return m

    def world(self, i: int, over: dict | None = None) -> np.ndarray:
        """Recursive: world(n) = world(parent) · local(n)."""
        p = self.parent.get(i)
        loc = self.local(i, over)
        return loc if p is None else self.world(p, over) @ loc

    # ---------------------------------------------------------- animation
    def sample(self, anim: int, t: float) -> dict:
        a = self.g.animations[anim]
        over: dict = {}
        for ch in a.channels:
            if ch.target.path not in ("translation", "rotation", "scale") or ch.target.node is None:
                continue
            s = a.samplers[ch.sampler]
            times = [x[0] for x in self.accessor(s.input)]
            vals = self.accessor(s.output)
            if ch.target.path == "rotation" and self.g.accessors[s.output].normalized:
                # skelcli's decision (README): dequantized rotation keys are unit quaternions
                keys = (
                    range(1, len(vals), 3) if s.interpolation == "CUBICSPLINE" else range(len(vals))
                )
                for k in keys:
                    n = math.sqrt(sum(x * x for x in vals[k]))
                    vals[k] = [x / n for x in vals[k]]
            v = sample_one(
                times, vals, s.interpolation or "LINEAR", t, ch.target.path == "rotation"
            )
            over.setdefault(ch.target.node, {})[ch.target.path] = v
        return over


def sample_one(times, vals, interp, t, rot):
    """One time, straight from glTF 2.0 Appendix C."""
    cubic = interp == "CUBICSPLINE"
    key = (lambda k: vals[3 * k + 1]) if cubic else (lambda k: vals[k])
    if t <= times[0] or len(times) == 1:
        return key(0)
    if t >= times[-1]:
        return key(len(times) - 1)
    k = max(i for i in range(len(times)) if times[i] <= t)
    td = times[k + 1] - times[k]
    u = (t - times[k]) / td
    if interp == "STEP":
        return key(k)
    if cubic:
        v0, b0, a1, v1 = vals[3 * k + 1], vals[3 * k + 2], vals[3 * k + 3], vals[3 * k + 4]
        out = [
            (2 * u**3 - 3 * u**2 + 1) * v0[c]
            + td * (u**3 - 2 * u**2 + u) * b0[c]
            + (-2 * u**3 + 3 * u**2) * v1[c]
            + td * (u**3 - u**2) * a1[c]
            for c in range(len(v0))
        ]
        if rot:
            nrm = math.sqrt(sum(x * x for x in out))
            out = [x / nrm for x in out]
        return out
    a, b = key(k), key(k + 1)
    if not rot:
        return [(1 - u) * x + u * y for x, y in zip(a, b)]
    d = sum(x * y for x, y in zip(a, b))
    if a == b:
        return list(a)  # equal keys: the key itself
    ang = math.acos(min(abs(d), 1.0))
    sgn = 1.0 if d >= 0 else -1.0
    if math.sin(ang) ** 2 <= 2.220446049250313e-16:
        out = [(1 - u) * x + u * sgn * y for x, y in zip(a, b)]
        nrm = math.sqrt(sum(x * x for x in out))
        return [x / nrm for x in out]
    return [
        math.sin(ang * (1 - u)) / math.sin(ang) * x + sgn * math.sin(ang * u) / math.sin(ang) * y
        for x, y in zip(a, b)
    ]


def decompose(m: np.ndarray):
    t = list(m[:3, 3])
    s = [float(np.linalg.norm(m[:3, c])) for c in range(3)]
    if np.linalg.det(m[:3, :3]) < 0:
        s[0] = -s[0]
    r = m[:3, :3] / np.array(s)
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    return t, [x, y, z, w], s


def recursive_fk(parents, local):
    """Test-only recursive FK over arbitrary parent arrays."""
    out = [None] * len(parents)

    def solve(i):
        if out[i] is None:
            out[i] = local[i] if parents[i] < 0 else solve(parents[i]) @ local[i]
        return out[i]

    for i in range(len(parents)):
        solve(i)
    return np.stack(out)
