"""One request, one world: ``PlanRequest`` and ``build_world`` behind every entry point. The CLI's
``--at``, a job's pose and person, a batch task's placement and the library call give the same plan
bytes for the same request; a plan document records its request, and the referee's replay rebuilds
the same world from what the document pins."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from studio.cli import app, join_at
from studio.errors import StudioError, UnknownNameError
from studio.planner import plan_handover, plan_world
from studio.planner.plan_json import load_plan, plan_json
from studio.planner.replay import plan_request_of, plan_scene
from studio.world.builder import build_world, planner_config
from studio.world.request import PlanRequest


def _bytes(plan) -> dict:
    doc = json.loads(plan_json(plan, include_timing=False))
    doc.pop("request")
    return doc


@pytest.fixture(scope="module")
def hammer_T():
    w = build_world(PlanRequest("hammer"))
    T = np.array(w.T_world_object)
    T[:2, 3] += (0.03, -0.04)
    return T


def test_a_request_refuses_what_it_cannot_mean():
    with pytest.raises(StudioError, match="unknown mode 'telepathy'; valid: auto, direct, h2g2"):
        PlanRequest("mug", mode="telepathy")
    with pytest.raises(StudioError, match="two or three numbers"):
        PlanRequest("mug", at=(0.4,))
    with pytest.raises(StudioError, match="not both"):
        PlanRequest("mug", at=(0.4, 0.1), T_world_object=tuple(map(tuple, np.eye(4))))
    with pytest.raises(StudioError, match="finite"):
        PlanRequest("mug", human_xy=(float("nan"), 0.0))
    with pytest.raises(StudioError, match="unknown plan request keys colour"):
        PlanRequest.from_dict({"object": "mug", "colour": "red"})


def test_a_request_goes_to_plain_data_and_back():
    r = PlanRequest("hammer", robot="baxter", mode="h2g2", seed=3, at=(0.5, 0.05, 30.0), human_xy=(0.9, -0.1),
                    human_facing_deg=170.0, zones=({"name": "z", "shape": "sphere", "center": [0, 0, 0.05],
                                                    "radius": 0.04, "rpy": [0, 0, 0]},),
                    config={"motion": {"rrt_iters": 50}})
    assert PlanRequest.from_dict(json.loads(json.dumps(r.to_dict()))) == r


def test_config_overrides_apply_and_an_unknown_section_is_named():
    base = planner_config(PlanRequest("mug"))
    cfg = planner_config(PlanRequest("mug", config={"grasps": {"max_sites": 17}}))
    assert cfg.grasps.max_sites == 17 and base.grasps.max_sites != 17 and cfg.gc5 == base.gc5
    with pytest.raises(StudioError, match="max_sites"):
        planner_config(PlanRequest("mug", config={"grasps": {"max_sites": -1}}))
    with pytest.raises(UnknownNameError, match="planner config section"):
        planner_config(PlanRequest("mug", config={"warp_drive": {"on": True}}))


def test_the_cli_at_and_the_request_plan_the_same_bytes(tmp_path):
    out = tmp_path / "p.json"
    r = CliRunner().invoke(app, join_at(["plan", "spatula", "--at", "0.45", "-0.05", "90", "-o", str(out)]))
    assert out.is_file(), r.output
    doc = json.loads(out.read_text())
    assert doc["request"]["at"] == [0.45, -0.05, 90.0] and doc["request"]["object"] == "spatula"
    doc.pop("request")
    assert doc == _bytes(plan_world(build_world(PlanRequest("spatula", at=(0.45, -0.05, 90.0)))))


def test_a_job_a_batch_task_and_a_request_with_a_pose_plan_the_same_bytes(tmp_path, hammer_T):
    from studio.batch.tasks import Task
    from studio.serving.jobs import plan_request
    from studio.serving.store import DataStore

    job = plan_request(DataStore(tmp_path / "data"), {"object": "hammer", "T_world_object": hammer_T.tolist()})
    task = Task("hammer", placement=tuple(map(tuple, hammer_T.tolist())))
    by_task = plan_world(build_world(task.request()))
    direct = plan_world(build_world(PlanRequest("hammer", T_world_object=tuple(map(tuple, hammer_T.tolist())))))
    assert _bytes(job) == _bytes(by_task) == _bytes(direct)
    assert np.allclose(job.T_world_object_initial, hammer_T)


def test_the_person_moved_by_a_job_is_where_the_world_puts_them(tmp_path):
    from studio.serving.jobs import plan_request
    from studio.serving.store import DataStore

    plan = plan_request(DataStore(tmp_path / "data"), {"object": "mug", "human": {"xy": [0.9, 0.1], "facing_deg": 185.0}})
    world = build_world(PlanRequest("mug", human_xy=(0.9, 0.1), human_facing_deg=185.0))
    assert np.allclose(plan.T_world_human[:2, 3], [0.9, 0.1])
    assert np.allclose(world.scene.human.position[:2], [0.9, 0.1])
    assert np.allclose(world.scene.human.facing[:2], [np.cos(np.radians(185)), np.sin(np.radians(185))])


def test_the_library_call_is_the_request_and_records_it():
    p = plan_handover("book", mode="direct", seed=2)
    assert p.request == PlanRequest("book", mode="direct", seed=2)
    doc = load_plan(plan_json(p))
    assert doc.request is not None and doc.request.object == "book" and doc.request.seed == 2


def test_a_library_object_sharing_a_scene_objects_name_is_planned_beside_it():
    """The default scene holds a mug; the library's mug asked for by file is planned as mug_planned."""
    from studio.objects.model import load_object

    w = build_world(PlanRequest("mug"), model=load_object("mug"))
    assert w.object_name == "mug_planned" and {"mug", "mug_planned"} <= {o.name for o in w.scene.objects}


def test_the_replay_rebuilds_the_world_the_plan_was_made_in(hammer_T):
    p = plan_world(build_world(PlanRequest("hammer", T_world_object=tuple(map(tuple, hammer_T.tolist())),
                                           human_xy=(0.95, 0.05), human_facing_deg=175.0)))
    doc = load_plan(plan_json(p))
    req = plan_request_of(doc)
    assert req.object == "hammer" and req.scene == "default" and req.robot == p.robot_name
    sc, model, why, model_why = plan_scene(doc)
    assert why == "" and model_why == "" and model.name == "hammer"
    assert np.allclose(sc.object("hammer").T_world_object, hammer_T, atol=1e-8)
    assert np.allclose(sc.human.position[:2], [0.95, 0.05], atol=1e-8)


def test_the_replay_never_opens_a_scene_a_plan_names_by_path(tmp_path):
    p = plan_handover("mug", mode="direct")
    doc = json.loads(plan_json(p))
    doc["scene"]["name"] = str(tmp_path / "evil.yaml")
    sc, _, why, _ = plan_scene(load_plan(json.dumps(doc)))
    assert sc is None and "cannot be loaded" in why and "evil" in why
