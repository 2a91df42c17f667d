"""Fuzzing: mutated real samples and fixtures through every command, in-process.

A seeded mutation harness (byte flips, truncations, splices, JSON value swaps and
type changes, index changes, buffer-byte edits, GLB header/chunk edits, hostile
URIs, graph rewiring) plus a hypothesis test, and the whole glTF-Validator corpus.
Every run must end with exit 0/2 (tree, fk), 0/1 (check) or 0/1/2 (fix, diff, humanoid: 1 says
"not a humanoid"), no crash sign (tests/crash.py:
traceback, "internal error", an SK001 finding, SK000 "check failed:"), no numpy warning,
and one line on stderr for an error. Case counts are fixed (never a time budget), so a
run tests the same inputs on every machine; how long cases take is benchmarks/run.py's.

    SKELCLI_FUZZ=3000 pytest tests/test_fuzz.py      # .ci/run's count (default: one case per seed × mutator)
    SKELCLI_FUZZ_SEED=7 ...                          # another deterministic sequence
    SKELCLI_FUZZ_SAVE=/tmp/crashes ...               # keep every failing input there

A failure lists the case number and mutation; rerun one case with
``SKELCLI_FUZZ_CASE=<n>`` to reproduce it alone.
"""

from __future__ import annotations

import base64
import contextlib
import copy
import itertools
import json
import math
import os
import random
import shutil
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import gltfgen
import pytest
from click.testing import CliRunner
from conftest import CORPUS, FIXTURES, VALIDATOR
from crash import result_crashes

from skelcli.cli import cli

SEED = os.environ.get("SKELCLI_FUZZ_SEED", "skelcli")
ONLY = os.environ.get("SKELCLI_FUZZ_CASE")
SAVE = os.environ.get("SKELCLI_FUZZ_SAVE")

INTERESTING = [
    None,
    True,
    False,
    0,
    1,
    -1,
    2,
    3,
    255,
    256,
    65535,
    2**31 - 1,
    2**31,
    2**32,
    2**53 + 1,
    2**63,
    2**64,
    10**30,
    -(2**31),
    0.5,
    -0.0,
    1.0,
    1e-300,
    1e300,
    1e308,
    -1e308,
    "",
    "0",
    "x",
    "../x.bin",
    "http://example.com/a.bin",
    "data:application/octet-stream;base64,AAAA",
    "SCALAR",
    "MAT4",
    "VEC4",
    "CUBICSPLINE",
    "STEP",
    "rotation",
    "translation",
    "weights",
    5120,
    5121,
    5122,
    5123,
    5124,
    5125,
    5126,
    [],
    {},
    [0],
    [0, 1, 2],
    [1] * 16,
    [0.0] * 4,
    {"bufferView": 0},
    [[[]]],
]
HOSTILE_URIS = [
    "../secret.bin",
    "/etc/passwd",
    "file:///etc/passwd",
    "%2e%2e/x.bin",
    "http://127.0.0.1:9/a",
    "https://example.com/a.bin",
    "",
    ".",
    "a%00b",
    "C:\\x.bin",
    "\\\\host\\share",
    "data:text/plain;base64,AAAA",
    "data:application/octet-stream;base64,@@@@",
    "data:application/gltf-buffer;base64," + "A" * 10,
]


# ------------------------------------------------------------------ seeds
@dataclass
class Seed:
    path: Path
    raw: bytes
    doc: dict | None  # parsed JSON (for .gltf), or the GLB's JSON chunk
    binary: bytes | None  # the GLB BIN chunk
    extra: list[Path]  # side files (external buffers) to copy beside a mutant


def _seeds() -> list[Seed]:
    paths = (
        sorted((FIXTURES / "hostile").glob("*.gl*"))
        + sorted((FIXTURES / "gen").glob("*.gl*"))
        + sorted((FIXTURES / "models").glob("*/*.gltf"))
        + sorted((FIXTURES / "lint").glob("*.gltf"))[:12]
    )
    have = {p.name for p in paths}
    paths += [
        p for p in sorted(CORPUS.glob("*/*.gltf")) if p.name not in have
    ]  # ../shared, when present
    out = []
    for p in paths:
        raw = p.read_bytes()
        doc = binary = None
        if raw[:4] == b"glTF":
            try:
                jlen = struct.unpack_from("<I", raw, 12)[0]
                doc = json.loads(raw[20 : 20 + jlen])
                if len(raw) > 28 + jlen:
                    blen = struct.unpack_from("<I", raw, 20 + jlen)[0]
                    binary = raw[28 + jlen : 28 + jlen + blen]
            except (ValueError, struct.error):
                pass
        else:
            with contextlib.suppress(ValueError):
                doc = json.loads(raw)
        extra = list(p.parent.glob("*.bin"))
        out.append(Seed(p, raw, doc, binary, extra))
    return out


