"""``skelcli fix``: safe, exact repairs, each tied to the rule it fixes.

Each repair reads the document through the one reader (``skelcli.reader`` via the loader) and
records its edits on an :class:`~skelcli.edit.Editor`; nothing is written here. A repair changes
only what its rule flags, with the same tolerance ``check`` uses, so every other byte stays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...file.accessors import COMPONENTS, quantum
from ...file.edit import Change, Editor, Refused
from ...model.fk import solve_fk
from ...model.transforms import UNIT_TOL
from . import strides
from .closing import closing_keys

if TYPE_CHECKING:
    from ...model.loader import Asset

TOL = 1e-5  # where a repair decides by itself (which IBM rows / rest values differ): float32 exact


def limit(code: str) -> float:
    """The rule's own noise threshold, as `check` applies it by default."""
    from ...rules import BY_CODE

    lim = BY_CODE[code].limit
    return TOL if lim is None else float(lim)


@dataclass
class Repair:
    """The outcome of one repair: what it changed and what it could not."""

    code: str
    name: str
    changes: list[Change] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)


def _write(ed: Editor, r: Repair, acc: int, raw: np.ndarray, rows) -> bool:
    """Write accessor rows in place; a refusal (sparse, compressed) is noted and the repair goes on."""
    try:
        ed.write_accessor(acc, raw, rows)
        return True
    except Refused as e:
        r.refused.append(str(e))
        return False


def _fmt(v) -> str:
    """Numbers for --diff: 6 significant digits; -0 shown as 0 (+ 0.0 turns -0.0 into 0.0)."""
    return "[" + ", ".join(f"{float(x) + 0.0:.6g}" for x in np.ravel(v)) + "]"


# ------------------------------------------------------------------ SK206
def rest_rotations(asset: Asset, ed: Editor, r: Repair) -> None:
    """Normalise non-unit node rotations (q / |q|)."""
    rest = asset.rest
    qlen = np.linalg.norm(rest.r, axis=-1)
    bad = (
        rest.has_rotation
        & ~rest.has_matrix
        & ~(np.abs(qlen - 1.0) <= max(limit("SK206"), UNIT_TOL))
    )
    for i in np.flatnonzero(bad).tolist():
        ptr = f"/nodes/{i}/rotation"
        if qlen[i] == 0:
            r.refused.append(f"{ptr}: a zero quaternion has no direction to normalise")
            continue
        q = (rest.r[i] / qlen[i]).tolist()
        ed.replace(ptr, q)
        r.changes.append(Change(r.code, ptr, _fmt(rest.r[i]), _fmt(q)))


# ------------------------------------------------------------------ SK601 / SK608
def _rotation_outputs(asset: Asset) -> dict[int, tuple[str, list[str]]]:
    """{output accessor: (interpolation, [sampler pointers])} of every rotation channel."""
    out: dict[int, tuple[str, list[str]]] = {}
    for clip in asset.reader.clips:
        for ch in clip.channels:
            if ch.path != "rotation":
                continue
            _, acc, interp = clip.sampler_refs[ch.sampler]
            if acc is None:
                continue
            ptr = f"/animations/{clip.index}/samplers/{ch.sampler}"
            prev = out.get(acc, (interp, []))
            if ptr not in prev[1]:
                prev[1].append(ptr)
            out[acc] = (interp, prev[1])
    return out


def _raw_rotations(asset: Asset, acc: int, ed: Editor):
    """(raw component values (count, 4), accessor info) of a VEC4 rotation output, or None."""
    info = asset.reader.accessor(acc)
    if info is None or info.type != "VEC4" or info.view is None:
        return None
    raw = asset.reader.read(acc, as_float=False)
    if raw is None:
        return None
    return ed.current(acc, np.asarray(raw)), info


def _to_float(raw: np.ndarray, info) -> np.ndarray:
    div = COMPONENTS[info.ctype][2]
    if info.ctype == 5126 or not info.normalized or div is None:
        return raw.astype(np.float64)
    return np.maximum(raw / div, -1.0)


def _divisor(ctype: int) -> float:
    """The normalization divisor of an integer component type (never asked of a float one)."""
    div = COMPONENTS[ctype][2]
    assert div is not None, ctype
    return div


