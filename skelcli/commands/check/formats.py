"""Renderers over the findings of many files: text, json, github, junit, sarif, gitlab, html
(html.py); statistics."""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import IO
from xml.sax.saxutils import escape, quoteattr

from ...errors import plural
from .context import Finding
from ...rules import BY_CODE, RANK, RULES

FORMATS = ("text", "json", "github", "junit", "sarif", "gitlab", "html")
STATISTICS_FORMATS = ("text", "json")
SARIF_LEVEL = {"error": "error", "warning": "warning", "info": "note"}
GITHUB_LEVEL = {"error": "error", "warning": "warning", "info": "notice"}
# GitLab ranks info < minor < major < critical < blocker; critical/blocker are left to security
# scanners, so an error sorts above warnings without claiming more than "a defect".
GITLAB_SEVERITY = {"error": "major", "warning": "minor", "info": "info"}
COLOURS = {"error": "\x1b[31m", "warning": "\x1b[33m", "info": "\x1b[36m"}


@dataclass
class FileResult:
    file: str
    findings: list[Finding]


def summary(results: list[FileResult]) -> dict:
    counts = {s: 0 for s in ("error", "warning", "info")}
    for r in results:
        for f in r.findings:
            counts[f.severity] += 1
    return {"files": len(results), "errors": counts["error"], "warnings": counts["warning"],
            "infos": counts["info"]}


def failing(f: Finding, fail_on: str) -> bool:
    return RANK[f.severity] >= RANK[fail_on]


def render(fmt: str, results: list[FileResult], out: IO[str], fail_on: str = "error",
           colour: bool = False) -> None:
    if fmt == "html":  # skelcli/check/html.py: pictures and tables, imported only when asked for
        from .html import render_html

        return render_html(results, out, fail_on, colour)
    {"text": _text, "json": _json, "github": _github, "junit": _junit, "sarif": _sarif,
     "gitlab": _gitlab}[fmt](results, out, fail_on, colour)


def _text(results, out, fail_on, colour) -> None:
    for r in results:
        for f in r.findings:
            sev = f.severity
            if colour:
                sev = f"{COLOURS[sev]}{sev}\x1b[0m"
                code = f"\x1b[1m{f.code}\x1b[0m"
            else:
                code = f.code
            out.write(f"{r.file}:{f.pointer}: {code} {sev} {f.message}\n")
    s = summary(results)
    n = s["files"]
    files = plural(n, "file")
    if not (s["errors"] or s["warnings"] or s["infos"]):
        out.write(f"All checks passed ({files}).\n")
    else:
        out.write(f"Checked {files}: {plural(s['errors'], 'error')}, {plural(s['warnings'], 'warning')}, "
                  f"{plural(s['infos'], 'info')}.\n")
        from ...rules import BY_CODE

        fixable = sum(BY_CODE[f.code].auto_fixable for r in results for f in r.findings)
        if fixable:
            out.write(f"{fixable} fixable with `skelcli fix`.\n")


def finding_json(f: Finding) -> dict:
    return {"code": f.code, "name": f.name, "severity": f.severity, "pointer": f.pointer,
            "message": f.message, "gltf_validator": f.gltf_validator, "magnitude": f.magnitude}


def _json(results, out, fail_on, colour) -> None:
    doc = {"files": [{"file": r.file, "findings": [finding_json(f) for f in r.findings]} for r in results],
           "summary": summary(results)}
    json.dump(doc, out, indent=1)
    out.write("\n")


def _gh_data(s: str) -> str:
    return s.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _gh_prop(s: str) -> str:
    return _gh_data(s).replace(":", "%3A").replace(",", "%2C")


def _github(results, out, fail_on, colour) -> None:
    from .locate import lines

    for r in results:
        where = lines(r.file, {f.pointer for f in r.findings}) if r.findings else {}
        for f in r.findings:
            title = f.code
            msg = f"{f.pointer}: {f.message} ({f.name})" if f.pointer else f"{f.message} ({f.name})"
            pos = f",line={where[f.pointer][0]},col={where[f.pointer][1]}" if f.pointer in where else ""
            out.write(f"::{GITHUB_LEVEL[f.severity]} file={_gh_prop(r.file)}{pos},title={_gh_prop(title)}::"
                      f"{_gh_data(msg)}\n")


_XML_BAD = dict.fromkeys(c for c in range(0x20) if c not in (9, 10, 13))
_XML_BAD.update({0xFFFE: None, 0xFFFF: None})


def _x(s: str) -> str:
    """Text XML 1.0 can hold (control characters dropped, surrogates replaced)."""
    return s.translate(_XML_BAD).encode("utf-8", "replace").decode("utf-8")


def _junit(results, out, fail_on, colour) -> None:
    # One <failure> per file, listing every finding at or above --fail-on: Jenkins' JUnit plugin
    # and GitLab's test report show only the first <failure> of a test case, so one failure per
    # finding would hide all but one of a file's defects.
    nfail = sum(1 for r in results if any(failing(f, fail_on) for f in r.findings))
    out.write('<?xml version="1.0" encoding="UTF-8"?>\n')
    out.write(f'<testsuites name="skelcli check" tests="{len(results)}" failures="{nfail}" errors="0">\n')
    out.write(f'  <testsuite name="skelcli check" tests="{len(results)}" failures="{nfail}" errors="0" '
              'skipped="0">\n')
    for r in results:
        out.write(f'    <testcase classname="skelcli.check" name={quoteattr(_x(r.file))} '
                  f'file={quoteattr(_x(repo_path(r.file)))}>\n')
        fails = [f for f in r.findings if failing(f, fail_on)]
        others = [f for f in r.findings if not failing(f, fail_on)]
        if fails:
            codes = ", ".join(dict.fromkeys(f.code for f in fails))
            head = f"{plural(len(fails), 'finding')} at or above {fail_on}: {fails[0].code} {fails[0].message}"
            if len(fails) > 1:
                head += f" (and {len(fails) - 1} more)"
            body = "\n".join(_junit_line(f) for f in fails)
            out.write(f'      <failure type={quoteattr(codes)} message={quoteattr(_x(head))}>'
                      f'{escape(_x(body))}</failure>\n')
        if others:
            text = "\n".join(_junit_line(f) for f in others)
            out.write(f"      <system-out>{escape(_x(text))}</system-out>\n")
        out.write("    </testcase>\n")
    out.write("  </testsuite>\n</testsuites>\n")