SEEDS = _seeds()


_pack_glb = gltfgen.glb


# ------------------------------------------------------------------ mutators
def _paths(obj, prefix=()):
    """Every (path, value) in a JSON tree (iterative)."""
    out, stack = [], [(prefix, obj)]
    while stack:
        p, v = stack.pop()
        out.append((p, v))
        if isinstance(v, dict):
            stack.extend(((*p, k), x) for k, x in v.items())
        elif isinstance(v, list) and len(v) < 5000:
            stack.extend(((*p, i), x) for i, x in enumerate(v))
    return out


def _set(doc, path, value):
    if not path:
        return value
    cur = doc
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return doc


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def _emit(seed: Seed, doc: dict, binary=None) -> bytes:
    if seed.raw[:4] == b"glTF":
        return _pack_glb(doc, seed.binary if binary is None else binary)
    return json.dumps(doc).encode()


def m_byte_flip(rng, seed):
    b = bytearray(seed.raw)
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(b))
        b[i] ^= rng.choice([1, 2, 4, 8, 16, 32, 64, 128, rng.randrange(256)]) or 1
    return bytes(b), "byte flips"


def m_truncate(rng, seed):
    n = rng.choice([0, 1, 4, 11, 12, 19, 20, rng.randrange(len(seed.raw)), len(seed.raw) - 1])
    return seed.raw[: max(0, n)], f"truncate at {n}"


def m_splice(rng, seed):
    b = bytearray(seed.raw)
    i = rng.randrange(len(b))
    if rng.random() < 0.5:
        j = min(len(b), i + rng.randint(1, 64))
        del b[i:j]
        return bytes(b), f"delete [{i}, {j})"
    chunk = rng.choice(
        [b"\0" * 8, b"\xff" * 8, b"[" * 50, b'"', b"{", b",", bytes([rng.randrange(256)])]
    )
    b[i:i] = chunk
    return bytes(b), f"insert {chunk[:8]!r} at {i}"


def m_json_value(rng, seed):
    doc = copy.deepcopy(seed.doc)
    paths = [p for p, _ in _paths(doc) if p]
    p = rng.choice(paths)
    v = rng.choice(INTERESTING)
    return _emit(seed, _set(doc, p, copy.deepcopy(v))), f"set {'/'.join(map(str, p))} = {v!r:.40}"


def m_json_swap(rng, seed):
    doc = copy.deepcopy(seed.doc)
    paths = [p for p, _ in _paths(doc) if p]
    a, b = rng.choice(paths), rng.choice(paths)
    try:
        va, vb = copy.deepcopy(_get(doc, a)), copy.deepcopy(_get(doc, b))
        _set(doc, a, vb)
        _set(doc, b, va)
    except (KeyError, IndexError, TypeError):
        pass
    return _emit(seed, doc), f"swap {'/'.join(map(str, a))} <-> {'/'.join(map(str, b))}"


def m_json_delete(rng, seed):
    doc = copy.deepcopy(seed.doc)
    paths = [p for p, _ in _paths(doc) if p]
    p = rng.choice(paths)
    parent = _get(doc, p[:-1])
    del parent[p[-1]]
    return _emit(seed, doc), f"delete {'/'.join(map(str, p))}"


def m_index(rng, seed):
    doc = copy.deepcopy(seed.doc)
    ints = [(p, v) for p, v in _paths(doc) if p and type(v) is int]
    if not ints:
        return m_json_value(rng, seed)
    p, v = rng.choice(ints)
    new = rng.choice(
        [
            v + 1,
            v - 1,
            -1,
            0,
            v * 2 + 7,
            2**31,
            2**64,
            10**20,
            float(v),
            str(v),
            None,
            True,
            [v],
            v + 0.5,
        ]
    )
    return _emit(seed, _set(doc, p, new)), f"index {'/'.join(map(str, p))}: {v} -> {new!r:.30}"


