"""The robot daemon: every actor of the stack on the robot's real devices, until SIGTERM."""

from __future__ import annotations

import asyncio
import logging
import signal

from kerberos.io import launch
from kerberos.io.bus import Bus
from kerberos.io.frames import cleanup_stale

log = logging.getLogger(__name__)


async def run_robot(cfg) -> int:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    if cfg.launch.clock != "realtime":
        log.warning("the robot runs on the real clock; launch.clock=%s ignored", cfg.launch.clock)
    for name in cleanup_stale(prefix=f"kerberos-{cfg.bus.robot}-"):  # left by a crashed run
        log.warning("removed stale frame ring %s", name)
    clock = launch.MonotonicClock()
    async with Bus(cfg.bus) as bus:
        tasks = await launch.run_actors_here(cfg, list(cfg.launch.actors), bus, clock)
        await stop.wait()
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
    return 0
