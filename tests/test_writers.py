"""The commands that write files: `--json` on fix, retarget, export and pose (one shape, every
number checked against the file written), the one `Wrote ...` line on stderr, and the one
table of output extensions."""

from __future__ import annotations

import json
import os
import re

import pytest
from click.testing import CliRunner
from conftest import REPO
from crash import assert_no_crash

from skelcli.cli import cli
from skelcli.output.report import OUTPUT_EXTENSIONS

LINT = REPO / "fixtures" / "lint"
GEN = REPO / "fixtures" / "gen"
FOX = REPO / "fixtures" / "models" / "Fox" / "Fox.gltf"
VRM = REPO / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm"
VRMA = REPO / "fixtures" / "vrm" / "test.vrma"
SHAPE = ["command", "inputs", "written", "summary", "changes", "skipped"]
WROTE = re.compile(r"Wrote (?P<path>.+?)(?: \((?P<detail>[^()]*)\))?\.\n")


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert_no_crash(r)
    return r


def doc_of(r, command: str, written: list) -> dict:
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert list(doc) == SHAPE and doc["command"] == command
    assert doc["written"] == [{"path": str(p), "bytes": os.path.getsize(p)} for p in written]
    m = said(r.stderr)
    assert m and m["path"] == str(written[0]), r.stderr
    return doc


def said(stderr: str):
    """The one ``Wrote`` line, the last of stderr (retarget's notes come before it)."""
    lines = stderr.splitlines(True)
    assert sum(ln.startswith("Wrote ") for ln in lines) == 1, stderr
    return WROTE.fullmatch(lines[-1])


# ------------------------------------------------------------------ --json, one shape each
def test_fix_json_lists_every_change_the_diff_shows(tmp_path):
    out = tmp_path / "fixed.gltf"
    doc = doc_of(run("fix", LINT / "SK601.gltf", "-o", out, "--json"), "fix", [out])
    diff = run("fix", LINT / "SK601.gltf", "--diff").stdout.splitlines()
    shown = [(diff[i].strip(), diff[i + 1].strip()[2:], diff[i + 2].strip()[2:]) for i in (1,)]
    assert [(c["where"], c["before"], c["after"]) for c in doc["changes"]] == shown
    assert doc["summary"] == {"changes": 1, "refused": 0, "repairs": {"SK601": 1}}
    assert doc["skipped"] == [] and doc["inputs"] == [str(LINT / "SK601.gltf")]
    check = json.loads(run("check", "--no-cache", out, "-f", "json").stdout)
    assert not [f for f in check["files"][0]["findings"] if f["code"] == "SK601"]


def test_fix_json_dry_run_writes_nothing():
    r = run("fix", LINT / "SK601.gltf", "--dry-run", "--json")
    assert r.exit_code == 0 and r.stderr == ""
    doc = json.loads(r.stdout)
    assert doc["written"] == [] and doc["summary"]["changes"] == 1


def test_export_json_matches_the_bvh(tmp_path):
    out = tmp_path / "fox.bvh"
    doc = doc_of(
        run("export", FOX, "-a", "Walk", "--fps", "10", "-o", out, "--json"), "export", [out]
    )
    text = out.read_text()
    names = re.findall(r"^\s*(?:ROOT|JOINT) (\S+)$", text, re.M)
    channels = [int(n) for n in re.findall(r"^\s*CHANNELS (\d)", text, re.M)]
    assert len(doc["changes"]) == len(names)
    assert {c["joint"]: c["channels"] for c in doc["changes"]} == dict(zip(names, channels))
    frames = int(re.search(r"^Frames: (\d+)$", text, re.M)[1])
    s = doc["summary"]
    assert (s["joints"], s["frames"], s["fps"], s["animation"]) == (
        len(names),
        frames,
        10.0,
        "Walk",
    )
    assert s["position_channels"] == channels.count(6)
    # the Fox's skin has every node of its tree as a joint: nothing folded away
    tree = json.loads(run("tree", FOX, "--json").stdout)["hierarchies"][0]["nodes"]
    assert [n["name"] for n in tree if not n["joint"]] == [x["node"] for x in doc["skipped"]]


