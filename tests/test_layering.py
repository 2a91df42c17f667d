"""The structure issue 8 asked for, as checks on the source: one reader (no second number
parser, node-graph subset, rest-pose decoder or quaternion policy under skelcli/check/), one
definition of each constant, a one-way flow of imports, no dead helpers."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "skelcli"
MODULES = sorted(PKG.rglob("*.py"))


def tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), str(path))


def defined(path: Path) -> set[str]:
    return {n.name for n in ast.walk(tree(path)) if isinstance(n, (ast.FunctionDef, ast.ClassDef))}


def assigned(path: Path) -> set[str]:
    out = set()
    for n in tree(path).body:
        targets = n.targets if isinstance(n, ast.Assign) else [n.target] if isinstance(n, ast.AnnAssign) else []
        out |= {t.id for t in targets if isinstance(t, ast.Name)}
    return out


def imports(path: Path) -> set[str]:
    """Relative module names a module imports (``.frames`` -> 'frames', ``..fk`` -> '..fk')."""
    out = set()
    for n in ast.walk(tree(path)):
        if isinstance(n, ast.ImportFrom) and n.level:
            out.add("." * (n.level - 1) + (n.module or ""))
    return out


def test_check_has_no_second_reader():
    """The readers check used to have of its own (issue 8): gone, not renamed."""
    forbidden = {"numbers", "rest_locals", "build_graph", "_unit", "_loops", "_cut_points", "_bfs",
                 "as_index", "_samplers", "Rest", "Graph"}
    for path in sorted((PKG / "commands" / "check").glob("*.py")):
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


def test_context_does_not_import_the_rule_families():
    """The cycle animations <-> context <-> frames is gone: families import the context only."""
    assert not imports(PKG / "commands" / "check" / "context.py") & {"frames", "animations", "skins", "meshes", "structure"}
    for fam in ("frames", "skins", "animations", "meshes", "structure"):
        assert "animations" not in imports(PKG / "commands" / "check" / f"{fam}.py") or fam == "animations"


def test_core_never_imports_the_command_layer():
    """file -> model -> commands -> cli: the model and file layers import no command."""
    for p in [*(PKG / "model").glob("*.py"), *(PKG / "file").glob("*.py")]:
        assert not {i for i in imports(p) if "commands" in i or i.endswith("cli")}, p.name


def test_only_kernels_imports_the_compiled_kernel():
    for p in MODULES:
        if p.name != "kernels.py":
            assert "_fkc" not in {a.name for n in ast.walk(tree(p)) if isinstance(n, ast.ImportFrom)
                                  for a in n.names}, p.name


def test_parallel_check_uses_the_platforms_start_method():
    src = (PKG / "commands" / "check" / "runner.py").read_text(encoding="utf-8")
    assert '"fork"' not in src and "get_context()" in src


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
