"""CI output of `skelcli check` (github lines, junit, gitlab, --statistics), the pre-commit hook's
file pattern, one-line usage errors and the wording of lookup and buffer errors."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import gltfgen
import pytest
from click.testing import CliRunner
from conftest import REPO

from skelcli.cli import cli
from skelcli.commands.check.findings import Finding
from skelcli.commands.check.formats import FileResult, render
from skelcli.rules import BY_CODE

LINT = REPO / "fixtures" / "lint"
SENTINEL = "@@skelcli-sentinel@@"


def check(*args, cwd: Path | None = None):
    old = os.getcwd()
    try:
        if cwd:
            os.chdir(cwd)
        r = CliRunner().invoke(cli, ["check", *map(str, args)], catch_exceptions=False)
    finally:
        os.chdir(old)
    return r.exit_code, r.stdout


def _parts(pointer: str) -> list[str]:
    return [p.replace("~1", "/").replace("~0", "~") for p in pointer.split("/")[1:]]


def value_position(doc: dict, pointer: str, dump) -> tuple[int, int]:
    """(line, column), 1-based, where the value at ``pointer`` starts in ``dump(doc)``.

    Independent of skelcli's tokenizer: the value is swapped for a sentinel string and the same
    serializer run again; everything before the value is unchanged, so the sentinel's offset is
    the value's offset."""
    copy = json.loads(json.dumps(doc))
    parent = copy
    *head, last = _parts(pointer)
    for p in head:
        parent = parent[int(p)] if isinstance(parent, list) else parent[p]
    parent[int(last) if isinstance(parent, list) else last] = SENTINEL
    text = dump(copy)
    a = text.index(json.dumps(SENTINEL))
    return text.count("\n", 0, a) + 1, a - (text.rfind("\n", 0, a) + 1) + 1


LAYOUTS = {
    "indent2": lambda d: json.dumps(d, indent=2),
    "compact": lambda d: json.dumps(d),
    "tabs": lambda d: json.dumps(d, indent="\t", separators=(",", " : ")),
}
CASES = ["SK101", "SK102", "SK103", "SK206", "SK306", "SK503"]


@pytest.fixture
def laid_out(tmp_path):
    """Lint fixtures rewritten in three layouts: (path, doc, dump) triples."""
    out = []
    for code in CASES:
        doc = json.loads((LINT / f"{code}.gltf").read_text())
        for name, dump in LAYOUTS.items():
            p = tmp_path / f"{code}_{name}.gltf"
            p.write_text(dump(doc), encoding="utf-8")
            out.append((p, doc, dump))
    return out


# ------------------------------------------------------------------ github
GH = re.compile(
    r"^::(error|warning|notice) file=([^,:]*)(?:,line=(\d+),col=(\d+))?,title=(SK\d+)::(.*)$"
)


def test_github_line_and_col_are_where_the_value_sits(laid_out):
    checked = 0
    for p, doc, dump in laid_out:
        _code, out = check(p, "-f", "github", "--fail-on", "info")
        lines = out.splitlines()
        assert lines
        for ln in lines:
            m = GH.match(ln)
            assert m, ln
            pointer = m.group(6).split(": ", 1)[0]
            assert pointer.startswith("/"), ln  # all these findings have a pointer
            assert m.group(3), f"no line= for {pointer} in {p.name}"
            assert (int(m.group(3)), int(m.group(4))) == value_position(doc, pointer, dump), (
                p.name,
                ln,
            )
            checked += 1
    assert checked >= 3 * len(CASES)


def test_github_compact_file_is_all_line_1(tmp_path):
    doc = json.loads((LINT / "SK206.gltf").read_text())
    p = gltfgen.write_gltf(tmp_path / "one.gltf", doc)
    (ln,) = [x for x in check(p, "-f", "github")[1].splitlines() if "SK206" in x]
    m = GH.match(ln)
    pointer = m.group(6).split(": ", 1)[0]
    text = p.read_text()
    # the rotation array of that node, found by hand: the "rotation" key after the node's name
    node = doc["nodes"][int(pointer.split("/")[2])]
    start = text.index(json.dumps(node["name"]))
    col = text.index('"rotation": ', start) + len('"rotation": ') + 1
    assert (m.group(3), m.group(4)) == ("1", str(col))


