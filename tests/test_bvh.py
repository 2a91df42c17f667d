"""skelcli.file.bvh: round trips in every Euler order, gimbal lock, a hand-made file,
malformed input, and skelcli.model.fold's joints-only folding of a scaled glTF hierarchy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skelcli.file.bvh import BvhError, read_bvh, safe_names, write_bvh
from skelcli.model.bvh_motion import bvh_from_local, bvh_local
from skelcli.model.fold import fold_nonjoint
from skelcli.model.rotations import (
    EULER_ORDERS,
    euler_to_quat,
    quat_angle,
    quat_canonical,
    quat_normalize,
    quat_to_euler,
)

S = math.sqrt(0.5)

SMALL = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 1 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 0.5 0
\t\tCHANNELS 3 Yrotation Xrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0.25 0
\t\t}
\t}
\tJOINT Leg
\t{
\t\tOFFSET 0.1 -0.1 0
\t\tCHANNELS 6 Xrotation Zposition Yrotation Xposition Zrotation Yposition
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -0.9 0.05
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
0.1 0.2 0.3 90 90 0   0 90 0   10 1 20 2 30 3
0 0 0 0 0 0   0 0 0   0 0 0 0 0 0
"""


def random_tree(rng, n):
    parents = [-1] + [int(rng.integers(0, i)) for i in range(1, n)]
    return parents, [f"j{i}" for i in range(n)]


def rotation_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rigid_fk(parents, rot, trans):
    """World positions of a rigid hierarchy, recursively (independent of skelcli)."""
    out = {}

    def world(j):
        if j not in out:
            m = np.eye(4)
            m[:3, :3] = rotation_matrix(rot[j])
            m[:3, 3] = trans[j]
            out[j] = m if parents[j] < 0 else world(parents[j]) @ m
        return out[j]

    return np.array([world(j)[:3, 3] for j in range(len(parents))])


def by_name(bvh, names, rot, trans):
    idx = [bvh.names.index(n) for n in names]
    return rot[:, idx], trans[:, idx]


# ---- round trips ------------------------------------------------------------------------


@pytest.mark.parametrize("order", EULER_ORDERS)
@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 9), frames=st.integers(1, 5))
def test_round_trip_every_order(order, seed, n, frames):
    rng = np.random.default_rng(seed)
    parents, names = random_tree(rng, n)
    rest = rng.uniform(-2, 2, (n, 3))
    rot = quat_normalize(rng.normal(size=(frames, n, 4)))
    trans = np.repeat(rest[None], frames, 0)
    moved = rng.random(n) < 0.3
    trans[:, moved] += rng.uniform(-1, 1, (frames, int(moved.sum()), 3))
    trans[:, 0] += rng.uniform(-1, 1, (frames, 3))
    text = bvh_from_local(names, parents, rest, rot, trans, order=order, frame_time=1 / 24)
    bvh = read_bvh(text)
    assert sorted(bvh.names) == sorted(names)
    assert [bvh.names[p] if p >= 0 else None for p in bvh.parents] == [
        names[parents[names.index(m)]] if parents[names.index(m)] >= 0 else None for m in bvh.names
    ]
    r, t = by_name(bvh, names, *bvh_local(bvh))
    assert quat_angle(r, rot).max() < 1e-9
    assert np.abs(t - trans).max() < 1e-9
    assert bvh.frame_time == pytest.approx(1 / 24, rel=1e-15)
    for j, m in enumerate(names):  # 6 channels on the root and moved joints, 3 elsewhere
        k = bvh.names.index(m)
        assert len(bvh.channels[k]) == (6 if j == 0 or moved[j] else 3)
        assert "".join(c[0] for c in bvh.channels[k][-3:]) == order


def test_round_trip_matrices_and_fixed_precision():
    rng = np.random.default_rng(3)
    parents, names = random_tree(rng, 6)
    rest = rng.uniform(-50, 50, (6, 3))  # centimetre-scale offsets
    rot = quat_normalize(rng.normal(size=(4, 6, 4)))
    mats = np.stack([[rotation_matrix(q) for q in f] for f in rot])
    trans = np.repeat(rest[None], 4, 0)
    trans[:, 0] += 10 * rng.normal(size=(4, 3))
    bvh = read_bvh(bvh_from_local(names, parents, rest, mats, trans, order="XYZ", precision=6))
    r, t = by_name(bvh, names, *bvh_local(bvh))
    assert quat_angle(r, rot).max() < 1e-7
    assert np.abs(t - trans).max() <= 1e-6 * np.abs(trans).max()