def m_type_change(rng, seed):
    doc = copy.deepcopy(seed.doc)
    paths = [(p, v) for p, v in _paths(doc) if p]
    p, v = rng.choice(paths)
    if isinstance(v, list):
        new = rng.choice(
            [{str(i): x for i, x in enumerate(v)}, v[:1], v * 2, v[::-1], None, len(v)]
        )
    elif isinstance(v, dict):
        new = rng.choice([list(v.values()), {}, None, "object"])
    elif isinstance(v, str):
        new = rng.choice(
            [0, None, v * 50, v.upper(), v + "\u0000", "\ud800" if False else "\u00e9" + v]
        )
    elif isinstance(v, (int, float)) and not isinstance(v, bool):
        new = rng.choice(
            [
                str(v),
                -v,
                v * 1e300,
                math.nan if False else 1e308 * 10 if False else -1e308,
                [v],
                bool(v),
            ]
        )
    else:
        new = rng.choice([0, "true", [], 1.0])
    return _emit(seed, _set(doc, p, new)), f"retype {'/'.join(map(str, p))} -> {new!r:.30}"


def m_buffer_bytes(rng, seed):
    """Edit the bytes of buffer 0 (data: URI or GLB BIN): NaN/Inf floats, huge ints, flips."""
    doc = copy.deepcopy(seed.doc)
    bufs = doc.get("buffers") if isinstance(doc.get("buffers"), list) else []
    uri = bufs[0].get("uri") if bufs and isinstance(bufs[0], dict) else None
    if isinstance(uri, str) and uri.startswith("data:") and "," in uri:
        head, _, payload = uri.partition(",")
        data = bytearray(base64.b64decode(payload + "=" * (-len(payload) % 4)))
    elif seed.binary is not None:
        data, head = bytearray(seed.binary), None
    else:
        return m_json_value(rng, seed)
    if not data:
        return m_byte_flip(rng, seed)
    for _ in range(rng.randint(1, 16)):
        i = rng.randrange(0, max(1, len(data) - 4)) & ~3
        val = rng.choice(
            [
                struct.pack("<f", math.nan),
                struct.pack("<f", math.inf),
                struct.pack("<f", -math.inf),
                struct.pack("<f", 3.4e38),
                struct.pack("<f", -0.0),
                struct.pack("<f", 1e-45),
                struct.pack("<I", 0xFFFFFFFF),
                struct.pack("<I", 0x7FFFFFFF),
                b"\0\0\0\0",
                bytes(rng.randrange(256) for _ in range(4)),
            ]
        )
        data[i : i + 4] = val[: len(data) - i]
    if head is not None:
        bufs[0]["uri"] = head + "," + base64.b64encode(bytes(data)).decode()
        return _emit(seed, doc), "buffer bytes (data: URI)"
    return _pack_glb(doc, bytes(data)), "buffer bytes (BIN chunk)"


def m_glb(rng, seed):
    """GLB container edits: header length/version, chunk lengths and types, chunk order."""
    raw = bytearray(seed.raw if seed.raw[:4] == b"glTF" else _pack_glb(seed.doc, None))
    jlen = struct.unpack_from("<I", raw, 12)[0]
    what = rng.randrange(8)
    if what == 0:
        struct.pack_into(
            "<I", raw, 8, rng.choice([0, len(raw) + 4, len(raw) - 4, len(raw) + 1, 2**32 - 1])
        )
    elif what == 1:
        struct.pack_into("<I", raw, 4, rng.choice([0, 1, 3, 2**31]))
    elif what == 2:
        struct.pack_into(
            "<I", raw, 12, rng.choice([0, jlen + 4, jlen - 4, jlen + 1, 2**31, 2**32 - 1])
        )
    elif what == 3:
        struct.pack_into("<I", raw, 16, rng.choice([0, 0x004E4942, 0x12345678]))
    elif what == 4 and len(raw) > 28 + jlen:
        struct.pack_into("<I", raw, 20 + jlen, rng.choice([0, 2**31, 3, 1 << 20]))
    elif what == 5 and len(raw) > 28 + jlen:
        struct.pack_into("<I", raw, 24 + jlen, rng.choice([0x4E4F534A, 0, 0x004E4943]))
    elif what == 6:
        return _pack_glb(seed.doc, None) if seed.doc is not None else bytes(
            raw[: 20 + jlen]
        ), "drop BIN chunk"
    else:
        junk = struct.pack("<II", 8, rng.choice([0x004E4942, 0x4E4F534A, 0x54534554])) + b"\x01" * 8
        raw += junk
        struct.pack_into("<I", raw, 8, len(raw))
        return bytes(raw), "append a chunk"
    return bytes(raw), f"GLB edit {what}"


