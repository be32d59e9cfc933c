"""Hypothesis against the API with the names that exist (schemathesis's random names only ever
reach the 404s): real objects, robots, scenes and grippers, near-misses of them ('mug\\n', '../mug',
300 characters), and numbers from the edges (0, ±1e308, 5e-324, NaN, infinity) in every numeric
field. Nothing may answer 500; every refusal is problem+json that says why; a plan accepted at
submit (202) must not fail inside its job (bad numbers are refused at the edge)."""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import quote

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from studio.api import Settings, create_app
from studio.objects.model import list_objects
from studio.robots import robot_names
from studio.world.scene import scene_names
from tests.waiting import wait_job

pytestmark = pytest.mark.slow  # (hypothesis fuzzers, plan jobs among them: make test-fast leaves them out)

API = "/api/v1"
REPO = str(Path(__file__).resolve().parents[1])
OBJECTS = ["mug", "hammer", "book", "kitchen_knife"]  # real, and quick to plan
assert set(OBJECTS) <= set(list_objects())
ROBOTS, SCENES = robot_names(), scene_names()
GRIPPERS = ["parallel_85", "parallel_140"]

EDGE = st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, 1e-320, float("nan"), float("inf"), -float("inf"),
                        1e6, -1e6, 20.0, 20.000001, 10**20])


def _mostly(good, bad, share: int = 6):
    """``good`` share/(share+1) of the time (so that requests get past the checks), else ``bad``."""
    return st.integers(0, share).flatmap(lambda k: good if k else bad)


def _num(lo: float, hi: float):
    """Mostly a sane number in [lo, hi], else one from the edges."""
    return _mostly(st.floats(lo, hi, allow_nan=False), EDGE, 8)


def _near(names):
    """Mostly a real name, else a near miss of one."""
    real = st.sampled_from(list(names))
    return _mostly(real, st.one_of(real.map(lambda n: n + "\n"), real.map(lambda n: "../" + n),
                                   real.map(lambda n: n.upper()), real.map(lambda n: n + ".yaml"),
                                   st.just("x" * 300), st.just(""), st.text(max_size=12)), 3)


def _vec(n, lo=-0.2, hi=0.2):
    return st.lists(_num(lo, hi), min_size=n, max_size=n)


ZONE = st.fixed_dictionaries({"name": st.sampled_from(["grip", "rim", "z"]), "center": _vec(3)},
                             optional={"shape": st.sampled_from(["box", "box", "sphere", "cone"]),
                                       "size": _vec(3, 0.005, 0.2), "radius": _num(0.005, 0.1),
                                       "rpy": _vec(3, -3.2, 3.2)})
WEIGHTS = _mostly(st.fixed_dictionaries({}, optional={k: _num(0.0, 3.0) for k in (
                        "shape", "collision", "functionality", "safety", "manners")}),
                   st.just({k: 0.0 for k in ("shape", "collision", "functionality", "safety", "manners")}), 3)


def _wild(zones) -> bool:
    """A zone no object frame can hold: a centre beyond 10 m, a size beyond 10 m or under 0.1 mm, an
    angle beyond 7 rad, anything not finite — to be refused at the edge, not planned with."""
    def bad(x, lo, hi):
        return not (isinstance(x, (int, float)) and lo <= x <= hi)  # (NaN fails both)
    return any(any(bad(c, -10, 10) for c in z["center"]) or any(bad(c, 1e-4, 10) for c in z.get("size", ()))
               or ("radius" in z and bad(z["radius"], 1e-4, 10)) or any(bad(a, -7, 7) for a in z.get("rpy", ()))
               for z in zones)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("hypo"), workers=2, queue_size=64, job_timeout=120))
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


def _post(client, path, body):
    text = json.dumps(body, allow_nan=True)  # NaN and Infinity as a careless client sends them
    return client.post(f"{API}{path}", content=text, headers={"Content-Type": "application/json"})


def _refusal_says_why(r):
    assert r.status_code < 500, (r.status_code, r.text[:500])
    if r.status_code >= 400:
        assert r.headers["content-type"].startswith("application/problem+json"), r.headers
        assert r.json()["detail"], r.text


