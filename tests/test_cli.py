"""The command line, through click's CliRunner and once through real subprocesses."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import FIXTURES, GEN

import skelcli
from skelcli.cli import cli

CHAIN = str(GEN / "chain.gltf")
SHUF = str(GEN / "shuffled.gltf")
FOX = str(FIXTURES / "models" / "Fox" / "Fox.gltf")


def run(*args, ok=True):
    r = CliRunner().invoke(cli, list(args), catch_exceptions=False)
    if ok:
        assert r.exit_code == 0, r.output
    return r


def test_tree_text_exact():
    out = run("tree", SHUF).output
    assert out == (
        "skin 0 'Body': 5 joints, 6 nodes, depth 5\n"
        "Hips  #0 node 4\n"
        "└── Spine  #1 node 3\n"
        "    ├── Twist  #2 node 2  (not a joint)\n"
        "    │   └── Arm  #4 node 1\n"
        "    │       └── Hand  #5 node 0\n"
        "    └── Head  #3 node 5\n"
    )


def test_tree_json_shape():
    doc = json.loads(run("tree", SHUF, "--json").output)
    assert doc["model"] == SHUF
    (h,) = doc["hierarchies"]
    assert (h["kind"], h["skin"], h["name"]) == ("skin", 0, "Body")
    assert h["nodes"][2] == {
        "index": 2,
        "node": 2,
        "name": "Twist",
        "parent": 1,
        "depth": 2,
        "joint": False,
    }
    assert [n["parent"] for n in h["nodes"]] == [-1, 0, 1, 1, 2, 4]


def test_tree_scene_and_animation_kinds():
    doc = json.loads(run("tree", CHAIN, "--scene", "--json", "--animation", "Wave").output)
    (h,) = doc["hierarchies"]
    assert h["kind"] == "scene" and h["skin"] is None
    kinds = {n["name"]: n["kind"] for n in h["nodes"]}
    assert kinds == {"Root": "revolute", "Mid": "prismatic", "Tip": "scale", "Mesh": None}
    text = run("tree", CHAIN, "--animation", "0").output
    assert "Root  #0 node 0  <revolute>" in text and "<prismatic>" in text


def test_fk_json_matches_library_and_times():
    r = run("fk", CHAIN, "--animation", "Wave", "--time", "0.5,1", "-t", "3", "--format", "json")
    doc = json.loads(r.output)
    assert doc["space"] == "world" and doc["relative_to"] is None
    assert doc["hierarchy"] == {"kind": "skin", "skin": 0, "name": "Chain"}
    assert [f["time"] for f in doc["frames"]] == [
        0.5,
        1.0,
        3.0,
    ]  # 3.0 clamps, but is reported as asked
    sk = skelcli.load(CHAIN).skeleton(0)
    w = sk.world([0.5, 1.0, 3.0], "Wave")
    for f, frame in enumerate(doc["frames"]):
        for j in frame["joints"]:
            assert np.array(j["matrix"]).tolist() == w[f, j["index"]].tolist()
    assert (
        doc["frames"][0]["joints"][1]["name"] == "Mid"
        and doc["frames"][0]["joints"][1]["parent"] == 0
    )


def test_fk_rest_by_hand():
    doc = json.loads(run("fk", CHAIN, "--format", "json").output)
    (frame,) = doc["frames"]
    assert frame["time"] is None
    tip = np.array(frame["joints"][2]["matrix"])
    assert np.allclose(tip[:3, 3], [-3, 0, 0], atol=1e-6)


def test_fk_fps_frames(tmp_path):
    out = tmp_path / "w.npy"
    run("fk", CHAIN, "-a", "Wave", "--fps", "10", "--format", "npy", "-o", str(out))
    arr = np.load(out)
    assert arr.shape == (21, 3, 4, 4) and arr.dtype == np.float64
    sk = skelcli.load(CHAIN).skeleton(0)
    assert np.array_equal(arr, sk.world(np.arange(21) / 10, "Wave"))


def test_fk_csv_and_table():
    rows = list(csv.reader(io.StringIO(run("fk", CHAIN, "--format", "csv").output)))
    assert (
        rows[0][:6] == ["frame", "time", "index", "node", "name", "parent"] and len(rows[0]) == 22
    )
    assert len(rows) == 4
    tip = np.array([float(x) for x in rows[3][6:]]).reshape(4, 4)
    assert np.allclose(tip[:3, 3], [-3, 0, 0], atol=1e-6)
    table = run("fk", CHAIN).output
    assert "frame 0 (rest pose), world matrices" in table
    lines = table.splitlines()
    assert lines[2].split()[:3] == ["0", "0", "Root"] and len(lines) == 2 + 3 * 4


def test_fk_relative_to():
    doc = json.loads(run("fk", CHAIN, "--relative-to", "Mid", "--format", "json").output)
    assert doc["space"] == "relative" and doc["relative_to"] == 1
    j = {x["name"]: np.array(x["matrix"]) for x in doc["frames"][0]["joints"]}
    assert np.allclose(j["Mid"], np.eye(4), atol=1e-12)
    # Tip relative to Mid: T(0,1,0)·Rx(90) (Mid's scale does not enter ᵐTₙ of its child's local)
    assert np.allclose(j["Tip"][:3, 3], [0, 1, 0], atol=1e-6)


def test_fk_skinning_in_skin_joint_order():
    doc = json.loads(run("fk", SHUF, "--skinning", "--format", "json").output)
    joints = doc["frames"][0]["joints"]
    assert doc["space"] == "skinning"
    assert [j["node"] for j in joints] == [0, 5, 1, 4, 3]  # skin.joints order
    assert [j["joint"] for j in joints] == [0, 1, 2, 3, 4]


def test_pose_file(tmp_path):
    pose = {
        "model": str(GEN / "chain.gltf"),
        "skin": 0,
        "joints": {
            "Root": {"rotation": [0, 0, 0, 1]},
            "Mid": {"euler": [0, 0, 90], "order": "XYZ", "degrees": True},
            "2": {"translation": [0, 5, 0]},
        },
    }
    p = tmp_path / "pose.json"
    p.write_text(json.dumps(pose))
    doc = json.loads(run("fk", "--pose", str(p), "--format", "json").output)
    j = {x["name"]: np.array(x["matrix"]) for x in doc["frames"][0]["joints"]}
    assert np.allclose(j["Mid"][:3, 3], [1, 2, 0])
    # Tip = Mid · T(0,5,0): Mid rotated 90° about Z and scaled 2: (0,5,0) -> (-10,0,0)
    assert np.allclose(j["Tip"][:3, 3], [1 - 10, 2, 0], atol=1e-9)
    # a list of poses is one frame each; a matrix replaces the whole local
    m = np.eye(4)
    m[:3, 3] = [7, 0, 0]
    p.write_text(
        json.dumps(
            [pose, {"model": str(GEN / "chain.gltf"), "joints": {"Root": {"matrix": m.tolist()}}}]
        )
    )
    doc = json.loads(run("fk", "--pose", str(p), "--format", "json").output)
    assert len(doc["frames"]) == 2
    assert np.allclose(np.array(doc["frames"][1]["joints"][0]["matrix"]), m)


def test_pose_model_is_relative_to_pose_file(tmp_path, monkeypatch):
    (tmp_path / "poses").mkdir()
    shutil.copy(GEN / "chain.gltf", tmp_path / "poses" / "chain.gltf")
    p = tmp_path / "poses" / "pose_rel.json"
    p.write_text(json.dumps({"model": "chain.gltf", "joints": {}}))
    monkeypatch.chdir(tmp_path)  # not beside the model: the pose file's folder is what counts
    r = run("fk", "--pose", str(p), "--format", "csv")
    assert len(r.output.splitlines()) == 4
    assert r.output == run("fk", CHAIN, "--format", "csv").output  # the same model, the same rows


@pytest.mark.parametrize(
    "args,message",
    [
        (["tree", "missing.gltf"], "skelcli: error: missing.gltf: no such file\n"),
        (
            ["tree", SHUF, "--skin", "Bdy"],
            f"skelcli: error: {SHUF}: no skin named 'Bdy' (did you mean 'Body'?)\n",
        ),
        (
            ["fk", CHAIN, "-a", "Wav"],
            f"skelcli: error: {CHAIN}: no animation named 'Wav' (did you mean 'Wave'?)\n",
        ),
        (
            ["fk", CHAIN, "--relative-to", "Mdi"],
            f"skelcli: error: {CHAIN}: --relative-to: no node named 'Mdi' (did you mean 'Mid'?)\n",
        ),
    ],
)
def test_errors_are_one_line_exit_2(args, message):
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2 and r.stderr == message and r.stdout == ""


def test_bad_pose_names_the_pointer(tmp_path):
    p = tmp_path / "pose.json"
    p.write_text(json.dumps({"joints": {"Root": {"rotation": [0, 0, 1]}}}))
    r = CliRunner().invoke(cli, ["fk", CHAIN, "--pose", str(p)])
    assert r.exit_code == 2
    assert r.stderr == f"skelcli: error: {p}: /joints/Root/rotation: expected 4 finite numbers\n"
    p.write_text(json.dumps({"joints": {"Rot": {}}}))
    r = CliRunner().invoke(cli, ["fk", CHAIN, "--pose", str(p)])
    assert (
        r.stderr
        == f"skelcli: error: {p}: /joints/Rot: no joint named 'Rot' in skin 0 'Chain' (did you mean 'Root'?)\n"
    )


def test_usage_errors_exit_2():
    r = CliRunner().invoke(cli, ["fk", CHAIN, "--time", "1"])
    assert r.exit_code == 2 and "--time/--fps need --animation" in r.stderr


def test_version_and_help():
    assert run("--version").output.startswith(
        f"skelcli {skelcli.__version__} (compiled FK kernel: "
    )  # see test_kernel
    assert "Examples:" in run("--help").output
    for cmd in ("tree", "fk"):
        assert "Examples:" in run(cmd, "--help").output


@pytest.mark.parametrize("columns,width", [("60", 58), ("300", 100), ("", 78), ("x", 78)])
@pytest.mark.parametrize("command", [[], ["check"], ["fk"]])
def test_help_width_follows_the_terminal(columns, width, command):
    """click's own width rule for every help page: the terminal's columns (COLUMNS, else 80 off a
    terminal) less 2, at most max_content_width (100), at least 50."""
    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    if columns:
        env["COLUMNS"] = columns
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", *command, "--help"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 0 and r.stderr == ""
    head, *paragraphs = r.stdout.split("Options:")[0].split("\n\n")
    assert head.startswith("Usage: skelcli")
    wrapped = [  # the description's paragraphs click wraps (not the \\b example blocks)
        p.splitlines() for p in paragraphs if p.strip() and "Examples:" not in p
    ]
    longest = max(wrapped, key=len)
    assert max(len(line) for p in wrapped for line in p) <= width
    assert len(longest) == 1 or max(map(len, longest)) > width - 16  # filled up to the width


def test_output_file_written_atomically(tmp_path):
    out = tmp_path / "tree.json"
    run("tree", SHUF, "--json", "-o", str(out))
    assert json.loads(out.read_text())["hierarchies"][0]["name"] == "Body"
    assert [p.name for p in tmp_path.iterdir()] == ["tree.json"]  # no temp file left
    r = CliRunner().invoke(cli, ["tree", SHUF, "-o", SHUF])
    assert r.exit_code == 2 and "refusing to overwrite an input file" in r.stderr


def test_real_subprocess():
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", "tree", FOX, "--json"], capture_output=True, text=True
    )
    assert r.returncode == 0 and r.stderr == ""
    doc = json.loads(r.stdout)
    assert len(doc["hierarchies"][0]["nodes"]) == 24
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", "fk", "nope.glb"], capture_output=True, text=True
    )
    assert r.returncode == 2 and r.stderr == "skelcli: error: nope.glb: no such file\n"


@pytest.mark.parametrize("path", __import__("conftest").all_models(), ids=lambda p: p.stem)
def test_every_model_through_the_cli(path):
    """tree and fk (rest, and each animation at several times) run cleanly on every real model."""
    asset = skelcli.load(path)
    assert run("tree", str(path)).stderr == ""
    doc = json.loads(run("fk", str(path), "--format", "json").output)
    sk = asset.skeletons()[0] if asset.nskins else asset.scene_hierarchy()
    assert len(doc["frames"][0]["joints"]) == len(sk)
    for clip in asset.clips:
        lo, hi = clip.time_range
        times = ",".join(repr(t) for t in (lo, (lo + hi) / 3, hi, hi + 1))
        doc = json.loads(
            run("fk", str(path), "-a", str(clip.index), "-t", times, "--format", "json").output
        )
        w = sk.world([lo, (lo + hi) / 3, hi, hi + 1], clip)
        got = np.array([[j["matrix"] for j in f["joints"]] for f in doc["frames"]])
        assert np.array_equal(got, w)


@pytest.mark.parametrize(
    "extra", [[], ["--skinning"], ["--relative-to", "Mid"], ["--relative-to", "Mesh"]]
)
def test_npy_streamed_in_chunks_equals_json(tmp_path, monkeypatch, extra):
    """npy output is computed chunk by chunk; every chunking gives the same matrices."""
    import skelcli.commands.fk.report as commands

    args = ["fk", CHAIN, "-a", "Wave", "--fps", "7", *extra]
    doc = json.loads(run(*args, "--format", "json").output)
    expect = np.array([[j["matrix"] for j in f["joints"]] for f in doc["frames"]])
    for chunk in (128 * 3, 128 * 3 * 4, 1 << 30):  # 1 frame, 4 frames, everything at once
        monkeypatch.setattr(commands, "CHUNK_BYTES", chunk)
        out = tmp_path / f"w{chunk}.npy"
        run(*args, "--format", "npy", "-o", str(out))
        assert np.array_equal(np.load(out), expect)


def test_npy_pose_frames_chunked(tmp_path, monkeypatch):
    import skelcli.commands.fk.report as commands

    poses = [{"joints": {"Root": {"euler": [0, 0, 10 * k]}}} for k in range(5)]
    p = tmp_path / "poses.json"
    p.write_text(json.dumps(poses))
    monkeypatch.setattr(commands, "CHUNK_BYTES", 128 * 3 * 2)
    out = tmp_path / "p.npy"
    run("fk", CHAIN, "--pose", str(p), "--format", "npy", "-o", str(out))
    arr = np.load(out)
    assert arr.shape == (5, 3, 4, 4)
    for k in range(5):  # the root's rotation is the pose's: 10·k degrees about Z
        c, s = math.cos(math.radians(10 * k)), math.sin(math.radians(10 * k))
        assert np.allclose(arr[k, 0, :2, :2], [[c, -s], [s, c]], atol=1e-12)


@pytest.mark.parametrize("preset", [None, "3"])
def test_main_keeps_blas_single_threaded_unless_told(monkeypatch, preset):
    """The console entry asks numpy's BLAS for one thread (its spinning threads cost the --jobs
    workers CPU); a value the user set is kept."""
    from skelcli import cli as cli_module

    for var in cli_module.BLAS_THREADS:
        monkeypatch.delenv(var, raising=False)
        if preset is not None:
            monkeypatch.setenv(var, preset)
    seen = {}
    monkeypatch.setattr(
        cli_module,
        "cli",
        lambda **kw: seen.update({v: os.environ.get(v) for v in cli_module.BLAS_THREADS}),
    )
    assert cli_module.run() == 0
    assert seen == dict.fromkeys(cli_module.BLAS_THREADS, preset or "1")


def test_the_blas_setting_reaches_numpy_in_a_real_run(tmp_path):
    """`skelcli` sets it before numpy loads: OpenBLAS then starts no thread pool (what a process
    shows in /proc on Linux; without the setting it starts one per core)."""
    if not os.path.isdir("/proc/self/task"):
        pytest.skip("no /proc: thread counts are read from it")
    probe = (
        "import os, sys; from skelcli import cli; cli.cli = lambda **k: None; cli.run(); import numpy; "
        "print(len(os.listdir('/proc/self/task')))"
    )
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")
    }
    got = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, check=True
    )
    assert int(got.stdout) == 1


@pytest.mark.parametrize(
    "argv, code, out, err",
    [
        (["--version"], 0, "skelcli", ""),
        (["tree", "no-such-file.gltf"], 2, "", "skelcli: error: "),
        (["--help"], 0, "Usage:", ""),
        (["fk"], 2, "", "skelcli: error: give a MODEL"),
    ],
)
def test_the_console_entry_exits_as_python_would(tmp_path, argv, code, out, err):
    """main() leaves without Python's teardown: the exit code, the output (flushed) and the
    atexit handlers are those of an ordinary exit."""
    probe = (
        "import atexit, sys; atexit.register(lambda: print('atexit ran', file=sys.stderr)); "
        f"sys.argv = ['skelcli'] + {argv!r}; from skelcli.cli import main; main()"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == code
    assert out in r.stdout and err in r.stderr and r.stderr.rstrip().endswith("atexit ran")


def test_the_console_entry_is_quiet_when_the_reader_goes_away():
    """`skelcli tree big | head -1`: the pipe closes early; no traceback, success."""
    fox = str(FIXTURES / "models" / "Fox" / "Fox.gltf")
    p = subprocess.Popen(
        [sys.executable, "-m", "skelcli", "tree", fox, "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    p.stdout.read(10)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=60) == 0 and err == ""


def test_posed_names_what_render_and_pose_draw(tmp_path):
    """clikit.posed: the selection as named fields (asset, skeleton, clip, times, pose, protect)."""
    from skelcli.clikit import Posed, posed

    chain = str(GEN / "chain.gltf")
    p = posed(chain, None, None, True, "Wave", ("0.25,0.5",), None, False)
    assert isinstance(p, Posed) and p.times == [0.25, 0.5] and p.pose is None
    assert p.skeleton.kind == "scene" and p.clip.name == "Wave" and p.protect[0] == chain
    assert p.asset.path == p.protect[0]
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"model": chain, "joints": {"Mid": {"euler": [0, 0, 90]}}}))
    p = posed(None, str(pose), None, False, None, (), None, False)
    assert p.protect[:2] == (chain, str(pose)) and p.skeleton.kind == "skin"
    assert p.pose is not None and p.clip is None and p.times is None
