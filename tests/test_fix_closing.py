"""`skelcli fix` adds the missing closing key of a loop-contract clip (SK801): byte-minimal like
every repair, the loop closed afterwards, FK at every old key time unchanged."""

from __future__ import annotations

import json
import shutil

import numpy as np
from test_fix import assert_untouched, fk_all, key_times, run
from test_motion_report import SOLDIER

from skelcli.commands.motion.report import motion_report
from skelcli.model.loader import load

CONTRACTS = (
    '[tool.skelcli.clips]\n"walk" = {loop = true}\n"run" = {loop = true}\n"Idle" = {loop = true}\n'
)


def _project(tmp_path, monkeypatch, contracts: str = CONTRACTS):
    src = tmp_path / "Soldier.gltf"
    shutil.copy(SOLDIER, src)
    (tmp_path / "pyproject.toml").write_text(contracts)
    monkeypatch.chdir(tmp_path)  # the contracts come from the nearest pyproject.toml
    return src


def test_closing_key_closes_the_loop_and_changes_nothing_else(tmp_path, monkeypatch):
    src = _project(tmp_path, monkeypatch)
    out = tmp_path / "fixed.gltf"
    code, text = run("fix", src, "-o", out, "--select", "SK801")
    assert code == 0, text
    assert "SK801 add-closing-key: 2 changes" in text  # Run and Walk; the Idle loops already
    before = motion_report(load(src), animations=["Walk", "Run", "Idle"])
    after = motion_report(load(out), animations=["Walk", "Run", "Idle"])
    for b, a in zip(before.clips, after.clips):
        if b.name == "Idle":
            assert a.duration == b.duration and a.seam_rotation == b.seam_rotation
            continue
        assert b.seam_rotation > 2 and b.closing_step is not None
        assert a.seam_rotation < 1e-3 and a.seam_position < 1e-6
        assert a.duration == np.float32(b.duration + b.closing_step) - np.float32(b.start)
    # check no longer reports the seam
    code, text = run("check", out, "--format", "json", "--no-cache")
    found = json.loads(text)["files"][0]["findings"]
    assert not [f for f in found if f["code"] == "SK801"], found
    # FK at rest and at every old key time is unchanged, to float32 rounding: at the old last
    # key the sampler now interpolates towards the closing key with weight 0, and an
    # interpolated rotation is normalised where the key, as written, is 1e-7 off unit length
    old_times = key_times(src)
    a, b = load(src), load(out)
    for sk_a, sk_b in zip(a.skeletons(), b.skeletons()):
        for clip, times in old_times.items():
            np.testing.assert_allclose(
                sk_a.world(times, animation=clip),
                sk_b.world(times, animation=clip),
                rtol=0,
                atol=1e-6 * float(np.abs(sk_a.world()).max()),
            )
    assert len(fk_all(src)) == len(fk_all(out))
    # byte-minimal: the samplers repointed, accessors and views appended, the buffer grown
    assert_untouched(
        src,
        out,
        {"SK801"},
        changed={
            "/animations/1/samplers",
            "/animations/3/samplers",
            "/accessors/-",
            "/bufferViews/-",
        },
    )


def test_without_a_loop_contract_nothing_is_added(tmp_path, monkeypatch):
    src = _project(tmp_path, monkeypatch, '[tool.skelcli.clips]\n"walk" = {in-place = true}\n')
    code, text = run("fix", src, "--select", "SK801", "--dry-run")
    assert code == 0 and "nothing to fix" in text, text


def test_a_seam_that_is_not_a_missing_key_is_left(tmp_path, monkeypatch):
    # the Fox's Walk closes; ramp its last key away: the end is no longer one step short
    from motion_ref import Planted
    from test_motion_report import FOX

    pl = Planted(FOX)
    _, q, acc = pl.channel(1, pl.node("b_Spine02_03"), "rotation")
    a = np.radians(20.0)
    x, y, z, w = q[-1]
    q[-1] = [
        w * np.sin(a / 2) + x * np.cos(a / 2),
        y * np.cos(a / 2) + z * np.sin(a / 2),
        z * np.cos(a / 2) - y * np.sin(a / 2),
        w * np.cos(a / 2) - x * np.sin(a / 2),
    ]
    pl.write_values(acc, q)
    src = pl.save(tmp_path / "fox.gltf")
    (tmp_path / "pyproject.toml").write_text('[tool.skelcli.clips]\n"Walk" = {loop = true}\n')
    monkeypatch.chdir(tmp_path)
    assert motion_report(load(src), animations=["Walk"]).clips[0].seam_rotation > 2
    code, text = run("fix", src, "--select", "SK801", "--dry-run")
    assert code == 0 and "nothing to fix" in text, text
