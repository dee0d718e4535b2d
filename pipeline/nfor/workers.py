"""NFOR's blocks on worker threads.

Every NL-means and regression block is independent, so a pool of threads, each running torch
single-threaded, takes them one at a time: a thread slowed by another process on its core simply
takes fewer blocks. torch's own intra-op threads instead split each (small) op evenly and wait for
the slowest, so two of them on a CPU where another process holds a core run no faster than one.
torch releases the GIL inside its ops, so the threads overlap.
"""
from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

import torch

T = TypeVar("T")
R = TypeVar("R")

#: The pool of the ``tile_workers`` block running in this thread. Thread-local, not a context
#: variable: a context copied while a block runs (a task runner, a logging handler) must never
#: carry the pool past the block's end.
_LOCAL = threading.local()


@contextlib.contextmanager
def tile_workers(threads: int) -> Iterator[None]:
    """Inside the block, ``map_blocks`` runs on ``threads`` worker threads (``threads`` <= 1:
    inline). torch's intra-op threads are 1 meanwhile (a process-wide setting: two threads of
    ops, each with its own OpenMP team, would oversubscribe the cores), and restored when the
    last of the blocks running at once in this process ends."""
    if threads <= 1:
        yield
        return
    _single_threaded_torch(True)
    try:
        with ThreadPoolExecutor(threads, thread_name_prefix="nfor-block") as pool:
            outer, _LOCAL.pool = getattr(_LOCAL, "pool", None), pool
            try:
                yield
            finally:
                _LOCAL.pool = outer
    finally:
        _single_threaded_torch(False)


_STATE = threading.Lock()
_users = 0
_saved_threads = 1


def _single_threaded_torch(enter: bool) -> None:
    """Counted: the first ``tile_workers`` to start saves torch's thread count and sets 1, the last
    to end restores it."""
    global _users, _saved_threads
    with _STATE:
        if enter:
            if _users == 0:
                _saved_threads = torch.get_num_threads()
                torch.set_num_threads(1)
            _users += 1
        else:
            _users -= 1
            if _users == 0:
                torch.set_num_threads(_saved_threads)


def map_blocks(fn: Callable[[T], R], jobs: Iterable[T]) -> Iterator[R]:
    """``fn`` over ``jobs`` on the workers of the enclosing ``tile_workers`` (else here, in
    order); results come back in ``jobs`` order."""
    pool = getattr(_LOCAL, "pool", None)
    return map(fn, jobs) if pool is None else pool.map(fn, jobs)
