"""Skin rules: joint sets, common root, skeleton, scenes, inverse bind matrices, bind pose."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...errors import plural
from ...file.fp import quiet
from ...model.rest import bind_spaces
from ...model.skinning import bind_mismatch
from ...model.transforms import inverse
from .context import Ctx
from .frames import measures
from .magnitude import blend, geometry, similarity_error

CTYPE_NAMES = {
    5120: "BYTE",
    5121: "UNSIGNED_BYTE",
    5122: "SHORT",
    5123: "UNSIGNED_SHORT",
    5125: "UNSIGNED_INT",
    5126: "FLOAT",
}


def _skins(ctx: Ctx):
    for s, skin in enumerate(ctx.arr("skins")):
        if isinstance(skin, dict):
            yield s, skin, f"/skins/{s}"


def _tops(ctx: Ctx) -> np.ndarray:
    """The root of every node's tree (one pass in depth order)."""
    g = ctx.graph
    top = np.arange(len(g.parent))
    tl, par = top.tolist(), g.parent.tolist()
    for i in g.order.tolist():
        if par[i] >= 0:
            tl[i] = tl[par[i]]
    return np.array(tl, dtype=np.int64)


def _subtree(ctx: Ctx, root: int) -> np.ndarray:
    mask = np.zeros(len(ctx.graph.parent), dtype=bool)
    stack = [root]
    while stack:
        i = stack.pop()
        mask[i] = True
        stack.extend(ctx.graph.children[i])
    return mask


def check_joints(ctx: Ctx) -> None:
    top = _tops(ctx) if ctx.count("skins") else None
    for s, skin, p in _skins(ctx):
        joints = ctx.skin_joints(s)
        first: dict[int, int] = {}
        for k, j in enumerate(joints):
            if j is None:
                continue
            if j in first:
                ctx.add(
                    "SK308",
                    f"{p}/joints/{k}",
                    skin=s,
                    node=ctx.label(j),
                    first=f"{p}/joints/{first[j]}",
                )
            else:
                first[j] = k
        valid = [j for j in joints if j is not None]
        tops = set(top[valid].tolist()) if valid and top is not None else set()
        if joints and (len(tops) > 1 or len(valid) < len(joints)):
            detail = f" ({len(tops)} separate trees)" if len(tops) > 1 else " (unresolved joints)"
            ctx.add("SK306", f"{p}/joints", skin=s, detail=detail)
        sk = ctx.ref(skin.get("skeleton"), "nodes")
        if sk is not None and valid and not _subtree(ctx, sk)[valid].all():
            ctx.add("SK307", f"{p}/skeleton", node=ctx.label(sk), skin=s)
        if len(joints) > ctx.opts.max_joints:
            ctx.add("SK316", f"{p}/joints", skin=s, count=len(joints), limit=ctx.opts.max_joints)
        _check_names(ctx, s, p, joints)


def _check_names(ctx: Ctx, s: int, p: str, joints: list[int | None]) -> None:
    """One SK313 per skin (how many joints are unnamed), one SK314 per skin (the first clash)."""
    seen: dict[str, int] = {}
    done: set[int] = set()
    unnamed, clashes = [], []
    for _k, j in enumerate(joints):
        if j is None or j in done:
            continue
        done.add(j)
        name = ctx.node_name(j)
        if not name:
            unnamed.append(j)
        elif name in seen:
            clashes.append((j, seen[name]))
        else:
            seen[name] = j
    where = lambda j: f"/nodes/{j}/name" if "name" in ctx.item("nodes", j) else f"/nodes/{j}"  # noqa: E731
    if unnamed:
        n = len(unnamed)
        nodes = ", ".join(ctx.label(j) for j in unnamed[:3]) + (
            f" and {n - 3} more" if n > 3 else ""
        )
        ctx.add(
            "SK313",
            where(unnamed[0]),
            n=n,
            s="s" if n > 1 else "",
            have="have" if n > 1 else "has",
            skin=s,
            nodes=nodes,
        )
    if clashes:
        j, other = clashes[0]
        ctx.add(
            "SK314",
            where(j),
            node=ctx.label(j),
            skin=s,
            other=ctx.label(other),
            more=f" (and {len(clashes) - 1} more)" if len(clashes) > 1 else "",
        )


