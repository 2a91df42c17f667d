"""Files as pipelines ship them: every command reads a compressed or quantized file
as it reads its decoded twin (written by glTF-Transform with meshoptimizer's and Draco's own
decoders, fixtures/compressed/), KHR_animation_pointer channels animate like node channels,
and dequantized rotation keys are unit quaternions."""

from __future__ import annotations

import json
import sys
from importlib.util import find_spec

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import FIXTURES
from crash import assert_no_crash
from gltfgen import rig, write_gltf

import skelcli
from skelcli.cli import cli
from skelcli.commands.check.lint import lint_file

MODELS = FIXTURES / "compressed" / "models"
PAIRS = [
    (p, p.with_name(p.name.replace(".glb", ".twin.glb")))
    for p in sorted(MODELS.glob("*.glb"))
    if not p.name.endswith(".twin.glb")
    and p.with_name(p.name.replace(".glb", ".twin.glb")).exists()
]
ALL = sorted(p for p in MODELS.glob("*.glb") if not p.name.endswith(".twin.glb"))
# Draco files decode only with the [draco] extra: without it their tests skip (their SK003
# behaviour is tested below with DracoPy blocked)
NEEDS_DRACO = pytest.mark.skipif(
    find_spec("DracoPy") is None, reason="the [draco] extra (DracoPy) is not installed"
)


def _draco(values, name=lambda v: v.name):
    return [pytest.param(v, marks=NEEDS_DRACO) if ".draco." in name(v) else v for v in values]


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert_no_crash(r)
    return r


def findings(path) -> list[tuple[str, str, str]]:
    return sorted((f.code, f.pointer, f.message) for f in lint_file(str(path)))


def test_there_are_pairs_of_every_kind():
    kinds = {p.name.split(".")[1] for p, _ in PAIRS}
    assert {"gltfpack", "meshopt", "draco"} <= kinds, kinds


@pytest.mark.parametrize(
    "packed,twin",
    [pytest.param(a, b, marks=NEEDS_DRACO) if ".draco." in a.name else (a, b) for a, b in PAIRS],
    ids=lambda p: p.name,
)
def test_compressed_reads_as_its_decoded_twin(packed, twin):
    a, b = skelcli.load(packed), skelcli.load(twin)
    assert len(a.clips) == len(b.clips) and a.nskins == b.nskins
    for sa, sb in zip(
        a.skeletons() or [a.scene_hierarchy()], b.skeletons() or [b.scene_hierarchy()]
    ):
        assert sa.nodes.tolist() == sb.nodes.tolist() and sa.parents.tolist() == sb.parents.tolist()
        np.testing.assert_allclose(sa.world(), sb.world(), rtol=1e-9, atol=1e-9)
        for ca, cb in zip(a.clips, b.clips):
            lo, hi = cb.time_range
            ts = np.linspace(lo, hi, 7)
            wa, wb = sa.world(ts, ca), sb.world(ts, cb)
            np.testing.assert_allclose(wa, wb, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(wb).max()))
            if sa.kind == "skin":
                np.testing.assert_allclose(
                    sa.skinning(wa),
                    sb.skinning(wb),
                    rtol=1e-9,
                    atol=1e-9 * max(1.0, np.abs(wb).max()),
                )
    if ".draco." in packed.name:  # the twin's weights are Draco's, now plain floats: their
        # sums are off by up to the quantisation step, which only the Draco file explains
        drop = lambda fs: [f for f in fs if f[0] != "SK503"]  # noqa: E731
        assert drop(findings(packed)) == drop(findings(twin))
        assert {f[1] for f in findings(packed) if f[0] == "SK503"} <= {
            f[1] for f in findings(twin) if f[0] == "SK503"
        }
    else:
        assert findings(packed) == findings(twin)


@pytest.mark.parametrize("path", _draco(ALL), ids=lambda p: p.name)
def test_no_data_errors_on_valid_compressed_files(path):
    codes = {f[0] for f in findings(path)}
    assert not codes & {"SK000", "SK001", "SK002", "SK109"}, codes
    for cmd in (["tree", path, "--json"], ["fk", path, "--format", "json"]):
        assert run(*cmd).exit_code == 0
    tree = json.loads(run("tree", path, "--json").stdout)
    used = set(skelcli.load(path).reader.extensions()[0])
    assert set(tree["extensions"]["used"]) == used
    decodable = {"EXT_meshopt_compression", "KHR_mesh_quantization", "KHR_draco_mesh_compression"}
    assert set(tree["extensions"]["decoded"]) == used & decodable


