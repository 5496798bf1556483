"""Launching the actors: all in this process, or one process per actor.

Behaviour is the same either way: actors only talk through zenoh and shared memory.
Child processes are spawned (a fresh interpreter through ``subprocess``), never forked
from a process with an open zenoh session; each child opens, and always closes, its own
session. The config travels to children as a JSON file.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

from kerberos import config as config_mod
from kerberos.actors import make_actor
from kerberos.io.bus import Bus
from kerberos.io.clock import LockstepClock, MonotonicClock  # noqa: F401 (re-exported)
from kerberos.io.runtime import ActorContext, check_graph, follow_sim_clock, supervise

log = logging.getLogger(__name__)

STOP_GRACE_S = 5.0


def free_tcp_endpoint() -> str:
    """A loopback TCP endpoint on a port the kernel says is free now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def make_clock(cfg):
    return LockstepClock() if cfg.launch.clock == "lockstep" else MonotonicClock()


async def run_actors_here(cfg, names, bus: Bus, clock) -> list[asyncio.Task]:
    """Start supervised actors in this process; returns their tasks once all are ready."""
    actors = [make_actor(n, cfg) for n in names]
    check_graph(actors)
    ctx = ActorContext(bus=bus, clock=clock, cfg=cfg)
    tasks, readies = [], []
    for name in names:
        ready = asyncio.Event()
        readies.append(ready)
        tasks.append(asyncio.create_task(supervise(lambda n=name: make_actor(n, cfg), ctx, ready),
                                         name=f"actor-{name}"))
    await asyncio.wait_for(asyncio.gather(*(r.wait() for r in readies)), timeout=30)
    return tasks


def write_child_config(cfg, path: Path) -> Path:
    path.write_text(json.dumps(config_mod.to_dict(cfg)))
    return path


def spawn_actor_processes(names, cfg_path: Path, log_dir: Path | None = None) -> list[subprocess.Popen]:
    """One child interpreter per actor: ``python -m kerberos actor NAME --config-json PATH``."""
    procs = []
    for name in names:
        out = open(log_dir / f"{name}.log", "wb") if log_dir else subprocess.DEVNULL
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "kerberos", "actor", name, "--config-json", str(cfg_path)],
            stdout=out, stderr=subprocess.STDOUT, env={**os.environ, "PYTHONUNBUFFERED": "1"}))
    return procs


def stop_processes(procs: list[subprocess.Popen]) -> list[int]:
    """SIGTERM, wait, then SIGKILL the stragglers; returns exit codes."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=STOP_GRACE_S))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(p.wait())
    return codes


def actor_process_main(name: str, cfg_json_path: str) -> int:
    """Entry point of one actor's process."""
    data = json.loads(Path(cfg_json_path).read_text())
    cfg = config_mod.build(config_mod.KerberosConfig, data, "")
    return asyncio.run(_actor_process(name, cfg))


async def _actor_process(name: str, cfg) -> int:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    clock = make_clock(cfg)
    async with Bus(cfg.bus) as bus:
        if isinstance(clock, LockstepClock):
            follow_sim_clock(bus, clock)
        ctx = ActorContext(bus=bus, clock=clock, cfg=cfg)
        task = asyncio.create_task(supervise(lambda: make_actor(name, cfg), ctx))
        await stop.wait()
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
    return 0
