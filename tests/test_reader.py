"""The one reader and the defects it fixed: each case against an independent
computation (tests/reference.py: pygltflib + recursive FK) or a hand-made file."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import FIXTURES, GEN
from gltfgen import rig, write_gltf
from reference import Reference

import skelcli
from skelcli.cli import cli
from skelcli.commands.check.lint import lint_file
from skelcli.errors import SkelcliError

FOX = FIXTURES / "models" / "Fox" / "Fox.gltf"
FIGURE = FIXTURES / "models" / "RiggedFigure" / "RiggedFigure.gltf"


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert "internal error" not in r.output + r.stderr and "Traceback" not in r.stderr
    return r


def fk_json(*args) -> tuple[list[int], np.ndarray, list]:
    r = run("fk", *args, "--format", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    nodes = [j["node"] for j in doc["frames"][0]["joints"]]
    mats = np.array([[j["matrix"] for j in f["joints"]] for f in doc["frames"]])
    return nodes, mats, [f["time"] for f in doc["frames"]]


def overridden_copy(tmp_path, src, overrides: dict[int, dict], drop_anim_nodes=True):
    """The model with the overrides written into its nodes (TRS or matrix) and the
    animation channels that drive those nodes removed: what a pose must compute."""
    doc = json.loads(src.read_text())
    for n, entry in overrides.items():
        node = doc["nodes"][n]
        if "matrix" in entry:
            for k in ("translation", "rotation", "scale"):
                node.pop(k, None)
            node["matrix"] = np.asarray(entry["matrix"], dtype=float).T.reshape(-1).tolist()
        else:
            if "matrix" in node:  # TRS overrides apply to the decomposed matrix
                from reference import decompose

                t, r, s = decompose(np.array(node.pop("matrix"), dtype=float).reshape(4, 4).T)
                node.update(translation=t, rotation=r, scale=s)
            node.update({k: list(map(float, v)) for k, v in entry.items()})
    if drop_anim_nodes:
        for a in doc.get("animations", []):
            a["channels"] = [
                c
                for c in a["channels"]
                if not (
                    c["target"].get("node") in overrides
                    and c["target"].get("path") in overrides[c["target"]["node"]]
                )
            ]
    out = tmp_path / src.name
    out.write_text(json.dumps(doc))
    return out


# ------------------------------------------------------------------ 1: pose by name
def test_pose_by_name_moves_that_joint_on_fox(tmp_path):
    """Fox: a name means the node with that name (the old loader moved b_Tail01_012)."""
    asset = skelcli.load(FOX)
    names = asset.graph.names
    hip = names.index("b_Hip_01")
    pose = tmp_path / "pose.json"
    pose.write_text(
        json.dumps(
            {
                "joints": {
                    "b_Hip_01": {"translation": [0, 0, 100]},
                    "b_RightFoot02_022": {"rotation": [0, 0.6, 0, 0.8]},
                }
            }
        )
    )
    foot = names.index("b_RightFoot02_022")
    nodes, mats, _ = fk_json(FOX, "--pose", pose)
    ref = Reference(
        str(
            overridden_copy(
                tmp_path,
                FOX,
                {hip: {"translation": [0, 0, 100]}, foot: {"rotation": [0, 0.6, 0, 0.8]}},
            )
        )
    )
    want = np.stack([ref.world(n) for n in nodes])
    np.testing.assert_allclose(mats[0], want, rtol=1e-9, atol=1e-9)
    assert not np.allclose(mats[0], fk_json(FOX)[1][0])  # the pose did move something


def test_pose_keyed_by_index_equals_by_name(tmp_path):
    asset = skelcli.load(FIGURE)
    sk = asset.skeleton(0)
    n = int(sk.nodes[3])
    by_name, by_index = tmp_path / "a.json", tmp_path / "b.json"
    entry = {"euler": [10, 20, 30], "order": "ZYX"}
    by_name.write_text(json.dumps({"joints": {sk.names[3]: entry}}))
    by_index.write_text(json.dumps({"joints": {str(n): entry}}))
    a, b = fk_json(FIGURE, "--pose", by_name)[1], fk_json(FIGURE, "--pose", by_index)[1]
    np.testing.assert_array_equal(a, b)
    api = sk.world(pose=[{n: entry}])
    np.testing.assert_allclose(api[0], a[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sk.world(pose={sk.names[3]: entry})[0], a[0], rtol=1e-12, atol=1e-12)


def test_pose_outside_the_hierarchy_is_refused(tmp_path):
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"joints": {"fox": {"translation": [0, 1, 0]}}}))  # the mesh node
    r = run("fk", FOX, "--pose", pose)
    assert r.exit_code == 2 and r.stderr.count("\n") == 1
    assert "/joints/fox: no joint named 'fox' in skin 0" in r.stderr
    mesh = skelcli.load(FOX).graph.names.index("fox")
    pose.write_text(json.dumps({"joints": {str(mesh): {"translation": [0, 1, 0]}}}))
    r = run("fk", FOX, "--pose", pose)
    assert r.exit_code == 2 and f"node {mesh} is not in skin 0" in r.stderr


def test_pose_on_an_animated_frame(tmp_path):
    """Pose over an animation: the override wins, the other channels still play."""
    src = FIGURE
    asset = skelcli.load(src)
    sk = asset.skeleton(0)
    n = int(sk.nodes[4])
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"joints": {sk.names[4]: {"rotation": [0.6, 0, 0, 0.8]}}}))
    nodes, mats, _times = fk_json(src, "--pose", pose, "-a", "0", "-t", "0.4")
    ref = Reference(str(overridden_copy(tmp_path, src, {n: {"rotation": [0.6, 0, 0, 0.8]}})))
    over = ref.sample(0, 0.4)
    want = np.stack([ref.world(i, over) for i in nodes])
    np.testing.assert_allclose(mats[0], want, rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ 2: frames and times
def test_two_pose_frames_at_one_time(tmp_path):
    poses = [{"joints": {"Mid": {"translation": [0, k + 1.0, 0]}}} for k in range(2)]
    p = tmp_path / "p.json"
    p.write_text(json.dumps(poses))
    chain = GEN / "chain.gltf"
    _, mats, times = fk_json(chain, "--pose", p, "-a", "0", "-t", "0.5")
    assert times == [0.5, 0.5]
    for k in range(2):
        q = tmp_path / f"q{k}.json"
        q.write_text(json.dumps(poses[k]))
        np.testing.assert_array_equal(
            mats[k], fk_json(chain, "--pose", q, "-a", "0", "-t", "0.5")[1][0]
        )
    _, mats3, times3 = fk_json(chain, "--pose", q, "-a", "0", "-t", "0.25,0.5,0.75")
    assert times3 == [0.25, 0.5, 0.75] and len(mats3) == 3
    r = run("fk", chain, "--pose", p, "-a", "0", "-t", "0.1,0.2,0.3")
    assert r.exit_code == 2 and "2 pose frames do not match 3 times" in r.stderr


# ------------------------------------------------------------------ 3: API poses validated
@pytest.mark.parametrize(
    "pose,message",
    [
        ([{3: {"rotaton": [0, 0, 0, 1]}}], "/0/3/rotaton: unknown key"),
        ([{999: {"rotation": [0, 0, 0, 1]}}], "/0/999: node 999 is not in skin 0"),
        ([{"nope": {}}], "/0/nope: no joint named 'nope' in skin 0"),
        ([{3: {"rotation": [0, 0, 1]}}], "/0/3/rotation: expected 4 finite numbers"),
        ([{3: {"euler": [0, 0], "order": "XYZ"}}], "/0/3/euler: expected 3 finite numbers"),
        ([{3: {"rotation": [0, 0, 0, 1], "euler": [1, 2, 3]}}], "give either rotation or euler"),
        ([], "a pose is a non-empty list"),
    ],
)
def test_api_pose_is_validated_like_a_file(pose, message):
    sk = skelcli.load(FIGURE).skeleton(0)
    with pytest.raises(SkelcliError) as e:
        sk.local(pose=pose)
    assert message in str(e.value)


def test_api_euler_equals_quaternion():
    sk = skelcli.load(FIGURE).skeleton(0)
    n = int(sk.nodes[2])
    half = np.radians(30) / 2
    a = sk.world(pose=[{n: {"euler": [0, 30, 0]}}])
    b = sk.world(pose=[{n: {"rotation": np.array([0, np.sin(half), 0, np.cos(half)])}}])
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------ 4: --select never hides unreadable
def test_select_does_not_hide_unreadable_files(tmp_path):
    fake = tmp_path / "fake.glb"
    fake.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    for args in (["--select", "SK2"], ["--ignore", "SK0"], ["--ignore", "ALL", "--select", "SK3"]):
        r = run("check", fake, *args)
        assert r.exit_code == 1 and "SK000" in r.stdout, args
    r = run("check", fake, "--ignore", "SK000")
    assert r.exit_code == 0 and "SK000" not in r.stdout
    bad = tmp_path / "bad.gltf"
    bad.write_text('{"asset": {"version": "2.0"}, "nodes": [')
    cfg = tmp_path / "pyproject.toml"
    cfg.write_text('[tool.skelcli]\nselect = ["SK2", "SK3"]\nignore = ["SK0"]\n')
    r = run("check", bad, "--config", cfg)
    assert r.exit_code == 1 and "SK000" in r.stdout


# ------------------------------------------------------------------ 5: numbers no float holds
def test_huge_integer_in_translation_is_a_finding_not_a_crash(tmp_path):
    doc, _ = rig()
    doc["nodes"][1]["translation"] = [10**400, 0, 0]
    p = write_gltf(tmp_path / "big.gltf", doc)
    found = lint_file(str(p))
    assert not [f for f in found if f.code == "SK001"], found
    assert [(f.code, f.pointer) for f in found if f.code == "SK201"] == [
        ("SK201", "/nodes/1/translation")
    ]
    for cmd in (["tree", p], ["fk", p]):
        r = run(*cmd)
        assert (
            r.exit_code == 2
            and "/nodes/1/translation: expected finite numbers, element 0 is an integer "
            "of 401 digits"
            in r.stderr
        )


def test_projective_parent_of_a_skinned_mesh_is_not_a_crash(tmp_path):
    """A parent matrix with a zero last row: its 3x3 is invertible, the 4x4 is not."""
    doc, _ = rig()
    mesh_node = len(doc["nodes"]) - 1
    doc["nodes"].append(
        {
            "name": "proj",
            "children": [mesh_node],
            "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0],
        }
    )
    doc["scenes"][0]["nodes"] = [n for n in doc["scenes"][0]["nodes"] if n != mesh_node] + [
        len(doc["nodes"]) - 1
    ]
    p = write_gltf(tmp_path / "proj.gltf", doc)
    found = lint_file(str(p))
    assert not [f for f in found if f.code == "SK001"], found
    assert "SK207" in {f.code for f in found}


# ------------------------------------------------------------------ 7: required extensions, version
def test_unsupported_required_extension_is_an_error(tmp_path):
    doc, _ = rig()
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["ACME_weird_transform"]
    p = write_gltf(tmp_path / "ext.gltf", doc)
    for cmd in (["tree", p], ["fk", p]):
        r = run(*cmd)
        assert (r.exit_code, r.stderr) == (
            2,
            f"skelcli: error: {p}: /extensionsRequired/0: required extension "
            "ACME_weird_transform is not supported: its numbers could be read "
            "wrong\n",
        )
    base = {f.code for f in lint_file(str(write_gltf(tmp_path / "plain.gltf", rig()[0])))}
    assert {f.code for f in lint_file(str(p))} == base | {"SK109"}
    doc["extensionsUsed"] = doc["extensionsRequired"] = [
        "KHR_texture_transform",
        "KHR_materials_unlit",
        "KHR_materials_future_thing",
        "EXT_meshopt_compression",
    ]
    p = write_gltf(tmp_path / "harmless.gltf", doc)
    assert run("tree", p).exit_code == 0 and {f.code for f in lint_file(str(p))} == base
    with pytest.raises(SkelcliError):
        skelcli.load(write_gltf(tmp_path / "ext2.gltf", {**doc, "extensionsRequired": ["ACME_x"]}))


@pytest.mark.parametrize("version", ["1.0", "3.0", 2, None, "2"])
def test_asset_version_other_than_2x_is_an_error(tmp_path, version):
    doc, _ = rig()
    if version is None:
        del doc["asset"]["version"]
    else:
        doc["asset"]["version"] = version
    p = write_gltf(tmp_path / "v.gltf", doc)
    r = run("tree", p)
    assert r.exit_code == 2 and "/asset/version: asset.version is" in r.stderr
    assert "SK110" in {f.code for f in lint_file(str(p))}


def test_asset_version_2_1_passes(tmp_path):
    doc, _ = rig()
    doc["asset"]["version"] = "2.1"
    assert run("tree", write_gltf(tmp_path / "v.gltf", doc)).exit_code == 0


# ------------------------------------------------------------------ 8: -o extension decides the format
def test_output_extension_picks_the_format(tmp_path):
    chain = GEN / "chain.gltf"
    npy, js, csv = tmp_path / "w.npy", tmp_path / "w.json", tmp_path / "w.csv"
    assert run("fk", chain, "-a", "0", "--fps", "4", "-o", npy).exit_code == 0
    assert run("fk", chain, "-a", "0", "--fps", "4", "-o", js).exit_code == 0
    assert run("fk", chain, "-a", "0", "--fps", "4", "-o", csv).exit_code == 0
    m = np.load(npy)
    doc = json.loads(js.read_text())
    want = np.array([[j["matrix"] for j in f["joints"]] for f in doc["frames"]])
    np.testing.assert_array_equal(m, want)
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("frame,time,index") and len(rows) == 1 + m.shape[0] * m.shape[1]
    r = run("fk", chain, "--format", "csv", "-o", tmp_path / "x.npy")
    assert (
        r.exit_code == 2
        and "--format csv conflicts with -o" in r.stderr
        and r.stderr.count("\n") == 1
    )
    assert not (tmp_path / "x.npy").exists()
    txt = tmp_path / "w.txt"
    assert run("fk", chain, "-o", txt).exit_code == 0 and txt.read_text().startswith(
        "frame 0 (rest pose)"
    )


# ------------------------------------------------------------------ 9: baked constant channels
def test_tree_animation_ignores_constant_channels_at_rest(tmp_path):
    doc, _binary = rig(animated=True)
    b_json = copy.deepcopy(doc)
    # a baked channel: scale keys equal to the rest value (1, 1, 1) on joint0
    import base64
    import struct

    data = bytearray(base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1]))
    off = len(data)
    data += struct.pack("<6f", 1, 1, 1, 1, 1, 1) + struct.pack("<6f", 0, 2, 0, 0, 2, 0)
    b_json["buffers"][0] = {
        "byteLength": len(data),
        "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(data)).decode(),
    }
    b_json["bufferViews"].append({"buffer": 0, "byteOffset": off, "byteLength": 24})
    b_json["bufferViews"].append({"buffer": 0, "byteOffset": off + 24, "byteLength": 24})
    t2 = len(b_json["accessors"])
    b_json["accessors"] += [
        {
            "bufferView": len(b_json["bufferViews"]) - 2,
            "componentType": 5126,
            "count": 2,
            "type": "VEC3",
        },
        {
            "bufferView": len(b_json["bufferViews"]) - 1,
            "componentType": 5126,
            "count": 2,
            "type": "VEC3",
        },
        {
            "bufferView": len(b_json["bufferViews"]) - 2,
            "componentType": 5126,
            "count": 2,
            "type": "SCALAR",
        },
    ]
    j0, j2 = doc["skins"][0]["joints"][0], doc["skins"][0]["joints"][2]
    anim = b_json["animations"][0]
    anim["samplers"] += [{"input": t2 + 2, "output": t2}, {"input": t2 + 2, "output": t2 + 1}]
    anim["channels"] += [
        {"sampler": len(anim["samplers"]) - 2, "target": {"node": j0, "path": "scale"}},
        {"sampler": len(anim["samplers"]) - 1, "target": {"node": j2, "path": "translation"}},
    ]
    p = write_gltf(tmp_path / "baked.gltf", b_json)
    r = run("tree", p, "--animation", "0", "--json")
    nodes = {n["node"]: n for n in json.loads(r.stdout)["hierarchies"][0]["nodes"]}
    assert nodes[j0]["animated"] == [] and nodes[j0]["kind"] is None  # constant and equal to rest
    assert nodes[j2]["animated"] == ["translation"]  # constant, but not the rest value (0, 1, 0)
    j1 = doc["skins"][0]["joints"][1]
    assert nodes[j1]["kind"] == "revolute"


def test_riggedfigure_baked_channels_are_not_all_revolute_prismatic_scale():
    r = run("tree", FIGURE, "--animation", "0", "--json")
    kinds = {n["kind"] for n in json.loads(r.stdout)["hierarchies"][0]["nodes"]}
    assert "revolute+prismatic+scale" not in kinds and "revolute" in kinds


# ------------------------------------------------------------------ the one reader
def test_check_and_loader_read_the_same_rest_pose():
    """No second decoder: check's context is the loader's reader."""
    from skelcli.commands.check.context import Ctx
    from skelcli.commands.check.findings import Options
    from skelcli.file.document import Document

    for path in (FOX, FIGURE, GEN / "shuffled.gltf"):
        asset = skelcli.load(path)
        ctx = Ctx(Document(path), Options())
        np.testing.assert_array_equal(ctx.rest.local, asset.rest.local)
        assert ctx.graph.parent.tolist() == asset.graph.parent.tolist()


def test_first_fatal_diagnostic_is_the_loader_error(tmp_path):
    doc, _ = rig()
    doc["nodes"][1]["translation"] = [1, "x", 0]
    doc["skins"][0]["joints"].append(99)
    p = write_gltf(tmp_path / "two.gltf", doc)
    found = {(f.code, f.pointer) for f in lint_file(str(p))}
    assert {("SK102", "/nodes/1/translation"), ("SK101", "/skins/0/joints/4")} <= found
    with pytest.raises(SkelcliError) as e:
        skelcli.load(p)
    assert (
        str(e.value)
        == f"{p}: /nodes/1/translation: expected an array of 3 numbers, got an array of 3"
    )
    r = run("check", p, "--format", "json")
    messages = {f["pointer"]: f["message"] for f in json.loads(r.stdout)["files"][0]["findings"]}
    assert messages["/nodes/1/translation"] == "expected an array of 3 numbers, got an array of 3"
