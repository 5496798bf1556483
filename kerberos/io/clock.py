"""Clocks for actors. Actors never read a clock themselves: the runner passes ``now_ns``.

``MonotonicClock`` is the robot's: CLOCK_MONOTONIC is one clock for every process on the
host, so capture times stamped in one process compare with ``now_ns`` in another.
``LockstepClock`` follows the simulator's ``SimClock`` messages, so a lockstep match runs
on simulated time and gives the same result on a busy or an idle machine.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def now_ns(self) -> int: ...


class MonotonicClock:
    """Wall time of the host (monotonic)."""

    lockstep = False

    def now_ns(self) -> int:
        return time.monotonic_ns()


class LockstepClock:
    """Simulation time, advanced by ``SimClock`` messages; never goes backwards."""

    lockstep = True

    def __init__(self, start_ns: int = 0) -> None:
        self._t_ns = start_ns

    def advance(self, t_ns: int) -> None:
        if t_ns > self._t_ns:
            self._t_ns = t_ns

    def now_ns(self) -> int:
        return self._t_ns
