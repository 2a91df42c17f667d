"""`skelcli motion --plot` (rasterised with resvg, pixels where the curves must be) and `--html`
(a self-contained clip player, driven in a headless Chromium: it loads, plays, and the scrubber
moves the skeleton to the precomputed positions); the player in `check --format html`."""

from __future__ import annotations

import json
import re
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from click.testing import CliRunner
from test_html import Page, browser, hue, read_png
from test_motion_report import FOX, SOLDIER

import skelcli
from skelcli.cli import cli
from skelcli.commands.motion.player import player_data
from skelcli.commands.motion.plot import motion_svg
from skelcli.commands.motion.report import motion_report


def _chart(svg: str, clip: int, name: str) -> dict:
    """The fit of one chart of one clip, from its data attributes."""
    row = svg.split(f'<g class="clip" data-index="{clip}">', 1)[1]
    m = re.search(rf'<g class="chart" data-name="{name}" ([^>]*)>', row)
    return {k: float(v) for k, v in re.findall(r'data-(\w+)="([^"]+)"', m.group(1))}


def _px(ch: dict, t, v):
    x = ch["x0"] + (t - ch["t0"]) / (ch["t1"] - ch["t0"]) * (ch["x1"] - ch["x0"])
    v = min(max(v, ch["lo"]), ch["hi"])
    y = ch["bottom"] - (v - ch["lo"]) / (ch["hi"] - ch["lo"]) * (ch["bottom"] - ch["top"])
    return x, y


def _near(mask: np.ndarray, x: float, y: float, r: int = 2) -> bool:
    xi, yi = round(float(x)), round(float(y))
    return bool(mask[max(0, yi - r) : yi + r + 1, max(0, xi - r) : xi + r + 1].any())


BLUE = lambda img: (img[..., 2].astype(int) - img[..., 0] > 60) & (img[..., 2] > 120)  # noqa: E731


def test_plot_draws_the_curves_bars_and_path_where_the_numbers_are(tmp_path):
    resvg = pytest.importorskip(
        "resvg_py", reason="resvg-py (pip install resvg-py) rasterises the SVG"
    )
    rep = motion_report(skelcli.load(SOLDIER), fps=30, animations=["Walk"])
    svg = motion_svg(rep)
    ET.fromstring(svg.split("\n", 1)[1])  # valid XML
    png = tmp_path / "plot.png"
    png.write_bytes(bytes(resvg.svg_to_bytes(svg_string=svg)))
    img = read_png(png)
    c = rep.clips[0]
    h, s = _chart(svg, c.index, "height"), _chart(svg, c.index, "speed")
    blue, orange, red = BLUE(img), hue(img, "orange"), hue(img, "red")
    grey = np.abs(img.astype(int) - 160).max(-1) <= 12
    for k in range(0, len(c.times), 5):
        assert _near(blue, *_px(h, c.times[k], c.feet["left"].height[k])), k
        assert _near(orange, *_px(h, c.times[k], c.feet["right"].height[k])), k
    mid = (c.times[1:] + c.times[:-1]) / 2
    for k in range(0, len(mid), 5):
        assert _near(blue, *_px(s, mid[k], c.feet["left"].speed[k])), k
    # the bars: red where the left foot skates, grey where in contact only, neither elsewhere
    bars = re.search(r'<g class="bars" data-side="left" data-top="([0-9.]+)"', svg)
    y = float(bars.group(1)) + 3.5
    f = c.feet["left"]
    for k in range(len(mid)):
        x = _px(h, mid[k], 0)[0]
        xi, yi = round(float(x)), round(float(y))
        if f.skating[k]:
            assert red[yi, xi], k
        elif f.in_contact[k]:
            assert grey[yi, xi], k
        else:
            assert not red[yi, xi] and not grey[yi, xi], k
    # the hips path: its start dot where the fit puts the first position
    m = re.search(r'<g class="path" data-scale="([^"]+)" data-ox="([^"]+)" data-oy="([^"]+)"', svg)
    scale, ox, oy = map(float, m.groups())
    green = hue(img, "green")
    for k in range(0, len(c.path), 7):
        assert _near(green, ox + scale * c.path[k, 0], oy + scale * c.path[k, 1]), k


def test_plot_command_is_deterministic_and_writes_only_the_picture(tmp_path):
    out = tmp_path / "fox.svg"
    args = ["motion", str(FOX), "--fps", "20", "--plot", str(out)]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0 and r.output == "", r.output
    first = out.read_bytes()
    CliRunner().invoke(cli, args)
    assert out.read_bytes() == first
    assert first.count(b'<g class="clip"') == 3


# ------------------------------------------------------------------ the player
def _page(tmp_path, model=SOLDIER, *args) -> tuple[str, object]:
    out = tmp_path / "play.html"
    r = CliRunner().invoke(cli, ["motion", str(model), "--html", str(out), *args])
    assert r.exit_code == 0, r.output
    return out.read_text(encoding="utf-8"), out


