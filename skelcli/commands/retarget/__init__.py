"""`skelcli retarget`: motion moved between rigs through normalized humanoid rotations
(VRMC_vrm_animation's *how_to_transform_human_pose.md*).

``rigs`` reads a source or target (glTF, VRM, VRMA, BVH) into rest data plus a bone map,
``solve`` turns a source clip into the target's tracks, ``write`` appends them to the target
(the byte-preserving editor `fix` uses) or writes a VRMA.

    from skelcli.commands.retarget.solve import run_retarget

May import: the model layer (humanoid maps, ``retarget``, ``bvh_motion``), the file layer (``bvh``,
``edit``), ``skelcli.output``; no other command.
"""
