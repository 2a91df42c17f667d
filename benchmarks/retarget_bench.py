"""Retargeting a 53-bone, 10,000-frame VRMA clip onto a VRM vs FK over that clip (issue 19);
with ``--mixamo``, a 1,000-frame clip of a 65-joint Mixamo-named rig onto another 65-joint rig
(an A-posed copy facing -Z: the retarget pose corrects both) vs ``skelcli fk --fps`` export of
the same clip (issue 24).

    python benchmarks/retarget_bench.py [--repeat 5] [--frames 10000]
    python benchmarks/retarget_bench.py --mixamo [--repeat 5] [--frames 1000]

Both timed in-process, interleaved, median of --repeat runs: ``run_retarget`` (read both files,
sample every source track, normalize, fold, denormalize) plus writing OUT with the editor, vs
``Skeleton.world`` of OUT's new clip at its 10,000 key times (sampling + FK of 58 nodes). The
input VRMA is generated here (every bone animated, random rotations) into a temporary folder."""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from gltfgen import Buffer, glb  # noqa: E402  (the one glTF writer of tests, fixtures and benchmarks)

import skelcli  # noqa: E402
from skelcli.commands.retarget.solve import run_retarget  # noqa: E402
from skelcli.commands.retarget.write import append_animations  # noqa: E402
from skelcli.model.humanoid.bones import BONE_NAMES, ancestor_bone  # noqa: E402
from skelcli.model.humanoid.resolve import humanoid  # noqa: E402

VRM = ROOT / "fixtures" / "vrm" / "VRMC_materials_mtoon_UV_Animation_Test.vrm"


def make_vrma(path: Path, frames: int) -> int:
    rng = np.random.default_rng(0)
    asset = skelcli.load(VRM)
    nodes_of = humanoid(asset).nodes
    bones = [b for b in BONE_NAMES if b in nodes_of]
    idx = {b: i for i, b in enumerate(bones)}
    pos = {b: asset.node_world(nodes_of[b])[0, :3, 3] for b in bones}
    nodes, buf = [], Buffer()

    def accessor(a, atype, bounds=False):
        return buf.accessor(np.asarray(a, np.float32), atype, bounds=bounds)

    for b in bones:
        p = ancestor_bone(b, idx)
        nodes.append({"name": b, "translation": (pos[b] - (pos[p] if p else 0)).tolist()})
        if p:
            nodes[idx[p]].setdefault("children", []).append(idx[b])
    t = accessor(np.arange(frames) / 60.0, "SCALAR", True)
    samplers, channels = [], []
    for b in bones:
        q = rng.normal(size=(frames, 4)) * [0.3, 0.3, 0.3, 1.0]
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        samplers.append({"input": t, "output": accessor(q, "VEC4")})
        channels.append(
            {"sampler": len(samplers) - 1, "target": {"node": idx[b], "path": "rotation"}}
        )
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [idx["hips"]]}],
        "nodes": nodes,
        "animations": [{"name": "bench", "channels": channels, "samplers": samplers}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [buf.buffer(None)],
        "extensionsUsed": ["VRMC_vrm_animation"],
        "extensions": {
            "VRMC_vrm_animation": {
                "specVersion": "1.0",
                "humanoid": {"humanBones": {b: {"node": i} for b, i in idx.items()}},
            }
        },
    }
    path.write_bytes(glb(doc, bytes(buf.data)))
    return len(bones)


_MIXAMO_ARM = ["Shoulder", "Arm", "ForeArm", "Hand"]
_MIXAMO_FINGERS = {
    "Thumb": ("ThumbMetacarpal", "ThumbProximal", "ThumbDistal"),
    "Index": ("IndexProximal", "IndexIntermediate", "IndexDistal"),
    "Middle": ("MiddleProximal", "MiddleIntermediate", "MiddleDistal"),
    "Ring": ("RingProximal", "RingIntermediate", "RingDistal"),
    "Pinky": ("LittleProximal", "LittleIntermediate", "LittleDistal"),
}


