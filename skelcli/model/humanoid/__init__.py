"""Pure humanoid core: VRM bone tables, reading VRM maps, automatic mapping, T-pose measures.

Depends on the standard library and numpy only, so the reader and commands
can call it with plain data (the glTF JSON dict, joint arrays).
"""
from .automap import AutoMap, BoneMatch, auto_map
from .bones import BONE_NAMES, PARENT, REQUIRED, V0_TO_V1, V1_TO_V0
from .vrm import HumanoidMap, Problem, read_map

__all__ = ["AutoMap", "BoneMatch", "auto_map", "BONE_NAMES", "PARENT", "REQUIRED",
           "V0_TO_V1", "V1_TO_V0", "HumanoidMap", "Problem", "read_map"]
