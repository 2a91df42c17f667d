"""Numbers for skelcli.model.retarget: normalization, folding, hips scaling, key times.

World positions are checked with a small recursive 4x4 forward kinematics written here
(independent of skelcli), on rigs whose rest rotations are all different.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skelcli.model.retarget import (
    HumanoidRest,
    denormalize,
    fold_plan,
    fps_times,
    hips_scale,
    humanoid_rest,
    normalize,
    resample_tracks,
    retarget_hips_translation,
    retarget_rotations,
    retarget_tracks,
    sample_quat,
    union_times,
)
from skelcli.model.rotations import quat_angle, quat_canonical, quat_mul, quat_normalize

# VRM 1.0 humanoid parent table (subset used here)
PARENT_OF = {
    "hips": None,
    "spine": "hips",
    "chest": "spine",
    "upperChest": "chest",
    "neck": "upperChest",
    "head": "neck",
    "leftShoulder": "upperChest",
    "leftUpperArm": "leftShoulder",
    "leftLowerArm": "leftUpperArm",
    "leftHand": "leftLowerArm",
    "rightShoulder": "upperChest",
    "rightUpperArm": "rightShoulder",
    "rightLowerArm": "rightUpperArm",
    "leftUpperLeg": "hips",
    "leftLowerLeg": "leftUpperLeg",
    "leftFoot": "leftLowerLeg",
    "rightUpperLeg": "hips",
    "rightLowerLeg": "rightUpperLeg",
    "rightFoot": "rightLowerLeg",
}

# (node name, parent node, humanoid bone or None); "Armature" and "rHelper" are static non-humanoid
NODES = [
    ("Armature", None, None),
    ("Hips", "Armature", "hips"),
    ("Spine", "Hips", "spine"),
    ("Chest", "Spine", "chest"),
    ("UpperChest", "Chest", "upperChest"),
    ("Neck", "UpperChest", "neck"),
    ("Head", "Neck", "head"),
    ("LShoulder", "UpperChest", "leftShoulder"),
    ("LArm", "LShoulder", "leftUpperArm"),
    ("LFore", "LArm", "leftLowerArm"),
    ("LHand", "LFore", "leftHand"),
    ("RShoulder", "UpperChest", "rightShoulder"),
    ("rHelper", "RShoulder", None),
    ("RArm", "rHelper", "rightUpperArm"),
    ("RFore", "RArm", "rightLowerArm"),
    ("LThigh", "Hips", "leftUpperLeg"),
    ("LShin", "LThigh", "leftLowerLeg"),
    ("LFoot", "LShin", "leftFoot"),
    ("RThigh", "Hips", "rightUpperLeg"),
    ("RShin", "RThigh", "rightLowerLeg"),
    ("RFoot", "RShin", "rightFoot"),
]


# ---- independent reference maths (matrices only) ------------------------------------------


def qmat(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def trs(t, q):
    m = np.eye(4)
    m[:3, :3] = qmat(np.asarray(q, float))
    m[:3, 3] = t
    return m


def fk(rig, local_rot, local_t):
    """World 4x4 of every node, recursively from the roots."""
    names = [n for n, _, _ in rig["nodes"]]
    kids = {n: [c for c, p, _ in rig["nodes"] if p == n] for n in names}
    out = {}

    def visit(n, parent_world):
        i = names.index(n)
        out[n] = parent_world @ trs(local_t[i], local_rot[i])
        for c in kids[n]:
            visit(c, out[n])

    for n, p, _ in rig["nodes"]:
        if p is None:
            visit(n, np.eye(4))
    return out


def rand_quat(rng, n=None):
    return quat_normalize(rng.normal(size=(4,) if n is None else (n, 4)))


# ---- rig construction -----------------------------------------------------------------------


def make_rig(rng, nodes=NODES):
    n = len(nodes)
    t = rng.uniform(-0.3, 0.3, size=(n, 3))
    t[0] = (0.1, 0.0, -0.2)
    t[1] = (0.0, 1.0, 0.0)
    return {"nodes": list(nodes), "rot": rand_quat(rng, n), "t": t}


def world_rest(rig):
    return fk(rig, rig["rot"], rig["t"])


def rest_data(rig):
    """HumanoidRest built from the reference FK's world matrices."""
    w = world_rest(rig)
    bones, wr, pr = [], [], []
    from skelcli.model.rotations import matrix_to_quat

    for name, parent, bone in rig["nodes"]:
        if bone is None:
            continue
        bones.append(bone)
        wr.append(matrix_to_quat(w[name][:3, :3]))
        pr.append(matrix_to_quat(w[parent][:3, :3]) if parent else np.array([0, 0, 0, 1.0]))
    return HumanoidRest(tuple(bones), np.array(wr), np.array(pr))


