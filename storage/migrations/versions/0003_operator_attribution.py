"""Runs, goals and jobs record the operator who created them (their name, as labels record their labeller).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-18 10:40:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0003'
down_revision: str | None = '0002'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

TABLES = ('runs', 'goals', 'jobs')


def upgrade() -> None:
    # Rows stored before keep NULL: who made them was never recorded (the command line records NULL too).
    for table in TABLES:
        op.add_column(table, sa.Column('operator', sa.String(length=64), nullable=True))
        op.create_index(f'ix_{table}_operator', table, ['operator'])


def downgrade() -> None:
    for table in TABLES:
        op.drop_index(f'ix_{table}_operator', table_name=table)
        with op.batch_alter_table(table) as batch:
            batch.drop_column('operator')
