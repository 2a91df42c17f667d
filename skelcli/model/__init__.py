"""The skeleton model: the one reader of a glTF document and everything computed from it.

``reader`` (arrays plus diagnostics worded by ``skelcli.rules``), ``hierarchy`` (flat,
depth-sorted hierarchies: relationships only), ``rest``, ``animation`` (clips as the JSON holds
them), ``sampling`` (their keys interpolated) and ``pose`` (local transforms), ``transforms``, ``fk`` and ``kernels`` (world transforms), ``state`` (hierarchy
state: locals and worlds kept apart from the hierarchy), ``skinning``, ``loader`` (the
``Asset`` of the Python API), ``pointers`` (the nodes a JSON pointer names).

May import: ``skelcli.file``, ``skelcli.rules``, ``skelcli.errors``, ``skelcli.limits``, numpy.
Never a command, an output format or the CLI.
"""
