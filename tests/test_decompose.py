"""fk --decompose: translation, quaternion, Euler angles (any order) and scale columns."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import GEN

from skelcli.cli import cli
from skelcli.commands.fk.decompose import euler_from_matrix
from skelcli.model.transforms import axis_rotation, compose, euler_to_quat, quat_to_matrix

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


def run(*args):
    r = CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    return r.output


@pytest.mark.parametrize("order", ORDERS)
def test_euler_by_hand(order):
    angles = {"X": 30.0, "Y": 40.0, "Z": 50.0}
    r = np.eye(3)
    for a in order:  # R = R_order[0] · R_order[1] · R_order[2]
        r = r @ axis_rotation(a, math.radians(angles[a]))
    assert np.allclose(np.degrees(euler_from_matrix(r, order)), [30.0, 40.0, 50.0])


@pytest.mark.parametrize("order", ORDERS)
def test_euler_round_trip_through_pose_file_convention(order):
    rng = np.random.default_rng(3)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    m = quat_to_matrix(q)
    e = np.degrees(euler_from_matrix(m, order))
    back = quat_to_matrix(np.array([euler_to_quat(a, order) for a in e]))
    assert np.allclose(back, m, atol=1e-9)
    mid = "XYZ".index(order[1])
    assert (np.abs(e[:, mid]) <= 90 + 1e-9).all()


@pytest.mark.parametrize("order", ORDERS)
def test_gimbal_lock(order):
    angles = {order[0]: 20.0, order[1]: 90.0, order[2]: 0.0}
    q = euler_to_quat([angles["X"], angles["Y"], angles["Z"]], order)
    e = np.degrees(euler_from_matrix(quat_to_matrix(q), order))
    assert np.allclose(quat_to_matrix(euler_to_quat(e, order)), quat_to_matrix(q), atol=1e-9)


def test_fk_decompose_chain_by_hand():
    """chain.gltf at t = 1 (the README's fk example, docs/commands/fk.md's too): Root = T(1,0,0)·Rz(90°); Mid adds
    scale 2; the matrices are in docs/commands/fk.md, so the TRS are known by hand."""
    out = run(
        "fk", GEN / "chain.gltf", "--animation", "Wave", "--time", "1", "--decompose", "-f", "json"
    )
    doc = json.loads(out)
    assert doc["decomposed"] == {"euler_order": "XYZ", "degrees": True}
    root, mid, tip = doc["frames"][0]["joints"]
    h = math.sqrt(0.5)
    assert np.allclose(root["translation"], [1, 0, 0], atol=1e-6) and np.allclose(
        root["rotation"], [0, 0, h, h]
    )
    assert np.allclose(root["euler"], [0, 0, 90]) and np.allclose(root["scale"], [1, 1, 1])
    assert np.allclose(mid["translation"], [-2, 0, 0], atol=1e-6) and np.allclose(
        mid["scale"], [2, 2, 2]
    )
    assert np.allclose(mid["euler"], [0, 0, 90]) and np.allclose(tip["scale"], [4, 4, 4])
    # every row composes back to the fk matrix
    mats = json.loads(
        run("fk", GEN / "chain.gltf", "--animation", "Wave", "--time", "1", "-f", "json")
    )
    for j, m in zip(doc["frames"][0]["joints"], mats["frames"][0]["joints"]):
        assert np.allclose(
            compose(j["translation"], j["rotation"], j["scale"]), m["matrix"], atol=1e-9
        )
        q = euler_to_quat(j["euler"], "XYZ")
        assert np.allclose(
            quat_to_matrix(q), quat_to_matrix(j["rotation"]), atol=1e-7
        )  # Tip is near gimbal lock


def test_fk_decompose_csv_and_table():
    out = run("fk", GEN / "chain.gltf", "--decompose", "-f", "csv", "--euler-order", "ZYX")
    rows = list(csv.DictReader(io.StringIO(out)))
    assert list(rows[0])[6:] == [
        "tx",
        "ty",
        "tz",
        "qx",
        "qy",
        "qz",
        "qw",
        "euler_x_ZYX",
        "euler_y_ZYX",
        "euler_z_ZYX",
        "sx",
        "sy",
        "sz",
    ]
    mats = json.loads(run("fk", GEN / "chain.gltf", "-f", "json"))["frames"][0]["joints"]
    for r, m in zip(rows, mats):
        t = [float(r[k]) for k in ("tx", "ty", "tz")]
        q = [float(r[k]) for k in ("qx", "qy", "qz", "qw")]
        s = [float(r[k]) for k in ("sx", "sy", "sz")]
        assert np.allclose(compose(t, q, s), m["matrix"], atol=1e-9)
        e = [float(r[f"euler_{a}_ZYX"]) for a in "xyz"]
        assert np.allclose(quat_to_matrix(euler_to_quat(e, "ZYX")), quat_to_matrix(q), atol=1e-7)
    table = run(
        "fk", GEN / "chain.gltf", "--animation", "Wave", "--time", "1", "--decompose"
    ).splitlines()
    assert table[0] == "frame 0 (t = 1 s), world transforms as T·R·S"
    assert "translation" in table[1] and "euler° about x y z (Rx·Ry·Rz)" in table[1]
    assert table[2].split() == [
        "0",
        "0",
        "Root",
        "1.0000",
        "0.0000",
        "0.0000",
        "0.0000",
        "0.0000",
        "0.7071",
        "0.7071",
        "0.0000",
        "0.0000",
        "90.0000",
        "1.0000",
        "1.0000",
        "1.0000",
    ]


def test_decompose_refuses_npy():
    r = CliRunner().invoke(
        cli, ["fk", str(GEN / "chain.gltf"), "--decompose", "-f", "npy", "-o", "-"]
    )
    assert r.exit_code == 2 and "--decompose" in r.output
