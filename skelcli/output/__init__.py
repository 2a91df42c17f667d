"""Shared output: atomic writes (``atomic``) and the formats several commands share.

May import: the standard library, ``skelcli.errors``. Never the model or a command.
"""

from __future__ import annotations

from .atomic import atomic_output, same_file

__all__ = ["atomic_output", "same_file"]
