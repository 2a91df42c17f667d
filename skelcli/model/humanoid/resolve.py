"""The humanoid map of an asset, as every command uses it: the file's own (``VRMC_vrm``,
``VRM``, ``VRMC_vrm_animation``), a map file (``--map``: the JSON `skelcli humanoid -o` writes),
or an automatic map of the rig (names, else the skeleton's shape).

    from skelcli import load
    from skelcli.model.humanoid.resolve import humanoid
    h = humanoid(load("avatar.vrm"))          # None: the file has no map (auto=True makes one)
    h.nodes["leftUpperArm"]                   # glTF node index
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import AssetError
from .automap import auto_map
from .bones import BONE_NAMES, REQUIRED
from .vrm import Problem, escape, read_map

if TYPE_CHECKING:
    from ..loader import Asset, Skeleton

MAX_MAP_BYTES = 1 << 20  # a map file names at most 55 bones: anything larger is not one


@dataclass
class Bone:
    """Where a humanoid bone is: its glTF node, that node's name, how sure and how found."""

    node: int
    name: str
    confidence: float
    method: str  # VRMC_vrm | VRM | VRMC_vrm_animation | map | name:<convention> | skeleton


@dataclass
class Humanoid:
    """A resolved map: bones in VRM 1.0 names (spec order), what is missing, what is left over."""

    source: str  # VRMC_vrm | VRM | VRMC_vrm_animation | auto | map
    bones: dict[str, Bone]
    missing_required: list[str]
    unmapped_joints: list[int]  # glTF nodes of the rig's joints that no bone names
    pointers: dict[str, str] = field(default_factory=dict)  # bone -> JSON pointer of its entry
    problems: list[Problem] = field(default_factory=list)  # of the file's own map
    not_humanoid: str | None = None  # why the mapped skeleton has no humanoid's shape (shape.py)

    @property
    def nodes(self) -> dict[str, int]:
        return {b: v.node for b, v in self.bones.items()}


def rig(asset: Asset, skin: int | str | None = None) -> Skeleton:
    """The hierarchy a map is made on: the chosen skin, else the skin with the most joints,
    else the scene (a VRM without skins, a VRMA)."""
    if skin is not None:
        return asset.skeleton(skin)
    skins = asset.skeletons()
    if skins:
        return max(skins, key=lambda sk: (int(np.asarray(sk.joint).sum()), -(sk.skin or 0)))
    return asset.scene_hierarchy()


def _score(m) -> tuple[int, int]:
    return (sum(b in m.matches for b in REQUIRED), len(m.matches))


def _droop(m, world: np.ndarray) -> float:
    """Mean degrees the mapped arm segments hang off horizontal: the shape map reads arms that
    branch sideways, so of two poses the one nearer a T-pose is the better reading."""
    j = {b: v.joint for b, v in m.matches.items()}
    angles = []
    for s in ("left", "right"):
        for a, b in ((s + "UpperArm", s + "LowerArm"), (s + "LowerArm", s + "Hand")):
            if a in j and b in j:
                d = world[j[b], :3, 3] - world[j[a], :3, 3]
                n = float(np.linalg.norm(d))
                if n > 0:
                    angles.append(abs(float(np.degrees(np.arcsin(np.clip(d[1] / n, -1, 1))))))
    return float(np.mean(angles)) if angles else 90.0


def _bind_world(sk: Skeleton, rest: np.ndarray) -> np.ndarray | None:
    """The skin's bind pose (inverse IBMs) as the skeleton's worlds, placed where its root-most
    joint's rest and bind agree; None without a skin, or where it is the rest already."""
    if sk.skin is None:
        return None
    try:
        ibm = sk.inverse_bind_matrices()
        inv = np.linalg.inv(ibm)
    except (AssetError, np.linalg.LinAlgError, ValueError):
        return None
    found = [sk.hierarchy.flat_index(j) for j in sk.skin_joints()]
    flat = [int(i) for i in found if i is not None]
    if not flat or len(flat) != len(found):
        return None
    top = min(range(len(flat)), key=lambda k: flat[k])  # depth-sorted: the first is root-most
    space = rest[flat[top]] @ ibm[top]
    world = np.array(rest, copy=True)
    world[flat] = space @ inv
    if not np.all(np.isfinite(world)) or np.allclose(
        world, rest, atol=1e-6 * max(1.0, float(np.abs(rest).max()))
    ):
        return None
    return world


