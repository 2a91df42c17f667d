"""Every real sample model: loads, trees, and world matrices equal to an independent reference."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import all_models, corpus_models, need_shared
from reference import Reference

import skelcli

MODELS = all_models()


def sample_times(clip) -> list[float]:
    lo, hi = clip.time_range
    return [lo - 0.5, lo, lo + (hi - lo) * 0.37, (lo + hi) / 2, hi - 1e-3, hi, hi + 1.0]


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_world_matrices_match_reference(path):
    asset = skelcli.load(path)
    ref = Reference(str(path))
    for sk in [*asset.skeletons(), asset.scene_hierarchy()]:
        w = sk.world()[0]
        for i, n in enumerate(sk.nodes.tolist()):
            assert np.allclose(w[i], ref.world(n), rtol=1e-6, atol=1e-5), (sk.kind, n)
        for clip in asset.clips:
            ts = sample_times(clip)
            wa = sk.world(ts, clip)
            for f, t in enumerate(ts):
                over = ref.sample(clip.index, t)
                for i, n in enumerate(sk.nodes.tolist()):
                    assert np.allclose(wa[f, i], ref.world(n, over), rtol=1e-6, atol=1e-5), (
                        clip.index,
                        t,
                        n,
                    )


CONSISTENT = {
    "RiggedSimple",
    "RiggedFigure",
    "Fox",
    "SimpleSkin",
    "assimp_simple_skin",
    "assimp_quad_skin",
    "Animation_Skin_07",
    "Animation_Skin_09",
}


@pytest.mark.parametrize("path", [p for p in MODELS if p.stem in CONSISTENT], ids=lambda p: p.stem)
def test_bind_pose_equals_rest_pose(path):
    """Where the rest pose is the bind pose, world(j)·IBM(j) is one matrix for every joint:
    the identity, or the bind transform the exporter baked into the IBMs."""
    asset = skelcli.load(path)
    for sk in asset.skeletons():
        m = sk.skinning(sk.world())[0]
        scale = max(1.0, np.abs(m).max())
        assert np.abs(m - m[0]).max() <= 1e-5 * scale
        # the baked bind transform is a rigid frame (the mesh's bind-shape placement)
        r = m[0, :3, :3] / np.cbrt(np.linalg.det(m[0, :3, :3]))
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-4)


def test_list_assets_whose_rest_pose_is_not_the_bind_pose():
    need_shared()
    differ = []
    for path in corpus_models():
        asset = skelcli.load(path)
        for sk in asset.skeletons():
            m = sk.skinning(sk.world())[0]
            if np.abs(m - m[0]).max() > 1e-5 * max(1.0, np.abs(m).max()):
                differ.append(f"{path.stem}/skin {sk.skin}")
    msg = "rest pose != bind pose (the asset's own choice): " + ", ".join(differ)
    print(msg)
    warnings.warn(msg, stacklevel=1)
    assert not {d.split("/")[0] for d in differ} & CONSISTENT


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_every_animation_samples_finite(path):
    asset = skelcli.load(path)
    for clip in asset.clips:
        lo, hi = clip.time_range
        sk = (asset.skeletons() or [asset.scene_hierarchy()])[0]
        w = sk.world(np.linspace(lo, hi, 50), clip)
        assert np.isfinite(w).all()
