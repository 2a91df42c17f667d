"""`retarget` on real rigs, no flags, no hand-written map (issue: "retargeting that holds on real
rigs"): limb segments of source and target agree in each rig's own character frame (yaw from
its rest legs) — median <= 3°, 90th percentile <= 10° over 12 times of the clip — and the
target's feet sink no more than 3 % of its height below the source's. Measured with this
file's own FK of the written files (tests/limbs.py), not skelcli's.

Always run: CMU BVH (fixtures/bvh) onto the sample VRM 1.0 and onto variants of it built here
(A-posed VRM 0.x facing -Z, turned to +X, an idle frame baked into its rest); the layouts
`benchmarks/rig_sweep.py` found failing on public rigs (fixtures/rigs, fixtures/bvh). Mixamo rigs
(three.js' Soldier.glb: an idle rest over a T-pose bind; Xbot.glb) are not redistributable
here: put them in the folder ``SKELCLI_TEST_RIGS`` names to run those pairs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from limbs import frame_of, positions, segment_errors, verdict
from rigvariants import bound_at_rest, idle_rest, read, turned, vrm0_apose

import skelcli
from skelcli.cli import cli
from skelcli.model.humanoid.resolve import humanoid

ROOT = Path(__file__).resolve().parent.parent
BVH = ROOT / "fixtures" / "bvh"
VRM = ROOT / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm"
RIGS = Path(os.environ["SKELCLI_TEST_RIGS"]) if os.environ.get("SKELCLI_TEST_RIGS") else None


def rig(name: str) -> Path:
    if RIGS is None or not (RIGS / name).exists():
        pytest.skip(f"{name}: set SKELCLI_TEST_RIGS to a folder holding it (not redistributable)")
    return RIGS / name


def retarget(src: Path, tgt: Path, out: Path, *args: str):
    r = CliRunner().invoke(cli, ["retarget", str(src), str(tgt), "-o", str(out), *args])
    assert r.exit_code == 0, r.output
    return r


def _bones(path: Path) -> dict[str, int]:
    h = humanoid(skelcli.load(path), auto=True)
    return {b: v.node for b, v in h.bones.items()}


def measure(src: Path, tgt: Path, tmp: Path, clip: int = 0) -> dict:
    out = tmp / f"{src.stem}-on-{tgt.stem}.glb"
    r = retarget(src, tgt, out, "-a", str(clip))
    c = skelcli.load(src).clips[clip]
    at = np.linspace(*c.time_range, 12)
    bs, bt = _bones(src), _bones(tgt)
    ps, rs = positions(src, clip, at, bs)
    doc, _ = read(out)
    pt, rt = positions(out, len(doc["animations"]) - 1, at, bt)
    return {
        **verdict(ps, rs, pt, rt),
        "stderr": r.stderr if hasattr(r, "stderr") else r.output,
        "out": out,
    }


def holds(m: dict) -> None:
    assert m["median"] <= 3.0 and m["p90"] <= 10.0, m["segments"]
    assert -0.03 <= m["sink"] <= 0.03, m["sink"]  # neither sinks nor floats
    assert len(m["segments"]) == 6  # every measured segment kind was compared


@pytest.fixture(scope="module")
def variants(tmp_path_factory):
    d = tmp_path_factory.mktemp("rigs")
    return {
        "apose0": vrm0_apose(VRM, d / "apose0.vrm"),
        "plusx": turned(VRM, d / "plusx.vrm", 90),
        "minusz": turned(VRM, d / "minusz.vrm", 180),
        "dir": d,
    }


@pytest.mark.parametrize("bvh", ["cmu_walk.bvh", "cmu_max_131_03.bvh"])
@pytest.mark.parametrize("target", ["vrm", "apose0", "plusx", "minusz"])
def test_cmu_bvh_onto_vrm_rigs(bvh, target, variants, tmp_path):
    tgt = VRM if target == "vrm" else variants[target]
    holds(measure(BVH / bvh, tgt, tmp_path))


def test_corrections_are_said_one_line_each(variants, tmp_path):
    r = retarget(BVH / "cmu_max_131_03.bvh", variants["apose0"], tmp_path / "o.vrm")
    err = r.stderr if hasattr(r, "stderr") else r.output
    assert "source rest: arms 90° below the T-pose, corrected" in err
    assert "target rest: arms 40° below the T-pose, corrected" in err
    assert "target faces −Z: turned" in err
    r = retarget(BVH / "cmu_walk.bvh", variants["plusx"], tmp_path / "o2.vrm")
    assert "target faces +X: turned" in (r.stderr if hasattr(r, "stderr") else r.output)


def test_same_world_motion_whatever_the_rest_and_facing(variants, tmp_path):
    """CMU walk onto the T-posed VRM, its A-posed 0.x copy and its turned copies: the target
    segments agree between every pair of outputs in the targets' frames (to float32 noise)."""
    src = BVH / "cmu_walk.bvh"
    at = np.linspace(0, 0.9, 12)
    seen = {}
    for name, tgt in [("vrm", VRM)] + [(k, variants[k]) for k in ("apose0", "plusx", "minusz")]:
        out = tmp_path / f"{name}.glb"
        retarget(src, tgt, out)
        bones = _bones(tgt)
        doc, _ = read(out)
        pos, rest = positions(out, len(doc["animations"]) - 1, at, bones)
        seen[name] = (pos, frame_of(rest))
    base = seen.pop("vrm")
    for name, (pos, fr) in seen.items():
        err = segment_errors(base[0], pos, base[1], fr)
        assert max(float(v.max()) for v in err.values()) < 0.05, name


