"""SVG pictures of skeletons: orthographic projection, fitting, label layout and the writer.

The SVG is written as text (no dependency), valid XML, and deterministic: every number is
printed with two decimals, elements come in hierarchy order. Each joint is a ``<g class="joint">``
holding a ``<title>`` (the browser tooltip) and a circle at its projected world position.
glTF is +Y up, +Z front; ``front`` looks along -Z.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from ..model.hierarchy import nearest_joint_parent
from ..model.pointers import pointer_nodes
from ..model.rest import bind_spaces
from ..model.transforms import inverse
from ..output.svgtext import FONT_FAMILY

# (right, up) screen vectors in world coordinates; right = forward × up
VIEWS = {
    "front": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "back": ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "left": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),  # seen from -X
    "right": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),  # seen from +X
    "top": ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0)),  # seen from +Y, front (+Z) at the bottom
}
_ISO_FWD = -np.ones(3) / math.sqrt(3.0)  # seen from (1, 1, 1)
_ISO_RIGHT = np.cross(_ISO_FWD, [0.0, 1.0, 0.0])
_ISO_RIGHT /= np.linalg.norm(_ISO_RIGHT)
VIEWS["iso"] = (tuple(_ISO_RIGHT), tuple(np.cross(_ISO_RIGHT, _ISO_FWD)))

AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")  # x red, y green, z blue
SEVERITY_COLOURS = {"error": "#e00000", "warning": "#ff8c00", "info": "#00a0c0"}
BONE, JOINT, NONJOINT, BIND = "#444444", "#222222", "#999999", "#9b30d0"
MAX_FRAMES = 64  # a contact sheet larger than this is unreadable
MAX_LABEL = 18  # characters; longer names are shortened with an ellipsis
DENSE_LABELS = 40  # labels drawn at full strength; the deeper ones beyond are faded
RING = 3.0  # a flagged joint's ring: this much wider than its dot (stroke 2.5)
RANK = {"info": 0, "warning": 1, "error": 2}


@dataclass
class Flag:
    """Findings attached to one node of the picture."""

    codes: set[str] = field(default_factory=set)
    severity: str = "info"


@dataclass(frozen=True)
class Mark:
    """A finding moved onto one node (what flags_from_findings reads of a finding)."""

    code: str
    pointer: str
    severity: str
    name: str = ""


@dataclass
class Picture:
    """Everything one SVG shows. ``worlds`` (F, N, 4, 4); ``bind`` (N, 3) or None, NaN rows for
    nodes without a bind pose; ``flags`` by flat index; ``legend`` (code, name, severity, count)."""

    names: Sequence[str]
    nodes: Sequence[int]
    parents: np.ndarray
    joint: np.ndarray
    worlds: np.ndarray
    times: Sequence[float | None]
    title: str = ""
    bind: np.ndarray | None = None
    flags: dict[int, Flag] = field(default_factory=dict)
    legend: list[tuple[str, str, str, int]] = field(default_factory=list)
    posed: bool = False  # frames come from a list of poses (titled "pose k")

    def frame_title(self, f: int) -> str:
        t = self.times[f]
        what = f"pose {f}" if self.posed else "rest"
        return what if t is None else f"t = {float(t):g} s" + (f", pose {f}" if self.posed else "")


def project(points: np.ndarray, view: str) -> np.ndarray:
    """(..., 3) world points -> (..., 2) screen coordinates (x right, y up, world units)."""
    right, up = VIEWS[view]
    return np.stack([points @ np.asarray(right), points @ np.asarray(up)], -1)


def _exact(x: float) -> str:
    """9 significant digits: enough to re-project exactly, and the same bytes with or without
    the compiled kernel (whose sums differ from numpy's in the 15th digit)."""
    return f"{float(x):.9g}"


def _fmt(x: float) -> str:
    s = f"{x:.2f}"
    return "0.00" if s == "-0.00" else s


def _extent(pos: np.ndarray) -> float:
    ok = pos[np.isfinite(pos).all(-1)]
    if not len(ok):
        return 1.0
    e = float((ok.max(0) - ok.min(0)).max())
    return e if e > 0 else 1.0


@dataclass
class Fit:
    """Screen mapping of one cell: px = ox + scale·x, py = oy - scale·y."""

    scale: float
    ox: float
    oy: float

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        return np.stack([self.ox + self.scale * xy[..., 0], self.oy - self.scale * xy[..., 1]], -1)


def fit(xy: np.ndarray, x0: float, y0: float, w: float, h: float, margin: float) -> Fit:
    """The uniform scale and offset that centre the points ``xy`` in a w×h box at (x0, y0)."""
    ok = xy[np.isfinite(xy).all(-1)]
    if not len(ok):
        ok = np.zeros((1, 2))
    lo, hi = ok.min(0), ok.max(0)
    span = np.maximum(hi - lo, 1e-12)
    scale = float(min((w - 2 * margin) / span[0], (h - 2 * margin) / span[1]))
    if not math.isfinite(scale) or scale <= 0:
        scale = 1.0
    if (hi - lo).max() < 1e-9:  # a single point: any scale; centre it
        scale = 1.0
    cx, cy = (lo + hi) / 2
    return Fit(scale, x0 + w / 2 - scale * float(cx), y0 + h / 2 + scale * float(cy))


# ------------------------------------------------------------------ labels
class _Boxes:
    """Axis-aligned boxes in a coarse grid, for overlap tests in O(1) per box."""

    def __init__(self, cell: float = 40.0):
        self.cell = cell
        self.grid: dict[tuple[int, int], list] = {}

    def _cells(self, b):
        c = self.cell
        for gx in range(int(b[0] // c), int(b[2] // c) + 1):
            for gy in range(int(b[1] // c), int(b[3] // c) + 1):
                yield gx, gy

    def hits(self, b) -> bool:
        for k in self._cells(b):
            for o in self.grid.get(k, ()):
                if b[0] < o[2] and o[0] < b[2] and b[1] < o[3] and o[1] < b[3]:
                    return True
        return False

    def add(self, b) -> None:
        for k in self._cells(b):
            self.grid.setdefault(k, []).append(b)


def short(name: str, limit: int = MAX_LABEL) -> str:
    return name if len(name) <= limit else name[: limit - 1] + "…"


LABEL_GAP = 0.5  # em of clear space between a label (with its joint's mark) and another label


def place_labels(
    points: np.ndarray,
    texts: Sequence[str],
    font: float,
    r: float | np.ndarray,
    bounds: tuple[float, float, float, float],
) -> list[tuple[int, float, float, str]]:
    """Greedy label layout: (index, x, y, anchor) for every label that fits beside its point,
    clear of every other label (with LABEL_GAP to spare) and of every joint's mark (``r``: its
    radius, per point where rings widen it); the others are left out (the tooltip still names
    them). A label and its mark count as one box for the next labels. Points are tried in
    order, so callers list the important ones first."""
    from ..output.svgtext import ASCENT, DESCENT, text_width

    radii = np.broadcast_to(np.asarray(r, dtype=float), (len(points),))
    marks, boxes, out = _Boxes(max(4 * font, 8.0)), _Boxes(max(4 * font, 8.0)), []
    for p, rp in zip(points, radii):
        if np.isfinite(p).all():
            marks.add((p[0] - rp, p[1] - rp, p[0] + rp, p[1] + rp))
    gap = LABEL_GAP * font
    for i, (p, text) in enumerate(zip(points, texts)):
        if not text or not np.isfinite(p).all():
            continue
        w, up, down = text_width(text, font), ASCENT * font, DESCENT * font
        d = radii[i] + 2.0  # clear of the mark (and of its ring)
        # above and below: clear of the mark and a line apart from a label beside the point
        # (a twin's, which holds the mark too)
        v = max(d, (up + down) / 2 + 2.0)
        for dx, dy, anchor in (
            (d, up / 2 - down / 2, "start"),  # right, centred on the point
            (-d, up / 2 - down / 2, "end"),  # left
            (0.0, -v - down, "middle"),  # above
            (0.0, v + up, "middle"),  # below
            (d * 0.7, -v - down, "start"),  # above right
            (-d * 0.7, -v - down, "end"),  # above left
            (d * 0.7, v + up, "start"),  # below right
            (-d * 0.7, v + up, "end"),  # below left
        ):
            x, y = p[0] + dx, p[1] + dy
            left = x if anchor == "start" else x - w if anchor == "end" else x - w / 2
            b = (left, y - up, left + w, y + down)
            if b[0] < bounds[0] or b[2] > bounds[2] or b[1] < bounds[1] or b[3] > bounds[3]:
                continue
            if not marks.hits(b) and not boxes.hits((b[0] - gap, b[1] - 1, b[2] + gap, b[3] + 1)):
                # the label holds its mark too: twins a side view projects onto one point get
                # their names above and below, never "upperarm.r ● upperarm.l" on one line
                rp = radii[i]
                boxes.add(
                    (
                        min(b[0], p[0] - rp),
                        min(b[1], p[1] - rp),
                        max(b[2], p[0] + rp),
                        max(b[3], p[1] + rp),
                    )
                )
                out.append((i, x, y, anchor))
                break
    return out


# ------------------------------------------------------------------ writer
def _attrs(**kw) -> str:
    return "".join(f" {k.rstrip('_').replace('_', '-')}={quoteattr(str(v))}" for k, v in kw.items())


def _line(a, b, **kw) -> str:
    return f'<line x1="{_fmt(a[0])}" y1="{_fmt(a[1])}" x2="{_fmt(b[0])}" y2="{_fmt(b[1])}"{_attrs(**kw)}/>'


_XML_BAD = dict.fromkeys([c for c in range(0x20) if c not in (9, 10, 13)] + [0xFFFE, 0xFFFF])


def _x(s: str) -> str:
    """Text XML 1.0 can hold: control characters dropped, lone surrogates replaced, escaped."""
    return escape(s.translate(_XML_BAD).encode("utf-8", "replace").decode("utf-8"))


def svg(
    pic: Picture,
    *,
    view: str = "front",
    axes: bool = True,
    labels: bool = True,
    cell: float | None = None,
    declaration: bool = True,
) -> str:
    """The SVG document of ``pic`` (one frame, or a contact sheet of several)."""
    worlds = np.asarray(pic.worlds, dtype=np.float64)
    F, N = worlds.shape[:2]
    pos = worlds[..., :3, 3]
    extent = _extent(
        np.concatenate([pos.reshape(-1, 3)] + ([pic.bind] if pic.bind is not None else []))
    )
    axis_len = 0.08 * extent
    with np.errstate(all="ignore"):
        basis = worlds[..., :3, :3]
        norm = np.linalg.norm(basis, axis=-2, keepdims=True)
        dirs = np.where(
            norm > 1e-12, basis / np.where(norm > 1e-12, norm, 1.0), 0.0
        )  # unit columns
        tips = pos[..., None, :] + axis_len * np.swapaxes(dirs, -1, -2)  # (F, N, 3 axes, 3)
    xy, txy = project(pos, view), project(tips, view)
    allxy = [xy.reshape(-1, 2)] + ([txy.reshape(-1, 2)] if axes else [])
    if pic.bind is not None:
        bxy = project(pic.bind, view)
        allxy.append(bxy)
    cols = 1 if F == 1 else math.ceil(math.sqrt(F))
    rows = math.ceil(F / cols)
    ok = np.concatenate(allxy)
    ok = ok[np.isfinite(ok).all(-1)]
    span = (ok.max(0) - ok.min(0)) if len(ok) else np.ones(2)
    aspect = float(span[1] / span[0]) if span[0] > 1e-12 else 1.0
    cw = cell or (640.0 if F == 1 else 260.0)
    ch = min(max(cw * aspect, cw * 0.5), cw * 1.5)
    head = 24.0
    legend = pic.legend + (
        [("bind", "bind pose (inverse IBM)", "", 0)] if pic.bind is not None else []
    )
    width = cols * cw
    height = head + rows * ch + (16.0 * len(legend) + 8 if legend else 0)
    font = 11.0 if F == 1 else 9.0
    if N > 60:
        font -= 2.0
    r = 3.5 if F == 1 else 2.5
    out = []
    if declaration:
        out.append('<?xml version="1.0" encoding="UTF-8"?>')
    out.append(
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_fmt(width)}" height="{_fmt(height)}" '
        f'viewBox="0 0 {_fmt(width)} {_fmt(height)}" font-family="{FONT_FAMILY}" font-size="{_fmt(font)}">'
    )
    out.append(f"<title>{_x(pic.title)}</title>")
    out.append(f"<desc>{_x(_description(pic, view))}</desc>")
    out.append(f'<rect x="0" y="0" width="{_fmt(width)}" height="{_fmt(height)}" fill="#ffffff"/>')
    out.append(f'<text x="6" y="16" font-size="12" fill="#000000">{_x(pic.title)}</text>')
    jparent = nearest_joint_parent(np.asarray(pic.parents), np.asarray(pic.joint))
    for f in range(F):
        x0, y0 = (f % cols) * cw, head + (f // cols) * ch
        fr = fit(
            np.concatenate(
                [a[f].reshape(-1, 2) for a in ([xy] + ([txy] if axes else []))]
                + ([bxy] if pic.bind is not None else [])
            ),
            x0,
            y0,
            cw,
            ch,
            24.0 if F == 1 else 14.0,
        )
        out.extend(
            _frame(
                pic,
                f,
                fr,
                xy[f],
                txy[f] if axes else None,
                fr(bxy) if pic.bind is not None else None,
                jparent,
                r,
                font,
                labels,
                (x0, y0, x0 + cw, y0 + ch),
                F > 1,
            )
        )
    if legend:
        out.extend(_legend(legend, head + rows * ch + 4))
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _description(pic: Picture, view: str) -> str:
    n, j = len(pic.nodes), int(np.asarray(pic.joint).sum())
    return (
        f"{j} joints, {n - j} other nodes, {len(pic.times)} frame(s), {view} view, "
        "orthographic; +Y up, +Z front; axes x red, y green, z blue"
    )


def _frame(pic, f, fr: Fit, xy, txy, bind_px, jparent, r, font, labels, box, sheet) -> list[str]:
    px = fr(xy)
    t = pic.times[f]
    out = [
        f'<g class="frame"{_attrs(data_frame=f, data_time="rest" if t is None else repr(float(t)), data_scale=_exact(fr.scale), data_ox=_exact(fr.ox), data_oy=_exact(fr.oy))}>'
    ]
    if sheet:
        out.append(
            f'<rect x="{_fmt(box[0] + 1)}" y="{_fmt(box[1] + 1)}" width="{_fmt(box[2] - box[0] - 2)}" '
            f'height="{_fmt(box[3] - box[1] - 2)}" fill="none" stroke="#dddddd"/>'
        )
        out.append(
            f'<text class="frame-title" x="{_fmt(box[0] + 6)}" y="{_fmt(box[1] + 13)}" fill="#000000">'
            f"{_x(pic.frame_title(f))}</text>"
        )
    ok = np.isfinite(px).all(-1)
    out.append('<g class="bones">')
    for i, p in enumerate(np.asarray(pic.parents).tolist()):
        if p >= 0 and ok[i] and ok[p]:
            out.append(_line(px[p], px[i], stroke=BONE, stroke_width="1.5", data_index=i))
    out.append("</g>")
    if bind_px is not None:
        out.extend(_bind(bind_px, jparent, pic, r))
    if txy is not None:
        tp = fr(txy)
        out.append('<g class="axes">')
        for i in range(len(px)):
            for a in range(3):
                if ok[i] and np.isfinite(tp[i, a]).all():
                    out.append(
                        _line(
                            px[i],
                            tp[i, a],
                            stroke=AXIS_COLOURS[a],
                            stroke_width="1",
                            class_=f"axis-{'xyz'[a]}",
                            data_index=i,
                        )
                    )
        out.append("</g>")
    out.append('<g class="joints">')
    for i in range(len(px)):
        if not ok[i]:
            continue
        name = pic.names[i] or "<unnamed>"
        kind = "joint" if pic.joint[i] else "node"
        flag = pic.flags.get(i)
        tip = f"{name} (node {int(pic.nodes[i])}, #{i}{'' if pic.joint[i] else ', not a joint'})"
        if flag:
            tip += ": " + ", ".join(sorted(flag.codes))
        out.append(
            f'<g class="{kind}"{_attrs(data_index=i, data_node=int(pic.nodes[i]))}><title>{_x(tip)}</title>'
        )
        if flag:
            out.append(
                f'<circle class="flag" cx="{_fmt(px[i, 0])}" cy="{_fmt(px[i, 1])}" r="{_fmt(r + RING)}" '
                f'fill="none" stroke="{SEVERITY_COLOURS[flag.severity]}" stroke-width="2.5"/>'
            )
        if pic.joint[i]:
            out.append(
                f'<circle cx="{_fmt(px[i, 0])}" cy="{_fmt(px[i, 1])}" r="{_fmt(r)}" fill="{JOINT}"/>'
            )
        else:  # non-joint nodes inside the hierarchy: hollow squares
            out.append(
                f'<rect x="{_fmt(px[i, 0] - r)}" y="{_fmt(px[i, 1] - r)}" width="{_fmt(2 * r)}" '
                f'height="{_fmt(2 * r)}" fill="#ffffff" stroke="{NONJOINT}" stroke-width="1.2"/>'
            )
        out.append("</g>")
    out.append("</g>")
    if labels:
        out.extend(_labels(pic, px, font, r, box, sheet))
    out.append("</g>")
    return out


def _labels(pic, px, font, r, box, sheet) -> list[str]:
    # shallow joints first: they are the landmarks; dense leaves lose their labels first
    depth = _depth(pic)
    order = np.lexsort((np.arange(len(px)), depth, ~np.asarray(pic.joint, dtype=bool))).tolist()
    texts = [short(pic.names[i]) for i in order]
    top = box[1] + (16 if sheet else 0)
    # a flagged joint's ring (radius r + 3, stroke 2.5) is its mark, a non-joint node's square
    # its side and half its stroke: labels keep clear of them
    joint = np.asarray(pic.joint, dtype=bool)
    radii = np.array(
        [r + RING + 1.25 if i in pic.flags else r if joint[i] else r + 0.6 for i in order]
    )
    placed = place_labels(px[order], texts, font, radii, (box[0], top, box[2], box[3]))
    out = ['<g class="labels" fill="#333333">']
    # a dense rig: the labels past the first DENSE_LABELS (the deeper joints) are faded
    for rank, (k, x, y, anchor) in enumerate(placed):
        fade = ' fill-opacity="0.55"' if rank >= DENSE_LABELS else ""
        out.append(
            f'<text x="{_fmt(x)}" y="{_fmt(y)}" text-anchor="{anchor}"{fade}>{_x(texts[k])}</text>'
        )
    out.append("</g>")
    return out


def _depth(pic) -> np.ndarray:
    d = np.zeros(len(pic.parents), dtype=np.int64)
    for i, p in enumerate(np.asarray(pic.parents).tolist()):
        if p >= 0:
            d[i] = d[p] + 1
    return d


def _bind(bp, jparent, pic, r) -> list[str]:
    ok = np.isfinite(bp).all(-1)
    out = ['<g class="bind-pose">']
    for i, p in enumerate(jparent.tolist()):
        if p >= 0 and ok[i] and ok[p]:
            out.append(_line(bp[p], bp[i], stroke=BIND, stroke_width="1.2", stroke_dasharray="4 2"))
    for i in np.flatnonzero(ok).tolist():
        x, y = bp[i]
        out.append(
            f'<path class="bind-joint" data-index="{i}" d="M {_fmt(x)} {_fmt(y - r)} L {_fmt(x + r)} '
            f'{_fmt(y)} L {_fmt(x)} {_fmt(y + r)} L {_fmt(x - r)} {_fmt(y)} Z" fill="none" '
            f'stroke="{BIND}" stroke-width="1.2"><title>{_x((pic.names[i] or "<unnamed>") + " bind pose")}'
            "</title></path>"
        )
    out.append("</g>")
    return out


def _legend(items, y: float) -> list[str]:
    out = ['<g class="legend">']
    for k, (code, name, sev, count) in enumerate(items):
        yy = y + 12 + 16 * k
        if code == "bind":
            out.append(
                f'<path d="M 12 {_fmt(yy - 8)} L 16 {_fmt(yy - 4)} L 12 {_fmt(yy)} L 8 {_fmt(yy - 4)} Z" '
                f'fill="none" stroke="{BIND}"/>'
            )
            out.append(f'<text x="24" y="{_fmt(yy)}">{_x(name)}</text>')
            continue
        out.append(
            f'<circle cx="12" cy="{_fmt(yy - 4)}" r="5" fill="none" stroke="{SEVERITY_COLOURS[sev]}" '
            'stroke-width="2.5"/>'
        )
        what = f"{count} node{'s' if count != 1 else ''}" if count else "whole skin or file"
        out.append(
            f'<text class="legend-code" x="24" y="{_fmt(yy)}">{_x(f"{code} {name} ({sev}, {what})")}</text>'
        )
    out.append("</g>")
    return out


# ------------------------------------------------------------------ from an asset
def flags_from_findings(
    findings, reader, nodes: Sequence[int], skin: int | None, skin_joints: Sequence[int] = ()
) -> tuple[dict[int, Flag], list]:
    """Map findings to flat indices through their pointers (``/nodes/N...``,
    ``/skins/S/joints/K``, ``/animations/A/channels/C``, ``/animations/A/samplers/S``);
    the legend lists every code of the findings that concern this picture."""
    flat = {int(n): i for i, n in enumerate(nodes)}
    flags: dict[int, Flag] = {}
    legend: dict[str, list] = {}
    for f in findings:
        parts = f.pointer.split("/")[1:]
        targets = pointer_nodes(parts, reader, skin, skin_joints)
        hit = [flat[n] for n in targets if n in flat]
        whole = len(parts) >= 2 and parts[0] == "skins" and parts[1] == str(skin) and not targets
        if not hit and not whole:
            continue
        entry = legend.setdefault(f.code, [f.code, getattr(f, "name", ""), f.severity, set()])
        if RANK[f.severity] > RANK[entry[2]]:
            entry[2] = f.severity
        for i in hit:
            fl = flags.setdefault(i, Flag(severity=f.severity))
            fl.codes.add(f.code)
            if RANK[f.severity] > RANK[fl.severity]:
                fl.severity = f.severity
            entry[3].add(i)
    return flags, [(c, n, s, len(idx)) for c, n, s, idx in (legend[k] for k in sorted(legend))]


def bind_frames(asset, sk, rest_world: np.ndarray) -> np.ndarray:
    """(N, 4, 4) bind-pose frames: inverse(IBM(j)), which lives in the skinned mesh's space,
    taken to the scene by the space the rig was bound in: the one SK305's test accepts or
    comes closest in (``model.skinning.bind_mismatch``), among the identity and the skinned
    mesh node's global transform (or its parent's: skinning ignores the node's own local).
    NaN for nodes that are not joints, and for joints whose IBM or rest frame is not finite."""
    from ..model.skinning import bind_mismatch, quantized_skin
    from ..rules import BY_CODE

    joints = sk.skin_joints()
    ibm = sk.inverse_bind_matrices()
    flat = {int(n): i for i, n in enumerate(np.asarray(sk.nodes).tolist())}
    idx = np.array([flat[int(j)] for j in joints], dtype=np.int64)
    res = np.full((len(flat), 4, 4), np.nan)
    drawn = np.isfinite(ibm).all(axis=(1, 2))
    fits = drawn & np.isfinite(rest_world[idx]).all(axis=(1, 2))  # what can choose the space
    with np.errstate(all="ignore"):
        space = np.eye(4)
        if fits.any():
            limit = float(BY_CODE["SK305"].limit or 0.0)  # SK305 has a threshold
            spaces = bind_spaces(asset.reader, sk.skin)
            quantized = quantized_skin(asset.reader, sk.skin)
            space = bind_mismatch(rest_world[idx[fits]], ibm[fits], spaces, limit, quantized).space
        res[idx[drawn]] = space @ inverse(ibm[drawn])
    return res


def hierarchy_label(sk) -> str:
    if sk.kind == "skin":
        name = f" {sk.name!r}" if getattr(sk, "name", None) else ""
        return f"skin {sk.skin}{name}"
    return "scene"


def picture(
    asset,
    sk,
    *,
    times=None,
    clip=None,
    pose=None,
    bind: bool = False,
    findings=None,
    label: str = "",
) -> Picture:
    """The picture of hierarchy ``sk`` of ``asset`` at ``times`` of ``clip`` with ``pose``."""
    from ..errors import UsageError

    worlds = sk.world(times, clip, pose)
    if len(worlds) > MAX_FRAMES:
        raise UsageError(
            f"{len(worlds)} frames: a contact sheet holds at most {MAX_FRAMES} "
            "(lower --fps or give fewer --time values)"
        )
    if times is None:
        ts = [None] * len(worlds) if clip is None else [float(clip.time_range[0])] * len(worlds)
    else:
        ts = [float(t) for t in np.atleast_1d(times)]
        ts = ts if len(ts) == len(worlds) else ts * len(worlds)
    pic = Picture(
        list(sk.names),
        np.asarray(sk.nodes).tolist(),
        np.asarray(sk.parents),
        np.asarray(sk.joint, dtype=bool),
        worlds,
        ts,
        label,
        posed=bool(pose) and len(pose) > 1,
    )
    sk305 = [
        f
        for f in findings or ()
        if f.code == "SK305" and f.pointer.startswith(f"/skins/{sk.skin}/")
    ]
    if sk.kind == "skin" and bind:  # a scene hierarchy has no bind pose
        rest = worlds[0] if clip is None and pose is None else sk.world()[0]
        pic.bind = bind_frames(asset, sk, rest)[:, :3, 3]
    if findings:
        joints = sk.skin_joints() if sk.kind == "skin" else []
        if sk305:  # SK305 names the skin: circle the joints it found (its ``related_nodes``)
            f = sk305[0]
            findings = list(findings) + [
                Mark(f.code, f"/nodes/{n}", f.severity, getattr(f, "name", ""))
                for n in getattr(f, "related_nodes", ())
            ]
        pic.flags, pic.legend = flags_from_findings(
            findings, asset.reader, pic.nodes, sk.skin, joints
        )
    return pic


def run_render(
    asset,
    sk,
    *,
    clip=None,
    times=None,
    pose=None,
    view="front",
    axes=True,
    labels=True,
    bind=False,
    findings=None,
) -> str:
    """The SVG text of ``skelcli render``; ``findings`` (of `skelcli check`) are circled."""
    import os

    what = "rest pose" if clip is None else f"animation {clip.name or clip.index!r}"
    if pose:
        what += " + pose file"
    label = f"{os.path.basename(asset.path)}: {hierarchy_label(sk)}, {len(sk.names)} nodes, {what}, {view} view"
    pic = picture(
        asset, sk, times=times, clip=clip, pose=pose, bind=bind, findings=findings, label=label
    )
    return svg(pic, view=view, axes=axes, labels=labels)
