"""skelcli check on clean assets: thresholds that know float32 (just below silent, just above
reported), sizes (displacement, magnitude) against hand-computed values, severity by size,
hemisphere flips by interpolation, one finding per joint/skin for repeats, and the production
corpus free of warnings except its real defects."""

from __future__ import annotations

import importlib.util
import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, SHARED

from skelcli.commands.check.findings import Finding, Options
from skelcli.commands.check.formats import FileResult, render
from skelcli.commands.check.lint import lint_file
from skelcli.rules import BY_CODE, FLOOR, RULES, VISIBLE

_spec = importlib.util.spec_from_file_location(
    "lint_build", REPO / "fixtures" / "lint" / "build.py"
)
B = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(B)
PRODUCTION = SHARED / "corpus" / "production"


def lint(tmp_path: Path, fn, name: str = "rig", opts: Options | None = None) -> list[Finding]:
    r = B.Rig()
    fn(r)
    p = tmp_path / f"{name}.gltf"
    p.write_text(json.dumps(r.finish()))
    return lint_file(str(p), opts)


def of(found: list[Finding], code: str) -> list[Finding]:
    return [f for f in found if f.code == code]


def flip_quat(d: float) -> list[float]:
    """A unit quaternion whose dot product with the identity is ``-d``."""
    return [0.0, 0.0, math.sqrt(1 - d * d), -d]


def shear_scale(c: float) -> float:
    """The axis scale ``a`` for which diag(1, a, 1)·Rz(45°) has |cos| = c between its columns:
    cos = (a² − 1) / (a² + 1)."""
    return math.sqrt((1 + c) / (1 - c))


def _ibm(fn):
    def override(m):
        m = m.copy()
        fn(m)
        return m, {}

    return override


def _set(obj, key, value):
    obj[key] = value


# code -> mutation of the clean rig by a deviation ``v`` measured in the rule's own unit
PINS = {
    "SK202": lambda r, v: B.add_node(r, name="m", matrix=_matrix(col1=[v, 1.0, 0.0])),
    "SK203": lambda r, v: B.add_node(r, name="scaled", scale=[1.0 + v, 1.0, 1.0]),
    "SK204": lambda r, v: (
        _set(r.json["nodes"][2], "scale", [1.0 + v, 1.0, 1.0]),
        _set(r.json["nodes"][3], "rotation", B.qz(30)),
    ),
    "SK206": lambda r, v: B.add_node(r, name="q", rotation=[0.0, 0.0, 0.0, 1.0 + v]),
    "SK207": lambda r, v: B.add_node(r, name="p", matrix=_matrix(row3=v)),
    "SK211": lambda r, v: (
        B.insert_above(r, 3, name="stretch", scale=[1.0, shear_scale(v), 1.0]),
        _set(r.json["nodes"][3], "rotation", B.qz(45)),
    ),
    "SK213": lambda r, v: (
        B.insert_above(r, 3, name="stretch", scale=[1.0, shear_scale(v), 1.0]),
        B.anim(r, [([0.0, 1.0], [B.qz(0), B.qz(45)], "VEC4", "LINEAR")], [(0, 3, "rotation")]),
    ),
    "SK301": lambda r, v: setattr(r, "ibm_override", _ibm(lambda m: m[1].__setitem__((3, 0), v))),
    "SK304": lambda r, v: setattr(r, "ibm_override", _ibm(lambda m: m[2].__setitem__((0, 1), v))),
    # the rig's size is 2 (the tip joint at y = 2): an offset of v x 2
    "SK305": lambda r, v: setattr(
        r, "ibm_override", _ibm(lambda m: m[2].__setitem__((0, 3), 2.0 * v))
    ),
    "SK401": lambda r, v: _set(r.json["nodes"][0], "translation", [v, 0.0, 0.0]),
    "SK402": lambda r, v: B.insert_above(r, 0, name="holder", translation=[0.0, 0.0, v]),
    # per weight summed (float32 sum, the validator's test): three weights, three times v
    "SK503": lambda r, v: r.weights.__setitem__(2, [0.5, 0.25, 0.25 + 3 * v, 0.0]),
    "SK601": lambda r, v: setattr(r, "anim_rot", [B.qz(0), [0.0, 0.0, 0.0, 1.0 + v], B.qz(40)]),
    "SK608": lambda r, v: setattr(r, "anim_rot", [B.qz(0), flip_quat(v), B.qz(40)]),
    "SK610": lambda r, v: B.anim(
        r,
        [([0.0, 1.0], _cubic([B.qz(0), flip_quat(v)]), "VEC4", "CUBICSPLINE")],
        [(0, 2, "rotation")],
    ),
}
# SK315 reports at or below its threshold: a joint (size 1 + d) at distance d from its parent
BELOW_REPORTS = {
    "SK315": lambda r, v: _set(r.json["nodes"][3], "translation", [0.0, v * (1.0 + v), 0.0])
}


