"""World rotations as products of local rotations (model.rigid's premise, the retarget's
``Motion``) equal the polar factors of the matrix FK wherever scales are uniform (random trees),
and the retarget reads the same motion that way as through the matrix FK."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skelcli.model.rigid import similarity, uniform
from skelcli.model.rotations import quat_angle, quat_conj, quat_mul, quat_to_matrix, rigid_quat

ROOT = Path(__file__).resolve().parent.parent


def _random_tree(rng, n: int) -> np.ndarray:
    """Parents of a random depth-sorted forest of ``n`` nodes (``parents[i] < i``)."""
    return np.array([-1] + [int(rng.integers(-1, i)) for i in range(1, n)])


def _recursive_world(parents, local):
    """World matrices by recursion from each node up to its root (no ordering assumed)."""
    memo: dict[int, np.ndarray] = {}

    def world(n: int) -> np.ndarray:
        if n not in memo:
            p = int(parents[n])
            memo[n] = local[:, n] if p < 0 else world(p) @ local[:, n]
        return memo[n]

    return np.stack([world(n) for n in range(len(parents))], axis=1)


@pytest.mark.parametrize("seed", range(25))
def test_motion_turns_and_positions_are_the_matrix_fk_on_random_trees(seed):
    """Products of local rotations (``Motion.turn``) equal the polar factor of recursive matrix
    FK, relative to any ancestor; positions equal its translations (uniform scales)."""
    from skelcli.commands.retarget.transfer import Motion

    rng = np.random.default_rng(seed)
    n, f = int(rng.integers(1, 40)), int(rng.integers(1, 6))
    parents = _random_tree(rng, n)
    t = rng.normal(size=(f, n, 3))
    r = rng.normal(size=(f, n, 4))
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    s = rng.uniform(0.2, 3.0, size=(f, n))
    local = np.zeros((f, n, 4, 4))
    local[..., :3, :3] = quat_to_matrix(r) * s[..., None, None]
    local[..., :3, 3] = t
    local[..., 3, 3] = 1.0
    want = _recursive_world(parents, local)
    nodes = rng.permutation(100)[:n]  # glTF node numbers of the columns
    motion = Motion(parents, {int(k): i for i, k in enumerate(nodes)}, (t, r, s))
    got = motion.positions([int(k) for k in nodes])
    size = max(1.0, float(np.abs(want[..., :3, 3]).max()))
    for node, i in got.col.items():
        j = int(np.flatnonzero(nodes == node)[0])
        assert np.abs(got.pos[:, i] - want[:, j, :3, 3]).max() < 1e-9 * size
    world_rot = rigid_quat(want[..., :3, :3])
    for j in range(n):
        ancestors = [-1]
        p = int(parents[j])
        while p >= 0:
            ancestors.append(p)
            p = int(parents[p])
        for a in ancestors:
            turn = motion.turn(int(nodes[a]) if a >= 0 else -1, int(nodes[j]))
            ref = (
                world_rot[:, j] if a < 0 else quat_mul(quat_conj(world_rot[:, a]), world_rot[:, j])
            )
            assert np.degrees(quat_angle(turn, ref)).max() < 1e-9
        others = [k for k in range(n) if k not in ancestors and k != j]
        for k in others[:3]:  # not above: no product of locals gives it
            assert motion.turn(int(nodes[k]), int(nodes[j])) is None


def test_motion_hand_computed_chain():
    """A root at (1, 0, 0) turned 90° about Z and scaled 2; a child 1 along its x; a grandchild
    turned 90° about X, 1 along its parent's y."""
    from skelcli.commands.retarget.transfer import Motion

    s2 = np.sqrt(0.5)
    t = np.array([[[1.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]]])
    r = np.array([[[0, 0, s2, s2], [0, 0, 0, 1.0], [s2, 0, 0, s2]]])
    s = np.array([[2.0, 1.0, 1.0]])
    motion = Motion(np.array([-1, 0, 1]), {10: 0, 11: 1, 12: 2}, (t, r, s))
    pos = motion.positions([12]).pos[0]
    assert np.allclose(pos, [[1, 0, 0], [1, 2, 0], [-1, 2, 0]])  # 2·Rz(90°)·(0, 1, 0) at the end
    assert np.allclose(np.abs(motion.turn(-1, 12)[0]), [0.5, 0.5, 0.5, 0.5])  # Rz(90°)·Rx(90°)
    assert np.allclose(np.abs(motion.turn(10, 12)[0]), [s2, 0, 0, s2])  # Rx(90°) below the root


def test_uniform_and_similarity():
    assert uniform(np.array([[2.0, 2.0, 2.0], [1.0, 1.0 + 5e-7, 1.0]]))
    assert not uniform(np.array([[1.0, 1.0, 1.1]]))
    assert not uniform(np.array([[-1.0, -1.0, -1.0]]))
    rot = quat_to_matrix(np.array([0.1, 0.2, 0.3, 0.9]) / np.linalg.norm([0.1, 0.2, 0.3, 0.9]))
    shear = np.eye(3)
    shear[0, 1] = 0.1
    bases = [3.0 * rot, np.eye(3), np.diag([1.0, 1.0, 2.0]), np.diag([1.0, 1.0, -1.0]), shear]
    q, sc, ok = similarity(np.stack([*bases, np.full((3, 3), np.nan), np.zeros((3, 3))]))
    assert ok.tolist() == [True, True, False, False, False, False, False]
    assert np.allclose(sc[:2], [3.0, 1.0]) and np.allclose(quat_to_matrix(q[0]), rot)


def test_retarget_reads_the_same_motion_through_quaternion_and_matrix_fk(monkeypatch, tmp_path):
    """The retarget's quaternion path against its matrix path (forced by calling every scale
    non-uniform) from a BVH, a VRMA and a glTF clip (the BVH's walk on the sample VRM) onto
    the VRM and an A-posed VRM 0.x facing -Z: the written tracks agree to rounding."""
    from rigvariants import vrm0_apose

    from skelcli.commands.retarget import transfer
    from skelcli.commands.retarget.solve import run_retarget
    from skelcli.commands.retarget.write import append_animations

    vrm = ROOT / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm"
    walk = ROOT / "fixtures" / "bvh" / "cmu_walk.bvh"
    walked = tmp_path / "walked.glb"
    walked.write_bytes(append_animations(run_retarget(str(walk), str(vrm)), str(walked))[0])
    apose = vrm0_apose(vrm, tmp_path / "apose.vrm")
    pairs = [(walk, vrm), (ROOT / "fixtures" / "vrm" / "test.vrma", vrm), (walked, apose)]
    for src, tgt in pairs:
        quick = run_retarget(str(src), str(tgt))
        with monkeypatch.context() as m:
            m.setattr(transfer, "uniform", lambda s: False)
            slow = run_retarget(str(src), str(tgt))
        for a, b in zip(quick.results, slow.results):
            assert [(x.node, x.path) for x in a.tracks] == [(x.node, x.path) for x in b.tracks]
            for x, y in zip(a.tracks, b.tracks):
                assert np.array_equal(x.times, y.times)
                if x.path == "rotation":  # float32 keys are 1e-8 off unit length: the polar
                    # factor of their matrices and their normalised product part by ~2e-6°
                    assert np.degrees(quat_angle(x.values, y.values)).max() < 1e-5
                else:
                    assert np.abs(x.values - y.values).max() < 1e-9
            assert a.floor.keys() == b.floor.keys()
            for k in a.floor:
                assert a.floor[k] == pytest.approx(b.floor[k], abs=1e-6)  # metres, float32 rests
