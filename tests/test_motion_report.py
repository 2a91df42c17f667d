"""`skelcli motion`: every measure equals an independent computation (pygltflib, Appendix C
sampling per time, recursive FK, the definitions written out in tests/motion_ref.py) on real
clips and on copies with planted defects; the command line and its JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import FIXTURES, SHARED
from motion_ref import Planted, Ref, measures

import skelcli
from skelcli.cli import cli
from skelcli.commands.motion.report import motion_report

SOLDIER = FIXTURES / "models" / "Soldier" / "Soldier.gltf"
CESIUM = FIXTURES / "models" / "CesiumMan" / "CesiumMan.gltf"
FOX = FIXTURES / "models" / "Fox" / "Fox.gltf"
FIGURE = FIXTURES / "models" / "RiggedFigure" / "RiggedFigure.gltf"
VRMA = SHARED / "corpus" / "vrm" / "test.vrma"
FPS = 30.0


def _close(a: float, b: float, what: str, rel: float = 1e-6, abs_: float = 1e-9) -> None:
    assert abs(a - b) <= abs_ + rel * abs(b), f"{what}: skelcli {a!r} vs reference {b!r}"


def _compare(path, fps: float = FPS, animations=None) -> list:
    """Each clip of ``path``: the report against the reference, measure by measure."""
    rep = motion_report(skelcli.load(path), fps=fps, animations=animations)
    ref = Ref(path)
    head = int(rep.rig.nodes[rep.head]) if rep.head is not None else None
    out = []
    for c in rep.clips:
        feet = {s: f.nodes for s, f in c.feet.items()}
        want = measures(ref, c.index, rep.joints, head, feet, c.root_node, rep.bones, fps)
        _close(rep.height, want["height"], "H")
        assert len(c.times) == want["frames"]
        for key, got in (
            ("seam_rotation", c.seam_rotation),
            ("seam_position", c.seam_position),
            ("travel", c.travel),
            ("drift", c.drift),
            ("speed", c.speed),
            ("stretch", c.stretch),
        ):
            _close(got, want[key], f"{path.name} clip {c.index} {key}", abs_=1e-7)
        # a third difference × fps³ magnifies the last bits of sampling and FK (slerp's
        # arithmetic, matmul order): the two agree to 1e-4 of the value
        _close(c.jitter, want["jitter"], f"{path.name} clip {c.index} jitter", rel=1e-4)
        for side, f in c.feet.items():
            w = want["feet"][side]
            for key, got in (
                ("contact", f.contact),
                ("skate", f.skate),
                ("penetration", f.penetration),
                ("float", f.float_),
            ):
                _close(got, w[key], f"{path.name} clip {c.index} {side} {key}", abs_=1e-7)
        out.append((c, want))
    return out


# ------------------------------------------------------------------ real clips
def test_soldier_feet_hips_and_head_come_from_the_mixamo_names():
    rep = motion_report(skelcli.load(SOLDIER), fps=FPS, animations=["Walk"])
    c = rep.clips[0]
    assert rep.humanoid == "auto"
    assert c.feet["left"].names == ["mixamorig:LeftFoot", "mixamorig:LeftToeBase"]
    assert c.feet["right"].names == ["mixamorig:RightFoot", "mixamorig:RightToeBase"]
    assert c.root_name == "mixamorig:Hips"
    assert rep.rig.names[rep.head] == "mixamorig:Head"
    names = rep.rig.names
    flat = {int(n): k for k, n in enumerate(rep.rig.nodes)}
    pairs = {(names[flat[b]], names[flat[p]]) for b, p in rep.bones}
    assert ("mixamorig:LeftLeg", "mixamorig:LeftUpLeg") in pairs
    assert ("mixamorig:Head", "mixamorig:Neck") in pairs
    assert not any(b == "mixamorig:Hips" for b, _ in pairs)  # hips excluded


@pytest.mark.parametrize("path", [SOLDIER, CESIUM, FIGURE], ids=lambda p: p.stem)
def test_measures_equal_the_reference_on_real_clips(path):
    _compare(path)


def test_fox_walk_and_run_equal_the_reference():
    _compare(FOX, animations=["Walk", "Run"])


def test_vrma_clip_equals_the_reference(tmp_path):
    if not VRMA.exists():
        pytest.skip(f"{VRMA} is absent (the shared corpus is not beside this checkout)")
    copy = tmp_path / "test.glb"  # pygltflib reads a GLB by its extension
    copy.write_bytes(VRMA.read_bytes())
    ((c, _),) = _compare(copy)
    assert set(c.feet) == {"left", "right"} and c.feet["left"].names == ["leftFoot", "leftToes"]


def test_the_mixamo_walk_lacks_its_closing_key():
    # three.js' Soldier Walk ends one key (1/24 s) before its first pose comes round again
    rep = motion_report(skelcli.load(SOLDIER), fps=FPS, animations=["Walk", "Idle"])
    walk, idle = rep.clips
    assert walk.seam_rotation > 2 and walk.closing_step == pytest.approx(1 / 24, rel=1e-5)
    assert idle.seam_rotation < 0.1 and idle.closing_step is None


# ------------------------------------------------------------------ planted defects
def _parent_linear(ref: Ref, node: int) -> np.ndarray:
    """The 3×3 world linear map of ``node``'s parent at rest (world deltas to local ones)."""
    p = ref.r.parent.get(node)
    m = np.eye(4)
    while p is not None:
        m = ref.r.local(p) @ m
        p = ref.r.parent.get(p)
    return m[:3, :3]


