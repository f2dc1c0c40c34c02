"""Alembic environment: runs the package's migrations on the connection ``storage.db.upgrade`` hands over."""

from __future__ import annotations

from typing import Literal

import sqlalchemy as sa
from alembic import context
from alembic.autogenerate.api import AutogenContext

from storage.db import make_engine
from storage.models import Base, UtcDateTime


def render_item(kind: str, item: object, autogen_context: AutogenContext) -> str | Literal[False]:
    # Revisions should not import the models: UtcDateTime is stored as a plain aware DateTime.
    if kind == "type" and isinstance(item, UtcDateTime):
        return "sa.DateTime(timezone=True)"
    return False


def run_migrations(connection: sa.Connection) -> None:
    # Batch mode lets later revisions ALTER tables on SQLite by copying them.
    context.configure(
        connection=connection,
        target_metadata=Base.metadata,
        render_as_batch=connection.dialect.name == "sqlite",
        compare_type=True,
        render_item=render_item,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_offline(url: str | None) -> None:
    # Offline mode prints the SQL a revision would run (``alembic upgrade head --sql``) on any dialect.
    context.configure(url=url, target_metadata=Base.metadata, literal_binds=True, render_item=render_item)
    with context.begin_transaction():
        context.run_migrations()


connection = context.config.attributes.get("connection")
if context.is_offline_mode():
    run_migrations_offline(context.config.get_main_option("sqlalchemy.url"))
elif connection is not None:
    run_migrations(connection)
else:
    url = context.config.get_main_option("sqlalchemy.url")
    assert url is not None, "storage.db.alembic_config names the database"
    with make_engine(url).begin() as own_connection:
        run_migrations(own_connection)
