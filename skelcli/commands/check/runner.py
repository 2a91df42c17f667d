"""File discovery, sharding, parallel checking and filtering for ``skelcli check``."""
from __future__ import annotations

import glob
import os
import sys
from dataclasses import replace
from typing import TYPE_CHECKING

from ...errors import UsageError
from .config import Settings, ignored_for
from .findings import Finding, Options

if TYPE_CHECKING:
    from .cache import Cache
from .formats import FileResult
from ...rules import UNREADABLE

EXTENSIONS = (".gltf", ".glb", ".vrm", ".vrma")  # VRM avatars and clips are GLB
MANY_FILES = 16  # from here on: one process per CPU by default, and a progress bar on a terminal


def collect(paths: tuple[str, ...] | list[str]) -> list[str]:
    """Files named, found under directories (``*.gltf``/``*.glb``) or matched by globs; sorted."""
    found: dict[str, str] = {}
    for p in paths:
        hits = _expand(p)
        if not hits:
            raise UsageError(f"{p}: no such file, or no .gltf/.glb file matches")
        for h in hits:
            found.setdefault(os.path.normpath(os.path.abspath(h)), h)
    return sorted(set(found.values()))


def _expand(p: str) -> list[str]:
    if os.path.isfile(p):
        return [p]
    if os.path.isdir(p):
        return _walk(p)
    if glob.has_magic(p):
        out = []
        for h in glob.glob(p, recursive=True):
            out.extend(_walk(h) if os.path.isdir(h) else [h] if h.lower().endswith(EXTENSIONS)
                       and not _special(h) else [])
        return out
    return []


def _walk(d: str) -> list[str]:
    out = []
    for root, dirs, files in os.walk(d):
        dirs.sort()
        out.extend(os.path.join(root, f) for f in files
                   if f.lower().endswith(EXTENSIONS) and not _special(os.path.join(root, f)))
    return out


def _special(path: str) -> bool:
    """A FIFO, device or socket found by a walk: opening it could block forever."""
    import stat

    try:
        return not stat.S_ISREG(os.stat(path).st_mode)
    except OSError:  # a dangling link: reported as unreadable
        return False


def parse_shard(s: str | None) -> tuple[int, int] | None:
    if s is None:
        return None
    k, sep, n = s.partition("/")
    try:
        k_, n_ = int(k), int(n)
    except ValueError:
        raise UsageError(f"--shard {s!r}: expected K/N, e.g. 1/4") from None
    if not sep or not 1 <= k_ <= n_:
        raise UsageError(f"--shard {s!r}: need 1 <= K <= N")
    return k_, n_


def shard(files: list[str], spec: tuple[int, int] | None) -> list[str]:
    """The K-th of N round-robin slices of the sorted file list."""
    if spec is None:
        return files
    k, n = spec
    return files[k - 1::n]


def options(s: Settings, allow_outside: bool = False) -> Options:
    return Options(tolerance=s.tolerance, thresholds=dict(s.thresholds), max_joints=s.max_joints,
                   max_depth=s.max_depth, allow_outside=allow_outside, humanoid=s.humanoid, map_file=s.map_file)


def _work(args: tuple[str, Options, bool]) -> tuple[list[Finding], str | None, list | None]:
    """Lint one file: (findings, and for the cache: the hash of the bytes linted, their inputs)."""
    path, opts, record = args
    try:
        if record:
            from .lint import lint_recorded

            return lint_recorded(path, opts)
        from .lint import lint_file

        return lint_file(path, opts), None, None
    except BaseException as e:  # a worker must always answer (KeyboardInterrupt aside)
        if isinstance(e, KeyboardInterrupt):
            raise
        from .lint import _finding

        return [_finding("SK000", "", detail=f"check failed: {type(e).__name__}: {e}")], None, None


