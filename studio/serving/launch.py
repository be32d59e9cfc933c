"""The composition root: the REST API (uvicorn, in a thread) and the 3D studio (viser) in one
process, sharing one data folder and one plan-job pool. The two shells know only the core; this
module alone knows both. ``hstudio serve``, the browser tests and docs/screenshot.py start here.
Both servers bind ``settings.host`` (127.0.0.1 unless told otherwise) and keep the same door
(``serving.access``: Host, token, Origin); the API also trusts the studio's origin."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..api import Settings, create_app
from ..api.app import access_of, services_for
from ..api.http import StoppingServer
from ..viewer.server import Studio
from .services import Services
from .stopping import HTTP_GRACE, Stopper

if TYPE_CHECKING:
    import uvicorn
    from fastapi import FastAPI


@dataclass
class Launched:
    """The running pair: ``studio`` (its ``url``), the API ``app`` at ``api_url``."""

    studio: Studio
    app: FastAPI
    api_url: str
    _api: uvicorn.Server
    _thread: threading.Thread

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the API (its lifespan shuts the plan-job pool down), then the studio."""
        self._api.should_exit = True
        self._thread.join(timeout)
        self.studio.stop()


def launch(settings: Settings, *, studio_port: int = 8080, default_object: str = "mug",
           services: Services | None = None) -> Launched:
    """Start the API on ``settings.port`` and the studio on ``studio_port`` (0: any free port), both
    over ``services`` (built once here when not given: ``api.app.services_for``)."""
    services = services or services_for(settings)
    app = create_app(settings, services)
    studio = Studio(services, host=settings.host, port=studio_port, default_object=default_object,
                    access=access_of(settings))
    app.state.access = access_of(settings, peers=(studio.port,))  # (the studio's pages are the API's peers)
    app.state.studio_port = studio.port  # the API's /studio link…
    app.state.studio_open = studio.open_next  # …and what it opens (?object=, ?plan=)
    try:
        api, thread, api_url = _start_api(app, settings.host, settings.port)
    except BaseException:
        studio.stop()
        raise
    return Launched(studio, app, api_url, api, thread)


def api_server(app, host: str, port: int, stopper: Stopper | None = None) -> StoppingServer:
    """The uvicorn server of ``app`` (``http.StoppingServer``: the grasp searches in flight end the
    moment it stops; open requests are cancelled ``stopping.HTTP_GRACE`` s after a stop begins); run
    in the main thread, its SIGTERM and SIGINT go to ``stopper`` (a second one, or the deadline,
    forces the exit)."""

    class Server(StoppingServer):
        def handle_exit(self, sig, frame) -> None:  # (uvicorn's: only a second Ctrl+C forced an exit)
            if stopper is None:
                super().handle_exit(sig, frame)
            else:
                self.stopping.set()  # the searches in flight end now, not when uvicorn gets to its shutdown
                stopper.handle(sig, frame)

    return Server(app, host, port, timeout_graceful_shutdown=HTTP_GRACE)


def _start_api(app, host: str, port: int, timeout: float = 30.0):
    """uvicorn serving ``app`` in a daemon thread, once it listens: (server, thread, its URL)."""
    server = api_server(app, host, port)
    thread = threading.Thread(target=server.run, daemon=True, name="api")
    thread.start()
    t_end = time.monotonic() + timeout
    while not server.started:
        if not thread.is_alive() or time.monotonic() > t_end:
            server.should_exit = True
            raise RuntimeError(f"the API could not start on {host}:{port} (is the port taken? set --api-port)")
        time.sleep(0.05)
    bound = server.servers[0].sockets[0].getsockname()[1]
    return server, thread, f"http://{host}:{bound}"
