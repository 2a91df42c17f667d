"""Pose files: per-joint overrides of the local TRS (or the whole local matrix).

    {"model": "model.glb", "skin": 0,
     "joints": {"LeftArm": {"rotation": [x, y, z, w]},
                "Spine": {"euler": [10, 0, 45], "order": "XYZ", "degrees": true},
                "3": {"translation": [0, 1, 0], "scale": [1, 1, 1]},
                "Head": {"matrix": [[...], [...], [...], [...]]}}}

A file may also hold a list of such objects: one frame each.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .document import is_int, is_number
from .errors import SkelcliError, closest
from .transforms import euler_to_quat

MAX_POSE_BYTES = 64 << 20
KEYS = {"translation", "rotation", "scale", "euler", "order", "degrees", "matrix"}


class PoseError(SkelcliError):
    def __init__(self, file: str, ptr: str, message: str):
        super().__init__(f"{file}: {ptr}: {message}" if ptr else f"{file}: {message}")


@dataclass
class PoseFile:
    path: str
    model: str | None  # resolved against the pose file's folder
    skin: int | str | None
    frames: list[dict]  # [{joint key: entry}], keys still unresolved

    def resolve(self, names: list[str], nodes: list[int]) -> list[dict[int, dict]]:
        """Map joint keys (names, else glTF node indices) to node indices."""
        by_name = {}
        for n, name in zip(nodes, names):
            by_name.setdefault(name, n)
        out = []
        for f, frame in enumerate(self.frames):
            res = {}
            for key, entry in frame.items():
                if key in by_name:
                    node = by_name[key]
                elif key.isascii() and key.isdigit() and int(key) in nodes:
                    node = int(key)
                else:
                    raise PoseError(self.path, self._ptr(f, key),
                                    f"no joint named {key!r} in the hierarchy{closest(key, names)}")
                res[node] = entry
            out.append(res)
        return out

    def _ptr(self, f: int, key: str) -> str:
        k = key.replace("~", "~0").replace("/", "~1")
        return f"/{f}/joints/{k}" if self.is_list else f"/joints/{k}"

    is_list: bool = False


def read_pose(path: str) -> PoseFile:
    from .document import parse_json, read_bounded
    from .errors import AssetError

    try:
        with open(path, "rb") as f:
            raw = read_bounded(f, MAX_POSE_BYTES + 1)  # also for a FIFO or /dev/zero
    except FileNotFoundError:
        raise PoseError(path, "", "no such file") from None
    except IsADirectoryError:
        raise PoseError(path, "", "is a directory, not a pose file") from None
    except OSError as e:
        raise PoseError(path, "", f"cannot read: {e.strerror or e}") from None
    if len(raw) > MAX_POSE_BYTES:
        raise PoseError(path, "", f"larger than the {MAX_POSE_BYTES >> 20} MiB limit for pose files")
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
            raise PoseError(path, f"{base}/{sorted(unknown)[0]}", "unknown key (expected model, skin, joints)")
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
            raise PoseError(path, f"{base}/joints", "must be an object keyed by joint name or node index")
        frames.append({k: _entry(path, f"{base}/joints/{k}", v) for k, v in joints.items()})
    return PoseFile(path, model, skin, frames, is_list)


def _finite(x) -> bool:
    return math.isfinite(x) if isinstance(x, float) else abs(x) < 1 << 1000


def _vec(path: str, ptr: str, v, n: int) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n or not all(is_number(x) and _finite(x) for x in v):
        raise PoseError(path, ptr, f"expected {n} finite numbers")
    return np.array(v, dtype=np.float64)


def _entry(path: str, ptr: str, e) -> dict:
    if not isinstance(e, dict):
        raise PoseError(path, ptr, "a joint entry must be an object")
    bad = set(e) - KEYS
    if bad:
        raise PoseError(path, f"{ptr}/{sorted(bad)[0]}", f"unknown key (expected {', '.join(sorted(KEYS))})")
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
        out["rotation"] = euler_to_quat(_vec(path, f"{ptr}/euler", e["euler"], 3), order.upper(), degrees)
    elif "order" in e or "degrees" in e:
        raise PoseError(path, ptr, "order/degrees apply only with euler")
    if "matrix" in e:
        m = e["matrix"]
        if not isinstance(m, list) or len(m) != 4:
            raise PoseError(path, f"{ptr}/matrix", "expected 4 rows of 4 numbers (row-major)")
        out = {"matrix": np.stack([_vec(path, f"{ptr}/matrix/{r}", row, 4) for r, row in enumerate(m)])}
        if set(e) & {"translation", "rotation", "scale", "euler"}:
            raise PoseError(path, ptr, "matrix replaces the whole local transform; do not combine it with TRS")
    return out
