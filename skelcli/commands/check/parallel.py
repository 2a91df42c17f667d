"""``check --jobs N`` where processes fork (Linux, BSD): this process and ``N - 1`` forked
children take the next file from one shared counter, so a few large files cannot leave a
process idle, and this process lints instead of waiting on a pool (a third process on two
cores). Answers come back through one pipe per child, pickled and length-prefixed, read by a
thread per child while this process lints its own files.

Built on ``os.fork``, a POSIX record lock and pipes rather than ``multiprocessing``: importing
that package (its contexts, shared ctypes, heap and connections) costs ≈ 17 ms, a tenth of
``check``'s start-up. The counter lives in an anonymous file under ``fcntl.lockf``, which the
kernel releases when its holder dies, so a child that crashes cannot block the others; a file
it took and never answered is linted here.
"""

from __future__ import annotations

import fcntl
import gc
import os
import pickle
import signal
import struct
import sys
import threading
from collections.abc import Callable, Iterator

HEADER = struct.Struct("<Q")


class Counter:
    """An integer in an anonymous file, taken and incremented under its record lock."""

    def __init__(self) -> None:
        if hasattr(os, "memfd_create"):
            self._keep = None
            self.fd = os.memfd_create("skelcli-check")
        else:  # pragma: no cover - platforms without memfd
            import tempfile

            self._keep = tempfile.TemporaryFile()  # noqa: SIM115 - held open for the pool's life
            self.fd = self._keep.fileno()
        os.pwrite(self.fd, HEADER.pack(0), 0)

    def take(self) -> int:
        fcntl.lockf(self.fd, fcntl.LOCK_EX)
        try:
            i = HEADER.unpack(os.pread(self.fd, HEADER.size, 0))[0]
            os.pwrite(self.fd, HEADER.pack(i + 1), 0)
        finally:
            fcntl.lockf(self.fd, fcntl.LOCK_UN)
        return i

    def close(self) -> None:
        if self._keep is not None:  # pragma: no cover
            self._keep.close()
        else:
            os.close(self.fd)


def answers(work: list, jobs: int, run: Callable) -> Iterator:
    """``run(item)`` for every item of ``work``, in order, computed by this process and
    ``jobs - 1`` forked children."""
    counter = Counter()
    children: dict[int, int] = {}  # read end -> pid
    readers: list[threading.Thread] = []
    done: dict[int, object] = {}
    sys.stdout.flush()
    sys.stderr.flush()
    # Out of the collector's sight while the children run: a collection touches every object it
    # tracks, and each touched page shared with a child is then copied (≈ 4 % of a run).
    gc.freeze()
    try:
        for _ in range(jobs - 1):
            r, w = os.pipe()
            try:
                pid = os.fork()
            except OSError:  # no more processes (a limit, memory): go on with those there are
                os.close(r)
                os.close(w)
                break
            if pid == 0:  # the child: never returns
                os.close(r)
                for other in children:
                    os.close(other)
                _child(work, run, counter, w)
            os.close(w)
            children[r] = pid
        # one reader thread per child (after the last fork: a child has no threads), so that a
        # child never waits on a full pipe while this process lints a big file of its own
        for r in children:
            readers.append(threading.Thread(target=_receive, args=(r, done), daemon=True))
            readers[-1].start()
        nxt = 0
        while (i := counter.take()) < len(work):
            done[i] = run(work[i])
            while nxt in done:
                yield done.pop(nxt)
                nxt += 1
        for t in readers:  # each ends when its child has exited
            t.join()
        for i in range(nxt, len(work)):
            yield done.pop(i) if i in done else run(work[i])  # a dead child's file: again, here
    finally:
        for pid in children.values():
            _stop(pid)
        for t in readers:
            t.join()
        counter.close()
        gc.unfreeze()


def _receive(r: int, done: dict) -> None:
    """Read one child's answers into ``done`` until its pipe closes (it exited or died)."""
    buf = bytearray()
    try:
        while data := os.read(r, 1 << 16):
            buf += data
            while len(buf) >= HEADER.size:
                size = HEADER.unpack_from(buf)[0]
                if len(buf) < HEADER.size + size:
                    break
                i, answer = pickle.loads(buf[HEADER.size : HEADER.size + size])
                done[i] = answer  # one dict store: atomic under the interpreter lock
                del buf[: HEADER.size + size]
    finally:
        os.close(r)


def _child(work: list, run: Callable, counter: Counter, w: int) -> None:
    """Lint files until none is left, sending each answer; exit without Python's clean-up (the
    parent's buffers and handlers are not this process's to run)."""
    code = 0
    try:
        signal.signal(
            signal.SIGINT, signal.SIG_IGN
        )  # Ctrl-C is the parent's: it stops the children
        while (i := counter.take()) < len(work):
            data = pickle.dumps((i, run(work[i])), protocol=pickle.HIGHEST_PROTOCOL)
            _write_all(w, HEADER.pack(len(data)) + data)
    except BaseException:  # the parent lints again what this child took and did not answer
        code = 1
    finally:
        os._exit(code)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _stop(pid: int) -> None:
    """Reap child ``pid``, ending it first if it still runs (this process stopped early)."""
    try:
        if os.waitpid(pid, os.WNOHANG) == (0, 0):
            os.kill(pid, signal.SIGTERM)
            os.waitpid(pid, 0)
    except (ChildProcessError, ProcessLookupError):  # pragma: no cover - reaped already
        pass
