"""`skelcli motion`: is a clip usable? Seam, root travel, feet, bone stretch and jitter per clip.

``report`` (``motion_report`` → ``MotionReport``: the measures, in units of the rest height H),
``contracts`` (what a clip should be: ``[tool.skelcli.clips]``), ``render`` (table, JSON),
``plot`` (SVG), ``player`` (a self-contained HTML clip player).

May import: ``skelcli.model``, ``skelcli.output``, ``skelcli.errors``, ``skelcli.limits`` (no
other command: ``check`` and ``fix`` use this one).
"""
