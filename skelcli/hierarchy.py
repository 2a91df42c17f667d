"""Hierarchies: flat, depth-sorted arrays of nodes (relationships only).

``parents[i] < i`` always holds; nodes are ordered level by level (depth 0, then 1, ...)
and by glTF node index within a level, so ``levels[d]:levels[d+1]`` is depth ``d``.
"""
from __future__ import annotations

import functools
from collections import deque
from dataclasses import dataclass

import numpy as np

from . import bulk
from .document import Document, get_list, get_obj, get_str, index, is_int
from .errors import AssetError


@dataclass(frozen=True)
class Hierarchy:
    """A flat hierarchy resource. ``anchors[i]`` is the glTF parent of root ``i`` (else -1):
    the node whose global transform the root's local is relative to."""

    kind: str  # "skin" | "scene" | "ancestors"
    skin: int | None
    name: str | None
    names: tuple[str, ...]
    nodes: np.ndarray
    parents: np.ndarray
    depth: np.ndarray
    levels: np.ndarray
    joint: np.ndarray
    anchors: np.ndarray

    def __len__(self) -> int:
        return len(self.nodes)

    @property
    def roots(self) -> np.ndarray:
        return np.flatnonzero(self.parents < 0)

    def flat_index(self, node: int) -> int | None:
        return self._flat_of.get(int(node))

    @functools.cached_property
    def _flat_of(self) -> dict[int, int]:
        """glTF node -> flat index (built once: O(1) lookups for 100k-joint skins)."""
        return {int(n): i for i, n in enumerate(self.nodes.tolist())}

    def children(self) -> list[list[int]]:
        kids: list[list[int]] = [[] for _ in range(len(self))]
        for i, p in enumerate(self.parents.tolist()):
            if p >= 0:
                kids[p].append(i)
        return kids


class NodeGraph:
    """The glTF node graph: a validated parent for every node (one pass, no recursion)."""

    def __init__(self, doc: Document):
        nodes = doc.array("nodes")
        n = len(nodes)
        fast = bulk.child_lists(nodes) if bulk.all_dicts(nodes) else None
        if fast is not None:  # every reference valid: the per-node loop would find nothing
            self.parent, self.children = fast
            self.names = bulk.names(nodes)
            depth = bulk.depths(self.parent)
            self.depth = depth if depth is not None else self._depths(n)  # a loop: the precise error
            return
        parent = [-1] * n
        kids: list[list[int]] = [[] for _ in range(n)]
        for i in range(n):
            node = get_obj(nodes, i, "/nodes")
            for k, c in enumerate(get_list(node, "children", f"/nodes/{i}")):
                ptr = f"/nodes/{i}/children/{k}"
                c = index(c, ptr, n, "nodes")
                if c == i:
                    raise AssetError(f"node {i} lists itself as a child (node loop)", ptr)
                if parent[c] != -1:
                    raise AssetError(f"node {c} has two parents (nodes {parent[c]} and {i})", ptr)
                parent[c] = i
                kids[i].append(c)
        self.parent = np.array(parent, dtype=np.int64)
        self.children = kids
        self.names = [_name(nodes[i]) for i in range(n)]
        self.depth = self._depths(n)

    def _depths(self, n: int) -> np.ndarray:
        depth = np.full(n, -1, dtype=np.int64)
        queue = deque(i for i in range(n) if self.parent[i] < 0)
        for r in queue:
            depth[r] = 0
        while queue:
            i = queue.popleft()
            for c in self.children[i]:
                depth[c] = depth[i] + 1
                queue.append(c)
        if (depth < 0).any():
            bad = int(np.flatnonzero(depth < 0)[0])
            raise AssetError(f"node loop: node {bad} is its own ancestor", f"/nodes/{bad}")
        return depth

    def __len__(self) -> int:
        return len(self.parent)

    def ancestors(self, node: int) -> list[int]:
        out, p = [], int(self.parent[node])
        while p >= 0:
            out.append(p)
            p = int(self.parent[p])
        return out

    def subset(self, members: np.ndarray, kind: str, skin: int | None, name: str | None,
               joints: set[int] | None = None) -> Hierarchy:
        """The depth-sorted hierarchy of the node set ``members`` (a boolean mask)."""
        nodes = np.flatnonzero(members)
        gp = self.parent[nodes]
        inside = gp >= 0
        inside[inside] = members[gp[inside]]
        hparent = np.where(inside, gp, -1)
        # depth inside the subset: pointer jumping over the in-subset parents
        sub_parent = np.full(len(self), -1, dtype=np.int64)
        sub_parent[nodes] = hparent
        depth = bulk.depths(sub_parent)[nodes]
        order = np.lexsort((nodes, depth))
        nodes, depth, hparent = nodes[order], depth[order], hparent[order]
        flat = np.full(len(self), -1, dtype=np.int64)
        flat[nodes] = np.arange(len(nodes))
        parents = np.where(hparent >= 0, flat[np.maximum(hparent, 0)], -1)
        anchors = np.where(parents < 0, self.parent[nodes], -1)
        levels = np.searchsorted(depth, np.arange(int(depth.max(initial=-1)) + 2))
        jmask = np.zeros(len(self), dtype=bool)
        jlist = [int(j) for j in (joints or ()) if 0 <= int(j) < len(self)]
        jmask[np.array(jlist, dtype=np.int64)] = True
        joint = jmask[nodes]
        return Hierarchy(kind, skin, name, tuple(self.names[i] for i in nodes.tolist()),
                         nodes, parents, depth, levels, joint, anchors)


