"""`skelcli info`: what a file holds, as one report object, rendered as aligned tables or JSON.

Counts come from the accessors' JSON ``count`` (nothing decoded); only the skin weights
(for the max influences per vertex) and the animation inputs (for durations) are read.
"""

from __future__ import annotations

import contextlib
import json
import os
from typing import Any

import numpy as np

from ..errors import plural

PATHS = ("translation", "rotation", "scale", "weights")


def _arr(doc: dict, key: str) -> list:
    v = doc.get(key)
    return v if isinstance(v, list) else []


def _attrs(prim: dict) -> dict:
    a = prim.get("attributes")
    return a if isinstance(a, dict) else {}


def _count(doc: dict, acc) -> int:
    accs = _arr(doc, "accessors")
    if isinstance(acc, int) and 0 <= acc < len(accs) and isinstance(accs[acc], dict):
        c = accs[acc].get("count")
        return c if isinstance(c, int) else 0
    return 0


def summarize(asset, model: str | None = None) -> dict[str, Any]:
    """The info report of a loaded asset (plain JSON-able data)."""
    doc = asset.doc.json
    meta = doc.get("asset") if isinstance(doc.get("asset"), dict) else {}
    return {
        "model": model if model is not None else asset.path,
        "asset": {"version": meta.get("version"), "generator": meta.get("generator")},
        "nodes": len(_arr(doc, "nodes")),
        "scenes": len(_arr(doc, "scenes")),
        "extensions": {
            "used": sorted(x for x in _arr(doc, "extensionsUsed") if isinstance(x, str)),
            "required": sorted(x for x in _arr(doc, "extensionsRequired") if isinstance(x, str)),
        },
        "skins": [skin_info(asset, s) for s in range(len(_arr(doc, "skins")))],
        "animations": [animation_info(asset, c) for c in asset.clips]
        if _arr(doc, "animations")
        else [],
        "meshes": [mesh_info(asset, m) for m in range(len(_arr(doc, "meshes")))],
        "humanoid": humanoid_info(doc),
    }


def humanoid_info(doc: dict) -> dict[str, Any] | None:
    """The file's own humanoid map: its source and coverage (None: the file carries none)."""
    from ..model.humanoid import BONE_NAMES, REQUIRED, read_map

    h = read_map(doc)
    if h is None:
        return None
    return {
        **_coverage(h),
        "missing_required": [b for b in BONE_NAMES if b in REQUIRED and b not in h.bones],
        "problems": len(h.problems),
    }


def _coverage(h) -> dict[str, Any]:
    """A map's source and how many bones, required ones apart, it maps."""
    from ..model.humanoid import BONE_NAMES, REQUIRED

    return {
        "source": h.source,
        "bones": len(h.bones),
        "of": len(BONE_NAMES),
        "required": sum(b in REQUIRED for b in h.bones),
        "required_of": len(REQUIRED),
    }


def skin_info(asset, s: int) -> dict[str, Any]:
    from ..model.hierarchy import nearest_joint_parent

    sk = asset.skeleton(s)
    skin = _arr(asset.doc.json, "skins")[s]
    joint = np.asarray(sk.joint, dtype=bool)
    parents = np.asarray(sk.parents)
    names = list(sk.names)
    pos = sk.world()[0][:, :3, 3]
    jp = nearest_joint_parent(parents, joint)
    bones = [(i, int(jp[i])) for i in range(len(names)) if joint[i] and jp[i] >= 0]
    lengths = np.array([np.linalg.norm(pos[i] - pos[p]) for i, p in bones])
    skel = skin.get("skeleton")
    return {
        "index": s,
        "name": skin.get("name") if isinstance(skin.get("name"), str) else None,
        "joints": int(joint.sum()),
        "nodes": len(names),
        "depth": int(np.asarray(sk.depth).max(initial=-1)) + 1,
        "roots": [names[i] for i in np.flatnonzero(parents < 0).tolist()],
        "non_joint_nodes": [names[i] for i in np.flatnonzero(~joint).tolist()],
        "skeleton": skel if isinstance(skel, int) else None,
        "inverse_bind_matrices": isinstance(skin.get("inverseBindMatrices"), int),
        "bone_length": [float(lengths.min()), float(lengths.max())] if len(lengths) else None,
    }


