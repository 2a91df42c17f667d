"""The results every format renders: findings per file, the summary counts, --fail-on."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ....errors import plural
from ....rules import RANK
from ..findings import Finding


@dataclass
class FileResult:
    file: str
    findings: list[Finding]
    hidden: dict[str, int] = field(default_factory=dict)  # severity -> findings not shown


def shown(results: list[FileResult], min_severity: str) -> list[FileResult]:
    """The results with findings below ``min_severity`` left out (``--quiet``,
    ``--min-severity``): every format renders this one list; each file counts what it hid."""
    if min_severity == "info":
        return results
    out = []
    for r in results:
        keep, hidden = [], dict(r.hidden)
        for f in r.findings:
            if RANK[f.severity] >= RANK[min_severity]:
                keep.append(f)
            else:
                hidden[f.severity] = hidden.get(f.severity, 0) + 1
        out.append(replace(r, findings=keep, hidden=hidden))
    return out


def summary(results: list[FileResult]) -> dict:
    counts = dict.fromkeys(("error", "warning", "info"), 0)
    hidden = dict.fromkeys(("warning", "info"), 0)
    for r in results:
        for f in r.findings:
            counts[f.severity] += 1
        for sev, n in r.hidden.items():
            hidden[sev] = hidden.get(sev, 0) + n
    return {
        "files": len(results),
        "errors": counts["error"],
        "warnings": counts["warning"],
        "infos": counts["info"],
        "hidden": {"warnings": hidden["warning"], "infos": hidden["info"]},
    }


def hidden_text(s: dict) -> str:
    """``2 warnings, 36 infos not shown`` (--min-severity), or ``""``."""
    h = s["hidden"]
    parts = [plural(h[k], k[:-1]) for k in ("warnings", "infos") if h[k]]
    return f"{', '.join(parts)} not shown" if parts else ""


def write_json(doc, out, chunk: int = 1 << 16) -> None:
    """``json.dump(doc, out, indent=1)``, the same text, written in pieces of about ``chunk``
    characters: json.dump writes every token apart (50,000 writes for a thousand files'
    findings), one string would hold a whole library's report in memory."""
    import json

    parts: list[str] = []
    size = 0
    for piece in json.JSONEncoder(indent=1).iterencode(doc):
        parts.append(piece)
        size += len(piece)
        if size >= chunk:
            out.write("".join(parts))
            parts, size = [], 0
    out.write("".join(parts))


def failing(f: Finding, fail_on: str) -> bool:
    return RANK[f.severity] >= RANK[fail_on]


def finding_json(f: Finding) -> dict:
    return {
        "code": f.code,
        "name": f.name,
        "severity": f.severity,
        "pointer": f.pointer,
        "message": f.message,
        "gltf_validator": f.gltf_validator,
        "magnitude": f.magnitude,
    }
