"""What an actor is: declared inputs, outputs and devices around a core from ``kerberos.world``.

An actor shell declares the topics it consumes and produces and the devices (ports) it
reads or drives, handles one message at a time (``on_message``) and optionally a periodic
``on_tick``, returning ``Out`` messages for the runner to publish. It is built whole from
the config and does no I/O in ``__init__``; the runner (``kerberos.stack.runtime``) opens
its ports, calls ``start(ctx)``, serves it, and calls ``stop()`` when the ports close.

Error handling
--------------
* A message that breaks the actor's invariants (a frame slot its ring does not have, a
  capture time far in the future): raise :class:`Refused` with the reason. The runner
  counts it and drops the message; it never crashes the actor.
* A device that stops working raises ``kerberos.io.devices.DeviceLost``; the runner
  reopens the port and starts the same actor on it again.
* Anything else is a bug: the actor crashes and the supervisor builds a new one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping

from kerberos.world.stats import Histogram


@dataclass(frozen=True, slots=True)
class Out:
    topic: str
    msg: Any
    parts: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class CameraPort:
    """A camera the actor reads frames from (``devices.camera_<camera>``)."""

    camera: str


@dataclass(frozen=True, slots=True)
class BoardPort:
    """A board on a serial line the actor drives (``devices.<board>_port``)."""

    board: str  # "wheel" | "pan" | "kicker"


@dataclass(frozen=True, slots=True)
class WebPort:
    """A web page the actor serves (``HOST:PORT``): the coach's."""

    address: str


class Refused(Exception):
    """A message the actor cannot use: counted and dropped at the actor's edge."""


@dataclass
class ActorStats:
    """Counters an actor keeps; the supervisor keeps the same object across restarts."""

    handled: int = 0
    errors: int = 0
    refused: int = 0
    frames_torn: int = 0
    latency_ms: Histogram = field(default_factory=Histogram)  # every command's, since the start
    extra: dict = field(default_factory=dict)


class Actor:
    name: ClassVar[str] = "actor"
    consumes: tuple[tuple[str, Mapping[str, str]], ...] = ()
    produces: tuple[str, ...] = ()
    ports: Mapping[str, CameraPort | BoardPort | WebPort] = {}
    tick_period_s: float | None = None  # realtime only: lockstep actors are event-driven
    tick_in_lockstep: bool = False

    def __init__(self, cfg) -> None:
        self.cfg = cfg
        self.stats = ActorStats()

    async def start(self, ctx) -> None:
        """Use the opened ports (``ctx.port(name)``); called before any message, again after
        a device was lost and reopened."""

    async def on_message(self, topic: str, msg, now_ns: int) -> list[Out]:
        return []

    async def on_tick(self, now_ns: int) -> list[Out]:
        return []

    async def run_source(self, ctx, emit) -> None:
        """Long-running producer (a grabber's capture loop); ``emit(list[Out])`` publishes."""

    async def stop(self) -> None:
        """Leave actuators safe; the ports are closed after this. Must not raise."""

    def close(self) -> None:
        """Release what outlives a device (shared memory); called once, when discarded."""
