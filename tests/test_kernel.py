"""The compiled kernel (skelcli/model/_fkc.c) behind skelcli/model/kernels.py.

- Every exported C function refuses hostile sizes, formats and lengths with ValueError/TypeError
  and a message of its own. All of them run in one subprocess, so a segfault is a failed test
  naming the case that killed it, not a dead pytest.
- The kernel agrees with the numpy implementations on random inputs (1e-12 relative), and its
  4x4 products are exactly the left-to-right sums (no FMA contraction).
- ``skelcli --version`` names the kernel's state: active / not built / disabled by SKELCLI_NO_EXT=1.
Kernel-only tests skip with a reason when the kernel is not built (or switched off).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skelcli import __version__
from skelcli.model import fk, kernels, sampling, transforms

needs_kernel = pytest.mark.skipif(not kernels.active, reason=f"the {kernels.description}")
RTOL = 1e-12

# ------------------------------------------------------------------ hostile arguments
# Valid arguments for each function (F frames, N nodes, K composed columns, NK keys, NT times,
# C channels); each case replaces one of them by an expression evaluated in this namespace.
PRELUDE = """
import array
import numpy as np
from skelcli.model import kernels
K_ = kernels._fkc
F, N, K, NK, NT, C = 2, 3, 2, 4, 5, 3
def ro(a):
    a = np.array(a)
    a.flags.writeable = False
    return a
def gap(a):  # the same shape and length, not contiguous
    return np.repeat(a, 2, axis=-1)[..., ::2]
