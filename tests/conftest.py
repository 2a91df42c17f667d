from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
FIXTURES = REPO / "fixtures"
GEN = FIXTURES / "gen"
SHARED = REPO.parent / "shared"
CORPUS = SHARED / "corpus" / "models"
VALIDATOR = SHARED / "corpus" / "gltf-validator"

sys.path.insert(0, str(Path(__file__).resolve().parent))


def corpus_models() -> list[Path]:
    """Real models from ../shared (empty when absent), else the copies in fixtures/models."""
    return sorted(CORPUS.glob("*/*.gltf")) if CORPUS.is_dir() else []


def all_models() -> list[Path]:
    return corpus_models() or sorted((FIXTURES / "models").glob("*/*.gltf"))


def need_shared() -> None:
    if not CORPUS.is_dir():
        pytest.skip(f"{SHARED} is absent (the shared sample corpus is not beside this checkout)")


# ------------------------------------------------------------------ nothing written into the checkout
# What installing and running Python leaves in a checkout (not the tests' doing), plus the npm
# tools .ci/run installs and the benchmarks' git-ignored inputs.
UNTRACKED_OK = {
    ".git",
    ".venv",
    ".pytest_cache",
    ".mypy_cache",
    ".ruff_cache",
    ".import_linter_cache",
    "__pycache__",
    "build",
    "dist",
    "node_modules",
    "_data",
}


def _tree_state(root: Path) -> dict[str, tuple[int, int]]:
    """(mtime_ns, size) of every file (folders: (0, 0)) under ``root`` but the
    untracked-by-design ones."""
    state = {}
    for d, dirs, files in os.walk(root):
        dirs[:] = [x for x in dirs if x not in UNTRACKED_OK and not x.endswith(".egg-info")]
        for x in dirs:  # a new folder counts, even empty (its mtime moves with its contents)
            state[os.path.relpath(os.path.join(d, x), root) + os.sep] = (0, 0)
        for f in files:
            if f.startswith("_fkc") and f.endswith((".so", ".pyd")):
                continue
            p = os.path.join(d, f)
            st = os.lstat(p)
            state[os.path.relpath(p, root)] = (st.st_mtime_ns, st.st_size)
    return state


def _changes(before: dict, after: dict) -> list[str]:
    out = [f"new      {p}" for p in sorted(after.keys() - before.keys())]
    out += [f"deleted  {p}" for p in sorted(before.keys() - after.keys())]
    out += [f"modified {p}" for p in sorted(before.keys() & after.keys()) if before[p] != after[p]]
    return out


@pytest.fixture(scope="session", autouse=True)
def checkout_untouched():
    """Fails the session (an error at the last test's teardown) if any test created,
    changed or deleted a file of the checkout: tests write only under tmp_path."""
    before = _tree_state(REPO)
    yield
    changed = _changes(before, _tree_state(REPO))
    assert not changed, "tests wrote into the checkout (use tmp_path):\n" + "\n".join(changed[:50])


def pytest_configure(config):
    """Hypothesis keeps a cache in ``./.hypothesis`` by default: send it to a temp folder. So
    does `skelcli check` (``./.skelcli_cache``): every test, and every process a test starts,
    gets one temp folder through SKELCLI_CACHE_DIR (test_check_cache.py tests the default)."""
    config._skelcli_cache = tempfile.mkdtemp(prefix="skelcli-check-cache-")
    os.environ["SKELCLI_CACHE_DIR"] = config._skelcli_cache
    try:
        from hypothesis.configuration import set_hypothesis_home_dir
    except ImportError:
        return
    config._skelcli_hypothesis = tempfile.mkdtemp(prefix="skelcli-hypothesis-")
    set_hypothesis_home_dir(config._skelcli_hypothesis)


def pytest_unconfigure(config):
    for name in ("_skelcli_hypothesis", "_skelcli_cache"):
        folder = getattr(config, name, None)
        if folder:
            shutil.rmtree(folder, ignore_errors=True)
