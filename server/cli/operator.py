"""``alan operator``: add operators (each gets a bearer token, shown once) and list them."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sqlalchemy.orm import Session


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "operator",
        help="manage the lab's operators and their tokens",
        description="Operators authenticate with 'Authorization: Bearer <token>'. Only a hash of each token "
        "is stored, so a token is printed once, when it is made.",
    )
    actions = parser.add_subparsers(dest="action", required=True)
    add = actions.add_parser("add", help="add an operator and print their new token once")
    add.add_argument("name", help="the operator's name (their labels carry it)")
    add.set_defaults(handler=_add)
    listing = actions.add_parser("list", help="list the operators")
    listing.set_defaults(handler=_list)


@contextmanager
def _session() -> Iterator[Session]:
    """One session on the lab's database; the engine is disposed on the way out (``server.lab.opened_database``)."""
    from server.lab import opened_database
    from server.settings import Settings
    from storage.db import session_factory

    with opened_database(Settings.from_env()) as engine, session_factory(engine)() as session:
        yield session


def _add(args: argparse.Namespace) -> int:
    from server.auth import add_operator

    try:
        with _session() as session:
            operator, token = add_operator(session, args.name)
    except ValueError as error:
        print(f"alan operator add: {error}", file=sys.stderr)
        return 1
    print(f"operator {operator.name!r} added; their token (shown only now):", file=sys.stderr)
    print(token)
    return 0


def _list(args: argparse.Namespace) -> int:
    from storage import crud

    with _session() as session:
        for operator in crud.list_operators(session):
            print(f"{operator.id}\t{operator.name}\tcreated {operator.created_at.isoformat()}")
    return 0
