"""Domain errors as HTTP answers: ``{"detail": message}`` with the error's status, and the schema that says so."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from server.errors import DomainError

ERROR_MESSAGE = {
    "title": "ErrorMessage",
    "type": "object",
    "properties": {"detail": {"type": "string", "title": "Detail"}},
    "required": ["detail"],
}


def install_error_handler(app: FastAPI) -> None:
    """Answer every ``DomainError`` a route or service raises with its status and ``{"detail": ...}``."""

    @app.exception_handler(DomainError)
    async def domain_error(request: Request, error: DomainError) -> JSONResponse:
        return JSONResponse(status_code=error.status, content={"detail": error.detail})


ERRORS = {
    401: "No credentials; or the session cookie is expired, revoked, or sent on a change (changes need the token).",
    403: "The bearer token belongs to no operator.",
    404: "An id in the path (or the body) names nothing.",
    409: "The resource is in the wrong state for this request.",
    413: "The request body (or the uploaded image's pixel count) is over the limit.",
    415: "The upload is of a type the lab does not read.",
    422: "The request is malformed, or well formed with content the lab refuses.",
    429: "Too many failed authentications from this address; `Retry-After` says in how many seconds to try again.",
}


def errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` for a route that can answer these error statuses besides those every route of its kind
    declares (``document_error_bodies`` adds the body schema)."""
    return {status: {"description": ERRORS[status]} for status in statuses}


def document_error_bodies(app: FastAPI) -> None:
    """Make ``/openapi.json`` declare every status a route can answer, each error with its body:
    401, 403 and 429 wherever an operator is asked for (the operation has a security requirement), 404
    wherever the path names a resource, 413 wherever there is a request body, and what routes declare
    themselves (409, 415, ...). An error body is ``{"detail": "message"}``; a 422 may instead be FastAPI's
    list of validation errors."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        schema = generate()
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        components["ErrorMessage"] = ERROR_MESSAGE
        message = {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorMessage"}}}
        either = {"anyOf": [{"$ref": "#/components/schemas/HTTPValidationError"},
                            {"$ref": "#/components/schemas/ErrorMessage"}]}
        for path, item in schema.get("paths", {}).items():
            for operation in item.values():
                responses = operation.setdefault("responses", {})
                statuses = set()
                if operation.get("security"):
                    statuses |= {401, 403, 429}
                if "{" in path:
                    statuses.add(404)
                if "requestBody" in operation:
                    statuses.add(413)
                for status in statuses:
                    responses.setdefault(str(status), {"description": ERRORS[status]})
                for status, response in responses.items():
                    if status == "422" and "content" in response:
                        response["content"]["application/json"]["schema"] = either
                    elif int(status) >= 400 and "content" not in response:
                        response["content"] = dict(message)
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]  # FastAPI's documented way to extend the schema
