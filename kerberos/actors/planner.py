"""The planner actor (seed ch. 6): one decision and one set of commands per world state."""

from __future__ import annotations

from kerberos.actors.base import Actor, Out
from kerberos.world.game import obey
from kerberos.world.planner import Planner, base_pose


class PlannerActor(Actor):
    """Decides on every world state, as the game allows (stopped: wheels to zero, no kicks)."""

    name = "planner"
    consumes = (("world_state", {}), ("game_state", {}))
    produces = ("decision", "cmd_drive", "cmd_pan", "cmd_kick")

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.core = Planner(cfg.field, cfg.robot, cfg.planner, cfg.rps.track.min_points)
        self.phase = "playing"  # a robot that hears no coach plays
        self.base = base_pose(cfg.field, cfg.planner)

    async def on_message(self, topic, msg, now_ns):
        if topic == "game_state":
            self.phase = msg.phase
            return []
        out = obey(self.core.decide(msg, now_ns), self.phase, self.base, self.cfg.planner.position_speed_mps)
        msgs = [Out("cmd_drive", out.drive), Out("cmd_pan", out.pan)]
        if out.kick is not None:
            msgs.append(Out("cmd_kick", out.kick))
        # the decision goes last: who sees it knows its commands are already on the bus
        msgs.append(Out("decision", out.decision))
        return msgs
