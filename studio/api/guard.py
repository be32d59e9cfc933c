"""The API's door (pure ASGI middleware, outermost): every request names this server in its Host
(else 421), carries the access token when the server needs one (else 401; a ``?token=`` link sets
the cookie and redirects), and a state-changing one from a web page comes from a trusted origin
(else 403). The policy is ``studio.serving.access.Access``, read from ``app.state.access``
(``create_app`` sets it, ``serving.launch`` adds the studio's port). See docs/api.md."""

from __future__ import annotations

from starlette.responses import RedirectResponse

from ..serving.access import STATE_CHANGING, Access, without_token
from .problems import mask_of, problem

TITLES = {401: "Unauthorized", 403: "Forbidden", 421: "Misdirected request"}


class Guard:
    """``app.add_middleware(Guard)`` last, so that it runs first: nothing is read or parsed of a
    request it refuses."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        access: Access = getattr(scope["app"].state, "access", None) or Access()
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in scope.get("headers") or ()}
        method, path = scope["method"], scope.get("root_path", "") + scope["path"]
        query = scope.get("query_string", b"").decode("latin-1")
        local = (scope.get("server") or (None,))[0]
        host = headers.get("host")

        async def refuse(status: int, detail: str, extra: dict | None = None):
            response = problem(status, detail, title=TITLES[status], instance=path[:200], headers=extra,
                               mask=mask_of(scope))
            await response(scope, receive, send)

        if (why := access.host_refusal(host, local)) is not None:
            return await refuse(421, why)
        preflight = method == "OPTIONS" and "access-control-request-method" in headers  # no credentials, no effect
        if not preflight and not access.admits(headers.get("authorization"), headers.get("cookie"), query):
            return await refuse(401, Access.UNAUTHORIZED, {"WWW-Authenticate": "Bearer"})
        if method in STATE_CHANGING and (why := access.origin_refusal(
                headers.get("origin"), headers.get("sec-fetch-site"), host, local, f"{method} {path[:100]}",
                scope.get("scheme", "http"))) is not None:
            return await refuse(403, why)
        if method in ("GET", "HEAD") and access.token_in_query(query):  # a token link: remember it, drop it
            response = RedirectResponse(without_token(path, query), status_code=303,
                                        headers={"Set-Cookie": access.set_cookie(), "Cache-Control": "no-store"})
            return await response(scope, receive, send)
        await self.app(scope, receive, send)
