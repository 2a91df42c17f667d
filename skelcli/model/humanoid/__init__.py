"""Pure humanoid core: VRM bone tables, reading VRM maps, automatic mapping, T-pose measures.

``bones`` (the VRM 1.0 tables), ``vrm`` (``read_map``), ``names`` and ``conventions/*.json``
(bone names per rig convention, as data), ``automap`` and ``skeleton`` (automatic maps),
``tpose`` (measures for the avatar rules), ``resolve`` (the map of a loaded asset).

May import: the standard library and numpy; ``resolve`` also ``model.loader`` and
``skelcli.errors``. The others work on plain data (the glTF JSON dict, joint arrays).
"""
from .automap import AutoMap, BoneMatch, auto_map
from .bones import BONE_NAMES, PARENT, REQUIRED, V0_TO_V1, V1_TO_V0
from .vrm import HumanoidMap, Problem, read_map

__all__ = ["AutoMap", "BoneMatch", "auto_map", "BONE_NAMES", "PARENT", "REQUIRED",
           "V0_TO_V1", "V1_TO_V0", "HumanoidMap", "Problem", "read_map"]
