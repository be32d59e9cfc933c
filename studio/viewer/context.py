"""What every part of a browser's session shares: its client, its lock, and the guard that turns a
callback's refusal into a notification."""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import viser
import viser.transforms as vtf

from ..errors import StudioError


def wxyz(R) -> np.ndarray:
    """(4,) quaternion wxyz of a rotation matrix (3, 3)."""
    return vtf.SO3.from_matrix(np.asarray(R, float)).wxyz


def yaw_R(facing) -> np.ndarray:
    """(3, 3) rotation whose x axis is ``facing`` (3,), horizontal, and whose z axis is up."""
    return np.column_stack([facing, np.cross([0, 0, 1.0], facing), [0, 0, 1.0]])


class SessionContext:
    """One browser's client and lock. ``guard(fn)`` runs a callback under the lock; ``last_error`` is
    the last refusal shown to the user."""

    def __init__(self, client: viser.ClientHandle, closed: Callable[[], bool]):
        self.client = client
        self.scene = client.scene
        self.gui = client.gui
        self.lock = threading.RLock()
        self.closed = closed  # True once the browser has left
        self.last_error = ""

    def guard(self, fn: Callable[[], object]) -> None:
        """Run a callback; bad input becomes a notification, never a dead session."""
        try:
            with self.lock:
                fn()
        except StudioError as exc:
            self.last_error = str(exc)
            self.notify("Not possible", str(exc), error=True)
        except Exception as exc:  # noqa: BLE001 - a bug: say so, keep the session alive
            self.notify("Internal error", shorten(f"{type(exc).__name__}: {exc}", 400), error=True)
            raise

    def on(self, fn: Callable[[], object]) -> Callable[[object], None]:
        """A viser callback (it gets the event, ignored) that runs ``fn`` guarded."""
        return lambda _event: self.guard(fn)

    def notify(self, title: str, body: str, error: bool = False) -> None:
        self.client.add_notification(title, shorten(body, 600), color="red" if error else "blue",
                                     auto_close_seconds=8.0)


def fresh_name(base: str, taken, sep: str = "") -> str:
    """``base``, or ``base{sep}2``, ``base{sep}3``… : the first not in ``taken``."""
    name, k = base, 2
    while name in taken:
        name, k = f"{base}{sep}{k}", k + 1
    return name


def handle_T(h) -> np.ndarray:
    """(4, 4) the world pose of a transform-control handle (its position and wxyz)."""
    T = np.eye(4)
    T[:3, :3] = vtf.SO3(np.asarray(h.wxyz, float)).as_matrix()
    T[:3, 3] = np.asarray(h.position, float)
    return T


def shorten(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters at a word's end, with an ellipsis (never mid-word)."""
    if len(text) <= limit:
        return text
    cut = text[:limit - 1].rsplit(" ", 1)[0]
    return cut.rstrip(",;:") + "…"
