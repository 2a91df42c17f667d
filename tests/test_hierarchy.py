"""Depth-sorted hierarchies from skins and scenes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import GEN, all_models

import skelcli


def check_invariants(sk):
    n = len(sk)
    assert (sk.parents < np.arange(n)).all() and (sk.parents >= -1).all()
    assert (np.diff(sk.depth) >= 0).all()  # level by level
    for d in range(len(sk.levels) - 1):  # each level one contiguous slice
        assert (sk.depth[sk.levels[d] : sk.levels[d + 1]] == d).all()
    assert sk.levels[-1] == n
    has = sk.parents >= 0
    assert (sk.depth[has] == sk.depth[sk.parents[has]] + 1).all()
    assert (sk.depth[~has] == 0).all()
    for d in range(len(sk.levels) - 1):  # glTF order within a level
        lvl = sk.nodes[sk.levels[d] : sk.levels[d + 1]]
        assert (np.diff(lvl) > 0).all()


def test_shuffled_node_order():
    sk = skelcli.load(GEN / "shuffled.gltf").skeleton("Body")
    check_invariants(sk)
    assert sk.names == ("Hips", "Spine", "Twist", "Head", "Arm", "Hand")
    assert sk.nodes.tolist() == [4, 3, 2, 5, 1, 0]
    assert sk.parents.tolist() == [-1, 0, 1, 1, 2, 4]
    assert sk.joint.tolist() == [True, True, False, True, True, True]
    assert sk.levels.tolist() == [0, 1, 2, 4, 5, 6]


def test_forest_and_anchor():
    asset = skelcli.load(GEN / "forest.gltf")
    split = asset.skeleton("Split")
    assert split.parents.tolist() == [-1, -1] and split.anchors.tolist() == [-1, -1]
    anchored = asset.skeleton("Anchored")
    assert anchored.nodes.tolist() == [3] and anchored.anchors.tolist() == [2]
    # the root's local includes its matrix ancestor: Rx(90)·T(0,1,0) + (0,0,5) = (0,0,6)
    w = skelcli.solve_fk(anchored.parents, anchored.rest_local())
    assert np.allclose(w[0, :3, 3], [0, 0, 6])


def test_scene_hierarchy_marks_joints():
    asset = skelcli.load(GEN / "chain.gltf")
    sc = asset.scene_hierarchy()
    check_invariants(sc)
    assert sc.nodes.tolist() == [0, 3, 1, 2]
    assert sc.joint.tolist() == [True, False, True, True]


def test_unknown_skin_suggests():
    asset = skelcli.load(GEN / "forest.gltf")
    with pytest.raises(skelcli.UsageError, match="did you mean 'Split'"):
        asset.skeleton("Splt")
    with pytest.raises(skelcli.UsageError, match="no skin 7"):
        asset.skeleton(7)


@pytest.mark.parametrize("path", all_models(), ids=lambda p: p.stem)
def test_skin_tree_is_joints_plus_intermediates(path):
    """The hierarchy holds exactly the joints plus non-joint nodes on paths between them."""
    asset = skelcli.load(path)
    for sk in asset.skeletons():
        check_invariants(sk)
        joints = set(asset.skin_joints(sk.skin))
        nodes = set(sk.nodes.tolist())
        assert joints <= nodes
        graph = asset.graph
        for n in nodes - joints:
            # an intermediate: it has a joint below it and is not above a single-chain top
            below = [j for j in joints if n in graph.ancestors(j)]
            assert below, f"node {n} has no joint below it"
        # the roots: no hierarchy root has a strict ancestor inside the node set
        for r in sk.roots.tolist():
            assert not set(graph.ancestors(int(sk.nodes[r]))) & nodes
        # minimality: a non-joint root must branch (else its child would be the common root)
        kids = sk.children()
        for r in sk.roots.tolist():
            if not sk.joint[r]:
                assert len(kids[r]) > 1
