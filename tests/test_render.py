"""skelcli render: SVG pictures checked against independent FK (tests/reference.py, pygltflib)."""

from __future__ import annotations

import functools
import json
import math
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CORPUS, SHARED, need_shared
from gltfgen import Builder, rig, write_gltf
from reference import Reference

from skelcli.cli import cli
from skelcli.commands.render import VIEWS, place_labels

SVG = "{http://www.w3.org/2000/svg}"
PRODUCTION = SHARED / "corpus" / "production"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def render(path, tmp_path, *args, name="out.svg") -> ET.Element:
    out = tmp_path / name
    r = run("render", path, "-o", out, *args)
    assert r.exit_code == 0, r.output
    return ET.parse(out).getroot()  # parses: valid XML


def markers(root: ET.Element, frame: int = 0) -> dict[int, tuple[float, float]]:
    """Flat index -> (cx, cy) of the joint/node markers of one frame."""
    fr = [g for g in root.iter(SVG + "g") if g.get("class") == "frame"][frame]
    out = {}
    for g in fr.iter(SVG + "g"):
        if g.get("class") in ("joint", "node"):
            shape = (
                g.find(SVG + "circle[@r]") if g.get("class") == "joint" else g.find(SVG + "rect")
            )
            circles = [c for c in g.findall(SVG + "circle") if c.get("class") != "flag"]
            if g.get("class") == "joint":
                out[int(g.get("data-index"))] = (
                    float(circles[0].get("cx")),
                    float(circles[0].get("cy")),
                )
            else:
                x, y, w = (float(shape.get(k)) for k in ("x", "y", "width"))
                out[int(g.get("data-index"))] = (x + w / 2, y + w / 2)
    return out


