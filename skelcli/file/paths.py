"""Which asset files a command line names: files, folders (searched recursively) and glob
patterns (expanded here, so a quoted ``"assets/**/*.glb"`` works in every shell). One
expansion for every command that takes several models (check, tree, info, humanoid, render)."""

from __future__ import annotations

import glob
import os
from collections.abc import Sequence

from ..errors import OptionError, UsageError

EXTENSIONS = (".gltf", ".glb", ".vrm", ".vrma", ".bvh")  # VRM files are GLB; BVH: file.bvh_gltf


def is_pattern(p: str) -> bool:
    """Whether ``p`` names several files (a folder or a glob), not one file."""
    return not os.path.isfile(p) and (os.path.isdir(p) or glob.has_magic(p))


def collect(paths: Sequence[str], extensions: tuple[str, ...] = EXTENSIONS) -> list[str]:
    """Files named, found under folders or matched by globs (by extension, in any case); sorted,
    each once. A PATH that gives no file is a usage error saying why."""
    found: dict[str, str] = {}
    for p in paths:
        hits = _expand(p, extensions)
        if not hits:  # a missing file is the file's error; the others the command line's
            err = UsageError if not os.path.lexists(p) and not glob.has_magic(p) else OptionError
            raise err(_nothing(p, extensions))
        for h in hits:
            found.setdefault(os.path.normpath(os.path.abspath(h)), h)
    return sorted(set(found.values()))


def _nothing(p: str, extensions: tuple[str, ...]) -> str:
    kinds = ", ".join(extensions)
    if os.path.isdir(p):
        return f"{p}: the folder holds no model (looked for {kinds} files, in subfolders too)"
    if glob.has_magic(p):
        return f"{p}: no file matches (looked for {kinds} files)"
    if os.path.lexists(p):
        return f"{p}: not a regular file"
    return f"{p}: no such file"


def _expand(p: str, extensions: tuple[str, ...]) -> list[str]:
    if os.path.isfile(p):
        return [p]
    if os.path.isdir(p):
        return _walk(p, extensions)
    if glob.has_magic(p):
        out = []
        for h in glob.glob(p, recursive=True):
            if os.path.isdir(h):
                out.extend(_walk(h, extensions))
            elif h.lower().endswith(extensions) and not _special(h):
                out.append(h)
        return out
    return []


def _walk(d: str, extensions: tuple[str, ...]) -> list[str]:
    """The asset files under ``d``, as ``os.walk`` finds them (links to folders not followed,
    unreadable folders skipped), with the entry types the directory listing already holds:
    a stat only for links."""
    out, todo = [], [d]
    while todo:
        top = todo.pop()
        try:
            entries = list(os.scandir(top))
        except OSError:
            continue
        for e in entries:
            try:
                is_dir = e.is_dir()
            except OSError:  # pragma: no cover - vanished meanwhile
                continue
            if is_dir:
                if not e.is_symlink():
                    todo.append(e.path)
            elif e.name.lower().endswith(extensions):
                special = (
                    _special(e.path) if e.is_symlink() else not e.is_file(follow_symlinks=False)
                )
                if not special:
                    out.append(e.path)
    return out


def _special(path: str) -> bool:
    """A FIFO, device or socket found by a walk: opening it could block forever."""
    import stat

    try:
        return not stat.S_ISREG(os.stat(path).st_mode)
    except OSError:  # a dangling link: reported as unreadable
        return False