W = np.empty((F, N, 4, 4)); L = np.zeros((F, N, 4, 4)); P = np.array([-1, 0, 1]); R = np.zeros((F, 4, 4))
O = np.empty((F, N, 4, 4)); T = np.zeros((F, K, 3)); Q = np.zeros((F, K, 4)); S = np.ones((F, K, 3))
COLS = np.array([0, 2])
KT = np.arange(NK, dtype=np.float64); V = np.zeros((NK, C)); TT = np.linspace(-1, 5, NT); OUT = np.empty((NT, C))
E = np.empty(0)
W1, L1, P1 = np.empty((1, 1, 4, 4)), np.zeros((1, 1, 4, 4)), np.array([-1])  # the issue's one-matrix case
NF = 3; FM = np.zeros((NF, 4, 4)); FO = np.empty((NF, 6)); MO = np.empty((NF, 3))
"""

SIGNATURES = {  # name: [(argument expression, kind)]; kinds: f (float64 in), o (float64 out), i (int64), n (size)
    "solve": [("W", "o"), ("L", "f"), ("P", "i"), ("R", "f"), ("F", "n"), ("N", "n")],
    "compose": [
        ("O", "o"),
        ("T", "f"),
        ("Q", "f"),
        ("S", "f"),
        ("COLS", "i"),
        ("F", "n"),
        ("N", "n"),
        ("K", "n"),
    ],
    "sample": [
        ("KT", "f"),
        ("V", "f"),
        ("TT", "f"),
        ("OUT", "o"),
        ("0", "n"),
        ("0", "n"),
        ("NK", "n"),
        ("C", "n"),
        ("NT", "n"),
    ],
    "frames": [("FM", "f"), ("FO", "o"), ("NF", "n")],
    "mismatch": [("FM", "f"), ("MO", "o"), ("NF", "n")],
}

SIZE_SUBS = {  # replacement: what it probes
    "-1": "negative",
    "-2**64": "negative, beyond int64",
    "2**63": "beyond Py_ssize_t",
    "2**64": "beyond uint64",
    "2**62": "a product that overflows",
    "2**57 + 1": "the issue's segfault",
    "2**55": "a product that fits, too big",
    "{v} + 1": "one too many",
    "1.0": "a float",
    "'2'": "a str",
    "None": "None",
    "True and 2**70": "a huge int",
}
BUFFER_SUBS = {  # kind -> replacements (what it probes)
    "f": {
        "{v}.astype(np.float32)": "float32",
        "{v}.astype(np.int64)": "int64 for float64",
        "{v}.astype('>f8')": "big-endian float64",
        "{v}.astype(np.complex128)": "complex",
        "{v}.view(np.uint8)": "bytes view",
        "gap({v})": "not contiguous",
        "{v}.tolist()": "a list, no buffer",
        "{v}.ravel()[:-1]": "one value short",
        "np.append({v}, 0.0)": "one value more",
        "np.zeros({v}.size, dtype=[('a', '<f8')])": "a structured dtype",
        "None": "None",
        "memoryview({v}.tobytes())": "raw bytes",
    },
    "i": {
        "{v}.astype(np.int32)": "int32",
        "{v}.astype(np.float64)": "float64 for int64",
        "{v}.astype(np.uint64)": "uint64",
        "{v}.astype('>i8')": "big-endian int64",
        "gap({v})": "not contiguous",
        "{v}[:-1]": "one value short",
        "np.append({v}, 0)": "one value more",
        "{v}.tolist()": "a list",
        "None": "None",
    },
}
BUFFER_SUBS["o"] = {
    **BUFFER_SUBS["f"],
    "ro({v})": "read-only",
    "{v}.tobytes()": "bytes (read-only)",
    "bytearray({v}.tobytes())": "bytearray (format B)",
}


def _hostile_cases() -> list[tuple[str, str, str]]:
    """(id, call, probe) for every argument of every function, plus the hand-made ones."""
    cases = []
    for name, sig in SIGNATURES.items():
        for pos, (value, kind) in enumerate(sig):
            subs = SIZE_SUBS if kind == "n" else BUFFER_SUBS[kind]
            for sub, probe in subs.items():
                if (name, pos, sub) in (("solve", 3, "None"), ("sample", 4, "{v} + 1")):
                    continue  # root=None and interp 1 (STEP) are valid
                args = [v for v, _ in sig]
                args[pos] = sub.format(v=value)
                cases.append((f"{name}-arg{pos}-{probe}", f"K_.{name}({', '.join(args)})", probe))
    cases += [
        (f"{name}-{probe}", call, probe)
        for name, call, probe in [
            (
                "solve",
                "K_.solve(W1, L1, P1, None, 2**57 + 1, 1)",
                "size product wraps",
            ),  # 16 * 8 * (2**57 + 1) wraps to 128
            ("solve", "K_.solve(W, L, P, None, 2**62, 2**62)", "both sizes huge"),
            ("solve", "K_.solve(W, L, P, None, F * N, 1)", "same product, other shape"),
            ("solve", "K_.solve(W, L, P, None, 2**50, N)", "sizes that fit but lie"),
            ("solve", "K_.solve(W, L, P, R, 2**59, 0)", "root sizes overflow"),
            ("solve", "K_.solve(W, L, np.array([-1, 0, 2]), None, F, N)", "parents[i] == i"),
            ("solve", "K_.solve(W, L, np.array([-1, 0, 3]), None, F, N)", "parents[i] > i"),
            ("solve", "K_.solve(W, L, np.array([-1, -2, 0]), None, F, N)", "parents below -1"),
            ("solve", "K_.solve(W, L, np.array([-1, 0, -2**63]), None, F, N)", "parents int64 min"),
            ("solve", "K_.solve(W, W, P, None, F, N)", "out is local"),
            (
                "solve",
                "K_.solve(W, L, W.ravel()[:3].view(np.int64), None, F, N)",
                "out overlaps parents",
            ),
            ("solve", "K_.solve(W, L, P, W[0], F, N)", "out overlaps root"),
            ("solve", "K_.solve(W, L, P)", "too few arguments"),
            ("compose", "K_.compose(O, T, Q, S, np.array([0, 3]), F, N, K)", "cols[j] == N"),
            ("compose", "K_.compose(O, T, Q, S, np.array([-1, 0]), F, N, K)", "cols below 0"),
            ("compose", "K_.compose(O, T, Q, S, COLS, 2**62, N, 2**62)", "F and K huge"),
            ("compose", "K_.compose(O, T, Q, S, COLS, F, 2**59, K)", "N huge"),
            (
                "compose",
                "K_.compose(O, O[..., :3].copy(), Q, S, COLS, F, N, K)",
                "t of the wrong size",
            ),
            (
                "compose",
                "K_.compose(O, O.ravel()[:F * K * 3], Q, S, COLS, F, N, K)",
                "out overlaps t",
            ),
            (
                "compose",
                "K_.compose(O, T, Q, S, O.ravel()[:K].view(np.int64), F, N, K)",
                "out overlaps cols",
            ),
            ("sample", "K_.sample(KT, V, TT, OUT, 3, 0, NK, C, NT)", "interp 3"),
            ("sample", "K_.sample(KT, V, TT, OUT, 0, 2, NK, C, NT)", "rotation 2"),
            ("sample", "K_.sample(KT, V, TT, OUT, 0, 1, NK, C, NT)", "rotation with 3 channels"),
            ("sample", "K_.sample(KT, V, TT, OUT, 2, 0, NK, C, NT)", "CUBICSPLINE needs 3n values"),
            ("sample", "K_.sample(KT[:0], V[:0], TT, OUT, 0, 0, 0, C, NT)", "no keys"),
            ("sample", "K_.sample(KT, V[:, :0], TT, OUT[:, :0], 0, 0, NK, 0, NT)", "no channels"),
            ("sample", "K_.sample(KT, V, TT, OUT, 2, 0, 2**61, C, NT)", "3n overflows"),
            ("sample", "K_.sample(KT, V, TT, OUT, 0, 0, NK, 2**61, NT)", "c overflows"),
            ("sample", "K_.sample(KT, V, TT, OUT, 0, 0, NK, C, 2**61)", "nt overflows"),
            ("sample", "K_.sample(KT, V, TT, TT.reshape(NT, 1), 0, 0, NK, 1, NT)", "out is t"),
            ("sample", "K_.sample(KT, V, TT[:NK], V, 0, 0, NK, C, NK)", "out is values"),
            ("frames", "K_.frames(FM, FM.reshape(-1)[:NF * 6], NF)", "out overlaps m"),
            ("frames", "K_.frames(FM, FO, 2**61)", "n overflows"),
            ("mismatch", "K_.mismatch(FM, FM.reshape(-1)[:NF * 3], NF)", "out overlaps d"),
            ("mismatch", "K_.mismatch(FM, MO, 2**61)", "n overflows"),
        ]
    ]
    return cases


CASES = _hostile_cases()

RUNNER = (
    PRELUDE
    + """
