"""Humanoid rules (SK7xx): the map, the parent table, scales, the T-pose, left/right symmetry.

Run on every file whose JSON carries a humanoid map (VRMC_vrm, VRM, VRMC_vrm_animation) and,
with ``check --humanoid`` / ``--map``, on any rig (automatic map). The T-pose rules
(SK720-SK725) are VRM's avatar requirements (tpose.md): they run where the file is a VRM
avatar (VRMC_vrm or VRM); a game rig or a clip has no T-pose to keep. Every finding points at
the bone's entry in the file's map, else at the bone's node.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ...errors import SkelcliError
from ...model.humanoid import tpose, vrm
from ...model.humanoid.bones import BONE_NAMES, REQUIRED, ancestor_bone
from .context import Ctx

PROBLEM_CODES = {
    vrm.UNKNOWN_BONE: "SK701",
    vrm.BAD_NODE: "SK702",
    vrm.DUPLICATE_BONE: "SK703",
    vrm.SHARED_NODE: "SK704",
    vrm.BAD_TYPE: "SK705",
    vrm.MISSING_HUMANOID: "SK705",
    vrm.UNDECLARED: "SK710",
    vrm.IGNORED_SOURCE: "SK711",
    tpose.MISSING_REQUIRED: "SK706",
    tpose.NOT_DESCENDANT: "SK707",
    tpose.CYCLE: "SK707",
    tpose.MISSING_PARENT: "SK708",
}

# measure name -> rule; the limits are the registry's (tpose.py's defaults, tested equal), so a
# per-rule threshold in the configuration (`thresholds = {SK724 = 45}` accepts an A-pose) or
# --tolerance replaces them
TPOSE = {
    "facing": "SK720",
    "leg-tilt": "SK722",
    "torso-tilt": "SK723",
    "arm-tilt": "SK724",
    "palm-tilt": "SK725",
}
_NEXT = {
    "UpperLeg": "LowerLeg",
    "LowerLeg": "Foot",
    "UpperArm": "LowerArm",
    "LowerArm": "Hand",
    "Foot": "Toes",
    "Shoulder": "UpperArm",
}
# Left/right reach of a limb: modellers place joints by hand (the Quaternius robot's elbows sit
# 14 % apart) but a limb reaching 5 % (SK730's limit) further than its twin is a defect (a leg
# 5 cm longer).
LIMBS = (("UpperLeg", "LowerLeg", "Foot"), ("Shoulder", "UpperArm", "LowerArm", "Hand"))
_TORSO = ("hips", "spine", "chest", "upperChest", "neck", "head")


def check_humanoid(ctx: Ctx) -> None:
    own = vrm.read_map(ctx.json)
    if own is None and not ctx.opts.humanoid and ctx.opts.map_file is None:
        return
    if own is not None:
        _map_problems(ctx, own)
    try:
        h = _resolve(ctx, own)
    except SkelcliError:
        return  # the reader's own findings say why the rig cannot be read
    if h is None:
        return
    names = ctx.graph.names
    pointers = {b: h.pointers.get(b) or f"/nodes/{v.node}" for b, v in h.bones.items()}
    bones = h.nodes
    automatic = h.source in ("auto",) or (h.source == "map" and own is None)
    root = f"/extensions/{own.source}/humanoid/humanBones" if own is not None else ""
    parent_of = [int(p) for p in ctx.graph.parent]
    for p in tpose.check_hierarchy(bones, parent_of, pointers, root):
        if p.kind == tpose.MISSING_REQUIRED:
            continue  # below: one finding per bone, or one info for an automatic map
        if p.kind == vrm.SHARED_NODE and own is not None and h.source == own.source:
            continue  # read_map reported it at the entry already
        _problem(ctx, p, names)
    missing = [b for b in BONE_NAMES if b in REQUIRED and b not in bones]
    if missing and automatic:
        ctx.add(
            "SK706",
            "",
            severity="info",
            bones=_bones(missing),
            why=" by the automatic map (the rig is not a complete VRM humanoid)",
        )
    elif missing:  # one broken map, one finding: every missing bone named in it
        ctx.add("SK706", root, bones=_bones(missing), why="")
    _scales(ctx, bones, pointers)
    _pose(
        ctx,
        bones,
        pointers,
        avatar=own.source if own is not None and own.source != "VRMC_vrm_animation" else None,
    )


def _bones(names: list[str]) -> str:
    return f"bone {names[0]} is" if len(names) == 1 else f"bones {', '.join(names)} are"


def _resolve(ctx: Ctx, own):
    from ...model.humanoid.resolve import humanoid
    from ...model.loader import Asset

    return humanoid(Asset(ctx.doc), map_file=ctx.opts.map_file, auto=own is None)


def _map_problems(ctx: Ctx, own: vrm.HumanoidMap) -> None:
    for p in own.problems:
        _problem(ctx, p, ctx.graph.names, version="0.x" if own.source == "VRM" else "1.0")


def _problem(ctx: Ctx, p: vrm.Problem, names, version: str = "1.0") -> None:
    code = PROBLEM_CODES[p.kind]
    f = dict(p.params)
    if code == "SK701":
        f["version"] = version
        f["hint"] = f" (VRM 1.0 name: {f['hint']})" if f.get("hint") else ""
    elif code == "SK702":
        f.setdefault("bone", p.pointer.rsplit("/", 2)[-2] if p.pointer.endswith("/node") else "?")
        f["last"] = max(0, int(f.get("count", 0)) - 1)
    elif code == "SK705" and p.kind == vrm.MISSING_HUMANOID:
        f = {"expected": f"a humanoid object in {p.params.get('extension')}", "found": "none"}
    elif code == "SK707" and p.kind == tpose.CYCLE:
        f = {"bone": f["bone"], "node": f["node"], "parent": "(node loop)", "parent_node": "-"}
    ctx.add(code, p.pointer, **f)


def _scales(ctx: Ctx, bones: dict[str, int], pointers: dict[str, str]) -> None:
    s = ctx.rest.s
    for b, n in bones.items():
        if 0 <= n < len(s) and not (s[n] > 0).all():
            ctx.add(
                "SK709",
                pointers[b],
                bone=b,
                node=ctx.label(n),
                scale="[" + ", ".join(f"{x:.6g}" for x in s[n]) + "]",
            )


def _worlds(ctx: Ctx, nodes: list[int]) -> tuple[dict[int, int], np.ndarray]:
    from ...model.fk import solve_fk
    from ...model.hierarchy import ancestor_hierarchy

    h = ancestor_hierarchy(ctx.graph, np.array(nodes, dtype=np.int64), joints=set())
    world = solve_fk(h.parents, ctx.rest.local_unit[h.nodes])
    return {int(n): k for k, n in enumerate(h.nodes)}, world


def _pose(ctx: Ctx, bones: dict[str, int], pointers: dict[str, str], avatar: str | None) -> None:
    if not bones:
        return
    flat, world = _worlds(ctx, list(bones.values()))
    idx = {b: flat[n] for b, n in bones.items() if n in flat}
    if not np.isfinite(world).all():
        return  # SK210 names the node
    pos = {b: world[k, :3, 3] for b, k in idx.items()}
    height = tpose.body_height(idx, world)
    if height <= tpose.POSITION_EPS:
        return
    version = "0.x" if avatar == "VRM" else "1.0"
    found = _tpose_findings(ctx, idx, world, pos, height, version, avatar)
    for f in _fold_rotation(ctx, idx, world, height, version, avatar, found):
        ctx.add_sized(f[0], pointers[f[1]], f[2], height, bone=f[1], **f[3])
    for limb in LIMBS:
        r = _reach(pos, limb)
        if r is not None and abs(math.log(r[0] / r[1])) > math.log1p(ctx.limit("SK730")):
            k = 0 if r[0] > r[1] else 1
            bone = r[2][k]
            ctx.add_sized(
                "SK730",
                pointers[bone],
                abs(r[0] - r[1]),
                height,
                bone=bone,
                end=r[3][k],
                root=r[4],
                ratio=r[k] / r[1 - k],
                twin=r[2][1 - k],
            )


Pending = tuple[str, str, float, dict]  # (code, bone, displacement, message fields)


def _tpose_findings(ctx: Ctx, idx, world, pos, height, version, avatar) -> list[Pending]:
    """The T-pose and mirror findings of one rest pose (SK720-SK725, SK731), not yet added."""
    out: list[Pending] = []
    for m in tpose.measure_all(idx, world, version):
        if m.name in TPOSE and avatar is not None:
            code = TPOSE[m.name]
            if m.value > ctx.limit(code):
                disp = 2.0 * _length(pos, m) * math.sin(math.radians(m.value) / 2.0)
                fields: dict[str, object] = {"angle": m.value, "more": ""}
                if code == "SK720":
                    fields["axis"] = "−Z (VRM 0.x)" if version == "0.x" else "+Z"
                out.append((code, m.bone, disp, fields))
        elif m.name == "ground-offset" and avatar is not None and abs(m.value) > ctx.limit("SK721"):
            out.append(
                ("SK721", m.bone, abs(m.value) * height, {"y": m.value * height, "more": ""})
            )
        elif (
            m.name == "mirror-side"
            and m.value < -ctx.limit("SK731")
            and (avatar is not None or ("leftToes" in pos and "rightToes" in pos))
        ):
            # the body's left needs a facing: the VRM version's, else where the toes point
            out.append(("SK731", m.bone, -m.value * height, {}))
    return out


def _fold_rotation(ctx: Ctx, idx, world, height, version, avatar, found) -> list[Pending]:
    """One root cause, said once: when turning the whole skeleton upright and to the expected
    facing (one rotation, from hips→head and the thighs) clears two or more T-pose findings,
    they are one finding — the torso's or the facing's, naming the rotation and what it explains."""
    rot = _body_rotation(idx, world, version)
    if rot is None or len(found) < 2:
        return found
    explained: list[Pending] = []
    # about the world origin (an armature object turned) or about the hips (the root bone)
    for pivot in (np.zeros(3), world[idx["hips"], :3, 3]):
        r4 = np.eye(4)
        r4[:3, :3], r4[:3, 3] = rot, pivot - rot @ pivot
        turned = r4 @ world
        pos = {b: turned[k, :3, 3] for b, k in idx.items()}
        left = {
            (f[0], f[1]) for f in _tpose_findings(ctx, idx, turned, pos, height, version, avatar)
        }
        these = [f for f in found if f[0] != "SK731" and (f[0], f[1]) not in left]
        if len(these) > len(explained):
            explained = these
    if len(explained) < 2:
        return found
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(rot) - 1.0) / 2.0))))
    order = {"SK723": 0, "SK720": 1}
    # the torso's lowest segment carries it (the rotation is the whole body's), else the facing
    root = min(
        explained,
        key=lambda f: (order.get(f[0], 2), _TORSO.index(f[1]) if f[1] in _TORSO else 0, -f[2]),
    )
    rest = [f for f in explained if f is not root]
    counts: dict[str, int] = {}
    for f in rest:
        counts[f[0]] = counts.get(f[0], 0) + 1
    what = ", ".join(f"{c} ×{n}" if n > 1 else c for c, n in sorted(counts.items()))
    fields = dict(root[3])
    fields["more"] = (
        f"; the whole skeleton is turned {angle:.3g}° from upright and facing "
        f"{'−Z' if version == '0.x' else '+Z'} (hips → head, across the thighs): that one rotation "
        f"also explains {len(rest)} more T-pose finding{'s' if len(rest) > 1 else ''} ({what})"
    )
    return [(root[0], root[1], max(f[2] for f in explained), fields)] + [
        f for f in found if f not in explained
    ]


def _body_rotation(idx, world, version) -> np.ndarray | None:
    """The rotation taking the body's frame (up: hips→head; across: left→right thigh) to the
    T-pose's (+Y up, facing ±Z); None when the bones do not span a frame."""
    need = ("hips", "head", "leftUpperLeg", "rightUpperLeg")
    if not all(b in idx for b in need):
        return None
    p = {b: world[idx[b], :3, 3] for b in need}
    up, across = p["head"] - p["hips"], p["rightUpperLeg"] - p["leftUpperLeg"]
    fwd = np.cross(up, across)
    nu, nf = float(np.linalg.norm(up)), float(np.linalg.norm(fwd))
    if nu <= tpose.POSITION_EPS or nf <= tpose.POSITION_EPS**2:
        return None
    u, f = up / nu, fwd / nf
    measured = np.stack([np.cross(u, f), u, f])  # rows: side, up, forward
    z = -1.0 if version == "0.x" else 1.0
    target = np.array([[z, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, z]])  # side = up × forward
    return target.T @ measured