def fit_residual(xy: np.ndarray, px: np.ndarray) -> tuple[float, float]:
    """Least-squares px = o + s·(x, -y): (scale, worst residual in pixels)."""
    n = len(xy)
    a = np.zeros((2 * n, 3))
    a[0::2, 0], a[0::2, 1] = xy[:, 0], 1
    a[1::2, 0], a[1::2, 2] = -xy[:, 1], 1
    b = px.reshape(-1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(sol[0]), float(np.abs(a @ sol - b).max())


@functools.cache
def gltf_json(path) -> dict:
    """The glTF JSON, read with json alone (GLB: the first chunk)."""
    raw = Path(path).read_bytes()
    if raw[:4] == b"glTF":
        n = struct.unpack_from("<I", raw, 12)[0]
        raw = raw[20 : 20 + n]
    return json.loads(raw)


def quat(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def json_world(doc: dict, node: int) -> np.ndarray:
    """Recursive FK straight from the JSON: world = world(parent) · T·R·S (or matrix)."""
    nodes = doc["nodes"]
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    n = nodes[node]
    if "matrix" in n:
        local = np.array(n["matrix"], dtype=float).reshape(4, 4).T
    else:
        local = np.eye(4)
        local[:3, :3] = quat(n.get("rotation", [0, 0, 0, 1])) * np.array(n.get("scale", [1, 1, 1]))
        local[:3, 3] = n.get("translation", [0, 0, 0])
    return local if node not in parent else json_world(doc, parent[node]) @ local


def expected_xy(path, names_nodes, view) -> np.ndarray:
    doc = gltf_json(str(path))
    pos = np.array([json_world(doc, n)[:3, 3] for n in names_nodes])
    right, up = (np.array(v) for v in VIEWS[view])
    return np.stack([pos @ right, pos @ up], -1)


def hierarchy_nodes(root: ET.Element) -> list[int]:
    fr = next(g for g in root.iter(SVG + "g") if g.get("class") == "frame")
    items = sorted(
        (int(g.get("data-index")), int(g.get("data-node")))
        for g in fr.iter(SVG + "g")
        if g.get("class") in ("joint", "node")
    )
    return [n for _, n in items]


# ------------------------------------------------------------------ a hand-made rig
def frames_rig(tmp_path):
    """Root at the origin turned 90° about Z; A one unit along the root's x (world +Y);
    B one unit further, turned 90° about X. World frames by hand:
    root: x→+Y, y→-X, z→+Z;  A: the same;  B: x→+Y, y→+Z, z→+X."""
    b = Builder()
    h = math.sqrt(0.5)
    root = b.node("root", rotation=[0, 0, h, h])
    a = b.node("A", translation=[1, 0, 0])
    c = b.node("B", translation=[1, 0, 0], rotation=[h, 0, 0, h])
    b.child(root, a)
    b.child(a, c)
    b.json["scenes"][0]["nodes"] = [root]
    b.json["skins"] = [{"joints": [root, a, c], "name": "frames"}]
    return write_gltf(tmp_path / "frames.gltf", b.finish())


WORLD_AXES = {
    0: ((0, 1, 0), (-1, 0, 0), (0, 0, 1)),
    1: ((0, 1, 0), (-1, 0, 0), (0, 0, 1)),
    2: ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
}


@pytest.mark.parametrize("view", ["front", "left", "top", "iso", "back", "right"])
def test_axes_point_along_the_known_world_frames(tmp_path, view):
    root = render(frames_rig(tmp_path), tmp_path, "--view", view, "--no-labels")
    right, up = (np.array(v) for v in VIEWS[view])
    fr = next(g for g in root.iter(SVG + "g") if g.get("class") == "frame")
    seen = 0
    for line in fr.iter(SVG + "line"):
        cls = line.get("class") or ""
        if not cls.startswith("axis-"):
            continue
        i, axis = int(line.get("data-index")), "xyz".index(cls[-1])
        d = np.array(
            [
                float(line.get("x2")) - float(line.get("x1")),
                float(line.get("y2")) - float(line.get("y1")),
            ]
        )
        w = np.array(WORLD_AXES[i][axis], dtype=float)
        want = np.array([w @ right, -(w @ up)])  # SVG y grows downwards
        if np.linalg.norm(want) < 1e-9:
            assert np.linalg.norm(d) < 0.02, (i, cls, d)  # seen end-on: a point
        else:
            assert np.linalg.norm(d) > 5
            cos = d @ want / (np.linalg.norm(d) * np.linalg.norm(want))
            assert cos > 0.999, (view, i, cls, d, want)
        seen += 1
    assert seen == 9
    colours = {
        line.get("class"): line.get("stroke") for line in fr.iter(SVG + "line") if line.get("class")
    }
    assert colours == {"axis-x": "#d62728", "axis-y": "#2ca02c", "axis-z": "#1f77b4"}


def test_joint_markers_sit_at_the_projected_fk_positions(tmp_path):
    path = frames_rig(tmp_path)
    for view in VIEWS:
        root = render(path, tmp_path, "--view", view)
        m = markers(root)
        assert len(m) == 3
        px = np.array([m[i] for i in range(3)])
        xy = expected_xy(path, hierarchy_nodes(root), view)
        if np.ptp(xy, axis=0).max() < 1e-9:  # seen end-on (top view of a vertical chain)
            assert np.ptp(px, axis=0).max() < 0.02
            continue
        scale, worst = fit_residual(xy, px)
        assert scale > 0 and worst < 0.02, (view, worst)
        # hand check for the front view: root (0,0), A (0,1), B (0,2): one vertical column
        if view == "front":
            assert abs(px[0, 0] - px[1, 0]) < 0.02 and abs(px[1, 0] - px[2, 0]) < 0.02
            assert px[0, 1] > px[1, 1] > px[2, 1]


def _circled(root: ET.Element) -> list[int]:
    fr = next(g for g in root.iter(SVG + "g") if g.get("class") == "frame")
    return sorted(
        int(g.get("data-index"))
        for g in fr.iter(SVG + "g")
        if g.get("class") == "joint" and g.find(SVG + "circle[@class='flag']") is not None
    )


def test_render_circles_exactly_the_joints_check_reports_as_sk305(tmp_path):
    """A small chain (0.1 units tall) bound where it rests, but for two joints whose IBMs
    move them, and a third moved by 5e-5: within SK305's tolerance (1e-4 of a size of at least
    1), though 5e-4 of the rig's height. check counts two joints; the picture circles those two."""
    step, n = 0.02, 6
    b = Builder()
    root = b.node("Armature")
    b.json["scenes"][0]["nodes"].append(root)
    prev, js = root, []
    for k in range(n):
        j = b.node(f"joint{k}", translation=[0.0, step if k else 0.0, 0.0])
        b.child(prev, j)
        js.append(j)
        prev = j
    ibm = np.tile(np.eye(4), (n, 1, 1))
    ibm[:, 1, 3] = -step * np.arange(n)  # IBM(k) = inverse(rest world(k))
    ibm[2, 1, 3] += 0.25
    ibm[4, 0, 3] += 0.5
    ibm[5, 0, 3] += 5e-5
    b.json["skins"] = [{"joints": js, "inverseBindMatrices": b.accessor(ibm, "MAT4")}]
    b.json["scenes"][0]["nodes"].append(b.node("body", skin=0))
    path = write_gltf(tmp_path / "chain.gltf", b.finish())
    r = run(
        "check", path, "-f", "json", "--select", "SK305", "--no-cache", "--min-severity", "info"
    )
    (f,) = json.loads(r.output)["files"][0]["findings"]
    assert f["code"] == "SK305" and " at 2 of 6 joints" in f["message"]
    assert _circled(render(path, tmp_path)) == [2, 4]


def test_titles_name_every_joint_and_non_joints_are_distinct(tmp_path):
    doc, _ = rig(3)
    path = write_gltf(tmp_path / "rig.gltf", doc)
    root = render(path, tmp_path, "--scene")
    groups = [g for g in root.iter(SVG + "g") if g.get("class") in ("joint", "node")]
    titles = {g.find(SVG + "title").text.split(" (")[0]: g.get("class") for g in groups}
    assert titles == {
        "Armature": "node",
        "joint0": "joint",
        "joint1": "joint",
        "joint2": "joint",
        "body": "node",
    }
    assert root.find(SVG + "title").text.startswith("rig.gltf: scene")


def test_bind_overlay_is_drawn_at_inverse_ibm(tmp_path):
    """gltfgen.rig: IBM(k) translates by -k along y, so joint k is bound at (0, k, 0), while
    the rotated Armature puts its rest position at (-k, 0, 0): the overlay shows the mismatch."""
    doc, _ = rig(4, animated=False)
    path = write_gltf(tmp_path / "rig.gltf", doc)
    root = render(path, tmp_path, "--bind")
    fr = next(g for g in root.iter(SVG + "g") if g.get("class") == "frame")
    s, ox, oy = (float(fr.get(k)) for k in ("data-scale", "data-ox", "data-oy"))
    bind = {
        int(p.get("data-index")): p for p in fr.iter(SVG + "path") if p.get("class") == "bind-joint"
    }
    assert sorted(bind) == [0, 1, 2, 3]
    for k, p in bind.items():
        d = p.get("d").split()
        x, y = float(d[1]), float(d[2]) + 3.5  # the diamond's top vertex is r above its centre
        assert abs(x - ox) < 0.02 and abs(y - (oy - s * k)) < 0.02
    m = markers(root)
    for k in range(4):
        assert abs(m[k][0] - (ox - s * k)) < 0.02 and abs(m[k][1] - oy) < 0.02
    legend = " ".join(t.text for t in root.iter(SVG + "text") if t.text)
    assert "SK305 bind-pose-mismatch (info, 4 nodes)" in legend and "bind pose" in legend
    circled = sorted(
        int(g.get("data-index"))
        for g in fr.iter(SVG + "g")
        if g.get("class") == "joint" and g.find(SVG + "circle[@class='flag']") is not None
    )
    assert circled == [0, 1, 2, 3]  # every joint: turned by the Armature's 90°, bound unturned


def test_flagged_joints_are_circled_with_a_legend(tmp_path):
    doc, _ = rig(3, animated=False)
    doc["nodes"][2]["scale"] = [-1.0, 1.0, 1.0]  # joint1 mirrored: SK205 at /nodes/2/scale
    path = write_gltf(tmp_path / "mirror.gltf", doc)
    root = render(path, tmp_path)
    flagged = {
        int(g.get("data-node"))
        for g in root.iter(SVG + "g")
        if g.get("class") == "joint" and g.find(SVG + "circle[@class='flag']") is not None
    }
    assert 2 in flagged
    legend = [t.text for t in root.iter(SVG + "text") if t.get("class") == "legend-code"]
    assert any(t.startswith("SK205 local-mirror") for t in legend)
    r = run("render", path, "--no-lint", "-o", tmp_path / "plain.svg")
    assert r.exit_code == 0 and "legend-code" not in (tmp_path / "plain.svg").read_text()


def test_contact_sheet_one_titled_frame_per_time(tmp_path):
    doc, _ = rig(3)
    path = write_gltf(tmp_path / "rig.gltf", doc)
    root = render(path, tmp_path, "-a", "bend", "--fps", "4")
    frames = [g for g in root.iter(SVG + "g") if g.get("class") == "frame"]
    assert [f.get("data-time") for f in frames] == ["0.0", "0.25", "0.5", "0.75", "1.0"]
    titles = [t.text for t in root.iter(SVG + "text") if t.get("class") == "frame-title"]
    assert titles == ["t = 0 s", "t = 0.25 s", "t = 0.5 s", "t = 0.75 s", "t = 1 s"]
    ref = Reference(str(path))
    for f, t in enumerate([0.0, 0.25, 0.5, 0.75, 1.0]):  # each frame: FK at its own time
        over = ref.sample(0, t)
        nodes = hierarchy_nodes(root)
        pos = np.array([ref.world(n, over)[:3, 3] for n in nodes])
        m = markers(root, f)
        _scale, worst = fit_residual(pos[:, :2], np.array([m[i] for i in range(len(nodes))]))
        assert worst < 0.02


def test_same_input_same_bytes_and_never_over_the_input(tmp_path):
    path = frames_rig(tmp_path)
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    for out in (a, b):
        assert run("render", path, "--bind", "--view", "iso", "-o", out).exit_code == 0
    assert a.read_bytes() == b.read_bytes()
    before = path.read_bytes()
    r = run("render", path, "-o", path)
    assert r.exit_code == 2 and "refusing to overwrite" in r.output and path.read_bytes() == before
    r = run("render", path, "-o", tmp_path / "missing" / "x.svg")
    assert r.exit_code == 2 and not (tmp_path / "missing").exists()
    assert run("render", path).output.startswith('<?xml version="1.0"')  # stdout by default


def test_labels_never_overlap_on_a_dense_rig():
    rng = np.random.default_rng(7)
    pts = rng.uniform(0, 300, (150, 2))
    texts = [f"joint_{k}" for k in range(150)]
    placed = place_labels(pts, texts, 9.0, 2.5, (0, 0, 300, 300))
    assert 10 < len(placed) < 150  # dense: some names are left to the tooltip
    from skelcli.output.svgtext import text_width

    boxes = []
    for i, x, y, anchor in placed:
        w = text_width(texts[i], 9.0)
        left = x if anchor == "start" else x - w if anchor == "end" else x - w / 2
        boxes.append((left, y - 0.76 * 9.0, left + w, y + 0.24 * 9.0))
    for k, a in enumerate(boxes):
        assert a[0] >= 0 and a[2] <= 300 and a[1] >= 0 and a[3] <= 300
        for b in boxes[k + 1 :]:
            assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])


