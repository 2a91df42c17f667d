"""skelcli: inspect the skeletons inside glTF 2.0 assets.

    import skelcli
    asset = skelcli.load("model.glb")
    sk = asset.skeleton(0)
    world = skelcli.solve_fk(sk.parents, sk.rest_local())
"""
from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["load", "solve_fk", "AssetError", "UsageError", "Asset", "Skeleton", "Hierarchy",
           "__version__"]


def __getattr__(name: str):
    # numpy and the loader are imported on first use so `skelcli --version` stays instant
    if name in ("load", "Asset", "Skeleton"):
        from . import loader
        return getattr(loader, name)
    if name == "solve_fk":
        from .fk import solve_fk
        return solve_fk
    if name == "Hierarchy":
        from .hierarchy import Hierarchy
        return Hierarchy
    if name in ("AssetError", "UsageError"):
        from . import errors
        return getattr(errors, name)
    raise AttributeError(f"module 'skelcli' has no attribute {name!r}")
