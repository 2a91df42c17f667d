"""`skelcli retarget`: numbers against three-vrm's createVRMAnimationClip (run with Node.js, the
reference implementation of VRMA -> VRM), against skelcli's own FK of the written file, and
against a world-space identity computed here: where the rigs' other nodes are static, a bone's
world rotation on the target is the source's world change applied to the target's rest,
``world_t(b) = world_s(b) · W_s(b)⁻¹ · W_t(b)`` (folded bones included).

Skips the engine comparisons when node or tests/retarget/node_modules is absent
(``cd tests/retarget && npm install``)."""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from gltfgen import Buffer, glb

import skelcli
from skelcli.cli import cli
from skelcli.model.humanoid.bones import BONE_NAMES, ancestor_bone
from skelcli.model.humanoid.resolve import humanoid
from skelcli.model.rotations import (
    matrix_to_quat,
    quat_angle,
    quat_from_axis_angle,
    quat_mul,
    quat_to_matrix,
)

HERE = Path(__file__).parent / "retarget"
CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus" / "vrm"
if not CORPUS.is_dir():  # the same two files are kept in fixtures/vrm (with their license)
    CORPUS = Path(__file__).resolve().parents[1] / "fixtures" / "vrm"
VRM = CORPUS / "VRMC_materials_mtoon_UV_Animation_Test.vrm"
VRMA = CORPUS / "test.vrma"
F32 = 2e-6  # float32 keys and three.js' float32 arithmetic, accumulated over ~10 bones


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"shared corpus file absent: {path}")
    return path


