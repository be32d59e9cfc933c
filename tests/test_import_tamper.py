"""The tamper corpus: two real plans made here by the planner (the mug's direct plan, the knife's H2G2
plan) and hundreds of tampered variants of them — every kind of number field set to NaN, infinity,
±1e308, a huge integer or a huge numeric string; required fields deleted; types swapped; poses
skewed, singular, reflected, far away; hashes blanked or malformed; names relabelled; statuses and
other vocabulary invented; the object moved from its grasps, grasps wider than the gripper. Each is
posted to a real API server's ``POST /plans/import`` on loopback: the untouched plans are stored
(201), every tampered one is a 422 problem+json whose detail names the field or the check, never a
500. ``hstudio validate`` on the same files exits non-zero with the reason on one line and no
traceback. And a pose 5e-5 off rigid is refused when a plan is submitted (422), while one within the
tolerance is planned to the end."""

from __future__ import annotations

import copy
import json
import math
import re
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from typer.testing import CliRunner

from studio.cli import app as cli
from studio.geometry import RIGID_TOL
from studio.planner.plan_json import plan_json
from tests.loopback import api_server
from tests.waiting import wait_job

pytestmark = pytest.mark.slow  # (a real uvicorn server and a plan job)

API = "/api/v1"
HUGE = ("nan", "inf", "-inf", "1e308", "-1e308", "int", "text")  # what every kind of number field is set to


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with api_server(tmp_path_factory.mktemp("srv")) as base:
        yield base


@pytest.fixture(scope="module")
def raws(mug_plan, knife_plan) -> dict[str, dict]:
    assert mug_plan.ok and knife_plan.ok, (mug_plan.reason, knife_plan.reason)
    return {"mug": json.loads(plan_json(mug_plan, include_timing=False)),
            "knife": json.loads(plan_json(knife_plan, include_timing=False))}


# ---- the corpus -------------------------------------------------------------------------------------
Tamper = tuple[str, str, Callable[[dict], None], str]  # (label, plan, tamper(raw), a word the refusal must hold)


def _at(raw: dict, path: tuple) -> tuple[object, object]:
    """(container, key) of ``path`` in ``raw``."""
    for k in path[:-1]:
        raw = raw[k]
    return raw, path[-1]


def _set(path: tuple, value) -> Callable[[dict], None]:
    def tamper(raw: dict) -> None:
        box, k = _at(raw, path)
        box[k] = value
    return tamper


def _delete(path: tuple) -> Callable[[dict], None]:
    def tamper(raw: dict) -> None:
        box, k = _at(raw, path)
        del box[k]
    return tamper


def _number_kinds(x, path: tuple = ()) -> Iterator[tuple]:
    """The path of the first number of every kind of number field (list indices folded): one
    per field of the schema that holds numbers, as the plan fills it."""
    seen: set[tuple] = set()

    def walk(x, path):
        if isinstance(x, dict):
            for k, v in x.items():
                yield from walk(v, (*path, k))
        elif isinstance(x, list):
            for i, v in enumerate(x):
                yield from walk(v, (*path, i))
        elif isinstance(x, (int, float)) and not isinstance(x, bool):
            kind = tuple("*" if isinstance(p, int) else p for p in path)
            if kind not in seen:
                seen.add(kind)
                yield path
    yield from walk(x, path)


def _field(path: tuple) -> str:
    """The last named field of a path (what a refusal must name)."""
    return next(str(p) for p in reversed(path) if isinstance(p, str))


def _bad_number(kind: str):
    return {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "1e308": 1e308, "-1e308": -1e308,
            "int": 10 ** 400, "text": "9" * 5000}[kind]


def _pose(path: tuple, how: str) -> Callable[[dict], None]:
    def tamper(raw: dict) -> None:
        box, k = _at(raw, path)
        T = np.asarray(box[k], float)
        if how == "skew":  # a shear 5e-5 off orthonormal
            T[:3, :3] = T[:3, :3] @ np.array([[1, 5e-5, 0], [0, 1, 0], [0, 0, 1]])
        elif how == "singular":
            T[:3, :3] = 0.0
        elif how == "reflected":
            T[:3, 0] *= -1
        elif how == "far":
            T[:3, 3] += 1e3
        elif how == "last row":
            T[3] = [0, 0, 1, 1]
        box[k] = T.tolist()
    return tamper


def _move(path: tuple, dx: float) -> Callable[[dict], None]:
    def tamper(raw: dict) -> None:
        box, k = _at(raw, path)
        box[k][0][3] += dx
    return tamper


