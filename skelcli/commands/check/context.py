"""What every rule family reads: the document's one reader, plus the caches the
families share (rest worlds, sampled tracks) as cached properties.

Nothing here raises on bad input: the reader resolves references or gives None, cuts
loops and double parents so a tree remains, and keeps its diagnostics, which
``lint_file`` reports as findings with the rules' own.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ...file.document import Document
from ...file.fp import quiet
from ...model.diagnostics import Diagnostic
from ...model.reader import Reader
from ...model.sampling import sample_valid
from ...rules import BY_CODE, FLOOR, RANK, VISIBLE
from .findings import Finding, Options


@dataclass
class Track:
    """A decodable channel: (node, path) driven by valid keys."""

    anim: int
    channel: int
    node: int
    path: str
    times: np.ndarray
    values: np.ndarray  # (K, C), or (3K, C) for CUBICSPLINE
    interp: str

    def sample(self, t: np.ndarray) -> np.ndarray:
        return sample_valid(
            self.times, self.values, self.interp, t, rotation=self.path == "rotation"
        )


class Subset:
    """Every joint and all its ancestors as one depth-sorted hierarchy (for ``solve_fk``),
    with ``flat`` mapping glTF nodes to flat indices (-1: not in it)."""

    def __init__(self, reader: Reader):
        from ...model.hierarchy import ancestor_hierarchy

        joints = np.array(sorted(reader.joint_nodes), dtype=np.int64)
        h = ancestor_hierarchy(reader.graph, joints, joints=set(joints.tolist()))
        self.hierarchy = h
        self.nodes, self.parents, self.joint = h.nodes, h.parents, h.joint
        self.flat = np.full(len(reader.graph), -1, dtype=np.int64)
        self.flat[h.nodes] = np.arange(len(h.nodes))


class Ctx:
    """One file under check."""

    def __init__(self, doc: Document, opts: Options):
        self.doc = doc
        self.reader = Reader(doc)
        self.json: dict = doc.json
        self.opts = opts
        self.findings: list[Finding] = []
        self.geometry: object = (
            None  # magnitude.geometry(ctx): finding sizes, made when a sized rule fires
        )
        # skins whose SK305 was reported -> what it measured (the skin family runs before meshes)
        self.bind_mismatch: dict = {}
        # The reader's view, bound once: the families call these hundreds of times per file.
        r = self.reader
        self.arr, self.item, self.count, self.ref = r.array, r.item, r.count, r.ref
        self.accessor, self.read, self.label, self.skin_joints = (
            r.accessor,
            r.read,
            r.label,
            r.skin_joints,
        )

    # ------------------------------------------------------------ findings
    def add(
        self,
        code: str,
        ptr: str,
        *,
        severity: str | None = None,
        magnitude: float | None = None,
        related_nodes: tuple[int, ...] = (),
        **fields,
    ) -> None:
        """One finding, its message formatted from ``fields``; ``related_nodes``: the nodes a
        finding about a whole skin concerns (the pictures circle them)."""
        rule = BY_CODE[code]
        try:
            msg = rule.message.format(**fields)
        except (KeyError, ValueError, IndexError):
            msg = rule.description
        self.findings.append(
            Finding(
                code,
                severity or rule.severity,
                ptr,
                msg,
                rule.gltf_validator,
                magnitude,
                related_nodes,
            )
        )

    def limit(self, code: str) -> float:
        """The noise threshold of a rule: its own from ``thresholds`` if set, else ``--tolerance``
        if given, else the rule's default."""
        if code in self.opts.thresholds:
            return self.opts.thresholds[code]
        if self.opts.tolerance is not None:
            return self.opts.tolerance
        lim = BY_CODE[code].limit
        if lim is None:
            raise ValueError(f"{code} has no noise threshold")
        return float(lim)

    def add_sized(self, code: str, ptr: str, disp: float, extent: float, **fields) -> None:
        """A finding whose severity follows its size: not reported below FLOOR x extent (unless
        the user set the rule's threshold), info below VISIBLE x extent, else the rule's.
        ``related_nodes`` among ``fields``: see ``add``."""
        related_nodes = tuple(fields.pop("related_nodes", ()))
        frac = float(disp) / extent if extent > 0 else 0.0
        if frac < FLOOR and self.opts.tolerance is None and code not in self.opts.thresholds:
            return  # nothing can see it: float32 noise of a clean export
        sev = BY_CODE[code].severity
        if frac < VISIBLE and RANK[sev] > RANK["info"]:
            sev = "info"
        self.add(
            code,
            ptr,
            severity=sev,
            magnitude=frac,
            related_nodes=related_nodes,
            disp=float(disp),
            frac=frac,
            **fields,
        )

    def report(self, d: Diagnostic) -> None:
        rule = BY_CODE[d.code]
        self.findings.append(
            Finding(d.code, rule.severity, d.pointer, d.message, rule.gltf_validator)
        )

    # ------------------------------------------------------------ the reader's view
    # arr, item, count, ref, accessor, read, label, skin_joints: the reader's methods (__init__)
    def node_name(self, i: int) -> str:
        names = self.reader.graph.names
        return names[i] if 0 <= i < len(names) else ""

    @property
    def joint_nodes(self) -> set[int]:
        return self.reader.joint_nodes

    @property
    def graph(self):
        return self.reader.graph

    @property
    def rest(self):
        return self.reader.rest

    # ------------------------------------------------------------ shared caches
    @functools.cached_property
    def quantized_meshes(self) -> set[int]:
        """Meshes whose POSITION is stored as integers (KHR_mesh_quantization)."""
        from ...model.skinning import quantized_meshes

        return quantized_meshes(self.reader)

    def quantized_skin(self, s: int) -> bool:
        """Skin ``s`` skins a mesh with quantized positions."""
        from ...model.skinning import quantized_skin

        return quantized_skin(self.reader, s, self.quantized_meshes)

    @functools.cached_property
    def rest_world(self) -> tuple[Subset, np.ndarray]:
        """(subset, rest world transforms) of joints and their ancestors, rotations unit."""
        from ...model.fk import solve_fk

        sub = Subset(self.reader)
        with quiet():
            world = solve_fk(sub.parents, self.rest.local_unit[sub.nodes])
        return sub, world

    @functools.cached_property
    def tracks(self) -> list[Track]:
        """Channels that can be sampled (valid, strictly increasing keys)."""
        out = []
        increasing: dict[int, bool] = {}  # per key-time array: channels share their sampler's input
        for clip in self.reader.clips:
            for ch in clip.channels:
                s = clip.track(ch, strict=False)
                if s is None or len(s.times) == 0:
                    continue
                ok = increasing.get(id(s.times))
                if ok is None:
                    ok = increasing[id(s.times)] = bool((s.times[1:] > s.times[:-1]).all())
                if not ok:
                    continue
                out.append(
                    Track(
                        clip.index, ch.index, ch.node, ch.path, s.times, s.values, s.interpolation
                    )
                )
        return out
