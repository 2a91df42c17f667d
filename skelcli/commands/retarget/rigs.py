"""Sources and targets of a retarget: rest worlds, a bone map and the clips' tracks.

A rig is a node hierarchy (glTF nodes, or BVH joints) with rest world matrices and a map
``key -> node``: VRM 1.0 humanoid bone names (the file's own map, an automatic one, or
``--source-map``/``--target-map``), or free keys from a map file pairing any joints by name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...errors import AssetError, UsageError
from ...model.animation import Sampler
from ...model.humanoid.bones import BONE_NAMES, PARENT, REQUIRED
from ...model.humanoid.frame import depth_order
from ...model.rotations import matrix_to_quat, quat_identity, rigid_quat, rigid_rotation

if TYPE_CHECKING:
    from ...model.loader import Asset


@dataclass
class SourceClip:
    """One clip of a source: rotation keys per bone key, and the root key's translation keys."""

    name: str
    index: int
    rotation: dict[str, Sampler]
    translation: Sampler | None
    animated: list[str] = field(default_factory=list)  # names of every node the clip drives
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))  # every channel's keys
    step: bool = False  # every channel STEP
    node_times: dict[int, np.ndarray] = field(default_factory=dict)  # node -> its channels' keys


@dataclass
class Rig:
    path: str
    kind: str  # vrma | vrm0 | vrm1 | gltf | bvh
    names: list[str]  # per node
    parents: np.ndarray  # per node, -1 for a root
    rest_world: np.ndarray  # (M, 4, 4) per node
    bones: dict[str, int]  # key -> node
    parent_of: dict[str, str | None]  # key -> parent key
    humanoid: bool = True
    asset: Asset | None = None  # the loaded glTF / VRM / VRMA / BVH file
    missing: list[str] = field(default_factory=list)
    not_humanoid: str | None = None  # shape.not_humanoid of the automatic/own map

    @property
    def root(self) -> str:
        """The key that carries translation: hips, or the topmost free key."""
        if self.humanoid:
            return "hips"
        return next((k for k, p in self.parent_of.items() if p is None and k in self.bones), "")

    def world_rot(self, node: int) -> np.ndarray:
        return self.rest_rot[node]

    def parent_world(self, node: int) -> np.ndarray:
        p = int(self.parents[node])
        return self.rest_world[p] if p >= 0 else np.eye(4)

    def parent_world_rot(self, key: str) -> np.ndarray:
        """The rotation the key's local rotation is relative to: its node's parent at rest
        (the spec's ``W * L^-1``); in a VRMA the nearest humanoid parent bone's, as three-vrm
        reads VRMA files (the same where no other node lies between them)."""
        if self.kind == "vrma" and key != "hips":
            p = self.parent_of.get(key)
            while p is not None and p not in self.bones:
                p = PARENT[p]
            if p is not None:
                return self.world_rot(self.bones[p])
        parent = int(self.parents[self.bones[key]])
        return self.world_rot(parent) if parent >= 0 else quat_identity()

    @cached_property
    def depth(self) -> list[int]:
        """Each node's depth (a root's is 1; a loop is cut as ``depth_order`` cuts it)."""
        out = [0] * len(self.parents)
        for n in self.depth_order:
            p = int(self.parents[n])
            out[n] = out[p] + 1 if p >= 0 else 1
        return out

    @cached_property
    def depth_order(self) -> list[int]:
        """Node indices by depth (``model.humanoid.frame.depth_order``)."""
        return [int(n) for n in depth_order(self.parents)]

    @cached_property
    def rest_rot(self) -> np.ndarray:
        """Every node's rest world rotation ``(M, 4)`` (the polar factor of its basis)."""
        return rigid_quat(self.rest_world[:, :3, :3])

    @cached_property
    def rest_local(self) -> np.ndarray:
        """Every node's rest local matrix ``(M, 4, 4)``, from the rest worlds."""
        par = np.asarray(self.parents, dtype=np.int64)
        pw = np.where(par[:, None, None] >= 0, self.rest_world[np.maximum(par, 0)], np.eye(4))
        return np.linalg.solve(pw, self.rest_world) if len(par) else np.zeros((0, 4, 4))

    @property
    def extent(self) -> float:
        pos = self.rest_world[:, :3, 3]
        return float(np.ptp(pos, axis=0).max()) if len(pos) else 0.0


