"""Atomic file output: write to a temporary file in the same folder, then rename.

A reader (or a crash) never sees a half-written results file: either the old file or the new
one is there.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replacing(path: str | os.PathLike) -> Iterator[Path]:
    """Yields a temporary path beside ``path`` (same suffixes); renamed onto it on success.

    The folder is created if needed; on an exception the temporary file is removed and ``path``
    is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")  # keeps endings such as .gz
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Writes UTF-8 text atomically; returns the path."""
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_csv(table, path: str | os.PathLike) -> Path:
    """Writes a pandas DataFrame as CSV (no index) atomically; returns the path."""
    with replacing(path) as tmp:
        table.to_csv(tmp, index=False)
    return Path(path)
