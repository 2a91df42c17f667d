"""`skelcli motion`: the report as aligned text (one block per clip) or JSON."""

from __future__ import annotations

import json

from ...output.names import display_name
from .report import SIDES, ClipMotion, Foot, MotionReport


def _r(x: float, digits: int = 6) -> float:
    return float(f"{x:.{digits}g}")


def _foot_json(f: Foot | None) -> dict | None:
    if f is None:
        return None
    return {
        "node": f.nodes[0],
        "name": f.names[0],
        "contact": _r(f.contact),
        "skate": _r(f.skate),
        "penetration": _r(f.penetration),
        "float": _r(f.float_),
    }


def clip_json(c: ClipMotion) -> dict:
    return {
        "index": c.index,
        "name": c.name,
        "duration": _r(c.duration),
        "seam": {
            "rotation": _r(c.seam_rotation),
            "position": _r(c.seam_position),
            "joint": c.seam_joint,
        },
        "root": {
            "node": c.root_node,
            "name": c.root_name,
            "travel": _r(c.travel),
            "speed": _r(c.speed),
            "drift": _r(c.drift),
        },
        "feet": {s: _foot_json(c.feet.get(s)) for s in SIDES},
        "stretch": {"max": _r(c.stretch), "joint": c.stretch_joint},
        "jitter": {"max": _r(c.jitter), "joint": c.jitter_joint},
        "contract": c.contract.as_json() if c.contract is not None else None,
    }


def motion_json(r: MotionReport) -> str:
    doc = {
        "model": r.model,
        "height": _r(r.height),
        "unit": r.unit,
        "humanoid": r.humanoid,
        "fps": r.fps,
        "clips": [clip_json(c) for c in r.clips],
    }
    return json.dumps(doc, indent=1, ensure_ascii=False) + "\n"


def _len(x: float, r: MotionReport) -> str:
    """A length in H, and in metres where the file is in metres."""
    s = f"{x:.3g} H"
    return s + (f" ({x * r.height:.3g} m)" if r.unit == "m" else "")


def _speed(x: float, r: MotionReport) -> str:
    s = f"{x:.3g} H/s"
    return s + (f" ({x * r.height:.3g} m/s)" if r.unit == "m" else "")


def clip_title(c: ClipMotion) -> str:
    return f"animation {c.index}" + (f" {c.name!r}" if c.name else "")


def motion_text(r: MotionReport) -> str:
    unit = " m" if r.unit == "m" else " units"
    feet = f"humanoid map from {r.humanoid}" if r.humanoid else "no humanoid map: lowest joints"
    lines = [f"{r.model}: H = {r.height:.4g}{unit} (rest height), {feet}, sampled at {r.fps:g} fps"]
    if not r.clips:
        lines.append("no animations")
    for c in r.clips:
        lines.append("")
        lines.append(
            f"{clip_title(c)}: {c.duration:.4g} s, {len(c.times)} frames"
            + (f", contract {c.contract.describe()}" if c.contract else ", no contract")
        )
        seam = f"  seam     {c.seam_rotation:.3g}°, {_len(c.seam_position, r)}"
        if c.seam_joint is not None:
            seam += f" at {display_name(c.seam_joint)}"
        if c.closing_step is not None:
            seam += f" (one key step short: no closing key at t={c.start + c.duration + c.closing_step:.4g}s)"
        lines.append(seam)
        if c.root_name is not None:
            lines.append(
                f"  root     {display_name(c.root_name)}: travel {_len(c.travel, r)}, "
                f"speed {_speed(c.speed, r)}, drift {_len(c.drift, r)}"
            )
        rows = [("side", "joint", "contact", "skate", "penetration", "float")]
        for s in SIDES:
            f = c.feet.get(s)
            if f is not None:
                rows.append(
                    (
                        s,
                        ", ".join(display_name(n) for n in f.names),
                        f"{100 * f.contact:.0f} %",
                        f"{100 * f.skate:.0f} %",
                        f"{f.penetration:.3g} H",
                        f"{f.float_:.3g} H",
                    )
                )
        if len(rows) > 1:
            w = [max(len(row[k]) for row in rows) for k in range(6)]
            for k, row in enumerate(rows):
                head = "  feet     " if k == 0 else " " * 11
                lines.append(
                    head
                    + "  ".join(
                        f"{v:<{w[i]}}" if i < 2 else f"{v:>{w[i]}}" for i, v in enumerate(row)
                    ).rstrip()
                )
        if c.stretch_joint is not None:
            lines.append(f"  stretch  {100 * c.stretch:.3g} % at {display_name(c.stretch_joint)}")
        if c.jitter_joint is not None:
            lines.append(f"  jitter   {c.jitter:.4g} H/s³ at {display_name(c.jitter_joint)}")
    return "\n".join(lines) + "\n"
