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
        f"{FOX}: not a humanoid: its spine runs horizontal (hips→neck 79° from up) "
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


def test_without_hips_the_thighs_stand_for_them():
    """A quadruped whose names map no pelvis (Quaternius' animals: ``Body``, ``Torso``,
    ``BackUpperLeg.L``, ``Neck1``): the spine is measured from the thighs' midpoint, and the
    steepest of chest, neck and head counts (a chest bone just above the pelvis stands up)."""
    pos = {
        "chest": (0, 2.85, -0.72),  # Quaternius' Horse, rest positions
        "neck": (0, 2.89, 1.49),
        "head": (0, 4.18, 2.52),
        "leftUpperLeg": (0.42, 2.2, -0.96),
        "rightUpperLeg": (-0.42, 2.2, -0.96),
    }

    def placed(bones):
        world = np.tile(np.eye(4), (len(bones), 1, 1))
        for i, b in enumerate(bones):
            world[i, :3, 3] = pos[b]
        return {b: i for i, b in enumerate(bones)}, world

    # thighs (0, 2.2, -0.96) -> neck (0, 2.89, 1.49): atan2(2.45, 0.69) = 74.3° from up
    assert not_humanoid(*placed(list(pos))) == "its spine runs horizontal (thighs→neck 74° from up)"
    assert not_humanoid(*placed(["chest", "leftUpperLeg", "rightUpperLeg"])) is None  # 20°


def test_a_quadruped_named_like_quaternius_animals_is_refused(tmp_path):
    """The Fox renamed as Quaternius names its animals: no hips is mapped, and `humanoid`,
    `retarget` (as a source: it used to drive 9 bones of the target, exit 0) refuse it."""
    doc = json.loads(FOX.read_text())
    names = {
        "b_Hip_01": "Body", "b_Spine01_02": "Back", "b_Spine02_03": "Torso", "b_Neck_04": "Neck1",
        "b_Head_05": "Head", "b_LeftUpperArm_09": "FrontUpperLeg.L",
        "b_RightUpperArm_06": "FrontUpperLeg.R", "b_LeftForeArm_010": "FrontLowerLeg.L",
        "b_RightForeArm_07": "FrontLowerLeg.R", "b_LeftLeg01_015": "BackUpperLeg.L",
        "b_RightLeg01_019": "BackUpperLeg.R", "b_LeftLeg02_016": "BackLowerLeg.L",
        "b_RightLeg02_020": "BackLowerLeg.R",
    }  # fmt: skip
    for nd in doc["nodes"]:
        nd["name"] = names.get(nd.get("name"), nd.get("name"))
    for b in doc["buffers"]:
        b["uri"] = str(FOX.parent / b["uri"]) if not b["uri"].startswith("data:") else b["uri"]
    fox = tmp_path / "animal.gltf"
    fox.write_text(json.dumps(doc))
    r = run("humanoid", fox, "--json", "--allow-outside")
    got = json.loads(r.output)
    assert r.exit_code == 1 and got["humanoid"] is False and "thighs→" in got["reason"]
    r = run("retarget", fox, HUMANOIDS[0], "-o", tmp_path / "o.glb", "--allow-outside")
    assert r.exit_code == 2 and r.output.count("\n") == 1 and "not a humanoid" in r.output
