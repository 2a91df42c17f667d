"""skelcli: inspect the skeletons inside glTF 2.0 assets.

import skelcli
asset = skelcli.load("model.glb")
sk = asset.skeleton(0)
world = skelcli.solve_fk(sk.parents, sk.rest_local())
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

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

# Module paths of the Python API from before the layered layout (issue 15), kept stable: each is
# the module it names, imported on first use (``from skelcli.check import lint_file`` works).
_ALIASES = {
    "skelcli.check": "skelcli.commands.check",
    "skelcli.fix": "skelcli.commands.fix",
    "skelcli.diff": "skelcli.commands.diff",
    "skelcli.fk": "skelcli.model.fk",
}


class _AliasFinder:
    """Finds ``skelcli.check`` (and its submodules) as the module it stands for."""

    @staticmethod
    def find_spec(name: str, path=None, target=None):
        for old, new in _ALIASES.items():
            if name == old or name.startswith(old + "."):
                real = importlib.import_module(new + name[len(old) :])
                loader = _AliasLoader(real)  # create_module/exec_module: what importlib calls
                return importlib.util.spec_from_loader(name, loader)  # type: ignore[arg-type]
        return None


class _AliasLoader:
    def __init__(self, module):
        self.module = module

    def create_module(self, spec):
        self.spec = self.module.__spec__  # restored below: the alias must not rename the module
        return self.module

    def exec_module(self, module) -> None:
        module.__spec__ = self.spec


# first: a stale skelcli/check/ folder (bytecode of an older install) must not shadow the alias
sys.meta_path.insert(0, _AliasFinder())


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
    if "skelcli." + name in _ALIASES:  # skelcli.fk.relative, skelcli.fix.plan, ...
        return importlib.import_module(_ALIASES["skelcli." + name])
    if name == "output":
        return importlib.import_module("skelcli.output")
    raise AttributeError(f"module 'skelcli' has no attribute {name!r}")
