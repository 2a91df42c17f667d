"""Pose files: per-joint overrides of the local TRS (or the whole local matrix).

    {"model": "model.glb", "skin": 0,
     "joints": {"LeftArm": {"rotation": [x, y, z, w]},
                "Spine": {"euler": [10, 0, 45], "order": "XYZ", "degrees": true},
                "3": {"translation": [0, 1, 0], "scale": [1, 1, 1]},
                "Head": {"matrix": [[...], [...], [...], [...]]}}}

A file may also hold a list of such objects: one frame each.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import SkelcliError, closest
from ..file.document import is_int
from .diagnostics import finite_float
from .transforms import euler_to_quat

if TYPE_CHECKING:
    from .hierarchy import Hierarchy

MAX_POSE_BYTES = 64 << 20
KEYS = {"translation", "rotation", "scale", "euler", "order", "degrees", "matrix"}


class PoseError(SkelcliError):
    def __init__(self, file: str, ptr: str, message: str):
        super().__init__(f"{file}: {ptr}: {message}" if ptr else f"{file}: {message}")


Frame = dict  # {joint key (name, or node index): entry}


@dataclass
class PoseFile:
    path: str
    model: str | None  # resolved against the pose file's folder
    skin: int | str | None
    frames: list[Frame]  # validated entries, joint keys still unresolved
    is_list: bool = False

    def resolve(self, h: Hierarchy) -> list[dict[int, dict]]:
        """Map joint keys to the glTF nodes of ``h`` they name."""
        return resolve(
            self.frames, h, self.path, "/{f}/joints/{k}" if self.is_list else "/joints/{k}"
        )


def resolve(
    frames: list[Frame], h: Hierarchy, source: str = "pose", where: str = "/{f}/{k}"
) -> list[dict[int, dict]]:
    """Joint keys -> glTF node indices of hierarchy ``h``: a name means the node of ``h``
    with that name; an integer (or a string of digits that is no name) a node index.
    Only nodes of ``h`` are accepted."""
    by_name: dict[str, list[int]] = {}
    for n, name in zip(h.nodes.tolist(), h.names):
        if name:
            by_name.setdefault(name, []).append(n)
    members = set(h.nodes.tolist())
    out = []
    for f, frame in enumerate(frames):
        res = {}
        for key, entry in frame.items():
            ptr = where.format(f=f, k=_esc(key))
            node = _node_for(key, by_name, members, h, source, ptr)
            res[node] = entry
        out.append(res)
    return out


def _node_for(
    key, by_name: dict[str, list[int]], members: set[int], h, source: str, ptr: str
) -> int:
    if isinstance(key, str) and key in by_name:
        hits = by_name[key]
        if len(hits) > 1:
            raise PoseError(
                source,
                ptr,
                f"{key!r} names {len(hits)} nodes of the hierarchy "
                f"(nodes {', '.join(map(str, hits[:4]))}): key the joint by node index",
            )
        return hits[0]
    idx = (
        key
        if is_int(key)
        else int(key)
        if isinstance(key, str) and key.isascii() and key.isdigit()
        else None
    )
    if idx is not None and idx in members:
        return idx
    what = _hierarchy_label(h)
    if idx is not None:
        raise PoseError(source, ptr, f"node {idx} is not in {what}")
    raise PoseError(
        source, ptr, f"no joint named {key!r} in {what}{closest(str(key), list(by_name))}"
    )


def _hierarchy_label(h) -> str:
    if h.kind == "skin":
        return f"skin {h.skin}" + (f" {h.name!r}" if h.name else "")
    return "the scene"


def _esc(key) -> str:
    return str(key).replace("~", "~0").replace("/", "~1")


def validate_frames(frames, source: str = "pose") -> list[Frame]:
    """A Python-API pose (a list of {node index or name: entry}, or one such dict) through
    the same validation as pose files; raises :class:`PoseError` (a SkelcliError)."""
    items = [frames] if isinstance(frames, dict) else frames
    if not isinstance(items, (list, tuple)) or not items:
        raise PoseError(source, "", "a pose is a non-empty list of {joint: entry} frames")
    out = []
    for f, frame in enumerate(items):
        if not isinstance(frame, dict):
            raise PoseError(
                source, f"/{f}", "a pose frame must be a dict keyed by joint name or node index"
            )
        out.append({k: _entry(source, f"/{f}/{_esc(k)}", _plain(v)) for k, v in frame.items()})
    return out


def _plain(v):
    """numpy arrays and tuples in an API pose, as the JSON values a file would hold."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)) or hasattr(v, "tolist"):
        v = v.tolist() if hasattr(v, "tolist") else v
        return [_plain(x) for x in v] if isinstance(v, (list, tuple)) else v
    return v


