"""ALAN Lab's server: FastAPI app, job manager, Viser operator view and the ``alan`` CLI."""
