"""``skelcli diff``: are two skeletons compatible (can clips and skins of A drive B)?

Joints are matched by name. The report lists topology differences (a node with another
parent, nodes only in one file), rest-pose deltas per joint (translation distance, rotation
angle, scale ratio), bind-pose (IBM) deltas, and A's animation channels whose target is
missing in B; ``diff_report`` returns a :class:`DiffReport`, the renderers format it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..model.loader import Asset, Skeleton

DEFAULT_TOLERANCE = 1e-4
VERDICTS = ("identical", "same topology, different rest pose", "incompatible")


@dataclass
class Delta:
    """How far one transform is from another: translation distance, angle (degrees), scale ratio."""

    translation: float
    angle: float
    scale: float  # the largest |sB/sA - 1|, as a ratio sB/sA

    def json(self) -> dict:
        return {"translation": self.translation, "angle_deg": self.angle, "scale_ratio": self.scale}


@dataclass
class JointDiff:
    name: str
    depth: int
    parent_a: str | None = None  # parent name (None: a root)
    parent_b: str | None = None
    in_a: bool = True
    in_b: bool = True
    joint_a: bool = False
    joint_b: bool = False
    renamed: str | None = None  # its name in B, where only the name differs
    leaf: bool = (
        True  # no children (a node only in one file matters when it is a joint or has children)
    )
    rest: Delta | None = None  # only where beyond the tolerance
    bind: Delta | None = None

    @property
    def marks(self) -> list[str]:
        out = []
        if not self.in_b:
            out.append("missing in B")
        elif not self.in_a:
            out.append("only in B")
        else:
            if self.renamed is not None:
                out.append(f"renamed {self.renamed!r} in B")
            if self.parent_a != self.parent_b:
                out.append(f"parent {_q(self.parent_a)} in A, {_q(self.parent_b)} in B")
            if self.joint_a != self.joint_b:
                out.append(f"a joint in {'A' if self.joint_a else 'B'} only")
        if self.rest is not None:
            out.append("rest " + _delta(self.rest))
        if self.bind is not None:
            out.append("bind " + _delta(self.bind))
        return out

    @property
    def topology_changed(self) -> bool:
        if not (self.in_a and self.in_b):  # a plain leaf (a mesh holder) changes no clip or skin
            return self.joint_a or self.joint_b or not self.leaf
        return (
            self.renamed is not None
            or self.parent_a != self.parent_b
            or self.joint_a != self.joint_b
        )

    @property
    def differs(self) -> bool:
        return self.topology_changed or self.rest is not None or self.bind is not None


@dataclass
class DiffReport:
    a: str
    b: str
    title_a: str
    title_b: str
    tolerance: float
    joints: list[JointDiff] = field(default_factory=list)  # A's tree order, then B-only nodes
    names: list[str] = field(default_factory=list)  # unnamed / duplicated names (either file)
    animations: list[dict] = field(default_factory=list)  # A's clips with channels B cannot take
    bind_space: Delta | None = None  # B binds meshes in another space (the same for every joint)
    humanoid: dict | None = (
        None  # matched through humanoid maps: {"a", "b" (sources), "only_a", "only_b"}
    )

    @property
    def verdict(self) -> str:
        if self.animations or any(j.topology_changed for j in self.joints):
            return VERDICTS[2]
        if any(j.rest is not None or j.bind is not None for j in self.joints):
            return VERDICTS[1]
        return VERDICTS[0]


def _q(name: str | None) -> str:
    return "(root)" if name is None else repr(name)


def _delta(d: Delta) -> str:
    return f"Δt {d.translation:.4g}, {d.angle:.3g}°, scale ×{d.scale:.4g}"


# ------------------------------------------------------------------ measures
def delta(ma: np.ndarray, mb: np.ndarray) -> Delta:
    """Delta between two affine transforms (…, 4, 4), as TRS would see them."""
    from ..model.transforms import decompose

    ta, ra, sa = decompose(ma)
    tb, rb, sb = decompose(mb)
    dot = abs(float(np.dot(ra, rb)))
    angle = float(np.degrees(2 * np.arccos(min(1.0, dot))))
    with np.errstate(all="ignore"):
        ratio = np.where(sa != 0, sb / np.where(sa != 0, sa, 1.0), np.inf)
    k = int(np.argmax(np.abs(ratio - 1.0)))
    return Delta(float(np.linalg.norm(ta - tb)), angle, float(ratio[k]))


def _beyond(d: Delta, tol: float, size: float) -> bool:
    return d.translation > tol * size or np.radians(d.angle) > tol * 10 or abs(d.scale - 1.0) > tol


# ------------------------------------------------------------------ the report
def _pick(asset: Asset, skin) -> Skeleton:
    if skin is not None:
        return asset.skeleton(skin)
    return asset.skeleton(0) if asset.nskins else asset.scene_hierarchy()


def _title(asset: Asset, sk: Skeleton) -> str:
    from ..output.names import hierarchy_title

    return f"{asset.path}: {hierarchy_title(sk.hierarchy)}"


def _counts(sk: Skeleton) -> dict[str, int]:
    count: dict[str, int] = {}
    for name in sk.hierarchy.names:
        count[name] = count.get(name, 0) + 1
    return count


def _keys(sk: Skeleton, label: str, shared: set[str]) -> tuple[list, list[str]]:
    """A matching key per node — its name where named and unique in both files (``shared``: the
    names used twice in either), else its path (the parent's key and its place among its
    siblings) — and the naming problems (unnamed, duplicated)."""
    h = sk.hierarchy
    count = _counts(sk)
    problems = []
    for i, name in enumerate(h.names):
        if not name:
            problems.append(f"{label}: node {int(h.nodes[i])} has no name (matched by position)")
        elif count[name] > 1:
            problems.append(
                f"{label}: node {int(h.nodes[i])} shares the name {name!r} (matched by position)"
            )
    keys: list = [None] * len(h)
    kids = h.children()
    roots = [int(r) for r in h.roots.tolist()]
    stack = [(roots, ())]
    while stack:
        sibs, pkey = stack.pop()
        for k, i in enumerate(sibs):
            name = h.names[i]
            keys[i] = name if name and name not in shared else (pkey, k)
            stack.append((kids[i], keys[i]))
    return keys, problems


def _binds(sk: Skeleton) -> dict[int, np.ndarray]:
    """{flat index: bind world = IBM^-1} of a skin's joints (empty for the scene)."""
    if sk.hierarchy.kind != "skin":
        return {}
    ibm = sk.inverse_bind_matrices()
    out = {}
    for j, m in zip(sk.skin_joints(), ibm):
        f = sk.hierarchy.flat_index(j)
        if (
            f is not None
            and abs(np.linalg.det(m[:3, :3]))
            > 1e-12 * max(float(np.abs(m[:3, :3]).max()), 1e-300) ** 3
        ):
            out[f] = np.linalg.inv(m)  # a singular IBM (check's SK303) has no bind pose to compare
    return out


