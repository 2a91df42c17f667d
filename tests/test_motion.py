"""What counts as motion (`tree --animation`, `tree --json`, `info`'s "joints moved"): float32
wobble of baked rest values does not, motion above the thresholds does; hand-computed cases at
the thresholds, and the production corpus computed independently (pygltflib)."""

from __future__ import annotations

import importlib.util
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import REPO, SHARED

from skelcli.cli import cli
from skelcli.model.animation import MOVE_ROTATION, MOVE_SCALE, MOVE_TRANSLATION, Sampler, moved

_spec = importlib.util.spec_from_file_location(
    "lint_build", REPO / "fixtures" / "lint" / "build.py"
)
B = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(B)
PRODUCTION = SHARED / "corpus" / "production"
T = np.array([0.0, 1.0])


def linear(*keys) -> Sampler:
    return Sampler(
        T[: len(keys)] if len(keys) <= 2 else np.arange(len(keys), dtype=float),
        np.array(keys, dtype=np.float64),
    )


def quat(axis, angle: float) -> list[float]:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return [*(a * math.sin(angle / 2)), math.cos(angle / 2)]


# ------------------------------------------------------------------ the test per path, by hand
def test_translation_within_the_threshold_is_static_just_above_moved():
    rest, ext = np.array([0.0, 1.0, 0.0]), 2.0
    tol = MOVE_TRANSLATION * ext  # 2e-4 units
    d = np.array([0.6, 0.0, 0.8])  # a unit direction
    assert not moved(
        linear(rest + 0.99 * tol * d, rest - 0.99 * tol * d, rest), "translation", rest, ext
    )
    assert moved(linear(rest, rest + 1.01 * tol * d), "translation", rest, ext)
    # the same wobble on a skeleton ten times larger is noise, on one ten times smaller motion
    assert not moved(linear(rest, rest + 5 * tol * d), "translation", rest, 10 * ext)
    assert moved(linear(rest, rest + 0.5 * tol * d), "translation", rest, ext / 10)


def test_constant_keys_away_from_rest_moved():
    rest = np.array([0.0, 1.0, 0.0])
    k = rest + np.array(
        [0.0, 3e-4, 0.0]
    )  # 1.5 x the threshold on an extent of 2, every key the same
    assert moved(linear(k, k, k), "translation", rest, 2.0)
    q = quat([1, 0, 0], 2 * MOVE_ROTATION)
    assert moved(linear(q, q), "rotation", np.array([0.0, 0.0, 0.0, 1.0]), 2.0)
    assert moved(linear([1.0, 1.0, 1.0 + 2 * MOVE_SCALE]), "scale", np.ones(3), 2.0)


def test_rotation_by_angle_either_sign():
    rest = np.array(quat([0, 1, 0], 0.7))

    def at(angle, sign=1.0):
        # rest turned by ``angle`` about another axis (a quaternion product), either sign
        a = np.array(quat([1, 2, 3], angle))
        x1, y1, z1, w1 = a
        x2, y2, z2, w2 = rest
        return sign * np.array(
            [
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            ]
        )

    assert not moved(linear(at(0.99 * MOVE_ROTATION), at(0.0, -1.0)), "rotation", rest)
    assert not moved(linear(at(0.99 * MOVE_ROTATION, -1.0)), "rotation", rest)
    assert moved(linear(rest, at(1.01 * MOVE_ROTATION, -1.0)), "rotation", rest)
    # a key slightly off unit length is the same rotation (its length is SK601's business)
    assert not moved(linear(1.0003 * rest, rest), "rotation", rest)


def test_scale_by_ratio():
    rest = np.array(
        [1.0000158, 1.0000158, 1.0000158]
    )  # the l-thigh, scale keys 1.0000147..57
    assert not moved(linear([1.0000147] * 3, [1.0000157] * 3), "scale", rest)
    assert not moved(linear(rest * (1 + 0.99 * MOVE_SCALE)), "scale", rest)
    assert moved(linear(rest, rest * [1, 1 + 1.01 * MOVE_SCALE, 1]), "scale", rest)
    small = np.full(3, 0.01)  # an armature scaled to centimetres: the ratio, not the difference
    assert moved(linear(small, small * (1 + 2 * MOVE_SCALE)), "scale", small)
    assert not moved(linear(small, small + 5e-7), "scale", small)


