"""``StopOnSignal``: the first SIGINT/SIGTERM asks the run to stop, the second interrupts, the old handlers return."""

from __future__ import annotations

import signal

import pytest

from server.cli._stopping import StopOnSignal


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_first_signal_requests_a_stop_and_the_second_interrupts(signum, capsys):
    before = signal.getsignal(signum)
    with StopOnSignal("run 7") as stop:
        assert not stop()
        signal.raise_signal(signum)
        assert stop()
        assert f"{signal.Signals(signum).name}: stopping run 7 at its next safe point" in capsys.readouterr().err
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signum)
    assert signal.getsignal(signum) is before


def test_outside_the_main_thread_it_installs_nothing():
    import threading

    seen: list[object] = []

    def body() -> None:
        with StopOnSignal("run 1") as stop:
            seen.append((signal.getsignal(signal.SIGTERM), stop()))

    thread = threading.Thread(target=body)
    thread.start()
    thread.join()
    assert seen == [(signal.getsignal(signal.SIGTERM), False)]
