"""Hierarchies: flat, depth-sorted arrays of nodes (relationships only).

``parents[i] < i`` always holds; nodes are ordered level by level (depth 0, then 1, ...)
and by glTF node index within a level, so ``levels[d]:levels[d+1]`` is depth ``d``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..file.document import _show
from . import bulk
from .diagnostics import diagnostic, reference

if TYPE_CHECKING:
    from .reader import Reader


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
    """The glTF node graph as a forest: a parent for every node (one pass, no recursion).

    Tolerant, as the glTF-Validator reads it: a node listed by two parents keeps the last,
    a loop is cut at its smallest node, invalid references are skipped. Each of these is a
    diagnostic (SK104, SK103, SK101/SK102); the loader raises the first.
    ``parent`` is the forest, ``listed`` the parents as written (loops included)."""

    def __init__(self, reader: Reader, diags: list):
        nodes = reader.array("nodes")
        if "nodes" in reader.json and not isinstance(reader.json["nodes"], list):
            diags.append(
                diagnostic("SK102", "/nodes", expected="an array", got=_show(reader.json["nodes"]))
            )
        n = len(nodes)
        dicts = bulk.all_dicts(nodes)
        self.names = bulk.names(nodes) if dicts else [_name(v) for v in nodes]
        fast = bulk.child_lists(nodes) if dicts else None
        if (
            fast is not None
        ):  # every reference valid, one parent each: nothing to diagnose but loops
            parent, self.children = fast
        else:
            parent, self.children = self._read(nodes, diags)
        self.listed = parent
        self.loop = np.zeros(n, dtype=bool)
        depth = bulk.depths(parent)
        if depth is None:  # a loop: cut it, so what remains is a forest
            self.loop = _loops(parent)
            parent = parent.copy()
            parent[_cut_points(parent, self.loop)] = -1
            self.children = [
                [c for c in kids if parent[c] == i] for i, kids in enumerate(self.children)
            ]
            for i in np.flatnonzero(self.loop).tolist():
                diags.append(diagnostic("SK103", f"/nodes/{i}", node=_label(self.names, i)))
            depth = bulk.depths(parent)
        assert depth is not None  # no loop is left
        self.parent = parent
        self.depth = depth
        self.order = np.lexsort((np.arange(n), depth))  # depth-sorted: parents first

    def _read(self, nodes: list, diags: list) -> tuple[np.ndarray, list[list[int]]]:
        n = len(nodes)
        parent = np.full(n, -1, dtype=np.int64)
        kids: list[list[int]] = [[] for _ in range(n)]
        for i, node in enumerate(nodes):
            if not isinstance(node, dict):
                diags.append(
                    diagnostic("SK102", f"/nodes/{i}", expected="an object", got=_show(node))
                )
                continue
            children = node.get("children", [])
            if not isinstance(children, list):
                diags.append(
                    diagnostic(
                        "SK102", f"/nodes/{i}/children", expected="an array", got=_show(children)
                    )
                )
                continue
            for k, v in enumerate(children):
                ptr = f"/nodes/{i}/children/{k}"
                c, d = reference(v, ptr, n, "nodes")
                if d:
                    diags.append(d)
                    continue
                assert c is not None  # reference() gives an index or a diagnostic
                old = int(parent[c])
                if old != -1:  # also a node listed twice by one parent
                    diags.append(
                        diagnostic("SK104", ptr, node=_label(self.names, c), old=old, new=i)
                    )
                    kids[old].remove(c)
                parent[c] = i
                kids[i].append(c)
        return parent, kids

    def __len__(self) -> int:
        return len(self.parent)

    def ancestors(self, node: int) -> list[int]:
        out, p = [], int(self.parent[node])
        while p >= 0:
            out.append(p)
            p = int(self.parent[p])
        return out

    def subset(
        self,
        members: np.ndarray,
        kind: str,
        skin: int | None,
        name: str | None,
        joints: set[int] | None = None,
    ) -> Hierarchy:
        """The depth-sorted hierarchy of the node set ``members`` (a boolean mask)."""
        nodes = np.flatnonzero(members)
        gp = self.parent[nodes]
        inside = gp >= 0
        inside[inside] = members[gp[inside]]
        hparent = np.where(inside, gp, -1)
        # depth inside the subset: pointer jumping over the in-subset parents
        sub_parent = np.full(len(self), -1, dtype=np.int64)
        sub_parent[nodes] = hparent
        sub_depth = bulk.depths(sub_parent)
        assert sub_depth is not None  # a subset of a forest is a forest
        depth = sub_depth[nodes]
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
        return Hierarchy(
            kind,
            skin,
            name,
            tuple(self.names[i] for i in nodes.tolist()),
            nodes,
            parents,
            depth,
            levels,
            joint,
            anchors,
        )


def _name(node) -> str:
    v = node.get("name") if isinstance(node, dict) else None
    return v if isinstance(v, str) else ""


def _label(names: list[str], i: int) -> str:
    return f"node {i} {names[i]!r}" if names[i] else f"node {i}"


def _loops(parent: np.ndarray) -> np.ndarray:
    """Nodes that lie on a cycle of the parent function (iterative colouring)."""
    n = len(parent)
    state = np.zeros(n, dtype=np.int8)  # 0 new, 1 on the current path, 2 done
    loop = np.zeros(n, dtype=bool)
    plist = parent.tolist()
    for s in range(n):
        path = []
        i = s
        while i >= 0 and state[i] == 0:
            state[i] = 1
            path.append(i)
            i = plist[i]
        if i >= 0 and state[i] == 1:  # closed a cycle at i
            loop[path[path.index(i) :]] = True
        state[path] = 2
    return loop


def _cut_points(parent: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """One node per cycle (its smallest index) becomes a root."""
    cut = np.zeros(len(parent), dtype=bool)
    seen = np.zeros(len(parent), dtype=bool)
    plist = parent.tolist()
    for s in np.flatnonzero(loop).tolist():
        if seen[s]:
            continue
        cyc, i = [], s
        while not seen[i]:
            seen[i] = True
            cyc.append(i)
            i = plist[i]
        cut[min(cyc)] = True
    return cut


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


def skin_hierarchy(reader: Reader, graph: NodeGraph, s: int, joints: list[int]) -> Hierarchy:
    name = reader.item("skins", s).get("name")
    name = name if isinstance(name, str) else None
    return graph.subset(skin_members(graph, joints), "skin", s, name, set(joints))


def scene_roots(reader: Reader, diags: list) -> tuple[int | None, list[int]]:
    """(scene index, root nodes) of the default scene; all graph roots if there is none."""
    graph = reader.graph
    scenes = reader.array("scenes")
    if not scenes:
        return None, [i for i in range(len(graph)) if graph.parent[i] < 0]
    s = 0
    if "scene" in reader.json:
        ref, d = reference(reader.json["scene"], "/scene", len(scenes), "scenes")
        if d:
            diags.append(d)
            return None, []
        assert ref is not None  # reference() gives an index or a diagnostic
        s = ref
    roots: list[int] = []
    scene = reader.array("scenes")[s] if s < len(scenes) else None
    if not isinstance(scene, dict):
        diags.append(diagnostic("SK102", f"/scenes/{s}", expected="an object", got=_show(scene)))
        return None, []
    for key, want, what in (("name", str, "a string"), ("nodes", list, "an array")):
        if key in scene and not isinstance(scene[key], want):
            diags.append(
                diagnostic("SK102", f"/scenes/{s}/{key}", expected=what, got=_show(scene[key]))
            )
    for k, r in enumerate(reader.array("nodes", scene)):
        i, d = reference(r, f"/scenes/{s}/nodes/{k}", len(graph), "nodes")
        if d:
            diags.append(d)
        elif i is not None:
            roots.append(i)
    return s, roots


def scene_hierarchy(
    reader: Reader, roots: tuple[int | None, list[int]], joints: set[int]
) -> Hierarchy:
    s, nodes = roots
    graph = reader.graph
    members = bulk.reachable(graph.parent, nodes)  # every node at or below the scene's nodes
    name = reader.item("scenes", s).get("name") if s is not None else None
    return graph.subset(members, "scene", None, name if isinstance(name, str) else None, joints)


def ancestor_hierarchy(
    graph: NodeGraph, anchors: np.ndarray, joints: set[int] | None = None
) -> Hierarchy:
    """Every node above the given anchors (inclusive), to compute their global transforms."""
    members = np.zeros(len(graph), dtype=bool)
    parent = graph.parent.tolist()
    for a in {int(x) for x in np.asarray(anchors).tolist() if x >= 0}:
        while a >= 0 and not members[a]:
            members[a] = True
            a = parent[a]
    return graph.subset(members, "ancestors", None, None, joints)


def nearest_joint_parent(parents: np.ndarray, joint: np.ndarray) -> np.ndarray:
    """For each node, its nearest ancestor that is a joint (-1 if none); parents[i] < i."""
    out = np.full(len(parents), -1, dtype=np.int64)
    for i, p in enumerate(parents.tolist()):
        if p >= 0:
            out[i] = p if joint[p] else out[p]
    return out