def test_far_from_the_origin_and_single_joint():
    far = np.array([1e4, 0.0, 0.0])  # float32 spacing at 1e4 is ~1e-3
    assert not moved(linear(far, far + np.array([9.8e-4, 0, 0])), "translation", far, 2.0)
    zero = np.zeros(3)  # a single joint: extent 0, measured against one unit
    assert not moved(linear(zero, [0.0, 0.9e-4, 0.0]), "translation", zero, 0.0)
    assert moved(linear(zero, [0.0, 1.1e-4, 0.0]), "translation", zero, 0.0)


def test_cubicspline_tangents_move_between_equal_keys():
    """Equal keys, out-tangent b on the first: the Hermite curve at u = 1/3 is v + td·(u³ − 2u² + u)·b
    = v + (4/27)·b for td = 1."""
    rest = np.array([0.0, 1.0, 0.0])

    def cubic(b):
        z = np.zeros(3)
        return Sampler(T.copy(), np.array([z, rest, [0.0, b, 0.0], z, rest, z]), "CUBICSPLINE")

    tol = MOVE_TRANSLATION * 2.0
    assert not moved(cubic(0.99 * tol * 27 / 4), "translation", rest, 2.0)
    assert moved(cubic(1.01 * tol * 27 / 4), "translation", rest, 2.0)


# ------------------------------------------------------------------ one function for tree and info
def wobbly_rig(tmp_path: Path) -> str:
    """The lint rig (joints at y = 0, 1, 2: extent 2) with a clip that really turns mid and moves
    tip's translation to a constant 3e-4 off its rest value, plus float32-sized wobble everywhere
    else: mid's translation 5e-5 off rest, its scale 1 + 5e-5, root's rotation by 5e-5 rad."""
    r = B.Rig()
    ty = lambda d: [[0.0, 1.0 + d, 0.0]] * 1  # noqa: E731
    B.anim(
        r,
        [
            ([0.0, 1.0], [B.qz(0), B.qz(30)], "VEC4", "LINEAR"),
            ([0.0, 1.0], ty(0.0) + ty(5e-5), "VEC3", "LINEAR"),
            ([0.0, 1.0], [[1.0, 1.0, 1.0], [1.0, 1.0 + 5e-5, 1.0]], "VEC3", "LINEAR"),
            ([0.0, 1.0], [quat([1, 0, 0], 5e-5), [0.0, 0.0, 0.0, 1.0]], "VEC4", "LINEAR"),
            ([0.0, 1.0], ty(3e-4) + ty(3e-4), "VEC3", "STEP"),
        ],
        [
            (0, 2, "rotation"),
            (1, 2, "translation"),
            (2, 2, "scale"),
            (3, 1, "rotation"),
            (4, 3, "translation"),
        ],
    )
    p = tmp_path / "wobbly.gltf"
    p.write_text(json.dumps(r.finish()))
    return str(p)


def test_tree_text_json_and_info_agree(tmp_path):
    p = wobbly_rig(tmp_path)
    run = lambda *a: CliRunner().invoke(cli, list(a))  # noqa: E731
    doc = json.loads(run("tree", p, "--json", "--animation", "clip").output)
    nodes = {n["name"]: (n["animated"], n["kind"]) for n in doc["hierarchies"][0]["nodes"]}
    assert nodes == {
        "root": ([], None),
        "mid": (["rotation"], "revolute"),
        "tip": (["translation"], "prismatic"),
    }
    text = run("tree", p, "--animation", "clip").output
    assert "mid  #1 node 2  <revolute>" in text and "tip  #2 node 3  <prismatic>" in text
    assert "root  #0 node 1\n" in text
    (anim,) = json.loads(run("info", p, "--json").output)["animations"]
    assert anim["joints_moved"] == ["mid", "tip"]


def test_scene_tree_measures_against_the_scene(tmp_path):
    p = wobbly_rig(tmp_path)
    doc = json.loads(
        CliRunner().invoke(cli, ["tree", p, "--scene", "--json", "--animation", "0"]).output
    )
    kinds = {n["name"]: n["kind"] for n in doc["hierarchies"][0]["nodes"]}
    assert kinds == {"body": None, "root": None, "mid": "revolute", "tip": "prismatic"}


# ------------------------------------------------------------------ the production corpus, independently
def _glb(path: Path) -> tuple[dict, bytes]:
    """The JSON and BIN chunks of a GLB, read by hand (not by skelcli: an independent reading;
    pygltflib takes seconds on the robot)."""
    data = path.read_bytes()
    magic, _, _ = struct.unpack_from("<4sII", data)
    assert magic == b"glTF"
    n, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    doc = json.loads(data[20 : 20 + n])
    m, kind = struct.unpack_from("<I4s", data, 20 + n)
    assert kind == b"BIN\0"
    return doc, data[28 + n : 28 + n + m]


