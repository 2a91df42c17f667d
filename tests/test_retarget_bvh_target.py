"""`retarget` onto a BVH target, written as BVH: the target's own hierarchy with the retargeted
clip as MOTION. Proved against computations independent of skelcli: this suite's numpy FK of
the written text (``test_bvh_input.numpy_fk``: matrices composed in channel order), limb
directions in each rig's own frame (``limbs.py``: median <= 3°, p90 <= 10°, feet), three.js'
BVHLoader where node is installed, and rotation channels worked out by hand."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from limbs import bvh_rest, gltf_world, positions, verdict
from rigvariants import read
from test_bvh_input import _rot, numpy_fk
from test_retarget_rigs import _bones, holds

from skelcli.cli import cli
from skelcli.file.bvh import read_bvh

ROOT = Path(__file__).resolve().parent.parent
BVH = ROOT / "fixtures" / "bvh"
SOLDIER = ROOT / "fixtures" / "models" / "Soldier" / "Soldier.gltf"
VRM = ROOT / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm"
ENGINE = Path(__file__).resolve().parent / "retarget"
MOVING = ["cmu_walk.bvh", "cmu_max_131_03.bvh", "arena_louise.bvh"]  # more than one frame


def run(*args, code: int = 0):
    r = CliRunner().invoke(cli, ["retarget", *map(str, args)], catch_exceptions=False)
    assert r.exit_code == code, r.output
    return r


def _err(r) -> str:
    return r.stderr if hasattr(r, "stderr") else r.output


# ------------------------------------------------------------------ limb directions
def measure_bvh(src: Path, tgt: Path, tmp: Path, clip: int = 0, *args: str) -> dict:
    """Retarget ``src`` onto the BVH ``tgt`` as OUT.bvh; compare limb segments at 12 frames."""
    out = tmp / f"{src.stem}-on-{tgt.stem}.bvh"
    r = run(src, tgt, "-o", out, "-a", clip, *args)
    written = read_bvh(out.read_text())
    assert written.names == read_bvh(tgt.read_text()).names  # the target's own hierarchy
    nf = written.frames.shape[0]
    ks = np.unique(np.linspace(0, nf - 1, 12).round().astype(int))
    start = _clip_start(src, clip)
    at = start + ks * written.frame_time
    bs, bt = _bones(src), _bones(out)
    ps, rs = positions(src, clip, at, bs)
    _, pos = numpy_fk(out)
    pt = {b: pos[ks, n] for b, n in bt.items()}  # OUT's joints are its nodes, in file order
    rest = bvh_rest(out)
    rt = {b: rest[n] for b, n in bt.items()}
    return {
        **verdict(ps, rs, pt, rt),
        "stderr": _err(r),
        "out": out,
    }


def _clip_start(src: Path, clip: int) -> float:
    import skelcli

    return float(skelcli.load(src).clips[clip].time_range[0])


@pytest.mark.parametrize(
    "src,clip,tgt",
    [
        ("cmu_walk.bvh", 0, "arena_louise.bvh"),  # CMU (ZYX) -> Arena (ZXY)
        ("cmu_walk.bvh", 0, "cmu_max_131_03.bvh"),  # onto a rest with the arms hanging down
        ("arena_louise.bvh", 0, "cmu_walk.bvh"),
        ("cmu_max_131_03.bvh", 0, "arena_louise.bvh"),
        ("Soldier.gltf", 3, "cmu_walk.bvh"),  # Mixamo glTF (idle rest, faces -Z) -> CMU
        ("Soldier.gltf", 3, "cmu_max_131_03.bvh"),
        ("Soldier.gltf", 1, "arena_louise.bvh"),
    ],
)
def test_limbs_follow_the_source(src, clip, tgt, tmp_path):
    s = SOLDIER if src == "Soldier.gltf" else BVH / src
    holds(measure_bvh(s, BVH / tgt, tmp_path, clip))


def test_vrm_and_vrma_sources(tmp_path):
    """A VRM source (the Soldier's walk retargeted onto the sample VRM first) and a VRMA."""
    on_vrm = tmp_path / "walking.vrm"
    run(SOLDIER, VRM, "-o", on_vrm, "-a", "Walk")
    doc, _ = read(on_vrm)
    holds(measure_bvh(on_vrm, BVH / "arena_louise.bvh", tmp_path, len(doc["animations"]) - 1))
    vrma = tmp_path / "walk.vrma"
    run(SOLDIER, VRM, "-o", vrma, "-a", "Walk", "--format", "vrma")
    holds(measure_bvh(vrma, BVH / "cmu_walk.bvh", tmp_path, 0))


def test_the_target_rest_pose_is_corrected(tmp_path):
    """cmu_max_131_03's rest hangs the arms down: said, and the limbs still follow (above)."""
    m = measure_bvh(BVH / "cmu_walk.bvh", BVH / "cmu_max_131_03.bvh", tmp_path)
    assert "target rest: arms 90° below the T-pose, corrected" in m["stderr"]
    # the target's zero channels are its rest, arms down: its upper arms must rise as the
    # source's do (cmu_walk's frame 0 holds them near level)
    b = read_bvh(m["out"].read_text())
    sn, sp = numpy_fk(BVH / "cmu_walk.bvh")
    tn, tp = numpy_fk(m["out"])

    def rise(names, pos, a, b):
        d = pos[0, names.index(b)] - pos[0, names.index(a)]
        return np.degrees(np.arcsin(d[1] / np.linalg.norm(d)))

    for s_arm, t_arm in [("LeftArm", "LeftShoulder"), ("RightArm", "RightShoulder")]:
        s_el = s_arm.replace("Arm", "ForeArm")
        t_el = t_arm.replace("Shoulder", "Elbow")
        assert abs(rise(sn, sp, s_arm, s_el) - rise(tn, tp, t_arm, t_el)) < 3.0
    assert b.frames.shape[0] == 120


# ------------------------------------------------------------------ round trips
@pytest.mark.parametrize("name", MOVING)
def test_a_bvh_onto_itself_reproduces_its_motion(name, tmp_path):
    """Every joint whose chain up to the root the humanoid map drives (or that never turns)
    lands where the file puts it; a map pairing every joint by name reproduces every channel."""
    src = BVH / name
    b = read_bvh(src.read_text())
    names, want = numpy_fk(src)
    scale = float(np.abs(want).max())
    out = tmp_path / "self.bvh"
    run(src, src, "-o", out)
    got_names, got = numpy_fk(out)
    assert got_names == names
    mapped = set(_bones(src).values())
    starts = b.channel_starts()
    turns = [
        bool(np.any(b.frames[:, s : s + len(cs)][:, [c.endswith("rotation") for c in cs]]))
        for cs, s in zip(b.channels, starts)
    ]
    held = []
    for j in range(len(names)):
        chain, p = [], j
        while p >= 0:
            chain.append(p)
            p = int(b.parents[p])
        if all(k in mapped or not turns[k] for k in chain[1:]) and (j in mapped or not turns[j]):
            held.append(j)
    assert len(held) >= 0.75 * len(names)
    np.testing.assert_allclose(got[:, held], want[:, held], rtol=0, atol=1e-6 * scale)

    every = tmp_path / "every.json"
    every.write_text(json.dumps({"bones": {n: n for n in names}}))
    out2 = tmp_path / "every.bvh"
    run(src, src, "-o", out2, "--source-map", every, "--target-map", every)
    w = read_bvh(out2.read_text())
    assert w.names == b.names and w.channels == b.channels
    assert list(w.parents) == list(b.parents) and w.frame_time == pytest.approx(b.frame_time)
    np.testing.assert_allclose(w.offsets, b.offsets, rtol=1e-7, atol=1e-6)
    assert [e[0] for e in w.end_sites] == [e[0] for e in b.end_sites]
    np.testing.assert_allclose(w.frames, b.frames, rtol=0, atol=2e-4)  # float32 text, degrees
    _, pos2 = numpy_fk(out2)
    np.testing.assert_allclose(pos2, want, rtol=0, atol=1e-6 * scale)


# ------------------------------------------------------------------ channel orders
TWO = """HIERARCHY
ROOT Root
{{
\tOFFSET 0 0 0
\tCHANNELS {rn} {root}
\tJOINT Arm
\t{{
\t\tOFFSET 0 1 0
\t\tCHANNELS {n} {arm}
\t\tEnd Site
\t\t{{
\t\t\tOFFSET 1 0 0
\t\t}}
\t}}
}}
MOTION
Frames: {frames}
Frame Time: 0.1
{data}
"""
STANDARD = "Xposition Yposition Zposition Zrotation Xrotation Yrotation"


def _two(path: Path, root: str, arm: list[str], rows: list[list[float]]) -> Path:
    data = "\n".join(" ".join(f"{v:g}" for v in r) for r in rows)
    path.write_text(
        TWO.format(
            rn=len(root.split()),
            root=root,
            n=len(arm),
            arm=" ".join(arm),
            frames=len(rows),
            data=data,
        )
    )
    return path


def _pair_by_name(tmp: Path) -> Path:
    m = tmp / "map.json"
    m.write_text(json.dumps({"bones": {"Root": "Root", "Arm": "Arm"}}))
    return m


def _channel_rows(path: Path) -> tuple[dict[str, list[str]], np.ndarray, list[int]]:
    b = read_bvh(path.read_text())
    return dict(zip(b.names, map(list, b.channels))), b.frames, list(b.channel_starts())


# The rotation Rz(90)·Rx(90) maps x->y, y->z, z->x. Worked by hand, it is also Rz(90)·Ry(0)·Rx(90),
# Rx(90)·Rz(0)·Ry(90) and Ry(90)·Rx(0)·Rz(90): the middle angle 0, far from gimbal lock.
HAND = {
    "ZYX": {"Zrotation": 90, "Yrotation": 0, "Xrotation": 90},
    "XZY": {"Xrotation": 90, "Zrotation": 0, "Yrotation": 90},
    "YXZ": {"Yrotation": 90, "Xrotation": 0, "Zrotation": 90},
}


@pytest.mark.parametrize("order", sorted(HAND))
def test_rotation_channels_by_hand(order, tmp_path):
    src = _two(
        tmp_path / "src.bvh",
        STANDARD,
        ["Zrotation", "Xrotation", "Yrotation"],
        [[0] * 9, [1, 2, 3, 0, 0, 30, 90, 90, 0]],  # root at (1,2,3) turned 30° about Y
    )
    # the target lists its root channels interleaved, its arm in ``order``
    root = "Yrotation Xposition Xrotation Yposition Zrotation Zposition"
    tgt = _two(tmp_path / "tgt.bvh", root, [f"{a}rotation" for a in order], [[0] * 9])
    m = _pair_by_name(tmp_path)
    out = tmp_path / "out.bvh"
    run(src, tgt, "-o", out, "--source-map", m, "--target-map", m)
    chans, frames, _ = _channel_rows(out)
    assert chans == {"Root": root.split(), "Arm": [f"{a}rotation" for a in order]}
    want_root = {"Yrotation": 30, "Xposition": 1, "Xrotation": 0, "Yposition": 2}
    want_root.update({"Zrotation": 0, "Zposition": 3})
    np.testing.assert_allclose(frames[1, :6], [want_root[c] for c in chans["Root"]], atol=1e-5)
    np.testing.assert_allclose(frames[1, 6:], [HAND[order][c] for c in chans["Arm"]], atol=1e-5)
    np.testing.assert_allclose(frames[0], 0, atol=1e-6)


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_every_rotation_order_recomposes_the_rotation(order, tmp_path):
    """A general rotation (Rz(30)·Rx(-50)·Ry(70), then a second) written in each order:
    the channels composed back by numpy in the listed order give the same matrix."""
    rows = [[0] * 9, [0, 0, 0, 0, 0, 0, 30, -50, 70], [0, 0, 0, 0, 0, 0, -120, 35, 160]]
    src = _two(tmp_path / "src.bvh", STANDARD, ["Zrotation", "Xrotation", "Yrotation"], rows)
    arm = [f"{a}rotation" for a in order]
    tgt = _two(tmp_path / "tgt.bvh", STANDARD, arm, [[0] * 9])
    m = _pair_by_name(tmp_path)
    out = tmp_path / "out.bvh"
    run(src, tgt, "-o", out, "--source-map", m, "--target-map", m)
    _, frames, _ = _channel_rows(out)
    for f, row in enumerate(rows):
        want = (
            _rot(2, np.array([row[6]])) @ _rot(0, np.array([row[7]])) @ _rot(1, np.array([row[8]]))
        )
        got = np.eye(3)[None]
        for k, c in enumerate(arm):
            got = got @ _rot("XYZ".index(c[0]), np.array([frames[f, 6 + k]]))
        np.testing.assert_allclose(got, want, atol=1e-6)


def test_a_joint_without_rotation_channels_gets_them(tmp_path):
    """A target joint the retarget turns but whose CHANNELS hold none: three rotations are
    added (said on stderr); its untouched joints keep theirs."""
    src = _two(
        tmp_path / "src.bvh",
        STANDARD,
        ["Zrotation", "Xrotation", "Yrotation"],
        [[0] * 9, [0, 0, 0, 0, 0, 0, 0, 40, 0]],
    )
    tgt = _two(tmp_path / "tgt.bvh", STANDARD, [], [[0] * 6])
    m = _pair_by_name(tmp_path)
    out = tmp_path / "out.bvh"
    r = run(src, tgt, "-o", out, "--source-map", m, "--target-map", m)
    chans, frames, _ = _channel_rows(out)
    assert chans["Arm"] == ["Zrotation", "Xrotation", "Yrotation"]
    assert "target joint Arm: channels (none) -> Zrotation Xrotation Yrotation" in _err(r)
    np.testing.assert_allclose(frames[1, 6:], [0, 40, 0], atol=1e-5)


def test_partial_channels_are_completed(tmp_path):
    """A root with rotations only that the hips translation moves, an arm with two rotation
    axes that turns about the third: the missing channels are added after the listed ones
    (positions first), one stderr line each, and the values are the source's."""
    src = _two(
        tmp_path / "src.bvh",
        STANDARD,
        ["Zrotation", "Xrotation", "Yrotation"],
        [[0] * 9, [0.5, 0, -2, 0, 0, 0, 0, 0, 25]],
    )
    tgt = _two(
        tmp_path / "tgt.bvh", "Yrotation Zrotation Xrotation", ["Zrotation", "Xrotation"], [[0] * 5]
    )
    m = _pair_by_name(tmp_path)
    out = tmp_path / "out.bvh"
    r = run(src, tgt, "-o", out, "--source-map", m, "--target-map", m)
    chans, frames, _ = _channel_rows(out)
    assert chans["Root"] == [
        "Xposition",
        "Yposition",
        "Zposition",
        "Yrotation",
        "Zrotation",
        "Xrotation",
    ]
    assert chans["Arm"] == ["Zrotation", "Xrotation", "Yrotation"]
    err = _err(r)
    assert "target joint Root: channels Yrotation Zrotation Xrotation -> Xposition" in err
    assert "target joint Arm: channels Zrotation Xrotation -> Zrotation Xrotation Yrotation" in err
    np.testing.assert_allclose(frames[1], [0.5, 0, -2, 0, 0, 0, 0, 0, 25], atol=1e-5)


def test_frame_grids():
    """Evenly spaced float32 key times give their spacing as the shortest decimal they bear
    out; uneven keys give none, and the BVH frames then run at 30 fps over the clip."""
    from skelcli.commands.retarget.bvh import Frames, even_step
    from skelcli.commands.retarget.rigs import SourceClip

    for step, n in [(0.0083333, 120), (1 / 24, 25), (0.01, 60_000), (1 / 30, 2)]:
        keys = (np.arange(n) * step).astype(np.float32).astype(float)
        got = even_step(keys)
        assert got == pytest.approx(step, rel=1e-6) and len(repr(got)) <= 12, (step, got)
    uneven = np.array([0.0, 0.1, 0.25, 0.3], dtype=np.float32).astype(float)
    assert even_step(uneven) is None
    f = Frames(None, 0, "s.glb")
    t = f(SourceClip("c", 0, {}, None, times=uneven))
    assert f.frame_time == pytest.approx(1 / 30) and "not evenly spaced" in f.why
    np.testing.assert_allclose(t, np.arange(10) / 30)  # 0 .. 0.3 s: the last frame at its end
    g = Frames(60.0, 0, "s.glb")
    assert len(g(SourceClip("c", 0, {}, None, times=uneven))) == 19 and g.why == "--fps"


def test_mixed_orders_match_threejs_and_the_glb(tmp_path):
    """arena_louise with every joint's rotation channels permuted through the six orders:
    the walk written onto it is the walk written onto the original (numpy FK of both texts),
    the same as the GLB of the same retarget (quaternion tracks, no Euler angles), and as
    three.js' BVHLoader plays it (where node and three.js are installed)."""
    orders = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
    text = (BVH / "arena_louise.bvh").read_text()
    k = iter(range(1000))

    def permute(m):
        return "CHANNELS 3 " + " ".join(f"{a}rotation" for a in orders[next(k) % 6])

    mixed = tmp_path / "mixed.bvh"
    mixed.write_text(re.sub(r"CHANNELS 3 Zrotation Xrotation Yrotation", permute, text))
    assert len({tuple(c) for c in read_bvh(mixed.read_text()).channels}) == 7
    src = BVH / "cmu_walk.bvh"
    a, b, g = tmp_path / "a.bvh", tmp_path / "b.bvh", tmp_path / "b.glb"
    run(src, BVH / "arena_louise.bvh", "-o", a)
    run(src, mixed, "-o", b)
    run(src, mixed, "-o", g)
    names, pa = numpy_fk(a)
    _, pb = numpy_fk(b)
    scale = float(np.abs(pa).max())
    np.testing.assert_allclose(pb, pa, rtol=0, atol=2e-6 * scale)
    doc, _ = read(g)
    times = np.arange(len(pb)) * read_bvh(b.read_text()).frame_time
    gnames, w = gltf_world(g, len(doc["animations"]) - 1, times)
    assert gnames == names
    np.testing.assert_allclose(w[:, :, :3, 3], pb, rtol=0, atol=2e-6 * scale)
    if shutil.which("node") is None or not (ENGINE / "node_modules" / "three").is_dir():
        pytest.skip("three.js BVHLoader not installed (cd tests/retarget && npm install)")
    ref = subprocess.run(
        ["node", str(ENGINE / "engine.mjs"), "bvh", str(b)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ref.returncode == 0, ref.stderr
    js = json.loads(ref.stdout)
    frames = np.array(js["frames"])
    assert len(frames) == len(pb)
    cols = [js["names"].index(n) for n in names]  # BVHLoader adds ENDSITE bones
    np.testing.assert_allclose(frames[:, cols], pb, rtol=0, atol=2e-5 * scale)


# ------------------------------------------------------------------ outputs and refusals
def test_stdout_json_and_report(tmp_path):
    r = CliRunner().invoke(
        cli, ["retarget", str(BVH / "cmu_walk.bvh"), str(BVH / "arena_louise.bvh"), "-o", "-"]
    )
    assert r.exit_code == 0
    out = r.stdout if hasattr(r, "stderr") else r.output
    assert out.startswith("HIERARCHY\n") and read_bvh(out).frames.shape == (120, 57)
    o = tmp_path / "o.bvh"
    rep = tmp_path / "r.json"
    j = run(BVH / "cmu_walk.bvh", BVH / "arena_louise.bvh", "-o", o, "--json", "--report", rep)
    doc = json.loads(j.stdout if hasattr(j, "stderr") else j.output)
    assert doc["written"] == [{"path": str(o), "bytes": o.stat().st_size}]
    s = doc["summary"]
    assert s["format"] == "bvh" and s["frames"] == 120 and s["joints"] == 18
    assert s["frame_time"] == pytest.approx(0.0083333, abs=1e-12)
    assert o.read_text() == out  # the same text to a file and to stdout
    limbs = json.loads(rep.read_text())["clips"][0]["limbs"]
    assert limbs["leftUpperArm"]["median_deg"] < 3.0


def test_frame_time_from_the_source_or_fps(tmp_path):
    o = tmp_path / "o.bvh"
    r = run(SOLDIER, BVH / "cmu_walk.bvh", "-o", o, "-a", "Walk")
    b = read_bvh(o.read_text())
    assert "Frame Time: 0.04166667\n" in o.read_text() and b.frames.shape[0] == 25  # 24 fps keys
    assert "the source's key spacing" in (r.stdout if hasattr(r, "stderr") else r.output)
    run(SOLDIER, BVH / "cmu_walk.bvh", "-o", o, "-a", "Walk", "--fps", "60")
    b = read_bvh(o.read_text())
    assert b.frame_time == pytest.approx(1 / 60) and b.frames.shape[0] == 61  # 1 s, both ends


def test_a_glb_or_gltf_out_from_a_bvh_target(tmp_path):
    """OUT.glb: the BVH as the glTF its reader makes, its own clip plus the new one, which moves
    the joints as the BVH OUT does; OUT.gltf: the same document, its buffer a data URI."""
    src, tgt = BVH / "cmu_walk.bvh", BVH / "arena_louise.bvh"
    g, t, v = tmp_path / "o.glb", tmp_path / "o.gltf", tmp_path / "o.bvh"
    for o in (g, t, v):
        run(src, tgt, "-o", o)
    doc, binary = read(g)
    assert [a["name"] for a in doc["animations"]] == ["arena_louise", "cmu_walk"]
    names, pos = numpy_fk(v)
    times = np.arange(len(pos)) * read_bvh(v.read_text()).frame_time
    gn, w = gltf_world(g, 1, times)
    assert gn == names
    np.testing.assert_allclose(w[:, :, :3, 3], pos, rtol=0, atol=2e-6 * float(np.abs(pos).max()))
    tdoc = json.loads(t.read_text())
    uri = tdoc["buffers"][0].pop("uri")
    assert base64.b64decode(uri.split(",", 1)[1]) == binary and tdoc == doc


@pytest.mark.parametrize(
    "tgt,out,args,words",
    [
        ("vrm", "o.bvh", [], "a BVH OUT keeps a BVH TARGET's hierarchy"),
        ("arena_louise.bvh", "o.glb", ["--format", "bvh"], "--format bvh: "),
        ("arena_louise.bvh", "o.gltf", ["--format", "glb"], "--format glb: "),
        ("arena_louise.bvh", "o.bvh", ["-a", "0", "-a", "1"], "a BVH holds one clip"),
        ("arena_louise.bvh", "o.bvh", ["--format", "vrma"], "--format vrma: "),
        ("vrm", "o.bvh", ["--format", "glb"], "--format glb: "),
    ],
)
def test_refusals_are_one_line(tgt, out, args, words, tmp_path):
    t = VRM if tgt == "vrm" else BVH / tgt
    r = CliRunner().invoke(
        cli, ["retarget", str(SOLDIER), str(t), "-o", str(tmp_path / out), *args]
    )
    assert r.exit_code == 2 and words in r.output and r.output.count("\n") == 1, r.output
    assert not (tmp_path / out).exists()


def test_a_target_resting_below_the_floor_is_lifted_onto_it(tmp_path):
    """A BVH's zero pose has its hips at the origin, its feet below it. From a VRMA standing on
    the floor, OUT's hips are lifted by the hips height; the report's target lowest foot is the
    one OUT has (this file's FK of the written text), level with the source's."""
    src = ROOT / "fixtures" / "vrm" / "test.vrma"
    tgt = BVH / "cmu_walk.bvh"
    out, rep = tmp_path / "o.bvh", tmp_path / "r.json"
    run(src, tgt, "-o", out, "--report", rep)
    feet = json.loads(rep.read_text())["clips"][0]["feet"]
    names, pos = numpy_fk(out)
    rest = bvh_rest(tgt)
    lows = [names.index(n) for n in ("LeftFoot", "RightFoot", "LeftToeBase", "RightToeBase")]
    height = float(rest[names.index("Hips"), 1] - rest[lows, 1].min())
    assert 0.9 * height < feet["lift"] < 1.2 * height  # it stood about a hips height too low
    lowest = float(pos[:, lows, 1].min())
    assert lowest == pytest.approx(0.0, abs=1e-3 * height)  # the VRMA's feet touch y = 0
    assert feet["target_lowest"] == pytest.approx(lowest, abs=1e-3 * height)
    assert feet["target_lowest"] == pytest.approx(feet["source_lowest"], abs=1e-3 * height)
