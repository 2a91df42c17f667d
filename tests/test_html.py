"""check --format html: structure of the page, and a real headless browser drawing it."""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import zlib
from html.parser import HTMLParser

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CORPUS, SHARED, need_shared
from gltfgen import rig, write_gltf

from skelcli.cli import cli

PRODUCTION = SHARED / "corpus" / "production"


class Page(HTMLParser):
    """Counts of the elements a reader relies on, and everything that could reach out."""

    def __init__(self):
        super().__init__()
        self.stack, self.tags, self.external, self.sections = [], {}, [], []
        self.cells: list[list[str]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags[tag] = self.tags.get(tag, 0) + 1
        if tag in ("script", "link", "img", "iframe", "object", "embed"):
            self.external.append(tag)
        for k in ("src", "href"):
            if a.get(k) and not a[k].startswith("#"):
                self.external.append(a[k])
        if tag == "section":
            self.sections.append({"svgs": 0, "rows": 0, "id": a.get("id")})
        if tag == "svg" and self.sections:
            self.sections[-1]["svgs"] += 1
        if tag == "tr" and self.sections:
            self.sections[-1]["rows"] += 1
            self.cells.append([])
        if tag not in ("meta", "br", "circle", "line", "rect", "path"):
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag in ("meta", "br", "circle", "line", "rect", "path"):
            return
        assert self.stack and self.stack[-1] == tag, (self.stack[-3:], tag)  # well nested
        self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)
        if (
            self.stack
            and self.stack[-1] in ("td", "code")
            and self.cells
            and "svg" not in self.stack
        ):
            self.cells[-1].append(data)


def report(tmp_path, *paths, args=()) -> tuple[str, int]:
    out = tmp_path / "report.html"
    r = CliRunner().invoke(
        cli, ["check", *map(str, paths), "--format", "html", "-o", str(out), *args]
    )
    assert r.exit_code in (0, 1), r.output
    return out.read_text(encoding="utf-8"), r.exit_code


def mirrored_rig(tmp_path):
    doc, _ = rig(3, animated=False)
    doc["nodes"][2]["scale"] = [-1.0, 1.0, 1.0]  # SK205 on joint1
    return write_gltf(tmp_path / "mirror.gltf", doc)


def test_page_structure(tmp_path):
    bad = mirrored_rig(tmp_path)
    clean_doc, _ = rig(2, animated=False)
    for k in range(2):
        clean_doc["nodes"][1 + k]["translation"] = [0.0, float(k), 0.0]
    broken = tmp_path / "broken.gltf"
    broken.write_text("{not json")
    text, _code = report(tmp_path, bad, broken)
    p = Page()
    p.feed(text)
    p.close()
    assert not p.stack and not p.external  # closed, nothing fetched
    assert text.startswith("<!DOCTYPE html>")
    assert [s["id"] for s in p.sections] == ["file0", "file1"]
    js = CliRunner().invoke(cli, ["check", str(bad), str(broken), "--format", "json"]).output
    files = json.loads(js)["files"]
    # one picture for the rig (one skin), none for the unreadable file; one table row per finding
    assert [f["file"] for f in files] == [str(broken), str(bad)]  # sorted, as the page lists them
    assert [s["svgs"] for s in p.sections] == [0, 1]
    assert [s["rows"] for s in p.sections] == [1 + len(f["findings"]) for f in files]
    assert "no picture" in text and "SK000" in text
    summary = json.loads(js)["summary"]
    assert f'<td class="error">{summary["errors"]}</td>' in text
    assert f'<td class="warning">{summary["warnings"]}</td>' in text
    # the SK205 row names the joint, and the picture circles it
    row = next(c for c in p.cells if c and c[0] == "SK205")
    assert "joint1" in "".join(row) and "/nodes/2/scale" in row
    svg = text[text.index("<svg") : text.index("</svg>")]
    assert 'class="flag"' in svg and "SK205 local-mirror" in svg


def test_html_is_never_written_over_an_input(tmp_path):
    bad = mirrored_rig(tmp_path)
    before = bad.read_bytes()
    r = CliRunner().invoke(cli, ["check", str(bad), "--format", "html", "-o", str(bad)])
    assert r.exit_code == 2 and bad.read_bytes() == before


