"""Skin rules: joint sets, common root, skeleton, scenes, inverse bind matrices, bind pose."""
from __future__ import annotations

import numpy as np

from ..document import is_int
from .context import Ctx
from .frames import measures, rest_world

CTYPE_NAMES = {5120: "BYTE", 5121: "UNSIGNED_BYTE", 5122: "SHORT", 5123: "UNSIGNED_SHORT",
               5125: "UNSIGNED_INT", 5126: "FLOAT"}


def _skins(ctx: Ctx):
    for s, skin in enumerate(ctx.arr("skins")):
        if isinstance(skin, dict):
            yield s, skin, f"/skins/{s}"


def _tops(ctx: Ctx) -> np.ndarray:
    """The root of every node's tree (one pass in depth order)."""
    g = ctx.graph
    top = np.arange(len(g.tree))
    tl, par = top.tolist(), g.tree.tolist()
    for i in g.order.tolist():
        if par[i] >= 0:
            tl[i] = tl[par[i]]
    return np.array(tl, dtype=np.int64)


def _subtree(ctx: Ctx, root: int) -> np.ndarray:
    mask = np.zeros(len(ctx.graph.tree), dtype=bool)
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
                ctx.add("SK308", f"{p}/joints/{k}", skin=s, node=ctx.label(j), first=f"{p}/joints/{first[j]}")
            else:
                first[j] = k
        valid = [j for j in joints if j is not None]
        tops = set(top[valid].tolist()) if valid else set()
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
    seen: dict[str, int] = {}
    done: set[int] = set()
    for k, j in enumerate(joints):
        if j is None or j in done:
            continue
        done.add(j)
        name = ctx.node_name(j)
        where = f"/nodes/{j}/name" if "name" in ctx.item("nodes", j) else f"/nodes/{j}"
        if not name:
            ctx.add("SK313", where, node=ctx.label(j), skin=s)
        elif name in seen:
            ctx.add("SK314", where, node=ctx.label(j), skin=s, other=ctx.label(seen[name]))
        else:
            seen[name] = j


def check_scenes(ctx: Ctx) -> None:
    g = ctx.graph
    for sc, scene in enumerate(ctx.arr("scenes")):
        if not isinstance(scene, dict):
            continue
        member = np.zeros(len(g.tree), dtype=bool)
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
        if info is None:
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
    tol = ctx.opts.tolerance
    finite, shear, det, norms = measures(m)
    usable = finite.copy()
    for k in range(min(len(m), len(joints))):
        j = joints[k]
        label = ctx.label(j) if j is not None else f"index {k}"
        if not finite[k]:
            ctx.add("SK302", ptr, k=k, node=label)
            continue
        if np.abs(m[k, 3] - [0, 0, 0, 1]).max() > tol:
            ctx.add("SK301", ptr, k=k, node=label, row="[" + ", ".join(f"{x:g}" for x in m[k, 3]) + "]")
            usable[k] = False
            continue
        scale = max(float(norms[k].max()), 1e-300)
        if not abs(det[k]) > 1e-9 * scale ** 3:
            ctx.add("SK303", ptr, k=k, node=label, det=float(det[k]))
            usable[k] = False
        elif shear[k] > tol:
            ctx.add("SK304", ptr, k=k, node=label, value=float(shear[k]))
    _check_bind_pose(ctx, s, ptr, m, usable, joints)


def _check_bind_pose(ctx: Ctx, s, ptr, ibm, usable, joints) -> None:
    """world(j) · IBM(j) should be the identity at rest (the mesh stays where it was bound),
    or the global transform of the skinned mesh node (with or without its own local, which
    skinning ignores) for exporters that bind in that space."""
    sub, world = rest_world(ctx)
    ks = [k for k in range(min(len(ibm), len(joints)))
          if joints[k] is not None and usable[k] and np.isfinite(world[sub.flat[joints[k]]]).all()]
    if not ks:
        return
    w = world[[sub.flat[joints[k]] for k in ks]]
    best = None
    for ref in _references(ctx, s):
        d = np.linalg.inv(ref) @ w @ ibm[ks]
        res = _mismatch(ctx, d, w, ibm[ks])
        if best is None or res[0].sum() < best[0].sum():
            best = res
        if not res[0].any():
            return
    bad, dt, angle, lin, size, d = best
    tol = ctx.opts.tolerance * 10
    if bad.any():
        score = dt / size + np.radians(angle) + lin
        worst = int(np.argmax(np.where(bad, score, -1)))
        rigid = bool((np.abs(d[:, :3, :3] - d[:1, :3, :3]).max() <= tol)
                 and (np.abs(d[:, :3, 3] - d[:1, :3, 3]).max() <= tol * size))
        kind = "the same offset for every joint: the mesh moves as a whole" if rigid else \
            "differs between joints: the mesh deforms at rest"
        ctx.add("SK305", ptr, n=int(bad.sum()), total=len(ks), node=ctx.label(joints[ks[worst]]),
                dt=float(dt[worst]), angle=float(angle[worst]), kind=kind)