import json, sys
for cid, call in json.load(sys.stdin):
    print(json.dumps({"id": cid, "start": True}), flush=True)
    try:
        eval(call)
        res = {"id": cid, "type": None, "msg": ""}
    except Exception as e:
        res = {"id": cid, "type": type(e).__name__, "msg": str(e)}
    print(json.dumps(res), flush=True)
# after every refusal the kernel still computes: one solve against numpy
rng = np.random.default_rng(0)
loc = rng.normal(size=(F, N, 4, 4)); w = np.empty_like(loc)
K_.solve(w, loc, P, None, F, N)
ok = np.allclose(w[:, 2], loc[:, 0] @ loc[:, 1] @ loc[:, 2], rtol=1e-12, atol=1e-12)
print(json.dumps({"id": "final", "type": None, "msg": str(ok)}), flush=True)
"""
)


def _clean_env() -> dict:
    env = dict(os.environ)
    env.pop("SKELCLI_NO_EXT", None)
    return env


@pytest.fixture(scope="module")
def hostile_results() -> dict:
    """Every case's outcome from one subprocess; a crash or a hang names the case it died in."""
    calls = [[c, call] for c, call, _ in CASES] + [[c, call] for c, call in NOTHING]
    proc = subprocess.Popen(
        [sys.executable, "-c", RUNNER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_clean_env(),
    )
    try:  # the cases take well under a second; a minute means a loop that never ends
        out, err = proc.communicate(json.dumps(calls), timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        err = "timed out after 60 s\n" + err
    results, started = {}, None
    for line in out.splitlines():
        rec = json.loads(line)
        if rec.pop("start", False):
            started = rec["id"]
        else:
            results[rec["id"]], started = rec, None
    results["_died"] = (proc.returncode, started, err[-2000:])
    return results


def test_the_hostile_cases_cover_every_exported_function():
    exported = (
        {name for name in dir(kernels._fkc) if not name.startswith("_")}
        if kernels.active
        else set(SIGNATURES)
    )
    assert exported == set(SIGNATURES)
    assert len(CASES) > 150 and len({c for c, _, _ in CASES}) == len(CASES)


@needs_kernel
@pytest.mark.parametrize("cid,call,probe", CASES, ids=[c for c, _, _ in CASES])
def test_hostile_arguments_raise_cleanly(hostile_results, cid, call, probe):
    if cid not in hostile_results:
        code, started, err = hostile_results["_died"]
        pytest.fail(
            f"the kernel process died (exit {code}) in case {started!r}, before {cid!r}:\n{err}"
        )
    res = hostile_results[cid]
    assert res["type"] in ("ValueError", "TypeError"), f"{call} -> {res}"
    if call.count(",") >= 5:  # the right number of arguments: the kernel's own message
        name = cid.split("-")[0]
        assert res["msg"].startswith(f"_fkc.{name}: ") or res["msg"].endswith(
            f"{name}() takes exactly"
        ), res


@needs_kernel
def test_the_kernel_survives_and_computes_after_refusals(hostile_results):
    assert hostile_results["_died"][0] == 0, hostile_results["_died"]
    assert hostile_results["final"]["msg"] == "True"


@needs_kernel
@pytest.mark.parametrize(
    "cid,want",
    [
        ("solve-size product wraps", r"_fkc\.solve: the sizes of world/local overflow"),
        ("solve-arg4-negative", r"batch must not be negative"),
        ("solve-arg4-beyond Py_ssize_t", r"batch is too large"),
        ("solve-arg5-a float", r"n must be an int, not float"),
        (
            "solve-sizes that fit but lie",
            r"world holds 96 values, the sizes given need 54043195528445952",
        ),
        ("solve-arg0-read-only", r"world must be writable"),
        ("solve-arg1-not contiguous", r"local must be C-contiguous"),
        ("solve-arg2-int32", r"parents must hold int64 \(format 'i', item size 4\)"),
        ("solve-arg1-big-endian float64", r"local must hold float64"),
        ("solve-arg1-a list, no buffer", r"local must be a buffer of float64, not list"),
        ("solve-parents[i] == i", r"parents must satisfy -1 <= parents\[i\] < i"),
        ("solve-out is local", r"the output overlaps local"),
        ("solve-root sizes overflow", r"the sizes of root overflow"),
        ("compose-cols[j] == N", r"cols must satisfy 0 <= cols\[j\] < N"),
        ("compose-F and K huge", r"the sizes of out overflow"),
        ("compose-out overlaps cols", r"the output overlaps cols"),
        ("sample-interp 3", r"needs interp 0-2"),
        ("sample-3n overflows", r"the sizes of values overflow"),
        ("sample-CUBICSPLINE needs 3n values", r"values holds 12 values, the sizes given need 36"),
        ("sample-out is values", r"the output overlaps values"),
    ],
)
def test_hostile_messages(hostile_results, cid, want):
    assert re.search(want, hostile_results[cid]["msg"]), hostile_results[cid]


@needs_kernel
def test_accepted_buffers_other_than_numpy():
    """Any exporter with the right format works: array.array('d'/'q') and memoryviews."""
    import array

    loc = np.random.default_rng(1).normal(size=(1, 2, 4, 4))
    w = array.array("d", bytes(8 * 32))
    kernels._fkc.solve(
        w, memoryview(loc).cast("B").cast("d"), array.array("q", [-1, 0]), None, 1, 2
    )
    np.testing.assert_allclose(
        np.frombuffer(w).reshape(2, 4, 4)[1], loc[0, 0] @ loc[0, 1], rtol=RTOL
    )


NOTHING = [  # valid calls with no work, however large the other size (no 2**62-long empty loop)
    ("solve-n 0, batch 2**62", "K_.solve(E, E, E.view(np.int64), None, 2**62, 0)"),
    ("solve-batch 0, root", "K_.solve(E, E, E.view(np.int64), E[:0], 0, 0)"),
    (
        "compose-K 0, F 2**62",
        "K_.compose(E, E.copy(), E.copy(), E.copy(), E.view(np.int64), 2**62, 0, 0)",
    ),
    ("sample-nt 0", "K_.sample(KT, V, E, E.copy(), 0, 0, NK, C, 0)"),
    ("frames-n 0", "K_.frames(E, E.copy(), 0)"),
    ("mismatch-n 0", "K_.mismatch(E, E.copy(), 0)"),
]


@needs_kernel
@pytest.mark.parametrize("cid,call", NOTHING, ids=[c for c, _ in NOTHING])
def test_valid_calls_without_work_return_at_once(hostile_results, cid, call):
    res = hostile_results.get(cid, {"type": "missing", "died": hostile_results["_died"]})
    assert res["type"] is None, res


# ------------------------------------------------------------------ kernel against numpy
def _rel_close(got, want):
    scale = max(1.0, float(np.abs(want).max(initial=0)))
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * scale)


def _random_parents(rng, n):
    return np.array([-1] + [int(rng.integers(-1, i)) for i in range(1, n)], dtype=np.int64)


@needs_kernel
@pytest.mark.parametrize("seed", range(20))
def test_solve_agrees_with_numpy(seed):
    rng = np.random.default_rng(seed)
    n, b = int(rng.integers(1, 40)), int(rng.integers(1, 6))
    parents = _random_parents(rng, n)
    local = rng.normal(size=(b, n, 4, 4)) * rng.uniform(0.1, 3)
    root = rng.normal(size=(b, 4, 4)) if seed % 2 else None
    got = kernels.solve(local, parents, root)
    _rel_close(got, fk.solve_fk_numpy(parents, local, root))
    _rel_close(fk.solve_fk(parents, local, root), got)


@needs_kernel
def test_solve_is_the_left_to_right_sum_exactly():
    """No FMA contraction: each entry is ((a0*b0 + a1*b1) + a2*b2) + a3*b3 in float64, bit for bit
    (Python floats round every operation), whichever compiler built the kernel."""
    rng = np.random.default_rng(11)
    local = rng.normal(size=(3, 5, 4, 4))
    parents = np.array([-1, 0, 1, 1, 3])
    got = kernels.solve(local, parents)
    for b in range(3):
        world = []
        for i, p in enumerate(parents):
            a, m = (world[p] if p >= 0 else None), local[b, i].tolist()
            world.append(
                m
                if a is None
                else [
                    [
                        a[r][0] * m[0][k]
                        + a[r][1] * m[1][k]
                        + a[r][2] * m[2][k]
                        + a[r][3] * m[3][k]
                        for k in range(4)
                    ]
                    for r in range(4)
                ]
            )
        assert (got[b] == np.array(world)).all()


@needs_kernel
@pytest.mark.parametrize("seed", range(10))
def test_compose_agrees_with_numpy(seed):
    rng = np.random.default_rng(100 + seed)
    f, n = int(rng.integers(1, 5)), int(rng.integers(1, 30))
    cols = rng.permutation(n)[: int(rng.integers(0, n + 1))]
    t, r, s = (
        rng.normal(size=(f, len(cols), 3)),
        rng.normal(size=(f, len(cols), 4)),
        rng.normal(size=(f, len(cols), 3)),
    )
    out = np.full((f, n, 4, 4), 7.0)
    assert kernels.compose(out, cols, t, r, s)
    want = np.full((f, n, 4, 4), 7.0)  # columns not named stay as they were
    want[:, cols] = transforms.compose(t, r, s)
    _rel_close(out, want)


@needs_kernel
def test_compose_declines_shapes_it_does_not_take():
    out = np.zeros((2, 3, 4, 4))
    assert not kernels.compose(
        out[:, :, :, :3], [0], np.zeros((2, 1, 3)), np.zeros((2, 1, 4)), np.ones((2, 1, 3))
    )
    assert not kernels.compose(
        out, [0], np.zeros((2, 2, 3)), np.zeros((2, 1, 4)), np.ones((2, 1, 3))
    )
    assert not kernels.compose(
        out.astype(np.float32), [0], np.zeros((2, 1, 3)), np.zeros((2, 1, 4)), np.ones((2, 1, 3))
    )
    assert (out == 0).all()


@needs_kernel
@pytest.mark.parametrize("interp", ["LINEAR", "STEP", "CUBICSPLINE"])
@pytest.mark.parametrize("rotation", [False, True])
def test_sample_agrees_with_numpy(interp, rotation):
    rng = np.random.default_rng(len(interp) * 2 + rotation)
    for _ in range(10):
        n = int(rng.integers(1, 30))
        c = 4 if rotation else int(rng.integers(1, 6))
        times = np.cumsum(rng.uniform(0.01, 1, size=n))
        values = rng.normal(size=(3 * n if interp == "CUBICSPLINE" else n, c))
        t = rng.uniform(times[0] - 1, times[-1] + 1, size=50)
        with np.errstate(all="ignore"):
            want = sampling._sample(times, values, interp, t, rotation)
        _rel_close(kernels.sample(times, values, interp, t, rotation), want)


def _special_frames(rng, shape) -> np.ndarray:
    """Random (…, 4, 4) matrices, the first ones made hard: NaN, a zero column, ±inf, a tiny and
    a huge basis (its squares overflow), an infinite bottom row, a mirror."""
    m = rng.normal(size=(*shape, 4, 4)) * rng.uniform(0.01, 100)
    f = m.reshape(-1, 4, 4)
    cases = [
        (0, (0, 0), np.nan),
        (1, (slice(0, 3), 1), 0.0),
        (2, (slice(None), slice(None)), np.inf),
        (3, (slice(0, 3), slice(0, 3)), np.eye(3) * 1e-300),
        (4, (slice(0, 3), slice(0, 3)), np.eye(3) * 1e200),
        (5, (3, 3), -np.inf),
        (6, (slice(0, 3), 0), -f[6 % len(f), :3, 0] if len(f) > 6 else 0.0),
    ]
    for k, idx, v in cases:
        if k < len(f):
            f[k][idx] = v
    return m


@needs_kernel
@pytest.mark.parametrize("seed", range(8))
def test_frames_gives_the_numbers_of_the_numpy_measures(seed):
    """The kernel's measures against the plain-numpy ones (LAPACK's determinant, linalg.norm,
    the Gram matrix by matmul): equal to rounding, NaN and infinities where numpy has them."""
    from skelcli.commands.check.frames import measures_numpy

    rng = np.random.default_rng(300 + seed)
    shape = [
        (int(rng.integers(1, 60)),),
        (int(rng.integers(1, 9)), int(rng.integers(1, 30))),
        (0,),
    ][seed % 3]
    m = _special_frames(rng, shape)
    for got, want in zip(kernels.frames(m), measures_numpy(m)):
        assert got.shape == want.shape and got.dtype == want.dtype
        _close_with_nonfinite(got, want)


def _close_with_nonfinite(got, want):
    """Finite entries to rtol 1e-12, the non-finite ones the same."""
    if got.dtype == bool:
        assert np.array_equal(got, want)
        return
    fin = np.isfinite(want)
    assert np.array_equal(np.isfinite(got), fin)
    assert np.array_equal(got[~fin], want[~fin], equal_nan=True)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-300)


