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
