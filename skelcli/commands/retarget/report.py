"""How well a retarget held: per bone, the limb-direction error between source and target in the
rigs' character frames (median and 90th percentile over the clip), the bone-length change, the
lowest foot heights, the hips height ratio and what was corrected or unmapped; ``--report`` writes
it as JSON, one summary line goes to stderr."""

from __future__ import annotations

import json
import warnings

import numpy as np

from ...model.humanoid.frame import SEGMENTS, segment_end
from .solve import Result, Retarget

SAMPLES = 64  # times of the clip the errors are measured at (evenly over its keys)
# The summary's segments: the limbs and the torso a viewer reads. Clavicles, hands and feet are
# angled by each rig's build (reported per bone, not summed up).
SUMMARY = frozenset(
    b for b, (_, _, g) in SEGMENTS.items() if g in ("spine", "neck", "arms", "legs")
)


def limb_errors(
    job: Retarget, res: Result, pooled: list | None = None
) -> dict[str, dict[str, float]]:
    """bone -> {median_deg, p90_deg, length_ratio} for every bone with a T-pose segment on both
    rigs (length ratio: target over source times the hips ratio, 1 = proportions kept)."""
    from .transfer import target_worlds

    src, tgt = job.source, job.target
    if not res.worlds or not (src.humanoid and tgt.humanoid):
        return {}
    motion, local, root, root_t = res.worlds
    if motion is None or not motion.frames:
        return {}
    pick = np.unique(np.linspace(0, motion.frames - 1, min(SAMPLES, motion.frames)).astype(int))
    ref_s, ref_t = job.refs
    pairs = {}
    for b in SEGMENTS:
        es, et = segment_end(b, src.bones), segment_end(b, tgt.bones)
        if b in src.bones and b in tgt.bones and es and et:
            pairs[b] = (es, et)
    if not pairs:
        return {}
    sw = motion.positions(
        {src.bones[b] for b in pairs} | {e for es, _ in pairs.values() for e in es}, pick
    )
    loc = {n: q[pick] for n, q in local.items()}
    rt = None if root_t is None else root_t[pick]
    nodes = {tgt.bones[b] for b in pairs} | {e for _, et in pairs.values() for e in et}
    tw = target_worlds(tgt, loc, root, rt, len(pick), nodes)
    names = [b for b, (es, et) in pairs.items() if _all_in(sw.col, src.bones[b], es)]
    names = [b for b in names if _all_in(tw.col, tgt.bones[b], pairs[b][1])]
    if not names:
        return {}
    u = _segments(sw, [(src.bones[b], pairs[b][0]) for b in names]) @ ref_s.frame.axes.T
    v = _segments(tw, [(tgt.bones[b], pairs[b][1]) for b in names]) @ ref_t.frame.axes.T
    nu, nv = np.linalg.norm(u, axis=-1), np.linalg.norm(v, axis=-1)  # (F, B)
    ok = (nu > 1e-12) & (nv > 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.einsum("fbi,fbi->fb", u, v) / (nu * nv)
    ang = np.where(ok, np.degrees(np.arccos(np.clip(c, -1, 1))), np.nan)
    # every statistic per bone in one call each (NaN where a segment has no length)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a bone without one measured frame
        median, pct = (np.median, np.percentile) if ok.all() else (np.nanmedian, np.nanpercentile)
        med, p90 = median(ang, axis=0), pct(ang, 90, axis=0)
        su = median(np.where(ok, nu, np.nan), axis=0)
        sv = median(np.where(ok, nv, np.nan), axis=0)
    out = {}
    for i, b in enumerate(names):
        if not ok[:, i].any():
            continue
        if pooled is not None and b in SUMMARY:
            pooled.append(ang[ok[:, i], i])
        length = float(sv[i] / (su[i] * job.scale)) if job.scale else 0.0
        out[b] = {
            "median_deg": round(float(med[i]), 3),
            "p90_deg": round(float(p90[i]), 3),
            "length_ratio": round(length, 4),
        }
    return out


def _all_in(col: dict[int, int], node: int, ends: list[int]) -> bool:
    return node in col and all(e in col for e in ends)


def _segments(w, segs: list[tuple[int, list[int]]]) -> np.ndarray:
    """``(F, B, 3)``: per segment, the mean of its end joints' positions minus its joint's."""
    weights = np.zeros((len(w.col), len(segs)))
    for i, (node, ends) in enumerate(segs):
        for e in ends:
            weights[w.col[e], i] += 1.0 / len(ends)
        weights[w.col[node], i] -= 1.0
    return np.einsum("fnc,nb->fbc", w.pos, weights)


def build(job: Retarget) -> dict:
    def side(rig, ref, other):
        return {
            "path": rig.path,
            "kind": rig.kind,
            "pose": ref.pose,
            "facing": ref.frame.facing,
            "hips_height": ref.hips_height,
            "corrected": {g: round(v, 2) for g, v in ref.corrected.items()},
            "unmapped": sorted(set(other.bones) - set(rig.bones)),
        }

    clips = []
    for r in job.results:
        pooled: list = []
        limbs = limb_errors(job, r, pooled)
        every = np.concatenate(pooled) if pooled else np.zeros(0)
        summary: dict[str, object] = {"median_deg": None, "p90_deg": None, "worst": None}
        if len(every):
            summary = {
                "median_deg": round(float(np.median(every)), 3),
                "p90_deg": round(float(np.percentile(every, 90)), 3),
                "worst": max((b for b in limbs if b in SUMMARY), key=lambda b: limbs[b]["p90_deg"]),
            }
        clips.append(
            {
                "name": r.name,
                "bones": r.bones,
                "limbs": limbs,
                "summary": summary,
                "feet": {
                    "source_lowest": r.floor.get("source"),
                    "target_lowest": r.floor.get("target"),
                    "lift": r.floor.get("lift"),
                },
            }
        )
    refs = job.refs
    return {
        "source": side(job.source, refs[0], job.target),
        "target": side(job.target, refs[1], job.source),
        "hips_height_ratio": job.scale,
        "notes": job.notes,
        "clips": clips,
    }


def summary_line(report: dict) -> str:
    """``limbs: median 0.3°, p90 1.4° (worst leftLowerArm); feet: ... ; hips ratio ...``."""
    parts = []
    for c in report["clips"]:
        s, f = c["summary"], c["feet"]
        head = f"{c['name']}: " if len(report["clips"]) > 1 else ""
        if s["median_deg"] is not None:
            head += f"limbs: median {s['median_deg']:.1f}°, p90 {s['p90_deg']:.1f}° (worst {s['worst']})"
        else:
            head += "limbs: not measured (no humanoid segments on both rigs)"
        hh = report["target"]["hips_height"]
        if f["target_lowest"] is not None and hh:
            pct = {
                k: round(100 * f[k] / hh, 1) + 0.0
                for k in ("source_lowest", "target_lowest", "lift")
            }
            head += (
                f"; lowest foot: source {pct['source_lowest']:.1f} %, target "
                f"{pct['target_lowest']:.1f} % of the hips height"
                + (f" (hips lifted {pct['lift']:.1f} %)" if f["lift"] else "")
            )
        parts.append(head)
    return "; ".join(parts) + f"; hips height ratio {report['hips_height_ratio']:.4g}"


def write_report(report: dict, path: str, protect) -> None:
    from ...output.atomic import atomic_output

    with atomic_output(path, protect=protect) as f:
        f.write(json.dumps(report, indent=1, ensure_ascii=False) + "\n")
