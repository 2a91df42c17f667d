"""The rest pose: TRS of every node (matrix nodes decomposed) and the rest local matrices.

Rotations are used as written (as three.js and glTF-Transform compose them); ``local_unit``
is the same pose with rotations normalised (transforms.unit_quaternions), which the frame
rules measure so that a non-unit quaternion is reported once, by its own rule.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..file.fp import quiet
from . import bulk, transforms
from .diagnostics import numbers

if TYPE_CHECKING:
    from .reader import Reader

TRS_WIDTH = {"matrix": 16, "translation": 3, "rotation": 4, "scale": 3}


def bind_spaces(reader: Reader, s: int) -> list[np.ndarray]:
    """Spaces skin ``s``'s bind pose may be expressed in: scene space, and the global rest
    transform of the first node using the skin, without and with its own local (which skinning
    ignores); rotations normalised, singular or projective spaces left out."""
    graph, rest = reader.graph, reader.rest
    spaces = [np.eye(4)]
    for n, node in enumerate(reader.array("nodes")):
        if isinstance(node, dict) and reader.ref(node.get("skin"), "skins") == s:
            m, a = np.eye(4), int(graph.parent[n])
            while a >= 0:
                m = rest.local_unit[a] @ m
                a = int(graph.parent[a])
            for ref in (
                m,
                m @ rest.local_unit[n],
            ):  # the 4x4 determinant: a matrix node may be projective
                if np.isfinite(ref).all() and abs(np.linalg.det(ref)) > 1e-12:
                    spaces.append(ref)
            break
    return spaces


class RestPose:
    """``t`` (N, 3), ``r`` (N, 4) as written, ``s`` (N, 3), ``local`` (N, 4, 4);
    an invalid property is a diagnostic and reads as its default."""

    def __init__(self, reader: Reader, diags: list):
        nodes = reader.array("nodes")
        n = len(nodes)
        self.t = np.zeros((n, 3))
        self.r = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self.s = np.ones((n, 3))
        self.has_matrix = np.zeros(n, dtype=bool)
        self.has_rotation = np.zeros(n, dtype=bool)
        fast = []
        if bulk.all_dicts(nodes):  # one C-level pass per key (bulk.py)
            got = [bulk.numbers(nodes, k, w) for k, w in TRS_WIDTH.items()]
            fast = [v for v in got if v is not None]
        mats: dict[int, np.ndarray] = {}
        if fast and len(fast) == len(TRS_WIDTH):
            (mi, mv), *trs = fast
            for (idx, vals), arr in zip(trs, (self.t, self.r, self.s)):
                arr[idx] = vals
            self.has_rotation[trs[1][0]] = True
            mats = dict(zip(mi.tolist(), mv.reshape(-1, 4, 4).transpose(0, 2, 1)))
        else:
            mats = self._read(reader, nodes, diags)
        with quiet():  # huge (finite) values overflow: fk reports the node
            self.local = transforms.compose(self.t, self.r, self.s)
            self.local_unit = transforms.compose(
                self.t, transforms.unit_quaternions(self.r), self.s
            )
        if mats:
            idx = np.fromiter(mats, dtype=np.int64)
            m = np.stack(list(mats.values()))
            self.local[idx] = m
            self.local_unit[idx] = m
            self.has_matrix[idx] = True
            with quiet():
                self.t[idx], self.r[idx], self.s[idx] = transforms.decompose(m)

    def _read(self, reader: Reader, nodes: list, diags: list) -> dict[int, np.ndarray]:
        mats = {}
        for i, node in enumerate(nodes):
            if not isinstance(node, dict):
                continue  # the graph reports it
            ptr = f"/nodes/{i}"
            for key, width in TRS_WIDTH.items():
                if key not in node:
                    continue
                v, d = numbers(node, key, ptr, width)
                if d:
                    diags.append(d)
                    continue
                if key == "matrix":
                    mats[i] = np.array(v).reshape(4, 4).T  # glTF stores column-major
                else:
                    {"translation": self.t, "rotation": self.r, "scale": self.s}[key][i] = v
                    self.has_rotation[i] |= key == "rotation"
        return mats
