"""Domain errors: what the lab refuses and why, raised by services and caught by every surface that calls them.

Each carries the HTTP ``status`` the API answers it with and a ``detail`` message; only the app
(``server.api.errors``) turns them into responses. The CLI, the jobs and the Viser view catch ``DomainError``.
"""

from __future__ import annotations


class DomainError(Exception):
    """A request the lab refuses for a reason its sender can act on."""

    status = 400

    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.detail = detail


class NotFound(DomainError):
    """404: the id names nothing."""

    status = 404


class Conflict(DomainError):
    """409: the resource is in the wrong state for this request."""

    status = 409


class Unprocessable(DomainError):
    """422: the request is well formed but its content is not acceptable."""

    status = 422


class TooLarge(DomainError):
    """413: an upload over the size or pixel limit."""

    status = 413


class UnsupportedMedia(DomainError):
    """415: an upload of a type the lab does not read."""

    status = 415
