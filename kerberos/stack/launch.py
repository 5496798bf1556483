"""Launching the actors: all in this process, or one process per actor.

Behaviour is the same either way: actors only talk through zenoh and shared memory, and
each is run by the same :class:`~kerberos.stack.runtime.Supervisor`. Both launchers run
the same graph check before anything starts.

One process per actor (:class:`ProcessStack`): each child is a fresh interpreter
(``python -m kerberos actor NAME``, fork and exec, never a fork that goes on running
Python beside an open zenoh session) that reads its config as JSON on stdin, so nothing
is left in the temp directory. A child that dies is started again within a second
(``CHILD_RESTART_S``, doubling, reset after a healthy minute); past the restart limit the
parent gives up with :class:`RestartLimitExceeded`. A child asks the kernel to send it
SIGTERM when its parent dies, so a parent killed with SIGKILL leaves no orphans; a stopped
parent sends SIGTERM to every child and SIGKILL to one still there after ``STOP_GRACE_S``.
"""

from __future__ import annotations

import asyncio
import ctypes
import json
import logging
import os
import signal
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

from kerberos import config as config_mod
from kerberos.io import codec, keys
from kerberos.io.bus import Bus
from kerberos.io.clock import LockstepClock, MonotonicClock
from kerberos.io.notify import without_notify_env
from kerberos.io.ratelog import RateLimitedLog
from kerberos.stack import registry
from kerberos.stack.runtime import HEALTHY_RESET_S, RESTART_BACKOFF_MAX_S, RestartLimitExceeded, Supervisor, raise_plain
from kerberos.stack.signals import run_command
from kerberos.world.messages import SimClock

log = logging.getLogger(__name__)
_rlog = RateLimitedLog(log)

STOP_GRACE_S = 0.6  # SIGTERM to exit of a child (it leaves its actuators safe), then SIGKILL
CHILD_RESTART_S = 0.1  # a dead child is started again after this, doubling on repeats
PR_SET_PDEATHSIG = 1  # prctl(2)


def make_clock(cfg):
    return LockstepClock() if cfg.launch.clock == "lockstep" else MonotonicClock()


def follow_sim_clock(bus: Bus, clock: LockstepClock) -> None:
    """Keep a lockstep clock on the simulator's time: the runner's clock port, one per process."""
    loop = asyncio.get_running_loop()

    def advance(payload: bytes) -> None:
        try:
            clock.advance(codec.decode(SimClock, payload).t_ns)
        except codec.DecodeError as exc:
            bus.counters.dropped_bad += 1
            _rlog.warning("sim_clock", "bad sim clock payload: %s", exc)

    def on_sample(sample) -> None:
        payload = sample.payload.to_bytes()
        try:
            loop.call_soon_threadsafe(advance, payload)
        except RuntimeError:
            pass  # loop closed at shutdown

    bus.subscribe_raw(keys.key("sim_clock", bus.robot), on_sample)


async def _until_first_failure(coros) -> None:
    """Run the coroutines together; the first RestartLimitExceeded or UserError is raised as itself."""
    try:
        async with asyncio.TaskGroup() as tg:
            for name, coro in coros:
                tg.create_task(coro, name=name)
    except BaseExceptionGroup as eg:
        raise_plain(eg)


class LocalStack:
    """The actors of ``names`` (empty: all of the registry) supervised in this process, on one bus.

    ``side``: a robot's stack (the registry of kerberos.stack.registry) or the coach's.
    """

    def __init__(self, cfg, bus: Bus, clock, names=(), side: str = "robot") -> None:
        reg = registry.REGISTRIES[side]
        specs = registry.resolve(tuple(names) or (cfg.launch.actors if side == "robot" else ()), reg)
        registry.check_graph(specs, cfg, side)
        self.supervisors = [Supervisor(s, cfg, bus, clock) for s in specs]

    async def run(self) -> None:
        """Until cancelled; raises RestartLimitExceeded."""
        await _until_first_failure((f"actor-{s.name}", s.run()) for s in self.supervisors)

    async def wait_up(self) -> None:
        """Until every actor runs or waits for its device."""
        await asyncio.gather(*(s.up.wait() for s in self.supervisors))