def world_of(parents: np.ndarray, local: np.ndarray) -> np.ndarray:
    """World matrices ``(..., M, 4, 4)`` of a forest given parents (any order) and locals."""
    par = [int(p) for p in parents]
    world = np.array(local, dtype=float, copy=True)
    for i in depth_order(par):
        if par[i] >= 0:
            world[..., i, :, :] = world[..., par[i], :, :] @ world[..., i, :, :]
    return world


# ------------------------------------------------------------------ reading
def open_rig(path: str, *, map_file: str | None, allow_outside: bool, role: str) -> Rig:
    """A source or target rig; ``role`` ("source"/"target") names it in errors."""
    rig = _gltf_rig(path, allow_outside)
    if not np.all(np.isfinite(rig.rest_world)):  # (LAPACK's SVD may never return on NaN)
        raise AssetError("a rest world transform overflows or is not finite", "", path)
    _apply_map(rig, map_file)
    if rig.humanoid and rig.not_humanoid:
        raise UsageError(
            f"{path}: not a humanoid: {rig.not_humanoid} (a {role} must be one; a map file "
            "pairing joints by name retargets any two rigs)"
        )
    if not rig.bones:
        raise AssetError(
            f"no humanoid map: no joint could be mapped to a humanoid bone (give --{role}-map)",
            "",
            path,
        )
    if rig.humanoid:
        rig.missing = [b for b in BONE_NAMES if b in REQUIRED and b not in rig.bones]
        if rig.missing and role == "target":  # a source retargets what it has
            raise AssetError(
                f"the {role}'s humanoid map lacks required bones: {', '.join(rig.missing)} "
                f"(map them with --{role}-map)",
                "",
                path,
            )
    return rig


def _gltf_rig(path: str, allow_outside: bool) -> Rig:
    from ...model.humanoid.resolve import humanoid
    from ...model.humanoid.vrm import read_map
    from ...model.loader import load

    asset = load(path, allow_outside=allow_outside)
    n = len(asset.graph.names)
    parents = np.asarray(asset.graph.parent, dtype=int).reshape(n)
    world = world_of(parents, asset.rest.local) if n else np.zeros((0, 4, 4))
    own = read_map(asset.doc.json)
    kind = {"VRMC_vrm": "vrm1", "VRM": "vrm0", "VRMC_vrm_animation": "vrma"}.get(
        own.source if own else "", "bvh" if Path(path).suffix.lower() == ".bvh" else "gltf"
    )
    h = humanoid(asset, auto=own is None)
    bones = {b: v.node for b, v in h.bones.items()} if h is not None else {}
    names = [str(x) for x in asset.graph.names]
    rig = Rig(path, kind, names, parents, world, bones, dict(PARENT), asset=asset)
    rig.not_humanoid = h.not_humanoid if h is not None else None
    return rig


def _apply_map(rig: Rig, map_file: str | None) -> None:
    """--source-map/--target-map: VRM bone names replace or complete the map (``null``
    unmaps one); other keys pair joints freely (the rig then is no humanoid: keys match keys of the other side's map, or
    its joint names)."""
    if map_file is None:
        return
    entries, unmapped = read_pairs(map_file, rig.names)
    if all(k in BONE_NAMES for k in entries) and all(k in BONE_NAMES for k in unmapped):
        rig.bones.update(entries)
        for k in unmapped:  # `"neck": null` takes the bone out of the map
            rig.bones.pop(k, None)
        rig.bones = {b: rig.bones[b] for b in BONE_NAMES if b in rig.bones}
        return
    rig.humanoid = False
    rig.bones = entries
    rig.parent_of = free_parents(rig.bones, rig.parents)


def free_parents(bones: dict[str, int], parents: np.ndarray) -> dict[str, str | None]:
    """key -> the key of the nearest mapped ancestor node (None at the top)."""
    key_of = {n: k for k, n in bones.items()}
    out: dict[str, str | None] = {}
    for k, n in bones.items():
        p = int(parents[n])
        while p >= 0 and p not in key_of:
            p = int(parents[p])
        out[k] = key_of[p] if p >= 0 else None
    tops = [k for k, p in out.items() if p is None]
    if len(tops) > 1:  # one root carries translation: the others hang below it for folding
        for k in tops[1:]:
            out[k] = None
    return out