def reframe(rig, rng):
    """Same rest world positions, every node's local frame turned by a random rotation."""
    names = [n for n, _, _ in rig["nodes"]]
    r = rand_quat(rng, len(names))
    rot, t = rig["rot"].copy(), rig["t"].copy()
    for i, (_n, p, _) in enumerate(rig["nodes"]):
        rp = r[names.index(p)] if p else np.array([0, 0, 0, 1.0])
        rpi = rp * np.array([-1, -1, -1, 1])
        rot[i] = quat_mul(quat_mul(rpi, rig["rot"][i]), r[i])  # L' = Rp^-1 L R
        t[i] = qmat(rpi) @ rig["t"][i]  # t' = Rp^-1 t
    return {"nodes": rig["nodes"], "rot": rot, "t": t}


def remove_node(rig, name):
    """Drop a node, re-parenting its children with their rest world transforms kept."""
    names = [n for n, _, _ in rig["nodes"]]
    i = names.index(name)
    parent = rig["nodes"][i][1]
    w = world_rest(rig)
    from skelcli.model.rotations import matrix_to_quat

    nodes, rot, t = [], [], []
    for j, (n, p, b) in enumerate(rig["nodes"]):
        if j == i:
            continue
        if p == name:
            local = np.linalg.inv(w[parent]) @ w[n]
            nodes.append((n, parent, b))
            rot.append(matrix_to_quat(local[:3, :3]))
            t.append(local[:3, 3])
        else:
            nodes.append((n, p, b))
            rot.append(rig["rot"][j])
            t.append(rig["t"][j])
    return {"nodes": nodes, "rot": np.array(rot), "t": np.array(t)}


def humanoid_rows(rig):
    return [i for i, (_, _, b) in enumerate(rig["nodes"]) if b is not None]


def animate(rig, rng, frames=6):
    """Random local rotations on humanoid nodes, random hips translation; others at rest."""
    n = len(rig["nodes"])
    rot = np.repeat(rig["rot"][None], frames, 0)
    t = np.repeat(rig["t"][None], frames, 0)
    for i in humanoid_rows(rig):
        rot[:, i] = rand_quat(rng, frames)
    hips = next(r for r, (_, _, b) in enumerate(rig["nodes"]) if b == "hips")
    t[:, hips] = rig["t"][hips] + rng.uniform(-0.5, 0.5, size=(frames, 3))
    assert rot.shape == (frames, n, 4)
    return rot, t


def apply(src, dst, rot, t, scale=1.0):
    """Retarget a source clip onto dst's nodes (non-humanoid nodes at rest)."""
    rs, rd = rest_data(src), rest_data(dst)
    src_rows, dst_rows = humanoid_rows(src), humanoid_rows(dst)
    q = retarget_rotations(rs, rd, PARENT_OF, rot[:, src_rows])
    out_rot = np.repeat(dst["rot"][None], len(rot), 0)
    out_t = np.repeat(dst["t"][None], len(rot), 0)
    out_rot[:, dst_rows] = q
    names_s = [n for n, _, _ in src["nodes"]]
    names_d = [n for n, _, _ in dst["nodes"]]
    hs, hd = names_s.index("Hips"), names_d.index("Hips")
    ws, wd = world_rest(src), world_rest(dst)
    out_t[:, hd] = retarget_hips_translation(t[:, hs], ws["Armature"], wd["Armature"], scale)
    return out_rot, out_t


def positions(rig, rot, t):
    return [{n: m[:3, 3] for n, m in fk(rig, rot[f], t[f]).items()} for f in range(len(rot))]


# ---- tests ----------------------------------------------------------------------------------


def test_normalize_maps_rest_to_identity_and_denormalize_inverts():
    rng = np.random.default_rng(1)
    w, p = rand_quat(rng, 5), rand_quat(rng, 5)
    rest_local = quat_mul(p * np.array([-1, -1, -1, 1]), w)
    assert np.allclose(quat_canonical(normalize(w, p, rest_local)), [0, 0, 0, 1], atol=1e-14)
    local = rand_quat(rng, (3, 5)[0] * 5).reshape(3, 5, 4)
    back = denormalize(w, p, normalize(w, p, local))
    assert quat_angle(back, local).max() < 1e-14


