"""The messages a new user met (issue 26, item 7), each through the command line."""

from __future__ import annotations

import json
import re
import shutil

import pytest
from click.testing import CliRunner
from conftest import CORPUS, REPO
from crash import assert_no_crash

from skelcli.cli import cli

LINT = REPO / "fixtures" / "lint"


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert_no_crash(r)
    return r


# ------------------------------------------------------------------ not a glTF file
@pytest.mark.parametrize("cmd", ["tree", "info", "fk", "humanoid"])
def test_a_text_file_is_not_a_gltf_file(tmp_path, cmd):
    notes = tmp_path / "notes.txt"
    notes.write_text("remember to rig the tail\n")
    r = run(cmd, notes)
    assert r.exit_code == 2 and r.stderr == (
        f"skelcli: error: {notes}: not a glTF file (.txt; invalid JSON: Expecting value "
        "(line 1, column 1))\n"
    )
    data = tmp_path / "data.json"
    data.write_text('{"frames": [1, 2]}')
    r = run(cmd, data)
    assert r.stderr == (
        f'skelcli: error: {data}: not a glTF file (.json; JSON without an "asset" object)\n'
    )


def test_check_says_it_too_without_an_empty_pointer(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("hello")
    r = run("check", "--no-cache", notes)
    first = r.stdout.splitlines()[0]
    assert first == (
        f"{notes}: SK000 error not a glTF file (.txt; invalid JSON: Expecting value "
        "(line 1, column 1))"
    )
    # a .gltf keeps the plain JSON message: it claims to be glTF
    broken = tmp_path / "broken.gltf"
    broken.write_text("hello")
    assert run("tree", broken).stderr.endswith(
        ": invalid JSON: Expecting value (line 1, column 1)\n"
    )


def test_a_vrm_that_is_not_a_glb(tmp_path):
    p = tmp_path / "avatar.vrm"
    p.write_text('{"asset": {"version": "2.0"}}')
    assert run("tree", p).stderr == (
        f"skelcli: error: {p}: not a GLB file: magic b'{{\"as', expected b'glTF'\n"
    )


# ------------------------------------------------------------------ findings about a whole file
def test_no_empty_pointer_in_text_and_junit(tmp_path):
    shutil.copy(LINT / "SK000.gltf", tmp_path / "broken.glb")
    r = run("check", "--no-cache", tmp_path / "broken.glb")
    assert "::" not in r.stdout and r.stdout.startswith(f"{tmp_path / 'broken.glb'}: SK000 error ")
    r = run("check", "--no-cache", tmp_path / "broken.glb", "-f", "junit")
    assert re.search(r">SK000 error ", r.stdout) and ">: SK000" not in r.stdout


# ------------------------------------------------------------------ fix --diff
def _diffs():
    files = sorted(LINT.glob("*.gltf")) + (
        sorted(CORPUS.glob("*/*.gltf")) if CORPUS.is_dir() else []
    )
    for f in files:
        for opt in ((), ("--recompute-ibm",), ("--rest-from-bind",)):
            yield f, opt


def test_fix_diff_never_shows_minus_zero():
    seen = 0
    for f, opt in _diffs():
        r = CliRunner().invoke(cli, ["fix", str(f), *opt, "--diff"])
        numbers = re.findall(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", r.stdout)
        seen += len(numbers)
        assert "-0" not in [n for n in numbers if float(n) == 0], (f, opt, r.stdout)
    assert seen > 100


def test_fix_diff_of_a_negative_zero_translation():
    from skelcli.commands.fix.repairs import _fmt

    assert _fmt([-0.0, -2.0, -0.0]) == "[0, -2, 0]"
    assert _fmt([-1e-9, 0.25]) == "[-1e-09, 0.25]"  # small numbers keep their sign
    if not CORPUS.is_dir():
        pytest.skip(f"{CORPUS} is absent (the shared sample corpus is not beside this checkout)")
    r = run(
        "fix",
        CORPUS / "03_skinned_cylinder" / "03_skinned_cylinder.gltf",
        "--recompute-ibm",
        "--diff",
    )
    assert "joint 2 translation [0, -2, 0]" in r.stdout


# ------------------------------------------------------------------ info
def test_info_prints_no_header_for_an_empty_section():
    r = run("info", REPO / "fixtures" / "vrm" / "test.vrma")
    lines = r.stdout.splitlines()
    k = lines.index("skins (0)")
    assert lines[k + 1] == "" and lines[lines.index("meshes (0)") + 1 :] == []


def test_info_counts_the_nodes_a_clip_moves_without_skins():
    vrma = REPO / "fixtures" / "vrm" / "test.vrma"
    doc = json.loads(run("info", vrma, "--json").stdout)
    assert doc["skins"] == []
    moved = doc["animations"][0]["joints_moved"]
    # independent: the nodes `tree --scene --animation` marks as moving
    tree = json.loads(run("tree", vrma, "--scene", "-a", "0", "--json").stdout)
    marked = [
        n["name"] or f"node {n['node']}" for n in tree["hierarchies"][0]["nodes"] if n["animated"]
    ]
    assert moved and sorted(moved) == sorted(marked)
    row = next(ln for ln in run("info", vrma).stdout.splitlines() if ln.startswith("  0  "))
    assert row.split()[-1] == str(len(moved))
    assert "nodes moved" in run("info", vrma).stdout


# ------------------------------------------------------------------ usage errors name the help
@pytest.mark.parametrize(
    "args",
    [
        ["check", LINT / "clean.gltf", "--shard", "3/2"],
        ["check", LINT / "clean.gltf", "--select", "SK999"],
        ["check", LINT / "clean.gltf", "--statistics", "--format", "sarif"],
        ["check", LINT / "clean.gltf", "--ignore", "SK9"],
        ["fix", LINT / "clean.gltf"],
        ["fix", LINT / "clean.gltf", "--select", "SK999", "--diff"],
        ["fix", LINT / "clean.gltf", "-o", "-"],
        ["render", "--view", "front"],
    ],
)
def test_usage_errors_name_the_help(args):
    r = run(*args)
    cmd = str(args[0])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1
    assert r.stderr.startswith("skelcli: error: ")
    assert r.stderr.endswith(f" (see 'skelcli {cmd} --help')\n"), r.stderr


# ------------------------------------------------------------------ configuration
def test_unknown_config_key_did_you_mean(tmp_path):
    cfg = tmp_path / "pyproject.toml"
    for key, hint in (
        ("fail_on", "(did you mean 'fail-on'?)"),
        ("max_joints", "(did you mean 'max-joints'?)"),
        ("selct", "(did you mean 'select'?)"),
        ("zzz", "(known: select, ignore, fail-on, min-severity,"),
    ):
        cfg.write_text(f"[tool.skelcli]\n{key} = 1\n")
        r = run("check", LINT / "clean.gltf", "--config", cfg)
        assert r.exit_code == 2
        assert r.stderr.startswith(
            f"skelcli: error: {cfg}: unknown key '{key}' in [tool.skelcli] {hint}"
        )
