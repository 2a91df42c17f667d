"""The body of ``skelcli fix``: select the repairs, run them, report, write atomically."""

from __future__ import annotations

import os
from typing import IO

from ...errors import UsageError
from .repairs import FIXES, Repair


def select_codes(select: tuple[str, ...], ignore: tuple[str, ...]) -> set[str]:
    """The rule codes of the plain repairs --select/--ignore leave (codes, prefixes, names)."""
    from ...rules import resolve_selectors

    items = lambda v: [p.strip() for x in v for p in x.split(",") if p.strip()]  # noqa: E731
    try:
        codes = resolve_selectors(items(select), "--select") if select else set(FIXES)
        codes -= resolve_selectors(items(ignore), "--ignore") if ignore else set()
    except ValueError as e:
        raise UsageError(str(e)) from None
    return codes & set(FIXES)


def report_text(
    model: str, repairs: list[Repair], out: IO[str], diff: bool, written: str | None
) -> None:
    """One line per repair that did something (with --diff its changes), refusals, then a summary."""
    n = 0
    for r in repairs:
        if r.changes:
            n += len(r.changes)
            out.write(
                f"{model}: {r.code} {r.name}: {len(r.changes)} change{'s' * (len(r.changes) != 1)}\n"
            )
            if diff:
                for c in r.changes:
                    out.write(f"  {c.where}\n    - {c.before}\n    + {c.after}\n")
        for why in r.refused:
            out.write(f"{model}: {r.code} {r.name}: not fixed: {why}\n")
    if not n and any(r.refused for r in repairs):
        out.write(f"{model}: nothing fixed.\n")
    elif not n:
        out.write(f"{model}: nothing to fix{f'; wrote {written} unchanged' if written else ''}.\n")
    elif written:
        out.write(f"Wrote {written} ({n} change{'s' * (n != 1)}).\n")
    else:
        out.write(f"{n} change{'s' * (n != 1)} (nothing written).\n")


def run_fix(
    model: str,
    *,
    select,
    ignore,
    dry_run: bool,
    diff: bool,
    output: str | None,
    in_place: bool,
    recompute_ibm: bool,
    rest_from_bind: bool,
    allow_outside: bool,
    out: IO[str],
) -> int:
    """Returns 0 when every selected repair was made (or nothing needed one), 1 when some were refused."""
    from ...model.loader import load
    from ...output.atomic import atomic_output, same_file
    from .repairs import plan

    if model.lower().endswith(".bvh"):
        raise UsageError(
            f"{model}: fix edits glTF files; a BVH file is read, not edited "
            "(`skelcli export` writes BVH)"
        )
    if recompute_ibm and rest_from_bind:
        raise UsageError("--recompute-ibm and --rest-from-bind are opposite repairs: pick one")
    if in_place and output:
        raise UsageError("-o and --in-place exclude each other")
    writing = not (dry_run or diff)
    if writing and not (output or in_place):
        raise UsageError(
            "give -o OUT or --in-place (or --dry-run / --diff to only show the changes)"
        )
    if output == "-":
        raise UsageError("-o -: fix writes a file (use --diff to see the changes)")
    asset = load(model, allow_outside=allow_outside)
    target = model if in_place or output is None else output  # (no output: nothing is written)
    if writing and not in_place and same_file(model, target):
        raise UsageError(f"{target}: -o names the input; use --in-place to overwrite it")
    options = tuple(
        o for o, on in (("recompute-ibm", recompute_ibm), ("rest-from-bind", rest_from_bind)) if on
    )
    ed, repairs = plan(asset, select_codes(select, ignore), options)
    refused = any(r.refused for r in repairs)
    changed = any(r.changes for r in repairs)
    if writing and not in_place and not changed and not refused:  # -o names a result: it exists
        _check_folder(asset, model, target)
        asset.doc.verify_unchanged()  # the copy is of what was checked
        with atomic_output(target, binary=True, protect=(model,)) as out_file:
            out_file.write(asset.doc.raw)
    elif writing and changed:
        _check_folder(asset, model, target)
        data, extra = ed.render(target)
        inputs = tuple(str(p) for p in asset.input_files)
        for path, blob in extra.items():  # new buffers first: the main file points at them
            if _same_bytes(path, blob):  # named by content: a rerun finds its own buffer
                continue
            with atomic_output(path, binary=True, protect=(model, *inputs)) as f:
                f.write(blob)
        with atomic_output(target, binary=True, protect=() if in_place else (model, *inputs)) as f:
            f.write(data)
    report_text(
        model,
        repairs,
        out,
        diff,
        target if writing and (changed or not (in_place or refused)) else None,
    )
    return 1 if refused else 0


def _same_bytes(path: str, blob: bytes) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(blob) + 1) == blob
    except OSError:
        return False


def _check_folder(asset, model: str, target: str) -> None:
    """A file with external files must stay next to them (its relative URIs would break)."""
    images = [i.get("uri") for i in asset.reader.array("images") if isinstance(i, dict)]
    if not asset.input_files and not any(
        isinstance(u, str) and not u.startswith("data:") for u in images
    ):
        return
    if os.path.dirname(os.path.abspath(model)) != os.path.dirname(os.path.abspath(target)):
        raise UsageError(
            f"{model} references external files by relative URI: write the fixed .gltf "
            "into the same folder (or use --in-place)"
        )
