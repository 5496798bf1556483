"""The robot daemon: every actor of the stack on the robot's devices, supervised, under systemd.

``kerberos run`` runs the stack in one process or one process per actor (``launch.processes``)
on the real clock. It talks to systemd (``Type=notify``): READY=1 once every actor runs or
waits for its device; WATCHDOG=1 every half ``WatchdogSec`` only while the control loop is
alive (``ControlLoopMonitor``: frames arrive, the planner decides, the drive board answers);
STATUS= a one-line health summary; STOPPING=1 when it stops. A device missing at start keeps
the daemon up: its actor waits for it (shown in health and STATUS) while the others run.

With one process per actor the daemon's own session is the robot's zenoh router: it listens
on ``bus.listen`` (where a coach connects) and on a loopback endpoint its children connect to.

Exit codes: 0 after SIGTERM/SIGINT; 1 when an actor keeps crashing past the restart limit
(systemd's ``Restart=on-failure`` then starts the daemon again).
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import os
import sys
import time
from pathlib import Path

from kerberos.errors import UserError
from kerberos.io.bus import Bus, Inbox, free_tcp_endpoint
from kerberos.io.clock import MonotonicClock
from kerberos.io.frames import cleanup_stale
from kerberos.io.notify import Notifier
from kerberos.stack import registry
from kerberos.stack.launch import LocalStack, ProcessStack
from kerberos.stack.monitor import ControlLoopMonitor
from kerberos.stack.runtime import RestartLimitExceeded

log = logging.getLogger(__name__)

STATUS_PERIOD_S = 1.0  # STATUS= at most this often when no watchdog asks for more


def _bus_configs(cfg):
    """(the daemon's own bus, the children's bus or None) for the launch mode."""
    if not cfg.launch.processes:
        return cfg.bus, None
    local = free_tcp_endpoint()
    own = dataclasses.replace(cfg.bus, mode="router", listen=(*cfg.bus.listen, local))
    if own.user and not own.users_file:
        # zenoh refuses every incoming session of one that has credentials but no dictionary:
        # the children authenticate against the users file this session's password is in
        if not own.password_file or ":" not in Path(own.password_file).expanduser().read_text():
            raise UserError("with one process per actor and bus.user, name the users file: bus.users_file "
                            "(or a bus.password_file of user:password lines)")
        own = dataclasses.replace(own, users_file=own.password_file)
    return own, own.for_child(local)


async def run_robot(cfg, verbose: bool = False) -> int:
    """Until a stop signal (0) or an actor past its restart limit (1)."""
    if cfg.launch.clock != "realtime":
        log.info("the robot runs on the real clock; launch.clock=%s ignored", cfg.launch.clock)
        cfg = dataclasses.replace(cfg, launch=dataclasses.replace(cfg.launch, clock="realtime"))
    specs = registry.resolve(cfg.launch.actors)
    registry.check_graph(specs, cfg)  # before anything is touched: a config that cannot work is refused
    names = [s.name for s in specs]
    cleanup_stale(prefix=f"kerberos-{cfg.bus.robot}-")  # rings left by a crashed run (logged there)
    own_bus, child_bus = _bus_configs(cfg)
    notifier = Notifier.from_environ()
    monitor = ControlLoopMonitor(names, cfg.launch.watchdog_window_s, cfg.launch.health_period_s)
    async with Bus(own_bus) as bus:
        if child_bus is None:
            stack = LocalStack(cfg, bus, MonotonicClock(), names)
        else:
            stack = ProcessStack(dataclasses.replace(cfg, bus=child_bus), names, verbose=verbose)
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(stack.run(), name="stack")
                tg.create_task(_watch_loop(bus, monitor), name="monitor")
                tg.create_task(_systemd_loop(monitor, notifier), name="systemd")
        except BaseExceptionGroup as eg:
            limit = eg.subgroup(RestartLimitExceeded)
            if limit is None:
                raise
            msg = str(limit.exceptions[0])
            notifier.status(f"failed: {msg}")
            print(f"kerberos: {msg}", file=sys.stderr)
            return 1
        except asyncio.CancelledError:
            notifier.stopping(f"stopping; {monitor.summary(time.monotonic())}")
            _report(monitor)
            raise
        finally:
            notifier.close()
            cleanup_stale(prefix=f"kerberos-{cfg.bus.robot}-")  # the rings of a child killed meanwhile
    return 0


async def _watch_loop(bus: Bus, monitor: ControlLoopMonitor) -> None:
    """Feed the monitor from the robot's own traffic (the same in both launch modes)."""
    inbox = Inbox()
    for topic in ("health", "frame", "decision", "odometry"):
        bus.subscribe(topic, inbox)
    while True:
        topic, _, msg = await inbox.get()
        now = time.monotonic()
        if topic == "health":
            monitor.on_health(msg, now)
        else:
            monitor.on_event(topic, now)


async def _systemd_loop(monitor: ControlLoopMonitor, notifier: Notifier) -> None:
    period = notifier.watchdog_period_s() or STATUS_PERIOD_S
    while not monitor.all_up():
        await asyncio.sleep(0.05)
    now = time.monotonic()
    notifier.ready(monitor.summary(now))
    log.info("ready (pid %d): %s", os.getpid(), monitor.summary(now))
    was_alive = True
    while True:
        await asyncio.sleep(period)
        now = time.monotonic()
        alive, why = monitor.alive(now)
        if alive:
            notifier.watchdog()
        elif was_alive:
            log.warning("control loop not alive (%s): not feeding the watchdog", why)
        was_alive = alive
        notifier.status(monitor.summary(now))


def _report(monitor: ControlLoopMonitor) -> None:
    """What ``kerberos run`` measured, at the end."""
    drive = monitor.seen.get("drive")
    if drive is not None and drive.health.latency_n:
        h = drive.health
        print(f"kerberos run: capture-to-serial-write latency of the drive's commands: p50 {h.latency_p50_ms:.2f} ms, "
              f"p99 {h.latency_p99_ms:.2f} ms (n={h.latency_n})", file=sys.stderr)
