"""One way for the tests to wait for something to happen: poll a predicate until it holds.

The timeouts are generous (the suite must pass on a loaded 2-core machine, beside another run of
it): a wait that succeeds returns as soon as its predicate holds, so only a failing test pays for
them. Nothing here measures how long anything took.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

TIMEOUT = 90.0  # [s] the default: minutes-long on purpose, see above
_UNSEEN = object()


def wait_until(predicate: Callable[[], T], timeout: float = TIMEOUT, interval: float = 0.05,
               what: str = "the condition", ignore: tuple[type[BaseException], ...] = ()) -> T:
    """Call ``predicate()`` every ``interval`` s until it returns something truthy and return that.
    Raises AssertionError naming ``what`` and the last value seen (or the last exception it raised)
    when ``timeout`` s pass first. An exception of a type in ``ignore`` (a server still starting, a
    file still being written) counts as not yet and is reported if it never passes; any other
    exception is raised at once."""
    deadline = time.monotonic() + timeout
    last, error = _UNSEEN, None
    while True:
        try:
            last, error = predicate(), None
        except ignore as exc:
            error = exc
        else:
            if last:
                return last
        if time.monotonic() >= deadline:
            seen = f"it raised {error!r}" if error is not None else f"the last value seen: {_short(last)}"
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}; {seen}")
        time.sleep(interval)


def _short(value, limit: int = 400) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + f"… ({len(text)} characters)"


def wait_job(client, url: str, timeout: float = 180.0) -> dict:
    """GET ``url`` (a plan job, e.g. ``/api/v1/plans/<id>``) with ``client`` until the job is done or
    has failed; its record."""
    def finished():
        rec = client.get(url).json()
        return rec if rec.get("state") in ("done", "error") else None

    return wait_until(finished, timeout=timeout, interval=0.1, what=f"the job {url} to finish")
