"""A batch's report (F23): one self-contained HTML page (no script or style from elsewhere) with a
row per object — candidates, feasible, modes chosen, statuses, reasons, plan time cold and warm, the
referee's failed checks — and a row per task below, both sortable by any column; plots of success
by object class and of the time distribution (inline SVG); and, given a previous batch, what got
better or worse task by task (same inputs, same id)."""

from __future__ import annotations

import html
import statistics
from collections import Counter, defaultdict
from pathlib import Path

from ..fileio import atomic_write_text
from .tasks import Output, object_label

CSS = """body{font:14px system-ui,sans-serif;margin:24px;color:#222}table{border-collapse:collapse;margin:8px 0 24px}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}th{background:#f2f2f2;cursor:pointer}
td.n{text-align:right}.ok{color:#176d2b}.bad{color:#a11}.plots{display:flex;gap:32px;flex-wrap:wrap}
.better{background:#e6f6ea}.worse{background:#fbe5e5}"""
SORT_JS = """document.querySelectorAll('table.sortable th').forEach(th=>th.addEventListener('click',()=>{
const i=th.cellIndex,t=th.closest('table'),b=t.tBodies[0],rows=[...b.rows],d=th.dataset.dir==='a'?'d':'a';th.dataset.dir=d;
const v=r=>{const x=r.cells[i].dataset.v??r.cells[i].textContent;const f=parseFloat(x);return isNaN(f)?x:f};
rows.sort((p,q)=>{const a=v(p),c=v(q);return (a>c?1:a<c?-1:0)*(d==='a'?1:-1)});rows.forEach(r=>b.appendChild(r))}));"""


def _e(x) -> str:
    return html.escape("" if x is None else str(x))


def _table(cols: list[str], rows: list[list], cls: str = "sortable", row_cls: list[str] | None = None) -> str:
    head = "".join(f"<th>{_e(c)}</th>" for c in cols)
    body = []
    for k, r in enumerate(rows):
        cells = "".join(f'<td class="n" data-v="{v}">{v:g}</td>' if isinstance(v, float) else
                        f'<td class="n">{v}</td>' if isinstance(v, int) else f"<td>{_e(v)}</td>" for v in r)
        body.append(f'<tr class="{row_cls[k] if row_cls else ""}">{cells}</tr>')
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table>'


def _bars(title: str, items: list[tuple[str, int, int]]) -> str:
    """Horizontal bars: per label, ok of total."""
    W, row = 420, 22
    H = 30 + row * len(items)
    out = [f'<svg width="{W}" height="{H}" role="img" aria-label="{_e(title)}"><text x="0" y="16" font-weight="bold">'
           f"{_e(title)}</text>"]
    for k, (label, ok, total) in enumerate(items):
        y = 26 + k * row
        w = 240 * ok / total if total else 0
        out.append(f'<text x="0" y="{y + 14}">{_e(label)}</text><rect x="120" y="{y}" width="240" height="16" '
                   f'fill="#eee"/><rect class="bar" x="120" y="{y}" width="{w:.1f}" height="16" fill="#3a8f4f"/>'
                   f'<text x="366" y="{y + 13}">{ok}/{total}</text>')
    return "".join(out) + "</svg>"


def _histogram(title: str, cold: list[float], warm: list[float], bins: int = 12) -> str:
    vals = cold + warm
    W, H, top = 420, 200, max(vals, default=1.0) or 1.0
    step = top / bins
    out = [f'<svg width="{W}" height="{H + 56}" role="img" aria-label="{_e(title)}"><text x="0" y="16" '
           f'font-weight="bold">{_e(title)}</text>']
    counts = [[0, 0] for _ in range(bins)]
    for j, xs in enumerate((cold, warm)):
        for x in xs:
            counts[min(bins - 1, int(x / step))][j] += 1
    peak = max((a + b for a, b in counts), default=1) or 1
    bw = (W - 40) / bins
    for i, (c, w) in enumerate(counts):
        x = 30 + i * bw
        hw, hc = H * 0.8 * w / peak, H * 0.8 * c / peak
        out.append(f'<rect class="bin" x="{x:.1f}" y="{H - hw:.1f}" width="{bw - 2:.1f}" height="{hw:.1f}" fill="#4a78b5"/>'
                   f'<rect class="bin" x="{x:.1f}" y="{H - hw - hc:.1f}" width="{bw - 2:.1f}" height="{hc:.1f}" fill="#e0913a"/>')
    out.append(f'<text x="30" y="{H + 16}">0 s</text><text x="{W - 60}" y="{H + 16}">{top:.1f} s</text>'
               f'<text x="30" y="{H + 34}" fill="#e0913a">■ cold: an object\'s first task in its worker</text>'
               f'<text x="30" y="{H + 52}" fill="#4a78b5">■ warm: its caches built</text></svg>')
    return "".join(out)


