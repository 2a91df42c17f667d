"""`skelcli motion --plot`: an SVG per report, a row per clip.

Each row: each foot's height above its standing height (H) over time, bars under it for the
frame steps in contact (grey) and skating (red), each foot's horizontal speed (H/s) with the
skate speed dashed, and the hips' path seen from above (+X right, +Z down: the front at the
bottom, as `render --view top`). Deterministic: two decimals, clip order. Each chart carries
its fit (``data-t0 data-t1 data-x0 data-x1 data-lo data-hi data-top data-bottom``) so a pixel
can be mapped back to a time and a value.
"""

from __future__ import annotations

import html

import numpy as np

from .render import clip_title
from .report import CONTACT, SIDES, SKATE_SPEED, ClipMotion, MotionReport

WIDTH, ROW = 840, 300
X0, X1 = 60.0, 560.0  # the time axis of both charts
PATH_X, PATH_SIZE = 610.0, 200.0
COLOUR = {"left": "#1f77b4", "right": "#ff7f0e"}
CONTACT_FILL, SKATE_FILL, PATH_STROKE = "#a0a0a0", "#d62728", "#2ca02c"


def _f(x: float) -> str:
    return f"{x:.2f}"


def _e(s: str) -> str:
    return html.escape(s, quote=True)


class _Chart:
    """A value-over-time chart: time → x in [X0, X1], value → y in [top, bottom]."""

    def __init__(self, t0: float, t1: float, lo: float, hi: float, top: float, bottom: float):
        self.t0, self.t1 = t0, t1 if t1 > t0 else t0 + 1.0
        self.lo, self.hi = lo, hi if hi > lo else lo + 1.0
        self.top, self.bottom = top, bottom

    def x(self, t) -> np.ndarray:
        return X0 + (np.asarray(t, dtype=float) - self.t0) / (self.t1 - self.t0) * (X1 - X0)

    def y(self, v) -> np.ndarray:
        v = np.clip(np.asarray(v, dtype=float), self.lo, self.hi)
        return self.bottom - (v - self.lo) / (self.hi - self.lo) * (self.bottom - self.top)

    def frame(self, name: str, unit: str, lines: list[tuple[float, str]]) -> list[str]:
        out = [
            f'<g class="chart" data-name="{name}" data-t0="{float(self.t0)!r}" data-t1="{float(self.t1)!r}" '
            f'data-x0="{X0}" data-x1="{X1}" data-lo="{float(self.lo)!r}" data-hi="{float(self.hi)!r}" '
            f'data-top="{self.top}" data-bottom="{self.bottom}">',
            f'<rect x="{_f(X0)}" y="{_f(self.top)}" width="{_f(X1 - X0)}" '
            f'height="{_f(self.bottom - self.top)}" fill="none" stroke="#c8c8c8"/>',
        ]
        for v, dash in lines:
            y = _f(float(self.y(v)))
            out.append(
                f'<line x1="{_f(X0)}" y1="{y}" x2="{_f(X1)}" y2="{y}" stroke="#888" '
                f'stroke-width="0.8"{dash}/>'
            )
        out.append(
            f'<text x="{_f(X0 - 6)}" y="{_f(self.top + 10)}" text-anchor="end">'
            f"{self.hi:.3g}</text>"
            f'<text x="{_f(X0 - 6)}" y="{_f(self.bottom)}" text-anchor="end">{self.lo:.3g}</text>'
            f'<text x="{_f(X0 - 48)}" y="{_f((self.top + self.bottom) / 2)}">{_e(unit)}</text>'
        )
        return out

    def curve(self, t, v, colour: str, side: str) -> str:
        xs, ys = self.x(t), self.y(v)
        pts = " ".join(f"{_f(a)},{_f(b)}" for a, b in zip(xs, ys))
        return (
            f'<polyline class="{side}" points="{pts}" fill="none" stroke="{colour}" '
            'stroke-width="1.6" stroke-linejoin="round"/>'
        )


