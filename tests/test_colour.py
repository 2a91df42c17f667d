"""Colour: `--color auto|always|never`, NO_COLOR (no-color.org) and FORCE_COLOR
(force-color.org), read as bytes from a real pseudo-terminal and from a pipe."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from conftest import REPO

pty = pytest.importorskip("pty")  # POSIX only

FILE = REPO / "fixtures" / "lint" / "SK206.gltf"  # one error finding: a coloured severity
ESC = b"\x1b["


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NO_COLOR", "FORCE_COLOR", "TERM")}
    env["TERM"] = "xterm-256color"
    env.update(extra)
    return env


def _argv(*args: str) -> list[str]:
    return [sys.executable, "-m", "skelcli", *args]


def on_tty(*args: str, **env: str) -> bytes:
    """What skelcli writes to a terminal: stdout is the slave end of a pty."""
    master, slave = pty.openpty()
    try:
        p = subprocess.Popen(
            _argv(*args), stdout=slave, stderr=subprocess.DEVNULL, env=_env(**env), cwd=REPO
        )
        os.close(slave)
        slave = -1
        out = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # EIO: the child closed the terminal
                break
            if not chunk:
                break
            out += chunk
        p.wait(timeout=60)
    finally:
        os.close(master)
        if slave >= 0:
            os.close(slave)
    return out


def piped(*args: str, **env: str) -> bytes:
    return subprocess.run(
        _argv(*args), capture_output=True, env=_env(**env), cwd=REPO, timeout=60
    ).stdout


CHECK = ("check", "--no-cache", str(FILE))


def test_terminal_by_default_and_never_in_a_pipe():
    tty = on_tty(*CHECK)
    assert b"SK206" in tty and ESC + b"31merror" + ESC + b"0m" in tty
    pipe = piped(*CHECK)
    assert b"SK206" in pipe and ESC not in pipe


@pytest.mark.parametrize("value", ["1", "true", "0"])  # any non-empty value (no-color.org)
def test_no_color_on_a_terminal(value):
    out = on_tty(*CHECK, NO_COLOR=value)
    assert b"SK206" in out and ESC not in out


def test_empty_no_color_is_unset():
    assert ESC in on_tty(*CHECK, NO_COLOR="")


def test_force_color_in_a_pipe():
    out = piped(*CHECK, FORCE_COLOR="1")
    assert ESC + b"31merror" + ESC + b"0m" in out
    assert ESC not in piped(*CHECK, FORCE_COLOR="")
    assert ESC not in piped(*CHECK, FORCE_COLOR="1", NO_COLOR="1")  # NO_COLOR wins


def test_dumb_terminal():
    assert ESC not in on_tty(*CHECK, TERM="dumb")


def test_color_option_overrides_both():
    assert ESC not in on_tty(*CHECK, "--color", "never")
    assert ESC not in on_tty(*CHECK, "--color", "never", FORCE_COLOR="1")
    assert ESC in piped(*CHECK, "--color", "always")
    assert ESC in piped(*CHECK, "--color", "always", NO_COLOR="1")
    assert ESC in on_tty(*CHECK, "--color", "auto")
    assert ESC not in on_tty(*CHECK, "--color", "auto", NO_COLOR="1")
    # a global option too, before the command; the command's own wins
    assert ESC in piped("--color", "always", *CHECK)
    assert ESC not in piped("--color", "always", *CHECK, "--color", "never")


def test_colour_never_reaches_a_file(tmp_path):
    out = tmp_path / "report.txt"
    piped(*CHECK, "--color", "always", "-o", str(out))
    text = out.read_bytes()
    assert b"SK206" in text and ESC not in text


def test_machine_formats_are_never_coloured():
    for fmt in ("json", "github", "sarif"):
        assert ESC not in piped(*CHECK, "--format", fmt, "--color", "always")
