"""Orthonormality rules: local frames of every node, world frames of every joint after
FK at rest and at each animation's keyframe times (batched through ``solve_fk``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...file.fp import quiet
from ...limits import CHECK_BATCH_MATRICES
from ...model import kernels, transforms
from ...model.fk import solve_fk
from ...model.transforms import UNIT_TOL, unit_quaternions
from .context import Ctx, Subset
from .magnitude import geometry, similarity_error, spread

ROTATING = 1e-5  # 1 − |w| of a rotation that counts as rotating (about 0.5 degrees)


# ------------------------------------------------------------------ frame measures
def measures(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(finite, shear, det, column norms) of (..., 4, 4) transforms' 3×3 bases.

    shear = the largest |cos| between two basis columns (0 for an orthogonal basis); a basis
    with a non-finite entry reads as zeros. The compiled kernel computes the same measures in
    one pass (equal to rounding, see tests/test_kernel.py): a file measures a few small batches,
    where numpy's per-call cost dominates."""
    if kernels.active:
        return kernels.frames(m)
    return measures_numpy(m)


def measures_numpy(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``measures`` in numpy: column norms, the Gram matrix of the unit columns, ``linalg.det``."""
    m = np.asarray(m, dtype=np.float64)
    with quiet():
        finite = np.isfinite(m).all(axis=(-2, -1))
        b = np.where(finite[..., None, None], m[..., :3, :3], 0.0)
        norms = np.linalg.norm(b, axis=-2)
        ok = norms > 1e-12 * np.maximum(norms.max(axis=-1, keepdims=True), 1e-300)
        u = b / np.where(ok, norms, 1.0)[..., None, :]
        gram = np.abs(np.swapaxes(u, -1, -2) @ u)
        gram = np.where(ok[..., :, None] & ok[..., None, :], gram, 0.0)
        shear = np.max(gram[..., [0, 0, 1], [1, 2, 2]], axis=-1, initial=0.0)
        det = np.linalg.det(b) if b.size else np.zeros(finite.shape)
    return finite, shear, det, norms


SINGULAR = 1e-9  # |det| at most this times the largest column norm cubed: a singular basis


def _mirrored(det: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """Bases that mirror: a determinant clearly below zero. A (numerically) singular basis
    mirrors nothing, and its determinant's sign is rounding (it differs between LAPACK's
    and the kernel's cofactor determinant)."""
    with quiet():
        return det < -SINGULAR * norms.max(axis=-1, initial=0.0) ** 3


# ------------------------------------------------------------------ local frames
def check_local(ctx: Ctx) -> None:
    rest = ctx.rest
    n = len(rest.local)
    if not n:
        return
    # measured with rotations normalised: a non-unit quaternion is SK206's alone
    finite, shear, det, norms = measures(rest.local_unit)
    qlen = np.linalg.norm(rest.r, axis=-1)
    m = rest.has_matrix & finite
    bad_row = m & (np.abs(rest.local_unit[:, 3] - [0, 0, 0, 1]).max(axis=-1) > ctx.limit("SK207"))
    sheared = m & (shear > ctx.limit("SK202"))
    bad_q = finite & rest.has_rotation & ~(np.abs(qlen - 1.0) <= max(ctx.limit("SK206"), UNIT_TOL))
    scaled = finite & (np.abs(norms - 1.0).max(axis=-1) > ctx.limit("SK203"))
    if (
        ctx.quantized_meshes
    ):  # a quantizer's uniform dequantization scale on a mesh node is no defect
        scaled &= ~_dequantizing(ctx, norms)
    mirrored = finite & _mirrored(det, norms)
    lo, hi = norms.min(axis=-1), norms.max(axis=-1)
    joint = np.zeros(n, dtype=bool)
    joint[list(ctx.joint_nodes)] = True
    nonuni = finite & joint & (lo > 0) & (hi / np.where(lo > 0, lo, 1.0) - 1.0 > ctx.limit("SK204"))
    if nonuni.any():
        nonuni &= _rotating_below(ctx, _rotating(ctx, rest, ctx.opts.tolerance or ROTATING))
    flagged = (
        bad_row | sheared | bad_q | scaled | mirrored | nonuni
    )  # non-finite values: the reader's SK201
    skeletal = _skeletal(ctx) if mirrored.any() else set()
    for i in np.flatnonzero(flagged).tolist():
        label, p = ctx.label(i), f"/nodes/{i}"
        if bad_row[i]:
            ctx.add("SK207", f"{p}/matrix", node=label, row=_fmt(rest.local_unit[i, 3]))
        if sheared[i]:
            ctx.add("SK202", f"{p}/matrix", node=label, value=float(shear[i]))
        if bad_q[i]:
            ctx.add("SK206", f"{p}/rotation", node=label, length=float(qlen[i]))
        key = "matrix" if rest.has_matrix[i] else "scale"
        if scaled[i]:
            ctx.add("SK203", f"{p}/{key}", node=label, scale=_fmt(norms[i]))
        if mirrored[i]:
            _mirror(ctx, i in skeletal, f"{p}/{key}", label, float(det[i]))
        if nonuni[i]:
            disp, extent = _scale_size(ctx, i)
            ctx.add_sized("SK204", f"{p}/{key}", disp, extent, node=label, scale=_fmt(norms[i]))


def _mirror(ctx: Ctx, skeletal: bool, ptr: str, label: str, det: float) -> None:
    """SK205: a warning where the mirror reaches a skeleton (a joint, or a node above a joint or
    a skinned mesh: skinning and animation retargeting see flipped frames); info on a prop,
    which renders as its author saw it (the spec allows negative scales)."""
    if skeletal:
        ctx.add("SK205", ptr, node=label, det=det, why="")
    else:
        ctx.add("SK205", ptr, node=label, det=det, severity="info", why=" (no skin below it)")


def _skeletal(ctx: Ctx) -> set[int]:
    """Joints, humanoid bones (a VRM avatar's skeleton need not be skinned), skinned mesh nodes
    and every ancestor of one."""
    from ...model.humanoid.vrm import read_map

    par = ctx.graph.parent.tolist()
    seeds = set(ctx.joint_nodes)
    own = read_map(ctx.json)
    if own is not None:
        seeds.update(n for n in own.bones.values() if isinstance(n, int))
    for n, node in enumerate(ctx.arr("nodes")):
        if isinstance(node, dict) and ctx.ref(node.get("skin"), "skins") is not None:
            seeds.add(n)
    out: set[int] = set()
    for n in seeds:
        while 0 <= n < len(par) and n not in out:
            out.add(n)
            n = par[n]
    return out


def _scale_size(ctx: Ctx, i: int) -> tuple[float, float]:
    """(displacement, extent) of joint ``i``'s non-uniform scale: its local basis against the
    nearest similarity, in world units through its parent's basis, over its subtree's vertices."""
    g = geometry(ctx)
    sub, world = g.sub, g.world
    k = int(sub.flat[i])
    par = int(sub.parents[k])
    bp = world[par, :3, :3] if par >= 0 else np.eye(3)
    e = bp @ similarity_error(ctx.rest.local_unit[i, :3, :3])
    return g.displacement(i, e), g.extent_of(i)


def _dequantizing(ctx: Ctx, norms: np.ndarray) -> np.ndarray:
    """Nodes holding a mesh with quantized positions whose local scale is uniform."""
    out = np.zeros(len(norms), dtype=bool)
    for i, node in enumerate(ctx.arr("nodes")):
        if isinstance(node, dict) and ctx.ref(node.get("mesh"), "meshes") in ctx.quantized_meshes:
            out[i] = np.ptp(norms[i]) <= ctx.limit("SK203") * max(1.0, float(norms[i].max()))
    return out


def _rotating_below(ctx: Ctx, rot: np.ndarray) -> np.ndarray:
    """Nodes with a rotating strict descendant (one bottom-up pass)."""
    g = ctx.graph
    below = np.zeros(len(rot), dtype=bool)
    par = g.parent.tolist()
    rl, bl = rot.tolist(), below.tolist()
    for i in reversed(g.order.tolist()):
        p = par[i]
        if p >= 0 and (rl[i] or bl[i]):
            bl[p] = True
    return np.array(bl, dtype=bool)


def _fmt(v) -> str:
    return "[" + ", ".join(f"{float(x):.6g}" for x in v) + "]"


def _rotating(ctx: Ctx, rest, tol: float) -> np.ndarray:
    """Nodes with a non-identity rest rotation or an animated rotation."""
    with quiet():
        rq = unit_quaternions(rest.r)
        rot = (1.0 - np.abs(rq[:, 3])) > tol
        if rest.has_matrix.any():
            b = rest.local_unit[:, :3, :3]
            nb = (
                b
                / np.where(np.linalg.norm(b, axis=-2) > 0, np.linalg.norm(b, axis=-2), 1.0)[
                    :, None, :
                ]
            )
            mrot = np.abs(nb - np.eye(3)).max(axis=(-2, -1)) > tol
            rot = np.where(rest.has_matrix, mrot, rot)
    for tr in ctx.tracks:
        if tr.path == "rotation":
            rot[tr.node] = True
    return rot


# ------------------------------------------------------------------ world frames
def check_world(ctx: Ctx) -> None:
    if not ctx.joint_nodes:
        return
    sub, world = ctx.rest_world
    finite, shear, det, norms = measures(world)
    bad_rest = _report_rest(ctx, sub, world, finite, shear, _mirrored(det, norms))
    _check_animations(ctx, sub, bad_rest)


def _more(n: int) -> str:
    return f" (and {n} joint{'s' if n > 1 else ''} below)" if n else ""


def _report_rest(ctx: Ctx, sub: Subset, world, finite, shear, flipped) -> np.ndarray:
    """Report onsets (bad joints without a bad joint above) of each defect at rest; returns bad mask."""
    nonfin, sheared, mirrored = ~finite, finite & (shear > ctx.limit("SK211")), finite & flipped
    for code, bad in (("SK210", nonfin), ("SK211", sheared), ("SK212", mirrored)):
        for k, more in _onsets(sub, bad):
            node = int(sub.nodes[k])
            fields: dict[str, Any] = {
                "node": ctx.label(node),
                "when": "at rest",
                "more": _more(more),
            }
            if code == "SK211":
                e = similarity_error(world[k, :3, :3])
                ctx.add_sized(
                    code,
                    f"/nodes/{node}",
                    geometry(ctx).displacement(node, e),
                    geometry(ctx).extent_of(node),
                    value=float(shear[k]),
                    **fields,
                )
            else:
                ctx.add(code, f"/nodes/{node}", **fields)
    return nonfin | sheared | mirrored


def _sorted_unique(t: np.ndarray) -> np.ndarray:
    """``np.unique`` of finite key times (what it computes, without importing numpy.ma)."""
    t = np.sort(t)
    keep = np.empty(len(t), dtype=bool)
    keep[:1] = True
    np.not_equal(t[1:], t[:-1], out=keep[1:])
    return t[keep]


def _onsets(sub: Subset, bad: np.ndarray) -> list[tuple[int, int]]:
    badj = bad & sub.joint
    if not badj.any():  # the common case: nothing to walk
        return []
    n = len(sub.nodes)
    top = [-1] * n  # the reported bad joint that covers each node
    counts: dict[int, int] = {}
    par = sub.parents.tolist()
    for k, b in enumerate(badj.tolist()):
        above = top[par[k]] if par[k] >= 0 else -1
        if b:
            if above < 0:
                top[k] = k
                counts[k] = 0
            else:
                top[k] = above
                counts[above] += 1
        else:
            top[k] = above
    return sorted(counts.items())


def _check_animations(ctx: Ctx, sub: Subset, bad_rest: np.ndarray) -> None:
    """World frames at every keyframe time of every clip; one finding per joint and rule over
    all clips (the worst clip and time, and how many clips)."""
    by_anim: dict[int, list] = {}
    for tr in ctx.tracks:
        if sub.flat[tr.node] >= 0 and not ctx.rest.has_matrix[tr.node]:
            by_anim.setdefault(tr.anim, []).append(tr)
    worst: dict[tuple[str, int], list] = {}  # (code, node) -> [score, ptr, fields, clips]
    lim = ctx.limit("SK213")
    for a, trs in sorted(by_anim.items()):
        times = _sorted_unique(np.concatenate([tr.times for tr in trs]))
        cap = max(1, CHECK_BATCH_MATRICES // max(1, len(sub.nodes)))
        if len(times) > cap:
            times = times[np.linspace(0, len(times) - 1, cap).round().astype(np.int64)]
        if _similarities(ctx, sub, trs, lim):
            continue  # every world frame is a similarity: nothing for SK210/SK213/SK214 to find
        world = _animated_world(ctx, sub, trs, times)
        finite, shear, det, norms = measures(world)
        name = ctx.item("animations", a).get("name")
        label = f"animation {a}" + (f" {name!r}" if isinstance(name, str) and name else "")
        for code, bad in (
            ("SK210", ~finite),
            ("SK213", finite & (shear > lim)),
            ("SK214", finite & _mirrored(det, norms)),
        ):
            for k, more in _onsets(sub, bad.any(axis=0) & ~bad_rest):
                node = int(sub.nodes[k])
                ts = np.flatnonzero(bad[:, k])
                fields: dict[str, Any] = {"node": ctx.label(node), "more": _more(more)}
                score = 0.0
                if code == "SK213":  # the worst time: the largest deviation from a similarity
                    f = int(ts[np.argmax(spread(world[ts, k, :3, :3]))])
                    disp = geometry(ctx).displacement(node, similarity_error(world[f, k, :3, :3]))
                    fields.update(value=float(shear[f, k]), disp=disp)
                    score = disp + float(shear[f, k]) * 1e-12  # ties (no points): the larger shear
                else:
                    f = int(ts[0])
                fields["when"] = f"in {label} at t={times[f]:g}s"
                entry = worst.setdefault((code, node), [-1.0, None, None, 0])
                entry[3] += 1
                if score > entry[0]:
                    entry[:3] = [score, f"/animations/{a}", fields]
    for (code, node), (_, ptr, fields, clips) in sorted(
        worst.items(), key=lambda kv: (int(kv[1][1].split("/")[2]), kv[0])
    ):
        if clips > 1:
            fields["when"] += f" (worst of {clips} clips)"
        if code == "SK213":
            ctx.add_sized(code, ptr, fields.pop("disp"), geometry(ctx).extent_of(node), **fields)
        else:
            ctx.add(code, ptr, **fields)


SCALE_RANGE = 400.0  # 2^±400: what a product of scales along a chain may reach
TRANSLATION_RANGE = 1e150
ROUNDING = 1e-14  # per level: what float64 FK adds to a similarity's shear (a few ulps)


def _similarities(ctx: Ctx, sub: Subset, trs, lim: float) -> bool:
    """True when no world frame of the clip can shear past ``lim`` (SK213), mirror (SK214) or
    overflow (SK210), proved from the clip's scales rather than measured at every keyframe.

    Every scale the clip can produce (rest scales of unkeyed nodes, LINEAR or STEP keys: their
    interpolations stay within the keys' bounds) is S = k·(I + E) with k > 0 and |E| ≤ δ (δ: half
    the spread of its components over their middle). A world basis is then K·Q·(I + F) with Q a
    rotation and |F| ≤ ε = (1 + δ)^L − 1 over L levels, whose columns' cosines are at most
    (2ε + ε²)/(1 − ε)², and whose determinant is positive. Also required: no matrix node (one
    may shear), the scale products within 2^±400, translations (CUBICSPLINE tangents over the
    span included) within 1e150. Anything else takes the measured path."""
    rest, nodes = ctx.rest, sub.nodes
    if rest.has_matrix[nodes].any():
        return False
    keyed = {tr.node for tr in trs if tr.path == "scale"}
    still = nodes if not keyed else nodes[~np.isin(nodes, list(keyed))]
    scales, moves = [rest.s[still]], [rest.t[nodes]]
    for tr in trs:
        if tr.path == "scale":
            if tr.interp not in ("LINEAR", "STEP"):
                return False  # a Hermite curve can overshoot through zero
            scales.append(tr.values)
        elif tr.path == "translation":
            span = float(tr.times[-1] - tr.times[0]) if tr.interp == "CUBICSPLINE" else 0.0
            moves.append(tr.values * (2.0 + 2.0 * span))  # |Hermite| <= 2·max|p| + 2·dt·max|m|
    sc = np.concatenate(scales)
    levels = len(sub.hierarchy.levels) - 1
    with quiet():
        lo, hi = sc.min(axis=1), sc.max(axis=1)
        if not (lo > 0).all():
            return False
        delta = float(((hi - lo) / (hi + lo)).max(initial=0.0))
        eps = (1.0 + delta) ** levels - 1.0
        if not eps < 0.5 or (2 * eps + eps * eps) / (1 - eps) ** 2 + levels * ROUNDING > 0.5 * lim:
            return False
        if (
            levels
            * max(
                float(np.abs(np.log2(lo)).max(initial=0.0)),
                float(np.abs(np.log2(hi)).max(initial=0.0)),
            )
            > SCALE_RANGE
        ):
            return False
        return bool(np.abs(np.concatenate(moves)).max(initial=0.0) <= TRANSLATION_RANGE)


def _animated_world(ctx: Ctx, sub: Subset, trs, times: np.ndarray) -> np.ndarray:
    rest = ctx.rest
    f, m = len(times), len(sub.nodes)
    t = np.broadcast_to(rest.t[sub.nodes], (f, m, 3)).copy()
    r = np.broadcast_to(unit_quaternions(rest.r[sub.nodes]), (f, m, 4)).copy()
    s = np.broadcast_to(rest.s[sub.nodes], (f, m, 3)).copy()
    dest = {"translation": t, "scale": s}
    rotations = {}  # flat joint -> its sampled rotations (the last channel on a joint wins, as for t and s)
    with quiet():
        for tr in trs:
            v = tr.sample(times)
            if v is None:
                continue
            if tr.path == "rotation":
                rotations[int(sub.flat[tr.node])] = v
            else:
                dest[tr.path][:, sub.flat[tr.node]] = v
        if (
            rotations
        ):  # made unit in one call (row by row, the same numbers as one call per channel)
            r[:, list(rotations)] = unit_quaternions(np.stack(list(rotations.values()), axis=1))
        local = np.empty((f, m, 4, 4))
        transforms.compose_into(local, np.arange(m), t, r, s)
        mat = rest.has_matrix[sub.nodes]
        if mat.any():
            local[:, mat] = rest.local_unit[sub.nodes[mat]]
        return solve_fk(sub.parents, local)


FAMILIES = (("local-frames", check_local), ("world-frames", check_world))