@pytest.mark.parametrize("kind", _draco(["gltfpack", "meshopt", "draco"], name=lambda k: f".{k}."))
def test_planted_defects_survive_compression(kind):
    """The rig with planted defects (fixtures/compressed/defect_rig.py): the out-of-range joint
    index and the wrong IBM survive every tool; non-normalised weights survive Draco (the
    quantizers renormalise weights)."""
    codes = {f[0] for f in findings(MODELS / f"defects.{kind}.glb")}
    assert {"SK501", "SK305"} <= codes, (kind, codes)
    if kind == "draco":
        assert "SK503" in codes


def test_draco_without_dracopy_says_what_did_not_run(monkeypatch):
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # import DracoPy raises ImportError
    found = lint_file(str(MODELS / "defects.draco.glb"))
    notes = [f for f in found if f.code == "SK003"]
    assert len(notes) == 1 and notes[0].severity == "info"
    assert "KHR_draco_mesh_compression" in notes[0].message and "skelcli[draco]" in notes[0].message
    assert not {"SK501", "SK503", "SK002"} & {f.code for f in found}
    assert run("fk", MODELS / "defects.draco.glb", "--skinning").exit_code == 0  # FK needs no mesh


# ------------------------------------------------------------------ meshopt: hostile views
def _meshopt_file(tmp_path, edit):
    src = MODELS / "SimpleSkin.meshopt.glb"
    from skelcli.file.document import Document

    doc = Document(src)
    js = json.loads(json.dumps(doc.json))
    edit(js)
    from gltfgen import glb

    p = tmp_path / "bad.glb"
    p.write_bytes(glb(js, bytes(doc.bin)))
    return p


def _compressed_views(js):
    return [
        i
        for i, v in enumerate(js["bufferViews"])
        if "EXT_meshopt_compression" in v.get("extensions", {})
    ]


@pytest.mark.parametrize(
    "edit,message",
    [
        (lambda e: e.update(count=e["count"] + 1), "byteLength is"),
        (lambda e: e.update(mode="WAVELET"), "unknown mode"),
        (lambda e: e.update(byteLength=e["byteLength"] - 3), "cannot decode"),
        (lambda e: e.update(byteOffset=10**9), "exceeds buffer"),
    ],
)
def test_corrupt_meshopt_view_is_one_line_and_a_finding(tmp_path, edit, message):
    def apply(js):
        for v in _compressed_views(js):
            edit(js["bufferViews"][v]["extensions"]["EXT_meshopt_compression"])

    p = _meshopt_file(tmp_path, apply)
    r = run("fk", p, "-a", "0", "--skinning")
    assert r.exit_code == 2 and r.stderr.count("\n") == 1 and message in r.stderr
    assert "/bufferViews/" in r.stderr and "EXT_meshopt_compression" in r.stderr
    sk002 = [f for f in lint_file(str(p)) if f.code == "SK002"]
    assert sk002 and all("/bufferViews/" in f.pointer for f in sk002)


# ------------------------------------------------------------------ KHR_animation_pointer
def _as_pointers(doc: dict) -> dict:
    out = json.loads(json.dumps(doc))
    out.setdefault("extensionsUsed", []).append("KHR_animation_pointer")
    for a in out["animations"]:
        for ch in a["channels"]:
            t = ch["target"]
            ch["target"] = {
                "path": "pointer",
                "extensions": {
                    "KHR_animation_pointer": {"pointer": f"/nodes/{t['node']}/{t['path']}"}
                },
            }
    return out


