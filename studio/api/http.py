"""uvicorn's HTTP/1.1 protocol (h11) answering malformed framing — a Content-Length that is no
number, a garbled request line — as problem+json like every other error, instead of its text/plain
400. The framing is lost, so the connection still closes after the answer (as HTTP requires)."""

from __future__ import annotations

import json

import h11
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
