"""PyTorch's thread count for a stretch of work, and the guard of SIGINT and SIGTERM
(``plaid.runtime``)."""

from __future__ import annotations

import signal
import threading

import pytest
import torch

from plaid.runtime import SignalGuard, torch_threads


def test_torch_threads_sets_the_count_and_restores_the_one_before():
    before = torch.get_num_threads()
    with torch_threads(3):
        assert torch.get_num_threads() == 3
        with torch_threads(None):  # as it is
            assert torch.get_num_threads() == 3
        with torch_threads(1):
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 3
    assert torch.get_num_threads() == before
    with pytest.raises(ZeroDivisionError), torch_threads(2):
        1 / 0
    assert torch.get_num_threads() == before


@pytest.fixture
def handlers():
    """The SIGINT and SIGTERM handlers, put back after the test."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield saved
    for sig, handler in saved.items():
        signal.signal(sig, handler)


def test_the_first_signal_is_recorded_and_a_second_raises(handlers):
    with SignalGuard(named=False) as guard:
        assert guard.signal is None
        signal.raise_signal(signal.SIGTERM)
        assert (guard.signal, guard.count) == ("SIGTERM", 1)
        with pytest.raises(KeyboardInterrupt) as err:
            signal.raise_signal(signal.SIGINT)
        assert err.value.args == () and guard.signal == "SIGTERM"
    assert {sig: signal.getsignal(sig) for sig in handlers} == handlers


def test_a_guard_that_defers_none_raises_at_once_with_the_signal_s_name(handlers):
    with SignalGuard(defer=0) as guard:
        with pytest.raises(KeyboardInterrupt) as err:
            signal.raise_signal(signal.SIGTERM)
        assert err.value.args == ("SIGTERM",) and guard.count == 1


def test_a_guard_ignores_signals_while_inactive_and_guards_only_its_signals(handlers):
    running = []
    guard = SignalGuard((signal.SIGINT,), defer=0, active=lambda: bool(running)).install()
    try:
        signal.raise_signal(signal.SIGINT)  # idle: ignored
        assert guard.count == 0 and signal.getsignal(signal.SIGTERM) is handlers[signal.SIGTERM]
        running.append(1)
        with pytest.raises(KeyboardInterrupt, match="SIGINT"):
            signal.raise_signal(signal.SIGINT)
    finally:
        guard.restore()
    assert signal.getsignal(signal.SIGINT) is handlers[signal.SIGINT]


def test_outside_the_main_thread_a_guard_installs_nothing(handlers):
    guards = []

    def make():
        with SignalGuard() as guard:
            guards.append((guard, dict((s, signal.getsignal(s)) for s in handlers)))

    thread = threading.Thread(target=make)
    thread.start()
    thread.join()
    guard, during = guards[0]
    assert during == handlers and guard.signal is None
