"""`skelcli fix`: ``repairs.plan(asset, codes, options)`` → the editor's changes and the
``Repair`` list; ``write`` (``run_fix``) reports them and writes the file.

    from skelcli.commands.fix import plan   # skelcli.fix re-exports it

May import: ``commands.check`` (what to repair), the model and file layers (``file.edit``
writes), ``skelcli.output``.
"""

from __future__ import annotations

__all__ = ["FIXES", "Repair", "plan"]


def __getattr__(name: str):
    if name in __all__:
        from . import repairs

        return getattr(repairs, name)
    raise AttributeError(f"module 'skelcli.commands.fix' has no attribute {name!r}")
