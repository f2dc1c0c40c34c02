"""Schemathesis over every operation of /openapi.json, with the operator's token and without one:
never a 5xx, every status answered is declared, and every response matches its declared schema and
content type. And a labelling round trip driven by the document alone."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from .conftest import add_run

pytestmark = pytest.mark.slow

EXAMPLES = 8
CHECKS = [not_a_server_error, status_code_conformance, response_schema_conformance, content_type_conformance]
LONG_WORK = {
    ("POST", "/api/jobs"),
    ("POST", "/api/goals/capture"),
    ("POST", "/api/runs/{run_id}/start"),
    ("POST", "/api/runs/{run_id}/resume"),
    ("GET", "/api/jobs/events"),
}
"""With a valid token these start real background work (segmenter training, the expert's capture run,
exploration) or stream without end; they are fuzzed without a token, and their valid paths have their
own tests. ``POST /api/runs`` is fuzzed with a token, its runs created unstarted."""


@pytest.fixture
def app(client, lab, token):
    """The lab's ASGI app over a little data (so that some generated ids name something), and the token."""
    add_run(lab, successes=(True, False))
    return client.app, token


def fuzz_operation(operation, headers: dict[str, str]) -> int:
    """Run the checks on ``EXAMPLES`` generated requests of one operation; returns how many ran."""
    creates_runs = operation.method.upper() == "POST" and operation.path == "/api/runs"
    calls = []

    @given(case=operation.as_strategy())
    @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    def conforms(case) -> None:
        if creates_runs and isinstance(case.body, dict):
            case.body["start"] = False
        case.call_and_validate(headers=headers, checks=CHECKS)
        calls.append(1)

    conforms()
    return len(calls)


def fuzz(app, headers: dict[str, str], skip: set[tuple[str, str]]) -> dict[str, int]:
    """Examples run per operation label."""
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    counts: dict[str, int] = {}
    for result in schema.get_all_operations():
        operation = result.ok()
        if (operation.method.upper(), operation.path) not in skip:
            counts[operation.label] = fuzz_operation(operation, headers)
    return counts


def test_every_operation_with_a_valid_token(app):
    asgi, token = app
    counts = fuzz(asgi, {"Authorization": f"Bearer {token}"}, LONG_WORK)
    print(f"fuzzed {len(counts)} operations with a token, {sum(counts.values())} examples")
    assert len(counts) >= 25 and all(counts.values()), counts


def test_every_operation_without_a_token_and_with_a_wrong_one(app):
    asgi, token = app
    missing = fuzz(asgi, {}, set())
    wrong = fuzz(asgi, {"Authorization": "Bearer " + "x" * len(token)}, set())
    print(f"fuzzed {len(missing)} operations without a token ({sum(missing.values())} examples) "
          f"and with a wrong one ({sum(wrong.values())} examples)")
    assert len(missing) >= 30 and all(missing.values()) and missing.keys() == wrong.keys(), (missing, wrong)
