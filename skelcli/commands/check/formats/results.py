"""The results every format renders: findings per file, the summary counts, --fail-on."""

from __future__ import annotations

from dataclasses import dataclass

from ....rules import RANK
from ..findings import Finding


@dataclass
class FileResult:
    file: str
    findings: list[Finding]


def summary(results: list[FileResult]) -> dict:
    counts = dict.fromkeys(("error", "warning", "info"), 0)
    for r in results:
        for f in r.findings:
            counts[f.severity] += 1
    return {
        "files": len(results),
        "errors": counts["error"],
        "warnings": counts["warning"],
        "infos": counts["info"],
    }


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
