"""render / info / pose / check --format html on every file of the glTF-Validator corpus and
the hostile fixtures: exit 0 or one clean error line (exit 2), never a traceback or a warning."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import FIXTURES
from test_fuzz import VALIDATOR, run_one

COMMANDS = [
    ["render", "{f}", "-o", "{out}.svg"],
    ["render", "{f}", "--scene", "--bind", "--view", "iso", "--no-lint", "-o", "{out}.svg"],
    ["info", "{f}"],
    ["info", "{f}", "--json"],
    ["pose", "{f}", "--skeleton", "-o", "{out}.glb"],
    ["check", "{f}", "-f", "html", "-o", "{out}.html"],
]


def inputs() -> list[Path]:
    files = sorted(p for p in (FIXTURES / "hostile").rglob("*") if p.suffix in (".gltf", ".glb"))
    if VALIDATOR.is_dir():
        files += sorted(p for p in VALIDATOR.rglob("*") if p.suffix in (".gltf", ".glb"))
    return files


def test_every_input_through_the_visual_commands(tmp_path):
    pytest.importorskip("trimesh", reason="the [mesh] extra (trimesh) is not installed")
    files = inputs()
    if len(files) < 10:
        pytest.skip("no hostile fixtures and no validator corpus")
    failures, runs = [], 0
    for f in files:
        for args in COMMANDS:
            runs += 1
            bad = run_one(f, args, tmp_path / "o")
            if bad:
                failures.append(f"{f.name} `{' '.join(args)}`: {bad}")
    assert not failures, f"{len(failures)} of {runs} runs failed:\n" + "\n".join(failures[:40])


VALUES = [None, -1, 0, 1, 3, 7, 1e9, 2**40, 1.5, "x", True, [], {}, [0], {"a": 1}]


def _paths(obj, prefix=()):
    yield prefix
    items = (
        obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    )
    for k, v in items:
        yield from _paths(v, (*prefix, k))


def _set(doc, path, value):
    try:
        for k in path[:-1]:
            doc = doc[k]
        doc[path[-1]] = value
    except (KeyError, IndexError, TypeError):  # an earlier mutation replaced a parent
        pass


def test_mutated_meshes_and_skins_never_crash(tmp_path):
    """Deterministic mutations (fixed seed, fixed case count) of the mesh, accessor and skin
    JSON of a skinned rig with a mesh: each command exits 0 or with one clean line."""
    pytest.importorskip("trimesh", reason="the [mesh] extra (trimesh) is not installed")
    import json
    import random

    from test_pose_mesh import two_bones

    base = json.loads(two_bones(tmp_path).read_text())
    rng = random.Random(11)
    targets = [
        p
        for p in _paths(base)
        if p
        and p[0] in ("meshes", "accessors", "skins", "bufferViews")
        and not (len(p) > 1 and p[0] == "buffers")
    ]
    failures = []
    for case in range(120):
        doc = json.loads(json.dumps(base))
        for _ in range(rng.randint(1, 3)):
            _set(doc, rng.choice(targets), rng.choice(VALUES))
        f = tmp_path / f"m{case}.gltf"
        f.write_text(json.dumps(doc))
        for args in (
            ["render", "{f}", "-o", "{out}.svg"],
            ["info", "{f}", "--json"],
            ["pose", "{f}", "--skeleton", "-o", "{out}.ply"],
        ):
            bad = run_one(f, args, tmp_path / "o")
            if bad:
                failures.append(f"case {case} `{' '.join(args)}`: {bad}")
    assert not failures, "\n".join(failures[:30])
