"""Animations as the glTF JSON holds them: clips of channels (node, path, sampler) over
samplers whose keys are decoded on first use, read tolerantly (problems are diagnostics), and
what counts as motion (``moved``). Interpolating keys is ``sampling``.

A clip's ``sample`` returns, for every animated node and path, the values at every requested
time.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np

from ..errors import AssetError
from ..file.document import _show
from .diagnostics import detail, diagnostic, reference
from .sampling import sample
from .transforms import unit_quaternions

if TYPE_CHECKING:
    from .reader import Reader
    from .rest import RestPose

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
class Target:
    """Any channel as written: its target node and path, and sampler (None where invalid)."""

    index: int
    node: int | None
    path: Any
    sampler: int | None


@dataclass
class Clip:
    """One glTF animation: channels over samplers (keyframes decoded on first use).
    ``channels`` are the node TRS channels FK uses; ``targets`` every channel."""

    index: int
    name: str | None
    channels: list[Channel]
    sampler_refs: list[
        tuple[int | None, int | None, str]
    ]  # (input accessor, output accessor, interpolation)
    _reader: Reader = field(repr=False)
    targets: list[Target] = field(default_factory=list)

    @overload
    def track(self, ch: Channel, strict: Literal[True] = ...) -> Sampler: ...
    @overload
    def track(self, ch: Channel, strict: Literal[False]) -> Sampler | None: ...
    def track(self, ch: Channel, strict: bool = True) -> Sampler | None:
        """The keys driving channel ``ch``, validated against its path. ``strict`` raises the
        first problem (the loader); else None with the diagnostics kept (check)."""
        key, build = ("channel", self.index, ch.index), (lambda d: self._track(ch, d))
        return self._reader.strict(key, build) if strict else self._reader.part(key, build)

    def sampler(self, i: int) -> Sampler:
        """Sampler ``i`` decoded (strict)."""
        return self._reader.strict(("sampler", self.index, i), lambda d: self._decode(i, d))

    def _track(self, ch: Channel, diags: list) -> Sampler | None:
        key = ("sampler", self.index, ch.sampler)
        s = self._reader.part(key, lambda d: self._decode(ch.sampler, d))
        diags.extend(self._reader.diagnostics_of(key))  # the loader raises them with the channel
        if s is None:
            return None
        cp = f"/animations/{self.index}/channels/{ch.index}"
        width = PATH_WIDTH[ch.path]
        keys = len(s.times)
        need = keys * (3 if s.interpolation == "CUBICSPLINE" else 1)
        if len(s.values) != need:
            diags.append(
                diagnostic(
                    "SK606",
                    f"{cp}/sampler",
                    channel=ch.index,
                    path=ch.path,
                    node=self._reader.label(ch.node),
                    interp=s.interpolation,
                    keys=keys,
                    need=need,
                    count=len(s.values),
                )
            )
            return None
        if s.values.shape[1] != width:
            diags.append(
                detail(
                    cp,
                    f"a {ch.path} channel needs {width} components per output "
                    f"value, sampler {ch.sampler} has {s.values.shape[1]}",
                )
            )
            return None
        if ch.path == "rotation" and self._quantized(ch.sampler):
            s = _unit_keys(s)
        return s

    def _quantized(self, i: int) -> bool:
        """The output of sampler ``i`` is stored as normalized integers."""
        out = self.sampler_refs[i][1]
        acc = self._reader.item("accessors", out) if out is not None else {}
        return acc.get("normalized") is True and acc.get("componentType") != 5126

    def _decode(self, i: int, diags: list) -> Sampler | None:
        inp, out, interp = self.sampler_refs[i]
        if inp is None or out is None:
            return None  # the clip's own diagnostics name the reference
        try:
            times = self._reader.decode(inp)
            values = self._reader.decode(out)
        except AssetError as e:
            diags.append(detail(e.pointer, e.message))
            return None
        ptr = f"/animations/{self.index}/samplers/{i}"
        if times.ndim != 1:
            diags.append(detail(f"{ptr}/input", "sampler input must be a SCALAR accessor"))
            return None
        if not self._reader.finite(inp):  # samplers share their inputs: tested once per accessor
            diags.append(detail(f"/accessors/{inp}", "sampler input times hold NaN or infinity"))
            return None
        values = values.reshape(len(values), -1)
        if not np.isfinite(values).all():
            diags.append(detail(f"/accessors/{out}", "sampler output values hold NaN or infinity"))
            return None
        return Sampler(times, values, interp)

    @property
    def time_range(self) -> tuple[float, float]:
        """(first key, last key) over every skeletal channel of the clip."""
        lo, hi = np.inf, -np.inf
        for ch in self.channels:
            t = self.track(ch).times
            lo, hi = min(lo, float(t[0])), max(hi, float(t[-1]))
        return (0.0, 0.0) if lo > hi else (lo, hi)

    def sample(self, times: np.ndarray, nodes=None) -> dict[tuple[int, str], np.ndarray]:
        """{(node, path): (T, C) values} for every channel (on ``nodes``, if given)."""
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        out = {}
        for ch in self.channels:
            if nodes is not None and ch.node not in nodes:
                continue
            out[(ch.node, ch.path)] = self.track(ch).sample(times, rotation=ch.path == "rotation")
        return out

    def kinds(
        self, rest: RestPose | None = None, extent: float | None = None, nodes=None
    ) -> dict[int, set[str]]:
        """The paths each node's channels really move (on ``nodes``, if given): a path counts
        when the clip moves it away from the rest value by more than float32 noise explains
        (exporters bake constant channels, and their keys wobble around the rest value; see
        ``moved``). ``extent``: the size of the skeleton the translations are
        measured against (``Skeleton.extent``). Without ``rest``: every channel's path."""
        k: dict[int, set[str]] = {}
        for ch in self.channels:
            if nodes is not None and ch.node not in nodes:
                continue
            if rest is None or moved(self.track(ch), ch.path, _rest_value(rest, ch), extent):
                k.setdefault(ch.node, set()).add(ch.path)
        return k


