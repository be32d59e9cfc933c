"""Who may use the servers, against real servers on loopback (uvicorn, viser, ``hstudio``): a Host
that is not a name of the server is refused (DNS rebinding), state-changing requests from other
origins are refused (CSRF; requests without Origin, as clients send them, pass), the studio's
WebSocket refuses other origins, and a token guards a server bound beyond loopback. The browser's
side of the same: tests/test_origins.py."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
import trimesh
import uvicorn
import viser
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from studio.api import Settings, create_app
from studio.api.http import ProblemH11Protocol
from studio.errors import StudioError
from studio.serving.access import Access, split_host, without_token
from studio.serving.launch import launch
from studio.viewer import guard
from tests.waiting import wait_until

pytestmark = pytest.mark.slow  # (real servers and hstudio processes: make test-fast leaves them out)

API = "/api/v1"
PROTOCOL = f"viser-v{viser.__version__}"
TOKEN = "t0ken-for-the-tests-only-0123456789"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def api_server(tmp_path, **settings):
    """The API alone under uvicorn on 127.0.0.1 (its URL)."""
    port = _free_port()
    app = create_app(Settings(data_dir=tmp_path / "data", workers=1, **settings))
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", http=ProblemH11Protocol))
    th = threading.Thread(target=srv.run, daemon=True)
    th.start()
    wait_until(lambda: srv.started, what="uvicorn to start")
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        srv.should_exit = True
        th.join(timeout=30)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """``hstudio serve``'s pair (studio and API) with a token."""
    running = launch(Settings(data_dir=tmp_path_factory.mktemp("pair"), port=0, workers=1, token=TOKEN), studio_port=0)
    yield running
    running.stop()


def _mesh() -> bytes:
    return trimesh.creation.box([0.05, 0.05, 0.1]).export(file_type="stl")


def _upload(url, name, **headers):
    return httpx.post(f"{url}{API}/objects", files={"mesh": (f"{name}.stl", _mesh())}, data={"name": name},
                      headers=headers)


def _names(url, **headers) -> set[str]:
    return {o["name"] for o in httpx.get(f"{url}{API}/objects", headers=headers).json()}


def _upgrade(url, **headers) -> int:
    """The status of a WebSocket opening handshake sent to ``url`` with these headers."""
    base = {"Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Protocol": PROTOCOL}
    return httpx.get(url, headers={**base, **headers}).status_code


def test_the_api_answers_only_to_its_own_names(tmp_path):
    with api_server(tmp_path, allowed_hosts=["studio.lab.example"]) as url:
        port = url.rsplit(":", 1)[1]
        for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}", f"studio.lab.example:{port}",
                     "localhost:9000"):  # (a forwarded port changes the port, never the site)
            assert httpx.get(f"{url}{API}/health", headers={"Host": host}).status_code == 200, host
        for host in (f"evil.example:{port}", "evil.example", f"127.0.0.1.evil.example:{port}", f"localhost.:{port}x"):
            r = httpx.get(f"{url}{API}/health", headers={"Host": host})
            assert r.status_code == 421 and r.headers["content-type"] == "application/problem+json", host
            assert "DNS rebinding" in r.json()["detail"] and "--allow-host" in r.json()["detail"]
        assert httpx.get(f"{url}/", headers={"Host": f"evil.example:{port}"}).status_code == 421  # pages too
        assert _upload(url, "rebound", Host=f"evil.example:{port}").status_code == 421
        assert "rebound" not in _names(url)


def test_state_changing_requests_from_other_origins_are_refused(tmp_path):
    with api_server(tmp_path, cors_origins=["http://localhost:3000"]) as url:
        other = f"http://127.0.0.1:{_free_port()}"
        r = _upload(url, "forged", Origin=other)
        assert r.status_code == 403 and r.headers["content-type"] == "application/problem+json"
        assert other in r.json()["detail"] and "--allow-origin" in r.json()["detail"]
        for headers in ({"Origin": "null"}, {"Sec-Fetch-Site": "cross-site"}, {"Sec-Fetch-Site": "same-site"},
                        {"Origin": f"{url}.evil.example"}, {"Origin": url.replace("http:", "https:")}):
            assert _upload(url, "forged", **headers).status_code == 403, headers
        assert "forged" not in _names(url)
        assert _upload(url, "own", Origin=url).status_code == 201  # the server's own pages
        assert _upload(url, "same", **{"Sec-Fetch-Site": "same-origin"}).status_code == 201
        assert _upload(url, "client").status_code == 201  # neither header: curl, httpx, the CLI
        assert httpx.delete(f"{url}{API}/objects/own", headers={"Origin": other}).status_code == 403
        assert httpx.put(f"{url}{API}/objects/own/zones", json={"zones": []}, headers={"Origin": other}).status_code == 403
        assert httpx.post(f"{url}{API}/plans", json={"object": "mug"}, headers={"Origin": other}).status_code == 403
        assert httpx.delete(f"{url}{API}/objects/own", headers={"Origin": "http://localhost:3000"}).status_code == 204
        assert _names(url) >= {"same", "client"} and "own" not in _names(url)
        assert httpx.get(f"{url}{API}/objects", headers={"Origin": other}).status_code == 200  # reads are CORS's