def _both(*tampers: Callable[[dict], None]) -> Callable[[dict], None]:
    def tamper(raw: dict) -> None:
        for t in tampers:
            t(raw)
    return tamper


def corpus(raws: dict[str, dict]) -> list[Tamper]:
    out: list[Tamper] = []
    for plan, raw in raws.items():
        for path in _number_kinds(raw):
            for kind in HUGE:
                out.append((f"{'.'.join(map(str, path))} = {kind}", plan, _set(path, _bad_number(kind)), _field(path)))
    mug = [
        # fields deleted (each required, or required by the document's schema version)
        *[(f"no {'.'.join(map(str, p))}", _delete(p), _field(p)) for p in (
            ("status",), ("reason",), ("mode",), ("seed",), ("object",), ("robot",), ("human",), ("grasps",),
            ("segments",), ("funnel",), ("timing",), ("versions",), ("scene",), ("request",),
            ("object", "name"), ("object", "T_world_object_initial"), ("robot", "arms"), ("robot", "T_world_base"),
            ("human", "hand_position"), ("grasps", 0, "T_object_tcp"), ("grasps", 0, "width"),
            ("segments", 0, "q"), ("segments", 3, "gripper"), ("funnel", 0, "entered"))],
        *[(f"no {'.'.join(map(str, p))}", _delete(p), w) for p, w in (
            (("object", "sha256"), "object.sha256"), (("robot", "sha256"), "robot.sha256"),
            (("robot", "grippers"), "robot.grippers"), (("schema_version",), "schema_version"))],
        # types swapped
        ("width as text", _set(("grasps", 0, "width"), "0.08"), "width"),
        ("seed as text", _set(("seed",), "0"), "seed"),
        ("status as a number", _set(("status",), 1), "status"),
        ("width as true", _set(("grasps", 0, "width"), True), "width"),
        ("grasps as an object", _set(("grasps",), {"0": {}}), "grasps"),
        ("robot as a list", _set(("robot",), ["humanoid"]), "robot"),
        ("a pose as text", _set(("human", "T_world_human"), "eye(4)"), "T_world_human"),
        ("a pose 3x3", _set(("robot", "T_world_base"), np.eye(3).tolist()), "T_world_base"),
        ("a ragged q", _set(("segments", 0, "q", 0), [0.0]), "q"),
        ("an unknown key", _set(("pwned",), 1), "pwned"),
        ("an unknown grasp key", _set(("grasps", 0, "pwned"), 1), "pwned"),
        ("a huge name", _set(("object", "name"), "m" * 100_000), "name"),
        ("a huge reason", _set(("reason",), "r" * 100_000), "reason"),
        # poses skewed, singular, reflected, far, with a wrong last row
        *[(f"{'.'.join(map(str, p))} {how}", _pose(p, how), _field(p)) for p, how in (
            (("robot", "T_world_base"), "skew"), (("robot", "T_world_base"), "singular"),
            (("robot", "T_world_base"), "reflected"), (("object", "T_world_object_initial"), "skew"),
            (("object", "T_world_object_initial"), "far"), (("human", "T_world_human"), "singular"),
            (("human", "T_world_human"), "far"), (("grasps", 0, "T_object_tcp"), "skew"),
            (("grasps", 0, "T_object_tcp"), "reflected"), (("segments", 0, "T_world_tcp", 3), "skew"),
            (("segments", 5, "T_world_tcp", 0), "last row"), (("T_world_object_handover",), "singular"))],
        ("request pose skewed", _set(("request", "T_world_object"),
                                     (np.eye(4) + np.diag([5e-5, 0, 0, 0])).tolist()), "T_world_object"),
        # hashes blanked or malformed
        ("robot sha256 blank", _set(("robot", "sha256"), ""), "robot.sha256"),
        ("object sha256 blank", _set(("object", "sha256"), ""), "object.sha256"),
        ("scene sha256 blank", _set(("scene", "sha256"), ""), "scene.sha256"),
        ("gripper sha256 blank", _set(("robot", "grippers", "left", "sha256"), ""), "robot.grippers.left"),
        ("robot sha256 short", _set(("robot", "sha256"), "ab" * 31 + "a"), "sha256"),
        ("object sha256 not hex", _set(("object", "sha256"), "z" * 64), "sha256"),
        ("scene sha256 upper case", _set(("scene", "sha256"), "A" * 64), "sha256"),
        # names relabelled
        ("a mug plan relabelled as a cup", _set(("object", "name"), "cup"), "object"),
        ("another robot", _set(("robot", "name"), "panda"), "robot"),
        ("an unknown robot", _set(("robot", "name"), "r2d2"), "robot"),
        ("an unknown scene", _set(("scene", "name"), "moon"), "scene"),
        ("an unknown object", _set(("object", "name"), "teapot"), "object"),
        ("a grasp by an unknown arm", _set(("grasps", 0, "arm"), "pwned"), "grasps"),
        ("a segment of an unknown arm", _set(("segments", 1, "arm"), "pwned"), "segment"),
        ("a joint renamed", _set(("robot", "arms", "left", 0), "pwned"), "arms"),
        ("another gripper", _set(("robot", "grippers", "left", "name"), "parallel_panda"), "robot.grippers.left"),
        # statuses and other vocabulary invented
        ("status pwned", _set(("status",), "pwned"), "status"),
        ("mode telepathy", _set(("mode",), "telepathy"), "mode"),
        ("a grasp role", _set(("grasps", 0, "role"), "thief"), "role"),
        ("a segment kind", _set(("segments", 0, "kind"), "teleport"), "kind"),
        ("a path planner", _set(("segments", 0, "planner"), "magic"), "planner"),
        ("a request mode", _set(("request", "mode"), "pwned"), "mode"),
        ("a failure kind", _set(("failures",), [{"kind": "pwned", "stage": "s", "arm": "", "detail": "d",
                                                 "message": "m"}]), "kind"),
        ("a zone shape", _set(("request", "zones"), [{"name": "z", "shape": "cube", "center": [0, 0, 0]}]), "shape"),
        ("a config section", _set(("request", "config"), {"pwned": {"x": 1}}), "config"),
        ("a config value", _set(("request", "config"), {"motion": {"fk_tol": -1.0}}), "fk_tol"),
        ("the direct plan's grasp as H2G2's", _set(("grasps", 0, "role"), "pick"), "grasps"),
        # physically wrong
        ("the object 1 m from its grasps", _move(("object", "T_world_object_initial"), 1.0), "T_world_object_initial"),
        ("the object 1 cm from its grasps", _move(("object", "T_world_object_initial"), 0.01), "T_world_object_initial"),
        ("presented elsewhere", _move(("T_world_object_handover",), 0.05), "T_world_object_handover"),
        ("a grasp of 1000 m", _set(("grasps", 0, "width"), 1000.0), "width"),
        ("a grasp beyond the stroke", _both(_set(("grasps", 0, "width"), 0.2),
                                             _set(("segments", 3, "gripper", 5), 0.2)), "stroke"),
        ("a grip closing elsewhere", _set(("segments", 3, "gripper", 5), 0.05), "width"),
        ("a gripper opening 0.5 m", _set(("segments", 0, "gripper", 0), 0.5), "stroke"),
        ("a person 1e308 away", _set(("human", "T_world_human", 0, 3), 1e308), "T_world_human"),
        ("a hand at 1e308", _set(("human", "hand_position", 0), 1e308), "hand_position"),
    ]
    knife = [
        ("the mid-air pose moved", _move(("T_world_object_midair",), 0.02), "T_world_object_midair"),
        ("no mid-air pose", _set(("T_world_object_midair",), None), "T_world_object_midair"),
        ("hand 2's grasp as hand 1's", _set(("grasps", 1, "role"), "pick"), "grasps"),
        ("both grasps one arm", _set(("grasps", 1, "arm"), "right"), "grasps"),
        ("a release of 1e308", _set(("segments", 10, "gripper", 0), 1e308), "gripper"),
        ("the hand-2 grasp skewed", _pose(("grasps", 1, "T_object_tcp"), "skew"), "T_object_tcp"),
    ]
    out += [(label, "mug", t, w) for label, t, w in mug] + [(label, "knife", t, w) for label, t, w in knife]
    return out


