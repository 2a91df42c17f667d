"""The package's structure. The one-way flow of imports between layers is import-linter's
contract (``[tool.importlinter]`` in pyproject.toml, run here and by .ci/run); these are the
rules it cannot express: no import cycle at all (lazy imports count), the package layout, one
limit per measure and only the kernel module loading the compiled kernel (both seen in what the
commands do)."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "skelcli"
MODULES = sorted(PKG.rglob("*.py"))
CHECK = PKG / "commands" / "check"


def tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), str(path))


def defined(path: Path) -> set[str]:
    return {n.name for n in ast.walk(tree(path)) if isinstance(n, (ast.FunctionDef, ast.ClassDef))}


def assigned(path: Path) -> set[str]:
    out = set()
    for n in tree(path).body:
        targets = (
            n.targets
            if isinstance(n, ast.Assign)
            else [n.target]
            if isinstance(n, ast.AnnAssign)
            else []
        )
        out |= {t.id for t in targets if isinstance(t, ast.Name)}
    return out


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_only(node: ast.AST) -> set[int]:
    """ids of the import nodes inside ``if TYPE_CHECKING:`` blocks (annotations, never run)."""
    out = set()
    for n in ast.walk(node):
        if isinstance(n, ast.If) and isinstance(n.test, ast.Name) and n.test.id == "TYPE_CHECKING":
            out |= {id(m) for b in n.body for m in ast.walk(b)}
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> skelcli modules it imports, at module level or inside functions (lazily)."""
    names = {module_name(p): p for p in MODULES}
    graph = {}
    for name, p in names.items():
        pkg = name if p.name == "__init__.py" else name.rsplit(".", 1)[0]
        t = tree(p)
        skip = _type_checking_only(t)
        deps = set()
        for n in ast.walk(t):
            if id(n) in skip:
                continue
            if isinstance(n, ast.ImportFrom):
                if n.level:
                    base = pkg.split(".")[: len(pkg.split(".")) - n.level + 1]
                    target = ".".join(base + ([n.module] if n.module else []))
                else:
                    target = n.module or ""
                subs = [f"{target}.{a.name}" for a in n.names if f"{target}.{a.name}" in names]
                deps |= set(subs) if subs else {target} & names.keys()
            elif isinstance(n, ast.Import):
                deps |= {a.name for a in n.names} & names.keys()
        graph[name] = deps - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_the_cycle_finder_finds_cycles():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"} - {"e"}, "f": {"g"}, "g": {"f"}}
    assert sorted(cycles(g)) == [["a", "b", "c"], ["f", "g"]]


def test_no_import_cycles():
    """None at all, lazy imports included (a cycle makes import order matter and hides a layer
    that should be split); a package ``__init__`` and the modules it re-exports count like any
    other pair."""
    graph = import_graph()
    # the finder sees lazy imports (inside functions) and package-relative ones
    assert "skelcli.model.animation" in graph["skelcli.model.reader"]
    assert "skelcli.rules" in graph["skelcli.model.diagnostics"]
    # skelcli/__init__.py imports its API lazily and every module may read __version__ from it
    graph = {k: v - {"skelcli"} for k, v in graph.items() if k != "skelcli"}
    assert cycles(graph) == []


def test_import_linter_contracts_hold():
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("import-linter is not installed (pip install '.[test]')")
    r = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout


def test_package_layout():
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert len(top) <= 8, top
    for init in PKG.rglob("__init__.py"):
        if init.parent == PKG:
            continue
        doc = ast.get_docstring(tree(init)) or ""
        assert "May import" in doc, (
            f"{init.relative_to(ROOT)}: the docstring says what it may import"
        )
    # the rule registry is a table (data), so it is held to a larger bound
    for p in MODULES:
        n = len(p.read_text(encoding="utf-8").splitlines())
        limit = 1000 if p.name == "rules.py" else 900
        assert n <= limit, f"{p.relative_to(ROOT)}: {n} lines"


