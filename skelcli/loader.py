"""The asset: a glTF document turned into hierarchies and hierarchy states.

``load(path)`` reads and validates the node graph; skins, animations and buffers are
decoded only when asked for. Local transforms of a hierarchy's roots are expressed in
scene space (their glTF ancestors folded in), so ``solve_fk`` gives true global worlds.
"""
from __future__ import annotations

import functools
import os
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

from . import bulk, transforms
from .document import Document, get_numbers, get_obj
from .errors import AssetError, UsageError, closest, plural
from .fk import solve_fk
from .hierarchy import (Hierarchy, NodeGraph, ancestor_hierarchy, scene_hierarchy,
                        skin_hierarchy, skin_joints)

if TYPE_CHECKING:  # imported on use below, so `skelcli tree` does not pay for them
    from .animation import Clip
    from .state import HierarchyState

MAX_MATRICES = 20_000_000  # frames × nodes; ~2.5 GB of float64 4×4 matrices


def _with_file(fn):
    @functools.wraps(fn)
    def wrapper(self, *a, **k):
        try:
            return fn(self, *a, **k)
        except AssetError as e:
            e.file = e.file or self.doc.file
            raise
    return wrapper


class RestPose:
    """Rest TRS of every node (matrix nodes decomposed) and the rest local matrices."""

    def __init__(self, doc: Document, n: int):
        nodes = doc.array("nodes")
        self.t = np.zeros((n, 3))
        self.r = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self.s = np.ones((n, 3))
        self.has_matrix = np.zeros(n, dtype=bool)
        mats = {}
        fast = None
        if len(nodes) == n and bulk.all_dicts(nodes):  # one C-level pass per key (bulk.py)
            fast = [bulk.numbers(nodes, k, w) for k, w in
                    (("matrix", 16), ("translation", 3), ("rotation", 4), ("scale", 3))]
        slow = fast is None or any(v is None for v in fast)  # the per-node loop gives the error
        if not slow:
            (mi, mv), *trs = fast
            for (idx, vals), arr in zip(trs, (self.t, self.r, self.s)):
                arr[idx] = vals
            mats = dict(zip(mi.tolist(), mv.reshape(-1, 4, 4).transpose(0, 2, 1)))
        for i in range(n) if slow else ():
            node, ptr = get_obj(nodes, i, "/nodes"), f"/nodes/{i}"
            m = get_numbers(node, "matrix", ptr, 16)
            if m is not None:
                mats[i] = np.array(m).reshape(4, 4).T  # glTF stores column-major
            for key, arr, width in (("translation", self.t, 3), ("rotation", self.r, 4), ("scale", self.s, 3)):
                v = get_numbers(node, key, ptr, width)
                if v is not None:
                    arr[i] = v
        with np.errstate(all="ignore"):  # huge (finite) values overflow: fk reports the node
            self.local = transforms.compose(self.t, self.r, self.s)
        if mats:
            idx = np.fromiter(mats, dtype=np.int64)
            m = np.stack(list(mats.values()))
            self.local[idx] = m
            self.has_matrix[idx] = True
            with np.errstate(all="ignore"):
                self.t[idx], self.r[idx], self.s[idx] = transforms.decompose(m)


class Skeleton:
    """A hierarchy bound to its asset: the arrays plus rest/animated states."""

    def __init__(self, asset: "Asset", hierarchy: Hierarchy):
        self.asset = asset
        self.hierarchy = hierarchy

    def __getattr__(self, name):
        if name == "hierarchy":  # not yet set (e.g. while unpickling)
            raise AttributeError(name)
        return getattr(self.hierarchy, name)

    def __len__(self) -> int:
        return len(self.hierarchy)

    def rest_local(self) -> np.ndarray:
        """(N, 4, 4) rest locals; roots include their glTF ancestors."""
        return self.asset.local_pose(self.hierarchy)[0]

    def local(self, times=None, animation=None, pose=None) -> np.ndarray:
        return self.asset.local_pose(self.hierarchy, times, animation, pose)

    def state(self, times=None, animation=None, pose=None) -> HierarchyState:
        """The hierarchy state at ``times`` of ``animation`` with ``pose`` applied."""
        from .state import HierarchyState  # imported on use: `tree` never needs it

        t = None if times is None else np.atleast_1d(np.asarray(times, dtype=np.float64))
        return HierarchyState(self.hierarchy, self.local(t, animation, pose), t)

    def world(self, times=None, animation=None, pose=None) -> np.ndarray:
        """(F, N, 4, 4) scene-global world transforms."""
        return self.state(times, animation, pose).solve()

    def skin_joints(self) -> list[int]:
        if self.skin is None:
            raise UsageError("the scene hierarchy has no skin joints")
        return self.asset.skin_joints(self.skin)

    def inverse_bind_matrices(self) -> np.ndarray:
        return self.asset.inverse_bind_matrices(self.skin)

    def skinning(self, world: np.ndarray) -> np.ndarray:
        """world(j)·IBM(j) for the skin's joints, in skin joint order: (F, J, 4, 4)."""
        flat = [self.hierarchy.flat_index(j) for j in self.skin_joints()]
        return world[..., flat, :, :] @ self.inverse_bind_matrices()


