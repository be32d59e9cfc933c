#!/usr/bin/env python
"""Suggested parts (``studio.objects.suggest``) against the hand annotations of the real-scan development
set (objects/ycb, 16 YCB scans; the acceptance set is never read). For every hand-annotated part
that matters to a handover — receiver, hazard, functional — the best box overlap (IoU, a part of
several boxes taken as one region) with a proposal of the same role; and how many proposals match
no hand part of their role (IoU < 0.1). Prints; asserts nothing.

    .venv/bin/python bench/suggest.py
"""

from __future__ import annotations

import os
import platform
import statistics
import time

from rich.console import Console
from rich.table import Table

from studio.datasets.ycb import dev_set, load_ycb
from studio.objects.suggest import box_iou, suggest_parts

ROLES = ("receiver", "hazard", "functional")


def main() -> None:
    console = Console(width=130)
    t = Table(title=f"bench/suggest.py — YCB dev set, {platform.node()} ({os.cpu_count()} cores), "
                    f"{time.strftime('%Y-%m-%d')}: suggested vs hand-annotated parts (IoU)")
    for c in ("object", "hand part", "role", "best IoU", "suggested (role: rule)", "time [ms]"):
        t.add_column(c)
    ious, unmatched, n_sugg = [], 0, 0
    by_role: dict[str, list[float]] = {r: [] for r in ROLES}
    for name in dev_set():
        obj = load_ycb(name)
        t0 = time.perf_counter()
        sugg = suggest_parts(obj)
        ms = (time.perf_counter() - t0) * 1000
        hand: dict[tuple, list] = {}
        for p in obj.parts:
            if p.role in ROLES:
                hand.setdefault((p.name, p.role), []).append((p.center, p.size, p.R))
        listed = ", ".join(f"{s.role}: {s.name}" for s in sugg) or "(none)"
        for s in sugg:
            n_sugg += 1
            same = [b for (nm, r), b in hand.items() if r == s.role]
            if not same or max(box_iou([(s.center, s.size, s.R)], b) for b in same) < 0.1:
                unmatched += 1
        if not hand:
            t.add_row(name, "(none that matter)", "", "", listed, f"{ms:.0f}")
        for (pname, role), boxes in hand.items():
            cands = [(s.center, s.size, s.R) for s in sugg if s.role == role]
            best = max((box_iou([c], boxes) for c in cands), default=0.0)
            ious.append(best)
            by_role[role].append(best)
            t.add_row(name, pname, role, f"{best:.2f}", listed, f"{ms:.0f}")
            name, listed, ms = "", "", 0.0
    console.print(t)
    console.print(f"hand parts: {len(ious)}; mean best IoU {statistics.mean(ious):.2f}, median "
                  f"{statistics.median(ious):.2f}; found (IoU ≥ 0.25): {sum(i >= 0.25 for i in ious)}/{len(ious)}; "
                  f"by role: " + ", ".join(f"{r} {statistics.mean(v):.2f} ({len(v)})" for r, v in by_role.items() if v))
    console.print(f"proposals: {n_sugg}, of which {unmatched} match no hand part of their role (IoU < 0.1)")


if __name__ == "__main__":
    main()
