"""Every fast path against the simple reference implementation.

FK: the compiled kernel (when built) and the numpy level-batched path against a
recursive reference, to 1e-12 relative in float64: arbitrary batch dims, ``root=``,
non-affine bottom rows, non-finite values, parents that are valid (parents[i] < i)
but not level-sorted. Loading: the bulk-validated node paths against the per-node loop.
"""

from __future__ import annotations

import numpy as np
import pytest

from skelcli.model import fk, kernels

RTOL = 1e-12
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")  # inf/nan inputs on purpose


def reference_fk(parents, local, root=None):
    """The recursive form of the course notes, one matrix at a time."""
    parents = [int(p) for p in parents]
    local = np.asarray(local, dtype=np.float64)
    batch = (
        local.shape[:-3]
        if root is None
        else np.broadcast_shapes(local.shape[:-3], np.shape(root)[:-2])
    )
    lb = np.broadcast_to(local, batch + local.shape[-3:])
    rb = (
        None
        if root is None
        else np.broadcast_to(np.asarray(root, dtype=np.float64), (*batch, 4, 4))
    )
    out = np.empty(lb.shape)
    for b in np.ndindex(*batch):
        memo = {}

        def world(i, memo=memo, b=b):
            if i not in memo:
                p = parents[i]
                if p < 0 and rb is None:
                    memo[i] = np.array(lb[b][i])
                else:
                    memo[i] = _mul(rb[b] if p < 0 else world(p), lb[b][i])
            return memo[i]

        for i in range(len(parents)):
            out[b][i] = world(i)
    return out


def _mul(a, b):
    c = np.empty((4, 4))
    for r in range(4):
        for k in range(4):
            c[r, k] = a[r, 0] * b[0, k] + a[r, 1] * b[1, k] + a[r, 2] * b[2, k] + a[r, 3] * b[3, k]
    return c


def close(a, b):
    scale = max(1.0, float(np.nanmax(np.abs(np.where(np.isfinite(b), b, 0)), initial=0)))
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=RTOL * scale, equal_nan=True)


def random_parents(rng, n, sorted_levels):
    p = np.array(
        [-1]
        + [
            int(rng.integers(-1, i)) if rng.random() < 0.1 else int(rng.integers(0, i))
            for i in range(1, n)
        ],
        dtype=np.int64,
    )
    if sorted_levels:  # renumber level by level (the loader's order)
        depth = np.zeros(n, dtype=np.int64)
        for i in range(n):
            depth[i] = 0 if p[i] < 0 else depth[p[i]] + 1
        order = np.argsort(depth, kind="stable")
        flat = np.empty(n, dtype=np.int64)
        flat[order] = np.arange(n)
        p = np.where(p[order] >= 0, flat[np.maximum(p[order], 0)], -1)
    return p


