"""Linear blend skinning (skelcli.model.skinning) and `skelcli pose` export through trimesh."""

from __future__ import annotations

import contextlib
import json
import math
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CORPUS, SHARED, need_shared
from gltfgen import Builder, write_gltf

from skelcli.cli import cli
from skelcli.model import skinning

PRODUCTION = SHARED / "corpus" / "production"
H = math.sqrt(0.5)


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def two_bones(tmp_path, mesh_node_translation=(5.0, 0.0, 0.0)):
    """bone0 at the origin, bone1 one unit up (y); bound at rest (IBM = inverse rest world).
    Four vertices with known weights; the skinned mesh node has a transform, which skinning
    must ignore; an un-skinned triangle on a node at (0, 0, 10)."""
    b = Builder()
    b0 = b.node("bone0")
    b1 = b.node("bone1", translation=[0.0, 1.0, 0.0])
    b.child(b0, b1)
    ibm = np.tile(np.eye(4), (2, 1, 1))
    ibm[1, 1, 3] = -1.0
    b.json["skins"] = [{"joints": [b0, b1], "inverseBindMatrices": b.accessor(ibm, "MAT4")}]
    verts = np.array([[0, 2, 0], [1, 1, 0], [0, 0, 0], [0.5, 1, 0]], dtype=float)
    normals = np.array([[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 0, 1]], dtype=float)
    joints = np.array([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 1, 0, 0]], dtype="u1")
    weights = np.array(
        [[0.5, 0.5, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0], [0.25, 0.75, 0, 0]], dtype=float
    )
    prim = {
        "attributes": {
            "POSITION": b.accessor(verts),
            "NORMAL": b.accessor(normals),
            "JOINTS_0": b.accessor(joints),
            "WEIGHTS_0": b.accessor(weights),
        },
        "indices": b.accessor(np.array([0, 1, 3, 1, 2, 3], dtype="<u2")),
    }
    tri = {
        "attributes": {
            "POSITION": b.accessor(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float))
        }
    }
    b.json["meshes"] = [
        {"name": "skin", "primitives": [prim]},
        {"name": "tri", "primitives": [tri]},
    ]
    body = b.node("body", mesh=0, skin=0, translation=list(mesh_node_translation))
    prop = b.node("prop", mesh=1, translation=[0.0, 0.0, 10.0], rotation=[0.0, 0.0, H, H])
    b.json["scenes"][0]["nodes"] = [b0, body, prop]
    return write_gltf(tmp_path / "two.gltf", b.finish())


# by hand, bone1 turned 90° about z: its skinning matrix is T(0,1,0)·Rz(90°)·T(0,-1,0),
# which maps (x, y, z) to (1 - y, 1 + x, z); bone0's is the identity
def bone1(p):
    x, y, z = p
    return np.array([1 - y, 1 + x, z])


EXPECTED = np.array(
    [
        0.5 * np.array([0, 2, 0]) + 0.5 * bone1([0, 2, 0]),  # (-0.5, 1.5, 0)
        bone1([1, 1, 0]),  # bone1 only: (0, 2, 0)
        [0, 0, 0],
        0.25 * np.array([0.5, 1, 0]) + 0.75 * bone1([0.5, 1, 0]),  # (0.125, 1.375, 0)
    ]
)


def test_lbs_two_bones_by_hand():
    mats = np.stack([np.eye(4), np.eye(4)])
    rz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], dtype=float)
    mats[1, :3, :3] = rz
    mats[1, :3, 3] = [1, 1, 0]  # = T(0,1,0)·Rz·T(0,-1,0): translation (0,1,0) - Rz·(0,1,0)
    verts = np.array([[0, 2, 0], [1, 1, 0], [0, 0, 0], [0.5, 1, 0]], dtype=float)
    joints = np.array([[0, 1], [1, 0], [0, 0], [0, 1]])
    weights = np.array([[0.5, 0.5], [1, 0], [1, 0], [0.25, 0.75]])
    p, n = skinning.skin(verts, joints, weights, mats, np.array([[1, 0, 0]] * 4, dtype=float))
    assert np.allclose(p, EXPECTED, atol=1e-12)
    assert np.allclose(p[1], [0, 2, 0])
    assert np.allclose(p[0], [-0.5, 1.5, 0]) and np.allclose(p[3], [0.125, 1.375, 0])
    assert np.allclose(n[1], [0, 1, 0])  # normal x turned with bone1
    assert np.allclose(
        n[0], np.array([0.5, 0.5, 0]) / np.linalg.norm([0.5, 0.5, 0])
    )  # blended, normalised