class Asset:
    """A loaded glTF asset."""

    def __init__(self, doc: Document):
        self.doc = doc
        try:
            self.input_files = doc.check_uris()  # refuses remote/escaping URIs; reads nothing
            self.graph = NodeGraph(doc)
            self.rest = RestPose(doc, len(self.graph))
            self.nskins = len(doc.array("skins"))
        except AssetError as e:
            e.file = e.file or doc.file
            raise
        self._clips: list[Clip] | None = None
        self._joint_sets: dict[int, list[int]] = {}

    @property
    def path(self) -> str:
        return self.doc.file

    # ------------------------------------------------------------ hierarchies
    @_with_file
    def skin_joints(self, s: int) -> list[int]:
        if s not in self._joint_sets:
            self._joint_sets[s] = skin_joints(self.doc, s, len(self.graph))
        return self._joint_sets[s]

    def skin_index(self, which: int | str) -> int:
        names = [self._skin_name(i) for i in range(self.nskins)]
        return _pick("skin", which, names, self.path)

    def _skin_name(self, i: int) -> str:
        v = get_obj(self.doc.array("skins"), i, "/skins").get("name")
        return v if isinstance(v, str) else ""

    @_with_file
    def skeleton(self, which: int | str = 0) -> Skeleton:
        """The hierarchy of one skin (by index or name)."""
        return Skeleton(self, skin_hierarchy(self.doc, self.graph, self.skin_index(which)))

    @_with_file
    def scene_hierarchy(self) -> Skeleton:
        """Every node of the default scene (all root nodes if there is no scene)."""
        joints: set[int] = set()
        for s in range(self.nskins):
            joints.update(self.skin_joints(s))
        return Skeleton(self, scene_hierarchy(self.doc, self.graph, joints))

    def skeletons(self) -> list[Skeleton]:
        return [self.skeleton(s) for s in range(self.nskins)]

    # ------------------------------------------------------------ animations
    @property
    def clips(self) -> list[Clip]:
        if self._clips is None:
            try:
                from .animation import parse_clips  # imported on use: `tree` rarely needs it

                self._clips = parse_clips(self.doc)
            except AssetError as e:
                e.file = e.file or self.doc.file
                raise
        return self._clips

    def animation(self, which: int | str) -> Clip:
        return self.clips[_pick("animation", which, [c.name or "" for c in self.clips], self.path)]

    # ------------------------------------------------------------ states
    @_with_file
    def local_pose(self, h: Hierarchy, times=None, animation: Clip | int | str | None = None,
                   pose: Sequence[dict] | None = None) -> np.ndarray:
        """(F, N, 4, 4) locals of ``h``: rest, animated at ``times``, then ``pose`` applied.

        ``pose`` is a list of frames, each {node: {"translation"|"rotation"|"scale"|"matrix": ...}}.
        """
        clip = self.animation(animation) if isinstance(animation, (int, str)) else animation
        t = None if times is None else np.atleast_1d(np.asarray(times, dtype=np.float64))
        if clip is not None and t is None:
            t = np.array([clip.time_range[0]])
        frames = max(1 if t is None else len(t), len(pose) if pose else 1)
        if pose and len(pose) not in (1, frames) or (t is not None and len(t) not in (1, frames)):
            raise UsageError(f"{len(pose)} pose frames do not match {len(t)} times")
        if frames * max(len(h), 1) > MAX_MATRICES:
            raise UsageError(f"{frames} frames × {len(h)} nodes is more than {MAX_MATRICES:,} matrices")
        out = self._locals(h.nodes, frames, clip, t, pose)
        if (h.anchors >= 0).any():
            anc = ancestor_hierarchy(self.graph, h.anchors)
            aw = solve_fk(anc.parents, self._locals(anc.nodes, frames, clip, t, pose))
            flat = {int(n): i for i, n in enumerate(anc.nodes.tolist())}
            for i in np.flatnonzero(h.anchors >= 0).tolist():
                out[:, i] = aw[:, flat[int(h.anchors[i])]] @ out[:, i]
        return out

    def _locals(self, nodes: np.ndarray, frames: int, clip: Clip | None, t, pose) -> np.ndarray:
        rest = self.rest
        out = np.empty((frames, len(nodes), 4, 4))
        where = {int(n): i for i, n in enumerate(nodes.tolist())}

        def samples_for(a: int, b: int) -> dict:  # frames [a, b): one time, or one per frame
            if clip is None:
                return {}
            return clip.sample(t if len(t) == 1 else t[a:b], where)

        chunk = _FRAME_CHUNK  # frames per pass: the T/R/S scratch arrays stay in cache
        first = samples_for(0, min(chunk, frames))
        touched = {n for n, _ in first}
        for fr in pose or ():
            touched.update(n for n in fr if n in where)
        if not touched:
            out[...] = rest.local[nodes]
            return out
        idx = np.array(sorted(touched), dtype=np.int64)
        col = {n: k for k, n in enumerate(idx.tolist())}
        cols = np.array([where[n] for n in idx.tolist()], dtype=np.int64)
        still = np.ones(len(nodes), dtype=bool)
        still[cols] = False
        if still.any():  # only the nodes nothing animates get the rest pose (no double write)
            out[:, still] = rest.local[nodes[still]]
        cyc = list(_cycle(pose, frames))
        mats = []
        for a in range(0, frames, chunk):
            b = min(a + chunk, frames)
            samples = first if a == 0 else samples_for(a, b)
            trs = {"translation": np.repeat(rest.t[idx][None], b - a, 0),
                   "rotation": np.repeat(rest.r[idx][None], b - a, 0),
                   "scale": np.repeat(rest.s[idx][None], b - a, 0)}
            for (n, path), v in samples.items():
                trs[path][:, col[n]] = v
            for f in range(a, b) if cyc else ():
                for n, entry in cyc[f].items():
                    if n not in col:
                        continue
                    for path in ("translation", "rotation", "scale"):
                        if path in entry:
                            trs[path][f - a, col[n]] = entry[path]
                    if "matrix" in entry:
                        mats.append((f, col[n], entry["matrix"]))
            with np.errstate(all="ignore"):  # T·R·S written straight into out[a:b, cols]
                transforms.compose_into(out[a:b], cols, trs["translation"], trs["rotation"], trs["scale"])
        for f, k, m in mats:
            out[f, cols[k]] = m
        return out

    @_with_file
    def inverse_bind_matrices(self, s: int) -> np.ndarray:
        from .accessors import read_accessor
        from .document import opt_index

        skin = get_obj(self.doc.array("skins"), s, "/skins")
        joints = self.skin_joints(s)
        ptr = f"/skins/{s}"
        acc = opt_index(skin, "inverseBindMatrices", ptr, len(self.doc.array("accessors")), "accessors")
        if acc is None:
            return np.broadcast_to(np.eye(4), (len(joints), 4, 4)).copy()
        m = read_accessor(self.doc, acc)
        if m.shape[1:] != (4, 4):
            raise AssetError("inverseBindMatrices must be a MAT4 accessor", f"{ptr}/inverseBindMatrices")
        if len(m) < len(joints):
            raise AssetError(f"{len(m)} inverse bind matrices for {len(joints)} joints",
                             f"{ptr}/inverseBindMatrices")
        m = m[: len(joints)]
        bad = np.flatnonzero(~np.isfinite(m).all(axis=(1, 2)))
        if bad.size:
            raise AssetError(f"inverse bind matrix {int(bad[0])} holds NaN or infinity",
                             f"/accessors/{acc}")
        return m


