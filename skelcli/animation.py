"""Animation sampling, exactly as glTF 2.0 Appendix C states; vectorised over times.

A clip is a list of channels (node, path, sampler). Sampling returns, for every
animated node and path, the values at every requested time.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .document import Document, get_list, get_obj, get_str, index
from .errors import AssetError

PATH_WIDTH = {"translation": 3, "rotation": 4, "scale": 3}
INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")


@dataclass
class Sampler:
    """Keyframes of one sampler: ``times`` (K,), ``values`` (K, C) or (3K, C) for CUBICSPLINE."""

    times: np.ndarray
    values: np.ndarray
    interpolation: str = "LINEAR"

    def sample(self, t: np.ndarray, rotation: bool = False) -> np.ndarray:
        return sample(self.times, self.values, self.interpolation, t, rotation)


@dataclass
class Channel:
    node: int
    path: str
    sampler: int
    index: int = -1  # position in the glTF ``channels`` array (for error pointers)


@dataclass
class Clip:
    """One glTF animation: channels over samplers (decoded lazily)."""

    index: int
    name: str | None
    channels: list[Channel]
    sampler_refs: list[tuple[int, int, str]]  # (input accessor, output accessor, interpolation)
    _doc: Document = field(repr=False)
    _cache: dict = field(default_factory=dict, repr=False)

    def sampler(self, i: int) -> Sampler:
        if i not in self._cache:
            try:
                self._cache[i] = self._decode(i)
            except AssetError as e:
                e.file = e.file or self._doc.file
                raise
        return self._cache[i]

    def _decode(self, i: int) -> Sampler:
        from .accessors import read_accessor

        inp, out, interp = self.sampler_refs[i]
        ptr = f"/animations/{self.index}/samplers/{i}"
        times = read_accessor(self._doc, inp)
        if times.ndim != 1:
            raise AssetError("sampler input must be a SCALAR accessor", f"{ptr}/input")
        values = read_accessor(self._doc, out)
        values = values.reshape(len(values), -1)
        need = 3 * len(times) if interp == "CUBICSPLINE" else len(times)
        if len(values) != need:
            raise AssetError(f"{interp} sampler needs {need} output values for {len(times)} keys, "
                             f"has {len(values)}", f"{ptr}/output")
        if not np.isfinite(times).all():
            raise AssetError("sampler input times hold NaN or infinity", f"/accessors/{inp}")
        if not np.isfinite(values).all():
            raise AssetError("sampler output values hold NaN or infinity", f"/accessors/{out}")
        return Sampler(times, values, interp)

    @property
    def time_range(self) -> tuple[float, float]:
        """(first key, last key) over every skeletal channel of the clip."""
        lo, hi = np.inf, -np.inf
        for ch in self.channels:
            t = self.sampler(ch.sampler).times
            lo, hi = min(lo, float(t[0])), max(hi, float(t[-1]))
        return (0.0, 0.0) if lo > hi else (lo, hi)

    def sample(self, times: np.ndarray, nodes=None) -> dict[tuple[int, str], np.ndarray]:
        """{(node, path): (T, C) values} for every channel (on ``nodes``, if given)."""
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        out = {}
        for ch in self.channels:
            if nodes is not None and ch.node not in nodes:
                continue
            s = self.sampler(ch.sampler)
            if s.values.shape[1] != PATH_WIDTH[ch.path]:
                raise AssetError(f"a {ch.path} channel needs {PATH_WIDTH[ch.path]} components per "
                                 f"output value, sampler {ch.sampler} has {s.values.shape[1]}",
                                 f"/animations/{self.index}/channels/{ch.index}", self._doc.file)
            out[(ch.node, ch.path)] = s.sample(times, rotation=ch.path == "rotation")
        return out

    def kinds(self) -> dict[int, set[str]]:
        """The paths each node's channels drive."""
        k: dict[int, set[str]] = {}
        for ch in self.channels:
            k.setdefault(ch.node, set()).add(ch.path)
        return k


