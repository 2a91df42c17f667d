"""Issue 27's rules, hand-computed on generated files: one finding per root cause (a whole
skeleton turned, a broken humanoid map), Draco-quantised weights, joints used with zero weight,
sampler accessors in strided views."""

from __future__ import annotations

import importlib.util
import json
import math

import numpy as np
import pytest
from conftest import FIXTURES

from skelcli.commands.check.lint import lint_file
from skelcli.file.draco import grid_step

LINT = FIXTURES / "lint"
PUBLIC = FIXTURES / "public"


def _build():
    spec = importlib.util.spec_from_file_location("lint_build", LINT / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


B = _build()


def lint_rig(tmp_path, mutate, name="rig") -> dict[str, list]:
    r = B.Rig()
    mutate(r)
    p = tmp_path / f"{name}.gltf"
    p.write_text(json.dumps(r.finish()))
    out: dict[str, list] = {}
    for f in lint_file(str(p)):
        out.setdefault(f.code, []).append(f)
    return out


# ------------------------------------------------------------------ one root cause
def _turned(deg: float):
    """The lint fixtures' T-pose avatar, its hips turned ``deg`` about +X (pitched forward)."""

    def mutate(r):
        hips = B.avatar(r)["hips"]
        a = math.radians(deg) / 2
        r.json["nodes"][hips]["rotation"] = [math.sin(a), 0.0, 0.0, math.cos(a)]

    return mutate


def test_whole_skeleton_rotation_is_said_once(tmp_path):
    """Pitched 40° about +X at the hips, every torso, leg and arm-chain angle of the T-pose is
    off by the same rotation: one SK723 at the hips (torso 40° from upright: hips→spine turned
    by exactly 40°), naming the rotation and what it explains, and no other T-pose finding."""
    got = lint_rig(tmp_path, _turned(40.0))
    tpose = {c: fs for c, fs in got.items() if c in ("SK720", "SK721", "SK722", "SK723", "SK724")}
    assert list(tpose) == ["SK723"] and len(tpose["SK723"]) == 1
    f = tpose["SK723"][0]
    assert f.pointer == "/extensions/VRMC_vrm/humanoid/humanBones/hips"
    assert f.message.startswith("bone hips points 40° away from straight up")
    assert "the whole skeleton is turned 40° from upright and facing +Z" in f.message
    # explained, by hand: the 3 other torso segments, both legs' 2 segments (SK722 ×4), the
    # facing (40° off +Z), both palms (40° off −Y), the feet lifted off Y = 0 by the pitch about
    # the hips (SK721); the arms lie along ±X, the pitch's own axis: not off at all
    assert (
        "also explains 11 more T-pose findings (SK720, SK721, SK722 ×4, SK723 ×3, SK725 ×2)"
        in f.message
    )


def test_a_local_defect_is_not_folded_into_a_rotation(tmp_path):
    """Only the left lower arm bent down (the SK724 fixture): no rotation explains it, it stays."""
    got = lint_rig(tmp_path, B.M["SK724"][0])
    assert [f.message.split(";")[0] for f in got["SK724"]] == [
        "bone leftUpperArm points 33.7° away from the horizontal ±X axis (T-pose)"
    ]
    assert "whole skeleton" not in got["SK724"][0].message


def test_small_whole_rotation_below_the_limits_says_nothing(tmp_path):
    assert not {c for c in lint_rig(tmp_path, _turned(4.0)) if c.startswith("SK72")}


def test_broken_map_is_one_sk706(tmp_path):
    """Every required bone missing (the VRM add-on's broken map): one error naming all 15."""
    (f,) = [
        x
        for x in lint_file(str(PUBLIC / "VRM-Addon-for-Blender/human_bone.vrm"))
        if x.code == "SK706"
    ]
    assert f.message.startswith("required humanoid bones hips, spine, head, leftUpperLeg")
    assert f.message.count(",") == 14 and f.severity == "error"


def test_tilted_vrm_from_the_add_on_is_one_warning():
    """The add-on's armature_transform.vrm (the armature object turned): 14 warnings before,
    one now, with the 13 it explains named."""
    found = lint_file(str(PUBLIC / "VRM-Addon-for-Blender/armature_transform.vrm"))
    warn = [f for f in found if f.severity != "info"]
    assert [f.code for f in warn] == ["SK723"]
    assert "also explains 13 more T-pose findings" in warn[0].message


# ------------------------------------------------------------------ Draco weights
@pytest.mark.parametrize("bits", [8, 11, 12, 14])
def test_draco_grid_step_is_the_quantisation_step(bits):
    """Values Draco's quantizer would decode: min + k · range / (2^bits − 1), in float32, for
    integer k, one range for all components (the largest span): the step comes back."""
    rng = np.random.default_rng(bits)
    top = 2**bits - 1
    lo, span = np.array([0.3, 0.0, 0.0, 0.0]), 0.7
    k = rng.integers(0, top + 1, size=(500, 4))
    k[0], k[1] = 0, [0, 0, top, 0]  # the minima and the largest span are the data's own
    v = (lo + k * (span / top)).astype(np.float32)
    assert grid_step(v) == pytest.approx(span / top, rel=1e-5)


def test_draco_grid_step_of_unquantised_values_is_zero():
    rng = np.random.default_rng(1)
    assert grid_step(rng.random((200, 4)).astype(np.float32)) == 0.0
    assert grid_step(np.ones((5, 4))) == 0.0  # no span


def test_draco_weights_within_their_step_are_no_sk503():
    """Fox.draco.glb: 12-bit weights whose sums are off by up to 1.2e-4 (one step, 1/4095):
    not SK503; its decoded twin, the same numbers as plain floats, is (float32 could hold them
    within 2e-7 of 1)."""
    packed = FIXTURES / "compressed" / "models" / "Fox.draco.glb"
    twin = packed.with_name("Fox.draco.twin.glb")
    pytest.importorskip("DracoPy")
    assert not [f for f in lint_file(str(packed)) if f.code == "SK503"]
    (f,) = [f for f in lint_file(str(twin)) if f.code == "SK503"]
    off = abs(float(f.message.split("sum to ")[1].split()[0]) - 1.0)
    assert 1e-5 < off <= 2 * (1 / 4095) * 1.001  # within 4 components × half a step


# ------------------------------------------------------------------ SK503: the validator's test
@pytest.mark.parametrize("off,reported", [(3e-7, False), (1.2e-6, True), (0.25, True)])
def test_float_weights_as_the_validator_sums_them(tmp_path, off, reported):
    """Three weights (0.5, 0.25, 0.25 + off): the float32 sum is off by ~off; the validator
    allows 2e-7 per weight summed (6e-7 here)."""
    got = lint_rig(
        tmp_path, lambda r: r.weights.__setitem__(2, [0.5, 0.25, 0.25 + off, 0.0]), f"w{off}"
    )
    assert ("SK503" in got) == reported


# ------------------------------------------------------------------ SK506
def test_zero_weight_joints_counted_once_per_primitive(tmp_path):
    """Vertices 0 and 2 name joint 2 in a zero-weight slot, vertex 1 joint 1 twice there: one
    SK506 for 3 vertices, at the first (vertex 0, component 3); a zero weight on joint 0 is
    the spec's own advice (unused joints SHOULD be 0) and not counted."""

    def mutate(r):
        r.joints[:] = [[0, 1, 2, 2], [0, 1, 1, 1], [0, 1, 2, 2]]
        r.weights[:] = [[0.5, 0.25, 0.25, 0.0], [0.5, 0.5, 0.0, 0.0], [0.5, 0.25, 0.25, 0.0]]

    (f,) = lint_rig(tmp_path, mutate)["SK506"]
    assert f.pointer == "/meshes/0/primitives/0/attributes/JOINTS_0"
    assert f.message == (
        "3 vertices use a non-zero joint index with zero weight "
        "(first: vertex 0, component 3, joint 2)"
    )
    assert f.severity == "info" and f.gltf_validator == "ACCESSOR_JOINTS_USED_ZERO_WEIGHT"


# ------------------------------------------------------------------ SK611
def test_sampler_bytestride_once_per_view(tmp_path):
    """Two samplers' inputs and one output in one strided view: one SK611 at the first
    reference, counting the other two; another strided view is its own finding."""

    def mutate(r):
        t = r.accessor([0.0, 0.5, 1.0], "SCALAR", view={"byteStride": 4})
        r.json["accessors"].append(dict(r.json["accessors"][t]))  # a second accessor, same view
        t2 = len(r.json["accessors"]) - 1
        q = r.accessor(r.anim_rot, "VEC4", view={"byteStride": 16})
        s = r.accessor([[0.0, 1.0, 0.0]] * 3, "VEC3")
        r.json["animations"] = [
            {
                "samplers": [{"input": t, "output": q}, {"input": t2, "output": s}],
                "channels": [
                    {"sampler": 0, "target": {"node": 2, "path": "rotation"}},
                    {"sampler": 1, "target": {"node": 3, "path": "translation"}},
                ],
            }
        ]

    got = lint_rig(tmp_path, mutate)["SK611"]
    assert [(f.pointer, f.message) for f in got] == [
        (
            "/animations/0/samplers/0/input",
            "animation 0 sampler 0 input accessor 0: bufferView 0 defines byteStride 4 "
            "(and 1 more sampler accessor in it)",
        ),
        (
            "/animations/0/samplers/0/output",
            "animation 0 sampler 0 output accessor 2: bufferView 1 defines byteStride 16",
        ),
    ]