def test_idle_frame_baked_into_the_rest(variants, tmp_path):
    """A target whose nodes' rest is a frame of a walk (the IBMs keep the T-pose): the bind
    pose is used and the motion holds; said on stderr."""
    walked = tmp_path / "walked.vrm"
    retarget(BVH / "cmu_walk.bvh", bound_at_rest(VRM, tmp_path / "bound.vrm"), walked)
    doc, _ = read(walked)
    idle = idle_rest(walked, tmp_path / "idle.vrm", len(doc["animations"]) - 1, 0.5)
    m = measure(BVH / "cmu_max_131_03.bvh", idle, tmp_path)
    holds(m)
    assert "its bind pose (inverse IBMs) is: using it" in m["stderr"]


# ------------------------------------------------------------------ Mixamo (when present)
@pytest.mark.parametrize(
    "src,clip,tgt",
    [
        ("Soldier.glb", 3, "Xbot.glb"),  # idle-rest Mixamo -> Mixamo
        ("Soldier.glb", 3, "vrm"),  # idle-rest Mixamo -> VRM
        ("Soldier.glb", 1, "apose0"),  # Mixamo -> A-posed VRM 0.x
        ("cmu_walk.bvh", 0, "Soldier.glb"),  # CMU BVH -> Mixamo
    ],
)
def test_mixamo_pairs(src, clip, tgt, variants, tmp_path):
    s = BVH / src if src.endswith(".bvh") else rig(src)
    t = VRM if tgt == "vrm" else variants.get(tgt) or rig(tgt)
    holds(measure(s, t, tmp_path, clip))


def test_report_json_numbers(variants, tmp_path):
    """--report: per bone the limb-direction error (median/p90), length change, feet, ratio."""
    rep = tmp_path / "r.json"
    r = retarget(BVH / "cmu_walk.bvh", variants["apose0"], tmp_path / "o.vrm", "--report", str(rep))
    data = json.loads(rep.read_text())
    clip = data["clips"][0]
    m = measure(BVH / "cmu_walk.bvh", variants["apose0"], tmp_path)
    assert clip["limbs"]["leftUpperArm"]["median_deg"] == pytest.approx(
        m["segments"]["upper arm"], abs=0.5
    )
    assert data["hips_height_ratio"] > 0 and "arms" in data["target"]["corrected"]
    assert clip["feet"]["target_lowest"] >= clip["feet"]["source_lowest"] - 1e-6
    err = r.stderr if hasattr(r, "stderr") else r.output
    assert "limbs: median" in err and err.count("\n") >= 1


# ------------------------------------------------------------------ incomplete sources
def _tracks(out: Path) -> dict[int, set[str]]:
    doc, _ = read(out)
    a = doc["animations"][-1]
    got: dict[int, set[str]] = {}
    for ch in a["channels"]:
        got.setdefault(ch["target"]["node"], set()).add(ch["target"]["path"])
    return got


def test_source_missing_bones_retargets_what_it_has(tmp_path):
    """`null` unmaps a bone; a source without neck and head (required) still retargets: those
    target bones keep their rest (no track), the CLI names them, the rest of the body holds."""
    m = tmp_path / "map.json"
    m.write_text(json.dumps({"bones": {"neck": None, "head": None}}))
    out = tmp_path / "o.glb"
    r = retarget(BVH / "cmu_walk.bvh", VRM, out, "--source-map", str(m))
    err = r.stderr if hasattr(r, "stderr") else r.output
    assert "source has no neck, head" in err and "(required: head): the target's keep" in err
    tb = _bones(VRM)
    got = _tracks(out)
    assert tb["head"] not in got and tb["neck"] not in got
    assert "rotation" in got[tb["leftUpperArm"]] and "translation" in got[tb["hips"]]
    at = np.linspace(0, 0.9, 12)
    ps, rs = positions(BVH / "cmu_walk.bvh", 0, at, _bones(BVH / "cmu_walk.bvh"))
    pt, rt = positions(out, len(read(out)[0]["animations"]) - 1, at, tb)
    err = segment_errors(ps, pt, frame_of(rs), frame_of(rt))
    for seg in ("upper arm", "forearm", "thigh", "shin"):
        assert float(np.median(err[seg])) < 1.0, seg


