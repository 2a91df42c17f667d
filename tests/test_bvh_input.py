"""`.bvh` read by every reading command through the one loader (``file.bvh_gltf``): the same
numbers as an independent numpy FK of the parsed channels and as three.js' BVHLoader, the
automatic humanoid maps of the public mocap namings, and parse problems as findings with lines."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from skelcli.cli import cli
from skelcli.commands.check import lint_file
from skelcli.file.bvh import read_bvh
from skelcli.model.loader import load

ROOT = Path(__file__).resolve().parent.parent
BVH = ROOT / "fixtures" / "bvh"
FILES = sorted(p.name for p in BVH.glob("*.bvh"))
ENGINE = Path(__file__).resolve().parent / "retarget"


def _rot(axis: int, deg: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotation matrices about one axis (right-handed, degrees)."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((*a.shape, 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[:, axis, axis] = 1
    m[:, i, i] = c
    m[:, j, j] = c
    m[:, i, j] = -s
    m[:, j, i] = s
    return m


def _whole(b) -> bool:
    """The text keys every joint's whole translation: the non-root joints with three position
    channels that never change hold their OFFSET in them (most of them, none holding 0)."""
    held = zero = still = 0
    col = 0
    for j, cs in enumerate(b.channels):
        cols = [col + k for k, c in enumerate(cs) if c.endswith("position")]
        col += len(cs)
        size = float(np.linalg.norm(b.offsets[j]))
        if b.parents[j] < 0 or len(cols) != 3 or size == 0 or not len(b.frames):
            continue
        v = b.frames[:, cols]
        if np.ptp(v, axis=0).max() > 1e-3 * size:
            continue
        still += 1
        held += bool(np.abs(v - b.offsets[j]).max() <= 1e-3 * size)
        zero += bool(np.abs(v).max() <= 1e-3 * size)
    return held > 0 and zero == 0 and 2 * held >= still


def numpy_fk(path: Path) -> tuple[list[str], np.ndarray]:
    """Joint names and world positions (F, N, 3) straight from the text: R = R1·R2·R3 in channel
    order, position = OFFSET + channels (the channels alone where they key the whole
    translation), world = parent · local (matrices, no quaternions)."""
    b = read_bvh(path.read_text())
    nf, n = b.frames.shape[0], len(b.names)
    whole = _whole(b)
    rot = np.zeros((nf, n, 3, 3))
    pos = np.zeros((nf, n, 3))
    col = 0
    for j, cs in enumerate(b.channels):
        r = np.tile(np.eye(3), (nf, 1, 1))
        t = np.tile(b.offsets[j], (nf, 1))
        if whole and any(c.endswith("position") for c in cs):
            t[:] = 0.0
        for c in cs:
            v = b.frames[:, col]
            col += 1
            if c.endswith("rotation"):
                r = r @ _rot("XYZ".index(c[0]), v)
            else:
                t[:, "XYZ".index(c[0])] += v
        p = int(b.parents[j])
        if p < 0:
            rot[:, j], pos[:, j] = r, t
        else:
            rot[:, j] = rot[:, p] @ r
            pos[:, j] = pos[:, p] + np.einsum("fij,fj->fi", rot[:, p], t)
    return list(b.names), pos


def loader_positions(path: Path) -> tuple[list[str], np.ndarray]:
    asset = load(path)
    sk = asset.skeletons()[0]
    clip = asset.clips[0]
    times = clip.track(clip.channels[0]).times
    w = sk.world(times, 0)
    return [str(sk.names[i]) for i in range(len(sk))], w[:, :, :3, 3]


@pytest.mark.parametrize("name", FILES)
def test_loader_matches_numpy_fk_of_the_text(name):
    names, want = numpy_fk(BVH / name)
    got_names, got = loader_positions(BVH / name)
    order = [got_names.index(n) for n in names]
    scale = float(np.abs(want).max())
    # float32 key storage: ~1e-7 relative per value, a 10-joint chain stays under 1e-5
    np.testing.assert_allclose(got[:, order], want, rtol=0, atol=1e-5 * scale)


@pytest.mark.parametrize("name", ["cmu_walk.bvh", "cmu_max_131_03.bvh", "arena_louise.bvh"])
def test_loader_matches_threejs_bvhloader(name):
    if shutil.which("node") is None:
        pytest.skip("node is not installed")
    if not (ENGINE / "node_modules" / "three").is_dir():
        pytest.skip("three.js not installed (cd tests/retarget && npm install)")
    r = subprocess.run(
        ["node", str(ENGINE / "engine.mjs"), "bvh", str(BVH / name)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    ref = json.loads(r.stdout)
    frames = np.array(ref["frames"])
    got_names, got = loader_positions(BVH / name)
    assert len(frames) == len(got)
    scale = float(np.abs(frames).max())
    compared = 0
    for k, n in enumerate(ref["names"]):
        if n in got_names:  # BVHLoader adds its End Sites as bones named ENDSITE
            np.testing.assert_allclose(
                got[:, got_names.index(n)], frames[:, k], rtol=0, atol=1e-5 * scale
            )
            compared += 1
    assert compared == len(got_names)


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)
    return r


def test_every_reading_command_reads_bvh(tmp_path):
    f = BVH / "cmu_walk.bvh"
    names, want = numpy_fk(f)
    assert "Hips" in run("tree", f).output
    info = run("info", f)
    assert info.exit_code == 0 and "31 nodes" in info.output
    fk = run("fk", f, "-a", "0", "-t", "0.1", "-f", "json")
    assert fk.exit_code == 0, fk.output
    joints = json.loads(fk.output)["frames"][0]["joints"]
    head = next(j for j in joints if j["name"] == "Head")
    ft = read_bvh(f.read_text()).frame_time
    k = round(0.1 / ft)
    if abs(k * ft - 0.1) < 1e-9:  # a key time: the matrix is the frame's
        np.testing.assert_allclose(
            np.array(head["matrix"])[:3, 3], want[k, names.index("Head")], atol=1e-4
        )
    hum = run("humanoid", f, "--json")
    assert (
        hum.exit_code == 0 and json.loads(hum.output)["bones"]["leftUpperArm"]["name"] == "LeftArm"
    )
    assert run("check", f, "--no-cache").exit_code == 0
    d = run("diff", f, f)
    assert d.exit_code == 0, d.output
    svg = tmp_path / "w.svg"
    assert run("render", f, "-o", svg).exit_code == 0 and svg.read_text().startswith("<")
    out = tmp_path / "w.glb"
    rt = run("retarget", f, f, "-o", out)  # a BVH target, a .glb OUT: the BVH as glTF + the clip
    assert rt.exit_code == 0, rt.output
    got = load(out)
    assert [str(n) for n in got.graph.names] == names and len(got.clips) == 2


def test_check_reports_parse_problems_with_their_line(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT a\n{\n OFFSET 0 0\n}\nMOTION\n")
    (f,) = lint_file(str(bad))
    assert f.code == "SK000" and "line 4" in f.message and "'}' is not a number" in f.message
    r = run("tree", bad)
    assert r.exit_code == 2 and r.output.count("\n") == 1 and "line 4" in r.output


def test_findings_point_at_the_joint_line():
    r = run(
        "check", BVH / "cmu_walk.bvh", "--no-cache", "--format", "github", "--min-severity", "info"
    )
    text = (BVH / "cmu_walk.bvh").read_text().splitlines()
    line = int(r.output.split("line=")[1].split(",")[0])
    assert text[line - 1].strip() == "JOINT LHipJoint"  # SK315: the zero-length LHipJoint link


def test_fix_refuses_bvh(tmp_path):
    r = run("fix", BVH / "cmu_walk.bvh", "-o", tmp_path / "x.bvh")
    assert r.exit_code == 2 and "a BVH file is read, not edited" in r.output


FLIP = """HIERARCHY
ROOT a
{
OFFSET 0 0 0
CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
JOINT b
{
OFFSET 0 1 0
CHANNELS 3 Zrotation Xrotation Yrotation
End Site
{
OFFSET 0 1 0
}
}
}
MOTION
Frames: 2
Frame Time: 0.1
0 0 0 0 0 0 178 0 0
0 0 0 0 0 0 -178 0 0
"""


def test_check_does_not_offer_fix_for_bvh(tmp_path):
    # 178° -> -178° about Z: the per-frame quaternions change hemisphere (SK608, fixable in a
    # glTF); `fix` refuses BVH, so the summary must not send the user there
    flip = tmp_path / "flip.bvh"
    flip.write_text(FLIP)
    r = run("check", flip, "--no-cache", "--min-severity", "info")
    assert "SK608" in r.output and "fixable" not in r.output, r.output
    lint = ROOT / "fixtures" / "lint"
    both = run(
        "check", flip, lint / "SK601.gltf", "--no-cache", "--min-severity", "info"
    )  # the glTF's one still counts
    assert "SK608" in both.output and both.output.endswith("1 fixable with `skelcli fix`.\n")


# UniVRM's BvhSkeletonEstimator tests state these maps for the cgspeed and Arena namings.
MAPS = {
    "cmu_walk.bvh": {  # MotionBuilder-friendly: LeftShoulder is the clavicle
        "hips": "Hips",
        "spine": "LowerBack",
        "chest": "Spine",
        "upperChest": "Spine1",
        "neck": "Neck",
        "head": "Head",
        "leftShoulder": "LeftShoulder",
        "leftUpperArm": "LeftArm",
        "leftLowerArm": "LeftForeArm",
        "leftHand": "LeftHand",
        "rightUpperLeg": "RightUpLeg",
        "rightLowerLeg": "RightLeg",
        "rightFoot": "RightFoot",
        "rightToes": "RightToeBase",
    },
    "cmu_max_131_03.bvh": {  # 3dsMax-friendly: LeftShoulder is the upper arm
        "hips": "Hips",
        "spine": "lowerback",
        "chest": "Chest",
        "upperChest": "Chest2",
        "neck": "lowerneck",
        "head": "Head",
        "leftShoulder": "LeftCollar",
        "leftUpperArm": "LeftShoulder",
        "leftLowerArm": "LeftElbow",
        "leftHand": "LeftWrist",
        "leftUpperLeg": "LeftHip",
        "leftLowerLeg": "LeftKnee",
        "leftFoot": "LeftAnkle",
        "leftToes": "LeftToe",
    },
    "arena_louise.bvh": {
        "hips": "Hips",
        "spine": "Chest",
        "neck": "Neck",
        "head": "Head",
        "rightShoulder": "RightCollar",
        "rightUpperArm": "RightShoulder",
        "rightLowerArm": "RightElbow",
        "rightHand": "RightWrist",
        "leftUpperLeg": "LeftHip",
        "leftLowerLeg": "LeftKnee",
        "leftFoot": "LeftAnkle",
    },
    "cmu_asf_names.bvh": {
        "hips": "pelvis",
        "spine": "thorax",
        "head": "head",
        "leftShoulder": "lclavicle",
        "leftUpperArm": "lhumerus",
        "leftLowerArm": "lradius",
        "leftHand": "lhand",
        "leftUpperLeg": "lfemur",
        "leftLowerLeg": "ltibia",
        "leftFoot": "lfoot",
        "leftToes": "ltoes",
    },
}


@pytest.mark.parametrize("name", sorted(MAPS))
def test_mocap_namings_map_automatically(name):
    r = run("humanoid", BVH / name, "--json")
    assert r.exit_code == 0, r.output
    bones = json.loads(r.output)["bones"]
    assert {b: bones[b]["name"] for b in MAPS[name]} == MAPS[name]
    if name == "arena_louise.bvh":
        assert "chest" not in bones and "leftToes" not in bones
