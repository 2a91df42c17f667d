"""Rest-pose world matrices of every node against an independent engine, glTF-Transform
(`Node.getWorldMatrix()`), run with Node.js. Skips when node or the package is missing
(`npm install --prefix tests/crosscheck` installs it; .ci/run tries to)."""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import skelcli
from conftest import GEN, all_models
from skelcli.commands import asset_node_world

HERE = Path(__file__).resolve().parent / "crosscheck"


def engine_worlds(path: Path) -> list[np.ndarray]:
    if shutil.which("node") is None:
        pytest.skip("node is not installed")
    if not (HERE / "node_modules" / "@gltf-transform" / "core").is_dir():
        pytest.skip("@gltf-transform/core not installed (npm install --prefix tests/crosscheck)")
    r = subprocess.run(["node", str(HERE / "world.mjs"), str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return [np.array(m).reshape(4, 4).T for m in json.loads(r.stdout)]  # column-major


@pytest.mark.parametrize("path", all_models() + sorted(GEN.glob("*.gl*")), ids=lambda p: p.stem)
def test_world_matrices_match_gltf_transform(path):
    ref = engine_worlds(path)
    asset = skelcli.load(path)
    for i, m in enumerate(ref):
        w = asset_node_world(asset, i, None, None, None)[0]
        assert np.allclose(w, m, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(m).max())), i
    for sk in asset.skeletons() + [asset.scene_hierarchy()]:
        w = sk.world()[0]
        for k, n in enumerate(sk.nodes.tolist()):
            assert np.allclose(w[k], ref[n], rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref[n]).max()))
