"""No other web site can drive the studio, in a real browser (headless Chromium): a page served
from another origin (a plain http.server on another loopback port) that uploads an object with a
no-cors multipart fetch, deletes one and submits a plan changes nothing; nor does a page of a
DNS-rebound name (Chromium resolves evil.example to 127.0.0.1, so its requests reach the servers as
same-origin ones, with ``Host: evil.example``); neither can open a WebSocket to the studio. The
same script on the API's own page does all three, and the studio's own page opens its WebSocket.
What the servers hold is read back through the API (no Origin: a client, not a page)."""

from __future__ import annotations

import base64
import http.server
import threading

import httpx
import pytest
import trimesh
import viser

from tests import test_studio as ts
from tests.browser import chromium_path, launch
from tests.waiting import wait_until

pytestmark = pytest.mark.slow  # (Chromium drives the servers: make test-fast leaves them out)

launched = ts.launched  # a studio and its API for this module
EVIL = "evil.example"

ATTACK = """async ({api, victim, stl}) => {
  const out = {};
  const send = async (what, url, init) => {
    try { const r = await fetch(url, init); out[what] = r.type === "opaque" ? "sent" : r.status; }
    catch (e) { out[what] = "blocked: " + e; }
  };
  const form = new FormData();
  form.append("mesh", new Blob([Uint8Array.from(atob(stl), c => c.charCodeAt(0))]), "intruder.stl");
  form.append("name", "intruder");
  await send("upload", api + "/api/v1/objects", {method: "POST", mode: "no-cors", body: form});
  await send("delete", api + "/api/v1/objects/" + victim, {method: "DELETE"});
  await send("plan", api + "/api/v1/plans", {method: "POST", headers: {"content-type": "application/json"},
                                             body: JSON.stringify({object: "book", mode: "direct"})});
  await send("plan_no_cors", api + "/api/v1/plans", {method: "POST", mode: "no-cors",
                                                     body: JSON.stringify({object: "book", mode: "direct"})});
  return out;
}"""
OPEN_WS = """([url, protocol]) => new Promise(done => {
  const ws = new WebSocket(url, [protocol]);
  ws.onopen = () => { ws.close(); done("open"); };
  ws.onerror = () => done("refused");
})"""


@pytest.fixture(scope="module")
def browser():
    """Chromium that resolves evil.example to 127.0.0.1, as a rebound DNS name would."""
    from playwright.sync_api import sync_playwright

    if chromium_path() is None:
        pytest.fail("Debian's chromium is missing: apt-get install -y chromium (make test does it)", pytrace=False)
    with sync_playwright() as pw:
        b = launch(pw, f"--host-resolver-rules=MAP {EVIL} 127.0.0.1", "--disable-features=LocalNetworkAccessChecks")
        yield b
        b.close()


@pytest.fixture(scope="module")
def other_site(tmp_path_factory):
    """Another origin: a plain http.server on another loopback port, serving an empty page."""
    root = tmp_path_factory.mktemp("site")
    (root / "index.html").write_text("<!doctype html><title>some other site</title><p>hello</p>")

    class Page(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *args):
            super().__init__(*args, directory=str(root))

        def log_message(self, *args):  # (quiet)
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


@pytest.fixture
def victim(launched):
    """An uploaded object the pages try to delete; the plans before the test (ids)."""
    api = f"{launched.api_url}/api/v1"
    stl = trimesh.creation.box([0.05, 0.05, 0.1]).export(file_type="stl")
    assert httpx.post(f"{api}/objects", files={"mesh": ("victim.stl", stl)}, data={"name": "victim"}).status_code == 201
    yield "victim"
    for name in ("victim", "intruder"):
        httpx.delete(f"{api}/objects/{name}")


def _stl() -> str:
    return base64.b64encode(trimesh.creation.box([0.04, 0.04, 0.04]).export(file_type="stl")).decode()


def _held(api: str) -> tuple[set[str], set[str]]:
    """(object names, plan ids) the server holds, read as a client (no Origin)."""
    return ({o["name"] for o in httpx.get(f"{api}/api/v1/objects").json()},
            {p["id"] for p in httpx.get(f"{api}/api/v1/plans").json()})


def _attack(page, api: str, victim: str) -> dict:
    return page.evaluate(ATTACK, {"api": api, "victim": victim, "stl": _stl()})


