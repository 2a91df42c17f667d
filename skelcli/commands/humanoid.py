"""``skelcli humanoid``: which node is each VRM humanoid bone (the report and its renderers).

The map comes from :func:`skelcli.model.humanoid.resolve.humanoid`: the file's own
(VRMC_vrm, VRM 0.x, VRMC_vrm_animation), completed or replaced by a ``--map`` file, or an
automatic map (names, else the skeleton) for a file without one or with ``--auto``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from ..model.humanoid.bones import REQUIRED
from ..model.humanoid.resolve import Humanoid, humanoid


@dataclass
class HumanoidReport:
    model: str
    source: str
    bones: dict[str, dict]  # bone -> {"node", "name", "confidence", "method"}
    missing_required: list[str]
    unmapped_joints: list[int]
    unmapped_names: list[str] = field(default_factory=list)
    problems: list[dict] = field(default_factory=list)  # the file's own map: {"kind", "pointer"}
    not_humanoid: str | None = None  # why the skeleton has no humanoid's shape (then no bones)


def humanoid_report(
    asset, model: str, *, skin=None, map_file: str | None = None, auto: bool = False
) -> HumanoidReport:
    """The humanoid map of ``asset``: its own, else an automatic one (``auto``: always automatic)."""
    h: Humanoid | None = None if auto else humanoid(asset, skin=skin, map_file=map_file)
    if h is None:
        h = humanoid(asset, skin=skin, map_file=map_file, auto=True)
        assert h is not None  # an automatic map always exists (maybe empty)
    names = list(asset.graph.names)
    bones = {
        b: {
            "node": v.node,
            "name": v.name,
            "confidence": round(float(v.confidence), 4),
            "method": v.method,
        }
        for b, v in h.bones.items()
    }
    return HumanoidReport(
        model,
        h.source,
        bones,
        list(h.missing_required),
        list(h.unmapped_joints),
        [names[n] or f"node {n}" for n in h.unmapped_joints],
        [{"kind": p.kind, "pointer": p.pointer} for p in h.problems],
        h.not_humanoid or (None if bones else "no joint could be mapped to a humanoid bone"),
    )


def humanoid_json(r: HumanoidReport) -> str:
    """The report as JSON; `--map` reads it back."""
    if r.not_humanoid:
        doc_no = {"model": r.model, "humanoid": False, "reason": r.not_humanoid, "bones": {}}
        return json.dumps(doc_no, indent=1, ensure_ascii=False) + "\n"
    doc = {
        "model": r.model,
        "humanoid": True,
        "source": r.source,
        "bones": r.bones,
        "missing_required": r.missing_required,
        "unmapped_joints": r.unmapped_joints,
    }
    if r.problems:
        doc["problems"] = r.problems
    return json.dumps(doc, indent=1, ensure_ascii=False) + "\n"


def humanoid_table(r: HumanoidReport) -> str:
    if r.not_humanoid:
        return f"{r.model}: not a humanoid: {r.not_humanoid}\n"
    required = sum(b in REQUIRED for b in r.bones)
    lines = [
        f"{r.model}: humanoid map from {r.source}, {len(r.bones)} bones "
        f"({required}/{len(REQUIRED)} required)"
    ]
    rows = [("bone", "node", "name", "found by", "confidence")]
    rows += [
        (b, str(v["node"]), v["name"] or "-", v["method"], f"{v['confidence']:.2f}")
        for b, v in r.bones.items()
    ]
    w = [max(len(row[k]) for row in rows) for k in range(5)]
    for row in rows if len(rows) > 1 else ():  # no bones: no table header either
        lines.append(
            f"  {row[0]:<{w[0]}}  {row[1]:>{w[1]}}  {row[2]:<{w[2]}}  {row[3]:<{w[3]}}  "
            f"{row[4]:>{w[4]}}".rstrip()
        )
    lines.append("missing required: " + (", ".join(r.missing_required) or "-"))
    shown = ", ".join(r.unmapped_names[:8]) + (", ..." if len(r.unmapped_names) > 8 else "")
    lines.append(f"unmapped joints: {len(r.unmapped_joints)}" + (f" ({shown})" if shown else ""))
    if r.problems:
        lines.append(f"map problems: {len(r.problems)} (see skelcli check)")
    return "\n".join(lines) + "\n"
