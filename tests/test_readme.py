"""The README's examples are real.

- Each ```` ```console ```` block starting ``$ skelcli ...`` equals the command's output.
- Each ```` ```json ````/```` ```jsonc ```` block whose first line is ``// $ skelcli ...`` shows
  that command's JSON output, by this rule: ``//`` comments are dropped; an object shows a
  subset of the real object's keys; an array shows all the real items, or, when it ends with
  ``...``, its first items; numbers agree to 1e-6; everything else is equal.
- Any other JSON block is an input (a pose file, a config), not an output.
"""

from __future__ import annotations

import json
import math
import re
import shlex

from click.testing import CliRunner
from conftest import REPO

from skelcli.cli import cli

BLOCK = re.compile(r"```console\n\$ (skelcli [^\n]*)\n(.*?)```", re.S)
JSON_BLOCK = re.compile(r"```jsonc?\n(.*?)```", re.S)
COMMAND = re.compile(r"// \$ (skelcli [^\n]*)\n")
MORE = "\x00more"  # stands for `...` in an example (no real string holds a NUL)
TOL = 1e-6


def _readme() -> str:
    return (REPO / "README.md").read_text(encoding="utf-8")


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
    blocks = BLOCK.findall(_readme())
    assert len(blocks) >= 4
    for cmd, expected in blocks:
        args = shlex.split(cmd.split("|")[0])[1:]
        out = CliRunner().invoke(cli, args).output
        if "| head -" in cmd:
            out = "".join(out.splitlines(True)[: int(cmd.rsplit("-", 1)[1])])
        assert out == expected, cmd


def test_json_examples_match(monkeypatch):
    monkeypatch.chdir(REPO)
    checked = 0
    for body in JSON_BLOCK.findall(_readme()):
        m = COMMAND.match(body)
        if not m:
            continue
        bad = mismatch(parse_example(body[m.end() :]), json.loads(_run(m.group(1))))
        assert bad is None, f"{m.group(1)}: {bad}"
        checked += 1
    assert checked >= 2  # tree --json and fk --format json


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
    """README's `pip install -e ".[...]"` lines name the extras `.ci/run` installs."""
    pattern = re.compile(r'pip install -e "(\.\[[^\]]*\])"')
    ci = pattern.findall((REPO / ".ci" / "run").read_text(encoding="utf-8"))
    shown = pattern.findall(_readme())
    assert len(ci) == 1 and shown and set(shown) == set(ci), (ci, shown)
