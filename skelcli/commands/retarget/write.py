"""Writing a retarget: the target with the new animations appended (the editor `fix` writes
with: every other byte kept, GLB stays GLB), or a VRMA of the target's humanoid bones; a BVH
target as BVH (``bvh``: its own hierarchy, the clip as MOTION) or as the glTF its reader makes
plus the new clips."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ... import __version__
from ...errors import plural
from ...file.document import pack_glb
from ...model.retarget import denormalize, normalize
from ...model.rotations import matrix_to_quat, quat_identity, rigid_rotation
from .solve import Retarget, Track

FLOAT = 5126


def _names(existing: Sequence[str], wanted: Sequence[str]) -> list[str]:
    """The clips' names, made unique against the target's animations and each other."""
    taken, out = set(existing), []
    for w in wanted:
        name, k = w, 1
        while name in taken:
            k += 1
            name = f"{w} {k}"
        taken.add(name)
        out.append(name)
    return out


def _samplers(tracks: list[Track], accessor) -> tuple[list[dict], list[dict]]:
    """glTF samplers and channels; tracks with the same key times share one input accessor."""
    inputs: dict[bytes, int] = {}
    samplers: list[dict] = []
    channels: list[dict] = []
    for tr in tracks:
        t = np.asarray(tr.times, dtype=np.float32)
        key = t.tobytes()
        if key not in inputs:
            inputs[key] = accessor(t, "SCALAR", {"min": [float(t.min())], "max": [float(t.max())]})
        out = accessor(
            np.asarray(tr.values, dtype=np.float32),
            "VEC4" if tr.path == "rotation" else "VEC3",
            None,
        )
        channels.append(
            {"sampler": len(samplers), "target": {"node": int(tr.node), "path": tr.path}}
        )
        samplers.append({"input": inputs[key], "interpolation": tr.interpolation, "output": out})
    return samplers, channels


def append_animations(job: Retarget, output: str) -> tuple[bytes, dict[str, bytes], list[str]]:
    """(bytes of OUT, new external buffer files, the new animations' names)."""
    from ...file.edit import Editor

    asset = job.target.asset
    assert asset is not None  # a glTF target: checked where the job is made
    ed = Editor(asset.doc)
    existing = [a.get("name", "") for a in asset.reader.array("animations") if isinstance(a, dict)]
    names = _names([n for n in existing if isinstance(n, str)], [r.name for r in job.results])

    def accessor(raw, atype, extra):
        return ed.add_accessor(raw, FLOAT, atype, extra)

    for r, name in zip(job.results, names):
        samplers, channels = _samplers(r.tracks, accessor)
        ed.append("animations", {"name": name, "channels": channels, "samplers": samplers})
    data, extra = ed.render(output)
    return data, extra, names


def vrma_bytes(job: Retarget) -> bytes:
    """A VRMA (GLB) of the target's humanoid bones in its rest pose, with the clips.

    Each bone's node hangs under its nearest mapped humanoid ancestor, with the rigid local
    transform between their rest worlds (other nodes folded in); its keys are the same
    normalized rotations denormalized on that hierarchy (three-vrm's VRMA reading:
    ``N = P_bone · q · W⁻¹`` with ``P`` the humanoid parent's world), the hips translation in
    world space (the VRMA's rest hips height is the target's: three-vrm's ratio 1)."""
    tgt = job.target
    bones = list(tgt.bones)
    idx = {b: i for i, b in enumerate(bones)}
    world = [tgt.rest_world[tgt.bones[b]] for b in bones]
    rot = [matrix_to_quat(rigid_rotation(w[:3, :3])) for w in world]
    par: list[int] = []
    for b in bones:
        p = tgt.parent_of.get(b)
        while p is not None and p not in idx:
            p = tgt.parent_of.get(p)
        par.append(idx[p] if p is not None else -1)
    nodes: list[dict[str, Any]] = []
    for i, b in enumerate(bones):
        rw = np.eye(4)
        rw[:3, :3] = rigid_rotation(world[i][:3, :3])
        rw[:3, 3] = world[i][:3, 3]
        if par[i] >= 0:
            pw = np.eye(4)
            pw[:3, :3] = rigid_rotation(world[par[i]][:3, :3])
            pw[:3, 3] = world[par[i]][:3, 3]
            rw = np.linalg.inv(pw) @ rw
        node = {
            "name": b,
            "translation": [float(v) for v in rw[:3, 3]],
            "rotation": [float(v) for v in matrix_to_quat(rw[:3, :3])],
        }
        nodes.append(node)
    for i, up in enumerate(par):
        if up >= 0:
            nodes[up].setdefault("children", []).append(i)
    buf = bytearray()
    accessors: list[dict] = []
    views: list[dict] = []

    def accessor(raw, atype, extra):
        data = np.ascontiguousarray(raw, dtype=np.float32).tobytes()
        buf.extend(b"\0" * (-len(buf) % 4))
        views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(data)})
        buf.extend(data)
        acc = {
            "bufferView": len(views) - 1,
            "componentType": FLOAT,
            "count": len(raw),
            "type": atype,
        }
        acc.update(extra or {})
        accessors.append(acc)
        return len(accessors) - 1

    animations = []
    for r in job.results:
        tracks = []
        for tr in r.tracks:
            key = next(b for b in bones if tgt.bones[b] == tr.node)
            i = idx[key]
            if tr.path == "rotation":
                w_t, p_t = tgt.world_rot(tr.node), tgt.parent_world_rot(key)
                n = normalize(w_t, p_t, tr.values)  # back to the normalized rotations
                p_v = rot[par[i]] if par[i] >= 0 else quat_identity()
                values = denormalize(rot[i], p_v, n)
            else:
                m = tgt.parent_world(tr.node)
                values = tr.values @ m[:3, :3].T + m[:3, 3]
            tracks.append(Track(i, tr.path, tr.times, values, tr.interpolation))
        samplers, channels = _samplers(tracks, accessor)
        animations.append({"name": r.name, "channels": channels, "samplers": samplers})
    roots = [i for i, p in enumerate(par) if p < 0]
    doc = {
        "asset": {"version": "2.0", "generator": f"skelcli {__version__} retarget"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "animations": animations,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(buf)}],
        "extensionsUsed": ["VRMC_vrm_animation"],
        "extensions": {
            "VRMC_vrm_animation": {
                "specVersion": "1.0",
                "humanoid": {"humanBones": {b: {"node": idx[b]} for b in bones}},
            }
        },
    }
    return pack_glb(doc, bytes(buf))


