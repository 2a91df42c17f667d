"""Animation rules: keyframe times, rotation keys, output counts, targets."""

from __future__ import annotations

import numpy as np

from ...errors import plural
from ...file.accessors import quantum
from ...model.transforms import UNIT_TOL
from .context import Ctx

PATHS = ("translation", "rotation", "scale")
NONE = np.zeros(0, dtype=np.int64)  # no offending key


def channels(ctx: Ctx):
    """Yield (anim, channel, node, path, sampler, (input, output, interp)) of every channel,
    as the reader resolved them (None where a reference is invalid)."""
    for clip in ctx.reader.clips:
        for t in clip.targets:
            smp = clip.sampler_refs[t.sampler] if t.sampler is not None else None
            yield clip.index, t.index, t.node, t.path, t.sampler, smp


def _times(ctx: Ctx, acc: int | None) -> np.ndarray | None:
    info = ctx.accessor(acc)
    if info is None or info.type != "SCALAR" or info.ctype != 5126:
        return None
    return ctx.read(acc)


def _label(ctx: Ctx, node: int | None) -> str:
    return ctx.label(node) if node is not None else "an unresolved node"


def _more(n: int) -> str:
    return f" (and {n} more)" if n > 0 else ""


def check_inputs(ctx: Ctx) -> None:
    keys: dict[
        int, tuple
    ] = {}  # input accessor -> its key tests: samplers of a clip share their input
    for clip in ctx.reader.clips:
        a = clip.index
        for s, (inp, _, interp) in enumerate(clip.sampler_refs):
            ptr = f"/animations/{a}/samplers/{s}/input"
            info = ctx.accessor(inp)
            if info is None or inp is None:  # (no accessor without a reference)
                continue
            if interp == "CUBICSPLINE" and info.count < 2:
                ctx.add("SK607", ptr, anim=a, sampler=s, interp=interp, keys=info.count, need=2)
            times = _times(ctx, inp)
            if times is None:
                continue
            if inp not in keys:
                keys[inp] = _key_faults(times)
            neg, bad = keys[inp]
            if neg.size:
                ctx.add(
                    "SK602",
                    ptr,
                    anim=a,
                    sampler=s,
                    key=int(neg[0]),
                    value=float(times[neg[0]]),
                    more=_more(neg.size - 1),
                )
            if bad.size:
                k = int(bad[0])
                ctx.add(
                    "SK603",
                    ptr,
                    anim=a,
                    sampler=s,
                    key=k,
                    value=float(times[k]),
                    prev=float(times[k - 1]),
                    more=_more(bad.size - 1),
                )


