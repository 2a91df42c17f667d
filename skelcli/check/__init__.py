"""``skelcli.check``: the Python API of ``skelcli check`` (the linter lives in
``skelcli.commands.check``; this module re-exports what users call).

    from skelcli.check import lint_file
    for f in lint_file("model.glb"):
        print(f.code, f.severity, f.pointer, f.message, f.gltf_validator)

``skelcli.check.runner.check_files`` checks many files with a configuration.

May import: ``skelcli.commands.check`` and ``skelcli.rules`` (what it re-exports). Nothing below
imports it.
"""

from __future__ import annotations

from ..commands.check.findings import Finding, Options
from ..commands.check.lint import lint_file
from ..rules import RULES

__all__ = ["RULES", "Finding", "Options", "lint_file"]