def _matrix(col1=None, row3=0.0) -> list[float]:
    m = np.eye(4)
    if col1 is not None:
        m[:3, 1] = col1
    m[3, 2] = row3
    return m.T.reshape(-1).tolist()  # column-major


def _cubic(values: list) -> list:
    zero = [0.0, 0.0, 0.0, 0.0]
    return [x for v in values for x in (zero, v, zero)]


NOISE_RULES = [
    r for r in RULES if r.limit is not None and not r.code.startswith(("SK7", "SK8"))
]  # SK7xx: poses; SK8xx: motion (tests/test_motion_rules.py)


def test_every_threshold_rule_is_pinned():
    assert {r.code for r in NOISE_RULES} == set(PINS) | set(BELOW_REPORTS)


def test_thresholds_are_stated_in_the_registry():
    for r in NOISE_RULES:
        if r.limit is not None:
            assert r.threshold, r.code
            mant, exp = f"{r.limit:.0e}".split("e")
            assert f"{mant}e{int(exp)}" in r.threshold, (r.code, r.threshold)


@pytest.mark.parametrize("code", sorted(PINS))
def test_just_below_the_threshold_is_silent_just_above_reported(tmp_path, code):
    """Sized rules: the threshold set to its own default (which turns the visibility floor off:
    just above the threshold, these pins move the mesh by ~2e-5 of the extent)."""
    limit = BY_CODE[code].limit
    opts = Options(thresholds={code: limit}) if BY_CODE[code].sized else None
    below = lint(tmp_path, lambda r: PINS[code](r, 0.9 * limit), "below", opts)
    above = lint(tmp_path, lambda r: PINS[code](r, 1.1 * limit), "above", opts)
    assert not of(below, code), below
    assert of(above, code), above


def test_zero_length_bone_threshold(tmp_path):
    limit = BY_CODE["SK315"].limit
    assert of(lint(tmp_path, lambda r: BELOW_REPORTS["SK315"](r, 0.9 * limit), "a"), "SK315")
    assert not of(lint(tmp_path, lambda r: BELOW_REPORTS["SK315"](r, 1.1 * limit), "b"), "SK315")


def test_tolerance_overrides_every_threshold(tmp_path):
    fn = lambda r: PINS["SK204"](r, 5e-5)  # noqa: E731
    assert not of(lint(tmp_path, fn), "SK204")
    assert of(lint(tmp_path, fn, opts=Options(tolerance=1e-5)), "SK204")
    assert not of(
        lint(tmp_path, lambda r: PINS["SK304"](r, 5e-4), opts=Options(tolerance=1e-3)), "SK304"
    )


def test_rules_command_shows_thresholds():
    from click.testing import CliRunner

    from skelcli.cli import cli

    text = CliRunner().invoke(cli, ["rules"]).output
    line = next(ln for ln in text.splitlines() if ln.startswith("SK211"))
    assert line.endswith(BY_CODE["SK211"].threshold)
    rows = json.loads(CliRunner().invoke(cli, ["rules", "--format", "json"]).output)
    sk304 = next(r for r in rows if r["code"] == "SK304")
    assert (
        sk304["limit"] == 1e-4 and sk304["threshold"].startswith("shear > 1e-4") and sk304["sized"]
    )
    md = CliRunner().invoke(cli, ["rules", "--format", "markdown"]).output
    assert "| Threshold |" in md.splitlines()[0]