def diff_report(
    a: Asset, b: Asset, skin=None, tolerance: float = DEFAULT_TOLERANCE, humanoid: bool = False
) -> DiffReport:
    """Compare the skeleton of ``skin`` (default skin 0, or the scene) in two assets; through their
    humanoid maps when both carry one, or with ``humanoid`` (automatic maps where they have none)."""
    from ..model.humanoid.resolve import humanoid as resolve

    with np.errstate(all="ignore"):  # huge or NaN transforms compare as they are (never beyond)
        maps = [resolve(x, skin=skin) for x in (a, b)]
        if humanoid or None not in maps:
            maps = [m or resolve(x, skin=skin, auto=True) for m, x in zip(maps, (a, b))]
            return _humanoid_report(a, b, maps[0], maps[1], tolerance)
        return _diff_report(a, b, skin, tolerance)


def _humanoid_report(a: Asset, b: Asset, ha, hb, tolerance: float) -> DiffReport:
    """Bone by bone: each bone's rest transform relative to its parent bone (the hips: world),
    so rigs with other names, other non-humanoid nodes in between, compare as humanoids."""
    from ..model.humanoid.bones import BONE_NAMES, ancestor_bone
    from ..model.humanoid.resolve import bone_worlds
    from ..model.transforms import inverse

    wa, wb = bone_worlds(a, ha), bone_worlds(b, hb)
    report = DiffReport(
        a.path,
        b.path,
        f"humanoid map ({ha.source}, {len(wa)} bones)",
        f"humanoid map ({hb.source}, {len(wb)} bones)",
        tolerance,
    )
    report.humanoid = {
        "a": ha.source,
        "b": hb.source,
        "only_a": [x for x in BONE_NAMES if x in wa and x not in wb],
        "only_b": [x for x in BONE_NAMES if x in wb and x not in wa],
    }
    allw = [w[:3, 3] for w in (*wa.values(), *wb.values())]
    size = max(1.0, float(np.abs(np.array(allw)).max(initial=0))) if allw else 1.0

    def depth(bone, present):
        d, p = 0, ancestor_bone(bone, present)
        while p is not None:
            d, p = d + 1, ancestor_bone(p, present)
        return d

    def rel(w, bone):
        p = ancestor_bone(bone, w)
        return w[bone] if p is None else inverse(w[p]) @ w[bone]

    order = _bone_tree(list(wa), ancestor_bone) + _bone_tree(
        [x for x in wb if x not in wa], ancestor_bone
    )
    for bone in order:
        ina, inb = bone in wa, bone in wb
        jd = JointDiff(
            bone,
            depth(bone, wa if ina else wb),
            in_a=ina,
            in_b=inb,
            joint_a=ina,
            joint_b=inb,
            leaf=not any(ancestor_bone(x, wa if ina else wb) == bone for x in (wa if ina else wb)),
        )
        jd.parent_a = ancestor_bone(bone, wa) if ina else None
        jd.parent_b = ancestor_bone(bone, wb) if inb else None
        if ina and inb:
            d = delta(rel(wa, bone), rel(wb, bone))
            if _beyond(d, tolerance, size):
                jd.rest = d
        report.joints.append(jd)
    return report