def animation_info(asset, clip) -> dict[str, Any]:
    doc = asset.doc.json
    anim = _arr(doc, "animations")[clip.index]
    samplers = anim.get("samplers") if isinstance(anim.get("samplers"), list) else []
    by_path = dict.fromkeys(PATHS, 0)
    for t in clip.targets:  # as the reader resolved them (KHR_animation_pointer included)
        if isinstance(t.path, str) and t.path in by_path:
            by_path[t.path] += 1
    interps = sorted(
        {(s.get("interpolation") or "LINEAR") for s in samplers if isinstance(s, dict)}
    )
    joints: set[int] = set()
    for s in range(len(_arr(doc, "skins"))):
        joints.update(int(j) for j in asset.skeleton(s).skin_joints())
    names = [n.get("name", "") if isinstance(n, dict) else "" for n in _arr(doc, "nodes")]
    # what the clip really moves (baked constants not): the joints; in a file without skins (a
    # VRMA, a retarget output, a node animation) every node is one, as `export` treats them
    moved = sorted(
        set(asset.moved(clip)) & joints if joints else asset.moved(clip, [asset.scene_hierarchy()])
    )
    start, end = clip.time_range
    return {
        "index": clip.index,
        "name": clip.name,
        "start": start,
        "end": end,
        "duration": end - start,
        "channels": by_path,
        "interpolations": interps,
        "keys": sum(_count(doc, s.get("input")) for s in samplers if isinstance(s, dict)),
        "joints_moved": [names[n] or f"node {n}" for n in moved],
    }


def mesh_info(asset, m: int) -> dict[str, Any]:
    doc = asset.doc.json
    mesh = _arr(doc, "meshes")[m]
    mesh = mesh if isinstance(mesh, dict) else {}
    prims = [(k, p) for k, p in enumerate(_arr(mesh, "primitives")) if isinstance(p, dict)]
    users = [
        (i, n.get("skin"))
        for i, n in enumerate(_arr(doc, "nodes"))
        if isinstance(n, dict) and n.get("mesh") == m
    ]
    return {
        "index": m,
        "name": mesh.get("name") if isinstance(mesh.get("name"), str) else None,
        "primitives": len(prims),
        "vertices": sum(_count(doc, _attrs(p).get("POSITION")) for _, p in prims),
        "nodes": [i for i, _ in users],
        "skins": sorted({s for _, s in users if isinstance(s, int)}),
        "max_influences": max_influences(asset, m, prims),
    }


def max_influences(asset, m: int, prims: list[tuple[int, dict]]) -> int | None:
    """The largest number of non-zero weights of any vertex (None: not skinned)."""
    from ..model.skinning import read

    best = None
    for pi, p in prims:
        attrs = _attrs(p)
        sets = [k for k in sorted(attrs) if k.startswith("WEIGHTS_")]
        if not sets:
            continue
        ws = [
            read(asset.doc, attrs[k], f"/meshes/{m}/primitives/{pi}/attributes/{k}") for k in sets
        ]
        ws = [w.reshape(len(w), -1) for w in ws]
        if len({len(w) for w in ws}) != 1:  # sets of different lengths: count each on its own
            n = max(int((w > 0).sum(axis=1).max(initial=0)) for w in ws)
        else:
            n = int((np.concatenate(ws, axis=1) > 0).sum(axis=1).max(initial=0))
        best = n if best is None else max(best, n)
    return best


# ------------------------------------------------------------------ renderers
def info_json(report: dict) -> str:
    return json.dumps(report, indent=1) + "\n"


def table(
    head: list[str], rows: list[list[Any]], indent: str = "  ", right: set[int] | None = None
) -> list[str]:
    """Aligned columns: numbers (and the columns in ``right``) right-aligned, text left-aligned."""
    cells = [[_cell(v) for v in r] for r in rows]
    widths = [
        max(len(h), *(len(r[k]) for r in cells)) if cells else len(h) for k, h in enumerate(head)
    ]
    right_ = [
        bool(rows)
        and (
            k in (right or ())
            or all(isinstance(r[k], (int, float)) and not isinstance(r[k], bool) for r in rows)
        )
        for k in range(len(head))
    ]

    def line(vals):
        return (
            indent
            + "  ".join(v.rjust(w) if r else v.ljust(w) for v, w, r in zip(vals, widths, right_))
        ).rstrip()

    return [line(head)] + [line(r) for r in cells]


def _cell(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_cell(x) for x in v) if v else "-"
    return str(v)


def _names(v: list[str], limit: int = 3) -> str:
    shown = [n or "<unnamed>" for n in v[:limit]]
    return ", ".join(shown) + (f" +{len(v) - limit}" if len(v) > limit else "") if v else "-"


def _section(head: list[str], rows: list[list[Any]]) -> list[str]:
    """A section's table; none (not even its header) for an empty section."""
    return table(head, rows) if rows else []


