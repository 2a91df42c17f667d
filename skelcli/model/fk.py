"""Forward kinematics: world(n) = world(parent(n)) · local(n), one ordered pass.

``solve_fk`` is batched over any leading dimensions (frames) and processes one depth
level per step, so the Python loop runs ``depth`` times, never once per frame.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SkelcliError
from . import bulk, kernels
from .kernels import c_solve as _c_solve


def levels_of(parents: np.ndarray) -> list[np.ndarray | slice]:
    """Node groups by depth; contiguous slices when the array is level-sorted."""
    depth = bulk.depths(parents)
    assert depth is not None  # parents[i] < i: never a loop
    order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[order], np.arange(int(depth.max(initial=0)) + 2))
    groups: list[np.ndarray | slice] = []
    sorted_levels = bool((np.diff(depth) >= 0).all())
    for d in range(len(bounds) - 1):
        a, b = int(bounds[d]), int(bounds[d + 1])
        groups.append(slice(a, b) if sorted_levels else order[a:b])
    return groups


def check_parents(parents, n: int) -> np.ndarray:
    p = np.asarray(parents)
    if p.ndim != 1 or len(p) != n or p.dtype.kind not in "iu":
        raise SkelcliError(f"parents must be a 1-D integer array of length {n}")
    p = p.astype(np.int64)
    if n and ((p >= np.arange(n)).any() or (p < -1).any()):
        raise SkelcliError("parents must be depth-sorted: -1 <= parents[i] < i")
    return p


def solve_fk(parents, local: np.ndarray, root: np.ndarray | None = None) -> np.ndarray:
    """World transforms (..., N, 4, 4) from locals (..., N, 4, 4).

    ``parents[i] < i`` (root = -1). ``root`` (..., 4, 4), if given, is the transform of
    the space the roots live in: world(r) = root · local(r).

    Uses the compiled kernel when it is active (one pass over nodes per frame, full 4x4
    products, about 10x faster than numpy), else :func:`solve_fk_numpy`; the two agree to
    rounding, about 1e-14 relative (numpy's matmul goes through BLAS; see
    tests/test_kernel.py and BENCHMARKS.md).
    """
    if (
        _c_solve is not None
        and root is None
        and type(local) is np.ndarray
        and type(parents) is np.ndarray
        and local.dtype == np.float64
        and parents.dtype == np.int64
        and local.ndim >= 3
        and local.shape[-2:] == (4, 4)
        and parents.ndim == 1
        and len(parents) == local.shape[-3]
        and local.flags.c_contiguous
        and parents.flags.c_contiguous
    ):
        # the common case (float64 locals, int64 parents, no root), straight into the C function
        # without numpy checks: the shapes above fit, and the C side checks its buffers and
        # validates parents before computing anything (a ValueError here is the parents)
        world = np.empty(local.shape)
        try:
            _c_solve(world, local, parents, None, math.prod(local.shape[:-3]), len(parents))
        except ValueError:
            raise SkelcliError("parents must be depth-sorted: -1 <= parents[i] < i") from None
        return world
    local, root, p = _prepare(parents, local, root)
    if not kernels.active:
        return _solve_numpy(p, local, root)
    n = local.shape[-3]
    batch = (
        local.shape[:-3] if root is None else np.broadcast_shapes(local.shape[:-3], root.shape[:-2])
    )
    lc = np.ascontiguousarray(np.broadcast_to(local, (*batch, n, 4, 4)))
    rc = None if root is None else np.ascontiguousarray(np.broadcast_to(root, (*batch, 4, 4)))
    return kernels.solve(lc, np.ascontiguousarray(p), rc)


def _prepare(parents, local, root):
    local = np.asarray(local, dtype=np.float64)
    root = None if root is None else np.asarray(root, dtype=np.float64)
    if local.ndim < 3 or local.shape[-2:] != (4, 4):
        raise SkelcliError(f"local must have shape (..., N, 4, 4), got {local.shape}")
    if root is not None and (root.ndim < 2 or root.shape[-2:] != (4, 4)):
        raise SkelcliError(f"root must have shape (..., 4, 4), got {root.shape}")
    return local, root, check_parents(parents, local.shape[-3])


def solve_fk_numpy(parents, local: np.ndarray, root: np.ndarray | None = None) -> np.ndarray:
    """The numpy implementation of :func:`solve_fk`: one stacked matmul per depth level."""
    local, root, p = _prepare(parents, local, root)
    return _solve_numpy(p, local, root)


def _solve_numpy(p: np.ndarray, local: np.ndarray, root: np.ndarray | None) -> np.ndarray:
    n = local.shape[-3]
    world = np.empty(
        np.broadcast_shapes(
            local.shape, (*root.shape[:-2], 1, 4, 4) if root is not None else local.shape
        )
    )
    world[...] = local
    if n == 0:
        return world
    for g in levels_of(p):
        par = p[g]
        if isinstance(g, slice) and par[0] < 0:
            roots = g
            if root is not None:
                world[..., roots, :, :] = root[..., None, :, :] @ world[..., roots, :, :]
            continue
        has = par >= 0
        if not has.all():  # only in unsorted-level input: a root mixed into a level
            idx = np.asarray(g) if not isinstance(g, slice) else np.arange(g.start, g.stop)
            if root is not None:
                r = idx[~has]
                world[..., r, :, :] = root[..., None, :, :] @ world[..., r, :, :]
            g, par = idx[has], par[has]
        world[..., g, :, :] = world[..., par, :, :] @ world[..., g, :, :]
    return world


def relative(world: np.ndarray, m: int | np.ndarray) -> np.ndarray:
    """ᵐTₙ = world(m)⁻¹ · world(n) for every n; ``m`` a flat index or a (..., 4, 4) transform."""
    wm = world[..., m, :, :] if isinstance(m, (int, np.integer)) else np.asarray(m)
    return np.linalg.inv(wm)[..., None, :, :] @ world
