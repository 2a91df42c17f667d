"""The asset: a glTF document turned into hierarchies and hierarchy states.

``load(path)`` reads and validates the node graph; skins, animations and buffers are
decoded only when asked for. Local transforms of a hierarchy's roots are expressed in
scene space (their glTF ancestors folded in), so ``solve_fk`` gives true global worlds.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import AssetError, UsageError, closest, plural
from ..file.document import Document, _show
from ..limits import MAX_MATRICES
from . import transforms
from .diagnostics import reference
from .fk import solve_fk
from .hierarchy import Hierarchy, ancestor_hierarchy, scene_hierarchy, scene_roots, skin_hierarchy
from .reader import Reader

if TYPE_CHECKING:  # imported on use below, so `skelcli tree` does not pay for them
    from .animation import Clip
    from .state import HierarchyState


def _with_file(fn):
    @functools.wraps(fn)
    def wrapper(self, *a, **k):
        try:
            return fn(self, *a, **k)
        except AssetError as e:
            e.file = e.file or self.doc.file
            raise

    return wrapper


class Skeleton:
    """A hierarchy bound to its asset: the arrays plus rest/animated states."""

    def __init__(self, asset: Asset, hierarchy: Hierarchy):
        self.asset = asset
        self.hierarchy = hierarchy

    def __len__(self) -> int:
        return len(self.hierarchy)

    # the hierarchy's arrays, read through (see model.hierarchy.Hierarchy)
    @property
    def kind(self) -> str:
        """``"skin"``, ``"scene"`` or ``"ancestors"``."""
        return self.hierarchy.kind

    @property
    def skin(self) -> int | None:
        """The skin index (None for the scene hierarchy)."""
        return self.hierarchy.skin

    @property
    def name(self) -> str | None:
        return self.hierarchy.name

    @property
    def names(self) -> tuple[str, ...]:
        """Node names in flat (depth-sorted) order."""
        return self.hierarchy.names

    @property
    def nodes(self) -> np.ndarray:
        """glTF node index of each flat position."""
        return self.hierarchy.nodes

    @property
    def parents(self) -> np.ndarray:
        """Flat parent of each node, -1 for roots; ``parents[i] < i``."""
        return self.hierarchy.parents

    @property
    def depth(self) -> np.ndarray:
        return self.hierarchy.depth

    @property
    def levels(self) -> np.ndarray:
        """Offsets of each depth level in the flat order."""
        return self.hierarchy.levels

    @property
    def joint(self) -> np.ndarray:
        """False for non-joint nodes kept in a skin's tree."""
        return self.hierarchy.joint

    @property
    def anchors(self) -> np.ndarray:
        """The glTF parent of each root (else -1): what its local is relative to."""
        return self.hierarchy.anchors

    @property
    def roots(self) -> np.ndarray:
        return self.hierarchy.roots

    def flat_index(self, node: int) -> int | None:
        """The flat position of glTF node ``node`` (None when not in this hierarchy)."""
        return self.hierarchy.flat_index(node)

    def children(self) -> list[list[int]]:
        """Flat children of each flat node."""
        return self.hierarchy.children()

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

    def extent(self) -> float:
        """The skeleton's size: the largest side of the bounding box of its joints' rest world
        positions (of all its nodes when none is a joint: a scene without skins); 0 for a single
        point. What motion is measured against (``Asset.moved``); `check` sizes its findings
        by the same box, or by the skinned mesh's if larger."""
        pos = self.world()[0][:, :3, 3]
        joint = np.asarray(self.joint, dtype=bool)
        pos = pos[joint] if joint.any() else pos
        pos = pos[np.isfinite(pos).all(axis=-1)]
        return float(np.ptp(pos, axis=0).max()) if len(pos) else 0.0

    def skin_joints(self) -> list[int]:
        if self.skin is None:
            raise UsageError("the scene hierarchy has no skin joints")
        return self.asset.skin_joints(self.skin)

    def inverse_bind_matrices(self) -> np.ndarray:
        return self.asset.inverse_bind_matrices(self.skin)

    def skinning(self, world: np.ndarray) -> np.ndarray:
        """world(j)·IBM(j) for the skin's joints, in skin joint order: (F, J, 4, 4)."""
        flat = [self.hierarchy.flat_index(j) for j in self.skin_joints()]
        return world[..., flat, :, :] @ self.inverse_bind_matrices()  # type: ignore[index]  # a skeleton holds its joints


