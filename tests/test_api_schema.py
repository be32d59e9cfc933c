"""Schemathesis against the app's own OpenAPI schema: generated requests (fixed seed, bounded
examples per operation) never cause a server error, and every response conforms to the documented
statuses, headers and schemas."""

from __future__ import annotations

import tempfile

import pytest

schemathesis = pytest.importorskip("schemathesis", reason="schemathesis is in the 'test' extra (make test installs it)")
from hypothesis import HealthCheck, settings  # noqa: E402
from schemathesis.specs.openapi.checks import positive_data_acceptance  # noqa: E402

from studio.api import Settings, create_app  # noqa: E402

pytestmark = pytest.mark.slow  # (schemathesis over every route: make test-fast leaves them out)

APP = create_app(Settings(data_dir=tempfile.mkdtemp(prefix="hstudio-schemathesis-"), workers=1, queue_size=1))
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module", autouse=True)
def _stop_pool():
    yield
    factory = APP.state.jobs_factory
    factory().shutdown()


@schema.parametrize()
@settings(max_examples=15, derandomize=True, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
def test_api_conforms_to_its_schema(case):
    # every default check but "schema-valid data is accepted": a schema-valid upload of random bytes
    # is not a mesh, and the API is right to answer 422 (documented)
    case.call_and_validate(excluded_checks=[positive_data_acceptance])