# ------------------------------------------------------------------ sizes
def test_scale_size_by_hand():
    """SK204.gltf: mid (at y = 1) scaled [1, 2, 1]. Against the nearest similarity (mean scale
    4/3) E = diag(-1/3, 2/3, -1/3); the vertex (1, 0, 0) sits at (1, -1/2, 0) in mid's frame and
    weighs 0.5 on mid's subtree: 0.5 · |(-1/3, -1/3, 0)| = √2/6. Joints at y = 0, 1, 3: extent 3."""
    (f,) = of(lint_file(str(REPO / "fixtures" / "lint" / "SK204.gltf")), "SK204")
    assert f.magnitude == pytest.approx(math.sqrt(2) / 18, rel=1e-6)
    assert "moves the mesh by up to 0.236 units (0.079 of the skeleton's extent)" in f.message
    assert f.severity == "warning"


def test_scale_size_without_a_mesh_uses_the_children(tmp_path):
    """No mesh: tip sits at (0, 1, 0) in mid's frame, |E (0, 1, 0)| = 2/3; extent 3."""

    def fn(r):
        r.json["nodes"][2]["scale"] = [1.0, 2.0, 1.0]
        r.json["nodes"][3]["rotation"] = B.qz(30)
        r.json["scenes"][0]["nodes"] = [1]
        r.json["nodes"][0] = {"name": "empty"}

    (f,) = of(lint(tmp_path, fn), "SK204")
    assert f.magnitude == pytest.approx((2 / 3) / 3, rel=1e-6)


def test_bind_offset_size_by_hand():
    """SK305.gltf: the tip's IBM moved by 0.5 along x; every vertex weighs 0.25 on the tip, so each
    moves 0.125; extent 2."""
    (f,) = of(lint_file(str(REPO / "fixtures" / "lint" / "SK305.gltf")), "SK305")
    assert f.magnitude == pytest.approx(0.0625, rel=1e-5)
    assert "0.125 units" in f.message and f.severity == "info"


def test_ibm_shear_size_by_hand(tmp_path):
    """The tip's IBM basis column 1 = (e, 1, 0): its bind frame F = inv(IBM) has the linear part
    [[1, -e, 0], [0, 1, 0], [0, 0, 1]], singular values 1 ± e/2 (to first order) and 1, mean ~1, so
    E = F − similarity has |E| ≈ e/2. The vertices weigh 0.25 on the tip and sit at (0, -2, 0),
    (1, -2, 0), (0, -1, 0) in its frame; extent 2."""
    e = 0.02
    (f,) = of(lint(tmp_path, lambda r: PINS["SK304"](r, e)), "SK304")
    ibm = np.eye(3)
    ibm[0, 1] = np.float32(e)
    u, sv, vt = np.linalg.svd(np.linalg.inv(ibm))
    err = u @ np.diag(sv - sv.mean()) @ vt
    pts = np.array([[0.0, -2.0, 0.0], [1.0, -2.0, 0.0], [0.0, -1.0, 0.0]])
    want = 0.25 * np.linalg.norm(pts @ err.T, axis=1).max()
    assert want == pytest.approx(0.25 * 2.0 * e / 2, rel=0.2)  # |E| · |x| along the worst axis
    assert f.magnitude == pytest.approx(want / 2, rel=1e-4)


