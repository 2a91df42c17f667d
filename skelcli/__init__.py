"""skelcli: inspect the skeletons inside glTF 2.0 assets.

import skelcli
asset = skelcli.load("model.glb")
sk = asset.skeleton(0)
world = skelcli.solve_fk(sk.parents, sk.rest_local())

The commands' Python APIs are modules of their own: ``skelcli.check`` (and
``skelcli.check.runner``), ``skelcli.fix``, ``skelcli.diff``, ``skelcli.fk``, ``skelcli.output``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = [
    "Asset",
    "AssetError",
    "Hierarchy",
    "Skeleton",
    "UsageError",
    "__version__",
    "load",
    "solve_fk",
]

if TYPE_CHECKING:  # what the lazy names below are, for type checkers and IDEs
    from .errors import AssetError, UsageError
    from .model.fk import solve_fk
    from .model.hierarchy import Hierarchy
    from .model.loader import Asset, Skeleton, load

_SUBMODULES = ("check", "fix", "diff", "fk", "output")


def __getattr__(name: str):
    # numpy and the loader are imported on first use so `skelcli --version` stays instant
    if name in ("load", "Asset", "Skeleton"):
        from .model import loader

        return getattr(loader, name)
    if name == "solve_fk":
        from .model.fk import solve_fk

        return solve_fk
    if name == "Hierarchy":
        from .model.hierarchy import Hierarchy

        return Hierarchy
    if name in ("AssetError", "UsageError"):
        from . import errors

        return getattr(errors, name)
    if name in _SUBMODULES:  # skelcli.fk.relative after a bare `import skelcli`
        return importlib.import_module(f"skelcli.{name}")
    raise AttributeError(f"module 'skelcli' has no attribute {name!r}")
