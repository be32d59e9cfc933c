"""RFC 9457 problem+json for every error, and the request body limit (Content-Length and chunked)."""

from __future__ import annotations

import asyncio
import json
import logging
from dataclasses import dataclass
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.routing import iter_route_contexts
from pydantic import BaseModel
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..errors import PathEscapeError, StudioError, UnknownNameError

log = logging.getLogger("studio.api")
PROBLEM = "application/problem+json"
TITLES = {400: "Bad request", 404: "Not found", 405: "Method not allowed", 409: "Conflict",
          413: "Content too large", 415: "Unsupported media type", 422: "Unprocessable content",
          429: "Too many requests", 500: "Internal server error", 503: "Service unavailable"}


class Problem(BaseModel):
    """An RFC 9457 problem detail."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str = ""
    instance: str | None = None
    errors: list[dict] | None = None


@dataclass(frozen=True)
class FolderMask:
    """The server's folders an answer must not show, each with what it says instead (``<label>``),
    longest first: no message of the core (which names files in full for the CLI's user) tells a
    client where the server keeps its data. The package, the Python prefix, the home and
    temporary folders are always hidden. Built once per app (``app.state.mask``)."""

    roots: tuple[tuple[str, str], ...] = ()

    @staticmethod
    def of(**folders) -> FolderMask:
        import os
        import sys
        import tempfile
        from pathlib import Path

        defaults = {"install": Path(__file__).resolve().parents[2], "python": sys.prefix,
                    "tmp": tempfile.gettempdir(), "home": os.path.expanduser("~")}
        roots: dict[str, str] = {}
        for label, folder in {**defaults, **folders}.items():
            if folder:
                for p in {str(Path(folder).resolve()), str(folder)}:
                    if p.startswith("/") and len(p) > 1:  # (absolute paths only: 'data' is also a word)
                        roots[p.rstrip("/")] = f"<{label}>"
        return FolderMask(tuple(sorted(roots.items(), key=lambda kv: len(kv[0]), reverse=True)))

    def __call__(self, text: str) -> str:
        """``text`` with the folders replaced (longest first), each where a path begins and ends
        (``/root`` is not hidden inside ``/rootfs``)."""
        import re

        for root, label in self.roots:
            if root in text:
                text = re.sub(r"(?<![\w.-])" + re.escape(root) + r"(?![\w.-])", label, text)
        return text


_DEFAULT_MASK = FolderMask.of()


def mask_of(request_or_scope) -> FolderMask:
    """The app's mask (``app.state.mask``), else the default one."""
    app = request_or_scope.get("app") if isinstance(request_or_scope, dict) else request_or_scope.app
    return getattr(getattr(app, "state", None), "mask", None) or _DEFAULT_MASK


def problem(status: int, detail: str, *, title: str | None = None, headers: dict | None = None,
            instance: str | None = None, errors: list | None = None, mask: FolderMask | None = None) -> JSONResponse:
    body = {"type": "about:blank", "title": title or TITLES.get(status, "Error"), "status": status,
            "detail": (mask or _DEFAULT_MASK)(detail)[:2000]}
    if instance:
        body["instance"] = instance
    if errors is not None:
        body["errors"] = errors
    return JSONResponse(body, status_code=status, media_type=PROBLEM, headers=headers)


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries: each listed status documented as a problem+json."""
    return {c: {"model": Problem, "description": TITLES.get(c, "Error"), "content": {PROBLEM: {}}} for c in codes}


class ApiError(Exception):
    """Raised by routes for a problem response (status, detail, optional headers)."""

    def __init__(self, status: int, detail: str, headers: dict | None = None):
        self.status, self.detail, self.headers = status, detail, headers


def _problem(request, *args, **kw) -> JSONResponse:
    """``problem`` with the request's app's folder mask."""
    return problem(*args, mask=mask_of(request), **kw)


def install(app: FastAPI) -> None:
    @app.exception_handler(ApiError)
    async def _api(request: Request, exc: ApiError):
        return _problem(request, exc.status, exc.detail, headers=exc.headers, instance=request.url.path)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        if isinstance(exc.__cause__, _TooLarge):  # FastAPI wraps body-read errors in a 400
            return _problem(request, 413, str(exc.__cause__), instance=request.url.path[:200])
        if exc.status_code == 400 and exc.detail == "There was an error parsing the body":
            return _problem(request, 422, "the body could not be parsed: send UTF-8 JSON (or multipart/form-data for uploads)",
                           instance=request.url.path[:200])
        if exc.status_code == 400 and "multipart" in str(exc.detail).lower():  # Starlette's form parser
            return _problem(request, 422, f"the body is not valid multipart/form-data ({str(exc.detail).rstrip('.')}): send "
                           "the file as a form field, e.g. curl -F mesh=@mug.stl", instance=request.url.path[:200])
        detail = exc.detail if isinstance(exc.detail, str) else TITLES.get(exc.status_code, "error")
        headers = getattr(exc, "headers", None)
        if exc.status_code == 404 and detail == "Not Found":
            detail = f"no route {request.url.path[:200]}; see /docs for the API"
        if exc.status_code == 405:  # Starlette names only the first route's methods: list every route's on this path
            routes = [r for r in iter_route_contexts(request.app.routes) if r.methods]  # included routers' too
            same = [r for r in routes if r.path == request.url.path]  # a static path shadows /{id} routes
            methods = set()
            for r in same or [r for r in routes if r.path_regex.match(request.url.path)]:
                methods |= set(r.methods or ())
            headers = {"Allow": ", ".join(sorted(methods))}
            detail = f"{request.method} is not allowed on {request.url.path[:200]}; allowed: {headers['Allow']}"
        return _problem(request, exc.status_code, detail, headers=headers, instance=request.url.path[:200])

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError):
        errors = []
        for e in exc.errors()[:12]:  # never echo the input back: location, message and type only
            errors.append({"loc": [str(p)[:64] for p in e.get("loc", ())], "msg": str(e.get("msg", ""))[:300],
                           "type": str(e.get("type", ""))})
        more = len(exc.errors()) - len(errors)
        detail = "; ".join(f"{'.'.join(x['loc'])}: {x['msg']}" for x in errors) + (f"; … and {more} more" if more > 0 else "")
        return _problem(request, 422, detail or "invalid request", errors=errors, instance=request.url.path[:200])

    @app.exception_handler(UnknownNameError)
    async def _unknown(request: Request, exc: UnknownNameError):
        return _problem(request, 404, str(exc), instance=request.url.path[:200])

    @app.exception_handler(PathEscapeError)
    async def _escape(request: Request, exc: PathEscapeError):
        return _problem(request, 422, f"refused: {exc}", instance=request.url.path[:200])

    @app.exception_handler(StudioError)
    async def _studio(request: Request, exc: StudioError):
        from ..errors import Busy
        from ..serving.jobs import QueueFull
        from ..serving.uploads import ConflictError, NotFoundError

        if isinstance(exc, QueueFull):
            return _problem(request, 429, str(exc), headers={"Retry-After": str(exc.retry_after)}, instance=request.url.path)
        if isinstance(exc, Busy):
            return _problem(request, 503, str(exc), headers={"Retry-After": str(exc.retry_after)}, instance=request.url.path)
        if isinstance(exc, NotFoundError):
            return _problem(request, 404, str(exc), instance=request.url.path[:200])
        if isinstance(exc, ConflictError):
            return _problem(request, 409, str(exc), instance=request.url.path[:200])
        return _problem(request, 422, str(exc), instance=request.url.path[:200])

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception):
        log.exception("unhandled error on %s", request.url.path)
        return _problem(request, 500, INTERNAL, instance=request.url.path[:200])


INTERNAL = "the server hit an unexpected error; it is logged on the server"


class CatchAll:
    """ASGI middleware (inside Starlette's ServerErrorMiddleware): an unhandled exception becomes the
    500 problem here and is logged. ServerErrorMiddleware would answer too, but then re-raise to
    uvicorn, which closes the connection: a keep-alive client's next request would fail."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        started = False

        async def _send(message):
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, receive, _send)
        except asyncio.CancelledError:  # the server stops (its grace period over): a 503, not uvicorn's text 500
            if not started:
                await problem(503, "the server is stopping: the request was ended; retry on the next server",
                              headers={"Retry-After": "5"}, instance=scope.get("path", "")[:200],
                              mask=mask_of(scope))(scope, receive, send)
            raise
        except Exception:
            if started:  # half a response is out: nothing valid can follow on this connection
                raise
            log.exception("unhandled error on %s", scope.get("path", "")[:200])
            await problem(500, INTERNAL, instance=scope.get("path", "")[:200], mask=mask_of(scope))(scope, receive, send)


class BodyLimit:
    """ASGI middleware: refuse bodies over ``limit`` bytes with 413 — by Content-Length up front, and
    by counting the bytes of chunked (or lying) bodies as they arrive."""

    def __init__(self, app, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers") or [])
        cl = headers.get(b"content-length")
        if cl is not None:
            try:
                n = int(cl)
            except ValueError:
                return await self._reject(send, 400, "Content-Length is not a number")
            if n > self.limit:
                return await self._reject(send, 413, f"the body is {n} bytes; the limit is {self.limit} bytes")
        seen = 0
        started = False

        async def counting_receive():
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.limit:
                    raise _TooLarge(f"the body is over the limit of {self.limit} bytes")
            return msg

        async def tracking_send(msg):
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, counting_receive, tracking_send)
        except _TooLarge:
            if not started:
                await self._reject(send, 413, f"the body is over the limit of {self.limit} bytes")

    async def _reject(self, send, status: int, detail: str):
        body = json.dumps({"type": "about:blank", "title": TITLES[status], "status": status, "detail": detail}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", PROBLEM.encode()), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


class _TooLarge(Exception):
    pass