def _from_float(q: np.ndarray, info) -> np.ndarray:
    """Floats in the accessor's own component type (normalized integers re-quantized)."""
    if info.ctype == 5126:
        return q.astype(np.float32)
    div = _divisor(info.ctype)
    return np.clip(np.round(q * div), -div, div).astype(COMPONENTS[info.ctype][0])


def rotation_keys(asset: Asset, ed: Editor, r: Repair) -> None:
    """Normalise non-unit rotation keys, in their own component type (tangents stay)."""
    for acc, (interp, samplers) in _rotation_outputs(asset).items():
        got = _raw_rotations(asset, acc, ed)
        if got is None:
            continue
        raw, info = got
        q = _to_float(raw, info)
        keys = np.arange(len(q))[1::3] if interp == "CUBICSPLINE" else np.arange(len(q))
        tol = max(limit("SK601"), UNIT_TOL)
        if info.ctype != 5126 and info.normalized:
            tol = max(tol, 2.0 * quantum(info.ctype))
        length = np.linalg.norm(q[keys], axis=-1)
        bad = keys[~(np.abs(length - 1.0) <= tol)]
        zero = bad[np.linalg.norm(q[bad], axis=-1) == 0]
        if zero.size:
            r.refused.append(
                f"/accessors/{acc}: {zero.size} zero quaternion key(s) (first element "
                f"{int(zero[0])}) cannot be normalised"
            )
        bad = bad[np.linalg.norm(q[bad], axis=-1) > 0]
        if not bad.size:
            continue
        new = raw.copy()
        new[bad] = _from_float(q[bad] / np.linalg.norm(q[bad], axis=-1, keepdims=True), info)
        if not _write(ed, r, acc, new, bad):
            continue
        k = int(bad[0])
        r.changes.append(
            Change(
                r.code,
                f"/accessors/{acc}",
                f"{bad.size} key(s) of {', '.join(samplers)}; element {k} {_fmt(q[k])}",
                _fmt(_to_float(new[k], info)),
            )
        )


def rotation_signs(asset: Asset, ed: Editor, r: Repair) -> None:
    """Make consecutive rotation keys sign-continuous (q -> -q, the same rotation): LINEAR keys
    for SK608, CUBICSPLINE keys with their in- and out-tangents for SK610."""
    want = {"SK608": "LINEAR", "SK610": "CUBICSPLINE"}[r.code]
    tol = limit(r.code)
    for acc, (interp, samplers) in _rotation_outputs(asset).items():
        if interp != want:
            continue
        got = _raw_rotations(asset, acc, ed)
        if got is None:
            continue
        raw, info = got
        per = 3 if interp == "CUBICSPLINE" else 1
        q = _to_float(raw, info)
        vals = q[1::3] if per == 3 else q
        if not len(vals):
            continue
        flip = np.zeros(len(vals), dtype=bool)
        prev = vals[0]
        for k in range(1, len(vals)):  # against the previous key as it will be written
            cur = vals[k]
            if np.dot(prev, cur) < -tol:
                flip[k] = True
                cur = -cur
            prev = cur
        if not flip.any():
            continue
        rows = (np.flatnonzero(flip)[:, None] * per + np.arange(per)).ravel()
        new = raw.copy()
        if info.ctype == 5126:
            new[rows] = -raw[rows]
        else:  # -(-128) is 127 (both are -1.0 / 1.0: the spec clamps -128 to -1.0)
            div = int(_divisor(info.ctype))
            new[rows] = -np.maximum(raw[rows], -div)
        if not _write(ed, r, acc, new, rows):
            continue
        r.changes.append(
            Change(
                r.code,
                f"/accessors/{acc}",
                f"{int(flip.sum())} key(s) of {', '.join(samplers)} "
                f"in the opposite hemisphere (first key {int(np.flatnonzero(flip)[0])})",
                "negated (the same rotations)",
            )
        )


