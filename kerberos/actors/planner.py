"""The planner actor (seed ch. 6): one decision and one set of commands per world state."""

from __future__ import annotations

from kerberos.actors.base import Actor, Out
from kerberos.world.planner import Planner


class PlannerActor(Actor):
    name = "planner"
    consumes = (("world_state", {}),)
    produces = ("decision", "cmd_drive", "cmd_pan", "cmd_kick")

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.core = Planner(cfg.field, cfg.robot, cfg.planner, cfg.rps.track.min_points)

    async def on_message(self, topic, msg, now_ns):
        out = self.core.decide(msg, now_ns)
        msgs = [Out("cmd_drive", out.drive), Out("cmd_pan", out.pan)]
        if out.kick is not None:
            msgs.append(Out("cmd_kick", out.kick))
        # the decision goes last: who sees it knows its commands are already on the bus
        msgs.append(Out("decision", out.decision))
        return msgs