class ProcessStack:
    """One child process per actor, each started again within a second when it dies."""

    def __init__(self, cfg, names=(), log_dir: Path | None = None, verbose: bool = False) -> None:
        specs = registry.resolve(tuple(names) or cfg.launch.actors)
        registry.check_graph(specs, cfg)
        self.names = [s.name for s in specs]
        self.cfg, self.log_dir, self.verbose = cfg, log_dir, verbose
        self._config_json = json.dumps(config_mod.to_dict(cfg)).encode()
        self.restarts = {n: 0 for n in self.names}
        self.pids: dict[str, int] = {}

    async def run(self) -> None:
        """Until cancelled (children stopped then); raises RestartLimitExceeded."""
        await _until_first_failure((f"process-{n}", self._keep(n)) for n in self.names)

    async def _keep(self, name: str) -> None:
        backoff, crashes = CHILD_RESTART_S, deque()
        lim = self.cfg.launch
        while True:
            proc = await self._spawn(name)
            began = time.monotonic()
            try:
                code = await proc.wait()
            finally:
                if proc.returncode is None:
                    await _terminate(proc)
                self.pids.pop(name, None)
            now = time.monotonic()
            if now - began >= HEALTHY_RESET_S:
                backoff = CHILD_RESTART_S
            crashes.append(now)
            while now - crashes[0] > lim.restart_window_s:
                crashes.popleft()
            self.restarts[name] += 1
            if len(crashes) > lim.restart_limit:
                raise RestartLimitExceeded(f"actor process {name} died {len(crashes)} times in "
                                           f"{lim.restart_window_s:.0f} s (last exit code {code})")
            log.warning("actor process %s exited with code %s; starting it again in %.1f s", name, code, backoff)
            await asyncio.sleep(backoff)
            backoff = min(backoff * 2.0, RESTART_BACKOFF_MAX_S)

    async def _spawn(self, name: str) -> asyncio.subprocess.Process:
        out = None  # stderr goes where ours goes: the terminal or the journal
        if self.log_dir is not None:
            out = open(self.log_dir / f"{name}.log", "ab")
        argv = [sys.executable, "-m", "kerberos", *(["-v"] if self.verbose else []),
                "actor", name, "--parent-pid", str(os.getpid())]
        try:
            proc = await asyncio.create_subprocess_exec(
                *argv, stdin=subprocess.PIPE, stdout=out or subprocess.DEVNULL, stderr=out,
                env={**without_notify_env(os.environ), "PYTHONUNBUFFERED": "1"})
        finally:
            if out is not None:
                out.close()
        proc.stdin.write(self._config_json)
        proc.stdin.close()
        self.pids[name] = proc.pid
        self._set_nice(name, proc.pid)
        return proc

    def _set_nice(self, name: str, pid: int) -> None:
        nice = registry.spec(name).nice
        if not nice:
            return
        try:
            os.setpriority(os.PRIO_PROCESS, pid, nice)
        except OSError as exc:  # not permitted here: the loops still run, only later under load
            log.info("actor process %s keeps the default priority (nice %d refused: %s)", name, nice, exc.strerror)


async def _terminate(proc: asyncio.subprocess.Process) -> None:
    """SIGTERM, then SIGKILL after STOP_GRACE_S; always reaped. Safe under cancellation."""
    try:
        proc.send_signal(signal.SIGTERM)
    except ProcessLookupError:
        pass
    try:
        async with asyncio.timeout(STOP_GRACE_S):
            await asyncio.shield(proc.wait())
    except (TimeoutError, asyncio.CancelledError):
        try:
            proc.kill()
        except ProcessLookupError:
            pass
        await proc.wait()


def _die_with_parent(parent_pid: int) -> bool:
    """Ask for SIGTERM when the parent dies; False if it is already gone."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass  # not Linux: the parent's stop still reaches us
    return os.getppid() == parent_pid


def actor_process_main(name: str, parent_pid: int) -> int:
    """Entry point of one actor's process: config as JSON on stdin."""
    if not _die_with_parent(parent_pid):
        return 0
    cfg = config_mod.build(config_mod.KerberosConfig, json.loads(sys.stdin.read()), "")
    return run_command(lambda: _actor_process(name, cfg))


async def _actor_process(name: str, cfg) -> int:
    clock = make_clock(cfg)
    async with Bus(cfg.bus) as bus:
        if isinstance(clock, LockstepClock):
            follow_sim_clock(bus, clock)
        try:
            await Supervisor(registry.spec(name), cfg, bus, clock).run()
        except RestartLimitExceeded as exc:
            log.error("%s", exc)
            return 3
    return 0