def test_severity_follows_size(tmp_path):
    """|scale ratio - 1| = 1e-3 is above the noise threshold but moves the mesh by
    0.5 · |(2x/3, x/3, 0)| ≈ 3.7e-4 units (the vertex (1, 0, 0) at (1/s, -1, 0) in mid's frame) of an
    extent of 2: info. 2 % moves it visibly: warning."""
    (small,) = of(lint(tmp_path, lambda r: PINS["SK204"](r, 1e-3), "small"), "SK204")
    assert small.severity == "info" and FLOOR <= small.magnitude < VISIBLE
    x = 1e-3
    s = 1 + x
    e = np.diag([s - (s + 2) / 3, 1 - (s + 2) / 3, 1 - (s + 2) / 3])
    assert small.magnitude == pytest.approx(
        0.5 * np.linalg.norm(e @ [1 / s, -1.0, 0.0]) / 2, rel=1e-5
    )
    (big,) = of(lint(tmp_path, lambda r: PINS["SK204"](r, 0.02), "big"), "SK204")
    assert big.severity == "warning" and big.magnitude >= VISIBLE


# the noise-sized rules; the humanoid ones (SK72x, SK73x) measure a pose, the motion ones (SK8xx)
# a clip, not noise: their thresholds are tested in tests/test_humanoid_cli.py and
# tests/test_motion_rules.py
SIZED = sorted(r.code for r in RULES if r.sized and not r.code.startswith(("SK7", "SK8")))


@pytest.mark.parametrize("code", SIZED)
def test_below_the_visibility_floor_nothing_unless_a_threshold_is_set(tmp_path, code):
    """Just above its threshold every sized pin moves the mesh by ~2e-5 of the extent (below the
    floor): not reported by default; reported when the user sets the threshold (per rule, even at
    its default, or --tolerance). Ten times the threshold moves it by 1.3e-4 to 2.5e-4: reported."""
    limit = BY_CODE[code].limit
    faint = lambda r: PINS[code](r, 1.1 * limit)  # noqa: E731
    assert not of(lint(tmp_path, faint, "faint"), code)
    (asked,) = of(lint(tmp_path, faint, "asked", Options(thresholds={code: limit})), code)
    assert asked.magnitude < FLOOR and asked.severity == "info"
    assert of(lint(tmp_path, faint, "tol", Options(tolerance=limit)), code)
    other = next(c for c in SIZED if c != code)  # another rule's threshold changes nothing here
    assert not of(lint(tmp_path, faint, "other", Options(thresholds={other: limit})), code)
    (seen,) = of(lint(tmp_path, lambda r: PINS[code](r, 10 * limit), "seen"), code)
    assert FLOOR <= seen.magnitude < VISIBLE and seen.severity == "info"


def test_floor_applies_to_every_format_and_statistics(tmp_path):
    """SK213 at 1.1e-4 shear (2e-5 of the extent): no format reports it, --statistics does not
    count it; a per-rule threshold in the configuration brings it back in all of them."""
    from click.testing import CliRunner

    from skelcli.cli import cli

    r = B.Rig()
    PINS["SK213"](r, 1.1e-4)
    p = tmp_path / "rig.gltf"
    p.write_text(json.dumps(r.finish()))
    cfg = tmp_path / "skelcli.toml"
    cfg.write_text("thresholds = {SK213 = 1e-4}\n")
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    for extra, want in (
        ([], False),
        (["--config", str(cfg)], True),
        (["--tolerance", "1e-4"], True),
    ):
        for fmt in ("text", "json", "github", "junit", "sarif", "gitlab", "html"):
            args = [
                "check",
                str(p),
                "--select",
                "SK213",
                "--fail-on",
                "info",
                "--format",
                fmt,
                "--config",
                str(empty),
                *extra,
            ]
            res = CliRunner().invoke(cli, args)
            assert ("(shear 0.00011)" in res.output) == want, (extra, fmt, res.output[:300])
            assert res.exit_code == int(want), (extra, fmt)
        stats = CliRunner().invoke(
            cli,
            [
                "check",
                str(p),
                "--statistics",
                "--select",
                "SK213",
                "--min-severity",
                "info",
                "--config",
                str(empty),
                *extra,
            ],
        )
        assert ("SK213" in stats.output) == want, (extra, stats.output)