def _junit_line(f: Finding) -> str:
    return f"{f.pointer}: {f.code} {f.severity} {f.message}"


def sarif_rules() -> list[dict]:
    out = []
    for r in RULES:
        d = {"id": r.code, "name": _pascal(r.name), "shortDescription": {"text": r.description},
             "fullDescription": {"text": r.description},
             "defaultConfiguration": {"level": SARIF_LEVEL[r.severity]},
             "helpUri": f"https://github.com/skelcli/skelcli#{r.code.lower()}",
             "help": {"text": r.description},
             "properties": {"kebabName": r.name}}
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


def _sarif(results, out, fail_on, colour) -> None:
    from ... import __version__

    from .locate import regions

    index = {r.code: i for i, r in enumerate(RULES)}
    res = []
    for r in results:
        where = regions(r.file, {f.pointer for f in r.findings}) if r.findings else {}
        for f in r.findings:
            loc = {"physicalLocation": {"artifactLocation": {"uri": _uri(r.file)}}}
            if f.pointer in where:
                loc["physicalLocation"]["region"] = where[f.pointer]
            if f.pointer:
                loc["logicalLocations"] = [{"fullyQualifiedName": f.pointer, "kind": "member"}]
            res.append({"ruleId": f.code, "ruleIndex": index[f.code], "level": SARIF_LEVEL[f.severity],
                        "message": {"text": f.message}, "locations": [loc],
                        "properties": {"pointer": f.pointer, "gltfValidator": f.gltf_validator,
                                       **({"magnitude": f.magnitude} if f.magnitude is not None else {})}})
    run = {"tool": {"driver": {"name": "skelcli", "version": __version__, "semanticVersion": __version__,
                               "informationUri": "https://github.com/skelcli/skelcli", "rules": sarif_rules()}},
           "artifacts": [{"location": {"uri": _uri(r.file)}} for r in results],
           "results": res, "columnKind": "unicodeCodePoints"}
    doc = {"$schema": "https://json.schemastore.org/sarif-2.1.0.json", "version": "2.1.0", "runs": [run]}
    json.dump(doc, out, indent=1)
    out.write("\n")


def repo_path(file: str) -> str:
    """The repository-relative POSIX path GitLab links to (Code Quality, JUnit `file`): relative to
    $CI_PROJECT_DIR when the file is under it, else to the working directory, else as given."""
    import os
    from pathlib import PurePath

    absolute = os.path.abspath(file)
    for root in (os.environ.get("CI_PROJECT_DIR"), os.getcwd()):
        if root:
            try:
                rel = os.path.relpath(absolute, os.path.abspath(root))
            except ValueError:  # another drive (Windows)
                continue
            if rel != os.pardir and not rel.startswith(os.pardir + os.sep):
                return PurePath(rel).as_posix()
    return PurePath(file).as_posix()


def _gitlab(results, out, fail_on, colour) -> None:
    import hashlib

    from .locate import lines

    issues = []
    for r in results:
        path = repo_path(r.file)
        where = lines(r.file, {f.pointer for f in r.findings}) if r.findings else {}
        seen: dict[tuple, int] = {}
        for f in r.findings:
            # stable across runs (no line: an edit above the node must not make it a "new" issue),
            # distinct between findings; exact duplicates are told apart by their occurrence
            key = (path, f.code, f.pointer, f.message)
            seen[key] = seen.get(key, 0) + 1
            digest = hashlib.sha256("\0".join([*key, str(seen[key])]).encode("utf-8", "replace"))
            at = f" {f.pointer}:" if f.pointer else ""
            desc = f"{f.code}{at} {f.message} ({f.name})"
            issue = {"type": "issue", "check_name": f.code, "description": desc,
                     "categories": ["Bug Risk"], "fingerprint": digest.hexdigest()[:32],
                     "severity": GITLAB_SEVERITY[f.severity],
                     "location": {"path": path, "lines": {"begin": where.get(f.pointer, (1, 1))[0]}}}
            if f.magnitude is not None:  # Code Climate readers ignore fields they do not know
                issue["magnitude"] = f.magnitude
            issues.append(issue)
    json.dump(issues, out, indent=1)
    out.write("\n")


def statistics(results: list[FileResult]) -> list[dict]:
    """Findings counted per rule and severity, most frequent first (then by code)."""
    counts: dict[tuple[str, str], int] = {}
    for r in results:
        for f in r.findings:
            counts[(f.code, f.severity)] = counts.get((f.code, f.severity), 0) + 1
    rows = [{"code": c, "name": BY_CODE[c].name, "severity": sev, "count": n} for (c, sev), n in counts.items()]
    rows.sort(key=lambda d: (-d["count"], d["code"], -RANK[d["severity"]]))
    return rows


def render_statistics(fmt: str, results: list[FileResult], out: IO[str]) -> None:
    rows = statistics(results)
    if fmt == "json":
        json.dump(rows, out, indent=1)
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


__all__ = ["FORMATS", "STATISTICS_FORMATS", "FileResult", "render", "render_statistics", "statistics",
           "summary", "failing", "BY_CODE"]
