"""`skelcli export`: BVH whose joint world positions, read back by skelcli's reader and by
three.js' BVHLoader (Node.js), equal skelcli's FK at every frame; and back through
`skelcli retarget`, the clip itself."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from test_retarget import VRM, engine, make_vrma, need, run

import skelcli
from skelcli.cli import cli
from skelcli.file.bvh import read_bvh, safe_names
from skelcli.model.bvh_motion import bvh_local
from skelcli.model.rotations import quat_to_matrix


def bvh_world_positions(text: str) -> tuple[list[str], np.ndarray]:
    """(names, (F, J, 3)) by plain 4x4 FK over the file's joints (position = OFFSET + channel)."""
    b = read_bvh(text)
    rot, trans = bvh_local(b)
    nf, n = rot.shape[:2]
    local = np.tile(np.eye(4), (nf, n, 1, 1))
    local[..., :3, :3] = quat_to_matrix(rot)
    local[..., :3, 3] = trans
    world = np.empty_like(local)
    for j in range(n):  # file order: parents first
        p = int(b.parents[j])
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    return list(b.names), world[..., :3, 3]


@pytest.fixture(scope="module")
def animated(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("export")
    vrma = make_vrma(tmp / "a.vrma", 21, keys=7)
    out = tmp / "animated.vrm"
    run("retarget", str(vrma), str(need(VRM)), "-o", str(out))
    return out


def fk_positions(path: Path, names: list[str], times: np.ndarray, clip_index=0) -> np.ndarray:
    asset = skelcli.load(path)
    clip = asset.clips[clip_index]
    index = {n: i for i, n in enumerate(safe_names(list(asset.graph.names)))}  # as exported
    return np.stack([asset.node_world(index[n], times, clip)[:, :3, 3] for n in names], axis=1)


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "YZX"])
def test_bvh_positions_equal_fk(tmp_path, animated, order):
    bvh = tmp_path / "clip.bvh"
    run("export", str(animated), "--fps", "24", "--euler", order, "-o", str(bvh))
    text = bvh.read_text()
    assert "MOTION\nFrames: 49\nFrame Time: 0.041666666666666664\n" in text
    names, pos = bvh_world_positions(text)
    times = np.arange(49) / 24
    fk = fk_positions(animated, names, times)
    assert np.abs(pos - fk).max() < 1e-6  # the sample's rest quaternions are unit to float32 only
    three = engine("bvh", str(bvh))
    keep = [i for i, n in enumerate(three["names"]) if n != "ENDSITE"]  # BVHLoader's End Site bones
    assert [three["names"][i] for i in keep] == names and len(three["frames"]) == 49
    assert np.abs(np.array(three["frames"])[:, keep] - fk).max() < 1e-5  # three.js: float32


def test_bvh_round_trip_through_retarget(tmp_path, animated):
    bvh, back = tmp_path / "clip.bvh", tmp_path / "back.vrm"
    run("export", str(animated), "--fps", "30", "-o", str(bvh))
    run("retarget", str(bvh), str(VRM), "-o", str(back))
    a, b = skelcli.load(animated), skelcli.load(back)
    times = np.arange(61) / 30
    extent = np.ptp(np.stack([a.node_world(n)[0, :3, 3] for n in range(53)]), axis=0).max()
    worst = 0.0
    for n in range(53):
        pa = a.node_world(n, times, a.clips[0])[:, :3, 3]
        pb = b.node_world(n, times, b.clips[-1])[:, :3, 3]
        worst = max(worst, np.abs(pa - pb).max())
    assert worst < 1e-4 * extent, worst


def test_rest_pose_without_animation_and_errors(tmp_path):
    out = tmp_path / "rest.bvh"
    run("export", str(need(VRM)), "-o", str(out))
    names, pos = bvh_world_positions(out.read_text())
    asset = skelcli.load(VRM)
    index = {n: i for i, n in enumerate(safe_names(list(asset.graph.names)))}
    rest = np.stack([asset.node_world(index[n])[0, :3, 3] for n in names])
    assert pos.shape[0] == 1 and np.abs(pos[0] - rest).max() < 1e-6
    r = CliRunner().invoke(cli, ["export", str(VRM), "-o", str(VRM)])
    assert r.exit_code == 2 and "refusing to overwrite an input file" in r.output
    r = CliRunner().invoke(cli, ["export", str(VRM), "-a", "Nope", "-o", str(out)])
    assert r.exit_code == 2 and r.output.startswith("skelcli: error: ")


def test_bvh_hygiene_names_channels_numbers(tmp_path, animated):
    """Mixamo-style names (``mixamorig:Hips``) come out as ``[A-Za-z0-9_]``, unique and the same
    on every export; position channels only on the root and on joints `tree --animation` calls
    prismatic; numbers in the shortest form that reads back to the same float32; and three.js'
    BVHLoader binds and plays the result (its positions equal skelcli's FK)."""
    import json
    import re

    from test_retarget import read_glb, rewrite

    from skelcli.commands.tree.report import joint_kind

    def edit(doc):
        for i, nd in enumerate(doc["nodes"]):
            nd["name"] = f"mixamorig:{nd.get('name', '')}" if i % 3 else f"Bone {i}.L"

    src = rewrite(animated, tmp_path / "named.vrm", edit)
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    run("export", str(src), "--fps", "24", "-o", str(a))
    run("export", str(src), "--fps", "24", "-o", str(b))
    text = a.read_text()
    assert text == b.read_text()
    parsed = read_bvh(text)
    assert all(re.fullmatch(r"[A-Za-z0-9_]+", n) for n in parsed.names)
    assert len(set(parsed.names)) == len(parsed.names)
    assert "mixamorig_" in " ".join(parsed.names) and ":" not in text.split("MOTION")[0]
    asset = skelcli.load(src)
    sk = (asset.skeletons() or [asset.scene_hierarchy()])[0]  # what export exports
    kinds = asset.moved(asset.clips[-1], [sk])
    by_name = dict(zip(safe_names(list(asset.graph.names)), range(len(asset.graph.names))))
    for j, name in enumerate(parsed.names):
        has_pos = "Xposition" in parsed.channels[j]
        prismatic = "prismatic" in (joint_kind(kinds.get(by_name[name], set())) or "")
        assert has_pos == (parsed.parents[j] < 0 or prismatic), name
    numbers = re.findall(r"-?\d[\d.eE+-]*", text.split("MOTION")[1].split("\n", 3)[3])
    numbers += re.findall(r"OFFSET (\S+) (\S+) (\S+)", text)[0]
    for tok in numbers[:20000]:
        digits = tok.lstrip("-").replace(".", "").lstrip("0")
        assert len(digits) <= 9 and "e" not in tok.lower() and "0000000" not in tok, tok
        assert np.float32(float(tok)) == np.float32(tok)
    names, pos = bvh_world_positions(text)
    fk = fk_positions(src, names, np.arange(len(pos)) / 24, -1)
    assert np.abs(pos - fk).max() < 1e-5
    three = engine("bvh", str(a))
    keep = [i for i, n in enumerate(three["names"]) if n != "ENDSITE"]
    assert np.abs(np.array(three["frames"])[:, keep] - fk).max() < 1e-4
    assert json.dumps(read_glb(src)[0])  # the renamed source is a valid document