def test_a_page_of_another_origin_cannot_upload_delete_or_plan(launched, browser, other_site, victim):
    api = launched.api_url
    objects, plans = _held(api)
    page = browser.new_page()
    try:
        page.goto(f"{other_site}/")
        said = _attack(page, api, victim)
        assert said["upload"] == "sent" and said["plan_no_cors"] == "sent", said  # (what a no-cors fetch tells)
        assert _held(api) == (objects, plans), said  # nothing uploaded, nothing deleted, no plan queued
        assert "intruder" not in objects and victim in objects

        page.goto(f"{api}/")  # the same script on the API's own page does it all
        page.wait_for_function("() => document.body.dataset.loaded === '1'", timeout=90000)
        said = _attack(page, api, victim)
        assert (said["upload"], said["delete"], said["plan"]) == (201, 204, 202), said
        now_objects, now_plans = _held(api)
        assert "intruder" in now_objects and victim not in now_objects and len(now_plans - plans) == 1
    finally:
        page.close()


def test_a_page_of_a_rebound_dns_name_cannot_upload_delete_or_plan(launched, browser, victim):
    """A page of evil.example whose name now points at 127.0.0.1 talks to the API "same-origin"
    (its DELETE and JSON plan need no CORS): each request is refused for its Host."""
    port = launched.api_url.rsplit(":", 1)[1]
    rebound = f"http://{EVIL}:{port}"
    objects, plans = _held(launched.api_url)
    page = browser.new_page()
    try:
        page.route(f"{rebound}/attack.html", lambda route: route.fulfill(
            content_type="text/html", body="<!doctype html><title>evil</title><p>hello</p>"))
        page.goto(f"{rebound}/attack.html")
        said = _attack(page, rebound, victim)
        assert (said["delete"], said["plan"]) == (421, 421), said  # they reached the API, which refused them
        assert _held(launched.api_url) == (objects, plans), said
    finally:
        page.close()


def test_a_page_of_another_origin_or_a_rebound_name_cannot_open_the_studios_websocket(launched, browser, other_site):
    studio = launched.studio
    protocol = f"viser-v{viser.__version__}"
    ws_url = f"ws://127.0.0.1:{studio.port}"
    before = set(studio.sessions)
    page = browser.new_page()
    try:
        page.goto(f"{other_site}/")
        assert page.evaluate(OPEN_WS, [ws_url, protocol]) == "refused"
        rebound = f"http://{EVIL}:{studio.port}"
        page.route(f"{rebound}/attack.html", lambda route: route.fulfill(content_type="text/html", body="<p>hi</p>"))
        page.goto(f"{rebound}/attack.html")
        assert page.evaluate(OPEN_WS, [f"ws://{EVIL}:{studio.port}", protocol]) == "refused"
        assert set(studio.sessions) == before  # no session was opened for either page

        page.goto(studio.url)  # the studio's own page: its own client connects, and so does the script
        page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=60000)
        assert page.evaluate(OPEN_WS, [ws_url, protocol]) == "open"
        wait_until(lambda: set(studio.sessions) - before, what="the studio page's session")
    finally:
        page.close()


def test_a_browser_opens_the_printed_token_link_once_then_uses_the_pages_and_the_studio(tmp_path, browser):
    """A server with a token (as ``--host 0.0.0.0`` makes it): without it the pages and the studio
    say 401; after the API's printed link once, the landing page loads its lists and the studio
    connects in the same browser (the cookie is the host's, for both ports)."""
    from studio.api import Settings
    from studio.serving.launch import launch as launch_pair

    token = "a-browser-token-0123456789abcdef"
    running = launch_pair(Settings(data_dir=tmp_path, port=0, workers=1, token=token), studio_port=0)
    context = browser.new_context()
    try:
        page = context.new_page()
        assert page.goto(f"{running.api_url}/").status == 401
        assert page.goto(running.studio.url).status == 401
        before = set(running.studio.sessions)
        page.goto(f"{running.api_url}/?token={token}")
        page.wait_for_function("() => document.body.dataset.loaded === '1'", timeout=90000)
        assert page.url == f"{running.api_url}/" and page.locator("#objects tbody tr").count() >= 12
        page.goto(running.studio.url)
        page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=60000)
        wait_until(lambda: set(running.studio.sessions) - before, what="the studio's session")
        other = browser.new_page()  # another browser profile has no cookie
        assert other.goto(f"{running.api_url}/").status == 401
        other.close()
    finally:
        context.close()
        running.stop()
