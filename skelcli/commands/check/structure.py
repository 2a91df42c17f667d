"""Structure rules: references, JSON types, node graph, scenes, matrix+TRS, depth."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from ...errors import AssetError
from ...file.document import _show, resolve_uri
from ...model.diagnostics import reference
from .context import Ctx

TOP_ARRAYS = (
    "accessors",
    "animations",
    "bufferViews",
    "buffers",
    "cameras",
    "images",
    "materials",
    "meshes",
    "nodes",
    "samplers",
    "scenes",
    "skins",
    "textures",
)


def check_types(ctx: Ctx) -> None:
    """Top-level arrays and their items, and node transform properties."""
    for key in TOP_ARRAYS:
        if key not in ctx.json:
            continue
        v = ctx.json[key]
        if not isinstance(v, list):
            ctx.add("SK102", f"/{key}", expected="an array", got=_show(v))
            continue
        for i, item in enumerate(v):
            if not isinstance(item, dict):
                ctx.add("SK102", f"/{key}/{i}", expected="an object", got=_show(item))
    for top, key, want in NESTED:
        for i, obj in _objs(ctx, top):
            if key in obj and not isinstance(obj[key], want):
                ctx.add("SK102", f"/{top}/{i}/{key}", expected=_WANT[want], got=_show(obj[key]))
    for m, mesh in _objs(ctx, "meshes"):
        for k, prim in enumerate(ctx.arr("primitives", mesh)):
            p = f"/meshes/{m}/primitives/{k}"
            if not isinstance(prim, dict):
                ctx.add("SK102", p, expected="an object", got=_show(prim))
            elif "attributes" in prim and not isinstance(prim["attributes"], dict):
                ctx.add(
                    "SK102", f"{p}/attributes", expected="an object", got=_show(prim["attributes"])
                )
    for a, anim in _objs(ctx, "animations"):
        for c, ch in enumerate(ctx.arr("channels", anim)):
            if isinstance(ch, dict) and "target" in ch and not isinstance(ch["target"], dict):
                ctx.add(
                    "SK102",
                    f"/animations/{a}/channels/{c}/target",
                    expected="an object",
                    got=_show(ch["target"]),
                )
    for i, node in _objs(ctx, "nodes"):  # transforms and children: the reader's diagnostics
        if "name" in node and not isinstance(node["name"], str):
            ctx.add("SK102", f"/nodes/{i}/name", expected="a string", got=_show(node["name"]))


NESTED = (
    ("scenes", "nodes", list),
    ("skins", "joints", list),
    ("meshes", "primitives", list),
    ("animations", "channels", list),
    ("animations", "samplers", list),
)
_WANT = {list: "an array", dict: "an object"}


def _pointer(parts: tuple) -> str:
    return "".join(f"/{_esc(x) if isinstance(x, str) else x}" for x in parts)


def references(ctx: Ctx) -> Iterator[tuple[tuple, Any, Any]]:
    """Every (pointer tokens, value, target array) index reference this tool relies on. The
    pointer is a tuple (``_pointer`` joins it): a file holds hundreds of references and
    nearly all are valid, so the string is made only for the few that are not."""
    j = ctx.json
    if "scene" in j:
        yield ("scene",), j["scene"], "scenes"
    for s, scene in _objs(ctx, "scenes"):
        yield from _list_refs(ctx, scene, "nodes", ("scenes", s), "nodes")
    for i, node in _objs(ctx, "nodes"):
        yield from _list_refs(ctx, node, "children", ("nodes", i), "nodes")
        for key, target in (("mesh", "meshes"), ("skin", "skins"), ("camera", "cameras")):
            if key in node:
                yield ("nodes", i, key), node[key], target
    for s, skin in _objs(ctx, "skins"):
        yield from _list_refs(ctx, skin, "joints", ("skins", s), "nodes")
        if "skeleton" in skin:
            yield ("skins", s, "skeleton"), skin["skeleton"], "nodes"
        if "inverseBindMatrices" in skin:
            yield ("skins", s, "inverseBindMatrices"), skin["inverseBindMatrices"], "accessors"
    for m, mesh in _objs(ctx, "meshes"):
        for k, prim in enumerate(ctx.arr("primitives", mesh)):
            if not isinstance(prim, dict):
                continue
            attrs = prim.get("attributes")
            if isinstance(attrs, dict):
                for name, v in attrs.items():
                    yield ("meshes", m, "primitives", k, "attributes", str(name)), v, "accessors"
            if "indices" in prim:
                yield ("meshes", m, "primitives", k, "indices"), prim["indices"], "accessors"
            for t, target in enumerate(ctx.arr("targets", prim)):
                if isinstance(target, dict):
                    for name, v in target.items():
                        yield (
                            ("meshes", m, "primitives", k, "targets", t, str(name)),
                            v,
                            "accessors",
                        )
            if "material" in prim:
                yield ("meshes", m, "primitives", k, "material"), prim["material"], "materials"
    for a, anim in _objs(ctx, "animations"):
        for s, smp in enumerate(ctx.arr("samplers", anim)):
            if isinstance(smp, dict):
                for key in ("input", "output"):
                    if key in smp:
                        yield ("animations", a, "samplers", s, key), smp[key], "accessors"
        nsamp = len(ctx.arr("samplers", anim))
        for c, ch in enumerate(ctx.arr("channels", anim)):
            if not isinstance(ch, dict):
                continue
            if "sampler" in ch:
                yield (
                    ("animations", a, "channels", c, "sampler"),
                    ch["sampler"],
                    ("samplers", nsamp),
                )
            aim = ch.get("target")
            if isinstance(aim, dict) and "node" in aim:
                yield ("animations", a, "channels", c, "target", "node"), aim["node"], "nodes"
    for i, acc in _objs(ctx, "accessors"):
        if "bufferView" in acc:
            yield ("accessors", i, "bufferView"), acc["bufferView"], "bufferViews"
        sparse = acc.get("sparse")
        if isinstance(sparse, dict):
            for part in ("indices", "values"):
                sp = sparse.get(part)
                if isinstance(sp, dict) and "bufferView" in sp:
                    yield (
                        ("accessors", i, "sparse", part, "bufferView"),
                        sp["bufferView"],
                        "bufferViews",
                    )
    for i, tex in _objs(ctx, "textures"):
        for key, target in (("source", "images"), ("sampler", "samplers")):
            if key in tex:
                yield ("textures", i, key), tex[key], target
    for i, img in _objs(ctx, "images"):
        if "bufferView" in img:
            yield ("images", i, "bufferView"), img["bufferView"], "bufferViews"
    for i, mat in _objs(ctx, "materials"):
        yield from _texture_refs(("materials", i), mat)
    for i, bv in _objs(ctx, "bufferViews"):
        if "buffer" in bv:
            yield ("bufferViews", i, "buffer"), bv["buffer"], "buffers"


TEXTURE_INFOS = ("normalTexture", "occlusionTexture", "emissiveTexture")
PBR_INFOS = ("baseColorTexture", "metallicRoughnessTexture")


def _texture_refs(p: tuple, mat: dict):
    infos = [((*p, k), mat.get(k)) for k in TEXTURE_INFOS]
    pbr = mat.get("pbrMetallicRoughness")
    if isinstance(pbr, dict):
        infos += [((*p, "pbrMetallicRoughness", k), pbr.get(k)) for k in PBR_INFOS]
    for ptr, info in infos:
        if isinstance(info, dict) and "index" in info:
            yield (*ptr, "index"), info["index"], "textures"


def _objs(ctx: Ctx, key: str) -> Iterator[tuple[int, dict]]:
    for i, v in enumerate(ctx.arr(key)):
        if isinstance(v, dict):
            yield i, v


def _list_refs(ctx: Ctx, obj: dict, key: str, ptr: tuple, target: str):
    for k, v in enumerate(ctx.arr(key, obj)):
        yield (*ptr, key, k), v, target


def _esc(s: str) -> str:
    return str(s).replace("~", "~0").replace("/", "~1")


def check_references(ctx: Ctx) -> None:
    """Every reference, with the reader's one index validation (its own findings merge)."""
    counts: dict[str, int] = {}
    for parts, value, target in references(ctx):
        if isinstance(target, tuple):
            what, count = target
        else:
            what, count = target, counts.get(target)
            if count is None:
                count = counts[target] = ctx.count(target)
        if type(value) is int and 0 <= value < count:  # valid: no pointer needed
            continue
        _, d = reference(value, _pointer(parts), count, what)
        if d:
            ctx.report(d)


