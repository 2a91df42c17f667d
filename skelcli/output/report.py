"""What a command that writes files says about them: the "Wrote ..." line on stderr (every
command the same), the ``--json`` summary of the writers (one shape), and the one table of
the output extensions each command accepts."""

from __future__ import annotations

import contextlib
import json
import os
import sys
from typing import Any

from ..errors import OptionError, UsageError, printable

# command -> the output extensions it writes (lower case); the format follows the extension.
# Commands that write text (tree, fk, info, diff, humanoid, check) take any name.
OUTPUT_EXTENSIONS: dict[str, tuple[str, ...]] = {
    "pose": (".glb", ".gltf", ".obj", ".ply", ".stl"),
    "export": (".bvh",),
    "render": (".svg",),
    "fix": (".gltf", ".glb", ".vrm", ".vrma"),
    "retarget": (".gltf", ".glb", ".vrm", ".vrma", ".bvh"),
}


def check_extension(command: str, output: str, protect: tuple[str, ...] = ()) -> str:
    """``output``'s extension, lower case, if ``command`` writes that kind of file (``-`` and
    devices such as /dev/null pass: they have no format to follow). Else one usage error,
    the same for every command (after the refusal to write over an input in ``protect``)."""
    from .atomic import same_file

    ext = os.path.splitext(output)[1].lower()
    if output == "-" or _device(output):
        return ext
    for p in protect:
        if p and same_file(p, output):
            raise UsageError(f"{printable(output)}: refusing to overwrite an input file")
    allowed = OUTPUT_EXTENSIONS[command]
    if ext not in allowed:
        raise OptionError(
            f"-o {printable(output)}: {command} writes {', '.join(allowed)} files, "
            f"not {ext or '(no extension)'}"
        )
    return ext


def _device(path: str) -> bool:
    import stat

    try:
        return not stat.S_ISREG(os.stat(path).st_mode) and not stat.S_ISDIR(os.stat(path).st_mode)
    except OSError:
        return False


def wrote(path: str, detail: str = "") -> None:
    """``Wrote PATH (detail).`` on stderr: what every command says after writing a file (never
    for standard output, whose reader sees what was written)."""
    if path == "-":
        return
    sys.stderr.write(f"Wrote {printable(path)}{f' ({detail})' if detail else ''}.\n")
    sys.stderr.flush()


def written(path: str) -> dict[str, Any]:
    """One entry of ``"written"``: the path and its size (None for standard output)."""
    size = None
    if path != "-":
        with contextlib.suppress(OSError):  # a device, or gone meanwhile
            size = os.path.getsize(path)
    return {"path": path, "bytes": size}


def writer_json(
    command: str,
    inputs: list[str],
    outputs: list[str],
    summary: dict[str, Any],
    changes: list[dict[str, Any]],
    skipped: list[dict[str, Any]],
) -> str:
    """The ``--json`` document of every command that writes files, one shape for pipelines:
    ``command``, ``inputs``, ``written`` (path and bytes of each file written; empty when
    nothing was), ``summary`` (the command's own counts), ``changes`` (what was made or
    corrected, one object per item) and ``skipped`` (what was left out or refused, each with
    its ``reason``)."""
    doc = {
        "command": command,
        "inputs": inputs,
        "written": [written(p) for p in outputs],
        "summary": summary,
        "changes": changes,
        "skipped": skipped,
    }
    return json.dumps(doc, indent=1, ensure_ascii=False) + "\n"
