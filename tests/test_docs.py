"""The README and the pages of docs/ are true to the code.

Their examples are real:

- Each ```` ```console ```` block starting ``$ skelcli ...`` equals the command's output (a block
  indented inside a list item too).
- Each ```` ```json ````/```` ```jsonc ```` block whose first line is ``// $ skelcli ...`` shows
  that command's JSON output, by this rule: ``//`` comments are dropped; an object shows a
  subset of the real object's keys; an array shows all the real items, or, when it ends with
  ``...``, its first items; numbers agree to 1e-6; everything else is equal.
- Any other JSON block is an input (a pose file, a config), not an output.

And their reference parts are the code's: the architecture tree names every module, every
command has a page and a README example, the rule table is generated (tests/test_check_rules.py),
the README stays a front page (at most 400 lines) with `.ci/run`'s install command, and MkDocs
builds the pages with --strict (where the `docs` extra is installed).
"""

from __future__ import annotations

import json
import math
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import REPO

from skelcli.cli import cli

BLOCK = re.compile(r"^( *)```console\n\1\$ (skelcli [^\n]*)\n(.*?)^\1```", re.S | re.M)
JSON_BLOCK = re.compile(r"```jsonc?\n(.*?)```", re.S)
COMMAND = re.compile(r"// \$ (skelcli [^\n]*)\n")
MORE = "\x00more"  # stands for `...` in an example (no real string holds a NUL)
TOL = 1e-6


DOCS = REPO / "docs"
PAGES = [REPO / "README.md", *sorted(DOCS.rglob("*.md"))]
MAX_README_LINES = 400


def _readme() -> str:
    return (REPO / "README.md").read_text(encoding="utf-8")


def _text(page: Path) -> str:
    return page.read_text(encoding="utf-8")


def _console_blocks():
    """(page, command, expected output) of every console example, indentation removed."""
    for page in PAGES:
        for indent, cmd, body in BLOCK.findall(_text(page)):
            lines = body.splitlines(True)
            yield (
                page,
                cmd,
                "".join(ln[len(indent) :] if ln.startswith(indent) else ln for ln in lines),
            )


def _run(cmd: str) -> str:
    r = CliRunner().invoke(cli, shlex.split(cmd.split("|")[0])[1:])
    assert r.exit_code in (0, 1), (cmd, r.output)
    return r.stdout


