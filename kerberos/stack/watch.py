"""``kerberos watch``: print a robot's traffic as JSON lines, until the robot stops.

It knows the robot is there by its actors' liveliness tokens (``kerberos/<robot>/alive/*``):
once it has seen them, it ends when the last one goes (the match or daemon stopped, or its
session was lost). A robot that is not there yet is waited for.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import sys

from kerberos.io.bus import Bus, Inbox


async def watch(cfg, topics: list[str], count: int = 0) -> int:
    """Print each decoded message of ``topics``; stop after ``count`` (0: never) or with the robot."""
    from kerberos.stack.coach import coach_bus

    cfg = dataclasses.replace(cfg, bus=coach_bus(cfg, cfg.bus.robot))
    inbox = Inbox()
    alive: set[str] = set()
    gone = asyncio.Event()

    def on_alive(name: str, up: bool) -> None:
        if up:
            alive.add(name)
        elif name in alive:
            alive.discard(name)
            if not alive:
                gone.set()

    async with Bus(cfg.bus) as bus:
        bus.subscribe_alive(on_alive)
        for t in topics:
            bus.subscribe(t.strip(), inbox)
        async with asyncio.TaskGroup() as tg:
            printer = tg.create_task(_print(inbox, count))
            ender = tg.create_task(gone.wait())
            await asyncio.wait({printer, ender}, return_when=asyncio.FIRST_COMPLETED)
            printer.cancel()
            ender.cancel()
        if gone.is_set():
            print(f"kerberos watch: robot {cfg.bus.robot!r} stopped", file=sys.stderr)
        if inbox.counters.dropped_bad:
            print(f"kerberos watch: dropped {inbox.counters.dropped_bad} bad payloads", file=sys.stderr)
    return 0


async def _print(inbox: Inbox, count: int) -> None:
    n = 0
    while count == 0 or n < count:
        topic, key, msg = await inbox.get()
        print(json.dumps({"key": key, "topic": topic, **dataclasses.asdict(msg)}), flush=True)
        n += 1
