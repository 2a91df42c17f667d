"""Run every rule family over one file; never raises."""

from __future__ import annotations

from collections.abc import Callable, Collection

from ...errors import AssetError

# What every check reads on its first file (a node graph, accessor data), imported here rather
# than lazily: the parent imports this module before forking the --jobs workers
# (runner.check_files), so they inherit both modules instead of each importing them (≈ 12 ms
# of CPU per worker).
from ...file import draco  # noqa: F401
from ...file.document import Document
from ...file.fp import quiet
from ...model import hierarchy  # noqa: F401
from . import animations, frames, humanoid, meshes, motion, skins, structure
from .context import Ctx
from .findings import Finding, Options

Family = tuple[str, Callable[[Ctx], None]]
FAMILIES: tuple[Family, ...] = (
    structure.FAMILIES
    + frames.FAMILIES
    + skins.FAMILIES
    + meshes.FAMILIES
    + animations.FAMILIES
    + humanoid.FAMILIES
    + motion.FAMILIES
)


def lint_file(path: str, opts: Options | None = None) -> list[Finding]:
    """All findings for one glTF/GLB file (unfiltered, default severities)."""
    return _lint(path, opts or Options(), None)[0]


def lint_recorded(path: str, opts: Options) -> tuple[list[Finding], str | None, list | None]:
    """(findings, hash of the bytes linted, what else was read) for the result cache; the
    hash is None when the file could not be read whole (then nothing is cached)."""
    from ...file.document import Recorder
    from .cache import dependencies

    rec = Recorder()
    findings, doc = _lint(path, opts, rec)
    return findings, rec.digest, dependencies(doc, rec)


def _lint(path: str, opts: Options, record) -> tuple[list[Finding], Document | None]:
    try:
        doc = Document(path, allow_outside=opts.allow_outside, record=record)
    except AssetError as e:
        return [_finding("SK000", e.pointer, detail=e.message)], None
    except (RecursionError, MemoryError) as e:
        return [_finding("SK000", "", detail=f"cannot parse: {type(e).__name__}")], None
    except Exception as e:  # pragma: no cover - last resort, never a traceback
        return [_finding("SK000", "", detail=f"cannot read: {type(e).__name__}: {e}")], None
    ctx = Ctx(doc, opts)
    _run(ctx, (("reader", _read), *FAMILIES))
    for d in ctx.reader.diagnostics:  # every part the families read, accessors included
        ctx.report(d)
    return _dedupe(ctx.findings), doc


def lint_families(doc: Document, opts: Options, names: Collection[str]) -> list[Finding]:
    """The findings of the named rule families alone, on a document already read (what a
    repair needs to know, without linting the whole file again)."""
    ctx = Ctx(doc, opts)
    _run(ctx, tuple(f for f in FAMILIES if f[0] in names))
    return _dedupe(ctx.findings)


def _run(ctx: Ctx, families: tuple[Family, ...]) -> None:
    with quiet():  # the families' own numpy regions then cost nothing to enter
        for name, fn in families:
            try:
                fn(ctx)
            except AssetError as e:
                ctx.add("SK002", e.pointer, detail=e.message)
            except (RecursionError, MemoryError) as e:
                ctx.add("SK001", "", family=name, detail=type(e).__name__)
            except Exception as e:  # one broken family must not hide the others
                ctx.add("SK001", "", family=name, detail=f"{type(e).__name__}: {e}")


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
