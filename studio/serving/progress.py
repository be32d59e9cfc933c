"""Where a long computation is: the planner names its stages (``stage('resting pose')``) and
whoever runs it may listen (``listening(fn)``) — the plan worker forwards them to the server, so a
job stopped at its time limit says in which stage it was. Nobody listening costs one test."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Optional

_hook: Optional[Callable[[str], None]] = None


def stage(name: str) -> None:
    """Announce that the computation now is in stage ``name``."""
    if _hook is not None:
        _hook(name)


@contextmanager
def listening(fn: Callable[[str], None]) -> Iterator[None]:
    """Call ``fn(name)`` on every ``stage(name)`` inside the block (one listener at a time)."""
    global _hook
    before, _hook = _hook, fn
    try:
        yield
    finally:
        _hook = before