def _name(node: dict) -> str:
    v = node.get("name")
    return v if isinstance(v, str) else ""


def skin_joints(doc: Document, s: int, nnodes: int) -> list[int]:
    skin = get_obj(doc.array("skins"), s, "/skins")
    joints = get_list(skin, "joints", f"/skins/{s}")
    if not joints:
        raise AssetError("skin has no joints", f"/skins/{s}/joints")
    return [index(j, f"/skins/{s}/joints/{k}", nnodes, "nodes") for k, j in enumerate(joints)]


def skin_members(graph: NodeGraph, joints: list[int]) -> np.ndarray:
    """Mask of the smallest subtree (forest) holding all ``joints``: every node on a path
    from a joint up to the lowest common ancestor of the joints of its tree."""
    n = len(graph)
    marked = np.zeros(n, dtype=bool)
    marked_kids = np.zeros(n, dtype=np.int64)
    jset = set(joints)
    tops = []
    for j in joints:
        if marked[j]:
            continue
        marked[j] = True
        p = int(graph.parent[j])
        while p >= 0:
            marked_kids[p] += 1
            if marked[p]:
                break
            marked[p] = True
            p = int(graph.parent[p])
        else:
            tops.append(_top(graph, j))
    # descend from each tree's top while the node is a lone non-joint link
    for top in set(tops):
        r = top
        while r not in jset and marked_kids[r] == 1:
            marked[r] = False
            r = next(c for c in graph.children[r] if marked[c])
    return marked


def _top(graph: NodeGraph, j: int) -> int:
    while graph.parent[j] >= 0:
        j = int(graph.parent[j])
    return j


def skin_hierarchy(doc: Document, graph: NodeGraph, s: int) -> Hierarchy:
    joints = skin_joints(doc, s, len(graph))
    name = get_str(get_obj(doc.array("skins"), s, "/skins"), "name", f"/skins/{s}")
    return graph.subset(skin_members(graph, joints), "skin", s, name, set(joints))


def scene_roots(doc: Document, graph: NodeGraph) -> tuple[int | None, list[int]]:
    """(scene index, root nodes) of the default scene; all graph roots if there is none."""
    scenes = doc.array("scenes")
    if not scenes:
        return None, [i for i in range(len(graph)) if graph.parent[i] < 0]
    s = doc.json.get("scene", 0)
    s = index(s, "/scene", len(scenes), "scenes") if "scene" in doc.json else 0
    scene = get_obj(scenes, s, "/scenes")
    roots = get_list(scene, "nodes", f"/scenes/{s}")
    return s, [index(r, f"/scenes/{s}/nodes/{k}", len(graph), "nodes") for k, r in enumerate(roots)]


def scene_hierarchy(doc: Document, graph: NodeGraph, joints: set[int]) -> Hierarchy:
    s, roots = scene_roots(doc, graph)
    members = bulk.reachable(graph.parent, roots)  # every node at or below the scene's nodes
    name = None
    if s is not None:
        name = get_str(get_obj(doc.array("scenes"), s, "/scenes"), "name", f"/scenes/{s}")
    return graph.subset(members, "scene", None, name, joints)


def ancestor_hierarchy(graph: NodeGraph, anchors: np.ndarray) -> Hierarchy:
    """Every node above the given anchors (inclusive), to compute their global transforms."""
    members = np.zeros(len(graph), dtype=bool)
    for a in set(int(x) for x in anchors.tolist() if x >= 0):
        while a >= 0 and not members[a]:
            members[a] = True
            a = int(graph.parent[a])
    return graph.subset(members, "ancestors", None, None)


def depth_sorted(parents: np.ndarray) -> bool:
    p = np.asarray(parents)
    return bool(p.ndim == 1 and (p < np.arange(len(p))).all() and (p >= -1).all())


__all__ = ["Hierarchy", "NodeGraph", "skin_hierarchy", "scene_hierarchy", "is_int", "depth_sorted"]