def test_github_glb_and_whole_file_findings_have_no_line(tmp_path):
    doc = json.loads((LINT / "SK306.gltf").read_text())
    g = tmp_path / "m.glb"
    g.write_bytes(gltfgen.glb(doc))
    bad = tmp_path / "bad.gltf"
    bad.write_text("{not json")
    out = check(g, bad, "-f", "github")[1].splitlines()
    assert any("SK306" in ln for ln in out) and any("SK000" in ln for ln in out)
    for ln in out:
        m = GH.match(ln)
        assert m and m.group(3) is None, ln


def test_github_and_sarif_agree_on_lines(laid_out):
    for p, _doc, _dump in laid_out[::3]:
        gh = [GH.match(ln) for ln in check(p, "-f", "github", "--fail-on", "info")[1].splitlines()]
        sarif = json.loads(check(p, "-f", "sarif", "--fail-on", "info")[1])["runs"][0]["results"]
        assert [(int(m.group(3)), int(m.group(4))) for m in gh] == [
            (
                r["locations"][0]["physicalLocation"]["region"]["startLine"],
                r["locations"][0]["physicalLocation"]["region"]["startColumn"],
            )
            for r in sarif
        ]


def test_cli_offers_every_format():
    from skelcli.commands.check.formats import FORMATS

    opt = next(o for o in cli.commands["check"].params if o.name == "fmt")
    assert tuple(opt.type.choices) == FORMATS


# ------------------------------------------------------------------ junit
def test_junit_one_testcase_per_file_one_failure_listing_findings(tmp_path):
    d = tmp_path / "assets"
    d.mkdir()
    for code in ("SK103", "SK503", "SK205", "SK203"):
        shutil.copy(LINT / f"{code}.gltf", d / f"{code}.gltf")
    shutil.copy(LINT / "clean.gltf", d / "clean.gltf")
    for fail_on in ("error", "warning", "info"):
        findings = {
            Path(f["file"]).name: f["findings"]
            for f in json.loads(
                check("assets", "-f", "json", "--min-severity", "info", cwd=tmp_path)[1]
            )["files"]
        }
        code, out = check(
            "assets", "-f", "junit", "--fail-on", fail_on, "--min-severity", "info", cwd=tmp_path
        )
        root = ET.fromstring(out)
        cases = root.findall("./testsuite/testcase")
        assert sorted(c.get("name") for c in cases) == sorted(f"assets/{n}" for n in findings)
        rank = {"info": 0, "warning": 1, "error": 2}
        nfailed = 0
        for c in cases:
            name = Path(c.get("name")).name
            assert c.get("file") == f"assets/{name}"
            fails = [f for f in findings[name] if rank[f["severity"]] >= rank[fail_on]]
            rest = [f for f in findings[name] if rank[f["severity"]] < rank[fail_on]]
            failures = c.findall("failure")
            assert len(failures) == (1 if fails else 0)
            if fails:
                nfailed += 1
                body = failures[0].text.splitlines()
                assert len(body) == len(fails)  # one line per finding
                assert body == [
                    f"{f['pointer']}: {f['code']} {f['severity']} {f['message']}" for f in fails
                ]
                assert failures[0].get("type") == ", ".join(dict.fromkeys(f["code"] for f in fails))
                assert (
                    failures[0]
                    .get("message")
                    .startswith(
                        f"{len(fails)} finding{'s' if len(fails) != 1 else ''} at or above {fail_on}: "
                    )
                )
            out_el = c.find("system-out")
            assert (len(out_el.text.splitlines()) if out_el is not None else 0) == len(rest)
        suite = root.find("testsuite")
        assert suite.get("tests") == str(len(cases)) and suite.get("failures") == str(nfailed)
        assert code == (1 if nfailed else 0)
    assert len(findings["SK103.gltf"]) == 2  # several failing findings in one file: one <failure>


# ------------------------------------------------------------------ gitlab
SEV = {"error": "major", "warning": "minor", "info": "info"}


def _gitlab(tmp_path, *extra):
    code, out = check("assets", "-f", "gitlab", "--fail-on", "info", *extra, cwd=tmp_path)
    return code, json.loads(out)