class Asset:
    """A loaded glTF asset: the document's reader, raising the first fatal diagnostic
    of every part a request uses (the node graph and rest pose at once, the rest on use)."""

    def __init__(self, doc: Document):
        self.doc = doc
        self.reader = reader = Reader(doc)
        try:
            self.input_files = doc.check_uris()  # refuses remote/escaping URIs; reads nothing
        except AssetError as e:
            e.file = e.file or doc.file
            raise
        self.graph = reader.graph
        reader.raise_first("graph")
        self.rest = reader.rest
        reader.raise_first("rest")
        for key in ("skins", "scenes"):
            if key in doc.json and not isinstance(doc.json[key], list):
                raise AssetError(
                    f"expected an array, got {_show(doc.json[key])}", f"/{key}", doc.file
                )
        reader.require_header()  # after the structure: its errors are the more precise
        self.nskins = reader.count("skins")

    @property
    def path(self) -> str:
        return self.doc.file

    # ------------------------------------------------------------ hierarchies
    def skin_joints(self, s: int) -> list[int]:
        joints = self.reader.skin_joints(s)
        self.reader.raise_first(("skin", s))
        return joints  # type: ignore[return-value]  # no None once nothing was raised

    def skin_index(self, which: int | str) -> int:
        names = [self._skin_name(i) for i in range(self.nskins)]
        return _pick("skin", which, names, self.path)

    def _skin_name(self, i: int) -> str:
        v = self.reader.item("skins", i).get("name")
        return v if isinstance(v, str) else ""

    def skeleton(self, which: int | str = 0) -> Skeleton:
        """The hierarchy of one skin (by index or name)."""
        s = self.skin_index(which)
        return Skeleton(self, skin_hierarchy(self.reader, self.graph, s, self.skin_joints(s)))

    def scene_hierarchy(self) -> Skeleton:
        """Every node of the default scene (all root nodes if there is none)."""
        joints: set[int] = set()
        for s in range(self.nskins):
            joints.update(self.skin_joints(s))
        roots = self.reader.part("scene", lambda d: scene_roots(self.reader, d))
        self.reader.raise_first("scene")
        return Skeleton(self, scene_hierarchy(self.reader, roots, joints))

    def skeletons(self) -> list[Skeleton]:
        return [self.skeleton(s) for s in range(self.nskins)]

    # ------------------------------------------------------------ animations
    @property
    def clips(self) -> list[Clip]:
        clips = self.reader.clips
        self.reader.raise_first("clips")
        return clips

    def animation(self, which: int | str) -> Clip:
        return self.clips[_pick("animation", which, [c.name or "" for c in self.clips], self.path)]

    def moved(self, clip: Clip, skeletons: list[Skeleton] | None = None) -> dict[int, set[str]]:
        """{node: paths} the clip really moves, in each of ``skeletons`` (default: every skin's)
        measured against that skeleton's extent (``Clip.kinds``): what `tree --animation`
        and `info`'s "joints moved" list."""
        out: dict[int, set[str]] = {}
        for sk in self.skeletons() if skeletons is None else skeletons:
            for n, paths in clip.kinds(self.rest, sk.extent(), set(sk.nodes.tolist())).items():
                out.setdefault(n, set()).update(paths)
        return out

    def node_world(
        self, node: int, times=None, animation=None, pose=None, within: Hierarchy | None = None
    ) -> np.ndarray:
        """Global transform of any glTF node, (F, 4, 4), under the same animation and pose
        (``pose`` keyed by the nodes of ``within``, default the scene hierarchy)."""
        if pose is not None and within is None:
            within = self.scene_hierarchy().hierarchy
        t, clip, frames = self._request(times, animation, pose, within)
        return self._node_world(node, t, clip, frames)

    def _node_world(self, node: int, t, clip: Clip | None, frames: list[dict] | None) -> np.ndarray:
        """``node_world`` of already resolved pose frames."""
        anc = ancestor_hierarchy(self.graph, np.array([node]))
        w = solve_fk(anc.parents, self._pose_locals(anc, t, clip, frames))
        return w[:, anc.flat_index(node)]

    # ------------------------------------------------------------ states
    @_with_file
    def local_pose(
        self,
        h: Hierarchy,
        times=None,
        animation: Clip | int | str | None = None,
        pose: Sequence[dict] | dict | None = None,
    ) -> np.ndarray:
        """(F, N, 4, 4) locals of ``h``: rest, animated at ``times``, then ``pose`` applied.

        ``pose`` is a list of frames (or one frame), each {joint: entry} keyed by joint name or
        glTF node index, entries as in pose files ("translation", "rotation", "scale", "euler",
        "matrix"); validated like a pose file. One time with N frames gives N frames at that
        time, N times with one frame N frames; otherwise their counts must match.
        """
        t, clip, frames = self._request(times, animation, pose, h)
        return self._pose_locals(h, t, clip, frames)

    def _request(self, times, animation, pose, h: Hierarchy | None):
        """(times, clip, pose frames); ``h`` is where the pose is keyed (given with a pose)."""
        from .pose import resolve, validate_frames

        clip = self.animation(animation) if isinstance(animation, (int, str)) else animation
        t = None if times is None else np.atleast_1d(np.asarray(times, dtype=np.float64))
        if clip is not None and t is None:
            t = np.array([clip.time_range[0]])
        frames = None if pose is None or h is None else resolve(validate_frames(pose), h)
        return t, clip, frames

    def _pose_locals(
        self, h: Hierarchy, t, clip: Clip | None, pose: list[dict] | None
    ) -> np.ndarray:
        frames = frame_count(None if t is None else len(t), None if pose is None else len(pose))
        if frames * max(len(h), 1) > MAX_MATRICES:
            raise UsageError(
                f"{frames:,} frames × {len(h):,} nodes is more than {MAX_MATRICES:,} matrices"
            )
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
            trs = {
                "translation": np.repeat(rest.t[idx][None], b - a, 0),
                "rotation": np.repeat(rest.r[idx][None], b - a, 0),
                "scale": np.repeat(rest.s[idx][None], b - a, 0),
            }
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
                transforms.compose_into(
                    out[a:b], cols, trs["translation"], trs["rotation"], trs["scale"]
                )
        for f, k, m in mats:
            out[f, cols[k]] = m
        return out

    @_with_file
    def inverse_bind_matrices(self, s: int) -> np.ndarray:
        from ..file.accessors import read_accessor

        joints = self.skin_joints(s)
        ptr = f"/skins/{s}/inverseBindMatrices"
        skin = self.reader.item("skins", s)
        if "inverseBindMatrices" not in skin:
            return np.broadcast_to(np.eye(4), (len(joints), 4, 4)).copy()
        acc, d = reference(
            skin["inverseBindMatrices"], ptr, self.reader.count("accessors"), "accessors"
        )
        if d:
            raise d.error(self.path)
        assert acc is not None  # reference() gives an index or a diagnostic
        m = read_accessor(self.doc, acc)
        if m.shape[1:] != (4, 4):
            raise AssetError("inverseBindMatrices must be a MAT4 accessor", ptr)
        if len(m) < len(joints):
            raise AssetError(f"{len(m)} inverse bind matrices for {len(joints)} joints", ptr)
        m = m[: len(joints)]
        bad = np.flatnonzero(~np.isfinite(m).all(axis=(1, 2)))
        if bad.size:
            raise AssetError(
                f"inverse bind matrix {int(bad[0])} holds NaN or infinity", f"/accessors/{acc}"
            )
        return m


