"""BVH (Biovision hierarchy) motion files as text: write and strict read (``model.bvh_motion``
turns local transforms into channels and back).

Semantics follow three.js ``BVHLoader``:

* a joint's local translation is ``OFFSET + (Xposition, Yposition, Zposition)``, absent
  position channels counting as 0; so the all-zero frame is the rest pose;
* rotation channels compose in the order listed, each post-multiplied:
  ``R = R_first * R_second * R_third`` (intrinsic rotations), in degrees;
* End Sites carry an OFFSET only and are not joints.

Quaternions are glTF ``(x, y, z, w)``.  BVH has joints with rigid transforms only:
callers exporting a glTF hierarchy fold non-joint nodes into their child joints (their
transforms composed into the child's offset and rotation) and turn scale into
position channels on the children; ``skelcli.model.fold.fold_nonjoint()`` does both
from per-frame local matrices.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CHANNELS", "POSITIONS", "Bvh", "BvhError", "read_bvh", "safe_names", "write_bvh"]

CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_CANON = {c.lower(): c for c in CHANNELS}
POSITIONS = ["Xposition", "Yposition", "Zposition"]


class BvhError(ValueError):
    """Malformed BVH text; ``line`` is 1-based (0 when not tied to a line)."""

    def __init__(self, message: str, line: int = 0) -> None:
        super().__init__(f"line {line}: {message}" if line else message)
        self.line = line


@dataclass
class Bvh:
    """A parsed BVH file; joints in file (depth-first) order, ``parents[root] == -1``."""

    names: list[str]
    parents: np.ndarray  # (N,) int
    offsets: np.ndarray  # (N, 3)
    channels: list[tuple[str, ...]]  # per joint, canonical spelling, file order
    frame_time: float
    frames: np.ndarray  # (F, C), columns in file order
    end_sites: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (joint, OFFSET)
    lines: list[int] = field(default_factory=list)  # per joint, the line of its ROOT/JOINT

    def channel_starts(self) -> np.ndarray:
        """First frame column of each joint."""
        n = np.array([len(c) for c in self.channels], dtype=int)
        return np.concatenate([[0], np.cumsum(n)[:-1]]).astype(int)

    def positions_replace_offsets(self) -> bool:
        """Whether position channels hold each joint's whole local translation (OFFSET
        included), as exporters that key every joint's translation write them. Decided on the
        non-root joints with an OFFSET and position channels that never move: they hold their
        OFFSET in them (most of them, none holding 0). Otherwise (BVHLoader, CMU) a channel
        adds to the OFFSET; where only the root has them (OFFSET 0) both read the same."""
        starts = self.channel_starts()
        whole = added = still = 0
        for j, cs in enumerate(self.channels):
            cols = [int(starts[j]) + k for k, c in enumerate(cs) if c.endswith("position")]
            scale = float(np.linalg.norm(self.offsets[j]))
            if int(self.parents[j]) < 0 or len(cols) != 3 or scale == 0 or not len(self.frames):
                continue
            got = self.frames[:, cols]
            if float(np.ptp(got, axis=0).max()) > 1e-3 * scale:
                continue  # a moving joint says nothing of the convention
            still += 1
            tol = 1e-3 * scale
            if float(np.abs(got - self.offsets[j]).max()) <= tol:
                whole += 1
            elif float(np.abs(got).max()) <= tol:
                added += 1
        return whole > 0 and added == 0 and 2 * whole >= still

    def local_translations(self) -> np.ndarray:
        """Per frame, each joint's local translation ``(F, N, 3)``: OFFSET plus its position
        channels, or the channels alone where they hold it all (``positions_replace_offsets``)."""
        nf = self.frames.shape[0]
        trans = np.repeat(self.offsets[None], nf, axis=0)
        whole = self.positions_replace_offsets()
        for j, (cs, start) in enumerate(zip(self.channels, self.channel_starts())):
            for k, c in enumerate(cs):
                if c.endswith("position"):
                    a = "XYZ".index(c[0])
                    v = self.frames[:, int(start) + k]
                    trans[:, j, a] = v if whole else trans[:, j, a] + v
        return trans


# ---- writing ----------------------------------------------------------------------------


def _fmt(x: float, precision: int | None, f32: bool = False) -> str:
    if precision is not None:
        return f"{round(x, precision) + 0.0:.{precision}f}"  # + 0.0 turns -0.0 into 0.0
    if f32:  # the shortest text that reads back to the same float32 (<= 9 significant digits)
        return np.format_float_positional(np.float32(x) + np.float32(0), unique=True, trim="-")
    s = repr(x + 0.0)  # shortest text that reads back to the same double
    return s if "e" not in s else np.format_float_positional(x, unique=True, trim="-")


# A value this small against its scale (180° for an angle, the largest offset or position of
# the file for a length) is float32 noise of a computation (an exporter's -2.6e-18 for 0):
# written as 0.
FLUSH = 2.0**-24


def _dfs(parents: Sequence[int]) -> list[int]:
    n = len(parents)
    roots = [i for i, p in enumerate(parents) if p < 0]
    if len(roots) != 1:
        raise ValueError(f"BVH needs exactly one root joint, got {len(roots)}")
    kids: list[list[int]] = [[] for _ in range(n)]
    for i, p in enumerate(parents):
        if p >= n:
            raise ValueError(f"joint {i}: parent {p} out of range")
        if p >= 0:
            kids[p].append(i)
    order, stack = [], [roots[0]]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(kids[j]))
    if len(order) != n:
        raise ValueError("joint parents contain a cycle")
    return order


def safe_names(names: Sequence[str]) -> list[str]:
    """BVH names every reader binds: ``[A-Za-z0-9_]`` only (``mixamorig:Hips`` ->
    ``mixamorig_Hips``: three.js' track names cannot hold ':' or '.'), unique (repeats get
    ``_2``, ``_3``… in joint order), the same for the same names on every export."""
    out, seen = [], set()
    for i, n in enumerate(names):
        base = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", n)).strip("_") or f"joint{i}"
        s, k = base, 1
        while s in seen:
            k += 1
            s = f"{base}_{k}"
        seen.add(s)
        out.append(s)
    return out


def write_bvh(
    names: Sequence[str],
    parents: Sequence[int],
    offsets: np.ndarray,
    channels: Sequence[Sequence[str]],
    frames: np.ndarray,
    frame_time: float,
    *,
    end_sites: Mapping[int, Sequence[float]] | None = None,
    precision: int | None = None,
    float32: bool = False,
) -> str:
    """BVH text.  ``frames (F, C)`` columns are joint 0's channels, then joint 1's, ...

    Joints are written depth-first (children in index order) and the columns reordered
    to match.  Leaf joints get an End Site with the offset from ``end_sites`` (zero when
    absent).  ``precision=None`` writes the shortest exact decimal of every number;
    ``float32`` the shortest that reads back to the same float32, values below float32
    resolution against their scale (``FLUSH``) as 0.
    """
    n = len(names)
    offsets = np.asarray(offsets, dtype=float)
    frames = np.asarray(frames, dtype=float)
    end_sites = dict(end_sites or {})
    if len(parents) != n or len(channels) != n or offsets.shape != (n, 3):
        raise ValueError(
            "names, parents, offsets (N, 3) and channels must describe the same joints"
        )
    if len(set(names)) != n or any(not re.fullmatch(r"[^\s{}]+", x) for x in names):
        raise ValueError(
            "joint names must be unique, non-empty, without whitespace or braces (see safe_names)"
        )
    chans = []
    for j, cs in enumerate(channels):
        canon = [_CANON.get(c.lower(), "") for c in cs]
        if "" in canon or len(set(canon)) != len(canon):
            raise ValueError(f"joint {names[j]!r}: bad channels {list(cs)}")
        chans.append(canon)
    width = sum(len(c) for c in chans)
    if frames.ndim != 2 or frames.shape[1] != width:
        raise ValueError(f"frames must have shape (F, {width}), got {frames.shape}")
    if not (np.all(np.isfinite(frames)) and np.all(np.isfinite(offsets))):
        raise ValueError("frames and offsets must be finite")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise ValueError(f"frame time must be positive, got {frame_time!r}")
    order = _dfs([int(p) for p in parents])
    starts = np.concatenate([[0], np.cumsum([len(c) for c in chans])]).astype(int)
    cols = np.concatenate([np.arange(starts[j], starts[j + 1]) for j in order] + [np.zeros(0, int)])
    has_kids = {int(p) for p in parents if p >= 0}

    f = lambda x: _fmt(float(x), precision, float32)  # noqa: E731
    if precision is None and float32:
        # the scale a value is noise against: 180° for angles; for lengths the largest offset
        # or position of the file
        kinds = np.array([c.endswith("position") for cs in chans for c in cs], dtype=bool)
        big = max(
            float(np.abs(offsets).max(initial=0.0)),
            float(np.abs(frames[:, kinds]).max(initial=0.0)) if frames.size else 0.0,
        )
        tiny = np.where(kinds, big, 180.0) * FLUSH
        frames = np.where(np.abs(frames) < tiny[None, :], 0.0, frames)
        offsets = np.where(np.abs(offsets) < big * FLUSH, 0.0, offsets)
        end_sites = {
            j: [0.0 if abs(float(v)) < big * FLUSH else float(v) for v in e]
            for j, e in end_sites.items()
        }
    out = ["HIERARCHY"]
    depth: dict[int, int] = {}
    close: list[int] = []  # depths of joints still open, innermost last
    for j in order:
        d = 0 if parents[j] < 0 else depth[int(parents[j])] + 1
        depth[j] = d
        while close and close[-1] >= d:
            out.append("\t" * close.pop() + "}")
        tab = "\t" * d
        out.append(f"{tab}{'ROOT' if d == 0 else 'JOINT'} {names[j]}")
        out.append(tab + "{")
        out.append(f"{tab}\tOFFSET {' '.join(f(v) for v in offsets[j])}")
        out.append(f"{tab}\tCHANNELS {len(chans[j])}" + "".join(" " + c for c in chans[j]))
        if j in end_sites or j not in has_kids:
            e = np.asarray(end_sites.get(j, (0.0, 0.0, 0.0)), dtype=float)
            if e.shape != (3,) or not np.all(np.isfinite(e)):
                raise ValueError(f"joint {names[j]!r}: End Site offset must be 3 finite numbers")
            out += [
                f"{tab}\tEnd Site",
                f"{tab}\t{{",
                f"{tab}\t\tOFFSET {' '.join(f(v) for v in e)}",
                f"{tab}\t}}",
            ]
        close.append(d)
    while close:
        out.append("\t" * close.pop() + "}")
    out += ["MOTION", f"Frames: {frames.shape[0]}", f"Frame Time: {_fmt(float(frame_time), None)}"]
    data = frames[:, cols]
    if precision is None and float32:
        out += [" ".join(row) for row in _f32_texts(data).tolist()]
    else:
        out += [" ".join(f(v) for v in row) for row in data]
    return "\n".join(out) + "\n"


def _f32_texts(a: np.ndarray) -> np.ndarray:
    """``_fmt(x, None, True)`` of every value, the same text, formatted once per distinct
    float32 (mocap repeats many: zeros, still channels). numpy's float32 ``str`` is the same
    shortest round-trip digits (Dragon4), positional between 1e-4 and 1e16; outside that it
    is scientific, and those few go through ``_fmt``."""
    v = np.asarray(a, dtype=np.float32) + np.float32(0)  # -0 -> 0
    uniq, inv = np.unique(v, return_inverse=True)
    texts = []
    for s, x in zip(map(str, uniq), uniq.tolist()):
        if "e" in s:
            s = _fmt(x, None, True)
        elif s.endswith(".0"):
            s = s[:-2]
        texts.append(s)
    return np.array(texts, dtype=object)[inv.reshape(v.shape)]


_TOKEN = re.compile(r"[{}]|[^\s{}]+")


def _number(tok: str, line: int, what: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise BvhError(f"{what}: {tok!r} is not a number", line) from None
    if not np.isfinite(v):
        raise BvhError(f"{what}: {tok!r} is not finite", line)
    return v


def read_bvh(text: str, *, max_values: int = 50_000_000, max_joints: int = 10_000) -> Bvh:
    """Parse BVH text strictly; BvhError (a ValueError) names the line of any problem.

    One ROOT only.  Keywords are case-insensitive, channels accepted in any order.
    ``frames x channels`` is bounded by ``max_values`` before anything is allocated.
    """
    lines = text.lstrip("\ufeff").splitlines()
    motion = next((i for i, s in enumerate(lines) if s.strip().upper() == "MOTION"), None)
    toks = [(m.group(), i + 1) for i, s in enumerate(lines[:motion]) for m in _TOKEN.finditer(s)]
    pos = 0
    last = toks[-1][1] if toks else len(lines)

    def take(what: str) -> tuple[str, int]:
        nonlocal pos
        if pos >= len(toks):
            raise BvhError(f"unexpected end of hierarchy, expected {what}", last)
        pos += 1
        return toks[pos - 1]

    def expect(word: str) -> int:
        tok, ln = take(word)
        if tok.upper() != word.upper():
            raise BvhError(f"expected {word!r}, got {tok!r}", ln)
        return ln

    expect("HIERARCHY")
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    end_sites: list[tuple[int, np.ndarray]] = []
    joint_lines: list[int] = []
    stack: list[int] = []  # open nodes: joint index, or -1 for an End Site

    def node(kind: str) -> None:
        if kind == "END":
            word, ln = take("'Site'")
            if word.upper() != "SITE":
                raise BvhError(f"expected 'End Site', got 'End {word}'", ln)
            name = "End Site"
        else:
            name, ln = take("a joint name")
            if name in ("{", "}"):
                raise BvhError(f"{kind} without a name", ln)
        name_line = ln
        expect("{")
        ln = expect("OFFSET")
        off = [_number(take("OFFSET value")[0], ln, "OFFSET") for _ in range(3)]
        if pos < len(toks) and _is_float(toks[pos][0]):
            raise BvhError("OFFSET has more than 3 values", toks[pos][1])
        if kind == "END":
            if stack[-1] < 0:
                raise BvhError("End Site inside an End Site", ln)
            end_sites.append((stack[-1], np.array(off)))
            stack.append(-1)
            return
        if name in names:
            raise BvhError(f"duplicate joint name {name!r}", name_line)
        if len(names) >= max_joints:
            raise BvhError(f"more than {max_joints} joints", name_line)
        ln = expect("CHANNELS")
        tok, _ = take("channel count")
        if not tok.isdigit() or int(tok) > 6:
            raise BvhError(f"channel count must be 0..6, got {tok!r}", ln)
        cs = []
        for _ in range(int(tok)):
            c, lc = take("a channel name")
            if c.lower() not in _CANON or _CANON[c.lower()] in cs:
                raise BvhError(f"bad or repeated channel {c!r}", lc)
            cs.append(_CANON[c.lower()])
        names.append(name)
        joint_lines.append(name_line)
        parents.append(stack[-1] if stack else -1)
        offsets.append(off)
        channels.append(tuple(cs))
        stack.append(len(names) - 1)

    expect("ROOT")
    node("ROOT")
    while stack:
        tok, ln = take("'}'")
        up = tok.upper()
        if tok == "}":
            stack.pop()
        elif up in ("JOINT", "END"):
            if stack[-1] < 0:
                raise BvhError("an End Site cannot have children", ln)
            node(up)
        elif up == "ROOT":
            raise BvhError("more than one ROOT is not supported", ln)
        else:
            raise BvhError(f"expected JOINT, End Site or '}}', got {tok!r}", ln)
    if pos < len(toks):
        tok, ln = toks[pos]
        raise BvhError(
            "more than one ROOT is not supported"
            if tok.upper() == "ROOT"
            else f"unexpected {tok!r} after the hierarchy",
            ln,
        )
    if motion is None:
        raise BvhError("missing MOTION section", len(lines))

    rest = [
        (i + 1, s.strip()) for i, s in enumerate(lines[motion + 1 :], start=motion + 1) if s.strip()
    ]
    if len(rest) < 2:
        raise BvhError("MOTION needs 'Frames:' and 'Frame Time:' lines", len(lines))
    m = re.fullmatch(r"frames\s*:\s*(\S+)", rest[0][1], re.IGNORECASE)
    if not m or not m.group(1).isdigit():
        raise BvhError(f"expected 'Frames: <count>', got {rest[0][1][:40]!r}", rest[0][0])
    nframes = int(m.group(1))
    m = re.fullmatch(r"frame\s+time\s*:\s*(\S+)", rest[1][1], re.IGNORECASE)
    if not m:
        raise BvhError(f"expected 'Frame Time: <seconds>', got {rest[1][1][:40]!r}", rest[1][0])
    frame_time = _number(m.group(1), rest[1][0], "Frame Time")
    if frame_time <= 0:
        raise BvhError(f"Frame Time must be positive, got {frame_time!r}", rest[1][0])
    width = sum(len(c) for c in channels)
    data = rest[2:] if width else []
    # checked before allocating anything frame-sized; joints count too, bvh_local fills (F, N, 7)
    if nframes * max(width, len(names), 1) > max_values:
        raise BvhError(
            f"{nframes} frames x {width} channels ({len(names)} joints) exceeds the limit "
            f"of {max_values} values",
            rest[0][0],
        )
    if width and len(data) != nframes:
        ln = data[nframes][0] if len(data) > nframes else (data[-1][0] if data else rest[1][0])
        raise BvhError(f"Frames: {nframes} but {len(data)} frame lines", ln)
    if not width and len(rest) > 2:
        raise BvhError("frame data present but the hierarchy has no channels", rest[2][0])
    frames = np.zeros((nframes, width))
    for f, (ln, s) in enumerate(data):
        vals = s.split()
        if len(vals) != width:
            raise BvhError(f"frame {f} has {len(vals)} values, expected {width}", ln)
        try:
            frames[f] = np.array(vals, dtype=float)
        except ValueError:
            bad = next(v for v in vals if not _is_float(v))
            raise BvhError(f"frame {f}: {bad!r} is not a number", ln) from None
        if not np.all(np.isfinite(frames[f])):
            raise BvhError(f"frame {f} has a non-finite value", ln)
    return Bvh(
        names,
        np.array(parents, dtype=int),
        np.array(offsets, dtype=float).reshape(-1, 3),
        channels,
        frame_time,
        frames,
        end_sites,
        joint_lines,
    )


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False
