"""The Python API as users import it: every documented module path is a file of its own (no
import hook: mypy and IDEs resolve them), the names it documents are the library's objects
and give the library's numbers, ``py.typed`` ships, and ``Skeleton`` reads its hierarchy
through explicit properties."""

from __future__ import annotations

import importlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import FIXTURES, REPO

import skelcli

API = ["skelcli.check", "skelcli.check.runner", "skelcli.fix", "skelcli.diff", "skelcli.fk"]
LINT = FIXTURES / "lint"


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120
    )


# ------------------------------------------------------------------ module paths
@pytest.mark.parametrize("name", [*API, "skelcli.output"])
def test_api_path_is_a_module_file(name):
    """Found by the standard path finder as a source file at the path its name says."""
    spec = importlib.util.find_spec(name)
    assert spec is not None and spec.name == name
    rel = Path(*name.split("."))
    assert Path(spec.origin) in (REPO / rel / "__init__.py", REPO / rel.with_suffix(".py"))
    assert type(spec.loader).__name__ == "SourceFileLoader"
    mod = importlib.import_module(name)
    assert mod.__name__ == name and mod.__file__ == spec.origin


def test_nothing_of_skelcli_in_the_import_system():
    """After importing skelcli and every API module (and running a command), neither
    sys.meta_path nor sys.path_hooks holds anything skelcli put there."""
    code = (
        "import sys\n"
        "before = (list(sys.meta_path), list(sys.path_hooks))\n"
        "import skelcli, " + ", ".join(API) + ", skelcli.output, skelcli.cli\n"
        "from skelcli.cli import run\n"
        "sys.argv = ['skelcli', 'tree', 'fixtures/gen/shuffled.gltf']\n"
        "assert run() == 0\n"
        "mods = [type(f).__module__ for f in (*sys.meta_path, *sys.path_hooks)]\n"
        "mods += [getattr(f, '__module__', '') for f in sys.path_hooks]\n"
        "print([m for m in mods if m.startswith('skelcli')])\n"
        "print((sys.meta_path, sys.path_hooks) == before)\n"
    )
    r = _python(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-2:] == ["[]", "True"]


def test_package_attributes_load_the_api_modules():
    """``import skelcli`` then ``skelcli.fk.relative``: the attribute imports the module."""
    r = _python(
        "import sys, skelcli\n"
        "assert 'skelcli.fk' not in sys.modules and 'numpy' not in sys.modules\n"
        "import skelcli.model.fk as real\n"
        "assert skelcli.fk.relative is real.relative and skelcli.fk is sys.modules['skelcli.fk']\n"
        "assert skelcli.check.lint_file.__module__ == 'skelcli.commands.check.lint'\n"
        "print('ok')\n"
    )
    assert r.stdout == "ok\n", r.stderr
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        skelcli.nope  # noqa: B018


def test_api_names_are_the_library_objects():
    import skelcli.check.runner
    import skelcli.commands.check.config as config
    import skelcli.commands.check.runner as runner
    import skelcli.commands.diff as diff
    import skelcli.commands.fix.repairs as repairs
    import skelcli.model.fk as fk
    from skelcli.commands.check.findings import Finding
    from skelcli.commands.check.lint import lint_file
    from skelcli.rules import RULES

    assert (skelcli.check.lint_file, skelcli.check.Finding, skelcli.check.RULES) == (
        lint_file,
        Finding,
        RULES,
    )
    assert skelcli.check.runner.check_files is runner.check_files
    assert skelcli.check.runner.Settings is config.Settings
    assert (skelcli.fix.plan, skelcli.fix.Repair) == (repairs.plan, repairs.Repair)
    assert (skelcli.diff.diff_report, skelcli.diff.diff_text) == (diff.diff_report, diff.diff_text)
    assert (skelcli.fk.solve_fk, skelcli.fk.relative) == (fk.solve_fk, fk.relative)
    for name in API:
        mod = importlib.import_module(name)
        assert all(getattr(mod, n) is not None for n in mod.__all__), name


