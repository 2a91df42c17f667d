"""Sampling animation keys exactly as glTF 2.0 Appendix C states (STEP, LINEAR with slerp for
rotations, CUBICSPLINE Hermite), vectorised over times; the compiled sampler where it applies
(``kernels``), numpy otherwise. ``clip_times``: the times of a clip at a frame rate.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import kernels
from .transforms import unit_quaternions

if TYPE_CHECKING:
    from .animation import Clip


def sample(
    times: np.ndarray, values: np.ndarray, interpolation: str, t: np.ndarray, rotation: bool = False
) -> np.ndarray:
    """Values at times ``t`` (T,) -> (T, C). Clamped to the first/last key outside the clip."""
    at_keys = _at_keys(times, values, interpolation, t, rotation)
    if at_keys is not None:
        return at_keys
    fast = _sample_kernel(times, values, interpolation, t, rotation)
    if fast is not None:  # the compiled loop (model/_fkc.c): same steps, no temporaries
        return fast
    with np.errstate(all="ignore"):  # extreme (finite) times and values: clamped, no warnings
        return _sample(times, values, interpolation, t, rotation)


def sample_valid(
    times: np.ndarray, values: np.ndarray, interpolation: str, t: np.ndarray, rotation: bool = False
) -> np.ndarray:
    """``sample`` for keys the caller has validated (strictly increasing finite times, one value
    per key or three for CUBICSPLINE, four components for a rotation): the compiled sampler
    without testing them again on every call (a clip's checks sample each channel per clip)."""
    if (
        kernels.active
        and interpolation in kernels.INTERPOLATIONS
        and values.ndim == 2
        and len(times)
        and values.shape[1]
    ):
        return kernels.sample(times, values, interpolation, t, rotation)
    return sample(times, values, interpolation, t, rotation)


def _at_keys(times, values, interpolation, t, rotation) -> np.ndarray | None:
    """The keys themselves where ``t`` is exactly the key times (every interpolant passes
    through its keys; a retarget evaluates clips at their own keys), as the compiled sampler
    gives them (a cubic rotation normalised); None otherwise."""
    values = np.asarray(values)
    if len(t) != len(times) or values.ndim != 2 or not np.array_equal(t, times):
        return None
    cubic = interpolation == "CUBICSPLINE"
    if len(values) != (3 if cubic else 1) * len(times) or interpolation not in (
        "LINEAR",
        "STEP",
        "CUBICSPLINE",
    ):
        return None
    keys = np.array(values[1::3] if cubic else values, dtype=np.float64)
    return unit_quaternions(keys) if rotation and cubic else keys


def _sample_kernel(times, values, interpolation, t, rotation) -> np.ndarray | None:
    """The compiled sampler's result, or None where it does not apply (then numpy samples)."""
    values = np.asarray(values)
    if (
        not kernels.active
        or values.ndim != 2
        or interpolation not in kernels.INTERPOLATIONS
        or (rotation and values.shape[1] != 4)
    ):
        return None
    n, c = len(times), values.shape[1]
    if n < 1 or c < 1 or len(values) != (3 * n if interpolation == "CUBICSPLINE" else n):
        return None
    # key search on unsorted times: numpy decides (t[1:] > t[:-1] is np.diff(t) > 0 without its
    # temporary: distinct floats never subtract to zero, and NaN compares false either way)
    if n > 1 and not (times[1:] > times[:-1]).all():
        return None
    return kernels.sample(times, values, interpolation, t, rotation)


def _sample(
    times: np.ndarray, values: np.ndarray, interpolation: str, t: np.ndarray, rotation: bool = False
) -> np.ndarray:
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    n = len(times)
    cubic = interpolation == "CUBICSPLINE"
    keys = values[1::3] if cubic else values
    if n == 1:
        return np.repeat(keys[:1], len(t), axis=0).astype(np.float64)
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, n - 2)
    t0, t1 = times[k], times[k + 1]
    td = t1 - t0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(td > 0, (t - t0) / np.where(td > 0, td, 1.0), 0.0)
    u = np.clip(u, 0.0, 1.0)[:, None]
    if interpolation == "STEP":
        out = np.where(u >= 1.0, keys[k + 1], keys[k])
    elif cubic:
        out = _hermite(values, k, u, td[:, None])
        if rotation:
            out = unit_quaternions(out)
    elif rotation:
        out = slerp(keys[k], keys[k + 1], u)
    else:
        out = keys[k] * (1.0 - u) + keys[k + 1] * u
    before, after = t < times[0], t >= times[-1]
    out[before] = keys[0]
    out[after] = keys[-1]
    return out


def _hermite(values: np.ndarray, k: np.ndarray, u: np.ndarray, td: np.ndarray) -> np.ndarray:
    """Appendix C cubic spline: in-tangent a, value v, out-tangent b per key."""
    v0, b0 = values[3 * k + 1], values[3 * k + 2]
    a1, v1 = values[3 * (k + 1)], values[3 * (k + 1) + 1]
    u2, u3 = u * u, u * u * u
    return (
        (2 * u3 - 3 * u2 + 1) * v0
        + td * (u3 - 2 * u2 + u) * b0
        + (-2 * u3 + 3 * u2) * v1
        + td * (u3 - u2) * a1
    )


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Appendix C slerp along the shortest arc.

    Where the angle is ~0 it turns into linear interpolation (renormalised), and equal
    keys give the key itself, even slightly off unit length (as three.js does), so a
    held pose of hand-written keys does not shrink between its keys."""
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    s = np.where(d < 0, -1.0, 1.0)
    ad = np.minimum(np.abs(d), 1.0)
    a = np.arccos(ad)
    sa = np.sin(a)
    small = sa * sa <= SMALL_SIN2
    safe = np.where(small, 1.0, sa)
    w0 = np.where(small, 1.0 - u, np.sin(a * (1.0 - u)) / safe)
    w1 = np.where(small, u, np.sin(a * u) / safe)
    out = w0 * q0 + (s * w1) * q1
    out = np.where(small, unit_quaternions(out), out)
    return np.where((q0 == q1).all(axis=-1, keepdims=True), q0, out)


SMALL_SIN2 = 2.220446049250313e-16  # sin² of the angle below which slerp is a lerp


def clip_times(clip: Clip, fps: float, max_frames: int | None = None) -> np.ndarray:
    """Every 1/fps seconds over the clip's key range, both ends included.

    Raises UsageError, before allocating, when that is more than ``max_frames`` frames."""
    from ..errors import UsageError
    from ..limits import MAX_MATRICES

    lo, hi = clip.time_range
    frames = (hi - lo) * fps + 1
    limit = max_frames if max_frames is not None else MAX_MATRICES
    if not np.isfinite(frames) or frames > limit:
        raise UsageError(
            f"--fps {fps:g} over the clip's {hi - lo:g} s is {frames:.4g} frames, "
            f"more than the limit of {limit:,} frames for this request"
        )
    n = int(np.floor((hi - lo) * fps + 1e-9)) + 1
    t = lo + np.arange(n) / fps
    if hi - t[-1] > 1e-9:
        t = np.append(t, hi)
    return t
