"""The FK core: hand-computed chains, properties on random trees, batching, root, ᵐTₙ."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference import recursive_fk

from skelcli import solve_fk
from skelcli.errors import SkelcliError
from skelcli.model.fk import relative
from skelcli.model.transforms import compose, decompose, euler_to_quat, quat_to_matrix

S = math.sqrt(0.5)


def T(x, y, z):
    m = np.eye(4)
    m[:3, 3] = [x, y, z]
    return m


def Rz90():
    m = np.eye(4)
    m[:2, :2] = [[0, -1], [1, 0]]
    return m


def test_hand_computed_chain():
    # root: T(1,0,0)·Rz(90); mid: T(0,2,0)·S(2); tip: T(0,1,0)
    local = np.stack([T(1, 0, 0) @ Rz90(), T(0, 2, 0) @ np.diag([2, 2, 2, 1]), T(0, 1, 0)])
    w = solve_fk([-1, 0, 1], local)
    # mid sits at root + Rz90·(0,2,0) = (1,0,0) + (-2,0,0)
    assert np.allclose(w[1, :3, 3], [-1, 0, 0])
    # tip: mid + Rz90·2·(0,1,0) = (-1,0,0) + (-2,0,0)
    assert np.allclose(w[2, :3, 3], [-3, 0, 0])
    # tip basis: x̂ -> (0,2,0) (rotated and scaled by 2)
    assert np.allclose(w[2, :3, 0], [0, 2, 0])
    assert np.allclose(w[2, :3, :3] / 2, Rz90()[:3, :3])


def test_trs_compose_is_t_r_s():
    t, r, s = [1, 2, 3], [0, 0, S, S], [2, 3, 4]
    m = compose(np.array(t), np.array(r), np.array(s))
    expect = T(*t) @ Rz90() @ np.diag([*s, 1])
    assert np.allclose(m, expect)
    assert np.allclose(quat_to_matrix([S, 0, 0, S]), [[1, 0, 0], [0, 0, -1], [0, 1, 0]])


def test_decompose_roundtrip_and_mirror():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    s = rng.uniform(0.5, 2, size=(20, 3)) * np.where(rng.random((20, 1)) < 0.3, [-1, 1, 1], 1)
    m = compose(rng.normal(size=(20, 3)), q, s)
    t2, r2, s2 = decompose(m)
    assert np.allclose(compose(t2, r2, s2), m, atol=1e-12)


def test_euler_order_xyz_is_rx_ry_rz():
    q = euler_to_quat([90, 90, 0], "XYZ", degrees=True)
    rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    ry = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    assert np.allclose(quat_to_matrix(q), rx @ ry)
    q2 = euler_to_quat([90, 90, 0], "ZYX", degrees=True)
    assert np.allclose(quat_to_matrix(q2), ry @ rx)


def random_tree(rng, n):
    """A random tree in shuffled order, then depth-sorted; returns both forms."""
    parent = [-1] + [int(rng.integers(0, i)) for i in range(1, n)]
    perm = rng.permutation(n)  # shuffled node ids
    inv = np.argsort(perm)
    shuffled_parent = [-1 if parent[inv[k]] < 0 else int(perm[parent[inv[k]]]) for k in range(n)]
    return shuffled_parent


def random_locals(rng, n, frames=()):
    q = rng.normal(size=(*frames, n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return compose(rng.normal(size=(*frames, n, 3)), q, rng.uniform(0.5, 1.5, size=(*frames, n, 3)))


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.integers(1, 60), st.integers(0, 2**32 - 1))
def test_ordered_equals_recursive_on_shuffled_random_trees(n, seed):
    rng = np.random.default_rng(seed)
    sp = random_tree(rng, n)  # arbitrary order: children may precede parents
    local = random_locals(rng, n)
    ref = recursive_fk(sp, local)
    # depth sort exactly as the loader does: by (depth, original index)
    depth = np.zeros(n, dtype=int)
    for i in range(n):
        j, d = i, 0
        while sp[j] >= 0:
            j, d = sp[j], d + 1
        depth[i] = d
    order = np.lexsort((np.arange(n), depth))
    flat = np.empty(n, dtype=int)
    flat[order] = np.arange(n)
    parents = np.array([-1 if sp[o] < 0 else flat[sp[o]] for o in order])
    assert ((parents >= -1) & (parents < np.arange(n))).all()  # every parent before its children
    world = solve_fk(parents, local[order])
    assert np.allclose(world, ref[order], rtol=1e-12, atol=1e-12)


def test_batched_frames_equal_per_frame_and_root():
    rng = np.random.default_rng(7)
    parents = np.array([-1, 0, 0, 1, -1, 4, 3])
    local = random_locals(rng, 7, frames=(3, 5))
    root = random_locals(rng, 1, frames=(3, 5))[..., 0, :, :]
    w = solve_fk(parents, local, root=root)
    for a in range(3):
        for b in range(5):
            ref = recursive_fk(parents, local[a, b])
            ref = np.stack([root[a, b] @ m for m in ref])  # every root in root space
            assert np.allclose(w[a, b], ref, rtol=1e-12, atol=1e-12)


def test_non_level_sorted_parents():
    rng = np.random.default_rng(3)
    parents = [-1, 0, 1, 2, 0, -1, 5]  # DFS order, not level order; still parents[i] < i
    local = random_locals(rng, 7, frames=(4,))
    w = solve_fk(parents, local)
    for f in range(4):
        assert np.allclose(w[f], recursive_fk(parents, local[f]), rtol=1e-12, atol=1e-12)


def test_relative_transform():
    rng = np.random.default_rng(5)
    parents = [-1, 0, 1, 1]
    w = solve_fk(parents, random_locals(rng, 4))
    rel = relative(w, 1)
    assert np.allclose(rel[1], np.eye(4), atol=1e-12)
    assert np.allclose(w[1] @ rel[3], w[3], atol=1e-12)


def test_invalid_parents_rejected():
    with pytest.raises(SkelcliError, match="depth-sorted"):
        solve_fk([1, -1], np.broadcast_to(np.eye(4), (2, 4, 4)))
    with pytest.raises(SkelcliError, match="shape"):
        solve_fk([-1], np.eye(3))
