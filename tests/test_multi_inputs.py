"""Several models for tree, info, humanoid and render: files, folders and quoted globs expanded
as `check` expands them, each file's output as if run alone, and `info`'s library inventory
checked against the files' own JSON."""

from __future__ import annotations

import glob
import json
import os
import struct

import pytest
from click.testing import CliRunner
from conftest import REPO
from crash import assert_no_crash

from skelcli.cli import cli

GEN = REPO / "fixtures" / "gen"
MODELS = REPO / "fixtures" / "models"
VRM = REPO / "fixtures" / "vrm"
TWO = [str(GEN / "shuffled.gltf"), str(GEN / "chain.gltf")]


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert_no_crash(r)
    return r


def every(folder) -> list[str]:
    """The models under ``folder`` as os.walk finds them (the reference for folder expansion)."""
    out = []
    for root, _, files in os.walk(folder):
        out += [
            os.path.join(root, f)
            for f in files
            if f.lower().endswith((".gltf", ".glb", ".vrm", ".vrma"))
        ]
    return sorted(out)


def gltf_json(path: str) -> dict:
    """The glTF JSON of a .gltf or a GLB (.glb, .vrm, .vrma), read here from the bytes."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] != b"glTF":
        return json.loads(data)
    (length,) = struct.unpack_from("<I", data, 12)
    return json.loads(data[20 : 20 + length])


# ------------------------------------------------------------------ tree
def test_tree_several_files_is_each_alone_with_a_header():
    r = run("tree", *TWO)
    assert r.exit_code == 0 and r.stderr == ""
    alone = {f: run("tree", f).stdout for f in TWO}
    first, second = sorted(TWO)
    assert r.stdout == f"{first}:\n{alone[first]}\n{second}:\n{alone[second]}"


def test_tree_json_of_several_is_a_list_of_the_documents():
    r = run("tree", *TWO, "--json")
    docs = json.loads(r.stdout)
    assert docs == [json.loads(run("tree", f, "--json").stdout) for f in sorted(TWO)]


def test_tree_quoted_glob_and_folder():
    pattern = str(GEN / "ch*.gltf")
    expected = sorted(glob.glob(pattern))
    assert len(expected) >= 1
    docs = json.loads(run("tree", pattern, "--json").stdout)
    # a glob asks for several files, even when it matches one: always a list
    assert [d["model"] for d in docs] == expected
    docs = json.loads(run("tree", MODELS, "--json").stdout)
    assert [d["model"] for d in docs] == every(MODELS)


def test_tree_one_broken_file_among_several(tmp_path):
    bad = tmp_path / "bad.gltf"
    bad.write_text("{not json")
    r = run("tree", TWO[0], bad)
    assert r.exit_code == 2
    assert r.stdout.startswith(f"{TWO[0]}:\n") and "Hips" in r.stdout
    assert r.stderr.count("\n") == 1 and r.stderr.startswith(f"skelcli: error: {bad}: ")


# ------------------------------------------------------------------ info: the inventory
def _reference_row(path: str) -> dict:
    doc = gltf_json(path)
    joints = {j for s in doc.get("skins", []) for j in s.get("joints", [])}
    size = os.path.getsize(path)
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if isinstance(uri, str) and not uri.startswith("data:"):
            size += os.path.getsize(os.path.join(os.path.dirname(path), uri))
    return {
        "file": path,
        "skins": len(doc.get("skins", [])),
        "joints": len(joints),
        "nodes": len(doc.get("nodes", [])),
        "clips": len(doc.get("animations", [])),
        "meshes": len(doc.get("meshes", [])),
        "bytes": size,
    }


def test_info_folder_inventory_against_the_files():
    files = every(MODELS) + every(VRM)
    r = run("info", MODELS, VRM, "--json")
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert [row["file"] for row in doc["files"]] == files
    for row in doc["files"]:
        ref = _reference_row(row["file"])
        assert {k: row[k] for k in ref} == ref, row["file"]
        h = json.loads(run("humanoid", row["file"], "--json").stdout)  # what `humanoid` maps
        from skelcli.model.humanoid import REQUIRED

        required = sum(b in REQUIRED for b in h["bones"])
        if row["humanoid"] is None:  # no map, or not a humanoid's shape (the Fox)
            assert not h["bones"] or h.get("humanoid") is False
        else:
            assert row["humanoid"]["source"] == h["source"]
            assert (row["humanoid"]["required"], row["humanoid"]["bones"]) == (
                required,
                len(h["bones"]),
            )
    totals = doc["totals"]
    assert totals["files"] == len(files)
    for k in ("skins", "joints", "clips", "bytes"):
        assert totals[k] == sum(_reference_row(f)[k] for f in files)


def test_info_inventory_table():
    r = run("info", MODELS)
    lines = r.stdout.splitlines()
    assert lines[0].split() == ["file", "skins", "joints", "clips", "humanoid", "size"]
    files = every(MODELS)
    assert [ln.split()[0] for ln in lines[1:-1]] == files
    fox = next(ln for ln in lines if ln.startswith(str(MODELS / "Fox" / "Fox.gltf")))
    ref = _reference_row(str(MODELS / "Fox" / "Fox.gltf"))
    assert fox.split()[1:4] == [str(ref["skins"]), str(ref["joints"]), str(ref["clips"])]
    assert fox.endswith(f"{ref['bytes'] / 1024:.1f} KiB")
    assert len({len(ln) for ln in lines[:-1]}) == 1  # aligned: sizes right-aligned too
    n = len(files)
    assert lines[-1].startswith(f"{n} files: ")


def test_info_one_file_is_the_full_report():
    r = run("info", MODELS / "Fox" / "Fox.gltf")
    assert r.stdout.startswith("Fox.gltf: glTF 2.0") and "skins (1)" in r.stdout


# ------------------------------------------------------------------ humanoid
def test_humanoid_several(tmp_path):
    files = [str(VRM / "test.vrma"), str(MODELS / "RiggedFigure" / "RiggedFigure.gltf")]
    r = run("humanoid", *files)
    assert r.exit_code == 0
    assert r.stdout == "\n".join(run("humanoid", f).stdout for f in sorted(files))
    docs = json.loads(run("humanoid", *files, "--json").stdout)
    assert docs == [json.loads(run("humanoid", f, "--json").stdout) for f in sorted(files)]
    out = tmp_path / "maps"
    out.mkdir()
    r = run("humanoid", *files, "-o", out)
    assert r.exit_code == 0 and r.stdout == ""
    assert sorted(os.listdir(out)) == ["RiggedFigure.json", "test.json"]
    assert r.stderr == "".join(f"Wrote {out / n}.\n" for n in ("RiggedFigure.json", "test.json"))
    for f, name in zip(files, ("test.json", "RiggedFigure.json")):
        assert json.loads((out / name).read_text()) == json.loads(
            run("humanoid", f, "--json").stdout
        )
    r = run("humanoid", *files, "-o", tmp_path / "one.json")
    assert r.exit_code == 2 and "give an existing folder" in r.stderr


def test_humanoid_unnamed_joints_are_named_by_node(tmp_path):
    """SimpleSkin's two joints have no names: with one mapped by a map file, the table names it
    and the other unmapped one by their nodes; with none mapped it is no humanoid."""
    model = MODELS / "SimpleSkin" / "SimpleSkin.gltf"
    doc = gltf_json(str(model))
    joints = doc["skins"][0]["joints"]
    assert all("name" not in doc["nodes"][j] for j in joints)
    r = run("humanoid", model)
    assert r.exit_code == 1 and "not a humanoid: no joint could be mapped" in r.stdout
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"bones": {"hips": {"node": joints[0]}}}))
    r = run("humanoid", model, "--map", mapping)
    assert r.exit_code == 0, r.output
    assert f"unmapped joints: 1 (node {joints[1]})" in r.stdout
    assert f"  hips     {joints[0]}  -" in r.stdout  # an unnamed bone's name column: "-"


# ------------------------------------------------------------------ render
def test_render_several_into_a_folder(tmp_path):
    out = tmp_path / "pics"
    out.mkdir()
    r = run("render", *TWO, "--no-lint", "-o", out)
    assert r.exit_code == 0
    for f in TWO:
        name = os.path.splitext(os.path.basename(f))[0] + ".svg"
        assert (out / name).read_text() == run("render", f, "--no-lint").stdout
    assert sorted(os.listdir(out)) == ["chain.svg", "shuffled.svg"]


def test_render_several_needs_a_folder(tmp_path):
    r = run("render", *TWO)
    assert r.exit_code == 2 and "give -o DIR" in r.stderr
    r = run("render", *TWO, "-o", tmp_path / "one.svg")
    assert r.exit_code == 2 and "give -o DIR" in r.stderr and not (tmp_path / "one.svg").exists()
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in "ab":
        (tmp_path / d / "same.gltf").write_bytes((GEN / "chain.gltf").read_bytes())
    r = run("render", tmp_path / "a", tmp_path / "b", "-o", tmp_path)
    assert r.exit_code == 2 and "would both write same.svg" in r.stderr


@pytest.mark.parametrize("cmd", ["tree", "info", "humanoid", "render"])
def test_empty_folder_says_so(cmd, tmp_path):
    (tmp_path / "notes.txt").write_text("no model here")
    r = run(cmd, tmp_path)
    assert r.exit_code == 2
    assert r.stderr == (
        f"skelcli: error: {tmp_path}: the folder holds no model (looked for .gltf, .glb, .vrm, "
        f".vrma, .bvh files, in subfolders too) (see 'skelcli {cmd} --help')\n"
    )
