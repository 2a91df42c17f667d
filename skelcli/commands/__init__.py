"""The commands: one module or package per command, each a library function that returns a
report beside the renderers of that report (``tree``, ``fk``, ``check``, ``fix``, ``diff``,
``render``, ``info``, ``pose``, ``humanoid``, ``retarget``, ``export``).

May import: ``skelcli.output``, ``skelcli.model``, ``skelcli.file``, ``skelcli.rules``,
``skelcli.errors``, ``skelcli.limits``. Between commands only downwards: ``fix`` uses
``check``, ``check`` (its HTML report) uses ``render``; never the CLI.
"""