def _row(c: ClipMotion, y0: float) -> list[str]:
    t = c.times
    out = [
        f'<g class="clip" data-index="{c.index}">',
        f'<text x="10" y="{_f(y0 + 16)}" font-weight="bold">{_e(clip_title(c))}: '
        f"{c.duration:.4g} s, skate {', '.join(f'{s} {100 * f.skate:.0f} %' for s, f in c.feet.items())}"
        "</text>",
    ]
    feet = [(s, c.feet[s]) for s in SIDES if s in c.feet]
    if feet and len(t):
        hs = np.concatenate([f.height for _, f in feet])
        h = _Chart(
            t[0], t[-1], min(-0.05, float(hs.min())), max(0.1, float(hs.max())), y0 + 28, y0 + 118
        )
        out += h.frame("height", "H", [(0.0, ""), (CONTACT, ' stroke-dasharray="4 3"')])
        out += [h.curve(t, f.height, COLOUR[s], s) for s, f in feet]
        out.append("</g>")
        for k, (s, f) in enumerate(feet):  # contact and skate bars, a row per foot
            top = y0 + 124 + 9 * k
            out.append(
                f'<g class="bars" data-side="{s}" data-top="{_f(top)}" data-height="7">'
                f'<rect x="{_f(X0)}" y="{_f(top)}" width="{_f(X1 - X0)}" height="7" '
                f'fill="none" stroke="{COLOUR[s]}" stroke-width="0.6"/>'
            )
            for mask, fill in ((f.in_contact, CONTACT_FILL), (f.skating, SKATE_FILL)):
                for a, b in _runs(mask):
                    xa, xb = float(h.x(t[a])), float(h.x(t[b]))
                    out.append(
                        f'<rect x="{_f(xa)}" y="{_f(top)}" width="{_f(max(xb - xa, 0.5))}" '
                        f'height="7" fill="{fill}"/>'
                    )
            out.append("</g>")
        if len(t) > 1:
            mid = (t[1:] + t[:-1]) / 2
            sp = np.concatenate([f.speed for _, f in feet])
            top = max(2 * SKATE_SPEED, float(sp.max()) if len(sp) else 0.0)
            s_ch = _Chart(t[0], t[-1], 0.0, top, y0 + 150, y0 + 240)
            out += s_ch.frame("speed", "H/s", [(SKATE_SPEED, ' stroke-dasharray="4 3"')])
            out += [s_ch.curve(mid, f.speed, COLOUR[s], s) for s, f in feet]
            out.append("</g>")
    out += _path(c, y0 + 28)
    out.append("</g>")
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[a, b) index runs where ``mask`` (one entry per frame step) holds."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.flatnonzero(m[1:] != m[:-1])
    return list(zip(d[::2].tolist(), d[1::2].tolist()))


def _path(c: ClipMotion, top: float) -> list[str]:
    p = c.path
    if not len(p):
        return []
    span = max(float(np.ptp(p[:, 0])), float(np.ptp(p[:, 1])), 0.05)
    scale = (PATH_SIZE - 20) / span
    cx, cz = (p[:, 0].max() + p[:, 0].min()) / 2, (p[:, 1].max() + p[:, 1].min()) / 2
    ox, oy = PATH_X + PATH_SIZE / 2 - scale * cx, top + PATH_SIZE / 2 - scale * cz
    xs, ys = ox + scale * p[:, 0], oy + scale * p[:, 1]
    pts = " ".join(f"{_f(a)},{_f(b)}" for a, b in zip(xs, ys))
    name = _e(c.root_name or "root")
    return [
        f'<g class="path" data-scale="{float(scale)!r}" data-ox="{float(ox)!r}" '
        f'data-oy="{float(oy)!r}">',
        f'<rect x="{_f(PATH_X)}" y="{_f(top)}" width="{_f(PATH_SIZE)}" height="{_f(PATH_SIZE)}" '
        'fill="none" stroke="#c8c8c8"/>',
        f'<text x="{_f(PATH_X)}" y="{_f(top + PATH_SIZE + 14)}">{name} from above</text>',
        f'<text x="{_f(PATH_X)}" y="{_f(top + PATH_SIZE + 28)}">travel {c.travel:.3g} H, '
        f"drift {c.drift:.3g} H</text>",
        f'<polyline points="{pts}" fill="none" stroke="{PATH_STROKE}" stroke-width="1.6"/>',
        f'<circle cx="{_f(xs[0])}" cy="{_f(ys[0])}" r="3.5" fill="{PATH_STROKE}"/>',
        f'<rect x="{_f(xs[-1] - 3)}" y="{_f(ys[-1] - 3)}" width="6" height="6" '
        f'fill="none" stroke="{PATH_STROKE}"/>',
        "</g>",
    ]


def motion_svg(r: MotionReport) -> str:
    height = 40 + ROW * max(len(r.clips), 1)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" '
        f'viewBox="0 0 {WIDTH} {height}" font-family="sans-serif" font-size="11">',
        f'<rect width="{WIDTH}" height="{height}" fill="#ffffff"/>',
        f'<text x="10" y="22" font-size="13">{_e(r.model)}: H = {r.height:.4g}'
        f"{' m' if r.unit == 'm' else ''}; feet height (H) and speed (H/s), "
        f'<tspan fill="{CONTACT_FILL}">contact</tspan>, '
        f'<tspan fill="{SKATE_FILL}">skating</tspan>; '
        f'<tspan fill="{COLOUR["left"]}">left</tspan>, '
        f'<tspan fill="{COLOUR["right"]}">right</tspan></text>',
    ]
    for k, c in enumerate(r.clips):
        out += _row(c, 40.0 + ROW * k)
    out.append("</svg>")
    return "\n".join(out) + "\n"