@pytest.fixture
def gl_assets(tmp_path):
    d = tmp_path / "assets"
    d.mkdir()
    docs = {}
    for code in ("SK103", "SK206", "SK503", "SK313"):
        doc = json.loads((LINT / f"{code}.gltf").read_text())
        (d / f"{code}.gltf").write_text(json.dumps(doc, indent=2))
        docs[f"assets/{code}.gltf"] = doc
    (d / "SK306.glb").write_bytes(gltfgen.glb(json.loads((LINT / "SK306.gltf").read_text())))
    (d / "broken.gltf").write_text("[1, 2")
    return tmp_path, docs


def test_gitlab_fields_and_types(gl_assets):
    tmp_path, docs = gl_assets
    code, issues = _gitlab(tmp_path)
    ref = json.loads(check("assets", "-f", "json", "--min-severity", "info", cwd=tmp_path)[1])
    flat = [(f["file"], x) for f in ref["files"] for x in f["findings"]]
    assert code == 1 and isinstance(issues, list) and len(issues) == len(flat) >= 7
    for issue, (file, f) in zip(issues, flat):
        assert set(issue) >= {"description", "check_name", "fingerprint", "severity", "location"}
        assert issue["check_name"] == f["code"] and f["code"] in BY_CODE
        assert isinstance(issue["description"], str) and f["message"] in issue["description"]
        assert issue["description"].startswith(f["code"])
        assert re.fullmatch(r"[0-9a-f]{32}", issue["fingerprint"])
        assert issue["severity"] == SEV[f["severity"]]
        loc = issue["location"]
        assert loc["path"] == file.replace(os.sep, "/") and not os.path.isabs(loc["path"])
        begin = loc["lines"]["begin"]
        assert type(begin) is int and begin >= 1
        if file in docs and f["pointer"]:
            assert begin == value_position(docs[file], f["pointer"], LAYOUTS["indent2"])[0]
        else:  # a GLB or the whole file
            assert begin == 1
    assert {i["location"]["path"] for i in issues if i["location"]["path"].endswith(".glb")}


def test_gitlab_fingerprints_stable_and_unique(gl_assets):
    tmp_path, _ = gl_assets
    _, a = _gitlab(tmp_path)
    _, b = _gitlab(tmp_path, "--jobs", "2")
    assert [i["fingerprint"] for i in a] == [i["fingerprint"] for i in b]
    assert len({i["fingerprint"] for i in a}) == len(a)


def test_gitlab_exact_duplicates_get_distinct_fingerprints(tmp_path):
    import io

    f = Finding("SK503", "error", "/meshes/0", "weights do not sum to 1", None)
    g = Finding("SK503", "error", "/meshes/1", "weights do not sum to 1", None)
    runs = []
    for _ in range(2):
        buf = io.StringIO()
        render("gitlab", [FileResult("x.glb", [f, f, g])], buf)
        runs.append([i["fingerprint"] for i in json.loads(buf.getvalue())])
    assert runs[0] == runs[1] and len(set(runs[0])) == 3


def test_gitlab_path_relative_to_ci_project_dir(gl_assets, monkeypatch):
    tmp_path, _ = gl_assets
    monkeypatch.setenv("CI_PROJECT_DIR", str(tmp_path))
    _code, out = check(tmp_path / "assets" / "SK206.gltf", "-f", "gitlab")
    assert [i["location"]["path"] for i in json.loads(out)] == ["assets/SK206.gltf"]


# ------------------------------------------------------------------ statistics
def test_statistics_count_the_json_findings(tmp_path):
    code, out = check(LINT, "-f", "json", "--fail-on", "info")
    counts: dict[tuple[str, str], int] = {}
    for f in json.loads(out)["files"]:
        for x in f["findings"]:
            counts[(x["code"], x["severity"])] = counts.get((x["code"], x["severity"]), 0) + 1
    scode, sout = check(LINT, "--statistics", "-f", "json", "--fail-on", "info")
    rows = json.loads(sout)
    assert scode == code == 1
    assert {(r["code"], r["severity"]): r["count"] for r in rows} == counts
    assert all(r["name"] == BY_CODE[r["code"]].name for r in rows)
    assert [r["count"] for r in rows] == sorted((r["count"] for r in rows), reverse=True)
    assert sum(r["count"] for r in rows) == sum(counts.values()) > len(rows)  # some rule repeats
    tcode, text = check(LINT, "--statistics", "--fail-on", "info")
    table = text.splitlines()
    assert tcode == 1 and len(table) == len(rows)
    assert [ln.split() for ln in table] == [
        [str(r["count"]), r["code"], r["name"], r["severity"]] for r in rows
    ]
    for col in (0, 1, 2):  # aligned: each column starts at the same offset on every line
        starts = {m.start() for ln in table for m in [list(re.finditer(r"\S+", ln))[col + 1]]}
        assert len(starts) == 1