# ------------------------------------------------------------------ SK503
def _weight_sets(asset: Asset) -> list[tuple[str, list[tuple[int, int]], int | None]]:
    """(primitive pointer, [(JOINTS_n, WEIGHTS_n)], joint count of its skin) per skinned primitive."""
    rd = asset.reader
    skin_of: dict[int, int] = {}
    for node in rd.array("nodes"):
        if isinstance(node, dict) and rd.ref(node.get("mesh"), "meshes") is not None:
            s = rd.ref(node.get("skin"), "skins")
            if s is not None:
                skin_of.setdefault(int(node["mesh"]), s)
    out = []
    for m, mesh in enumerate(rd.array("meshes")):
        prims = mesh.get("primitives", []) if isinstance(mesh, dict) else []
        for p, prim in enumerate(prims if isinstance(prims, list) else []):
            attrs = prim.get("attributes", {}) if isinstance(prim, dict) else {}
            sets, n = [], 0
            while isinstance(attrs, dict) and f"WEIGHTS_{n}" in attrs and f"JOINTS_{n}" in attrs:
                j, w = (
                    rd.ref(attrs[f"JOINTS_{n}"], "accessors"),
                    rd.ref(attrs[f"WEIGHTS_{n}"], "accessors"),
                )
                if j is None or w is None:
                    break
                sets.append((j, w))
                n += 1
            if sets:
                s = skin_of.get(m)
                out.append(
                    (
                        f"/meshes/{m}/primitives/{p}",
                        sets,
                        len(rd.skin_joints(s)) if s is not None else None,
                    )
                )
    return out


def skin_weights(asset: Asset, ed: Editor, r: Repair) -> None:
    """Normalise per-vertex weights in their component type (unsigned normalized: the sum is
    exactly the type's maximum, remainders to the largest fractions)."""
    from ..check.meshes import float32_sums

    done: set[tuple] = set()
    for prim, sets, nj in _weight_sets(asset):
        key = tuple(sets)
        if key in done:
            continue
        done.add(key)
        maybe_infos = [asset.reader.accessor(w) for _, w in sets]
        maybe_jinfos = [asset.reader.accessor(j) for j, _ in sets]
        raws = [asset.reader.read(w, as_float=False) for _, w in sets]
        raws = [
            None if x is None else ed.current(w, np.asarray(x)) for x, (_, w) in zip(raws, sets)
        ]
        joints = [asset.reader.read(j, as_float=False) for j, _ in sets]
        infos = [i for i in maybe_infos if i is not None]
        jinfos = [i for i in maybe_jinfos if i is not None]
        if len(infos) + len(jinfos) < 2 * len(sets) or any(x is None for x in raws + joints):
            continue
        if {i.type for i in infos + jinfos} != {"VEC4"} or len(
            {i.count for i in infos + jinfos}
        ) != 1:
            continue  # not VEC4 sets of one count: check reports the accessors, there is nothing to renormalise
        if len({(i.ctype, bool(i.normalized)) for i in infos}) != 1:
            r.refused.append(f"{prim}: weight sets of different component types")
            continue
        info = infos[0]
        raw = np.concatenate([np.asarray(x).reshape(info.count, 4) for x in raws], axis=1)
        jd = np.concatenate([np.asarray(x).reshape(info.count, 4) for x in joints], axis=1)
        w = _to_float(raw, info) if info.ctype != 5126 else raw.astype(np.float64)
        live = w != 0
        invalid = w < 0
        if nj is not None:
            invalid |= live & (jd >= nj)
        for c in range(1, jd.shape[1]):
            invalid[:, c] |= ((jd[:, :c] == jd[:, c : c + 1]) & live[:, :c]).any(axis=1) & live[
                :, c
            ]
        total, tol = float32_sums(w, ~invalid, limit("SK503"))  # check's (the validator's) test
        ncomp = w.shape[1]
        if info.ctype in (5121, 5123) and info.normalized:
            tol = np.maximum(tol, 0.5 * ncomp * quantum(info.ctype))
        bad = ~(np.abs(total - 1.0) <= tol)
        skip = bad & (invalid.any(axis=1) | (total <= 0))
        if skip.any():
            r.refused.append(
                f"{prim}: {int(skip.sum())} vertices left as they are (no positive weight, or "
                "invalid influences: SK501/SK502/SK504 first)"
            )
        rows = np.flatnonzero(bad & ~skip)
        if not rows.size:
            continue
        new = raw.copy()
        new[rows] = _normalised(w[rows], info)
        ok = True
        for k, (_, acc) in enumerate(sets):
            part = new[:, 4 * k : 4 * k + 4]
            changed = rows[(part[rows] != raw[rows, 4 * k : 4 * k + 4]).any(axis=1)]
            if changed.size:
                ok &= _write(ed, r, acc, part, changed)
        if not ok:
            continue
        v = int(rows[0])
        r.changes.append(
            Change(
                r.code,
                f"{prim}/attributes/WEIGHTS_0",
                f"{rows.size} vertices; vertex {v} sums to {total[v]:.6g}",
                f"{_to_float(new[v], info).sum():.6g}",
            )
        )


