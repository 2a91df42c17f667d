"""The mesh primitives rules and sizes read: attributes per primitive, complete JOINTS_n /
WEIGHTS_n pairs (meshes' rules and magnitude's skinned vertices share these)."""

from __future__ import annotations

from .context import Ctx


def primitives(ctx: Ctx, m: int):
    for k, prim in enumerate(ctx.arr("primitives", ctx.item("meshes", m))):
        if isinstance(prim, dict):
            attrs = prim.get("attributes")
            yield k, prim, attrs if isinstance(attrs, dict) else {}


def joint_sets(ctx: Ctx, attrs: dict) -> list[tuple[int, int, int]]:
    """(set n, JOINTS_n accessor, WEIGHTS_n accessor) for complete, matching pairs."""
    out = []
    n = 0
    while f"JOINTS_{n}" in attrs and f"WEIGHTS_{n}" in attrs:
        j, w = (
            ctx.ref(attrs[f"JOINTS_{n}"], "accessors"),
            ctx.ref(attrs[f"WEIGHTS_{n}"], "accessors"),
        )
        ji, wi = ctx.accessor(j), ctx.accessor(w)
        if (
            j is None
            or w is None
            or ji is None
            or wi is None
            or ji.type != "VEC4"
            or wi.type != "VEC4"
            or ji.count != wi.count
        ):
            break
        out.append((n, j, w))
        n += 1
    return out