def _settings(n: int):
    return settings(max_examples=n, derandomize=True, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck))


@_settings(60)
@given(name=_near(OBJECTS + ROBOTS + SCENES), kind=st.sampled_from(["objects", "robots", "scenes", "objects/zones"]))
def test_every_name_lookup_is_found_or_a_404(client, name, kind):
    q = quote(name, safe="")
    path = f"/objects/{q}/zones" if kind == "objects/zones" else f"/{kind}/{q}"
    r = client.get(f"{API}{path}")
    _refusal_says_why(r)
    for folder in (REPO, str(client.app.state.settings.data_dir.resolve())):  # no server paths
        assert folder not in r.text, r.text[:300]
    doc = r.json() if r.status_code == 200 else None
    if isinstance(doc, dict):  # (a name that routes elsewhere, '' → the listing, is not a lookup)
        assert doc.get("object", doc.get("name")) == name and name in (list_objects() + ROBOTS + SCENES)


@_settings(40)
@given(body=st.fixed_dictionaries({"object": _near(OBJECTS)}, optional={
    "gripper": _near(GRIPPERS), "weights": WEIGHTS, "mid_air": st.booleans(), "top": st.one_of(st.integers(-5, 10**6), EDGE),
    "include_infeasible": st.booleans(), "human_zones": st.lists(ZONE, max_size=3)}))
def test_grasp_requests_with_real_names_never_500(client, body):
    r = _post(client, "/grasps", body)
    _refusal_says_why(r)
    if _wild(body.get("human_zones") or []):
        assert r.status_code == 422, body


@_settings(40)
@given(name=_near(OBJECTS), zones=st.lists(ZONE, max_size=4))
def test_zone_updates_with_real_names_never_500(client, name, zones):
    r = client.put(f"{API}/objects/{quote(name, safe='')}/zones", content=json.dumps({"zones": zones}, allow_nan=True),
                   headers={"Content-Type": "application/json"})
    _refusal_says_why(r)
    if _wild(zones):
        assert r.status_code in (404, 422), zones
    if r.status_code == 200:
        assert client.get(f"{API}/objects/{name}/zones").json()["zones"] == r.json()["zones"]


ROTATIONS = st.sampled_from([[[1, 0, 0], [0, 1, 0], [0, 0, 1]]] * 3 + [[[0, -1, 0], [1, 0, 0], [0, 0, 1]],
                             [[1, 0, 0], [0, 1, 0], [0, 0, 2]]])


@st.composite
def _pose(draw):
    R = draw(ROTATIONS)
    t = draw(st.one_of(st.sampled_from([[0.55, 0.05, 0.78], [0.5, -0.1, 0.76]]), _vec(3, -1.0, 1.0)))
    return [[*R[0], t[0]], [*R[1], t[1]], [*R[2], t[2]], draw(st.sampled_from([[0, 0, 0, 1]] * 4 + [[0, 0, 0, 2]]))]


@_settings(25)
@given(body=st.fixed_dictionaries({"object": _near(OBJECTS)}, optional={
    "robot": _near(ROBOTS), "scene": _near(SCENES), "mode": st.sampled_from(["direct", "auto", "h2g2", "fast"]),
    "seed": st.one_of(st.integers(0, 100), st.integers(-3, 2**40), EDGE), "human_zones": st.lists(ZONE, max_size=2),
    "T_world_object": _pose(), "human": st.fixed_dictionaries({}, optional={"xy": _vec(2, 0.5, 1.5),
                                                                          "facing_deg": _num(-180, 180)})}))
def test_plan_requests_are_refused_at_submit_or_planned(client, body):
    """A 202 is a promise: the job ends done (a plan, maybe a failed one with its reason), never
    'error' from a number that should have been refused at submit."""
    r = _post(client, "/plans", body)
    _refusal_says_why(r)
    if _wild(body.get("human_zones") or []):
        assert r.status_code in (404, 422), body
    if r.status_code != 202:
        return
    rec = wait_job(client, f"{API}/plans/{r.json()['id']}", timeout=150)
    assert rec["state"] == "done", (body, rec.get("error"))
