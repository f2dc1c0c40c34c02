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


def document_error_bodies(app: FastAPI) -> None:
    """Make ``/openapi.json`` tell the truth about 422: besides FastAPI's list of validation errors, the
    API answers ``{"detail": "message"}`` when a well-formed request's content is refused (``Unprocessable``)."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        schema = generate()
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        if "ErrorMessage" not in components:
            components["ErrorMessage"] = ERROR_MESSAGE
            either = {"anyOf": [{"$ref": "#/components/schemas/HTTPValidationError"},
                                {"$ref": "#/components/schemas/ErrorMessage"}]}
            for path in schema.get("paths", {}).values():
                for operation in path.values():
                    refused = operation.get("responses", {}).get("422", {}).get("content", {}).get("application/json")
                    if refused is not None:
                        refused["schema"] = either
        return schema

    app.openapi = openapi  # type: ignore[method-assign]  # FastAPI's documented way to extend the schema
