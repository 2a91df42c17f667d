"""The structure issues 8 and 15 asked for, as checks on the source. The one-way flow of imports
between layers is import-linter's contract (``[tool.importlinter]`` in pyproject.toml, run here and
by .ci/run); these are the rules it cannot express: no import cycle at all (lazy imports count),
the package layout, one reader, one definition of each constant, no dead names."""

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
    """Not the four of issue 15 (accessors-draco, reader-animation/hierarchy/rest,
    context-magnitude-meshes, formats-html) nor any other, lazy imports included; a package
    ``__init__`` and the modules it re-exports count like any other pair."""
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


def test_readme_python_api_paths_still_import():
    """The module paths of the README's Python API (issue 15: unchanged by the layout)."""
    code = (
        "import skelcli, skelcli.check.runner\n"
        "from skelcli.check import lint_file, Finding, Options, RULES\n"
        "from skelcli.check.runner import check_files\n"
        "from skelcli.fix import plan\nfrom skelcli.diff import diff_report, diff_text, diff_json\n"
        "from skelcli.output import atomic_output\nfrom skelcli.fk import relative, solve_fk\n"
        "import skelcli.commands.check.lint as real\n"
        "assert skelcli.check.lint_file is real.lint_file and lint_file is real.lint_file\n"
        "assert skelcli.fk.relative is relative and skelcli.fix.plan is plan\n"
        "assert skelcli.check.runner.check_files is check_files\n"
        "assert skelcli.check.__spec__.name == 'skelcli.commands.check'\n"
        "assert skelcli.diff.diff_report is diff_report and skelcli.output.atomic_output is atomic_output\n"
        "print('ok')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.stdout == "ok\n", r.stderr


def test_check_has_no_second_reader():
    """The readers check used to have of its own (issue 8): gone, not renamed."""
    forbidden = {
        "numbers",
        "rest_locals",
        "build_graph",
        "_unit",
        "_loops",
        "_cut_points",
        "_bfs",
        "as_index",
        "_samplers",
        "Rest",
        "Graph",
    }
    for path in sorted(CHECK.rglob("*.py")):
        assert not defined(path) & forbidden, (path.name, defined(path) & forbidden)
        assert "TRS_DEFAULT" not in assigned(path) and "UNIT_TOL" not in assigned(path), path.name


@pytest.mark.parametrize("name", ["MAX_MATRICES", "MAX_TEXT_MATRICES", "UNIT_TOL", "CHUNK_BYTES"])
def test_each_constant_is_defined_once(name):
    where = [p.relative_to(PKG).as_posix() for p in MODULES if name in assigned(p)]
    assert len(where) == 1, where


def test_no_literal_limits_outside_their_module():
    for p in MODULES:
        if p.name != "limits.py":
            assert "20_000_000" not in p.read_text(encoding="utf-8"), p.name


def test_only_kernels_imports_the_compiled_kernel():
    for p in MODULES:
        if p.name != "kernels.py":
            assert "_fkc" not in {
                a.name for n in ast.walk(tree(p)) if isinstance(n, ast.ImportFrom) for a in n.names
            }, p.name


def test_no_dead_module_level_names():
    """Module constants nothing reads (GLB_MAGIC, TRS_DEFAULT, SET were such)."""
    sources = {p: p.read_text(encoding="utf-8") for p in MODULES}
    everything = "\n".join(sources.values())
    for p in MODULES:
        for name in assigned(p):
            if name.startswith("__") or name.isupper() is False:
                continue
            assert everything.count(name) > 1, f"{p.name}: {name} is never used"


def test_cli_view_choices_are_the_renderers_views():
    """cli.py spells the views out (importing numpy for --help would cost start-up)."""
    from skelcli.cli import cli
    from skelcli.commands.render import VIEWS

    view = next(p for p in cli.commands["render"].params if p.name == "view")
    assert set(view.type.choices) == set(VIEWS)