def _normalised(w: np.ndarray, info) -> np.ndarray:
    """Rows of weights scaled to sum 1, in the accessor's component type."""
    unit = w / w.sum(axis=1, keepdims=True)
    if info.ctype == 5126:
        return unit.astype(np.float32)
    top = int(_divisor(info.ctype))
    scaled = unit * top
    q = np.floor(scaled).astype(np.int64)
    short = top - q.sum(axis=1)
    order = np.argsort(-(scaled - q), axis=1, kind="stable")  # largest remainders first
    for i in range(len(q)):
        q[i, order[i, : short[i]]] += 1
    return q.astype(COMPONENTS[info.ctype][0])


# ------------------------------------------------------------------ SK305
def _worlds(asset: Asset, local: np.ndarray, parent: np.ndarray | None = None) -> np.ndarray:
    """Scene-global worlds of every node from ``local`` (N, 4, 4): the one FK (``solve_fk``)
    over the node graph in depth order; ``parent`` (N,) in place of the graph's parents."""
    g = asset.graph
    order = g.order
    flat = np.empty(len(order), dtype=np.int64)
    flat[order] = np.arange(len(order))
    par = (g.parent if parent is None else parent)[order]
    world = solve_fk(np.where(par >= 0, flat[np.maximum(par, 0)], -1), local[order])
    out = np.empty_like(local)
    out[order] = world
    return out


def _skin_ibm(asset: Asset, s: int) -> tuple[int | None, np.ndarray]:
    skin = asset.reader.item("skins", s)
    acc = asset.reader.ref(skin.get("inverseBindMatrices"), "accessors")
    return acc, asset.inverse_bind_matrices(s)


def _mismatched_skins(asset: Asset) -> set[int]:
    """Skins whose bind pose differs from the rest pose as `check` measures it (SK305: in scene
    space or in the skinned mesh node's), so a skin bound in its mesh node's space stays as it
    is; only the skin family that holds SK305 runs, on the document already read."""
    from ..check.findings import Options
    from ..check.lint import lint_families

    opts = Options(allow_outside=getattr(asset.doc, "allow_outside", False))
    return {
        int(f.pointer.split("/")[2])
        for f in lint_families(asset.doc, opts, ("skin-ibm",))
        if f.code == "SK305"
    }


def _invertible(m: np.ndarray) -> np.ndarray:
    """Which (…, 4, 4) affine matrices have a well-conditioned inverse."""
    basis = m[..., :3, :3]
    scale = np.maximum(np.abs(basis).max(axis=(-2, -1)), 1e-300)
    return np.isfinite(m).all(axis=(-2, -1)) & (np.abs(np.linalg.det(basis)) > 1e-9 * scale**3)


