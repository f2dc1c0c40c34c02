"""The request dependencies, in one place: the lab, database sessions, the trajectory store, the operator."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.concurrency import run_in_threadpool
from fastapi.security import APIKeyCookie, HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from server.auth import AuthenticatedOperator, SessionCookies
from server.lab import Lab
from storage.store import TrajectoryStore

bearer = HTTPBearer(auto_error=False, description="An operator token: `Authorization: Bearer <token>`.")
session_cookie = APIKeyCookie(
    name=SessionCookies.NAME,
    auto_error=False,
    description="The signed, expiring session cookie that `POST /api/session` sets; it authenticates reads "
    "(GET and HEAD: images, the event stream) only. Mutations need the bearer token.",
)
READS = frozenset({"GET", "HEAD"})


async def get_lab(request: Request) -> Lab:
    return request.app.state.lab


LabDep = Annotated[Lab, Depends(get_lab)]


def get_session(lab: LabDep) -> Iterator[Session]:
    """A write session; handlers commit what they change (before starting jobs that read it),
    anything uncommitted is rolled back when the request ends."""
    with lab.sessions() as session:
        yield session


def get_read_session(lab: LabDep) -> Iterator[Session]:
    """A read-only session, which never waits for SQLite's write lock."""
    with lab.read_sessions() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session)]
ReadSessionDep = Annotated[Session, Depends(get_read_session)]


async def get_store(lab: LabDep) -> TrajectoryStore:
    return lab.store


StoreDep = Annotated[TrajectoryStore, Depends(get_store)]


def client_address(request: Request) -> str:
    """The address failed attempts are counted against (the proxy's forwarded one behind a trusted proxy)."""
    return request.client.host if request.client is not None else "unknown"


def _unauthorized(detail: str) -> HTTPException:
    return HTTPException(status.HTTP_401_UNAUTHORIZED, detail, headers={"WWW-Authenticate": "Bearer"})


async def get_operator(
    request: Request,
    lab: LabDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
    cookie: Annotated[str | None, Depends(session_cookie)],
) -> AuthenticatedOperator:
    """The calling operator. A bearer token authenticates any request, the session cookie a read only.
    401 without credentials (or with a cookie that is expired, revoked or on a mutation), 403 with a token
    that matches nobody, 429 once the caller's address has failed too often.

    A token known to the operator cache costs no database read; only a cache miss goes to a worker thread.
    """
    address = client_address(request)
    wait = lab.failures.retry_after(address)
    if wait > 0:
        seconds = math.ceil(wait)
        raise HTTPException(
            status.HTTP_429_TOO_MANY_REQUESTS,
            f"too many failed authentications from {address}: try again in {seconds} s",
            headers={"Retry-After": str(seconds)},
        )
    if credentials is not None and credentials.credentials:
        token = credentials.credentials
        operator = lab.operators.cached_token(token) or await run_in_threadpool(lab.operators.by_token, token)
        if operator is None:
            lab.failures.failed(address)
            raise HTTPException(status.HTTP_403_FORBIDDEN, "this token belongs to no operator")
        return operator
    if cookie:
        if request.method not in READS:
            raise _unauthorized("the session cookie authenticates reads only: changes need "
                                "Authorization: Bearer <token>")
        # A forged cookie would have to break HMAC-SHA256, so cookie failures are not counted against the address.
        operator_id = lab.cookies.claimed_id(cookie)
        if operator_id is not None:
            known, operator = lab.operators.cached_id(operator_id)
            if not known:
                operator = await run_in_threadpool(lab.operators.by_id, operator_id)
            if lab.cookies.verify(cookie, operator):
                assert operator is not None
                return operator
        raise _unauthorized("the session cookie is invalid, expired or revoked: sign in again (POST /api/session)")
    raise _unauthorized("an operator token is required: Authorization: Bearer <token>")


OperatorDep = Annotated[AuthenticatedOperator, Depends(get_operator)]
