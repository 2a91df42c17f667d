"""The result cache of `skelcli check`: keyed by content and options, atomic, bounded,
never an error. Correctness only: whether a file was linted again is seen by counting calls of
the linter, never by timing."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import REPO
from gltfgen import rig

from skelcli.cli import cli
from skelcli.commands.check import cache as cache_mod
from skelcli.commands.check import lint

LINT = REPO / "fixtures" / "lint"


@pytest.fixture
def linted(monkeypatch):
    """The files the linter really read in this test (cache hits do not appear)."""
    seen: list[str] = []
    real = lint._lint

    def spy(path, opts, record):
        seen.append(os.path.basename(str(path)))
        return real(path, opts, record)

    monkeypatch.setattr(lint, "_lint", spy)
    return seen


def check(*args, cache=None):
    extra = ["--cache-dir", str(cache)] if cache is not None else []
    r = CliRunner().invoke(
        cli, ["check", "--jobs", "1", *map(str, args), *extra], catch_exceptions=False
    )
    return r.exit_code, r.output


def entries(cache) -> list:
    d = cache / f"v{cache_mod.SCHEMA}"
    return sorted(p for p in d.iterdir() if p.suffix == ".json") if d.is_dir() else []


@pytest.fixture
def assets(tmp_path):
    """Two files with findings and an external buffer (rig.gltf + rig.bin)."""
    d = tmp_path / "assets"
    d.mkdir()
    shutil.copy(LINT / "SK205.gltf", d / "a.gltf")
    doc, binary = rig(uri="rig.bin")
    (d / "rig.gltf").write_text(json.dumps(doc))
    (d / "rig.bin").write_bytes(binary)
    return d


def test_second_run_reads_the_cache_and_prints_the_same(assets, tmp_path, linted):
    c = tmp_path / "cache"
    for fmt in ("text", "json", "sarif"):
        plain = check(assets, "-f", fmt, "--no-cache")
        linted.clear()
        first = check(assets, "-f", fmt, cache=c)
        second = check(assets, "-f", fmt, cache=c)
        assert first == second == plain
    assert linted == []  # json and sarif were answered from the entries text wrote
    assert len(entries(c)) == 2
    assert (c / ".gitignore").read_text().strip().endswith("*")


def test_changed_content_is_checked_again_even_with_its_old_mtime(assets, tmp_path, linted):
    c = tmp_path / "cache"
    f = assets / "a.gltf"
    check(f, cache=c)
    st = f.stat()
    doc = json.loads(f.read_text())
    doc["nodes"][0]["scale"] = [1.0, 1.0, 1.0]  # the mirrored node is fixed: no finding left
    f.write_text(json.dumps(doc))
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))
    linted.clear()
    assert check(f, cache=c) == check(f, "--no-cache")
    assert linted == ["a.gltf", "a.gltf"]


def test_a_changed_buffer_is_checked_again(assets, tmp_path, linted):
    c = tmp_path / "cache"
    f = assets / "rig.gltf"
    infos = ("--min-severity", "info")  # the scaled bind matrix is an info
    before = check(f, *infos, cache=c)
    assert check(f, *infos, cache=c) == before
    b = bytearray((assets / "rig.bin").read_bytes())
    ibm = np.frombuffer(bytes(b[:64]), dtype="<f4").copy()
    ibm[0] = 2.0  # joint 0's inverse bind matrix scaled: the bind pose no longer matches
    b[:64] = ibm.tobytes()
    (assets / "rig.bin").write_bytes(bytes(b))
    linted.clear()
    after = check(f, *infos, cache=c)
    assert linted == ["rig.gltf"] and after == check(f, *infos, "--no-cache") and after != before
    (assets / "rig.bin").unlink()  # a buffer gone: checked again, the error reported
    linted.clear()
    gone = check(f, cache=c)
    assert linted == ["rig.gltf"] and "not found" in gone[1]


@pytest.mark.parametrize(
    "opts",
    [
        ["--tolerance", "0.5"],
        ["--select", "SK2"],
        ["--ignore", "SK205"],
        ["--allow-outside"],
        ["--humanoid"],
    ],
)
def test_other_options_never_reuse_results(assets, tmp_path, linted, opts):
    c = tmp_path / "cache"
    f = assets / "a.gltf"
    check(f, cache=c)
    linted.clear()
    assert check(f, *opts, cache=c) == check(f, *opts, "--no-cache")
    assert linted == ["a.gltf", "a.gltf"]
    linted.clear()
    check(f, *opts, cache=c)  # its own entry, now
    assert linted == []


def test_a_changed_map_file_is_another_key(assets, tmp_path, linted):
    """--map's bytes count like the asset's: the same path with other bones is checked again."""
    c, f, m = tmp_path / "cache", assets / "a.gltf", tmp_path / "map.json"
    m.write_text(json.dumps({"bones": {"hips": {"node": 0}}}))
    first = check(f, "--map", m, cache=c)
    linted.clear()
    assert check(f, "--map", m, cache=c) == first and linted == []
    m.write_text(json.dumps({"bones": {"hips": {"node": 0}, "spine": {"node": 1}}}))
    assert check(f, "--map", m, cache=c) == check(f, "--map", m, "--no-cache")
    assert linted == ["a.gltf", "a.gltf"]


def test_a_config_change_is_another_key(assets, tmp_path, linted, monkeypatch):
    c = tmp_path / "cache"
    monkeypatch.chdir(assets)
    f = assets / "a.gltf"
    check(f, cache=c)
    (assets / "pyproject.toml").write_text('[tool.skelcli]\nseverity = { SK205 = "error" }\n')
    linted.clear()
    code, out = check(f, cache=c)
    assert linted == ["a.gltf"] and "SK205 error" in out and code == 1


def test_a_corrupt_entry_is_ignored_and_rewritten(assets, tmp_path, linted):
    c = tmp_path / "cache"
    f = assets / "a.gltf"
    good = check(f, cache=c)
    (entry,) = entries(c)
    for junk in (
        b"",
        b'{"digest": ',
        b"[1, 2]",
        b"\xff\xfe",
        b'{"digest": "x", "deps": [], "findings": []}',
    ):
        entry.write_bytes(junk)
        linted.clear()
        assert check(f, cache=c) == good
        assert linted == ["a.gltf"]
        assert json.loads(entry.read_text())["findings"]  # rewritten whole


def test_no_cache_neither_reads_nor_writes(assets, tmp_path, linted):
    c = tmp_path / "cache"
    check(assets, "--no-cache", cache=c)
    assert not c.exists()
    check(assets, cache=c)
    linted.clear()
    check(assets, "--no-cache", cache=c)
    assert sorted(linted) == ["a.gltf", "rig.gltf"]


def test_default_location_and_the_environment(assets, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SKELCLI_CACHE_DIR", raising=False)
    check(assets)
    assert (tmp_path / ".skelcli_cache" / ".gitignore").is_file() and len(
        entries(tmp_path / ".skelcli_cache")
    ) == 2
    monkeypatch.setenv("SKELCLI_CACHE_DIR", str(tmp_path / "env"))
    check(assets)
    assert len(entries(tmp_path / "env")) == 2


def test_an_unusable_folder_turns_the_cache_off(assets, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert check(assets, cache=blocker / "cache") == check(assets, "--no-cache")


def test_entries_are_bounded(tmp_path):
    c = tmp_path / "cache"
    for k in range(12):
        f = tmp_path / f"m{k}.gltf"
        f.write_text(json.dumps({"asset": {"version": "2.0"}, "nodes": [{"name": f"n{k}"}]}))
    from skelcli.commands.check.config import Settings
    from skelcli.commands.check.runner import check_files, options

    s = Settings()
    files = sorted(str(p) for p in tmp_path.glob("*.gltf"))
    store = cache_mod.Cache(c, options(s), s, max_entries=10)
    check_files(files, s, jobs=1, cache=store)
    assert len(entries(c)) <= 10
    (c / f"v{cache_mod.SCHEMA}" / ".tmp-1-dead-x.json").write_text("{")
    os.utime(c / f"v{cache_mod.SCHEMA}" / ".tmp-1-dead-x.json", (0, 0))
    store.prune()
    assert not (c / f"v{cache_mod.SCHEMA}" / ".tmp-1-dead-x.json").exists()


def test_concurrent_runs_share_one_cache(assets, tmp_path):
    """Two processes over the same files and cache at once: both print what an uncached run
    prints, and the cache holds whole entries only (no half-written one, no temp file left)."""
    for k in range(6):
        shutil.copy(assets / "a.gltf", assets / f"c{k}.gltf")
    c = tmp_path / "cache"
    argv = [
        sys.executable,
        "-m",
        "skelcli",
        "check",
        str(assets),
        "-f",
        "json",
        "--jobs",
        "2",
        "--cache-dir",
        str(c),
    ]
    expect = subprocess.run([*argv[:-2], "--no-cache"], capture_output=True, text=True).stdout
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate()[0] for p in procs]
    assert outs == [expect, expect]
    assert len(entries(c)) == 8
    for e in entries(c):
        json.loads(e.read_text())
    assert not [p for p in (c / f"v{cache_mod.SCHEMA}").iterdir() if p.name.startswith(".tmp")]
    assert subprocess.run(argv, capture_output=True, text=True).stdout == expect
