"""Alembic migrations of the lab database (run by ``storage.db.upgrade``)."""
