from __future__ import annotations

import sys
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
