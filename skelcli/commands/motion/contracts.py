"""Clip contracts: what a clip should be (``[tool.skelcli.clips]``), by glob over clip names.

    [tool.skelcli.clips]
    "Walk*" = {loop = true, in-place = true}
    "Run"   = {loop = true, speed = 3.2}        # root speed in m/s, or "1.9H" (rest heights/s)

Patterns match clip names case-insensitively (``fnmatch``); the first pattern that matches, in
the order written, is the clip's contract. Plain data: no numpy.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fnmatch import fnmatchcase

KEYS = ("loop", "in-place", "speed")
_SPEED_H = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*[hH]\s*$")


@dataclass(frozen=True)
class Contract:
    pattern: str
    loop: bool | None = None
    in_place: bool | None = None
    speed: float | None = None  # root speed, in ``speed_unit``
    speed_unit: str = "m/s"  # "m/s" (the file's units per second) | "H/s" (rest heights per second)

    def as_json(self) -> dict:
        out: dict = {"pattern": self.pattern}
        if self.loop is not None:
            out["loop"] = self.loop
        if self.in_place is not None:
            out["in-place"] = self.in_place
        if self.speed is not None:
            out["speed"] = self.speed if self.speed_unit == "m/s" else f"{self.speed:g}H"
        return out

    def describe(self) -> str:
        parts = [f"loop = {str(self.loop).lower()}"] if self.loop is not None else []
        if self.in_place is not None:
            parts.append(f"in-place = {str(self.in_place).lower()}")
        if self.speed is not None:
            parts.append(
                f"speed = {self.speed:g} m/s"
                if self.speed_unit == "m/s"
                else f"speed = {self.speed:g} H/s"
            )
        return f"{self.pattern!r}: " + (", ".join(parts) or "(nothing)")


def parse(table: object) -> tuple[Contract, ...]:
    """The contracts of a ``clips`` table; ValueError naming what is wrong."""
    if not isinstance(table, dict):
        raise ValueError(f'expected a table {{"Walk*" = {{loop = true}}}}, got {table!r}')
    out = []
    for pattern, spec in table.items():
        if not isinstance(spec, dict):
            raise ValueError(f"{pattern!r}: expected a table {{loop = true, ...}}, got {spec!r}")
        unknown = [k for k in spec if k not in KEYS]
        if unknown:
            raise ValueError(f"{pattern!r}: unknown key {unknown[0]!r} (known: {', '.join(KEYS)})")
        for k in ("loop", "in-place"):
            if k in spec and not isinstance(spec[k], bool):
                raise ValueError(f"{pattern!r}: {k}: expected true or false, got {spec[k]!r}")
        speed, unit = None, "m/s"
        if "speed" in spec:
            speed, unit = _speed(spec["speed"], pattern)
        out.append(Contract(str(pattern), spec.get("loop"), spec.get("in-place"), speed, unit))
    return tuple(out)


def _speed(v: object, pattern: str) -> tuple[float, str]:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        if not 0 < v < 1e6:
            raise ValueError(f"{pattern!r}: speed: expected a number of m/s > 0, got {v!r}")
        return float(v), "m/s"
    if isinstance(v, str):
        m = _SPEED_H.match(v)
        if m and float(m.group(1)) > 0:
            return float(m.group(1)), "H/s"
    raise ValueError(
        f'{pattern!r}: speed: expected m/s (3.2) or rest heights per second ("1.9H"), got {v!r}'
    )


def match(contracts: tuple[Contract, ...], name: object) -> Contract | None:
    """The first contract whose pattern matches ``name`` (case-insensitive; a name that is not
    a string, as a broken file may write it, matches as the empty name)."""
    key = name.lower() if isinstance(name, str) else ""
    for c in contracts:
        if fnmatchcase(key, c.pattern.lower()):
            return c
    return None
