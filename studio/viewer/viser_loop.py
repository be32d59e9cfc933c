"""viser's outgoing-message wake-up run on viser's own event loop, whichever thread set a handle.

What viser expects (read in viser 1.1.1, the newest release): handles are set from any thread. Its
sync callbacks (GUI, scene clicks, ``on_client_connect``) run on a thread pool; a handle setter
queues a message under the buffer's ``threading.Lock``; every hand-over to the loop is thread-safe
(``call_soon_threadsafe``, ``run_coroutine_threadsafe``), and ``get_event_loop()`` exists for
anything else. One line breaks that: ``AsyncMessageBuffer.push`` also calls
``message_event.set()`` directly, on the calling thread. ``asyncio.Event`` is not thread-safe: its
``set()`` iterates the event's waiters while the loop appends or removes its own, and a studio tab
died with ``RuntimeError: deque mutated during iteration`` (a landing-page link opening a plan from
the connect callback). viser's main branch has since dropped that call (push only schedules the
wake on the loop); no release has it yet.

``install()`` gives every message buffer created after it a ``LoopEvent``: ``set()`` on viser's
loop sets it there; from any other thread it is posted to the loop (``call_soon_threadsafe``,
first in, first run), so the waiters are only ever touched by the loop. This is the one module that
touches viser internals: ``viser.infra._async_message_buffer.AsyncMessageBuffer``'s ``__init__``,
``event_loop`` and ``message_event``; tests/test_viser_loop.py fails if they change, and says when a
viser release no longer needs this.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import threading

from viser.infra._async_message_buffer import AsyncMessageBuffer

log = logging.getLogger(__name__)
_MARK = "_studio_loop_event"
_lock = threading.Lock()


class LoopEvent(asyncio.Event):
    """An ``asyncio.Event`` of ``loop`` that any thread may ``set()``: off the loop, the set is
    posted to it (a closed loop has nobody left to wake: then nothing happens)."""

    def __init__(self, loop: asyncio.AbstractEventLoop):
        super().__init__()
        self.home = loop

    def set(self) -> None:
        try:
            running: asyncio.AbstractEventLoop | None = asyncio.get_running_loop()
        except RuntimeError:  # a thread without a running loop (viser's pool, ours)
            running = None
        if running is self.home:
            super().set()
            return
        try:
            self.home.call_soon_threadsafe(super().set)
        except RuntimeError:  # the loop is closed (the server stopped)
            pass


def installed() -> bool:
    return getattr(AsyncMessageBuffer.__init__, _MARK, False)


def install() -> None:
    """Every ``AsyncMessageBuffer`` made from now on (a server's broadcast buffer, each client's)
    wakes its producers on its own loop. Idempotent; call it before building a ``ViserServer``."""
    with _lock:
        if installed():
            return
        fields = getattr(AsyncMessageBuffer, "__dataclass_fields__", {})
        if not {"event_loop", "message_event"} <= set(fields):
            log.warning("viser's AsyncMessageBuffer has changed (no event_loop/message_event): handle updates "
                        "from worker threads are not moved to its loop; see studio/viewer/viser_loop.py")
            return
        init = AsyncMessageBuffer.__init__

        @functools.wraps(init)
        def __init__(self, *args, **kwargs):
            init(self, *args, **kwargs)
            self.message_event = LoopEvent(self.event_loop)

        setattr(__init__, _MARK, True)
        AsyncMessageBuffer.__init__ = __init__  # type: ignore[method-assign]