def test_statistics_rows_per_rule_and_severity():
    from skelcli.commands.check.formats import statistics

    f = [Finding("SK213", "warning", f"/nodes/{k}", "m", None) for k in range(3)]
    f += [
        Finding("SK213", "info", "/nodes/9", "m", None),
        Finding("SK101", "error", "/nodes/1", "m", None),
        Finding("SK608", "info", "/animations/0", "m", None),
    ]
    rows = statistics([FileResult("a.gltf", f[:2]), FileResult("b.gltf", f[2:])])
    assert [(r["count"], r["code"], r["severity"]) for r in rows] == [
        (3, "SK213", "warning"),
        (1, "SK101", "error"),
        (1, "SK213", "info"),
        (1, "SK608", "info"),
    ]


def test_statistics_exit_codes_as_without(tmp_path):
    warn = LINT / "SK205.gltf"
    for args in (
        [LINT / "clean.gltf"],
        [warn],
        [warn, "--fail-on", "warning"],
        [LINT / "SK306.gltf"],
    ):
        assert check(*args, "--statistics")[0] == check(*args)[0]
    assert check(LINT / "clean.gltf", "--statistics") == (0, "All checks passed (1 file).\n")
    assert check(LINT / "clean.gltf", "--statistics", "-f", "json") == (0, "[]\n")


# ------------------------------------------------------------------ pre-commit hook
def _hook_files_pattern() -> str:
    """The `files:` value of the skelcli-check hook (plain or quoted YAML scalar)."""
    text = (REPO / ".pre-commit-hooks.yaml").read_text()
    hook = text.split("- id: skelcli-check", 1)[1]
    value = re.search(r"^\s+files:\s*(.+?)\s*$", hook, re.M).group(1)
    if value[:1] in "'\"":
        value = json.loads(value) if value[0] == '"' else value[1:-1].replace("''", "'")
    return value


@pytest.mark.parametrize(
    "name,hit",
    [
        ("model.gltf", True),
        ("model.glb", True),
        ("A/B/HERO.GLB", True),
        ("Hero.GlTf", True),
        ("x.Glb", True),
        ("model.gltf.bak", False),
        ("model.glbx", False),
        ("model.bin", False),
        ("gltf", False),
        ("notes_glb.txt", False),
    ],
)
def test_pre_commit_files_pattern_any_case(name, hit):
    # pre-commit matches `files` with Python's re.search
    assert bool(re.search(_hook_files_pattern(), name)) is hit


# ------------------------------------------------------------------ one-line usage errors
def _usage_cases(tmp_path):
    m = str(LINT / "clean.gltf")
    d = str(tmp_path)
    return [
        (["tree", d], "tree"),
        (["fk", d], "fk"),
        (["fk", m, "--time", "0.5"], "fk"),
        (["fk", m, "--fps", "30"], "fk"),
        (["fk", m, "--bogus"], "fk"),
        (["tree", m, "--bogus"], "tree"),
        (["check", m, "--bogus"], "check"),
        (["rules", "--bogus"], "rules"),
        (["--bogus"], None),
        (["tree"], "tree"),
        (["check"], "check"),
        (["nosuch"], None),
        (["fk", m, "-f", "yaml"], "fk"),
        (["fk", m, "--fps", "-1", "-a", "0"], "fk"),
        (["fk", m, "--skin", "0", "--scene"], "fk"),
        (["fk", m, "-a", "0", "--time", "abc"], "fk"),
        (["check", m, "--jobs", "0"], "check"),
        (["fk", m, "-a", "0", "--time", "1", "--fps", "2"], "fk"),
        (["tree", m, "--skin"], "tree"),
    ]


