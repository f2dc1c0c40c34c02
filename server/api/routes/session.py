"""``/api/session``: trade the bearer token for the signed session cookie that images and the event stream carry."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response, status

from server.auth import SessionCookies
from server.deps import LabDep, OperatorDep
from server.schemas import OperatorPublic

router = APIRouter(prefix="/session", tags=["session"])
# Starlette types SameSite in lower case; the attribute is case-insensitive, and the documented contract spells it so.
STRICT: Any = "Strict"


@router.post("", response_model=OperatorPublic)
def open_session(request: Request, response: Response, lab: LabDep, operator: OperatorDep) -> OperatorPublic:
    """Set ``alan_session``: a signed, expiring cookie (not the token) that authenticates GET and HEAD under
    ``/api`` (``<img>`` sources, ``EventSource``), so that no long-lived token goes into a URL. Changes still
    need the ``Authorization`` header, which a cross-site page cannot send. Rotating or removing the token
    ends the cookie too (within the operator cache's lifetime)."""
    response.set_cookie(
        SessionCookies.NAME,
        lab.cookies.issue(operator),
        max_age=lab.cookies.lifetime_s,
        path="/api",
        secure=request.url.scheme == "https",
        httponly=True,
        samesite=STRICT,
    )
    return OperatorPublic.model_validate(operator)


@router.delete("", status_code=status.HTTP_204_NO_CONTENT, response_class=Response)
def close_session() -> Response:
    """Clear the session cookie (signing out). Needs no credentials: it only tells this browser to forget it."""
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    response.delete_cookie(SessionCookies.NAME, path="/api", httponly=True, samesite=STRICT)
    return response