def read_pairs(path: str, names: list[str]) -> tuple[dict[str, int], list[str]]:
    """``{"bones": {KEY: node index | node name | {"node": i} | {"name": s} | null}}`` ->
    (key -> node, the keys given as null: unmapped)."""
    from ...model.humanoid.resolve import map_entries

    bones = map_entries(path, "a map file", nonempty=True)
    out: dict[str, int] = {}
    unmapped: list[str] = []
    for key, entry in bones.items():
        ptr = "/bones/" + key.replace("~", "~0").replace("/", "~1")
        if entry is None:
            unmapped.append(key)
            continue
        v = entry.get("node", entry.get("name")) if isinstance(entry, dict) else entry
        if type(v) is int:
            if not 0 <= v < len(names):
                raise AssetError(
                    f"node {v} is not a joint index of the rig (0..{len(names) - 1})", ptr, path
                )
            out[key] = v
        elif isinstance(v, str):
            if v not in names:
                raise AssetError(f"no joint named {v!r} in the rig", ptr, path)
            out[key] = names.index(v)
        else:
            raise AssetError(
                'expected a node index, a node name, or an object with "node" or "name"', ptr, path
            )
    if len(set(out.values())) != len(out):
        raise AssetError("two keys name the same joint", "/bones", path)
    return out, unmapped


def pair_free(source: Rig, target: Rig) -> None:
    """Free keys on one side only: the other side's joints are keyed by their own names."""
    for a, b in ((source, target), (target, source)):
        if not a.humanoid and b.humanoid:
            byname = {n: i for i, n in reversed(list(enumerate(b.names)))}
            b.bones = {k: byname[k] for k in a.bones if k in byname}
            b.humanoid = False
            b.parent_of = free_parents(b.bones, b.parents)
    if not source.humanoid:  # fold along the target's tree; source-only keys have none to join
        parent_of = dict(target.parent_of)
        parent_of.update({k: None for k in source.bones if k not in parent_of})
        source.parent_of = target.parent_of = parent_of
    if not set(source.bones) & set(target.bones):
        raise UsageError(
            f"{source.path} and {target.path}: no key of one map names a joint of the other"
        )


# ------------------------------------------------------------------ clips
def clips(rig: Rig, which: tuple[str, ...] = ()) -> list[SourceClip]:
    """The source clips asked for (every clip without ``which``)."""
    asset = rig.asset
    assert asset is not None  # a rig is read from a BVH file or an asset
    all_clips = asset.clips
    if not all_clips:
        raise AssetError("the source has no animations", "/animations", rig.path)
    chosen = [asset.animation(int(w) if w.isdigit() else w) for w in which] if which else all_clips
    out = []
    node_key = {n: k for k, n in rig.bones.items()}
    root = rig.bones.get(rig.root)
    stem = Path(rig.path).stem
    for c in chosen:
        rot: dict[str, Sampler] = {}
        trans = None
        for ch in c.channels:
            key = node_key.get(ch.node)
            if key is not None and ch.path == "rotation":
                rot[key] = c.track(ch)
            elif ch.node == root and ch.path == "translation":
                trans = c.track(ch)
        name = c.name if c.name else (stem if len(all_clips) == 1 else f"{stem}-{c.index}")
        driven = sorted({rig.names[ch.node] for ch in c.channels})
        tracks = [c.track(ch) for ch in c.channels]
        shared = _shared_times([t.times for t in tracks])
        if shared is not None:  # one key-time array for every channel (the usual clip)
            keys = shared
        else:
            keys = np.unique(np.concatenate([t.times for t in tracks])) if tracks else np.zeros(0)
        step = bool(tracks) and all(t.interpolation == "STEP" for t in tracks)
        per: dict[int, list[np.ndarray]] = {}
        for ch, tr in zip(c.channels, tracks):
            per.setdefault(ch.node, []).append(tr.times)
        node_times = {
            n: keys if shared is not None else np.unique(np.concatenate(v)) for n, v in per.items()
        }
        out.append(SourceClip(name, c.index, rot, trans, driven, keys, step, node_times))
    return out


def _shared_times(times: list[np.ndarray]) -> np.ndarray | None:
    """The key times of every track when they are all the same increasing array, else None."""
    if not times:
        return None
    first = times[0]
    if len(first) > 1 and not (first[1:] > first[:-1]).all():
        return None
    if all(t is first or np.array_equal(t, first) for t in times[1:]):
        return first
    return None


def rest_trs(rig: Rig, node: int) -> tuple[np.ndarray, np.ndarray]:
    """(translation, rotation) of a node's rest local transform (rigid part)."""
    local = np.linalg.inv(rig.parent_world(node)) @ rig.rest_world[node]
    return local[:3, 3].copy(), matrix_to_quat(rigid_rotation(local[:3, :3]))


__all__ = ["Rig", "SourceClip", "clips", "open_rig", "pair_free", "world_of"]
