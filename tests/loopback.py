"""A real API server on loopback (uvicorn in a thread) whose data folder is its workspace, as
``hstudio api`` runs it, and a /health poller to run beside hostile requests."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import uvicorn

from studio.api import Settings, create_app
from studio.api.app import services_for
from studio.api.http import ProblemH11Protocol
from tests.waiting import wait_until

API = "/api/v1"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def api_server(data: Path, **settings) -> Iterator[str]:
    """The base URL of a real server on 127.0.0.1 over ``data`` (also its workspace)."""
    port = free_port()
    s = Settings(**{"data_dir": data, "workers": 1, "queue_size": 4, **settings})
    app = create_app(s, services_for(s, data_is_workspace=True))
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", http=ProblemH11Protocol))
    th = threading.Thread(target=srv.run, daemon=True)
    th.start()
    wait_until(lambda: srv.started, what="uvicorn to start")
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        srv.should_exit = True
        th.join(timeout=30)


@contextmanager
def health_polled(base: str, timeout: float = 10.0) -> Iterator[list]:
    """Poll ``/health`` (each answer within ``timeout`` s) while the block runs; yields the list of
    (status or the exception's name) it fills, one per poll."""
    seen: list = []
    stop = threading.Event()

    def poll():
        with httpx.Client(timeout=timeout) as c:
            while not stop.is_set():
                try:
                    seen.append(c.get(f"{base}{API}/health").status_code)
                except httpx.HTTPError as e:
                    seen.append(type(e).__name__)
                time.sleep(0.02)  # (the poller's pace: it waits for nothing)

    th = threading.Thread(target=poll, daemon=True)
    th.start()
    wait_until(lambda: seen, what="the first /health answer")
    try:
        yield seen
    finally:
        stop.set()
        th.join(timeout=timeout + 5)
