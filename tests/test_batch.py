"""Batch planning (``hstudio batch``): the task list of a folder, a manifest or names; a task that
raises is a row with its error and the batch goes on; a batch killed mid-run loses no finished
task and corrupts nothing, and its rerun plans only what was left; Ray plans the same documents as
the local pool; the report renders in Chromium and sorts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import trimesh

from studio.batch.executors import ray_available, run_batch
from studio.batch.tasks import Output, Task, tasks_from
from studio.planner.plan_json import PlanDoc
from tests.waiting import wait_until

ROOT = Path(__file__).resolve().parents[1]


def _box_object(folder: Path, name: str, extents=(0.05, 0.06, 0.12)) -> Path:
    d = folder / name
    d.mkdir(parents=True)
    trimesh.creation.box(extents).export(d / "mesh.stl")
    (d / "object.yaml").write_text(f"name: {name}\nmesh: mesh.stl\nunits: m\n")
    return d / "object.yaml"


def test_tasks_of_a_folder_a_manifest_and_names(tmp_path):
    _box_object(tmp_path / "set", "tall_block")
    _box_object(tmp_path / "set", "flat_block", (0.12, 0.08, 0.03))
    tasks = tasks_from(tmp_path / "set", robots=("humanoid", "baxter"), modes=("auto", "h2g2"), seeds=(0, 1))
    assert len(tasks) == 2 * 2 * 2 * 2 and len({t.id for t in tasks}) == 16
    assert {t.cls for t in tasks} == {"block"} and all(Path(t.object).is_absolute() for t in tasks)
    again = tasks_from(tmp_path / "set", robots=("humanoid", "baxter"), modes=("auto", "h2g2"), seeds=(0, 1))
    assert [t.id for t in again] == [t.id for t in tasks]  # stable ids: what a rerun skips by
    (tmp_path / "m.yaml").write_text("tasks:\n  - {object: mug, robot: baxter, mode: direct, seed: 3}\n"
                                     "  - {object: set/tall_block/object.yaml, class: box}\n  - {object: book}\n")
    m = tasks_from(tmp_path / "m.yaml", robots=("humanoid",), modes=("auto", "h2g2"))
    assert [(Path(t.object).name, t.robot, t.mode, t.seed) for t in m] == [
        ("mug", "baxter", "direct", 3), ("object.yaml", "humanoid", "auto", 0), ("object.yaml", "humanoid", "h2g2", 0),
        ("book", "humanoid", "auto", 0), ("book", "humanoid", "h2g2", 0)]
    assert m[1].cls == "box" and Path(m[1].object) == (tmp_path / "set/tall_block/object.yaml").resolve()
    (tmp_path / "m.csv").write_text("object,robot,seed\nmug,humanoid,2\nhammer,,\n")
    c = tasks_from(tmp_path / "m.csv", robots=("panda",))
    assert [(t.object, t.robot, t.seed) for t in c] == [("mug", "humanoid", 2), ("hammer", "panda", 0)]
    assert [t.object for t in tasks_from("mug, book")] == ["mug", "book"]
    with pytest.raises(Exception, match="unknown mode 'fast'"):
        tasks_from("mug", modes=("fast",))
    with pytest.raises(Exception, match="no such folder or file"):
        tasks_from(tmp_path / "typo_scans")


@pytest.mark.slow
def test_a_task_that_raises_is_recorded_and_the_batch_goes_on(tmp_path):
    bad = tmp_path / "broken" / "object.yaml"
    bad.parent.mkdir()
    bad.write_text("name: broken\nmesh: missing.stl\n")
    tasks = [Task("mug", mode="direct"), Task(str(bad)), Task("book", robot="no_such_robot"), Task("book", mode="direct")]
    summary = run_batch(tasks, tmp_path / "out", executor="serial")
    assert summary["ran"] == 4 and summary["skipped"] == 0
    rows = {r["id"]: r for r in map(json.loads, (tmp_path / "out/index.jsonl").read_text().splitlines())}
    assert rows[tasks[0].id]["status"] == "ok" and rows[tasks[3].id]["status"] == "ok"
    assert rows[tasks[1].id]["status"] == "error" and "missing.stl" in rows[tasks[1].id]["reason"]
    assert rows[tasks[2].id]["status"] == "error" and "no_such_robot" in rows[tasks[2].id]["reason"]
    assert not (tmp_path / "out/plans" / f"{tasks[1].id}.json").exists()
    doc = PlanDoc.model_validate_json((tmp_path / "out/plans" / f"{tasks[0].id}.json").read_text())
    assert doc.status == "ok" and rows[tasks[0].id]["checks_failed"] == 0 and rows[tasks[0].id]["checks"]
    csv_rows = (tmp_path / "out/index.csv").read_text().splitlines()
    assert len(csv_rows) == 5 and csv_rows[0].startswith("id,object,class,robot")


def _batch_cmd(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "studio.cli", "batch", "mug,book,hammer,cup,bottle,soda_can", "--modes", "direct,h2g2",
            "--out", str(out), "--workers", "2", "--no-report", *extra]


@pytest.mark.slow
def test_a_killed_batch_loses_nothing_and_its_rerun_finishes_it(tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    p = subprocess.Popen(_batch_cmd(out), cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         start_new_session=True)

    def three_rows() -> bool:
        assert p.poll() is None, "the batch ended before 3 rows"
        return len(list((out / "rows").glob("*.json"))) >= 3

    wait_until(three_rows, timeout=240, what="3 rows of the batch")
    os.killpg(p.pid, signal.SIGKILL)  # the driver and its workers, mid-run
    p.wait(30)
    first = {f.name: f.read_bytes() for f in (out / "rows").glob("*.json")}
    assert 3 <= len(first) < 12
    for name, text in first.items():  # nothing half-written
        row = json.loads(text)
        if row["status"] not in ("error",):
            PlanDoc.model_validate_json((out / "plans" / name).read_text())
    r = subprocess.run(_batch_cmd(out), cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert f"({len(first)} done before, {12 - len(first)} now)" in r.stdout, r.stdout
    rows = [json.loads(x) for x in (out / "index.jsonl").read_text().splitlines()]
    assert len(rows) == 12 and len({x["id"] for x in rows}) == 12
    assert all(x["status"] != "error" for x in rows), [x["reason"] for x in rows if x["status"] == "error"]
    assert {f.name: f.read_bytes() for f in (out / "rows").glob("*.json") if f.name in first} == first  # kept as they were


@pytest.mark.slow
def test_a_task_past_the_time_limit_is_a_timeout_row_and_the_rest_of_its_object_goes_on(tmp_path):
    """On the local pool with a tiny per-task limit: the task in flight gets a 'timeout' row (a rerun
    does not repeat it), the object's other tasks go back to the pool, and every task has a row."""
    from studio.batch.report import write_report

    tasks = tasks_from("mug", modes=("direct", "h2g2", "auto"))
    s = run_batch(tasks, tmp_path / "out", executor="local", workers=1, task_timeout=0.01)
    rows = Output(tmp_path / "out").read_rows(tasks)
    assert len(rows) == 3 and not s["failed_groups"]
    assert all(r["status"] == "timeout" and "time limit" in r["reason"] for r in rows), rows
    again = run_batch(tasks, tmp_path / "out", executor="local", workers=1)
    assert again["skipped"] == 3 and again["ran"] == 0
    assert "timeout 3" in write_report(tmp_path / "out").read_text()