def engine(*args: str):
    if shutil.which("node") is None:
        pytest.skip("node is not installed")
    if not (HERE / "node_modules" / "@pixiv" / "three-vrm-animation").is_dir():
        pytest.skip("three-vrm not installed (cd tests/retarget && npm install)")
    r = subprocess.run(
        ["node", str(HERE / "engine.mjs"), *args], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def read_glb(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    bn = struct.unpack_from("<I", data, 20 + n)[0] if len(data) > 28 + n else 0
    return doc, data[28 + n : 28 + n + bn]


def rewrite(src: Path, out: Path, edit) -> Path:
    doc, binary = read_glb(src)
    edit(doc)
    out.write_bytes(glb(doc, binary))
    return out


def run(*args: str) -> str:
    r = CliRunner().invoke(cli, list(args))
    assert r.exit_code == 0, r.output
    return r.output


# ------------------------------------------------------------------ VRMA files made here
def rand_quat(rng, n=()):
    q = rng.normal(size=(*np.atleast_1d(n), 4)) if n != () else rng.normal(size=4)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def make_vrma(
    path: Path,
    seed: int,
    bones=None,
    keys: int = 6,
    duration: float = 2.0,
    parent_node: bool = True,
) -> Path:
    """A VRMA of the sample VRM's T-pose (world positions), every node with a random rest
    rotation, every bone animated (own key times each), the hips translated; a rotated,
    shifted non-humanoid parent above the hips."""
    rng = np.random.default_rng(seed)
    asset = skelcli.load(need(VRM))
    h = humanoid(asset)
    world = {b: asset.node_world(n)[0] for b, n in h.nodes.items()}
    bones = [b for b in BONE_NAMES if b in h.nodes and (bones is None or b in bones)]
    idx = {b: i for i, b in enumerate(bones)}
    rest_w = {}
    for b in bones:
        m = np.eye(4)
        m[:3, :3] = quat_to_matrix(rand_quat(rng))
        m[:3, 3] = world[b][:3, 3]
        rest_w[b] = m
    root = np.eye(4)
    root[:3, :3] = quat_to_matrix(quat_from_axis_angle(np.array([0.3, 1.0, 0.2]), 0.7))
    root[:3, 3] = [0.1, 0.05, -0.2]
    nodes, buf = [], Buffer()

    def accessor(a, atype, bounds=False):
        return buf.accessor(np.asarray(a, np.float32), atype, bounds=bounds)

    def parent_bone(b):
        return ancestor_bone(b, idx)

    for b in bones:
        p = parent_bone(b)
        pw = rest_w[p] if p else root if parent_node else np.eye(4)
        local = np.linalg.inv(pw) @ rest_w[b]
        nodes.append(
            {
                "name": b,
                "translation": local[:3, 3].tolist(),
                "rotation": matrix_to_quat(local[:3, :3]).tolist(),
            }
        )
    for b in bones:
        p = parent_bone(b)
        if p:
            nodes[idx[p]].setdefault("children", []).append(idx[b])
    samplers, channels = [], []
    for b in bones:
        t = np.sort(rng.uniform(0, duration, keys))
        t[0], t[-1] = 0.0, duration
        rest_q = np.array(nodes[idx[b]]["rotation"])
        q = quat_mul(rest_q, rand_quat(rng, keys) * [0.6, 0.6, 0.6, 1.0])
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
        samplers.append({"input": accessor(t, "SCALAR", True), "output": accessor(q, "VEC4")})
        channels.append(
            {"sampler": len(samplers) - 1, "target": {"node": idx[b], "path": "rotation"}}
        )
    t = np.linspace(0, duration, keys)
    x = np.array(nodes[idx["hips"]]["translation"]) + rng.normal(scale=0.1, size=(keys, 3))
    samplers.append({"input": accessor(t, "SCALAR", True), "output": accessor(x, "VEC3")})
    channels.append(
        {"sampler": len(samplers) - 1, "target": {"node": idx["hips"], "path": "translation"}}
    )
    scene_roots = [idx["hips"]]
    if parent_node:
        m = root
        nodes.append(
            {
                "name": "Root",
                "children": [idx["hips"]],
                "translation": m[:3, 3].tolist(),
                "rotation": matrix_to_quat(m[:3, :3]).tolist(),
            }
        )
        scene_roots = [len(nodes) - 1]
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": scene_roots}],
        "nodes": nodes,
        "animations": [{"name": f"clip{seed}", "channels": channels, "samplers": samplers}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [buf.buffer(None)],
        "extensionsUsed": ["VRMC_vrm_animation"],
        "extensions": {
            "VRMC_vrm_animation": {
                "specVersion": "1.0",
                "humanoid": {"humanBones": {b: {"node": idx[b]} for b in bones}},
            }
        },
    }
    path.write_bytes(glb(doc, bytes(buf.data)))
    return path


def without_bones(src: Path, out: Path, drop: set[str]) -> Path:
    def edit(doc):
        hb = doc["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"]
        for b in drop:
            hb.pop(b, None)

    return rewrite(src, out, edit)


OPTIONAL = {
    "chest",
    "neck",
    "leftShoulder",
    "rightShoulder",
    "leftToes",
    "rightToes",
    "jaw",
    *[b for b in BONE_NAMES if any(f in b for f in ("Thumb", "Index", "Middle", "Ring", "Little"))],
}


def times_of(duration=2.0):
    return [0.0, 0.07, 0.31, 0.5, 0.77, 1.0, 1.234, 1.5, 1.9]


def skel_world(path: Path, anim: int, ts, nodes: dict[str, int]):
    asset = skelcli.load(path)
    clip = asset.clips[anim]
    return {b: asset.node_world(n, np.array(ts), clip) for b, n in nodes.items()}


def target_nodes(path: Path) -> dict[str, int]:
    return humanoid(skelcli.load(path)).nodes


# ------------------------------------------------------------------ VRMA -> VRM vs three-vrm
@pytest.mark.parametrize("seed", [1, 2])
def test_vrma_to_vrm_equals_three_vrm(tmp_path, seed):
    vrma = make_vrma(tmp_path / "a.vrma", seed)
    out = tmp_path / "out.vrm"
    run("retarget", str(vrma), str(need(VRM)), "-o", str(out))
    ts = times_of()
    ref = engine("vrm", str(VRM), str(vrma), ",".join(map(repr, ts)))
    nodes = target_nodes(VRM)
    asset = skelcli.load(out)
    three = engine("gltf", str(out), str(len(asset.clips) - 1), ",".join(map(repr, ts)))
    ours = skel_world(out, len(asset.clips) - 1, ts, nodes)
    worst = {"three": 0.0, "fk": 0.0}
    for b, n in nodes.items():
        q_ref = np.array([f[0] for f in ref[b]])
        p_ref = np.array([f[1] for f in ref[b]])
        q_three = np.array([f[0] for f in three[n]])
        q_fk = matrix_to_quat(ours[b][:, :3, :3])
        worst["three"] = max(worst["three"], quat_angle(q_three, q_ref).max())
        worst["fk"] = max(worst["fk"], quat_angle(q_fk, q_ref).max())
        assert np.abs(ours[b][:, :3, 3] - p_ref).max() < 1e-5, b
    assert worst["three"] < F32 and worst["fk"] < F32, worst


def test_test_vrma_to_vrm_equals_three_vrm(tmp_path):
    """three-vrm's own example. Its keys are written to 4 digits (|q| = 0.99998): skelcli
    interpolates them as unit quaternions (Appendix C), three.js slerps them as written, which
    moves the result between keys by up to ~2e-5 rad; at the keys the two agree to float32."""
    out = tmp_path / "out.vrm"
    run("retarget", str(need(VRMA)), str(need(VRM)), "-o", str(out))
    ts = [0.0, 0.4, 1.1, 2.5, 2.9]
    ref = engine("vrm", str(VRM), str(VRMA), ",".join(map(repr, ts)))
    ours = skel_world(out, 0, ts, target_nodes(VRM))
    for b, w in ours.items():
        q_ref = np.array([f[0] for f in ref[b]])
        err = quat_angle(matrix_to_quat(w[:, :3, :3]), q_ref)
        assert err[[0, 3, 4]].max() < F32 and err.max() < 5e-5, b


def test_target_without_optional_bones_equals_three_vrm_on_its_bones(tmp_path):
    """three-vrm drops the tracks of bones the target lacks: on a clip of only the target's
    bones the two agree exactly."""
    target = without_bones(need(VRM), tmp_path / "reduced.vrm", OPTIONAL)
    kept = [b for b in BONE_NAMES if b not in OPTIONAL]
    vrma = make_vrma(tmp_path / "a.vrma", 5, bones=kept)
    out = tmp_path / "out.vrm"
    run("retarget", str(vrma), str(target), "-o", str(out))
    ts = times_of()
    ref = engine("vrm", str(target), str(vrma), ",".join(map(repr, ts)))
    for b, w in skel_world(out, 0, ts, target_nodes(target)).items():
        q_ref = np.array([f[0] for f in ref[b]])
        assert quat_angle(matrix_to_quat(w[:, :3, :3]), q_ref).max() < F32, b


def world_identity_error(src: Path, src_clip: int, tgt: Path, out: Path, ts) -> float:
    """max angle between world_t(b) and world_s(b)·W_s(b)⁻¹·W_t(b) over the shared bones."""
    hs = humanoid(skelcli.load(src))
    ht = target_nodes(tgt)
    s = skel_world(src, src_clip, ts, hs.nodes)
    asset_s, asset_t = skelcli.load(src), skelcli.load(tgt)
    o = skel_world(out, len(skelcli.load(out).clips) - 1, ts, ht)
    worst = 0.0
    for b in set(hs.nodes) & set(ht):
        ws = matrix_to_quat(asset_s.node_world(hs.nodes[b])[0, :3, :3])
        wt = matrix_to_quat(asset_t.node_world(ht[b])[0, :3, :3])
        qs = matrix_to_quat(s[b][:, :3, :3])
        expect = quat_mul(quat_mul(qs, ws * [-1, -1, -1, 1]), wt)
        worst = max(worst, quat_angle(matrix_to_quat(o[b][:, :3, :3]), expect).max())
    return worst


def test_target_without_optional_bones_folds_them(tmp_path):
    """Every bone animated, the target lacking optional ones: at the keys (an --fps grid, so
    every track is keyed at once) each target bone's world rotation is the source's world
    change: the folded bones' rotations are carried by their children, the document's rule."""
    target = without_bones(need(VRM), tmp_path / "reduced.vrm", OPTIONAL)
    vrma = make_vrma(tmp_path / "a.vrma", 7, keys=5)
    out = tmp_path / "out.vrm"
    text = run("retarget", str(vrma), str(target), "-o", str(out), "--fps", "10")
    assert "folded chest+neck+head→head" in text
    assert world_identity_error(vrma, 0, target, out, list(np.arange(21) / 10)) < F32


# ------------------------------------------------------------------ rig -> rig
def plain_copy(tmp_path: Path, name="plain.glb", turn=None) -> Path:
    """The sample VRM as a plain glTF (no humanoid map: found automatically), optionally with
    every bone's local frame rotated by ``turn`` (children compensated: same rest positions)."""

    def edit(doc):
        doc.pop("extensions", None)
        doc["extensionsUsed"] = [e for e in doc["extensionsUsed"] if e != "VRMC_vrm"]
        if turn is not None:
            rng = np.random.default_rng(turn)
            nodes = doc["nodes"]
            parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
            extra = {}
            for i in range(len(nodes)):
                extra[i] = rand_quat(rng) if i < 53 else np.array([0, 0, 0, 1.0])
            for i, n in enumerate(nodes):
                r = np.array(n.get("rotation", [0, 0, 0, 1.0]))
                n["rotation"] = quat_mul(r, extra[i]).tolist()  # frame turned: R' = R·E
                if i in parent:  # child expressed in the turned frame: t' = E⁻¹ t, R' = E⁻¹ R
                    e_inv = extra[parent[i]] * [-1, -1, -1, 1]
                    t = np.array(n.get("translation", [0, 0, 0.0]))
                    n["translation"] = (quat_to_matrix(e_inv) @ t).tolist()
                    n["rotation"] = quat_mul(e_inv, n["rotation"]).tolist()

    return rewrite(need(VRM), tmp_path / name, edit)


def test_automatic_map_gives_the_real_maps_result(tmp_path):
    vrma = make_vrma(tmp_path / "a.vrma", 3)
    real, auto = tmp_path / "real.vrm", tmp_path / "auto.glb"
    run("retarget", str(vrma), str(need(VRM)), "-o", str(real))
    run("retarget", str(vrma), str(plain_copy(tmp_path)), "-o", str(auto))
    a, b = skelcli.load(real), skelcli.load(auto)
    ts = np.array(times_of())
    for n in range(len(a.graph.names)):
        assert np.allclose(
            a.node_world(n, ts, a.clips[-1]), b.node_world(n, ts, b.clips[-1]), atol=1e-6
        )


def test_a_rig_onto_itself_reproduces_the_clip(tmp_path):
    vrma = make_vrma(tmp_path / "a.vrma", 4)
    once = tmp_path / "once.vrm"
    run("retarget", str(vrma), str(need(VRM)), "-o", str(once))
    back = tmp_path / "back.vrm"
    run("retarget", str(once), str(once), "-o", str(back), "--animation", "clip4")
    a = skelcli.load(back)
    ts = np.array(times_of())
    for n in range(len(a.graph.names)):
        assert np.allclose(
            a.node_world(n, ts, a.clips[0]), a.node_world(n, ts, a.clips[1]), atol=1e-6
        ), n


def test_rotated_local_frames_give_the_same_world_positions(tmp_path):
    vrma = make_vrma(tmp_path / "a.vrma", 6)
    plain, turned = plain_copy(tmp_path), plain_copy(tmp_path, "turned.glb", turn=11)
    a_rest, b_rest = skelcli.load(plain), skelcli.load(turned)
    for n in range(53):  # same rest positions, different frames
        assert np.allclose(
            a_rest.node_world(n)[0, :3, 3], b_rest.node_world(n)[0, :3, 3], atol=1e-6
        )
    oa, ob = tmp_path / "oa.glb", tmp_path / "ob.glb"
    run("retarget", str(vrma), str(plain), "-o", str(oa))
    run(
        "retarget",
        str(vrma),
        str(turned),
        "-o",
        str(ob),
        "--target-map",
        str(map_of(tmp_path, plain)),
    )
    a, b = skelcli.load(oa), skelcli.load(ob)
    ts = np.array(times_of())
    for n in range(53):
        wa, wb = a.node_world(n, ts, a.clips[-1]), b.node_world(n, ts, b.clips[-1])
        assert np.abs(wa[:, :3, 3] - wb[:, :3, 3]).max() < 1e-5, n


def map_of(tmp_path: Path, model: Path) -> Path:
    h = humanoid(skelcli.load(model), auto=True)
    p = tmp_path / "map.json"
    p.write_text(json.dumps({"bones": {b: {"node": v.node} for b, v in h.bones.items()}}))
    return p


# ------------------------------------------------------------------ output, check, errors
def test_output_keeps_the_target_and_checks_as_clean(tmp_path):
    vrma = make_vrma(tmp_path / "a.vrma", 8)
    out = tmp_path / "out.vrm"
    run("retarget", str(vrma), str(need(VRM)), "-o", str(out))
    doc_in, bin_in = read_glb(VRM)
    doc_out, bin_out = read_glb(out)
    assert bin_out[: len(bin_in)] == bin_in
    assert doc_out["extensions"] == doc_in["extensions"]
    assert {
        k: v
        for k, v in doc_out.items()
        if k not in ("animations", "accessors", "bufferViews", "buffers")
    } == {
        k: v
        for k, v in doc_in.items()
        if k not in ("animations", "accessors", "bufferViews", "buffers")
    }
    assert doc_out["accessors"][: len(doc_in["accessors"])] == doc_in["accessors"]
    anim = doc_out["animations"][-1]
    assert anim["name"] == "clip8"
    for s in anim["samplers"]:
        a = doc_out["accessors"][s["input"]]
        assert "min" in a and "max" in a
    r = CliRunner().invoke(cli, ["check", str(out), "--format", "json"])
    r0 = CliRunner().invoke(cli, ["check", str(VRM), "--format", "json"])
    assert r.exit_code == r0.exit_code == 0

    def codes(text):
        return sorted(
            (f["code"], f.get("pointer", "")) for f in json.loads(text)["files"][0]["findings"]
        )

    assert [c for c in codes(r.output) if "/animations/" not in c[1]] == codes(r0.output)


def test_vrma_output_round_trips(tmp_path):
    vrma = make_vrma(tmp_path / "a.vrma", 9)
    out, again = tmp_path / "out.vrma", tmp_path / "again.vrm"
    first = tmp_path / "first.vrm"
    run("retarget", str(vrma), str(need(VRM)), "-o", str(first))
    run("retarget", str(vrma), str(VRM), "-o", str(out), "--format", "vrma")
    doc, _ = read_glb(out)
    assert "VRMC_vrm_animation" in doc["extensionsUsed"]
    run("retarget", str(out), str(VRM), "-o", str(again))
    a, b = skelcli.load(first), skelcli.load(again)
    ts = np.array(times_of())
    for n in range(53):
        assert np.allclose(
            a.node_world(n, ts, a.clips[-1]), b.node_world(n, ts, b.clips[-1]), atol=2e-6
        ), n
    ref = engine("vrm", str(VRM), str(out), ",".join(map(repr, times_of())))
    for b_, w in skel_world(first, 0, list(ts), target_nodes(VRM)).items():
        q_ref = np.array([f[0] for f in ref[b_]])
        assert quat_angle(matrix_to_quat(w[:, :3, :3]), q_ref).max() < F32, b_


def test_missing_required_bones_are_named(tmp_path):
    target = without_bones(need(VRM), tmp_path / "broken.vrm", {"leftFoot", "head"})
    r = CliRunner().invoke(
        cli, ["retarget", str(need(VRMA)), str(target), "-o", str(tmp_path / "o.vrm")]
    )
    assert r.exit_code == 2
    assert r.output.strip() == (
        f"skelcli: error: {target}: the target's humanoid map lacks required bones: "
        "head, leftFoot (map them with --target-map)"
    )


def test_a_clip_driving_no_mapped_bone_says_so(tmp_path):
    def edit(doc):
        ch = doc["animations"][0]["channels"]
        doc["animations"][0]["channels"] = [c for c in ch if c["target"]["node"] in (51, 52)]

    src = rewrite(need(VRMA), tmp_path / "faces.vrma", edit)
    r = CliRunner().invoke(
        cli, ["retarget", str(src), str(need(VRM)), "-o", str(tmp_path / "o.vrm")]
    )
    assert r.exit_code == 2
    assert "drives no mapped bone" in r.output and r.output.startswith(f"skelcli: error: {src}: ")


def test_output_naming_an_input_is_refused(tmp_path):
    r = CliRunner().invoke(cli, ["retarget", str(need(VRMA)), str(VRM), "-o", str(VRM)])
    assert r.exit_code == 2 and "input" in r.output


def test_glTF_validator_reports_nothing_new(tmp_path):
    from test_fix import validator_issues

    vrma = make_vrma(tmp_path / "a.vrma", 10)
    out, clip = tmp_path / "out.vrm", tmp_path / "clip.vrma"
    run("retarget", str(vrma), str(need(VRM)), "-o", str(out), "--fps", "30")
    run("retarget", str(vrma), str(VRM), "-o", str(clip), "--format", "vrma")
    assert validator_issues(out) - validator_issues(VRM) == set()
    assert {m for m in validator_issues(clip) if m[1] in (0, 1, "Error", "Warning")} == set()