def m_uri(rng, seed):
    doc = copy.deepcopy(seed.doc)
    bufs = doc.get("buffers")
    if not isinstance(bufs, list) or not bufs or not isinstance(bufs[0], dict):
        doc["buffers"] = bufs = [{"byteLength": 16}]
    k = rng.randrange(len(bufs))
    if isinstance(bufs[k], dict):
        bufs[k]["uri"] = rng.choice(HOSTILE_URIS)
    if rng.random() < 0.3:
        doc["images"] = [{"uri": rng.choice(HOSTILE_URIS)}]
    return _emit(
        seed, doc
    ), f"uri {k} = {bufs[k].get('uri') if isinstance(bufs[k], dict) else None!r:.40}"


def m_graph(rng, seed):
    """Rewire the node graph: loops, second parents, shuffled joints, deep chains."""
    doc = copy.deepcopy(seed.doc)
    nodes = doc.get("nodes")
    if not isinstance(nodes, list) or not nodes or not all(isinstance(n, dict) for n in nodes):
        return m_json_value(rng, seed)
    n = len(nodes)
    what = rng.randrange(5)
    if what == 0:
        a, b = rng.randrange(n), rng.randrange(n)
        nodes[a].setdefault("children", [])
        if isinstance(nodes[a]["children"], list):
            nodes[a]["children"].append(b)
        desc = f"edge {a}->{b}"
    elif what == 1:
        skins = doc.get("skins")
        if isinstance(skins, list) and skins and isinstance(skins[0], dict):
            skins[0]["joints"] = [rng.randrange(n) for _ in range(rng.randint(1, n + 2))]
        desc = "random joints"
    elif what == 2:
        for nd in nodes:
            nd.pop("children", None)
        order = list(range(n))
        rng.shuffle(order)
        for a, b in itertools.pairwise(order):
            nodes[a]["children"] = [b]
        desc = "one shuffled chain"
    elif what == 3:
        if (
            isinstance(doc.get("scenes"), list)
            and doc["scenes"]
            and isinstance(doc["scenes"][0], dict)
        ):
            doc["scenes"][0]["nodes"] = [rng.randrange(n) for _ in range(rng.randint(0, 4))]
        desc = "random scene roots"
    else:
        for nd in nodes:
            nd["matrix"] = [rng.choice([0.0, 1.0, -1.0, 1e150, 1e-150]) for _ in range(16)]
            for k in ("translation", "rotation", "scale"):
                nd.pop(k, None)
        desc = "random matrices"
    return _emit(seed, doc), desc


MUTATORS = [
    m_byte_flip,
    m_truncate,
    m_splice,
    m_json_value,
    m_json_swap,
    m_json_delete,
    m_index,
    m_type_change,
    m_buffer_bytes,
    m_glb,
    m_uri,
    m_graph,
]
JSON_MUTATORS = {
    m_json_value,
    m_json_swap,
    m_json_delete,
    m_index,
    m_type_change,
    m_buffer_bytes,
    m_uri,
    m_graph,
}


# Case k mutates seed k // len(MUTATORS) (mod the seeds) with mutator k % len(MUTATORS): the
# default run, one case per (seed, mutator) pair, has every kind of case; longer runs repeat
# each pair with other random details.
DEFAULT_CASES = len(SEEDS) * len(MUTATORS)  # .ci/run sets SKELCLI_FUZZ=3000
CASES = int(os.environ.get("SKELCLI_FUZZ", str(DEFAULT_CASES)))


