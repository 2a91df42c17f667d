"""SARIF 2.1.0 (GitHub code scanning, Azure DevOps): the rule catalogue and one result per finding."""

from __future__ import annotations

from typing import Any

from ....rules import RULES
from .results import write_json

SARIF_LEVEL = {"error": "error", "warning": "warning", "info": "note"}


def sarif_rules() -> list[dict]:
    out = []
    for r in RULES:
        d: dict[str, Any] = {
            "id": r.code,
            "name": _pascal(r.name),
            "shortDescription": {"text": r.description},
            "fullDescription": {"text": r.description},
            "defaultConfiguration": {"level": SARIF_LEVEL[r.severity]},
            "helpUri": f"https://github.com/skelcli/skelcli#{r.code.lower()}",
            "help": {"text": r.description},
            "properties": {"kebabName": r.name},
        }
        if r.gltf_validator:
            d["properties"]["gltfValidator"] = r.gltf_validator
        if r.threshold:
            d["properties"]["threshold"] = r.threshold
        out.append(d)
    return out


def _pascal(name: str) -> str:
    return "".join(p.capitalize() for p in name.split("-"))


def _uri(path: str) -> str:
    from pathlib import PurePath
    from urllib.parse import quote

    p = PurePath(path)
    return quote(p.as_posix()) if not p.is_absolute() else "file://" + quote(p.as_posix())


def render_sarif(results, out, fail_on, colour) -> None:
    from .... import __version__
    from ..locate import regions

    index = {r.code: i for i, r in enumerate(RULES)}
    res = []
    for r in results:
        where = regions(r.file, {f.pointer for f in r.findings}) if r.findings else {}
        for f in r.findings:
            loc: dict[str, Any] = {"physicalLocation": {"artifactLocation": {"uri": _uri(r.file)}}}
            if f.pointer in where:
                loc["physicalLocation"]["region"] = where[f.pointer]
            if f.pointer:
                loc["logicalLocations"] = [{"fullyQualifiedName": f.pointer, "kind": "member"}]
            res.append(
                {
                    "ruleId": f.code,
                    "ruleIndex": index[f.code],
                    "level": SARIF_LEVEL[f.severity],
                    "message": {"text": f.message},
                    "locations": [loc],
                    "properties": {
                        "pointer": f.pointer,
                        "gltfValidator": f.gltf_validator,
                        **({"magnitude": f.magnitude} if f.magnitude is not None else {}),
                    },
                }
            )
    run = {
        "tool": {
            "driver": {
                "name": "skelcli",
                "version": __version__,
                "semanticVersion": __version__,
                "informationUri": "https://github.com/skelcli/skelcli",
                "rules": sarif_rules(),
            }
        },
        "artifacts": [{"location": {"uri": _uri(r.file)}} for r in results],
        "results": res,
        "columnKind": "unicodeCodePoints",
    }
    doc = {
        "$schema": "https://json.schemastore.org/sarif-2.1.0.json",
        "version": "2.1.0",
        "runs": [run],
    }
    write_json(doc, out)
    out.write("\n")
