"""The SK611 repair: animation sampler accessors out of bufferViews with a byteStride (the
spec forbids one there), with the fewest bytes changed."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...file.edit import Change, Editor

if TYPE_CHECKING:
    from ...model.loader import Asset
    from .repairs import Repair


def _sampler_views(asset: Asset) -> dict[int, list[int]]:
    """{bufferView with a byteStride: [sampler input/output accessors in it]}, in file order."""
    rd = asset.reader
    out: dict[int, list[int]] = {}
    for clip in rd.clips:
        for refs in clip.sampler_refs:
            for acc in refs[:2]:
                info = rd.accessor(acc)
                if acc is None or info is None or info.view is None:
                    continue
                if "byteStride" in rd.item("bufferViews", info.view):
                    accs = out.setdefault(info.view, [])
                    if acc not in accs:
                        accs.append(acc)
    return out


def sampler_strides(asset: Asset, ed: Editor, r: Repair) -> None:
    """Sampler accessors out of strided bufferViews, with the fewest bytes changed: where every
    accessor of the view is a sampler's and as wide as the stride, the data already lies tight
    and only ``byteStride`` goes; otherwise each sampler accessor's elements are copied, tightly
    packed, into a new bufferView appended to buffer 0 and the accessor is repointed to it (the
    old bytes stay, for the other users of the view)."""
    from ...file.accessors import element_layout

    rd = asset.reader
    for view, accs in _sampler_views(asset).items():
        vptr = f"/bufferViews/{view}"
        bv = rd.item("bufferViews", view)
        stride = bv.get("byteStride")
        if isinstance(bv.get("extensions"), dict) and bv["extensions"]:
            r.refused.append(f"{vptr}: a compressed bufferView is not edited in place")
            continue
        users = [
            i
            for i, a in enumerate(rd.array("accessors"))
            if isinstance(a, dict) and a.get("bufferView") == view
        ]
        infos = {i: rd.accessor(i) for i in users}
        known = {i: x for i, x in infos.items() if x is not None}
        tight = len(known) == len(users) and all(
            x.sparse is None and element_layout(x.ctype, x.type)[1] == stride
            for x in known.values()
        )
        if tight and set(users) <= set(accs):
            _drop_member(ed, vptr, "byteStride")
            r.changes.append(Change(r.code, f"{vptr}/byteStride", str(stride), "(removed)"))
            continue
        alone = set(users) <= set(accs) and not set(users) & _non_sampler_uses(asset)
        if alone and len(known) == len(users):
            _repack_view(asset, ed, r, view, users)
            continue
        others = _non_sampler_uses(asset)
        for acc in accs:  # the view has other users: they keep it, the samplers get copies
            if acc in others:
                _copy_for_samplers(asset, ed, r, acc, view, stride)
            else:
                _repack(asset, ed, r, acc, view, stride)


def _non_sampler_uses(asset: Asset) -> set[int]:
    """Accessors meshes (attributes, indices, morph targets) or skins (IBMs) read."""
    rd = asset.reader
    out: list[object] = []
    for mesh in rd.array("meshes"):
        for prim in rd.array("primitives", mesh):
            if not isinstance(prim, dict):
                continue
            groups = [prim.get("attributes"), *rd.array("targets", prim)]
            out.extend(v for g in groups if isinstance(g, dict) for v in g.values())
            out.append(prim.get("indices"))
    out.extend(
        skin.get("inverseBindMatrices") for skin in rd.array("skins") if isinstance(skin, dict)
    )
    return {i for i in out if type(i) is int}


def _repack_view(asset: Asset, ed: Editor, r: Repair, view: int, users: list[int]) -> None:
    """A view only sampler accessors use, rewritten in place: each accessor's elements tight,
    one after the other (4-byte aligned) from the view's start; byteStride goes, byteLength
    shrinks, the accessors' byteOffsets follow. Only that view's bytes and JSON change."""
    from ...file.accessors import COMPONENTS

    rd = asset.reader
    bv = rd.item("bufferViews", view)
    vptr = f"/bufferViews/{view}"
    infos = {i: rd.accessor(i) for i in users}
    blocks, pos = [], 0
    for acc in sorted(users, key=lambda i: getattr(infos[i], "byte_offset", 0)):
        info = infos[acc]
        raw = rd.read(acc, as_float=False)
        if info is None or info.sparse is not None or raw is None:
            r.refused.append(f"/accessors/{acc}: a sparse or unreadable accessor is not repacked")
            return
        data = np.ascontiguousarray(
            ed.current(acc, np.asarray(raw)), dtype=COMPONENTS[info.ctype][0]
        ).tobytes()
        pos += -pos % 4
        blocks.append((acc, info, pos, data))
        pos += len(data)
    b, start = int(bv["buffer"]), int(bv.get("byteOffset", 0))
    buf = ed.buffer(b)
    for acc, info, off, data in blocks:
        buf[start + off : start + off + len(data)] = data
        ed.buffer_spans.setdefault(b, []).append((start + off, start + off + len(data)))
        if off != info.byte_offset:
            ed.set(f"/accessors/{acc}/byteOffset", off)
    ed.replace(f"{vptr}/byteLength", pos)
    _drop_member(ed, vptr, "byteStride")
    r.changes.append(
        Change(
            r.code,
            vptr,
            f"byteStride {bv.get('byteStride')}, byteLength {bv.get('byteLength')}",
            f"tight: {len(blocks)} accessor(s) in {pos} bytes",
        )
    )


def _repack(asset: Asset, ed: Editor, r: Repair, acc: int, view: int, stride) -> None:
    """Accessor ``acc``'s elements, tightly packed, in a new bufferView (4-byte aligned)."""
    from ...file.accessors import COMPONENTS

    info = asset.reader.accessor(acc)
    ptr = f"/accessors/{acc}"
    if info is None or info.sparse is not None:
        r.refused.append(f"{ptr}: a sparse accessor is not repacked")
        return
    raw = asset.reader.read(acc, as_float=False)
    if raw is None:
        r.refused.append(f"{ptr}: its data cannot be read")
        return
    data = np.ascontiguousarray(
        ed.current(acc, np.asarray(raw)), dtype=COMPONENTS[info.ctype][0]
    ).tobytes()
    buf = ed.buffer(0)
    buf.extend(b"\0" * (-len(buf) % 4))
    off = len(buf)
    buf.extend(data)
    new = ed.append("bufferViews", {"buffer": 0, "byteOffset": off, "byteLength": len(data)})
    ed.set(f"{ptr}/bufferView", new)
    if info.byte_offset:
        ed.replace(f"{ptr}/byteOffset", 0)
    r.changes.append(
        Change(
            r.code,
            f"{ptr}/bufferView",
            f"{view} (byteStride {stride})",
            f"{new} (tight, {len(data)} bytes at buffer 0 offset {off})",
        )
    )


