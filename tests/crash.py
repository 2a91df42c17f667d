"""One crash detector for every test that feeds hostile or fuzzed input to skelcli.

A crash is not only a traceback: `tree`/`fk` turn an unexpected exception into
``skelcli: error: internal error: ...``, and `check` turns a rule family that raised
into an ``SK001`` finding (``check '<family>' failed: <Exception>``) or a whole file
that raised into ``SK000 check failed: <Exception>``. Any of these fails the test.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable
from typing import Any

# text signs, in any output format of any command (text, json, github, junit, sarif)
SIGNS = (
    (re.compile(r"Traceback \(most recent call last\)"), "a Python traceback"),
    (re.compile(r"internal error"), "an internal error"),
    (re.compile(r"\bSK001\b"), "an SK001 (a check rule family crashed)"),
    (re.compile(r"check failed: "), "SK000 'check failed:' (check crashed on the file)"),
    (
        re.compile(r"cannot read: \w*(Error|Exception)\b"),
        "SK000 'cannot read: <Exception>' (last resort)",
    ),
)


def crash_signs(text: str) -> list[str]:
    """What in ``text`` shows a crash (empty when none), with the line it is on."""
    out = []
    for rx, what in SIGNS:
        m = rx.search(text)
        if m:
            start = text.rfind("\n", 0, m.start()) + 1
            end = text.find("\n", m.end())
            out.append(f"{what}: {text[start : end if end >= 0 else None].strip()[:300]}")
    return out


def _sarif_results(text: str) -> str | None:
    """A SARIF log's results as ``ruleId message`` lines (its rule catalog lists SK001 in
    every log, so the raw text would always match); None when ``text`` is not SARIF."""
    if '"runs"' not in text:
        return None
    try:
        log = json.loads(text)
    except ValueError:
        return None
    if not isinstance(log, dict) or not isinstance(log.get("runs"), list):
        return None
    return "\n".join(
        f"{res.get('ruleId')} {res.get('message', {}).get('text', '')}"
        for run in log["runs"]
        for res in run.get("results", [])
    )


def finding_crashes(findings: Iterable[Any]) -> list[str]:
    """The findings of ``lint_file``/``check_files`` that are crashes, as text."""
    bad = []
    for f in findings:
        if f.code == "SK001" or (f.code == "SK000" and crash_signs(f.message)):
            bad.append(f"{f.code} {f.pointer}: {f.message}"[:300])
    return bad


def result_crashes(r: Any) -> list[str]:
    """Crash signs in a click ``Result`` (stdout and stderr) or a ``CompletedProcess``."""
    if hasattr(r, "returncode"):  # subprocess.CompletedProcess
        out, err = (
            x.decode(errors="replace") if isinstance(x, bytes) else x or ""
            for x in (r.stdout, r.stderr)
        )
        sarif = _sarif_results(out)
        return crash_signs(out if sarif is None else sarif) + crash_signs(err)
    exc = getattr(r, "exception", None)
    bad = (
        []
        if exc is None or isinstance(exc, SystemExit)
        else [f"uncaught {type(exc).__name__}: {exc}"[:300]]
    )
    sarif = _sarif_results(r.stdout)
    return bad + crash_signs(r.stdout if sarif is None else sarif) + crash_signs(r.stderr)


def assert_no_crash(r: Any) -> None:
    """Fail on any crash sign in a CLI result, or in a list of findings."""
    bad = finding_crashes(r) if isinstance(r, list) else result_crashes(r)
    assert not bad, "\n".join(bad)
