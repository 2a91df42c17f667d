"""Not a humanoid, whatever the names: the Fox (forelegs named b_LeftUpperArm…) is refused by its
shape — a horizontal spine and four limbs on the ground — while every humanoid rig here passes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from skelcli.cli import cli
from skelcli.model.humanoid.shape import not_humanoid

ROOT = Path(__file__).resolve().parent.parent
FOX = ROOT / "fixtures" / "models" / "Fox" / "Fox.gltf"
HUMANOIDS = [
    ROOT / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm",
    ROOT / "fixtures" / "models" / "RiggedFigure" / "RiggedFigure.gltf",
    *sorted((ROOT / "fixtures" / "bvh").glob("*.bvh")),
]


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_fox_is_not_a_humanoid():
    r = run("humanoid", FOX)
    assert r.exit_code == 1
    assert r.output == (
        f"{FOX}: not a humanoid: its spine runs horizontal (hips→head 74° from up) "
        "and all four limbs reach the ground\n"
    )
    doc = json.loads(run("humanoid", FOX, "--json").output)
    assert doc["humanoid"] is False and doc["bones"] == {} and "horizontal" in doc["reason"]


@pytest.mark.parametrize("path", HUMANOIDS, ids=lambda p: p.name)
def test_humanoids_pass(path):
    r = run("humanoid", path, "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["humanoid"] is True


def test_retarget_onto_or_from_a_quadruped_refuses(tmp_path):
    bvh = ROOT / "fixtures" / "bvh" / "cmu_walk.bvh"
    for src, tgt, role in ((bvh, FOX, "target"), (FOX, HUMANOIDS[0], "source")):
        r = run("retarget", src, tgt, "-o", tmp_path / "o.glb")
        assert r.exit_code == 2 and r.output.count("\n") == 1, r.output
        assert "not a humanoid: its spine runs horizontal" in r.output
        assert f"a {role} must be one" in r.output


def _stick(spine_up: bool, hands_down: bool) -> tuple[dict[str, int], np.ndarray]:
    """Hand-placed joints: hips at 1 m, head 0.7 m up (or forward), hands at shoulder height or
    on the ground."""
    pos = {
        "hips": (0, 1.0, 0),
        "head": (0, 1.7, 0) if spine_up else (0, 1.05, 0.7),
        "leftFoot": (0.1, 0.05, 0),
        "rightFoot": (-0.1, 0.05, 0),
        "leftHand": (0.7, 1.4, 0) if not hands_down else (0.1, 0.05, 0.7),
        "rightHand": (-0.7, 1.4, 0) if not hands_down else (-0.1, 0.05, 0.7),
    }
    world = np.tile(np.eye(4), (len(pos), 1, 1))
    for i, p in enumerate(pos.values()):
        world[i, :3, 3] = p
    return {b: i for i, b in enumerate(pos)}, world


def test_shape_rules_by_hand():
    assert not_humanoid(*_stick(True, False)) is None
    assert (
        not_humanoid(*_stick(False, False)) == "its spine runs horizontal (hips→head 86° from up)"
    )
    assert not_humanoid(*_stick(True, True)) == "all four limbs reach the ground"