def test_zero_pose_is_rest_pose():
    rest = np.array([[0, 1.0, 0], [0, 0.5, 0], [0.2, 0, 0]])
    text = bvh_from_local(["a", "b", "c"], [-1, 0, 1], rest, np.tile([0, 0, 0, 1.0], (1, 3, 1)))
    bvh = read_bvh(text)
    assert np.array_equal(bvh.offsets, rest) and np.all(bvh.frames == 0)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_gimbal_lock(order):
    rng = np.random.default_rng(5)
    angles = rng.uniform(-np.pi, np.pi, (64, 3))
    angles[:, 1] = np.repeat([np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-7, -np.pi / 2 + 1e-12], 16)
    q = euler_to_quat(angles, order)
    back = quat_to_euler(q, order)
    assert np.all(np.abs(back[:, 1]) <= np.pi / 2 + 1e-15)
    assert quat_angle(euler_to_quat(back, order), q).max() < 1e-12
    rot = q.reshape(16, 4, 4)
    bvh = read_bvh(bvh_from_local(list("abcd"), [-1, 0, 1, 2], np.ones((4, 3)), rot, order=order))
    r, _ = by_name(bvh, list("abcd"), *bvh_local(bvh))
    assert quat_angle(r, rot).max() < 1e-9


def test_unwrap_keeps_channels_continuous():
    # a spin about Y past 180 deg: the written channel keeps increasing instead of jumping
    ang = np.radians(np.arange(0, 400, 20.0))
    rot = euler_to_quat(np.stack([np.zeros_like(ang), ang, np.zeros_like(ang)], -1), "XYZ")[:, None]
    bvh = read_bvh(bvh_from_local(["r"], [-1], np.zeros((1, 3)), rot, order="XYZ"))
    y = bvh.frames[:, 4]
    assert np.all(np.abs(np.diff(y)) < 90)


# ---- reading ----------------------------------------------------------------------------


def test_small_file_known_numbers():
    bvh = read_bvh(SMALL)
    assert bvh.names == ["Hips", "Chest", "Leg"] and bvh.parents.tolist() == [-1, 0, 0]
    assert bvh.channels[2] == (
        "Xrotation",
        "Zposition",
        "Yrotation",
        "Xposition",
        "Zrotation",
        "Yposition",
    )
    assert bvh.frames.shape == (2, 15) and bvh.frame_time == 0.0333333
    assert [(j, o.tolist()) for j, o in bvh.end_sites] == [(1, [0, 0.25, 0]), (2, [0, -0.9, 0.05])]
    rot, trans = bvh_local(bvh)
    # Hips: Zrotation 90 then Xrotation 90 -> Rz(90) * Rx(90) = (0.5, 0.5, 0.5, 0.5)
    assert np.allclose(rot[0, 0], [0.5, 0.5, 0.5, 0.5], atol=1e-15)
    assert np.allclose(trans[0, 0], [0.1, 1.2, 0.3], atol=1e-15)  # OFFSET + channels
    assert np.allclose(rot[0, 1], [S, 0, 0, S], atol=1e-15)  # Chest Xrotation 90
    # Leg: channels interleaved; Xpos 2, Ypos 3, Zpos 1 and R = Rx(10) Ry(20) Rz(30) in listed order
    assert np.allclose(trans[0, 2], [2.1, 2.9, 1.0], atol=1e-15)
    c, s_ = np.cos(np.radians([10, 20, 30])), np.sin(np.radians([10, 20, 30]))
    rx = np.array([[1, 0, 0], [0, c[0], -s_[0]], [0, s_[0], c[0]]])
    ry = np.array([[c[1], 0, s_[1]], [0, 1, 0], [-s_[1], 0, c[1]]])
    rz = np.array([[c[2], -s_[2], 0], [s_[2], c[2], 0], [0, 0, 1]])
    assert np.allclose(rotation_matrix(rot[0, 2]), rx @ ry @ rz, atol=1e-15)
    assert np.allclose(quat_canonical(rot[1]), [0, 0, 0, 1]) and np.allclose(trans[1], bvh.offsets)


