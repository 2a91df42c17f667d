"""Advance widths of a TrueType font's glyphs, read from the file (head, hhea, hmtx and a
format 4 cmap): the real text widths the render tests measure labels with."""

from __future__ import annotations

import struct
from pathlib import Path

DEJAVU = Path("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")


def advance_widths(path: Path) -> tuple[dict[int, float], float]:
    """({code point: advance in em}, the widest advance in em) of the font at ``path``."""
    data = path.read_bytes()
    (n,) = struct.unpack_from(">H", data, 4)
    tables = {}
    for k in range(n):
        tag, _, off, length = struct.unpack_from(">4sIII", data, 12 + 16 * k)
        tables[tag.decode("latin-1")] = (off, length)
    (units,) = struct.unpack_from(">H", data, tables["head"][0] + 18)
    (nmetrics,) = struct.unpack_from(">H", data, tables["hhea"][0] + 34)
    hmtx = tables["hmtx"][0]
    adv = [struct.unpack_from(">H", data, hmtx + 4 * g)[0] for g in range(nmetrics)]
    cmap = tables["cmap"][0]
    (count,) = struct.unpack_from(">H", data, cmap + 2)
    sub = None
    for k in range(count):
        pid, eid, off = struct.unpack_from(">HHI", data, cmap + 4 + 8 * k)
        if (pid, eid) in ((3, 1), (0, 3)) and struct.unpack_from(">H", data, cmap + off)[0] == 4:
            sub = cmap + off
            break
    assert sub is not None, "no format 4 Unicode cmap"
    (segx2,) = struct.unpack_from(">H", data, sub + 6)
    seg = segx2 // 2
    ends = struct.unpack_from(f">{seg}H", data, sub + 14)
    starts = struct.unpack_from(f">{seg}H", data, sub + 16 + segx2)
    deltas = struct.unpack_from(f">{seg}h", data, sub + 16 + 2 * segx2)
    ro_at = sub + 16 + 3 * segx2
    ranges = struct.unpack_from(f">{seg}H", data, ro_at)
    out = {}
    for s in range(seg):
        for c in range(starts[s], min(ends[s], 0x2FFF) + 1):
            if ranges[s] == 0:
                g = (c + deltas[s]) & 0xFFFF
            else:
                (g,) = struct.unpack_from(
                    ">H", data, ro_at + 2 * s + ranges[s] + 2 * (c - starts[s])
                )
                g = (g + deltas[s]) & 0xFFFF if g else 0
            out[c] = adv[min(g, nmetrics - 1)] / units
    return out, max(adv) / units