def recompute_ibm(asset: Asset, ed: Editor, r: Repair) -> None:
    """IBM(j) = inverse(rest world(j)) in scene space (SK305's reference: world · IBM = identity)."""
    world = _worlds(asset, asset.rest.local)
    users: dict[int, int] = {}
    for s in range(asset.nskins):
        acc = asset.reader.ref(
            asset.reader.item("skins", s).get("inverseBindMatrices"), "accessors"
        )
        if acc is not None:
            users[acc] = users.get(acc, 0) + 1
    flagged = _mismatched_skins(asset)
    for s in range(asset.nskins):
        if s not in flagged and "inverseBindMatrices" in asset.reader.item("skins", s):
            continue
        joints = asset.skin_joints(s)
        acc, old = _skin_ibm(asset, s)
        ok = _invertible(world[joints])
        if not ok.all():
            k = int(np.flatnonzero(~ok)[0])
            r.refused.append(
                f"/skins/{s}: joint node {joints[k]}'s rest world is singular (zero scale): no inverse"
            )
            continue
        new = np.linalg.inv(world[joints])
        new[:, 3] = [0, 0, 0, 1]
        f32 = new.astype(np.float32).astype(np.float64)
        scale = max(1.0, float(np.abs(new[:, :3, 3]).max()))
        rows = np.flatnonzero(np.abs(f32 - old).max(axis=(1, 2)) > TOL * scale)
        if not rows.size and acc is not None:
            continue
        col_major = np.swapaxes(new, 1, 2).reshape(len(joints), 16).astype(np.float32)
        ptr = f"/skins/{s}/inverseBindMatrices"
        info = asset.reader.accessor(acc) if acc is not None else None
        if (
            acc is not None
            and info is not None
            and info.ctype == 5126
            and info.type == "MAT4"
            and info.sparse is None
            and info.view is not None
            and info.count == len(joints)
            and users.get(acc) == 1
            and ed.writable(acc) is None
        ):  # in place
            ed.write_accessor(acc, col_major, rows)
            where = f"/accessors/{acc}"
        else:
            extra = {"name": f"skin {s} inverse bind matrices"} if acc is None else {}
            idx = ed.add_accessor(col_major, 5126, "MAT4", extra)
            ed.set(ptr, idx)
            where = f"{ptr} -> new accessor {idx}"
            rows = np.arange(len(joints))
        k = int(rows[0])
        r.changes.append(
            Change(
                r.code,
                where,
                f"{rows.size} of {len(joints)} matrices; joint {joints[k]} "
                f"translation {_fmt(old[k][:3, 3])}",
                _fmt(new[k][:3, 3]),
            )
        )


def rest_from_bind(asset: Asset, ed: Editor, r: Repair) -> None:
    """Joint rest TRS from the bind pose the IBMs encode: local = world(parent)^-1 · IBM^-1."""
    from ...model.transforms import compose, decompose

    rest, g = asset.rest, asset.graph
    bind: dict[int, np.ndarray] = {}
    flagged = _mismatched_skins(asset)
    for s in range(asset.nskins):
        if s not in flagged:
            continue
        joints = asset.skin_joints(s)
        _, ibm = _skin_ibm(asset, s)
        ok = _invertible(ibm)
        for k in np.flatnonzero(~ok).tolist():
            r.refused.append(
                f"/skins/{s}/inverseBindMatrices: matrix {k} (node {joints[k]}) is singular (SK303)"
            )
        for j, m in zip([j for j, g in zip(joints, ok) if g], np.linalg.inv(ibm[ok])):
            if j in bind and np.abs(bind[j] - m).max() > TOL * max(
                1.0, float(np.abs(m[:3, 3]).max())
            ):
                r.refused.append(
                    f"/nodes/{j}: two skins bind it at different places (kept the first)"
                )
                continue
            bind.setdefault(j, m)
    # world(n) = bind(n) for the bound joints: FK with each of them cut from its parent and
    # placed at its bind frame, then local(n) = world(parent)⁻¹ · bind(n)
    pinned, cut = rest.local.copy(), g.parent.copy()
    for n, m in bind.items():
        pinned[n], cut[n] = m, -1
    world = _worlds(asset, pinned, cut)
    local = rest.local.copy()
    for n, m in bind.items():
        p = int(g.parent[n])
        local[n] = m if p < 0 else np.linalg.inv(world[p]) @ m
    for n in sorted(bind):
        old, new = rest.local[n], local[n]
        scale = max(1.0, float(np.abs(new[:3, 3]).max()))
        if np.abs(old - new).max() <= TOL * scale:
            continue
        ptr = f"/nodes/{n}"
        if rest.has_matrix[n]:
            ed.replace(f"{ptr}/matrix", new.T.ravel().tolist())
            r.changes.append(Change(r.code, f"{ptr}/matrix", _fmt(old[:3, 3]), _fmt(new[:3, 3])))
            continue
        t, q, sc = decompose(new)
        if np.abs(compose(t, q, sc) - new).max() > TOL * scale:
            r.refused.append(
                f"{ptr}: its bind pose is not a TRS (shear) and the node has no matrix"
            )
            continue
        node = asset.reader.item("nodes", n)
        for key, val, default in (
            ("translation", t, [0, 0, 0]),
            ("rotation", q, [0, 0, 0, 1]),
            ("scale", sc, [1, 1, 1]),
        ):
            cur = np.asarray(node.get(key, default), dtype=np.float64)
            off = np.abs(cur - val).max()
            if key == "rotation":  # q and -q are the same rotation
                off = min(off, np.abs(cur + val).max())
            if off <= 1e-7 * max(1.0, float(np.abs(val).max())):
                continue
            ed.set(f"{ptr}/{key}", [float(x) for x in val])
            r.changes.append(Change(r.code, f"{ptr}/{key}", _fmt(cur), _fmt(val)))


