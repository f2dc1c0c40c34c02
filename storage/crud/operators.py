"""Operators: create with a fresh token (only its SHA-256 is stored), find by token, rotate, remove."""

from __future__ import annotations

import hashlib
import hmac
import secrets

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.db import rows_affected
from storage.models import Operator


def new_token() -> str:
    """A fresh bearer token with 256 bits of entropy."""
    return secrets.token_urlsafe(32)


def hash_token(token: str) -> str:
    """Hex SHA-256 of a token; tokens are random, so an unsalted fast hash is enough."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def create_operator(session: Session, name: str, token: str | None = None) -> tuple[Operator, str]:
    """A new operator and their token (returned once, never stored). ValueError when the name is taken."""
    if session.scalar(sa.select(Operator.id).where(Operator.name == name)) is not None:
        raise ValueError(f"operator {name!r} already exists")
    token = token or new_token()
    operator = Operator(name=name, token_hash=hash_token(token))
    session.add(operator)
    session.commit()
    return operator, token


def operator_by_token(session: Session, token: str) -> Operator | None:
    """The operator owning ``token``, or None."""
    digest = hash_token(token)
    operator = session.scalar(sa.select(Operator).where(Operator.token_hash == digest))
    if operator is None or not hmac.compare_digest(operator.token_hash, digest):
        return None
    return operator


def get_operator(session: Session, name: str) -> Operator | None:
    return session.scalar(sa.select(Operator).where(Operator.name == name))


def list_operators(session: Session) -> list[Operator]:
    return list(session.scalars(sa.select(Operator).order_by(Operator.name)))


def rotate_token(session: Session, name: str) -> str:
    """Give the operator a new token (the old one stops working); returns it."""
    operator = get_operator(session, name)
    if operator is None:
        raise KeyError(f"no operator {name!r}")
    token = new_token()
    operator.token_hash = hash_token(token)
    session.commit()
    return token


def delete_operator(session: Session, name: str) -> bool:
    deleted = rows_affected(session, sa.delete(Operator).where(Operator.name == name))
    session.commit()
    return bool(deleted)
