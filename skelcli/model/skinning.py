"""Linear blend skinning and posed mesh primitives (glTF 2.0 §3.7.3).

vertex' = Σᵢ wᵢ · (world(jᵢ) · IBM(jᵢ)) · vertex, vectorised over vertices; the skinned mesh
node's own transform is ignored, as the spec says. Normals go through the inverse-transpose
of the blended matrix. Meshes without a skin are placed by their node's world transform.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AssetError


@dataclass
class Posed:
    """One posed primitive: vertices (V, 3), triangles (T, 3) or None, normals (V, 3) or None."""

    name: str
    mesh: int
    primitive: int
    node: int
    skinned: bool
    vertices: np.ndarray
    faces: np.ndarray | None
    normals: np.ndarray | None


def blend(joints: np.ndarray, weights: np.ndarray, mats: np.ndarray) -> np.ndarray:
    """(V, 3, 4) blended skinning matrices Σ wₖ·mats[jₖ] (rows 0-2; the last row is 0 0 0 Σw)."""
    out = np.zeros((len(joints), 3, 4))
    top = np.ascontiguousarray(mats[:, :3, :])
    for k in range(joints.shape[1]):  # few influences, many vertices: loop over influences
        w = weights[:, k]
        used = w != 0
        if used.all():
            out += w[:, None, None] * top[joints[:, k]]
        elif used.any():
            out[used] += w[used, None, None] * top[joints[used, k]]
    return out


def skin(
    positions: np.ndarray,
    joints: np.ndarray,
    weights: np.ndarray,
    mats: np.ndarray,
    normals: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Skinned positions (and unit normals) of (V, 3) ``positions`` with (V, K) joints/weights
    into the (J, 4, 4) joint matrices world(j)·IBM(j)."""
    m = blend(joints, weights, mats)
    p = np.einsum("vij,vj->vi", m[:, :, :3], positions) + m[:, :, 3]
    return p, None if normals is None else transform_normals(m[:, :, :3], normals)