def _shift_hips(src, dst, anim: int, hips: str, world_delta) -> None:
    """Add ``world_delta(t)`` (K, 3) to the hips' translation keys, in world space."""
    pl = Planted(src)
    node = pl.node(hips)
    times, vals, acc = pl.channel(anim, node, "translation")
    inv = np.linalg.inv(_parent_linear(Ref(src), node))
    pl.write_values(acc, vals + world_delta(times) @ inv.T)
    pl.save(dst)


def test_planted_seam_ramp_is_measured(tmp_path):
    pl = Planted(FOX)
    node = pl.node("b_LeftUpperArm_09")
    walk = 1
    _times, q, acc = pl.channel(walk, node, "rotation")
    base = motion_report(skelcli.load(FOX), fps=FPS, animations=[walk]).clips[0]
    # the last four keys turn progressively further, 12° at the last
    for k, key in enumerate(range(len(q) - 4, len(q))):
        a = np.radians(12.0) * (k + 1) / 4
        r = np.array([np.sin(a / 2), 0, 0, np.cos(a / 2)])
        x1, y1, z1, w1 = r
        x2, y2, z2, w2 = q[key]
        q[key] = [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    pl.write_values(acc, q)
    out = pl.save(tmp_path / "seam.gltf")
    ((c, _),) = _compare(out, animations=[walk])
    assert base.seam_rotation < 1e-3
    assert c.seam_rotation == pytest.approx(12.0, abs=0.05)
    assert c.closing_step is None  # a ramp, not a missing closing key


def test_planted_hips_drift_is_measured(tmp_path):
    rep = motion_report(skelcli.load(FOX), fps=FPS, animations=["Walk"])
    H, c0 = rep.height, rep.clips[0]
    span = c0.duration
    out = tmp_path / "drift.gltf"
    _shift_hips(FOX, out, 1, "b_Hip_01", lambda t: np.outer(t / span, [0.2 * H, 0, 0]))
    ((c, _),) = _compare(out, animations=["Walk"])
    assert c0.drift < 0.05 < c.drift
    assert c.travel == pytest.approx(0.2, abs=0.01)


def test_planted_hips_through_the_floor_is_measured(tmp_path):
    rep = motion_report(skelcli.load(SOLDIER), fps=FPS, animations=["Idle"])
    H, c0 = rep.height, rep.clips[0]
    out = tmp_path / "sunk.gltf"
    _shift_hips(
        SOLDIER, out, 0, "mixamorig:Hips", lambda t: np.outer(np.ones_like(t), [0, -0.1 * H, 0])
    )
    ((c, _),) = _compare(out, animations=["Idle"])
    for side in ("left", "right"):
        assert c0.feet[side].penetration < 0.01
        assert c.feet[side].penetration == pytest.approx(0.1 + c0.feet[side].penetration, abs=0.005)


def test_planted_shin_stretch_is_measured(tmp_path):
    pl = Planted(SOLDIER)
    node = pl.node("mixamorig:LeftFoot")  # its translation is the shin's length
    _times, t, acc = pl.channel(3, node, "translation")
    pl.write_values(acc, t * 1.1)
    out = pl.save(tmp_path / "shin.gltf")
    ((c, _),) = _compare(out, animations=["Walk"])
    assert c.stretch == pytest.approx(0.1, abs=1e-3) and c.stretch_joint == "mixamorig:LeftFoot"


def _planted_walk(tmp_path, fraction: float):
    """The in-place Soldier walk given root motion: ``fraction`` of the speed at which its planted
    feet slide backwards (1: the feet stay planted)."""
    rep = motion_report(skelcli.load(SOLDIER), fps=FPS, animations=["Walk"])
    c = rep.clips[0]
    ref = Ref(SOLDIER)
    p = ref.positions(c.feet["left"].nodes[:1] + c.feet["right"].nodes[:1], 3, c.times)
    v = []
    for k, side in enumerate(("left", "right")):
        h = c.feet[side].height
        steps = np.flatnonzero((h[1:] < 0.01) & (h[:-1] < 0.01))  # flat on the floor
        v.append((p[steps + 1, k] - p[steps, k]) / (1.0 / FPS))
    slide = np.median(np.concatenate(v), axis=0)
    slide[1] = 0.0
    out = tmp_path / f"walk_{fraction}.gltf"
    _shift_hips(SOLDIER, out, 3, "mixamorig:Hips", lambda t: -fraction * np.outer(t - t[0], slide))
    return out, float(np.linalg.norm(slide)) / rep.height


def test_root_motion_walk_plants_its_feet_and_half_travel_slides(tmp_path):
    planted, speed = _planted_walk(tmp_path, 1.0)
    half, _ = _planted_walk(tmp_path, 0.5)
    ((full, _),) = _compare(planted, animations=["Walk"])
    ((slid, _),) = _compare(half, animations=["Walk"])
    assert full.speed == pytest.approx(speed, rel=0.05)
    assert slid.speed == pytest.approx(speed / 2, rel=0.05)
    # planted, the feet skate only where a swinging foot passes within 0.03 H of the floor
    # (the first and last steps of each contact); at half the travel they slide all stance long
    for side in ("left", "right"):
        assert full.feet[side].skate < 0.4 * full.feet[side].contact
        assert slid.feet[side].skate > 0.7 * slid.feet[side].contact


# ------------------------------------------------------------------ the command line
def test_json_schema_is_the_issues():
    r = CliRunner().invoke(cli, ["motion", str(SOLDIER), "-a", "Walk", "-a", "0", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert {"model", "height", "humanoid", "clips"} <= set(doc)
    assert [c["name"] for c in doc["clips"]] == ["Walk", "Idle"]
    c = doc["clips"][0]
    assert set(c) == {
        "index",
        "name",
        "duration",
        "seam",
        "root",
        "feet",
        "stretch",
        "jitter",
        "contract",
    }
    assert set(c["seam"]) == {"rotation", "position", "joint"}
    assert {"node", "travel", "speed", "drift"} <= set(c["root"])
    assert set(c["feet"]) == {"left", "right"}
    assert set(c["feet"]["left"]) >= {"node", "contact", "skate", "penetration", "float"}
    assert set(c["stretch"]) == {"max", "joint"} and set(c["jitter"]) == {"max", "joint"}
    assert c["contract"] is None
    rep = motion_report(skelcli.load(SOLDIER), animations=["Walk"]).clips[0]
    assert c["seam"]["rotation"] == pytest.approx(rep.seam_rotation, rel=1e-5)
    assert c["feet"]["left"]["skate"] == pytest.approx(rep.feet["left"].skate, rel=1e-5)
    assert c["root"]["node"] == rep.root_node


def test_text_report_names_every_clip_and_the_metres():
    r = CliRunner().invoke(cli, ["motion", str(FOX), "--fps", "30"])
    assert r.exit_code == 0, r.output
    for name in ("'Survey'", "'Walk'", "'Run'"):
        assert name in r.output
    assert "H/s" in r.output and " m)" in r.output and "penetration" in r.output


def test_unknown_clip_is_a_one_line_error():
    r = CliRunner().invoke(cli, ["motion", str(FOX), "-a", "Wlk"])
    assert r.exit_code == 2
    assert r.output.strip().count("\n") == 0 and "'Walk'" in r.output


def test_help_has_examples():
    r = CliRunner().invoke(cli, ["motion", "--help"])
    assert r.exit_code == 0 and "Examples:" in r.output and "skelcli motion" in r.output


def test_cmu_mocap_walk_from_bvh_plants_its_feet():
    """A real root-motion mocap walk (CMU, BVH): its zero pose holds the hips at the origin, so the
    floor is where the clip's first frame stands; the feet then touch it and barely slide."""
    bvh = FIXTURES / "bvh" / "cmu_walk.bvh"
    if not bvh.exists():
        pytest.skip(f"{bvh} is absent")
    rep = motion_report(skelcli.load(bvh))
    c = rep.clips[0]
    assert rep.unit is None and rep.humanoid == "auto"  # BVH has no unit: H and H/s only
    assert c.feet["left"].names == ["LeftFoot", "LeftToeBase"] and c.root_name == "Hips"
    assert c.speed > 0.5  # it walks forward
    for f in c.feet.values():
        assert f.contact > 0.5 and f.skate < 0.5 * f.contact
        assert f.float_ == 0 and f.penetration < 0.05
    text = CliRunner().invoke(cli, ["motion", str(bvh)]).output
    assert " units (rest height)" in text and " m)" not in text