def _rest(node: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    assert "matrix" not in node  # none in the production files
    return (
        np.array(node.get("translation", [0.0, 0.0, 0.0])),
        np.array(node.get("rotation", [0.0, 0.0, 0.0, 1.0])),
        np.array(node.get("scale", [1.0, 1.0, 1.0])),
    )


def _accessor(doc: dict, blob: bytes, i: int) -> np.ndarray:
    acc = doc["accessors"][i]
    view = doc["bufferViews"][acc["bufferView"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
    assert acc["componentType"] == 5126 and not view.get("byteStride")
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    return (
        np.frombuffer(blob, "<f4", acc["count"] * width, start)
        .reshape(acc["count"], width)
        .astype(np.float64)
    )


def _production() -> list[Path]:
    files = sorted(PRODUCTION.glob("*/*.glb")) if PRODUCTION.is_dir() else []
    if not files:
        pytest.skip(
            f"{PRODUCTION} is absent (the shared production corpus is not beside this checkout)"
        )
    return files


@pytest.mark.parametrize("name", ["GodotPlatformerPlayer", "RaylibRobot", "Buntective"])
def test_production_joints_a_clip_only_rotates_are_rotation_only(name):
    """Read by hand, not by skelcli: the keys of every channel against the node's rest value; the
    size from the inverse bind matrices (the joints' bind positions, = rest in these clean
    files). A path is noise when it stays within 2e-5 of it (translation: of the size; rotation:
    angle in rad; scale: ratio), motion from 1e-3: nothing in these files falls between, and
    the test asserts on both sides."""
    files = [p for p in _production() if p.parent.name == name]
    if not files:
        pytest.skip(f"{PRODUCTION / name} is absent")
    (path,) = files
    g, blob = _glb(path)
    (skin,) = g["skins"]
    ibm = _accessor(g, blob, skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
    bind = np.linalg.inv(ibm)[:, :3, 3]
    size = float((bind.max(axis=0) - bind.min(axis=0)).max())
    joints = set(skin["joints"])
    names = [n.get("name", "") for n in g["nodes"]]
    checked = rotation_only = 0
    infos = json.loads(CliRunner().invoke(cli, ["info", str(path), "--json"]).output)["animations"]
    for a, anim in enumerate(g["animations"]):
        paths: dict[int, dict[str, float]] = {}
        for ch in anim["channels"]:
            smp = anim["samplers"][ch["sampler"]]
            keys = _accessor(g, blob, smp["output"])
            if smp.get("interpolation") == "CUBICSPLINE":
                keys = keys[1::3]
            node, what = ch["target"]["node"], ch["target"]["path"]
            t, r, s = _rest(g["nodes"][node])
            if what == "translation":
                dev = np.linalg.norm(keys - t, axis=1).max() / size
            elif what == "rotation":
                k = keys / np.linalg.norm(keys, axis=1, keepdims=True)
                dot = np.abs(k @ (r / np.linalg.norm(r))).min()
                dev = 2 * math.acos(min(1.0, dot))
            else:
                dev = (np.abs(keys - s) / np.abs(s)).max()
            paths.setdefault(node, {})[what] = dev
        doc = json.loads(
            CliRunner().invoke(cli, ["tree", str(path), "--json", "--animation", str(a)]).output
        )
        listed = {n["node"]: set(n["animated"]) for h in doc["hierarchies"] for n in h["nodes"]}
        moved_names = set(infos[a]["joints_moved"])
        for node, devs in paths.items():
            if node not in joints:
                continue
            assert all(d < 2e-5 or d > 1e-3 for d in devs.values()), (name, a, names[node], devs)
            want = {p for p, d in devs.items() if d > 1e-3}
            assert listed[node] == want, (name, a, names[node], devs, listed[node])
            assert (names[node] in moved_names) == bool(want), (name, a, names[node])
            checked += 1
            rotation_only += want == {"rotation"}
    assert checked and rotation_only  # the files do have joints their clips only rotate


def test_platformer_thigh_is_revolute():
    """The issue's example: l-thigh of the Godot platformer player, translation keys within 9e-7 of
    rest, scale keys 1.0000147..1.0000157 around 1.0000158: rotation only, in every clip."""
    files = [p for p in _production() if p.parent.name == "GodotPlatformerPlayer"]
    if not files:
        pytest.skip("the Godot platformer player is absent")
    out = CliRunner().invoke(cli, ["tree", str(files[0]), "--animation", "walk"]).output
    (line,) = [ln for ln in out.splitlines() if "l-thigh" in ln]
    assert line.endswith("<revolute>"), line
