"""``alan operator``: add operators (each gets a bearer token, shown once) and list them."""

from __future__ import annotations

import argparse
import sys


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


def _sessions():
    from server.lab import open_database
    from server.settings import Settings
    from storage.db import session_factory

    engine = open_database(Settings.from_env())
    return engine, session_factory(engine)


def _add(args: argparse.Namespace) -> int:
    from server.auth import add_operator

    engine, sessions = _sessions()
    try:
        with sessions() as session:
            operator, token = add_operator(session, args.name)
    except ValueError as error:
        print(f"alan operator add: {error}", file=sys.stderr)
        return 1
    finally:
        engine.dispose()
    print(f"operator {operator.name!r} added; their token (shown only now):", file=sys.stderr)
    print(token)
    return 0


def _list(args: argparse.Namespace) -> int:
    from storage import crud

    engine, sessions = _sessions()
    with sessions() as session:
        for operator in crud.list_operators(session):
            print(f"{operator.id}\t{operator.name}\tcreated {operator.created_at.isoformat()}")
    engine.dispose()
    return 0