def test_every_real_model_in_one_report(tmp_path):
    need_shared()
    models = sorted(CORPUS.glob("*/*.gltf")) + sorted(PRODUCTION.glob("*/*.glb"))
    text, _ = report(tmp_path, *models)
    p = Page()
    p.feed(text)
    assert len(p.sections) == len(models)
    assert all(s["svgs"] >= 1 for s in p.sections) and "no picture" not in text


# ------------------------------------------------------------------ a real browser
def browser() -> str | None:
    for name in (
        os.environ.get("SKELCLI_BROWSER"),
        "chromium",
        "chromium-browser",
        "google-chrome",
    ):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def read_png(path) -> np.ndarray:
    """(H, W, C) uint8 from an 8-bit, non-interlaced RGB/RGBA PNG (what Chromium writes)."""
    raw = path.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w = 8, b"", None
    while pos < len(raw):
        n, kind = struct.unpack_from(">I4s", raw, pos)
        body = raw[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0
            ch = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    data = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + w * ch)
    out = np.zeros((h, w * ch), dtype=np.int32)
    for y in range(h):  # undo the per-row filters (PNG spec §9)
        f, row = data[y, 0], data[y, 1:].astype(np.int32)
        prev = out[y - 1] if y else np.zeros(w * ch, dtype=np.int32)
        if f == 0:
            out[y] = row
        elif f == 2:
            out[y] = (row + prev) % 256
        else:
            cur = np.zeros(w * ch, dtype=np.int32)
            for x in range(w * ch):
                a = cur[x - ch] if x >= ch else 0
                b, c = prev[x], prev[x - ch] if x >= ch else 0
                if f == 1:
                    pred = a
                elif f == 3:
                    pred = (a + b) // 2
                else:
                    pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                    pred = a if pa <= pb and pa <= pc else b if pb <= pc else c
                cur[x] = (row[x] + pred) % 256
            out[y] = cur
    return out.reshape(h, w, ch)[..., :3].astype(np.uint8)


def hue(img: np.ndarray, kind: str) -> np.ndarray:
    """Pixels of one hue; thin lines are anti-aliased against white, so no exact colours."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return {
        "green": (g - r > 40) & (g - b > 40),
        "red": (r - g > 60) & (r - b > 60) & (g < 200),
        "purple": (r - g > 40) & (b - g > 40),
        "orange": (r > 200) & (g > 90) & (g < 200) & (b < 110),
        "dark": (r < 100) & (g < 100) & (b < 100),
    }[kind]


def test_a_headless_browser_draws_the_pictures_and_the_table(tmp_path):
    exe = browser()
    if exe is None:
        pytest.skip(
            "no headless browser (Debian: apt-get install chromium; or set SKELCLI_BROWSER)"
        )
    doc, _ = rig(6, animated=False)
    for k in range(6):  # a zigzag, so the picture spans both axes
        doc["nodes"][1 + k]["translation"] = [0.6 if k % 2 else -0.6, 1.0, 0.0]
    doc["nodes"][3]["scale"] = [-1.0, 1.0, 1.0]
    path = write_gltf(tmp_path / "zig.gltf", doc)
    _page, _ = report(tmp_path, path)
    shot = tmp_path / "shot.png"
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--no-first-run",
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--screenshot={shot}",
        "--window-size=900,1400",
        (tmp_path / "report.html").as_uri(),
    ]
    try:
        subprocess.run(cmd, capture_output=True, timeout=90, check=False)
    except subprocess.TimeoutExpired:
        pytest.skip(f"{exe} did not finish in 90 s")
    if not shot.exists():
        pytest.skip(f"{exe} wrote no screenshot")
    img = read_png(shot)
    assert img.shape[0] > 400 and img.shape[1] > 400
    # only the SVG uses these colours: bones/joints are dark on white, axes red/green/blue,
    # the bind pose purple, the flag orange/red ring
    assert hue(img, "green").sum() > 100, "no green y axes: the picture did not render"
    assert hue(img, "red").sum() > 100, "no red x axes"
    assert hue(img, "purple").sum() > 50, "no purple bind pose"
    assert hue(img, "orange").sum() > 10, "no flagged joint ring"
    ys, xs = np.nonzero(hue(img, "green"))
    box = img[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    assert hue(box, "dark").sum() > 100  # bones and joint dots inside the picture area
    header = np.abs(img.astype(int) - 240).max(-1) == 0
    assert header.sum() > 2000, "no table header cells"  # the findings/summary <th> background
