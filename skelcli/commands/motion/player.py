"""`skelcli motion --html`: a self-contained page that plays each clip.

The skeleton is drawn (SVG) from joint positions precomputed by the report's FK, a bone from
each joint to its nearest joint ancestor; the feet are marked grey while in contact and red
while skating; play/pause, a scrubber, speed and view (front, left, top) controls; the numbers
of `skelcli motion` beside. No network, no CDN: one inline script, the data inline as JSON.
``player_section`` is the fragment `check --format html` embeds per file (``PLAYER_JS`` once).

The page reads its URL fragment: ``#clip=K``, ``#frame=N`` (shown), ``#scrub=N`` (set through
the scrubber, as a user drags it), ``#play`` (starts playing); the drawn frame is in the SVG's
``data-frame``.
"""

from __future__ import annotations

import html
import json

import numpy as np

from .render import clip_json, clip_title, motion_text
from .report import MotionReport, parent_joints

MAX_NUMBERS = 400_000  # positions per clip kept for the page; longer clips keep every k-th frame

STYLE = """.motion-player{font-family:sans-serif;font-size:13px;display:flex;flex-wrap:wrap;gap:12px;
margin:.5em 0 1.5em}.motion-player svg{border:1px solid #ddd;background:#fff}
.motion-player .bone{stroke:#333;stroke-width:1.5}.motion-player .joint{fill:#333}
.motion-player .foot{fill:#fff;stroke:#1f77b4;stroke-width:2}.motion-player .foot.contact{fill:#a0a0a0}
.motion-player .foot.skate{fill:#d62728;stroke:#d62728}.motion-player pre{font-size:12px;margin:0;
max-width:560px;overflow:auto}.motion-player .controls{margin-bottom:6px}
.motion-player .controls>*{margin-right:6px;vertical-align:middle}"""

PLAYER_JS = r"""(function () {
  function init(box) {
    var d = JSON.parse(box.querySelector("script.motion-data").textContent);
    var ns = "http://www.w3.org/2000/svg";
    var q = function (s) { return box.querySelector(s); };
    var svg = q("svg"), pick = q("select.clip"), play = q("button.play"), scrub = q("input.scrub");
    var speed = q("select.speed"), view = q("select.view"), label = q(".time"), numbers = q("pre");
    var W = +svg.getAttribute("width"), Hh = +svg.getAttribute("height");
    var clip = null, frame = 0, playing = false, clock = 0, last = null, fit = null;
    var bones = [], joints = [];
    d.parents.forEach(function (p, j) {
      if (p >= 0) { var l = document.createElementNS(ns, "line"); l.setAttribute("class", "bone");
        svg.appendChild(l); bones.push([j, p, l]); }
    });
    d.parents.forEach(function (p, j) {
      var c = document.createElementNS(ns, "circle"); c.setAttribute("r", "2.5");
      c.setAttribute("class", "joint"); svg.appendChild(c); joints.push(c);
    });
    function project(P, k) {
      var x = P[3 * k], y = P[3 * k + 1], z = P[3 * k + 2], v = view.value;
      return v === "left" ? [z, y] : v === "top" ? [x, z] : [x, y];  // as render's views
    }
    function refit() {
      var lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
      clip.pos.forEach(function (P) {
        for (var k = 0; k < d.parents.length; k++) { var s = project(P, k);
          lo[0] = Math.min(lo[0], s[0]); lo[1] = Math.min(lo[1], s[1]);
          hi[0] = Math.max(hi[0], s[0]); hi[1] = Math.max(hi[1], s[1]); }
      });
      var span = Math.max(hi[0] - lo[0], hi[1] - lo[1], 1e-9), scale = 0.9 * Math.min(W, Hh) / span;
      fit = { scale: scale, ox: W / 2 - scale * (lo[0] + hi[0]) / 2,
              oy: Hh / 2 + (view.value === "top" ? -1 : 1) * scale * (lo[1] + hi[1]) / 2 };
    }
    function px(P, k) {
      var s = project(P, k), up = view.value === "top" ? 1 : -1;
      return [fit.ox + fit.scale * s[0], fit.oy + up * fit.scale * s[1]];
    }
    function draw(f) {
      frame = Math.max(0, Math.min(clip.pos.length - 1, f | 0));
      var P = clip.pos[frame], pts = [];
      for (var k = 0; k < d.parents.length; k++) pts.push(px(P, k));
      bones.forEach(function (b) {
        var a = pts[b[0]], c = pts[b[1]];
        b[2].setAttribute("x1", a[0].toFixed(2)); b[2].setAttribute("y1", a[1].toFixed(2));
        b[2].setAttribute("x2", c[0].toFixed(2)); b[2].setAttribute("y2", c[1].toFixed(2));
      });
      joints.forEach(function (c, k) { c.setAttribute("cx", pts[k][0].toFixed(2));
        c.setAttribute("cy", pts[k][1].toFixed(2)); c.setAttribute("class", "joint"); c.setAttribute("r", "2.5"); });
      var step = Math.min(frame, clip.pos.length - 2);
      clip.feet.forEach(function (ft) {
        var cls = "foot" + (step >= 0 && ft.skate[step] ? " skate" : step >= 0 && ft.contact[step] ? " contact" : "");
        ft.joints.forEach(function (k) { joints[k].setAttribute("class", cls); joints[k].setAttribute("r", "5"); });
      });
      svg.setAttribute("data-frame", String(frame));
      scrub.value = String(frame);
      label.textContent = "t = " + clip.times[frame].toFixed(3) + " s (frame " + frame + ")";
    }
    function choose(i) {
      clip = d.clips[i]; pick.value = String(i); scrub.max = String(clip.pos.length - 1);
      numbers.textContent = clip.text; refit(); clock = 0; draw(0);
    }
    // a timer, not requestAnimationFrame: a headless or hidden page gets no animation frames,
    // and the clock reads performance.now() either way
    function later() { setTimeout(function () { tick(performance.now()); }, 1000 / 60); }
    function tick(now) {
      if (!playing) { last = null; return; }
      if (last !== null) {
        clock += (now - last) / 1000 * +speed.value;
        var span = clip.times[clip.times.length - 1] - clip.times[0];
        if (span > 0) clock = clock % span; else clock = 0;
        var t = clip.times[0] + clock, f = 0;
        while (f + 1 < clip.times.length && clip.times[f + 1] <= t) f++;
        draw(f);
      }
      last = now; later();
    }
    function toggle(on) {
      playing = on === undefined ? !playing : on; play.textContent = playing ? "pause" : "play";
      if (playing) { clock = clip.times[frame] - clip.times[0]; later(); }
    }
    d.clips.forEach(function (c, i) { var o = document.createElement("option");
      o.value = String(i); o.textContent = c.title; pick.appendChild(o); });
    pick.addEventListener("change", function () { choose(+pick.value); });
    play.addEventListener("click", function () { toggle(); });
    scrub.addEventListener("input", function () { toggle(false); draw(+scrub.value); });
    view.addEventListener("change", function () { refit(); draw(frame); });
    choose(0);
    var h = {};
    location.hash.slice(1).split("&").forEach(function (kv) { var p = kv.split("="); if (p[0]) h[p[0]] = p[1] || ""; });
    if (h.clip !== undefined && d.clips[+h.clip]) choose(+h.clip);
    if (h.frame !== undefined) draw(+h.frame);
    if (h.scrub !== undefined) { scrub.value = h.scrub; scrub.dispatchEvent(new Event("input")); }
    if (h.play !== undefined) toggle(true);
  }
  document.querySelectorAll(".motion-player").forEach(init);
})();
"""