def parse_example(text: str):
    """An example's JSON: ``//`` comments dropped and ``...`` made a marker, outside strings."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if c == '"':
            m = re.compile(r'"(?:[^"\\]|\\.)*"').match(text, i)
            out.append(m.group())
            i = m.end()
        elif text.startswith("//", i):
            i = text.find("\n", i) if "\n" in text[i:] else n
        elif text.startswith("...", i):
            out.append(json.dumps(MORE))
            i += 3
        else:
            out.append(c)
            i += 1
    return json.loads("".join(out))


def mismatch(shown, real, where: str = "") -> str | None:
    """Where ``shown`` (an example) is not a subset of ``real`` by the rule above, else None."""
    if isinstance(shown, dict):
        if not isinstance(real, dict):
            return f"{where}: an object in the README, {type(real).__name__} in the output"
        for k, v in shown.items():
            if k not in real:
                return f"{where}/{k}: not in the output"
            bad = mismatch(v, real[k], f"{where}/{k}")
            if bad:
                return bad
        return None
    if isinstance(shown, list):
        if not isinstance(real, list):
            return f"{where}: an array in the README, {type(real).__name__} in the output"
        more = bool(shown) and shown[-1] == MORE
        items = shown[:-1] if more else shown
        if (len(real) < len(items)) if more else (len(real) != len(items)):
            return f"{where}: {len(items)}{'+' if more else ''} items in the README, {len(real)} in the output"
        for k, v in enumerate(items):
            bad = mismatch(v, real[k], f"{where}/{k}")
            if bad:
                return bad
        return None
    numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (shown, real))
    if numbers:
        return (
            None
            if math.isclose(shown, real, rel_tol=0, abs_tol=TOL)
            else f"{where}: {shown} != {real}"
        )
    return (
        None if shown == real and type(shown) is type(real) else f"{where}: {shown!r} != {real!r}"
    )


def test_console_examples_match(monkeypatch):
    monkeypatch.chdir(REPO)
    blocks = list(_console_blocks())
    assert len(blocks) >= 25
    assert len({p for p, _, _ in blocks}) >= 12  # the README and most pages show real runs
    for page, cmd, expected in blocks:
        args = shlex.split(cmd.split("|")[0])[1:]
        out = CliRunner().invoke(cli, args).output
        if "| head -" in cmd:
            out = "".join(out.splitlines(True)[: int(cmd.rsplit("-", 1)[1])])
        assert out == expected, f"{page.relative_to(REPO)}: {cmd}"


def test_json_examples_match(monkeypatch):
    monkeypatch.chdir(REPO)
    checked = 0
    for page in PAGES:
        for body in JSON_BLOCK.findall(_text(page)):
            m = COMMAND.match(body)
            if not m:
                continue
            bad = mismatch(parse_example(body[m.end() :]), json.loads(_run(m.group(1))))
            assert bad is None, f"{page.relative_to(REPO)}: {m.group(1)}: {bad}"
            checked += 1
    assert checked >= 3  # tree --json, fk --format json, diff --json


def test_json_rule_by_hand():
    """The subset rule itself, on small cases with known answers."""
    shown = parse_example('// c\n{"a": [1, 2, ...], "s": "x // not a comment ...", "f": 0.0}  // c')
    assert shown == {"a": [1, 2, MORE], "s": "x // not a comment ...", "f": 0.0}
    real = {"a": [1, 2, 3], "s": "x // not a comment ...", "f": 4e-7, "extra": True}
    assert mismatch(shown, real) is None
    assert mismatch(shown, dict(real, f=2e-6)) == "/f: 0.0 != 2e-06"
    assert mismatch(shown, dict(real, a=[1])) == "/a: 2+ items in the README, 1 in the output"
    assert mismatch({"a": [1, 2]}, real) == "/a: 2 items in the README, 3 in the output"
    assert mismatch({"missing": 1}, real) == "/missing: not in the output"
    assert mismatch({"extra": 1}, real) == "/extra: 1 != True"  # a bool is not a number
    assert mismatch({"s": "y"}, real) == "/s: 'y' != 'x // not a comment ...'"


def test_the_install_command_is_the_one_ci_runs():
    """The `pip install -e ".[...]"` lines of the README and the pages name the extras `.ci/run`
    installs, which are every extra pyproject.toml declares."""
    pattern = re.compile(r'pip install -e "(\.\[[^\]]*\])"')
    ci = pattern.findall((REPO / ".ci" / "run").read_text(encoding="utf-8"))
    shown = [x for page in PAGES for x in pattern.findall(_text(page))]
    assert len(ci) == 1 and shown and set(shown) == set(ci), (ci, shown)
    assert pattern.findall(_readme()) == ci
    import tomllib

    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert set(ci[0][2:-1].split(",")) == set(extras)


# ------------------------------------------------------------------ the pages against the code
def test_the_readme_is_a_front_page():
    text = _readme()
    n = text.count("\n")
    assert n <= MAX_README_LINES, f"README.md: {n} lines (the reference goes to docs/)"
    for link in re.findall(r"\]\(((?:docs/)?[\w./-]+\.(?:md|svg))(?:#[\w-]*)?\)", text):
        assert (REPO / link).is_file(), link


def _commands() -> list[str]:
    return sorted(cli.commands)


def test_every_command_has_a_page_and_a_readme_example():
    readme = _readme()
    nav = (REPO / "mkdocs.yml").read_text(encoding="utf-8")
    for name in _commands():
        page = DOCS / "commands" / f"{name}.md"
        assert page.is_file(), f"no page {page.relative_to(REPO)}"
        assert f"commands/{name}.md" in nav, f"mkdocs.yml: {name} not in nav"
        assert _text(page).startswith(f"# `skelcli {name}`"), page
        assert re.search(rf"^\$ skelcli {name}\b", readme, re.M), f"README: no example of {name}"
    pages = sorted(p.stem for p in (DOCS / "commands").glob("*.md"))
    assert pages == _commands(), "a page of a command that does not exist"


TREE = re.compile(r"```text\n(skelcli/\n.*?)```", re.S)
NAME = re.compile(r"^(?:[\w.*]+/|[\w.]+\.(?:py|c|json)|[\w]+/\*\.json)$")


def architecture_tree(text: str) -> set[str]:
    """The paths the architecture tree names (folders end with /), read from its box drawing:
    each level is 4 columns; a line names one or more entries before its description."""
    block = TREE.search(text)
    assert block, "docs/architecture.md: no tree of skelcli/"
    stack = ["skelcli/"]
    out = {"skelcli/"}
    for line in block.group(1).splitlines()[1:]:
        m = re.match(r"^((?:│   |    |├── |└── )*)(.*)$", line)
        depth, rest = len(m.group(1)) // 4, m.group(2)
        for tok in rest.split():
            if not NAME.match(tok):
                break
            if "/" in tok and not tok.endswith("/"):  # a folder's files: conventions/*.json
                out.add(stack[depth - 1] + tok.split("/")[0] + "/")
            path = stack[depth - 1] + tok
            out.add(path)
            if tok.endswith("/"):
                del stack[depth:]
                stack.append(path)
    return out


def test_the_architecture_tree_is_the_code():
    import fnmatch

    named = architecture_tree(_text(DOCS / "architecture.md"))
    pkg = REPO / "skelcli"
    real = {"skelcli/"}
    for p in pkg.rglob("*"):
        if "__pycache__" in p.parts or p.suffix not in (".py", ".c", ".json", ""):
            continue
        if p.suffix == "" and not p.is_dir():
            continue
        rel = "skelcli/" + p.relative_to(pkg).as_posix() + ("/" if p.is_dir() else "")
        real.add(rel)
    globs = {n for n in named if "*" in n}
    covered = {r for r in real if any(fnmatch.fnmatch(r, g) for g in globs)}
    assert sorted(real - named - covered) == [], "modules the tree does not name"
    assert sorted(named - real - globs) == [], "names in the tree that are no module"


def test_architecture_tree_parser_by_hand():
    text = "```text\nskelcli/\n├── a.py  b.py   two files\n├── sub/   a folder\n│   ├── c.py\n│   └── d/\n│       └── x/*.json  data\n└── e.c\n```"
    assert architecture_tree(text) == {
        "skelcli/",
        "skelcli/a.py",
        "skelcli/b.py",
        "skelcli/sub/",
        "skelcli/sub/c.py",
        "skelcli/sub/d/",
        "skelcli/sub/d/x/",
        "skelcli/sub/d/x/*.json",
        "skelcli/e.c",
    }


def test_mkdocs_builds_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="the docs extra (MkDocs) is not installed")
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "site" / "commands" / "check" / "index.html").is_file()
