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


def save_figure(fig, path: str | os.PathLike, **savefig_kwargs) -> Path:
    """Saves a matplotlib figure atomically (the format from the path's suffix); returns it."""
    path = Path(path)
    savefig_kwargs.setdefault("format", path.suffix.lstrip(".") or "png")
    with replacing(path) as tmp:
        fig.savefig(tmp, **savefig_kwargs)
    return path


def output_folder(path: str | os.PathLike, *, flag: str = "--out") -> Path:
    """Creates (if needed) and returns a writable output folder, or explains why it cannot.

    Raises:
        ValueError: ``path`` is empty, is a file, lies under a file, or cannot be created or
            written; the message names ``flag`` and the path.
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise ValueError(f"{flag}: give a folder (got an empty path)")
    folder = Path(text)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{flag} {folder}: is a file, not a folder")
    for parent in folder.parents:
        if parent.exists() and not parent.is_dir():
            raise ValueError(f"{flag} {folder}: {parent} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{flag} {folder}: cannot create the folder ({e.strerror or e})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {folder}: the folder is not writable")
    return folder