def player_data(r: MotionReport) -> dict:
    """What the page draws: joint names and parents (joints only), and per clip the times,
    joint positions in H, the foot marks per frame step and the numbers."""
    sk = r.rig
    flat = {int(n): k for k, n in enumerate(sk.nodes.tolist())}
    joints = [flat[n] for n in r.joints]
    col = {j: k for k, j in enumerate(joints)}
    pj = parent_joints(sk.parents, np.array(joints, dtype=np.int64), len(sk.hierarchy))
    parents = [col.get(int(pj[j]), -1) for j in joints]
    clips = []
    for c in r.clips:
        if c.positions is None:
            continue
        p = c.positions[:, joints] / r.height
        every = max(1, -(-p.size // MAX_NUMBERS))
        keep = np.arange(0, len(p), every)
        steps = keep[keep < len(p) - 1]
        feet = [
            {
                "side": s,
                "joints": [col[j] for j in f.flat if j in col],
                "contact": f.in_contact[steps].astype(int).tolist() if len(steps) else [],
                "skate": f.skating[steps].astype(int).tolist() if len(steps) else [],
            }
            for s, f in c.feet.items()
        ]
        clips.append(
            {
                "title": clip_title(c),
                "times": np.round(c.times[keep], 5).tolist(),
                "pos": np.round(p[keep].reshape(len(keep), -1), 4).tolist(),
                "feet": feet,
                "numbers": clip_json(c),
                "text": motion_text(_only(r, c)),
            }
        )
    return {"names": [sk.names[j] for j in joints], "parents": parents, "clips": clips}


def _only(r: MotionReport, c):
    from dataclasses import replace

    return replace(r, clips=[c])


def player_section(r: MotionReport, size: int = 420) -> str:
    """The player of one report: controls, the SVG, the numbers, the data (inline JSON)."""
    data = json.dumps(player_data(r), separators=(",", ":"), ensure_ascii=True)
    data = data.replace("</", "<\\/")  # never closes the script element it sits in
    return (
        '<div class="motion-player">\n<div>\n<div class="controls">'
        '<select class="clip" aria-label="clip"></select>'
        '<button class="play" type="button">play</button>'
        '<input class="scrub" type="range" min="0" max="0" value="0" aria-label="frame"/>'
        '<select class="speed" aria-label="speed"><option value="0.25">0.25×</option>'
        '<option value="0.5">0.5×</option><option value="1" selected>1×</option>'
        '<option value="2">2×</option></select>'
        '<select class="view" aria-label="view"><option value="front">front</option>'
        '<option value="left">left</option><option value="top">top</option></select>'
        '<span class="time"></span></div>\n'
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{size}" '
        f'viewBox="0 0 {size} {size}" data-frame="0"></svg>\n</div>\n<pre></pre>\n'
        f'<script type="application/json" class="motion-data">{data}</script>\n</div>\n'
    )


def motion_html(r: MotionReport) -> str:
    title = html.escape(f"skelcli motion: {r.model}", quote=True)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{title}</title>\n<style>body{{font-family:sans-serif;margin:1.5em}}{STYLE}</style>\n"
        f"</head>\n<body>\n<h1>{title}</h1>\n{player_section(r)}<script>{PLAYER_JS}</script>\n"
        "</body>\n</html>\n"
    )
