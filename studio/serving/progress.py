"""Where a long computation is: the planner names its stages (``stage('resting pose')``) and
whoever runs it may listen (``listening(fn)``) — the plan worker forwards them to the server, so a
job stopped at its time limit says in which stage it was. Nobody listening costs one look-up. The
listener belongs to the running context (a ``ContextVar``): two threads listening at once each hear
their own computation."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_hook: ContextVar[Callable[[str], None] | None] = ContextVar("hstudio_progress_listener", default=None)


def stage(name: str) -> None:
    """Announce that the computation now is in stage ``name``."""
    fn = _hook.get()
    if fn is not None:
        fn(name)


@contextmanager
def listening(fn: Callable[[str], None]) -> Iterator[None]:
    """Call ``fn(name)`` on every ``stage(name)`` inside the block, in this context (the listener
    before it is back after the block)."""
    token = _hook.set(fn)
    try:
        yield
    finally:
        _hook.reset(token)
