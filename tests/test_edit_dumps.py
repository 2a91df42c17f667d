"""file.edit.dumps: the C JSON encoder's text where it equals the editor's own rendering (floats
as the shortest repr that round-trips, integers as integers, negative zero as "0.0"), checked
against that rendering (``_dumps``) on random nested values and the hand-picked edges."""

from __future__ import annotations

import random

import pytest

from skelcli.file.edit import _dumps, dumps


def _value(rng: random.Random, depth: int = 0):
    r = rng.random()
    if depth > 3 or r < 0.3:
        return rng.choice(
            [
                rng.uniform(-1e20, 1e20),
                rng.randint(-(10**6), 10**6),
                float(rng.randint(-100, 100)),
                -0.0,
                0.0,
                rng.random() * 10 ** rng.randint(-30, 30),
                rng.choice(["a", "ü", 'x"y', "-0.0", "\\n"]),
                None,
                True,
            ]
        )
    if r < 0.65:
        return [_value(rng, depth + 1) for _ in range(rng.randrange(4))]
    return {rng.choice("abcdef"): _value(rng, depth + 1) for _ in range(rng.randrange(4))}


def test_dumps_is_the_editors_rendering_on_random_values():
    rng = random.Random(0)
    for _ in range(3000):
        v = _value(rng)
        assert dumps(v) == _dumps(v), v


@pytest.mark.parametrize(
    "value, text",
    [
        (-0.0, "0.0"),
        ([1.0, -0.0, 2], "[1.0, 0.0, 2]"),
        ({"min": [0.0], "max": [1e16]}, '{"min": [0.0], "max": [1e+16]}'),
        (5e15, "5000000000000000.0"),
        (0.1 + 0.2, "0.30000000000000004"),
        ({"name": "-0.0"}, '{"name": "-0.0"}'),
    ],
)
def test_dumps_edges(value, text):
    assert dumps(value) == text


@pytest.mark.parametrize("bad", [float("nan"), [float("inf")], {"a": -float("inf")}])
def test_dumps_refuses_non_finite_numbers(bad):
    with pytest.raises(ValueError):
        dumps(bad)
