"""How large is float32 noise in what skelcli check's frame, shear, scale and bind rules measure?

    python benchmarks/noise.py [DIR ...]      # default: ../shared/corpus/{models,production}

Two measurements, printed as distributions (count, median, 99th percentile, max):

1. **Chains** — compose float32-rounded TRS down the deepest joint chains of every file and
   of generated rigs (depth 8..64, random rotations, unit scales), in float32 as exporters do,
   and compare with the same chain in float64: the world-frame shear (|cos| between basis
   columns), |scale ratio − 1| of the world frame, the shear of the float32 inverse (the IBM
   an exporter writes) and the bind offset |world64 · IBM32 − I| (relative to the chain's size).
2. **Rules on clean files** — what SK203/SK204 (local scale), SK211 (world shear at rest),
   SK213 (world shear at every keyframe), SK304 (IBM shear) and SK305 (bind offset / size and
   basis difference) measure on the files given, which are clean assets. Values above 1e-2
   are the assets' own intent (a scale of 0.3, a posed rest pose), not noise: counted apart.
3. **Motion** — how far every channel's keys move their path from the rest value, as
   ``tree --animation`` measures it (translation / the skeleton's extent, rotation angle in
   radians, |scale ratio − 1|): exporters bake the rest value of paths a clip does not animate,
   so the values fall in two groups, float32 wobble and real motion; printed are the largest
   value below the motion threshold (1e-4) and the smallest above it, with counts per decade.

The default thresholds (skelcli/check/rules.py) sit above the largest noise this prints and
well below a visible displacement; docs/rules.md explains the choice.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from skelcli.commands.check import frames, skins  # noqa: E402
from skelcli.commands.check.context import Ctx  # noqa: E402
from skelcli.commands.check.findings import Options  # noqa: E402
from skelcli.file.document import Document  # noqa: E402
from skelcli.model.rest import bind_spaces  # noqa: E402
from skelcli.model import skinning  # noqa: E402
from skelcli.model.transforms import compose  # noqa: E402

INTENT = 1e-2  # above this a deviation is the asset's intent, not rounding


def shear_of(m: np.ndarray) -> np.ndarray:
    return frames.measures(np.asarray(m, dtype=np.float64))[1]


def ratio_of(m: np.ndarray) -> np.ndarray:
    n = frames.measures(np.asarray(m, dtype=np.float64))[3]
    return n.max(axis=-1) / np.maximum(n.min(axis=-1), 1e-300) - 1.0


# ------------------------------------------------------------------ 1. chains
def chain_deviation(locals32: np.ndarray) -> dict[str, float]:
    """Deviations of a float32 chain product (and its float32 inverse) from float64."""
    w64, w32 = np.eye(4), np.eye(4, dtype=np.float32)
    for m in locals32:
        w64 = w64 @ m.astype(np.float64)
        w32 = (w32 @ m).astype(np.float32)
    ibm32 = np.linalg.inv(w32).astype(np.float32)
    d = w64 @ ibm32.astype(np.float64)
    size = max(1.0, float(np.abs(w64[:3, 3]).max()))
    return {
        "world shear": float(shear_of(w32)),
        "world |scale ratio - 1|": float(ratio_of(w32)),
        "IBM shear": float(shear_of(ibm32)),
        "bind offset / size": float(np.linalg.norm(d[:3, 3])) / size,
        "bind basis |d - I|": float(np.abs(d[:3, :3] - np.eye(3)).max()),
    }


def deepest_chains(ctx: Ctx, limit: int = 8) -> list[np.ndarray]:
    """The local transforms (float32) along the deepest root-to-joint paths of a file."""
    g, rest = ctx.graph, ctx.rest
    out = []
    joints = sorted(ctx.joint_nodes)
    paths = []
    for j in joints:
        path, n = [], j
        while n >= 0 and len(path) < 10_000:
            path.append(n)
            n = int(g.parent[n])
        paths.append(path[::-1])
    for path in sorted(paths, key=len, reverse=True)[:limit]:
        out.append(rest.local_unit[path].astype(np.float32))
    return out


def generated_chains(count: int = 200, seed: int = 7) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _k in range(count):
        depth = int(rng.integers(8, 65))
        q = rng.normal(size=(depth, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        t = rng.uniform(0.05, 0.5, size=(depth, 3)) * rng.choice([-1, 1], size=(depth, 3))
        s = np.ones((depth, 3))
        m = compose(
            t.astype(np.float32).astype(np.float64), q.astype(np.float32).astype(np.float64), s
        )
        out.append(m.astype(np.float32))
    return out


# ------------------------------------------------------------------ 2. rule measures
def rule_measures(ctx: Ctx) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {
        k: []
        for k in (
            "SK203 |scale - 1|",
            "SK204 |scale ratio - 1|",
            "SK211 world shear at rest",
            "SK213 world shear (keys)",
            "SK304 IBM shear",
            "SK305 bind offset / size",
            "SK305 basis difference",
        )
    }
    if not ctx.joint_nodes:
        return out
    rest = ctx.rest
    j = np.array(sorted(ctx.joint_nodes))
    _, _, _, norms = frames.measures(rest.local_unit[j])
    out["SK203 |scale - 1|"] += np.abs(norms - 1.0).max(axis=-1).tolist()
    out["SK204 |scale ratio - 1|"] += ratio_of(rest.local_unit[j]).tolist()
    sub, world = ctx.rest_world
    out["SK211 world shear at rest"] += shear_of(world[sub.joint]).tolist()
    by_anim: dict[int, list] = {}
    for tr in ctx.tracks:
        if sub.flat[tr.node] >= 0 and not rest.has_matrix[tr.node]:
            by_anim.setdefault(tr.anim, []).append(tr)
    for trs in by_anim.values():
        times = np.unique(np.concatenate([tr.times for tr in trs]))[:2000]
        w = frames._animated_world(ctx, sub, trs, times)
        out["SK213 world shear (keys)"] += shear_of(w[:, sub.joint]).max(axis=0).tolist()
    for s, skin, _ in skins._skins(ctx):
        acc = ctx.ref(skin.get("inverseBindMatrices"), "accessors")
        m = ctx.read(acc) if acc is not None else None
        joints = ctx.skin_joints(s)
        if m is None or len(m) < len(joints):
            continue
        out["SK304 IBM shear"] += shear_of(m).tolist()
        ks = [k for k, jn in enumerate(joints) if jn is not None]
        w = world[[sub.flat[joints[k]] for k in ks]]
        best = None
        size = skinning.bind_scale(w, m[ks])
        for ref in bind_spaces(ctx.reader, s):
            d = np.linalg.inv(ref) @ w @ m[ks]
            dt, _, lin = skinning.mismatch(d)
            cand = (float((dt / size).max()), float(lin.max()))
            best = cand if best is None or sum(cand) < sum(best) else best
        out["SK305 bind offset / size"].append(best[0])
        out["SK305 basis difference"].append(best[1])
    return out


# ------------------------------------------------------------------ 3. motion
def motion_measures(path: Path) -> dict[str, list[float]]:
    """Per channel: the largest deviation of its keys from the rest value, in ``moved``'s units."""
    from skelcli.model.animation import _angle, _ratio
    from skelcli.model.loader import Asset
    from skelcli.model.transforms import unit_quaternions

    out: dict[str, list[float]] = {
        "translation / extent": [],
        "rotation (rad)": [],
        "|scale ratio - 1|": [],
    }
    try:
        asset = Asset(Document(str(path)))
        clips = asset.clips
        sks = asset.skeletons() or [asset.scene_hierarchy()]
    except Exception:
        return out
    extent = {}
    for sk in sks:
        e = sk.extent()
        for n in sk.nodes.tolist():
            extent[n] = min(extent.get(n, np.inf), e if e > 0 else 1.0)
    rest = asset.rest
    for clip in clips:
        for ch in clip.channels:
            s = clip.track(ch, strict=False)
            if s is None or ch.node not in extent:
                continue
            keys = s.values[1::3] if s.interpolation == "CUBICSPLINE" else s.values
            if ch.path == "translation":
                out["translation / extent"].append(
                    float(np.linalg.norm(keys - rest.t[ch.node], axis=-1).max()) / extent[ch.node]
                )
            elif ch.path == "rotation":
                out["rotation (rad)"].append(
                    float(_angle(unit_quaternions(keys), unit_quaternions(rest.r[ch.node])).max())
                )
            else:
                out["|scale ratio - 1|"].append(float(_ratio(keys, rest.s[ch.node]).max()))
    return out