def test_player_page_is_self_contained(tmp_path):
    text, _ = _page(tmp_path, SOLDIER, "-a", "Walk", "-a", "Run")
    p = Page()
    p.feed(text)
    assert [e for e in p.external if e != "script"] == []  # inline scripts only: no src, no href
    assert not re.search(r"<script[^>]+src=", text) and "http://" not in text.replace(
        "http://www.w3.org/2000/svg", ""
    )
    data = json.loads(re.search(r'class="motion-data">(.*?)</script>', text, re.S).group(1))
    assert [c["title"] for c in data["clips"]] == ["animation 3 'Walk'", "animation 1 'Run'"]
    rep = motion_report(skelcli.load(SOLDIER), animations=["Walk"], keep_positions=True)
    want = player_data(rep)["clips"][0]
    assert data["clips"][0]["pos"] == want["pos"] and data["clips"][0]["numbers"]["seam"]
    assert "skate" in data["clips"][0]["text"]


def _dom(exe, page, tmp_path, fragment: str, budget: int = 2000) -> str:
    """The DOM after ``budget`` ms of virtual time (the clock the page's timers read)."""
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--virtual-time-budget={budget}",
        "--dump-dom",
        page.as_uri() + "#" + fragment,
    ]
    try:
        r = subprocess.run(cmd, capture_output=True, timeout=90, check=False, text=True)
    except subprocess.TimeoutExpired:
        pytest.skip(f"{exe} did not finish in 90 s")
    if "motion-player" not in r.stdout:
        pytest.skip(f"{exe} printed no page: {r.stderr[-300:]}")
    return r.stdout


def _joints(dom: str) -> np.ndarray:
    svg = dom[dom.index("<svg") : dom.index("</svg>")]
    return np.array(
        [
            [float(a), float(b)]
            for a, b in re.findall(r'<circle[^>]*cx="([-0-9.]+)" cy="([-0-9.]+)"', svg)
        ]
    )


def test_a_headless_browser_plays_and_scrubs_the_skeleton(tmp_path):
    exe = browser()
    if exe is None:
        pytest.skip(
            "no headless browser (Debian: apt-get install chromium; or set SKELCLI_BROWSER)"
        )
    text, page = _page(tmp_path, SOLDIER, "-a", "Walk")
    data = json.loads(re.search(r'class="motion-data">(.*?)</script>', text, re.S).group(1))
    clip = data["clips"][0]
    pos = np.array(clip["pos"]).reshape(len(clip["pos"]), -1, 3)
    # the front view's fit, as the page makes it: 90 % of the 420-pixel square, centred
    lo, hi = pos[..., :2].reshape(-1, 2).min(0), pos[..., :2].reshape(-1, 2).max(0)
    scale = 0.9 * 420 / max((hi - lo).max(), 1e-9)
    ox, oy = 210 - scale * (lo[0] + hi[0]) / 2, 210 + scale * (lo[1] + hi[1]) / 2

    def expected(f):
        return np.stack([ox + scale * pos[f, :, 0], oy - scale * pos[f, :, 1]], axis=1)

    start = _dom(exe, page, tmp_path, "frame=0")
    assert 'data-frame="0"' in start
    np.testing.assert_allclose(_joints(start), expected(0), atol=0.01)
    scrubbed = _dom(exe, page, tmp_path, "scrub=20")
    assert 'data-frame="20"' in scrubbed and "frame 20)" in scrubbed
    np.testing.assert_allclose(_joints(scrubbed), expected(20), atol=0.01)
    assert np.abs(_joints(scrubbed) - _joints(start)).max() > 5  # the skeleton moved
    # the feet are marked as the numbers say at that frame step
    left = next(f for f in clip["feet"] if f["side"] == "left")
    cls = re.findall(r'<circle[^>]*class="([^"]+)"', scrubbed[scrubbed.index("<svg") :])
    mark = "foot skate" if left["skate"][20] else "foot contact" if left["contact"][20] else "foot"
    assert all(cls[k] == mark for k in left["joints"])
    # 0.4 s of play: well inside the 1 s loop (2 s would come round to about frame 0 again)
    played = _dom(exe, page, tmp_path, "play", budget=400)
    frame = int(re.search(r'data-frame="(\d+)"', played).group(1))
    assert frame > 0 and "pause" in played  # it played on, and the button offers to pause


def test_check_html_report_embeds_the_player_for_files_with_clips(tmp_path):
    out = tmp_path / "report.html"
    simple = FOX.parent.parent / "SimpleSkin" / "SimpleSkin.gltf"
    fixtures_rig = FOX.parent.parent.parent / "lint" / "clean.gltf"
    r = CliRunner().invoke(
        cli, ["check", str(FOX), str(fixtures_rig), "--format", "html", "-o", str(out)]
    )
    assert r.exit_code in (0, 1), r.output
    text = out.read_text(encoding="utf-8")
    sections = text.split('<section class="file"')[1:]
    with_clips = {s.split("<h2>")[1].split("</h2>")[0]: "motion-player" in s for s in sections}
    has = {k.rsplit("/", 1)[-1]: v for k, v in with_clips.items()}
    assert has["Fox.gltf"] is True
    assert has["clean.gltf"] is (bool(skelcli.load(fixtures_rig).clips))
    assert text.count("<script>") == 1  # the player's code, once
    fox = next(s for s in sections if "Fox.gltf</h2>" in s)
    data = json.loads(re.search(r'class="motion-data">(.*?)</script>', fox, re.S).group(1))
    assert [c["title"] for c in data["clips"]] == [
        "animation 0 'Survey'",
        "animation 1 'Walk'",
        "animation 2 'Run'",
    ]
    assert simple.exists()
