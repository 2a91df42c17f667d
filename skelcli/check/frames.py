"""Orthonormality rules: local frames of every node, world frames of every joint after
FK at rest and at each animation's keyframe times (batched through ``solve_fk``)."""
from __future__ import annotations

import numpy as np

from .. import transforms
from ..fk import solve_fk
from ..limits import CHECK_BATCH_MATRICES
from ..transforms import UNIT_TOL, unit_quaternions
from .context import Ctx, Subset

# ------------------------------------------------------------------ frame measures
def measures(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(finite, shear, det, column norms) of (..., 4, 4) transforms.

    shear = the largest |cos| between two basis columns (0 for an orthogonal basis)."""
    with np.errstate(all="ignore"):
        finite = np.isfinite(m).all(axis=(-2, -1))
        b = np.where(finite[..., None, None], m, 0.0)[..., :3, :3]
        norms = np.linalg.norm(b, axis=-2)
        big = norms.max(axis=-1, keepdims=True)
        ok = norms > 1e-12 * np.maximum(big, 1e-300)
        bn = b / np.where(ok, norms, 1.0)[..., None, :]
        g = np.abs(np.einsum("...ki,...kj->...ij", bn, bn))
        mask = ok[..., :, None] & ok[..., None, :] & ~np.eye(3, dtype=bool)
        shear = np.where(mask, g, 0.0).max(axis=(-2, -1))
        det = np.linalg.det(b)
    return finite, shear, det, norms


# ------------------------------------------------------------------ local frames
def check_local(ctx: Ctx) -> None:
    rest, tol = ctx.rest, ctx.opts.tolerance
    n = len(rest.local)
    if not n:
        return
    # measured with rotations normalised: a non-unit quaternion is SK206's alone
    finite, shear, det, norms = measures(rest.local_unit)
    qlen = np.linalg.norm(rest.r, axis=-1)
    m = rest.has_matrix & finite
    bad_row = m & (np.abs(rest.local_unit[:, 3] - [0, 0, 0, 1]).max(axis=-1) > tol)
    sheared = m & (shear > tol)
    bad_q = finite & rest.has_rotation & ~(np.abs(qlen - 1.0) <= max(tol, UNIT_TOL))
    scaled = finite & (np.abs(norms - 1.0).max(axis=-1) > tol)
    mirrored = finite & (det < 0)
    lo, hi = norms.min(axis=-1), norms.max(axis=-1)
    joint = np.zeros(n, dtype=bool)
    joint[list(ctx.joint_nodes)] = True
    nonuni = finite & joint & (lo > 0) & (hi / np.where(lo > 0, lo, 1.0) - 1.0 > tol)
    if nonuni.any():
        nonuni &= _rotating_below(ctx, _rotating(ctx, rest, tol))
    flagged = bad_row | sheared | bad_q | scaled | mirrored | nonuni  # non-finite values: the reader's SK201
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
            ctx.add("SK205", f"{p}/{key}", node=label, det=float(det[i]))
        if nonuni[i]:
            ctx.add("SK204", f"{p}/{key}", node=label, scale=_fmt(norms[i]))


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
    with np.errstate(all="ignore"):
        rq = unit_quaternions(rest.r)
        rot = (1.0 - np.abs(rq[:, 3])) > tol
        if rest.has_matrix.any():
            b = rest.local_unit[:, :3, :3]
            nb = b / np.where(np.linalg.norm(b, axis=-2) > 0, np.linalg.norm(b, axis=-2), 1.0)[:, None, :]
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
    finite, shear, det, _ = measures(world)
    bad_rest = _report(ctx, sub, finite, shear, det, "at rest", ("SK210", "SK211", "SK212"), None)
    _check_animations(ctx, sub, bad_rest)


def _report(ctx: Ctx, sub: Subset, finite, shear, det, when: str, codes, skip) -> np.ndarray:
    """Report onsets (bad joints without a bad joint above) of each defect; returns bad mask."""
    tol = ctx.opts.tolerance
    nonfin, sheared, mirrored = ~finite, finite & (shear > tol), finite & (det < 0)
    for code, bad, val in zip(codes, (nonfin, sheared, mirrored), (None, shear, None)):
        if skip is not None:
            bad = bad & ~skip
        for k, more in _onsets(sub, bad):
            node = int(sub.nodes[k])
            extra = f" (and {more} joint{'s' if more > 1 else ''} below)" if more else ""
            fields = dict(node=ctx.label(node), when=when, more=extra)
            if val is not None:
                fields["value"] = float(val[k])
            ctx.add(code, f"/nodes/{node}", **fields)
    return nonfin | sheared | mirrored


def _onsets(sub: Subset, bad: np.ndarray) -> list[tuple[int, int]]:
    n = len(sub.nodes)
    top = np.full(n, -1, dtype=np.int64)  # the reported bad joint that covers each node
    counts: dict[int, int] = {}
    par = sub.parents.tolist()
    badj = bad & sub.joint
    for k in range(n):
        above = top[par[k]] if par[k] >= 0 else -1
        if badj[k]:
            if above < 0:
                top[k] = k
                counts[k] = 0
            else:
                top[k] = above
                counts[int(above)] += 1
        else:
            top[k] = above
    return sorted(counts.items())


def _check_animations(ctx: Ctx, sub: Subset, bad_rest: np.ndarray) -> None:
    by_anim: dict[int, list] = {}
    for tr in ctx.tracks:
        if sub.flat[tr.node] >= 0 and not ctx.rest.has_matrix[tr.node]:
            by_anim.setdefault(tr.anim, []).append(tr)
    for a, trs in sorted(by_anim.items()):
        times = np.unique(np.concatenate([tr.times for tr in trs]))
        cap = max(1, CHECK_BATCH_MATRICES // max(1, len(sub.nodes)))
        if len(times) > cap:
            times = times[np.linspace(0, len(times) - 1, cap).round().astype(np.int64)]
        finite, shear, det = _animated_measures(ctx, sub, trs, times)
        bad_any = (~finite | (shear > ctx.opts.tolerance) | (det < 0))
        first = np.where(bad_any.any(axis=0), bad_any.argmax(axis=0), 0)
        name = ctx.item("animations", a).get("name")
        label = f"animation {a}" + (f" {name!r}" if isinstance(name, str) and name else "")
        for code, bad, val in (("SK210", ~finite, None), ("SK213", finite & (shear > ctx.opts.tolerance), shear),
                               ("SK214", finite & (det < 0), None)):
            anyb = bad.any(axis=0) & ~bad_rest
            for k, more in _onsets(sub, anyb):
                f = int(first[k])
                node = int(sub.nodes[k])
                extra = f" (and {more} joint{'s' if more > 1 else ''} below)" if more else ""
                fields = dict(node=ctx.label(node), when=f"in {label} at t={times[f]:g}s", more=extra)
                if val is not None:
                    fields["value"] = float(val[f, k])
                ctx.add(code, f"/animations/{a}", **fields)


def _animated_measures(ctx: Ctx, sub: Subset, trs, times: np.ndarray):
    rest = ctx.rest
    f, m = len(times), len(sub.nodes)
    t = np.broadcast_to(rest.t[sub.nodes], (f, m, 3)).copy()
    r = np.broadcast_to(unit_quaternions(rest.r[sub.nodes]), (f, m, 4)).copy()
    s = np.broadcast_to(rest.s[sub.nodes], (f, m, 3)).copy()
    dest = {"translation": t, "rotation": r, "scale": s}
    with np.errstate(all="ignore"):
        for tr in trs:
            v = tr.sample(times)
            if v is None:
                continue
            dest[tr.path][:, sub.flat[tr.node]] = unit_quaternions(v) if tr.path == "rotation" else v
        local = transforms.compose(t, r, s)
        mat = rest.has_matrix[sub.nodes]
        if mat.any():
            local[:, mat] = rest.local_unit[sub.nodes[mat]]
        world = solve_fk(sub.parents, local)
    finite, shear, det, _ = measures(world)
    return finite, shear, det


FAMILIES = (("local-frames", check_local), ("world-frames", check_world))
