"""``skelcli check``: the asset-CI linter.

    from skelcli.commands.check import lint_file   # skelcli.check re-exports it
    for f in lint_file("model.glb"):
        print(f.code, f.severity, f.pointer, f.message, f.gltf_validator)

The rule catalogue is ``skelcli.rules.RULES`` (the one registry, below the reader); rule
families live in ``structure``, ``frames``, ``skins``, ``meshes`` and ``animations``, over the
shared ``context``; ``lint`` runs them on one file, ``runner`` on many (``parallel``: ``--jobs``
in a process pool); ``formats`` renders findings.

May import: the model, file and output layers, ``skelcli.rules``, and ``commands.render`` (the
HTML report's pictures). The context imports no rule family.
"""

from __future__ import annotations

__all__ = ["RULES", "Finding", "Options", "lint_file"]


def __getattr__(name: str):
    if name == "lint_file":
        from .lint import lint_file

        return lint_file
    if name in ("Finding", "Options"):
        from . import findings

        return getattr(findings, name)
    if name == "RULES":
        from ...rules import RULES

        return RULES
    raise AttributeError(f"module 'skelcli.commands.check' has no attribute {name!r}")
