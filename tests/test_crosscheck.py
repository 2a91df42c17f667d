"""World matrices of every node against independent engines run with Node.js: glTF-Transform
(`Node.getWorldMatrix()`, rest pose) and three.js (GLTFLoader + AnimationMixer, every clip).
Skips when node or the packages are missing (`npm install --prefix tests/crosscheck`;
.ci/run tries to)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import GEN, all_models

import skelcli

HERE = Path(__file__).resolve().parent / "crosscheck"


def node_json(script: str, package: str, *args: str):
    if shutil.which("node") is None:
        pytest.skip("node is not installed")
    if not (HERE / "node_modules" / package).is_dir():
        pytest.skip(f"{package} not installed (npm install --prefix tests/crosscheck)")
    r = subprocess.run(
        ["node", str(HERE / script), *args], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def engine_worlds(path: Path) -> list[np.ndarray]:
    worlds = node_json("world.mjs", "@gltf-transform/core", str(path))
    return [np.array(m).reshape(4, 4).T for m in worlds]  # column-major


@pytest.mark.parametrize("path", all_models() + sorted(GEN.glob("*.gl*")), ids=lambda p: p.stem)
def test_world_matrices_match_gltf_transform(path):
    ref = engine_worlds(path)
    asset = skelcli.load(path)
    for i, m in enumerate(ref):
        w = asset.node_world(i)[0]
        assert np.allclose(w, m, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(m).max())), i
    for sk in [*asset.skeletons(), asset.scene_hierarchy()]:
        w = sk.world()[0]
        for k, n in enumerate(sk.nodes.tolist()):
            assert np.allclose(w[k], ref[n], rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref[n]).max()))


ANIMATED = [
    p for p in [*all_models(), GEN / "chain.gltf"] if p.suffix == ".gltf" and skelcli.load(p).clips
]


def quantized_rotation_step(asset) -> float:
    """The largest quantum of normalized-integer rotation keys in the file (0 if none): skelcli
    renormalises such keys (README), three.js uses them as dequantized, so they differ by up
    to about two quanta per key."""
    from skelcli.file.accessors import quantum

    step = 0.0
    for clip in asset.clips:
        for ch in clip.channels:
            out = clip.sampler_refs[ch.sampler][1]
            acc = asset.reader.item("accessors", out)
            if ch.path == "rotation" and acc.get("normalized") and acc.get("componentType") != 5126:
                step = max(step, quantum(acc["componentType"]))
    return step


@pytest.mark.parametrize("path", ANIMATED, ids=lambda p: p.stem)
def test_animated_world_matrices_match_three_js(path):
    """three.js samples in float32, hence the 1e-5 relative tolerance (widened to the
    quantization step for files with normalized-integer rotation keys)."""
    asset = skelcli.load(path)
    tol = max(1e-5, 4 * quantized_rotation_step(asset))
    for clip in asset.clips:
        lo, hi = clip.time_range
        # interior times: three's looping action wraps at the clip's end
        ts = [lo + (hi - lo) * u for u in (0.13, 0.37, 0.5, 0.81, 0.99)]
        frames = node_json("anim.mjs", "three", str(path), str(clip.index), ",".join(map(repr, ts)))
        for i in range(len(asset.graph)):
            w = asset.node_world(i, np.array(ts), clip)
            for k in range(len(ts)):
                m = np.array(frames[k][i]).reshape(4, 4).T
                assert np.allclose(w[k], m, rtol=0, atol=tol * max(1.0, np.abs(m).max())), (
                    clip.index,
                    ts[k],
                    i,
                )
