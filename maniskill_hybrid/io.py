"""Atomic file writes: results are never left half-written by a crash or a full disk."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def atomic_write_text(path: str | Path, text: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def cache_folders() -> list[Path]:
    """Where generated files go: the user cache folder, else the temp folder (read-only home)."""
    home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return [home / "maniskill_hybrid", Path(tempfile.gettempdir()) / "maniskill_hybrid"]


def write_cached(relative: str, text: str) -> Path:
    """Write ``text`` to ``relative`` under the first writable cache folder, unless a file of
    that name is already there (name the file by its content so that processes agree)."""
    for folder in cache_folders():
        path = folder / relative
        if path.exists():
            return path
        try:
            atomic_write_text(path, text)
            return path
        except OSError:
            continue
    raise OSError(f"cannot write {relative} to any of {[str(f) for f in cache_folders()]}")
