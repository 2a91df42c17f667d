"""The skeleton model: the one reader of a glTF document and everything computed from it.

``reader`` (arrays plus diagnostics worded by ``skelcli.rules``; ``diagnostics``, ``bulk``: its
vectorised fast paths), ``hierarchy`` (flat, depth-sorted hierarchies: relationships only),
``rest``, ``animation`` (clips as the JSON holds them), ``sampling`` (their keys interpolated)
and ``pose`` (local transforms), ``transforms``, ``rotations``, ``fk`` and ``kernels`` (world
transforms), ``state`` (hierarchy state: locals and worlds kept apart from the hierarchy),
``skinning``, ``loader`` (the ``Asset`` and ``Skeleton`` of the Python API), ``pointers`` (the
nodes a JSON pointer names), ``humanoid`` (VRM bone tables and maps, automatic maps, T-pose
measures), ``retarget`` (poses carried between rigs through normalized humanoid rotations),
``fold`` and ``bvh_motion`` (joints-only hierarchies, motion to and from BVH channels).

May import: ``skelcli.file``, ``skelcli.rules``, ``skelcli.errors``, ``skelcli.limits``, numpy.
Never a command, an output format or the CLI.
"""
