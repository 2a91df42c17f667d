"""How well a retarget held: per bone, the limb-direction error between source and target in the
rigs' character frames (median and 90th percentile over the clip), the bone-length change, the
lowest foot heights, the hips height ratio and what was corrected or unmapped; ``--report`` writes
it as JSON, one summary line goes to stderr."""

from __future__ import annotations

import json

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
    sw = motion.worlds(
        {src.bones[b] for b in pairs} | {e for es, _ in pairs.values() for e in es}, pick
    )
    loc = {n: q[pick] for n, q in local.items()}
    rt = None if root_t is None else root_t[pick]
    nodes = {tgt.bones[b] for b in pairs} | {e for _, et in pairs.values() for e in et}
    tw = target_worlds(tgt, loc, root, rt, len(pick), nodes)
    out = {}
    sp, tp = sw.pos, tw.pos  # (F, N, 3) positions
    scol, tcol = sw.col, tw.col
    for b, (es, et) in pairs.items():
        if not all(n in scol for n in (src.bones[b], *es)):
            continue
        if not all(n in tcol for n in (tgt.bones[b], *et)):
            continue
        ps = sp[:, [scol[e] for e in es]].mean(axis=1) - sp[:, scol[src.bones[b]]]
        pt = tp[:, [tcol[e] for e in et]].mean(axis=1) - tp[:, tcol[tgt.bones[b]]]
        u, v = ps @ ref_s.frame.axes.T, pt @ ref_t.frame.axes.T
        nu, nv = np.linalg.norm(u, axis=-1), np.linalg.norm(v, axis=-1)
        ok = (nu > 1e-12) & (nv > 1e-12)
        if not ok.any():
            continue
        c = np.sum(u[ok] * v[ok], -1) / (nu[ok] * nv[ok])
        ang = np.degrees(np.arccos(np.clip(c, -1, 1)))
        if pooled is not None and b in SUMMARY:
            pooled.append(ang)
        length = float(np.median(nv[ok]) / (np.median(nu[ok]) * job.scale)) if job.scale else 0.0
        out[b] = {
            "median_deg": round(float(np.median(ang)), 3),
            "p90_deg": round(float(np.percentile(ang, 90)), 3),
            "length_ratio": round(length, 4),
        }
    return out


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
