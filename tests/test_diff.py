"""`skelcli diff`: a file against itself, against its gltfpack output, and against rigs with one
planted change (reparented, renamed, moved, rotated, scaled, an inserted intermediate)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import FIXTURES, all_models

from skelcli.cli import cli
from skelcli.commands.diff import delta, diff_report
from skelcli.model.loader import load
from skelcli.model.transforms import compose

FIGURE = FIXTURES / "models" / "RiggedFigure" / "RiggedFigure.gltf"
PACKED = FIXTURES / "compressed" / "models"


def run(*args) -> tuple[int, str]:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    return r.exit_code, r.output


def edited(tmp_path: Path, change) -> Path:
    """RiggedFigure with ``change(doc)`` applied (its buffers are data: URIs)."""
    doc = json.loads(FIGURE.read_text())
    change(doc)
    out = tmp_path / "B.gltf"
    out.write_text(json.dumps(doc))
    return out


def node(doc: dict, name: str) -> int:
    return next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)


def marked(report) -> list[str]:
    return [j.name for j in report.joints if j.differs]


@pytest.mark.parametrize("model", all_models(), ids=lambda p: p.parent.name)
def test_a_file_with_itself_is_identical(model):
    code, text = run("diff", model, model)
    assert code == 0, text
    assert text.endswith("verdict: identical\n")


@pytest.mark.parametrize("name", ["Fox", "RiggedSimple", "SimpleSkin", "03_all_animations"])
def test_gltfpack_output_differs_only_by_rounding(name):
    packed = PACKED / f"{name}.gltfpack.glb"
    if not packed.is_file():
        pytest.skip(f"no gltfpack output of {name}")
    original = next((FIXTURES / "models" / name).glob("*.gltf"))
    report = diff_report(load(original), load(packed))
    assert report.verdict == "identical", marked(report)
    assert not report.animations
    code, text = run("diff", original, packed)
    assert code == 0 and "verdict: identical" in text
    if load(
        original
    ).nskins:  # gltfpack quantizes the mesh and folds its dequantization into every IBM
        assert report.bind_space is not None and "binds its meshes in another space" in text
    else:  # a scene: gltfpack moves meshes onto new child nodes (plain leaves: no clip or skin changes)
        extra = [j for j in report.joints if not j.in_a]
        assert extra and all(j.leaf and not j.joint_b and not j.topology_changed for j in extra)


def test_reparented_joint_is_the_only_one_reported(tmp_path):
    def move(doc):
        r3, l1, r2 = (
            node(doc, "leg_joint_R_3"),
            node(doc, "leg_joint_L_1"),
            node(doc, "leg_joint_R_2"),
        )
        doc["nodes"][r2]["children"].remove(r3)
        doc["nodes"][l1]["children"].append(r3)

    report = diff_report(load(FIGURE), load(edited(tmp_path, move)))
    assert marked(report) == ["leg_joint_R_3"]
    j = next(j for j in report.joints if j.name == "leg_joint_R_3")
    assert (j.parent_a, j.parent_b) == ("leg_joint_R_2", "leg_joint_L_1")
    assert report.verdict == "incompatible"
    code, text = run("diff", FIGURE, tmp_path / "B.gltf")
    assert code == 1
    assert [line for line in text.splitlines() if line.startswith("!")] == [
        "! │       └── leg_joint_R_3  [parent 'leg_joint_R_2' in A, 'leg_joint_L_1' in B]"
    ]


def test_renamed_joint_is_the_only_one_reported(tmp_path):
    def rename(doc):
        doc["nodes"][node(doc, "leg_joint_R_2")]["name"] = "knee_R"

    report = diff_report(load(FIGURE), load(edited(tmp_path, rename)))
    assert marked(report) == ["leg_joint_R_2"]
    assert report.joints[[j.name for j in report.joints].index("leg_joint_R_2")].renamed == "knee_R"
    assert report.verdict == "incompatible"
    # the clip of A animates it by name: B cannot take those channels
    assert [c["name"] for a in report.animations for c in a["channels"]] == ["leg_joint_R_2"] * 3


def test_rest_deltas_are_measured(tmp_path):
    """Translation +(3, 4, 0), a 90° turn and a scale of 2 on one joint: Δt 5, 90°, ×2."""
    doc0 = json.loads(FIGURE.read_text())
    k = node(doc0, "torso_joint_3")
    n0 = doc0["nodes"][k]

    def move(doc):
        n = doc["nodes"][k]
        t, r = np.array(n["translation"]), np.array(n["rotation"])
        n["translation"] = (t + np.array([3.0, 4.0, 0.0])).tolist()
        half = np.radians(45)
        turn = np.array([0.0, 0.0, np.sin(half), np.cos(half)])  # r · turn: 90° about the local z
        x1, y1, z1, w1 = r
        x2, y2, z2, w2 = turn
        n["rotation"] = [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
        n["scale"] = [2.0 * s for s in n.get("scale", [1, 1, 1])]

    report = diff_report(load(FIGURE), load(edited(tmp_path, move)))
    assert marked(report) == ["torso_joint_3"]
    d = report.joints[[j.name for j in report.joints].index("torso_joint_3")].rest
    assert d.translation == pytest.approx(5.0, abs=1e-6)
    assert d.angle == pytest.approx(90.0, abs=1e-4)
    assert d.scale == pytest.approx(2.0, abs=1e-6)
    assert report.verdict == "same topology, different rest pose"
    assert n0  # the original is unchanged


def test_delta_hand_computed():
    a = compose(np.zeros(3), np.array([0.0, 0, 0, 1]), np.ones(3))
    b = compose(
        np.array([1.0, 2, 2]),
        np.array([np.sin(np.pi / 6), 0, 0, np.cos(np.pi / 6)]),
        np.array([1, 1, 0.5]),
    )
    d = delta(a, b)
    assert (d.translation, d.angle, d.scale) == pytest.approx((3.0, 60.0, 0.5))


def test_inserted_intermediate(tmp_path):
    def insert(doc):
        r2, r3 = node(doc, "leg_joint_R_2"), node(doc, "leg_joint_R_3")
        doc["nodes"].append({"name": "twist", "children": [r3]})
        doc["nodes"][r2]["children"] = [
            c if c != r3 else len(doc["nodes"]) - 1 for c in doc["nodes"][r2]["children"]
        ]

    report = diff_report(load(FIGURE), load(edited(tmp_path, insert)))
    assert sorted(marked(report)) == ["leg_joint_R_3", "twist"]
    twist = next(j for j in report.joints if j.name == "twist")
    assert not twist.in_a and twist.parent_b == "leg_joint_R_2" and twist.topology_changed
    assert report.verdict == "incompatible"


def test_bind_pose_delta(tmp_path):
    """Only joint R_5's IBM changes (B's skin binds it 0.5 units off): a bind delta there."""
    asset = load(FIGURE)
    ibm = asset.inverse_bind_matrices(0).copy()
    joints = asset.skin_joints(0)
    k = joints.index(node(json.loads(FIGURE.read_text()), "leg_joint_R_5"))
    ibm[k, 0, 3] -= 0.5
    from gltfgen import Buffer

    def rebind(doc):
        buf = Buffer()
        acc = buf.accessor(ibm.astype("<f4"), "MAT4")
        doc["buffers"].append(buf.buffer("data"))
        view = buf.views[0] | {"buffer": len(doc["buffers"]) - 1}
        doc["bufferViews"].append(view)
        doc["accessors"].append(buf.accessors[acc] | {"bufferView": len(doc["bufferViews"]) - 1})
        doc["skins"][0]["inverseBindMatrices"] = len(doc["accessors"]) - 1

    report = diff_report(load(FIGURE), load(edited(tmp_path, rebind)))
    assert marked(report) == ["leg_joint_R_5"]
    j = next(j for j in report.joints if j.name == "leg_joint_R_5")
    assert j.rest is None and j.bind.translation == pytest.approx(0.5, rel=1e-5)
    assert report.verdict == "same topology, different rest pose"


def test_json_output(tmp_path):
    def rename(doc):
        doc["nodes"][node(doc, "leg_joint_L_5")]["name"] = "foot_L"

    code, text = run("diff", FIGURE, edited(tmp_path, rename), "--json")
    assert code == 1
    doc = json.loads(text)
    assert doc["verdict"] == "incompatible"
    changed = [j for j in doc["joints"] if j["topology_changed"] or j["rest"] or j["bind"]]
    assert [(j["name"], j["renamed"]) for j in changed] == [("leg_joint_L_5", "foot_L")]


def test_errors_exit_2(tmp_path):
    code, text = run("diff", FIGURE, tmp_path / "missing.gltf")
    assert code == 2 and text.startswith("skelcli: error: ") and "no such file" in text


def test_missing_joint(tmp_path):
    def drop(doc):  # the leaf joint leaves the skin and the graph (kept as an unreferenced node)
        r5, r3 = node(doc, "leg_joint_R_5"), node(doc, "leg_joint_R_3")
        doc["nodes"][r3].pop("children")
        doc["skins"][0]["joints"].remove(r5)

    b = edited(tmp_path, drop)
    report = diff_report(load(FIGURE), load(b))
    assert marked(report) == ["leg_joint_R_5"]
    assert not next(j for j in report.joints if j.name == "leg_joint_R_5").in_b


@pytest.mark.parametrize(
    "model", sorted((FIXTURES / "lint").glob("SK*.gltf")), ids=lambda p: p.stem
)
def test_defective_files_with_themselves(model):
    """Every planted defect (singular IBMs, loops, NaNs...): identical with itself, or a one-line error."""
    code, text = run("diff", model, model)
    if code == 2:
        assert (
            text.startswith("skelcli: error: ")
            and len(text.splitlines()) == 1
            and "internal" not in text
        )
    else:
        assert code == 0 and text.endswith("verdict: identical\n"), text