def _bone_tree(bones: list[str], ancestor_bone) -> list[str]:
    """Bones depth first (each after its parent bone), in spec order among siblings."""
    present = set(bones)
    kids: dict = {}
    for x in bones:
        kids.setdefault(ancestor_bone(x, present), []).append(x)
    out, stack = [], list(reversed(kids.get(None, [])))
    while stack:
        x = stack.pop()
        out.append(x)
        stack.extend(reversed(kids.get(x, [])))
    return out


def _diff_report(a: Asset, b: Asset, skin, tolerance: float) -> DiffReport:
    ska, skb = _pick(a, skin), _pick(b, skin)
    ha, hb = ska.hierarchy, skb.hierarchy
    report = DiffReport(a.path, b.path, _title(a, ska), _title(b, skb), tolerance)
    dup = {n for c in (_counts(ska), _counts(skb)) for n, k in c.items() if k > 1}
    ka, pa = _keys(ska, "A", dup)
    kb, pb = _keys(skb, "B", dup)
    report.names = pa + pb
    ib = {key: k for k, key in enumerate(kb)}
    ia = {key: i for i, key in enumerate(ka)}
    wa, wb = ska.world()[0], skb.world()[0]
    la, lb = ska.rest_local(), skb.rest_local()
    ba, bb = _binds(ska), _binds(skb)
    space = _bind_space(ba, bb, ka, ib)
    if space is not None:
        report.bind_space = delta(np.eye(4), space)
    size = max(
        1.0, float(np.abs(wa[:, :3, 3]).max(initial=0)), float(np.abs(wb[:, :3, 3]).max(initial=0))
    )

    def parent(h, keys, i):
        p = int(h.parents[i])
        return None if p < 0 else keys[p]

    kids_a, kids_b = ha.children(), hb.children()
    renamed = _renames(ha, hb, ka, kb, ia, kids_a, kids_b)
    back = {kb[k]: ka[i] for i, k in renamed.items()}  # B's key of a renamed node -> A's
    for i in _tree_order(ha):
        jd = JointDiff(
            _show_key(ka[i], ha.names[i]),
            int(ha.depth[i]),
            parent_a=_show(parent(ha, ka, i)),
            joint_a=bool(ha.joint[i]),
            leaf=not kids_a[i],
        )
        k = ib.get(ka[i])
        if k is None and i in renamed:
            k = renamed[i]
            jd.renamed = _show_key(kb[k], hb.names[k])
        if k is None:
            jd.in_b = False
        else:
            pk = parent(hb, kb, k)
            jd.parent_b, jd.joint_b = _show(back.get(pk, pk)), bool(hb.joint[k])
            d = delta(la[i], lb[k])
            if _beyond(d, tolerance, size):
                jd.rest = d
            if i in ba and k in bb:
                d = delta(ba[i], bb[k] if space is None else space @ bb[k])
                if _beyond(d, tolerance, size):
                    jd.bind = d
        report.joints.append(jd)
    for k in _tree_order(hb):
        if kb[k] not in ia and kb[k] not in back:
            report.joints.append(
                JointDiff(
                    _show_key(kb[k], hb.names[k]),
                    int(hb.depth[k]),
                    parent_b=_show(parent(hb, kb, k)),
                    in_a=False,
                    joint_b=bool(hb.joint[k]),
                    leaf=not kids_b[k],
                )
            )
    report.animations = _animations(a, ska, ka, set(kb))
    return report


