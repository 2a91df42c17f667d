"""Issue 27's public corpus (fixtures/public): what `check` says on files people ship.

Every warning/error (rule, file) pair `check` reports is in fixtures/public/verdicts.json with
a verdict (`real`: a defect an artist would fix; `noise`), so a change to the rules that adds,
drops or re-grades a pair fails here until the pair is judged. On the committed files: at least
90 % of the pairs are real, no file fails (an error) on noise, and every glTF-Validator error
on skins and animations has a skelcli error with its code. The uncommitted rest of the corpus
(manifest.json: repository, commit, path, sha256) is checked the same way where
SKELCLI_PUBLIC_CORPUS names its folder."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import FIXTURES, REPO

from skelcli.commands.check.lint import lint_file

PUBLIC = FIXTURES / "public"
VERDICTS = json.loads((PUBLIC / "verdicts.json").read_text())["files"]
VALIDATOR_ERRORS = json.loads((PUBLIC / "validator_errors.json").read_text())["errors"]
COMMITTED = {v["committed"]: k for k, v in VERDICTS.items() if v["committed"]}
# the validator's codes on skins and animations (SKIN_*, ANIMATION_*, JOINTS/WEIGHTS data...)
SKIN_ANIMATION = (
    "SKIN_",
    "ANIMATION_",
    "ACCESSOR_JOINTS_",
    "ACCESSOR_WEIGHTS_",
    "ACCESSOR_ANIMATION_",
    "ACCESSOR_INVALID_IBM",
    "INVALID_IBM",
    "NODE_SKIN",
)


def pairs(path: Path) -> list[tuple[str, str]]:
    """(rule, severity) of every warning or error rule on one file."""
    found = {(f.code, f.severity) for f in lint_file(str(path)) if f.severity != "info"}
    return sorted(found)


def test_corpus_is_large_and_sourced():
    assert len(COMMITTED) >= 50
    sources = (PUBLIC / "SOURCES.md").read_text()
    manifest = json.loads((PUBLIC / "manifest.json").read_text())
    for rel, key in COMMITTED.items():
        data = (PUBLIC / rel).read_bytes()
        assert (
            hashlib.sha256(data).hexdigest() == VERDICTS[key]["sha256"] == manifest[key]["sha256"]
        )
        assert f"`{rel}`" in sources and manifest[key]["license"]
    assert sum((PUBLIC / r).stat().st_size for r in COMMITTED) < 40e6


@pytest.mark.parametrize("rel", sorted(COMMITTED))
def test_pairs_match_their_verdicts(rel):
    judged = VERDICTS[COMMITTED[rel]]["pairs"]
    assert pairs(PUBLIC / rel) == [(p["rule"], p["severity"]) for p in judged], (
        "check's warnings/errors changed: judge them in fixtures/public/verdicts.json"
    )
    assert all(p["verdict"] in ("real", "noise") and p["why"] for p in judged)
    errors = {f.gltf_validator for f in lint_file(str(PUBLIC / rel)) if f.severity == "error"}
    missed = {c for c in VALIDATOR_ERRORS[rel] if c.startswith(SKIN_ANIMATION)} - errors
    assert not missed, f"validator errors without a skelcli error: {missed}"


def test_signal_ratio_and_no_failure_on_noise():
    judged = [p for rel in COMMITTED for p in VERDICTS[COMMITTED[rel]]["pairs"]]
    real = sum(p["verdict"] == "real" for p in judged)
    assert len(judged) >= 20 and real / len(judged) >= 0.9, (real, len(judged))
    for rel in COMMITTED:
        for p in VERDICTS[COMMITTED[rel]]["pairs"]:
            assert not (p["severity"] == "error" and p["verdict"] == "noise"), (rel, p)
    everything = [p for v in VERDICTS.values() for p in v["pairs"]]
    assert sum(p["verdict"] == "real" for p in everything) / len(everything) >= 0.9


def test_uncommitted_files_where_present():
    root = os.environ.get("SKELCLI_PUBLIC_CORPUS")
    if not root:
        pytest.skip("SKELCLI_PUBLIC_CORPUS is not set (the uncommitted files of manifest.json)")
    manifest = json.loads((PUBLIC / "manifest.json").read_text())
    checked = 0
    for key, entry in sorted(manifest.items()):
        path = Path(root) / key
        if entry["committed"] or not path.is_file():
            continue
        assert hashlib.sha256(path.read_bytes()).hexdigest() == entry["sha256"], key
        assert pairs(path) == [(p["rule"], p["severity"]) for p in VERDICTS[key]["pairs"]], key
        checked += 1
    assert checked, f"no file of manifest.json under {root}"


@pytest.mark.skipif(
    not os.environ.get("SKELCLI_LONG"), reason="long run: .ci/run sets SKELCLI_LONG"
)
def test_recorded_validator_errors_are_the_validators():
    """validator_errors.json is what the glTF-Validator says today (one node run per file)."""
    validator = REPO / "tests" / "validator"
    if shutil.which("node") is None or not (validator / "node_modules" / "gltf-validator").is_dir():
        pytest.skip("gltf-validator is not installed (cd tests/validator && npm install)")
    for rel in sorted(COMMITTED):
        r = subprocess.run(
            ["node", str(validator / "validate.mjs"), str(PUBLIC / rel)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        got = {m["code"] for m in json.loads(r.stdout)["messages"] if m["severity"] == 0}
        assert sorted(got) == VALIDATOR_ERRORS[rel], rel