def test_normals_use_the_inverse_transpose():
    m = np.diag(
        [2.0, 1.0, 1.0]
    )  # a stretch along x: the normal of the plane x + y = 0 tilts towards y
    n = skinning.transform_normals(m, np.array([[1.0, 1.0, 0.0]]) / math.sqrt(2))
    want = np.linalg.inv(m).T @ np.array([1.0, 1.0, 0.0])
    assert np.allclose(n[0], want / np.linalg.norm(want))
    mirror = np.diag([-1.0, 1.0, 1.0])
    assert np.allclose(skinning.transform_normals(mirror, np.array([[1.0, 0, 0]])), [[-1.0, 0, 0]])


def test_posed_primitives_of_a_file(tmp_path):
    import skelcli

    path = two_bones(tmp_path)
    asset = skelcli.load(path)
    pose = [{1: {"rotation": np.array([0.0, 0.0, H, H])}}]
    skinned, rigid = skinning.posed_primitives(asset, pose=pose)
    assert skinned.skinned and not rigid.skinned
    assert np.allclose(
        skinned.vertices, EXPECTED, atol=1e-6
    )  # the mesh node's (5, 0, 0) is ignored
    assert np.allclose(skinned.normals[0], np.array([0.5, 0.5, 0]) / math.sqrt(0.5))
    assert skinned.faces.tolist() == [[0, 1, 3], [1, 2, 3]]
    # the prop: Rz(90°) then up to z = 10: (1,0,0) -> (0,1,10), (0,1,0) -> (-1,0,10)
    assert np.allclose(rigid.vertices, [[0, 0, 10], [0, 1, 10], [-1, 0, 10]], atol=1e-6)
    rest = skinning.posed_primitives(asset)[0]
    assert np.allclose(rest.vertices, [[0, 2, 0], [1, 1, 0], [0, 0, 0], [0.5, 1, 0]], atol=1e-6)


def trimesh_or_skip():
    return pytest.importorskip("trimesh", reason="the [mesh] extra (trimesh) is not installed")


@pytest.mark.parametrize("ext", ["glb", "gltf", "ply", "obj"])
def test_export_loads_back_in_trimesh(tmp_path, ext):
    trimesh = trimesh_or_skip()
    two_bones(tmp_path)
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"model": "two.gltf", "joints": {"bone1": {"euler": [0, 0, 90]}}}))
    out = tmp_path / f"posed.{ext}"
    r = run("pose", "--pose", pose, "-o", out)
    assert r.exit_code == 0, r.output
    loaded = trimesh.load(out, process=False, force="scene" if ext in ("glb", "gltf") else "mesh")
    if ext in ("glb", "gltf"):
        geoms = loaded.geometry
        assert sorted(len(g.vertices) for g in geoms.values()) == [3, 4]
        skin = next(g for g in geoms.values() if len(g.vertices) == 4)
        placed = loaded.to_geometry()
        assert len(placed.vertices) == 7
        assert np.allclose(np.sort(skin.vertices, axis=0), np.sort(EXPECTED, axis=0), atol=1e-5)
    else:
        assert len(loaded.vertices) == 7
        assert np.allclose(loaded.vertices[:4], EXPECTED, atol=1e-5)


def test_skeleton_adds_one_cylinder_per_bone(tmp_path):
    trimesh = trimesh_or_skip()
    out = tmp_path / "rig.glb"
    assert run("pose", two_bones(tmp_path), "--skeleton", "-o", out).exit_code == 0
    scene = trimesh.load(out, process=False, force="scene")
    bones = [g for name, g in scene.geometry.items() if name.startswith("bone")]
    assert len(bones) == 1  # one bone: bone0 -> bone1
    b = scene.dump(concatenate=False)
    cyl = next(g for g in b if len(g.vertices) not in (3, 4))
    assert np.allclose(cyl.bounds[:, 1], [0.0, 1.0], atol=1e-6)  # from y = 0 to y = 1