def check_scenes(ctx: Ctx) -> None:
    g = ctx.graph
    for sc, scene in enumerate(ctx.arr("scenes")):
        if not isinstance(scene, dict):
            continue
        member = np.zeros(len(g.parent), dtype=bool)
        stack = [n for n in (ctx.ref(v, "nodes") for v in ctx.arr("nodes", scene)) if n is not None]
        while stack:
            i = stack.pop()
            if not member[i]:
                member[i] = True
                stack.extend(g.children[i])
        for n in np.flatnonzero(member).tolist():
            node = ctx.item("nodes", n)
            s = ctx.ref(node.get("skin"), "skins")
            if s is None or "mesh" not in node:
                continue
            joints = [j for j in ctx.skin_joints(s) if j is not None]
            if joints and not member[joints].any():
                ctx.add("SK309", f"/nodes/{n}", node=ctx.label(n), scene=sc, skin=s)


def check_ibm(ctx: Ctx) -> None:
    for s, skin, p in _skins(ctx):
        acc = ctx.ref(skin.get("inverseBindMatrices"), "accessors")
        info = ctx.accessor(acc)
        if info is None or acc is None:  # (no accessor without a reference)
            continue
        ptr = f"{p}/inverseBindMatrices"
        joints = ctx.skin_joints(s)
        fmt_ok = info.type == "MAT4" and info.ctype == 5126
        if not fmt_ok:
            ctx.add("SK311", ptr, type=info.type, ctype=CTYPE_NAMES.get(info.ctype, info.ctype))
        if info.count < len(joints):
            ctx.add("SK310", ptr, count=info.count, skin=s, joints=len(joints))
        if info.view is not None:
            bv = ctx.item("bufferViews", info.view)
            if "byteStride" in bv:
                ctx.add("SK312", ptr, view=info.view)
        if fmt_ok:
            _check_ibm_data(ctx, s, ptr, acc, joints)


def _check_ibm_data(ctx: Ctx, s: int, ptr: str, acc: int, joints: list[int | None]) -> None:
    m = ctx.read(acc)
    if m is None:
        return
    finite, shear, det, norms = measures(m)
    usable = finite.copy()
    sheared = []  # (displacement, k, label): one SK304 per skin, the largest
    n = min(len(m), len(joints))
    with quiet():  # the per-joint tests, as arrays (the loop visits the flagged only)
        fin = finite[:n]
        bad_row = fin & (np.abs(m[:n, 3] - [0, 0, 0, 1]).max(axis=-1) > ctx.limit("SK301"))
        over = fin & ~bad_row & (shear[:n] > ctx.limit("SK304"))
    dets, big = det[:n].tolist(), norms[:n].max(axis=-1).tolist()
    singular = [False] * n
    for k in np.flatnonzero(fin & ~bad_row).tolist():
        scale = max(big[k], 1e-300)
        singular[k] = not abs(dets[k]) > 1e-9 * scale**3
    for k in np.flatnonzero(~fin | bad_row | over | np.array(singular, dtype=bool)).tolist():
        j = joints[k]
        label = ctx.label(j) if j is not None else f"index {k}"
        if not finite[k]:
            ctx.add("SK302", ptr, k=k, node=label)
            continue
        if bad_row[k]:
            ctx.add(
                "SK301", ptr, k=k, node=label, row="[" + ", ".join(f"{x:g}" for x in m[k, 3]) + "]"
            )
            usable[k] = False
            continue
        if singular[k]:
            ctx.add("SK303", ptr, k=k, node=label, det=float(det[k]))
            usable[k] = False
        elif over[k]:
            sheared.append((_ibm_size(ctx, m[k], j), k, label))
    if sheared:
        disp, k, label = max(sheared, key=lambda x: (x[0], shear[x[1]]))
        n = len(sheared)
        ctx.add_sized(
            "SK304",
            ptr,
            disp,
            geometry(ctx).extent(s),
            k=k,
            node=label,
            value=float(shear[k]),
            more=f" (and {n - 1} more)" if n > 1 else "",
        )
    _check_bind_pose(ctx, s, ptr, m, usable, joints)