def mutate(case: int) -> tuple[Seed, bytes, str]:
    rng = random.Random(f"{SEED}-{case}")
    seed = SEEDS[(case // len(MUTATORS)) % len(SEEDS)]
    fn = MUTATORS[case % len(MUTATORS)]
    if fn in JSON_MUTATORS and seed.doc is None:
        fn = m_byte_flip
    try:
        raw, desc = fn(rng, seed)
    except (IndexError, KeyError, TypeError, ValueError):  # the mutation did not apply: flip bytes
        raw, desc = m_byte_flip(rng, seed)
    return seed, raw, f"{fn.__name__}: {desc}"


# ------------------------------------------------------------------ running
COMMANDS = [
    ["tree", "{f}"],
    ["tree", "{f}", "--scene", "--json", "-a", "0"],
    ["fk", "{f}", "-f", "json"],
    ["fk", "{f}", "--scene", "-f", "csv", "--relative-to", "1"],
    ["fk", "{f}", "-a", "0", "-t", "0,0.37,1e6", "--skinning", "-f", "table"],
    ["fk", "{f}", "-a", "0", "--fps", "7", "-f", "npy", "-o", "{out}"],
    ["check", "{f}", "-f", "json"],
]
# the other commands, one per case in turn (they read through the same reader)
MORE = [
    ["fix", "{f}", "--dry-run"],
    ["render", "{f}", "-o", "{out}.svg"],
    ["diff", "{f}", "{f}", "--json"],
    ["info", "{f}", "--json"],
    ["pose", "{f}", "-o", "{out}.ply"],
    ["fk", "{f}", "-a", "0", "--decompose", "-f", "csv"],
    ["fix", "{f}", "--recompute-ibm", "--diff"],
    ["humanoid", "{f}", "--json"],
    ["check", "{f}", "--humanoid"],
    ["export", "{f}", "-o", "{out}.bvh"],
    ["retarget", "{f}", "{f}", "-o", "{out}.rt"],
    ["export", "{f}", "-a", "0", "--fps", "12", "--euler", "XYZ", "-o", "{out}.bvh"],
]


def run_one(path: Path, args: list[str], out: Path) -> str | None:
    """None if the run is clean, else what went wrong."""
    argv = [a.format(f=path, out=out) for a in args]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = CliRunner().invoke(cli, argv)
    allowed = (
        {0, 1}
        if args[0] == "check"
        else {0, 1, 2}
        if args[0] in ("fix", "diff", "humanoid")  # humanoid: 1 = not a humanoid
        else {0, 2}
    )
    err = r.stderr
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        return f"uncaught {type(r.exception).__name__}: {r.exception}"[:300]
    if r.exit_code not in allowed:
        return f"exit {r.exit_code}: {err.strip()[-300:]}"
    crashed = result_crashes(r)
    if crashed:
        return "crash: " + "; ".join(crashed)
    if [
        w
        for w in caught
        if not issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning))
    ]:
        return f"warning: {caught[0].category.__name__}: {caught[0].message}"[:300]
    if (
        args[0] != "check"
        and r.exit_code == 2
        and (err.count("\n") != 1 or not err.startswith("skelcli: error: "))
    ):
        return f"not one clean line: {err[:300]!r}"
    if "-o" in args and argv[args.index("-o") + 1] != "-":  # every writer says it, once
        wrote = f"Wrote {argv[args.index('-o') + 1]}"
        if r.exit_code in (0, 1) and err.count(wrote) == 1:
            err = "".join(ln for ln in err.splitlines(True) if not ln.startswith(wrote))
    # retarget's notes (a rest pose corrected to the T-pose, bones missing) go to stderr by design
    if args[0] not in ("check", "retarget") and r.exit_code == 0 and err:
        return f"stderr on success: {err[:200]!r}"
    return None


def _prepare(folder: Path, seed: Seed, raw: bytes, case: int) -> Path:
    for x in seed.extra:
        if not (folder / x.name).exists():
            shutil.copy(x, folder / x.name)
    p = folder / f"case{case}{seed.path.suffix}"
    p.write_bytes(raw)
    return p


def _save(case: int, seed: Seed, raw: bytes) -> None:
    if SAVE:
        d = Path(SAVE)
        d.mkdir(parents=True, exist_ok=True)
        (d / f"case{case}{seed.path.suffix}").write_bytes(raw)


