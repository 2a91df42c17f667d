"""Real files: the VRM 1.0 sample and the VRMA of the shared corpus."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from skelcli.model.humanoid import auto_map, read_map
from skelcli.model.humanoid.bones import REQUIRED, V1_TO_V0
from skelcli.model.humanoid.names import conventions, reverse_table
from skelcli.model.humanoid.tpose import check_hierarchy, measure_all, violations

VRM_DIR = Path(__file__).resolve().parents[2] / "shared" / "corpus" / "vrm"
VRM1 = VRM_DIR / "VRMC_materials_mtoon_UV_Animation_Test.vrm"
VRMA = VRM_DIR / "test.vrma"


def glb_json(path: Path) -> dict:
    """The JSON chunk of a GLB file."""
    data = path.read_bytes()
    magic, _version, _length = struct.unpack_from("<III", data, 0)
    assert magic == 0x46546C67
    length, kind = struct.unpack_from("<II", data, 12)
    assert kind == 0x4E4F534A
    return json.loads(data[20 : 20 + length].decode("utf-8"))


def local_matrix(node: dict) -> np.ndarray:
    """glTF node TRS (or matrix) as a 4x4 column-vector matrix."""
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * np.array(node.get("scale", [1, 1, 1]), dtype=np.float64)
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def skeleton_arrays(gltf: dict) -> tuple[list[int], np.ndarray, np.ndarray, list[int]]:
    """Nodes in parent-first order: (order, parents, rest world matrices, node parents)."""
    nodes = gltf["nodes"]
    parent_of = [-1] * len(nodes)
    for i, n in enumerate(nodes):
        for c in n.get("children", []):
            parent_of[c] = i
    order: list[int] = []
    stack = [i for i in range(len(nodes)) if parent_of[i] < 0][::-1]
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(nodes[i].get("children", [])))
    pos = {node: k for k, node in enumerate(order)}
    parents = np.array([pos[parent_of[i]] if parent_of[i] >= 0 else -1 for i in order])
    world = np.zeros((len(order), 4, 4))
    for k, i in enumerate(order):
        loc = local_matrix(nodes[i])
        world[k] = world[parents[k]] @ loc if parents[k] >= 0 else loc
    return order, parents, world, parent_of


def _need(path: Path) -> dict:
    if not path.is_file():
        pytest.skip(f"shared corpus file absent: {path}")
    return glb_json(path)


def _by_node(order: list[int], world: np.ndarray) -> np.ndarray:
    out = np.zeros_like(world)
    out[order] = world
    return out


def test_vrm1_sample_reads_53_bones():
    gltf = _need(VRM1)
    hmap = read_map(gltf)
    assert hmap.source == "VRMC_vrm" and hmap.problems == []
    assert len(hmap.bones) == 53 and set(hmap.bones) >= REQUIRED
    assert "upperChest" not in hmap.bones and "jaw" not in hmap.bones
    for bone in hmap.bones:
        assert hmap.pointers[bone] == f"/extensions/VRMC_vrm/humanoid/humanBones/{bone}"
    # the sample names its nodes after the bones, 0.x thumb style
    assert gltf["nodes"][hmap.bones["leftThumbMetacarpal"]]["name"] == "thumb.proximal.L"


def test_vrm1_sample_is_a_clean_tpose():
    gltf = _need(VRM1)
    hmap = read_map(gltf)
    order, _parents, world, parent_of = skeleton_arrays(gltf)
    assert check_hierarchy(hmap.bones, parent_of, hmap.pointers) == []
    measures = measure_all(hmap.bones, _by_node(order, world))
    assert violations(measures) == []
    facing = [m.value for m in measures if m.name == "facing"]
    assert facing == [pytest.approx(0, abs=1e-3)]
    assert [
        m.value
        for m in measure_all(hmap.bones, _by_node(order, world), "0.x")
        if m.name == "facing"
    ] == [pytest.approx(180, abs=1e-3)]


def test_vrma_reads_its_humanoid():
    gltf = _need(VRMA)
    hmap = read_map(gltf)
    assert hmap.source == "VRMC_vrm_animation" and hmap.problems == []
    assert len(hmap.bones) == 51 and set(hmap.bones) >= REQUIRED
    for bone, node in hmap.bones.items():
        assert gltf["nodes"][node]["name"] == bone
    _order, _parents, _world, parent_of = skeleton_arrays(gltf)
    assert check_hierarchy(hmap.bones, parent_of, hmap.pointers) == []


def test_vrm0_copy_of_the_sample_gives_the_same_map():
    gltf = _need(VRM1)
    real = read_map(gltf).bones
    v0 = {k: v for k, v in gltf.items() if k not in ("extensions", "extensionsUsed")}
    v0["extensionsUsed"] = ["VRM"]
    v0["extensions"] = {
        "VRM": {
            "humanoid": {
                "humanBones": [
                    {"bone": V1_TO_V0[b], "node": n, "useDefaultValues": True}
                    for b, n in real.items()
                ]
            }
        }
    }
    hmap = read_map(v0)
    assert hmap.source == "VRM" and hmap.problems == [] and hmap.bones == real
    both = dict(gltf, extensions={**gltf["extensions"], **v0["extensions"]})
    assert read_map(both).source == "VRMC_vrm"


def _stripped(gltf: dict) -> tuple[list[int], np.ndarray, np.ndarray, dict[str, int]]:
    real = read_map(gltf).bones
    order, parents, world, _ = skeleton_arrays(gltf)
    return order, parents, world, real


@pytest.mark.parametrize("conv", sorted(conventions()))
def test_auto_map_by_convention_names(conv):
    gltf = _need(VRM1)
    order, parents, world, real = _stripped(gltf)
    rev = reverse_table(conventions()[conv])
    bone_of = {n: b for b, n in real.items()}
    names = [rev.get(bone_of.get(node, ""), f"x{k}") for k, node in enumerate(order)]
    am = auto_map(names, parents, world, order)
    assert am.convention == conv
    named = [b for b in real if b in rev]
    # mocap namings (CMU's three, no finger chains) name the body and one finger joint a hand
    assert len(named) >= (25 if conv.startswith("cmu") else 45)
    for bone in named:
        assert am.matches[bone].node == real[bone], bone
        assert am.matches[bone].method == f"name:{conv}"
    # what the convention has no name for (eyes in Unreal/Biped) comes from the shape
    assert am.bones == real
    assert am.missing_required == []


@pytest.mark.parametrize("path", [VRM1, VRMA], ids=["vrm1", "vrma"])
def test_auto_map_by_shape_alone(path):
    gltf = _need(path)
    order, parents, world, real = _stripped(gltf)
    am = auto_map([f"n{k}" for k in range(len(order))], parents, world, order)
    for bone in REQUIRED:
        assert am.matches[bone].node == real[bone], bone
        assert am.matches[bone].method == "skeleton"
    assert am.missing_required == []
    # in practice every bone: fingers, eyes, toes too
    assert am.bones == real
    unmapped = {order[j] for j in am.unmapped_joints}
    assert unmapped == set(range(len(order))) - set(real.values())


def test_auto_map_native_names_of_the_sample():
    # the sample's own names (hips, spine, upper_arm.L, thumb.proximal.L ...)
    # half-match Rigify, whose "spine" is the hips: the shape must win
    gltf = _need(VRM1)
    order, parents, world, real = _stripped(gltf)
    names = [gltf["nodes"][i].get("name", "") for i in order]
    assert auto_map(names, parents, world, order).bones == real
