"""Schemathesis against the OpenAPI document: whatever a client sends, the answer is never a 500."""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error

from .conftest import add_run

EXAMPLES = 12


def test_no_request_makes_a_server_error(client, lab, auth):
    # A little data, so that some generated ids name something.
    add_run(lab, successes=(True, False))
    # Left out: operations that start long real work in the background (exploration, segmenter
    # training, the expert's capture run) and the unbounded event stream; their error paths have
    # their own tests.
    schema = (
        schemathesis.openapi.from_asgi("/openapi.json", client.app)
        .exclude(method="POST", path="/api/runs")
        .exclude(method="POST", path="/api/jobs")
        .exclude(method="POST", path="/api/goals/capture")
        .exclude(path="/api/jobs/events")
        .exclude(path_regex=r"^/api/runs/\{run_id\}/(start|resume)$")
    )
    checked = []
    for result in schema.get_all_operations():
        operation = result.ok()

        @given(case=operation.as_strategy())
        @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)
        def no_server_error(case) -> None:
            case.call_and_validate(headers=auth, checks=[not_a_server_error])

        no_server_error()
        checked.append(operation.label)
    assert len(checked) >= 20, checked