def test_long_names_are_shortened(tmp_path):
    b = Builder()
    r = b.node("a_very_long_joint_name_from_an_exporter", translation=[0, 0, 0])
    b.json["scenes"][0]["nodes"] = [r]
    path = write_gltf(tmp_path / "long.gltf", b.finish())
    root = render(path, tmp_path)
    labels = [t.text for g in root.iter(SVG + "g") if g.get("class") == "labels" for t in g]
    assert labels == ["a_very_long_joint…"]
    title = (
        next(g for g in root.iter(SVG + "g") if g.get("class") == "node").find(SVG + "title").text
    )
    assert title.startswith("a_very_long_joint_name_from_an_exporter")


def test_pose_file_moves_the_picture(tmp_path):
    path = frames_rig(tmp_path)
    pose = tmp_path / "pose.json"
    pose.write_text(
        json.dumps(
            {"model": "frames.gltf", "joints": {"A": {"rotation": [0, 0, 0.7071068, 0.7071068]}}}
        )
    )
    out = tmp_path / "posed.svg"
    assert run("render", "--pose", pose, "-o", out).exit_code == 0
    root = ET.parse(out).getroot()
    ref = Reference(str(path))
    h = math.sqrt(0.5)
    over = {1: {"rotation": [0, 0, h, h]}}
    nodes = hierarchy_nodes(root)
    pos = np.array([ref.world(n, over)[:3, 3] for n in nodes])
    m = markers(root)
    _, worst = fit_residual(pos[:, :2], np.array([m[i] for i in range(3)]))
    assert worst < 0.02
    assert abs(pos[2, 0] - (-1.0)) < 1e-6  # B swung to x = -1 by hand: A turned 90° more


