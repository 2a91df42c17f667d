"""Retargeting a 53-bone, 10,000-frame VRMA clip onto a VRM vs FK over that clip (issue 19).

    python benchmarks/retarget_bench.py [--repeat 5] [--frames 10000]

Both timed in-process, interleaved, median of --repeat runs: ``run_retarget`` (read both files,
sample every source track, normalize, fold, denormalize) plus writing OUT with the editor, vs
``Skeleton.world`` of OUT's new clip at its 10,000 key times (sampling + FK of 58 nodes). The
input VRMA is generated here (every bone animated, random rotations) into a temporary folder."""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from gltfgen import Buffer, glb  # noqa: E402  (the one glTF writer of tests, fixtures and benchmarks)

import skelcli  # noqa: E402
from skelcli.commands.retarget.solve import run_retarget  # noqa: E402
from skelcli.commands.retarget.write import append_animations  # noqa: E402
from skelcli.model.humanoid.bones import BONE_NAMES, ancestor_bone  # noqa: E402
from skelcli.model.humanoid.resolve import humanoid  # noqa: E402

VRM = ROOT / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm"


def make_vrma(path: Path, frames: int) -> int:
    rng = np.random.default_rng(0)
    asset = skelcli.load(VRM)
    nodes_of = humanoid(asset).nodes
    bones = [b for b in BONE_NAMES if b in nodes_of]
    idx = {b: i for i, b in enumerate(bones)}
    pos = {b: asset.node_world(nodes_of[b])[0, :3, 3] for b in bones}
    nodes, buf = [], Buffer()

    def accessor(a, atype, bounds=False):
        return buf.accessor(np.asarray(a, np.float32), atype, bounds=bounds)

    for b in bones:
        p = ancestor_bone(b, idx)
        nodes.append({"name": b, "translation": (pos[b] - (pos[p] if p else 0)).tolist()})
        if p:
            nodes[idx[p]].setdefault("children", []).append(idx[b])
    t = accessor(np.arange(frames) / 60.0, "SCALAR", True)
    samplers, channels = [], []
    for b in bones:
        q = rng.normal(size=(frames, 4)) * [0.3, 0.3, 0.3, 1.0]
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        samplers.append({"input": t, "output": accessor(q, "VEC4")})
        channels.append(
            {"sampler": len(samplers) - 1, "target": {"node": idx[b], "path": "rotation"}}
        )
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [idx["hips"]]}],
        "nodes": nodes,
        "animations": [{"name": "bench", "channels": channels, "samplers": samplers}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [buf.buffer(None)],
        "extensionsUsed": ["VRMC_vrm_animation"],
        "extensions": {
            "VRMC_vrm_animation": {
                "specVersion": "1.0",
                "humanoid": {"humanBones": {b: {"node": i} for b, i in idx.items()}},
            }
        },
    }
    path.write_bytes(glb(doc, bytes(buf.data)))
    return len(bones)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--frames", type=int, default=10_000)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        vrma, out = Path(tmp) / "bench.vrma", Path(tmp) / "out.vrm"
        nb = make_vrma(vrma, a.frames)

        def retarget():
            job = run_retarget(str(vrma), str(VRM))
            data, _, _ = append_animations(job, str(out))
            out.write_bytes(data)

        retarget()
        asset = skelcli.load(out)
        sk = asset.scene_hierarchy()
        clip = asset.clips[-1]
        times = clip.track(clip.channels[0]).times

        def fk():
            skelcli.load(out).scene_hierarchy().world(times, skelcli.load(out).clips[-1])

        rt, ft = [], []
        fk()
        for _ in range(a.repeat):
            s = time.perf_counter()
            retarget()
            rt.append(time.perf_counter() - s)
            s = time.perf_counter()
            fk()
            ft.append(time.perf_counter() - s)
        r, f = statistics.median(rt), statistics.median(ft)
        print(f"retarget {nb} bones x {a.frames:,} frames (VRMA -> VRM, written): {r * 1e3:.0f} ms")
        print(
            f"FK of the result ({len(sk)} nodes x {len(times):,} times, sampling included): {f * 1e3:.0f} ms"
        )
        print(f"ratio retarget / FK: {r / f:.2f}")


if __name__ == "__main__":
    main()