def _mismatch(ctx: Ctx, d, w, ibm):
    """(bad mask, translation error, angle in degrees, linear error, size, d) of d vs identity."""
    inv = np.linalg.inv(ibm)
    size = max(1.0, float(np.abs(inv[:, :3, 3]).max()), float(np.abs(w[:, :3, 3]).max()))
    dt = np.linalg.norm(d[:, :3, 3], axis=-1)
    cosang = np.clip((np.trace(_orth(d[:, :3, :3]), axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.degrees(np.arccos(cosang))
    lin = np.abs(d[:, :3, :3] - np.eye(3)).max(axis=(-2, -1))
    tol = ctx.opts.tolerance * 10  # float32 data composed along a chain
    bad = ~((dt <= tol * size) & (lin <= tol))
    return bad, dt, angle, lin, size, d


def _references(ctx: Ctx, s: int) -> list[np.ndarray]:
    """Spaces a bind pose may be expressed in: scene space, and the global transform of the
    first node using skin ``s`` (with and without its own local transform)."""
    g, rest = ctx.graph, ctx.rest
    refs = [np.eye(4)]
    for n, node in enumerate(ctx.arr("nodes")):
        if isinstance(node, dict) and ctx.ref(node.get("skin"), "skins") == s:
            m, a = np.eye(4), int(g.tree[n])
            while a >= 0:
                m = rest.local[a] @ m
                a = int(g.tree[a])
            for ref in (m, m @ rest.local[n]):
                # the 4x4 is inverted: a 3x3 test misses a singular last row (LinAlgError)
                if np.isfinite(ref).all() and abs(np.linalg.det(ref[:3, :3])) > 1e-12 \
                        and abs(np.linalg.det(ref)) > 1e-12:
                    refs.append(ref)
            break
    return refs


def _orth(b: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(b, axis=-2, keepdims=True)
    return b / np.where(n > 0, n, 1.0)


def check_bones(ctx: Ctx) -> None:
    """Zero-length bones: a joint at the same rest position as its nearest joint ancestor."""
    if not ctx.joint_nodes:
        return
    sub, world = rest_world(ctx)
    pos = world[:, :3, 3]
    par = sub.parents.tolist()
    tol = ctx.opts.tolerance
    for s, skin, p in _skins(ctx):
        jset = sorted({j for j in ctx.skin_joints(s) if j is not None})
        if len(jset) < 2:
            continue
        isj = np.zeros(len(sub.nodes), dtype=bool)
        isj[sub.flat[jset]] = True
        near = [-1] * len(par)  # nearest joint strictly above, in flat indices
        for k in range(len(par)):
            q = par[k]
            near[k] = -1 if q < 0 else (q if isj[q] else near[q])
        near = np.array(near, dtype=np.int64)
        ks = sub.flat[jset]
        ks = ks[near[ks] >= 0]
        if not len(ks):
            continue
        with np.errstate(all="ignore"):
            size = max(1e-12, float(np.ptp(pos[sub.flat[jset]], axis=0).max()))
            dist = np.linalg.norm(pos[ks] - pos[near[ks]], axis=-1)
        for k in ks[np.isfinite(dist) & (dist <= tol * size)].tolist():
            j, a = int(sub.nodes[k]), int(sub.nodes[near[k]])
            node = ctx.item("nodes", j)
            key = next((f"/{name}" for name in ("matrix", "translation") if name in node), "")
            ctx.add("SK315", f"/nodes/{j}{key}", node=ctx.label(j), parent=ctx.label(a))


FAMILIES = (("skin-joints", check_joints), ("skin-scenes", check_scenes), ("skin-ibm", check_ibm),
            ("skin-bones", check_bones))

__all__ = ["FAMILIES", "is_int"]
