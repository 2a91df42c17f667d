"""skelcli check / rules on the command line: exit codes, formats (parsed), config, jobs, shards."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from click.testing import CliRunner
from conftest import REPO
from crash import assert_no_crash

from skelcli.cli import cli
from skelcli.rules import BY_CODE, RULES, markdown_table

LINT = REPO / "fixtures" / "lint"


def run(*args, cwd=None):
    runner = CliRunner()
    old = os.getcwd()
    try:
        if cwd:
            os.chdir(cwd)
        r = runner.invoke(cli, ["check", *map(str, args)], catch_exceptions=False)
    finally:
        os.chdir(old)
    return r.exit_code, r.output


@pytest.fixture
def assets(tmp_path):
    """A folder with a clean file, a warning-only file, an error file and an unreadable one."""
    d = tmp_path / "assets"
    (d / "legacy").mkdir(parents=True)
    shutil.copy(LINT / "clean.gltf", d / "a_clean.gltf")
    shutil.copy(LINT / "SK205.gltf", d / "b_warn.gltf")  # mirrored node: warning
    shutil.copy(LINT / "SK306.gltf", d / "legacy" / "c_error.gltf")  # no common root: error
    shutil.copy(LINT / "SK000.gltf", d / "d_broken.glb")
    (d / "notes.txt").write_text("not an asset")
    return d


# ------------------------------------------------------------------ exit codes
def test_exit_codes(assets):
    assert run(assets / "a_clean.gltf")[0] == 0
    assert run(assets / "b_warn.gltf")[0] == 0
    assert run(assets / "b_warn.gltf", "--fail-on", "warning")[0] == 1
    assert run(assets)[0] == 1
    assert run(assets, "--ignore", "SK306,SK000")[0] == 0
    code, out = run(assets / "missing.gltf")
    assert code == 2 and "missing.gltf" in out
    assert run(assets, "--format", "yaml")[0] == 2
    assert run(assets, "--select", "SK999")[0] == 2
    assert run(assets, "--shard", "3/2")[0] == 2
    assert run(assets, "--tolerance", "2")[0] == 2


def test_text_format_and_paths(assets):
    _code, out = run(assets, "--min-severity", "info")
    lines = out.splitlines()
    files = [ln.split(":", 1)[0] for ln in lines[:-1]]
    assert files == sorted(files)
    broken = [ln for ln in lines if "SK000" in ln]
    # a finding about the whole file has no pointer: "FILE: CODE", not "FILE:: CODE"
    assert broken == [f"{assets / 'd_broken.glb'}: SK000 error " + broken[0].split(" error ", 1)[1]]
    assert f"{assets / 'legacy' / 'c_error.gltf'}:/skins/0/joints: SK306 error" in out
    assert lines[-1] == "Checked 4 files: 2 errors, 1 warning, 2 infos."  # SK205's SK402/SK403
    assert "\x1b[" not in out  # no colour off a terminal
    assert run(assets / "a_clean.gltf")[1] == "All checks passed (1 file).\n"


def test_globs_and_directories(assets, tmp_path):
    code, out = run(str(assets / "**" / "*.gltf"))
    assert "c_error.gltf" in out and "d_broken" not in out
    code, out = run(str(assets / "*.nothing"))
    assert code == 2


def test_unreadable_file_is_a_finding_and_others_continue(assets):
    code, out = run(assets / "d_broken.glb", assets / "b_warn.gltf", "--format", "json")
    doc = json.loads(out)
    assert [f["file"].rsplit("/", 1)[-1] for f in doc["files"]] == ["b_warn.gltf", "d_broken.glb"]
    assert doc["files"][1]["findings"][0]["code"] == "SK000"
    assert code == 1


# ------------------------------------------------------------------ formats
def test_json_format(assets):
    _code, out = run(assets, "--format", "json", "--min-severity", "info")
    doc = json.loads(out)
    assert set(doc) == {"files", "summary"}
    assert doc["summary"] == {
        "files": 4,
        "errors": 2,
        "warnings": 1,
        "infos": 2,
        "hidden": {"warnings": 0, "infos": 0},
    }
    for f in doc["files"]:
        assert set(f) == {"file", "findings"}
        for x in f["findings"]:
            assert set(x) == {
                "code",
                "name",
                "severity",
                "pointer",
                "message",
                "gltf_validator",
                "magnitude",
            }
            assert x["name"] == BY_CODE[x["code"]].name
            assert x["severity"] in ("error", "warning", "info")
    err = next(x for f in doc["files"] for x in f["findings"] if x["code"] == "SK306")
    assert err["gltf_validator"] == "SKIN_NO_COMMON_ROOT" and err["pointer"] == "/skins/0/joints"


def test_github_format(assets):
    _code, out = run(assets, "--format", "github", "--min-severity", "info")
    lines = out.splitlines()
    assert len(lines) == 5  # 2 errors, 1 warning, 2 notices
    assert all(
        ln.startswith(("::error file=", "::warning file=", "::notice file=")) for ln in lines
    )
    err = next(ln for ln in lines if "SK306" in ln)
    assert ",title=SK306::/skins/0/joints: " in err and err.endswith("(skin-no-common-root)")


def test_junit_format(assets):
    _code, out = run(assets, "--format", "junit", "--fail-on", "warning")
    root = ET.fromstring(out)
    assert root.tag == "testsuites"
    cases = root.findall("./testsuite/testcase")
    assert len(cases) == 4
    failed = {
        c.get("name").rsplit("/", 1)[-1]: [f.get("type") for f in c.findall("failure")]
        for c in cases
    }
    assert failed == {
        "a_clean.gltf": [],
        "b_warn.gltf": ["SK205"],
        "c_error.gltf": ["SK306"],
        "d_broken.glb": ["SK000"],
    }
    assert root.find("testsuite").get("failures") == "3"
    _code, out = run(
        assets, "--format", "junit"
    )  # warning below --fail-on: system-out, not a failure
    case = next(
        c for c in ET.fromstring(out).iter("testcase") if c.get("name").endswith("b_warn.gltf")
    )
    assert not case.findall("failure") and "SK205" in case.find("system-out").text


def _sarif(out):
    doc = json.loads(out)
    assert doc["version"] == "2.1.0" and "sarif" in doc["$schema"]
    (run_,) = doc["runs"]
    rules = run_["tool"]["driver"]["rules"]
    assert [r["id"] for r in rules] == [r.code for r in RULES]
    for r in rules:
        assert r["defaultConfiguration"]["level"] in ("error", "warning", "note")
        assert r["shortDescription"]["text"]
    for res in run_["results"]:
        assert rules[res["ruleIndex"]]["id"] == res["ruleId"]
        assert res["level"] in ("error", "warning", "note") and res["message"]["text"]
        loc = res["locations"][0]["physicalLocation"]
        assert loc["artifactLocation"]["uri"] and loc["region"]
    return doc


def test_sarif_format(assets):
    _code, out = run(assets, "--format", "sarif")
    doc = _sarif(out)
    res = doc["runs"][0]["results"]
    err = next(r for r in res if r["ruleId"] == "SK306")
    assert err["level"] == "error"
    assert err["locations"][0]["logicalLocations"][0]["fullyQualifiedName"] == "/skins/0/joints"
    region = err["locations"][0]["physicalLocation"]["region"]
    text = (assets / "legacy" / "c_error.gltf").read_text().splitlines()
    assert text[region["startLine"] - 1][region["startColumn"] - 1] == "["  # the joints array


def _multitool():
    """SARIF_MULTITOOL=path/to/sarif-multitool, or one on PATH
    (`npm install @microsoft/sarif-multitool` puts it in node_modules/.bin)."""
    local = (
        REPO / "tests" / "sarif" / "node_modules" / ".bin" / "sarif-multitool"
    )  # .ci/run installs it
    return (
        os.environ.get("SARIF_MULTITOOL")
        or shutil.which("sarif-multitool")
        or (str(local) if local.exists() else None)
    )


@pytest.mark.skipif(
    not _multitool(),
    reason="SARIF Multitool not found (set SARIF_MULTITOOL or "
    "`npm install @microsoft/sarif-multitool`)",
)
@pytest.mark.skipif(
    os.environ.get("SKELCLI_LONG") != "1",
    reason="the SARIF Multitool starts in about 15 s: it runs with SKELCLI_LONG=1 (.ci/run)",
)
def test_sarif_passes_multitool_validate(assets, tmp_path):
    sarif = tmp_path / "out.sarif"
    _code, _ = run(assets, LINT, "--format", "sarif", "-o", sarif)
    log = tmp_path / "validation.sarif"
    subprocess.run(
        [_multitool(), "validate", str(sarif), "--output", str(log), "--log", "ForceOverwrite"],
        check=True,
        capture_output=True,
        timeout=300,
    )
    results = json.loads(log.read_text())["runs"][0]["results"]
    assert not [r for r in results if r.get("level", "warning") == "error"], results


def test_colour_only_when_asked(assets):
    import io

    from skelcli.commands.check.formats import FileResult, render
    from skelcli.commands.check.lint import lint_file

    res = [FileResult("x.gltf", lint_file(str(assets / "b_warn.gltf")))]
    plain, colour = io.StringIO(), io.StringIO()
    render("text", res, plain)
    render("text", res, colour, colour=True)
    assert "\x1b[" not in plain.getvalue() and "\x1b[33mwarning\x1b[0m" in colour.getvalue()


def test_output_file(assets, tmp_path):
    out = tmp_path / "report.json"
    code, text = run(assets, "-f", "json", "-o", out)
    assert code == 1 and text == f"Wrote {out}.\n"  # on stderr, as every command says it
    assert json.loads(out.read_text())["summary"]["files"] == 4


# ------------------------------------------------------------------ selection and config
def test_select_and_ignore(assets):
    _code, out = run(assets, "--select", "SK3", "-f", "json")
    codes = {x["code"] for f in json.loads(out)["files"] for x in f["findings"]}
    assert codes == {"SK306", "SK000"}  # an unreadable file is reported whatever --select says
    _code, out = run(assets, "--ignore", "skin-no-common-root", "-f", "json")
    codes = {x["code"] for f in json.loads(out)["files"] for x in f["findings"]}
    assert "SK306" not in codes and "SK205" in codes


def test_config_pyproject(assets, tmp_path):
    (tmp_path / "pyproject.toml").write_text(
        '[tool.skelcli]\nfail-on = "warning"\nseverity = {SK205 = "error"}\n'
        'per-path-ignores = {"assets/legacy/**" = ["SK306"]}\nignore = ["SK000"]\n'
    )
    sub = assets / "legacy"
    code, out = run(
        assets, "-f", "json", "--min-severity", "info", cwd=sub
    )  # found by searching upward
    doc = json.loads(out)
    found = {f["file"].rsplit("/", 1)[-1]: [x["code"] for x in f["findings"]] for f in doc["files"]}
    assert found == {
        "a_clean.gltf": [],
        "b_warn.gltf": ["SK205", "SK403", "SK402"],
        "c_error.gltf": [],
        "d_broken.glb": [],
    }
    sev = next(x["severity"] for f in doc["files"] for x in f["findings"])
    assert sev == "error" and code == 1
    code, out = run(
        assets, "--select", "SK306", "--fail-on", "error", cwd=sub
    )  # flags override config
    assert code == 0


@pytest.mark.parametrize(
    "body,needle",
    [
        ("colour = true", "'colour'"),
        ('fail-on = "fatal"', "fail-on"),
        ('select = ["SK9"]', "SK9"),
        ("tolerance = -1", "tolerance"),
        ('max-joints = "many"', "max-joints"),
        ('severity = {SK101 = "loud"}', "loud"),
    ],
)
def test_config_errors_are_usage_errors(assets, tmp_path, body, needle):
    cfg = tmp_path / "pyproject.toml"
    cfg.write_text(f"[tool.skelcli]\n{body}\n")
    code, out = run(assets, "--config", cfg)
    assert code == 2 and needle in out


def test_config_limits(tmp_path):
    (tmp_path / "pyproject.toml").write_text("[tool.skelcli]\nmax-joints = 2\nmax-depth = 2\n")
    _code, out = run(LINT / "clean.gltf", "-f", "json", cwd=tmp_path)
    codes = {x["code"] for f in json.loads(out)["files"] for x in f["findings"]}
    assert codes == {"SK316", "SK107"}


# ------------------------------------------------------------------ jobs and shards
def test_jobs_keep_sorted_order(assets):
    one = run(LINT, "-f", "json", "--jobs", "1")[1]
    two = run(LINT, "-f", "json", "--jobs", "2")[1]
    assert one == two
    files = [f["file"] for f in json.loads(one)["files"]]
    assert files == sorted(files) and len(files) == len(list(LINT.glob("*.gltf")))


def test_shards_partition_the_files():
    everything = [f["file"] for f in json.loads(run(LINT, "-f", "json")[1])["files"]]
    parts = [
        [f["file"] for f in json.loads(run(LINT, "-f", "json", "--shard", f"{k}/3")[1])["files"]]
        for k in (1, 2, 3)
    ]
    assert sorted(c for part in parts for c in part) == everything
    assert all(parts) and not set(parts[0]) & set(parts[1])


def test_subprocess_no_traceback_and_no_progress_off_tty(assets):
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", "check", str(assets), str(LINT), "--jobs", "2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 1 and r.stderr == ""
    assert_no_crash(r)


# ------------------------------------------------------------------ rules command
def test_rules_command():
    r = CliRunner().invoke(cli, ["rules", "--format", "markdown"])
    assert r.exit_code == 0 and r.output == markdown_table()
    r = CliRunner().invoke(cli, ["rules", "--format", "json"])
    assert [x["code"] for x in json.loads(r.output)] == [x.code for x in RULES]
    r = CliRunner().invoke(cli, ["rules"])
    assert "SK306" in r.output and "skin-no-common-root" in r.output


def test_pre_commit_hook_definition():
    text = (REPO / ".pre-commit-hooks.yaml").read_text()
    assert "id: skelcli-check" in text and "entry: skelcli check" in text
    assert r"(?i)\.(gltf|glb)$" in text  # tests/test_ci_formats.py matches it against names


def test_config_file_option_and_output_protection(assets, tmp_path):
    cfg = tmp_path / "lint.toml"
    cfg.write_text('[tool.skelcli]\nignore = ["SK2"]\n')
    code, out = run(
        assets / "b_warn.gltf", "--config", cfg, "--fail-on", "warning", "--min-severity", "info"
    )
    assert code == 0 and "0 errors, 0 warnings, 2 infos" in out
    code, out = run(assets / "b_warn.gltf", "--config", tmp_path / "nope.toml")
    assert code == 2 and "nope.toml" in out
    code, out = run(assets / "b_warn.gltf", "-o", assets / "b_warn.gltf")
    assert code == 2 and "refusing" in out


def test_python_api():
    from skelcli.commands.check import RULES as R
    from skelcli.commands.check import lint_file

    assert R and [f.code for f in lint_file(str(LINT / "SK103.gltf"))] == ["SK103", "SK103"]


def test_hostile_names_stay_well_formed(tmp_path):
    doc = json.loads((LINT / "SK313.gltf").read_text())
    doc["nodes"][2]["name"] = "a\x01b\x1b[31m<&>\"'"
    doc["nodes"][3]["name"] = doc["nodes"][2]["name"]
    p = tmp_path / "weird, name:%.gltf"
    p.write_text(json.dumps(doc))
    _code, out = run(p, "-f", "junit", "--fail-on", "warning")
    assert ET.fromstring(out).find("./testsuite/testcase/failure") is not None
    _code, out = run(p)
    assert "\x1b" not in out and "\x01" not in out
    _code, out = run(p, "-f", "github")
    assert "file=" + str(p).replace("%", "%25").replace(",", "%2C").replace(":", "%3A") in out
    json.loads(run(p, "-f", "sarif")[1])


# ------------------------------------------------------------------ config discovery
DEFINES = [
    '[tool.skelcli]\nselect = ["SK1"]',
    "[ tool . skelcli ]\n",
    '[tool."skelcli"]',
    '[tool."skel\\u0063li"]',  # an escape tomllib resolves: no text search finds it
    "['tool'.skelcli.thresholds]",
    "[[tool.skelcli.x]]",
    'tool.skelcli.select = ["a"]',
    'tool . "skelcli" = {select = []}',
    "tool = { skelcli = { select = [] } }",
    "[tool]\nskelcli = { select = [] }",
    "[tool]\nskelcli.select = []",
    "[ 'tool' ]\n'skelcli'.select = []",
    "  [tool.skelcli]  # a comment",
]
NAMES = [
    '[project]\nname = "skelcli"',
    '[project.scripts]\nskelcli = "skelcli.cli:main"',
    '[project]\ndependencies = ["skelcli>=1"]',
    "[tool.ruff]\nline-length = 120",
    '[tool.other]\nname = "tool.skelcli"',
    "# [tool.skelcli]",
    "",
]


@pytest.mark.parametrize("text", DEFINES)
def test_config_found_whatever_the_spelling(tmp_path, text):
    import tomllib

    from skelcli.commands.check.config import find_config

    assert "skelcli" in tomllib.loads(text)["tool"]  # the independent reading
    (tmp_path / "pyproject.toml").write_text(text, encoding="utf-8")
    (tmp_path / "sub").mkdir()
    assert find_config(tmp_path / "sub") == tmp_path / "pyproject.toml"


@pytest.mark.parametrize("text", NAMES)
def test_config_passes_over_a_project_that_only_names_skelcli(tmp_path, text):
    import tomllib

    from skelcli.commands.check.config import find_config

    assert "skelcli" not in (tomllib.loads(text).get("tool") or {})
    outer, inner = tmp_path / "outer", tmp_path / "outer" / "inner"
    inner.mkdir(parents=True)
    (inner / "pyproject.toml").write_text(text, encoding="utf-8")
    (outer / "pyproject.toml").write_text("[tool.skelcli]\n", encoding="utf-8")
    assert find_config(inner) == outer / "pyproject.toml"  # the search goes on upward


def test_config_quoted_table_is_read(assets, tmp_path):
    """A quoted, escaped table name configures the run as [tool.skelcli] does."""
    (tmp_path / "pyproject.toml").write_text('[tool."skel\\u0063li"]\nfail-on = "warning"\n')
    assert run(assets / "b_warn.gltf", cwd=tmp_path)[0] == 1  # SK205 is a warning
    assert run(assets / "b_warn.gltf", cwd=tmp_path / "assets")[0] == 1
    (tmp_path / "pyproject.toml").write_text("[tool.other]\nfail-on = 'warning'\n")
    assert run(assets / "b_warn.gltf", cwd=tmp_path)[0] == 0


BROKEN = [  # (file text, line of the error)
    ('[tool.skelcli]\nselect = ["SK1"\nignore = []\n', 3),
    ('[project]\nname = "skelcli"\n\n[tool.skelcli\nselect = []\n', 4),
    ('[tool.skelcli]\nfail-on = "warning\n', 2),
    ("[tool.skelcli]\nfail-on = 'warning'\nfail-on = 'error'\n", 3),  # a key defined twice
    ('[tool.skelcli]\nselect = ["SK1"', 2),  # ends inside the array
]


@pytest.mark.parametrize("text,line", BROKEN)
def test_broken_config_is_a_usage_error(assets, tmp_path, text, line):
    """A pyproject.toml that mentions skelcli and is not TOML stops the run (exit 2) with one
    line naming the file and the line, found upward or given with --config."""
    cfg = tmp_path / "pyproject.toml"
    cfg.write_text(text, encoding="utf-8")
    for args, cwd in (((), tmp_path / "assets"), (("--config", cfg), None)):
        code, out = run(assets / "a_clean.gltf", *args, cwd=cwd)
        assert code == 2, out
        assert out.startswith(f"skelcli: error: {cfg}:{line}: invalid TOML: "), out
        assert out.count("\n") == 1 and "Traceback" not in out


def test_broken_config_not_utf8_and_unreadable(assets, tmp_path):
    cfg = tmp_path / "pyproject.toml"
    cfg.write_bytes(b"[tool.skelcli]\n# caf\xe9\n")
    code, out = run(assets / "a_clean.gltf", cwd=tmp_path)
    assert code == 2 and out == f"skelcli: error: {cfg}:2: invalid TOML: not UTF-8 (byte 20)\n"
    if os.name == "posix" and os.geteuid() != 0:  # root reads any file
        cfg.write_text("[tool.skelcli]\n")
        cfg.chmod(0)
        try:
            code, out = run(assets / "a_clean.gltf", cwd=tmp_path)
        finally:
            cfg.chmod(0o644)
        assert code == 2 and out.startswith(f"skelcli: error: {cfg}: cannot read config"), out


def test_broken_config_of_another_tool_is_passed_over(assets, tmp_path):
    """An invalid pyproject.toml that never mentions skelcli is its own tools' business: the
    search goes on upward to the one that configures skelcli."""
    (tmp_path / "pyproject.toml").write_text('[tool.skelcli]\nfail-on = "warning"\n')
    (tmp_path / "assets" / "pyproject.toml").write_text("[tool.ruff\nline-length = 1\n")
    assert run(assets / "b_warn.gltf", cwd=tmp_path / "assets")[0] == 1


def test_broken_config_in_a_real_process(assets, tmp_path):
    """The console script: exit 2, the one line on stderr, nothing on stdout."""
    cfg = tmp_path / "pyproject.toml"
    cfg.write_text('[tool."skelcli"]\nignore = [\n')
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", "check", str(assets / "a_clean.gltf")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith(f"skelcli: error: {cfg}:3: invalid TOML: ")
    assert r.stderr.count("\n") == 1
