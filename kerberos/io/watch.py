"""A bus client that prints the stack's traffic as JSON lines (a coach's first window)."""

from __future__ import annotations

import dataclasses
import json
import sys

from kerberos.io.bus import Bus, Inbox


async def watch(cfg, topics: list[str], count: int = 0) -> int:
    """Subscribe to ``topics`` and print each decoded message; stop after ``count`` (0: never)."""
    inbox = Inbox()
    async with Bus(cfg.bus) as bus:
        for t in topics:
            bus.subscribe(t.strip(), inbox)
        n = 0
        while count == 0 or n < count:
            topic, key, msg = await inbox.get()
            print(json.dumps({"key": key, "topic": topic, **dataclasses.asdict(msg)}), flush=True)
            n += 1
        if inbox.counters.dropped_bad:
            print(f"dropped {inbox.counters.dropped_bad} bad payloads", file=sys.stderr)
    return 0
