"""ALAN Lab's storage: SQLAlchemy models, migrations, codecs and the trajectory store."""
