"""`fk --decompose`: matrices as translation, rotation (quaternion and Euler angles), scale.

Euler angles use the pose files' convention: ``order`` "XYZ" means R = Rx(x)·Ry(y)·Rz(z);
the angles are listed about X, Y, Z (degrees) whatever the order, so a row can be pasted
into a pose file as ``{"euler": [x, y, z], "order": ...}``. A mirror goes into scale x.
"""

from __future__ import annotations

import csv
import json
from typing import IO

import numpy as np

AXIS = {"X": 0, "Y": 1, "Z": 2}


def euler_from_matrix(r: np.ndarray, order: str = "XYZ") -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) angles in radians about X, Y, Z, with
    R = R_order[0]·R_order[1]·R_order[2] (Tait-Bryan; the middle angle in [-90°, 90°])."""
    i, j, k = (AXIS[a] for a in order)
    s = 1.0 if (j - i) % 3 == 1 else -1.0  # even permutations (XYZ, YZX, ZXY) have s = +1
    sin_b = np.clip(s * r[..., i, k], -1.0, 1.0)
    cos_b = np.hypot(r[..., i, i], r[..., i, j])
    b = np.arctan2(sin_b, cos_b)  # not arcsin: that loses half the digits near ±90°
    a = np.arctan2(-s * r[..., j, k], r[..., k, k])
    c = np.arctan2(-s * r[..., i, j], r[..., i, i])
    lock = cos_b < 1e-9  # gimbal lock: put the whole turn into the first angle
    a = np.where(lock, np.arctan2(s * r[..., k, j], r[..., j, j]), a)
    c = np.where(lock, 0.0, c)
    out = np.empty((*r.shape[:-2], 3))
    out[..., i], out[..., j], out[..., k] = a, b, c
    return out


def decompose(mats: np.ndarray, order: str = "XYZ"):
    """(t, quaternion [x, y, z, w], Euler degrees about X/Y/Z, s) of (..., 4, 4) matrices."""
    from ...model.transforms import decompose as trs
    from ...model.transforms import quat_to_matrix

    with np.errstate(all="ignore"):
        t, q, s = trs(mats)
        e = np.degrees(euler_from_matrix(quat_to_matrix(q), order))
    return t, q, e, s


def write(
    out: IO[str], fmt: str, model, h, space: str, relative_to, times, mats, rows, order: str = "XYZ"
) -> None:
    """The fk output (table, csv or json) with TRS columns instead of 4×4 matrices."""
    t, q, e, s = decompose(mats, order)
    {"table": _table, "csv": _csv, "json": _json}[fmt](
        out, model, h, space, relative_to, times, rows, (t, q, e, s), order
    )


def _num(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _json(out, model, h, space, rel, times, rows, trs, order) -> None:
    t, q, e, s = trs
    frames = []
    for f in range(t.shape[0]):
        joints = []
        for k, r in enumerate(rows):
            d = {"index": r[0], "node": r[1], "name": r[2] or None, "parent": r[3]}
            if len(r) > 4:
                d["joint"] = r[4]
            d.update(
                translation=[_num(v) for v in t[f, k]],
                rotation=[_num(v) for v in q[f, k]],
                euler=[_num(v) for v in e[f, k]],
                scale=[_num(v) for v in s[f, k]],
            )
            joints.append(d)
        frames.append({"time": None if times is None else float(times[f]), "joints": joints})
    doc = {
        "model": model,
        "hierarchy": {"kind": h.kind, "skin": h.skin, "name": h.name},
        "space": space,
        "relative_to": rel,
        "decomposed": {"euler_order": order, "degrees": True},
        "frames": frames,
    }
    out.write(json.dumps(doc) + "\n")


def _csv(out, model, h, space, rel, times, rows, trs, order) -> None:
    t, q, e, s = trs
    w = csv.writer(out, lineterminator="\n")
    w.writerow(
        [
            "frame",
            "time",
            "index",
            "node",
            "name",
            "parent",
            "tx",
            "ty",
            "tz",
            "qx",
            "qy",
            "qz",
            "qw",
            f"euler_x_{order}",
            f"euler_y_{order}",
            f"euler_z_{order}",
            "sx",
            "sy",
            "sz",
        ]
    )
    for f in range(t.shape[0]):
        tm = "" if times is None else repr(float(times[f]))
        for k, r in enumerate(rows):
            vals = np.concatenate([t[f, k], q[f, k], e[f, k], s[f, k]]).tolist()
            w.writerow([f, tm, r[0], r[1], r[2], r[3]] + [repr(v) for v in vals])


def _table(out, model, h, space, rel, times, rows, trs, order) -> None:
    from ...output.names import display_name

    t, q, e, s = trs
    names = [display_name(r[2]) for r in rows]
    width = max([len(n) for n in names] + [4])
    groups = (
        ("translation", 3),
        ("rotation (quaternion x y z w)", 4),
        (f"euler° about x y z ({'·'.join('R' + a.lower() for a in order)})", 3),
        ("scale", 3),
    )
    cw = 10
    head = "  ".join(f"{g:<{n * (cw + 1) - 1}}" for g, n in groups)
    for f in range(t.shape[0]):
        tm = "rest pose" if times is None else f"t = {float(times[f]):g} s"
        out.write(f"frame {f} ({tm}), {space} transforms as T·R·S\n")
        out.write(f"{'idx':>5} {'node':>5}  {'name':<{width}}  {head}".rstrip() + "\n")
        for k, (r, name) in enumerate(zip(rows, names)):
            cells = "  ".join(" ".join(_cell(v, cw) for v in arr[f, k]) for arr in (t, q, e, s))
            out.write(f"{r[0]:>5} {r[1]:>5}  {name:<{width}}  {cells}\n")
        if f + 1 < t.shape[0]:
            out.write("\n")


def _cell(v: float, width: int) -> str:
    v = float(v) + 0.0
    s = f"{v:{width}.4f}"
    if s.strip() in ("-0.0000",):
        s = f"{0.0:{width}.4f}"
    return s if len(s) <= width else f"{v:{width}.3e}"
