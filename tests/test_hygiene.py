"""The test-suite's own guards: the checkout guard of conftest.py sees every kind of write."""

from __future__ import annotations

import os

from conftest import _changes, _tree_state


def test_checkout_guard_sees_new_changed_and_deleted_files(tmp_path):
    (tmp_path / "a.txt").write_text("a")
    (tmp_path / "b.txt").write_text("b")
    (tmp_path / "__pycache__").mkdir()
    before = _tree_state(tmp_path)
    assert sorted(before) == ["a.txt", "b.txt"]
    (tmp_path / "c.txt").write_text("c")
    (tmp_path / "empty").mkdir()
    (tmp_path / "b.txt").unlink()
    st = os.stat(tmp_path / "a.txt")
    os.utime(tmp_path / "a.txt", ns=(st.st_atime_ns, st.st_mtime_ns + 1))  # same bytes, rewritten
    (tmp_path / "__pycache__" / "x.pyc").write_bytes(b"ignored")
    (tmp_path / "_fkc.cpython-311-x86_64-linux-gnu.so").write_bytes(b"ignored")
    assert _changes(before, _tree_state(tmp_path)) == [
        "new      c.txt",
        "new      empty/",
        "deleted  b.txt",
        "modified a.txt",
    ]


def _load_builder(path, name):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_generated_fixtures_rebuild_byte_identically(tmp_path, monkeypatch):
    """fixtures/build.py and fixtures/hostile/build.py, written on tests/gltfgen.py, reproduce
    the committed files byte for byte (built into tmp_path, never into the checkout)."""
    from conftest import FIXTURES

    gen = _load_builder(FIXTURES / "build.py", "gen_build")
    monkeypatch.setattr(gen, "OUT", tmp_path / "gen")
    (tmp_path / "gen").mkdir()
    for step in (gen.chain, gen.shuffled, gen.accessors_glb, gen.external, gen.forest):
        step()
    hostile = _load_builder(FIXTURES / "hostile" / "build.py", "hostile_build")
    monkeypatch.setattr(hostile, "HERE", tmp_path / "hostile")
    (tmp_path / "hostile").mkdir()
    hostile.main()
    for sub in ("gen", "hostile"):
        built = sorted(p.name for p in (tmp_path / sub).iterdir())
        committed = sorted(p.name for p in (FIXTURES / sub).iterdir() if p.name != "build.py")
        assert built == committed, sub
        for name in built:
            assert (tmp_path / sub / name).read_bytes() == (FIXTURES / sub / name).read_bytes(), (
                f"fixtures/{sub}/{name} differs: rerun its build.py"
            )


def test_commands_run_without_pygltflib(tmp_path):
    """pygltflib is a test-only dependency: every command works when it cannot be imported."""
    import subprocess
    import sys

    from conftest import GEN

    code = (
        "import sys; sys.modules['pygltflib'] = None\n"  # `import pygltflib` now raises
        "from skelcli.cli import main\n"
        "sys.argv = ['skelcli'] + sys.argv[1:]\n"
        "main()\n"
    )
    out = tmp_path / "w.npy"
    for args in (
        ["tree", GEN / "chain.gltf", "--json"],
        ["fk", GEN / "accessors.glb", "-f", "npy", "-o", out],
        ["check", GEN / "shuffled.gltf", "-f", "json"],
    ):
        r = subprocess.run(
            [sys.executable, "-c", code, *map(str, args)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        said = f"Wrote {out}.\n" if out in args else ""  # what every command says after -o FILE
        assert r.returncode in (0, 1) and r.stderr == said, (args, r.stderr)
    import numpy as np

    assert np.load(out).shape == (1, 2, 4, 4)  # the GLB's two joints at rest
