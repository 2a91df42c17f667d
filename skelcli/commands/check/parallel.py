"""``check --jobs N``: files linted in a ``concurrent.futures.ProcessPoolExecutor`` of N
workers, in chunks, answers given back in the order of the work list.

The workers are forked where that is safe (Linux and the BSDs, with no other thread running in
this process: a fork copies only the calling thread, so a lock another thread holds would stay
held in the child); they then inherit the modules this process imported and the rule hooks it
set. Elsewhere (macOS, whose system libraries are not fork-safe; Windows; a threaded caller)
they are started with ``forkserver`` where it exists, else ``spawn``.

A worker that dies mid-file (a segfault in a native library, the out-of-memory killer) breaks
the pool. The files of the chunks it left unanswered are then run again one at a time, each
in a pool of its own, so that only the file that kills its process gets ``crashed(item)`` as
its answer; the rest of the run goes on in a fresh pool.
"""

from __future__ import annotations

import contextlib
import gc
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

CHUNKS_PER_WORKER = 8  # chunks per worker: few enough to amortise a round trip, enough to balance
MAX_CHUNK = 16  # files per chunk at most: a crash re-runs at most this many files one by one


def start_method() -> str:
    """``fork`` where it is safe (Linux, the BSDs, a single-threaded caller), else
    ``forkserver`` where it exists, else ``spawn``."""
    import multiprocessing as mp

    methods = mp.get_all_start_methods()
    if "fork" in methods and sys.platform != "darwin" and threading.active_count() == 1:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def chunksize(n: int, jobs: int) -> int:
    """Files per task: about ``CHUNKS_PER_WORKER`` tasks per worker, at most ``MAX_CHUNK``."""
    return max(1, min(MAX_CHUNK, -(-n // (jobs * CHUNKS_PER_WORKER))))


def answers(
    work: Sequence[T],
    jobs: int,
    run: Callable[[T], R],
    crashed: Callable[[T], R],
) -> Iterator[R]:
    """``run(item)`` for every item of ``work``, in order, computed by ``jobs`` worker
    processes; ``crashed(item)`` for an item whose worker died while running it."""
    size = chunksize(len(work), jobs)
    todo: list[Chunk] = [Chunk(list(work[i : i + size])) for i in range(0, len(work), size)]
    method = start_method()
    while todo:
        todo = yield from _pool(todo, jobs, run, method)
        # The pool broke. The chunk that killed a worker is one of those it had handed out and
        # not answered: in the order of the list, at most one per worker and the call queue's
        # jobs + 1 beyond. Run the unanswered ones a file at a time, each alone, until the
        # crashing file is found; what follows goes back to a pool (a second crash further on
        # is found the same way).
        suspects = 2 * jobs + 1
        while todo and suspects:
            chunk = todo.pop(0)
            if chunk.answers is not None:  # answered before the pool broke
                yield from chunk.answers
                continue
            suspects -= 1
            found = False
            for item in chunk.items:
                answer, ok = _alone(item, run, method)
                found |= not ok
                yield answer if ok else crashed(item)
            if found:
                break


class Chunk:
    """Items run as one task, and their answers once known."""

    __slots__ = ("answers", "items")

    def __init__(self, items: list) -> None:
        self.items = items
        self.answers: list | None = None


def _pool(todo: list[Chunk], jobs: int, run: Callable, method: str):
    """Run the unanswered chunks of ``todo`` in one pool, yielding every chunk's answers in
    order until the pool breaks; returns the chunks from the first one left unanswered on
    (those answered before the break keep their answers)."""
    import multiprocessing as mp

    sys.stdout.flush()  # a forked child must not write this process's buffered output again
    sys.stderr.flush()
    ex = ProcessPoolExecutor(
        max_workers=max(1, min(jobs, sum(c.answers is None for c in todo))),
        mp_context=mp.get_context(method),
        initializer=_worker_init,
    )
    ok = False
    try:
        futures: list[Future | None] = [
            ex.submit(_run_chunk, run, c.items) if c.answers is None else None for c in todo
        ]
        for k, (chunk, f) in enumerate(zip(todo, futures)):
            if f is not None:
                try:
                    chunk.answers = f.result()
                except BrokenProcessPool:
                    for c, g in zip(todo[k:], futures[k:]):
                        if g is not None and g.done() and g.exception() is None:
                            c.answers = g.result()
                    ok = True
                    return todo[k:]
            given, chunk.answers = chunk.answers, None  # not kept for the rest of the run
            yield from given or ()
        ok = True
        return []
    finally:
        if ok:
            ex.shutdown(wait=True)
        else:  # stopped early (Ctrl-C, the consumer's error): end the workers now
            _stop(ex)


def _alone(item: Any, run: Callable, method: str) -> tuple[Any, bool]:
    """(``run(item)``, True) computed in a process of its own, or (None, False) if it died."""
    import multiprocessing as mp

    sys.stdout.flush()
    sys.stderr.flush()
    ex = ProcessPoolExecutor(1, mp_context=mp.get_context(method), initializer=_worker_init)
    ok = False
    try:
        try:
            answer = ex.submit(_run_chunk, run, [item]).result()[0]
        except BrokenProcessPool:
            ok = True
            return None, False
        ok = True
        return answer, True
    finally:
        if ok:
            ex.shutdown(wait=True)
        else:
            _stop(ex)


def _run_chunk(run: Callable[[T], R], chunk: list[T]) -> list[R]:
    return [run(item) for item in chunk]


def _worker_init() -> None:
    # Ctrl-C reaches every process of the terminal's group: the parent handles it and ends the
    # workers (a worker interrupted while it waits for work would print a traceback).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # What a forked worker inherited, out of the collector's sight: a collection touches every
    # object it tracks, and each touched page shared with the parent is then copied.
    gc.freeze()


def _stop(ex: ProcessPoolExecutor) -> None:
    """Cancel what is queued and end the workers without waiting for their current files."""
    terminate = getattr(ex, "terminate_workers", None)  # Python 3.14
    if terminate is not None:  # pragma: no cover - newer Pythons
        terminate()
        return
    # Before 3.14 the executor offers no way to end busy workers; its process table is the
    # only handle on them (a mapping pid -> multiprocessing.Process). Ended first, then the
    # executor shut down: its manager thread sees them gone and joins every process it made.
    for p in list((getattr(ex, "_processes", None) or {}).values()):
        with contextlib.suppress(OSError, ValueError):  # already gone
            p.terminate()
    ex.shutdown(wait=True, cancel_futures=True)