# ------------------------------------------------------------------ every real model
def corpus():
    return sorted(CORPUS.glob("*/*.gltf")) + sorted(PRODUCTION.glob("*/*.glb"))


def test_every_real_model_renders_its_fk(tmp_path):
    need_shared()
    models = corpus()
    assert models
    for path in models:
        for args in (
            (),
            ("--bind", "--view", "iso", "--no-lint"),
            ("--scene", "--no-axes", "--no-lint"),
        ):
            root = render(path, tmp_path, *args)
            nodes = hierarchy_nodes(root)
            m = markers(root)
            assert len(m) == len(nodes) > 0
            if len(nodes) < 2:
                continue
            xy = expected_xy(path, nodes, "iso" if "iso" in args else "front")
            px = np.array([m[i] for i in range(len(nodes))])
            if np.ptp(xy, axis=0).max() < 1e-9:
                continue
            scale, worst = fit_residual(xy, px)
            assert scale > 0 and worst < 0.05, (path.name, args, worst)


def test_the_readme_pictures_are_current(tmp_path, monkeypatch):
    """docs/*.svg are the commands the docs pages name, byte for byte."""
    from conftest import REPO

    monkeypatch.chdir(REPO)
    cases = [
        ("docs/fox.svg", ["fixtures/models/Fox/Fox.gltf", "--view", "left"]),
        (
            "docs/fox-walk.svg",
            [
                "fixtures/models/Fox/Fox.gltf",
                "-a",
                "Walk",
                "--fps",
                "6",
                "--no-labels",
                "--view",
                "left",
            ],
        ),
    ]
    cyl = "../shared/corpus/models/03_skinned_cylinder/03_skinned_cylinder.gltf"
    if (REPO / cyl).exists():
        cases.append(("docs/skinned-cylinder-bind.svg", [cyl, "--bind", "--view", "iso"]))
    docs = "".join(p.read_text(encoding="utf-8") for p in (REPO / "docs").rglob("*.md"))
    for doc, args in cases:
        out = tmp_path / "x.svg"
        assert run("render", *args, "-o", out).exit_code == 0
        assert out.read_bytes() == (REPO / doc).read_bytes(), doc
        assert f"-o {doc}" in " ".join(docs.split())  # the command that made it is shown


