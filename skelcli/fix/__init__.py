"""``skelcli.fix``: the Python API of ``skelcli fix`` (re-exported from
``skelcli.commands.fix``).

    from skelcli import load
    from skelcli.fix import plan
    editor, repairs = plan(load("model.glb"), {"SK206", "SK601"})
    data, extra_files = editor.render("fixed.glb")

May import: ``skelcli.commands.fix`` (what it re-exports). Nothing below imports it.
"""

from __future__ import annotations

from ..commands.fix.repairs import FIXES, Repair, plan

__all__ = ["FIXES", "Repair", "plan"]