def test_same_rig_reproduces_clip_exactly():
    rng = np.random.default_rng(2)
    rig = make_rig(rng)
    rot, _ = animate(rig, rng)
    rs = rest_data(rig)
    rows = humanoid_rows(rig)
    out = retarget_rotations(rs, rs, PARENT_OF, rot[:, rows])
    assert out.shape == rot[:, rows].shape
    assert quat_angle(out, rot[:, rows]).max() < 1e-12


@pytest.mark.parametrize("seed", range(5))
def test_reframed_rig_has_same_world_positions_every_frame(seed):
    rng = np.random.default_rng(100 + seed)
    src = make_rig(rng)
    dst = reframe(src, rng)
    ws, wd = world_rest(src), world_rest(dst)
    for n in ws:  # the construction keeps rest world positions, not rotations
        assert np.allclose(ws[n][:3, 3], wd[n][:3, 3], atol=1e-12)
    assert not np.allclose(src["rot"], dst["rot"])
    rot, t = animate(src, rng)
    assert hips_scale(ws["Hips"][:3, 3], wd["Hips"][:3, 3]) == pytest.approx(1.0, abs=1e-12)
    out_rot, out_t = apply(src, dst, rot, t)
    for ps, pd in zip(positions(src, rot, t), positions(dst, out_rot, out_t)):
        for n in ps:
            assert np.abs(ps[n] - pd[n]).max() < 1e-12, n


def test_two_bone_hand_computed():
    # source arm rests turned 90 deg about Z; target rests unrotated (identity)
    s = math.sqrt(0.5)
    src = HumanoidRest(
        ("hips", "spine"),
        np.array([[0, 0, 0, 1.0], [0, 0, s, s]]),
        np.array([[0, 0, 0, 1.0], [0, 0, 0, 1.0]]),
    )
    dst = HumanoidRest(
        ("hips", "spine"), np.array([[0, 0, 0, 1.0]] * 2), np.array([[0, 0, 0, 1.0]] * 2)
    )
    # source spine local = Rz(90) * Rx(30): a 30 deg bend about the rest-frame X, which in
    # world (normalized) terms is about Rz(90) x = +Y:  N = Rz90 Rx30 Rz90^-1 = Ry(30)
    rz = np.array([0, 0, s, s])
    rx = np.array([math.sin(math.radians(15)), 0, 0, math.cos(math.radians(15))])
    local = np.array([[0, 0, 0, 1.0], quat_mul(rz, rx)])
    out = retarget_rotations(src, dst, {"hips": None, "spine": "hips"}, local)
    expect = np.array(
        [[0, 0, 0, 1.0], [0, math.sin(math.radians(15)), 0, math.cos(math.radians(15))]]
    )
    assert np.allclose(quat_canonical(out), expect, atol=1e-15)
    # and back: onto the Z-turned rig it is Rz90 * Rx30 again
    back = retarget_rotations(dst, src, {"hips": None, "spine": "hips"}, out)
    assert quat_angle(back, local).max() < 1e-15


def test_fold_plan_matches_the_spec_example():
    src = list(PARENT_OF)
    dst = [b for b in src if b != "upperChest"]
    plan = fold_plan(src, dst, PARENT_OF)
    for b in ("neck", "leftShoulder", "rightShoulder"):
        assert plan[b] == ["upperChest", b]
    assert plan["head"] == ["head"] and plan["chest"] == ["chest"]
    # the source lacks upperChest: the target's stays at rest (no contributors)
    assert fold_plan(dst, src, PARENT_OF)["upperChest"] == []
    with pytest.raises(ValueError, match="parent table"):
        fold_plan(["tail"], ["hips"], PARENT_OF)