def mixamo_rig(
    frames: int, turn: bool = False, a_pose: bool = False
) -> tuple[list[dict], dict, list]:
    """The Mixamo auto-rigger's 65 joints (mixamorig: names, finger and toe ends included) placed
    at the sample VRM's joint positions; a random clip of ``frames`` keys on every joint but the
    ends. ``turn``: facing -Z; ``a_pose``: the upper arms 40° down (positions only, bound there)."""
    asset = skelcli.load(VRM)
    h = humanoid(asset).nodes
    pos = {b: asset.node_world(n)[0, :3, 3] for b, n in h.items()}
    pos.setdefault("upperChest", 0.5 * (pos["chest"] + pos["neck"]))
    joints: list[tuple[str, str | None, np.ndarray]] = []

    def add(name, parent, p):
        joints.append((f"mixamorig:{name}", f"mixamorig:{parent}" if parent else None, p))

    add("Hips", None, pos["hips"])
    for name, parent, b in (
        ("Spine", "Hips", "spine"),
        ("Spine1", "Spine", "chest"),
        ("Spine2", "Spine1", "upperChest"),
        ("Neck", "Spine2", "neck"),
        ("Head", "Neck", "head"),
    ):
        add(name, parent, pos[b])
    add("HeadTop_End", "Head", pos["head"] + [0, 0.2, 0])
    for side, s in (("Left", "left"), ("Right", "right")):
        vrm = [s + "Shoulder", s + "UpperArm", s + "LowerArm", s + "Hand"]
        parent = "Spine2"
        for name, b in zip(_MIXAMO_ARM, vrm):
            add(side + name, parent, pos[b])
            parent = side + name
        for f, bones in _MIXAMO_FINGERS.items():
            parent = side + "Hand"
            for k, b in enumerate(bones, 1):
                add(f"{side}Hand{f}{k}", parent, pos[s + b])
                parent = f"{side}Hand{f}{k}"
            tip = pos[s + bones[-1]] * 2 - pos[s + bones[-2]]
            add(f"{side}Hand{f}4", parent, tip)
        parent = "Hips"
        for name, b in zip(
            ["UpLeg", "Leg", "Foot", "ToeBase"], ["UpperLeg", "LowerLeg", "Foot", "Toes"]
        ):
            add(side + name, parent, pos[s + b])
            parent = side + name
        add(side + "Toe_End", parent, pos[s + "Toes"] + [0, 0, 0.05])
    world = {n: p.copy() for n, _, p in joints}
    if a_pose:  # turn each arm's chain 40° down about the shoulder joint
        for side, sign in (("Left", -1.0), ("Right", 1.0)):
            piv = world[f"mixamorig:{side}Arm"].copy()
            c, sn = np.cos(np.radians(40) * sign), np.sin(np.radians(40) * sign)
            for n, _, _ in joints:
                if n.startswith(f"mixamorig:{side}") and not n.endswith(
                    ("Shoulder", "UpLeg", "Leg", "Foot", "ToeBase", "Toe_End")
                ):
                    d = world[n] - piv
                    world[n] = piv + np.array([c * d[0] - sn * d[1], sn * d[0] + c * d[1], d[2]])
    if turn:
        for n in world:
            world[n] = world[n] * [-1, 1, -1]
    idx = {n: i for i, (n, _, _) in enumerate(joints)}
    nodes = []
    for n, parent, _ in joints:
        off = world[n] - (world[parent] if parent else 0)
        nodes.append({"name": n, "translation": [float(v) for v in off]})
        if parent:
            nodes[idx[parent]].setdefault("children", []).append(idx[n])
    rng = np.random.default_rng(1)
    rot = rng.normal(size=(frames, len(joints), 4)) * [0.15, 0.15, 0.15, 1.0]
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    return nodes, idx, [rot]


def write_mixamo(path: Path, frames: int, turn=False, a_pose=False) -> None:
    nodes, idx, (rot,) = mixamo_rig(frames, turn, a_pose)
    buf = Buffer()
    t = (
        buf.accessor(np.arange(frames, dtype=np.float32) / 30.0, "SCALAR", bounds=True)
        if frames
        else 0
    )
    samplers, channels = [], []
    for i, nd in enumerate(nodes):
        if not frames or nd["name"].endswith(("_End", "4")):
            continue
        samplers.append({"input": t, "output": buf.accessor(rot[:, i].astype(np.float32), "VEC4")})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": i, "path": "rotation"}})
    n = len(nodes)
    world = np.tile(np.eye(4), (n, 1, 1))
    parent = {c: i for i, nd in enumerate(nodes) for c in nd.get("children", [])}
    for i, nd in enumerate(nodes):
        world[i, :3, 3] = np.array(nd["translation"]) + (
            world[parent[i], :3, 3] if i in parent else 0
        )
    ibm = np.linalg.inv(world).transpose(0, 2, 1).reshape(n, 16).astype(np.float32)
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [idx["mixamorig:Hips"]]}],
        "nodes": nodes,
        "skins": [{"joints": list(range(n)), "inverseBindMatrices": buf.accessor(ibm, "MAT4")}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [buf.buffer(None)],
    }
    if frames:
        doc["animations"] = [{"name": "bench", "channels": channels, "samplers": samplers}]
    path.write_bytes(glb(doc, bytes(buf.data)))


