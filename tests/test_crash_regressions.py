"""Crashes of `check` that crash detectors reading only the text output missed.

Each one reported an ``SK001 check '<family>' failed: <Exception>`` finding instead of
saying what is wrong with the file.
"""

from __future__ import annotations

import json

from click.testing import CliRunner
from crash import assert_no_crash, crash_signs, finding_crashes, result_crashes
from gltfgen import rig

from skelcli.cli import cli
from skelcli.commands.check.lint import lint_file


def _write(tmp_path, doc, name="m.gltf"):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_detector_sees_every_kind_of_crash():
    """The helper itself: each crash sign is caught, a clean report is not."""
    assert crash_signs("x.gltf:0:0: SK001 check 'skin-ibm' failed: LinAlgError: Singular matrix")
    assert crash_signs('{"code": "SK000", "message": "check failed: KeyError: 3"}')
    assert crash_signs("skelcli: error: internal error: IndexError: x (rerun with --debug)")
    assert crash_signs("Traceback (most recent call last):\n  File ...")
    assert crash_signs("SK000 cannot read: ValueError: boom")
    assert not crash_signs("m.gltf: SK000 cannot read: No such file or directory\nSK101 ...")
    assert not crash_signs("All checks passed (1 file)")


def test_detector_reads_sarif_results_not_its_rule_catalog(tmp_path):
    """A SARIF log lists every rule (SK001 included): only its results count."""
    import subprocess
    import sys

    p = _write(tmp_path, rig()[0])
    for r in (
        CliRunner().invoke(cli, ["check", str(p), "-f", "sarif"]),
        subprocess.run(
            [sys.executable, "-m", "skelcli", "check", str(p), "-f", "sarif"],
            capture_output=True,
            text=True,
            timeout=120,
        ),
    ):
        assert '"SK001"' in r.stdout and result_crashes(r) == []
    log = json.loads(CliRunner().invoke(cli, ["check", str(p), "-f", "sarif"]).stdout)
    log["runs"][0]["results"].append(
        {"ruleId": "SK001", "message": {"text": "check 'x' failed: KeyError: 1"}}
    )
    fake = type("R", (), {"stdout": json.dumps(log), "stderr": "", "exception": None})()
    assert [x.split(":")[0] for x in result_crashes(fake)] == [
        "an SK001 (a check rule family crashed)"
    ]


def test_401_digit_integer_in_translation(tmp_path):
    """10**400 is a JSON number no float holds: the reader's SK201 (not a finite number), not
    OverflowError; the same text tree/fk print."""
    doc, _ = rig()
    doc["nodes"][1]["translation"] = [10**400, 0, 0]
    p = _write(tmp_path, doc)
    found = lint_file(str(p))
    assert not finding_crashes(found), found
    assert [(f.code, f.pointer) for f in found if f.code == "SK201"] == [
        ("SK201", "/nodes/1/translation")
    ]
    r = CliRunner().invoke(cli, ["check", str(p), "-f", "json"])
    assert r.exit_code == 1
    assert_no_crash(r)
    # the limit is the float's: 2**1023 is a number, 2**1024 (and its negative) is not
    doc["nodes"][1]["translation"] = [2**1023, 0, 0]
    assert "SK201" not in {f.code for f in lint_file(str(_write(tmp_path, doc, "ok.gltf")))}
    doc["nodes"][1]["translation"] = [-(2**1024), 0, 0]
    found = lint_file(str(_write(tmp_path, doc, "neg.gltf")))
    assert not finding_crashes(found) and "SK201" in {f.code for f in found}


def test_singular_4x4_with_invertible_3x3_in_a_bind_pose_reference(tmp_path):
    """The skinned mesh node's matrix has last row 0 0 0 0: its 3x3 part is the identity
    (det 1) but the 4x4 is singular, and the bind-pose check inverted it (LinAlgError)."""
    doc, _ = rig()
    body = next(i for i, n in enumerate(doc["nodes"]) if "skin" in n)
    doc["nodes"][body]["matrix"] = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0]
    p = _write(tmp_path, doc)
    found = lint_file(str(p))
    assert not finding_crashes(found), found
    # the same findings as the untouched rig (its IBMs omit the Armature's 90 deg turn:
    # SK305 in every reference space) plus the bad last row; the singular space is skipped
    clean = lint_file(str(_write(tmp_path, rig()[0], "clean.gltf")))
    assert [f.code for f in clean] == ["SK305"]
    assert [(f.code, f.pointer) for f in found] == [
        ("SK207", f"/nodes/{body}/matrix"),
        ("SK305", "/skins/0/inverseBindMatrices"),
    ]
    assert found[1].message == clean[0].message
    assert_no_crash(CliRunner().invoke(cli, ["check", str(p)]))
