"""skelcli check on GLB containers, external and broken buffers, hostile structure, big scenes."""

from __future__ import annotations

import base64
import io
import json

from conftest import REPO
from crash import finding_crashes
from gltfgen import glb

from skelcli.commands.check.config import Settings
from skelcli.commands.check.lint import lint_file
from skelcli.commands.check.locate import regions
from skelcli.commands.check.runner import check_files

LINT = REPO / "fixtures" / "lint"


def to_glb(gltf_path, out):
    doc = json.loads(gltf_path.read_text())
    uri = doc["buffers"][0].pop("uri")
    out.write_bytes(glb(doc, base64.b64decode(uri.split(",", 1)[1])))
    return out


def lint(path):
    """lint_file, failing the test on any crash finding (SK001, SK000 'check failed:')."""
    found = lint_file(str(path))
    assert not finding_crashes(found), finding_crashes(found)
    return found


def codes(path):
    return {f.code for f in lint(path)}


def test_glb_clean_and_defective(tmp_path):
    assert codes(to_glb(LINT / "clean.gltf", tmp_path / "clean.glb")) == set()
    glb = to_glb(LINT / "SK305.gltf", tmp_path / "bind.glb")
    assert codes(glb) == {"SK305"}
    reg = regions(str(glb), {"/skins/0/inverseBindMatrices"})["/skins/0/inverseBindMatrices"]
    raw = glb.read_bytes()
    assert (
        reg["byteOffset"] > 20
        and raw[reg["byteOffset"] : reg["byteOffset"] + reg["byteLength"]].isdigit()
    )


def test_external_buffer_missing_is_one_finding(tmp_path):
    doc = json.loads((LINT / "clean.gltf").read_text())
    doc["buffers"][0]["uri"] = "missing.bin"
    p = tmp_path / "ext.gltf"
    p.write_text(json.dumps(doc))
    found = lint(p)
    assert [(f.code, f.pointer) for f in found] == [("SK002", "/buffers/0/uri")]


def test_remote_and_escaping_uris_are_findings_not_fetches(tmp_path):
    for uri in ("https://example.com/a.bin", "../../etc/passwd", "file:///etc/passwd"):
        doc = json.loads((LINT / "clean.gltf").read_text())
        doc["buffers"][0]["uri"] = uri
        p = tmp_path / "u.gltf"
        p.write_text(json.dumps(doc))
        found = lint(p)
        assert {f.code for f in found} == {"SK002"} and found[0].pointer == "/buffers/0/uri", (
            uri,
            found,
        )


def test_hostile_structure_reports_each_defect(tmp_path):
    doc = json.loads((LINT / "clean.gltf").read_text())
    doc["nodes"][3]["children"] = [1]  # loop root -> mid -> tip -> root
    doc["skins"][0]["joints"].append(42)  # unresolved joint
    doc["nodes"][2]["rotation"] = "spin"  # wrong JSON type
    doc["animations"][0]["channels"][0]["sampler"] = 9
    p = tmp_path / "h.gltf"
    p.write_text(json.dumps(doc))
    got = {(f.code, f.pointer) for f in lint(p)}
    assert {
        ("SK103", "/nodes/1"),
        ("SK103", "/nodes/2"),
        ("SK103", "/nodes/3"),
        ("SK101", "/skins/0/joints/3"),
        ("SK306", "/skins/0/joints"),
        ("SK102", "/nodes/2/rotation"),
        ("SK101", "/animations/0/channels/0/sampler"),
    } <= got
    assert "SK001" not in {c for c, _ in got}


def test_garbage_files(tmp_path):
    cases = {
        "empty.gltf": b"",
        "bin.glb": b"glTF\x02\x00\x00\x00\xff\xff\xff\xff",
        "arr.gltf": b"[1, 2]",
        "deep.gltf": b"[" * 100000,
        "utf.gltf": b'{"asset": "\xff"}',
    }
    for name, data in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        found = lint(p)
        assert [f.code for f in found] == ["SK000"], (name, found)


def test_big_flat_scene(tmp_path):
    """20k nodes, every 7th a joint: the findings only (the time is benchmarks/run.py's target 8)."""
    n = 20000
    doc = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": list(range(n))}],
        "nodes": [{"name": f"n{i}", "translation": [i, 0, 0]} for i in range(n)],
        "skins": [{"joints": list(range(0, n, 7))}],
    }
    p = tmp_path / "big.gltf"
    p.write_text(json.dumps(doc))
    found = lint(p)
    assert {f.code for f in found} == {"SK306", "SK316"}


def test_progress_bar_only_when_asked(capsys, monkeypatch):
    import sys

    files = sorted(str(p) for p in LINT.glob("SK1*.gltf"))
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    check_files(files, Settings(), jobs=1, progress=True)
    assert f"{len(files)}/{len(files)} files" in err.getvalue()
    err2 = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err2)
    check_files(files, Settings(), jobs=1)  # not a terminal: nothing
    assert err2.getvalue() == ""


def test_walk_finds_what_os_walk_finds(tmp_path):
    """The scandir walk against os.walk with a stat per file: links to files are followed,
    links to folders are not, FIFOs are left out, dangling links are kept (reported unreadable),
    folders named like assets are not files."""
    import os

    from skelcli.file import paths as runner

    def reference(d):
        out = []
        for root, _, files in os.walk(d):
            for f in files:
                p = os.path.join(root, f)
                if f.lower().endswith(runner.EXTENSIONS) and not runner._special(p):
                    out.append(p)
        return sorted(out)

    d = tmp_path
    (d / "a" / "b").mkdir(parents=True)
    (d / "dir.gltf").mkdir()
    for f in ("a/x.gltf", "a/b/y.GLB", "z.txt", "a/b/c.vrma"):
        (d / f).write_text("{}")
    os.mkfifo(d / "a" / "fifo.gltf")
    os.symlink(d / "a" / "x.gltf", d / "link.gltf")
    os.symlink(d / "nowhere.gltf", d / "dangling.gltf")
    os.symlink(d / "a", d / "dirlink")
    os.symlink(d / "a" / "fifo.gltf", d / "fifolink.gltf")
    got = sorted(runner._walk(str(d), runner.EXTENSIONS))
    assert got == reference(str(d))
    assert [os.path.relpath(p, d) for p in got] == [
        "a/b/c.vrma",
        "a/b/y.GLB",
        "a/x.gltf",
        "dangling.gltf",
        "link.gltf",
    ]