def test_pose_json_matches_the_mesh(tmp_path):
    trimesh = pytest.importorskip("trimesh", reason="the [mesh] extra (trimesh) is not installed")
    out = tmp_path / "fox.glb"
    doc = doc_of(run("pose", FOX, "-a", "Run", "-t", "0.5", "-o", out, "--json"), "pose", [out])
    scene = trimesh.load(out, force="scene")
    assert doc["summary"]["vertices"] == sum(len(g.vertices) for g in scene.geometry.values())
    assert doc["summary"]["primitives"] == len(scene.geometry) == len(doc["changes"])
    assert doc["changes"][0]["skinned"] is True and doc["summary"]["format"] == "glb"


def test_retarget_json_matches_the_output(tmp_path):
    out = tmp_path / "dancing.vrm"
    doc = doc_of(run("retarget", VRMA, VRM, "-o", out, "--json"), "retarget", [out])
    with open(out, "rb") as f:
        data = f.read()
    n = int.from_bytes(data[12:16], "little")
    written = json.loads(data[20 : 20 + n])
    before = json.loads(run("info", VRM, "--json").stdout)["animations"]
    new = written["animations"][len(before) :]
    assert [c["animation"] for c in doc["changes"]] == [a.get("name") for a in new]
    src = json.loads(run("humanoid", VRMA, "--json").stdout)["bones"]
    tgt = json.loads(run("humanoid", VRM, "--json").stdout)["bones"]
    assert [s["bone"] for s in doc["skipped"]] == sorted(set(src) - set(tgt))
    assert doc["summary"]["source"] == {"kind": "vrma", "bones": len(src)}
    assert doc["summary"]["target"] == {"kind": "vrm1", "bones": len(tgt)}


def test_json_needs_a_file_for_the_data(tmp_path):
    for args in (
        ["export", FOX, "-o", "-", "--json"],
        ["retarget", VRMA, VRM, "-o", "-", "--json"],
    ):
        r = run(*args)
        assert r.exit_code == 2 and "give -o FILE" in r.stderr


# ------------------------------------------------------------------ "Wrote ..." everywhere
@pytest.mark.parametrize(
    "args, name",
    [
        (["fix", LINT / "SK601.gltf"], "o.gltf"),
        (["retarget", VRMA, VRM], "o.vrm"),
        (["export", FOX], "o.bvh"),
        (["pose", FOX], "o.obj"),
        (["render", FOX, "--no-lint"], "o.svg"),
        (["fk", FOX], "o.csv"),
        (["tree", FOX], "o.txt"),
        (["info", FOX], "o.txt"),
        (["humanoid", FOX], "o.json"),
        (["diff", FOX, FOX], "o.txt"),
        (["check", "--no-cache", FOX], "o.txt"),
    ],
)
def test_every_writer_says_wrote_on_stderr(tmp_path, args, name):
    if args[0] == "pose":
        pytest.importorskip("trimesh", reason="the [mesh] extra (trimesh) is not installed")
    out = tmp_path / name
    r = run(*args, "-o", out)
    assert r.exit_code in (0, 1), r.output
    m = said(r.stderr)
    assert m and m["path"] == str(out) and out.is_file(), r.stderr
    assert "Wrote" not in r.stdout
    r = run(*args, "-o", "-") if args[0] not in ("fix", "pose") else None
    assert r is None or "Wrote" not in r.stderr  # standard output: its reader sees it


# ------------------------------------------------------------------ output extensions
@pytest.mark.parametrize("command", sorted(OUTPUT_EXTENSIONS))
def test_one_extension_table_one_error(tmp_path, command):
    inputs = {
        "pose": [FOX],
        "export": [FOX],
        "render": [FOX],
        "fix": [LINT / "SK601.gltf"],
        "retarget": [VRMA, VRM],
    }[command]
    for ext in (".txt", ".fbx"):
        out = tmp_path / f"x{ext}"
        r = run(command, *inputs, "-o", out)
        allowed = ", ".join(OUTPUT_EXTENSIONS[command])
        assert r.exit_code == 2 and r.stderr == (
            f"skelcli: error: -o {out}: {command} writes {allowed} files, not {ext} "
            f"(see 'skelcli {command} --help')\n"
        )
        assert not out.exists()
    assert (
        run(
            command, *inputs, "-o", tmp_path / f"x{OUTPUT_EXTENSIONS[command][0].upper()}"
        ).exit_code
        != 2
        or command == "pose"
    )
