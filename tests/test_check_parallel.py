"""check --jobs: the process pool (commands/check/parallel.py) against the serial run, a worker
killed mid-file, Ctrl-C, the start method."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import threading

import pytest
from click.testing import CliRunner
from conftest import REPO

from skelcli.cli import cli
from skelcli.commands.check import lint, parallel
from skelcli.commands.check.config import Settings
from skelcli.commands.check.runner import check_files, collect

LINT = REPO / "fixtures" / "lint"
MODELS = REPO / "fixtures" / "models"
DIED = "check failed: the process checking this file died (a crash or a kill signal)"


def _files() -> list[str]:
    return collect([str(LINT), str(MODELS)])


def _forking():
    if parallel.start_method() != "fork":
        pytest.skip("the patched rule reaches the workers only when they are forked")


def _no_children() -> None:
    """No worker left, running or unreaped (multiprocessing's own helpers aside: the resource
    tracker and forkserver that a spawned pool starts live as long as this process)."""
    assert multiprocessing.active_children() == []
    if not os.path.isdir("/proc"):
        return
    left = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat", "rb") as f:
                ppid = int(f.read().rsplit(b")", 1)[1].split()[1])
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
        except (OSError, ValueError, IndexError):
            continue  # ended meanwhile
        if ppid == os.getpid() and b"resource_tracker" not in cmd and b"forkserver" not in cmd:
            left.append((pid, cmd))
    assert left == []


@pytest.fixture(scope="module")
def serial():
    files = _files() * 2  # repeats: several chunks per worker, answers arrive out of order
    return files, check_files(files, Settings(), jobs=1)


@pytest.mark.parametrize("jobs", [2, 3])
def test_pool_gives_the_serial_findings_in_order(serial, jobs):
    files, want = serial
    assert check_files(files, Settings(), jobs=jobs) == want
    assert sum(len(r.findings) for r in want) > len(files)  # something to compare
    _no_children()


def test_spawned_workers_give_the_same_findings(serial, monkeypatch):
    """Where fork is unsafe the workers are started afresh (they import skelcli themselves)."""
    files, want = serial
    monkeypatch.setattr(parallel, "start_method", lambda: "spawn")
    few = slice(0, 12)
    assert check_files(files[few], Settings(), jobs=2) == want[few]


def _pid(item):
    return item, os.getpid()


def test_answers_keep_the_work_order_and_come_from_the_workers():
    got = list(parallel.answers(list(range(300)), 3, _pid, lambda item: None))
    assert [g[0] for g in got] == list(range(300))
    pids = {g[1] for g in got}
    assert os.getpid() not in pids and 1 <= len(pids) <= 3  # the workers, never this process


def test_chunk_sizes():
    """About eight tasks per worker, at most 16 files per task, at least one."""
    assert parallel.chunksize(200, 2) == 13
    assert parallel.chunksize(10_000, 2) == parallel.MAX_CHUNK == 16
    assert parallel.chunksize(3, 2) == 1
    assert parallel.chunksize(0, 2) == 1


def _killing(victims: set[str], parent: int):
    """lint.FAMILIES with a first family that kills its own process on the named files (a
    segfault in a native library, the out-of-memory killer)."""

    def hook(ctx):
        if os.path.basename(str(ctx.doc.path)) in victims:
            if os.getpid() == parent:
                raise AssertionError("the victim file was linted in the test process")
            os.kill(os.getpid(), signal.SIGKILL)

    return (("killer", hook), *lint.FAMILIES)


@pytest.mark.parametrize(
    "victims",
    [
        {"clean.gltf"},  # in an early chunk
        {"Fox.gltf"},  # later (fixtures/models)
        {"clean.gltf", "Fox.gltf"},  # two crashes in one run
    ],
)
def test_a_worker_killed_mid_file_costs_only_that_file(serial, monkeypatch, victims):
    _forking()
    files, want = serial
    monkeypatch.setattr(lint, "FAMILIES", _killing(victims, os.getpid()))
    got = check_files(files, Settings(), jobs=2)
    assert [r.file for r in got] == files
    hit = 0
    for r, w in zip(got, want):
        if os.path.basename(r.file) in victims:
            hit += 1
            assert [(f.code, f.severity, f.pointer, f.message) for f in r.findings] == [
                ("SK000", "error", "", DIED)
            ]
        else:
            assert r == w
    assert hit == 2 * len(victims)  # every copy of every victim, nothing else
    _no_children()


def test_a_killed_worker_on_the_command_line(tmp_path, monkeypatch):
    """The run goes on: every other file is reported as usual, the killed one is an SK000
    error, and the exit code is 1 (an error finding), not a crash of the command."""
    _forking()
    victim = "clean.gltf"
    monkeypatch.setattr(lint, "FAMILIES", _killing({victim}, os.getpid()))
    args = ["check", str(LINT), "--jobs", "2", "-f", "json", "--no-cache"]
    r = CliRunner().invoke(cli, args, catch_exceptions=False)
    monkeypatch.undo()
    serial = CliRunner().invoke(cli, [*args[:3], "1", *args[4:]], catch_exceptions=False)
    assert r.exit_code == 1 and serial.exit_code == 1
    got = {f["file"]: f["findings"] for f in json.loads(r.output)["files"]}
    want = {f["file"]: f["findings"] for f in json.loads(serial.output)["files"]}
    assert got.keys() == want.keys()
    for name, findings in got.items():
        if os.path.basename(name) == victim:
            assert [(f["code"], f["message"]) for f in findings] == [("SK000", DIED)]
            assert want[name] == []  # the file itself is clean
        else:
            assert findings == want[name]


def _slow(item):
    import time

    time.sleep(0.01)
    return item


def test_stopped_early_leaves_no_worker():
    """A consumer that stops (an error while storing an answer, Ctrl-C) ends the workers."""
    before = set(multiprocessing.active_children())  # another test's, if any: not this one's
    g = parallel.answers(list(range(400)), 3, _slow, lambda item: None)
    assert next(g) == 0
    g.close()
    assert set(multiprocessing.active_children()) <= before


CTRL_C = """
import faulthandler, os, signal, sys, time
faulthandler.register(signal.SIGUSR1, all_threads=True)  # where it hangs, if it ever does
# as a terminal's foreground job has it, whatever this test run inherited (a job started in
# the background of a non-interactive shell ignores SIGINT, and Python keeps that)
signal.signal(signal.SIGINT, signal.default_int_handler)
from skelcli.commands.check import lint
from skelcli.cli import main

