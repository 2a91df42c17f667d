"""Skinned mesh nodes and vertex skin data (JOINTS_n / WEIGHTS_n)."""

from __future__ import annotations

import numpy as np

from ...errors import plural
from ...file.accessors import quantum
from ...file.draco import grid_step, sources
from ...rules import VISIBLE
from .context import Ctx
from .primitives import joint_sets as _sets
from .primitives import primitives as _prims
from .skins import ignored_transform_gain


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
    under: dict[int, list[tuple[int, int]]] = {}  # SK402: ancestor -> its (skinned node, skin)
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
        if not _identity(ctx, n):
            ctx.add("SK401", p, node=label, **_loudness(ctx, [(n, s)]))
        parent = int(g.parent[n])
        if parent >= 0:
            a = parent
            while a >= 0 and _identity(ctx, a):
                a = int(g.parent[a])
            if a >= 0:
                under.setdefault(a, []).append((n, s))
            ctx.add("SK403", p, node=label, parent=ctx.label(parent))
    for a, nodes in under.items():  # one per ancestor: the transform to fix is the ancestor's
        first = nodes[0][0]
        k = len(nodes) - 1
        more = (
            f" (as {plural(k, 'more skinned node')}: {_names(ctx, [x for x, _ in nodes[1:]])})"
            if k
            else ""
        )
        ctx.add(
            "SK402",
            f"/nodes/{first}",
            node=ctx.label(first),
            parent=ctx.label(a),
            more=more,
            **_loudness(ctx, nodes),
        )


def _names(ctx: Ctx, nodes: list[int], most: int = 5) -> str:
    shown = ", ".join(ctx.label(x) for x in nodes[:most])
    return shown + (f" and {len(nodes) - most} more" if len(nodes) > most else "")


def _loudness(ctx: Ctx, nodes: list[tuple[int, int]]) -> dict:
    """SK401/SK402's severity and why: skinning ignores these transforms, which matters only
    when the skin does not sit on its skeleton at rest (SK305 reported) *and* putting the
    ignored transform back would place the mesh visibly closer to its bind pose — then the
    transform is what placed it (it removes at least half of the mismatch, and a visible amount),
    and engines that apply it and engines that do not disagree."""
    best = None  # (gain, spec, applied, node)
    for n, s in nodes:
        if s not in ctx.bind_mismatch:
            continue
        spec, applied, extent = ignored_transform_gain(ctx, s, n, _global(ctx, n))
        gain = spec - applied
        # the transform explains the mismatch: it removes most of it, and visibly
        explains = applied <= 0.5 * spec and gain > VISIBLE * extent
        if extent > 0 and explains and (best is None or gain > best[0]):
            best = (gain, spec, applied, n)
    if best is None:
        return {"why": ""}
    gain, spec, applied, n = best
    return {
        "severity": "warning",
        "why": (
            f"; at rest the mesh is {spec:.3g} units off its bind pose as the spec skins it, "
            f"{applied:.3g} with {ctx.label(n)}'s transform applied: engines that apply it show "
            "it elsewhere"
        ),
    }


def _global(ctx: Ctx, n: int) -> np.ndarray:
    """Node ``n``'s global rest transform (rotations unit), what skinning leaves out."""
    g, local = ctx.graph, ctx.rest.local_unit
    m, a = local[n], int(g.parent[n])
    while a >= 0:
        m = local[a] @ m
        a = int(g.parent[a])
    return m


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
    oob = np.zeros(live.shape, dtype=bool)
    if skin is not None:
        s, nj = skin
        oob = joints >= nj
        _per_set(ctx, "SK501", ap, "JOINTS", sets, oob, joints, skin=s, joints=nj)
        valid &= ~oob
    dup = _duplicates(joints, live)
    _per_set(ctx, "SK502", ap, "JOINTS", sets, dup, joints)
    neg = weights < 0
    _per_set(ctx, "SK504", ap, "WEIGHTS", sets, neg, weights)
    valid &= ~dup & ~neg
    total, tol = float32_sums(weights, valid, ctx.limit("SK503"))
    tol = np.maximum(tol, _weight_tolerance(ctx, sets, weights.shape[1], ws))
    bad = np.flatnonzero(~(np.abs(total - 1.0) <= tol))
    if bad.size:
        for n, _, _ in sets:
            ctx.add(
                "SK503",
                f"{ap}/WEIGHTS_{n}",
                vertex=int(bad[0]),
                value=float(total[bad[0]]),
                more=_more(bad.size - 1),
            )
    # a zero-weight joint beyond the skin is SK501's already: one finding per cause
    _zero_weight_joints(ctx, ap, sets, joints, live | oob)
    if len(sets) > 1:
        many = int(live[:, 4:].any(axis=1).sum())
        if many:
            ctx.add("SK505", f"{ap}/WEIGHTS_1", n=many, sets=len(sets))


