"""`skelcli fix`: every repair on planted defects, in the three containers (.gltf with data: URIs,
.gltf with an external .bin, .glb), and on real models where the rule fires. For each: `check`
clean for the rule after, the glTF-Validator reports nothing new, `fk` at rest and at every key
time unchanged (except where the repair's purpose is to change it), and the bytes no edit claims
are identical (JSON text between the edited spans; buffers outside the edited elements)."""

from __future__ import annotations

import base64
import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CORPUS, FIXTURES, REPO, SHARED
from gltfgen import Builder, data_uri, glb, rig

from skelcli.cli import cli
from skelcli.commands.check.findings import Options
from skelcli.commands.check.lint import lint_file
from skelcli.commands.fix.repairs import plan
from skelcli.file.accessors import read_accessor
from skelcli.file.document import Document
from skelcli.model.loader import load
from skelcli.model.transforms import unit_quaternions

LINT = FIXTURES / "lint"
PRODUCTION = SHARED / "corpus" / "production"
VALIDATOR = REPO / "tests" / "validator"
CONTAINERS = ("data", "bin", "glb")


# ------------------------------------------------------------------ helpers
def run(*args) -> tuple[int, str]:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    return r.exit_code, r.output


def codes(path: Path, code: str) -> list:
    return [f for f in lint_file(str(path), Options()) if f.code == code]


def convert(src: Path, folder: Path, container: str) -> Path:
    """``src`` (buffer 0 a data: URI) as it is, with an external .bin, or as a .glb."""
    if container == "data":
        return Path(shutil.copy(src, folder / src.name))
    doc = json.loads(src.read_text())
    uri = doc["buffers"][0]["uri"]
    data = base64.b64decode(uri.split(",", 1)[1])
    if container == "bin":
        (folder / f"{src.stem}.bin").write_bytes(data)
        doc["buffers"][0]["uri"] = f"{src.stem}.bin"
        out = folder / src.name
        out.write_text(json.dumps(doc, indent=2))
        return out
    del doc["buffers"][0]["uri"]
    out = folder / f"{src.stem}.glb"
    out.write_bytes(glb(doc, data))
    return out


def fix(src: Path, *options, name: str = "fixed") -> Path:
    out = src.with_name(f"{name}{src.suffix}")
    code, text = run("fix", src, "-o", out, *options)
    assert code == 0, text
    return out


def key_times(path: Path) -> dict[int, np.ndarray]:
    asset = load(path)
    out = {}
    for clip in asset.clips:
        ts = [clip.track(ch).times for ch in clip.channels]
        out[clip.index] = np.unique(np.concatenate(ts)) if ts else np.zeros(0)
    return out


def fk_all(path: Path, unit: bool = False) -> list[np.ndarray]:
    """World matrices of every hierarchy at rest and at every key time of every clip
    (``unit``: with every rotation normalised, as check's frame rules read them)."""
    asset = load(path)
    if unit:
        asset.rest.local[:] = asset.rest.local_unit
    out = []
    for sk in asset.skeletons() or [asset.scene_hierarchy()]:
        out.append(sk.world()[0])
        for a, times in key_times(path).items():
            if times.size:
                out.append(sk.world(times, animation=a))
    return out


def assert_fk_equal(a: list, b: list, tol: float = 1e-6) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=tol)


def json_text(path: Path) -> str:
    raw = path.read_bytes()
    if raw[:4] == b"glTF":
        n = struct.unpack_from("<I", raw, 12)[0]
        return raw[20 : 20 + n].decode("latin-1").rstrip(" ")
    return raw.decode("latin-1")


def assert_untouched(
    src: Path, out: Path, codes_: set[str], options: tuple = (), changed: set[str] = frozenset()
):
    """Every byte outside the edits' spans is the input's: JSON text between spans, buffers outside
    the edited elements; the parsed JSON differs only at ``changed`` pointers (and buffers/N/uri|byteLength)."""
    ed, _ = plan(load(src), codes_, options)
    data, _ = ed.render(str(out))
    assert data == out.read_bytes()  # the file is what the edits render to
    spans = ed.json_spans()
    old, new = json_text(src), json_text(out)
    pos, at = 0, 0
    for s in spans:  # the text between spans is the input's, in order; the spans hold the edits
        seg = old[pos : s.start]
        assert new[at : at + len(seg)] == seg
        at += len(seg)
        assert new.startswith(s.text, at)
        at += len(s.text)
        pos = s.end
    assert new[at:] == old[pos:]
    diffs = _json_diff(json.loads(old), json.loads(new))
    allowed = set(changed)
    stray = {
        d
        for d in diffs
        if not _is_buffer_bookkeeping(d)
        and not any(d == a or d.startswith(a + "/") for a in allowed)
    }
    assert not stray, stray
    # buffers: bytes outside the edited elements are the input's
    a, b = Document(str(src)), Document(str(out))
    for i in range(len(a.array("buffers"))):
        old_b, new_b = bytes(a.buffer(i)), bytes(b.buffer(i))
        mask = np.ones(len(old_b), dtype=bool)
        for s, e in ed.buffer_spans.get(i, []):
            mask[s:e] = False
        common = min(len(old_b), len(new_b))
        assert len(new_b) >= len(old_b)
        ob, nb = np.frombuffer(old_b, np.uint8), np.frombuffer(new_b[:common], np.uint8)
        assert (ob[mask[:common]] == nb[mask[:common]]).all(), (
            f"buffer {i}: untouched bytes changed"
        )


def _is_buffer_bookkeeping(ptr: str) -> bool:
    parts = ptr.split("/")
    return len(parts) == 4 and parts[1] == "buffers" and parts[3] in ("uri", "byteLength")