def test_cli_view_choices_are_the_renderers_views():
    """cli/render.py spells the views out (importing numpy for --help would cost start-up)."""
    from skelcli.cli import cli
    from skelcli.commands.render import VIEWS

    view = next(p for p in cli.commands["render"].params if p.name == "view")
    assert set(view.type.choices) == set(VIEWS)


# ------------------------------------------------------------------ one limit per measure
def _fails(*args: str) -> str:
    from click.testing import CliRunner

    from skelcli.cli import cli

    r = CliRunner().invoke(cli, list(args))
    assert r.exit_code == 2 and r.output.count("\n") == 1, r.output
    return r.output


def test_each_request_limit_comes_from_limits():
    """Every command refuses an oversized request with the number skelcli.limits holds (before
    allocating): the text outputs share MAX_TEXT_MATRICES, a clip's frames MAX_MATRICES."""
    from skelcli import limits
    from skelcli.model.sampling import clip_times

    chain = str(ROOT / "fixtures" / "gen" / "chain.gltf")  # a skin of 3 joints, Wave of 2 s
    text = f"limit of {limits.MAX_TEXT_MATRICES // 3:,} frames"
    assert text in _fails("fk", chain, "-a", "Wave", "--fps", "1e6")
    bvh = f"limit of {limits.MAX_TEXT_MATRICES:,} joint transforms"
    assert bvh in _fails("export", chain, "-a", "Wave", "--fps", "1e6", "-o", "-")
    import skelcli

    clip = skelcli.load(chain).animation("Wave")
    with pytest.raises(skelcli.UsageError, match=f"limit of {limits.MAX_MATRICES:,} frames"):
        clip_times(clip, 1e7)


def test_check_and_fix_share_the_unit_quaternion_tolerance(tmp_path):
    """SK206 (check) and its repair (fix) draw the line at the same quaternion length, the one
    the rule registry prints (rules.UNIT, without importing numpy, equal to UNIT_TOL)."""
    import json

    from click.testing import CliRunner

    from skelcli.cli import cli
    from skelcli.model.transforms import UNIT_TOL
    from skelcli.rules import UNIT

    assert UNIT == UNIT_TOL
    src = json.loads((ROOT / "fixtures" / "lint" / "SK206.gltf").read_text())
    for length, flagged in ((1 + 0.9 * UNIT, False), (1 + 1.1 * UNIT, True)):
        src["nodes"][4]["rotation"] = [0.0, 0.0, 0.0, length]
        p = tmp_path / f"q{length}.gltf"
        p.write_text(json.dumps(src))
        r = CliRunner().invoke(cli, ["check", str(p), "--select", "SK206", "--no-cache"])
        assert ("SK206" in r.output) is flagged, r.output
        r = CliRunner().invoke(cli, ["fix", str(p), "--select", "SK206", "--dry-run"])
        assert ("1 change" in r.output) is flagged, r.output


def test_only_the_kernel_module_loads_the_compiled_kernel():
    """With the kernel switched off (SKELCLI_NO_EXT=1, which model.kernels obeys) no command
    loads it: nothing imports skelcli.model._fkc but model.kernels."""
    code = (
        "import sys\n"
        "from skelcli.cli import run\n"
        "for argv in (['tree', F], ['fk', F, '-a', 'Wave', '--fps', '4'], ['check', '--no-cache', F],"
        " ['render', F, '-o', '-'], ['info', F], ['diff', F, F]):\n"
        "    sys.argv = ['skelcli', *argv]\n"
        "    assert run() in (0, 1), argv\n"
        "print(sorted(m for m in sys.modules if m.endswith(('_fkc', '_meshopt'))))\n"
    )
    import os

    env = dict(os.environ, SKELCLI_NO_EXT="1")
    r = subprocess.run(
        [sys.executable, "-c", f"F = {str(ROOT / 'fixtures' / 'gen' / 'chain.gltf')!r}\n" + code],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "[]"