@pytest.mark.slow
@pytest.mark.skipif(not ray_available(), reason="Ray is not installed (the 'test' extra installs it)")
def test_ray_plans_the_same_documents_as_the_local_pool(tmp_path):
    tasks = tasks_from("mug,book", modes=("direct", "h2g2"))
    local = run_batch(tasks, tmp_path / "local", executor="local", workers=2)
    ray = run_batch(tasks, tmp_path / "ray", executor="ray", workers=2)
    assert local["ran"] == ray["ran"] == 4 and not ray["failed_groups"]
    for t in tasks:
        a, b = ((tmp_path / k / "plans" / f"{t.id}.json").read_bytes() for k in ("local", "ray"))
        assert a == b, t
    rows = Output(tmp_path / "ray").read_rows(tasks)
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert len({r["worker"] for r in rows}) <= 2 and all(r["worker"] != os.getpid() for r in rows)


@pytest.mark.slow
def test_the_report_renders_sorts_and_diffs_in_chromium(tmp_path):
    from playwright.sync_api import sync_playwright

    from studio.batch.report import write_report
    from tests.browser import chromium_path, launch

    if chromium_path() is None:
        pytest.fail("Chromium is missing: make test installs Debian's chromium")
    tasks = [Task("mug", mode="direct"), Task("book", mode="direct"), Task("hammer", mode="direct"),
             Task("book", robot="no_such_robot")]
    run_batch(tasks[:3], tmp_path / "before", executor="serial")
    (tmp_path / "before/rows" / f"{tasks[1].id}.json").write_text(json.dumps(
        {**json.loads((tmp_path / "before/rows" / f"{tasks[1].id}.json").read_text()), "status": "unreachable"}))
    run_batch(tasks, tmp_path / "after", executor="serial")
    path = write_report(tmp_path / "after", tmp_path / "before")
    with sync_playwright() as pw:
        browser = launch(pw)
        page = browser.new_page()
        page.goto(path.as_uri())
        assert "4 tasks, 3 objects" in page.locator("#summary").inner_text()
        assert "1 better, 0 worse" in page.locator("#diff").inner_text()
        assert page.locator("svg rect.bar").count() == 3 and page.locator("svg rect.bin").count() > 0
        objects = page.locator("table.sortable").nth(1)
        names = lambda: objects.locator("tbody tr td:first-child").all_inner_texts()  # noqa: E731
        assert names() == ["book", "hammer", "mug"]
        candidates = lambda: [int(x) for x in objects.locator("tbody tr td:nth-child(5)").all_inner_texts()]  # noqa: E731
        objects.locator("th", has_text="candidates").click()
        up = candidates()
        assert up == sorted(up) and len(set(up)) == 3 and names() != ["book", "hammer", "mug"]  # (it moved)
        objects.locator("th", has_text="candidates").click()
        assert candidates() == sorted(up, reverse=True)
        browser.close()


