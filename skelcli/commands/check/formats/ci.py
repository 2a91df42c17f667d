"""For CI systems: GitHub workflow commands, JUnit XML, GitLab Code Quality."""

from __future__ import annotations

from xml.sax.saxutils import escape, quoteattr

from ....errors import plural
from ..findings import Finding
from .results import failing, write_json

GITHUB_LEVEL = {"error": "error", "warning": "warning", "info": "notice"}
# GitLab ranks info < minor < major < critical < blocker; critical/blocker are left to security
# scanners, so an error sorts above warnings without claiming more than "a defect".
GITLAB_SEVERITY = {"error": "major", "warning": "minor", "info": "info"}


def _gh_data(s: str) -> str:
    return s.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _gh_prop(s: str) -> str:
    return _gh_data(s).replace(":", "%3A").replace(",", "%2C")


def render_github(results, out, fail_on, colour) -> None:
    from ..locate import lines

    for r in results:
        where = lines(r.file, {f.pointer for f in r.findings}) if r.findings else {}
        for f in r.findings:
            title = f.code
            msg = f"{f.pointer}: {f.message} ({f.name})" if f.pointer else f"{f.message} ({f.name})"
            pos = (
                f",line={where[f.pointer][0]},col={where[f.pointer][1]}"
                if f.pointer in where
                else ""
            )
            out.write(
                f"::{GITHUB_LEVEL[f.severity]} file={_gh_prop(r.file)}{pos},title={_gh_prop(title)}::"
                f"{_gh_data(msg)}\n"
            )


_XML_BAD = dict.fromkeys(c for c in range(0x20) if c not in (9, 10, 13))
_XML_BAD.update({0xFFFE: None, 0xFFFF: None})


def _x(s: str) -> str:
    """Text XML 1.0 can hold (control characters dropped, surrogates replaced)."""
    return s.translate(_XML_BAD).encode("utf-8", "replace").decode("utf-8")


def render_junit(results, out, fail_on, colour) -> None:
    # One <failure> per file, listing every finding at or above --fail-on: Jenkins' JUnit plugin
    # and GitLab's test report show only the first <failure> of a test case, so one failure per
    # finding would hide all but one of a file's defects.
    nfail = sum(1 for r in results if any(failing(f, fail_on) for f in r.findings))
    out.write('<?xml version="1.0" encoding="UTF-8"?>\n')
    out.write(
        f'<testsuites name="skelcli check" tests="{len(results)}" failures="{nfail}" errors="0">\n'
    )
    out.write(
        f'  <testsuite name="skelcli check" tests="{len(results)}" failures="{nfail}" errors="0" '
        'skipped="0">\n'
    )
    for r in results:
        out.write(
            f'    <testcase classname="skelcli.check" name={quoteattr(_x(r.file))} '
            f"file={quoteattr(_x(repo_path(r.file)))}>\n"
        )
        fails = [f for f in r.findings if failing(f, fail_on)]
        others = [f for f in r.findings if not failing(f, fail_on)]
        if fails:
            codes = ", ".join(dict.fromkeys(f.code for f in fails))
            head = f"{plural(len(fails), 'finding')} at or above {fail_on}: {fails[0].code} {fails[0].message}"
            if len(fails) > 1:
                head += f" (and {len(fails) - 1} more)"
            body = "\n".join(_junit_line(f) for f in fails)
            out.write(
                f"      <failure type={quoteattr(codes)} message={quoteattr(_x(head))}>"
                f"{escape(_x(body))}</failure>\n"
            )
        if others:
            text = "\n".join(_junit_line(f) for f in others)
            out.write(f"      <system-out>{escape(_x(text))}</system-out>\n")
        out.write("    </testcase>\n")
    out.write("  </testsuite>\n</testsuites>\n")


def _junit_line(f: Finding) -> str:
    return f"{f.pointer + ': ' if f.pointer else ''}{f.code} {f.severity} {f.message}"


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


def render_gitlab(results, out, fail_on, colour) -> None:
    import hashlib

    from ..locate import lines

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
            issue = {
                "type": "issue",
                "check_name": f.code,
                "description": desc,
                "categories": ["Bug Risk"],
                "fingerprint": digest.hexdigest()[:32],
                "severity": GITLAB_SEVERITY[f.severity],
                "location": {"path": path, "lines": {"begin": where.get(f.pointer, (1, 1))[0]}},
            }
            if f.magnitude is not None:  # Code Climate readers ignore fields they do not know
                issue["magnitude"] = f.magnitude
            issues.append(issue)
    write_json(issues, out)
    out.write("\n")
