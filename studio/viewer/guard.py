"""The studio's door: the same policy as the API's (``studio.serving.access``) on viser's server.

viser 1.1 serves its web client and its WebSocket from one ``websockets`` server
(``websockets.asyncio.server.serve``, websockets 13–16) and hands it ``process_request``, the
documented hook that sees every request's opening handshake before it is answered and may answer
it instead (a ``Response`` refuses the handshake; ``None`` lets it go on). viser has no option to
add a check of our own, so ``guarding`` wraps viser's ``process_request`` in ``checked`` for the
servers started inside it — that is, within ``ViserServer(...)``, which returns once its server
listens. Every request, page or WebSocket, then names the server in its Host (else 421) and
carries the token when one is needed (else 401; ``/?token=…`` sets the cookie and redirects to
``/``), and every WebSocket handshake that comes from a web page comes from the studio's own
origin or a trusted one (else 403): no other site's page can open a session and drive the studio.
If viser stops calling ``serve`` there, ``guarding`` fails: the studio never runs unguarded.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from http import HTTPStatus

import websockets.asyncio.server as ws_server
from websockets.asyncio.server import ServerConnection
from websockets.http11 import Request, Response

from ..errors import StudioError
from ..serving.access import Access, is_loopback, without_token

_installing = threading.Lock()  # one studio at a time swaps ``serve`` (only while it starts)


def refusal(access: Access, connection: ServerConnection, request: Request) -> Response | None:
    """The response that refuses this handshake, or None to let viser answer it."""
    headers = request.headers
    host, local = headers.get("Host"), connection.local_address[0]
    if (why := access.host_refusal(host, local)) is not None:
        return connection.respond(HTTPStatus.MISDIRECTED_REQUEST, why + "\n")
    path, _, query = request.path.partition("?")
    if not access.admits(headers.get("Authorization"), headers.get("Cookie"), query):
        response = connection.respond(HTTPStatus.UNAUTHORIZED, Access.UNAUTHORIZED + "\n")
        response.headers["WWW-Authenticate"] = "Bearer"
        return response
    websocket = headers.get("Upgrade", "").lower() == "websocket"
    if websocket and (why := access.origin_refusal(headers.get("Origin"), headers.get("Sec-Fetch-Site"), host,
                                                   local, "this WebSocket to the studio")) is not None:
        return connection.respond(HTTPStatus.FORBIDDEN, why + "\n")
    if not websocket and access.token_in_query(query):  # the printed link: remember the token, drop it
        response = connection.respond(HTTPStatus.SEE_OTHER, "")
        response.headers["Location"] = without_token(path, query)
        response.headers["Set-Cookie"] = access.set_cookie()
        return response
    return None


def checked(access: Access, inner):
    """``process_request`` that refuses what ``access`` does not admit, then asks ``inner``."""

    def process_request(connection: ServerConnection, request: Request):
        refused = refusal(access, connection, request)
        if refused is not None:
            return refused
        return inner(connection, request) if inner is not None else None

    return process_request


@contextmanager
def guarding(access: Access) -> Iterator[None]:
    """Within: every ``websockets`` server started checks ``access`` first (``checked``). Use it
    around ``viser.ViserServer(...)``; raises when no server was started (nothing was guarded)."""
    if not (is_loopback(access.bind) or access.token):
        raise StudioError(f"binding the studio to {access.bind!r} makes it reachable from the network: "
                          "it needs an access token (hstudio serve generates and prints one; or --token)")
    started = []
    with _installing:
        original = ws_server.serve

        def serve(handler, *args, process_request=None, **kwargs):
            started.append(True)
            return original(handler, *args, process_request=checked(access, process_request), **kwargs)

        ws_server.serve = serve  # type: ignore[misc,assignment]
        try:
            yield
        finally:
            ws_server.serve = original  # type: ignore[misc]
    if not started:
        raise RuntimeError("viser no longer starts its server with websockets.asyncio.server.serve: the "
                           "studio's Host, Origin and token checks (studio/viewer/guard.py) are not installed")
