"""20 threads labelling while another appends trajectories: no "database is locked", nothing lost."""

from __future__ import annotations

import threading

import numpy as np
import sqlalchemy as sa

from storage import crud
from storage.models import Label, LabelRevision
from tests.storage.factories import make_trajectory

LABELLERS = 20
TRAJECTORIES = 5
APPENDS = 10


def test_labels_and_appends_in_parallel(engine, sessions, store, run, rng):
    targets = [
        store.append(run.id, index, make_trajectory(rng, steps=4, size=32)) for index in range(TRAJECTORIES)
    ]
    errors: list[BaseException] = []
    start = threading.Barrier(LABELLERS + 1)

    def labeller(number: int) -> None:
        try:
            start.wait()
            with sessions() as session:
                # Each labeller labels every trajectory twice: the second verdict must replace the first.
                for round_ in range(2):
                    for trajectory_id in targets:
                        verdict = (number + trajectory_id + round_) % 2 == 0
                        crud.set_label(
                            session, trajectory_id, f"operator-{number}", verdict, note=f"round {round_}"
                        )
        except BaseException as error:  # noqa: BLE001 - collected and asserted empty below
            errors.append(error)

    def appender() -> None:
        try:
            start.wait()
            local = np.random.default_rng(1)
            for index in range(TRAJECTORIES, TRAJECTORIES + APPENDS):
                store.append(run.id, index, make_trajectory(local, steps=4, size=32))
        except BaseException as error:  # noqa: BLE001 - collected and asserted empty below
            errors.append(error)

    threads = [threading.Thread(target=labeller, args=(number,)) for number in range(LABELLERS)]
    threads.append(threading.Thread(target=appender))
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()

    assert errors == [], errors
    assert store.count(run.id) == TRAJECTORIES + APPENDS
    with sessions() as session:
        assert session.scalar(sa.select(sa.func.count()).select_from(Label)) == LABELLERS * TRAJECTORIES
        assert (
            session.scalar(sa.select(sa.func.count()).select_from(LabelRevision))
            == 2 * LABELLERS * TRAJECTORIES
        )
        for number in range(LABELLERS):
            for trajectory_id in targets:
                label = crud.get_label(session, trajectory_id, f"operator-{number}")
                assert label.success == ((number + trajectory_id + 1) % 2 == 0)
                assert label.note == "round 1"
