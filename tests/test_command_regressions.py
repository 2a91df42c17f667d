"""Crashes a mutation run of every command found (each was an 'internal error' line): a test
per case, with the same crash detector as the fuzz tests."""

from __future__ import annotations

import json

from click.testing import CliRunner
from conftest import FIXTURES, GEN
from crash import assert_no_crash

from skelcli.cli import cli


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert_no_crash(r)
    return r


def test_fix_skips_joint_sets_that_are_not_vec4(tmp_path):
    """JOINTS_0 pointing at a SCALAR accessor: nothing to renormalise, no reshape error."""
    doc = json.loads((GEN / "chain.gltf").read_text())
    doc["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"] = 0
    p = tmp_path / "m.gltf"
    p.write_text(json.dumps(doc))
    for args in (["--dry-run"], ["-o", tmp_path / "o.gltf"], ["--recompute-ibm", "--diff"]):
        assert run("fix", p, *args).exit_code in (0, 1)


def test_render_with_a_null_channel(tmp_path):
    """A channel that is null while a finding points at its sampler: no joint to circle."""
    doc = json.loads((FIXTURES / "lint" / "SK108.gltf").read_text().replace("1e309", "1e308"))
    doc["animations"][0]["samplers"][0] = -1
    doc["animations"][0]["channels"][0] = None
    p = tmp_path / "m.gltf"
    p.write_text(json.dumps(doc))
    r = run("render", p, "-o", tmp_path / "r.svg")
    assert r.exit_code in (0, 2)
    if r.exit_code == 0:
        assert (tmp_path / "r.svg").read_text().startswith("<?xml")