@needs_kernel
@pytest.mark.parametrize("seed", range(6))
def test_mismatch_gives_the_numbers_of_numpy(seed):
    """The bind-pose test's (|t|, cos, linear error) against numpy's: equal to rounding, NaN
    kept."""
    from skelcli.model.skinning import mismatch_numpy

    rng = np.random.default_rng(400 + seed)
    d = _special_frames(rng, (int(rng.integers(0, 50)),))
    if len(d) > 8:
        d[7, :3, :3] = np.eye(3)  # the identity: cos exactly 1
        d[8, :3, :3] = -np.eye(3)  # cos below -1 before the clamp
    for got, want in zip(kernels.mismatch(d), mismatch_numpy(d)):
        _close_with_nonfinite(got, want)


def test_numpy_mismatch_is_the_textbook_one():
    """|t|, the rotation angle's cosine (trace of the unit-column basis) and max |B - I|."""
    from skelcli.model.skinning import mismatch_numpy

    rng = np.random.default_rng(5)
    d = rng.normal(size=(100, 4, 4))
    b = d[:, :3, :3]
    u = b / np.linalg.norm(b, axis=-2, keepdims=True)
    dt, cos, lin = mismatch_numpy(d)
    _rel_close(dt, np.linalg.norm(d[:, :3, 3], axis=-1))
    np.testing.assert_allclose(
        cos, np.clip((np.trace(u, axis1=1, axis2=2) - 1) / 2, -1, 1), rtol=1e-12, atol=1e-15
    )
    assert (lin == np.abs(b - np.eye(3)).max(axis=(1, 2))).all()


