"""``/api/catalog``: public, read-only, documented, and exactly core's catalogue."""

from __future__ import annotations

import dataclasses
import json

from core.catalog import catalog


def test_catalog_is_cores_catalogue_without_a_token(client):
    response = client.get("/api/catalog")
    assert response.status_code == 200
    # Through JSON, core's tuples read as lists.
    assert response.json() == json.loads(json.dumps(dataclasses.asdict(catalog())))
    assert [kitchen["name"] for kitchen in response.json()["kitchens"]] == ["kitchen1", "kitchen2"]


def test_catalog_is_read_only_and_documented(client, auth):
    assert client.post("/api/catalog", headers=auth).status_code == 405
    operation = client.get("/openapi.json").json()["paths"]["/api/catalog"]
    assert set(operation) == {"get"}
    schema = operation["get"]["responses"]["200"]["content"]["application/json"]["schema"]
    assert schema == {"$ref": "#/components/schemas/CatalogPublic"}
