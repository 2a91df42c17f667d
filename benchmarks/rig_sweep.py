"""Retarget every source clip onto every humanoid target, no flags, no hand-written map, and
measure each result with the tests' own FK (tests/limbs.py): the issue-24 acceptance numbers
(limb segments in each rig's character frame: median <= 3°, p90 <= 10° over 12 times of the
clip; the target's feet no more than 3 % of its height below the source's), plus every refusal,
error and crash.

    python benchmarks/rig_sweep.py DIR_OR_FILE... [--sources GLOB] [--targets GLOB] [--json OUT]

Sources: every .bvh and .vrma, and every glTF/GLB/VRM with animations (its walk/run/idle clip,
else its first; ``--all-clips`` takes every clip). Targets: every glTF/GLB/VRM whose automatic
or own humanoid map holds the required bones. Files are the rigs users meet (public Mixamo,
VRM, Quaternius, CMU, ...): collect them anywhere, nothing here is committed."""

from __future__ import annotations

import argparse
import fnmatch
import json
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from click.testing import CliRunner  # noqa: E402
from limbs import positions  # noqa: E402
from limbs import verdict as limb_verdict  # noqa: E402

import skelcli  # noqa: E402
from skelcli.cli import cli  # noqa: E402
from skelcli.model.humanoid.resolve import humanoid  # noqa: E402

GLTF = (".glb", ".gltf", ".vrm")
PREFERRED = ("walk", "run", "idle", "dance")
FLOAT = 0.10  # the target's feet this much (of its height) above the source's: reported


def bones_of(path: Path) -> dict[str, int] | None:
    """The map retarget itself uses (the file's own, else automatic): bone -> node."""
    try:
        asset = skelcli.load(path)
        h = humanoid(asset) or humanoid(asset, auto=True)
    except Exception:
        return None
    if h is None or h.not_humanoid or h.missing_required:
        return None
    return h.nodes


def clips_of(path: Path, every: bool) -> list[int]:
    try:
        names = [c.name or "" for c in skelcli.load(path).clips]
    except Exception:
        return []
    if not names:
        return []
    if every:
        return list(range(len(names)))
    for want in PREFERRED:
        for i, n in enumerate(names):
            if want in n.lower() and "tpose" not in n.lower().replace("-", ""):
                return [i]
    return [0]


def measure(src: Path, clip: int, tgt: Path, out: Path, bs, bt) -> dict:
    c = skelcli.load(src).clips[clip]
    at = np.linspace(*c.time_range, 12)
    ps, rs = positions(src, clip, at, bs)
    doc = json.loads(_json_chunk(out))
    pt, rt = positions(out, len(doc["animations"]) - 1, at, bt)
    m = limb_verdict(ps, rs, pt, rt)
    segs = m["segments"]
    return {
        **m,
        "worst": max(segs, key=segs.get),
        "n_segments": len(segs),
    }


def _json_chunk(path: Path) -> bytes:
    data = path.read_bytes()
    if data[:4] != b"glTF":
        return data
    n = int.from_bytes(data[12:16], "little")
    return data[20 : 20 + n]


def verdict(m: dict) -> str:
    if "error" in m:
        return m["error"]
    ok = m["median"] <= 3 and m["p90"] <= 10 and m["sink"] <= 0.03 and m["n_segments"] == 6
    if ok and m["sink"] < -FLOAT:
        return "floats"  # the issue bounds sinking only; a target high above the floor is wrong
    return "ok" if ok else "FAIL"


def run_pair(src: Path, clip: int, tgt: Path, tmp: Path, bs, bt) -> dict:
    out = tmp / f"{src.stem}-{clip}-on-{tgt.stem}.glb"
    t0 = time.perf_counter()
    try:
        r = CliRunner().invoke(
            cli, ["retarget", str(src), str(tgt), "-o", str(out), "-a", str(clip)]
        )
    except Exception as e:  # a crash through click's runner
        return {"error": f"crash {type(e).__name__}: {e}"}
    dt = time.perf_counter() - t0
    text = r.output.strip().splitlines()
    if r.exception and not isinstance(r.exception, SystemExit):
        tb = "".join(traceback.format_exception(r.exception)).strip().splitlines()
        return {"error": f"crash: {tb[-1]}", "time": dt}
    if r.exit_code != 0:
        return {"error": f"exit {r.exit_code}: {text[-1] if text else ''}"[:160], "time": dt}
    if any("internal error" in ln for ln in text):
        return {"error": "internal error", "time": dt}
    try:
        m = measure(src, clip, tgt, out, bs, bt)
    except Exception as e:
        return {"error": f"measure {type(e).__name__}: {e}"[:160], "time": dt}
    m["time"] = dt
    m["notes"] = [ln for ln in text if "corrected" in ln or "turned" in ln or "bind" in ln]
    return m


def collect(paths: list[str]) -> list[Path]:
    files: list[Path] = []
    for p in map(Path, paths):
        files += sorted(f for f in p.rglob("*") if f.is_file()) if p.is_dir() else [p]
    return [f for f in files if f.suffix.lower() in (*GLTF, ".bvh", ".vrma")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+")
    ap.add_argument("--sources", default="*", help="glob on source file names")
    ap.add_argument("--targets", default="*", help="glob on target file names")
    ap.add_argument("--all-clips", action="store_true")
    ap.add_argument("--json", help="write every row as JSON here")
    a = ap.parse_args()
    files = collect(a.paths)
    sources, targets, skipped = [], [], []
    for f in files:
        bones = bones_of(f)
        if bones is None:
            skipped.append(f.name)
            continue
        if (
            f.suffix.lower() in (".bvh", ".vrma")
            or (f.suffix.lower() in GLTF and clips_of(f, False))
        ) and fnmatch.fnmatch(f.name, a.sources):
            for c in clips_of(f, a.all_clips) if f.suffix.lower() in GLTF else [0]:
                sources.append((f, c, bones))
        if f.suffix.lower() in GLTF and fnmatch.fnmatch(f.name, a.targets):
            targets.append((f, bones))
    if skipped:
        print("not humanoid / no map (skipped):", ", ".join(skipped), file=sys.stderr)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for src, clip, bs in sources:
            for tgt, bt in targets:
                m = run_pair(src, clip, tgt, Path(d), bs, bt)
                m.update(source=f"{src.name}#{clip}", target=tgt.name, verdict=verdict(m))
                rows.append(m)
                _print_row(m)
                sys.stdout.flush()
    ok = sum(r["verdict"] == "ok" for r in rows)
    print(f"\n{ok}/{len(rows)} pairs hold (median <= 3°, p90 <= 10°, feet <= 3 %)")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0


def _print_row(m: dict) -> None:
    if "median" in m:
        nums = f"{m['median']:6.1f} {m['p90']:6.1f} {100 * m['sink']:6.1f}%  {m['worst']:<10}"
    else:
        nums = f"{'':>6} {'':>6} {'':>7}  {'':<10}"
    print(f"{m['source']:<34} {m['target']:<40} {nums} {m['verdict']}")


if __name__ == "__main__":
    sys.exit(main())
