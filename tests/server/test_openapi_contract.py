"""The OpenAPI document as a client reads it: closed sets as enums, typed job parameters and headers, declared
errors, and a labelling round trip driven by the document alone (every answer checked against its schema)."""

from __future__ import annotations

import re
from typing import Any

import jsonschema_rs
import pytest

from core.catalog import catalog

from .conftest import add_run


class DocumentClient:
    """Calls operations named by (method, path template) as ``/openapi.json`` declares them, and checks that
    the answer's status is declared there and its JSON body matches the schema declared for that status."""

    def __init__(self, http, document: dict[str, Any]) -> None:
        self.http, self.document = http, document

    def operation(self, method: str, template: str) -> dict[str, Any]:
        operation = self.document["paths"].get(template, {}).get(method.lower())
        assert operation is not None, f"{method} {template} is not in the document"
        return operation

    def call(self, method: str, template: str, headers: dict[str, str] | None = None, body: Any = None,
             **path: Any) -> tuple[int, Any]:
        operation = self.operation(method, template)
        names = re.findall(r"{(\w+)}", template)
        declared = {parameter["name"] for parameter in operation.get("parameters", []) if parameter["in"] == "path"}
        assert set(names) == declared == set(path), (names, declared, path)
        if body is not None:
            self.validate(operation["requestBody"]["content"]["application/json"]["schema"], body)
        url = template.format(**path)
        response = self.http.request(method, url, headers=headers or {}, json=body)
        responses = operation["responses"]
        assert str(response.status_code) in responses, f"{method} {template} answered undeclared {response.status_code}"
        content = responses[str(response.status_code)].get("content", {})
        if "application/json" in content:
            payload = response.json()
            self.validate(content["application/json"]["schema"], payload)
            return response.status_code, payload
        return response.status_code, response.content

    def validate(self, schema: dict[str, Any], instance: Any) -> None:
        jsonschema_rs.validate({**schema, "components": self.document["components"]}, instance)


@pytest.fixture
def document(anonymous) -> dict[str, Any]:
    response = anonymous.get("/openapi.json")
    assert response.status_code == 200
    return response.json()


def test_a_labelling_round_trip_through_the_document(client, anonymous, lab, token, document):
    _, ids = add_run(lab, successes=(True, False))
    api = DocumentClient(client, document)
    bearer = {"Authorization": f"Bearer {token}"}
    status, me = api.call("POST", "/api/session", headers=bearer)
    assert status == 200
    status, page = api.call("GET", "/api/trajectories", headers=bearer)
    assert status == 200 and [item["id"] for item in page["items"]] == ids
    first = page["items"][0]["id"]
    status, label = api.call("PUT", "/api/trajectories/{trajectory_id}/label", headers=bearer,
                             body={"success": True, "note": "the door swung open"}, trajectory_id=first)
    assert status == 200 and label["labeller"] == me["name"] and label["success"] is True
    api.call("PUT", "/api/trajectories/{trajectory_id}/label", headers=bearer, body={"success": False},
             trajectory_id=first)
    status, current = api.call("GET", "/api/trajectories/{trajectory_id}/labels", headers=bearer, trajectory_id=first)
    assert status == 200 and [(entry["labeller"], entry["success"]) for entry in current] == [(me["name"], False)]
    status, history = api.call("GET", "/api/trajectories/{trajectory_id}/labels/history", headers=bearer,
                               trajectory_id=first)
    assert [entry["success"] for entry in history] == [True, False]
    status, detail = api.call("GET", "/api/trajectories/{trajectory_id}", headers=bearer, trajectory_id=first)
    assert detail["my_label"]["success"] is False
    # The errors are declared too, with their bodies.
    status, missing = api.call("PUT", "/api/trajectories/{trajectory_id}/label", headers=bearer, body={"success": True},
                               trajectory_id=10**9)
    assert status == 404 and "no trajectory" in missing["detail"]
    anonymous_api = DocumentClient(anonymous, document)
    status, refused = anonymous_api.call("PUT", "/api/trajectories/{trajectory_id}/label", body={"success": True},
                                         trajectory_id=first)
    assert status == 401 and "token" in refused["detail"]
    status, refused = anonymous_api.call("GET", "/api/trajectories/{trajectory_id}/labels", trajectory_id=first)
    assert status == 401


