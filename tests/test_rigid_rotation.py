"""rigid_rotation: its SVD-free path (Björck's iteration for matrices near a scaled rotation)
equals the SVD polar factor; scaled, sheared, mirrored and degenerate matrices take the SVD."""

from __future__ import annotations

import numpy as np
import pytest

from skelcli.model.rotations import quat_to_matrix, rigid_rotation


def polar(m: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= np.where(d == 0, 1.0, d)[..., None]
    return u @ vt


@pytest.mark.parametrize("eps", [0.0, 1e-7, 1e-5, 4e-4])
def test_near_rotations_equal_the_svd_polar_factor(eps):
    rng = np.random.default_rng(3)
    q = rng.normal(size=(2000, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    m = quat_to_matrix(q * (1 + eps)) * rng.uniform(0.01, 100, size=(2000, 1, 1))
    r = rigid_rotation(m)
    assert np.abs(r - polar(m)).max() < 1e-12
    assert np.abs(np.swapaxes(r, 1, 2) @ r - np.eye(3)).max() < 1e-13


def test_other_matrices_take_the_svd():
    rng = np.random.default_rng(4)
    m = rng.normal(size=(500, 3, 3))  # sheared, non-uniformly scaled, half of them mirrored
    m[0] = np.diag([1.0, 2.0, 3.0])
    m[1] = np.diag([-1.0, 1.0, 1.0])
    np.testing.assert_allclose(rigid_rotation(m), polar(m), atol=1e-12)


def test_shapes_mixed_batches_and_input_left_alone():
    """One matrix, an empty batch, a (F, N) batch mixing both paths: shapes kept, the input not
    written to, every matrix as the SVD polar factor would give it on its own."""
    rng = np.random.default_rng(5)
    one = quat_to_matrix(np.array([0.1, 0.2, 0.3, 0.9])) * 2.0
    kept = one.copy()
    np.testing.assert_allclose(rigid_rotation(one), polar(one[None])[0], atol=1e-12)
    np.testing.assert_array_equal(one, kept)
    assert rigid_rotation(np.zeros((0, 3, 3))).shape == (0, 3, 3)
    q = rng.normal(size=(7, 5, 4))
    m = quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True)) * 3.0
    m[2, 1] = rng.normal(size=(3, 3))  # sheared: the SVD, the others Björck
    m[4, 3] = np.diag([1.0, 1.0, -1.0])
    r = rigid_rotation(m)
    assert r.shape == (7, 5, 3, 3)
    np.testing.assert_allclose(r, polar(m.reshape(-1, 3, 3)).reshape(m.shape), atol=1e-12)


def test_rigid_quat_is_matrix_to_quat_of_the_polar_factor():
    """rigid_quat's component-major path gives matrix_to_quat(rigid_rotation(m)) bit for bit,
    and a batch with one sheared matrix (the SVD) the same as well."""
    from skelcli.model.rotations import matrix_to_quat, rigid_quat

    rng = np.random.default_rng(6)
    q = rng.normal(size=(40, 9, 4)).astype(np.float32)  # float32: a little off unit length
    m = quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True)) * 0.7
    np.testing.assert_array_equal(rigid_quat(m), matrix_to_quat(rigid_rotation(m)))
    m[3, 2] = rng.normal(size=(3, 3))
    np.testing.assert_array_equal(rigid_quat(m), matrix_to_quat(rigid_rotation(m)))
    assert rigid_quat(np.eye(3)).tolist() == [0.0, 0.0, 0.0, 1.0]
    assert rigid_quat(np.zeros((0, 3, 3))).shape == (0, 4)
