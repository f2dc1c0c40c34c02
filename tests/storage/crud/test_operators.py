"""Operators: tokens are returned once and only their SHA-256 is stored."""

from __future__ import annotations

import hashlib

import pytest
import sqlalchemy as sa

from storage import crud
from storage.models import Operator


def test_create_and_authenticate(session):
    operator, token = crud.create_operator(session, "ada")
    stored = session.execute(sa.select(Operator.name, Operator.token_hash)).all()
    assert stored == [("ada", hashlib.sha256(token.encode()).hexdigest())]
    assert token not in stored[0][1]
    assert crud.operator_by_token(session, token).id == operator.id
    assert crud.operator_by_token(session, token + "x") is None
    with pytest.raises(ValueError, match="exists"):
        crud.create_operator(session, "ada")


def test_rotate_list_delete(session):
    _, old = crud.create_operator(session, "ada")
    crud.create_operator(session, "bob", token="chosen-token")
    assert crud.operator_by_token(session, "chosen-token").name == "bob"
    new = crud.rotate_token(session, "ada")
    assert new != old and crud.operator_by_token(session, old) is None
    assert crud.operator_by_token(session, new).name == "ada"
    assert [o.name for o in crud.list_operators(session)] == ["ada", "bob"]
    assert crud.delete_operator(session, "bob") and crud.get_operator(session, "bob") is None
    with pytest.raises(KeyError):
        crud.rotate_token(session, "carol")