def test_reader_leniency_is_limited_to_whitespace_and_case():
    text = (
        SMALL.replace("\n", "\r\n")
        .replace("HIERARCHY", "hierarchy")
        .replace("End Site", "end site")
    )
    b = read_bvh("\ufeff" + text + "\r\n\r\n")
    assert b.names == ["Hips", "Chest", "Leg"] and len(b.end_sites) == 2


def test_write_reorders_to_depth_first():
    # parents [-1, 0, 0, 1]: file order is 0, 1, 3, 2; columns follow the joints
    text = write_bvh(
        ["a", "b", "c", "d"],
        [-1, 0, 0, 1],
        np.zeros((4, 3)),
        [["Xrotation"], ["Yrotation"], ["Zrotation"], ["Xposition"]],
        np.array([[1.0, 2.0, 3.0, 4.0]]),
        0.1,
    )
    bvh = read_bvh(text)
    assert bvh.names == ["a", "b", "d", "c"] and bvh.frames.tolist() == [[1.0, 2.0, 4.0, 3.0]]
    assert bvh.parents.tolist() == [-1, 0, 1, 0]


BAD = [
    ("ROOT Hips", "HIERARCHY", 1),
    (SMALL.replace("OFFSET 0 1 0", "OFFSET 0 1"), "not a number", 4),
    (SMALL.replace("OFFSET 0 1 0", "OFFSET 0 1 0 7"), "more than 3", 4),
    (SMALL.replace("OFFSET 0 0.5 0", "OFFSET 0 x 0"), "not a number", 8),
    (SMALL.replace("CHANNELS 3 Yrotation", "CHANNELS 3 Wrotation"), "channel", 9),
    (
        SMALL.replace("CHANNELS 3 Yrotation Xrotation", "CHANNELS 3 Xrotation Xrotation"),
        "repeated",
        9,
    ),
    (SMALL.replace("CHANNELS 3", "CHANNELS 9"), "0..6", 9),
    (SMALL.replace("Frames: 2", "Frames: 3"), "3 but 2 frame lines", 29),
    (SMALL.replace("Frames: 2", "Frames: 1"), "frame lines", 29),
    (SMALL.replace("10 1 20 2 30 3", "10 1 20 2 30"), "values", 28),
    (SMALL.replace("10 1 20 2 30 3", "10 1 20 2 30 nan"), "finite", 28),
    (SMALL.replace("10 1 20 2 30 3", "10 1 20 2 30 abc"), "'abc'", 28),
    (SMALL.replace("Frame Time: 0.0333333", "Frame Time: 0"), "positive", 27),
    (SMALL.replace("Frame Time: 0.0333333", "FrameTime 0.03"), "Frame Time", 27),
    (SMALL.replace("JOINT Leg", "JOINT Chest"), "duplicate", 15),
    (SMALL.replace("MOTION", "ROOT Other\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION"), "ROOT", 25),
    (
        SMALL.replace(
            "\t\tOFFSET 0 0.25 0",
            "\t\tOFFSET 0 0.25 0\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation",
        ),
        "got 'CHANNELS'",
        13,
    ),
    (SMALL.replace("}\nMOTION", "MOTION"), "end of hierarchy", 23),
    (SMALL.split("MOTION")[0], "MOTION", 24),
    (SMALL.replace("End Site", "End Sight", 1), "End Site", 10),
    (SMALL.replace("\tJOINT Chest", "\tBONE Chest"), "JOINT", 6),
]


@pytest.mark.parametrize("text,msg,line", BAD)
def test_malformed_files_name_the_line(text, msg, line):
    with pytest.raises(ValueError, match=msg) as e:
        read_bvh(text)
    assert isinstance(e.value, BvhError) and e.value.line == line, str(e.value)
    assert str(e.value).startswith(f"line {line}:")


def test_frame_budget_checked_before_allocation():
    text = SMALL.replace("Frames: 2", "Frames: 99999999999999")
    with pytest.raises(BvhError, match="exceeds the limit") as e:
        read_bvh(text)
    assert e.value.line == 26
    with pytest.raises(BvhError, match="exceeds"):
        read_bvh(SMALL, max_values=29)
    assert read_bvh(SMALL, max_values=30).frames.shape == (2, 15)