def test_the_web_pages_serve_a_batch_report_from_the_data_folder(tmp_path):
    from fastapi.testclient import TestClient

    from studio.api import Settings, create_app
    from studio.batch.report import write_report

    data = tmp_path / "data"
    run_batch([Task("mug", mode="direct")], data / "batches" / "lab-set", executor="serial")
    write_report(data / "batches" / "lab-set")
    with TestClient(create_app(Settings(data_dir=data, workers=1))) as c:
        r = c.get("/batches/lab-set")
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
        assert "1 tasks, 1 objects" in r.text and "<svg" in r.text
        for bad in ("nope", "..%2Fdata", "Lab-Set"):
            assert c.get(f"/batches/{bad}").status_code == 404


@pytest.mark.slow
def test_index_csv_cells_that_a_spreadsheet_would_run_are_text(tmp_path):
    """A manifest's object, class or robot that begins with = + - @, a tab or a CR is written to index.csv
    with a leading quote (OWASP CSV injection): a spreadsheet shows it, never runs it; index.jsonl keeps it as given."""
    import csv

    formulas = ['=HYPERLINK("http://evil.example","open")', "+1+2", "-3+4", "@SUM(A1:A2)", "\t=1", "\r=2"]
    tasks = [Task("book", mode="direct", cls=formulas[0]), Task(formulas[1], cls=formulas[2]),
             Task("book", robot=formulas[3]), Task("book", scene=formulas[4], cls=formulas[5])]
    run_batch(tasks, tmp_path / "out", executor="serial")
    with open(tmp_path / "out/index.csv", newline="") as fh:
        cells = [c for row in list(csv.reader(fh))[1:] for c in row]
    assert not [c for c in cells if c[:1] in ("=", "+", "-", "@", "\t", "\r")], cells
    for f in formulas:
        assert "'" + f in cells, (f, cells)
    kept = [json.loads(line) for line in (tmp_path / "out/index.jsonl").read_text().splitlines()]
    assert kept[0]["class"] == formulas[0]  # the data itself is not changed


@pytest.mark.slow
@pytest.mark.parametrize("row, words", [("{object: mug, seed: 1e309}", "task 1: seed: '1e309' is not a seed"),
                                         ("{object: mug, seed: 1.0e+309}", "task 1: seed: 'inf'"),
                                         ("{object: mug, seed: -1}", "task 1: seed: '-1'"),
                                         ("{object: mug, seed: 99999999999999999999999}", "task 1: seed:"),
                                         ("{object: mug, placement: [[1e309, 0, 0, 0]]}", "task 1: placement: not a pose"),
                                         ("{object: mug, mode: fast}", "task 1: mode: 'fast' is not a mode")])
def test_an_out_of_range_manifest_number_is_one_clean_line(tmp_path, row, words):
    """hstudio batch on a manifest whose seed is 1e309 (infinity in YAML), negative or huge, or whose
    placement holds infinity: one line naming the task, the field and what is valid; no traceback, nothing run."""
    import subprocess

    manifest = tmp_path / "set.yaml"
    manifest.write_text(f"- {row}\n")
    r = subprocess.run([sys.executable, "-m", "studio.cli", "batch", str(manifest), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "Traceback" not in out, out
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0] and "valid" in lines[0], out
    assert not (tmp_path / "out" / "rows").exists() or not list((tmp_path / "out" / "rows").iterdir())
