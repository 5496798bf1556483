"""Logging repeated bad input at a bounded rate: once per key per period, with a count.

A peer that sends 200,000 bad payloads must not write 200,000 log lines: the first of a
kind (a key: the topic, the port, the actor) is logged at once, later ones are counted and
summarised in one line per ``period_s`` ("... (1,234 more since the last report)").
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

DEFAULT_PERIOD_S = 1.0


@dataclass(slots=True)
class _Entry:
    last_s: float
    suppressed: int = 0


class RateLimitedLog:
    """``warning(key, fmt, *args)`` logs at most once per ``period_s`` for each ``key``."""

    def __init__(self, logger: logging.Logger, period_s: float = DEFAULT_PERIOD_S) -> None:
        self.logger, self.period_s = logger, period_s
        self._entries: dict[str, _Entry] = {}

    def warning(self, key: str, fmt: str, *args) -> bool:
        """Log now, or count for later; True when a line was written."""
        now = time.monotonic()
        e = self._entries.get(key)
        if e is not None and now - e.last_s < self.period_s:
            e.suppressed += 1
            return False
        more = e.suppressed if e is not None else 0
        self._entries[key] = _Entry(now)
        if more:
            fmt += " (%d more since the last report)"
            args = (*args, more)
        self.logger.warning(fmt, *args)
        return True
