"""Renderers of an FKReport: aligned table, JSON, CSV and streamed NumPy .npy."""

from __future__ import annotations

import json
from typing import IO

import numpy as np

from ...output.names import display_name
from .report import FKReport, frame_chunks


def fk_npy(out: IO[bytes], r: FKReport) -> None:
    """Streamed in ~16 MB frame chunks: bounded memory, buffers reused."""
    from numpy.lib import format as npformat

    npformat.write_array_header_1_0(
        out, {"descr": "<f8", "fortran_order": False, "shape": (r.frames, len(r.rows), 4, 4)}
    )
    for sl in frame_chunks(r.frames, len(r.rows)):
        out.write(np.ascontiguousarray(r.matrices(sl), dtype="<f8").data)


def fk_text(out: IO[str], r: FKReport, fmt: str, decompose: str | None = None) -> None:
    """table, json or csv; every matrix is computed (and checked) before anything is printed.
    ``decompose`` (an Euler order): TRS columns instead of matrices (skelcli/decompose.py)."""
    mats = r.matrices(slice(0, r.frames))
    if decompose:
        from .decompose import write

        write(
            out, fmt, r.model, r.hierarchy, r.space, r.relative_to, r.times, mats, r.rows, decompose
        )
        return
    {"json": fk_json, "csv": fk_csv, "table": fk_table}[fmt](out, r, mats)


def fk_json(out: IO[str], rep: FKReport, mats: np.ndarray) -> None:
    """Stream the FK JSON document; rows are (index, node, name, parent[, joint])."""
    h, times, rows = rep.hierarchy, rep.times, rep.rows
    head = {
        "model": rep.model,
        "hierarchy": {"kind": h.kind, "skin": h.skin, "name": h.name},
        "space": rep.space,
        "relative_to": rep.relative_to,
    }
    out.write(json.dumps(head)[:-1] + ', "frames": [')
    prefix = [json.dumps(r)[:-1] for r in _row_dicts(rows)]
    finite = bool(np.isfinite(mats).all())
    for f in range(mats.shape[0]):
        t = None if times is None else float(times[f])
        out.write(("," if f else "") + '\n{"time": ' + json.dumps(t) + ', "joints": [')
        # JSON has no NaN/Infinity: a non-finite entry (from a broken file) is written as null
        if finite:
            m = mats[f].tolist()
        else:
            cells = mats[f].astype(object)
            cells[~np.isfinite(mats[f])] = None
            m = cells.tolist()
        out.write(",".join(f'{p}, "matrix": {json.dumps(mm)}}}' for p, mm in zip(prefix, m)))
        out.write("]}")
    out.write("\n]}\n")


def _row_dicts(rows):
    for r in rows:
        d = {"index": r[0], "node": r[1], "name": r[2] or None, "parent": r[3]}
        if len(r) > 4:
            d["joint"] = r[4]
        yield d


def fk_csv(out: IO[str], rep: FKReport, mats: np.ndarray) -> None:
    import csv

    times, rows = rep.times, rep.rows
    w = csv.writer(out, lineterminator="\n")
    cols = [f"m{r}{c}" for r in range(4) for c in range(4)]
    w.writerow(["frame", "time", "index", "node", "name", "parent", *cols])
    for f in range(mats.shape[0]):
        t = "" if times is None else repr(float(times[f]))
        flat = mats[f].reshape(len(rows), 16).tolist()
        for r, vals in zip(rows, flat):
            w.writerow([f, t, r[0], r[1], r[2], r[3]] + [repr(v) for v in vals])


def fk_table(out: IO[str], rep: FKReport, mats: np.ndarray, digits: int = 6) -> None:
    space, times, rows = rep.space, rep.times, rep.rows
    names = [display_name(r[2]) for r in rows]
    width = max([len(n) for n in names] + [4])
    num = digits + 6
    for f in range(mats.shape[0]):
        t = "rest pose" if times is None else f"t = {float(times[f]):g} s"
        out.write(f"frame {f} ({t}), {space} matrices, row-major\n")
        out.write(f"{'idx':>5} {'node':>5}  {'name':<{width}}  matrix\n")
        with np.errstate(
            all="ignore"
        ):  # np.round overflows near 1e308: keep such values as they are
            m = mats[f]
            shown = np.where(np.abs(m) < 1e300, np.round(m, digits), m) + 0.0  # no "-0.000000"
        for k, (r, name) in enumerate(zip(rows, names)):
            for row in range(4):
                vals = " ".join(_cell(v, num, digits) for v in shown[k, row])
                lead = f"{r[0]:>5} {r[1]:>5}  {name:<{width}}" if row == 0 else " " * (13 + width)
                out.write(f"{lead}  {vals}\n")
        if f + 1 < mats.shape[0]:
            out.write("\n")


def _cell(v: float, width: int, digits: int) -> str:
    """Fixed point where it fits the column, else exponent form (same width, aligned)."""
    s = f"{v:{width}.{digits}f}"
    return s if len(s) <= width else f"{v:{width}.{digits - 2}e}"