def float32_sums(
    weights: np.ndarray, valid: np.ndarray, per: float
) -> tuple[np.ndarray, np.ndarray]:
    """(per-vertex sums of the valid weights, their tolerance), as the glTF-Validator tests
    them: summed in float32 one weight at a time, ``per`` (its 2e-7) allowed per weight summed."""
    live = np.where(valid, weights, 0.0).astype(np.float32)
    # cumsum runs left to right in float32 (a reduction would sum pairwise)
    total = np.cumsum(live, axis=1, dtype=np.float32)[:, -1] if live.shape[1] else live[:, 0]
    return total.astype(np.float64), per * (valid & (weights != 0)).sum(axis=1)


def _weight_tolerance(ctx: Ctx, sets, ncomp: int, weights: list) -> float:
    """What quantised weights may be off by: normalized integers half a quantum per component
    (exporters round each weight); Draco-quantised weights half the attribute's quantisation
    step per component, the same reasoning. Float weights: 0 (float32 rounding: the caller's)."""
    tol = 0.0
    draco = None
    for (_, _, w), wd in zip(sets, weights):
        info = ctx.accessor(w)
        if info is not None and info.normalized and info.ctype in (5121, 5123):
            tol = max(tol, 0.5 * ncomp * quantum(info.ctype))
        elif info is not None and info.view is None:
            if draco is None:
                draco = _draco_sources(ctx)
            if w in draco:
                tol = max(tol, 0.5 * ncomp * grid_step(wd))
    return tol


def _draco_sources(ctx: Ctx) -> dict:
    if "KHR_draco_mesh_compression" not in ctx.arr("extensionsUsed"):
        return {}
    return sources(ctx.doc)


def _zero_weight_joints(ctx: Ctx, ap: str, sets, joints: np.ndarray, live: np.ndarray) -> None:
    """SK506, once per primitive: the glTF-Validator's ACCESSOR_JOINTS_USED_ZERO_WEIGHT (a
    non-zero joint index where the weight is 0), counted in vertices; at the JOINTS_n set of
    the first such component, as the validator points."""
    used = (joints != 0) & ~live
    rows = np.flatnonzero(used.any(axis=1))
    if not rows.size:
        return
    v = int(rows[0])
    c = int(np.flatnonzero(used[v])[0])
    ctx.add(
        "SK506",
        f"{ap}/JOINTS_{sets[c // 4][0]}",
        n=plural(int(rows.size), "vertex", "vertices"),
        s="s" if rows.size == 1 else "",
        vertex=v,
        comp=c % 4,
        value=int(joints[v, c]),
    )


def _duplicates(joints: np.ndarray, live: np.ndarray) -> np.ndarray:
    """True where a weighted joint already appeared (weighted) earlier in the vertex."""
    dup = np.zeros(joints.shape, dtype=bool)
    for c in range(1, joints.shape[1]):
        same = (joints[:, :c] == joints[:, c : c + 1]) & live[:, :c]
        dup[:, c] = same.any(axis=1) & live[:, c]
    return dup


def _per_set(ctx, code: str, ap: str, attr: str, sets, bad, values, **fields) -> None:
    """``_first`` for each JOINTS_n / WEIGHTS_n set: its four columns of ``bad`` and ``values``."""
    for n, _, _ in sets:
        cols = slice(4 * n, 4 * n + 4)
        _first(ctx, code, f"{ap}/{attr}_{n}", bad[:, cols], values[:, cols], **fields)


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
