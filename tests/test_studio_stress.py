"""Many tabs at once, in a real browser (headless Chromium): eight pages of one browser context open
stored plans, objects and scenes at the same moment while the landing page's links open plans and
objects in others, a plan is imported through the API (every tab's *Stored plans* follows it, from
the watcher thread) and replays play, for a few rounds. Every tab shows what it opened, and the
studio's log (its stderr and logging) has no traceback (issue 26, finding 7: a tab opened from a
link never showed its plan after ``RuntimeError: deque mutated during iteration`` in viser)."""

from __future__ import annotations

import logging
from functools import partial

import httpx
import pytest
import yaml

from studio.viewer.plan_panel import stored_label
from tests import test_studio as ts
from tests.test_studio import choose
from tests.test_studio_offpath import choose_in, enabled, live_nodes
from tests.waiting import wait_job, wait_until

pytestmark = pytest.mark.slow  # (Chromium drives the studio: make test-fast leaves them out)

launched, browser, ws = ts.launched, ts.browser, ts.ws  # a studio of this module's own

ROUNDS = 2
PLANS = ({"object": "cup", "mode": "direct"}, {"object": "book", "mode": "direct"})
OBJECTS = ("bottle", "hammer", "soda_can", "book")
SCENES = ("stress_a", "stress_b")
BAD = ("Traceback", "Exception", "RuntimeError")
# eight pages drawing at 60 fps in software GL would take the two cores from the studio under test:
# each draws at most ~10 frames a second (what is drawn, and when messages apply, is unchanged)
SLOW_FRAMES = """(() => { const raf = window.requestAnimationFrame.bind(window);
  window.requestAnimationFrame = (cb) => raf((t) => setTimeout(() => raf(cb), 100)); })();"""


def _scenes(ws) -> None:
    """Two workspace scenes, each with its own crate on the table."""
    for k, name in enumerate(SCENES):
        (ws / "scenes" / name).mkdir(parents=True)
        (ws / "scenes" / name / "scene.yaml").write_text(yaml.safe_dump({
            "name": name, "robot": {"name": "humanoid"},
            "obstacles": [{"name": f"crate_{k}", "box": [0.2, 0.2, 0.1], "pose": {"xyz": [0.66, 0.42 - 0.2 * k, 0.77]}}],
            "objects": [{"object": "mug", "xy": [0.42, 0.28]}]}))


def _new_session(studio, before: set[int]):
    sid = wait_until(lambda: sorted(set(studio.sessions) - before), what="the tab's session")[0]
    return studio.sessions[sid]


def _open_tabs(studio, context, n: int):
    """``n`` studio pages, each with its session: [(page, session)]."""
    tabs = []
    for _ in range(n):
        before = set(studio.sessions)
        page = context.new_page()
        page.goto(studio.url, wait_until="commit")
        tabs.append((page, _new_session(studio, before)))
    for page, _ in tabs:
        page.wait_for_function("() => !!(window.__viserMutable && window.__viserMutable.nodeRefFromName['/object'])",
                               timeout=90000)
    return tabs


def _follow_link(studio, api: str, page, selector: str):
    """On the landing page, click the link ``selector`` (into the studio); the session it opened."""
    page.goto(f"{api}/")
    page.wait_for_function("() => document.body.dataset.loaded === '1'", timeout=90000)
    before = set(studio.sessions)
    page.locator(selector).click()
    return _new_session(studio, before)


def _shows_plan(page, s, obj: str) -> bool:
    doc = s.timeline.doc
    return (doc is not None and doc.object.name == obj and s.stage.object_name == obj
            and enabled(page, "Play") and "/plan/tcp_path" in live_nodes(page))


def _shows_object(page, s, obj: str) -> bool:
    return (s.stage.object_name == obj and s.scene.dd_object.value == obj and s.timeline.doc is None
            and s.scene.md_scene.content.startswith(f"**{obj}**")
            and page.evaluate("(v) => [...document.querySelectorAll('input[role=combobox]')].some(e => e.value === v)",
                              obj))


def _shows_scene(page, s, name: str) -> bool:
    crate = f"/obstacles/crate_{SCENES.index(name)}"
    others = {f"/obstacles/crate_{k}" for k in range(len(SCENES))} - {crate}
    nodes = live_nodes(page)
    return s.stage.scene_name == name and crate in nodes and not nodes & others


def _played(s) -> bool:
    return s.timeline.t > 0 and not s.timeline.playing


def _lists(s, job_id: str) -> bool:
    return any(o.endswith(job_id[:6]) for o in s.plans.dd_stored.options)