def parse_clips(doc: Document) -> list[Clip]:
    """Validate the animation JSON; keyframe data is decoded on first use."""
    anims = doc.array("animations")
    nacc, nnodes = len(doc.array("accessors")), len(doc.array("nodes"))
    clips = []
    for a in range(len(anims)):
        ptr = f"/animations/{a}"
        anim = get_obj(anims, a, "/animations")
        samplers = get_list(anim, "samplers", ptr)
        refs = []
        for s in range(len(samplers)):
            sp = f"{ptr}/samplers/{s}"
            smp = get_obj(samplers, s, f"{ptr}/samplers")
            interp = get_str(smp, "interpolation", sp, "LINEAR")
            if interp not in INTERPOLATIONS:
                raise AssetError(f"unknown interpolation {interp!r}", f"{sp}/interpolation")
            refs.append((index(smp.get("input"), f"{sp}/input", nacc, "accessors"),
                         index(smp.get("output"), f"{sp}/output", nacc, "accessors"), interp))
        channels = []
        chans = get_list(anim, "channels", ptr)
        for c in range(len(chans)):
            cp = f"{ptr}/channels/{c}"
            ch = get_obj(chans, c, f"{ptr}/channels")
            target = ch.get("target")
            if not isinstance(target, dict):
                raise AssetError("channel needs a 'target' object", f"{cp}/target")
            path = get_str(target, "path", f"{cp}/target")
            smp = index(ch.get("sampler"), f"{cp}/sampler", len(samplers), "samplers")
            if path not in PATH_WIDTH or "node" not in target:
                continue  # morph weights, or a target this tool does not animate
            node = index(target["node"], f"{cp}/target/node", nnodes, "nodes")
            channels.append(Channel(node, path, smp, c))
        clips.append(Clip(a, get_str(anim, "name", ptr), channels, refs, doc))
    return clips


# ------------------------------------------------------------------ interpolation
def sample(times: np.ndarray, values: np.ndarray, interpolation: str, t: np.ndarray,
           rotation: bool = False) -> np.ndarray:
    """Values at times ``t`` (T,) -> (T, C). Clamped to the first/last key outside the clip."""
    fast = _sample_kernel(times, values, interpolation, t, rotation)
    if fast is not None:  # the compiled loop (skelcli/_fkc.c): same steps, no temporaries
        return fast
    with np.errstate(all="ignore"):  # extreme (finite) times and values: clamped, no warnings
        return _sample(times, values, interpolation, t, rotation)


def _sample_kernel(times, values, interpolation, t, rotation) -> np.ndarray | None:
    """The compiled sampler's result, or None where it does not apply (then numpy samples)."""
    from . import kernels

    values = np.asarray(values)
    if (not kernels.active or values.ndim != 2 or interpolation not in kernels.INTERPOLATIONS
            or (rotation and values.shape[1] != 4)):
        return None
    n, c = len(times), values.shape[1]
    if n < 1 or c < 1 or len(values) != (3 * n if interpolation == "CUBICSPLINE" else n):
        return None
    if n > 1 and not (np.diff(times) > 0).all():  # key search on unsorted times: numpy decides
        return None
    return kernels.sample(times, values, interpolation, t, rotation)


def _sample(times: np.ndarray, values: np.ndarray, interpolation: str, t: np.ndarray,
            rotation: bool = False) -> np.ndarray:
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
            out = _normalize(out)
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
    return ((2 * u3 - 3 * u2 + 1) * v0 + td * (u3 - 2 * u2 + u) * b0
            + (-2 * u3 + 3 * u2) * v1 + td * (u3 - u2) * a1)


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
    out = np.where(small, _normalize(out), out)
    return np.where((q0 == q1).all(axis=-1, keepdims=True), q0, out)


SMALL_SIN2 = 2.220446049250313e-16  # sin² of the angle below which slerp is a lerp


def _normalize(q: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.where(n > 0, n, 1.0)


def clip_times(clip: Clip, fps: float, max_frames: int | None = None) -> np.ndarray:
    """Every 1/fps seconds over the clip's key range, both ends included.

    Raises UsageError, before allocating, when that is more than ``max_frames`` frames."""
    from .errors import UsageError

    lo, hi = clip.time_range
    frames = (hi - lo) * fps + 1
    limit = max_frames if max_frames is not None else 20_000_000
    if not np.isfinite(frames) or frames > limit:
        raise UsageError(f"--fps {fps:g} over the clip's {hi - lo:g} s is {frames:.4g} frames, "
                         f"more than the limit of {limit:,} frames for this request")
    n = int(np.floor((hi - lo) * fps + 1e-9)) + 1
    t = lo + np.arange(n) / fps
    if hi - t[-1] > 1e-9:
        t = np.append(t, hi)
    return t
