"""The one generic actor runner and its supervisor.

A :class:`Supervisor` owns one actor for the life of the stack: it subscribes the actor's
declared topics into an inbox, opens its ports (waiting while a device is missing), starts
the actor, hands it each message with ``now_ns``, publishes what it returns, and publishes
the actor's health every ``launch.health_period_s``.

Error handling
--------------
* A message that breaks an actor's invariants (``Refused``, or a capture time more than
  ``FUTURE_LIMIT_NS`` ahead of the clock) is counted and dropped; the actor runs on.
* A device that is lost (``DeviceLost``) is closed and reopened; the same actor starts on
  it again (its state, the odometry say, survives).
* Anything else is a crash: logged with its traceback, the actor is thrown away and a new
  one is built after a back-off (``RESTART_BACKOFF_S`` doubling to ``RESTART_BACKOFF_MAX_S``,
  reset once it ran ``HEALTHY_RESET_S``). More than ``launch.restart_limit`` crashes within
  ``launch.restart_window_s`` raise :class:`RestartLimitExceeded`: the stack is not
  working and its process should exit non-zero (systemd restarts the daemon).

Each attempt runs in a task of its own, so a failed TaskGroup inside it never leaves the
supervisor's task half-cancelled (Python 3.11/3.12 keep ``cancelling()`` at 1 there).
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections import deque
from dataclasses import dataclass, field

from kerberos.actors.base import Actor, ActorStats, Out, Refused
from kerberos.errors import UserError
from kerberos.io.bus import Bus, Inbox
from kerberos.io.clock import Clock
from kerberos.io.devices import DeviceLost, DeviceMissing
from kerberos.io.ratelog import RateLimitedLog
from kerberos.stack import ports as ports_mod
from kerberos.stack.registry import ActorSpec
from kerberos.world.messages import ActorHealth

log = logging.getLogger(__name__)
_rlog = RateLimitedLog(log)

RESTART_BACKOFF_S = 0.2
RESTART_BACKOFF_MAX_S = 5.0
HEALTHY_RESET_S = 60.0
DEVICE_RETRY_S = 0.5  # a missing device is tried again after this, doubling ...
DEVICE_RETRY_MAX_S = 5.0  # ... up to this
FUTURE_LIMIT_NS = 2_000_000_000  # a message captured this far ahead of our clock is refused


class RestartLimitExceeded(RuntimeError):
    """An actor crashed more often than the restart limit allows: the stack cannot work."""


@dataclass
class ActorContext:
    """What a running actor may use: the bus, the clock, the config and its opened ports."""

    bus: Bus
    clock: Clock
    cfg: object  # KerberosConfig
    ports: dict = field(default_factory=dict)

    def port(self, name: str):
        return self.ports[name]


def raise_plain(eg: BaseExceptionGroup) -> None:
    """Raise what a failed group of tasks means: the first RestartLimitExceeded or UserError."""
    for kind in (RestartLimitExceeded, UserError):
        sub = eg.subgroup(kind)
        if sub is not None:
            raise _leaves(sub)[0] from None
    raise eg


def _leaves(exc: BaseException) -> list[BaseException]:
    if isinstance(exc, BaseExceptionGroup):
        return [leaf for e in exc.exceptions for leaf in _leaves(e)]
    return [exc]


class Supervisor:
    """Runs one actor of the stack, restarting it after crashes; see the module docstring."""

    def __init__(self, spec: ActorSpec, cfg, bus: Bus, clock: Clock) -> None:
        self.spec, self.cfg, self.bus, self.clock = spec, cfg, bus, clock
        self.name = spec.name
        self.stats = ActorStats()  # kept across restarts
        self.inbox = Inbox()
        self.state, self.device, self.last_error = "starting", "", ""
        self.restarts = self.device_losses = 0
        self.up = asyncio.Event()  # set once the actor runs or waits for a device
        self.actor: Actor | None = None  # the one running now
        self._crashes: deque[float] = deque()
        self._started = False

    # --- the actor's life --------------------------------------------------------------

    async def run(self) -> None:
        """Until cancelled; raises RestartLimitExceeded (or a UserError: a port that can never open)."""
        actor = self.actor = self._make()
        subs = [self.bus.subscribe(topic, self.inbox, **parts) for topic, parts in actor.consumes]
        token = self.bus.declare_alive(self.name)
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self._health_loop(), name=f"{self.name}-health")
                tg.create_task(self._lifecycle(actor), name=f"{self.name}-life")
        except BaseExceptionGroup as eg:
            raise_plain(eg)
        finally:
            for sub in subs:
                self.bus.unsubscribe(sub)
            self.state = "stopped"
            self._publish_health()
            self.bus.undeclare(token)

    async def _lifecycle(self, actor: Actor) -> None:
        backoff = RESTART_BACKOFF_S
        try:
            while True:
                ports = await self._open_ports(actor)
                began = time.monotonic()
                exc = await self._attempt(actor, ports)
                ran_s = time.monotonic() - began
                leaves = _leaves(exc) if exc is not None else []
                if leaves and all(isinstance(e, DeviceLost) for e in leaves):
                    self.device_losses += 1
                    _rlog.warning(f"lost:{self.name}", "%s: device lost (%s); reopening", self.name, leaves[0])
                    continue  # same actor, ports reopened
                if ran_s >= HEALTHY_RESET_S:
                    backoff = RESTART_BACKOFF_S
                self._crashed(exc)
                self.state = "restarting"
                await asyncio.sleep(backoff)
                backoff = min(backoff * 2.0, RESTART_BACKOFF_MAX_S)
                actor.close()
                actor = self.actor = self._make()
        finally:
            actor.close()

    def _make(self) -> Actor:
        actor = self.spec.make(self.cfg)
        actor.stats = self.stats
        return actor

    async def _attempt(self, actor: Actor, ports: dict) -> BaseException | None:
        """Serve the actor on its ports in a task of its own; the exception it ended with."""
        task = asyncio.create_task(self._serve(actor, ports), name=f"{self.name}-serve")
        try:
            await asyncio.wait({task})
        except asyncio.CancelledError:
            task.cancel()
            await asyncio.wait({task})
            raise
        finally:
            for dev in ports.values():
                await _close_quietly(dev, self.name)
        if task.cancelled():
            return RuntimeError("the actor's task was cancelled from inside")
        return task.exception() or RuntimeError("the actor's source ended")

    def _crashed(self, exc: BaseException) -> None:
        leaf = next((e for e in _leaves(exc) if not isinstance(e, DeviceLost)), exc)
        self.restarts += 1
        self.last_error = f"{type(leaf).__name__}: {leaf}"[:200]
        log.error("actor %s crashed (restart %d): %s", self.name, self.restarts, self.last_error,
                  exc_info=(type(leaf), leaf, leaf.__traceback__))
        now = time.monotonic()
        self._crashes.append(now)
        window = self.cfg.launch.restart_window_s
        while self._crashes and now - self._crashes[0] > window:
            self._crashes.popleft()
        if len(self._crashes) > self.cfg.launch.restart_limit:
            raise RestartLimitExceeded(f"actor {self.name} crashed {len(self._crashes)} times in {window:.0f} s; "
                                       f"last error: {self.last_error}")

    async def _open_ports(self, actor: Actor) -> dict:
        """Every port of the actor opened; waits (health: waiting_device) while one is missing."""
        opened: dict = {}
        retry = DEVICE_RETRY_S
        for name, port in actor.ports.items():
            while name not in opened:
                try:
                    opened[name] = await ports_mod.open_port(port, self.cfg, self.bus)
                except DeviceMissing as exc:
                    if self.state != "waiting_device":
                        log.warning("%s: waiting for %s", self.name, exc)
                    self.state, self.device = "waiting_device", f"{exc.device} ({exc.why})"[:128]
                    self.up.set()
                    await asyncio.sleep(retry)
                    retry = min(retry * 2.0, DEVICE_RETRY_MAX_S)
                except BaseException:
                    for dev in opened.values():
                        await _close_quietly(dev, self.name)
                    raise
        return opened

    async def _serve(self, actor: Actor, ports: dict) -> None:
        ctx = ActorContext(self.bus, self.clock, self.cfg, ports)
        if self._started:
            self.inbox.clear()  # what waited while the actor was down is stale now
        try:
            await actor.start(ctx)
            self._started = True
            self.state, self.device = "running", ""
            self.up.set()
            lockstep = getattr(self.clock, "lockstep", False)
            async with asyncio.TaskGroup() as tg:
                tg.create_task(actor.run_source(ctx, self._emitter(actor)), name=f"{self.name}-source")
                if actor.tick_period_s and (actor.tick_in_lockstep or not lockstep):
                    tg.create_task(self._tick_loop(actor), name=f"{self.name}-tick")
                tg.create_task(self._message_loop(actor), name=f"{self.name}-messages")
        finally:
            try:
                await actor.stop()
            except Exception as exc:  # stop must not raise; if it does, say so and go on
                log.error("actor %s: stop failed: %s", self.name, exc)

    # --- messages -----------------------------------------------------------------------

    def _emitter(self, actor: Actor):
        def emit(outs: list[Out]) -> None:
            for o in outs:
                if o.topic not in actor.produces:
                    raise RuntimeError(f"{actor.name} published undeclared topic {o.topic!r}")
                self.bus.publish(o.topic, o.msg, **o.parts)
        return emit

    async def _message_loop(self, actor: Actor) -> None:
        emit = self._emitter(actor)
        while True:
            topic, key, msg = await self.inbox.get()
            now = self.clock.now_ns()
            try:
                t_ns = getattr(msg, "t_ns", None)
                if t_ns is not None and t_ns - now > FUTURE_LIMIT_NS:
                    raise Refused(f"captured {(t_ns - now) / 1e9:.1f} s in the future")
                outs = await actor.on_message(topic, msg, now)
            except Refused as exc:
                self.stats.refused += 1
                _rlog.warning(f"refused:{self.name}:{key}", "%s refused a message on %s: %s", self.name, key, exc)
                continue
            self.stats.handled += 1
            emit(outs)

    async def _tick_loop(self, actor: Actor) -> None:
        """Ticks on a fixed grid (not a sleep after each tick, which drifts by the tick's own work
        and every delay of the loop); a tick missed while the loop was busy is skipped, not bunched."""
        emit = self._emitter(actor)
        loop = asyncio.get_running_loop()
        period = actor.tick_period_s
        due = loop.time() + period
        while True:
            await asyncio.sleep(max(0.0, due - loop.time()))
            emit(await actor.on_tick(self.clock.now_ns()))
            due += period
            late = loop.time() - due
            if late > 0:
                due += period * math.ceil(late / period)

    # --- health -------------------------------------------------------------------------

    async def _health_loop(self) -> None:
        while True:
            self._publish_health()
            await asyncio.sleep(self.cfg.launch.health_period_s)

    def health(self) -> ActorHealth:
        s, c = self.stats, self.inbox.counters
        lat = s.latency_ms
        return ActorHealth(
            t_ns=max(0, self.clock.now_ns()), robot=self.bus.robot, actor=self.name, state=self.state,
            device=self.device,
            handled=s.handled, dropped_bad=c.dropped_bad, dropped_overflow=c.dropped_overflow,
            refused=s.refused, frames_torn=s.frames_torn, errors=s.errors, device_losses=self.device_losses,
            restarts=self.restarts, last_error=self.last_error, latency_n=lat.n,
            latency_p50_ms=lat.percentile(50), latency_p99_ms=lat.percentile(99),
            figures=tuple(sorted((k, float(v)) for k, v in s.extra.items()
                                 if isinstance(v, (int, float)) and not isinstance(v, bool))))

    def _publish_health(self) -> None:
        try:
            self.bus.publish("health", self.health(), actor=self.name)
        except RuntimeError:
            pass  # bus already closed at shutdown


async def _close_quietly(device, owner: str) -> None:
    try:
        await device.close()
    except Exception as exc:  # a device that vanished may fail to close; it is gone either way
        log.warning("%s: closing %s: %s", owner, getattr(device, "name", device), exc)
