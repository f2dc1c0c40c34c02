"""Client-facing errors with their HTTP status, raised by services and turned into JSON by the app."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, HTTPException

ERROR_MESSAGE = {
    "title": "ErrorMessage",
    "type": "object",
    "properties": {"detail": {"type": "string", "title": "Detail"}},
    "required": ["detail"],
}


class NotFound(HTTPException):
    """404: the id names nothing."""

    def __init__(self, detail: str) -> None:
        super().__init__(404, detail)


class Conflict(HTTPException):
    """409: the resource is in the wrong state for this request."""

    def __init__(self, detail: str) -> None:
        super().__init__(409, detail)


class Unprocessable(HTTPException):
    """422: the request is well formed but its content is not acceptable."""

    def __init__(self, detail: str) -> None:
        super().__init__(422, detail)


class TooLarge(HTTPException):
    """413: an upload over the size or pixel limit."""

    def __init__(self, detail: str) -> None:
        super().__init__(413, detail)


class UnsupportedMedia(HTTPException):
    """415: an upload of a type the lab does not read."""

    def __init__(self, detail: str) -> None:
        super().__init__(415, detail)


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

    app.openapi = openapi
