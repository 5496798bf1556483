"""What an actor is: declared inputs and outputs around a core from ``kerberos.world``.

An actor shell declares the topics it consumes and produces, handles one message at a
time (``on_message``) and optionally a periodic ``on_tick``, returning ``Out`` messages
for the runner to publish. Actors that own a device (grabbers, controllers) open it in
``start`` and leave it safe in ``stop``. A bug raises out of the actor; the supervisor in
``kerberos.io.runtime`` restarts it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping


@dataclass(frozen=True, slots=True)
class Out:
    topic: str
    msg: Any
    parts: Mapping[str, str] = field(default_factory=dict)


@dataclass
class ActorStats:
    handled: int = 0
    errors: int = 0
    frames_torn: int = 0
    extra: dict = field(default_factory=dict)


class Actor:
    name: ClassVar[str] = "actor"
    consumes: tuple[tuple[str, Mapping[str, str]], ...] = ()
    produces: tuple[str, ...] = ()
    tick_period_s: float | None = None  # realtime only: lockstep actors are event-driven
    tick_in_lockstep: bool = False

    def __init__(self, cfg) -> None:
        self.cfg = cfg
        self.stats = ActorStats()

    async def start(self, ctx) -> None:
        """Open devices and shared memory; called once before any message."""

    async def on_message(self, topic: str, msg, now_ns: int) -> list[Out]:
        return []

    async def on_tick(self, now_ns: int) -> list[Out]:
        return []

    async def run_source(self, ctx, emit) -> None:
        """Long-running producer (a grabber's capture loop); ``emit(list[Out])`` publishes."""

    async def stop(self) -> None:
        """Leave actuators safe and release devices; must not raise."""
