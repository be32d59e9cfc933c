"""Who may use the servers: the one policy behind the REST API's guard (``api/guard.py``, ASGI) and
the 3D studio's (``viewer/guard.py``, viser's websockets handshake). Nothing here speaks HTTP.

- **Host** (DNS rebinding): a request must name the server by one of its names — 127.0.0.1,
  localhost, [::1], the address it was bound to, the address the connection arrived at, or a name of
  ``hosts`` (``--allow-host``). A page of evil.example whose name was re-pointed at 127.0.0.1 sends
  ``Host: evil.example`` and is refused (421). Only the name is checked: a port forwarded elsewhere
  (``docker -p 9000:8000``) changes the port, never lets another site in.
- **Origin** (cross-site request forgery): a request that changes state (POST, PUT, PATCH, DELETE;
  every studio WebSocket) from a web page must come from the server's own origin
  (``http://`` + its Host), the other server of the pair (``peers``: the studio and the API served
  together), or a trusted origin (``origins``: ``HSTUDIO_CORS_ORIGINS``); when a browser sends no
  ``Origin``, a ``Sec-Fetch-Site`` of ``cross-site`` or ``same-site`` is refused. Requests with
  neither header (curl, httpx, the CLI) are not from a web page and pass.
- **Token**: a server bound to a non-loopback address needs ``token``; a request carries it as
  ``Authorization: Bearer <token>``, as the cookie that opening ``…/?token=<token>`` once sets
  (host-wide, so one cookie opens the API, its pages and the studio), or as ``?token=``.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import secrets
from dataclasses import dataclass
from urllib.parse import parse_qsl, urlencode, urlsplit

LOCAL_NAMES = ("127.0.0.1", "localhost", "::1")
WILDCARDS = ("", "0.0.0.0", "::")
STATE_CHANGING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
CROSS = ("cross-site", "same-site")  # Sec-Fetch-Site values of a page that is not this origin


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback addresses (127.0.0.0/8, ::1): nobody else can connect."""
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    """A fresh access token (32 random bytes, URL-safe)."""
    return secrets.token_urlsafe(32)


def split_host(value: str) -> tuple[str, int | None]:
    """``Host`` header or ``host[:port]`` → (lower-case name without brackets, port or None)."""
    value = value.strip().lower()
    if value.startswith("["):
        name, _, rest = value[1:].partition("]")
        port = rest[1:] if rest.startswith(":") else ""
    else:
        name, _, port = value.rpartition(":") if value.count(":") == 1 else (value, "", "")
    if port and not port.isdigit():  # a malformed port: a name that matches none
        return value, None
    return name.rstrip("."), int(port) if port else None


def _address(name: str) -> str:
    """An IPv4-mapped IPv6 address as its IPv4 form; other names unchanged."""
    try:
        ip = ipaddress.ip_address(name)
    except ValueError:
        return name
    mapped = getattr(ip, "ipv4_mapped", None)
    return str(mapped or ip)


def _origin(value: str) -> tuple[str, str, int] | None:
    """``scheme://host[:port]`` → (scheme, name, port with the scheme's default), None if it is not one."""
    try:
        parts = urlsplit(value.strip().lower())
        port = parts.port
    except ValueError:
        return None
    if parts.scheme not in ("http", "https") or not parts.hostname:
        return None
    return parts.scheme, parts.hostname.rstrip("."), port or (443 if parts.scheme == "https" else 80)


def _shown(name: str) -> str:
    """A name as a Host gives it: an IPv6 address in brackets."""
    return f"[{name}]" if name.count(":") > 1 and not name.startswith("[") else name