def summary(job: Retarget, names: list[str]) -> str:
    """What was written: one line per clip, then the map and the hips ratio."""
    lines = []
    for r, name in zip(job.results, names):
        n = len(r.bones)
        keys = max((len(t.times) for t in r.tracks), default=0)
        line = (
            f"{name}: {n} bone{'s' * (n != 1)}"
            f"{' + hips translation' if any(t.path == 'translation' for t in r.tracks) else ''}"
            f", {keys} key{'s' * (keys != 1)}"
        )
        if r.folded:
            line += "; folded " + ", ".join(f"{'+'.join(v)}→{k}" for k, v in r.folded.items())
        lines.append(line)
    src, tgt = job.source, job.target
    lost = sorted(set(src.bones) - set(tgt.bones))
    lines.append(
        f"map: {len(src.bones)} source bones ({src.kind}), {len(tgt.bones)} target bones ({tgt.kind})"
        f"; hips height ratio {job.scale:.6g}"
    )
    if lost:
        more = f", … ({len(lost)})" if len(lost) > 6 else ""
        lines.append(f"source bones the target lacks: {', '.join(lost[:6])}{more}")
    return "\n".join(lines) + "\n"


def summary_json(
    job: Retarget,
    names: list[str],
    inputs: list[str],
    outputs: list[str],
    more: dict[str, Any] | None = None,
) -> str:
    """``retarget --json``: the writers' shape; a change per new animation, a skipped entry per
    source bone the target lacks (``more``: a BVH OUT's frames)."""
    from ...output.report import writer_json

    changes = []
    for r, name in zip(job.results, names):
        changes.append(
            {
                "animation": name,
                "source": r.name,
                "bones": list(r.bones),
                "hips_translation": any(t.path == "translation" for t in r.tracks),
                "keys": max((len(t.times) for t in r.tracks), default=0),
                "folded": {k: list(v) for k, v in r.folded.items()},
            }
        )
    src, tgt = job.source, job.target
    skipped = [
        {"bone": b, "reason": "the target has no such bone"}
        for b in sorted(set(src.bones) - set(tgt.bones))
    ]
    info = {
        "animations": len(names),
        "source": {"kind": src.kind, "bones": len(src.bones)},
        "target": {"kind": tgt.kind, "bones": len(tgt.bones)},
        "hips_height_ratio": job.scale,
        **(more or {}),
    }
    return writer_json("retarget", inputs, outputs, info, changes, skipped)