def _renames(ha, hb, ka, kb, ia, kids_a, kids_b) -> dict[int, int]:
    """{A node: B node} of renamed nodes: unmatched in both, same parent, same children."""
    out: dict[int, int] = {}
    taken: set[int] = set()
    free_b = [k for k in range(len(kb)) if kb[k] not in ia]
    for i in _tree_order(ha):
        if ka[i] in set(kb):
            continue
        p = int(ha.parents[i])
        want_parent = None if p < 0 else (kb[out[p]] if p in out else ka[p])
        kids = {ka[c] for c in kids_a[i]}
        cands = [
            k
            for k in free_b
            if k not in taken
            and (None if hb.parents[k] < 0 else kb[int(hb.parents[k])]) == want_parent
            and {kb[c] for c in kids_b[k]} == kids
        ]
        if len(cands) == 1:
            out[i] = cands[0]
            taken.add(cands[0])
    return out


def _bind_space(ba: dict, bb: dict, ka: list, ib: dict) -> np.ndarray | None:
    """Where B binds its meshes in another space than A (gltfpack's dequantization folded into
    every IBM: IBM_B = IBM_A · Q), the transform Q^-1 taking B's bind worlds to A's, from the first
    matched joint; None where the spaces agree. Per-joint bind deltas are measured after it."""
    for i in sorted(ba):
        k = ib.get(ka[i])
        if k in bb:
            q = ba[i] @ np.linalg.inv(bb[k])  # = Q^-1... B_A = Q · B_B
            return None if np.abs(q - np.eye(4)).max() <= 1e-9 else q
    return None


def _show(key) -> str | None:
    """A key as people read it: the name, or the path of positions below a named node."""
    if key is None or isinstance(key, str):
        return key
    parts = []
    while isinstance(key, tuple) and key:
        key, k = key
        parts.append(f"#{k}")
    head = key if isinstance(key, str) else ""
    return head + "/" + "/".join(reversed(parts)) if head else "/" + "/".join(reversed(parts))


def _show_key(key, name: str) -> str:
    return key if isinstance(key, str) else f"{name or '<unnamed>'} ({_show(key)})"


def _tree_order(h) -> list[int]:
    """Depth-first order of a hierarchy (how the tree prints)."""
    kids, out = h.children(), []
    stack = [int(r) for r in reversed(h.roots.tolist())]
    while stack:
        i = stack.pop()
        out.append(i)
        stack.extend(reversed(kids[i]))
    return out


