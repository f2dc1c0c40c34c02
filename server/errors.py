"""Client-facing errors with their HTTP status, raised by services and turned into JSON by the app."""

from __future__ import annotations

from fastapi import HTTPException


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