def show_motion(values: dict[str, list[float]], threshold: float = 1e-4) -> None:
    print("\n3. how far the clips' keys move each path from its rest value")
    edges = [0, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, np.inf]
    print(
        f"  {'measure':<22} {'n':>5} {'noise max':>10} {'motion min':>10}   per decade from 0, 1e-7 .. 1e-2"
    )
    for k, v in values.items():
        a = np.asarray(v)
        lo, hi = a[a <= threshold], a[a > threshold]
        hist = " ".join(f"{c:>4}" for c in np.histogram(a, edges)[0])
        print(
            f"  {k:<22} {len(a):>5} {lo.max() if len(lo) else 0:>10.2e} {hi.min() if len(hi) else np.inf:>10.2e}   {hist}"
        )


def show(title: str, values: dict[str, list[float]]) -> None:
    print(f"\n{title}")
    print(f"  {'measure':<30} {'n':>6} {'median':>9} {'p99':>9} {'max':>9}  {'intent (>1e-2)':>14}")
    for k, v in values.items():
        a = np.asarray([x for x in v if np.isfinite(x)])
        noise = a[a <= INTENT]
        if not len(noise):
            print(f"  {k:<30} {0:>6} {'-':>9} {'-':>9} {'-':>9}  {int((a > INTENT).sum()):>14}")
            continue
        print(
            f"  {k:<30} {len(noise):>6} {np.median(noise):>9.2e} {np.percentile(noise, 99):>9.2e} "
            f"{noise.max():>9.2e}  {int((a > INTENT).sum()):>14}"
        )


