"""Paths the tests share: the repository and the authors' data beside it (``../shared``)."""

from pathlib import Path

#: The repository root (the folder holding pyproject.toml).
REPO = Path(__file__).resolve().parents[1]
#: ../shared/data beside the repository (may be missing: tests that need it skip).
SHARED_DATA = REPO.parent / "shared" / "data"
