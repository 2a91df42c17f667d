"""Motion rules (SK8xx): clips measured as `skelcli motion` measures them.

The contract rules (SK801-SK804) run on the clips a contract of ``[tool.skelcli.clips]`` matches,
sampled at 60 fps. Floor penetration and bone stretch (SK805, SK806) run by default wherever the
feet are known — the file's humanoid map, ``--map``/``--humanoid``, or an automatic map of a rig
whose joint names say thigh (or upper leg) and foot, with both legs mapped — at the clip's key
times only,
so a file without feet or clips costs nothing. Every finding points at ``/animations/N`` and is
sized in units of H, the rest height.
"""

from __future__ import annotations

import re

import numpy as np

from ...errors import SkelcliError
from ...limits import CHECK_BATCH_MATRICES
from ...model.humanoid import vrm
from ...rules import BY_CODE
from ..motion.contracts import match
from .context import Ctx

FPS = 60.0
LOOP_ANGLE = 2.0  # degrees: loop-seam's rotation threshold (its position one is the registry's)
LEGS = tuple(s + b for s in ("left", "right") for b in ("UpperLeg", "LowerLeg", "Foot"))
# An automatic map is made (≈ 5-15 ms) only for rigs whose joint names say both ends of a leg:
# a name gate that every rig the automatic map gives two whole legs by name passes (Mixamo,
# Unreal, Rigify, Godot, CC, Biped), so files without feet stay free.
_FOOT = re.compile(r"foot|toe|ankle", re.IGNORECASE)
_THIGH = re.compile(r"thigh|up[\W_]?leg|upper[\W_]?leg|femur", re.IGNORECASE)


def check_motion(ctx: Ctx) -> None:
    if not ctx.count("animations"):
        return
    names = ctx.graph.names
    contracts = ctx.opts.clips
    anims = ctx.arr("animations")
    matched = any(match(contracts, a.get("name") if isinstance(a, dict) else None) for a in anims)
    feet = (
        vrm.read_map(ctx.json) is not None
        or ctx.opts.humanoid
        or ctx.opts.map_file is not None
        or _named_legs([names[n] or "" for n in ctx.joint_nodes if 0 <= n < len(names)])
    )
    if not (matched or feet):
        return
    from ...model.loader import Asset
    from ..motion import report

    try:
        asset = Asset(ctx.doc)
        rig = report.motion_rig(asset, ctx.opts.map_file)
        clips = asset.clips
    except SkelcliError:
        return  # the reader's own findings say why the rig or its clips cannot be read
    legs = rig.source is not None and all(b in rig.mapped for b in LEGS)
    rest = rig.sk.world()[0][:, :3, 3]
    height = report.rest_height(rig, rest)
    for clip in clips:
        contract = match(contracts, clip.name)
        if contract is None and not legs:
            continue
        try:
            times = None if contract is not None else _key_times(clip, rig)
            cm = report.measure_clip(asset, rig, rest, height, clip, FPS, times=times)
        except SkelcliError:
            continue  # a clip the loader refuses: its channel findings say why
        label = f"animation {clip.index}" + (f" {clip.name!r}" if clip.name else "")
        ptr = f"/animations/{clip.index}"
        if contract is not None:
            _contract(ctx, ptr, label, contract, cm, height, asset.path)
        if legs:
            _defaults(ctx, ptr, label, cm, height)


def _limit(ctx: Ctx, code: str) -> float:
    """A motion rule's threshold: the configuration's for that rule, else the registry's. Not
    --tolerance: that one number is for float noise, these measure a clip (in H, degrees...)."""
    if code in ctx.opts.thresholds:
        return ctx.opts.thresholds[code]
    return float(BY_CODE[code].limit or 0.0)


def _named_legs(names: list[str]) -> bool:
    return any(_FOOT.search(n) for n in names) and any(_THIGH.search(n) for n in names)


def _key_times(clip, rig) -> np.ndarray:
    """The clip's key times on the rig (bounded like the frame rules' batches)."""
    nodes = set(rig.sk.nodes.tolist())
    ts = [
        tr.times for ch in clip.channels if ch.node in nodes and (tr := clip.track(ch)) is not None
    ]
    if not ts:
        lo, _ = clip.time_range
        return np.array([lo])
    t = np.unique(np.concatenate(ts))
    cap = max(2, CHECK_BATCH_MATRICES // max(1, len(rig.sk.hierarchy)))
    if len(t) > cap:
        t = t[np.linspace(0, len(t) - 1, cap).round().astype(np.int64)]
    return t


def _contract(ctx: Ctx, ptr: str, label: str, c, cm, height: float, path: str) -> None:
    if c.loop and (cm.seam_rotation > LOOP_ANGLE or cm.seam_position > _limit(ctx, "SK801")):
        hint = ""
        if cm.closing_step is not None:
            end = cm.start + cm.duration + cm.closing_step
            hint = (
                f"; the end pose is about one key step short: add a closing key equal to the "
                f"first at t={end:.4g}s"
            )
        ctx.add_sized(
            "SK801",
            ptr,
            cm.seam_position * height,
            height,
            clip=label,
            angle=cm.seam_rotation,
            pos=cm.seam_position,
            joint=cm.seam_joint or "-",
            hint=hint,
        )
    if c.in_place is True and cm.drift > _limit(ctx, "SK802"):
        ctx.add_sized(
            "SK802", ptr, cm.drift * height, height, clip=label, root=cm.root_name, drift=cm.drift
        )
    if c.in_place is False:
        share = _limit(ctx, "SK803")
        for side, f in cm.feet.items():
            if f.contact > 0 and f.skate > share * f.contact:
                ctx.add_sized(
                    "SK803",
                    ptr,
                    f.slid * height,
                    height,
                    clip=label,
                    side=side,
                    skate=f.skate,
                    share=f.skate / f.contact,
                    more=f" (slides {f.slid:.3g} of the body height in all)",
                )
    if c.speed is not None and c.speed > 0:
        metres = c.speed_unit == "m/s"
        got = cm.speed * height if metres else cm.speed
        unit = "m/s" if metres else "H/s"
        off = got / c.speed - 1.0
        if abs(off) > _limit(ctx, "SK804"):
            dist = abs(got - c.speed) * cm.duration * (1.0 if metres else height)
            ctx.add_sized(
                "SK804",
                ptr,
                dist,
                height,
                clip=label,
                speed=f"{got:.3g} {unit}",
                want=f"{c.speed:.3g} {unit}",
                off=off,
            )


def _defaults(ctx: Ctx, ptr: str, label: str, cm, height: float) -> None:
    for side, f in cm.feet.items():
        if f.sunk > _limit(ctx, "SK805"):
            ctx.add_sized(
                "SK805",
                ptr,
                f.sunk * height,
                height,
                clip=label,
                side=side,
                joint=", ".join(f.names),
                depth=f.sunk,
            )
    if cm.stretch > _limit(ctx, "SK806") and cm.stretch_joint is not None:
        ctx.add_sized(
            "SK806",
            ptr,
            cm.stretch_length,
            height,
            clip=label,
            joint=cm.stretch_joint,
            ratio=cm.stretch_ratio,
        )


FAMILIES = (("motion", check_motion),)