def mixamo(a) -> None:
    from click.testing import CliRunner

    from skelcli.cli import cli

    with tempfile.TemporaryDirectory() as tmp:
        src, tgt = Path(tmp) / "mixamo.glb", Path(tmp) / "apose.glb"
        write_mixamo(src, a.frames)
        write_mixamo(tgt, 0, turn=True, a_pose=True)
        out, npy = Path(tmp) / "out.glb", Path(tmp) / "fk.npy"
        runner = CliRunner()

        def retarget():
            r = runner.invoke(cli, ["retarget", str(src), str(tgt), "-o", str(out)])
            assert r.exit_code == 0, r.output

        def fk():
            r = runner.invoke(
                cli, ["fk", str(src), "-a", "0", "--fps", "30", "-f", "npy", "-o", str(npy)]
            )
            assert r.exit_code == 0, r.output

        retarget()
        fk()
        rt, ft, rc, fc = [], [], [], []
        for _ in range(a.repeat):
            for run, wall, cpu in ((retarget, rt, rc), (fk, ft, fc)):
                s, c = time.perf_counter(), time.process_time()
                run()
                wall.append(time.perf_counter() - s)
                cpu.append(time.process_time() - c)
        m = statistics.median
        r, f = m(rt), m(ft)
        print(
            f"retarget 65-joint Mixamo rig x {a.frames:,} frames onto a 65-joint A-posed rig "
            f"facing -Z (written): {r * 1e3:.0f} ms (CPU {m(rc) * 1e3:.0f} ms)"
        )
        print(
            f"skelcli fk --fps 30 -f npy of the same clip (65 joints x {a.frames:,} frames): "
            f"{f * 1e3:.0f} ms (CPU {m(fc) * 1e3:.0f} ms)"
        )
        print(f"ratio retarget / fk --fps: {r / f:.2f} (CPU {m(rc) / m(fc):.2f})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--frames", type=int, default=None)
    ap.add_argument("--mixamo", action="store_true", help="issue 24's Mixamo-rig measure")
    a = ap.parse_args()
    if a.mixamo:
        a.frames = a.frames or 1000
        return mixamo(a)
    a.frames = a.frames or 10_000
    with tempfile.TemporaryDirectory() as tmp:
        vrma, out = Path(tmp) / "bench.vrma", Path(tmp) / "out.vrm"
        nb = make_vrma(vrma, a.frames)

        def retarget():
            job = run_retarget(str(vrma), str(VRM))
            data, _, _ = append_animations(job, str(out))
            out.write_bytes(data)

        retarget()
        asset = skelcli.load(out)
        sk = asset.scene_hierarchy()
        clip = asset.clips[-1]
        times = clip.track(clip.channels[0]).times

        def fk():
            skelcli.load(out).scene_hierarchy().world(times, skelcli.load(out).clips[-1])

        rt, ft = [], []
        fk()
        for _ in range(a.repeat):
            s = time.perf_counter()
            retarget()
            rt.append(time.perf_counter() - s)
            s = time.perf_counter()
            fk()
            ft.append(time.perf_counter() - s)
        r, f = statistics.median(rt), statistics.median(ft)
        print(f"retarget {nb} bones x {a.frames:,} frames (VRMA -> VRM, written): {r * 1e3:.0f} ms")
        print(
            f"FK of the result ({len(sk)} nodes x {len(times):,} times, sampling included): {f * 1e3:.0f} ms"
        )
        print(f"ratio retarget / FK: {r / f:.2f}")


if __name__ == "__main__":
    main()