def _round(r: int, studio, api: str, jids: list[str], exported: dict, tabs, link_pages) -> list:
    """One round: every tab opens something at once; waits until each shows it; its sessions."""
    plan_tabs, object_tabs, scene_tabs = tabs[0:2], tabs[2:4], tabs[4:6]
    want_obj = [OBJECTS[(2 * r + k) % len(OBJECTS)] for k in range(2)]
    expect = []  # (what, predicate of (page, session), page, session)
    # all at once: each click is handled by the studio while the next tab is being clicked
    for k, (page, s) in enumerate(plan_tabs):
        jid = jids[(k + r) % 2]
        choose_in(page, "Stored plans", stored_label(studio.store.read_job(jid)))
        page.get_by_role("button", name="Open stored plan", exact=True).click()
        expect.append((f"tab {k} showing stored plan {jid[:8]}", partial(_shows_plan, obj=PLANS[(k + r) % 2]["object"]), page, s))
    for k, (page, s) in enumerate(object_tabs):
        choose(page, s.stage.object_name, want_obj[k])
        expect.append((f"tab {2 + k} showing {want_obj[k]}", partial(_shows_object, obj=want_obj[k]), page, s))
    for k, (page, s) in enumerate(scene_tabs):
        choose(page, s.stage.scene_name, SCENES[(k + r) % 2])
        expect.append((f"tab {4 + k} in {SCENES[(k + r) % 2]}", partial(_shows_scene, name=SCENES[(k + r) % 2]), page, s))
    imported = httpx.post(f"{api}/api/v1/plans/import", json=exported)
    assert imported.status_code == 201, imported.text
    # meanwhile, the landing page's links (one at a time: the next tab to connect takes one)
    linked = _follow_link(studio, api, link_pages[0], f"#plans a.open[href='/studio?plan={jids[r % 2]}']")
    expect.append(("the plan opened from the landing page", partial(_shows_plan, obj=PLANS[r % 2]["object"]),
                   link_pages[0], linked))
    linked = _follow_link(studio, api, link_pages[1], f"#objects a.open[href='/studio?object={want_obj[0]}']")
    expect.append(("the object opened from the landing page", partial(_shows_object, obj=want_obj[0]),
                   link_pages[1], linked))
    for what, shows, page, s in expect:
        wait_until(partial(shows, page, s), what=f"round {r}: {what}")
    replays = [(page, s) for _, shows, page, s in expect if shows.func is _shows_plan]
    for page, _ in replays:
        page.get_by_role("button", name="Play", exact=True).click()
    for _, s in replays:
        wait_until(partial(_played, s), what=f"round {r}: the replay played to its end")
        assert s.timeline.t == pytest.approx(s.timeline.replay.duration)
    sessions = [s for *_, s in expect]
    for s in sessions:
        wait_until(partial(_lists, s, imported.json()["id"]), what=f"round {r}: the imported plan listed in every tab")
    for _, _, page, s in expect:
        assert page.get_by_text("Internal error").count() == 0 and s.ctx.last_error == "", s.ctx.last_error
    return sessions


def test_many_tabs_open_plans_objects_and_scenes_at_once_with_no_traceback(launched, browser, ws, capfd, caplog):
    """Eight tabs, two rounds: two open a stored plan and play it, two choose an object, two a
    workspace scene, all at once; two more follow the landing page's studio links (a plan, an
    object) meanwhile, and a plan imported through the API is listed in every tab. Each tab shows
    what it opened, in the session and in its browser; no tab says "Internal error" and the
    studio's stderr and log have no traceback, exception or RuntimeError."""
    caplog.set_level(logging.WARNING)
    studio, api = launched.studio, launched.api_url
    _scenes(ws)
    jids = [httpx.post(f"{api}/api/v1/plans", json=p).json()["id"] for p in PLANS]
    for jid in jids:
        assert wait_job(httpx, f"{api}/api/v1/plans/{jid}")["state"] == "done"
    exported = httpx.get(f"{api}/api/v1/plans/{jids[0]}/export").json()
    context = browser.new_context(viewport={"width": 1000, "height": 640})
    context.add_init_script(SLOW_FRAMES)
    context.set_default_timeout(90000)  # [ms] a click on one of eight busy pages, on a loaded machine
    try:
        tabs = _open_tabs(studio, context, 6)
        link_pages = [context.new_page() for _ in range(2)]
        for r in range(ROUNDS):
            _round(r, studio, api, jids, exported, tabs, link_pages)
    finally:
        context.close()
    out, err = capfd.readouterr()
    said = out + err + "\n".join(f"{rec.name}: {rec.getMessage()}" for rec in caplog.records)
    assert not [w for w in BAD if w in said], said[-4000:]