def _json_diff(a, b, ptr: str = "") -> set[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = set()
        for k in set(a) | set(b):
            out |= _json_diff(a.get(k, _MISSING), b.get(k, _MISSING), f"{ptr}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return (
            set().union(*(_json_diff(x, y, f"{ptr}/{i}") for i, (x, y) in enumerate(zip(a, b))))
            if a
            else set()
        )
    if isinstance(a, list) and isinstance(b, list) and len(b) > len(a) and b[: len(a)] == a:
        return {f"{ptr}/-"}  # appended
    return set() if a == b else {ptr}


_MISSING = object()


def validator_issues(path: Path) -> set[tuple]:
    """(code, severity, pointer) the Khronos glTF-Validator reports, or skip."""
    if shutil.which("node") is None:
        pytest.skip("node is not installed (the glTF-Validator runs on Node.js)")
    if not (VALIDATOR / "node_modules" / "gltf-validator").is_dir():
        pytest.skip("gltf-validator is not installed (cd tests/validator && npm install)")
    r = subprocess.run(
        ["node", str(VALIDATOR / "validate.mjs"), str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    return {(m["code"], m["severity"], m.get("pointer")) for m in json.loads(r.stdout)["messages"]}


def assert_validator_nothing_new(src: Path, out: Path, allow: set[str] = frozenset()) -> None:
    new = {m for m in validator_issues(out) - validator_issues(src) if m[0] not in allow}
    assert not new, new


# ------------------------------------------------------------------ the plain repairs on the lint fixtures
PLAIN = {  # code: pointers the repair may change in the JSON
    "SK206": {"/nodes/4/rotation"},
    "SK308": {"/skins/0/joints", "/accessors/3/count"},
    "SK601": set(),
    "SK608": set(),
    "SK503": set(),
    "SK611": {"/bufferViews/0/byteStride"},  # the view already lies tight: only the member goes
}


@pytest.mark.parametrize("container", CONTAINERS)
@pytest.mark.parametrize("code", sorted(PLAIN))
def test_repair_on_planted_defect(tmp_path, code, container):
    src = convert(LINT / f"{code}.gltf", tmp_path, container)
    assert codes(src, code), "the fixture plants the defect"
    before_bin = sorted((p.name, p.read_bytes()) for p in tmp_path.glob("*.bin"))
    out = fix(src, "--select", code)
    assert out.suffix == src.suffix  # GLB stays GLB
    assert not codes(out, code)
    others = lambda p: sorted((f.code, f.pointer) for f in lint_file(str(p)) if f.code != code)  # noqa: E731
    assert others(out) == others(src)  # nothing else changed for check
    assert_untouched(src, out, {code}, changed=PLAIN[code])
    # fk: unchanged, measured as check's frame rules read rotations (normalised); the input's
    # rotations as written differ only by the non-unit quaternion's scale
    assert_fk_equal(fk_all(out), fk_all(src, unit=code in ("SK206", "SK601")))
    if container == "bin":  # the input's buffer file is untouched; a changed one is a new file
        assert sorted(
            (p.name, p.read_bytes()) for p in tmp_path.glob("*.bin") if p.name == f"{code}.bin"
        ) == [b for b in before_bin if b[0] == f"{code}.bin"]
        uri = json.loads(out.read_text())["buffers"][0]["uri"]
        changed_data = code in ("SK601", "SK608", "SK503")
        assert (uri != f"{code}.bin") == changed_data
        if changed_data:
            assert (tmp_path / uri).is_file()
    assert_validator_nothing_new(src, out)


def test_sk206_normalised_exactly(tmp_path):
    src = convert(LINT / "SK206.gltf", tmp_path, "data")
    out = fix(src)
    q = json.loads(out.read_text())["nodes"][4]["rotation"]
    assert q == [0.0, 0.0, 0.0, 1.0]  # [0, 0, 0, 2] / 2


def test_dry_run_and_diff_write_nothing(tmp_path):
    src = convert(LINT / "SK601.gltf", tmp_path, "glb")
    before = sorted(p.name for p in tmp_path.iterdir())
    code, text = run("fix", src, "--diff")
    assert (
        code == 0 and "SK601 normalise-rotation-keys: 1 change" in text and "+ [0, 0, 0, 1]" in text
    )
    code, text = run("fix", src, "--dry-run")
    assert code == 0 and "(nothing written)" in text and "+ [" not in text
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_output_rules(tmp_path):
    src = convert(LINT / "SK206.gltf", tmp_path, "data")
    raw = src.read_bytes()
    code, text = run("fix", src)
    assert code == 2 and "give -o OUT or --in-place" in text
    code, text = run("fix", src, "-o", src)
    assert code == 2 and "--in-place" in text
    assert src.read_bytes() == raw
    code, text = run("fix", src, "--in-place")
    assert code == 0 and not codes(src, "SK206")
    code, text = run("fix", src, "--recompute-ibm", "--rest-from-bind", "--dry-run")
    assert code == 2 and "pick one" in text


def test_external_buffers_must_stay_beside_the_gltf(tmp_path):
    (tmp_path / "in").mkdir()
    src = convert(LINT / "SK601.gltf", tmp_path / "in", "bin")
    code, text = run("fix", src, "-o", tmp_path / "fixed.gltf")
    assert code == 2 and "same folder" in text


def test_in_place_with_external_buffer_keeps_the_input_bin(tmp_path):
    src = convert(LINT / "SK601.gltf", tmp_path, "bin")
    old_bin = (tmp_path / "SK601.bin").read_bytes()
    assert run("fix", src, "--in-place")[0] == 0
    assert (tmp_path / "SK601.bin").read_bytes() == old_bin
    assert not codes(src, "SK601")
    assert run("fix", src, "--in-place")[1].endswith("nothing to fix.\n")


def test_select_and_ignore(tmp_path):
    doc = json.loads((LINT / "SK206.gltf").read_text())
    assert run("fix", LINT / "SK206.gltf", "--ignore", "SK206", "--dry-run")[1].endswith(
        "nothing to fix.\n"
    )
    assert "SK206" in run("fix", LINT / "SK206.gltf", "--select", "SK2", "--dry-run")[1]
    code, text = run("fix", LINT / "SK206.gltf", "--select", "SK999", "--dry-run")
    assert code == 2 and "unknown rule code" in text
    assert doc == json.loads((LINT / "SK206.gltf").read_text())


# ------------------------------------------------------------------ quantized rotations, CUBICSPLINE, u8 weights
def _anim_doc(values: np.ndarray, interp: str, ctype: str | None = None) -> tuple[dict, bytes]:
    b = Builder()
    root = b.node("root", children=[1])
    b.node("arm", translation=[0.0, 1.0, 0.0])
    b.json["scenes"][0]["nodes"].append(root)
    n = len(values) // (3 if interp == "CUBICSPLINE" else 1)
    t = b.accessor(np.linspace(0.0, 1.0, n))
    b.json.setdefault("accessors", b.buf.accessors)
    if ctype is None:
        out = b.accessor(values)
    else:
        out = b.buf.accessor(np.round(values * 32767).astype("<i2"), "VEC4", normalized=True)
    b.json["animations"] = [
        {
            "samplers": [{"input": t, "output": out, "interpolation": interp}],
            "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}],
        }
    ]
    return b.finish(), bytes(b.bin)


def _q(angle: float, axis=(0.0, 0.0, 1.0)) -> np.ndarray:
    return np.array([*(np.sin(angle / 2) * np.asarray(axis)), np.cos(angle / 2)])


def test_cubicspline_sign_flip_negates_tangents(tmp_path):
    keys = [_q(0.0), -_q(0.5), _q(1.0)]  # key 1 in the other hemisphere
    tans = [np.array([0.0, 0.0, 0.1, 0.0]), np.array([0.0, 0.0, -0.2, 0.05]), np.zeros(4)]
    vals = np.concatenate([[tans[k], keys[k], tans[k] * 0.5] for k in range(3)])
    doc, _ = _anim_doc(vals, "CUBICSPLINE")
    src = tmp_path / "cubic.gltf"
    src.write_text(json.dumps(doc))
    assert codes(src, "SK610") and not codes(src, "SK608")  # CUBICSPLINE flips are their own rule
    out = fix(src, "--select", "SK610")
    assert not codes(out, "SK610")
    got = read_accessor(Document(str(out)), 1)
    want = vals.copy()
    want[3:6] *= -1  # in-tangent, value and out-tangent of key 1
    np.testing.assert_allclose(got, want, atol=1e-7)
    assert_fk_equal(fk_all(out), fk_all(src))  # at key times: q and -q
    assert_untouched(src, out, {"SK610"})


def test_normalized_integer_keys_requantized(tmp_path):
    vals = np.array([_q(0.0), _q(0.4) * 0.6, _q(0.8)])  # key 1 has length 0.6
    doc, _ = _anim_doc(vals, "LINEAR", ctype="i2")
    src = tmp_path / "q16.gltf"
    src.write_text(json.dumps(doc))
    assert codes(src, "SK601")
    out = fix(src, "--select", "SK601")
    raw = read_accessor(Document(str(out)), 1, as_float=False)
    assert raw.dtype.kind in "iu"
    np.testing.assert_array_equal(raw[[0, 2]], np.round(vals[[0, 2]] * 32767))  # untouched keys
    np.testing.assert_array_equal(raw[1], np.round(_q(0.4) * 32767))  # re-quantized in int16
    assert not codes(out, "SK601")
    assert_fk_equal(fk_all(out), fk_all(src), tol=1e-4)  # quantized keys are normalised on reading


def test_ubyte_weights_sum_to_255(tmp_path):
    b = Builder()
    j0 = b.node("j0", children=[1])
    b.node("j1", translation=[0.0, 1.0, 0.0])
    b.json["scenes"][0]["nodes"] += [j0]
    pos = b.accessor(np.array([[0.0, 0, 0], [0, 1, 0], [0, 2, 0]]), "VEC3")
    joints = b.buf.accessor(np.array([[0, 1, 0, 0]] * 3, dtype="u1"), "VEC4")
    weights = b.buf.accessor(
        np.array([[255, 0, 0, 0], [100, 100, 0, 0], [1, 2, 0, 0]], dtype="u1"),
        "VEC4",
        normalized=True,
    )
    b.json["meshes"] = [
        {
            "primitives": [
                {"attributes": {"POSITION": pos, "JOINTS_0": joints, "WEIGHTS_0": weights}}
            ]
        }
    ]
    b.json["skins"] = [{"joints": [0, 1]}]
    b.node("mesh", mesh=0, skin=0)
    b.json["scenes"][0]["nodes"].append(2)
    src = tmp_path / "w8.gltf"
    src.write_text(json.dumps(b.finish()))
    assert codes(src, "SK503")
    out = fix(src, "--select", "SK503")
    w = read_accessor(Document(str(out)), weights, as_float=False)
    np.testing.assert_array_equal(w.sum(axis=1), [255, 255, 255])
    np.testing.assert_array_equal(w, [[255, 0, 0, 0], [128, 127, 0, 0], [85, 170, 0, 0]])
    assert not codes(out, "SK503")
    assert_untouched(src, out, {"SK503"})


# ------------------------------------------------------------------ SK305: --recompute-ibm, --rest-from-bind
def _rig(tmp_path: Path, container: str, ibm: bool = True, offset: float = 0.25) -> Path:
    """The generated rig with joint 2's IBM off its rest pose by ``offset`` (or without IBMs)."""
    doc, data = rig(4, uri="data")
    acc = doc["skins"][0]["inverseBindMatrices"]
    info = doc["accessors"][acc]
    off = doc["bufferViews"][info["bufferView"]]["byteOffset"]
    data = bytearray(data)
    ibm_now = np.frombuffer(bytes(data[off : off + 64 * 4]), "<f4").reshape(4, 4, 4).copy()
    # the rig's IBMs are the inverse of the joints' worlds without the Armature rotation: make them exact
    asset_doc = json.loads(json.dumps(doc))
    asset_doc["buffers"][0]["uri"] = data_uri(data)
    p = tmp_path / "rig0.gltf"
    p.write_text(json.dumps(asset_doc))
    asset = load(p)
    world = asset.skeleton(0).world()[0]
    flat = [asset.skeleton(0).flat_index(j) for j in asset.skin_joints(0)]
    exact = np.linalg.inv(world[flat])
    exact[2, 0, 3] += offset
    data[off : off + 256] = np.swapaxes(exact, 1, 2).astype("<f4").tobytes()
    assert ibm_now.shape == (4, 4, 4)
    if not ibm:
        del doc["skins"][0]["inverseBindMatrices"]
    doc["buffers"][0]["uri"] = data_uri(data)
    p.unlink()
    src = tmp_path / "rig.gltf"
    src.write_text(json.dumps(doc, indent=1))
    return convert(src, tmp_path, container) if container != "data" else src


@pytest.mark.parametrize("container", CONTAINERS)
def test_recompute_ibm_in_place(tmp_path, container):
    src = _rig(tmp_path, container)
    assert codes(src, "SK305")
    out = fix(src, "--recompute-ibm")
    assert not codes(out, "SK305")
    asset = load(out)
    sk = asset.skeleton(0)
    flat = [sk.flat_index(j) for j in asset.skin_joints(0)]
    np.testing.assert_allclose(
        sk.world()[0][flat] @ asset.inverse_bind_matrices(0),
        np.tile(np.eye(4), (4, 1, 1)),
        atol=1e-6,
    )
    assert_fk_equal(fk_all(out), fk_all(src))
    assert_untouched(src, out, set(), ("recompute-ibm",))
    ed, _ = plan(load(src), set(), ("recompute-ibm",))
    assert len(ed.buffer_spans[0]) == 1  # only joint 2's matrix was rewritten
    assert_validator_nothing_new(src, out)


@pytest.mark.parametrize("option", ["recompute-ibm", "rest-from-bind"])
def test_sk305_repairs_read_the_file_once_and_lint_only_the_skins(tmp_path, monkeypatch, option):
    """The skins to repair come from check's skin family on the document already read: the
    same SK305 findings as a whole lint, without reading or linting the file again."""
    from skelcli.commands.check import lint
    from skelcli.commands.fix import repairs

    src = _rig(tmp_path, "data")
    want = {int(f.pointer.split("/")[2]) for f in lint_file(str(src)) if f.code == "SK305"}
    asset = load(src)

    def refused(*args, **kwargs):
        raise AssertionError("the whole file linted again")

    monkeypatch.setattr(lint, "lint_file", refused)
    monkeypatch.setattr(lint, "Document", refused)
    assert want == {0} and repairs._mismatched_skins(asset) == want
    _, done = plan(asset, set(), (option,))
    assert done[0].changes and not done[0].refused


def test_scene_worlds_are_the_one_fk():
    """fix's scene-global worlds (every node, depth order) against a recursive product."""
    from skelcli.commands.fix.repairs import _worlds

    asset = load(REPO / "fixtures" / "models" / "Fox" / "Fox.gltf")
    local, parent = asset.rest.local, asset.graph.parent

    def world(n):
        return local[n] if parent[n] < 0 else world(int(parent[n])) @ local[n]

    got = _worlds(asset, local)
    for n in range(len(local)):
        np.testing.assert_allclose(got[n], world(n), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("container", CONTAINERS)
def test_recompute_ibm_writes_them_where_the_skin_has_none(tmp_path, container):
    src = _rig(tmp_path, container, ibm=False)
    out = fix(src, "--recompute-ibm")
    new = json.loads(json_text(out))
    acc = new["skins"][0]["inverseBindMatrices"]
    assert acc == len(json.loads(json_text(src))["accessors"])  # appended
    asset = load(out)
    sk = asset.skeleton(0)
    flat = [sk.flat_index(j) for j in asset.skin_joints(0)]
    np.testing.assert_allclose(
        np.linalg.inv(asset.inverse_bind_matrices(0)), sk.world()[0][flat], atol=1e-6
    )
    assert_fk_equal(fk_all(out), fk_all(src))
    assert_untouched(
        src,
        out,
        set(),
        ("recompute-ibm",),
        changed={"/skins/0/inverseBindMatrices", "/accessors/-", "/bufferViews/-"},
    )
    assert_validator_nothing_new(src, out)


@pytest.mark.parametrize("container", CONTAINERS)
def test_rest_from_bind(tmp_path, container):
    src = _rig(tmp_path, container)
    out = fix(src, "--rest-from-bind")
    assert not codes(out, "SK305")
    asset = load(out)
    sk = asset.skeleton(0)
    flat = [sk.flat_index(j) for j in asset.skin_joints(0)]
    # the purpose: the rest pose is now the bind pose the IBMs encode
    np.testing.assert_allclose(
        sk.world()[0][flat], np.linalg.inv(asset.inverse_bind_matrices(0)), atol=1e-6
    )
    np.testing.assert_allclose(asset.inverse_bind_matrices(0), load(src).inverse_bind_matrices(0))
    # joint 2 moves by the offset; joint 3, bound where it was, moves back in its parent's frame
    doc = json.loads(json_text(out))
    j2, j3 = asset.skin_joints(0)[2:4]
    np.testing.assert_allclose(doc["nodes"][j2]["translation"], [-0.25, 1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(doc["nodes"][j3]["translation"], [0.25, 1.0, 0.0], atol=1e-6)
    assert_untouched(
        src,
        out,
        set(),
        ("rest-from-bind",),
        changed={f"/nodes/{j2}/translation", f"/nodes/{j3}/translation"},
    )
    assert_validator_nothing_new(src, out)


# ------------------------------------------------------------------ real models
def _need(folder: Path) -> None:
    if not folder.is_dir():
        pytest.skip(f"{folder} is absent (the shared corpus is not beside this checkout)")


@pytest.mark.parametrize("name", ["GodotPlatformerPlayer/player.glb", "RaylibRobot/robot.glb"])
def test_sign_flips_on_production_glbs(tmp_path, name):
    _need(PRODUCTION)
    src = Path(shutil.copy(PRODUCTION / name, tmp_path / Path(name).name))
    assert codes(src, "SK608")
    out = fix(src, "--select", "SK608")
    assert not codes(out, "SK608")
    assert out.stat().st_size == src.stat().st_size  # edited in place: same JSON, same BIN size
    assert_fk_equal(fk_all(out), fk_all(src))
    assert_untouched(src, out, {"SK608"})
    assert_validator_nothing_new(src, out)


SK305_MODELS = [
    "03_skinned_cylinder",
    "Animation_Skin_08",
    "Animation_Skin_11",
    "assimp_simple_skin",
]


@pytest.mark.parametrize("option", ["recompute-ibm", "rest-from-bind"])
@pytest.mark.parametrize("name", SK305_MODELS)
def test_bind_repairs_on_corpus_models(tmp_path, name, option):
    _need(CORPUS)
    folder = tmp_path / name
    shutil.copytree(CORPUS / name, folder)
    src = folder / f"{name}.gltf"
    assert codes(src, "SK305")
    out = fix(src, f"--{option}")
    assert not codes(out, "SK305")
    if option == "recompute-ibm":
        assert_fk_equal(fk_all(out), fk_all(src))
    bounds = {
        f"/accessors/{load(src).reader.ref(s.get('inverseBindMatrices'), 'accessors')}/{k}"
        for s in json.loads(json_text(src))["skins"]
        for k in ("min", "max")
    }
    assert_untouched(src, out, set(), (option,), changed=_node_ptrs(out) | bounds)
    assert_validator_nothing_new(src, out)


def _node_ptrs(out: Path) -> set[str]:
    doc = json.loads(json_text(out))
    return {
        f"/nodes/{i}/{k}"
        for i in range(len(doc["nodes"]))
        for k in ("translation", "rotation", "scale", "matrix")
    }


# ------------------------------------------------------------------ the rule registry
def test_rules_mark_fixable():
    _code, text = run("rules")
    lines = {line.split()[0]: line for line in text.splitlines()}
    for c in ("SK206", "SK305", "SK308", "SK503", "SK601", "SK608", "SK610", "SK611", "SK801"):
        assert "  fix  " in lines[c]
    assert "  fix  " not in lines["SK304"]
    _code, text = run("rules", "--format", "json")
    assert {r["code"] for r in json.loads(text) if r["fix"]} == {
        "SK206",
        "SK305",
        "SK308",
        "SK503",
        "SK601",
        "SK608",
        "SK610",
        "SK611",
        "SK801",
    }


def test_check_counts_fixable():
    files = (LINT / "SK206.gltf", LINT / "SK608.gltf", LINT / "SK305.gltf")
    _code, text = run("check", *files, "--min-severity", "info")
    assert text.endswith("2 fixable with `skelcli fix`.\n")  # SK305 needs an option
    _code, text = run("check", *files)  # the SK608 info is not shown: not counted either
    assert text.endswith("1 fixable with `skelcli fix`.\n")
    _code, text = run("check", LINT / "clean.gltf")
    assert "fixable" not in text


def test_unit_quaternions_reference():
    """The fk reference for SK206/SK601 (rotations normalised) is a real normalisation."""
    q = unit_quaternions(np.array([[0.0, 0, 0, 2]]))
    np.testing.assert_allclose(q, [[0, 0, 0, 1]])


def test_two_repairs_on_one_accessor_compose(tmp_path):
    """SK601 then SK608 on the same keys: the second works on the first's result."""
    vals = np.array(
        [_q(0.0), -2.0 * _q(0.4), _q(0.8)]
    )  # key 1: length 2 and in the other hemisphere
    doc, _ = _anim_doc(vals, "LINEAR")
    src = tmp_path / "both.gltf"
    src.write_text(json.dumps(doc))
    assert codes(src, "SK601") and codes(src, "SK608")
    out = fix(src)
    np.testing.assert_allclose(
        read_accessor(Document(str(out)), 1), [_q(0.0), _q(0.4), _q(0.8)], atol=1e-7
    )
    assert not codes(out, "SK601") and not codes(out, "SK608")
    assert_fk_equal(fk_all(out), fk_all(src, unit=True))


# ------------------------------------------------------------------ SK308
def _dup_rig(tmp_path: Path, joint_list: list[int], jdata, wdata, container: str = "data") -> Path:
    """root -> mid -> tip (nodes 1, 2, 3), skin joints ``joint_list``, one skinned triangle."""
    b = Builder()
    b.node("body", mesh=0, skin=0)
    b.node("root", children=[2])
    b.node("mid", translation=[0.0, 1.0, 0.0], children=[3])
    b.node(
        "tip",
        translation=[0.0, 1.0, 0.0],
        rotation=[0.0, 0.0, 0.3826834323650898, 0.9238795325112867],
    )
    b.json["scenes"][0]["nodes"] = [0, 1]
    pos = b.accessor(np.array([[0.0, 0, 0], [0, 1, 0], [0, 2, 0]]), "VEC3")
    j = b.buf.accessor(np.asarray(jdata, dtype="u1"), "VEC4")
    w = b.accessor(np.asarray(wdata, dtype=np.float64), "VEC4")
    depth = {1: 0.0, 2: 1.0, 3: 2.0}
    ibm = np.tile(np.eye(4), (len(joint_list), 1, 1))
    ibm[:, 1, 3] = [-depth[n] for n in joint_list]
    b.json["skins"] = [{"joints": joint_list, "inverseBindMatrices": b.accessor(ibm, "MAT4")}]
    b.json["meshes"] = [
        {"primitives": [{"attributes": {"POSITION": pos, "JOINTS_0": j, "WEIGHTS_0": w}}]}
    ]
    src = tmp_path / "dup.gltf"
    src.write_text(json.dumps(b.finish(), indent=1))
    return convert(src, tmp_path, container) if container != "data" else src


def _skinned(path: Path) -> np.ndarray:
    """Skinned vertex positions at rest and at every key time: Σ w · world(j)·IBM(j) · p."""
    asset = load(path)
    doc = asset.doc
    attrs = doc.json["meshes"][0]["primitives"][0]["attributes"]
    p = read_accessor(doc, attrs["POSITION"])
    jd = read_accessor(doc, attrs["JOINTS_0"], as_float=False)
    wd = read_accessor(doc, attrs["WEIGHTS_0"])
    sk = asset.skeleton(0)
    m = sk.skinning(sk.world())[0]  # (J, 4, 4)
    blend = np.einsum("vk,vkij->vij", wd, m[jd])
    return np.einsum("vij,vj->vi", blend, np.c_[p, np.ones(len(p))])[:, :3]


@pytest.mark.parametrize("container", CONTAINERS)
def test_duplicate_joint_removed_and_indices_renumbered(tmp_path, container):
    # joints [root, mid, mid, tip]: the repeat (index 2) is unweighted; index 3 (tip) becomes 2
    jdata = [[0, 1, 3, 2], [1, 3, 0, 0], [3, 0, 0, 0]]
    wdata = [[0.5, 0.25, 0.25, 0.0], [0.5, 0.5, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
    src = _dup_rig(tmp_path, [1, 2, 2, 3], jdata, wdata, container)
    assert codes(src, "SK308")
    out = fix(src, "--select", "SK308")
    assert not codes(out, "SK308")
    others = lambda p: sorted(f.code for f in lint_file(str(p)) if f.code != "SK308")  # noqa: E731
    assert (
        others(out) == others(src) == ["SK305", "SK506"]
    )  # the rig's tip is bound unrotated: each joint skins apart; joint 2 at weight 0 (SK506)
    doc = json.loads(json_text(out))
    assert doc["skins"][0]["joints"] == [1, 2, 3]
    ibm_acc = doc["skins"][0]["inverseBindMatrices"]
    assert doc["accessors"][ibm_acc]["count"] == 3
    raw = read_accessor(
        Document(str(out)),
        doc["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"],
        as_float=False,
    )
    np.testing.assert_array_equal(
        raw, [[0, 1, 2, 1], [1, 2, 0, 0], [2, 0, 0, 0]]
    )  # weightless 2 -> mid
    np.testing.assert_allclose(load(out).inverse_bind_matrices(0)[:, 1, 3], [0.0, -1.0, -2.0])
    np.testing.assert_allclose(_skinned(out), _skinned(src), atol=1e-6)  # the mesh does not move
    assert_fk_equal(fk_all(out), fk_all(src))
    assert_untouched(
        src, out, {"SK308"}, changed={"/skins/0/joints", f"/accessors/{ibm_acc}/count"}
    )
    assert_validator_nothing_new(src, out)


def test_duplicate_joint_in_use_is_refused(tmp_path):
    src = _dup_rig(tmp_path, [1, 2, 3, 2], [[0, 3, 0, 0]] * 3, [[0.5, 0.5, 0.0, 0.0]] * 3)
    raw = src.read_bytes()
    code, text = run("fix", src, "-o", tmp_path / "out.gltf")
    assert code == 1
    assert (
        "not fixed: /skins/0/joints: the repeat is used (/meshes/0/primitives/0: vertex 0 is weighted "
        "to joint index 3)" in text
    )
    assert src.read_bytes() == raw and not (tmp_path / "out.gltf").exists()


def test_new_buffer_file_name_is_a_valid_uri(tmp_path):
    """A changed external buffer is a new file named after the output, its URI percent-encoded."""
    src = convert(LINT / "SK601.gltf", tmp_path, "bin")
    spaced = tmp_path / "my model.gltf"
    doc = json.loads(src.read_text())
    (tmp_path / "my data.bin").write_bytes((tmp_path / "SK601.bin").read_bytes())
    doc["buffers"][0]["uri"] = "my%20data.bin"
    spaced.write_text(json.dumps(doc))
    out = tmp_path / "my fixed.gltf"
    assert run("fix", spaced, "-o", out)[0] == 0
    uri = json.loads(out.read_text())["buffers"][0]["uri"]
    assert uri.startswith("my%20fixed.") and uri.endswith(".bin") and " " not in uri
    assert not codes(out, "SK601")
    assert_validator_nothing_new(spaced, out)


def test_nothing_to_fix_still_writes_the_output(tmp_path):
    r = CliRunner().invoke(cli, ["fix", str(LINT / "clean.gltf"), "-o", str(tmp_path / "out.gltf")])
    assert r.exit_code == 0 and r.stdout.endswith("nothing to fix.\n")
    assert r.stderr == f"Wrote {tmp_path / 'out.gltf'} (unchanged).\n"
    assert (tmp_path / "out.gltf").read_bytes() == (LINT / "clean.gltf").read_bytes()


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_recompute_ibm_creates_the_first_buffer(tmp_path, suffix):
    """A file with no buffers at all: the IBMs get a new buffer (a .bin file, or the GLB's BIN chunk),
    bufferView and accessor arrays, inserted into the JSON text; nothing else is re-spelled."""
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "a", "children": [1], "translation": [1.0, 0.0, 0.0]},
            {"name": "b", "scale": [2, 2, 2]},
        ],
        "skins": [{"joints": [0, 1]}],
    }
    src = tmp_path / f"bare{suffix}"
    src.write_bytes(glb(doc) if suffix == ".glb" else json.dumps(doc, indent=2).encode())
    out = fix(src, "--recompute-ibm")
    new = json.loads(json_text(out))
    assert new["skins"][0]["inverseBindMatrices"] == 0
    assert new["accessors"] == [
        {
            "bufferView": 0,
            "componentType": 5126,
            "count": 2,
            "type": "MAT4",
            "name": "skin 0 inverse bind matrices",
        }
    ]
    assert new["bufferViews"] == [{"buffer": 0, "byteOffset": 0, "byteLength": 128}]
    assert new["buffers"][0]["byteLength"] == 128 and ("uri" in new["buffers"][0]) == (
        suffix == ".gltf"
    )
    asset = load(out)
    ibm = asset.inverse_bind_matrices(0)
    np.testing.assert_allclose(ibm[0][:3, 3], [-1, 0, 0])
    np.testing.assert_allclose(ibm[1][:3, :3], np.eye(3) / 2)
    assert_untouched(
        src,
        out,
        set(),
        ("recompute-ibm",),
        changed={"/skins/0/inverseBindMatrices", "/accessors", "/bufferViews", "/buffers"},
    )
    assert_validator_nothing_new(src, out)


def test_compressed_keys_are_refused_not_rewritten(tmp_path):
    """EXT_meshopt_compression keys are not edited in place: each refusal is named, exit 1, no output."""
    src = FIXTURES / "compressed" / "models" / "Fox.meshopt.glb"
    assert codes(src, "SK608")
    code, text = run("fix", src, "--select", "SK608", "-o", tmp_path / "out.glb")
    assert code == 1
    lines = text.splitlines()
    assert lines and all(
        "not fixed: /bufferViews/" in line and "compressed bufferView" in line
        for line in lines[:-1]
    )
    assert lines[-1].endswith("nothing fixed.")
    assert not (tmp_path / "out.glb").exists()


# ------------------------------------------------------------------ a file that changes under fix
def _edit_after_plan(monkeypatch, change):
    """``plan`` as fix runs it, then ``change(path)`` on the input: another program writing
    the file between fix's read and its write."""
    import skelcli.commands.fix.repairs as repairs

    real = repairs.plan

    def plan_then_change(asset, *args, **kw):
        out = real(asset, *args, **kw)
        change(asset.doc.path)
        return out

    monkeypatch.setattr(repairs, "plan", plan_then_change)


def _same_size_edit(p: Path) -> None:
    raw = bytearray(p.read_bytes())
    at = raw.index(b'"name"')  # a key renamed in place: same size, every offset kept but one
    raw[at + 1] = ord("N")
    p.write_bytes(bytes(raw))


def _grow(p: Path) -> None:  # text inserted before the nodes: every later offset moves
    raw = p.read_bytes()
    if raw[:4] == b"glTF":
        p.write_bytes(raw + b"\0" * 4)  # bytes after the container: a longer file
    else:
        p.write_bytes(raw.replace(b'"nodes"', b'"extras": {"x": 1}, "nodes"', 1))


@pytest.mark.parametrize("container", ("data", "glb"))
@pytest.mark.parametrize(
    "change",
    [_same_size_edit, _grow, lambda p: p.unlink()],
    ids=["same-size", "resized", "removed"],
)
@pytest.mark.parametrize("mode", ("-o", "--in-place"))
def test_fix_refuses_a_file_changed_since_it_was_read(
    tmp_path, monkeypatch, container, change, mode
):
    src = convert(LINT / "SK206.gltf", tmp_path, container)
    assert codes(src, "SK206")
    out = tmp_path / f"out{src.suffix}"
    after: list[bytes] = []

    def change_and_keep(p: Path) -> None:
        change(p)
        after.append(p.read_bytes() if p.exists() else b"")

    _edit_after_plan(monkeypatch, change_and_keep)
    args = ["-o", out] if mode == "-o" else ["--in-place"]
    code, text = run("fix", src, *args)
    assert code == 2, text
    assert text.startswith(f"skelcli: error: {src}: ") and text.count("\n") == 1, text
    assert "since it was read: nothing written" in text
    assert not out.exists()  # -o: nothing written
    assert (src.read_bytes() if src.exists() else b"") == after[0]  # --in-place: theirs kept
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".bin") == []


def test_fix_copy_of_an_unchanged_file_refused_too(tmp_path, monkeypatch):
    """-o with nothing to fix copies the input: the bytes that were checked, or nothing."""
    src = convert(LINT / "clean.gltf", tmp_path, "glb")
    out = tmp_path / "out.glb"
    _edit_after_plan(monkeypatch, _same_size_edit)
    code, text = run("fix", src, "-o", out)
    assert code == 2 and "changed on disk since it was read" in text and not out.exists()


def test_fix_writes_from_the_bytes_it_read(tmp_path, monkeypatch):
    """The same bytes put back under a new inode (an editor's save) are not a change, and the
    output is the fix of those bytes."""
    src = convert(LINT / "SK206.gltf", tmp_path, "glb")
    expected = fix(src, name="expected").read_bytes()

    def resave(p: Path) -> None:
        data = p.read_bytes()
        p.unlink()
        p.write_bytes(data)

    _edit_after_plan(monkeypatch, resave)
    out = tmp_path / "again.glb"
    code, text = run("fix", src, "-o", out)
    assert code == 0, text
    assert out.read_bytes() == expected


def test_editor_reads_no_file_again(tmp_path):
    """The editor's output comes from the document's bytes: with the file on disk replaced
    (and the check that refuses it skipped), the result is still the fix of what was read."""
    from skelcli.file.edit import Editor

    src = convert(LINT / "SK206.gltf", tmp_path, "glb")
    expected = fix(src, name="expected").read_bytes()
    asset = load(src)
    ed, repairs = plan(asset, {"SK206"})
    assert any(r.changes for r in repairs)
    src.write_bytes(b"glTF" + b"\0" * 60)  # garbage of another size
    asset.doc.verify_unchanged = lambda: None  # what the editor reads, not what it refuses
    assert isinstance(ed, Editor) and ed.render(str(tmp_path / "x.glb"))[0] == expected


# ------------------------------------------------------------------ SK611 on an interleaved view
def _interleaved(tmp_path, shared: bool) -> tuple[Path, dict, bytes, np.ndarray, np.ndarray]:
    """The gltfgen rig with its STEP sampler's key times and translations interleaved in one
    view of stride 16 (a time, then a VEC3); ``shared``: a mesh attribute in that view too."""
    from gltfgen import write_gltf

    doc, _ = rig(4)
    times = np.array([0.0, 0.5, 1.0], dtype="<f4")
    moves = np.array([[0.0, 1.0, 0.0], [0.0, 1.5, 0.0], [0.0, 1.0, 0.0]], dtype="<f4")
    inter = np.zeros((3, 4), dtype="<f4")
    inter[:, 0], inter[:, 1:] = times, moves
    raw = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    raw += b"\0" * (-len(raw) % 4)
    off = len(raw)
    raw += inter.tobytes()
    doc["bufferViews"].append({"buffer": 0, "byteOffset": off, "byteLength": 48, "byteStride": 16})
    v = len(doc["bufferViews"]) - 1
    doc["accessors"] += [
        {
            "bufferView": v,
            "componentType": 5126,
            "count": 3,
            "type": "SCALAR",
            "min": [0],
            "max": [1],
        },
        {"bufferView": v, "byteOffset": 4, "componentType": 5126, "count": 3, "type": "VEC3"},
    ]
    ti, mi = len(doc["accessors"]) - 2, len(doc["accessors"]) - 1
    doc["animations"][0]["samplers"][1] = {"input": ti, "output": mi, "interpolation": "STEP"}
    if shared:  # the translations are also a mesh's positions: that use keeps the strided view
        doc["meshes"] = [{"primitives": [{"attributes": {"POSITION": mi}}]}]
        doc["accessors"][mi].update(min=[0.0, 1.0, 0.0], max=[0.0, 1.5, 0.0])
        doc["nodes"].append({"name": "prop", "mesh": 0})
        doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    doc["buffers"][0] = {"byteLength": len(raw), "uri": data_uri(raw)}
    return write_gltf(tmp_path / "interleaved.gltf", doc), doc, raw, times, moves


def _floats(doc: dict, data: bytes, acc: int, n: int) -> np.ndarray:
    a = doc["accessors"][acc]
    start = doc["bufferViews"][a["bufferView"]].get("byteOffset", 0) + a.get("byteOffset", 0)
    return np.frombuffer(data, "<f4", n, start)


@pytest.mark.parametrize("shared", [False, True], ids=["in-place", "copied"])
def test_sampler_accessors_repacked_out_of_an_interleaved_view(tmp_path, shared):
    """Only samplers use the view: it is rewritten tight in place (no new view, nothing unused);
    a mesh uses it too: the sampler accessors get tight copies appended, the mesh keeps it."""
    src, doc, raw, times, moves = _interleaved(tmp_path, shared)
    found = codes(src, "SK611")
    assert len(found) == 1 and "(and 1 more sampler accessor in it)" in found[0].message
    out = fix(src, "--select", "SK611")
    assert not codes(out, "SK611")
    new = json.loads(out.read_text())
    data = base64.b64decode(new["buffers"][0]["uri"].split(",", 1)[1])
    ti, mi = len(doc["accessors"]) - 2, len(doc["accessors"]) - 1
    v = doc["accessors"][ti]["bufferView"]
    np.testing.assert_array_equal(_floats(new, data, ti, 3), times)
    if not shared:  # (shared: the mesh's accessor stays strided)
        np.testing.assert_array_equal(_floats(new, data, mi, 9).reshape(3, 3), moves)
    if shared:
        assert new["bufferViews"][v] == doc["bufferViews"][v]  # the mesh keeps its view
        assert new["accessors"][ti]["bufferView"] == v + 1  # only samplers read it: moved
        assert new["accessors"][mi] == doc["accessors"][mi]  # the mesh's: kept, samplers copy it
        copy = new["animations"][0]["samplers"][1]["output"]
        assert copy == len(doc["accessors"]) and new["accessors"][copy]["bufferView"] == v + 2
        np.testing.assert_array_equal(_floats(new, data, copy, 9).reshape(3, 3), moves)
        assert data[: len(raw)] == raw  # every old byte kept, the tight copies appended
    else:
        assert len(new["bufferViews"]) == len(doc["bufferViews"])
        assert new["bufferViews"][v] == {
            "buffer": 0,
            "byteOffset": 48 * 0 + doc["bufferViews"][v]["byteOffset"],
            "byteLength": 48,
        }
        assert new["accessors"][mi]["byteOffset"] == 12  # after the 3 times
        start = doc["bufferViews"][v]["byteOffset"]
        assert data[:start] == raw[:start] and len(data) == len(raw)  # only the view's bytes
        assert_untouched(
            src, out, {"SK611"}, changed={f"/bufferViews/{v}", f"/accessors/{mi}/byteOffset"}
        )
    assert_fk_equal(fk_all(out), fk_all(src))
    code = "ANIMATION_SAMPLER_ACCESSOR_WITH_BYTESTRIDE"
    assert (code, 0, "/animations/0/samplers/1/input") in validator_issues(src)
    assert_validator_nothing_new(src, out)
    assert not {m for m in validator_issues(out) if m[0] == code}