def random_local(rng, shape, affine=True):
    m = rng.normal(size=(*shape, 4, 4))
    if affine:
        m[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    return m


SOLVERS = {"solve_fk": fk.solve_fk, "numpy": fk.solve_fk_numpy}


needs_kernel = pytest.mark.skipif(not kernels.active, reason=f"the {kernels.description}")


def kernel_solver(parents, local, root=None):
    if not kernels.active:
        pytest.skip(f"the {kernels.description}")
    return fk.solve_fk(parents, local, root)


SOLVERS["kernel"] = kernel_solver


@pytest.fixture(params=sorted(SOLVERS))
def solver(request):
    return SOLVERS[request.param]


@pytest.mark.parametrize("sorted_levels", [True, False])
@pytest.mark.parametrize("affine", [True, False])
@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_fk_matches_reference(solver, sorted_levels, affine, batch):
    rng = np.random.default_rng(hash((sorted_levels, affine, batch)) % 2**32)
    for n in (1, 2, 7, 30):
        parents = random_parents(rng, n, sorted_levels)
        local = random_local(rng, (*batch, n), affine)
        close(solver(parents, local), reference_fk(parents, local))


@pytest.mark.parametrize(
    "root_shape,local_batch",
    [((4, 4), (3,)), ((3, 4, 4), (3,)), ((3, 4, 4), ()), ((2, 1, 4, 4), (3,)), ((4, 4), ())],
)
@pytest.mark.parametrize("affine", [True, False])
def test_fk_root_broadcasts(solver, root_shape, local_batch, affine):
    rng = np.random.default_rng(7)
    parents = random_parents(rng, 12, sorted_levels=False)
    local = random_local(rng, (*local_batch, 12), affine)
    root = random_local(rng, root_shape[:-2], affine)
    got = solver(parents, local, root)
    want = reference_fk(parents, local, root)
    assert got.shape == want.shape
    close(got, want)


def test_fk_nonfinite_same_as_reference(solver):
    rng = np.random.default_rng(3)
    parents = random_parents(rng, 10, sorted_levels=False)
    local = random_local(rng, (4, 10))
    local[1, 3, 0, 3] = np.inf
    local[2, 5, 1, 1] = np.nan
    local[3, 0, 3, 0] = -np.inf  # a non-affine, non-finite bottom row
    got, want = solver(parents, local), reference_fk(parents, local)
    assert (np.isnan(got) == np.isnan(want)).all()
    close(got, want)


def test_fk_inputs_other_layouts(solver):
    rng = np.random.default_rng(5)
    parents = random_parents(rng, 9, sorted_levels=True).astype(np.int32)
    base = random_local(rng, (9, 6))  # (N, F, 4, 4): frames are not the leading dim
    local = np.swapaxes(base, 0, 1)  # a non-contiguous view
    close(solver(parents, local), reference_fk(parents, local))
    close(
        solver(parents.tolist(), local.astype(np.float32)),
        reference_fk(parents, local.astype(np.float32)),
    )
    t = np.swapaxes(random_local(rng, (6, 9)), -1, -2)  # transposed matrices: general 4x4
    close(solver(parents, t), reference_fk(parents, t))


def test_fk_does_not_modify_inputs(solver):
    rng = np.random.default_rng(9)
    parents = random_parents(rng, 8, sorted_levels=False)
    local, root = random_local(rng, (3, 8)), random_local(rng, ())
    lc, rc = local.copy(), root.copy()
    solver(parents, local, root)
    assert (local == lc).all() and (root == rc).all()


def test_fk_empty_and_errors(solver):
    assert solver(np.zeros(0, dtype=np.int64), np.zeros((3, 0, 4, 4))).shape == (3, 0, 4, 4)
    with pytest.raises(fk.SkelcliError):
        solver([-1, 1], np.zeros((2, 4, 4)))
    with pytest.raises(fk.SkelcliError):
        solver([-1, -2], np.zeros((2, 4, 4)))
    with pytest.raises(fk.SkelcliError):
        solver([-1], np.zeros((1, 3, 3)))
    with pytest.raises(fk.SkelcliError):
        solver([-1], np.zeros((1, 4, 4)), np.zeros((3,)))


def test_fk_errors_on_int64_arrays(solver):
    """The direct kernel path (float64 locals, int64 parents) gives the same errors."""
    for bad in ([-1, 1], [-1, -2], [0, 0]):
        with pytest.raises(fk.SkelcliError, match="depth-sorted"):
            solver(np.array(bad, dtype=np.int64), np.zeros((3, 2, 4, 4)))
    with pytest.raises(fk.SkelcliError):
        solver(np.array([-1, 0], dtype=np.int64), np.zeros((3, 3, 4, 4)))
    assert solver(np.zeros(0, dtype=np.int64), np.zeros((0, 4, 4))).shape == (0, 4, 4)


# ---------------------------------------------------------------- loading fast paths
import copy  # noqa: E402
import json  # noqa: E402

from conftest import FIXTURES, all_models  # noqa: E402

from skelcli.errors import AssetError  # noqa: E402
from skelcli.file.document import Document  # noqa: E402
from skelcli.model import bulk, hierarchy, loader  # noqa: E402
from skelcli.model.reader import Reader  # noqa: E402


def _doc(tmp_path, obj, name="t.gltf"):
    p = tmp_path / name
    p.write_text(json.dumps(obj))
    return Document(p)


def _slow(monkeypatch):
    """Force the per-node loops (the reference) by failing the bulk pre-check."""
    monkeypatch.setattr(bulk, "all_dicts", lambda items: False)


def _graph_and_rest(doc):
    """The node graph and rest pose through a new reader, raising as the loader does."""
    r = Reader(doc)
    g = r.graph
    r.raise_first("graph")
    rest = r.rest
    r.raise_first("rest")
    return g, rest


def _same_graph(a, b):
    assert a[0].parent.tolist() == b[0].parent.tolist()
    assert a[0].children == b[0].children
    assert a[0].names == b[0].names
    assert a[0].depth.tolist() == b[0].depth.tolist()
    for key in ("t", "r", "s", "local", "has_matrix"):
        np.testing.assert_array_equal(getattr(a[1], key), getattr(b[1], key))


def _reference_scene_members(graph, roots):
    members = np.zeros(len(graph), dtype=bool)
    stack = list(roots)
    while stack:
        i = stack.pop()
        if not members[i]:
            members[i] = True
            stack.extend(graph.children[i])
    return members


def _reference_subset_depth(graph, members):
    nodes = np.flatnonzero(members)
    hdepth = np.zeros(len(graph), dtype=np.int64)
    for nd in nodes[np.argsort(graph.depth[nodes], kind="stable")].tolist():
        p = graph.parent[nd]
        hdepth[nd] = hdepth[p] + 1 if p >= 0 and members[p] else 0
    return hdepth[nodes]


MODELS = all_models() + sorted((FIXTURES / "gen").glob("*.gltf"))


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_loading_fast_path_equals_per_node_loop(path, monkeypatch):
    doc = Document(path)
    fast = _graph_and_rest(doc)
    asset = loader.Asset(doc)
    hs = [asset.scene_hierarchy(), *asset.skeletons()]
    with monkeypatch.context() as m:
        _slow(m)
        slow = _graph_and_rest(doc)
    _same_graph(fast, slow)
    g = fast[0]
    _, roots = hierarchy.scene_roots(Reader(doc), [])
    assert bulk.reachable(g.parent, roots).tolist() == _reference_scene_members(g, roots).tolist()
    for h in hs:
        members = np.zeros(len(g), dtype=bool)
        members[h.nodes] = True
        order = np.lexsort((np.flatnonzero(members), _reference_subset_depth(g, members)))
        assert h.nodes.tolist() == np.flatnonzero(members)[order].tolist()
        assert h.depth.tolist() == _reference_subset_depth(g, members)[order].tolist()
        assert all(
            bool(h.joint[i])
            == (int(n) in set(asset.skin_joints(h.skin)) if h.skin is not None else h.joint[i])
            for i, n in enumerate(h.nodes.tolist())
        )


def _random_scene(rng, n):
    parents = np.maximum(np.arange(n) - 1 - rng.integers(0, 4, size=n), -1)
    perm = rng.permutation(n)
    nodes = [{"name": f"n{i}"} for i in range(n)]
    for i in range(n):
        nd = nodes[perm[i]]
        if parents[i] >= 0:
            nodes[perm[parents[i]]].setdefault("children", []).append(int(perm[i]))
        kind = rng.integers(0, 4)
        if kind == 0:
            nd["matrix"] = [float(x) for x in rng.normal(size=16)]
        elif kind == 1:
            nd["translation"] = [1, 2.5, -3]
            nd["rotation"] = [0.0, 0.0, 0.6, 0.8]
        elif kind == 2:
            nd["scale"] = [2, 2, 2]
    return {
        "asset": {"version": "2.0"},
        "nodes": nodes,
        "scenes": [{"nodes": [int(perm[i]) for i in np.flatnonzero(parents < 0)]}],
    }


def test_random_scenes_fast_equals_slow(tmp_path, monkeypatch):
    rng = np.random.default_rng(11)
    for n in (1, 5, 60, 400):
        doc = _doc(tmp_path, _random_scene(rng, n))
        fast = _graph_and_rest(doc)
        with monkeypatch.context() as m:
            _slow(m)
            slow = _graph_and_rest(doc)
        _same_graph(fast, slow)
        assert bulk.depths(fast[0].parent).tolist() == fast[0].depth.tolist()


BAD_NODES = [
    ("children", "x"),
    ("children", None),
    ("children", [True]),
    ("children", [1.0]),
    ("children", [-1]),
    ("children", [99]),
    ("children", [0]),
    ("children", [2, 2]),
    ("children", [10**30]),
    ("translation", [1, 2]),
    ("translation", [1, 2, True]),
    ("translation", [1, 2, "3"]),
    ("translation", None),
    ("translation", [1, 2, 10**400]),
    ("rotation", [0, 0, 0]),
    ("scale", {"x": 1}),
    ("matrix", [1] * 15),
    ("matrix", [None] * 16),
    ("name", 5),
]


@pytest.mark.parametrize("key,value", BAD_NODES, ids=[f"{k}={v!r}"[:30] for k, v in BAD_NODES])
def test_bad_nodes_same_error_fast_and_slow(tmp_path, monkeypatch, key, value):
    base = {
        "asset": {"version": "2.0"},
        "nodes": [{"children": [1]}, {"children": [2]}, {}, {"children": [1]}],
    }
    base["nodes"][3] = {}
    obj = copy.deepcopy(base)
    obj["nodes"][1][key] = value
    doc = _doc(tmp_path, obj)

    def outcome():
        try:
            g, r = _graph_and_rest(doc)
            return ("ok", g.parent.tolist(), g.names, r.local.tolist())
        except (AssetError, OverflowError) as e:
            return ("error", type(e).__name__, str(e))

    fast = outcome()
    with monkeypatch.context() as m:
        _slow(m)
        slow = outcome()
    assert fast == slow


def test_node_loop_same_error(tmp_path, monkeypatch):
    obj = {"asset": {"version": "2.0"}, "nodes": [{}, {"children": [2]}, {"children": [1]}]}
    doc = _doc(tmp_path, obj)
    with pytest.raises(AssetError) as fast:
        _graph_and_rest(doc)
    _slow(monkeypatch)
    with pytest.raises(AssetError) as slow:
        _graph_and_rest(doc)
    assert str(fast.value) == str(slow.value) and "loop" in str(fast.value)
    assert bulk.depths(np.array([-1, 2, 1])) is None


def test_depths_and_reachable_deep_chain():
    n = 100_000
    parent = np.arange(n) - 1
    assert bulk.depths(parent).tolist() == list(range(n))
    assert bulk.reachable(parent, [n // 2]).sum() == n - n // 2


# ---------------------------------------------------------------- sampling kernel
from skelcli.model import sampling  # noqa: E402


def _keys(rng, n, c, interp, rotation, dup=False):
    times = np.sort(rng.uniform(0, 3, size=n))
    if dup and n > 2:
        times[1] = times[2]  # two keys at the same time (td == 0)
    m = 3 * n if interp == "CUBICSPLINE" else n
    values = rng.normal(size=(m, c))
    if rotation and rng.random() < 0.5:
        values[1::2] *= -1  # opposite hemispheres: the shortest-arc sign flip
    if rotation and n > 1:
        values[1] = values[0] * (1 + 1e-12)  # nearly identical keys: the small-angle branch
    return times, values


@pytest.mark.parametrize("interp", ["LINEAR", "STEP", "CUBICSPLINE"])
@pytest.mark.parametrize("rotation", [False, True])
@pytest.mark.parametrize("n", [1, 2, 5, 40])
@needs_kernel
def test_sampler_kernel_matches_numpy(interp, rotation, n):
    rng = np.random.default_rng(n * 7 + rotation)
    for dup in (False, True):
        c = 4 if rotation else int(rng.integers(1, 5))
        times, values = _keys(rng, n, c, interp, rotation, dup)
        t = np.concatenate(
            [rng.uniform(-1, 4, size=300), times, [times[0], times[-1], -np.inf, np.inf, np.nan]]
        )
        got = sampling._sample_kernel(times, values, interp, t, rotation)
        if dup and n > 2:  # repeated key times: not strictly increasing, left to numpy
            assert got is None
            continue
        with np.errstate(all="ignore"):
            want = sampling._sample(times, values, interp, t, rotation)
        assert got.shape == want.shape
        close(got, want)


def test_sampler_kernel_leaves_unsorted_times_to_numpy():  # with the kernel off: None anyway
    times, values = np.array([0.0, 2.0, 1.0, 3.0]), np.arange(8.0).reshape(4, 2)
    assert sampling._sample_kernel(times, values, "LINEAR", np.array([0.5]), False) is None
    assert (
        sampling._sample_kernel(times[[0, 1, 1, 3]], values, "LINEAR", np.array([0.5]), False)
        is None
    )


@needs_kernel
@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_clip_sampling_kernel_equals_numpy(path, monkeypatch):
    asset = loader.load(path)
    for clip in asset.clips:
        lo, hi = clip.time_range
        t = np.linspace(lo - 0.3, hi + 0.3, 501)
        try:
            fast = clip.sample(t)
        except AssetError:
            continue
        with monkeypatch.context() as m:
            m.setattr(sampling, "_sample_kernel", lambda *a: None)
            slow = clip.sample(t)
        assert fast.keys() == slow.keys()
        for k in fast:
            close(fast[k], slow[k])


# ---------------------------------------------------------------- tree --json text
from skelcli.commands.tree import render as output  # noqa: E402
from skelcli.commands.tree.report import TreeReport  # noqa: E402


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_tree_json_text_is_json_dumps(path):
    asset = loader.load(path)
    hs = [h.hierarchy for h in [asset.scene_hierarchy(), *asset.skeletons()]]
    model = f'{path.name} \u00e9"\\/'  # escapes in the model path too
    r = TreeReport(model, hs, None, ["KHR_x\u00e9"], [])
    assert output.tree_json_text(r) == json.dumps(output.tree_json(r))


def test_tree_json_text_escapes_names(tmp_path):
    names = [
        "",
        "plain",
        'q"uote',
        "back\\slash",
        "tab\there",
        "\u00e9\u4e2d\U0001f600",
        "\x00\x1f",
        "</script>",
    ]
    nodes = [{"name": n} for n in names]
    nodes[0]["children"] = list(range(1, len(names)))
    doc = loader.Asset(_doc(tmp_path, {"asset": {"version": "2.0"}, "nodes": nodes}))
    h = doc.scene_hierarchy().hierarchy
    assert output.hierarchy_json_text(h) == json.dumps(output.hierarchy_json(h))
    assert json.loads(output.hierarchy_json_text(h))["nodes"][5]["name"] == names[5]


def test_quiet_is_errstate_ignore_and_cheap_when_nested():
    """fp.quiet: numpy's warnings off inside (nested or not), the caller's state back after,
    and a thread keeps its own state (the flag is a context variable, as numpy's state is)."""
    import threading
    import warnings

    from skelcli.file.fp import quiet

    before = np.geterr()
    with quiet():
        assert set(np.geterr().values()) == {"ignore"}
        with quiet(), warnings.catch_warnings():
            warnings.simplefilter("error")
            assert np.isnan(np.zeros(1) / np.zeros(1))[0]
        assert set(np.geterr().values()) == {"ignore"}
        seen = {}
        t = threading.Thread(target=lambda: seen.update(np.geterr()))
        t.start()
        t.join()
        assert seen == before  # a new thread starts from the defaults
        with quiet():
            pass
    assert np.geterr() == before