def _copy_for_samplers(asset: Asset, ed: Editor, r: Repair, acc: int, view: int, stride) -> None:
    """An accessor a mesh or skin reads too: the samplers get a tight copy (a new accessor and
    view), the other users keep the original."""
    rd = asset.reader
    info = rd.accessor(acc)
    raw = rd.read(acc, as_float=False)
    if info is None or info.sparse is not None or raw is None:
        r.refused.append(f"/accessors/{acc}: a sparse or unreadable accessor is not copied")
        return
    extra = {k: info.json[k] for k in ("normalized", "min", "max") if k in info.json}
    new = ed.add_accessor(ed.current(acc, np.asarray(raw)), info.ctype, info.type, extra)
    for clip in rd.clips:
        for s, refs in enumerate(clip.sampler_refs):
            for which, a in zip(("input", "output"), refs[:2]):
                if a == acc:
                    ptr = f"/animations/{clip.index}/samplers/{s}/{which}"
                    ed.replace(ptr, new)
                    r.changes.append(
                        Change(
                            r.code,
                            ptr,
                            f"{acc} (bufferView {view}, byteStride {stride})",
                            f"{new} (tight copy)",
                        )
                    )


def _drop_member(ed: Editor, obj_ptr: str, key: str) -> None:
    """Remove one member of a JSON object, with one of its separating commas."""
    _, vend, kstart = ed.text.where(f"{obj_ptr}/{key}")
    text = ed.text.text
    assert kstart is not None
    after = vend
    while after < len(text) and text[after] in " \t\r\n":
        after += 1
    if after < len(text) and text[after] == ",":
        after += 1
        while after < len(text) and text[after] in " \t\r\n":
            after += 1
        ed._span(kstart, after, "")
        return
    before = kstart
    while before > 0 and text[before - 1] in " \t\r\n":
        before -= 1
    if before > 0 and text[before - 1] == ",":
        before -= 1
    ed._span(before, vend, "")
