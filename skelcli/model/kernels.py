"""The optional compiled kernel (``skelcli/model/_fkc.c``) behind one small module.

This is the only module that imports the extension. ``SKELCLI_NO_EXT=1`` switches it off
(what a machine without a C compiler gets). ``active`` says whether it is in use; the
numeric modules fall back to numpy when it is not. The wrappers take arrays and derive
every size from their shapes; the C side checks sizes, formats and lengths again and
raises ValueError/TypeError rather than trusting them. numpy is imported inside the
wrappers so that ``skelcli --version`` can import this module without it.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from types import ModuleType

    import numpy as np

_fkc: ModuleType | None
if os.environ.get("SKELCLI_NO_EXT") == "1":
    _fkc = None
    status = "disabled by SKELCLI_NO_EXT=1"
else:
    try:  # setup.py builds it when a C compiler is there (optional=True)
        from . import _fkc

        status = "active"
    except ImportError:  # pragma: no cover - depends on the build
        _fkc = None
        status = "not built"

active: bool = _fkc is not None
description: str = f"compiled FK kernel: {status}"  # for --version

#: The C solve itself, for fk.solve_fk's latency-critical path (no Python checks in between):
#: ``c_solve(world, local, parents, None, batch, n)``; None when the kernel is not active.
c_solve = _fkc.solve if _fkc is not None else None

INTERPOLATIONS = {"LINEAR": 0, "STEP": 1, "CUBICSPLINE": 2}


def _kernel():
    if _fkc is None:
        raise RuntimeError(f"skelcli.kernels: the {description}")
    return _fkc


def solve(local: np.ndarray, parents: np.ndarray, root: np.ndarray | None = None) -> np.ndarray:
    """World transforms (B, N, 4, 4) from C-contiguous float64 locals (B, N, 4, 4), int64
    parents (N,) with -1 <= parents[i] < i and root (B, 4, 4) or None. ValueError on bad parents."""
    import numpy as np

    world = np.empty(local.shape)
    _kernel().solve(world, local, parents, root, math.prod(local.shape[:-3]), len(parents))
    return world


def sample(
    times: np.ndarray, values: np.ndarray, interpolation: str, t: np.ndarray, rotation: bool
) -> np.ndarray:
    """One glTF sampler at times ``t`` -> (T, C): key ``times`` (n,) strictly increasing,
    ``values`` (n or 3n for CUBICSPLINE, C); the steps of sampling._sample (equal to rounding)."""
    import numpy as np

    kernel = _kernel()
    t = np.ascontiguousarray(t, dtype=np.float64).reshape(-1)
    c = values.shape[1]
    out = np.empty((len(t), c))
    kernel.sample(
        np.ascontiguousarray(times, dtype=np.float64),
        np.ascontiguousarray(values, dtype=np.float64),
        t,
        out,
        INTERPOLATIONS[interpolation],
        int(bool(rotation)),
        len(times),
        c,
        len(t),
    )
    return out


def compose(out: np.ndarray, cols: np.ndarray, t: np.ndarray, r: np.ndarray, s: np.ndarray) -> bool:
    """``out[:, cols] = T·R·S`` in place for ``out`` (F, N, 4, 4) C-contiguous float64 and t/r/s
    (F, K, 3|4|3); False (nothing written) when the shapes do not fit the kernel."""
    import numpy as np

    kernel = _kernel()
    if not (
        out.ndim == 4
        and out.shape[2:] == (4, 4)
        and out.dtype == np.float64
        and out.flags.c_contiguous
        and out.flags.writeable
    ):
        return False
    f, n, k = out.shape[0], out.shape[1], len(cols)
    args = [np.ascontiguousarray(a, dtype=np.float64) for a in (t, r, s)]
    if not all(a.shape == (f, k, w) for a, w in zip(args, (3, 4, 3))):
        return False
    kernel.compose(out, *args, np.ascontiguousarray(cols, dtype=np.int64), f, n, k)
    return True


def frames(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(finite, shear, det, column norms) of (..., 4, 4) matrices' 3x3 bases, one pass in C
    (check/frames.measures_numpy's numbers, to rounding)."""
    import numpy as np

    lead = m.shape[:-2]
    n = math.prod(lead)
    out = np.empty((n, 6))
    _kernel().frames(np.ascontiguousarray(m, dtype=np.float64), out, n)
    return (
        out[:, 0].astype(bool).reshape(lead),
        out[:, 1].reshape(lead),
        out[:, 2].reshape(lead),
        out[:, 3:].reshape((*lead, 3)),
    )


def mismatch(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(|translation|, cosine of the rotation angle, max |basis - I|) of (n, 4, 4) matrices,
    one pass in C (model.skinning.mismatch_numpy's numbers, to rounding)."""
    import numpy as np

    n = len(d)
    out = np.empty((n, 3))
    _kernel().mismatch(np.ascontiguousarray(d, dtype=np.float64), out, n)
    return out[:, 0], out[:, 1], out[:, 2]
