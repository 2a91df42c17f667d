"""The README's console examples are real: each `$ skelcli ...` block equals the command's output."""
from __future__ import annotations

import re
import shlex

from click.testing import CliRunner

from conftest import REPO
from skelcli.cli import cli

BLOCK = re.compile(r"```console\n\$ (skelcli [^\n]*)\n(.*?)```", re.S)


def test_console_examples_match(monkeypatch):
    monkeypatch.chdir(REPO)
    text = (REPO / "README.md").read_text(encoding="utf-8")
    blocks = BLOCK.findall(text)
    assert len(blocks) >= 4
    for cmd, expected in blocks:
        args = shlex.split(cmd.split("|")[0])[1:]
        out = CliRunner().invoke(cli, args).output
        if "| head -" in cmd:
            out = "".join(out.splitlines(True)[: int(cmd.rsplit("-", 1)[1])])
        assert out == expected, cmd
