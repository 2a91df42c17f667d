"""skelcli check against the Khronos glTF-Validator's own test files and expected reports
(``../shared/corpus/gltf-validator``; skipped when that folder is absent)."""

from __future__ import annotations

import json

import pytest
from conftest import VALIDATOR
from crash import finding_crashes

from skelcli.commands.check.lint import lint_file
from skelcli.rules import RULES

FOLDERS = ("skin", "skin_data", "node", "scene", "animation", "animation_data", "mesh_data")
# the validator codes issue #3 names (DUPLICATE_ELEMENTS / TYPE_MISMATCH are extra carriers)
NAMED = {r.gltf_validator for r in RULES if r.gltf_validator} - {
    "DUPLICATE_ELEMENTS",
    "TYPE_MISMATCH",
}


def need_validator() -> None:
    if not VALIDATOR.is_dir():
        pytest.skip(
            f"{VALIDATOR} is absent (the glTF-Validator corpus is not beside this checkout)"
        )


def reports() -> list:
    if not VALIDATOR.is_dir():
        return [None]  # one test that skips, saying why
    return sorted(p for d in FOLDERS for p in (VALIDATOR / d).glob("*.report.json"))


def _asset(report):
    return report.with_name(report.name[: -len(".report.json")])


@pytest.mark.parametrize(
    "report", reports(), ids=lambda p: f"{p.parent.name}/{p.name[:-12]}" if p else "absent"
)
def test_validator_file(report):
    need_validator()
    expected = json.loads(report.read_text())
    found = lint_file(str(_asset(report)))
    got = {(f.gltf_validator, f.pointer) for f in found}
    for m in expected["issues"]["messages"]:
        if m["code"] in NAMED:
            assert (m["code"], m.get("pointer")) in got, (
                f"missing {m['code']} at {m.get('pointer')}: {found}"
            )
    if expected["issues"]["numErrors"] == 0:
        errors = [f for f in found if f.severity == "error"]
        assert not errors, f"error on a file the validator finds free of errors: {errors}"


def test_validator_coverage_count():
    need_validator()
    total = hit = 0
    for report in reports():
        assert report is not None
        found = lint_file(str(_asset(report)))
        got = {(f.gltf_validator, f.pointer) for f in found}
        for m in json.loads(report.read_text())["issues"]["messages"]:
            if m["code"] in NAMED:
                total += 1
                hit += (m["code"], m.get("pointer")) in got
    assert total >= 61 and hit == total, (hit, total)


def test_no_error_on_any_validator_clean_file():
    """Beyond the issue's folders: every file the validator finds free of errors, all folders."""
    need_validator()
    for report in sorted(VALIDATOR.rglob("*.report.json")):
        if json.loads(report.read_text())["issues"]["numErrors"] == 0:
            errors = [f for f in lint_file(str(_asset(report))) if f.severity == "error"]
            assert not errors, (report, errors)


def test_whole_corpus_without_a_crash():
    need_validator()
    files = sorted(p for p in VALIDATOR.rglob("*") if p.suffix in (".gltf", ".glb"))
    assert len(files) > 200
    for p in files:
        found = lint_file(str(p))
        assert not finding_crashes(found), (p, finding_crashes(found))