def test_usage_errors_are_one_line_exit_2(tmp_path):
    for args, cmd in _usage_cases(tmp_path):
        r = CliRunner().invoke(cli, args)
        lines = r.stderr.splitlines()
        assert r.exit_code == 2 and r.stdout == "", (args, r.output)
        assert len(lines) == 1 and lines[0].startswith("skelcli: error: "), (args, r.stderr)
        hint = f"(see 'skelcli {cmd} --help')" if cmd else "(see 'skelcli --help')"
        assert lines[0].endswith(hint), (args, lines[0])
        assert "Usage:" not in r.stderr and "Try '" not in r.stderr


def test_usage_error_messages(tmp_path):
    m = str(LINT / "clean.gltf")
    r = CliRunner().invoke(cli, ["fk", m, "--time", "0.5"])
    assert r.stderr == "skelcli: error: --time/--fps need --animation (see 'skelcli fk --help')\n"
    r = CliRunner().invoke(cli, ["tree", str(tmp_path)])
    assert r.stderr == (
        f"skelcli: error: {tmp_path}: the folder holds no model (looked for .gltf, .glb, .vrm, "
        ".vrma, .bvh files, in subfolders too) (see 'skelcli tree --help')\n"
    )
    r = CliRunner().invoke(cli, ["fk", m, "--formt", "json"])
    assert r.stderr == (
        "skelcli: error: no such option '--formt' (did you mean '--format'?) "
        "(see 'skelcli fk --help')\n"
    )
    r = CliRunner().invoke(cli, ["check", m, "--statistics", "-f", "sarif"])
    assert (r.exit_code, r.stderr) == (
        2,
        "skelcli: error: --statistics prints text or json, not --format sarif "
        "(see 'skelcli check --help')\n",
    )
    # the other usage errors check finds itself name the help too
    for args, msg in (
        (["--shard", "3/2"], "--shard '3/2': need 1 <= K <= N"),
        (["--shard", "x"], "--shard 'x': expected K/N, e.g. 1/4"),
        (["--select", "SK999"], "--select: unknown rule code or prefix 'SK999'"),
        (["--tolerance", "2"], "--tolerance 2.0: expected a number in (0, 1)"),
    ):
        r = CliRunner().invoke(cli, ["check", m, *args])
        assert r.exit_code == 2 and r.stderr.startswith(f"skelcli: error: {msg}"), r.stderr
        assert r.stderr.endswith(" (see 'skelcli check --help')\n") and r.stderr.count("\n") == 1


