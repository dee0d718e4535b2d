"""Progress events from long stages; front-ends (rich bars in the CLI) subscribe to them."""
from __future__ import annotations

from collections.abc import Callable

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