def _unit_keys(s: Sampler) -> Sampler:
    """Dequantized rotation keys scaled to unit length (their tangents, for CUBICSPLINE, as
    stored): 8- and 16-bit storage rounds each component, and the spec's rotations are unit
    quaternions that slerp and T·R·S assume."""
    values = s.values.copy()
    keys = slice(1, None, 3) if s.interpolation == "CUBICSPLINE" else slice(None)
    values[keys] = unit_quaternions(values[keys])
    return Sampler(s.times, values, s.interpolation)


# What counts as motion (`tree --animation`, `info`'s "joints moved"). Exporters bake every
# bone's rest translation, rotation and scale into each clip, computed in float32 from posed
# matrices, so the baked keys wobble around the rest value. float32 has a 24-bit mantissa
# (relative error 6e-8 per stored value); matrix products and decompositions down a chain
# add a few ulps per step, and BENCHMARKS.md measures up to 2e-5 for derived quantities
# (world shear at keyframes, Blender's joint scales). On ../shared/corpus/production and
# ../shared/corpus/models the keys of paths a clip does not animate deviate from their rest
# values by at most 3.5e-6 of the skeleton's extent (translation), 7.9e-6 rad (rotation) and
# 6.5e-6 (scale), while the smallest real motion is 5e-3 of the extent, 3.8e-3 rad and 0.23
# (benchmarks/noise.py prints both). 1e-4 sits 5x above the derived-quantity noise, at least
# 13x above the largest baked wobble seen and at least 38x below the smallest real motion:
# a 1e-4 rad turn moves the tip of a 1 m bone by 0.1 mm.
MOVE_TRANSLATION = 1e-4  # × the skeleton's extent: max |key − rest|
MOVE_ROTATION = 1e-4  # radians: the angle between a key's rotation and the rest rotation
MOVE_SCALE = 1e-4  # max |key / rest − 1| per axis (scale is a ratio already)
# A translation far from the origin (a root at 10 km) carries float32 rounding of its own
# size: 16 ulps of the value itself, whatever the skeleton's extent.
MOVE_ULPS = 1e-6


