"""A retarget onto a BVH rig, written as BVH: the target file's own hierarchy (joint names,
OFFSETs, End Sites, each joint's channels in their order) with the retargeted clip as its
MOTION. Each joint's local rotation is decomposed in the order of its own rotation channels
(``model.bvh_motion``: ``R = R_first · R_second · R_third``); position channels hold
``translation - OFFSET`` (the hips translation; 0 elsewhere, the rest). BVH frames are evenly
spaced (``Frames``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ...errors import UsageError
from ...model.bvh_motion import DEFAULT_FPS, bvh_from_local, frame_times
from ...model.rotations import quat_identity
from .rigs import SourceClip

POSITIONS = ("Xposition", "Yposition", "Zposition")
ROTATIONS = ("Xrotation", "Yrotation", "Zrotation")


@dataclass
class Frames:
    """The solve's ``grid`` for a BVH OUT: evenly spaced frame times of the one clip a BVH
    holds — every ``1/fps`` s with ``--fps``; else the source's own keys where they are evenly
    spaced (a BVH or baked source: no frame invented, none lost); else ``DEFAULT_FPS``."""

    fps: float | None
    joints: int
    source: str = ""
    clip: str | None = None  # the clip framed (a second one is refused)
    frame_time: float = 1.0 / DEFAULT_FPS
    why: str = ""  # where the frame time comes from

    def __call__(self, clip: SourceClip) -> np.ndarray:
        if self.clip is not None:
            raise UsageError(
                f"a BVH holds one clip and {self.source} has several ({self.clip!r}, "
                f"{clip.name!r}, …): choose one with -a"
            )
        self.clip = clip.name
        keys = np.unique(np.asarray(clip.times, dtype=np.float32)).astype(np.float64)
        if not len(keys):
            return keys
        if self.fps is None:
            if len(keys) == 1:
                self.why = "one key"
                return keys
            step = even_step(keys)
            if step is not None:
                self.frame_time, self.why = step, "the source's key spacing"
                return keys
        fps = self.fps or DEFAULT_FPS
        self.frame_time = 1.0 / fps
        self.why = "--fps" if self.fps else "the source's keys are not evenly spaced"
        # (the solve then bounds frames x the rigs' nodes as for any retarget)
        return frame_times(float(keys[0]), float(keys[-1]), fps, self.joints)


def even_step(keys: np.ndarray) -> float | None:
    """The spacing of evenly spaced key times (float32 as stored), as the shortest decimal that
    the keys bear out; None when they are not evenly spaced."""
    n = len(keys)
    lo, hi = float(keys[0]), float(keys[-1])
    step = (hi - lo) / (n - 1)
    if not step > 0:
        return None
    f32 = float(np.finfo(np.float32).eps) * max(abs(lo), abs(hi), step)
    if np.max(np.abs(keys - (lo + np.arange(n) * step))) > 1e-3 * step + 4 * f32:
        return None
    tol = 4 * f32 / (n - 1) + 1e-15
    for digits in range(1, 18):
        short = float(f"{step:.{digits}g}")
        if abs(short - step) <= tol:
            return short
    return step


@dataclass
class BvhOut:
    text: str
    joints: int
    frames: int
    frame_time: float
    why: str
    notes: list[str] = field(default_factory=list)  # channels added, one line per joint


def _layout(
    name: str, channels: Sequence[str], turns: bool, moves: bool, notes: list[str]
) -> list[str]:
    """The joint's channels as the file lists them; completed (positions first, then the
    rotations, each in the file's order with the missing axes after) where the retarget turns
    a joint without three rotation channels or moves one without three position channels."""
    cs = list(channels)
    pos = [c for c in cs if c.endswith("position")]
    rot = [c for c in cs if c.endswith("rotation")]
    need_rot = turns and len(rot) < 3
    need_pos = moves and len(pos) < 3
    if not (need_rot or need_pos):
        return cs
    if need_pos:
        pos += [c for c in POSITIONS if c not in pos]
    if need_rot:
        rot += [c for c in ("Zrotation", "Xrotation", "Yrotation") if c not in rot]
    new = pos + rot
    notes.append(
        f"target joint {name}: channels {' '.join(cs) or '(none)'} -> {' '.join(new)} "
        "(the retarget " + ("turns" if need_rot else "moves") + " it)"
    )
    return new


def bvh_out(job, frames: Frames) -> BvhOut:
    """The BVH text of the job's one clip on the target's hierarchy."""
    tgt = job.target
    asset = tgt.asset
    assert asset is not None and len(job.results) == 1  # a BVH target; Frames took one clip
    nodes = asset.doc.json["nodes"]
    n = len(nodes)
    result = job.results[0]
    times = next((tr.times for tr in result.tracks), np.zeros(0))
    nf = len(times)
    offsets = np.array([nd.get("translation", [0.0, 0.0, 0.0]) for nd in nodes], dtype=float)
    rot = quat_identity((nf, n))
    trans = np.repeat(offsets[None], nf, axis=0)
    turned, moved = set(), set()
    for tr in result.tracks:  # every track keyed at every frame: the grid
        if tr.path == "rotation":
            q = np.asarray(tr.values, dtype=float)
            rot[:, tr.node] = q / np.linalg.norm(q, axis=-1, keepdims=True)
            turned.add(int(tr.node))
        else:
            trans[:, tr.node] = tr.values
            moved.add(int(tr.node))
    if not all("channels" in ((nd.get("extras") or {}).get("bvh") or {}) for nd in nodes):
        raise UsageError(
            f"{tgt.path}: not BVH text (a glTF named .bvh): write OUT as .glb or .gltf"
        )
    notes: list[str] = []
    names = [str(nd.get("name", f"joint{j}")) for j, nd in enumerate(nodes)]
    layout = [
        _layout(
            names[j],
            ((nodes[j].get("extras") or {}).get("bvh") or {}).get("channels", []),
            j in turned,
            j in moved,
            notes,
        )
        for j in range(n)
    ]
    ends = {
        j: nd["extras"]["bvhEndSite"]
        for j, nd in enumerate(nodes)
        if "bvhEndSite" in (nd.get("extras") or {})
    }
    text = bvh_from_local(
        names,
        [int(p) for p in tgt.parents],
        offsets,
        rot,
        trans,
        channels=layout,
        frame_time=frames.frame_time,
        end_sites=ends,
        float32=True,
    )
    return BvhOut(text, n, nf, frames.frame_time, frames.why, notes)


__all__ = ["BvhOut", "Frames", "bvh_out", "even_step"]