def _animations(a: Asset, ska: Skeleton, keys_a: list, keys_b: set) -> list[dict]:
    """A's clips with channels that target nodes of A's skeleton B has no match for."""
    out = []
    h = ska.hierarchy
    for clip in a.clips:
        missing = []
        for ch in clip.channels:
            i = h.flat_index(ch.node)
            if i is not None and keys_a[i] not in keys_b:
                missing.append(
                    {
                        "channel": ch.index,
                        "node": ch.node,
                        "name": _show_key(keys_a[i], h.names[i]),
                        "path": ch.path,
                    }
                )
        if missing:
            out.append({"animation": clip.index, "name": clip.name, "channels": missing})
    return out


# ------------------------------------------------------------------ renderers
def diff_text(r: DiffReport) -> str:
    """The A tree with changed joints marked (`~` delta, `!` topology), then B-only nodes and the verdict."""
    from ..output.names import display_name

    lines = [f"A {r.title_a}", f"B {r.title_b}"]
    if r.humanoid is not None:
        lines.append(
            "joints matched through the humanoid maps (bone by bone, each relative to its parent bone)"
        )
    lines += _tree_lines([j for j in r.joints if j.in_a], display_name)
    extra = [j for j in r.joints if not j.in_a]
    if extra:
        lines.append("humanoid bones only in B:" if r.humanoid is not None else "only in B:")
        lines += [
            f"  {'!' if j.topology_changed else '+'} {display_name(j.name)}  (parent {_q(j.parent_b)})"
            for j in extra
        ]
    lines += [f"note: {p}" for p in r.names]
    if r.bind_space is not None:
        lines.append(
            f"note: B binds its meshes in another space ({_delta(r.bind_space)}, the same for every "
            "joint: a quantized mesh's dequantization); bind deltas are measured after it"
        )
    for anim in r.animations:
        names = sorted({display_name(c["name"]) for c in anim["channels"]})
        label = f"animation {anim['animation']}" + (f" {anim['name']!r}" if anim["name"] else "")
        lines.append(
            f"! {label}: {len(anim['channels'])} channel(s) target nodes B lacks: {', '.join(names)}"
        )
    changed = sum(j.differs for j in r.joints)
    lines.append(
        f"verdict: {r.verdict}"
        + (f" ({changed} of {len(r.joints)} nodes differ)" if changed else "")
    )
    return "\n".join(lines) + "\n"


def _tree_lines(joints: list[JointDiff], show) -> list[str]:
    """Box-drawing lines from a depth-first list with depths."""
    out = []
    for n, j in enumerate(joints):
        last = [True] * (j.depth + 1)
        for d in range(j.depth + 1):  # is there a later sibling at each depth?
            for later in joints[n + 1 :]:
                if later.depth < d:
                    break
                if later.depth == d:
                    last[d] = False
                    break
        lead = "".join("    " if last[d] else "│   " for d in range(1, j.depth))
        conn = ("└── " if last[j.depth] else "├── ") if j.depth else ""
        mark = "!" if j.topology_changed else "~" if j.differs else "-" if not j.in_b else " "
        note = f"  [{'; '.join(j.marks)}]" if j.marks else ""
        out.append(f"{mark} {lead}{conn}{show(j.name)}{note}")
    return out


def diff_json(r: DiffReport) -> str:
    doc = {
        "a": r.a,
        "b": r.b,
        "verdict": r.verdict,
        "tolerance": r.tolerance,
        "joints": [
            {
                "name": j.name,
                "in_a": j.in_a,
                "in_b": j.in_b,
                "parent_a": j.parent_a,
                "parent_b": j.parent_b,
                "renamed": j.renamed,
                "topology_changed": j.topology_changed,
                "rest": j.rest.json() if j.rest else None,
                "bind": j.bind.json() if j.bind else None,
            }
            for j in r.joints
        ],
        "names": r.names,
        "animations": r.animations,
        "bind_space": r.bind_space.json() if r.bind_space else None,
    }
    if r.humanoid is not None:
        doc["humanoid"] = r.humanoid
    return json.dumps(doc, indent=1) + "\n"
