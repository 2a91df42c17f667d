"""Run every rule family over one file; never raises."""
from __future__ import annotations

from typing import Callable

import numpy as np

from ...file.document import Document
from ...errors import AssetError
from . import animations, frames, humanoid, meshes, skins, structure
from .context import Ctx
from .findings import Finding, Options

Family = tuple[str, Callable[[Ctx], None]]
FAMILIES: tuple[Family, ...] = (structure.FAMILIES + frames.FAMILIES + skins.FAMILIES + meshes.FAMILIES
                                + animations.FAMILIES + humanoid.FAMILIES)


def lint_file(path: str, opts: Options | None = None) -> list[Finding]:
    """All findings for one glTF/GLB file (unfiltered, default severities)."""
    opts = opts or Options()
    try:
        doc = Document(path, allow_outside=opts.allow_outside)
    except AssetError as e:
        return [_finding("SK000", e.pointer, detail=e.message)]
    except (RecursionError, MemoryError) as e:
        return [_finding("SK000", "", detail=f"cannot parse: {type(e).__name__}")]
    except Exception as e:  # pragma: no cover - last resort, never a traceback
        return [_finding("SK000", "", detail=f"cannot read: {type(e).__name__}: {e}")]
    ctx = Ctx(doc, opts)
    for name, fn in (("reader", _read),) + FAMILIES:
        try:
            with np.errstate(all="ignore"):
                fn(ctx)
        except AssetError as e:
            ctx.add("SK002", e.pointer, detail=e.message)
        except (RecursionError, MemoryError) as e:
            ctx.add("SK001", "", family=name, detail=type(e).__name__)
        except Exception as e:  # one broken family must not hide the others
            ctx.add("SK001", "", family=name, detail=f"{type(e).__name__}: {e}")
    for d in ctx.reader.diagnostics:  # every part the families read, accessors included
        ctx.report(d)
    return _dedupe(ctx.findings)


def _read(ctx: Ctx) -> None:
    """The reader's own diagnostics (version, extensions, graph, transforms, skins, channels)."""
    ctx.reader.read_all()


def _finding(code: str, ptr: str, **fields) -> Finding:
    from ...rules import BY_CODE

    r = BY_CODE[code]
    return Finding(code, r.severity, ptr, r.message.format(**fields), r.gltf_validator)


def _dedupe(findings: list[Finding]) -> list[Finding]:
    seen, out = set(), []
    for f in findings:
        if f not in seen:
            seen.add(f)
            out.append(f)
    return out
