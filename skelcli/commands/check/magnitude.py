"""How much a frame defect matters: the largest vertex displacement it causes.

A frame (a 3x3 basis ``B``: a joint's world frame, a local scaled by its parent's world
basis, an inverse bind matrix's bind frame) is compared with its nearest *similarity*
(rotation times its mean singular value): ``E = U (Σ − mean σ) Vᵀ`` for ``B = U Σ Vᵀ``.
A point at local coordinates ``x`` then moves by ``|E x|`` in model units. The points are
the skinned mesh's vertices bound to the joint (or to its subtree, for defects inherited
below), placed by the rest pose in the joint's rest frame, each weighted by its skin weight
on those joints; a joint without such vertices uses its children's positions. The size is
reported in model units and as a fraction of the skeleton's extent (the largest side of the
bounding box of the skin's rest joint positions, or of its skinned mesh if larger).
"""

from __future__ import annotations

import numpy as np

from ...errors import AssetError
from ...file.fp import quiet
from ...model.transforms import inverse
from .context import Ctx
from .primitives import joint_sets, primitives

MAX_VERTICES = 65_536  # per skin; larger meshes are sampled evenly (the maximum moves little)


def blend(mats: np.ndarray, p: np.ndarray, idx: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Σ_c w_c · (mats[idx_c] · p) for (J, 4, 4) matrices and (V, 3) points (one influence at a
    time: (V, 3, 4) temporaries, never (V, C, 4, 4))."""
    out = np.zeros((len(p), 3))
    with quiet():
        for c in range(idx.shape[1]):
            m = mats[idx[:, c], :3, :]
            out += w[:, c, None] * (np.einsum("vij,vj->vi", m[:, :, :3], p) + m[:, :, 3])
    return out


def _scaled(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(b / its largest |entry|, that scale): finite, unit-sized input for the SVD (zeros where
    ``b`` is not finite), so huge or tiny frames neither overflow nor fail to converge."""
    b = np.where(
        np.isfinite(b).all(axis=(-2, -1))[..., None, None], np.asarray(b, dtype=np.float64), 0.0
    )
    big = np.abs(b).max(axis=(-2, -1), keepdims=True)
    big = np.where(big > 0, big, 1.0)
    return b / big, big


def similarity_error(b: np.ndarray) -> np.ndarray:
    """``B`` minus its nearest similarity, for (..., 3, 3) bases (zeros where not finite)."""
    b, big = _scaled(b)
    try:
        u, sv, vt = np.linalg.svd(b)
    except np.linalg.LinAlgError:
        return np.zeros_like(b)
    return big * (u @ ((sv - sv.mean(axis=-1, keepdims=True))[..., :, None] * vt))


def spread(b: np.ndarray) -> np.ndarray:
    """``|E|`` (operator norm of :func:`similarity_error`): max |σ − mean σ| of (..., 3, 3) bases."""
    b, big = _scaled(b)
    try:
        sv = np.linalg.svd(b, compute_uv=False)
    except np.linalg.LinAlgError:
        return np.zeros(b.shape[:-2])
    return big[..., 0, 0] * np.abs(sv - sv.mean(axis=-1, keepdims=True)).max(axis=-1)


def _widen(a: np.ndarray, width: int, fill) -> np.ndarray:
    """(V, C) influences padded with ``fill`` to ``width`` columns (np.pad, which is slow for
    small arrays, only where a primitive has fewer joint sets than the widest)."""
    return (
        a
        if a.shape[1] == width
        else np.pad(a, ((0, 0), (0, width - a.shape[1])), constant_values=fill)
    )


class SkinMesh:
    """The vertices a skin deforms: bind-space positions ``p`` (V, 3), their rest-pose skinned
    positions ``rest`` (V, 3), influences ``idx`` (V, C) into ``skin.joints`` and ``w`` (V, C)."""

    def __init__(self, p, rest, idx, w):
        self.p, self.rest, self.idx, self.w = p, rest, idx, w


def geometry(ctx: Ctx) -> Geometry:
    """The file's ``Geometry``, made on first use and kept on the context."""
    g = ctx.geometry
    if not isinstance(g, Geometry):
        g = ctx.geometry = Geometry(ctx)
    return g


class Geometry:
    """Per-file caches for finding sizes (``geometry(ctx)``)."""

    def __init__(self, ctx: Ctx):
        self.ctx = ctx
        self.sub, self.world = ctx.rest_world
        self._meshes: dict[int, SkinMesh | None] = {}
        self._clouds: dict[tuple[int, bool], tuple[np.ndarray, np.ndarray]] = {}
        self._skins_of: dict[int, list[int]] = {}
        for s in range(ctx.count("skins")):
            for j in set(ctx.skin_joints(s)):
                if j is not None:
                    self._skins_of.setdefault(j, []).append(s)

    # ------------------------------------------------------------ extents
    def extent(self, s: int) -> float:
        """The largest side of the bounding box of skin ``s``'s rest joint positions, or of its
        skinned mesh at rest if that is larger (a two-joint rig in a big mesh); 1 if both are empty."""
        joints = [j for j in self.ctx.skin_joints(s) if j is not None]
        pos = self.world[self.sub.flat[joints], :3, 3] if joints else np.zeros((0, 3))
        size = 0.0
        for pts in (pos, getattr(self.mesh(s), "rest", np.zeros((0, 3)))):
            pts = pts[np.isfinite(pts).all(axis=-1)]
            if len(pts):
                size = max(size, float(np.ptp(pts, axis=0).max()))
        return size if size > 1e-12 else 1.0

    def extent_of(self, node: int) -> float:
        skins = self._skins_of.get(node, [])
        return max((self.extent(s) for s in skins), default=1.0)

    # ------------------------------------------------------------ skinned vertices
    def mesh(self, s: int) -> SkinMesh | None:
        if s not in self._meshes:
            try:
                self._meshes[s] = self._read_mesh(s)
            except AssetError:  # the data rules report it (SK002)
                self._meshes[s] = None
        return self._meshes[s]

    def _read_mesh(self, s: int) -> SkinMesh | None:
        ctx = self.ctx
        meshes = sorted(
            {
                m
                for node in ctx.arr("nodes")
                if isinstance(node, dict)
                and ctx.ref(node.get("skin"), "skins") == s
                and (m := ctx.ref(node.get("mesh"), "meshes")) is not None
            }
        )
        ps: list[np.ndarray] = []
        idxs: list[np.ndarray] = []
        ws: list[np.ndarray] = []
        for m in meshes:
            for _, _, attrs in primitives(ctx, m):
                pa = ctx.ref(attrs.get("POSITION"), "accessors")
                info, sets = ctx.accessor(pa), joint_sets(ctx, attrs)
                if info is None or info.type != "VEC3" or not sets:
                    continue
                p = ctx.read(pa)
                js = [x for _, j, _ in sets if (x := ctx.read(j, as_float=False)) is not None]
                wts = [x for _, _, w in sets if (x := ctx.read(w)) is not None]
                if (
                    p is None
                    or len(js) + len(wts) < 2 * len(sets)
                    or any(len(x) != len(p) for x in js + wts)
                ):
                    continue
                ps.append(p)
                idxs.append(np.concatenate(js, axis=1).astype(np.int64))
                ws.append(np.concatenate(wts, axis=1))
        if not ps:
            return None
        width = max(i.shape[1] for i in idxs)
        p = np.concatenate(ps)
        idx = np.concatenate([_widen(i, width, 0) for i in idxs])
        w = np.concatenate([_widen(x, width, 0.0) for x in ws])
        if len(p) > MAX_VERTICES:
            keep = np.linspace(0, len(p) - 1, MAX_VERTICES).round().astype(np.int64)
            p, idx, w = p[keep], idx[keep], w[keep]
        joints = ctx.skin_joints(s)
        ok = (idx >= 0) & (idx < len(joints)) & np.isfinite(w)
        w = np.where(ok, w, 0.0)
        idx = np.where(ok, idx, 0)
        return SkinMesh(p, blend(self.skinning(s), p, idx, w), idx, w)

    def skinning(self, s: int) -> np.ndarray:
        """world(j)·IBM(j) at rest for every entry of ``skin.joints`` (identity where unusable)."""
        ctx = self.ctx
        joints = ctx.skin_joints(s)
        out = np.broadcast_to(np.eye(4), (len(joints), 4, 4)).copy()
        acc = ctx.ref(ctx.item("skins", s).get("inverseBindMatrices"), "accessors")
        info = ctx.accessor(acc)
        ibm = (
            ctx.read(acc)
            if info is not None and info.type == "MAT4" and info.ctype == 5126
            else None
        )
        ks = [k for k, j in enumerate(joints) if j is not None]
        if not ks:
            return out
        m = self.world[self.sub.flat[[j for j in joints if j is not None]]]
        if ibm is not None:  # one batched product: the same 4x4 products, joint by joint
            with_ibm = [i for i, k in enumerate(ks) if k < len(ibm)]
            if with_ibm:
                m[with_ibm] = m[with_ibm] @ ibm[[ks[i] for i in with_ibm]]
        fin = np.isfinite(m).all(axis=(1, 2))
        out[np.array(ks)[fin]] = m[fin]
        return out

    # ------------------------------------------------------------ points per joint
    def _subtree(self, k: int) -> np.ndarray:
        """Flat nodes of the subset at or below flat ``k``."""
        par = self.sub.parents
        mask = np.zeros(len(par), dtype=bool)
        mask[k] = True
        for i in range(k + 1, len(par)):
            if par[i] >= 0 and mask[par[i]]:
                mask[i] = True
        return mask

    def cloud(self, node: int, subtree: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(x, w): points bound to ``node`` (and, with ``subtree``, to the joints below it) in its
        rest frame, with their weights; its children's positions (weight 1) without a mesh."""
        key = (node, subtree)
        if key in self._clouds:
            return self._clouds[key]
        ctx, k = self.ctx, int(self.sub.flat[node])
        with quiet():
            inv = inverse(self.world[k]) if np.isfinite(self.world[k]).all() else None
        xs, ws = [], []
        if inv is not None and np.isfinite(inv).all():
            below = self._subtree(k) if subtree else None
            for s in self._skins_of.get(node, []):
                sm = self.mesh(s)
                if sm is None:
                    continue
                joints = ctx.skin_joints(s)
                member = np.array(
                    [
                        j is not None
                        and bool(below[self.sub.flat[j]] if below is not None else j == node)
                        for j in joints
                    ],
                    dtype=bool,
                )
                wv = np.where(member[sm.idx], sm.w, 0.0).sum(axis=1)
                sel = wv > 0
                if sel.any():
                    xs.append(sm.rest[sel] @ inv[:3, :3].T + inv[:3, 3])
                    ws.append(wv[sel])
        if not xs:
            kids = ctx.graph.children[node] if node < len(ctx.graph.children) else []
            pts = [ctx.rest.local_unit[c][:3, 3] for c in kids]
            xs, ws = [np.array(pts).reshape(-1, 3)], [np.ones(len(pts))]
        x, w = np.concatenate(xs), np.concatenate(ws)
        ok = np.isfinite(x).all(axis=1)
        self._clouds[key] = (x[ok], w[ok])
        return self._clouds[key]

    def displacement(self, node: int, e: np.ndarray, subtree: bool = True) -> float:
        """The largest weighted ``|E x|`` over ``node``'s points (0 without points)."""
        x, w = self.cloud(node, subtree)
        if not len(x):
            return 0.0
        with quiet():
            d = w * np.linalg.norm(x @ np.asarray(e).T, axis=-1)
        d = d[np.isfinite(d)]
        return float(d.max()) if len(d) else 0.0