def test_target_missing_a_required_bone_is_an_error(tmp_path):
    m = tmp_path / "map.json"
    m.write_text(json.dumps({"bones": {"leftUpperLeg": None}}))
    r = CliRunner().invoke(
        cli,
        ["retarget", str(BVH / "cmu_walk.bvh"), str(VRM), "-o", str(tmp_path / "o.glb"),
         "--target-map", str(m)],
    )  # fmt: skip
    assert r.exit_code == 2 and "lacks required bones: leftUpperLeg" in r.output
    assert r.output.count("\n") == 1


def test_bvh_root_at_zero_and_vrma_without_hips_translation(tmp_path):
    """Hips scaled by the hips height above the feet: a BVH root resting at 0 gives the ratio
    of leg heights; a VRMA without hips translation keeps its rotations (no refusal)."""
    rep = tmp_path / "r.json"
    retarget(BVH / "cmu_walk.bvh", VRM, tmp_path / "o.glb", "--report", str(rep))
    data = json.loads(rep.read_text())
    _, rs = positions(BVH / "cmu_walk.bvh", 0, np.zeros(1), _bones(BVH / "cmu_walk.bvh"))
    _, rt = positions(VRM, None, np.zeros(1), _bones(VRM))

    def legs(r):  # hips above the lowest foot joint, legs straightened (the T-pose)
        h = []
        for s in ("left", "right"):
            drop = r["hips"][1] - r[s + "UpperLeg"][1]
            drop += np.linalg.norm(r[s + "LowerLeg"] - r[s + "UpperLeg"])
            drop += np.linalg.norm(r[s + "Foot"] - r[s + "LowerLeg"])
            drop += max(0.0, r[s + "Foot"][1] - r[s + "Toes"][1])  # a foot keeps its pitch
            h.append(drop)
        return max(h)

    assert data["hips_height_ratio"] == pytest.approx(legs(rt) / legs(rs), rel=0.01)
    vrma = ROOT / "fixtures" / "vrm" / "test.vrma"
    doc, binary = read(vrma)
    hips = doc["extensions"]["VRMC_vrm_animation"]["humanoid"]["humanBones"]["hips"]["node"]
    anim = doc["animations"][0]
    anim["channels"] = [
        c for c in anim["channels"]
        if not (c["target"]["node"] == hips and c["target"]["path"] == "translation")
    ]  # fmt: skip
    from gltfgen import glb

    still = tmp_path / "still.vrma"
    still.write_bytes(glb(doc, binary))
    out = tmp_path / "s.glb"
    retarget(still, VRM, out)
    got = _tracks(out)
    assert "translation" not in got.get(_bones(VRM)["hips"], set())
    full = tmp_path / "f.glb"
    retarget(vrma, VRM, full)
    rotated = {n for n, v in _tracks(full).items() if "rotation" in v}
    assert rotated and {n for n, v in got.items() if "rotation" in v} == rotated


# ------------------------------------------------------------------ maps without names
def _scrambled_score(path: Path, tmp: Path) -> tuple[list[str], float]:
    """Required bones placed wrong, and the share of all bones placed right, with every node
    renamed ``joint000``… (the named automatic map is the truth: tests/test_bvh_input.py and
    test_humanoid_* check those maps)."""
    from rigvariants import scrambled

    real = _bones(path)
    out, _ = scrambled(path, tmp / f"scrambled-{path.stem}.glb")
    got = _bones(out)
    from skelcli.model.humanoid.bones import REQUIRED

    wrong = [b for b in REQUIRED if got.get(b) != real.get(b)]
    return wrong, sum(got.get(b) == n for b, n in real.items()) / len(real)


@pytest.mark.parametrize("name", ["Soldier.glb", "Xbot.glb"])
def test_maps_without_names_on_mixamo_rigs(name, tmp_path):
    """Real Mixamo rigs (Soldier: an idle rest over a T-pose bind) with names scrambled: every
    required bone exact, >= 95 % of all (shoulder vs upper arm, thumb by opposition, foot at
    the ankle)."""
    wrong, share = _scrambled_score(rig(name), tmp_path)
    assert wrong == [] and share >= 0.95, (wrong, share)


def test_maps_without_names_on_an_idle_rest(variants, tmp_path):
    """The sample VRM bound at its T-pose, an idle frame baked into its rest, names scrambled:
    the shape is read on the bind pose."""
    walked = tmp_path / "walked.glb"
    retarget(BVH / "cmu_walk.bvh", bound_at_rest(VRM, tmp_path / "bound.vrm"), walked)
    doc, _ = read(walked)
    idle = idle_rest(walked, tmp_path / "idle.glb", len(doc["animations"]) - 1, 0.5)
    wrong, share = _scrambled_score(idle, tmp_path)
    assert wrong == [] and share >= 0.95, (wrong, share)