def test_animation_pointer_channels_animate_like_node_channels(tmp_path):
    doc, _ = rig()
    plain = write_gltf(tmp_path / "plain.gltf", doc)
    ptr = _as_pointers(doc)
    ptr["animations"][0]["samplers"].append(dict(ptr["animations"][0]["samplers"][0]))
    ptr["animations"][0]["channels"].append(
        {
            "sampler": 2,
            "target": {
                "path": "pointer",
                "extensions": {
                    "KHR_animation_pointer": {
                        "pointer": "/materials/0/pbrMetallicRoughness/roughnessFactor"
                    }
                },
            },
        }
    )
    pointed = write_gltf(tmp_path / "pointer.gltf", ptr)
    ts = np.linspace(0, 1, 9)
    a, b = skelcli.load(plain).skeleton(0), skelcli.load(pointed).skeleton(0)
    np.testing.assert_array_equal(a.world(ts, 0), b.world(ts, 0))
    assert not np.allclose(b.world(ts, 0)[0], b.world(ts, 0)[-1])  # it does move
    ka = json.loads(run("tree", plain, "-a", "0", "--json").stdout)["hierarchies"][0]["nodes"]
    kb = json.loads(run("tree", pointed, "-a", "0", "--json").stdout)["hierarchies"][0]["nodes"]
    assert [n["kind"] for n in ka] == [n["kind"] for n in kb] and "revolute" in [
        n["kind"] for n in kb
    ]
    notes = [f for f in lint_file(str(pointed)) if f.code == "SK609"]
    assert [(f.pointer, f.message) for f in notes] == [
        (
            "/animations/0",
            "animation 0: 1 KHR_animation_pointer channel targets something other than node "
            "transforms (ignored)",
        )
    ]


def test_animation_pointer_to_a_missing_node_is_an_error(tmp_path):
    doc = _as_pointers(rig()[0])
    doc["animations"][0]["channels"][0]["target"]["extensions"]["KHR_animation_pointer"][
        "pointer"
    ] = "/nodes/99/rotation"
    p = write_gltf(tmp_path / "p.gltf", doc)
    r = run("fk", p, "-a", "0")
    assert (
        r.exit_code == 2
        and "/animations/0/channels/0/target/extensions/KHR_animation_pointer/pointer: "
        "nodes index 99 out of range"
        in r.stderr
    )


# ------------------------------------------------------------------ quantized rotation keys
def test_dequantized_rotation_keys_are_unit_quaternions():
    """Animation_SamplerType_01 stores rotations as normalized integers: the keys are
    renormalised, so joint frames stay orthonormal (as written they were 1.0044 long)."""
    path = FIXTURES / "models" / "Animation_SamplerType_01" / "Animation_SamplerType_01.gltf"
    asset = skelcli.load(path)
    clip = asset.clips[0]
    ch = next(c for c in clip.channels if c.path == "rotation")
    keys = clip.track(ch).values
    np.testing.assert_allclose(np.linalg.norm(keys, axis=-1), 1.0, atol=1e-12)
    raw = asset.reader.read(clip.sampler_refs[ch.sampler][1])
    assert np.abs(np.linalg.norm(raw, axis=-1) - 1).max() > 1e-3  # stored off unit length
    np.testing.assert_allclose(keys, raw / np.linalg.norm(raw, axis=-1, keepdims=True), atol=1e-15)
    world = asset.node_world(ch.node, clip.track(ch).times, clip)
    basis = np.linalg.norm(world[:, :3, :3], axis=-2)
    rest_scale = np.linalg.norm(asset.rest.local[ch.node][:3, :3], axis=-2)
    np.testing.assert_allclose(basis, np.broadcast_to(rest_scale, basis.shape), rtol=1e-9)


@pytest.mark.parametrize("name", ["Fox", "RiggedSimple", "SimpleSkin", "03_all_animations"])
def test_quantized_files_say_what_their_originals_say(name):
    """glTF-Transform's quantize bakes a dequantization scale+offset into the IBMs (and mesh
    nodes): not a bind-pose mismatch (SK305) nor a scaled frame (SK203)."""
    orig = FIXTURES / "models" / name / f"{name}.gltf"
    packed = MODELS / f"{name}.quantize.glb"
    # SK506 aside: quantize writes joint 0 where a weight is 0 (SimpleSkin's zero-weight joint 1)
    codes = lambda p: {f.code for f in lint_file(str(p))} - {"SK506"}  # noqa: E731
    assert codes(packed) == codes(orig)
    a, b = skelcli.load(orig), skelcli.load(packed)
    for sa, sb in zip(a.skeletons(), b.skeletons()):  # the rig itself is untouched
        np.testing.assert_allclose(
            sb.world(), sa.world(), rtol=1e-5, atol=1e-5 * max(1, np.abs(sa.world()).max())
        )


def test_a_real_bind_mismatch_survives_quantization():
    found = {f.code: f for f in lint_file(str(MODELS / "defects.quantize.glb"))}
    assert "SK305" in found and "differs between joints" in found["SK305"].message
