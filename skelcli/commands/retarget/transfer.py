"""World-space transfer of one clip between two prepared rigs (``prepare.Reference``).

Per mapped source bone ``b`` at times ``t``: its world rotation ``R_s(b, t)`` (FK of the whole
source, so animated joints between mapped bones count; a VRMA is read as three-vrm reads it, each
bone relative to its humanoid parent) and its turn from the T-pose ``G(b, t) = R_s · T_s(b)⁻¹``.
The target bone gets the same turn in its own frame: ``R_t(b, t) = Q · G · Q⁻¹ · T_t(b)`` with
``Q`` the rotation from the source's character axes to the target's. Target nodes without a source
bone keep their rest local rotation; a mapped bone's local rotation is its parent's world
rotation inverted times its own. On two T-posed rigs whose in-between joints stay at rest this is
VRMC_vrm_animation's normalize/denormalize exactly; with the spec's folding: a bone the target
lacks turns its children, whose world rotations carry it.

Rotations come as products of the source's local rotations where every scale is uniform
(``model.rigid`` says when; ``Motion``, ``VrmaTurns``), else from the matrix FK and the polar
factor of each world matrix; positions from the matrix FK of the joints measured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.fk import solve_fk
from ...model.rigid import similarity, uniform
from ...model.rotations import (
    matrix_to_quat,
    quat_conj,
    quat_continuous,
    quat_identity,
    quat_mul,
    quat_products,
    rigid_quat,
)
from ...model.transforms import compose_into, quat_to_matrix
from .prepare import Reference
from .rigs import Rig


@dataclass
class Worlds:
    """World positions ``(F, K, 3)`` (and rotations ``(F, K, 4)`` where solved) of some of a
    rig's nodes over a clip; ``col``: node -> column."""

    pos: np.ndarray
    col: dict[int, int]
    rot: np.ndarray | None = None


