"""The retarget's key-time membership test (a binary search per key) equals np.isin on the
sorted, unique float32 key times it is given."""

from __future__ import annotations

import numpy as np

from skelcli.commands.retarget.solve import _float32_times, _members


def test_members_equals_isin_on_random_key_sets():
    rng = np.random.default_rng(7)
    for _ in range(2000):
        t = _float32_times(rng.integers(0, 40, size=rng.integers(0, 30)) / 7.0)
        keys = _float32_times(rng.integers(-5, 50, size=rng.integers(0, 30)) / 7.0)
        np.testing.assert_array_equal(_members(t, keys), np.isin(t, keys))
    t = _float32_times(np.arange(5) / 30.0)
    assert _members(t, t[[0, 4]]).tolist() == [True, False, False, False, True]
