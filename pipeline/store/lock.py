"""One build writes a store at a time: an exclusive lock file ``STORE.lock`` beside the store.

The file holds its holder's pid, host, start time and command (JSON) and is locked with
``flock``: the kernel drops the lock when its holder dies (killed, crashed, its machine gone:
NFS clients lock through the server), so a lock file a dead build left behind is stale and the
next build takes it over at once; only a live holder refuses a second build (``StoreError``
naming it). The holder removes the file when it is done. A thread may take the lock it holds
again (a flow that opens the store, then builds it); another thread or process may not.
Stores at fsspec URLs other than local paths are not locked (one build at a time there is the
caller's to keep).
"""
from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import json
import os
import socket
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

import fsspec
from fsspec.implementations.local import LocalFileSystem

from pipeline.store.layout import StoreError

LOCK_SUFFIX = ".lock"
_held: dict[str, tuple[int, int]] = {}  # lock path -> (holding thread, depth)
_guard = threading.Lock()


def lock_path(store: str) -> Path | None:
    """``STORE.lock`` of a local store path; None for other fsspec URLs (not locked)."""
    fs, root = fsspec.core.url_to_fs(str(store))
    if not isinstance(fs, LocalFileSystem):
        return None
    root = os.path.abspath(root.rstrip("/") or "/")
    return Path(root + LOCK_SUFFIX)


def _holder(fd: int) -> str:
    """Who holds the lock, in words, from the lock file's record."""
    try:
        record = json.loads(os.pread(fd, 4096, 0) or b"{}")
        return (f"pid {record['pid']} on {record['host']}, since {record['since']}: "
                f"{str(record.get('command', '?'))[:120]}")
    except (OSError, ValueError, KeyError, TypeError):
        return "a build that is just starting"


def _open_locked(path: Path, store: str) -> int:
    """The descriptor of the lock file at ``path``, locked by this process; StoreError naming
    the holder when another one holds it."""
    while True:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise StoreError(f"cannot create the lock file {path} for store {store!r} ({exc.strerror}); give "
                             "a store path in a folder you can write") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise StoreError(f"store {store!r} is being written by another build ({holder}); wait for it to "
                             f"finish, or give another store path (its lock file is {path})") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # the file was removed by the holder that just released it: lock the new one


def _check_writable(store: str) -> None:
    """StoreError when the existing store directory cannot be written (read-only, immutable)."""
    folder = Path(store)
    if not folder.is_dir():
        return
    items = folder / "items"
    probe = items if items.is_dir() else folder
    try:
        tempfile.TemporaryFile(dir=probe).close()
    except OSError as exc:
        raise StoreError(f"store {store!r} cannot be written ({probe}: {exc.strerror}); make it writable or "
                         "give another store path") from None


@contextlib.contextmanager
def store_lock(store: str) -> Iterator[None]:
    """Hold the store's writer lock inside the block (see the module doc); StoreError when
    another build holds it or the store's folder cannot be written."""
    path = lock_path(store)
    if path is None:
        yield
        return
    key, me = str(path), threading.get_ident()
    with _guard:
        owner, depth = _held.get(key, (None, 0))
        if owner == me:
            _held[key] = (me, depth + 1)
    if owner == me:
        try:
            yield
        finally:
            with _guard:
                _held[key] = (me, _held[key][1] - 1)
        return
    if owner is not None:
        raise StoreError(f"store {store!r} is being written by another thread of this process; wait for it")
    fd = _open_locked(path, store)
    try:
        record = {"pid": os.getpid(), "host": socket.gethostname(),
                  "since": dt.datetime.now().astimezone().isoformat(timespec="seconds"),
                  "command": " ".join(sys.argv)[:400]}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(record).encode(), 0)
        _check_writable(store)
        with _guard:
            _held[key] = (me, 1)
        yield
    finally:
        with _guard:
            if _held.get(key, (None,))[0] == me:
                del _held[key]
        with contextlib.suppress(OSError):
            os.unlink(path)  # before unlocking: a waiting build then locks a fresh file
        os.close(fd)


__all__ = ["LOCK_SUFFIX", "lock_path", "store_lock"]
