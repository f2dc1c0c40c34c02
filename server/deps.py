"""The request dependencies, in one place: the lab, database sessions, the trajectory store, the operator."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from server.auth import authenticate
from server.lab import Lab
from storage.models import Operator
from storage.store import TrajectoryStore

bearer = HTTPBearer(auto_error=False, description="An operator token: `Authorization: Bearer <token>`.")


def get_lab(request: Request) -> Lab:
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


def get_store(lab: LabDep) -> TrajectoryStore:
    return lab.store


StoreDep = Annotated[TrajectoryStore, Depends(get_store)]


def get_operator(
    lab: LabDep, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]
) -> Operator:
    """The calling operator; 401 without a bearer token, 403 with one that matches nobody."""
    if credentials is None or not credentials.credentials:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            "an operator token is required: Authorization: Bearer <token>",
            headers={"WWW-Authenticate": "Bearer"},
        )
    with lab.read_sessions() as session:
        operator = authenticate(session, credentials.credentials)
    if operator is None:
        raise HTTPException(status.HTTP_403_FORBIDDEN, "this token belongs to no operator")
    return operator


OperatorDep = Annotated[Operator, Depends(get_operator)]


def get_optional_operator(
    lab: LabDep, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]
) -> Operator | None:
    """The calling operator on a read endpoint that personalises its answer; None without a token."""
    if credentials is None or not credentials.credentials:
        return None
    return get_operator(lab, credentials)


OptionalOperatorDep = Annotated[Operator | None, Depends(get_optional_operator)]
