"""Wall time a system spends in its own callbacks during a run (the loop's breakdown by system).

A Python system's event callback wrapped by :meth:`BusyTime.timed` adds its duration to ``seconds``; the
runner reports each system's total per simulated millisecond (``loop_us_per_ms`` in ``summary.json``), and
``drake-lipm bench`` adds the plant's own step to it. Two ``perf_counter`` calls cost about 0.1 µs a tick.
"""

from __future__ import annotations

import time


class BusyTime:
    """Accumulated wall time (``seconds``) and count (``calls``) of the callbacks wrapped by :meth:`timed`."""

    __slots__ = ("seconds", "calls")

    def __init__(self):
        self.seconds = 0.0
        self.calls = 0

    def timed(self, callback):
        """``callback`` with its wall time added to this clock on every call."""
        clock = time.perf_counter

        def call(*args):
            start = clock()
            try:
                return callback(*args)
            finally:
                self.seconds += clock() - start
                self.calls += 1

        return call

    def us_per_ms(self, sim_time_s: float) -> float | None:
        """Microseconds of wall time per simulated millisecond (None before any simulated time)."""
        return self.seconds * 1e3 / sim_time_s if sim_time_s > 0 else None
