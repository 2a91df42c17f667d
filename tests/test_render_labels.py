"""Label placement of `skelcli render`, measured on real models: every label box (its text's
real advance width, read from the DejaVu Sans file the font stack names first) is clear of
every joint dot, every lint ring and every other label."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from click.testing import CliRunner
from conftest import REPO, SHARED
from crash import assert_no_crash
from fontmetrics import DEJAVU, advance_widths

from skelcli.cli import cli

SVG = "{http://www.w3.org/2000/svg}"
MODELS = [
    *sorted((REPO / "fixtures" / "models").glob("*/*.gltf")),
    REPO / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm",
    REPO / "fixtures" / "lint" / "SK724.gltf",
]
PRODUCTION = sorted((SHARED / "corpus" / "production").glob("*/*.glb"))
ASCENT, DESCENT = 0.76, 0.24  # DejaVu Sans: 'd' rises 1556/2048 em, 'g' falls 483/2048 em


@pytest.fixture(scope="module")
def widths():
    if not DEJAVU.is_file():
        pytest.skip(f"{DEJAVU} is not installed (apt-get install fonts-dejavu-core)")
    return advance_widths(DEJAVU)[0]


def marks(frame) -> tuple[list[tuple[float, float, float]], list[tuple[float, ...]]]:
    """(cx, cy, outer radius) of every joint dot and lint ring (half the ring's stroke added),
    and the box of every non-joint node's square (half its stroke added)."""
    circles, squares = [], []
    for c in frame.iter(SVG + "circle"):
        r = float(c.get("r")) + float(c.get("stroke-width", "0")) / 2
        circles.append((float(c.get("cx")), float(c.get("cy")), r))
    for q in frame.iter(SVG + "rect"):
        if q.get("stroke") == "#999999":
            x, y, w = float(q.get("x")), float(q.get("y")), float(q.get("width"))
            s = float(q.get("stroke-width")) / 2
            squares.append((x - s, y - s, x + w + s, y + w + s))
    return circles, squares


def label_boxes(frame, font: float, widths) -> list[tuple[str, tuple[float, float, float, float]]]:
    out = []
    for g in frame.iter(SVG + "g"):
        if g.get("class") != "labels":
            continue
        for t in g.iter(SVG + "text"):
            w = font * sum(widths.get(ord(c), 1.0) for c in t.text)
            x, y, anchor = float(t.get("x")), float(t.get("y")), t.get("text-anchor")
            left = x if anchor == "start" else x - w if anchor == "end" else x - w / 2
            out.append((t.text, (left, y - ASCENT * font, left + w, y + DESCENT * font)))
    return out


def circle_hits_box(c, b) -> bool:
    cx, cy, r = c
    dx = max(b[0] - cx, 0.0, cx - b[2])
    dy = max(b[1] - cy, 0.0, cy - b[3])
    return dx * dx + dy * dy < r * r


def check_picture(svg_text: str, widths) -> tuple[int, int]:
    root = ET.fromstring(svg_text)
    family = root.get("font-family")
    assert family.startswith("'DejaVu Sans', Verdana") and family.endswith(", sans-serif")
    font = float(root.get("font-size"))
    labels = rings = 0
    for frame in root.iter(SVG + "g"):
        if frame.get("class") != "frame":
            continue
        (ms, squares), boxes = marks(frame), label_boxes(frame, font, widths)
        labels += len(boxes)
        rings += sum(1 for c in frame.iter(SVG + "circle") if c.get("class") == "flag")
        for k, (text, b) in enumerate(boxes):
            for c in ms:
                assert not circle_hits_box(c, b), (text, b, c)
            for q in squares:
                assert b[2] <= q[0] or q[2] <= b[0] or b[3] <= q[1] or q[3] <= b[1], (text, q)
            for other, o in boxes[k + 1 :]:
                apart = b[2] <= o[0] or o[2] <= b[0] or b[3] <= o[1] or o[3] <= b[1]
                assert apart, (text, other)
                if not (b[3] <= o[1] or o[3] <= b[1]):  # on one line: half an em apart at least
                    assert max(o[0] - b[2], b[0] - o[2]) >= 0.5 * font - 1e-9, (text, other)
    return labels, rings


@pytest.mark.parametrize("view", ["front", "left", "iso"])
def test_labels_clear_of_rings_and_of_each_other(widths, view):
    labels = rings = 0
    for m in MODELS + PRODUCTION:
        r = CliRunner().invoke(cli, ["render", str(m), "--view", view])
        assert_no_crash(r)
        assert r.exit_code == 0, (m, r.stderr)
        n, k = check_picture(r.stdout, widths)
        labels, rings = labels + n, rings + k
    assert labels > 100 and rings > 0  # a real test: many labels, some beside rings


def test_twin_labels_of_a_side_view():
    """Left and right twins project onto one point in a side view: both are named, apart."""
    bunny = SHARED / "corpus" / "production" / "Buntective" / "buntective.glb"
    if not bunny.is_file():
        pytest.skip(f"{SHARED} is absent (the shared sample corpus is not beside this checkout)")
    r = CliRunner().invoke(cli, ["render", str(bunny), "--view", "left"])
    root = ET.fromstring(r.stdout)
    texts = {t.text: t for t in root.iter(SVG + "text")}
    left, right = texts["upperarm.l"], texts["upperarm.r"]
    (xl, yl), (xr, yr) = ((float(t.get("x")), float(t.get("y"))) for t in (left, right))
    font = float(root.get("font-size"))
    # one point: the second name goes above or below the first, not on its line
    assert abs(yl - yr) >= font, (xl, yl, xr, yr)


def test_the_font_stack_is_named_in_the_html_report(tmp_path):
    out = tmp_path / "r.html"
    CliRunner().invoke(cli, ["check", "--no-cache", str(MODELS[0]), "-f", "html", "-o", str(out)])
    assert "font-family:'DejaVu Sans', Verdana" in out.read_text()


def test_the_width_table_is_the_fonts(widths):
    from skelcli.output.svgtext import ADVANCE

    assert {c: round(widths[ord(c)], 3) for c in ADVANCE} == ADVANCE