def info_table(report: dict) -> str:
    a, ext = report["asset"], report["extensions"]
    out = [
        f"{os.path.basename(str(report['model']))}: glTF {a['version'] or '?'}"
        + (f", generator {a['generator']!r}" if a.get("generator") else "")
        + f", {plural(report['nodes'], 'node')}, {plural(report['scenes'], 'scene')}",
        f"extensions used: {_names(ext['used'], 20)}; required: {_names(ext['required'], 20)}",
        "",
    ]
    h = report.get("humanoid")
    if h:
        out[-1:] = [
            f"humanoid map: {h['source']}, {h['required']}/{h['required_of']} required bones, "
            f"{h['bones']}/{h['of']} in all"
            + (f"; missing {_names(h['missing_required'], 15)}" if h["missing_required"] else "")
            + (f"; {plural(h['problems'], 'problem')} (skelcli check)" if h["problems"] else ""),
            "",
        ]
    out.append(f"skins ({len(report['skins'])})")
    out += _section(
        [
            "#",
            "name",
            "joints",
            "nodes",
            "depth",
            "roots",
            "non-joint nodes",
            "skeleton",
            "IBMs",
            "bone length",
        ],
        [
            [
                s["index"],
                s["name"] or "-",
                s["joints"],
                s["nodes"],
                s["depth"],
                _names(s["roots"]),
                _names(s["non_joint_nodes"]),
                s["skeleton"],
                s["inverse_bind_matrices"],
                "-"
                if s["bone_length"] is None
                else f"{s['bone_length'][0]:.4g} .. {s['bone_length'][1]:.4g}",
            ]
            for s in report["skins"]
        ],
    )
    out += ["", f"animations ({len(report['animations'])})"]
    moved = "joints moved" if report["skins"] else "nodes moved"
    out += _section(
        ["#", "name", "duration", "T", "R", "S", "W", "interpolation", "keys", moved],
        [
            [
                c["index"],
                c["name"] or "-",
                round(c["duration"], 4),
                *(c["channels"][p] for p in PATHS),
                _names(c["interpolations"], 3),
                c["keys"],
                len(c["joints_moved"]),
            ]
            for c in report["animations"]
        ],
    )
    out += ["", f"meshes ({len(report['meshes'])})"]
    out += _section(
        ["#", "name", "primitives", "vertices", "skin", "max influences"],
        [
            [
                m["index"],
                m["name"] or "-",
                m["primitives"],
                m["vertices"],
                _names([str(s) for s in m["skins"]]),
                m["max_influences"],
            ]
            for m in report["meshes"]
        ],
    )
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ an asset library: one row a file
def inventory_row(asset, model: str) -> dict[str, Any]:
    """One file of an asset library: what it holds, its humanoid coverage and its size on disk
    (the file and the buffer files it reads)."""
    doc = asset.doc.json
    joints: set[int] = set()
    for s in range(len(_arr(doc, "skins"))):
        joints.update(int(j) for j in asset.skeleton(s).skin_joints())
    size = 0
    for p in (model, *map(str, getattr(asset, "input_files", ()))):
        with contextlib.suppress(OSError):  # a buffer that vanished meanwhile
            size += os.path.getsize(p)
    return {
        "file": model,
        "skins": len(_arr(doc, "skins")),
        "joints": len(joints),
        "nodes": len(_arr(doc, "nodes")),
        "clips": len(asset.clips) if _arr(doc, "animations") else 0,
        "meshes": len(_arr(doc, "meshes")),
        "humanoid": humanoid_coverage(asset),
        "bytes": size,
    }


def humanoid_coverage(asset) -> dict[str, Any] | None:
    """The file's own humanoid map, else an automatic one (as ``skelcli humanoid``): its source
    and how many bones, required ones apart, it maps (None: no rig to map)."""
    from ..errors import SkelcliError
    from ..model.humanoid.resolve import humanoid

    try:
        h = humanoid(asset) or humanoid(asset, auto=True)
    except SkelcliError:
        return None
    if h is None or not h.bones or getattr(h, "not_humanoid", None):
        return None  # no map, or a skeleton without a humanoid's shape (a quadruped)
    return _coverage(h)


def inventory_json(rows: list[dict]) -> str:
    return json.dumps({"files": rows, "totals": _totals(rows)}, indent=1) + "\n"


def _totals(rows: list[dict]) -> dict[str, int]:
    keys = ("skins", "joints", "nodes", "clips", "meshes", "bytes")
    return {"files": len(rows), **{k: sum(r[k] for r in rows) for k in keys}}


def size_text(n: int) -> str:
    """Bytes for people: ``812 B``, ``158.2 KiB``, ``4.1 MiB``."""
    if n < 1024:
        return f"{n} B"
    x = float(n)
    for unit in ("KiB", "MiB", "GiB", "TiB"):
        x /= 1024
        if x < 1024 or unit == "TiB":
            return f"{x:.1f} {unit}"
    raise AssertionError  # pragma: no cover


def inventory_table(rows: list[dict]) -> str:
    def cover(h):
        return "-" if h is None else f"{h['source']} {h['required']}/{h['required_of']}"

    body = [
        [
            r["file"],
            r["skins"],
            r["joints"],
            r["clips"],
            cover(r["humanoid"]),
            size_text(r["bytes"]),
        ]
        for r in rows
    ]
    head = ["file", "skins", "joints", "clips", "humanoid", "size"]
    lines = table(head, body, indent="", right={5})  # sizes read right-aligned, though text
    t = _totals(rows)
    lines.append(
        f"{plural(t['files'], 'file')}: {plural(t['skins'], 'skin')}, {plural(t['joints'], 'joint')}, "
        f"{plural(t['clips'], 'clip')}, {size_text(t['bytes'])}"
    )
    return "\n".join(lines) + "\n"