def test_numpy_measures_are_the_textbook_measures():
    """measures_numpy (kernel or not, what check measures) against the definitions: column
    norms, the largest |cos| between two columns, LAPACK's determinant."""
    from skelcli.commands.check.frames import measures, measures_numpy

    rng = np.random.default_rng(9)
    m = rng.normal(size=(200, 4, 4))
    b = m[:, :3, :3]
    norms = np.linalg.norm(b, axis=-2)
    u = b / norms[:, None, :]
    g = np.abs(np.einsum("nki,nkj->nij", u, u)) - np.eye(3)
    for finite, shear, det, n in (measures_numpy(m), measures(m)):
        assert finite.all()
        _rel_close(n, norms)
        np.testing.assert_allclose(shear, np.abs(g).max(axis=(-2, -1)), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(det, np.linalg.det(b), rtol=1e-10, atol=1e-14)


def test_wrappers_refuse_to_run_without_the_kernel(monkeypatch):
    monkeypatch.setattr(kernels, "_fkc", None)
    with pytest.raises(RuntimeError, match="compiled FK kernel"):
        kernels.solve(np.zeros((1, 1, 4, 4)), np.array([-1]))


# ------------------------------------------------------------------ one import site, three states
def test_only_kernels_imports_the_extension():
    pkg = Path(kernels.__file__).parent
    use = re.compile(r"import\s+_fkc|\w\._fkc\b|\b_fkc\s*\.(?!c\b)")  # not the file name _fkc.c
    users = sorted(
        p.relative_to(pkg).as_posix()
        for p in pkg.rglob("*.py")
        if p.name != "kernels.py" and use.search(p.read_text())
    )
    assert users == []


def _run(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**_clean_env(), **env}
    )