def test_hostile_names_still_give_valid_xml(tmp_path):
    b = Builder()
    r = b.node("a<b>&\"c'\x01\x1f\ufffe\ud800 ]]>")
    b.json["scenes"][0]["nodes"] = [r]
    path = tmp_path / "names.gltf"
    path.write_text(json.dumps(b.finish()), encoding="utf-8")  # json.dumps writes \\ud800 escaped
    root = render(path, tmp_path)
    title = (
        next(g for g in root.iter(SVG + "g") if g.get("class") == "node").find(SVG + "title").text
    )
    assert title.startswith("a<b>&\"c'?") and "\x01" not in title and "]]>" in title


def test_a_list_of_poses_is_a_contact_sheet(tmp_path):
    frames_rig(tmp_path)  # frames.gltf, which the pose file names
    poses = tmp_path / "poses.json"
    poses.write_text(
        json.dumps(
            [{"model": "frames.gltf", "joints": {"A": {"euler": [0, 0, a]}}} for a in (0, 90)]
        )
    )
    out = tmp_path / "sheet.svg"
    assert run("render", "--pose", poses, "-o", out).exit_code == 0
    root = ET.parse(out).getroot()
    titles = [t.text for t in root.iter(SVG + "text") if t.get("class") == "frame-title"]
    assert titles == ["pose 0", "pose 1"]
    # pose 1 turns A by 90° about z: B swings from straight up (world (0, 2)) to (-1, 1)
    for f, b in ((0, (0.0, 2.0)), (1, (-1.0, 1.0))):
        m = markers(root, f)
        xy = np.array([[0.0, 0.0], [0.0, 1.0], b])
        _, worst = fit_residual(xy, np.array([m[i] for i in range(3)]))
        assert worst < 0.02


def test_a_failed_render_leaves_the_previous_output(tmp_path):
    path = frames_rig(tmp_path)
    out = tmp_path / "keep.svg"
    out.write_text("previous")
    r = run("render", path, "--skin", "7", "-o", out)
    assert (
        r.exit_code == 2 and r.output.startswith("skelcli: error: ") and r.output.count("\n") == 1
    )
    assert out.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "frames.gltf",
        "keep.svg",
    ]  # no temporary left
    assert run("render", path, "-o", out).exit_code == 0 and out.read_text().startswith("<?xml")


@pytest.mark.parametrize("name", ["Fox", "RiggedSimple", "SimpleSkin"])
def test_bind_overlay_of_a_quantized_skin_is_at_rest(name):
    """KHR_mesh_quantization tools fold the positions' dequantization into the IBMs: the bind
    pose check accepts (no SK305) is drawn where the rig rests, not in the quantized space."""
    from skelcli import load
    from skelcli.commands.render import bind_frames

    path = Path(__file__).resolve().parent.parent / "fixtures/compressed/models"
    asset = load(str(path / f"{name}.quantize.glb"))
    sk = asset.skeleton(0)
    rest = sk.world()[0]
    bind = bind_frames(asset, sk, rest)
    drawn = np.isfinite(bind).all(axis=(1, 2))
    assert drawn.sum() == len(sk.skin_joints())
    size = max(1.0, float(np.abs(rest[:, :3, 3]).max()))
    assert np.abs(bind[drawn, :3, 3] - rest[drawn, :3, 3]).max() <= 1e-4 * size
