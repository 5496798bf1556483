"""Repeated bad input is logged at most once per key per second, with a count of the rest."""

import asyncio
import logging

import pytest

from kerberos.io import keys, ratelog
from kerberos.io.bus import Bus, BusConfig, Inbox


def test_one_line_per_key_per_period_then_a_count(monkeypatch, caplog):
    now = [100.0]
    monkeypatch.setattr(ratelog.time, "monotonic", lambda: now[0])
    rl = ratelog.RateLimitedLog(logging.getLogger("t"), period_s=1.0)
    with caplog.at_level(logging.WARNING):
        written = [rl.warning("a", "bad %d", i) for i in range(500)]
        rl.warning("b", "other")
        now[0] += 1.01
        rl.warning("a", "bad again")
    assert written[0] and not any(written[1:])
    assert [r.getMessage() for r in caplog.records] == ["bad 0", "other", "bad again (499 more since the last report)"]


@pytest.mark.asyncio
async def test_a_flood_of_bad_payloads_is_counted_not_logged_line_by_line(caplog):
    async with Bus(BusConfig(robot="flood")) as bus:
        inbox = Inbox()
        bus.subscribe("cmd_pan", inbox)
        with caplog.at_level(logging.WARNING, logger="kerberos.io.bus"):
            for _ in range(2000):
                bus.put_raw(keys.key("cmd_pan", "flood"), b"\xc1 not msgpack")
            for _ in range(200):
                if bus.counters.dropped_bad == 2000:
                    break
                await asyncio.sleep(0.02)
    assert bus.counters.dropped_bad == 2000 and inbox.counters.dropped_bad == 2000 and len(inbox) == 0
    lines = [r for r in caplog.records if "bad payload" in r.getMessage()]
    assert 1 <= len(lines) <= 5, len(lines)  # a few seconds at most: one line a second