VERSION = (
    "import sys, atexit; atexit.register(lambda: print('numpy' in sys.modules, file=sys.stderr)); {hide}"
    "sys.argv = ['skelcli', '--version']; from skelcli.cli import main; main()"
)


@needs_kernel
def test_version_says_active():
    r = _run(VERSION.format(hide=""))
    assert r.returncode == 0 and r.stdout == f"skelcli {__version__} (compiled FK kernel: active)\n"
    assert r.stderr.strip() == "False"  # --version does not import numpy


def test_version_says_disabled():
    r = _run(VERSION.format(hide=""), SKELCLI_NO_EXT="1")
    want = f"skelcli {__version__} (compiled FK kernel: disabled by SKELCLI_NO_EXT=1)\n"
    assert r.returncode == 0 and r.stdout == want
    assert r.stderr.strip() == "False"


def test_version_says_not_built():
    # an interpreter where `import skelcli.model._fkc` fails, as on a machine without a C compiler
    r = _run(VERSION.format(hide="sys.modules['skelcli.model._fkc'] = None; "))
    assert (
        r.returncode == 0 and r.stdout == f"skelcli {__version__} (compiled FK kernel: not built)\n"
    )
    assert r.stderr.strip() == "False"


@pytest.mark.parametrize(
    "hide,env", [("sys.modules['skelcli.model._fkc'] = None; ", {}), ("", {"SKELCLI_NO_EXT": "1"})]
)
def test_without_the_kernel_numpy_gives_the_numbers(hide, env):
    code = (
        "import sys; "
        + hide
        + "import numpy as np; from skelcli.model import fk, kernels, transforms; "
        "assert not kernels.active and fk._c_solve is None; "
        "rng = np.random.default_rng(3); loc = rng.normal(size=(2, 3, 4, 4)); "
        "w = fk.solve_fk(np.array([-1, 0, 1]), loc); "
        "print(abs(w[:, 2] - loc[:, 0] @ loc[:, 1] @ loc[:, 2]).max() < 1e-12)"
    )
    r = _run(code, **env)
    assert r.returncode == 0 and r.stdout == "True\n", r.stderr