def _ibm_size(ctx: Ctx, ibm: np.ndarray, j: int | None) -> float:
    """The displacement of the bind frame inv(IBM) against its nearest similarity, at the
    vertices bound to the joint (its rest frame stands in for the bind frame)."""
    if j is None:
        return 0.0
    with quiet():
        e = similarity_error(inverse(ibm)[:3, :3])
    return geometry(ctx).displacement(j, e, subtree=False)


def _check_bind_pose(ctx: Ctx, s, ptr, ibm, usable, joints) -> None:
    """world(j) · IBM(j) should be the identity at rest (the mesh stays where it was bound),
    or the global transform of the skinned mesh node (with or without its own local, which
    skinning ignores) for exporters that bind in that space."""
    sub, world = ctx.rest_world
    wfin, flat, ok = (
        np.isfinite(world).all(axis=(1, 2)).tolist(),
        sub.flat.tolist(),
        usable.tolist(),
    )
    ks = [
        k
        for k in range(min(len(ibm), len(joints)))
        if joints[k] is not None and ok[k] and wfin[flat[joints[k]]]
    ]
    if not ks:
        return
    w = world[[sub.flat[joints[k]] for k in ks]]
    ibk = ibm[ks]
    found = bind_mismatch(
        w, ibk, bind_spaces(ctx.reader, s), ctx.limit("SK305"), ctx.quantized_skin(s)
    )
    bad, dt, angle, lin, size, d = found.bad, found.dt, found.angle, found.lin, found.size, found.d
    tol = ctx.limit("SK305")
    if bad.any():
        score = dt / size + np.radians(angle) + lin
        worst = int(np.argmax(np.where(bad, score, -1)))
        rigid = bool(
            (np.abs(d[:, :3, :3] - d[:1, :3, :3]).max() <= tol)
            and (np.abs(d[:, :3, 3] - d[:1, :3, 3]).max() <= tol * size)
        )
        kind = (
            "the same offset for every joint: the mesh moves as a whole"
            if rigid
            else "differs between joints: the mesh deforms at rest"
        )
        before = len(ctx.findings)
        ctx.add_sized(
            "SK305",
            ptr,
            _bind_size(ctx, s, ks, d, ibm),
            geometry(ctx).extent(s),
            related_nodes=tuple(sorted({joints[ks[k]] for k in np.flatnonzero(bad).tolist()})),
            n=int(bad.sum()),
            total=len(ks),
            node=ctx.label(joints[ks[worst]]),
            dt=float(dt[worst]),
            angle=float(angle[worst]),
            kind=kind,
        )
        if len(ctx.findings) > before:  # reported (not below the visibility floor)
            ctx.bind_mismatch[s] = BindMismatch(ks, w @ ibk, ibm, {})


class BindMismatch(NamedTuple):
    """A skin whose SK305 finding was reported: what SK401/SK402 weigh their transforms with."""

    ks: list[int]  # joint indices measured
    d: np.ndarray  # world(j)·IBM(j) at rest, scene space, per joint in ks
    ibm: np.ndarray
    # skinned node (-1: none) -> the mismatch with its ignored transform applied (-1: as the
    # spec skins it), measured once
    applied: dict[int, float]


