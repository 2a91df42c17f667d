"""``check --jobs N`` where processes fork (Linux, BSD): this process and ``N - 1`` forked
children take the next file from one shared counter, so a few large files cannot leave a
process idle, and this process lints instead of waiting on a pool (a third process on two
cores). Answers come back through one pipe per child, pickled and length-prefixed, drained
between this process's own files.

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
import select
import signal
import struct
import sys
from typing import Callable, Iterator

HEADER = struct.Struct("<Q")


class Counter:
    """An integer in an anonymous file, taken and incremented under its record lock."""

    def __init__(self) -> None:
        if hasattr(os, "memfd_create"):
            self._keep = None
            self.fd = os.memfd_create("skelcli-check")
        else:  # pragma: no cover - platforms without memfd
            import tempfile

            self._keep = tempfile.TemporaryFile()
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
    buffers: dict[int, bytearray] = {}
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
            children[r], buffers[r] = pid, bytearray()
        nxt = 0
        while (i := counter.take()) < len(work):
            done[i] = run(work[i])
            _drain(children, buffers, done, timeout=0)
            while nxt in done:
                yield done.pop(nxt)
                nxt += 1
        while children:  # the children's last answers
            _drain(children, buffers, done, timeout=None)
        for i in range(nxt, len(work)):
            yield done.pop(i) if i in done else run(work[i])
    finally:
        for r, pid in children.items():
            os.close(r)
            _stop(pid)
        counter.close()
        gc.unfreeze()


def _child(work: list, run: Callable, counter: Counter, w: int) -> None:
    """Lint files until none is left, sending each answer; exit without Python's clean-up (the
    parent's buffers and handlers are not this process's to run)."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it stops the children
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
        view = view[os.write(fd, view):]


def _drain(children: dict, buffers: dict, done: dict, timeout: float | None) -> None:
    """Read what the children have sent (waiting up to ``timeout`` for the first of them);
    a child whose pipe is closed is reaped and removed."""
    ready, _, _ = select.select(list(children), [], [], timeout)
    for r in ready:
        data = os.read(r, 1 << 16)
        if not data:  # the child exited (its pipe closes only then): reap it
            os.close(r)
            _reap(children.pop(r))
            buffers.pop(r)
            continue
        buf = buffers[r]
        buf += data
        while len(buf) >= HEADER.size:
            size = HEADER.unpack_from(buf)[0]
            if len(buf) < HEADER.size + size:
                break
            i, answer = pickle.loads(buf[HEADER.size:HEADER.size + size])
            done[i] = answer
            del buf[:HEADER.size + size]


def _reap(pid: int) -> None:
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:  # pragma: no cover - reaped already
        pass


def _stop(pid: int) -> None:
    """End and reap child ``pid`` (this process stops before the children are done)."""
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:  # pragma: no cover
        pass
    _reap(pid)
