"""The RPS keeper actor (seed ch. 5): merges ball observations, odometry and the pan angle."""

from __future__ import annotations

from kerberos.actors.base import Actor, Out
from kerberos.world.rps import RPS


class RPSKeeper(Actor):
    name = "rps"
    consumes = (("ball_stereo", {}), ("ball_fisheye", {}), ("odometry", {}), ("pan_state", {}))
    produces = ("world_state",)

    async def start(self, ctx) -> None:
        self.core = RPS(self.cfg.field, self.cfg.robot, self.cfg.rps)

    async def on_message(self, topic, msg, now_ns):
        if topic == "odometry":
            self.core.on_odometry(msg)
            return []
        if topic == "pan_state":
            self.core.on_pan(msg)
            return []
        return [Out("world_state", self.core.on_ball(msg, now_ns))]
