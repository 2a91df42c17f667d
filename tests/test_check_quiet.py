"""check --min-severity (default warning) / --quiet / `min-severity` in [tool.skelcli]: one
filter before every format, the summary line kept (and saying what it hid), the exit code of
what is shown."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest
from click.testing import CliRunner
from conftest import REPO, SHARED
from crash import assert_no_crash

from skelcli.cli import cli

LINT = REPO / "fixtures" / "lint"
PRODUCTION = SHARED / "corpus" / "production"
FORMATS = ("text", "json", "github", "junit", "sarif", "gitlab", "html")
# an error (SK206), a warning (SK724) and an info (SK608): one file each
MIXED = [LINT / "SK206.gltf", LINT / "SK724.gltf", LINT / "SK608.gltf"]


CACHE: list[str] = []  # one result cache for the session (in a temporary folder): the
# production files are linted once, then every format renders the same findings from it


@pytest.fixture(autouse=True, scope="module")
def _cache(tmp_path_factory):
    CACHE[:] = ["--cache-dir", str(tmp_path_factory.mktemp("cache"))]
    yield
    CACHE.clear()


def run(*args):
    r = CliRunner().invoke(cli, ["check", *CACHE, *map(str, args)], catch_exceptions=False)
    assert_no_crash(r)
    return r.exit_code, r.output


def severities(paths, *opts) -> list[str]:
    """The severity of every finding the JSON report shows with ``opts``."""
    _code, out = run(*paths, "--format", "json", *opts)
    return [f["severity"] for fr in json.loads(out)["files"] for f in fr["findings"]]


def every(paths) -> list[str]:
    """Every finding's severity, from the unfiltered JSON report (the reference)."""
    return severities(paths, "--min-severity", "info")


def production() -> list:
    files = sorted(PRODUCTION.glob("*/*.glb")) if PRODUCTION.is_dir() else []
    if len(files) != 3:
        pytest.skip(
            f"{PRODUCTION} is absent (the shared sample corpus is not beside this checkout)"
        )
    return files


# ------------------------------------------------------------------ the production characters
def test_production_quiet_prints_only_the_summary():
    """Clean real exports carry infos only, none an artist would fix: by default (and under
    --quiet) they are counted in the summary, not printed."""
    files = production()
    infos = every(files)
    assert infos and set(infos) == {"info"}  # what the issue saw: info lines only
    for opts in ((), ("--quiet",)):
        code, out = run(*files, *opts)
        assert code == 0
        assert out == f"All checks passed (3 files; {len(infos)} infos not shown).\n"


@pytest.mark.parametrize("fmt", FORMATS)
def test_production_quiet_every_format(fmt):
    files = production()
    n = len(every(files))
    code, out = run(*files, "--quiet", "--format", fmt)
    assert code == 0
    if fmt == "json":
        doc = json.loads(out)
        assert [f["findings"] for f in doc["files"]] == [[], [], []]
        assert doc["summary"] == {
            "files": 3,
            "errors": 0,
            "warnings": 0,
            "infos": 0,
            "hidden": {"warnings": 0, "infos": n},
        }
    elif fmt == "github":
        assert out == ""  # no ::notice line
    elif fmt == "junit":
        root = ET.fromstring(out)
        cases = root.findall(".//testcase")
        assert len(cases) == 3
        assert not any(c.findall("failure") or c.findall("system-out") for c in cases)
    elif fmt == "sarif":
        assert json.loads(out)["runs"][0]["results"] == []
    elif fmt == "gitlab":
        assert json.loads(out) == []
    elif fmt == "html":
        assert f"{n} infos not shown." in out
        assert "SK608" not in out.split("</table>", 1)[1]  # no finding row after the summary
    else:
        assert out.count("\n") == 1


# ------------------------------------------------------------------ severities, by hand
@pytest.mark.parametrize(
    "opts, kept",
    [
        ((), {"error", "warning"}),
        (("--min-severity", "info"), {"error", "warning", "info"}),
        (("--quiet",), {"error", "warning"}),
        (("-q",), {"error", "warning"}),
        (("--min-severity", "warning"), {"error", "warning"}),
        (("--min-severity", "error"), {"error"}),
    ],
)
def test_min_severity_filters_every_finding_below(opts, kept):
    all_ = every(MIXED)
    assert sorted(set(all_)) == ["error", "info", "warning"]
    got = severities(MIXED, *opts)
    assert got == [s for s in all_ if s in kept]
    _code, out = run(*MIXED, *opts)
    lines = out.splitlines()
    assert len([ln for ln in lines if ": SK" in ln]) == len(got)
    hidden = {s: all_.count(s) - got.count(s) for s in ("warning", "info")}
    parts = [f"{n} {s}{'s' * (n != 1)}" for s, n in hidden.items() if n]
    summary = next(ln for ln in lines if ln.startswith("Checked "))
    assert (
        summary.endswith(f" ({', '.join(parts)} not shown).")
        if parts
        else "not shown" not in summary
    )


def test_exit_code_is_that_of_the_findings_shown():
    assert run(*MIXED[1:], "--fail-on", "info", "--min-severity", "info")[0] == 1
    assert run(*MIXED[1:], "--fail-on", "info", "--min-severity", "warning")[0] == 1
    assert run(LINT / "SK608.gltf", "--fail-on", "info", "--quiet")[0] == 0
    # infos are not reported by default, but failing on them shows them
    assert run(LINT / "SK608.gltf")[1] == "All checks passed (1 file; 1 info not shown).\n"
    code, out = run(LINT / "SK608.gltf", "--fail-on", "info")
    assert code == 1 and ": SK608 info " in out
    assert run(*MIXED, "--min-severity", "error")[0] == 1


def test_statistics_counts_what_is_shown():
    _code, out = run(*MIXED, "--statistics", "--format", "json", "--min-severity", "warning")
    assert {d["severity"] for d in json.loads(out)} == {"error", "warning"}


def test_config_key_and_command_line(tmp_path, monkeypatch):
    (tmp_path / "pyproject.toml").write_text('[tool.skelcli]\nmin-severity = "error"\n')
    monkeypatch.chdir(tmp_path)
    _code, out = run(*MIXED, "--format", "json")
    doc = json.loads(out)
    assert [f["severity"] for fr in doc["files"] for f in fr["findings"]] == ["error"]
    assert doc["summary"]["hidden"] == {"warnings": 1, "infos": 1}
    # the command line wins over the configuration
    _code, out = run(*MIXED, "--format", "json", "--min-severity", "info")
    assert len(json.loads(out)["files"][2]["findings"]) == 1


def test_bad_values_are_usage_errors(tmp_path):
    code, out = run(*MIXED, "--quiet", "--min-severity", "error")
    assert code == 2 and "(see 'skelcli check --help')" in out
    assert run(*MIXED, "--min-severity", "loud")[0] == 2
    (tmp_path / "pyproject.toml").write_text('[tool.skelcli]\nmin-severity = "loud"\n')
    r = CliRunner().invoke(
        cli, ["check", str(MIXED[0]), "--config", str(tmp_path / "pyproject.toml")]
    )
    assert r.exit_code == 2 and "min-severity" in r.output and "'loud'" in r.output
