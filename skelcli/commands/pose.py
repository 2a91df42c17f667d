"""`skelcli pose`: posed meshes exported with trimesh (the optional extra ``skelcli[mesh]``).

The format follows the output's extension; ``--skeleton`` adds each bone (joint to its
nearest joint ancestor) as a thin six-sided cylinder so the rig shows in any viewer.
"""

from __future__ import annotations

import numpy as np

from ..errors import OptionError, UsageError

FORMATS = {".glb": "glb", ".gltf": "gltf", ".obj": "obj", ".ply": "ply", ".stl": "stl"}
INSTALL = "skelcli pose needs trimesh: pip install 'skelcli[mesh]' (or pip install 'trimesh>=4')"


def need_trimesh():
    try:
        import trimesh
    except ImportError:
        raise UsageError(INSTALL) from None
    return trimesh


def file_type(output: str, protect: tuple[str, ...] = ()) -> str:
    """The mesh format of ``output``'s extension (the table every command checks against)."""
    from ..output.report import check_extension

    return FORMATS.get(check_extension("pose", output, protect), "glb")  # a device: binary glTF


def bones(
    asset, skin: int, times=None, clip=None, pose=None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(parent position, child position) of every bone of skin ``skin`` in the pose."""
    from ..model.hierarchy import nearest_joint_parent

    sk = asset.skeleton(skin)
    world = sk.world(None if times is None else np.atleast_1d(times)[:1], clip, pose)[0]
    pos = world[:, :3, 3]
    jp = nearest_joint_parent(np.asarray(sk.parents), np.asarray(sk.joint, dtype=bool))
    return [
        (pos[p], pos[i])
        for i, p in enumerate(jp.tolist())
        if p >= 0 and np.linalg.norm(pos[i] - pos[p]) > 0 and np.isfinite(pos[[i, p]]).all()
    ]


def bone_meshes(trimesh, segments, radius: float) -> list:
    return [
        trimesh.creation.cylinder(radius=radius, sections=6, segment=np.stack([a, b]))
        for a, b in segments
    ]


def scene_of(trimesh, posed, segments=(), radius: float = 0.0):
    """A trimesh Scene: one geometry per primitive (vertices kept as they are, not merged)."""
    scene = trimesh.Scene()
    for p in posed:
        if p.faces is None or not len(p.faces):
            continue
        kw = {"vertex_normals": p.normals} if p.normals is not None else {}
        mesh = trimesh.Trimesh(vertices=p.vertices, faces=p.faces, process=False, **kw)
        scene.add_geometry(mesh, geom_name=p.name, node_name=p.name)
    for k, m in enumerate(bone_meshes(trimesh, segments, radius)):
        scene.add_geometry(m, geom_name=f"bone{k}", node_name=f"bone{k}")
    return scene


def export_bytes(trimesh, scene, kind: str) -> bytes:
    if kind == "gltf":  # one self-contained file: the buffer as a data: URI
        from trimesh.exchange.gltf import export_gltf

        files = export_gltf(scene, embed_buffers=True)
        return files["model.gltf"]
    if kind in ("ply", "stl"):  # one mesh per file: everything merged
        geoms = list(scene.geometry.values())
        mesh = trimesh.util.concatenate(geoms) if len(geoms) != 1 else geoms[0]
        return mesh.export(file_type=kind)
    data = scene.export(file_type=kind)
    return data.encode() if isinstance(data, str) else data


def run_pose(
    asset, *, clip=None, time=None, pose=None, skeleton=False, output: str, protect=(), skin=None
) -> dict:
    """Pose every mesh of the default scene and write ``output`` (``--skeleton``: the bones of
    ``skin``, index or name, or of every skin). Returns what was written (:func:`pose_json`)."""
    from ..model.skinning import posed_primitives
    from ..output.atomic import atomic_output

    kind = file_type(output) if output != "-" else None
    if kind is None:
        raise OptionError("pose writes a mesh file: give -o OUT.glb|.gltf|.obj|.ply|.stl")
    trimesh = need_trimesh()
    times = None if time is None else [time]
    posed = posed_primitives(asset, times, clip, pose)
    if not any(p.faces is not None and len(p.faces) for p in posed) and not skeleton:
        raise UsageError(f"{asset.path}: no triangle mesh in the default scene to pose")
    segments, radius = [], 0.0
    if skeleton:
        skins = asset.doc.json.get("skins")
        for s in (
            [skin] if skin is not None else range(len(skins) if isinstance(skins, list) else 0)
        ):
            segments += bones(asset, s, times, clip, pose)
        if segments:
            lengths = [float(np.linalg.norm(b - a)) for a, b in segments]
            radius = 0.04 * float(np.median(lengths))
    scene = scene_of(trimesh, posed, segments, radius)
    if not scene.geometry:
        raise UsageError(f"{asset.path}: nothing to export (no triangles, no bones)")
    data = export_bytes(trimesh, scene, kind)
    with atomic_output(output, binary=True, protect=protect) as out:
        out.write(data)
    return {"format": kind, "posed": posed, "bones": len(segments)}


def pose_json(result: dict, model: str, output: str) -> str:
    """``pose --json``: the writers' shape; a change per primitive posed, a skipped entry per
    primitive without faces (points, lines)."""
    from ..output.report import writer_json

    changes, skipped = [], []
    for p in result["posed"]:
        item = {"mesh": p.mesh, "primitive": p.primitive, "node": p.node, "name": p.name}
        if p.faces is None or not len(p.faces):
            skipped.append({**item, "reason": "no triangles (points or lines)"})
        else:
            changes.append(
                {**item, "skinned": p.skinned, "vertices": len(p.vertices), "faces": len(p.faces)}
            )
    summary = {
        "format": result["format"],
        "primitives": len(changes),
        "vertices": sum(c["vertices"] for c in changes),
        "bones": result["bones"],
    }
    return writer_json("pose", [model], [output], summary, changes, skipped)