_FRAME_CHUNK = 2048


def frame_count(times: int | None, poses: int | None) -> int:
    """Frames of a request: one time with N poses is N frames at that time, N times with
    one pose N frames; other counts must match."""
    counts = [c for c in (times, poses) if c is not None]
    if not counts:
        return 1
    frames = max(counts)
    if any(c not in (1, frames) for c in counts):
        raise UsageError(
            f"{poses} pose frames do not match {times} times "
            "(give one time, one pose frame, or as many of each)"
        )
    return frames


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
    raise UsageError(
        f"{at}no {kind} named {which!r}{hint}"
        + (
            f"; {kind if len(listed) == 1 else kind + 's'}: {', '.join(listed)}"
            if listed and not hint
            else ""
        )
    )


def hierarchies(asset: Asset, skin=None, scene: bool = False) -> list[Skeleton]:
    """The hierarchies a command shows: one skin, the scene, or every skin (the scene if none)."""
    if scene:
        return [asset.scene_hierarchy()]
    if skin is not None:
        return [asset.skeleton(skin)]
    return asset.skeletons() or [asset.scene_hierarchy()]


def load(path: str | os.PathLike, *, allow_outside: bool = False) -> Asset:
    """Read a .gltf or .glb file. Raises :class:`AssetError` on bad input."""
    return Asset(Document(path, allow_outside=allow_outside))
