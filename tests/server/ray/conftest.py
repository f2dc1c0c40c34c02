"""One local Ray cluster (2 CPUs) per test module, its session files under the module's temporary directory."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def ray_cluster(tmp_path_factory):
    """A local cluster started through ``server.services.cluster.connected`` (as ``--ray`` with no address
    starts one) and shut down after the module; the ``RayCluster`` that the module's work is given."""
    from server.services.cluster import RayCluster, connected

    # A short directory: Ray's socket paths under it must stay within the 107 bytes a Unix socket allows.
    cluster = RayCluster(local_cpus=2, temp_dir=tmp_path_factory.mktemp("ray"), object_store_bytes=100 * 2**20)
    with connected(cluster):
        yield cluster


@pytest.fixture
def lab_data(tmp_path, install_segmenter):
    """``lab_data(name)``: a data directory under the test's tmp_path holding the tests' tiny segmenter, and
    an engine on its migrated SQLite store (the file every Ray worker opens by its URL)."""
    from storage.db import make_engine, upgrade

    engines = []

    def make(name: str, url: str | None = None):
        """``url``: the store's URL instead of the data directory's SQLite file (a PostgreSQL database)."""
        data_dir = tmp_path / name
        install_segmenter(data_dir)
        engine = make_engine(url or f"sqlite:///{data_dir / 'alan.db'}")
        upgrade(engine)
        engines.append(engine)
        return data_dir, engine

    yield make
    for engine in engines:
        engine.dispose()
