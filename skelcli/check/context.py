"""The lenient view of one glTF document that every rule family reads.

Unlike the loader, nothing here raises on bad input: references are resolved or
``None``, loops and double parents are cut so a tree remains, and decoding failures
become findings. Rule families only ask; the ``structure`` family reports.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..document import Document, is_int, is_number
from ..errors import AssetError
from .rules import BY_CODE

TRS_DEFAULT = {"translation": (0.0, 0.0, 0.0), "rotation": (0.0, 0.0, 0.0, 1.0), "scale": (1.0, 1.0, 1.0)}
TRS_WIDTH = {"translation": 3, "rotation": 4, "scale": 3, "matrix": 16}


@dataclass(frozen=True)
class Finding:
    code: str
    severity: str
    pointer: str
    message: str
    gltf_validator: str | None

    @property
    def name(self) -> str:
        return BY_CODE[self.code].name


@dataclass
class Options:
    tolerance: float = 1e-5
    max_joints: int = 256
    max_depth: int = 64
    allow_outside: bool = False


@dataclass
class Graph:
    """Parents (the last listing wins, like the validator), cut into a forest."""

    parent: np.ndarray  # as written (may contain loops)
    tree: np.ndarray  # loops cut: a valid forest
    children: list[list[int]]  # of ``tree``
    loop: np.ndarray  # bool: node lies on a loop
    order: np.ndarray  # depth-sorted node order of ``tree``
    depth: np.ndarray  # depth in ``tree`` (root = 0)
    overrides: list[tuple[str, int, int, int]] = field(default_factory=list)  # (ptr, child, old, new)


def as_index(v: Any) -> int | None:
    """A non-negative integer, also when written as a float (``1.0``, as the validator allows)."""
    if is_int(v):
        return v if v >= 0 else None
    if type(v) is float and v.is_integer() and 0 <= v < 2**53:
        return int(v)
    return None


def _float_holds(x: int | float) -> bool:
    """A float64 holds ``x`` (a 401-digit JSON integer overflows it; NaN/inf floats stay
    numbers: SK201 reports them)."""
    return type(x) is float or -(2 ** 1000) < x < 2 ** 1000


def node_label(ctx: "Ctx", i: int) -> str:
    name = ctx.node_name(i)
    return f"node {i} {name!r}" if name else f"node {i}"


class Ctx:
    """One file under check."""

    def __init__(self, doc: Document, opts: Options):
        self.doc = doc
        self.json: dict = doc.json
        self.opts = opts
        self.findings: list[Finding] = []
        self._acc: dict[int, Any] = {}
        self._data: dict[tuple[int, bool], Any] = {}
        self._graph: Graph | None = None
        self._rest = None
        self._joint_nodes: set[int] | None = None
        self._names: list[str] | None = None
        self._skin_joints: dict[int, list[int | None]] = {}

    # ------------------------------------------------------------ findings
    def add(self, code: str, ptr: str, **fields) -> None:
        rule = BY_CODE[code]
        try:
            msg = rule.message.format(**fields)
        except (KeyError, ValueError, IndexError):
            msg = rule.description
        self.findings.append(Finding(code, rule.severity, ptr, msg, rule.gltf_validator))

    def label(self, i: int) -> str:
        return node_label(self, i)

    # ------------------------------------------------------------ JSON access
    def arr(self, key: str, obj: Any = None) -> list:
        src = self.json if obj is None else obj
        v = src.get(key, []) if isinstance(src, dict) else []
        return v if isinstance(v, list) else []

    def item(self, key: str, i: int) -> dict:
        a = self.arr(key)
        v = a[i] if 0 <= i < len(a) else None
        return v if isinstance(v, dict) else {}

    def count(self, key: str) -> int:
        return len(self.arr(key))

    def ref(self, v: Any, key: str) -> int | None:
        """``v`` as a valid index into the top-level array ``key``, else None."""
        v = as_index(v)
        return v if v is not None and v < self.count(key) else None

    def node_name(self, i: int) -> str:
        if self._names is None:
            self._names = [n.get("name") if isinstance(n, dict) and isinstance(n.get("name"), str) else ""
                           for n in self.arr("nodes")]
        return self._names[i] if 0 <= i < len(self._names) else ""

    def numbers(self, obj: dict, key: str) -> list[float] | None:
        v = obj.get(key)
        if type(v) is list and len(v) == TRS_WIDTH.get(key, len(v)):
            if not all(is_number(y) and _float_holds(y) for y in v):
                return None
            return v if all(type(x) is float or type(x) is int for x in v) else [float(y) for y in v]
        return None

    # ------------------------------------------------------------ skins
    def skin_joints(self, s: int) -> list[int | None]:
        if s not in self._skin_joints:
            n = self.count("nodes")
            self._skin_joints[s] = [j if type(j) is int and 0 <= j < n else self.ref(j, "nodes")
                                    for j in self.arr("joints", self.item("skins", s))]
        return self._skin_joints[s]

    @property
    def joint_nodes(self) -> set[int]:
        if self._joint_nodes is None:
            self._joint_nodes = {j for s in range(self.count("skins")) for j in self.skin_joints(s)
                                 if j is not None}
        return self._joint_nodes

    # ------------------------------------------------------------ graph
    @property
    def graph(self) -> Graph:
        if self._graph is None:
            self._graph = build_graph(self)
        return self._graph

    @property
    def rest(self):
        if self._rest is None:
            from .frames import rest_locals

            self._rest = rest_locals(self)
        return self._rest

    # ------------------------------------------------------------ accessors
    def accessor(self, i: int | None):
        """The validated AccessorInfo of accessor ``i`` or None (reported once)."""
        if i is None:
            return None
        if i not in self._acc:
            from ..accessors import AccessorInfo

            try:
                self._acc[i] = AccessorInfo(self.doc, i)
            except AssetError as e:
                self._acc[i] = None
                self.data_error(e, i)
        return self._acc[i]

    def read(self, i: int | None, as_float: bool = True) -> np.ndarray | None:
        """Decoded data of accessor ``i``; None when it has no data to check or fails."""
        info = self.accessor(i)
        if info is None or (info.view is None and info.sparse is None):
            return None
        key = (i, as_float)
        if key not in self._data:
            from ..accessors import read_accessor

            try:
                self._data[key] = read_accessor(self.doc, i, as_float=as_float)
            except AssetError as e:
                self._data[key] = None
                if (i, not as_float) not in self._data:
                    self.data_error(e, i)
        return self._data[key]

    def data_error(self, e: AssetError, i: int) -> None:
        """One SK002 per defective place (many accessors may share a broken buffer)."""
        ptr = e.pointer or f"/accessors/{i}"
        detail = e.message if not ptr.startswith("/accessors/") else f"accessor {i}: {e.message}"
        self.add("SK002", ptr, detail=detail)


def build_graph(ctx: Ctx) -> Graph:
    nodes = ctx.arr("nodes")
    n = len(nodes)
    parent = np.full(n, -1, dtype=np.int64)
    overrides = []
    for i in range(n):
        node = nodes[i] if isinstance(nodes[i], dict) else {}
        for k, c in enumerate(ctx.arr("children", node)):
            c = ctx.ref(c, "nodes")
            if c is None or parent[c] == i:
                continue
            if parent[c] != -1:
                overrides.append((f"/nodes/{i}/children/{k}", c, int(parent[c]), i))
            parent[c] = i
    loop = _loops(parent)
    tree = parent.copy()
    tree[loop & _cut_points(parent, loop)] = -1
    children: list[list[int]] = [[] for _ in range(n)]
    for i, p in enumerate(tree.tolist()):
        if p >= 0:
            children[p].append(i)
    order, depth = _bfs(tree, children)
    return Graph(parent, tree, children, loop, order, depth, overrides)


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
            k = path.index(i)
            loop[path[k:]] = True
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


def _bfs(tree: np.ndarray, children: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    n = len(tree)
    depth = np.zeros(n, dtype=np.int64)
    order = [i for i in range(n) if tree[i] < 0]
    k = 0
    while k < len(order):
        i = order[k]
        k += 1
        for c in children[i]:
            depth[c] = depth[i] + 1
            order.append(c)
    return np.array(order, dtype=np.int64), depth
