"""Each compiled kernel (skelcli/model/_fkc.c) against its plain-numpy fallback, in process.

    python benchmarks/kernels_bench.py [--repeat N]

Sizes are those skelcli meets: the measures of one file's rest pose (60 matrices) and of a
clip's keyframe worlds (2,000), a skin's bind-pose test (60 joints), a rest pose and a clip
chunk composed, FK of one pose and of a clip, one sampler at 10,000 times. Median of N runs,
interleaved, each sample long enough to time; the two sides' results are checked to agree
(rtol 1e-12). A kernel stays where it is at least 2× its fallback (BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from skelcli.model import animation, fk, kernels, skinning, transforms  # noqa: E402


def timed(f, budget: float = 0.02) -> float:
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        dt = time.perf_counter() - t0
        if dt >= budget:
            return dt / n
        n *= 2


def rig(rng, n: int, frames: int | None = None):
    lead = (n,) if frames is None else (frames, n)
    q = rng.normal(size=lead + (4,))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    t, s = rng.normal(size=lead + (3,)), rng.uniform(0.5, 2, size=lead + (3,))
    return t, q, s


def cases(rng):
    from skelcli.commands.check import frames

    out = []
    for n in (60, 2000):
        m = transforms.compose(*rig(rng, n))
        out.append((f"frames: measures of {n:,} matrices", lambda m=m: kernels.frames(m),
                    lambda m=m: frames.measures_numpy(m)))
    d = transforms.compose(*rig(rng, 60)) * 1e-3 + np.eye(4)
    out.append(("mismatch: bind-pose test of 60 joints", lambda: kernels.mismatch(d),
                lambda: skinning.mismatch_numpy(d)))
    t, q, s = rig(rng, 60)
    o1 = np.empty((1, 60, 4, 4))
    cols = np.arange(60)
    out.append(("compose: a rest pose of 60 nodes",
                lambda: kernels.compose(o1, cols, t[None], q[None], s[None]) and o1[0],
                lambda: _compose_numpy(t, q, s)))
    t2, q2, s2 = rig(rng, 100, 1000)
    o2 = np.empty((1000, 100, 4, 4))
    c2 = np.arange(100)
    out.append(("compose: 1,000 frames × 100 nodes",
                lambda: kernels.compose(o2, c2, t2, q2, s2) and o2,
                lambda: _compose_numpy(t2, q2, s2)))
    parents = np.array([-1] + [int(rng.integers(0, i)) for i in range(1, 60)], dtype=np.int64)
    pose = transforms.compose(*rig(rng, 60))[None]
    out.append(("solve: FK of one 60-joint pose", lambda: kernels.solve(pose, parents),
                lambda: fk.solve_fk_numpy(parents, pose)))
    clip = np.ascontiguousarray(transforms.compose(*rig(rng, 60, 1000)))
    out.append(("solve: FK of 1,000 frames × 60 joints", lambda: kernels.solve(clip, parents),
                lambda: fk.solve_fk_numpy(parents, clip)))
    keys = np.cumsum(rng.uniform(0.01, 0.1, 100))
    vals = rng.normal(size=(100, 4))
    ts = np.linspace(keys[0], keys[-1], 10_000)
    out.append(("sample: LINEAR rotation, 100 keys at 10,000 times",
                lambda: kernels.sample(keys, vals, "LINEAR", ts, True),
                lambda: animation._sample(keys, vals, "LINEAR", ts, True)))
    return out


def _compose_numpy(t, q, s):
    rot = transforms.quat_to_matrix(q)
    out = np.zeros(t.shape[:-1] + (4, 4))
    out[..., :3, :3] = rot * s[..., None, :]
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def _same(a, b) -> bool:
    a = a if isinstance(a, tuple) else (a,)
    b = b if isinstance(b, tuple) else (b,)
    return all(np.allclose(x, y, rtol=1e-12, atol=1e-12, equal_nan=True) for x, y in zip(a, b))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    if not kernels.active:
        raise SystemExit(f"kernels_bench: the {kernels.description}")
    rng = np.random.default_rng(0)
    print("| kernel | C | numpy | numpy / C | same (1e-12) |")
    print("|---|---|---|---|---|")
    for name, c, py in cases(rng):
        tc, tp = [], []
        for _ in range(args.repeat):
            tc.append(timed(c))
            tp.append(timed(py))
        a, b = statistics.median(tc), statistics.median(tp)
        print(f"| {name} | {_fmt(a)} | {_fmt(b)} | {b / a:.1f}× | {_same(c(), py())} |", flush=True)


def _fmt(s: float) -> str:
    return f"{s * 1e3:.2f} ms" if s >= 1e-3 else f"{s * 1e6:.1f} µs"


if __name__ == "__main__":
    main()