def _tampered(raws: dict, tamper: Tamper) -> str:
    label, plan, f, _ = tamper
    raw = copy.deepcopy(raws[plan])
    f(raw)
    assert raw != raws[plan], label
    return json.dumps(raw)  # (NaN and Infinity as JavaScript writes them: what a careless client sends)


# ---- the tests ----------------------------------------------------------------------------------
def test_the_corpus_is_large_and_covers_every_kind_of_number(raws):
    c = corpus(raws)
    assert len(c) >= 50 and len({t[0] + t[1] for t in c}) == len(c)
    kinds = {tuple("*" if isinstance(p, int) else p for p in path) for path in _number_kinds(raws["knife"])}
    assert {("grasps", "*", "width"), ("segments", "*", "T_world_tcp", "*", "*", "*"), ("seed",),
            ("human", "hand_position", "*"), ("T_world_object_midair", "*", "*")} <= kinds


def test_import_refuses_every_tampered_plan_with_a_422_naming_it(server, raws):
    with httpx.Client(base_url=f"{server}{API}", timeout=120) as c:
        for plan, raw in raws.items():
            r = c.post("/plans/import", content=json.dumps(raw), headers={"content-type": "application/json"})
            assert r.status_code == 201, (plan, r.text)
            assert c.get(f"/plans/{r.json()['id']}").json()["status"] == "ok"
        wrong = []
        for t in corpus(raws):
            r = c.post("/plans/import", content=_tampered(raws, t), headers={"content-type": "application/json"})
            body = r.json() if r.headers.get("content-type", "").startswith("application/problem+json") else {}
            if r.status_code != 422 or body.get("status") != 422 or t[3].lower() not in body.get("detail", "").lower():
                wrong.append((t[0], t[1], r.status_code, r.text[:300]))
        assert not wrong, f"{len(wrong)} of {len(corpus(raws))}: {wrong[:5]}"
        assert len(c.get("/plans").json()) == len(raws)  # nothing tampered was stored