def ignored_transform_gain(
    ctx: Ctx, s: int, node: int, applied: np.ndarray
) -> tuple[float, float, float]:
    """(mismatch as the spec skins it, mismatch with ``applied`` — ``node``'s ignored global
    transform — put back, the skin's extent): the largest vertex distance from the bind pose
    at rest, each in the bind space (scene, node parent, node) that fits it best."""
    bm = ctx.bind_mismatch[s]
    for key, m in ((-1, np.eye(4)), (node, applied)):
        if key not in bm.applied:
            d = m @ bm.d
            bm.applied[key] = min(
                _bind_size(ctx, s, bm.ks, inverse(ref) @ d, bm.ibm)
                for ref in bind_spaces(ctx.reader, s)
            )
    return bm.applied[-1], bm.applied[node], geometry(ctx).extent(s)


def _bind_size(ctx: Ctx, s: int, ks: list[int], d: np.ndarray, ibm: np.ndarray) -> float:
    """The largest distance a vertex moves from its bind position when the rig is posed at rest
    (``d`` = ref⁻¹·world·IBM per joint in ``ks``); without a mesh, at the joints' children."""
    sm = geometry(ctx).mesh(s)
    dev = np.zeros((len(ctx.skin_joints(s)), 4, 4))
    dev[ks] = d - np.eye(4)
    with quiet():
        if sm is not None:
            dist = np.linalg.norm(blend(dev, sm.p, sm.idx, sm.w), axis=-1)
        else:
            dist = []
            joints = ctx.skin_joints(s)
            for i, k in enumerate(ks):
                node = joints[k]
                assert node is not None  # ks: the joints with a node
                x, _ = geometry(ctx).cloud(node, subtree=False)
                q = np.c_[x, np.ones(len(x))] @ inverse(ibm[k]).T  # the children at bind
                dist.append(
                    np.linalg.norm((q @ (d[i] - np.eye(4)).T)[:, :3], axis=-1).max(initial=0.0)
                )
                dist.append(np.linalg.norm(d[i, :3, 3]))  # the joint itself
            dist = np.array(dist)
    dist = np.asarray(dist)[np.isfinite(dist)]
    return float(dist.max()) if len(dist) else 0.0


def check_bones(ctx: Ctx) -> None:
    """Zero-length bones: a joint at the same rest position as its nearest joint ancestor."""
    if not ctx.joint_nodes:
        return
    sub, world = ctx.rest_world
    pos = world[:, :3, 3]
    par = sub.parents.tolist()
    tol = ctx.limit("SK315")
    for s, _skin, _p in _skins(ctx):
        jset = sorted({j for j in ctx.skin_joints(s) if j is not None})
        if len(jset) < 2:
            continue
        isj = np.zeros(len(sub.nodes), dtype=bool)
        isj[sub.flat[jset]] = True
        above = [-1] * len(par)  # nearest joint strictly above, in flat indices
        for k in range(len(par)):
            q = par[k]
            above[k] = -1 if q < 0 else (q if isj[q] else above[q])
        near = np.array(above, dtype=np.int64)
        ks = sub.flat[jset]
        ks = ks[near[ks] >= 0]
        if not len(ks):
            continue
        with quiet():
            size = max(1e-12, float(np.ptp(pos[sub.flat[jset]], axis=0).max()))
            dist = np.linalg.norm(pos[ks] - pos[near[ks]], axis=-1)
        zero = ks[np.isfinite(dist) & (dist <= tol * size)].tolist()
        if zero:  # one per skin: the first, and how many more
            k = zero[0]
            j, a = int(sub.nodes[k]), int(sub.nodes[near[k]])
            node = ctx.item("nodes", j)
            key = next((f"/{name}" for name in ("matrix", "translation") if name in node), "")
            ctx.add(
                "SK315",
                f"/nodes/{j}{key}",
                node=ctx.label(j),
                parent=ctx.label(a),
                more=f" (and {plural(len(zero) - 1, 'more joint')})" if len(zero) > 1 else "",
            )


FAMILIES = (
    ("skin-joints", check_joints),
    ("skin-scenes", check_scenes),
    ("skin-ibm", check_ibm),
    ("skin-bones", check_bones),
)