def hang(ctx):  # every worker stops in a file until it is ended
    if os.getpid() != PARENT:
        open(os.path.join(MARKS, str(os.getpid())), "w").close()
        time.sleep(600)

PARENT = os.getpid()
MARKS = sys.argv[1]
lint.FAMILIES = (("hang", hang),) + lint.FAMILIES
sys.argv = ["skelcli", "check", sys.argv[2], "--jobs", "2", "--no-cache"]
main()
"""


def test_ctrl_c_ends_the_run_and_its_workers(tmp_path):
    """Ctrl-C (SIGINT to the terminal's process group) while both workers are busy: exit 130,
    no traceback, no worker left running."""
    _forking()
    marks = tmp_path / "marks"
    marks.mkdir()
    script = tmp_path / "ctrl_c.py"
    script.write_text(textwrap.dedent(CTRL_C))
    p = subprocess.Popen(
        [sys.executable, str(script), str(marks), str(LINT)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    try:
        import time

        for _ in range(6000):  # both workers inside a file (60 s is a hang)
            if len(os.listdir(marks)) == 2:
                break
            time.sleep(0.01)
        else:
            raise AssertionError("the workers never started a file")
        os.killpg(p.pid, signal.SIGINT)
        try:
            out, err = p.communicate(timeout=60)
        except subprocess.TimeoutExpired:  # a hang: every thread's stack, then fail
            os.kill(p.pid, signal.SIGUSR1)
            time.sleep(2)
            os.killpg(p.pid, signal.SIGKILL)
            _, err = p.communicate()
            raise AssertionError("no exit 60 s after Ctrl-C:\n" + err.decode()) from None
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130, err.decode()
    assert b"Traceback" not in err and out == b""
    for pid in map(int, os.listdir(marks)):
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_start_method(monkeypatch):
    """Fork on Linux and the BSDs in a single-threaded process; never on macOS (its system
    libraries are not fork-safe) or beside another thread (its locks would stay held in the
    child); then forkserver where there is one, else spawn (Windows)."""
    monkeypatch.setattr(
        multiprocessing, "get_all_start_methods", lambda: ["fork", "spawn", "forkserver"]
    )
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    for platform, want in (("linux", "fork"), ("freebsd14", "fork"), ("darwin", "forkserver")):
        monkeypatch.setattr(sys, "platform", platform)
        assert parallel.start_method() == want, platform
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert parallel.start_method() == "forkserver"
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    monkeypatch.setattr(sys, "platform", "win32")
    assert parallel.start_method() == "spawn"


def _frozen(item):
    import gc

    return gc.get_freeze_count()


def test_workers_freeze_what_they_inherit_and_this_process_does_not():
    """A forked worker's inherited objects are out of the collector's sight (no copy of the
    pages a collection would touch); this process's collector is left alone."""
    import gc

    before = gc.get_freeze_count()
    got = list(parallel.answers(list(range(4)), 2, _frozen, lambda item: None))
    assert all(n > 0 for n in got)
    assert gc.get_freeze_count() == before and gc.isenabled()


def test_a_finished_run_leaves_no_thread_and_the_next_run_forks_again(serial):
    """The pool is shut down when the last answer is taken (its threads joined), so the
    process is single-threaded again and a second run may fork."""
    _forking()
    files, want = serial
    assert check_files(files[:8], Settings(), jobs=2) == want[:8]
    assert threading.active_count() == 1 and parallel.start_method() == "fork"
