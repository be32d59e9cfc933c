"""The hstudio CLI, run in-process the way a user runs it."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from studio.cli import app

runner = CliRunner()


def test_grasps_prints_table_and_funnel_and_writes_json(tmp_path):
    out = tmp_path / "book.json"
    r = runner.invoke(app, ["grasps", "book", "--top", "5", "--json", str(out)])
    assert r.exit_code == 0, r.output
    assert "funnel" in r.output and "pad contact" in r.output
    doc = json.loads(out.read_text())
    assert doc["object"] == "book" and doc["candidates"] == len(doc["grasps"]) > 0
    g = doc["grasps"][0]
    assert set(g["scores"]) == {"shape", "collision", "functionality", "safety", "manners", "total"}
    assert len(g["T_object_tcp"]) == 4 and len(g["contacts_object"]) == 2
    assert [s["name"] for s in doc["funnel"]][0] == "facets"


def test_bad_object_name_exits_2_with_valid_names():
    r = runner.invoke(app, ["grasps", "teapot"])
    assert r.exit_code == 2
    assert "unknown object 'teapot'" in r.output and "mug" in r.output


def test_infeasible_object_says_why(tmp_path):
    # a bar that is all handle: every robot grasp would touch the receiver part
    import trimesh

    from tests.conftest import write_object

    path = write_object(tmp_path / "bar", trimesh.creation.box([0.2, 0.03, 0.03]), name="bar",
                        parts=[{"name": "grip", "role": "receiver", "center": [0, 0, 0], "size": [0.21, 0.04, 0.04]}])
    r = runner.invoke(app, ["grasps", str(path)])
    assert r.exit_code == 0, r.output
    assert "no GC5-feasible grasp" in r.output and "receiver part 'grip'" in r.output