def test_thresholds_in_the_configuration(tmp_path):
    """`thresholds` takes codes or prefixes (rules without a threshold under a prefix are left
    alone), numbers in (0, 1), and wins over `tolerance` for its rules."""
    from skelcli.commands.check.config import Settings, apply
    from skelcli.commands.check.runner import options
    from skelcli.errors import UsageError

    s = Settings()
    apply(s, {"tolerance": 1e-3, "thresholds": {"SK21": 1e-5, "SK304": 2e-4}}, "cfg")
    assert s.thresholds == {"SK211": 1e-5, "SK213": 1e-5, "SK304": 2e-4}
    assert options(s).thresholds == s.thresholds
    fn = lambda r: PINS["SK204"](r, 5e-5)  # noqa: E731  (below SK204's default, above 1e-5)
    assert of(lint(tmp_path, fn, "a", Options(thresholds={"SK204": 1e-5})), "SK204")
    assert not of(
        lint(tmp_path, fn, "b", Options(tolerance=1e-5, thresholds={"SK204": 1e-4})), "SK204"
    )
    for bad, needle in (
        ({"SK101": 1e-4}, "no rule there has a threshold"),
        ({"SK213": 2}, "(0, 1)"),
        ({"SK213": True}, "(0, 1)"),
        ({"SK9": 1e-4}, "SK9"),
        ([1e-4], "table"),
    ):
        with pytest.raises(UsageError, match=re.escape(needle)):
            apply(Settings(), {"thresholds": bad}, "cfg")


def test_a_clip_that_scales_a_leg_by_percents_is_a_warning(tmp_path):
    """The old export: a clip scales the leg (mid) non-uniformly by 3 %; the foot (tip), turned by
    1.15 degrees, shears by about 1.2e-3 in world space and its mesh deforms visibly."""

    def fn(r):
        r.json["nodes"][3]["rotation"] = B.qz(1.15)
        B.anim(
            r,
            [([0.0, 1.0], [[1.0, 1.0, 1.0], [1.03, 1.0, 1.0]], "VEC3", "LINEAR")],
            [(0, 2, "scale")],
        )

    (f,) = of(lint(tmp_path, fn), "SK213")
    shear = float(f.message.split("shear ")[1].split(")")[0])
    assert 1.1e-3 < shear < 1.3e-3
    assert f.severity == "warning" and f.magnitude >= VISIBLE


def test_magnitude_in_json_sarif_gitlab():
    f = Finding("SK204", "warning", "/nodes/2/scale", "m", None, 0.25)
    g = Finding("SK101", "error", "/nodes/1", "m", "UNRESOLVED_REFERENCE")
    res = [FileResult("a.gltf", [f, g])]
    out = {}
    for fmt in ("json", "sarif", "gitlab"):
        buf = io.StringIO()
        render(fmt, res, buf)
        out[fmt] = json.loads(buf.getvalue())
    assert [x["magnitude"] for x in out["json"]["files"][0]["findings"]] == [0.25, None]
    props = [r["properties"] for r in out["sarif"]["runs"][0]["results"]]
    assert props[0]["magnitude"] == 0.25 and "magnitude" not in props[1]
    assert out["gitlab"][0]["magnitude"] == 0.25 and "magnitude" not in out["gitlab"][1]


# ------------------------------------------------------------------ hemisphere flips
def test_cubicspline_flip_is_a_warning_linear_info_step_nothing(tmp_path):
    lint_dir = REPO / "fixtures" / "lint"
    (cubic,) = of(lint_file(str(lint_dir / "SK610.gltf")), "SK610")
    (linear,) = of(lint_file(str(lint_dir / "SK608.gltf")), "SK608")
    assert cubic.severity == "warning" and linear.severity == "info"
    step = lint(
        tmp_path,
        lambda r: B.anim(
            r, [([0.0, 1.0], [B.qz(0), flip_quat(0.9)], "VEC4", "STEP")], [(0, 2, "rotation")]
        ),
    )
    assert not of(step, "SK608") and not of(step, "SK610")


