#!/usr/bin/env python
"""Regenerate docs/studio.png (the studio with the mug's scored grasp sites and a plan mid-handover)
and docs/annotate.png (annotation mode on the mug: its parts by role, the chosen part's handles and
what each part does to the grasp candidates).

    .venv/bin/python docs/screenshot.py        (needs Debian's chromium; make test installs it)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> None:
    from playwright.sync_api import sync_playwright

    from studio.api import Settings
    from studio.serving.launch import launch as launch_studio
    from tests.browser import launch

    running = launch_studio(Settings(data_dir=tempfile.mkdtemp(prefix="hstudio-shot-"), port=0, workers=1),
                            studio_port=0)
    studio = running.studio
    try:
        with sync_playwright() as pw:
            b = launch(pw)
            page = b.new_page(viewport={"width": 1500, "height": 900})
            page.goto(studio.url)
            page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=60000)
            while not studio.sessions:
                time.sleep(0.1)
            s = next(iter(studio.sessions.values()))
            page.get_by_role("button", name="Compute grasps").click()
            while s.grasps.scored is None:
                time.sleep(0.1)
            s.grasps.sl_top.value = 60
            s.grasps.cb_keep.value = True  # the candidates stay on screen next to the plan
            page.get_by_role("button", name="Plan", exact=True).click()
            t_end = time.monotonic() + 120
            tl = s.timeline
            while tl.doc is None and time.monotonic() < t_end:
                time.sleep(0.2)
            k = next(i for i, seg in enumerate(tl.doc.segments) if seg.kind == "handover")
            seg = tl.doc.segments[k]
            tl.set_time(seg.t[0] + 0.55 * (seg.t[-1] - seg.t[0]))
            s.client.camera.position = (0.72, -1.0, 1.42)
            s.client.camera.look_at = (0.47, 0.1, 0.98)
            time.sleep(3.0)
            for btn in page.locator("button[aria-label='Close']").all() + page.locator(".mantine-Notification-closeButton").all():
                try:
                    btn.click(timeout=500)
                except Exception:  # noqa: BLE001 - the software-GL notice may already be gone
                    pass
            time.sleep(0.5)
            out = ROOT / "docs" / "studio.png"
            page.screenshot(path=str(out))
            print(f"wrote {out}: {tl.doc.mode} {tl.doc.status}, t = {tl.t:.2f} s of {tl.replay.duration:.2f} s")
            annotate_shot(b, studio)
            b.close()
    finally:
        running.stop()


def annotate_shot(browser, studio) -> None:
    """A fresh tab: the mug's grasps, annotation mode, the handle chosen, the camera on the mug."""
    before = set(studio.sessions)
    page = browser.new_page(viewport={"width": 1500, "height": 900})
    page.goto(studio.url)
    page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=60000)
    while not set(studio.sessions) - before:
        time.sleep(0.1)
    s = studio.sessions[sorted(set(studio.sessions) - before)[0]]
    page.get_by_role("button", name="Compute grasps").click()
    while s.grasps.scored is None:
        time.sleep(0.1)
    s.grasps.sl_top.value = 8
    page.get_by_text("Annotate", exact=True).click()
    page.get_by_text("Annotation mode").click()
    while s.annotator.draft is None:
        time.sleep(0.1)
    page.get_by_role("button", name="Focus on the object").click()
    time.sleep(1.0)
    T = s.stage.T_obj
    c = T[:3, 3] + T[:3, :3] @ s.stage.obj.mesh.bounds.mean(axis=0)
    s.client.camera.position = tuple(c + [0.12, -0.40, 0.20])
    s.client.camera.look_at = tuple(c)
    time.sleep(3.0)
    for btn in page.locator(".mantine-Notification-closeButton").all():
        try:
            btn.click(timeout=500)
        except Exception:  # noqa: BLE001
            pass
    page.get_by_text("Annotation mode").scroll_into_view_if_needed()
    time.sleep(0.5)
    out = ROOT / "docs" / "annotate.png"
    page.screenshot(path=str(out))
    print(f"wrote {out}: {len(s.annotator.draft.parts)} boxes")
    page.close()


if __name__ == "__main__":
    main()