def _documented_paths() -> set[str]:
    """Every ``skelcli.a.b`` path and ``from skelcli.x import y`` the README and the pages of
    docs/ name."""
    pages = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
    text = "\n".join(p.read_text(encoding="utf-8") for p in pages)
    # (not ``tool.skelcli.clips``: a TOML table of the configuration, not a Python path)
    paths = set(re.findall(r"(?<!tool\.)\b(skelcli(?:\.[A-Za-z_]\w*)+)", text))
    for mod, names in re.findall(r"from (skelcli[\w.]*) import ([\w, ]+)", text):
        paths |= {f"{mod}.{n.strip()}" for n in names.split(",") if n.strip()}
    files = ("gltf", "glb", "vrm", "vrma", "toml", "json", "sarif", "xml", "html", "csv", "svg")
    return {p for p in paths if p.rsplit(".", 1)[1] not in files}  # file names in examples


def test_every_path_the_readme_names_resolves():
    """Each dotted path of the README is an importable module or an attribute of one (the
    longest importable prefix), so the documentation cannot drift from the package."""
    paths = _documented_paths()
    assert {"skelcli.check.lint_file", "skelcli.fix.plan", "skelcli.fk.relative"} <= paths
    assert "skelcli.check.runner.check_files" in paths and "skelcli.diff.diff_report" in paths
    for path in sorted(paths):
        parts = path.split(".")
        for k in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:k]))
                break
            except ModuleNotFoundError:
                continue
        for attr in parts[k:]:
            assert hasattr(obj, attr), f"README names {path}: {attr!r} not found"
            obj = getattr(obj, attr)