def _key_faults(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(negative keys, keys not above the one before) of an input's key times."""
    below = times < 0
    neg = np.flatnonzero(below) if below.any() else NONE  # indices only for a file that has some
    # t[1:] > t[:-1] is np.diff(t) > 0 without the temporary (distinct floats never subtract
    # to zero; NaN and inf - inf compare false either way)
    rising = times[1:] > times[:-1]
    return neg, (np.flatnonzero(~rising) + 1 if not rising.all() else NONE)


def _morph_targets(ctx: Ctx, node: int) -> int | None:
    mesh = ctx.ref(ctx.item("nodes", node).get("mesh"), "meshes")
    if mesh is None:
        return None
    prims = [p for p in ctx.arr("primitives", ctx.item("meshes", mesh)) if isinstance(p, dict)]
    return len(ctx.arr("targets", prims[0])) if prims else None


def check_pointers(ctx: Ctx) -> None:
    """One note per animation on the KHR_animation_pointer channels skelcli ignores."""
    for clip in ctx.reader.clips:
        n = sum(1 for t in clip.targets if t.path == "pointer" and t.node is None)
        if n:
            ctx.add(
                "SK609",
                f"/animations/{clip.index}",
                anim=clip.index,
                n=n,
                s="" if n == 1 else "s",
                v="s" if n == 1 else "",
            )


def check_channels(ctx: Ctx) -> None:
    flips: dict[
        tuple[str, int], list
    ] = {}  # (code, node) -> [dot, anim, sampler, key, count, clips, time]
    seen: dict[tuple[int, int, str], int] = {}
    first_ptr: dict[tuple[int, int, str], str] = {}
    tests = RotationKeys(ctx)
    for a, c, node, path, s, smp in channels(ctx):
        cp = f"/animations/{a}/channels/{c}"
        if node is not None and path in (*PATHS, "weights"):
            key = (a, node, path)
            if key in seen:
                ctx.add(
                    "SK605",
                    first_ptr[key] + "/target",
                    channel=seen[key],
                    other=c,
                    path=path,
                    node=ctx.label(node),
                )
            else:
                seen[key], first_ptr[key] = c, cp
        if node is not None and path in PATHS:
            nd = ctx.item("nodes", node)
            if "matrix" in nd:
                ctx.add("SK604", f"{cp}/target", path=path, node=ctx.label(node))
            if "skin" in nd and "mesh" in nd:
                ctx.add(
                    "SK406", f"{cp}/target/path", anim=a, channel=c, path=path, node=ctx.label(node)
                )
        if smp is None:
            continue
        _check_output(ctx, a, c, s, node, path, smp, flips, tests)
    _report_flips(ctx, flips)


def _report_flips(ctx: Ctx, flips: dict) -> None:
    """One hemisphere-flip finding per joint and interpolation, over all clips and keys."""
    for (code, node), (dot, a, s, k, n, clips, t) in sorted(
        flips.items(), key=lambda kv: (kv[1][1], kv[1][2], kv[0])
    ):
        name = ctx.item("animations", a).get("name")
        anim = f"animation {a}" + (f" {name!r}" if isinstance(name, str) and name else "")
        more = f" ({n} flips in {plural(len(clips), 'clip')})" if n > 1 else ""
        when = f"{anim} at t={t:g}s" if t is not None else anim
        ctx.add(
            code,
            f"/animations/{a}/samplers/{s}/output",
            key=k,
            next=k + 1,
            node=ctx.label(node),
            dot=dot,
            anim=when,
            more=more,
        )


def _output_size(ctx: Ctx, node, path, smp):
    """(input header, output header, the output count the keys call for) of a channel's
    sampler; None where no output rule applies (an unresolved accessor, a path other than
    TRS or the weights of a morphed mesh)."""
    inp, outp, interp = smp
    iinfo, oinfo = ctx.accessor(inp), ctx.accessor(outp)
    if iinfo is None or oinfo is None:
        return None
    per_key = 3 if interp == "CUBICSPLINE" else 1
    if path in PATHS:
        width = 1
    elif path == "weights" and node is not None and (targets := _morph_targets(ctx, node)):
        width = targets
    else:
        return None
    return iinfo, oinfo, iinfo.count * per_key * width


def _check_output(
    ctx: Ctx, a: int, c: int, s: int, node, path, smp, flips: dict, tests: RotationKeys
) -> None:
    size = _output_size(ctx, node, path, smp)
    if size is None:
        return
    iinfo, oinfo, need = size
    inp, outp, interp = smp
    ptr = f"/animations/{a}/channels/{c}/sampler"
    if oinfo.count != need:  # the reader gives the same finding for skeletal channels (merged)
        ctx.add(
            "SK606",
            ptr,
            channel=c,
            path=path,
            node=_label(ctx, node),
            interp=interp,
            keys=iinfo.count,
            need=need,
            count=oinfo.count,
        )
        return
    if path == "rotation":
        _check_rotations(ctx, a, c, s, node, outp, interp, ptr, flips, inp, tests)


class RotationKeys:
    """The unit-length (SK601) and hemisphere (SK608/SK610) tests of every rotation output of
    the file, computed in one pass over all their keys: a clip has dozens of channels of a few
    keys each, and per-channel numpy calls cost far more than the arithmetic. Each row's
    length and each pair's dot product are the same numbers the per-channel arrays give (the
    same row-wise operations on the same values); ``bad`` and ``flips`` map the offending rows
    back to one output, so the rules report exactly what a per-channel pass would."""

    def __init__(self, ctx: Ctx):
        self.seg: dict[
            tuple[int, str], tuple[int, int]
        ] = {}  # (output, interp) -> (first row, rows)
        keys, tols, lims, total = [], [], [], 0
        for outp, interp in _tested_rotations(ctx):
            q = _rotation_output(ctx, outp)
            if q is None or (outp, interp) in self.seg:
                continue
            k = q[1::3] if interp == "CUBICSPLINE" else q
            self.seg[(outp, interp)] = (total, len(k))
            total += len(k)
            keys.append(k)
            tols.append(_unit_tol(ctx, ctx.accessor(outp)))
            code = FLIP_CODES.get(interp)  # no flip test: a NaN limit, which no dot is below
            lims.append(-ctx.limit(code) if code else np.nan)
        self._bad: dict = {}
        self._flips: dict = {}
        if not keys:
            return
        allk = np.concatenate(keys) if len(keys) > 1 else keys[0]
        self.length = np.linalg.norm(allk, axis=-1)
        bad = ~(np.abs(self.length - 1.0) <= self._per_row(tols))
        self.dots = np.sum(
            allk[:-1] * allk[1:], axis=-1
        )  # pairs across two outputs are masked below
        flip = self.dots < self._per_row(lims)[:-1]
        if bad.any():
            self._bad = self._per_output(np.flatnonzero(bad))
        if flip.any():
            ends = [f + n - 1 for f, n in self.seg.values() if 0 <= f + n - 1 < len(flip)]
            flip[ends] = False
            self._flips = self._per_output(np.flatnonzero(flip))

    def _per_row(self, values: list) -> np.ndarray:
        """Each output's value repeated over its rows."""
        return np.repeat(values, [n for _, n in self.seg.values()])

    def _per_output(self, found: np.ndarray) -> dict:
        """{output key: its rows in ``found``, counted from its first key} for the outputs that have any."""
        first = np.array([f for f, _ in self.seg.values()], dtype=np.int64)
        rows = np.array([n for _, n in self.seg.values()], dtype=np.int64)
        lo, hi = (
            np.searchsorted(found, first).tolist(),
            np.searchsorted(found, first + rows).tolist(),
        )
        return {
            key: found[lo[i] : hi[i]] - f
            for i, (key, (f, _)) in enumerate(self.seg.items())
            if hi[i] > lo[i]
        }

    def bad(self, key) -> tuple[np.ndarray, np.ndarray]:
        """(keys of output ``key`` whose length is off unit, the lengths of its keys)."""
        first, n = self.seg[key]
        return self._bad.get(key, NONE), self.length[first : first + n]

    def flips(self, key) -> tuple[np.ndarray, np.ndarray]:
        """(keys k of output ``key`` whose dot with key k+1 is below the flip limit, its dots)."""
        first, n = self.seg[key]
        return self._flips.get(key, NONE), self.dots[first : first + max(0, n - 1)]


# LINEAR: the spec's slerp takes the shortest arc (info); CUBICSPLINE: the Hermite curve
# between opposite hemispheres passes near zero (warning); STEP never interpolates.
FLIP_CODES = {"LINEAR": "SK608", "CUBICSPLINE": "SK610"}


def _tested_rotations(ctx: Ctx):
    """(output, interpolation) of each rotation channel whose keys ``_check_rotations`` tests
    (its output count fits its keys), in channel order. The headers are looked up for every
    channel, as ``check_channels`` looks them up, and each output read where that loop would
    read it: the reader's diagnostics of a broken accessor keep their place among the findings."""
    for _, _, node, path, _, smp in channels(ctx):
        size = _output_size(ctx, node, path, smp) if smp is not None else None
        if size is not None and path == "rotation" and size[1].count == size[2]:
            yield smp[1], smp[2]


def _rotation_output(ctx: Ctx, outp: int) -> np.ndarray | None:
    """The keys of a rotation output the rotation rules test (VEC4 and readable), else None."""
    oinfo = ctx.accessor(outp)
    return ctx.read(outp) if oinfo is not None and oinfo.type == "VEC4" else None


def _unit_tol(ctx: Ctx, oinfo) -> float:
    tol = max(ctx.limit("SK601"), UNIT_TOL)
    if oinfo.ctype != 5126 and oinfo.normalized:  # quantised: allow the rounding of 4 components
        tol = max(tol, 2.0 * quantum(oinfo.ctype))
    return tol


def _check_rotations(
    ctx: Ctx, a, c, s, node, outp, interp, ptr, flips: dict, inp, tests: RotationKeys
) -> None:
    key = (outp, interp)
    if key not in tests.seg:
        return
    bad, length = tests.bad(key)
    if bad.size:
        ctx.add(
            "SK601",
            ptr,
            key=int(bad[0]),
            node=_label(ctx, node),
            length=float(length[bad[0]]),
            more=_more(bad.size - 1),
        )
    code = FLIP_CODES.get(interp)
    if code and tests.seg[key][1] > 1 and node is not None:
        flip, dots = tests.flips(key)
        if flip.size:
            k = int(flip[np.argmin(dots[flip])])
            e = flips.setdefault((code, node), [np.inf, a, s, k, 0, set(), None])
            e[4] += flip.size
            e[5].add(a)
            if dots[k] < e[0]:
                times = _times(ctx, inp)
                t = float(times[k]) if times is not None and k < len(times) else None
                e[:4], e[6] = [float(dots[k]), a, s, k], t


def check_strides(ctx: Ctx) -> None:
    """SK611: sampler accessors in a bufferView with a byteStride, once per bufferView (the
    view is what to fix), at its first sampler reference, with the count of the others."""
    strided = {
        v
        for v, bv in enumerate(ctx.arr("bufferViews"))
        if isinstance(bv, dict) and "byteStride" in bv
    }
    if not strided:
        return
    # bufferView -> [(pointer, anim, sampler, which, accessor)]
    views: dict[int, list[tuple[str, int, int, str, int]]] = {}
    view_of: dict[int, int | None] = {}  # accessor -> its strided bufferView (samplers share keys)
    for clip in ctx.reader.clips:
        for s, refs in enumerate(clip.sampler_refs):
            for which, acc in zip(("input", "output"), refs[:2]):
                if acc is None:
                    continue
                if acc not in view_of:
                    v = ctx.item("accessors", acc).get("bufferView")
                    view_of[acc] = v if type(v) is int and v in strided else None
                view = view_of[acc]
                if view is not None:
                    ptr = f"/animations/{clip.index}/samplers/{s}/{which}"
                    views.setdefault(view, []).append((ptr, clip.index, s, which, acc))
    for view, found in views.items():
        ptr, a, s, which, acc = found[0]
        n = len(found) - 1
        ctx.add(
            "SK611",
            ptr,
            anim=a,
            sampler=s,
            which=which,
            acc=acc,
            view=view,
            stride=ctx.item("bufferViews", view).get("byteStride"),
            more=f" (and {plural(n, 'more sampler accessor')} in it)" if n else "",
        )


FAMILIES = (
    ("animation-inputs", check_inputs),
    ("animation-strides", check_strides),
    ("animation-channels", check_channels),
    ("animation-pointers", check_pointers),
)
