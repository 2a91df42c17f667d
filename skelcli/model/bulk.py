"""Bulk (vectorised) versions of the per-node loops of the loader and the node graph.

Each function validates a whole glTF array at once with C-level passes (``map(type, ...)``,
numpy) and returns None whenever anything is irregular; the caller then runs its precise
per-node loop, which raises the exact error with its JSON pointer. So the fast path can
only ever accept what the per-node loop accepts, and errors are unchanged.
Tested against the per-node loops in tests/test_fast_paths.py.
"""

from __future__ import annotations

from itertools import chain

import numpy as np

_NUMBER_TYPES = frozenset({int, float})  # exact JSON types: bool is not a number here


def all_dicts(items: list) -> bool:
    return set(map(type, items)) <= {dict}


def names(nodes: list[dict]) -> list[str]:
    """``name`` of every node ('' when absent or not a string)."""
    return [v if type(v) is str else "" for v in map(dict.get, nodes, ["name"] * len(nodes))]


def numbers(nodes: list[dict], key: str, width: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(node indices, (k, width) float64 values) of every node with ``key``; None when
    any value is not an array of exactly ``width`` JSON numbers (``nodes`` are dicts)."""
    idx = [i for i, nd in enumerate(nodes) if key in nd]
    if not idx:
        return np.zeros(0, dtype=np.int64), np.zeros((0, width))
    vals = [nodes[i][key] for i in idx]
    if set(map(type, vals)) != {list} or set(map(len, vals)) != {width}:
        return None
    if not set(map(type, chain.from_iterable(vals))) <= _NUMBER_TYPES:
        return None
    try:
        arr = np.fromiter(chain.from_iterable(vals), np.float64, len(vals) * width).reshape(
            -1, width
        )
    except (OverflowError, ValueError):  # an integer too large for a float: the slow path decides
        return None
    if not np.isfinite(arr).all():  # inf from 1e999: the slow path gives the exact error
        return None
    return np.array(idx, dtype=np.int64), arr


def child_lists(nodes: list[dict]) -> tuple[np.ndarray, list[list[int]]] | None:
    """(parent of every node, children lists) when every ``children`` is a list of valid,
    distinct node indices, no node lists itself and no node has two parents; else None."""
    n = len(nodes)
    has = [i for i, nd in enumerate(nodes) if "children" in nd]
    lists = [nodes[i]["children"] for i in has]
    if not set(map(type, lists)) <= {list}:
        return None
    flat = list(chain.from_iterable(lists))
    if not set(map(type, flat)) <= {int}:
        return None
    try:
        c = np.array(flat, dtype=np.int64)
    except OverflowError:
        return None
    owner = np.repeat(np.array(has, dtype=np.int64), list(map(len, lists)))
    if c.size and ((c < 0).any() or (c >= n).any() or (c == owner).any()):
        return None
    if c.size and np.bincount(c, minlength=n).max() > 1:  # a node listed twice: two parents
        return None
    parent = np.full(n, -1, dtype=np.int64)
    parent[c] = owner
    kids: list[list[int]] = [[] for _ in range(n)]
    for i, lst in zip(has, lists):
        kids[i] = list(lst)
    return parent, kids


def depths(parent: np.ndarray) -> np.ndarray | None:
    """Depth of every node of a parent array (-1: root) by pointer jumping, O(n log depth);
    None if some node's ancestor chain never reaches a root (a loop)."""
    n = len(parent)
    depth = (parent >= 0).astype(np.int64)
    anc = parent.astype(np.int64, copy=True)
    for _ in range(max(n, 1).bit_length() + 1):
        live = np.flatnonzero(anc >= 0)
        if not live.size:
            return depth
        a = anc[live]
        depth[live] += depth[a]
        anc[live] = anc[a]
    return depth if not (anc >= 0).any() else None


def reachable(parent: np.ndarray, starts) -> np.ndarray:
    """Mask of every node at or below ``starts`` in an acyclic parent array."""
    mark = np.zeros(len(parent), dtype=bool)
    mark[np.asarray(list(starts), dtype=np.int64)] = True
    anc = parent.astype(np.int64, copy=True)
    for _ in range(max(len(parent), 1).bit_length() + 1):
        live = np.flatnonzero(anc >= 0)
        if not live.size:
            break
        a = anc[live]
        mark[live] |= mark[a]
        anc[live] = anc[a]
    return mark
