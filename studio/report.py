"""Grasp results as plain data: the ``hstudio grasps --json`` document (docs/grasps-json.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .gc5 import TERMS, ScoredGrasps
from .grasps.candidates import REJECT_REASONS
from .objects import atomic_write_text

SCHEMA_VERSION = "1.0"


def _r(x, nd=6):
    """Round arrays to nested lists of finite floats (NaN/inf are refused, never written)."""
    a = np.asarray(x, float)
    if not np.all(np.isfinite(a)):
        raise ValueError("refusing to export non-finite numbers")
    return np.round(a, nd).tolist()


def grasps_document(obj, scored: ScoredGrasps, *, top: int | None = None, include_infeasible: bool = True) -> dict:
    c = scored.candidates
    idx = scored.order if include_infeasible else scored.order[: int(scored.feasible.sum())]
    if top is not None:
        idx = idx[:top]
    rows = []
    for rank, i in enumerate(idx, start=1):
        rows.append({
            "rank": rank, "id": int(i), "site": int(c.site_ids[i]),
            "T_object_tcp": _r(c.Ts_object_tcp[i]), "width": round(float(c.widths[i]), 6),
            "contacts_object": _r(c.contacts[i]), "normals_object": _r(c.normals[i]),
            "facet_ids": [int(v) for v in c.facet_ids[i]],
            "angle_deg": round(math.degrees(float(c.angles[i])), 3),
            "backoff": round(float(c.backoff[i]), 6),
            "scores": {**{t: round(float(scored.terms[i, k]), 4) for k, t in enumerate(TERMS)},
                       "total": round(float(scored.total[i]), 4)},
            "breakdown": {k: round(float(v[i]), 4) for k, v in scored.breakdown.items()},
            "feasible": bool(scored.feasible[i]), "reason": str(scored.reasons[i]),
            "human_site_C": _r(scored.human.C[i]), "robot_site_A": _r(scored.human.A[i]),
        })
    rej = {r: int(np.sum(c.rejected_reasons == k)) for k, r in enumerate(REJECT_REASONS)}
    return {
        "schema_version": SCHEMA_VERSION, "object": obj.name, "gripper": c.gripper.name,
        "faces": int(len(obj.mesh.faces)), "weights": dict(zip(TERMS, _r(scored.weights))),
        "included_terms": list(scored.included), "direction_object": _r(scored.direction),
        "up_object": _r(scored.up), "candidates": len(c), "feasible": int(scored.feasible.sum()),
        "grasps": rows, "funnel": c.funnel.to_list(), "rejected_poses": rej,
        "timing": {k: round(v, 5) for k, v in c.timing.items()},
    }


def write_json(path: Path, doc: dict) -> None:
    atomic_write_text(Path(path), json.dumps(doc, indent=1, allow_nan=False))
