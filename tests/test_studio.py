"""The studio in a real browser: Debian's Chromium, headless, driven by playwright. Assertions are
on the Python-side state (markers drawn, the selected grasp, zones, the robot's configuration);
pixels only for a not-blank smoke check. Screenshots go to artifacts/screenshots/."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from studio.api import Settings

playwright = pytest.importorskip("playwright.sync_api", reason="playwright is in the 'test' extra")
from tests.browser import chromium_path, launch  # noqa: E402

if chromium_path() is None:  # make test installs it; a bare pytest run without it says why
    pytest.fail("Debian's chromium is missing: apt-get install -y chromium (make test does it)", pytrace=False)

SHOTS = Path(__file__).resolve().parent.parent / "artifacts" / "screenshots"
PROJECT = """([x, y, z]) => {
  const m = window.__viserMutable, root = m.nodeRefFromName[''];
  const v = root.position.clone().set(x, y, z).applyMatrix4(root.matrixWorld).project(m.camera);
  const r = m.canvas.getBoundingClientRect();
  return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
}"""


def wait_for(pred, timeout=60.0, what="condition"):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    from studio.viewer.server import Studio

    s = Studio(Settings(data_dir=tmp_path_factory.mktemp("studio"), port=0, workers=1), port=0)
    s.start_api()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = launch(pw)
        yield b
        b.close()


def open_page(studio, browser):
    before = set(studio.sessions)
    page = browser.new_page(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    page.goto(studio.url)
    page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=60000)
    sid = wait_for(lambda: sorted(set(studio.sessions) - before), what="a new session")[0]  # (ids start at 0)
    session = studio.sessions[sid]
    wait_for(lambda: page.evaluate("() => !!(window.__viserMutable && window.__viserMutable.nodeRefFromName['/object'])"),
             what="the object in the browser's scene")
    return page, session


def set_camera(page, session, position, look_at):
    session.client.camera.position = position
    session.client.camera.look_at = look_at
    session.client.camera.up_direction = (0.0, 0.0, 1.0)
    target = np.asarray(position)
    wait_for(lambda: np.allclose(page.evaluate(
        "() => { const m = window.__viserMutable, root = m.nodeRefFromName['']; const p = m.camera.position.clone();"
        " root.worldToLocal(p); return [p.x, p.y, p.z]; }"), target, atol=1e-3), what="the camera to move")
    time.sleep(0.3)


def click_world(page, p):
    x, y = page.evaluate(PROJECT, [float(v) for v in p])
    page.mouse.click(x, y)


def shot(page, name):
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / f"{name}.png"))


def test_connects_and_draws_the_scene(studio, browser):
    page, s = open_page(studio, browser)
    assert s.object_name == "mug" and s.robot.name == "humanoid"
    def drawn():
        names = page.evaluate("() => Object.keys(window.__viserMutable.nodeRefFromName)")
        return "/table" in names and "/human/region" in names and any(n.startswith("/robot/") for n in names)

    wait_for(drawn, timeout=30, what="table, person and robot in the browser's scene")
    from io import BytesIO

    from PIL import Image

    def contrast():  # software GL under load may take a few seconds for the first frames
        png = page.locator("canvas").first.screenshot()
        return np.asarray(Image.open(BytesIO(png)).convert("L"), float).std() > 8

    wait_for(contrast, timeout=30, what="a canvas that is not blank")
    shot(page, "studio-connected")
    page.close()


def choose(page, current, option):
    """Pick an option of the viser dropdown (a Mantine combobox) now showing ``current``, by clicks."""
    box_id = page.evaluate("(v) => [...document.querySelectorAll('input[role=combobox]')].find(e => e.value === v).id",
                           current)
    page.locator(f"[id='{box_id}']").click()
    page.get_by_role("option", name=option, exact=True).click()


def test_grasps_markers_and_clicking_one_shows_its_scores(studio, browser):
    page, s = open_page(studio, browser)
    choose(page, "mug", "cup")
    wait_for(lambda: s.object_name == "cup", timeout=10, what="the cup to be chosen")
    choose(page, "cup", "mug")
    wait_for(lambda: s.object_name == "mug", timeout=10, what="the mug to be chosen")
    page.get_by_role("button", name="Compute grasps").click()
    wait_for(lambda: s.scored is not None and len(s.shown) > 0, what="grasp markers")
    assert len(s.shown) == min(40, int(s.scored.feasible.sum()))
    wait_for(lambda: page.evaluate("() => !!window.__viserMutable.nodeRefFromName['/grasps/markers']"),
             what="markers in the browser")
    shot(page, "studio-grasps")
    # one marker only, then click the middle of its palm (outside the object)
    s.sl_top.value = 1
    wait_for(lambda: len(s.shown) == 1, what="top-1 filter")
    i = int(s.shown[0])
    T = s.T_obj @ s.cands.Ts_object_tcp[i]
    c, _ = s.cands.gripper.boxes(float(np.median(s.cands.openings)))
    palm = T[:3, :3] @ np.asarray(c[2]) + T[:3, 3]
    set_camera(page, s, tuple(palm + T[:3, :3] @ np.array([0, 0, -0.45]) + np.array([0, 0, 0.05])), tuple(palm))
    time.sleep(0.5)
    click_world(page, palm)
    wait_for(lambda: s.selected == i, timeout=10, what="the clicked grasp to be selected")
    assert "total" in s.md_grasp.content and f"{s.scored.total[i]:.3f}" in s.md_grasp.content
    wait_for(lambda: page.get_by_text(f"Grasp {i}").count() > 0, timeout=10, what="the scores in the panel")
    # weights re-rank at once
    before = s.scored.order[:5].copy()
    for t in ("shape", "collision", "functionality", "manners"):
        s.sl_w[t].value = 0.0
    assert not np.array_equal(before, s.scored.order[:5])
    assert s.scored.weights[3] == 1.0 and s.scored.weights[0] == 0.0
    s.cb_infeasible.value = True
    assert len(s.shown) > int(s.scored.feasible.sum()) >= 1 or len(s.shown) >= 1
    shot(page, "studio-grasp-selected")
    page.close()


def test_zone_click_records_a_zone_at_the_clicked_point(studio, browser):
    page, s = open_page(studio, browser)
    s.cb_zone.value = True
    m = s.obj.mesh
    cam = s.T_obj[:3, 3] + np.array([0.25, -0.25, 0.45])
    cam_obj = np.linalg.inv(s.T_obj) @ np.append(cam, 1)
    # a face that looks at the camera and is not hidden by another part of the mesh
    cen = m.triangles_center
    to_cam = cam_obj[:3] - cen
    dist = np.linalg.norm(to_cam, axis=1)
    facing = np.einsum("ij,ij->i", m.face_normals, to_cam) / dist
    order = np.argsort(-((facing > 0.8) * m.area_faces))
    target = None
    for f in order[:50]:
        d = -to_cam[f] / dist[f]
        loc, _, _ = m.ray.intersects_location([cam_obj[:3]], [d], multiple_hits=False)
        if len(loc) and np.linalg.norm(loc[0] - cen[f]) < 1e-4:
            target = cen[f]
            break
    assert target is not None
    target_world = s.T_obj[:3, :3] @ target + s.T_obj[:3, 3]
    set_camera(page, s, tuple(cam), tuple(target_world))
    click_world(page, target_world)
    wait_for(lambda: len(s.zones) == 1, timeout=10, what="a zone")
    z = s.zones[0]
    err = np.linalg.norm(np.asarray(z.center) - target)
    assert err < 0.01, f"zone {err * 1000:.1f} mm from the clicked point"
    shot(page, "studio-zone")
    # resize it with the slider, delete it, add it again, save it into the object's zones
    s.dd_zones.value = z.name
    s.sl_zone_size.value = 5.0
    assert abs(s.zones[0].radius - 0.025) < 1e-9 and np.allclose(s.zones[0].center, z.center)
    page.get_by_role("button", name="Delete zone").click()
    wait_for(lambda: len(s.zones) == 0, timeout=10, what="the zone to go")
    click_world(page, target_world)
    wait_for(lambda: len(s.zones) == 1, timeout=10, what="the zone again")
    page.get_by_role("button", name="Save zones to the object").click()
    wait_for(lambda: len(studio.store.zones(s.object_name)) == 1, timeout=10, what="the saved zone")
    studio.store.set_zones(s.object_name, [])
    page.close()


def test_plan_play_export(studio, browser, tmp_path):
    from studio.planner.plan_json import load_plan, validate_plan

    page, s = open_page(studio, browser)
    q_home = s.q.copy()
    page.get_by_role("button", name="Plan", exact=True).click()
    wait_for(lambda: s.status == "planning" or s.doc is not None, timeout=10, what="planning to start")
    wait_for(lambda: s.doc is not None, timeout=180, what="the plan")
    assert s.doc.status == "ok", s.doc.reason
    assert s.replay is not None and s.replay.duration > 1.0
    wait_for(lambda: page.evaluate("() => !!window.__viserMutable.nodeRefFromName['/plan/tcp_path']"), timeout=10,
             what="the TCP path in the browser")
    T0 = s.replay.at(0.0)[2]
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: s.t > 0.5, timeout=30, what="the timeline to advance")
    # pause at once: the whole motion lasts a few seconds, and a screenshot in software GL under load
    # can take longer than what is left of it
    page.get_by_role("button", name="Pause", exact=True).click()
    wait_for(lambda: not s.playing, timeout=10, what="the pause")
    assert s.t < s.replay.duration - 0.5  # paused mid-motion, not at the end
    assert np.abs(s.q - q_home).max() > 0.02  # the arm moved
    shot(page, "studio-playing")
    # the grippers ride on their TCP frames: in the browser each gripper frame is where FK puts the TCP
    tcp = s.robot.fk_full(s.q)

    def gripper_at_tcp():
        for arm in s.robot.arms:
            got = np.array(page.evaluate(
                "(n) => { const m = window.__viserMutable, o = m.nodeRefFromName[n], root = m.nodeRefFromName[''];"
                " const p = o.getWorldPosition(o.position.clone()); root.worldToLocal(p); return [p.x, p.y, p.z]; }",
                f"/robot/tcp_{arm}"))
            if np.linalg.norm(got - tcp[arm][:3, 3]) > 1e-3:
                return False
        return True

    wait_for(gripper_at_tcp, timeout=10, what="the grippers on the arms' TCPs")
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: not s.playing and s.t >= s.replay.duration - 1e-6, timeout=60, what="the end of the motion")
    q_end, _, T_end, _ = s.replay.at(s.replay.duration)
    assert np.allclose(s.q, q_end)
    assert np.linalg.norm(T_end[:3, 3] - T0[:3, 3]) > 0.1  # the object travelled with the hand
    assert np.allclose(T_end, np.asarray(s.doc.T_world_object_handover), atol=1e-6)
    shot(page, "studio-plan-end")
    # a segment jump puts the robot at its start
    k = next(i for i, seg in enumerate(s.doc.segments) if seg.kind == "lift")
    s.dd_seg.value = s.dd_seg.options[k + 1]
    assert abs(s.t - s.doc.segments[k].t[0]) < 1e-6
    with page.expect_download() as dl:
        page.get_by_role("button", name="Export plan JSON").click()
    path = tmp_path / "exported.json"
    dl.value.save_as(path)
    doc = load_plan(path)
    assert validate_plan(doc) == [] and doc.status == "ok"
    assert json.loads(path.read_text())["segments"][0]["kind"] == "move"
    # import it into a fresh page and replay
    page2, s2 = open_page(studio, browser)
    page2.locator("input[type=file]").nth(2).set_input_files(str(path))
    wait_for(lambda: s2.doc is not None, timeout=20, what="the imported plan")
    s2.set_time(s2.replay.duration / 2)
    assert np.abs(s2.q - s2.robot.home()).max() > 0.01
    page.close()
    page2.close()


def test_two_pages_do_not_affect_each_other(studio, browser):
    pa, a = open_page(studio, browser)
    pb, b = open_page(studio, browser)
    pa.get_by_role("button", name="Compute grasps").click()
    wait_for(lambda: a.scored is not None, what="grasps in page A")
    b.dd_object.value = "kitchen_knife"
    assert a.object_name == "mug" and b.object_name == "kitchen_knife"
    assert b.scored is None and len(b.shown) == 0
    wait_for(lambda: pa.evaluate("() => !!window.__viserMutable.nodeRefFromName['/grasps/markers']"), timeout=20,
             what="markers in page A's scene")
    time.sleep(1.0)  # had they been broadcast, page B would have them by now
    assert not pb.evaluate("() => !!window.__viserMutable.nodeRefFromName['/grasps/markers']")
    b.sl_t.value = 0.0
    a.sl_top.value = 5
    assert len(b.shown) == 0 and len(a.shown) == 5
    pa.close()
    pb.close()


def test_a_browser_that_leaves_mid_plan_loses_nothing(studio, browser):
    page, s = open_page(studio, browser)
    s.dd_object.value = "cup"
    page.get_by_role("button", name="Plan", exact=True).click()
    wait_for(lambda: s.job_id is not None, timeout=10, what="the job")
    job = s.job_id
    page.close()  # gone before the plan is done
    wait_for(lambda: studio.store.read_job(job)["state"] == "done", timeout=180, what="the orphaned job")
    page2, s2 = open_page(studio, browser)
    s2._refresh_stored()
    s2.dd_stored.value = next(o for o in s2.dd_stored.options if o.startswith(job[:8]))
    page2.get_by_role("button", name="Open stored plan").click()
    wait_for(lambda: s2.doc is not None, timeout=20, what="the stored plan")
    assert s2.doc.object.name == "cup"
    page2.close()


def test_landing_and_report_pages(studio, browser):
    import httpx

    api = studio.api_url
    jid = httpx.post(f"{api}/api/v1/plans", json={"object": "book", "mode": "direct"}).json()["id"]
    wait_for(lambda: httpx.get(f"{api}/api/v1/plans/{jid}").json()["state"] == "done", timeout=180, what="the plan")
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    page.goto(f"{api}/")
    page.wait_for_function("() => document.body.dataset.loaded === '1'", timeout=30000)
    assert page.locator("#objects tbody tr").count() >= 12
    assert page.locator(f"#plans a[href='/plans/{jid}']").count() == 1
    assert page.locator("#studio-link").get_attribute("href") == "/studio"
    shot(page, "landing")
    page.goto(f"{api}/plans/{jid}")
    page.wait_for_function("() => document.body.dataset.loaded === '1'", timeout=30000)
    plan = httpx.get(f"{api}/api/v1/plans/{jid}").json()["plan"]
    assert page.locator("svg.joint-plot").count() == len(plan["segments"])
    assert page.locator("svg.joint-plot polyline").count() == sum(len(s["q"][0]) for s in plan["segments"])
    assert page.locator("#grasps tbody tr").count() == len(plan["grasps"])
    assert page.locator("#download").get_attribute("href") == f"/api/v1/plans/{jid}/export"
    shot(page, "report")
    page.goto(f"{api}/docs")  # Swagger UI from the installed bundle: renders with no network
    page.wait_for_selector(".opblock", timeout=30000)
    assert page.locator(".opblock").count() >= 15
    shot(page, "api-docs")
    r = httpx.get(f"{api}/studio", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == studio.url
    page.close()


def test_upload_a_mesh_and_its_annotation_from_the_browser(studio, browser, tmp_path):
    import trimesh

    page, s = open_page(studio, browser)
    mesh = tmp_path / "Blue Block.stl"
    trimesh.creation.box(extents=(0.05, 0.04, 0.1)).export(mesh)
    page.locator("input[type=file]").nth(0).set_input_files(str(mesh))
    wait_for(lambda: s.object_name.startswith("blue_block"), timeout=20, what="the uploaded object")
    name = s.object_name
    assert name in studio.store.uploaded_names() and name in s.dd_object.options
    assert len(s.obj.mesh.faces) == 12
    ann = tmp_path / "object.yaml"
    ann.write_text("name: ignored\nmesh: x.stl\netiquette: {keep_upright: true}\n"
                   "parts:\n  - {name: top, role: receiver, center: [0, 0, 0.03], size: [0.05, 0.04, 0.04]}\n")
    page.locator("input[type=file]").nth(1).set_input_files(str(ann))
    wait_for(lambda: s.obj.keep_upright and len(s.obj.parts) == 1, timeout=20, what="the annotation")
    assert s.object_name == name
    page.get_by_role("button", name="Compute grasps").click()
    wait_for(lambda: s.scored is not None and len(s.shown) > 0, what="grasps on the upload")
    # a bad annotation is refused and the mesh stays
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nmesh: x.stl\nparts: [{name: a, role: teapot, center: [0, 0, 0], size: [1, 1, 1]}]\n")
    page.locator("input[type=file]").nth(1).set_input_files(str(bad))
    wait_for(lambda: "role" in s.last_error, timeout=20, what="the refusal")
    wait_for(lambda: page.get_by_text("Not possible").count() > 0, timeout=10, what="the error notification")
    assert name in studio.store.uploaded_names()
    assert studio.store.load(name).keep_upright  # the earlier annotation is kept
    page.close()


def test_dragging_the_person_and_the_object_replans_from_there(studio, browser):
    page, s = open_page(studio, browser)
    s.cb_drag.value = True
    names = wait_for(lambda: (lambda n: n if "/drag/human" in n and "/drag/object" in n else None)(
        page.evaluate("() => Object.keys(window.__viserMutable.nodeRefFromName)")), timeout=10, what="drag handles")
    assert names
    T = s.T_obj.copy()
    T[1, 3] -= 0.06
    from viser import transforms as vtf

    s.move_object(T[:3, 3], vtf.SO3.from_matrix(T[:3, :3]).wxyz)  # what the handle's callback does
    s.move_human([1.0, 0.05], 185.0)
    req = s.plan_request()
    assert np.allclose(req["T_world_object"], T) and req["human"] == {"xy": [1.0, 0.05], "facing_deg": 185.0}
    s.dd_mode.value = "direct"
    page.get_by_role("button", name="Plan", exact=True).click()
    wait_for(lambda: s.doc is not None, timeout=180, what="the plan from the moved poses")
    assert np.allclose(s.doc.object.T_world_object_initial, T, atol=1e-9)
    assert np.allclose(np.asarray(s.doc.human.T_world_human)[:2, 3], [1.0, 0.05])
    page.close()