def test_writer_rejects_bad_input():
    z = np.zeros((1, 3))
    with pytest.raises(ValueError, match="names"):
        write_bvh(["a b"], [-1], z, [["Xrotation"]], np.zeros((1, 1)), 0.1)
    with pytest.raises(ValueError, match="one root"):
        write_bvh(["a", "b"], [-1, -1], np.zeros((2, 3)), [[], []], np.zeros((1, 0)), 0.1)
    with pytest.raises(ValueError, match="finite"):
        write_bvh(["a"], [-1], z, [["Xrotation"]], np.array([[np.nan]]), 0.1)
    with pytest.raises(ValueError, match="shape"):
        write_bvh(["a"], [-1], z, [["Xrotation"]], np.zeros((1, 2)), 0.1)
    assert safe_names(["a b", "a_b", "", "x{1}"]) == ["a_b", "a_b_2", "joint2", "x_1"]
    assert safe_names(["mixamorig:Hips", "Armature|Hips", "eye.L", "é", "a  b"]) == [
        "mixamorig_Hips", "Armature_Hips", "eye_L", "joint3", "a_b",
    ]  # fmt: skip


# ---- folding a glTF hierarchy -----------------------------------------------------------


def trs(t, q, s):
    m = np.eye(4)
    m[:3, :3] = rotation_matrix(q) @ np.diag(s)
    m[:3, 3] = t
    return m


def full_fk(parents, local):
    out = {}

    def world(i):
        if i not in out:
            out[i] = local[i] if parents[i] < 0 else world(parents[i]) @ local[i]
        return out[i]

    return np.array([world(i)[:3, 3] for i in range(len(parents))])


@pytest.mark.parametrize("seed", range(4))
def test_fold_nonjoint_keeps_joint_world_positions(seed):
    rng = np.random.default_rng(seed)
    m, nf = 12, 5
    parents = [-1] + [int(rng.integers(0, i)) for i in range(1, m)]
    # shuffle node order so parents do not precede children
    perm = rng.permutation(m)
    inv = np.argsort(perm)
    parents = [int(inv[parents[p]]) if parents[p] >= 0 else -1 for p in perm]
    mask = rng.random(m) < 0.6
    mask[[i for i in range(m) if parents[i] < 0]] = True  # the scene root is a joint here
    local = np.empty((nf, m, 4, 4))
    for f in range(nf):
        for i in range(m):
            s = rng.uniform(0.5, 2.0, 3) if i % 3 == 0 else np.ones(3)  # some non-uniform scale
            local[f, i] = trs(rng.uniform(-1, 1, 3), quat_normalize(rng.normal(size=4)), s)
    joints, jpar, rot, trans = fold_nonjoint(parents, local, mask)
    assert joints.tolist() == np.flatnonzero(mask).tolist()
    for f in range(nf):
        want = full_fk(parents, local[f])[joints]
        got = rigid_fk(jpar.tolist(), rot[f], trans[f])
        assert np.abs(want - got).max() < 1e-12
    # through a BVH file: rest from frame 0, every frame's translations as position channels
    names = [f"n{j}" for j in joints]
    bvh = read_bvh(bvh_from_local(names, jpar.tolist(), trans[0], rot, trans, order="YXZ"))
    r, t = by_name(bvh, names, *bvh_local(bvh))
    for f in range(nf):
        want = full_fk(parents, local[f])[joints]
        assert np.abs(rigid_fk(jpar.tolist(), r[f], t[f]) - want).max() < 1e-9


def test_float32_frames_text_is_each_values_shortest_float32():
    """The frame lines (formatted once per distinct float32) hold, value by value, the text of
    the per-number formatter: numpy's Dragon4 shortest that reads back to the same float32,
    positional, -0 as 0, from 1e-30 to 1e30 and the edges of numpy's positional range."""
    from skelcli.file.bvh import _f32_texts, _fmt

    rng = np.random.default_rng(7)
    mags = 10.0 ** rng.integers(-30, 30, 20000)
    vals = np.concatenate(
        [
            rng.standard_normal(20000) * mags,
            rng.integers(-2000, 2000, 2000).astype(float),
            [0.0, -0.0, 1e-4, 9.999e-5, -1e-4, 1e16, 9.99e15, 0.5, 16777217.0, 2.0**-24],
        ]
    ).astype(np.float32)
    got = _f32_texts(vals.reshape(-1, 2) if len(vals) % 2 == 0 else vals[None])
    want = [_fmt(float(v), None, True) for v in vals]
    assert got.ravel().tolist() == want
    assert all(np.float32(float(s)) == v for s, v in zip(want, vals))
    assert "e" not in "".join(want) and want[len(vals) - 10 : len(vals) - 8] == ["0", "0"]
