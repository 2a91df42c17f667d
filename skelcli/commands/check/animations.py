"""Animation rules: keyframe times, rotation keys, output counts, targets."""
from __future__ import annotations

import numpy as np

from ...file.accessors import quantum
from ...errors import plural
from ...model.transforms import UNIT_TOL
from .context import Ctx

PATHS = ("translation", "rotation", "scale")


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
    for clip in ctx.reader.clips:
        a = clip.index
        for s, (inp, _, interp) in enumerate(clip.sampler_refs):
            ptr = f"/animations/{a}/samplers/{s}/input"
            info = ctx.accessor(inp)
            if info is None:
                continue
            if interp == "CUBICSPLINE" and info.count < 2:
                ctx.add("SK607", ptr, anim=a, sampler=s, interp=interp, keys=info.count, need=2)
            times = _times(ctx, inp)
            if times is None:
                continue
            neg = np.flatnonzero(times < 0)
            if neg.size:
                ctx.add("SK602", ptr, anim=a, sampler=s, key=int(neg[0]), value=float(times[neg[0]]),
                        more=_more(neg.size - 1))
            bad = np.flatnonzero(~(np.diff(times) > 0)) + 1
            if bad.size:
                k = int(bad[0])
                ctx.add("SK603", ptr, anim=a, sampler=s, key=k, value=float(times[k]), prev=float(times[k - 1]),
                        more=_more(bad.size - 1))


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
            ctx.add("SK609", f"/animations/{clip.index}", anim=clip.index, n=n, s="" if n == 1 else "s",
                    v="s" if n == 1 else "")


def check_channels(ctx: Ctx) -> None:
    flips: dict[tuple[str, int], list] = {}  # (code, node) -> [dot, anim, sampler, key, count, clips, time]
    seen: dict[tuple[int, int, str], int] = {}
    first_ptr: dict[tuple[int, int, str], str] = {}
    for a, c, node, path, s, smp in channels(ctx):
        cp = f"/animations/{a}/channels/{c}"
        if node is not None and path in PATHS + ("weights",):
            key = (a, node, path)
            if key in seen:
                ctx.add("SK605", first_ptr[key] + "/target", channel=seen[key], other=c, path=path,
                        node=ctx.label(node))
            else:
                seen[key], first_ptr[key] = c, cp
        if node is not None and path in PATHS:
            nd = ctx.item("nodes", node)
            if "matrix" in nd:
                ctx.add("SK604", f"{cp}/target", path=path, node=ctx.label(node))
            if "skin" in nd and "mesh" in nd:
                ctx.add("SK406", f"{cp}/target/path", anim=a, channel=c, path=path, node=ctx.label(node))
        if smp is None:
            continue
        _check_output(ctx, a, c, s, node, path, smp, flips)
    _report_flips(ctx, flips)


def _report_flips(ctx: Ctx, flips: dict) -> None:
    """One hemisphere-flip finding per joint and interpolation, over all clips and keys."""
    for (code, node), (dot, a, s, k, n, clips, t) in sorted(flips.items(), key=lambda kv: (kv[1][1], kv[1][2], kv[0])):
        name = ctx.item("animations", a).get("name")
        anim = f"animation {a}" + (f" {name!r}" if isinstance(name, str) and name else "")
        more = f" ({n} flips in {plural(len(clips), 'clip')})" if n > 1 else ""
        when = f"{anim} at t={t:g}s" if t is not None else anim
        ctx.add(code, f"/animations/{a}/samplers/{s}/output", key=k, next=k + 1, node=ctx.label(node), dot=dot,
                anim=when, more=more)


def _check_output(ctx: Ctx, a: int, c: int, s: int, node, path, smp, flips: dict) -> None:
    inp, outp, interp = smp
    iinfo, oinfo = ctx.accessor(inp), ctx.accessor(outp)
    if iinfo is None or oinfo is None:
        return
    per_key = 3 if interp == "CUBICSPLINE" else 1
    if path in PATHS:
        width = 1
    elif path == "weights" and node is not None and _morph_targets(ctx, node):
        width = _morph_targets(ctx, node)
    else:
        return
    need = iinfo.count * per_key * width
    ptr = f"/animations/{a}/channels/{c}/sampler"
    if oinfo.count != need:  # the reader gives the same finding for skeletal channels (merged)
        ctx.add("SK606", ptr, channel=c, path=path, node=_label(ctx, node), interp=interp, keys=iinfo.count,
                need=need, count=oinfo.count)
        return
    if path == "rotation":
        _check_rotations(ctx, a, c, s, node, outp, oinfo, interp, ptr, flips, inp)


def _check_rotations(ctx: Ctx, a, c, s, node, outp, oinfo, interp, ptr, flips: dict, inp=None) -> None:
    if oinfo.type != "VEC4":
        return
    q = ctx.read(outp)
    if q is None:
        return
    keys = q[1::3] if interp == "CUBICSPLINE" else q
    tol = max(ctx.limit("SK601"), UNIT_TOL)
    if oinfo.ctype != 5126 and oinfo.normalized:  # quantised: allow the rounding of 4 components
        tol = max(tol, 2.0 * quantum(oinfo.ctype))
    with np.errstate(all="ignore"):
        length = np.linalg.norm(keys, axis=-1)
    bad = np.flatnonzero(~(np.abs(length - 1.0) <= tol))
    if bad.size:
        ctx.add("SK601", ptr, key=int(bad[0]), node=_label(ctx, node), length=float(length[bad[0]]),
                more=_more(bad.size - 1))
    # LINEAR: the spec's slerp takes the shortest arc (info); CUBICSPLINE: the Hermite curve
    # between opposite hemispheres passes near zero (warning); STEP never interpolates.
    code = {"LINEAR": "SK608", "CUBICSPLINE": "SK610"}.get(interp)
    if code and len(keys) > 1 and node is not None:
        dots = np.sum(keys[:-1] * keys[1:], axis=-1)
        flip = np.flatnonzero(dots < -ctx.limit(code))
        if flip.size:
            k = int(flip[np.argmin(dots[flip])])
            e = flips.setdefault((code, node), [np.inf, a, s, k, 0, set(), None])
            e[4] += flip.size
            e[5].add(a)
            if dots[k] < e[0]:
                times = _times(ctx, inp)
                t = float(times[k]) if times is not None and k < len(times) else None
                e[:4], e[6] = [float(dots[k]), a, s, k], t


FAMILIES = (("animation-inputs", check_inputs), ("animation-channels", check_channels),
            ("animation-pointers", check_pointers))
