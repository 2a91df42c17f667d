"""Pure humanoid core: VRM bone tables, reading VRM maps, automatic mapping, T-pose measures.

``bones`` (the VRM 1.0 tables), ``vrm`` (``read_map``), ``names`` and ``conventions/*.json``
(bone names per rig convention, as data), ``automap`` and ``skeleton`` (automatic maps),
``tpose`` (measures for the avatar rules), ``resolve`` (the map of a loaded asset).

May import: the standard library and numpy; ``resolve`` also ``model.loader`` and
``skelcli.errors``. The others work on plain data (the glTF JSON dict, joint arrays).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .automap import AutoMap, BoneMatch, auto_map
    from .bones import BONE_NAMES, PARENT, REQUIRED, V0_TO_V1, V1_TO_V0
    from .vrm import HumanoidMap, Problem, read_map

# Imported on first use: `check` reads every file's map through ``vrm`` but builds an
# automatic map (``automap``, ≈ 10 ms of imports: name tables, tokens) only with --humanoid.
_HOME = {
    "AutoMap": "automap",
    "BoneMatch": "automap",
    "auto_map": "automap",
    "BONE_NAMES": "bones",
    "PARENT": "bones",
    "REQUIRED": "bones",
    "V0_TO_V1": "bones",
    "V1_TO_V0": "bones",
    "HumanoidMap": "vrm",
    "Problem": "vrm",
    "read_map": "vrm",
}
__all__ = [
    "BONE_NAMES",
    "PARENT",
    "REQUIRED",
    "V0_TO_V1",
    "V1_TO_V0",
    "AutoMap",
    "BoneMatch",
    "HumanoidMap",
    "Problem",
    "auto_map",
    "read_map",
]


def __getattr__(name: str):
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f".{home}", __name__), name)
