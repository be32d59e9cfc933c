"""How a serving process stops on SIGTERM or Ctrl+C (``hstudio api``, ``hstudio serve``): within
``GRACE`` seconds, whatever is in flight.

The first signal asks for a graceful stop (``on_stop``: the servers stop listening, the plan-job
pool shuts its workers down, a job they ran stays unfinished in its record and the next server runs
it again) and arms a deadline. At the deadline — a request that will not end, a thread that will not
join — or at a second signal, the worker processes are killed and the process exits at once (status
128 + the signal). Worker processes also end by themselves when the server process is gone
(``workers._watch_parent``), even after a SIGKILL.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from collections.abc import Callable

log = logging.getLogger(__name__)

GRACE = 1.5  # [s] from the first signal to a forced exit (the promise: stopped within 2 s)
HTTP_GRACE = 1  # [s] uvicorn's timeout_graceful_shutdown: open requests are cancelled after this


class Stopper:
    """The SIGTERM / SIGINT policy above. ``on_stop()`` starts the graceful stop (it must return
    quickly: set a flag); ``kill()`` kills the worker processes at once (no joins)."""

    def __init__(self, on_stop: Callable[[], None], kill: Callable[[], None], grace: float = GRACE):
        self.on_stop, self.kill, self.grace = on_stop, kill, grace
        self.stopping = False
        self._lock = threading.Lock()

    def install(self) -> Stopper:
        """Handle SIGTERM and SIGINT in this (the main) thread."""
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, self.handle)
        return self

    def handle(self, signum: int, frame=None) -> None:
        with self._lock:
            again, self.stopping = self.stopping, True
        if again:
            self.force(signum)
        timer = threading.Timer(self.grace, self.force, (signum,))
        timer.daemon = True
        timer.start()
        self.on_stop()

    def force(self, signum: int = signal.SIGTERM) -> None:
        """Kill the workers and exit now (the deadline passed, or a second signal came)."""
        try:
            self.kill()
        except Exception:  # noqa: BLE001 - exiting regardless
            log.exception("killing the workers failed")
        exit_now(128 + int(signum))

    def stopped(self) -> None:
        """The graceful stop is done (servers closed, workers joined): exit now, with status 0. The
        interpreter's own finalisation — collecting the planner's caches — took 0.5-1.5 s more here,
        past the promise; nothing is left for it to do."""
        exit_now(0)


def exit_now(code: int) -> None:
    """Flush the logs and the standard streams, then end the process at once (``os._exit``)."""
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001
            pass
    os._exit(code)
