"""Trajectories record which robot of a sampling fleet collected them and with which weights version.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-15 18:30:00.000000
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0002'
down_revision: str | None = '0001'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

BATCH = 1000


def upgrade() -> None:
    op.add_column('trajectories', sa.Column('robot', sa.Integer(), nullable=True))
    op.add_column('trajectories', sa.Column('weights_version', sa.Integer(), nullable=True))
    if op.get_context().as_sql:  # offline SQL: a script has no rows to copy
        return
    # Trajectories stored before kept their weights version in info only: copy it into the column.
    trajectories = sa.table('trajectories', sa.column('id', sa.Integer()), sa.column('info', sa.JSON()),
                            sa.column('weights_version', sa.Integer()))
    connection = op.get_bind()
    last = 0
    while True:
        rows = connection.execute(sa.select(trajectories.c.id, trajectories.c.info).where(trajectories.c.id > last)
                                  .order_by(trajectories.c.id).limit(BATCH)).all()
        if not rows:
            break
        updates = [{'row_id': row.id, 'version': (row.info or {}).get('weights_version')} for row in rows]
        updates = [update for update in updates if isinstance(update['version'], int)]
        if updates:
            connection.execute(trajectories.update().where(trajectories.c.id == sa.bindparam('row_id'))
                               .values(weights_version=sa.bindparam('version')), updates)
        last = rows[-1].id


def downgrade() -> None:
    with op.batch_alter_table('trajectories') as batch:
        batch.drop_column('weights_version')
        batch.drop_column('robot')