def check_graph(ctx: Ctx) -> None:
    g = ctx.graph  # loops (SK103) and double parents (SK104): the reader's diagnostics
    for s, scene in _objs(ctx, "scenes"):
        for k, v in enumerate(ctx.arr("nodes", scene)):
            n = ctx.ref(v, "nodes")
            if n is not None and g.listed[n] >= 0:
                ctx.add(
                    "SK105", f"/scenes/{s}/nodes/{k}", node=ctx.label(n), parent=int(g.listed[n])
                )
    for i, node in _objs(ctx, "nodes"):
        trs = [k for k in ("translation", "rotation", "scale") if k in node]
        if "matrix" in node and trs:
            ctx.add("SK106", f"/nodes/{i}/matrix", node=ctx.label(i), trs="/".join(trs))
    if len(g.depth):
        deepest = int(g.depth.argmax())
        levels = int(g.depth[deepest]) + 1
        if levels > ctx.opts.max_depth:
            ctx.add(
                "SK107",
                f"/nodes/{deepest}",
                node=ctx.label(deepest),
                depth=levels,
                limit=ctx.opts.max_depth,
            )


def check_uris(ctx: Ctx) -> None:
    """Image URIs that are not local files inside the asset's folder (buffers: SK002)."""
    for i, obj in _objs(ctx, "images"):
        uri = obj.get("uri")
        if not isinstance(uri, str) or uri.startswith("data:"):
            continue
        ptr = f"/images/{i}/uri"
        try:
            resolve_uri(uri, ptr, ctx.doc.folder, ctx.opts.allow_outside)
        except AssetError as e:
            ctx.add("SK108", ptr, detail=e.message)


FAMILIES = (
    ("types", check_types),
    ("references", check_references),
    ("graph", check_graph),
    ("uris", check_uris),
)
