"""File discovery, sharding, parallel checking and filtering for ``skelcli check``."""

from __future__ import annotations

import os
import sys
from collections.abc import Generator, Iterator
from dataclasses import replace
from typing import TYPE_CHECKING

from ...errors import OptionError
from ...file.paths import EXTENSIONS, collect  # noqa: F401  (the API's names for them)
from .config import Settings, ignored_for
from .findings import Finding, Options

if TYPE_CHECKING:
    from .cache import Cache
from ...rules import UNREADABLE
from .formats import FileResult

MANY_FILES = 16  # from here on: one process per CPU by default, and a progress bar on a terminal


def parse_shard(s: str | None) -> tuple[int, int] | None:
    if s is None:
        return None
    k, sep, n = s.partition("/")
    try:
        k_, n_ = int(k), int(n)
    except ValueError:
        raise OptionError(f"--shard {s!r}: expected K/N, e.g. 1/4") from None
    if not sep or not 1 <= k_ <= n_:
        raise OptionError(f"--shard {s!r}: need 1 <= K <= N")
    return k_, n_


def shard(files: list[str], spec: tuple[int, int] | None) -> list[str]:
    """The K-th of N round-robin slices of the sorted file list."""
    if spec is None:
        return files
    k, n = spec
    return files[k - 1 :: n]


def options(s: Settings, allow_outside: bool = False) -> Options:
    return Options(
        tolerance=s.tolerance,
        thresholds=dict(s.thresholds),
        max_joints=s.max_joints,
        max_depth=s.max_depth,
        allow_outside=allow_outside,
        humanoid=s.humanoid,
        map_file=s.map_file,
        clips=s.clips,
    )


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


def _crashed(args: tuple[str, Options, bool]) -> tuple[list[Finding], None, None]:
    """The answer for a file whose worker process died while checking it."""
    from .lint import _finding

    detail = "check failed: the process checking this file died (a crash or a kill signal)"
    return [_finding("SK000", "", detail=detail)], None, None


def check_files(
    files: list[str],
    s: Settings,
    jobs: int | None = None,
    allow_outside: bool = False,
    progress: bool | None = None,
    cache: Cache | None = None,
) -> list[FileResult]:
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
            if bar:
                bar.step()
    if jobs is None:
        jobs = (os.cpu_count() or 1) if len(todo) >= MANY_FILES else 1
    jobs = max(1, min(jobs, len(todo) or 1))
    record = cache is not None and cache.enabled
    work = [(files[i], opts, record) for i in todo]
    answers: Iterator[tuple[list[Finding], str | None, list | None]]
    if jobs == 1:
        answers = map(_work, work)
    else:
        from . import lint  # noqa: F401  imported before the workers fork: they inherit it
        from .parallel import answers as pooled

        answers = pooled(work, jobs, _work, _crashed)
    try:
        for (found, digest, deps), i in zip(answers, todo):  # answers first: it runs to its end
            raw[i] = found
            if record and cache is not None and digest is not None:
                cache.store(files[i], digest, deps, found)
            if bar:
                bar.step()
    finally:
        if isinstance(answers, Generator):
            answers.close()  # ends the workers (also when a store fails or on Ctrl-C)
    if cache is not None and cache.written:
        cache.prune()
    if bar:
        bar.done()
    done = [fs for fs in raw if fs is not None]
    assert len(done) == len(files)  # every file answered
    return [FileResult(f, filter_findings(fs, s, f)) for f, fs in zip(files, done)]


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