def _out_format(target: str, output: str, ext: str, fmt: str | None) -> str | None:
    """What OUT is: ``bvh``, ``vrma``, ``glb`` or ``gltf`` (a BVH target, converted), or None
    (a glTF target's own container). One usage error where the combination cannot be."""
    from ...errors import UsageError

    bvh_target = os.path.splitext(target)[1].lower() == ".bvh"
    named = {".bvh": "bvh", ".gltf": "gltf", ".glb": "glb", ".vrm": "glb", ".vrma": "vrma"}
    if ext == ".bvh" and fmt not in (None, "bvh"):
        raise UsageError(f"--format {fmt}: {output} is a .bvh name")
    if fmt == "bvh" or (fmt is None and ext == ".bvh"):
        if not bvh_target:
            raise UsageError(
                f"{output}: a BVH OUT keeps a BVH TARGET's hierarchy, and {target} is glTF "
                "(write a .glb, then `skelcli export` it to BVH)"
            )
        if ext in named and ext != ".bvh":
            raise UsageError(f"--format bvh: {output} is a {ext} name (give -o OUT.bvh)")
        return "bvh"
    if not bvh_target or fmt == "vrma":
        return fmt
    want = fmt or named.get(ext, "bvh")  # a BVH target: OUT's extension says (stdout: BVH)
    if fmt is not None and ext in named and named[ext] != fmt:
        raise UsageError(f"--format {fmt}: {output} is a {ext} name")
    return want


def bvh_target_gltf(job: Retarget, output: str, container: str) -> tuple[bytes, list[str]]:
    """A BVH target as the glTF its reader makes (``file.bvh_gltf``: its joints, its own clip)
    plus the new clips: one GLB, or a .gltf with its buffer embedded (a data URI)."""
    import base64
    import copy
    import json

    asset = job.target.asset
    assert asset is not None
    doc = copy.deepcopy(asset.doc.json)
    buf = bytearray(bytes(asset.doc.bin) if asset.doc.bin is not None else b"")
    doc["asset"] = {"version": "2.0", "generator": f"skelcli {__version__} retarget"}
    for key in ("accessors", "bufferViews", "animations"):
        doc.setdefault(key, [])

    def accessor(raw, atype, extra):
        data = np.ascontiguousarray(raw, dtype="<f4").tobytes()
        buf.extend(b"\0" * (-len(buf) % 4))
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(data)})
        buf.extend(data)
        acc = {"bufferView": len(doc["bufferViews"]) - 1, "componentType": FLOAT}
        acc.update({"count": len(raw), "type": atype, **(extra or {})})
        doc["accessors"].append(acc)
        return len(doc["accessors"]) - 1

    names = _names([a.get("name", "") for a in doc["animations"]], [r.name for r in job.results])
    for r, name in zip(job.results, names):
        samplers, channels = _samplers(r.tracks, accessor)
        doc["animations"].append({"name": name, "channels": channels, "samplers": samplers})
    doc["buffers"] = [{"byteLength": len(buf)}]
    if container == "glb":
        return pack_glb(doc, bytes(buf)), names
    uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(buf)).decode("ascii")
    doc["buffers"][0]["uri"] = uri
    return (json.dumps(doc, separators=(",", ":")) + "\n").encode("utf-8"), names