def test_cubicspline_flip_really_sweeps(tmp_path):
    """Why SK610 warns: halfway between keys q and -q' the Hermite value is near zero and the
    normalised rotation is far from both keys' rotation (slerp would stay at the 20 degrees)."""
    from skelcli.model.sampling import sample

    keys = np.array(_cubic([B.qz(0), [-x for x in B.qz(20)]]), dtype=float)
    mid = sample(np.array([0.0, 1.0]), keys, "CUBICSPLINE", np.array([0.5]), rotation=True)[0]
    # the angle to the identity of the sampled rotation: far more than the 20 degrees keyed
    assert 2 * math.degrees(math.acos(min(1.0, abs(mid[3])))) > 90


# ------------------------------------------------------------------ aggregation
def test_one_unnamed_joint_finding_per_skin(tmp_path):
    def fn(r):
        for n in (1, 2, 3):
            del r.json["nodes"][n]["name"]

    (f,) = of(lint(tmp_path, fn), "SK313")
    assert f.message.startswith("3 joints of skin 0 have no name: node 1, node 2, node 3")
    assert f.pointer == "/nodes/1"


def test_one_flip_finding_per_joint_over_clips_and_keys(tmp_path):
    def fn(r):
        t, vals = [0.0, 0.5, 1.0], [B.qz(0), flip_quat(0.5), B.qz(0)]
        worst = [B.qz(0), flip_quat(0.9), B.qz(0)]
        B.anim(r, [(t, vals, "VEC4", "LINEAR")], [(0, 2, "rotation")])
        first = r.json["animations"][0]
        B.anim(r, [(t, worst, "VEC4", "LINEAR")], [(0, 2, "rotation")])
        r.json["animations"].insert(0, first)

    (f,) = of(lint(tmp_path, fn), "SK608")
    assert f.pointer == "/animations/1/samplers/0/output"  # the worst dot (-0.9)
    assert "(dot -0.9) in animation 1 'clip' at t=0s (4 flips in 2 clips)" in f.message


def test_one_animated_shear_finding_per_joint_over_clips(tmp_path):
    """Two clips stretch the node above the (turned) tip by 10 % and 50 %: one finding, the 50 %."""

    def fn(r):
        n = B.insert_above(r, 3, name="stretch")
        r.json["nodes"][3]["rotation"] = B.qz(45)
        B.anim(
            r,
            [([0.0, 1.0], [[1.0, 1.0, 1.0], [1.0, 1.1, 1.0]], "VEC3", "LINEAR")],
            [(0, n, "scale")],
        )
        first = r.json["animations"][0]
        B.anim(
            r,
            [([0.0, 1.0], [[1.0, 1.0, 1.0], [1.0, 1.5, 1.0]], "VEC3", "LINEAR")],
            [(0, n, "scale")],
        )
        r.json["animations"].insert(0, first)

    (f,) = of(lint(tmp_path, fn), "SK213")
    assert f.pointer == "/animations/1" and "at t=1s (worst of 2 clips)" in f.message
    assert f"(shear {(1.5**2 - 1) / (1.5**2 + 1):.3g})" in f.message  # cos = (a² - 1) / (a² + 1)


def test_one_ibm_shear_finding_per_skin(tmp_path):
    def fn(r):
        r.ibm_override = _ibm(
            lambda m: [m[k].__setitem__((0, 1), 0.01 * (k + 1)) for k in range(3)]
        )

    (f,) = of(lint(tmp_path, fn), "SK304")
    assert (
        f.message.startswith("inverse bind matrix 2 (joint node 3 'tip')")
        and "(and 2 more)" in f.message
    )


def test_one_zero_length_bone_finding_per_skin(tmp_path):
    def fn(r):
        r.json["nodes"][2]["translation"] = [0.0, 0.0, 0.0]
        r.json["nodes"][3]["translation"] = [0.0, 0.0, 0.0]
        B.add_node(r, name="far", translation=[0.0, 1.0, 0.0])
        r.json["nodes"][3]["children"] = [4]
        r.json["skins"][0]["joints"].append(4)

    (f,) = of(lint(tmp_path, fn), "SK315")
    assert f.message.endswith("(and 1 more joint)") and f.pointer == "/nodes/2/translation"


