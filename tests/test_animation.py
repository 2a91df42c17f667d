"""Animation sampling against values computed by hand from glTF 2.0 Appendix C."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import GEN
from reference import sample_one

import skelcli
from skelcli.model.sampling import clip_times, sample, slerp

S = math.sqrt(0.5)


def test_step():
    times = np.array([0.0, 1.0, 2.0])
    vals = np.array([[0.0], [10.0], [20.0]])
    got = sample(times, vals, "STEP", [-1, 0, 0.5, 0.999, 1.0, 1.5, 2.0, 3.0])
    assert got[:, 0].tolist() == [0, 0, 0, 0, 10, 10, 20, 20]


def test_linear_and_clamping():
    times = np.array([1.0, 3.0])
    vals = np.array([[0.0, 4.0], [2.0, 0.0]])
    got = sample(times, vals, "LINEAR", [0.0, 1.0, 1.5, 2.0, 3.0, 9.0])
    assert np.allclose(got, [[0, 4], [0, 4], [0.5, 3], [1, 2], [2, 0], [2, 0]])


def test_slerp_halfway_90_degrees():
    # identity to 90° about Z: halfway is 45° about Z
    q = sample(
        np.array([0.0, 1.0]), np.array([[0, 0, 0, 1], [0, 0, S, S]]), "LINEAR", [0.5], rotation=True
    )
    c, s = math.cos(math.pi / 8), math.sin(math.pi / 8)
    assert np.allclose(q[0], [0, 0, s, c], atol=1e-12)


def test_slerp_takes_shortest_arc():
    # q1 = -(90° about Z) is the same rotation; the spec flips it: halfway is +45°, not -135°
    q = sample(
        np.array([0.0, 1.0]),
        np.array([[0, 0, 0, 1], [0, 0, -S, -S]]),
        "LINEAR",
        [0.5],
        rotation=True,
    )
    c, s = math.cos(math.pi / 8), math.sin(math.pi / 8)
    assert np.allclose(q[0], [0, 0, s, c], atol=1e-12)


def test_slerp_formula_quarter():
    q0, q1 = np.array([[0.0, 0, 0, 1]]), np.array([[1.0, 0, 0, 0]])  # 180° about X
    got = slerp(q0, q1, np.array([[0.25]]))
    a = math.pi / 2  # angle between the quaternions
    expect = [math.sin(a * 0.25) / math.sin(a), 0, 0, math.sin(a * 0.75) / math.sin(a)]
    assert np.allclose(got[0], expect, atol=1e-12)


def test_cubic_spline_midpoint():
    # keys at t=0 (v=0, out b=3) and t=2 (in a=1, v=10); td = 2, u = 0.5
    times = np.array([0.0, 2.0])
    vals = np.array([[9.0], [0.0], [3.0], [1.0], [10.0], [9.0]])  # a0 v0 b0 a1 v1 b1
    got = sample(times, vals, "CUBICSPLINE", [1.0, 0.0, 2.0, -1.0, 5.0])
    # (2u³-3u²+1)·0 + td(u³-2u²+u)·3 + (-2u³+3u²)·10 + td(u³-u²)·1 at u=.5
    expect = 2 * (0.125 - 0.5 + 0.5) * 3 + (-0.25 + 0.75) * 10 + 2 * (0.125 - 0.25) * 1
    assert got[0, 0] == pytest.approx(expect) and expect == pytest.approx(5.5)
    assert got[1:, 0].tolist() == [0.0, 10.0, 0.0, 10.0]


def test_cubic_rotation_normalised():
    times = np.array([0.0, 1.0])
    z = [0, 0, 0, 0]
    vals = np.array([z, [0, 0, 0, 1], [0, 0, 2, 0], [0, 0, 2, 0], [0, 0, S, S], z], dtype=float)
    q = sample(times, vals, "CUBICSPLINE", np.linspace(0, 1, 7), rotation=True)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)


@pytest.mark.parametrize("interp", ["STEP", "LINEAR", "CUBICSPLINE"])
@pytest.mark.parametrize("rotation", [False, True])
def test_vectorised_equals_scalar_reference(interp, rotation):
    rng = np.random.default_rng(11)
    times = np.cumsum(rng.uniform(0.1, 1.0, 8))
    n = 3 * len(times) if interp == "CUBICSPLINE" else len(times)
    vals = rng.normal(size=(n, 4 if rotation else 3))
    if rotation:
        vals /= np.linalg.norm(vals, axis=1, keepdims=True)
    t = np.concatenate([rng.uniform(times[0] - 1, times[-1] + 1, 200), times])
    got = sample(times, vals, interp, t, rotation)
    ref = np.array([sample_one(times.tolist(), vals.tolist(), interp, x, rotation) for x in t])
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_chain_clip_fk_by_hand():
    asset = skelcli.load(GEN / "chain.gltf")
    sk = asset.skeleton(0)
    w = sk.world([0.5, 1.0, 1.5], "Wave")
    # t=1: root rotation 90° about Z at (1,0,0); Mid translation STEP -> (0,3,0), scale 2
    assert np.allclose(w[1, 1, :3, 3], [1 - 3, 0, 0], atol=1e-6)  # float32 keys
    # Tip scale (cubic) at t=1 is the key value 2, times Mid's scale 2 -> basis length 4
    assert np.allclose(np.linalg.norm(w[1, 2, :3, :3], axis=0), 4, atol=1e-6)
    # t=0.5: root rotated 45°; Mid translation still key 0 (0,2,0)
    c = math.cos(math.pi / 4)
    assert np.allclose(w[0, 1, :3, 3], [1 - 2 * c, 2 * c, 0], atol=1e-6)


def test_clip_times_include_both_ends():
    asset = skelcli.load(GEN / "chain.gltf")
    clip = asset.animation("Wave")
    assert clip.time_range == (0.0, 2.0)
    assert np.allclose(clip_times(clip, 4), np.arange(9) / 4)
    t = clip_times(clip, 3)  # 2 s at 3 fps: 0, 1/3 ... 2 (2 is a multiple of 1/3)
    assert len(t) == 7 and t[-1] == pytest.approx(2.0)
    t = clip_times(clip, 0.8)  # 0, 1.25 and the end
    assert np.allclose(t, [0, 1.25, 2.0])


def test_slerp_of_equal_slightly_non_unit_keys_is_the_key():
    # |q| = 0.99985 (hand-written 3-decimal keys): equal keys must not shrink in between
    q = np.array([0.0, 0.0, -0.707, 0.707])
    got = sample(np.array([0.0, 1.0]), np.array([q, q]), "LINEAR", [0.3, 0.91], rotation=True)
    assert np.allclose(got, q, rtol=0, atol=1e-15)
