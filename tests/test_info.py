"""skelcli info: numbers against values worked out by hand on small fixtures, and real models."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CORPUS, SHARED, need_shared
from gltfgen import Builder, rig, write_gltf

from skelcli.cli import cli

PRODUCTION = SHARED / "corpus" / "production"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def info(path) -> dict:
    r = run("info", path, "--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.output)


def weighted_rig(tmp_path):
    """gltfgen.rig(4) plus a mesh of 5 vertices: vertices use 1, 2, 3, 4 and (with a second
    JOINTS/WEIGHTS set) 6 non-zero weights, so the max influences per vertex is 6; and an
    un-skinned mesh of 3 vertices in two primitives (2 + 1)."""
    doc, binary = rig(4)
    b = Builder()
    b.json = doc
    b.buf.data, b.buf.views, b.buf.accessors = (
        bytearray(binary),
        doc["bufferViews"],
        doc["accessors"],
    )
    del b.json["buffers"]
    pos = b.accessor(np.zeros((5, 3)))
    j0 = b.accessor(
        np.array([[0, 0, 0, 0], [0, 1, 0, 0], [0, 1, 2, 0], [0, 1, 2, 3], [0, 1, 2, 3]], dtype="u1")
    )
    w0 = b.accessor(
        np.array(
            [
                [1, 0, 0, 0],
                [0.5, 0.5, 0, 0],
                [0.2, 0.3, 0.5, 0],
                [0.25, 0.25, 0.25, 0.25],
                [0.1, 0.1, 0.1, 0.1],
            ],
            dtype=float,
        )
    )
    j1 = b.accessor(np.array([[0, 0, 0, 0]] * 4 + [[1, 2, 3, 0]], dtype="u1"))
    w1 = b.accessor(np.array([[0, 0, 0, 0]] * 4 + [[0.3, 0.3, 0, 0]], dtype=float))
    p2, p1 = b.accessor(np.zeros((2, 3))), b.accessor(np.zeros((1, 3)))
    b.json["meshes"] = [
        {
            "name": "skinned",
            "primitives": [
                {
                    "attributes": {
                        "POSITION": pos,
                        "JOINTS_0": j0,
                        "WEIGHTS_0": w0,
                        "JOINTS_1": j1,
                        "WEIGHTS_1": w1,
                    }
                }
            ],
        },
        {
            "name": "prop",
            "primitives": [{"attributes": {"POSITION": p2}}, {"attributes": {"POSITION": p1}}],
        },
    ]
    body = next(i for i, n in enumerate(b.json["nodes"]) if n["name"] == "body")
    b.json["nodes"][body]["mesh"] = 0
    b.json["nodes"].append({"name": "propnode", "mesh": 1})
    b.json["scenes"][0]["nodes"].append(len(b.json["nodes"]) - 1)
    b.json["extensionsUsed"] = ["KHR_materials_unlit", "EXT_foo"]
    b.json["extensionsRequired"] = ["KHR_materials_unlit"]  # one that cannot change a skeleton
    return write_gltf(tmp_path / "weighted.gltf", b.finish())


def test_info_numbers_by_hand(tmp_path):
    rep = info(weighted_rig(tmp_path))
    (skin,) = rep["skins"]
    # rig(4): joints 0..3 in a chain under the non-joint "Armature"; the skin's tree starts at joint0
    assert skin["joints"] == 4 and skin["nodes"] == 4 and skin["depth"] == 4
    assert skin["roots"] == ["joint0"] and skin["non_joint_nodes"] == []
    assert skin["skeleton"] is None and skin["inverse_bind_matrices"] is True
    assert skin["bone_length"] == pytest.approx(
        [1.0, 1.0]
    )  # each joint one unit along its parent's y
    (anim,) = rep["animations"]
    assert (
        anim["name"] == "bend"
        and anim["duration"] == 1.0
        and (anim["start"], anim["end"]) == (0.0, 1.0)
    )
    assert anim["channels"] == {"translation": 1, "rotation": 1, "scale": 0, "weights": 0}
    assert anim["interpolations"] == ["LINEAR", "STEP"]
    assert anim["keys"] == 6  # two samplers of three keys
    assert anim["joints_moved"] == ["joint1", "joint3"]
    m0, m1 = rep["meshes"]
    assert (m0["vertices"], m0["skins"], m0["max_influences"], m0["primitives"]) == (5, [0], 6, 1)
    assert (m1["vertices"], m1["skins"], m1["max_influences"], m1["primitives"]) == (3, [], None, 2)
    assert rep["extensions"] == {
        "used": ["EXT_foo", "KHR_materials_unlit"],
        "required": ["KHR_materials_unlit"],
    }
    assert rep["nodes"] == 7 and rep["scenes"] == 1


def test_info_table_is_aligned_and_holds_the_numbers(tmp_path):
    r = run("info", weighted_rig(tmp_path))
    assert r.exit_code == 0
    lines = r.output.splitlines()
    assert lines[0].startswith("weighted.gltf: glTF 2.0, 7 nodes, 1 scene")
    assert (
        lines[1] == "extensions used: EXT_foo, KHR_materials_unlit; required: KHR_materials_unlit"
    )
    k = lines.index("skins (1)")
    head, row = lines[k + 1], lines[k + 2]
    assert head.split()[:5] == ["#", "name", "joints", "nodes", "depth"]
    assert row.split()[:5] == ["0", "rig", "4", "4", "4"] and row.endswith("1 .. 1")
    # right-aligned numbers end under their header
    assert row[: head.index("joints") + len("joints")].endswith("4")
    m = lines.index("meshes (2)")
    assert lines[m + 2].split() == ["0", "skinned", "1", "5", "0", "6"]
    assert lines[m + 3].split() == ["1", "prop", "2", "3", "-", "-"]
    a = lines.index("animations (1)")
    assert lines[a + 2].split() == [
        "0",
        "bend",
        "1",
        "1",
        "1",
        "0",
        "0",
        "LINEAR,",
        "STEP",
        "6",
        "2",
    ]


def test_info_output_is_atomic_and_never_over_the_input(tmp_path):
    path = weighted_rig(tmp_path)
    before = path.read_bytes()
    r = run("info", path, "-o", path)
    assert r.exit_code == 2 and path.read_bytes() == before
    out = tmp_path / "info.json"
    assert run("info", path, "--json", "-o", out).exit_code == 0
    assert json.loads(out.read_text())["skins"][0]["joints"] == 4


def test_non_joint_nodes_and_skeleton(tmp_path):
    b = Builder()
    root = b.node("root")
    mid = b.node("mid")  # not a joint, between two joints
    tip = b.node("tip", translation=[3.0, 4.0, 0.0])
    b.child(root, mid)
    b.child(mid, tip)
    b.json["scenes"][0]["nodes"] = [root]
    b.json["skins"] = [{"joints": [root, tip], "skeleton": root}]
    rep = info(write_gltf(tmp_path / "gap.gltf", b.finish()))
    s = rep["skins"][0]
    assert (s["joints"], s["nodes"], s["non_joint_nodes"], s["skeleton"]) == (2, 3, ["mid"], 0)
    assert s["inverse_bind_matrices"] is False and s["bone_length"] == pytest.approx([5.0, 5.0])


def test_fox_against_an_independent_reading():
    need_shared()
    from reference import Reference

    path = CORPUS / "Fox" / "Fox.gltf"
    rep = info(path)
    ref = Reference(str(path))
    g = ref.g
    assert rep["skins"][0]["joints"] == len(g.skins[0].joints) == 24
    prim = g.meshes[0].primitives[0]
    weights = np.array(ref.accessor(prim.attributes.WEIGHTS_0))
    assert rep["meshes"][0]["vertices"] == g.accessors[prim.attributes.POSITION].count == 1728
    assert rep["meshes"][0]["max_influences"] == int((weights > 0).sum(1).max())
    for a, anim in zip(rep["animations"], g.animations):
        times = [
            t
            for s in anim.samplers
            for t in (g.accessors[s.input].min[0], g.accessors[s.input].max[0])
        ]
        assert a["duration"] == pytest.approx(max(times) - min(times), abs=1e-6)
        assert a["keys"] == sum(g.accessors[s.input].count for s in anim.samplers)
        assert sum(a["channels"].values()) == len(anim.channels)


def test_every_real_model(tmp_path):
    need_shared()
    models = sorted(CORPUS.glob("*/*.gltf")) + sorted(PRODUCTION.glob("*/*.glb"))
    for path in models:
        rep = info(path)
        doc = gltf_doc(path)
        assert len(rep["skins"]) == len(doc.get("skins", []))
        assert len(rep["animations"]) == len(doc.get("animations", []))
        for s, skin in zip(rep["skins"], doc.get("skins", [])):
            assert s["joints"] == len(set(skin["joints"]))
        for m, mesh in zip(rep["meshes"], doc.get("meshes", [])):
            assert m["vertices"] == sum(
                doc["accessors"][p["attributes"]["POSITION"]]["count"] for p in mesh["primitives"]
            )
        assert run("info", path).exit_code == 0


def gltf_doc(path) -> dict:
    import struct

    raw = path.read_bytes()
    if raw[:4] == b"glTF":
        n = struct.unpack_from("<I", raw, 12)[0]
        raw = raw[20 : 20 + n]
    return json.loads(raw)
