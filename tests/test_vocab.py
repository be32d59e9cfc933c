"""Typed vocabularies: GC5's refusals carry a code beside their prose (and the part they name),
reach answers with status codes, a path failure's kind is its check's, and the API's job schema
knows every state and status a job can end in — 'timeout' included."""

from __future__ import annotations

import numpy as np
import pytest

from studio import compute_grasps, load_object
from studio.gc5 import REJECT_CODES, score_grasps
from studio.grasps.document import grasps_document


@pytest.fixture(scope="module")
def knife():
    obj = load_object("kitchen_knife")
    return obj, score_grasps(obj, compute_grasps(obj))


def test_every_refusal_has_a_code_and_names_its_part(knife):
    obj, s = knife
    assert (~s.feasible).any() and s.feasible.any()
    assert set(s.codes[s.feasible]) == {""} and set(s.reject_parts[s.feasible]) == {""}
    assert set(s.codes[~s.feasible]) <= set(REJECT_CODES)
    for reason, code, part in zip(s.reasons[~s.feasible], s.codes[~s.feasible], s.reject_parts[~s.feasible]):
        assert (f"'{part}'" in reason) if part else code == "over_payload"
        assert code.rsplit("_", 1)[-1] in reason


def test_the_grasp_document_carries_the_codes(knife):
    obj, s = knife
    rows = grasps_document(obj, s)["grasps"]
    assert {r["reason_code"] for r in rows if r["feasible"]} == {""}
    assert all(r["reason_code"] in REJECT_CODES for r in rows if not r["feasible"])


def test_an_annotations_hazard_count_is_the_codes_count(knife):
    from studio.objects.annotate import part_effects

    obj, s = knife
    effects = part_effects(obj, s.candidates, s)
    for p in obj.parts_with_role("hazard"):
        n = int(((s.codes == "receiver_site_on_hazard") & (s.reject_parts == p.name)).sum())
        assert effects[p.name][0] == n
        assert n == sum(f"hazard part '{p.name}'" in r for r in s.reasons)  # the prose agrees


def test_a_refusal_added_later_keeps_the_first_code(knife):
    obj, s = knife
    everything = np.ones(len(s), bool)
    t = s.refusing(everything, "fingers on functional part 'x'", "fingers_on_functional", "x")
    assert not t.feasible.any()
    assert (t.codes[~s.feasible] == s.codes[~s.feasible]).all()
    assert set(t.codes[s.feasible]) == {"fingers_on_functional"} and set(t.reject_parts[s.feasible]) == {"x"}


def test_reach_answers_with_codes():
    from studio.geometry import make_T
    from studio.world.reach import STATUSES, can_reach
    from studio.world.scene import load_scene

    sc = load_scene("default")
    far = can_reach(sc, "left", make_T(np.eye(3), [1.5, 0, 1.0]))
    assert far.status == "no_ik" and far.status in STATUSES and not far.ok


def test_the_job_schema_knows_timeout(tmp_path):
    from studio.api import Settings, create_app
    from studio.serving.jobs import JOB_STATUSES, STATES

    schema = create_app(Settings(data_dir=tmp_path)).openapi()["components"]["schemas"]["JobOut"]
    status = schema["properties"]["status"]
    enum = next(x["enum"] for x in status.get("anyOf", [status]) if "enum" in x)
    assert "timeout" in enum and set(enum) == set(JOB_STATUSES)
    assert set(schema["properties"]["state"]["enum"]) == set(STATES)