@needs_kernel
@pytest.mark.parametrize("interp", ["LINEAR", "STEP", "CUBICSPLINE"])
def test_sample_walks_sorted_times_to_the_binary_search_answer(interp):
    """Sorted query times walk the key index on from the previous one: the same samples as one
    binary search per time (each time sampled alone), with unsorted keys, unsorted or repeated
    times and NaN among them."""
    rng = np.random.default_rng(len(interp))
    for trial in range(60):
        n = int(rng.integers(1, 40))
        rotation = trial % 2 == 1
        c = 4 if rotation else int(rng.integers(1, 5))
        keys = np.cumsum(rng.uniform(0.01, 1, n)) if trial % 7 else rng.uniform(0, 3, n)
        values = rng.normal(size=(3 * n if interp == "CUBICSPLINE" else n, c))
        t = rng.uniform(keys.min() - 1, keys.max() + 1, 200)
        if trial % 3:
            t = np.sort(t)
        if trial % 11 == 0:
            t[50] = np.nan
        if trial % 13 == 0:
            t[10:20] = keys[min(3, n - 1)]
        one_by_one = np.concatenate(
            [kernels.sample(keys, values, interp, t[i : i + 1], rotation) for i in range(len(t))]
        )
        assert np.array_equal(
            kernels.sample(keys, values, interp, t, rotation), one_by_one, equal_nan=True
        )