def per_object(rows: list[dict]) -> list[dict]:
    """One summary per object: tasks, ok, candidates, feasible (most over its tasks), the modes
    chosen, statuses and reasons, cold and median warm plan time, failed checks."""
    groups: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        groups[r["object"]].append(r)
    out = []
    for obj, rs in sorted(groups.items()):
        cold = [r["plan_time"] for r in rs if r.get("cold") and r.get("plan_time") is not None]
        warm = [r["plan_time"] for r in rs if not r.get("cold") and r.get("plan_time") is not None]
        out.append({"object": object_label(obj),
                    "class": rs[0].get("class", ""), "tasks": len(rs), "ok": sum(r["status"] == "ok" for r in rs),
                    "candidates": max((r["candidates"] or 0) for r in rs), "feasible": max((r["feasible"] or 0) for r in rs),
                    "modes": ", ".join(sorted({str(r.get("mode")) for r in rs if r.get("mode")})),
                    "status": ", ".join(f"{s} {n}" for s, n in Counter(r["status"] for r in rs).most_common()),
                    "reason": next((r["reason"] for r in rs if r["status"] != "ok"), ""),
                    "cold": round(max(cold), 3) if cold else None,
                    "warm": round(statistics.median(warm), 3) if warm else None,
                    "checks_failed": sum(r.get("checks_failed") or 0 for r in rs)})
    return out


def diff(rows: list[dict], previous: list[dict]) -> list[dict]:
    """Task by task (same id) against a previous batch: 'better' (now ok, was not), 'worse' (was
    ok, is not), 'changed' (another failure), and the plan time's change."""
    before = {r["id"]: r for r in previous}
    out = []
    for r in rows:
        p = before.get(r["id"])
        if p is None:
            continue
        if p["status"] != r["status"]:
            kind = "better" if r["status"] == "ok" else "worse" if p["status"] == "ok" else "changed"
        else:
            kind = "same"
        out.append({"id": r["id"], "object": object_label(r["object"]), "robot": r["robot"], "mode": r["mode_requested"],
                    "was": p["status"], "now": r["status"], "kind": kind,
                    "dt": round((r["plan_time"] or 0) - (p["plan_time"] or 0), 3), "reason": r.get("reason", "")})
    return out


def render(rows: list[dict], title: str, previous: list[dict] | None = None) -> str:
    objs = per_object(rows)
    by_class: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for r in rows:
        by_class[r.get("class") or "?"][0] += r["status"] == "ok"
        by_class[r.get("class") or "?"][1] += 1
    statuses = Counter(r["status"] for r in rows)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{_e(title)}</title><style>{CSS}</style></head><body>",
             f"<h1>{_e(title)}</h1><p id='summary'>{len(rows)} tasks, {len(objs)} objects: "
             + ", ".join(f"<b>{_e(s)}</b> {n}" for s, n in statuses.most_common()) + "</p>",
             "<div class='plots'>", _bars("success by object class", sorted((c, v[0], v[1]) for c, v in by_class.items())),
             _histogram("plan time [s]", [r["plan_time"] for r in rows if r.get("cold") and r.get("plan_time") is not None],
                        [r["plan_time"] for r in rows if not r.get("cold") and r.get("plan_time") is not None]), "</div>"]
    if previous is not None:
        d = diff(rows, previous)
        n = Counter(x["kind"] for x in d)
        parts.append(f"<h2>Against the previous batch</h2><p id='diff'>{n['better']} better, {n['worse']} worse, "
                     f"{n['changed']} changed, {n['same']} the same, of {len(d)} tasks in both</p>")
        moved = [x for x in d if x["kind"] != "same"]
        parts.append(_table(["object", "robot", "mode", "was", "now", "Δ time [s]", "reason"],
                            [[x["object"], x["robot"], x["mode"], x["was"], x["now"], float(x["dt"]), x["reason"]]
                             for x in moved], row_cls=[x["kind"] for x in moved]))
    parts.append("<h2>Objects</h2>")
    parts.append(_table(["object", "class", "tasks", "ok", "candidates", "feasible", "modes chosen", "statuses",
                         "reason (first failure)", "cold [s]", "warm [s]", "checks failed"],
                        [[o["object"], o["class"], o["tasks"], o["ok"], o["candidates"], o["feasible"], o["modes"],
                          o["status"], o["reason"], float(o["cold"]) if o["cold"] is not None else "",
                          float(o["warm"]) if o["warm"] is not None else "", o["checks_failed"]] for o in objs]))
    parts.append("<h2>Tasks</h2>")
    parts.append(_table(["object", "robot", "scene", "mode asked", "seed", "status", "mode", "reason", "time [s]",
                         "cold", "checks failed"],
                        [[object_label(r["object"]), r["robot"], r["scene"],
                          r["mode_requested"], r["seed"], r["status"], r.get("mode") or "", r.get("reason", ""),
                          float(r["plan_time"]) if r.get("plan_time") is not None else "", "yes" if r.get("cold") else "",
                          r.get("checks_failed") or 0]
                         for r in rows]))
    parts.append(f"<script>{SORT_JS}</script></body></html>")
    return "\n".join(parts)


def write_report(root: str | Path, previous: str | Path | None = None, title: str | None = None) -> Path:
    """``root``/report.html from its index (and, given, a previous batch's folder)."""
    import json

    from .tasks import Task

    out = Output(Path(root))
    listed = out.root / "tasks.json"  # (the last run's tasks: as the index, not every row ever written)
    rows = out.read_rows([Task.from_dict(d) for d in json.loads(listed.read_text())] if listed.is_file() else None)
    prev = Output(Path(previous)).read_rows() if previous else None
    path = out.root / "report.html"
    atomic_write_text(path, render(rows, title or f"Batch {out.root.name}", prev))
    return path