# ------------------------------------------------------------------ layouts of public rigs
RIGS_FIX = ROOT / "fixtures" / "rigs"


def test_target_without_buffers(tmp_path):
    """A VRM 1.0 holding bones only (no ``buffers``): the retarget writes the file's first
    buffer once, every new accessor in it (it crashed on the second accessor)."""
    tgt = RIGS_FIX / "basic_armature_vrm1.vrm"
    assert "buffers" not in read(tgt)[0]
    m = measure(BVH / "cmu_walk.bvh", tgt, tmp_path)
    holds(m)
    doc, binary = read(m["out"])
    assert len(doc["buffers"]) == 1 and doc["buffers"][0]["byteLength"] == len(binary)
    assert {v["buffer"] for v in doc["bufferViews"]} == {0}


def test_bvh_channels_keying_the_whole_translation(tmp_path):
    """Every joint with 6 channels whose positions hold its OFFSET (milad.bvh): the channels
    are the translation, not added to the OFFSET (the bones would double, the hips fly)."""
    text = (
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 6 Xposition "
        "Yposition Zposition Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n"
        " }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n"
        "0 91 0 0 0 0 0 10 0 90 0 0\n1 92 0 0 0 0 0 10 0 90 0 0\n"
    )
    small = tmp_path / "whole.bvh"
    small.write_text(text)
    asset = skelcli.load(small)
    w = asset.scene_hierarchy().world(np.array([0.0, 0.1]), 0)[:, :, :3, 3]
    names = [str(asset.graph.names[int(n)]) for n in asset.scene_hierarchy().nodes]
    np.testing.assert_allclose(w[:, names.index("Hips")], [[0, 91, 0], [1, 92, 0]], atol=1e-5)
    np.testing.assert_allclose(w[:, names.index("Spine")], [[0, 101, 0], [1, 102, 0]], atol=1e-5)
    holds(measure(BVH / "milad_6ch.bvh", VRM, tmp_path))


def test_bvh_zero_pose_lying_along_x(variants, tmp_path):
    """Every joint's axes turned 90° (Maya joint orients: the zero pose lies along X, the
    world motion is the CMU walk's to 1e-6): still a humanoid, measured at its first frame,
    and the target moves as it does from the CMU walk itself."""
    from rigvariants import joint_oriented_bvh
    from test_bvh_input import numpy_fk

    src = joint_oriented_bvh(BVH / "cmu_walk.bvh", tmp_path / "oriented.bvh")
    np.testing.assert_allclose(numpy_fk(src)[1], numpy_fk(BVH / "cmu_walk.bvh")[1], atol=1e-4)
    h = humanoid(skelcli.load(src), auto=True)
    assert h.not_humanoid is None and not h.missing_required
    for tgt in (VRM, variants["apose0"]):
        m = measure(src, tgt, tmp_path)
        holds(m)
        assert "zero pose is not standing, its first frame is" in m["stderr"]
        base = measure(BVH / "cmu_walk.bvh", tgt, tmp_path / "..")
        for seg, v in m["segments"].items():
            assert abs(v - base["segments"][seg]) < 1.0, seg


def test_rest_legs_turned_a_few_degrees(tmp_path):
    """A rig resting turned 5° (an idle rest's hips): its frame is its legs' yaw, not the
    nearest world axis (snapping it turned the whole motion 5° off)."""
    for src in ("cmu_walk.bvh", "cmu_max_131_03.bvh"):
        base = measure(BVH / src, VRM, tmp_path)
        for deg in (5, -7):
            m = measure(BVH / src, turned(VRM, tmp_path / f"yaw{deg}.vrm", deg), tmp_path)
            holds(m)  # snapped to +Z the walk's median was 1.3° (5°) and 1.9° (-7°)
            assert abs(m["median"] - base["median"]) < 0.05 and abs(m["p90"] - base["p90"]) < 0.1


def test_legs_hanging_from_a_root_at_the_floor(tmp_path):
    """Quaternius' rig: the thighs hang from ``Root`` at the floor, the spine from its ``Hips``
    child; hands named ``Fist``. Hips height and translation are taken at the thighs' level:
    the target neither floats (it rose by 10 heights: the hips height read 0) nor sinks."""
    tgt = RIGS_FIX / "Character_HumanoidRig.glb"
    h = humanoid(skelcli.load(tgt), auto=True)
    assert not h.missing_required and h.bones["leftHand"].name == "Fist.L"
    assert h.bones["hips"].name == "Root"
    for src in ("cmu_walk.bvh", "arena_louise.bvh"):
        holds(measure(BVH / src, tgt, tmp_path))