def _shared(work: list, jobs: int):
    """``_work``'s answers for ``work``, in order, from this process and ``jobs - 1`` forked
    children. Each process takes the next file from a shared counter, so a few large files
    cannot leave a process idle, and this process lints too instead of waiting on a pool (a
    third process on two cores). The children inherit ``work`` and the imported rules; they
    send each answer through a pipe, which this process drains between its own files. A file a
    dead child took and never answered is linted here."""
    import multiprocessing as mp

    from . import lint  # noqa: F401  imported once, before forking: inherited by every child

    ctx = mp.get_context("fork")
    counter = ctx.Value("q", 0)
    conns, procs = [], []
    try:
        for _ in range(jobs - 1):
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(work, counter, send), daemon=True)
            proc.start()
            send.close()
            conns.append(recv)
            procs.append(proc)
        done: dict[int, tuple] = {}
        nxt = 0
        while True:
            i = _take(counter)
            if i >= len(work):
                break
            done[i] = _work(work[i])
            _drain(conns, done, block=False)
            while nxt in done:
                yield done.pop(nxt)
                nxt += 1
        while conns:  # the children's last answers
            _drain(conns, done, block=True)
        for i in range(nxt, len(work)):
            yield done.pop(i) if i in done else _work(work[i])
    finally:
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
            proc.join()


def _take(counter) -> int:
    with counter.get_lock():
        i = counter.value
        counter.value = i + 1
    return i


def _child(work: list, counter, send) -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it stops the children
    try:
        while (i := _take(counter)) < len(work):
            send.send((i, _work(work[i])))
    finally:
        send.close()


def _drain(conns: list, done: dict, block: bool) -> None:
    """Receive what the children have sent (with ``block``: wait for one of them first); a
    child that closed its pipe is removed from ``conns``."""
    from multiprocessing.connection import wait

    ready = wait(conns) if block else [c for c in conns if c.poll()]
    for c in ready:
        try:
            while True:
                i, answer = c.recv()
                done[i] = answer
                if not c.poll():
                    break
        except (EOFError, OSError):
            conns.remove(c)


def check_files(files: list[str], s: Settings, jobs: int | None = None, allow_outside: bool = False,
                progress: bool | None = None, cache: "Cache | None" = None) -> list[FileResult]:
    """Check ``files`` (in order) and apply the settings' filters and severities. With a
    ``cache`` (see cache.py), files whose entry holds are not linted again, and the others'
    findings are stored."""
    opts = options(s, allow_outside)
    if progress is None:
        progress = len(files) >= MANY_FILES and sys.stderr.isatty()
    bar = _Progress(len(files)) if progress else None
    raw: list[list[Finding] | None] = [None] * len(files)
    todo = []
    for i, f in enumerate(files):
        found = cache.lookup(f)[1] if cache is not None else None
        if found is None:
            todo.append(i)
        else:
            raw[i] = found
            bar and bar.step()
    if jobs is None:
        jobs = (os.cpu_count() or 1) if len(todo) >= MANY_FILES else 1
    jobs = max(1, min(jobs, len(todo) or 1))
    record = cache is not None and cache.enabled
    work = [(files[i], opts, record) for i in todo]
    pool = None
    if jobs == 1:
        answers = map(_work, work)
    else:
        import multiprocessing as mp

        mpc = mp.get_context()  # the platform's default (fork is unsafe on macOS)
        if mpc.get_start_method() == "fork":
            answers = _shared(work, jobs)
        else:
            pool = mpc.Pool(jobs)
            answers = pool.imap(_work, work, chunksize=max(1, min(64, len(work) // (jobs * 4))))
    try:
        for i, (found, digest, deps) in zip(todo, answers):
            raw[i] = found
            if record and digest is not None:
                cache.store(files[i], digest, deps, found)
            bar and bar.step()
    finally:
        if pool is not None:
            pool.terminate()
        elif jobs > 1:
            answers.close()  # stops the children of _shared (also when a store fails)
    if cache is not None and cache.written:
        cache.prune()
    if bar:
        bar.done()
    return [FileResult(f, filter_findings(fs, s, f)) for f, fs in zip(files, raw)]


def filter_findings(findings: list[Finding], s: Settings, file: str) -> list[Finding]:
    off = s.ignore | ignored_for(s, file)
    out = []
    for f in findings:
        if f.code in off or (f.code not in s.select and f.code not in UNREADABLE):
            continue
        sev = s.severity.get(f.code)
        out.append(replace(f, severity=sev) if sev and sev != f.severity else f)
    return out


class _Progress:
    def __init__(self, total: int):
        self.total, self.n, self.width = total, 0, 30

    def step(self) -> None:
        self.n += 1
        fill = self.width * self.n // max(1, self.total)
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (self.width - fill)}] {self.n}/{self.total} files")
        sys.stderr.flush()

    def done(self) -> None:
        sys.stderr.write("\r" + " " * (self.width + 30) + "\r")
        sys.stderr.flush()

