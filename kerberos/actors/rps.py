"""The RPS keeper actor (seed ch. 5): merges ball observations, odometry and the pan angle."""

from __future__ import annotations

from kerberos.actors.base import Actor, Out
from kerberos.world.planner import base_pose
from kerberos.world.rps import RPS


class RPSKeeper(Actor):
    name = "rps"
    consumes = (("ball_stereo", {}), ("ball_fisheye", {}), ("odometry", {}), ("pan_state", {}), ("team_ball", {}))
    produces = ("world_state",)

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        start = base_pose(cfg.field, cfg.planner)
        self.core = RPS(cfg.field, cfg.robot, cfg.rps, (start.x_m, start.y_m, start.theta_rad))
        self._figure = {k: f"fixes_{k}" for k in self.core.counts}  # its health's names, made once

    async def on_message(self, topic, msg, now_ns):
        if topic == "odometry":
            self.core.on_odometry(msg)
            return []
        if topic == "pan_state":
            self.core.on_pan(msg)
            return []
        if topic == "team_ball":
            self.core.on_team_ball(msg, now_ns)
            return []
        state = self.core.on_ball(msg, now_ns)
        # the fixes used and refused by reason (kerberos.world.rps), in its health
        for k, n in self.core.counts.items():
            self.stats.extra[self._figure[k]] = n
        track = self.core.ball.track  # kicks and rebounds that restarted it (and undone); points its look back dropped
        self.stats.extra.update(track_resets=track.resets, track_reverted=track.reverted, track_dropped=track.dropped)
        if msg.source == "fisheye":  # the self-localisation's fits (kerberos.world.localization)
            self.stats.extra.update(self.core.me.fix.counts)
        return [Out("world_state", state)]