def test_a_fleet_runs_robots_as_the_document_declares_them(client, lab, token, document):
    import numpy as np

    from .conftest import make_trajectory

    run, _ = add_run(lab)
    rng = np.random.default_rng(0)
    for index, robot in enumerate((0, 1, 1)):
        trajectory = make_trajectory(rng)
        trajectory.info.update(robot=robot, weights_version=index)
        lab.store.append(run.id, index, trajectory)
    api, bearer = DocumentClient(client, document), {"Authorization": f"Bearer {token}"}
    status, listed = api.call("GET", "/api/runs", headers=bearer)
    assert status == 200 and [item["robots"] for item in listed] == [2]
    status, detail = api.call("GET", "/api/runs/{run_id}", headers=bearer, run_id=run.id)
    assert status == 200 and [(r["robot"], r["trajectories"], r["weights_version"]) for r in detail["robot_counts"]] == [
        (0, 1, 0), (1, 2, 2)]
    robot = document["components"]["schemas"]["RobotPublic"]
    assert set(robot["required"]) == {"robot", "trajectories", "weights_version"}


def test_closed_sets_are_enums_derived_from_the_catalog(document):
    schemas = document["components"]["schemas"]
    lab = catalog()
    for kitchen, targets in lab.targets.items():
        member = schemas[f"RunCreate{kitchen.capitalize()}"]["properties"]
        assert member["kitchen"]["const" if "const" in member["kitchen"] else "enum"] in (kitchen, [kitchen])
        assert member["target"]["enum"] == list(targets)
        assert schemas[f"GoalCapture{kitchen.capitalize()}"]["properties"]["target"]["enum"] == list(targets)
    run_create = schemas["RunCreate"]["properties"] if "RunCreate" in schemas else schemas["RunCreateKitchen1"]["properties"]
    assert run_create["preset"]["enum"] == list(lab.preset_names)
    listing = {parameter["name"]: parameter["schema"] for parameter in
               document["paths"]["/api/trajectories"]["get"]["parameters"]}
    assert listing["phase"]["anyOf"][0]["enum"] == ["random", "explore", "goal"]
    assert listing["order"]["enum"] == ["index", "change", "newest"]
    assert listing["method"]["anyOf"][0]["enum"] == list(lab.method_names)
    runs = {parameter["name"]: parameter["schema"] for parameter in document["paths"]["/api/runs"]["get"]["parameters"]}
    assert runs["kitchen"]["anyOf"][0]["enum"] == list(lab.kitchen_names)


def test_job_parameters_are_a_union_discriminated_by_kind(client, auth, document):
    body = document["paths"]["/api/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    assert body["discriminator"]["propertyName"] == "kind"
    assert set(body["discriminator"]["mapping"]) == {"segmenter", "reproduce"}
    reproduce = document["components"]["schemas"]["ReproduceParams"]
    assert reproduce["additionalProperties"] is False and "seeds" in reproduce["properties"]
    assert client.post("/api/jobs", json={"kind": "reproduce", "params": {"seeds": "three"}}, headers=auth).status_code == 422


def test_a_pair_the_schema_allows_is_accepted_and_one_it_does_not_is_refused(client, auth, document):
    for kitchen, targets in catalog().targets.items():
        for target in targets:
            body = {"kitchen": kitchen, "target": target, "method": "random", "start": False}
            assert client.post("/api/runs", json=body, headers=auth).status_code == 201, body
    crossed = client.post("/api/runs", json={"kitchen": "kitchen1", "target": "fridge", "method": "random"}, headers=auth)
    assert crossed.status_code == 422


def test_every_error_status_is_declared_with_its_body(document):
    for path, item in document["paths"].items():
        for method, operation in item.items():
            responses = operation["responses"]
            if operation.get("security"):
                assert {"401", "403", "429"} <= set(responses), (method, path)
            if "{" in path:
                assert "404" in responses, (method, path)
            if "requestBody" in operation:
                assert "413" in responses, (method, path)
            for status, response in responses.items():
                if int(status) >= 400:
                    assert "application/json" in response["content"], (method, path, status)
    assert "415" in document["paths"]["/api/goals"]["post"]["responses"]
    assert "409" in document["paths"]["/api/runs/{run_id}/resume"]["post"]["responses"]
    header = next(parameter for parameter in document["paths"]["/api/jobs/events"]["get"]["parameters"]
                  if parameter["name"] == "Last-Event-ID")
    assert header["in"] == "header" and header["schema"]["anyOf"][0]["type"] == "string"
