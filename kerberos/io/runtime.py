"""The one generic actor runner: subscribe, decode, call, encode, publish; and supervision.

``run_actor`` wires an actor's declared topics to an inbox, hands each message with
``now_ns`` to the actor and publishes what it returns. ``supervise`` restarts an actor
that crashed, with a growing back-off, so one actor's bug does not stop the keeper.
``check_graph`` verifies at start-up that every consumed topic has a producer.
"""

from __future__ import annotations

import asyncio
import logging
from dataclasses import dataclass
from typing import Callable

from kerberos.actors.base import Actor, Out
from kerberos.io.bus import Bus, Inbox
from kerberos.io.clock import Clock, LockstepClock
from kerberos.world.messages import ActorHealth

log = logging.getLogger(__name__)

RESTART_BACKOFF_S = 0.2
RESTART_BACKOFF_MAX_S = 5.0
EXTERNAL_TOPICS = frozenset({"sim_clock", "exposure"})  # produced by devices, not actors


@dataclass
class ActorContext:
    bus: Bus
    clock: Clock
    cfg: object  # KerberosConfig


class GraphError(RuntimeError):
    """The actor graph cannot work: a consumed topic nobody produces."""


def check_graph(actors: list[type[Actor]] | list[Actor]) -> None:
    produced = {t for a in actors for t in a.produces} | EXTERNAL_TOPICS
    for a in actors:
        for topic, _ in a.consumes:
            if topic not in produced:
                raise GraphError(f"actor {a.name} consumes {topic!r} but no launched actor produces it")


def follow_sim_clock(bus: Bus, clock: LockstepClock) -> None:
    """Keep a lockstep clock on the simulator's time (one subscription per process)."""
    from kerberos.io import codec, keys
    from kerberos.world.messages import SimClock

    loop = asyncio.get_running_loop()

    def on_sample(sample) -> None:
        payload = sample.payload.to_bytes()
        try:
            loop.call_soon_threadsafe(_advance, payload)
        except RuntimeError:
            pass

    def _advance(payload: bytes) -> None:
        try:
            clock.advance(codec.decode(SimClock, payload).t_ns)
        except codec.DecodeError as exc:
            bus.counters.dropped_bad += 1
            log.warning("bad sim clock payload: %s", exc)

    bus.subscribe_raw(keys.key("sim_clock", bus.robot), on_sample)


async def run_actor(actor: Actor, ctx: ActorContext, ready: asyncio.Event | None = None) -> None:
    """Run one actor until cancelled; exceptions from the actor propagate (supervision)."""
    inbox = Inbox()
    subs = [ctx.bus.subscribe(topic, inbox, **parts) for topic, parts in actor.consumes]
    try:
        await _serve(actor, ctx, inbox, ready)
    finally:
        for sub in subs:
            ctx.bus.unsubscribe(sub)


async def _serve(actor: Actor, ctx: ActorContext, inbox: Inbox, ready: asyncio.Event | None) -> None:
    def emit(outs: list[Out]) -> None:
        for o in outs:
            if o.topic not in actor.produces:
                raise RuntimeError(f"{actor.name} published undeclared topic {o.topic!r}")
            ctx.bus.publish(o.topic, o.msg, **o.parts)

    lockstep = getattr(ctx.clock, "lockstep", False)
    try:
        await actor.start(ctx)
        # structured: the actor's tasks live and die together; a failure in one cancels
        # the others and reaches the supervisor
        async with asyncio.TaskGroup() as tg:
            tg.create_task(_health_loop(actor, ctx, inbox), name=f"{actor.name}-health")
            tg.create_task(actor.run_source(ctx, emit), name=f"{actor.name}-source")
            if actor.tick_period_s and (actor.tick_in_lockstep or not lockstep):
                tg.create_task(_tick_loop(actor, ctx, emit), name=f"{actor.name}-tick")
            tg.create_task(_message_loop(actor, ctx, inbox, emit), name=f"{actor.name}-messages")
            if ready is not None:
                ready.set()
    finally:
        await actor.stop()
        _publish_health(actor, ctx, inbox)


async def _message_loop(actor: Actor, ctx: ActorContext, inbox: Inbox, emit) -> None:
    while True:
        topic, _key, msg = await inbox.get()
        actor.stats.handled += 1
        emit(await actor.on_message(topic, msg, ctx.clock.now_ns()))


async def _tick_loop(actor: Actor, ctx: ActorContext, emit) -> None:
    while True:
        await asyncio.sleep(actor.tick_period_s)
        emit(await actor.on_tick(ctx.clock.now_ns()))


async def _health_loop(actor: Actor, ctx: ActorContext, inbox: Inbox) -> None:
    while True:
        _publish_health(actor, ctx, inbox)
        await asyncio.sleep(ctx.cfg.launch.health_period_s)


def _publish_health(actor: Actor, ctx: ActorContext, inbox: Inbox) -> None:
    s = actor.stats
    try:
        ctx.bus.publish("health", ActorHealth(
            t_ns=max(0, ctx.clock.now_ns()), actor=actor.name, handled=s.handled,
            dropped_bad=inbox.counters.dropped_bad, dropped_overflow=inbox.counters.dropped_overflow,
            frames_torn=s.frames_torn, errors=s.errors), actor=actor.name)
    except RuntimeError:
        pass  # bus already closed at shutdown


async def supervise(make: Callable[[], Actor], ctx: ActorContext, ready: asyncio.Event | None = None) -> None:
    """Run an actor, restarting it after a crash with exponential back-off."""
    backoff = RESTART_BACKOFF_S
    restarts = 0
    while True:
        actor = make()
        try:
            await run_actor(actor, ctx, ready)
            return
        except asyncio.CancelledError:
            raise
        except Exception:
            if asyncio.current_task().cancelling():
                raise  # shutting down: an error while stopping is not a crash to restart
            restarts += 1
            log.exception("actor %s crashed (restart %d in %.1fs)", actor.name, restarts, backoff)
            await asyncio.sleep(backoff)
            backoff = min(backoff * 2.0, RESTART_BACKOFF_MAX_S)
