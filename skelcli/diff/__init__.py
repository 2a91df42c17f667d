"""``skelcli.diff``: the Python API of ``skelcli diff`` (re-exported from
``skelcli.commands.diff``).

    from skelcli import load
    from skelcli.diff import diff_report, diff_text
    print(diff_text(diff_report(load("a.glb"), load("b.glb"))))

May import: ``skelcli.commands.diff`` (what it re-exports). Nothing below imports it.
"""

from __future__ import annotations

from ..commands.diff import (
    DEFAULT_TOLERANCE,
    VERDICTS,
    Delta,
    DiffReport,
    JointDiff,
    delta,
    diff_json,
    diff_report,
    diff_text,
)

__all__ = [
    "DEFAULT_TOLERANCE",
    "VERDICTS",
    "Delta",
    "DiffReport",
    "JointDiff",
    "delta",
    "diff_json",
    "diff_report",
    "diff_text",
]