def transform_normals(m3: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Unit normals through the inverse-transpose of (V, 3, 3) or (3, 3) ``m3``.

    The cofactor matrix is det·inverse-transpose: the same directions without inverting
    (no failure on singular matrices); the sign of det keeps mirrored frames facing out."""
    c0, c1, c2 = m3[..., :, 0], m3[..., :, 1], m3[..., :, 2]
    cof = np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], -1)
    det = np.einsum("...i,...i->...", c0, cof[..., :, 0])
    n = np.einsum("...ij,...j->...i", cof, normals) * np.sign(det)[..., None]
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)


def rigid(positions: np.ndarray, world: np.ndarray, normals: np.ndarray | None = None):
    """Positions (and normals) of an un-skinned primitive placed by its node's world matrix."""
    p = positions @ world[:3, :3].T + world[:3, 3]
    return p, None if normals is None else transform_normals(world[:3, :3], normals)


# ------------------------------------------------------------------ reading primitives
def read(doc, i, ptr: str, **kw) -> np.ndarray:
    """Accessor ``i`` (named by ``ptr``) decoded, after checking the index exists."""
    from ..file.accessors import read_accessor

    accs = doc.json.get("accessors")
    n = len(accs) if isinstance(accs, list) else 0
    if not (isinstance(i, int) and not isinstance(i, bool) and 0 <= i < n):
        raise AssetError(f"accessor {i!r} does not exist ({n} accessors)", ptr)
    return read_accessor(doc, i, **kw)


def _faces(doc, prim: dict, count: int, ptr: str) -> np.ndarray | None:
    """Triangles of a primitive (lists, strips and fans); None for points and lines."""
    mode = prim.get("mode", 4)
    if mode not in (4, 5, 6) or isinstance(mode, bool):
        return None
    if isinstance(prim.get("indices"), int) and not isinstance(prim.get("indices"), bool):
        idx = (
            read(doc, prim["indices"], f"{ptr}/indices", as_float=False)
            .reshape(-1)
            .astype(np.int64)
        )
        if idx.size and (idx.min() < 0 or idx.max() >= count):
            raise AssetError(f"an index is beyond the {count} vertices", f"{ptr}/indices")
    else:
        idx = np.arange(count, dtype=np.int64)
    if mode == 4:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    n = max(len(idx) - 2, 0)
    k = np.arange(n)
    if mode == 5:  # strips: every other triangle flipped to keep the winding
        even = k % 2 == 0
        a, b = np.where(even, idx[k], idx[k + 1]), np.where(even, idx[k + 1], idx[k])
        return np.stack([a, b, idx[k + 2]], -1)
    return np.stack([np.full(n, idx[0]), idx[k + 1], idx[k + 2]], -1)


def _influences(doc, attrs: dict, ptr: str, count: int, njoints: int):
    sets = sorted(
        (k for k in attrs if k.startswith("JOINTS_") and f"WEIGHTS_{k[7:]}" in attrs),
        key=lambda k: int(k[7:]) if k[7:].isdigit() else 0,
    )
    if not sets:
        return None
    js, ws = [], []
    for k in sets:
        j = read(doc, attrs[k], f"{ptr}/attributes/{k}", as_float=False)
        w = read(doc, attrs["WEIGHTS_" + k[7:]], f"{ptr}/attributes/WEIGHTS_{k[7:]}")
        for name, a in ((k, j), ("WEIGHTS_" + k[7:], w)):
            if len(a) != count:
                raise AssetError(
                    f"{name} has {len(a)} elements for {count} vertices", f"{ptr}/attributes/{name}"
                )
        j, w = j.reshape(count, -1).astype(np.int64), w.reshape(count, -1)
        if j.shape != w.shape:
            raise AssetError(f"{k} and WEIGHTS_{k[7:]} differ in shape", f"{ptr}/attributes/{k}")
        bad = (w != 0) & ((j < 0) | (j >= njoints))
        if bad.any():
            v = int(np.flatnonzero(bad.any(1))[0])
            raise AssetError(
                f"vertex {v} uses a joint beyond the skin's {njoints} joints",
                f"{ptr}/attributes/{k}",
            )
        js.append(np.where(bad | (w == 0), 0, j))
        ws.append(w)
    return np.concatenate(js, 1), np.concatenate(ws, 1)


def posed_primitives(asset, times=None, clip=None, pose=None) -> list[Posed]:
    """Every mesh primitive of the default scene in the pose (first frame of ``times``)."""
    doc, js = asset.doc, asset.doc.json
    nodes = js.get("nodes") or []
    meshes = js.get("meshes") if isinstance(js.get("meshes"), list) else []
    scene = asset.scene_hierarchy()
    t = None if times is None else np.atleast_1d(times)[:1]
    world = scene.world(t, clip, pose)[0]
    mats_of: dict[int, np.ndarray] = {}
    out = []
    for i, n in zip(range(len(scene.names)), np.asarray(scene.nodes).tolist()):
        node = nodes[n]
        m = node.get("mesh")
        if not isinstance(m, int) or isinstance(m, bool) or not 0 <= m < len(meshes):
            continue
        s = node.get("skin")
        mesh = meshes[m] if isinstance(meshes[m], dict) else {}
        got = mesh.get("primitives")
        prims: list = got if isinstance(got, list) else []
        for p, prim in enumerate(prims):
            ptr = f"/meshes/{m}/primitives/{p}"
            attrs = prim.get("attributes") if isinstance(prim, dict) else None
            if not isinstance(attrs, dict) or not isinstance(attrs.get("POSITION"), int):
                continue  # nothing to draw (check reports malformed meshes)
            pos = read(doc, attrs["POSITION"], f"{ptr}/attributes/POSITION")
            if pos.ndim != 2 or pos.shape[1] != 3:
                raise AssetError("POSITION must be a VEC3 accessor", f"{ptr}/attributes/POSITION")
            nrm = (
                read(doc, attrs["NORMAL"], f"{ptr}/attributes/NORMAL")
                if "NORMAL" in attrs
                else None
            )
            if nrm is not None and nrm.shape != pos.shape:
                raise AssetError(
                    "NORMAL must be VEC3 with as many elements as POSITION",
                    f"{ptr}/attributes/NORMAL",
                )
            infl = None
            if isinstance(s, int):
                if s not in mats_of:
                    sk = asset.skeleton(s)
                    mats_of[s] = sk.skinning(sk.world(t, clip, pose))[0]
                infl = _influences(doc, attrs, ptr, len(pos), len(mats_of[s]))
            if infl is not None:
                v, vn = skin(pos, infl[0], infl[1], mats_of[s], nrm)
            else:
                v, vn = rigid(pos, world[i], nrm)
            label = mesh.get("name")
            name = label if isinstance(label, str) else f"mesh{m}"
            out.append(
                Posed(
                    f"{name}.{p}" if len(prims) > 1 else name,
                    m,
                    p,
                    n,
                    infl is not None,
                    v,
                    _faces(doc, prim, len(pos), ptr),
                    vn,
                )
            )
    return out


# ------------------------------------------------------------------ the bind pose against the rest pose
@dataclass
class BindMismatch:
    """world(j) · IBM(j) against the identity in the bind space that fits best, per joint:
    ``bad`` (K,) the joints whose bind frame is not their rest frame, their translation error
    ``dt``, rotation ``angle`` (degrees) and linear error ``lin`` (max |basis − I|); ``size`` the
    scale translations are measured against; ``d`` (K, 4, 4) = space⁻¹ · world · IBM; ``space``
    the transform that takes a bind frame inverse(IBM) to the scene (the bind space, times the
    dequantization a quantized skin's IBMs hold)."""

    bad: np.ndarray
    dt: np.ndarray
    angle: np.ndarray
    lin: np.ndarray
    size: float
    d: np.ndarray
    space: np.ndarray


def quantized_meshes(reader) -> set[int]:
    """Meshes whose POSITION is stored as integers (KHR_mesh_quantization): their
    dequantization transform lives in the mesh node or in the skin's IBMs."""
    out = set()
    for m, mesh in enumerate(reader.array("meshes")):
        for prim in reader.array("primitives", mesh):
            attrs = prim.get("attributes") if isinstance(prim, dict) else None
            acc = (
                reader.ref(attrs.get("POSITION"), "accessors") if isinstance(attrs, dict) else None
            )
            if acc is not None and reader.item("accessors", acc).get("componentType") != 5126:
                out.add(m)
    return out


def quantized_skin(reader, s: int, meshes: set[int] | None = None) -> bool:
    """Skin ``s`` skins a mesh with quantized positions (``meshes``: quantized_meshes)."""
    meshes = quantized_meshes(reader) if meshes is None else meshes
    return any(
        isinstance(n, dict)
        and reader.ref(n.get("skin"), "skins") == s
        and reader.ref(n.get("mesh"), "meshes") in meshes
        for n in reader.array("nodes")
    )


def bind_mismatch(
    world: np.ndarray,
    ibm: np.ndarray,
    spaces: list[np.ndarray],
    tol: float,
    dequantize: bool = False,
) -> BindMismatch:
    """SK305's test, for ``check`` and the joints ``render`` circles: (K, 4, 4) rest worlds and
    inverse bind matrices of the same joints, the candidate bind spaces (the scene's identity
    first, see ``rest.bind_spaces``), the tolerance. A joint matches when its translation error
    is within ``tol`` × size and every basis entry within ``tol``. The first space where every
    joint matches is the answer, else the one with the fewest mismatches. ``dequantize``: a skin
    of quantized meshes also matches after one uniform scale and offset shared by every joint
    (KHR_mesh_quantization's dequantization, baked into the IBMs)."""
    from .transforms import inverse

    size = bind_scale(world, ibm)  # the same for every candidate space
    best = None
    for k, ref in enumerate(spaces):
        d = world @ ibm if k == 0 else inverse(ref) @ world @ ibm
        res = _against_identity(d, size, tol, ref)
        if best is None or res.bad.sum() < best.bad.sum():
            best = res
        if not res.bad.any():
            return res
        if dequantize:
            dq = _dequantized(d, size, tol, ref)
            if not dq.bad.any():
                return dq
    assert best is not None, "no candidate space (the identity is always one)"
    return best


def _against_identity(d: np.ndarray, size: float, tol: float, space: np.ndarray) -> BindMismatch:
    dt, cosang, lin = mismatch(d)
    bad = ~((dt <= tol * size) & (lin <= tol))
    return BindMismatch(bad, dt, np.degrees(np.arccos(cosang)), lin, size, d, space)


def _dequantized(d: np.ndarray, size: float, tol: float, space: np.ndarray) -> BindMismatch:
    """The mismatch left after taking out a dequantization transform D (a uniform scale and an
    offset, the same for every joint): D is the joints' median d when that is scale+offset
    only, else nothing is taken out."""
    from .transforms import inverse

    dq = np.median(d, axis=0)
    b = dq[:3, :3]
    k = float(np.mean(np.diag(b)))
    if not (
        k > 0
        and np.abs(b - k * np.eye(3)).max() <= tol * k
        and np.abs(dq[3] - [0, 0, 0, 1]).max() <= tol
    ):
        return _against_identity(d, size, tol, space)
    return _against_identity(inverse(dq) @ d, size, tol, space @ dq)


def bind_scale(world: np.ndarray, ibm: np.ndarray) -> float:
    """The size translation errors are measured against: the largest bind or rest joint
    position coordinate, at least 1."""
    from .transforms import inverse

    inv = inverse(ibm)
    return max(1.0, float(np.abs(inv[:, :3, 3]).max()), float(np.abs(world[:, :3, 3]).max()))


def mismatch(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(|translation|, cosine of the rotation angle, max |basis − I|) of (K, 4, 4) matrices; the
    angle is that of the basis with unit columns. The compiled kernel where it is active (one
    pass instead of a dozen numpy calls on a few dozen joints), else ``mismatch_numpy``."""
    from . import kernels

    return kernels.mismatch(d) if kernels.active else mismatch_numpy(d)


def mismatch_numpy(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``mismatch`` in numpy."""
    from ..file.fp import quiet

    with quiet():
        dt = np.linalg.norm(d[:, :3, 3], axis=-1)
        b = d[:, :3, :3]
        n = np.linalg.norm(b, axis=-2)
        u = b / np.where(n > 0, n, 1.0)[:, None, :]
        cosang = np.clip((np.trace(u, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
        return dt, cosang, np.abs(b - np.eye(3)).max(axis=(-2, -1))