@dataclass(frozen=True)
class Access:
    """The policy of one server (see the module): ``bind`` the address it listens on, ``token`` the
    access token (None: none needed), ``hosts`` extra names (``name`` or ``name:port``), ``origins``
    trusted origins, ``peers`` the ports of the other server of the pair."""

    bind: str = "127.0.0.1"
    token: str | None = None
    hosts: tuple[str, ...] = ()
    origins: tuple[str, ...] = ()
    peers: tuple[int, ...] = ()

    # Host --------------------------------------------------------------------------------------
    def names(self, local: str | None = None) -> list[str]:
        """The names a request may give in its Host, for a connection that arrived at ``local``."""
        out = list(LOCAL_NAMES)
        for name in (self.bind, local or ""):
            name = _address(name.strip("[]").lower())
            if name not in WILDCARDS and name not in out:
                out.append(name)
        return out + [h for h in self.hosts if h not in out]

    def host_refusal(self, host: str | None, local: str | None = None) -> str | None:
        """Why a request with this ``Host`` is refused (None: it is not); ``local`` is the address
        the connection arrived at. A request without a Host (HTTP/1.0) is not from a browser."""
        if host is None:
            return None
        name, port = split_host(host)
        for allowed in self.names(local):
            bare = allowed.count(":") > 1 and not allowed.startswith("[")  # an IPv6 address without a port
            a_name, a_port = (allowed.lower(), None) if bare else split_host(allowed)
            if _address(name) == _address(a_name) and (a_port is None or a_port == port):
                return None
        shown = ", ".join(_shown(n) for n in self.names(local))
        return (f"refused: the Host header {host[:100]!r} is not a name of this server (a guard against DNS "
                f"rebinding); allowed: {shown}. To reach it by another name, start it with --allow-host NAME "
                f"(or HSTUDIO_ALLOWED_HOSTS='[\"NAME\"]')")

    # Origin ------------------------------------------------------------------------------------
    def origin_refusal(self, origin: str | None, fetch_site: str | None, host: str | None,
                       local: str | None = None, what: str = "this request", scheme: str = "http") -> str | None:
        """Why a state-changing request from a web page is refused (None: it is not): its ``Origin``
        (or, without one, its ``Sec-Fetch-Site``) is neither this server's own, a peer's nor trusted."""
        if origin is None:
            if fetch_site is not None and fetch_site.strip().lower() in CROSS:
                return (f"refused: {what} comes from another web site's page (Sec-Fetch-Site: {fetch_site[:20]}) "
                        "and would change this server's state (a guard against cross-site request forgery). "
                        "A trusted site's page sends its Origin: allow it with --allow-origin ORIGIN "
                        "(or HSTUDIO_CORS_ORIGINS)")
            return None
        if self.trusts(origin, host, local, scheme):
            return None
        return (f"refused: {what} comes from the web page at {origin[:100]!r}, which is not this server's "
                "own (a guard against cross-site request forgery: any site you visit could otherwise drive "
                "the studio). To allow that origin, start the server with "
                f"--allow-origin {origin[:100]} (or HSTUDIO_CORS_ORIGINS='[\"{origin[:100]}\"]')")

    def trusts(self, origin: str, host: str | None, local: str | None = None, scheme: str = "http") -> bool:
        """Is ``origin`` this server's own (``scheme`` and the name its Host gives), a peer's on a
        name of this server, or one of ``origins``?"""
        parsed = _origin(origin)
        if parsed is None:  # "null" (sandboxed frames, file: pages) and garbage
            return False
        if any(_origin(o) == parsed for o in self.origins):
            return True
        if host is not None and _origin(f"{scheme}://{host}") == parsed:
            return True
        _, name, port = parsed
        return parsed[0] == scheme and port in self.peers and self.host_refusal(f"{_shown(name)}:{port}", local) is None

    # Token -------------------------------------------------------------------------------------
    @property
    def cookie(self) -> str:
        """The cookie's name: one per token, so two servers on one host keep theirs apart."""
        return "hstudio_" + hashlib.sha256((self.token or "").encode()).hexdigest()[:10]

    def admits(self, authorization: str | None, cookie: str | None, query: str = "") -> bool:
        """Does the request carry the token (always, when none is needed)?"""
        if not self.token:
            return True
        given = []
        if authorization and authorization[:7].lower() == "bearer ":
            given.append(authorization[7:].strip())
        for part in (cookie or "").split(";"):
            key, _, value = part.strip().partition("=")
            if key == self.cookie:
                given.append(value.strip())
        given += [v for k, v in parse_qsl(query) if k == "token"]
        return any(hmac.compare_digest(g.encode(), self.token.encode()) for g in given)

    def set_cookie(self) -> str:
        """The ``Set-Cookie`` value that lets this browser in from now on (HttpOnly, SameSite=Strict)."""
        return f"{self.cookie}={self.token}; Path=/; HttpOnly; SameSite=Strict"

    def token_in_query(self, query: str) -> bool:
        return bool(self.token) and any(k == "token" for k, _ in parse_qsl(query))

    UNAUTHORIZED = ("this server is reachable from the network and needs its access token: open the URL "
                    "printed at start-up (…/?token=…) once in this browser, or send the header "
                    "Authorization: Bearer <token>")


def without_token(path: str, query: str) -> str:
    """``path?query`` with its ``token`` parameter taken out (where a token link redirects to)."""
    rest = urlencode([(k, v) for k, v in parse_qsl(query, keep_blank_values=True) if k != "token"])
    return path + (f"?{rest}" if rest else "")
