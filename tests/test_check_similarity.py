"""The world-frame rules' proof by scales (check/frames._similarities): a clip whose scales are
(near) uniform and positive cannot shear, mirror or overflow, so the FK at every keyframe is
skipped. These tests measure what it skips: on random rigs with scales from exactly uniform
to visibly anisotropic, wherever the proof holds the measured frames are within its bound,
and the findings with the proof equal the findings measured without it."""

from __future__ import annotations

import numpy as np
import pytest
from gltfgen import Builder, write_gltf

from skelcli.commands.check import frames
from skelcli.commands.check.lint import lint_file

NOISE = (0.0, 0.0, 1e-9, 1e-7, 3e-6, 1e-4, 3e-2)  # relative spread of a scale's components


def _quat(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _scale(rng, n, noise):
    k = np.exp(rng.uniform(-1.5, 1.5, size=(n, 1)))
    return k * (1.0 + noise * rng.uniform(-1, 1, size=(n, 3)))


def _rig(rng, noise: float, matrix: bool, rest_noise: float = 0.0) -> dict:
    """A random joint tree (parents before children), animated by 1-3 clips; ``noise`` spreads
    the keyed scales' components, ``rest_noise`` the rest scales'."""
    b = Builder()
    n = int(rng.integers(2, 12))
    joints = []
    for i in range(n):
        props = {
            "translation": rng.normal(size=3).tolist(),
            "rotation": _quat(rng, 1)[0].tolist(),
            "scale": _scale(rng, 1, rest_noise)[0].tolist(),
        }
        if matrix and i == n // 2:
            m = np.eye(4)
            m[:3, :3] = np.diag(_scale(rng, 1, noise)[0])
            props = {"matrix": m.T.reshape(-1).tolist()}
        j = b.node(f"j{i}", **props)
        if i:
            b.child(joints[int(rng.integers(0, i))], j)
        else:
            b.json["scenes"][0]["nodes"].append(j)
        joints.append(j)
    b.json["skins"] = [{"joints": joints}]
    anims = []
    for _ in range(int(rng.integers(1, 4))):
        keys = int(rng.integers(2, 6))
        t = b.accessor(np.sort(rng.uniform(0, 2, size=keys)) + np.arange(keys) * 1e-3)
        samplers, channels = [], []
        for j in rng.choice(n, size=min(n, int(rng.integers(1, 5))), replace=False).tolist():
            path = str(rng.choice(["rotation", "translation", "scale"], p=[0.3, 0.2, 0.5]))
            if path == "scale":
                j = j // 2  # nearer the root: joints below it rotate, so a spread scale shears
            interp = str(rng.choice(["LINEAR", "STEP", "CUBICSPLINE"]))
            rows = keys * (3 if interp == "CUBICSPLINE" else 1)
            v = {
                "rotation": lambda rows=rows: _quat(rng, rows),
                "translation": lambda rows=rows: rng.normal(size=(rows, 3)),
                "scale": lambda rows=rows: _scale(rng, rows, noise),
            }[path]()
            samplers.append({"input": t, "output": b.accessor(v), "interpolation": interp})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": path}})
        anims.append({"samplers": samplers, "channels": channels})
    b.json["animations"] = anims
    return b.finish()


def _world_codes(findings) -> list:
    return [
        (f.code, f.pointer, f.message, f.magnitude)
        for f in findings
        if f.code in ("SK210", "SK213", "SK214")
    ]


def test_proof_by_scales_agrees_with_the_measured_frames(tmp_path, monkeypatch):
    rng = np.random.default_rng(20261218)
    proved, found = 0, 0
    real = frames._similarities
    for case in range(120):
        noise = NOISE[case % len(NOISE)]
        doc = _rig(rng, noise, matrix=case % 9 == 4, rest_noise=noise if case % 3 == 0 else 0.0)
        path = write_gltf(tmp_path / f"rig{case}.gltf", doc)
        verdicts, worst = [], []

        def spy(ctx, sub, trs, lim, verdicts=verdicts, worst=worst):
            ok = real(ctx, sub, trs, lim)
            verdicts.append(ok)
            if ok:  # what the proof skips: measure it, and hold it to the bound
                times = frames._sorted_unique(np.concatenate([tr.times for tr in trs]))
                fin, shear, det, _ = frames.measures(frames._animated_world(ctx, sub, trs, times))
                assert fin.all() and (det > 0).all()
                worst.append(float(shear.max()))
                assert shear.max() <= 0.5 * lim
            return ok

        monkeypatch.setattr(frames, "_similarities", spy)
        with_proof = _world_codes(lint_file(str(path)))
        monkeypatch.setattr(frames, "_similarities", lambda *a: False)
        measured = _world_codes(lint_file(str(path)))
        assert with_proof == measured, (case, noise)
        proved += sum(verdicts)
        found += any(c in ("SK213", "SK214") for c, *_ in measured)
    assert proved >= 40  # the proof holds for the near-uniform rigs...
    assert found >= 8  # ...and the anisotropic ones really shear (the comparison is not vacuous)


def _chain(levels: int) -> dict:
    """A chain of joints with uniform scales, rotating, with a LINEAR uniform scale key."""
    rng = np.random.default_rng(levels)
    b = Builder()
    prev = None
    for i in range(levels):
        j = b.node(
            f"j{i}",
            translation=[0.0, 1.0, 0.0],
            rotation=_quat(rng, 1)[0].tolist(),
            scale=[1.5, 1.5, 1.5],
        )
        if prev is None:
            b.json["scenes"][0]["nodes"].append(j)
        else:
            b.child(prev, j)
        prev = j
    b.json["skins"] = [{"joints": list(range(levels))}]
    t = b.accessor(np.array([0.0, 1.0]))
    out = b.accessor(np.array([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]))
    b.json["animations"] = [
        {
            "samplers": [{"input": t, "output": out}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "scale"}}],
        }
    ]
    return b.finish()


@pytest.mark.parametrize(
    "levels, lim, expect", [(3, 1e-4, True), (60, 1e-4, True), (3, 1e-12, True), (60, 1e-12, False)]
)
def test_rounding_along_the_chain_counts(tmp_path, levels, lim, expect):
    """The bound adds 1e-14 of shear per level for float64 rounding (about ten times what FK
    leaves): a limit near that is measured, not proved, on a long chain; what is proved is
    under the limit when measured."""
    from skelcli.commands.check.context import Ctx
    from skelcli.commands.check.findings import Options
    from skelcli.file.document import Document

    doc = Document(write_gltf(tmp_path / "chain.gltf", _chain(levels)))
    ctx = Ctx(doc, Options())
    sub, _ = ctx.rest_world
    assert len(sub.hierarchy.levels) - 1 == levels
    assert frames._similarities(ctx, sub, ctx.tracks, lim) is expect
    times = frames._sorted_unique(np.concatenate([tr.times for tr in ctx.tracks]))
    fin, shear, det, _ = frames.measures(frames._animated_world(ctx, sub, ctx.tracks, times))
    assert fin.all() and (det > 0).all() and shear.max() < levels * 1e-15