def turn(case: int) -> int:
    """Which rotating command a case runs: shifted by one per seed, so that every mutator meets
    every rotating command (a plain case % len(MORE) would pair each with one mutator)."""
    return case + case // len(MUTATORS)


def _fuzz(tmp_path: Path, cases) -> tuple[int, list[str]]:
    failures, done = [], 0
    folder = tmp_path / "asset"
    folder.mkdir()
    out = tmp_path / "out.npy"
    for case in cases:
        seed, raw, desc = mutate(case)
        p = _prepare(folder, seed, raw, case)
        # every case runs tree + fk + check; the other commands rotate to keep the default run short
        check = ["check", "{f}", "-f", ("json", "text", "github", "junit", "sarif")[turn(case) % 5]]
        picks = [
            COMMANDS[0],
            COMMANDS[2],
            check,
            COMMANDS[1 + 2 * (turn(case) % 2)],
            COMMANDS[4 + turn(case) % 2],
            MORE[turn(case) % len(MORE)],
        ]
        for args in picks:
            bad = run_one(p, args, out)
            if bad:
                failures.append(f"case {case} ({seed.path.name}; {desc}) `{' '.join(args)}`: {bad}")
                _save(case, seed, raw)
                break
        p.unlink()
        done += 1
    return done, failures


def test_seeds_are_clean(tmp_path):
    """The unmutated seeds pass every command (so the fuzzer measures the mutations)."""
    failures = []
    for k, seed in enumerate(SEEDS):
        p = _prepare(tmp_path, seed, seed.raw, k)
        for args in COMMANDS:
            bad = run_one(p, args, tmp_path / "o.npy")
            if bad:
                failures.append(f"{seed.path.name} `{' '.join(args)}`: {bad}")
    assert not failures, "\n".join(failures)


CHUNKS = 8  # the cases in interleaved slices, so pytest-xdist's workers share them


@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_fuzz_mutations(tmp_path, chunk):
    if ONLY and int(ONLY) % CHUNKS != chunk:
        pytest.skip(f"SKELCLI_FUZZ_CASE={ONLY} runs in chunk {int(ONLY) % CHUNKS}")
    cases = [int(ONLY)] if ONLY else range(chunk, CASES, CHUNKS)
    done, failures = _fuzz(tmp_path, cases)
    assert not failures, f"{len(failures)} of {done} cases failed:\n" + "\n".join(failures[:20])
    assert done == len(cases)


def test_the_default_run_has_every_kind_of_case():
    """Every seed meets every mutator, and every rotating command and check format runs."""
    pairs = {(SEEDS.index(mutate(k)[0]), k % len(MUTATORS)) for k in range(DEFAULT_CASES)}
    assert pairs == {(s, m) for s in range(len(SEEDS)) for m in range(len(MUTATORS))}
    for rot in (len(MORE), 5, 2):  # MORE[turn % n], check -f [turn % 5], fk variants [turn % 2]
        met = {(k % len(MUTATORS), turn(k) % rot) for k in range(DEFAULT_CASES)}
        assert met == {(m, r) for m in range(len(MUTATORS)) for r in range(rot)}, rot


def test_every_mutator_applies():
    """Each mutator changes its input (so none of them silently does nothing)."""
    rig = next(s for s in SEEDS if s.path.name == "rig.glb")
    for fn in MUTATORS:
        changed = sum(fn(random.Random(k), rig)[0] != rig.raw for k in range(20))
        assert changed >= 10, fn.__name__


