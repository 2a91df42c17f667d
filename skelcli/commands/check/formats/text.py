"""For people and scripts: the text lines, the JSON document, the --statistics table."""

from __future__ import annotations

from typing import IO, Any

from ....errors import plural
from ....rules import BY_CODE, RANK
from .results import FileResult, finding_json, hidden_text, summary, write_json

COLOURS = {"error": "\x1b[31m", "warning": "\x1b[33m", "info": "\x1b[36m"}


def render_text(results, out, fail_on, colour) -> None:
    for r in results:
        for f in r.findings:
            sev = f.severity
            if colour:
                sev = f"{COLOURS[sev]}{sev}\x1b[0m"
                code = f"\x1b[1m{f.code}\x1b[0m"
            else:
                code = f.code
            where = f"{r.file}:{f.pointer}" if f.pointer else r.file  # the whole file: no pointer
            out.write(f"{where}: {code} {sev} {f.message}\n")
    s = summary(results)
    n = s["files"]
    files = plural(n, "file")
    hidden = hidden_text(s)
    if not (s["errors"] or s["warnings"] or s["infos"]):
        out.write(f"All checks passed ({files}{'; ' + hidden if hidden else ''}).\n")
    else:
        out.write(
            f"Checked {files}: {plural(s['errors'], 'error')}, {plural(s['warnings'], 'warning')}, "
            f"{plural(s['infos'], 'info')}{' (' + hidden + ')' if hidden else ''}.\n"
        )
        fixable = sum(
            BY_CODE[f.code].auto_fixable
            for r in results
            if _fixable_file(r.file)
            for f in r.findings
        )
        if fixable:
            out.write(f"{fixable} fixable with `skelcli fix`.\n")


def _fixable_file(name: str) -> bool:
    """Whether `skelcli fix` edits this kind of file (it refuses BVH: it edits glTF)."""
    return not name.lower().endswith(".bvh")


def render_json(results, out, fail_on, colour) -> None:
    doc = {
        "files": [
            {"file": r.file, "findings": [finding_json(f) for f in r.findings]} for r in results
        ],
        "summary": summary(results),
    }
    write_json(doc, out)
    out.write("\n")


def statistics(results: list[FileResult]) -> list[dict]:
    """Findings counted per rule and severity, most frequent first (then by code)."""
    counts: dict[tuple[str, str], int] = {}
    for r in results:
        for f in r.findings:
            counts[(f.code, f.severity)] = counts.get((f.code, f.severity), 0) + 1
    rows: list[dict[str, Any]] = [
        {"code": c, "name": BY_CODE[c].name, "severity": sev, "count": n}
        for (c, sev), n in counts.items()
    ]
    rows.sort(key=lambda d: (-d["count"], d["code"], -RANK[d["severity"]]))
    return rows


def render_statistics(fmt: str, results: list[FileResult], out: IO[str]) -> None:
    rows = statistics(results)
    if fmt == "json":
        write_json(rows, out)
        out.write("\n")
        return
    if not rows:
        out.write(f"All checks passed ({plural(len(results), 'file')}).\n")
        return
    wn = max(len(str(d["count"])) for d in rows)
    wc = max(len(d["code"]) for d in rows)
    wr = max(len(d["name"]) for d in rows)
    for d in rows:
        out.write(f"{d['count']:>{wn}}  {d['code']:<{wc}}  {d['name']:<{wr}}  {d['severity']}\n")
