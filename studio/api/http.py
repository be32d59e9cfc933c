"""uvicorn's HTTP/1.1 protocol (h11) answering malformed framing — a Content-Length that is no
number, a garbled request line — as problem+json like every other error, instead of its text/plain
400. The framing is lost, so the connection still closes after the answer (as HTTP requires).
``StoppingServer``: uvicorn's server that stops long requests when it stops."""

from __future__ import annotations

import json

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol


class ProblemH11Protocol(H11Protocol):
    """Pass as ``uvicorn.Config(http=ProblemH11Protocol)`` (``hstudio api`` and ``serve`` do)."""

    def send_400_response(self, msg: str) -> None:
        body = json.dumps({"type": "about:blank", "title": "Bad Request", "status": 400,
                           "detail": f"malformed HTTP request ({msg.rstrip('.')}): check the request line, the "
                                     "Content-Length or Transfer-Encoding and the headers"}).encode()
        headers = [(b"content-type", b"application/problem+json"), (b"content-length", str(len(body)).encode()),
                   (b"connection", b"close")]
        for event in (h11.Response(status_code=400, headers=headers, reason=b"Bad Request"), h11.Data(data=body),
                      h11.EndOfMessage()):
            self.transport.write(self.conn.send(event))
        self.transport.close()


STOP_GRACE = 1.0  # [s] requests in flight when the server is told to stop get this long to answer


class StoppingServer(uvicorn.Server):
    """uvicorn's server that tells the app's long requests to end the moment it is told to stop
    (SIGTERM, Ctrl+C, ``should_exit``): it sets ``app.state.stopping``, which a grasp search's
    budget watches (its request ends with a 503), and it waits STOP_GRACE s for requests in flight
    before it goes on stopping (a request still running is cancelled; after a signal the process
    then ends, whatever threads are left). ``hstudio api`` and ``serve`` run it."""

    def __init__(self, app, host: str, port: int, **kw):
        self.stopping = app.state.stopping
        kw.setdefault("timeout_graceful_shutdown", STOP_GRACE)
        super().__init__(uvicorn.Config(app, host=host, port=port, log_level="warning", http=ProblemH11Protocol, **kw))

    async def shutdown(self, sockets=None) -> None:
        self.stopping.set()
        await super().shutdown(sockets)