# ------------------------------------------------------------------ hypothesis
def test_hypothesis_json_substitutions(tmp_path):
    """Arbitrary JSON values at arbitrary places of a rig (hypothesis, deterministic)."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    seed = next(s for s in SEEDS if s.path.name == "rig.gltf")
    paths = [p for p, _ in _paths(seed.doc) if p]
    values = st.recursive(
        st.none()
        | st.booleans()
        | st.integers(min_value=-(2**70), max_value=2**70)
        | st.floats(allow_nan=False, allow_infinity=False)
        | st.text(max_size=8),
        lambda kids: (
            st.lists(kids, max_size=5) | st.dictionaries(st.text(max_size=5), kids, max_size=4)
        ),
        max_leaves=12,
    )
    n = int(os.environ.get("SKELCLI_FUZZ", "0")) // 4 or 120
    folder = tmp_path / "h"
    folder.mkdir()

    @settings(
        max_examples=n,
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(st.lists(st.tuples(st.sampled_from(paths), values), min_size=1, max_size=3))
    def run(edits):
        doc = copy.deepcopy(seed.doc)
        for p, v in edits:
            with contextlib.suppress(KeyError, IndexError, TypeError):
                _set(doc, p, v)
        f = folder / "m.gltf"
        f.write_text(json.dumps(doc))
        for args in (COMMANDS[0], COMMANDS[2], COMMANDS[4], COMMANDS[6]):
            bad = run_one(f, args, folder / "o.npy")
            assert bad is None, f"{edits!r:.300} `{' '.join(args)}`: {bad}"

    run()


# ------------------------------------------------------------------ the validator corpus
def _validator_files() -> list[Path]:
    if not VALIDATOR.is_dir():
        pytest.skip(
            f"{VALIDATOR} is absent (the shared glTF-Validator corpus is not beside this checkout)"
        )
    return sorted(p for p in VALIDATOR.rglob("*") if p.suffix in (".gltf", ".glb"))


def test_validator_corpus_through_every_command(tmp_path):
    import skelcli

    files = _validator_files()
    assert len(files) > 200
    failures, runs = [], 0
    out = tmp_path / "o.npy"
    for f in files:
        cmds = [
            ["tree", "{f}"],
            ["tree", "{f}", "--scene", "--json"],
            ["fk", "{f}", "-f", "json"],
            ["fk", "{f}", "--scene", "-f", "csv"],
            ["fk", "{f}", "--skinning", "-f", "npy", "-o", "{out}"],
            ["check", "{f}", "-f", "json"],
        ]
        try:
            nclips = len(skelcli.load(f).clips)
        except Exception:
            nclips = 0
        for a in range(nclips):
            cmds.append(["fk", "{f}", "-a", str(a), "-f", "csv"])  # the first key
            cmds.append(["fk", "{f}", "-a", str(a), "-t", "0.25,1,1e9", "-f", "json"])
            cmds.append(
                ["fk", "{f}", "-a", str(a), "--fps", "24", "--scene", "-f", "npy", "-o", "{out}"]
            )
        for args in cmds:
            runs += 1
            bad = run_one(f, args, out)
            if bad:
                failures.append(f"{f.relative_to(VALIDATOR)} `{' '.join(args)}`: {bad}")
    assert not failures, f"{len(failures)} of {runs} runs failed:\n" + "\n".join(failures[:30])


def test_validator_corpus_check_in_one_run():
    """`skelcli check` over the whole corpus folder at once: findings, never a crash."""
    _validator_files()
    r = CliRunner().invoke(cli, ["check", str(VALIDATOR), "-f", "json", "--jobs", "1"])
    assert r.exit_code == 1, r.output[-2000:]
    assert not result_crashes(r), result_crashes(r)
    doc = json.loads(r.stdout)
    assert doc  # a report came out


def test_fuzz_python_api(tmp_path):
    """The library itself: mutants raise only SkelcliError (AssetError/UsageError), nothing else."""
    import numpy as np

    import skelcli
    from skelcli.errors import SkelcliError

    folder = tmp_path / "asset"
    folder.mkdir()
    failures = []
    n = max(300, CASES // 10)  # a fixed count, never a time budget
    for case in range(n):
        seed, raw, desc = mutate(case)
        p = _prepare(folder, seed, raw, case)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter(
                    "ignore", RuntimeWarning
                )  # numpy's own overflow notes (API only)
                a = skelcli.load(p)
                for sk in [*a.skeletons(), a.scene_hierarchy()]:
                    w = sk.world()
                    if sk.skin is not None:
                        sk.skinning(w)
                for k, clip in enumerate(a.clips):
                    clip.sample(np.array([0.0, 0.5, 1e9]))
                    a.scene_hierarchy().world(times=[0.0, 0.25], animation=k)
        except SkelcliError:
            pass
        except Exception as e:
            failures.append(
                f"case {case} ({seed.path.name}; {desc}): {type(e).__name__}: {e}"[:300]
            )
        p.unlink()
    assert not failures, "\n".join(failures[:20])
