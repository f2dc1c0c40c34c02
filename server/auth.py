"""Operator authentication: the first operator's token on first start, and checking a presented token."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage import crud
from storage.models import Operator

FIRST_OPERATOR = "operator"


def authenticate(session: Session, token: str) -> Operator | None:
    """The operator owning ``token``, or None: looked up by SHA-256, confirmed in constant time."""
    return crud.operator_by_token(session, token)


def add_operator(session: Session, name: str) -> tuple[Operator, str]:
    """Create an operator and return it with its token, which is never stored or shown again."""
    name = name.strip()
    if not name or len(name) > 64:
        raise ValueError("an operator name is 1 to 64 characters")
    return crud.create_operator(session, name)


def ensure_first_operator(session: Session, token_path: Path) -> str | None:
    """On a lab's first start, create the first operator and write its token to ``token_path`` (mode 0600).

    Returns the new token (the caller prints it once), or None when operators already exist.
    """
    if session.scalar(sa.select(sa.func.count()).select_from(Operator)):
        return None
    _, token = add_operator(session, FIRST_OPERATOR)
    token_path.parent.mkdir(parents=True, exist_ok=True)
    descriptor = os.open(token_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w") as handle:
        handle.write(token + "\n")
    return token


def announce_first_token(token: str, token_path: Path) -> None:
    """Print the first token once, to the terminal that started the lab (never to the log)."""
    print(f"ALAN Lab: first operator token (also in {token_path}):\n  {token}", file=sys.stderr, flush=True)