# ------------------------------------------------------------------ SK308
def _skin_primitives(
    asset: Asset, s: int, r: Repair
) -> list[tuple[str, list[tuple[int, int]]]] | None:
    """The (JOINTS_n, WEIGHTS_n) sets of the meshes skin ``s`` deforms; None (refused) where a mesh
    is also used without this skin (its joint indices mean another joint list there)."""
    rd = asset.reader
    uses: dict[int, set] = {}
    for node in rd.array("nodes"):
        if isinstance(node, dict) and rd.ref(node.get("mesh"), "meshes") is not None:
            uses.setdefault(int(node["mesh"]), set()).add(rd.ref(node.get("skin"), "skins"))
    mine = sorted(m for m, skins in uses.items() if s in skins)
    for m in mine:
        if uses[m] != {s}:
            r.refused.append(
                f"/skins/{s}/joints: mesh {m} is also used without this skin: its joint "
                "indices cannot be renumbered for one skin only"
            )
            return None
    out = []
    for prim, sets, _ in _weight_sets(asset):
        if int(prim.split("/")[2]) in mine:
            out.append((prim, sets))
    return out


def duplicate_joints(asset: Asset, ed: Editor, r: Repair) -> None:
    """Remove repeated nodes from ``skin.joints`` where no vertex uses the repeat: later joint
    indices (JOINTS_n) and the IBMs move down by one per removed entry."""
    for s in range(asset.nskins):
        joints = asset.reader.skin_joints(s)
        first: dict[int, int] = {}
        dups = []
        for k, j in enumerate(joints):
            if j is not None and j in first:
                dups.append(k)
            elif j is not None:
                first[j] = k
        if not dups:
            continue
        ptr = f"/skins/{s}/joints"
        if None in joints:
            r.refused.append(f"{ptr}: an invalid joint reference (SK101/SK102 first)")
            continue
        nodes = [j for j in joints if j is not None]  # all of them, checked above
        prims = _skin_primitives(asset, s, r)
        if prims is None:
            continue
        n = len(joints)
        keep = np.array([k for k in range(n) if k not in set(dups)])
        remap = np.full(n, -1, dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        for k in dups:
            remap[k] = remap[first[nodes[k]]]  # a weightless reference goes to the first listing
        edits, used = [], None
        for prim, sets in prims:
            for j_acc, w_acc in sets:
                jd, wd = asset.reader.read(j_acc, as_float=False), asset.reader.read(w_acc)
                if jd is None or wd is None:
                    continue
                jd = np.asarray(jd).reshape(len(jd), -1)
                hit = np.isin(jd, dups) & (np.asarray(wd).reshape(len(wd), -1) != 0)
                if hit.any() and used is None:
                    v = int(np.flatnonzero(hit.any(axis=1))[0])
                    used = f"{prim}: vertex {v} is weighted to joint index {int(jd[v][hit[v]][0])}"
                edits.append((j_acc, jd))
        if used:
            r.refused.append(
                f"{ptr}: the repeat is used ({used}); removing it would change the skinning"
            )
            continue
        why = next((w for w in (ed.writable(j) for j, _ in edits) if w), None)
        if why:
            r.refused.append(f"{ptr}: {why}")
            continue
        done = set()
        for j_acc, jd in edits:
            if j_acc in done:
                continue
            done.add(j_acc)
            inside = jd < n
            new = np.where(inside, remap[np.minimum(jd, n - 1)], jd - len(dups))
            rows = np.flatnonzero((new != jd).any(axis=1))
            if rows.size:
                ed.write_accessor(j_acc, new, rows)
        _drop_ibms(asset, ed, s, keep, r)
        ed.replace(ptr, [int(nodes[k]) for k in keep])
        r.changes.append(Change(r.code, ptr, str(nodes), str([int(nodes[k]) for k in keep])))


def _drop_ibms(asset: Asset, ed: Editor, s: int, keep: np.ndarray, r: Repair) -> None:
    """The IBMs of the kept joints: compacted in place (count reduced) when only this skin
    uses the accessor, else a new accessor."""
    skin = asset.reader.item("skins", s)
    acc = asset.reader.ref(skin.get("inverseBindMatrices"), "accessors")
    if acc is None:
        return
    ibm = asset.inverse_bind_matrices(s)[keep]
    col_major = np.swapaxes(ibm, 1, 2).reshape(len(keep), 16).astype(np.float32)
    info = asset.reader.accessor(acc)
    shared = (
        sum(
            asset.reader.ref(x.get("inverseBindMatrices"), "accessors") == acc
            for x in asset.reader.array("skins")
            if isinstance(x, dict)
        )
        > 1
    )
    if info is not None and info.ctype == 5126 and ed.writable(acc) is None and not shared:
        full = asset.reader.read(acc, as_float=True)
        assert full is not None  # the IBMs were read above
        full = full.reshape(info.count, 4, 4)
        raw = np.swapaxes(full, 1, 2).reshape(info.count, 16).astype(np.float32)
        raw[: len(keep)] = col_major
        rows = np.flatnonzero(
            (raw != np.swapaxes(full, 1, 2).reshape(info.count, 16).astype(np.float32)).any(axis=1)
        )
        ed.write_accessor(acc, raw, rows)
        ed.trim(acc, len(keep))
        ed.replace(f"/accessors/{acc}/count", len(keep))
    else:
        ed.set(f"/skins/{s}/inverseBindMatrices", ed.add_accessor(col_major, 5126, "MAT4"))


# ------------------------------------------------------------------ the registry
FIXES: dict[str, tuple[str, Callable]] = {
    "SK206": ("normalise-rotations", rest_rotations),
    "SK601": ("normalise-rotation-keys", rotation_keys),
    "SK608": ("sign-continuous-rotation-keys", rotation_signs),
    "SK610": ("sign-continuous-cubic-keys", rotation_signs),
    "SK503": ("normalise-weights", skin_weights),
    "SK308": ("remove-duplicate-joints", duplicate_joints),
    "SK611": ("repack-animation-accessors", strides.sampler_strides),
    "SK801": ("add-closing-key", closing_keys),
}
OPTIONAL: dict[str, tuple[str, Callable]] = {  # SK305 has two opposite repairs: the user picks one
    "recompute-ibm": ("recompute-ibm", recompute_ibm),
    "rest-from-bind": ("rest-from-bind", rest_from_bind),
}


def plan(
    asset: Asset, codes: set[str], options: tuple[str, ...] = ()
) -> tuple[Editor, list[Repair]]:
    """Run the selected repairs (rule codes, plus the SK305 ``options``) on one asset."""
    from ...file.edit import Editor

    ed = Editor(asset.doc)
    repairs = []
    todo = [(c, *FIXES[c]) for c in FIXES if c in codes] + [
        ("SK305", *OPTIONAL[o]) for o in options
    ]
    for code, name, fn in todo:
        r = Repair(code, name)
        try:
            with np.errstate(all="ignore"):
                fn(asset, ed, r)
        except Refused as e:
            r.refused.append(str(e))
        repairs.append(r)
    return ed, repairs