@dataclass
class Motion:
    """A source clip sampled at the retarget's times: the local translations ``(F, K, 3)``,
    unit rotations ``(F, K, 4)`` and uniform scales ``(F, K)`` of the mapped bones and the nodes
    above them (``parents`` among those, depth-sorted; ``col``: node -> column) — or, where
    some scale is not uniform, every world already solved by the matrix FK (``solved``)."""

    parents: np.ndarray
    col: dict[int, int]
    trs: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    solved: Worlds | None = None
    vrma: VrmaTurns | None = None  # a VRMA's bones, read as three-vrm reads them

    @property
    def frames(self) -> int:
        if self.trs is not None:
            return len(self.trs[0])
        assert self.solved is not None  # a motion holds one or the other
        return len(self.solved.pos)

    def positions(self, nodes, rows: np.ndarray | slice = slice(None)) -> Worlds:
        """World positions of ``nodes`` and the nodes above them at ``rows``: FK of their local
        matrices (``model.fk``)."""
        if self.solved is not None:
            w = self.solved
            return Worlds(w.pos[rows], w.col)
        assert self.trs is not None
        keep = _with_ancestors(self.parents, [self.col[n] for n in nodes if n in self.col])
        remap = np.full(len(self.parents), -1, dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        up = self.parents[keep]
        par = np.where(up >= 0, remap[np.maximum(up, 0)], -1)
        t, r, s = (a[rows][:, keep] for a in self.trs)
        node_of = {c: n for n, c in self.col.items()}
        col = {node_of[int(c)]: i for i, c in enumerate(keep.tolist())}
        return Worlds(_fk_positions(par, t, r, np.repeat(s[..., None], 3, axis=-1)), col)

    def turn(self, a: int, n: int) -> np.ndarray | None:
        """``R(a)⁻¹ · R(n)``, node ``n``'s world rotation relative to its ancestor ``a`` (-1: its
        world rotation): the product of the local rotations from below ``a`` down to ``n``
        (scales are uniform); None when ``a`` is not above ``n``."""
        if self.trs is None or n not in self.col or (a >= 0 and a not in self.col):
            return None
        path = []
        c, stop = self.col[n], self.col[a] if a >= 0 else -1
        while c >= 0 and c != stop:
            path.append(c)
            c = int(self.parents[c])
        if c != stop:
            return None
        r = self.trs[1]
        if not path:  # a node relative to itself
            return quat_identity((len(r),))
        out = r[:, path[-1]]
        for c in reversed(path[:-1]):
            out = quat_mul(out, r[:, c])
        return out


def _fk_positions(parents: np.ndarray, t, r, s) -> np.ndarray:
    """World positions ``(F, K, 3)`` from local T, R, S ``(F, K, 3|4|3)``; ``parents[i] < i``."""
    f, k = t.shape[:2]
    local = np.empty((f, k, 4, 4))
    compose_into(local, np.arange(k, dtype=np.int64), t, r, s)
    return solve_fk(parents, local)[..., :3, 3]


def source_motion(rig: Rig, clip, times: np.ndarray) -> Motion:
    """The source clip ``clip`` (a ``rigs.SourceClip``) at ``times``."""
    assert rig.asset is not None  # every rig is read through the loader
    sk = rig.asset.scene_hierarchy()
    motion = _rigid_locals(rig, sk, clip.index, times)
    if motion is None:
        w = sk.world(times, clip.index)
        col = {int(n): i for i, n in enumerate(sk.nodes)}
        solved = Worlds(w[..., :3, 3], col, rigid_quat(w[..., :3, :3]))
        motion = Motion(np.asarray(sk.parents), col, None, solved)
    if rig.kind == "vrma":
        motion.vrma = _vrma_turns(rig, clip, times)
    return motion


def _rigid_locals(rig: Rig, sk, clip_index: int, times: np.ndarray) -> Motion | None:
    """The sampled locals (see ``Motion``); None where a scale is not uniform (or a root hangs
    below nodes outside the scene)."""
    assert rig.asset is not None
    if (np.asarray(sk.hierarchy.anchors) >= 0).any():
        return None
    rest = rig.asset.rest
    flat = {int(n): i for i, n in enumerate(sk.nodes)}
    all_parents = np.asarray(sk.parents)
    keep = _with_ancestors(all_parents, [flat[n] for n in rig.bones.values() if n in flat])
    nodes = np.asarray(sk.nodes, dtype=np.int64)[keep]
    remap = np.full(len(sk.nodes), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    up = all_parents[keep]
    parents = np.where(up >= 0, remap[np.maximum(up, 0)], -1)
    t0, r0, s0 = rest.t[nodes], rest.r[nodes], rest.s[nodes]
    mat = np.flatnonzero(rest.has_matrix[nodes])
    if len(mat):
        sim = similarity(rest.local[nodes[mat], :3, :3])
        if not sim[2].all():
            return None
        t0, r0, s0 = t0.copy(), r0.copy(), s0.copy()
        t0[mat] = rest.local[nodes[mat], :3, 3]
        r0[mat] = sim[0]
        s0[mat] = sim[1][:, None]
    if not uniform(s0):
        return None
    f = len(times)
    t, r = np.repeat(t0[None], f, 0), np.repeat(r0[None], f, 0)
    s = np.repeat(s0[None, :, 0], f, 0)
    col = {int(n): i for i, n in enumerate(nodes.tolist())}
    for (n, path), v in _sampled(rig.asset.clips[clip_index], times, col):
        if path == "translation":
            t[:, col[n]] = v
        elif path == "rotation":
            r[:, col[n]] = v
        else:
            if not uniform(v):
                return None
            s[:, col[n]] = v[:, 0]
    n = np.sqrt(np.einsum("fki,fki->fk", r, r))
    r /= np.where(n > 0, n, 1.0)[..., None]  # unit (a zero key stays zero: check reports it)
    return Motion(parents, col, (t, r, s))


def _sampled(clip, times: np.ndarray, nodes: dict[int, int]):
    """((node, path), values at ``times``) of the clip's channels on ``nodes``. A track keyed
    at exactly ``times`` gives its keys (every interpolant passes through them; the rotations
    are normalised after, as every rotation here is)."""
    for ch in clip.channels:
        if ch.node not in nodes:
            continue
        tr = clip.track(ch)
        if len(tr.times) == len(times) and np.array_equal(tr.times, times):
            keys = tr.values[1::3] if tr.interpolation == "CUBICSPLINE" else tr.values
            yield (ch.node, ch.path), np.asarray(keys, dtype=np.float64)
        else:
            yield (ch.node, ch.path), tr.sample(times, rotation=ch.path == "rotation")


def _with_ancestors(parents: np.ndarray, nodes) -> np.ndarray:
    """Sorted indices of ``nodes`` and every ancestor of theirs."""
    mark = np.zeros(len(parents), dtype=bool)
    for n in nodes:
        while n >= 0 and not mark[n]:
            mark[n] = True
            n = int(parents[n])
    return np.flatnonzero(mark)


@dataclass
class VrmaTurns:
    """A VRMA's bones as three-vrm reads them: each bone's rotation relative to its humanoid
    parent bone ``up``, ``local`` (``(F, 4)``, or ``(4,)`` for a bone the clip leaves still).
    With ``W`` rest world and ``P`` the rotation a key is relative to (``Rig.parent_world_rot``),
    three-vrm's ``R(b) = R(up) · W_up⁻¹ · (P · q · W⁻¹) · W`` is ``R(up) · (W_up⁻¹ · P) · q``."""

    local: dict[str, np.ndarray]
    up: dict[str, str | None]
    frames: int

    def turn(self, a: str | None, n: str) -> np.ndarray:
        """``R(a)⁻¹ · R(n)`` (``a`` None: ``R(n)``): the product of the relative rotations down
        the humanoid chain from below ``a`` to ``n``."""
        chain = []
        k: str | None = n
        while k is not None and k != a:
            chain.append(k)
            k = self.up[k]
        if k != a:  # not above it: through the world rotations
            assert a is not None  # the walk ends at the top (None) otherwise
            return quat_mul(quat_conj(self.turn(None, a)), self.turn(None, n))
        if not chain:  # a bone relative to itself
            return quat_identity((self.frames,))
        out = self.local[chain[-1]]
        for k in reversed(chain[:-1]):
            out = quat_mul(out, self.local[k])
        return np.broadcast_to(out, (self.frames, 4))


def _vrma_turns(rig: Rig, clip, times: np.ndarray) -> VrmaTurns:
    rest = rig.rest_rot
    local: dict[str, np.ndarray] = {}
    up: dict[str, str | None] = {}
    for key, node in rig.bones.items():
        up[key] = u = _mapped_parent(rig, key)
        below = quat_identity() if u is None else quat_conj(rest[rig.bones[u]])
        smp = clip.rotation.get(key)
        if smp is None:
            local[key] = quat_mul(below, rest[node])
            continue
        par = rig.parent_world_rot(key)  # a VRMA's: its humanoid parent bone's
        local[key] = quat_mul(quat_mul(below, par)[None], smp.sample(times, rotation=True))
    return VrmaTurns(local, up, len(times))


def _mapped_parent(rig: Rig, key: str) -> str | None:
    p = rig.parent_of.get(key)
    while p is not None and p not in rig.bones:
        p = rig.parent_of.get(p)
    return p


def frame_rotation(ref_s: Reference, ref_t: Reference) -> np.ndarray:
    """``Q``: source world directions -> target world directions, through character axes."""
    return matrix_to_quat(ref_t.frame.axes.T @ ref_s.frame.axes)


def target_rotations(
    source: Rig,
    target: Rig,
    ref_s: Reference,
    ref_t: Reference,
    motion: Motion,
) -> dict[int, np.ndarray]:
    """Driven target node -> its local rotations ``(F, 4)``, every driven node in one batch.

    With ``C_n = T_s(n)⁻¹ · Q⁻¹ · T_t(n)`` the target's world rotation is
    ``R_t(n) = Q · R_s(n) · C_n``. Its parent turns with the nearest driven node above it, ``a``,
    and keeps its rest rotation relative to it: ``R_t(a) · O_n`` with ``O_n = W_a⁻¹ · W_p`` (``W``
    rest world rotations; ``W_p`` alone where nothing above is driven). So the local rotation
    ``(R_t(a) · O_n)⁻¹ · R_t(n)`` is ``(C_a · O_n)⁻¹ · R_s(a)⁻¹ R_s(n) · C_n`` — ``Q`` cancels and
    ``R_s(a)⁻¹ R_s(n)`` is the product of the source's local rotations between the two bones —
    and ``O_n⁻¹ · Q · R_s(n) · C_n`` at the top."""
    key_of = {n: k for k, n in source.bones.items()}
    pairs = [
        (n, target.bones[k])
        for k, n in source.bones.items()
        if k in target.bones and _has(motion, k, n)
    ]
    if not pairs or not motion.frames:
        return {}
    q = frame_rotation(ref_s, ref_t)
    src = np.array([s for s, _ in pairs])
    nodes = [n for _, n in pairs]
    c = quat_mul(
        quat_mul(quat_conj(ref_s.rotations[src]), quat_conj(q)[None]), ref_t.rotations[nodes]
    )
    rest = target.rest_rot
    column = {n: i for i, n in enumerate(nodes)}
    above = np.array([_driven_above(target, n, column) for n in nodes], dtype=np.int64)
    par = np.asarray(target.parents, dtype=np.int64)[nodes]
    top = above < 0
    offset = quat_identity((len(nodes),))  # O_n; identity where the parent is driven itself
    mid = ~top & (above != par)
    offset[mid] = quat_mul(quat_conj(rest[above[mid]]), rest[par[mid]])
    high = top & (par >= 0)
    offset[high] = rest[par[high]]
    left = np.empty((len(nodes), 4))
    left[top] = quat_mul(quat_conj(offset[top]), q[None])
    up = np.array([column[int(a)] for a in above[~top]], dtype=np.int64)
    left[~top] = quat_conj(quat_mul(c[up], offset[~top]))
    x = np.empty((len(nodes), motion.frames, 4))  # bone-major: each bone's keys contiguous
    done = np.zeros(len(nodes), dtype=bool)
    if motion.trs is not None and motion.vrma is None and (~top).any():
        # a bone right below its driven parent's joint turns by its own local rotation
        rows = np.flatnonzero(~top)
        own = np.array([motion.col[int(src[i])] for i in rows])
        direct = motion.parents[own] == np.array([motion.col[int(src[j])] for j in up])
        x[rows[direct]] = np.swapaxes(motion.trs[1][:, own[direct]], 0, 1)
        done[rows[direct]] = True
    turns = {
        i: _turn(motion, key_of, src[column[int(above[i])]], src[i])
        for i in np.flatnonzero(~top & ~done).tolist()
    }
    need = {int(src[i]) for i in np.flatnonzero(top).tolist()}
    for i, turn in turns.items():
        if turn is None:
            need |= {int(src[i]), int(src[column[int(above[i])]])}
    world = _world_rotations(motion, key_of, need)
    for i in np.flatnonzero(~done).tolist():
        turn = turns.get(i)
        if turn is not None:
            x[i] = turn
        elif top[i]:
            x[i] = world[int(src[i])]
        else:  # a map whose bones do not nest as the source's joints do: from world rotations
            x[i] = quat_mul(quat_conj(world[int(src[column[int(above[i])]])]), world[int(src[i])])
    local = quat_continuous(quat_products(left, x, c), axis=1)  # unit: of unit quaternions
    return {n: local[i] for i, n in enumerate(nodes)}


def _has(motion: Motion, key: str, node: int) -> bool:
    if motion.vrma is not None:
        return key in motion.vrma.local
    return node in (motion.solved.col if motion.solved is not None else motion.col)


def _driven_above(target: Rig, n: int, column: dict[int, int]) -> int:
    a = int(target.parents[n])
    while a >= 0 and a not in column:
        a = int(target.parents[a])
    return a


def _turn(motion: Motion, key_of: dict[int, str], a: int, n: int) -> np.ndarray | None:
    if motion.vrma is not None:
        return motion.vrma.turn(key_of[a], key_of[n])
    if motion.solved is not None:
        w = motion.solved
        assert w.rot is not None  # the matrix FK's polar factors
        return quat_mul(quat_conj(w.rot[:, w.col[a]]), w.rot[:, w.col[n]])
    return motion.turn(a, n)


def _world_rotations(motion: Motion, key_of: dict[int, str], nodes: set[int]) -> dict:
    """Source node -> world rotations ``(F, 4)``."""
    if motion.vrma is not None:
        vrma = motion.vrma
        return {n: vrma.turn(None, key_of[n]) for n in nodes}
    if motion.solved is not None:
        w = motion.solved
        assert w.rot is not None  # the matrix FK's polar factors
        return {n: w.rot[:, w.col[n]] for n in nodes}
    out = {}
    for n in nodes:
        q = motion.turn(-1, n)
        assert q is not None  # every mapped bone is in the motion
        out[n] = q
    return out


def target_worlds(
    target: Rig,
    local_rot: dict[int, np.ndarray],
    root: int | None,
    root_t: np.ndarray | None,
    frames: int,
    nodes,
) -> Worlds:
    """World positions of ``nodes`` and the nodes above them under the new local rotations (each
    basis column keeps its rest scale) and the root's translation: FK of the local matrices."""
    keep = _with_ancestors(np.asarray(target.parents), sorted(nodes))
    kept = set(keep.tolist())
    order = [n for n in target.depth_order if n in kept]
    col = {n: i for i, n in enumerate(order)}
    par = np.array([col.get(int(target.parents[n]), -1) for n in order], dtype=np.int64)
    rest_local = target.rest_local[order]
    loc = np.repeat(rest_local[None], frames, axis=0)
    driven = [n for n in local_rot if n in col]
    if driven:
        at = np.array([col[n] for n in driven])
        scale = np.linalg.norm(rest_local[at, :3, :3], axis=-2)  # (D, 3) column lengths
        q = np.stack([local_rot[n] for n in driven], axis=1)  # (F, D, 4)
        loc[:, at, :3, :3] = quat_to_matrix(q) * scale[None, :, None, :]
    if root in col and root_t is not None:
        loc[:, col[root], :3, 3] = root_t
    return Worlds(solve_fk(par, loc)[..., :3, 3], col)


__all__ = [
    "Motion",
    "Worlds",
    "frame_rotation",
    "source_motion",
    "target_rotations",
    "target_worlds",
]
