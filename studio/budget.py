"""What one computation may spend: a wall-clock deadline and a stop signal, checked inside its loops,
and counts of what it may build, checked before the arrays are allocated.

The grasp search and the resting-pose search take a ``Budget`` (``Budget.of(config.grasps)``).
``check(where)`` raises ``OutOfTime`` past the deadline and ``Stopping`` once the server stops;
``allow(what, n, limit, setting)`` raises ``TooCostly`` when a count estimated before allocating
(facet pairs, raw sites) is over its limit. The API answers 503 (with Retry-After) for the first two
and 422 for the third; the CLI and the plan jobs report the message. No shell is imported here.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

from .errors import Busy, StudioError

if TYPE_CHECKING:
    from .config import GraspConfig


class TooCostly(StudioError):
    """The input would take more than a limit allows, known before the work is done (API: 422)."""


class OutOfTime(Busy):
    """A computation ran past its time limit (API: 503 with Retry-After)."""


class Stopping(Busy):
    """The server stops: work in flight ends now (API: 503 with Retry-After)."""


class Budget:
    """A deadline ``seconds`` from now (None: none) for ``what`` (named in messages with the
    ``setting`` that sets it), and an optional ``stop`` event (the server stopping)."""

    def __init__(self, seconds: float | None, *, what: str = "the grasp search", setting: str = "grasps.time_limit",
                 stop: threading.Event | None = None):
        self.seconds, self.what, self.setting, self.stop = seconds, what, setting, stop
        self.start = time.monotonic()
        self.deadline = None if seconds is None else self.start + float(seconds)

    @staticmethod
    def of(cfg: GraspConfig, *, what: str = "the grasp search", stop: threading.Event | None = None) -> Budget:
        """The budget of the planner config's grasp section (``time_limit``)."""
        return Budget(cfg.time_limit, what=what, stop=stop)

    def remaining(self) -> float:
        """[s] left before the deadline (inf without one)."""
        return float("inf") if self.deadline is None else self.deadline - time.monotonic()

    def check(self, where: str) -> None:
        """Raise ``Stopping`` when the stop event is set, ``OutOfTime`` past the deadline."""
        if self.stop is not None and self.stop.is_set():
            raise Stopping(f"the server is stopping: {self.what} was ended in {where}; retry on the next server", 5)
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise OutOfTime(f"{self.what} ran past its time limit of {self.seconds:g} s ({self.setting}) in {where}; "
                            "a mesh this costly needs fewer faces or less duplicated geometry, or a larger limit",
                            max(1, int(round(self.seconds or 1))))

    def allow(self, what: str, n: int, limit: int, setting: str, hint: str = "") -> None:
        """Raise ``TooCostly`` when ``n`` (counted before allocating) is over ``limit``."""
        if n > limit:
            raise TooCostly(f"{self.what} would build {n:,} {what}: the limit is {limit:,} ({setting})"
                            + (f"; {hint}" if hint else ""))

    @contextmanager
    def holding(self, lock: threading.RLock | threading.Lock, what: str) -> Iterator[None]:
        """Hold ``lock`` (waiting at most until the deadline, watching the stop event)."""
        while not lock.acquire(timeout=min(0.2, max(self.remaining(), 0.0))):
            self.check(f"waiting for {what}")
        try:
            yield
        finally:
            lock.release()
