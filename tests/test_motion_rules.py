"""The motion rules of `check` (SK8xx) and clip contracts: each planted defect is found by its
rule at /animations/N, the clean copies and the real clean clips of the corpus raise no motion
warning or error; contracts are validated and matched case-insensitively."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import FIXTURES, SHARED
from motion_ref import Planted
from test_motion_report import FOX, SOLDIER, _planted_walk, _shift_hips

import skelcli
from skelcli.cli import cli
from skelcli.commands.motion.contracts import match, parse
from skelcli.commands.motion.report import motion_report


def _config(tmp_path, text: str):
    p = tmp_path / "clips.toml"
    p.write_text(text)
    return p


def check(path, config=None) -> list[dict]:
    args = ["check", str(path), "--format", "json", "--no-cache", "--min-severity", "info"]
    if config is not None:
        args += ["--config", str(config)]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code in (0, 1), r.output
    findings = json.loads(r.output)["files"][0]["findings"]
    assert not [f for f in findings if f["code"] in ("SK000", "SK001")], findings
    return findings


def motion_findings(path, config=None) -> list[tuple[str, str, str]]:
    return [
        (f["code"], f["severity"], f["pointer"])
        for f in check(path, config)
        if f["code"].startswith("SK8")
    ]


# ------------------------------------------------------------------ contracts
def test_contracts_parse_and_match_case_insensitively():
    cs = parse(
        {
            "Walk*": {"loop": True, "in-place": True},
            "Run": {"loop": True, "speed": 3.2},
            "jog": {"speed": "1.9H"},
        }
    )
    assert match(cs, "walk_fast").pattern == "Walk*" and match(cs, "WALK").in_place is True
    assert match(cs, "run").speed == 3.2 and match(cs, "run").speed_unit == "m/s"
    assert match(cs, "Jog").speed == 1.9 and match(cs, "Jog").speed_unit == "H/s"
    assert match(cs, "Idle") is None and match(cs, None) is None
    # the first pattern written wins
    assert match(parse({"*": {"loop": False}, "Walk": {"loop": True}}), "Walk").loop is False


@pytest.mark.parametrize(
    "text, words",
    [
        ('"Walk" = {loop = 1}', "loop: expected true or false"),
        ('"Walk" = {speed = "fast"}', "speed: expected m/s"),
        ('"Walk" = {speed = -1.0}', "speed: expected a number of m/s > 0"),
        ('"Walk" = {loops = true}', "unknown key 'loops'"),
        ('"Walk" = true', "expected a table"),
    ],
)
def test_bad_contracts_are_usage_errors(tmp_path, text, words):
    cfg = _config(tmp_path, "[tool.skelcli.clips]\n" + text + "\n")
    for cmd in (["check", str(FOX)], ["motion", str(FOX)]):
        r = CliRunner().invoke(cli, [*cmd, "--config", str(cfg)])
        assert r.exit_code == 2 and words in r.output and "clips" in r.output, r.output


def test_motion_shows_the_contract_that_matched(tmp_path):
    cfg = _config(
        tmp_path,
        '[tool.skelcli.clips]\n"WALK" = {loop = true, in-place = true}\n"r*" = {speed = "1.9H"}\n',
    )
    r = CliRunner().invoke(cli, ["motion", str(FOX), "--config", str(cfg), "--json", "--fps", "30"])
    doc = json.loads(r.output)
    got = {c["name"]: c["contract"] for c in doc["clips"]}
    assert got == {
        "Survey": None,
        "Walk": {"pattern": "WALK", "loop": True, "in-place": True},
        "Run": {"pattern": "r*", "speed": "1.9H"},
    }
    text = CliRunner().invoke(cli, ["motion", str(FOX), "--config", str(cfg), "--fps", "30"]).output
    assert "contract 'WALK': loop = true, in-place = true" in text and "no contract" in text


# ------------------------------------------------------------------ planted defects
LOOP_IN_PLACE = '[tool.skelcli.clips]\n"Walk" = {loop = true, in-place = true}\n'


def test_clean_in_place_loop_passes_its_contract(tmp_path):
    assert motion_findings(FOX, _config(tmp_path, LOOP_IN_PLACE)) == []


def test_seam_ramp_is_a_loop_seam(tmp_path):
    pl = Planted(FOX)
    node = pl.node("b_Spine02_03")
    _, t, acc = pl.channel(1, node, "rotation")
    ramp = np.linspace(0, 1, 5)[1:]
    # turn the last four keys progressively (6° at the last) about the spine's local x
    for k, u in zip(range(len(t) - 4, len(t)), ramp):
        a = np.radians(6.0) * u
        qx = np.array([np.sin(a / 2), 0, 0, np.cos(a / 2)])
        x1, y1, z1, w1 = t[k]
        x2, y2, z2, w2 = qx
        t[k] = [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    pl.write_values(acc, t)
    out = pl.save(tmp_path / "seam.gltf")
    found = check(out, _config(tmp_path, LOOP_IN_PLACE))
    seam = [f for f in found if f["code"] == "SK801"]
    assert [(f["pointer"], f["severity"]) for f in seam] == [("/animations/1", "warning")]
    assert "closing key" not in seam[0]["message"] and seam[0]["magnitude"] > 1e-3


def test_missing_closing_key_is_named(tmp_path):
    found = check(
        SOLDIER,
        _config(tmp_path, '[tool.skelcli.clips]\n"walk" = {loop = true}\n"Idle" = {loop = true}\n'),
    )
    seam = [f for f in found if f["code"] == "SK801"]
    assert [f["pointer"] for f in seam] == ["/animations/3"]  # the Walk; the Idle loops
    assert "add a closing key equal to the first at t=1.042s" in seam[0]["message"]


def test_hips_drift_on_an_in_place_clip(tmp_path):
    rep = motion_report(skelcli.load(FOX), fps=30, animations=["Walk"])
    H, span = rep.height, rep.clips[0].duration
    out = tmp_path / "drift.gltf"
    _shift_hips(FOX, out, 1, "b_Hip_01", lambda t: np.outer(t / span, [0.1 * H, 0, 0]))
    found = motion_findings(out, _config(tmp_path, LOOP_IN_PLACE))
    assert ("SK802", "warning", "/animations/1") in found
    # the drift also opens the seam by the travel's vertical part only: no seam finding
    assert not [f for f in found if f[0] == "SK801"]


def test_hips_through_the_floor_by_default(tmp_path):
    assert motion_findings(SOLDIER) == []
    rep = motion_report(skelcli.load(SOLDIER), fps=30, animations=["Idle"])
    out = tmp_path / "sunk.gltf"
    _shift_hips(
        SOLDIER,
        out,
        0,
        "mixamorig:Hips",
        lambda t: np.outer(np.ones_like(t), [0, -0.08 * rep.height, 0]),
    )
    found = check(out)
    sunk = [f for f in found if f["code"] == "SK805"]
    assert {(f["pointer"], f["severity"]) for f in sunk} == {("/animations/0", "warning")}
    assert len(sunk) == 2 and {
        "left foot" in f["message"] or "right foot" in f["message"] for f in sunk
    } == {True}
    assert all(0.07 < f["magnitude"] < 0.09 for f in sunk)


def test_a_stretched_shin_by_default(tmp_path):
    pl = Planted(SOLDIER)
    _, t, acc = pl.channel(3, pl.node("mixamorig:LeftFoot"), "translation")
    pl.write_values(acc, t * 1.1)
    found = motion_findings(pl.save(tmp_path / "shin.gltf"))
    assert ("SK806", "info", "/animations/3") in found
    # the longer leg also pushes its own foot through the floor, and nothing else
    assert set(found) <= {("SK806", "info", "/animations/3"), ("SK805", "warning", "/animations/3")}


def test_root_motion_walk_planted_passes_half_travel_slides(tmp_path):
    cfg = _config(tmp_path, '[tool.skelcli.clips]\n"Walk" = {in-place = false}\n')
    planted, _ = _planted_walk(tmp_path, 1.0)
    half, _ = _planted_walk(tmp_path, 0.5)
    assert motion_findings(planted, cfg) == []
    slid = motion_findings(half, cfg)
    assert slid and set(slid) == {("SK803", "warning", "/animations/3")}


def test_root_speed_against_its_contract(tmp_path):
    planted, speed = _planted_walk(tmp_path, 1.0)
    ok = _config(tmp_path, f'[tool.skelcli.clips]\n"Walk" = {{speed = "{speed:.4f}H"}}\n')
    assert motion_findings(planted, ok) == []
    fast = tmp_path / "fast.toml"
    fast.write_text(f'[tool.skelcli.clips]\n"Walk" = {{speed = "{1.3 * speed:.4f}H"}}\n')
    found = check(planted, fast)
    sp = [f for f in found if f["code"] == "SK804"]
    assert [f["pointer"] for f in sp] == ["/animations/3"] and "(-23%)" in sp[0]["message"]
    # metres per second where the file is in metres
    H = motion_report(skelcli.load(planted), animations=["Walk"]).height
    metres = tmp_path / "m.toml"
    metres.write_text(f'[tool.skelcli.clips]\n"Walk" = {{speed = {speed * H:.5f}}}\n')
    assert motion_findings(planted, metres) == []


# ------------------------------------------------------------------ real clean clips
def test_real_clean_clips_raise_no_motion_warning():
    files = [FOX, SOLDIER, FIXTURES / "models" / "CesiumMan" / "CesiumMan.gltf"]
    for d in ("production", "models", "vrm"):
        root = SHARED / "corpus" / d
        if root.exists():
            files += sorted(
                p for p in root.rglob("*") if p.suffix.lower() in (".gltf", ".glb", ".vrm", ".vrma")
            )
    for f in files:
        loud = [x for x in motion_findings(f) if x[1] != "info"]
        assert loud == [], (f, loud)


def test_motion_thresholds_follow_the_configuration_not_tolerance(tmp_path):
    pl = Planted(SOLDIER)
    _, t, acc = pl.channel(3, pl.node("mixamorig:LeftFoot"), "translation")
    pl.write_values(acc, t * 1.1)
    shin = pl.save(tmp_path / "shin.gltf")
    # --tolerance is the float-noise number: it leaves the motion thresholds (H, degrees) alone
    r = CliRunner().invoke(
        cli, ["check", str(SOLDIER), "--tolerance", "1e-4", "--format", "json", "--no-cache"]
    )
    assert not [
        f for f in json.loads(r.output)["files"][0]["findings"] if f["code"].startswith("SK8")
    ]
    # a rule's own threshold in the configuration moves it: 10 % stretch is under 0.15
    loose = _config(tmp_path, "[tool.skelcli]\nthresholds = {SK806 = 0.15, SK805 = 0.5}\n")
    assert motion_findings(shin, loose) == []
    tight = tmp_path / "tight.toml"
    tight.write_text("[tool.skelcli]\nthresholds = {SK806 = 0.05}\n")
    assert ("SK806", "info", "/animations/3") in motion_findings(shin, tight)