def test_usage_error_one_line_from_the_installed_entry_point(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "skelcli", "fk", str(LINT / "clean.gltf"), "-t", "1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (r.returncode, r.stdout) == (2, "")
    assert r.stderr == "skelcli: error: --time/--fps need --animation (see 'skelcli fk --help')\n"


def test_help_and_no_arguments_unchanged():
    r = CliRunner().invoke(cli, ["fk", "--help"])
    assert r.exit_code == 0 and r.stdout.startswith("Usage: ")
    r = CliRunner().invoke(cli, [])
    assert "Commands:" in r.output  # a bare `skelcli` still shows the help


# ------------------------------------------------------------------ lookups, plurals, buffer names
@pytest.fixture
def rig_file(tmp_path):
    doc, _ = gltfgen.rig(3)
    return gltfgen.write_gltf(tmp_path / "rig.gltf", doc)


def test_no_animation_named_has_the_file_prefix(rig_file):
    for args, msg in [
        (["fk", rig_file, "-a", "bnd"], "no animation named 'bnd' (did you mean 'bend'?)"),
        (["tree", rig_file, "-a", "zzz"], "no animation named 'zzz'; animation: 'bend'"),
        (["fk", rig_file, "-a", "3", "-t", "0"], "no animation 3 (the file has 1 animation)"),
        (["tree", rig_file, "--skin", "2"], "no skin 2 (the file has 1 skin)"),
        (["tree", rig_file, "--skin", "rg"], "no skin named 'rg' (did you mean 'rig'?)"),
    ]:
        r = CliRunner().invoke(cli, [str(a) for a in args])
        assert (r.exit_code, r.stderr) == (2, f"skelcli: error: {rig_file}: {msg}\n"), args


def test_lookup_plurals_from_python(tmp_path):
    import skelcli

    doc = gltfgen.chain(2)
    p = gltfgen.write_gltf(tmp_path / "c.gltf", doc)
    with pytest.raises(skelcli.UsageError, match=r"no skin 0 \(the file has 0 skins\)$"):
        skelcli.load(p).skeleton(0)
    with pytest.raises(skelcli.UsageError, match=r"no animation 1 \(the file has 0 animations\)$"):
        skelcli.load(p).animation(1)
    doc2, _ = gltfgen.rig(2)
    doc2["animations"].append(json.loads(json.dumps(doc2["animations"][0])) | {"name": "b2"})
    p2 = gltfgen.write_gltf(tmp_path / "r.gltf", doc2)
    with pytest.raises(
        skelcli.UsageError, match=r"^.*r\.gltf: no animation 5 \(the file has 2 animations\)$"
    ):
        skelcli.load(p2).animation(5)
    with pytest.raises(
        skelcli.UsageError, match=r"no animation named 'x'; animations: 'bend', 'b2'$"
    ):
        skelcli.load(p2).animation("x")


def test_check_summary_plurals(tmp_path):
    assert (
        check(LINT / "SK306.gltf")[1].splitlines()[-1]
        == "Checked 1 file: 1 error, 0 warnings, 0 infos."
    )
    two = check(LINT / "SK103.gltf", LINT / "SK205.gltf", "--min-severity", "info")[1].splitlines()[
        -1
    ]
    assert two == "Checked 2 files: 2 errors, 1 warning, 2 infos."
    two = check(LINT / "SK103.gltf", LINT / "SK205.gltf")[1].splitlines()[-1]  # by default
    assert two == "Checked 2 files: 2 errors, 1 warning, 0 infos (2 infos not shown)."


def test_plural_helper():
    from skelcli.errors import plural

    assert [plural(n, "skin") for n in (0, 1, 2)] == ["0 skins", "1 skin", "2 skins"]
    assert (
        plural(1, "matrix", "matrices") == "1 matrix"
        and plural(3, "matrix", "matrices") == "3 matrices"
    )


def test_missing_buffer_names_the_decoded_file(tmp_path):
    doc, _ = gltfgen.rig(2, uri="external%20data.bin")
    p = gltfgen.write_gltf(tmp_path / "m.gltf", doc)
    r = CliRunner().invoke(cli, ["fk", str(p), "--skinning"])
    assert r.exit_code == 2
    assert (
        r.stderr
        == f"skelcli: error: {p}: /buffers/0/uri: referenced file 'external data.bin' not found\n"
    )


def test_short_buffer_file_plural(tmp_path):
    doc, binary = gltfgen.rig(2, uri="b%2Bits.bin")
    (tmp_path / "b+its.bin").write_bytes(binary[:1])
    p = gltfgen.write_gltf(tmp_path / "m.gltf", doc)
    r = CliRunner().invoke(cli, ["fk", str(p), "--skinning"])
    assert r.exit_code == 2
    assert r.stderr == (
        f"skelcli: error: {p}: /buffers/0/uri: file 'b+its.bin' holds 1 byte, "
        f"byteLength says {len(binary)}\n"
    )


@pytest.mark.parametrize("chunk", [1, 7, 1 << 16])
def test_write_json_writes_json_dumps_text_in_pieces(chunk):
    """The reports' writer: json.dump's text (indent 1), in pieces of about ``chunk`` characters."""
    import io
    import random

    from skelcli.commands.check.formats.results import write_json

    rng = random.Random(chunk)
    doc = {
        "files": [
            {
                "file": f"a/é{k}.glb",
                "findings": [
                    {
                        "code": "SK101",
                        "magnitude": rng.random(),
                        "n": k,
                        "ok": None,
                        "t": True,
                        "s": 'x"\n',
                    }
                ]
                * (k % 3),
            }
            for k in range(200)
        ],
        "summary": {"files": 200},
        "empty": [],
        "nested": {},
    }
    writes = []

    class Out(io.StringIO):
        def write(self, s):
            writes.append(s)
            return super().write(s)

    out = Out()
    write_json(doc, out, chunk=chunk)
    assert out.getvalue() == json.dumps(doc, indent=1)
    assert len(writes) <= len(out.getvalue()) // chunk + 2