_FRAME_CHUNK = 2048


def _cycle(pose, frames: int) -> Iterable[dict]:
    if not pose:
        return ()
    return pose if len(pose) == frames else [pose[0]] * frames


def _pick(kind: str, which: int | str, names: list[str], file: str = "") -> int:
    """Resolve an index or a name (exact) among ``names``; errors name ``file`` first."""
    at = f"{file}: " if file else ""
    if isinstance(which, (int, np.integer)) and not isinstance(which, bool):
        if 0 <= which < len(names):
            return int(which)
        raise UsageError(f"{at}no {kind} {which} (the file has {plural(len(names), kind)})")
    if which in names:
        return names.index(which)
    if isinstance(which, str) and which.lstrip("-").isascii() and which.lstrip("-").isdigit():
        return _pick(kind, int(which), names, file)
    listed = [repr(n) for n in names[:10] if n]
    hint = closest(str(which), names)
    raise UsageError(f"{at}no {kind} named {which!r}{hint}"
                     + (f"; {kind if len(listed) == 1 else kind + 's'}: {', '.join(listed)}"
                        if listed and not hint else ""))


def load(path: str | os.PathLike, *, allow_outside: bool = False) -> Asset:
    """Read a .gltf or .glb file. Raises :class:`AssetError` on bad input."""
    return Asset(Document(path, allow_outside=allow_outside))
