"""FK implementations measured against each other by benchmarks/run.py (target 1).

Only ``loop`` (the reference baseline) and what skelcli.solve_fk does are used by the
library; the others are the approaches that were measured and not chosen.
"""

from __future__ import annotations

import itertools

import numpy as np


def loop(parents, local):
    """The straightforward ordered loop: one batched 4x4 matmul per joint over all frames."""
    world = np.empty_like(local)
    for i, p in enumerate(np.asarray(parents).tolist()):
        world[..., i, :, :] = (
            local[..., i, :, :] if p < 0 else world[..., p, :, :] @ local[..., i, :, :]
        )
    return world


def levels(parents):
    depth = np.zeros(len(parents), dtype=np.int64)
    for i, p in enumerate(np.asarray(parents).tolist()):
        if p >= 0:
            depth[i] = depth[p] + 1
    order = np.argsort(depth, kind="stable")
    cuts = np.searchsorted(depth[order], np.arange(depth.max() + 2))
    return [order[a:b] for a, b in itertools.pairwise(cuts)]


def soa_affine(parents, local):
    """Frames-last structure of arrays, affine 3x4 only: per depth level, 9 broadcast
    multiply-adds over (level, 3, 4, frames) arrays (no per-matrix overhead)."""
    parents = np.asarray(parents)
    f, n = local.shape[0], local.shape[1]
    a = np.ascontiguousarray(np.moveaxis(local[..., :3, :], 0, -1))  # (N, 3, 4, F)
    w = np.empty_like(a)
    for g in levels(parents):
        par = parents[g]
        roots = par < 0
        if roots.any():
            w[g[roots]] = a[g[roots]]
            g, par = g[~roots], par[~roots]
            if not len(g):
                continue
        pw, b = w[par], a[g]
        out = pw[:, :, 0:1, :] * b[:, None, 0, :, :]
        out += pw[:, :, 1:2, :] * b[:, None, 1, :, :]
        out += pw[:, :, 2:3, :] * b[:, None, 2, :, :]
        out[:, :, 3, :] += pw[:, :, 3, :]
        w[g] = out
    world = np.empty((f, n, 4, 4))
    world[..., :3, :] = np.moveaxis(w, -1, 0)
    world[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    return world


def numpy_levels(parents, local):
    """skelcli's numpy path: one stacked matmul per depth level (the fallback)."""
    from skelcli.model import fk

    return fk.solve_fk_numpy(parents, local)