# ------------------------------------------------------------------ production assets
def test_production_assets_give_only_their_real_defects():
    if not PRODUCTION.is_dir():
        pytest.skip(f"{PRODUCTION} is absent")
    files = sorted(PRODUCTION.glob("*/*.glb"))
    assert files
    loud = []
    for p in files:
        found = [f for f in lint_file(str(p)) if f.severity != "info"]
        sk402 = [f.pointer for f in found if f.code == "SK402"]
        assert len(sk402) == len(set(sk402)), (p, sk402)  # once per node
        loud += [(p.name, f.code) for f in found if f.code not in ("SK401", "SK402")]
    assert loud == []


# ------------------------------------------------------------------ the similarity measure
def test_similarity_error_properties():
    from skelcli.commands.check.magnitude import similarity_error, spread

    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=4)
        rot = B.compose(np.zeros(3), q / np.linalg.norm(q), np.ones(3))[:3, :3]
        s = rng.uniform(0.1, 10)
        assert np.abs(similarity_error(s * rot)).max() < 1e-12 * s  # a similarity: no error
        d = rng.uniform(0.5, 2.0, size=3)
        e = similarity_error(rot @ np.diag(d))  # rotating a frame rotates its error
        assert np.allclose(e, rot @ np.diag(d - d.mean()), atol=1e-12)
        assert spread(rot @ np.diag(d)) == pytest.approx(np.abs(d - d.mean()).max(), rel=1e-12)
    assert not similarity_error(np.full((3, 3), np.nan)).any()
    assert similarity_error(np.diag([1e300, 2e300, 3e300]))[2, 2] == pytest.approx(1e300)


def test_cli_tolerance_overrides(tmp_path):
    from click.testing import CliRunner

    from skelcli.cli import cli

    r = B.Rig()
    PINS["SK204"](r, 5e-5)
    p = tmp_path / "rig.gltf"
    p.write_text(json.dumps(r.finish()))
    quiet = CliRunner().invoke(cli, ["check", str(p), "--select", "SK204", "--fail-on", "info"])
    loud = CliRunner().invoke(
        cli, ["check", str(p), "--select", "SK204", "--fail-on", "info", "--tolerance", "1e-5"]
    )
    assert quiet.exit_code == 0 and "SK204" not in quiet.output
    assert loud.exit_code == 1 and "SK204 info" in loud.output


def test_quaternion_threshold_is_the_readers():
    from skelcli import rules
    from skelcli.model.transforms import UNIT_TOL

    assert rules.UNIT == UNIT_TOL == BY_CODE["SK206"].limit == BY_CODE["SK601"].limit


# ------------------------------------------------------------------ the measurement behind the thresholds
def _noise_module():
    spec = importlib.util.spec_from_file_location("noise_bench", REPO / "benchmarks" / "noise.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_float32_chains_stay_far_below_the_thresholds():
    """Generated chains of depth 8..64 composed in float32: at most ~1e-6, 1e-4 is ~100x above."""
    noise = _noise_module()
    worst: dict[str, float] = {}
    for c in noise.generated_chains(count=60):
        for k, v in noise.chain_deviation(c).items():
            worst[k] = max(worst.get(k, 0.0), v)
    assert set(worst) == {
        "world shear",
        "world |scale ratio - 1|",
        "IBM shear",
        "bind offset / size",
        "bind basis |d - I|",
    }
    assert max(worst.values()) < BY_CODE["SK211"].limit / 20, worst


def test_clean_production_noise_is_below_the_thresholds():
    """What each rule measures on the production files (clean exports) is below its threshold."""
    if not PRODUCTION.is_dir():
        pytest.skip(f"{PRODUCTION} is absent")
    from skelcli.commands.check.context import Ctx
    from skelcli.file.document import Document

    noise = _noise_module()
    for p in sorted(PRODUCTION.glob("*/*.glb")):
        for name, values in noise.rule_measures(Ctx(Document(str(p)), Options())).items():
            small = [
                v for v in values if v <= noise.INTENT
            ]  # above 1e-2: the asset's intent (a 0.3 scale)
            assert not small or max(small) < BY_CODE[name[:5]].limit / 4, (p.name, name, max(small))