def _reach(pos: dict[str, np.ndarray], limb: tuple[str, ...]):
    """(left reach, right reach, first bones, end bones, root bone): the distance from the trunk
    bone a limb hangs from to the limb's last bone mapped on both sides (None: not measurable)."""
    parts = [p for p in limb if "left" + p in pos and "right" + p in pos]
    if len(parts) < 2:
        return None
    root = ancestor_bone("left" + parts[0], pos)
    if root is None or ancestor_bone("right" + parts[0], pos) != root:
        return None
    end = parts[-1]
    d = [float(np.linalg.norm(pos[s + end] - pos[root])) for s in ("left", "right")]
    if min(d) <= tpose.POSITION_EPS:
        return None
    return d[0], d[1], ("left" + parts[0], "right" + parts[0]), ("left" + end, "right" + end), root


def _length(pos: dict[str, np.ndarray], m: tpose.Measure, limb: bool = False) -> float:
    """Length of the segment (or whole limb) a measure was taken on."""
    b = m.bone
    chain: list[str]
    if m.name == "facing":
        chain = [x for x in ("hips", "head") if x in pos]
    elif b in _TORSO:
        later = [x for x in _TORSO[_TORSO.index(b) + 1 :] if x in pos]
        chain = [b, *later[:1]]
    else:
        side, _part = ("left", b[4:]) if b.startswith("left") else ("right", b[5:])
        chain = [b]
        while chain[-1][len(side) :] in _NEXT and (limb or len(chain) < 2):
            nxt = side + _NEXT[chain[-1][len(side) :]]
            if nxt not in pos or (limb and nxt.endswith("Toes")):
                break
            chain.append(nxt)
        if m.name == "palm-tilt":
            bases = [side + f + "Proximal" for f in ("Index", "Middle", "Ring", "Little")]
            chain = [b, *[x for x in bases if x in pos][:1]]
    return sum(float(np.linalg.norm(pos[y] - pos[x])) for x, y in itertools.pairwise(chain))


FAMILIES = (("humanoid", check_humanoid),)