def write_retarget(
    source: str,
    target: str,
    output: str,
    *,
    animations=(),
    source_map=None,
    target_map=None,
    hips_scale: bool = True,
    fps: float | None = None,
    fmt: str | None = None,
    allow_outside: bool = False,
    out=None,
    as_json: bool = False,
    report: str | None = None,
    err=None,
) -> Retarget:
    """The body of ``skelcli retarget``: retarget, write OUT atomically, print the summary to
    ``out`` (``as_json``: the writers' JSON) and ``Wrote OUT`` on stderr."""
    from ...errors import UsageError
    from ...output.atomic import atomic_output, same_file
    from ...output.report import check_extension, wrote
    from .bvh import Frames
    from .solve import run_retarget

    ext = check_extension("retarget", output)
    for p in (source, target):
        if output != "-" and same_file(p, output):
            raise UsageError(f"{output}: -o names an input file")
        if report is not None and same_file(p, report):
            raise UsageError(f"{report}: --report names an input file")
    container = _out_format(target, output, ext, fmt)
    frames = Frames(fps, 0, source) if container == "bvh" else None
    job = run_retarget(
        source,
        target,
        animations=tuple(animations),
        source_map=source_map,
        target_map=target_map,
        hips_scale=hips_scale,
        fps=fps,
        allow_outside=allow_outside,
        grid=frames,
    )
    inputs = (
        source,
        target,
        *(str(p) for p in getattr(job.target.asset, "input_files", ())),
        *(
            str(p)
            for p in getattr(job.source.asset, "input_files", ())
            if job.source.asset is not None
        ),
    )
    extra: dict[str, bytes] = {}
    bvh = None
    if container == "bvh":
        from .bvh import bvh_out

        assert frames is not None
        bvh = bvh_out(job, frames)
        data, names = bvh.text.encode("utf-8"), [r.name for r in job.results]
        job.notes += bvh.notes
    elif container == "vrma":
        data, names = vrma_bytes(job), [r.name for r in job.results]
    elif container is not None:
        data, names = bvh_target_gltf(job, output, container)
    else:
        target_asset = job.target.asset
        assert target_asset is not None  # a glTF target
        with open(target, "rb") as f:
            glb_target = target_asset.doc.bin is not None or f.read(4) == b"glTF"
        if fmt is not None and (fmt == "glb") != glb_target:
            raise UsageError(
                f"--format {fmt}: {target} is a {'GLB' if glb_target else '.gltf'} file, and OUT "
                "keeps the target's container (every other byte as it was)"
            )
        if (
            output != "-"
            and not glb_target
            and _external(target_asset)
            and os.path.dirname(os.path.abspath(target)) != os.path.dirname(os.path.abspath(output))
        ):
            raise UsageError(
                f"{target} references external files by relative URI: write OUT into the same folder"
            )
        data, extra, names = append_animations(job, output)
    for path, blob in extra.items():  # new buffers first: the main file points at them
        with atomic_output(path, binary=True, protect=inputs) as f:
            f.write(blob)
    with atomic_output(output, binary=True, protect=inputs) as f:
        f.write(data)
    from .report import build, summary_line, write_report

    job.report = build(job)
    job.notes.append(summary_line(job.report))
    if report is not None:
        write_report(job.report, report, (*inputs, output))
    if err is not None:  # what was corrected or left out, one line each, and how well it held
        err.write("".join(line + "\n" for line in job.notes))
        err.flush()
    frames_info = _bvh_info(bvh)
    if out is not None:
        if as_json:
            out.write(summary_json(job, names, [source, target], [output, *extra], frames_info))
        else:
            out.write(summary(job, names))
            if bvh is not None:
                out.write(
                    f"BVH: {plural(bvh.joints, 'joint')}, {plural(bvh.frames, 'frame')}, Frame Time "
                    f"{bvh.frame_time:.9g} s ({bvh.why})\n"
                )
        out.flush()
    n = len(names)
    if bvh is not None:
        wrote(output, f"{plural(bvh.joints, 'joint')}, {plural(bvh.frames, 'frame')}")
    else:
        wrote(output, f"{n} animation{'s' * (n != 1)}")
    return job


def _bvh_info(bvh) -> dict[str, Any]:
    if bvh is None:
        return {}
    return {
        "format": "bvh",
        "joints": bvh.joints,
        "frames": bvh.frames,
        "frame_time": bvh.frame_time,
        "frame_time_from": bvh.why,
    }


def _external(asset) -> bool:
    uris = [
        b.get("uri")
        for key in ("buffers", "images")
        for b in asset.reader.array(key)
        if isinstance(b, dict)
    ]
    return any(isinstance(u, str) and not u.startswith("data:") for u in uris)
