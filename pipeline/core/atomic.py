"""Atomic outputs: every file and directory the pipeline writes appears whole or not at all.

A writer produces its output under a temporary name in the destination's own directory (same
file system) and ``os.replace``s it into place; a reader, or a run killed half-way, never sees
half a file. The temporary is removed when the writer raises.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path


def temporary_name(path: str | os.PathLike, kind: str = "tmp") -> Path:
    """A unique hidden sibling of ``path`` that keeps its suffix (writers that pick a format by
    extension, e.g. EXR or PNG, still see it): ``dir/.NAME.KIND-XXXXXXXX.SUFFIX``."""
    p = Path(path)
    return p.with_name(f".{p.stem}.{kind}-{uuid.uuid4().hex[:8]}{p.suffix}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s content to (a file, or a directory tree); on
    success it replaces ``path`` (a directory already at ``path`` is swapped out and removed
    only after the new one is in place); on error it is removed and ``path`` is untouched."""
    final = Path(path)
    tmp = temporary_name(final)
    try:
        yield tmp
    except BaseException:
        _remove(tmp)
        raise
    if final.is_dir() and not final.is_symlink():
        old = temporary_name(final, "old")
        os.replace(final, old)
        os.replace(tmp, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, final)


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def copy_file(src: str | os.PathLike, dst: str | os.PathLike) -> None:
    """Copy ``src`` to ``dst`` atomically."""
    with atomic_path(dst) as tmp:
        shutil.copyfile(src, tmp)


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