def test_missing_trimesh_is_one_line_saying_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "trimesh", None)  # import trimesh -> ImportError
    r = CliRunner().invoke(cli, ["pose", str(two_bones(tmp_path)), "-o", str(tmp_path / "x.glb")])
    assert r.exit_code == 2
    assert r.output.count("\n") == 1 and "pip install 'skelcli[mesh]'" in r.output
    assert not (tmp_path / "x.glb").exists()


def test_outputs_atomic_and_never_over_the_input(tmp_path):
    trimesh_or_skip()
    path = two_bones(tmp_path)
    before = path.read_bytes()
    r = run("pose", path, "-o", tmp_path / "two.gltf")
    assert r.exit_code == 2 and "refusing to overwrite" in r.output and path.read_bytes() == before
    r = run("pose", path, "-o", tmp_path / "x.fbx")
    assert (
        r.exit_code == 2 and "pose writes .glb, .gltf, .obj, .ply, .stl files, not .fbx" in r.output
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["two.gltf"]  # no temporary left behind


def test_rest_pose_of_a_bind_pose_model_reproduces_the_bind_vertices(tmp_path):
    """Fox: world(j)·IBM(j) is the identity at rest (to float32 precision), so posing it at
    rest gives back the stored POSITION data, read independently with pygltflib."""
    need_shared()
    from reference import Reference

    import skelcli

    path = CORPUS / "Fox" / "Fox.gltf"
    asset = skelcli.load(path)
    sk = asset.skeleton(0)
    assert np.abs(sk.skinning(sk.world())[0] - np.eye(4)).max() < 1e-4
    ref = Reference(str(path))
    stored = np.array(ref.accessor(ref.g.meshes[0].primitives[0].attributes.POSITION))
    (posed,) = skinning.posed_primitives(asset)
    assert posed.skinned and posed.vertices.shape == stored.shape
    size = np.abs(stored).max()
    assert np.abs(posed.vertices - stored).max() < 1e-5 * size
    moved = skinning.posed_primitives(asset, [0.5], asset.animation("Run"))[0]
    assert np.abs(moved.vertices - stored).max() > 0.01 * size  # and an animation does move it


def test_every_real_model_poses_and_exports(tmp_path):
    need_shared()
    trimesh = trimesh_or_skip()
    models = sorted(CORPUS.glob("*/*.gltf")) + sorted(PRODUCTION.glob("*/*.glb"))
    for path in models:
        out = tmp_path / (path.stem + ".glb")
        r = run("pose", path, "-o", out)
        assert r.exit_code == 0, (path, r.output)
        import skelcli

        if skelcli.load(path).clips:  # and at a time of the first clip
            assert (
                run("pose", path, "-a", "0", "-t", "0.5", "-o", tmp_path / "a.obj").exit_code == 0
            )
        want = sum(
            len(p.vertices)
            for p in skinning.posed_primitives(skelcli.load(path))
            if p.faces is not None and len(p.faces)
        )
        scene = trimesh.load(out, process=False, force="scene")
        assert sum(len(g.vertices) for g in scene.geometry.values()) == want, path
        assert run("pose", path, "--skeleton", "-o", tmp_path / (path.stem + ".ply")).exit_code == 0


def test_a_failed_export_leaves_the_previous_output(tmp_path, monkeypatch):
    trimesh_or_skip()
    from skelcli.output import atomic as output

    path = two_bones(tmp_path)
    out = tmp_path / "keep.glb"
    out.write_bytes(b"previous")
    real = output.atomic_output

    class Full:  # the disk fills up half-way through the write
        def __init__(self, f):
            self.f = f

        def write(self, data):
            self.f.write(data[: len(data) // 2])
            raise OSError(28, "No space left on device")

    @contextlib.contextmanager
    def failing(*a, **k):
        with real(*a, **k) as f:
            yield Full(f)

    monkeypatch.setattr(output, "atomic_output", failing)
    r = CliRunner().invoke(cli, ["pose", str(path), "-o", str(out)])
    assert r.exit_code == 2 and out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.glb", "two.gltf"]