def humanoid(
    asset: Asset, *, skin: int | str | None = None, map_file: str | None = None, auto: bool = False
) -> Humanoid | None:
    """The asset's humanoid map: the file's own unless ``auto`` (then an automatic one), with
    ``map_file``'s bones replacing or completing it. None when there is nothing to map by."""
    own = read_map(asset.doc.json)
    if own is None and not auto and map_file is None:
        return None
    sk = rig(asset, skin)
    names = list(asset.graph.names)
    bones: dict[str, Bone] = {}
    pointers: dict[str, str] = {}
    source = "auto"
    if own is not None and not auto:
        source, pointers = own.source, dict(own.pointers)
        bones = {b: Bone(n, names[n], 1.0, own.source) for b, n in own.bones.items()}
    elif auto or own is None:
        world = sk.world()[0]
        nodes = [int(n) for n in sk.nodes]
        found = auto_map(list(sk.names), np.asarray(sk.parents), world, nodes)
        bind = _bind_world(sk, world)
        if bind is not None:  # an idle-pose rest over a T-pose bind: the shape reads the bind
            other = auto_map(list(sk.names), np.asarray(sk.parents), bind, nodes)
            if (_score(other)[0], -_droop(other, bind)) > (_score(found)[0], -_droop(found, world)):
                found = other
        bones = {
            b: Bone(m.node, names[m.node], float(m.confidence), m.method)
            for b, m in found.matches.items()
        }
    if map_file is not None:
        source = "map"
        for b, n in read_map_file(map_file, names).items():
            bones[b] = Bone(n, names[n], 1.0, "map")
    bones = {b: bones[b] for b in BONE_NAMES if b in bones}
    mapped = {v.node for v in bones.values()}
    joints = [int(n) for n, j in zip(sk.nodes, sk.joint) if j and int(n) not in mapped]
    missing = [b for b in BONE_NAMES if b in REQUIRED and b not in bones]
    from .shape import not_humanoid

    why = None
    if bones:
        scene = asset.scene_hierarchy()
        col = {int(n): i for i, n in enumerate(scene.nodes)}
        placed = {b: col[v.node] for b, v in bones.items() if v.node in col}
        why = not_humanoid(placed, scene.world()[0])
        if why and asset.path.lower().endswith(".bvh") and asset.clips:
            # a mocap zero pose need not stand (joint axes along X): its first frame does
            first = asset.clips[0].time_range[0]
            if not not_humanoid(placed, scene.world(np.array([first]), 0)[0]):
                why = None
    return Humanoid(
        source,
        bones,
        missing,
        joints,
        pointers,
        list(own.problems) if own and not auto else [],
        why,
    )


def map_entries(path: str, what: str, nonempty: bool = False) -> dict:
    """The ``"bones"`` object of a map file (`skelcli humanoid -o`, retarget's maps), size-checked
    before it is read; a file that is not one is a one-line error."""
    p = Path(path)
    try:
        if p.stat().st_size > MAX_MAP_BYTES:
            raise AssetError(
                f"{p.stat().st_size:,} bytes: not {what} (at most {MAX_MAP_BYTES:,})", "", path
            )
        doc = json.loads(p.read_bytes())
    except OSError as e:
        raise AssetError(f"cannot read: {e.strerror or e}", "", path) from None
    except ValueError as e:
        raise AssetError(f"invalid JSON: {e}", "", path) from None
    bones = doc.get("bones") if isinstance(doc, dict) else None
    if not isinstance(bones, dict) or (nonempty and not bones):
        kind = 'a non-empty "bones" object' if nonempty else 'a "bones" object'
        raise AssetError(
            f"expected an object with {kind}", "/bones" if isinstance(doc, dict) else "", path
        )
    return bones


def read_map_file(path: str, names: list[str]) -> dict[str, int]:
    """bone -> node of a map file: ``{"bones": {"hips": {"node": 3}, ...}}`` (what `skelcli humanoid
    --json` prints), a bone's node given by index or by ``"name"``; bad entries are one-line errors."""
    bones = map_entries(path, "a humanoid map")
    out = {}
    for bone, entry in bones.items():
        ptr = f"/bones/{escape(bone)}"
        if bone not in BONE_NAMES:
            raise AssetError(f"{bone!r} is not a VRM 1.0 humanoid bone", ptr, path)
        out[bone] = _map_node(entry, ptr, names, path)
    return out


def _map_node(entry: Any, ptr: str, names: list[str], path: str) -> int:
    if type(entry) is int or (isinstance(entry, dict) and "node" in entry):
        n = entry["node"] if isinstance(entry, dict) else entry
        if type(n) is not int or not 0 <= n < len(names):
            raise AssetError(
                f"node {json.dumps(n)} is not a node index of the model (0..{len(names) - 1})",
                ptr if type(entry) is int else f"{ptr}/node",
                path,
            )
        return n
    name = (
        entry if isinstance(entry, str) else entry.get("name") if isinstance(entry, dict) else None
    )
    if not isinstance(name, str):
        raise AssetError(
            'expected a node index, a node name, or an object with "node" or "name"', ptr, path
        )
    if name not in names:
        raise AssetError(f"no node named {name!r} in the model", ptr, path)
    return names.index(name)


def bone_worlds(asset: Asset, h: Humanoid) -> dict[str, np.ndarray]:
    """bone -> rest world matrix (4x4) of its node (rotations normalised, as check measures)."""
    from ..fk import solve_fk
    from ..hierarchy import ancestor_hierarchy

    nodes = np.array(sorted({v.node for v in h.bones.values()}), dtype=np.int64)
    if not len(nodes):
        return {}
    sub = ancestor_hierarchy(asset.graph, nodes, joints=set())
    with np.errstate(all="ignore"):
        world = solve_fk(sub.parents, asset.rest.local_unit[sub.nodes])
    flat = {int(n): k for k, n in enumerate(sub.nodes)}
    return {b: world[flat[v.node]] for b, v in h.bones.items()}
