"""The coordinator actor: the coach beside the field, a remote actor on the same runtime (5.1.2).

It hears every robot's view and health (``kerberos/*/coach/view``, ``kerberos/*/health/*``),
keeps the coordinator level of the RPS (``kerberos.world.coordinator``), sends the coach's
commands until each robot acknowledges them, forwards the team ball, and shows it all on
its page (its ``ui`` port, the web server) unless it runs headless.
"""

from __future__ import annotations

import logging
import secrets

from kerberos.actors.base import Actor, Out, WebPort
from kerberos.io import keys
from kerberos.world.coordinator import Coordinator
from kerberos.world.messages import ID

log = logging.getLogger(__name__)

PAGE_PERIOD_NS = 100_000_000  # the page is redrawn ten times a second
QUIET_NS = 2_000_000_000  # headless with a duration: no new command in its last 2 s, so each sent is acknowledged


class CoordinatorActor(Actor):
    name = "coordinator"
    consumes = (("coach_view", {"robot": keys.ANY_ROBOT}), ("health", {"robot": keys.ANY_ROBOT}))
    produces = ("coach_cmd", "team_ball")
    tick_period_s = 0.02
    tick_in_lockstep = True

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        c = cfg.coach
        self.ports = {} if c.headless else {"ui": WebPort(c.http)}
        self.core = Coordinator(c.coordinator, session=1 + secrets.randbelow(ID - 1))
        self.ui = None
        self._pushed_ns = 0
        self._every_ns = int(c.command_every_s * 1e9)
        self._duration_ns = int(c.duration_s * 1e9)
        self._last_command_ns = None
        self._bus = None

    async def start(self, ctx) -> None:
        self.ui = ctx.ports.get("ui")
        self._bus = ctx.bus  # to start over when the robots stop hearing it

    async def on_message(self, topic, msg, now_ns):
        if topic == "coach_view":
            self.core.on_view(msg, now_ns)
        else:
            self.core.on_health(msg, now_ns)
        return []

    async def run_source(self, ctx, emit) -> None:
        """What the coach asks on the page: a command (to one robot or all) or a new score."""
        if self.ui is None:
            return
        while True:
            event = await self.ui.events()
            now = ctx.clock.now_ns()
            if event["command"] == "score":
                self.core.set_score(event["our"], event["their"], now)
            else:
                self.core.command(event["command"], now, event["robot"])

    async def on_tick(self, now_ns):
        if self.core.started_ns is None:
            self.core.started_ns = now_ns
        self._periodic_command(now_ns)
        self._start_over_if_unheard(now_ns)
        out = [Out("coach_cmd", cmd, {"robot": robot}) for robot, cmd in self.core.due(now_ns)]
        out += [Out("team_ball", ball, {"robot": robot}) for robot, ball in self.core.team_balls(now_ns)]
        if self.ui is not None and now_ns - self._pushed_ns >= PAGE_PERIOD_NS:
            self._pushed_ns = now_ns
            await self.ui.push(self.core.snapshot(now_ns))
        return out

    def _start_over_if_unheard(self, now_ns: int) -> None:
        """Views come but the robot does not hear the coach: the link carries one way only.

        Seen in CI: 20 commands, 651 tries, none applied, while views came at 19 a second; in
        trials zenoh itself then knew no subscriber of the robot's commands (its declaration,
        sent best effort when the transport opened over UDP, was lost). A new session sends
        every declaration again (``Coordinator.start_over`` decides when).
        """
        if self._bus is None or not self.core.robots:
            return
        matched = {name: self._bus.has_subscribers("coach_cmd", robot=name) for name in self.core.robots}
        deaf = self.core.start_over(now_ns, matched)
        if deaf:
            log.warning("robots %s do not hear the coach while their views come (their command subscriber "
                        "unknown to zenoh, or a command unacknowledged for %.0f s): the session starts over",
                        ", ".join(deaf), self.core.cfg.stuck_s)
            self._bus.start_over()

    def _periodic_command(self, now_ns: int) -> None:
        """Headless measurements: a harmless command (the score) every ``coach.command_every_s``."""
        if not self._every_ns or not self.core.robots:
            return
        if self._duration_ns and now_ns - self.core.started_ns >= self._duration_ns - QUIET_NS:
            return
        if self._last_command_ns is None or now_ns - self._last_command_ns >= self._every_ns:
            self._last_command_ns = now_ns
            g = self.core.game
            self.core.set_score(g.our_score + 1, g.their_score, now_ns)