def test_served_together_the_api_trusts_the_studio_and_the_studio_only_itself(pair):
    api, studio = pair.api_url, pair.studio
    auth = {"Authorization": f"Bearer {TOKEN}"}
    for origin in (f"http://127.0.0.1:{studio.port}", f"http://localhost:{studio.port}"):
        r = _upload(api, "from_studio", Origin=origin, **auth)
        assert r.status_code == 201, r.text
        assert httpx.delete(f"{api}{API}/objects/from_studio", headers={"Origin": origin, **auth}).status_code == 204
    assert _upload(api, "forged", Origin=f"http://127.0.0.1:{_free_port()}", **auth).status_code == 403

    ws = f"http://127.0.0.1:{studio.port}/"
    cookie = {"Cookie": Access(token=TOKEN).set_cookie().split(";")[0]}
    assert _upgrade(ws, Origin=f"http://127.0.0.1:{_free_port()}", **cookie) == 403
    assert _upgrade(ws, Origin=api, **cookie) == 403  # the API's pages never open the studio's WebSocket
    assert _upgrade(ws, Origin="null", **cookie) == 403
    assert _upgrade(ws, Host=f"evil.example:{studio.port}", Origin=f"http://evil.example:{studio.port}", **cookie) == 421
    assert httpx.get(ws, headers={"Host": f"evil.example:{studio.port}", **cookie}).status_code == 421
    assert httpx.get(ws, headers=cookie).status_code == 200
    with connect(f"ws://localhost:{studio.port}", origin=f"http://localhost:{studio.port}",  # type: ignore[arg-type]
                 subprotocols=[PROTOCOL], additional_headers=cookie) as conn:  # its own page, by another name
        assert conn.subprotocol == PROTOCOL  # (opened: viser makes a session once the page sends its camera)

    r = httpx.get(f"{api}/studio", headers={"Host": api.split("//")[1].replace("127.0.0.1", "localhost"), **auth})
    assert r.status_code == 307 and r.headers["location"] == f"http://localhost:{studio.port}"
    studio._pending = None
    r = httpx.get(f"{api}/studio?object=bottle", headers={"Sec-Fetch-Site": "cross-site", **auth})
    assert r.status_code == 307 and studio._pending is None  # another site's link does not choose what opens
    assert httpx.get(f"{api}/studio?object=bottle", headers=auth).status_code == 307 and studio._pending is not None


def test_a_token_lets_in_requests_that_carry_it_on_both_servers(pair):
    api, studio = pair.api_url, pair.studio
    r = httpx.get(f"{api}{API}/health")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert "token" in r.json()["detail"] and r.headers["content-type"] == "application/problem+json"
    assert httpx.get(f"{api}{API}/health", headers={"Authorization": "Bearer wrong-token-0123456789"}).status_code == 401
    assert httpx.get(f"{api}{API}/health", headers={"Authorization": f"Bearer {TOKEN}"}).status_code == 200
    assert _upload(api, "tokenless").status_code == 401 and "tokenless" not in _names(api, Authorization=f"Bearer {TOKEN}")

    r = httpx.get(f"{api}/plans/x?a=1&token={TOKEN}")  # the printed link: a cookie, and the URL without the token
    assert r.status_code == 303 and r.headers["location"] == "/plans/x?a=1"
    set_cookie = r.headers["set-cookie"]
    assert "HttpOnly" in set_cookie and "SameSite=Strict" in set_cookie
    cookie = {"Cookie": set_cookie.split(";")[0]}
    assert httpx.get(f"{api}/", headers=cookie).status_code == 200
    assert httpx.get(f"{api}{API}/health", headers={"Cookie": f"{Access(token=TOKEN).cookie}=nope"}).status_code == 401

    page = f"http://127.0.0.1:{studio.port}/"
    assert httpx.get(page).status_code == 401
    assert _upgrade(page, Origin=page.rstrip("/")) == 401
    r = httpx.get(f"{page}?token={TOKEN}")
    assert r.status_code == 303 and r.headers["location"] == "/" and r.headers["set-cookie"].split(";")[0] == cookie["Cookie"]
    assert httpx.get(page, headers=cookie).status_code == 200  # the API's cookie opens the studio (one host)
    with pytest.raises(InvalidStatus) as refused:
        connect(f"ws://127.0.0.1:{studio.port}", origin=page.rstrip("/"), subprotocols=[PROTOCOL])  # type: ignore[arg-type]
    assert refused.value.response.status_code == 401