def read_pose(path: str) -> PoseFile:
    from ..errors import AssetError
    from ..file.document import parse_json, read_bounded

    try:
        with open(path, "rb") as stream:
            raw = read_bounded(stream, MAX_POSE_BYTES + 1)  # also for a FIFO or /dev/zero
    except FileNotFoundError:
        raise PoseError(path, "", "no such file") from None
    except IsADirectoryError:
        raise PoseError(path, "", "is a directory, not a pose file") from None
    except OSError as e:
        raise PoseError(path, "", f"cannot read: {e.strerror or e}") from None
    if len(raw) > MAX_POSE_BYTES:
        raise PoseError(
            path, "", f"larger than the {MAX_POSE_BYTES >> 20} MiB limit for pose files"
        )
    try:
        data = parse_json(raw[3:] if raw[:3] == b"\xef\xbb\xbf" else raw)  # an editor's BOM is fine
    except AssetError as e:
        raise PoseError(path, "", e.message) from None
    is_list = isinstance(data, list)
    items = data if is_list else [data]
    if not items:
        raise PoseError(path, "", "an empty list of poses")
    frames, model, skin = [], None, None
    for f, obj in enumerate(items):
        base = f"/{f}" if is_list else ""
        if not isinstance(obj, dict):
            raise PoseError(path, base, "a pose must be a JSON object")
        unknown = set(obj) - {"model", "skin", "joints"}
        if unknown:
            raise PoseError(
                path, f"{base}/{sorted(unknown)[0]}", "unknown key (expected model, skin, joints)"
            )
        if "model" in obj:
            if not isinstance(obj["model"], str):
                raise PoseError(path, f"{base}/model", "must be a string (a path)")
            model = model or str(Path(path).parent / obj["model"])
        if "skin" in obj:
            if not (is_int(obj["skin"]) or isinstance(obj["skin"], str)):
                raise PoseError(path, f"{base}/skin", "must be a skin index or name")
            skin = obj["skin"] if skin is None else skin
        joints = obj.get("joints", {})
        if not isinstance(joints, dict):
            raise PoseError(
                path, f"{base}/joints", "must be an object keyed by joint name or node index"
            )
        frames.append({k: _entry(path, f"{base}/joints/{_esc(k)}", v) for k, v in joints.items()})
    return PoseFile(path, model, skin, frames, is_list)


def _vec(path: str, ptr: str, v, n: int) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n or not all(finite_float(x) is not None for x in v):
        raise PoseError(path, ptr, f"expected {n} finite numbers")
    return np.array(v, dtype=np.float64)


def _entry(path: str, ptr: str, e) -> dict:
    if not isinstance(e, dict):
        raise PoseError(path, ptr, "a joint entry must be an object")
    bad = set(e) - KEYS
    if bad:
        raise PoseError(
            path, f"{ptr}/{sorted(bad)[0]}", f"unknown key (expected {', '.join(sorted(KEYS))})"
        )
    out = {}
    if "translation" in e:
        out["translation"] = _vec(path, f"{ptr}/translation", e["translation"], 3)
    if "scale" in e:
        out["scale"] = _vec(path, f"{ptr}/scale", e["scale"], 3)
    if "rotation" in e and "euler" in e:
        raise PoseError(path, ptr, "give either rotation or euler, not both")
    if "rotation" in e:
        q = _vec(path, f"{ptr}/rotation", e["rotation"], 4)
        norm = np.linalg.norm(q)
        if norm < 1e-12:
            raise PoseError(path, f"{ptr}/rotation", "a zero quaternion is not a rotation")
        out["rotation"] = q / norm
    if "euler" in e:
        order = e.get("order", "XYZ")
        if not isinstance(order, str) or sorted(order.upper()) != ["X", "Y", "Z"]:
            raise PoseError(path, f"{ptr}/order", "order must be a permutation of XYZ")
        degrees = e.get("degrees", True)
        if not isinstance(degrees, bool):
            raise PoseError(path, f"{ptr}/degrees", "must be true or false")
        out["rotation"] = euler_to_quat(
            _vec(path, f"{ptr}/euler", e["euler"], 3), order.upper(), degrees
        )
    elif "order" in e or "degrees" in e:
        raise PoseError(path, ptr, "order/degrees apply only with euler")
    if "matrix" in e:
        m = e["matrix"]
        if not isinstance(m, list) or len(m) != 4:
            raise PoseError(path, f"{ptr}/matrix", "expected 4 rows of 4 numbers (row-major)")
        out = {
            "matrix": np.stack([_vec(path, f"{ptr}/matrix/{r}", row, 4) for r, row in enumerate(m)])
        }
        if set(e) & {"translation", "rotation", "scale", "euler"}:
            raise PoseError(
                path, ptr, "matrix replaces the whole local transform; do not combine it with TRS"
            )
    return out