def test_api_gives_the_library_numbers(tmp_path):
    """The documented calls, on files whose answers are known by hand."""
    from skelcli.check import lint_file
    from skelcli.check.runner import Settings, check_files, collect
    from skelcli.diff import diff_report
    from skelcli.fix import plan
    from skelcli.fk import relative, solve_fk

    assert [f.code for f in lint_file(str(LINT / "SK103.gltf"))] == ["SK103", "SK103"]
    files = collect([str(LINT / "SK205.gltf"), str(LINT / "clean.gltf")])
    results = check_files(files, Settings(ignore={"SK205", "SK402", "SK403"}), jobs=1)
    assert [(Path(r.file).name, r.findings) for r in results] == [
        ("SK205.gltf", []),
        ("clean.gltf", []),
    ]
    ed, repairs = plan(skelcli.load(LINT / "SK206.gltf"), {"SK206"})
    assert [(r.code, [c.after for c in r.changes]) for r in repairs] == [
        ("SK206", ["[0, 0, 0, 1]"])
    ]
    data, extra = ed.render(str(tmp_path / "fixed.gltf"))
    assert json.loads(data)["nodes"][4]["rotation"] == [0.0, 0.0, 0.0, 1.0] and extra == {}
    a = skelcli.load(FIXTURES / "gen" / "shuffled.gltf")
    assert diff_report(a, a).verdict == "identical"
    # a two-joint chain by hand: root turned 90° about z at (1, 0, 0), child 2 along its x
    rz = np.array([[0.0, -1, 0, 1], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    tx = np.eye(4)
    tx[0, 3] = 2.0
    world = solve_fk(np.array([-1, 0]), np.stack([rz, tx]))
    np.testing.assert_allclose(world[1, :3, 3], [1.0, 2.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(relative(world, 0)[1], tx, atol=1e-15)  # ⁰T₁ is the child's local


# ------------------------------------------------------------------ typing
def test_py_typed_ships_in_the_package(tmp_path):
    """PEP 561's marker is package data: setuptools' build of the package (the files a wheel
    is made of) holds it, and so does the installed package."""
    assert (Path(skelcli.__file__).parent / "py.typed").is_file()
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy(REPO / name, src / name)
    shutil.copytree(
        REPO / "skelcli", src / "skelcli", ignore=shutil.ignore_patterns("__pycache__", "*.so")
    )
    r = subprocess.run(
        [sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(tmp_path / "lib")],
        cwd=src,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if r.returncode and "setuptools" in r.stderr and "No module named" in r.stderr:
        pytest.skip("setuptools is not installed")
    assert r.returncode == 0, r.stderr
    built = {p.relative_to(tmp_path / "lib").as_posix() for p in (tmp_path / "lib").rglob("*")}
    assert "skelcli/py.typed" in built
    for name in API:  # the API modules are files of the built package too
        rel = name.replace(".", "/")
        assert f"{rel}/__init__.py" in built or f"{rel}.py" in built, name


def test_type_checker_resolves_the_api(tmp_path):
    """mypy finds each documented path and the types of what it re-exports (it could not
    follow the import hook there was)."""
    mypy = shutil.which("mypy", path=str(Path(sys.executable).parent))
    if mypy is None:
        pytest.skip("mypy is not installed (pip install mypy)")
    (tmp_path / "use.py").write_text(
        "from skelcli.check import lint_file\n"
        "from skelcli.check.runner import Settings, check_files\n"
        "from skelcli.fix import plan\n"
        "from skelcli.diff import diff_report\n"
        "from skelcli.fk import relative\n"
        "import skelcli\n"
        "reveal_type(lint_file)\n"
        "reveal_type(plan)\n"
        "reveal_type(skelcli.load)\n"
    )
    r = subprocess.run(  # mypy's cache goes to tmp_path/.mypy_cache (its working directory)
        [mypy, "--follow-imports=silent", "--no-incremental", "--no-error-summary", "use.py"],
        cwd=tmp_path,
        env={"MYPYPATH": str(REPO), "PATH": str(Path(sys.executable).parent)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = r.stdout
    assert "error" not in out, out
    types = re.findall(r'Revealed type is "(.*)"', out)
    assert len(types) == 3, out
    assert "skelcli.commands.check.findings.Finding" in types[0]
    assert "skelcli.commands.fix.repairs.Repair" in types[1]
    assert "skelcli.model.loader.Asset" in types[2]


# ------------------------------------------------------------------ Skeleton
def test_skeleton_properties_by_hand():
    """fixtures/gen/shuffled.gltf: nodes listed children first, a non-joint inside the skin.
    Depth order by hand: Hips(4) → Spine(3) → {Twist(2), Head(5)}, Twist → Arm(1) → Hand(0)."""
    sk = skelcli.load(FIXTURES / "gen" / "shuffled.gltf").skeleton(0)
    assert (sk.kind, sk.skin, sk.name) == ("skin", 0, "Body")
    assert sk.names == ("Hips", "Spine", "Twist", "Head", "Arm", "Hand")
    assert sk.nodes.tolist() == [4, 3, 2, 5, 1, 0]
    assert sk.parents.tolist() == [-1, 0, 1, 1, 2, 4]
    assert sk.depth.tolist() == [0, 1, 2, 2, 3, 4]
    assert sk.levels.tolist() == [0, 1, 2, 4, 5, 6]  # where each depth starts, then the end
    assert sk.joint.tolist() == [True, True, False, True, True, True]  # Twist is not a joint
    assert sk.anchors.tolist() == [-1] * 6 and sk.roots.tolist() == [0]
    assert sk.children() == [[1], [2, 3], [4], [], [5], []]
    assert (sk.flat_index(5), sk.flat_index(0), sk.flat_index(99)) == (3, 5, None)
    assert len(sk) == 6


def test_skeleton_anchor_and_scene_properties():
    """A skin under a non-joint root: its root's local is relative to that glTF parent."""
    from gltfgen import rig

    doc, _ = rig(3)
    asset = skelcli.load(_write(doc))
    sk = asset.skeleton(0)
    armature = next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == "Armature")
    assert sk.kind == "skin" and sk.anchors[0] == armature and sk.joint.all()
    scene = asset.scene_hierarchy()
    assert (
        scene.kind == "scene" and scene.skin is None and scene.anchors.tolist() == [-1] * len(scene)
    )
    assert scene.names[0] == "Armature" and scene.parents[0] == -1


def test_skeleton_forwards_nothing_else():
    """Only the hierarchy's public fields are read through: no attribute falls through."""
    sk = skelcli.load(FIXTURES / "gen" / "shuffled.gltf").skeleton(0)
    for name in ("_flat_of", "nope", "__wrapped__"):
        assert not hasattr(sk, name), name
    public = {n for n in dir(sk.hierarchy) if not n.startswith("_")} - {
        "kind",
        "skin",
        "name",
        "names",
        "nodes",
        "parents",
        "depth",
        "levels",
        "joint",
    }
    assert public == {"anchors", "roots", "flat_index", "children"}
    assert public <= set(type(sk).__dict__)  # each one explicit on Skeleton


def _write(doc: dict) -> Path:
    import tempfile

    d = Path(tempfile.mkdtemp(prefix="skelcli-api-"))
    p = d / "rig.gltf"
    p.write_text(json.dumps(doc))
    return p
