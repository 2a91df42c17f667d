"""``[tool.skelcli]`` in the nearest pyproject.toml (or ``--config FILE``)."""

from __future__ import annotations

import contextlib
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from ...errors import UsageError, closest
from ...rules import BY_CODE, SEVERITIES, resolve_ignores, resolve_selectors
from ..motion.contracts import Contract, parse


def _toml():
    """tomllib (tomli before Python 3.11), imported when a pyproject.toml is there to read."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    return tomllib


def read_toml(p: Path) -> dict:
    """The TOML document at ``p``; a one-line :class:`UsageError` naming the file and the line
    where it cannot be read or is not TOML."""
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise UsageError(f"{p}: config file not found") from None
    except OSError as e:
        raise UsageError(f"{p}: cannot read config: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:  # TOML is UTF-8
        line = raw.count(b"\n", 0, e.start) + 1
        raise UsageError(f"{p}:{line}: invalid TOML: not UTF-8 (byte {e.start})") from None
    tomllib = _toml()
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UsageError(f"{p}:{_toml_error(e, text)}") from None


def _toml_error(e: ValueError, text: str) -> str:
    """``LINE: invalid TOML: what (column C)`` from tomllib's error (its line and column are
    attributes from Python 3.14 on, inside the message before)."""
    msg, line, col = str(e), getattr(e, "lineno", None), getattr(e, "colno", None)
    m = re.search(r"\s*\(at line (\d+), column (\d+)\)$", msg)
    if m:
        line, col, msg = int(m[1]), int(m[2]), msg[: m.start()]
    elif msg.endswith("(at end of document)"):
        line, col = text.count("\n") + 1, len(text) - text.rfind("\n")
        msg = msg[: -len("(at end of document)")].rstrip() + " at the end of the file"
    where = f"{line}: " if line else " "
    return f"{where}invalid TOML: {msg}" + (f" (column {col})" if col else "")


def _configures(data: dict) -> bool:
    return isinstance(data.get("tool"), dict) and "skelcli" in data["tool"]


KEYS = (
    "select",
    "ignore",
    "fail-on",
    "min-severity",
    "tolerance",
    "thresholds",
    "max-joints",
    "max-depth",
    "severity",
    "per-path-ignores",
    "humanoid",
    "clips",
)


@dataclass
class Settings:
    select: set[str] = field(default_factory=lambda: set(BY_CODE))
    ignore: set[str] = field(default_factory=set)
    fail_on: str = "error"
    # findings below it are not reported; None: warnings and errors, or every finding where
    # fail-on says info (what fails the run is shown)
    min_severity: str | None = None
    tolerance: float | None = None  # None: every rule its own threshold
    thresholds: dict[str, float] = field(default_factory=dict)  # per rule, over tolerance
    max_joints: int = 256
    max_depth: int = 64
    severity: dict[str, str] = field(default_factory=dict)
    per_path_ignores: dict[str, set[str]] = field(default_factory=dict)
    root: Path = field(default_factory=Path.cwd)  # per-path patterns are relative to this
    source: str | None = None
    humanoid: bool = False  # humanoid rules on every rig (automatic map)
    map_file: str | None = None  # --map (command line only)
    clips: tuple[Contract, ...] = ()  # clip contracts ([tool.skelcli.clips]), in order written

    @property
    def reported(self) -> str:
        """The lowest severity reported: ``min_severity`` where set; otherwise info where
        ``fail_on`` says info (what fails the run is shown), else warning (an info is what a
        clean export may well carry)."""
        if self.min_severity is not None:
            return self.min_severity
        return "info" if self.fail_on == "info" else "warning"


def find_config(start: Path | None = None) -> Path | None:
    """The nearest pyproject.toml with a [tool.skelcli] table, from ``start`` upward.

    Every pyproject.toml on the way is parsed (a table name can be spelled many ways:
    ``[tool."skelcli"]``, ``tool = {skelcli = ...}``, escapes). One that cannot be read or is not
    valid TOML is a :class:`UsageError` when it mentions skelcli (its settings would be lost
    without a word); others are passed over, as their own tools will report them."""
    found = _find(start)
    return found[0] if found else None


def _find(start: Path | None) -> tuple[Path, dict] | None:
    d = (start or Path.cwd()).resolve()
    for folder in (d, *d.parents):
        p = folder / "pyproject.toml"
        if not p.is_file():
            continue
        try:
            data = read_toml(p)
        except UsageError:
            if _mentions_skelcli(p):
                raise
            continue
        if _configures(data):
            return p, data
    return None


def _mentions_skelcli(p: Path) -> bool:
    try:
        return b"skelcli" in p.read_bytes().lower()
    except OSError:  # unreadable: it may hold the table, and the user must know
        return True


def load_settings(path: str | None) -> Settings:
    """Settings from ``path`` (an explicit --config) or the nearest pyproject.toml."""
    s = Settings()
    if path:
        p = Path(path)
        data = read_toml(p)
    else:
        found = _find(None)
        if found is None:
            return s
        p, data = found
    table = data.get("tool", {}).get("skelcli") if isinstance(data.get("tool"), dict) else None
    if table is None:
        table = data if path and not str(p).endswith("pyproject.toml") else {}
    if not isinstance(table, dict):
        raise UsageError(f"{p}: [tool.skelcli] must be a table")
    s.root, s.source = p.resolve().parent, str(p)
    apply(s, table, str(p))
    return s


def apply(s: Settings, table: dict, where: str) -> None:
    for key, v in table.items():
        if key not in KEYS:
            hint = closest(str(key), list(KEYS)) or f" (known: {', '.join(KEYS)})"
            raise UsageError(f"{where}: unknown key '{key}' in [tool.skelcli]{hint}")
        try:
            _set(s, key, v)
        except ValueError as e:
            raise UsageError(f"{where}: [tool.skelcli] {key}: {e}") from None


def _codes(v, key: str) -> set[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise ValueError(f"expected a list of rule codes, got {v!r}")
    return resolve_ignores(v, key) if "ignore" in key else resolve_selectors(v, key)


def _set(s: Settings, key: str, v) -> None:
    if key == "select":
        s.select = _codes(v, key)
    elif key == "ignore":
        s.ignore = _codes(v, key)
    elif key == "fail-on":
        s.fail_on = severity(v)
    elif key == "min-severity":
        s.min_severity = severity(v)
    elif key == "tolerance":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 1:
            raise ValueError(f"expected a number in (0, 1), got {v!r}")
        s.tolerance = float(v)
    elif key == "thresholds":
        if not isinstance(v, dict):
            raise ValueError(f"expected a table {{CODE = 1e-5}}, got {v!r}")
        for code, x in v.items():
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not 0 < x < 1:
                raise ValueError(f"{code}: expected a number in (0, 1), got {x!r}")
            codes = {c for c in _codes([code], key) if BY_CODE[c].limit is not None}
            if not codes:
                raise ValueError(f"{code}: no rule there has a threshold (see skelcli rules)")
            s.thresholds.update(dict.fromkeys(codes, float(x)))
    elif key in ("max-joints", "max-depth"):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"expected a positive integer, got {v!r}")
        setattr(s, key.replace("-", "_"), v)
    elif key == "humanoid":
        if not isinstance(v, bool):
            raise ValueError(f"expected true or false, got {v!r}")
        s.humanoid = v
    elif key == "severity":
        if not isinstance(v, dict):
            raise ValueError(f'expected a table {{CODE = "warning"}}, got {v!r}')
        for code, sev in v.items():
            for c in _codes([code], key):
                s.severity[c] = severity(sev)
    elif key == "clips":
        s.clips = parse(v)
    elif key == "per-path-ignores":
        if not isinstance(v, dict):
            raise ValueError(f'expected a table {{"glob" = [CODES]}}, got {v!r}')
        s.per_path_ignores = {str(pat): _codes(codes, key) for pat, codes in v.items()}


def severity(v) -> str:
    if v not in SEVERITIES:
        raise ValueError(f"expected one of {', '.join(SEVERITIES)}, got {v!r}")
    return v


def ignored_for(s: Settings, file: str) -> set[str]:
    """Codes that per-path-ignores switch off for ``file``."""
    if not s.per_path_ignores:
        return set()
    from fnmatch import fnmatch

    cands = {Path(file).as_posix()}
    with contextlib.suppress(ValueError):
        cands.add(Path(os.path.relpath(Path(file).resolve(), s.root)).as_posix())
    out: set[str] = set()
    for pat, codes in s.per_path_ignores.items():
        if any(fnmatch(c, pat) or fnmatch(c, pat.rstrip("/") + "/*") for c in cands):
            out |= codes
    return out