def files(dirs: list[str]) -> list[Path]:
    out = []
    for d in dirs:
        p = Path(d)
        out += sorted(p.rglob("*.gltf")) + sorted(p.rglob("*.glb")) if p.is_dir() else [p]
    return out


def main(argv: list[str]) -> None:
    dirs = argv or [
        str(ROOT.parent / "shared" / "corpus" / "models"),
        str(ROOT.parent / "shared" / "corpus" / "production"),
    ]
    paths = files([d for d in dirs if Path(d).exists()])
    chains: dict[str, list[float]] = {}
    measures: dict[str, list[float]] = {}
    motion: dict[str, list[float]] = {}
    for p in paths:
        for k, v in motion_measures(p).items():
            motion.setdefault(k, []).extend(v)
        ctx = Ctx(Document(str(p)), Options())
        for c in deepest_chains(ctx):
            for k, v in chain_deviation(c).items():
                chains.setdefault(k, []).append(v)
        for k, v in rule_measures(ctx).items():
            measures.setdefault(k, []).extend(v)
    gen: dict[str, list[float]] = {}
    for c in generated_chains():
        for k, v in chain_deviation(c).items():
            gen.setdefault(k, []).append(v)
    print(f"{len(paths)} files: {', '.join(dirs)}")
    show("1a. float32 composition down the deepest chains of the files (vs float64)", chains)
    show("1b. float32 composition down 200 generated chains, depth 8..64", gen)
    show("2. what the rules measure on the clean files", measures)
    show_motion(motion)


if __name__ == "__main__":
    main(sys.argv[1:])
