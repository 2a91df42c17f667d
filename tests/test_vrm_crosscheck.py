"""`skelcli humanoid --json` against three-vrm (@pixiv/three-vrm, @pixiv/three-vrm-animation), run
with Node.js on the VRM 1.0 sample, a VRM 0.x file made from it and the VRMA clip. Skips when
node or the packages are missing (`.ci/run` installs them: `cd tests/vrm && npm install`)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from gltfgen import glb
from test_humanoid_cli import VRM1, VRMA, humanoid_json, need, split, to_v0

HERE = Path(__file__).resolve().parent / "vrm"


def three_vrm(path: Path) -> dict:
    if shutil.which("node") is None:
        pytest.skip("node is not installed")
    if not (HERE / "node_modules" / "@pixiv" / "three-vrm").is_dir():
        pytest.skip("three-vrm is not installed (cd tests/vrm && npm install)")
    r = subprocess.run(
        ["node", str(HERE / "humanoid.mjs"), str(path)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def ours(path: Path) -> dict[str, int]:
    return {b: v["node"] for b, v in humanoid_json(path)["bones"].items()}


def test_vrm1_sample():
    theirs = three_vrm(need(VRM1))
    assert theirs["source"] == "vrm" and len(theirs["bones"]) == 53
    assert ours(VRM1) == theirs["bones"]


def test_vrm0_made_from_the_sample(tmp_path):
    doc, binary = split(need(VRM1))
    p = tmp_path / "v0.vrm"
    p.write_bytes(glb(to_v0(doc), binary))
    theirs = three_vrm(p)
    # three-vrm converts the 0.x thumb names as skelcli does
    assert ours(p) == theirs["bones"] == ours(VRM1)


def test_vrma_clip():
    theirs = three_vrm(need(VRMA))
    assert theirs["source"] == "vrma"
    assert ours(VRMA) == theirs["bones"]
    assert set(theirs["tracks"]) <= set(theirs["bones"])  # the clip animates mapped bones only
