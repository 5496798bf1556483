"""Percentiles of every sample of a long run, in constant memory: a log-binned histogram.

A stack that runs for hours records latencies by the million; keeping them all, or only a
recent window, would either grow without bound or describe only the end. Bins are spaced
by ``RATIO`` (2%) from ``LO`` to ``HI``, so a percentile is exact to within 1% of itself.
"""

from __future__ import annotations

import math

LO, HI, RATIO = 0.01, 100_000.0, 1.02  # ms: 10 us to 100 s
_N = math.ceil(math.log(HI / LO) / math.log(RATIO)) + 2  # + one bin below LO and one above HI


class Histogram:
    """Counts of positive values in log-spaced bins; ``percentile(p)`` of all of them."""

    def __init__(self) -> None:
        self.counts = [0] * _N
        self.n = 0

    def add(self, value: float) -> None:
        if value <= LO:
            i = 0
        elif value >= HI:
            i = _N - 1
        else:
            i = 1 + int(math.log(value / LO) / math.log(RATIO))
        self.counts[i] += 1
        self.n += 1

    def percentile(self, p: float) -> float:
        """The p-th percentile (0..100) of everything added, at the centre of its bin; 0 if empty."""
        if self.n == 0:
            return 0.0
        rank = max(1, math.ceil(self.n * p / 100.0))
        seen = 0
        for i, c in enumerate(self.counts):
            seen += c
            if seen >= rank:
                return _centre(i)
        return _centre(_N - 1)


def _centre(i: int) -> float:
    if i == 0:
        return LO
    if i == _N - 1:
        return HI
    return LO * RATIO ** (i - 1) * math.sqrt(RATIO)
