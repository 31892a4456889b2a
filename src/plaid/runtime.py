"""How a process runs, not what it computes: PyTorch's thread count for a stretch of work
(:func:`torch_threads`) and the handling of SIGINT and SIGTERM (:class:`SignalGuard`).

    with torch_threads(1):          # the env steps on one PyTorch thread ...
        with torch_threads(2):      # ... and the update on two
            algo.update()

    with SignalGuard() as guard:    # SIGINT or SIGTERM: stop at the next safe point
        while not guard.signal:
            work()

Torch is imported only when a thread count is set, so that the experiment grid can guard its
signals without it.
"""

from __future__ import annotations

import signal as _signal
import threading
from contextlib import contextmanager
from typing import Callable, Iterable, Iterator


@contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """PyTorch on ``n`` threads meanwhile (None: as it is), and the count it had before
    restored after. Products round by their thread count, so a fixed count gives the same
    digits whatever the caller's."""
    import torch

    before = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


STOP_SIGNALS = (_signal.SIGINT, _signal.SIGTERM)
"""The signals that ask a process to stop: Ctrl-C, and a scheduler's or a ``kill``'s."""


class SignalGuard:
    """Handles ``signals`` while installed (``with SignalGuard(...) as guard``, or
    :meth:`install` and :meth:`restore`), in place of the handlers the process had.

    The first ``defer`` signals are recorded, not raised: :attr:`signal` holds the first one's
    name (:attr:`count` how many came) for the code to stop where it can, such as at the end of
    an update, with a checkpoint. The next one raises ``KeyboardInterrupt`` at once, with the
    signal's name as its argument if ``named`` (``defer=0``: at the first). While ``active``
    (a callable) returns False, a signal is ignored. Only the main thread can install signal
    handlers: elsewhere the guard does nothing, and no signal reaches it."""

    def __init__(self, signals: Iterable[int] = STOP_SIGNALS, defer: int = 1,
                 named: bool = True, active: Callable[[], bool] | None = None):
        self.signals = tuple(signals)
        self.defer = int(defer)
        self.named = bool(named)
        self.active = active
        self.signal: str | None = None
        """The name of the first signal received (``SIGINT``), or None."""
        self.count = 0
        """Signals received (while active)."""
        self._previous: dict = {}

    def install(self) -> SignalGuard:
        """Put the guard's handler in place (in the main thread only); returns the guard."""
        if threading.current_thread() is threading.main_thread():
            for sig in self.signals:
                self._previous[sig] = _signal.signal(sig, self._handle)
        return self

    def restore(self) -> None:
        """Put back the handlers the guard replaced."""
        for sig, handler in self._previous.items():
            _signal.signal(sig, handler)
        self._previous = {}

    def __enter__(self) -> SignalGuard:
        return self.install()

    def __exit__(self, *exc) -> None:
        self.restore()

    def _handle(self, signum, frame) -> None:
        if self.active is not None and not self.active():
            return
        name = _signal.Signals(signum).name
        self.count += 1
        if self.count > self.defer:
            raise KeyboardInterrupt(name) if self.named else KeyboardInterrupt
        if self.signal is None:
            self.signal = name
