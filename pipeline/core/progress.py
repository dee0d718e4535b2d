"""Progress events from long stages: ``emit(stage, done, total)``; front-ends (the CLI's bars or
plain lines, ``services.console.show_progress``) subscribe to them."""
from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

Listener = Callable[[str, int, int], None]
_listeners: list[Listener] = []


def subscribe(fn: Listener) -> None:
    """Call ``fn(stage, done, total)`` on every event until ``unsubscribe``."""
    _listeners.append(fn)


def unsubscribe(fn: Listener) -> None:
    if fn in _listeners:
        _listeners.remove(fn)


def emit(stage: str, done: int, total: int) -> None:
    for fn in list(_listeners):
        fn(stage, done, total)


@contextmanager
def subscribed(fn: Listener) -> Iterator[None]:
    """``fn`` subscribed for the duration of the block (events may come from any thread)."""
    subscribe(fn)
    try:
        yield
    finally:
        unsubscribe(fn)
