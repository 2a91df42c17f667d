"""The retarget's one-batch target rotations (``transfer.target_rotations``: fixed factors per
bone, ``Q`` cancelled, the source's local turns) against the transfer written out the long way
— every source world rotation by recursive FK, ``R_t = Q · R_s · T_s⁻¹ · Q⁻¹ · T_t``, then one
top-down pass over the target where undriven nodes keep their rest rotation relative to their
parent — on random rigs and random maps (bones that nest as the source's joints do, and bones
that do not), for glTF-like sources and VRMA sources (``VrmaTurns``)."""

from __future__ import annotations

import numpy as np
import pytest

from skelcli.commands.retarget.prepare import Reference
from skelcli.commands.retarget.rigs import Rig
from skelcli.commands.retarget.transfer import Motion, VrmaTurns, frame_rotation, target_rotations
from skelcli.model.humanoid.frame import Frame
from skelcli.model.rotations import quat_angle, quat_conj, quat_mul, quat_to_matrix, rigid_quat


def _unit(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _rig(rng, n: int, shuffled: bool, keys: dict[str, int]) -> Rig:
    depth_sorted = [-1] + [int(rng.integers(-1, i)) if i > 1 else 0 for i in range(1, n)]
    perm = rng.permutation(n) if shuffled else np.arange(n)
    parents = np.full(n, -1)
    for i, p in enumerate(depth_sorted):
        parents[perm[i]] = perm[p] if p >= 0 else -1
    local = np.tile(np.eye(4), (n, 1, 1))
    local[:, :3, :3] = quat_to_matrix(_unit(rng.normal(size=(n, 4))))
    local[:, :3, 3] = rng.normal(size=(n, 3))
    world = np.empty_like(local)
    for i in np.argsort([_depth(parents, k) for k in range(n)], kind="stable"):
        p = parents[i]
        world[i] = world[p] @ local[i] if p >= 0 else local[i]
    return Rig("x.gltf", "gltf", [f"j{i}" for i in range(n)], parents, world, keys, {})


def _depth(parents, k: int) -> int:
    d = 0
    while k >= 0:
        k, d = int(parents[k]), d + 1
    return d


def _reference(rng, n: int) -> Reference:
    axes = quat_to_matrix(_unit(rng.normal(size=4)))
    return Reference(Frame(axes, "+Z"), _unit(rng.normal(size=(n, 4))), np.zeros((n, 3)), None)


def _long_way(source, target, ref_s, ref_t, r_s: dict[str, np.ndarray], frames: int) -> dict:
    """driven target node -> local rotations, as the module doc states the transfer."""
    q = frame_rotation(ref_s, ref_t)
    rest = rigid_quat(target.rest_world[:, :3, :3])
    driven = {}
    for k, sn in source.bones.items():
        if k in target.bones and k in r_s:
            tn = target.bones[k]
            g = quat_mul(r_s[k], quat_conj(ref_s.rotations[sn])[None])
            driven[tn] = quat_mul(quat_mul(quat_mul(q, g), quat_conj(q)), ref_t.rotations[tn][None])
    world: dict[int, np.ndarray] = {}
    local = {}
    order = sorted(range(len(target.parents)), key=lambda k: _depth(target.parents, k))
    for n in order:
        p = int(target.parents[n])
        pw = world[p] if p >= 0 else np.tile(np.eye(4)[3], (frames, 1))
        if n in driven:
            world[n] = driven[n]
            local[n] = quat_mul(quat_conj(pw), driven[n])
        elif p < 0:
            world[n] = np.tile(rest[n], (frames, 1))
        else:
            world[n] = quat_mul(pw, quat_mul(quat_conj(rest[p]), rest[n])[None])
    return local


def _fk_rotations(parents, r):
    """World rotations (F, N, 4) of local unit rotations by recursion."""
    memo: dict[int, np.ndarray] = {}

    def w(k):
        if k not in memo:
            p = int(parents[k])
            memo[k] = r[:, k] if p < 0 else quat_mul(w(p), r[:, k])
        return memo[k]

    return np.stack([w(k) for k in range(len(parents))], axis=1)


@pytest.mark.parametrize("seed", range(30))
def test_batched_target_rotations_equal_the_long_way(seed):
    rng = np.random.default_rng(seed)
    ns, nt, frames = int(rng.integers(3, 30)), int(rng.integers(3, 30)), int(rng.integers(1, 5))
    k = int(rng.integers(1, min(ns, nt) + 1))
    keys = [f"b{i}" for i in range(k)]
    src_nodes = rng.permutation(ns)[:k]
    tgt_nodes = rng.permutation(nt)[:k]
    source = _rig(rng, ns, False, {b: int(n) for b, n in zip(keys, src_nodes)})
    target = _rig(rng, nt, True, {b: int(n) for b, n in zip(keys, tgt_nodes)})
    ref_s, ref_t = _reference(rng, ns), _reference(rng, nt)
    t = rng.normal(size=(frames, ns, 3))
    r = _unit(rng.normal(size=(frames, ns, 4)))
    motion = Motion(source.parents, {i: i for i in range(ns)}, (t, r, np.ones((frames, ns))))
    got = target_rotations(source, target, ref_s, ref_t, motion)
    world = _fk_rotations(source.parents, r)
    want = _long_way(
        source, target, ref_s, ref_t, {b: world[:, n] for b, n in source.bones.items()}, frames
    )
    assert set(got) == set(want)
    for n in want:
        assert np.degrees(quat_angle(got[n], want[n])).max() < 1e-8, n


@pytest.mark.parametrize("seed", range(15))
def test_vrma_turns_equal_three_vrm_worlds(seed):
    """``VrmaTurns`` against three-vrm's per-bone world rotations ``R(b) = R(up) · W_up⁻¹ · P ·
    q · W⁻¹ · W``, written out, and the batch against the long way from those worlds."""
    rng = np.random.default_rng(100 + seed)
    n, frames = int(rng.integers(2, 12)), 3
    parents = [-1] + [int(rng.integers(0, i)) for i in range(1, n)]
    rest = _unit(rng.normal(size=(n, 4)))
    up = {f"b{i}": (f"b{parents[i]}" if parents[i] >= 0 else None) for i in range(n)}
    par = {f"b{i}": (rest[parents[i]] if parents[i] >= 0 else np.eye(4)[3]) for i in range(n)}
    q = {f"b{i}": _unit(rng.normal(size=(frames, 4))) for i in range(n)}
    still = {f"b{i}" for i in range(n) if rng.random() < 0.3}
    local, world = {}, {}
    for i in range(n):
        b, u = f"b{i}", up[f"b{i}"]
        below = np.eye(4)[3] if u is None else quat_conj(rest[parents[i]])
        if b in still:
            local[b] = quat_mul(below, rest[i])
            nrm = np.tile(np.eye(4)[3], (frames, 1))
        else:
            local[b] = quat_mul(quat_mul(below, par[b])[None], q[b])
            nrm = quat_mul(quat_mul(par[b][None], q[b]), quat_conj(rest[i])[None])
        base = (
            np.tile(np.eye(4)[3], (frames, 1))
            if u is None
            else quat_mul(world[u], quat_conj(rest[parents[i]])[None])
        )
        world[b] = quat_mul(quat_mul(base, nrm), rest[i][None])
    turns = VrmaTurns(local, up, frames)
    for i in range(n):
        b = f"b{i}"
        assert np.degrees(quat_angle(turns.turn(None, b), world[b])).max() < 1e-9
        for j in range(n):  # relative to any bone, above it or not
            a = f"b{j}"
            rel = quat_mul(quat_conj(world[a]), world[b])
            assert np.degrees(quat_angle(turns.turn(a, b), rel)).max() < 1e-9