def test_missing_target_bone_folds_into_children():
    rng = np.random.default_rng(7)
    src = make_rig(rng)
    # target lacks upperChest and leftShoulder, and its frames are turned as well
    dst = reframe(remove_node(remove_node(src, "UpperChest"), "LShoulder"), rng)
    rot, t = animate(src, rng)
    out_rot, out_t = apply(src, dst, rot, t)
    # every bone's world rotation (relative to its rest) equals the source's, folded children
    # included; positions below the removed bone differ (its offset is gone), so only the
    # orientation is compared, as the spec asks ("the same orientation")
    wr_s, wr_d = world_rest(src), world_rest(dst)
    for f in range(len(rot)):
        fs, fd = fk(src, rot[f], t[f]), fk(dst, out_rot[f], out_t[f])
        for n in fd:
            if n in (
                "Hips",
                "Spine",
                "Chest",
                "LThigh",
                "LShin",
                "LFoot",
                "RThigh",
                "RShin",
                "RFoot",
            ):
                assert np.abs(fs[n][:3, 3] - fd[n][:3, 3]).max() < 1e-12, n  # above the fold
            ds = fs[n][:3, :3] @ np.linalg.inv(wr_s[n][:3, :3])
            dd = fd[n][:3, :3] @ np.linalg.inv(wr_d[n][:3, :3])
            assert np.abs(ds - dd).max() < 1e-12, n
    # without the frame turn the child's world rotation itself is the source's
    plain = remove_node(src, "UpperChest")
    pr, pt = apply(src, plain, rot, t)
    for f in range(len(rot)):
        fs, fd = fk(src, rot[f], t[f]), fk(plain, pr[f], pt[f])
        assert np.abs(fs["Neck"][:3, :3] - fd["Neck"][:3, :3]).max() < 1e-12


def test_missing_source_bone_stays_at_target_rest():
    rng = np.random.default_rng(8)
    full = make_rig(rng)
    src = remove_node(full, "UpperChest")
    dst = reframe(full, rng)
    rot, t = animate(src, rng)
    out_rot, out_t = apply(src, dst, rot, t)
    i = [n for n, _, _ in dst["nodes"]].index("UpperChest")
    assert quat_angle(out_rot[:, i], dst["rot"][i]).max() < 1e-14
    ps, pd = positions(src, rot, t), positions(dst, out_rot, out_t)
    for f in range(len(rot)):
        for n in ps[f]:
            assert np.abs(ps[f][n] - pd[f][n]).max() < 1e-12, n


def test_hips_translation_scales_with_hips_height():
    rng = np.random.default_rng(9)
    src = make_rig(rng)
    big = reframe({"nodes": src["nodes"], "rot": src["rot"], "t": src["t"] * 2.0}, rng)
    ws, wb = world_rest(src), world_rest(big)
    k = hips_scale(ws["Hips"][:3, 3], wb["Hips"][:3, 3])
    assert k == pytest.approx(2.0, rel=1e-12)
    assert hips_scale(ws["Hips"][:3, 3], wb["Hips"][:3, 3], scale=False) == 1.0
    rot, t = animate(src, rng)
    out_rot, out_t = apply(src, big, rot, t, scale=k)
    for ps, pb in zip(positions(src, rot, t), positions(big, out_rot, out_t)):
        for n in ps:
            assert np.abs(2.0 * ps[n] - pb[n]).max() < 1e-12, n
    with pytest.raises(ValueError):
        hips_scale(np.zeros(3), np.ones(3))


def test_hips_translation_through_parent_frames():
    # source hips parent: turned 90 deg about Y and moved; target parent: identity
    s = math.sqrt(0.5)
    ms, mt = trs([1.0, 0, 0], [0, s, 0, s]), np.eye(4)
    out = retarget_hips_translation(np.array([[0, 1.0, 2.0]]), ms, mt, 0.5)
    # Ry(90) (0,1,2) = (2,1,0); + (1,0,0) = (3,1,0); * 0.5
    assert np.allclose(out, [[1.5, 0.5, 0.0]], atol=1e-15)


def test_union_times_and_slerp_resampling():
    t1, t2 = np.array([0.0, 1.0]), np.array([0.0, 0.5, 2.0])
    assert union_times([t1, t2]).tolist() == [0.0, 0.5, 1.0, 2.0]
    q0, q1 = np.array([0, 0, 0, 1.0]), np.array([0, 0, 1.0, 0])  # 0 and 180 deg about Z
    _times, (v,) = resample_tracks([(t1, np.stack([q0, q1]))], at=np.array([-1.0, 0.5, 3.0]))
    assert np.allclose(v[0], q0) and np.allclose(v[2], q1)  # clamped outside the keys
    s = math.sqrt(0.5)
    assert np.allclose(v[1], [0, 0, s, s])  # 90 deg halfway
    # shortest path: a key stored with the opposite sign interpolates the same way
    w = sample_quat(t1, np.stack([q0, -np.array([0, 0, s, s])]), np.array([0.5]))
    assert np.allclose(quat_canonical(w), [[0, 0, math.sin(math.pi / 8), math.cos(math.pi / 8)]])
    assert fps_times(0.0, 1.0, 4).tolist() == [0, 0.25, 0.5, 0.75, 1.0]
    assert fps_times(0.0, 0.9, 4).tolist() == [0, 0.25, 0.5, 0.75, 0.9]


