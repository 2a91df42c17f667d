"""Skinned mesh nodes and vertex skin data (JOINTS_n / WEIGHTS_n)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...file.accessors import quantum
from .context import Ctx
from .primitives import joint_sets as _sets
from .primitives import primitives as _prims


def _skinned_mesh(ctx: Ctx, m: int, both: bool = True) -> bool:
    """Some primitive has JOINTS_0 and WEIGHTS_0 (``both=False``: either of them)."""
    if both:
        return any("JOINTS_0" in a and "WEIGHTS_0" in a for _, _, a in _prims(ctx, m))
    return any("JOINTS_0" in a or "WEIGHTS_0" in a for _, _, a in _prims(ctx, m))


def _identity(ctx: Ctx, i: int) -> bool:
    rest = ctx.rest
    return bool(np.abs(rest.local_unit[i] - np.eye(4)).max() <= ctx.limit("SK401"))


def check_nodes(ctx: Ctx) -> None:
    g = ctx.graph
    for n, node in enumerate(ctx.arr("nodes")):
        if not isinstance(node, dict):
            continue
        m = ctx.ref(node.get("mesh"), "meshes")
        s = ctx.ref(node.get("skin"), "skins")
        label, p = ctx.label(n), f"/nodes/{n}"
        if m is None:
            continue
        skinned = _skinned_mesh(ctx, m)
        if s is None:
            if _skinned_mesh(ctx, m, both=False) and "skin" not in node:
                ctx.add("SK405", p, node=label, mesh=m)
            continue
        if not skinned:
            ctx.add("SK404", p, node=label, skin=s, mesh=m)
            continue
        # skinning ignores these transforms: they matter when the mesh does not sit on its skeleton
        loud: dict[str, Any] = (
            {"severity": "warning", "why": "; the bind pose differs from the rest pose too (SK305)"}
            if s in ctx.bind_mismatch
            else {"why": ""}
        )
        if not _identity(ctx, n):
            ctx.add("SK401", p, node=label, **loud)
        parent = int(g.parent[n])
        if parent >= 0:
            a = parent
            while a >= 0 and _identity(ctx, a):
                a = int(g.parent[a])
            if a >= 0:
                ctx.add("SK402", p, node=label, parent=ctx.label(a), **loud)
            ctx.add("SK403", p, node=label, parent=ctx.label(parent))


def _mesh_skins(ctx: Ctx) -> dict[int, tuple[int, int]]:
    """mesh -> (skin with the fewest joints among nodes using it, its joint count)."""
    out: dict[int, tuple[int, int]] = {}
    for node in ctx.arr("nodes"):
        if not isinstance(node, dict):
            continue
        m, s = ctx.ref(node.get("mesh"), "meshes"), ctx.ref(node.get("skin"), "skins")
        if m is None or s is None:
            continue
        nj = len(ctx.arr("joints", ctx.item("skins", s)))
        if m not in out or nj < out[m][1]:
            out[m] = (s, nj)
    return out


def _more(n: int) -> str:
    return f" (and {n} more vertices)" if n > 0 else ""


def check_vertices(ctx: Ctx) -> None:
    skins = _mesh_skins(ctx)
    for m in range(ctx.count("meshes")):
        for k, _prim, attrs in _prims(ctx, m):
            _check_prim(ctx, f"/meshes/{m}/primitives/{k}/attributes", attrs, skins.get(m))


def _check_prim(ctx: Ctx, ap: str, attrs: dict, skin) -> None:
    sets = _sets(ctx, attrs)
    if not sets:
        return
    js, ws = [], []
    for _, j, w in sets:
        jd, wd = ctx.read(j, as_float=False), ctx.read(w)
        if jd is None or wd is None:  # no bufferView: zeros, no data checks
            break
        js.append(jd)
        ws.append(wd)
    if not js:
        return
    sets = sets[: len(js)]
    joints, weights = np.concatenate(js, axis=1), np.concatenate(ws, axis=1)
    live = weights != 0
    valid = live.copy()
    if skin is not None:
        s, nj = skin
        oob = joints >= nj
        for n, _, _ in sets:
            _first(
                ctx,
                "SK501",
                f"{ap}/JOINTS_{n}",
                oob[:, 4 * n : 4 * n + 4],
                joints[:, 4 * n : 4 * n + 4],
                skin=s,
                joints=nj,
            )
        valid &= ~oob
    dup = _duplicates(joints, live)
    for n, _, _ in sets:
        _first(
            ctx,
            "SK502",
            f"{ap}/JOINTS_{n}",
            dup[:, 4 * n : 4 * n + 4],
            joints[:, 4 * n : 4 * n + 4],
        )
    neg = weights < 0
    for n, _, _ in sets:
        _first(
            ctx,
            "SK504",
            f"{ap}/WEIGHTS_{n}",
            neg[:, 4 * n : 4 * n + 4],
            weights[:, 4 * n : 4 * n + 4],
        )
    valid &= ~dup & ~neg
    total = np.where(valid, weights, 0.0).sum(axis=1)
    bad = np.flatnonzero(~(np.abs(total - 1.0) <= _weight_tolerance(ctx, sets, weights.shape[1])))
    if bad.size:
        for n, _, _ in sets:
            ctx.add(
                "SK503",
                f"{ap}/WEIGHTS_{n}",
                vertex=int(bad[0]),
                value=float(total[bad[0]]),
                more=_more(bad.size - 1),
            )
    if len(sets) > 1:
        many = int(live[:, 4:].any(axis=1).sum())
        if many:
            ctx.add("SK505", f"{ap}/WEIGHTS_1", n=many, sets=len(sets))


def _weight_tolerance(ctx: Ctx, sets, ncomp: int) -> float:
    """Float weights: the tolerance (at least float32 rounding of the sum); normalized
    integers: half a quantum per component (exporters round each weight)."""
    tol = max(ctx.limit("SK503"), 2e-7 * ncomp)
    for _, _, w in sets:
        info = ctx.accessor(w)
        if info is not None and info.normalized and info.ctype in (5121, 5123):
            tol = max(tol, 0.5 * ncomp * quantum(info.ctype))
    return tol


def _duplicates(joints: np.ndarray, live: np.ndarray) -> np.ndarray:
    """True where a weighted joint already appeared (weighted) earlier in the vertex."""
    dup = np.zeros(joints.shape, dtype=bool)
    for c in range(1, joints.shape[1]):
        same = (joints[:, :c] == joints[:, c : c + 1]) & live[:, :c]
        dup[:, c] = same.any(axis=1) & live[:, c]
    return dup


def _first(ctx: Ctx, code: str, ptr: str, mask: np.ndarray, values: np.ndarray, **fields) -> None:
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size:
        v = int(rows[0])
        c = int(np.flatnonzero(mask[v])[0])
        val = values[v, c]
        ctx.add(
            code,
            ptr,
            vertex=v,
            value=val.item() if hasattr(val, "item") else val,
            more=_more(rows.size - 1),
            **fields,
        )


FAMILIES = (("skinned-nodes", check_nodes), ("vertex-skin-data", check_vertices))
