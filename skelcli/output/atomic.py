"""Output files, written atomically (a temporary file renamed into place), or stdout."""

from __future__ import annotations

import os
import stat
import sys
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from typing import IO

from ..errors import SkelcliError


def same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


@contextmanager
def atomic_output(path: str, binary: bool = False, protect: tuple[str, ...] = ()) -> Iterator[IO]:
    """Write to ``path`` via a temporary file renamed into place on success; '-' is stdout.

    A failure (an exception, a full disk) leaves any previous file untouched and no
    temporary file behind. A symlink is written through (the link stays); an existing
    device, FIFO or socket (/dev/null, a pipe) is written in place, never replaced.
    Refuses to write over any file in ``protect`` (the inputs). Errors: SkelcliError."""
    if path == "-":
        try:
            if binary:
                if sys.stdout.isatty():
                    raise SkelcliError(
                        "refusing to write binary .npy data to a terminal (use -o FILE)"
                    )
                yield sys.stdout.buffer
                sys.stdout.buffer.flush()
            else:
                yield sys.stdout
                sys.stdout.flush()
        except BrokenPipeError:
            raise
        except OSError as e:
            raise SkelcliError(f"cannot write to standard output: {e.strerror or e}") from None
        return
    if not path:
        raise SkelcliError("-o: empty file name")
    for p in protect:
        if p and same_file(p, path):
            raise SkelcliError(f"{path}: refusing to overwrite an input file")
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
    mode_w = "wb" if binary else "w"
    encoding, newline = (None, None) if binary else ("utf-8", "")
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise SkelcliError(f"{path}: is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):  # a device or pipe: nothing to replace
        try:
            with open(real, mode_w, encoding=encoding, newline=newline) as f:
                yield f
        except OSError as e:
            raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
        return
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        raise SkelcliError(
            f"{path}: folder {os.path.dirname(os.path.abspath(path))} does not exist"
        )
    try:
        import tempfile  # only for -o FILE

        fd, tmp = tempfile.mkstemp(prefix=".skelcli-", suffix=".tmp", dir=folder)
    except OSError as e:
        raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
    try:
        with os.fdopen(fd, mode_w, encoding=encoding, newline=newline) as f:
            yield f
        os.chmod(tmp, stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask())
        os.replace(tmp, real)
    except BaseException as e:
        with suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, BrokenPipeError):
            raise SkelcliError(f"{path}: cannot write: {e.strerror or e}") from None
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
