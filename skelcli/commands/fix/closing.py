"""SK801's repair: the missing closing key of a loop-contract clip.

A clip whose end pose is about one key step short of its start (``loop-seam`` says so) gets, in
every sampler whose value at the clip's end differs from its value at the start, one key more:
one key step after the last, equal to the sampler's first key (a CUBICSPLINE key with its
tangents). The longer inputs and outputs are new accessors appended to buffer 0; the samplers
point at them, the old accessors stay for you to prune. Nothing before the old end changes: FK
at every old key time is the same. The contracts are the configuration's
(``[tool.skelcli.clips]`` of the nearest pyproject.toml), as `check` reads them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...errors import SkelcliError
from ...file.edit import Change, Editor
from ...rules import BY_CODE

if TYPE_CHECKING:
    from ...model.loader import Asset
    from ..motion.contracts import Contract
    from .repairs import Repair

FPS = 60.0  # as check's loop-seam samples
SAME = 1e-7  # a sampler whose end value is its start value (relative): needs no closing key
WIDTH = {"translation": "VEC3", "rotation": "VEC4", "scale": "VEC3"}


def closing_keys(
    asset: Asset, ed: Editor, r: Repair, contracts: tuple[Contract, ...] | None = None
) -> None:
    from ..check.config import load_settings
    from ..motion import report
    from ..motion.contracts import match

    if contracts is None:
        contracts = load_settings(None).clips
    loops = [c for c in asset.clips if (m := match(contracts, c.name)) is not None and m.loop]
    if not loops:
        return
    seam = float(BY_CODE["SK801"].limit or 0.01)
    rig = report.motion_rig(asset, None)
    rest = rig.sk.world()[0][:, :3, 3]
    height = report.rest_height(rig, rest)
    for clip in loops:
        try:
            cm = report.measure_clip(asset, rig, rest, height, clip, FPS)
        except SkelcliError as e:
            r.refused.append(f"/animations/{clip.index}: {e}")
            continue
        open_ = cm.seam_rotation > 2.0 or cm.seam_position > seam
        if not open_ or cm.closing_step is None:
            continue  # closed, or open by more than a missing key: nothing exact to add
        if cm.travel > seam:
            r.refused.append(
                f"/animations/{clip.index}: the root travels {cm.travel:.3g} of the body height: "
                "a closing key equal to the first would pull it back"
            )
            continue
        _close(asset, ed, r, clip, cm.start + cm.duration, cm.closing_step)


def _close(asset: Asset, ed: Editor, r: Repair, clip, end: float, step: float) -> None:
    t_new = end + step
    samplers = sorted({ch.sampler for ch in clip.channels})
    paths = {ch.sampler: ch.path for ch in clip.channels}
    inputs: dict[int, int] = {}  # old input accessor -> the new, one key longer
    extended = []
    for s in samplers:
        inp, out, interp = clip.sampler_refs[s]
        if inp is None or out is None:
            continue
        smp = clip.sampler(s)
        a, b = smp.sample(np.array([smp.times[0], end]), rotation=paths[s] == "rotation")
        if float(smp.times[-1]) >= t_new or np.abs(a - b).max() <= SAME * max(
            1.0, float(np.abs(a).max())
        ):
            continue  # already closed
        info = asset.reader.accessor(out)
        if info is None or info.ctype != 5126:
            r.refused.append(
                f"/animations/{clip.index}/samplers/{s}: keys not stored as floats: not extended"
            )
            continue
        first = smp.values[:3] if interp == "CUBICSPLINE" else smp.values[:1]
        values = np.concatenate([smp.values, first]).astype(np.float32)
        if inp not in inputs:
            times = np.append(smp.times, t_new).astype(np.float32)
            inputs[inp] = ed.add_accessor(
                times, 5126, "SCALAR", {"min": [float(times[0])], "max": [float(times[-1])]}
            )
        ptr = f"/animations/{clip.index}/samplers/{s}"
        ed.set(f"{ptr}/input", inputs[inp])
        ed.set(f"{ptr}/output", ed.add_accessor(values, 5126, WIDTH[paths[s]]))
        extended.append(s)
    if extended:
        r.changes.append(
            Change(
                r.code,
                f"/animations/{clip.index}",
                f"{len(extended)} of {len(samplers)} samplers end at t={end:g}s away from their "
                "first key",
                f"a closing key at t={float(np.float32(t_new)):g}s equal to key 0 in each "
                "(new input and output accessors, appended)",
            )
        )