def test_validate_refuses_every_tampered_plan_on_one_line(tmp_path, raws):
    runner, wrong = CliRunner(), []
    for plan, raw in raws.items():
        (tmp_path / f"{plan}.json").write_text(json.dumps(raw))
        r = runner.invoke(cli, ["validate", str(tmp_path / f"{plan}.json")])
        assert r.exit_code == 0, r.output
    for i, t in enumerate(corpus(raws)):
        path = tmp_path / f"tampered-{i}.json"
        path.write_text(_tampered(raws, t))
        r = runner.invoke(cli, ["validate", str(path)])
        reasons = [line for line in r.output.splitlines() if re.match(r"^(error: |  - )", line)]
        if (r.exit_code not in (1, 2) or (r.exception is not None and not isinstance(r.exception, SystemExit))
                or "Traceback" in r.output or not any(t[3].lower() in line.lower() for line in reasons)):
            wrong.append((t[0], t[1], r.exit_code, repr(r.exception), r.output[-300:]))
    assert not wrong, f"{len(wrong)}: {wrong[:5]}"


def test_hstudio_validate_as_a_process_says_why_on_one_line(tmp_path, raws):
    path = tmp_path / "relabelled.json"
    path.write_text(_tampered(raws, ("relabelled", "mug", _set(("object", "name"), "cup"), "object")))
    r = subprocess.run([sys.executable, "-m", "studio.cli", "validate", str(path)], capture_output=True, text=True,
                       timeout=300, cwd=Path(__file__).parents[1])
    assert r.returncode == 1 and "Traceback" not in r.stderr + r.stdout, r.stderr
    assert any(line.startswith("  - object content") and "'cup'" in line for line in r.stdout.splitlines()), r.stdout


def _skewed(T: np.ndarray, shear: float) -> list:
    S = np.asarray(T, float).copy()
    S[:3, :3] = S[:3, :3] @ np.array([[1, shear, 0], [0, 1, 0], [0, 0, 1]])
    return S.tolist()


def test_a_skewed_pose_is_refused_at_submission_and_one_within_tolerance_is_planned(server):
    from studio.objects.model import load_object
    from studio.world.placement import default_pose
    from studio.world.scene import load_scene

    T = default_pose(load_scene("default"), load_object("mug"))
    with httpx.Client(base_url=f"{server}{API}", timeout=60) as c:
        r = c.post("/plans", json={"object": "mug", "mode": "direct", "T_world_object": _skewed(T, 5e-5)})
        assert r.status_code == 422 and r.headers["content-type"].startswith("application/problem+json"), r.text
        assert "T_world_object" in r.json()["detail"] and f"{RIGID_TOL:g}" in r.json()["detail"]
        r = c.post("/plans", json={"object": "mug", "mode": "direct", "T_world_object": _skewed(T, RIGID_TOL / 4)})
        assert r.status_code == 202, r.text
        job = wait_job(c, f"/plans/{r.json()['id']}", timeout=300)
    assert job["state"] == "done" and job["status"] == "ok", job