def test_a_server_bound_beyond_loopback_without_a_token_does_not_start(tmp_path):
    for host in ("0.0.0.0", "::", "192.0.2.7", "studio.lab.example"):
        with pytest.raises(StudioError, match="reachable from the network.*token"):
            create_app(Settings(host=host, data_dir=tmp_path))
        with pytest.raises(StudioError, match="reachable from the network.*token"):
            with guard.guarding(Access(bind=host)):
                pass
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        create_app(Settings(host=host, data_dir=tmp_path))  # loopback needs none


def test_the_policy_reads_hosts_and_origins_as_browsers_send_them():
    assert split_host("[::1]:8000") == ("::1", 8000) and split_host("LocalHost.") == ("localhost", None)
    access = Access(bind="0.0.0.0", token=TOKEN, hosts=("lab.example:8443",), peers=(8080,))
    assert access.host_refusal("192.168.1.5:8000", local="::ffff:192.168.1.5") is None  # the address it came to
    assert access.host_refusal("lab.example:8443") is None and access.host_refusal("lab.example:8000") is not None
    assert access.trusts("http://localhost:8080", "127.0.0.1:8000") and not access.trusts("http://localhost:8081", "x")
    assert access.trusts("http://example.org", "example.org:80") and not access.trusts("null", "example.org")
    assert access.admits(None, f"a=b; {access.cookie}={TOKEN}") and not access.admits(None, f"{access.cookie}x={TOKEN}")
    assert Access(token="another-token-0123456789").cookie != access.cookie  # two servers, two cookies
    assert without_token("/", f"token={TOKEN}") == "/" and without_token("/p", "a=1&token=x&b=") == "/p?a=1&b="


def _hstudio(tmp_path, *args):
    """``hstudio *args`` and its output so far (a list of lines a reader thread fills)."""
    hstudio = str(Path(sys.executable).parent / "hstudio")
    proc = subprocess.Popen([hstudio, *args, "--data-dir", str(tmp_path / "data"), "--workers", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path)
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True).start()  # type: ignore[union-attr]
    return proc, lines


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)


def test_hstudio_serve_beyond_loopback_warns_and_prints_a_generated_token(tmp_path):
    """``hstudio serve --host 0.0.0.0``: a warning that the servers are reachable from the network,
    a token generated for this run, and a link per server; then only requests with it get in."""
    studio_port, api_port = _free_port(), _free_port()
    proc, lines = _hstudio(tmp_path, "serve", "--host", "0.0.0.0", "--port", str(studio_port), "--api-port", str(api_port))
    try:
        text = wait_until(lambda: "".join(lines) if "Ctrl+C" in "".join(lines) and "token=" in "".join(lines) else None,
                          timeout=120, what="hstudio serve's start-up message")
        assert "warning" in text and "reachable from the network" in text and "generated" in text, text
        tokens = set(re.findall(r"\?token=([\w-]+)", text))
        assert len(tokens) == 1 and len(token := tokens.pop()) >= 32, text
        assert f":{studio_port}/?token={token}" in text and f":{api_port}/?token={token}" in text
        api = f"http://127.0.0.1:{api_port}"
        assert httpx.get(f"{api}{API}/health").status_code == 401
        assert httpx.get(f"{api}{API}/health", headers={"Authorization": f"Bearer {token}"}).status_code == 200
        assert httpx.get(f"http://127.0.0.1:{studio_port}/").status_code == 401
        assert httpx.get(f"http://127.0.0.1:{studio_port}/?token={token}").status_code == 303
    finally:
        _stop(proc)


def test_hstudio_api_beyond_loopback_warns_and_keeps_the_given_token(tmp_path):
    port = _free_port()
    proc, lines = _hstudio(tmp_path, "api", "--host", "0.0.0.0", "--port", str(port), "--token", TOKEN)
    try:
        api = f"http://127.0.0.1:{port}"
        wait_until(lambda: httpx.get(f"{api}{API}/health", timeout=2).status_code == 401, timeout=120, interval=0.2,
                   ignore=(httpx.HTTPError,), what="hstudio api to answer")
        text = "".join(lines)
        assert "reachable from the network" in text and f"/?token={TOKEN}" in text and "generated" not in text, text
        assert httpx.get(f"{api}{API}/health", headers={"Authorization": f"Bearer {TOKEN}"}).status_code == 200
    finally:
        _stop(proc)