def test_retarget_tracks_key_times_and_folding():
    rng = np.random.default_rng(11)
    src = make_rig(rng)
    dst = reframe(remove_node(src, "UpperChest"), rng)
    rs, rd = rest_data(src), rest_data(dst)
    tracks = {
        "upperChest": (np.array([0.0, 0.4, 1.0]), rand_quat(rng, 3)),
        "neck": (np.array([0.0, 0.5, 1.0, 1.2]), rand_quat(rng, 4)),
        "leftUpperArm": (np.array([0.1, 0.3]), rand_quat(rng, 2)),
    }
    out = retarget_tracks(rs, rd, PARENT_OF, tracks)
    assert set(out) == {"neck", "leftShoulder", "rightShoulder", "leftUpperArm"}
    assert out["neck"][0].tolist() == [0.0, 0.4, 0.5, 1.0, 1.2]  # union of the folded bones
    assert out["leftShoulder"][0].tolist() == [0.0, 0.4, 1.0]
    assert out["leftUpperArm"][0].tolist() == [0.1, 0.3]
    # values equal the array path fed with the tracks sampled at the same times
    si = rs.index()
    for b, (t, v) in out.items():
        local = np.repeat(rs.local_rot[None], len(t), 0)
        for s_, (ts, vs) in tracks.items():
            local[:, si[s_]] = sample_quat(ts, vs, t)
        ref = retarget_rotations(rs, rd, PARENT_OF, local)[:, rd.index()[b]]
        assert quat_angle(v, ref).max() < 1e-12
    # one-to-one bones stay exact between keys too (fixed left/right factors commute with slerp)
    mid = np.array([0.17, 0.23])
    t, v = out["leftUpperArm"]
    local = np.repeat(rs.local_rot[None], 2, 0)
    local[:, si["leftUpperArm"]] = sample_quat(*tracks["leftUpperArm"], mid)
    ref = retarget_rotations(rs, rd, PARENT_OF, local)[:, rd.index()["leftUpperArm"]]
    assert quat_angle(sample_quat(t, v, mid), ref).max() < 1e-12
    grid = retarget_tracks(rs, rd, PARENT_OF, tracks, fps=10)
    assert all(np.allclose(tv[0], np.linspace(0, 1.2, 13)) for tv in grid.values())
    with pytest.raises(ValueError, match="lacks"):
        retarget_tracks(rs, rd, PARENT_OF, {"jaw": tracks["neck"]})


def test_bad_shapes_raise():
    rs = HumanoidRest(("hips",), np.array([[0, 0, 0, 1.0]]), np.array([[0, 0, 0, 1.0]]))
    with pytest.raises(ValueError):
        retarget_rotations(rs, rs, {"hips": None}, np.zeros((3, 2, 4)))
    with pytest.raises(ValueError):
        HumanoidRest(
            ("hips", "hips"), np.tile([0.0, 0, 0, 1], (2, 1)), np.tile([0.0, 0, 0, 1], (2, 1))
        )


def test_humanoid_rest_from_world_matrices_ignores_scale():
    rng = np.random.default_rng(12)
    rig = make_rig(rng)
    names = [n for n, _, _ in rig["nodes"]]
    parents = [names.index(p) if p else -1 for _, p, _ in rig["nodes"]]
    w = world_rest(rig)
    world = np.array([w[n] for n in names])
    bones = {b: i for i, (_, _, b) in enumerate(rig["nodes"]) if b}
    ref = rest_data(rig)
    got = humanoid_rest(bones, parents, world)
    assert got.bones == ref.bones
    assert quat_angle(got.world_rot, ref.world_rot).max() < 1e-14
    assert quat_angle(got.parent_world_rot, ref.parent_world_rot).max() < 1e-14
    scaled = world.copy()
    scaled[:, :3, :3] *= 3.0  # a uniformly scaled scene: same rotations
    assert quat_angle(humanoid_rest(bones, parents, scaled).world_rot, ref.world_rot).max() < 1e-14