def _rest_value(rest: RestPose, ch: Channel) -> np.ndarray:
    return {"translation": rest.t, "rotation": rest.r, "scale": rest.s}[ch.path][ch.node]


def moved(s: Sampler, path: str, ref: np.ndarray, extent: float | None = None) -> bool:
    """Does a channel's curve move ``path`` away from the rest value ``ref`` by more than
    float32 noise explains? Translations by distance against MOVE_TRANSLATION x ``extent``
    (one model unit when the extent is unknown or zero: a single joint), rotations by angle,
    scales by ratio. Keys that all equal some other value than the rest moved; keys that all
    stay within the threshold of the rest value differ from each other by at most twice it
    (the measures are metrics), which noise around the rest value explains. CUBICSPLINE
    curves are also measured at a third and two thirds of every key interval, where their
    tangents move them most."""
    values = s.values[1::3] if s.interpolation == "CUBICSPLINE" else s.values
    if s.interpolation == "CUBICSPLINE" and len(s.times) > 1:
        t, dt = s.times[:-1], np.diff(s.times)
        values = np.concatenate(
            [
                values,
                s.sample(np.concatenate([t + dt / 3, t + 2 * dt / 3]), rotation=path == "rotation"),
            ]
        )
    keys = np.asarray(values, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    if not len(keys):
        return False
    with np.errstate(all="ignore"):
        if path == "rotation":  # q and -q are one rotation
            k, r = unit_quaternions(keys), unit_quaternions(ref)
            return bool((_angle(k, r) > MOVE_ROTATION).any())
        if path == "scale":
            return bool((_ratio(keys, ref) > MOVE_SCALE).any())
        size = float(extent) if extent is not None and np.isfinite(extent) and extent > 0 else 1.0
        tol = max(
            MOVE_TRANSLATION * size,
            MOVE_ULPS * max(float(np.abs(keys).max()), float(np.abs(ref).max())),
        )
        return bool((np.linalg.norm(keys - ref, axis=-1) > tol).any())


def _angle(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rotation angles between unit quaternions (either sign), stable near zero: the chord c
    between the 4-vectors is 2 sin(θ/4)."""
    c = np.minimum(np.linalg.norm(q - r, axis=-1), np.linalg.norm(q + r, axis=-1))
    return 4.0 * np.arcsin(np.minimum(c / 2.0, 1.0))


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """max |a − b| / max(|a|, |b|) per row: |a / b − 1| to first order, and a zero scale
    against any other is 1."""
    den = np.maximum(np.abs(a), np.abs(b))
    return np.where(den > 0, np.abs(a - b) / np.where(den > 0, den, 1.0), 0.0).max(axis=-1)


def parse_clips(reader: Reader, diags: list) -> list[Clip]:
    """The animations' JSON, tolerant: invalid samplers and channels are diagnostics."""
    nacc, nnodes = reader.count("accessors"), reader.count("nodes")
    clips = []
    if "animations" in reader.json and not isinstance(reader.json["animations"], list):
        diags.append(
            diagnostic(
                "SK102", "/animations", expected="an array", got=_show(reader.json["animations"])
            )
        )
    for a, anim in enumerate(reader.array("animations")):
        ptr = f"/animations/{a}"
        if not isinstance(anim, dict):
            diags.append(diagnostic("SK102", ptr, expected="an object", got=_show(anim)))
            clips.append(Clip(a, None, [], [], reader))
            continue
        targets: list[Target] = []
        refs = [
            _sampler_ref(smp, f"{ptr}/samplers/{s}", nacc, diags)
            for s, smp in enumerate(_list(anim, "samplers", ptr, diags))
        ]
        channels = []
        for c, ch in enumerate(_list(anim, "channels", ptr, diags)):
            channel = _channel(ch, f"{ptr}/channels/{c}", c, len(refs), nnodes, diags, targets)
            if channel is not None:
                channels.append(channel)
        name = anim.get("name")
        if name is not None and not isinstance(name, str):
            diags.append(diagnostic("SK102", f"{ptr}/name", expected="a string", got=_show(name)))
        clips.append(
            Clip(a, name if isinstance(name, str) else None, channels, refs, reader, targets)
        )
    return clips


POINTER = "KHR_animation_pointer"
NODE_POINTER = re.compile(r"/nodes/(0|[1-9][0-9]*)/(translation|rotation|scale|weights)")


def _pointer_target(target: dict) -> tuple[int, str] | None:
    """(node, path) of a KHR_animation_pointer target naming a node's TRS or weights; None for
    any other pointer (materials, cameras...: nothing a skeleton has)."""
    ext = target.get("extensions")
    ext = ext.get(POINTER) if isinstance(ext, dict) else None
    ptr = ext.get("pointer") if isinstance(ext, dict) else None
    m = NODE_POINTER.fullmatch(ptr) if isinstance(ptr, str) else None
    return (int(m.group(1)), m.group(2)) if m else None


def _list(obj: dict, key: str, ptr: str, diags: list) -> list:
    v = obj.get(key, [])
    if not isinstance(v, list):
        diags.append(diagnostic("SK102", f"{ptr}/{key}", expected="an array", got=_show(v)))
        return []
    return v


def _sampler_ref(smp, sp: str, nacc: int, diags: list) -> tuple[int | None, int | None, str]:
    if not isinstance(smp, dict):
        diags.append(diagnostic("SK102", sp, expected="an object", got=_show(smp)))
        return None, None, "LINEAR"
    interp = smp.get("interpolation", "LINEAR")
    if interp not in INTERPOLATIONS:
        diags.append(
            diagnostic(
                "SK102",
                f"{sp}/interpolation",
                expected="LINEAR, STEP or CUBICSPLINE",
                got=_show(interp),
            )
        )
        interp = None
    out = []
    for key in ("input", "output"):
        i, d = reference(smp.get(key), f"{sp}/{key}", nacc, "accessors")
        if d:
            diags.append(d)
        out.append(i if interp is not None else None)
    return out[0], out[1], interp or "LINEAR"


def _channel(
    ch, cp: str, c: int, nsamplers: int, nnodes: int, diags: list, targets: list[Target]
) -> Channel | None:
    if not isinstance(ch, dict):
        diags.append(diagnostic("SK102", cp, expected="an object", got=_show(ch)))
        return None
    target = ch.get("target")
    if not isinstance(target, dict):
        diags.append(diagnostic("SK102", f"{cp}/target", expected="an object", got=_show(target)))
        return None
    smp, d = reference(ch.get("sampler"), f"{cp}/sampler", nsamplers, "samplers")
    if d:
        diags.append(d)
    path = target.get("path")
    if not isinstance(path, str):
        diags.append(diagnostic("SK102", f"{cp}/target/path", expected="a string", got=_show(path)))
        path = None
    node_ref, node_ptr = target.get("node"), f"{cp}/target/node"
    if path == "pointer":  # KHR_animation_pointer: node TRS pointers are node channels
        pointed = _pointer_target(target)
        if pointed is None:
            targets.append(Target(c, None, "pointer", smp))
            return None
        node_ref, path = pointed
        node_ptr = f"{cp}/target/extensions/{POINTER}/pointer"
    node = None
    if node_ref is not None:
        node, d = reference(node_ref, node_ptr, nnodes, "nodes")
        if d:  # only a skeletal channel's broken node can make FK wrong
            diags.append(d if path in PATH_WIDTH else replace(d, fatal=False))
    targets.append(Target(c, node, path, smp))
    if (
        path not in PATH_WIDTH or node is None or smp is None
    ):  # morph weights, or nothing FK animates
        return None
    return Channel(node, path, smp, c)
