"""The robot's side of the coach's link: its view, many times a second, fire and forget.

It gathers what the coach shows (seed 5.1.2: "the information the players are sending"):
the keeper's pose and wheels, the ball with its source and age, where the planner sends the
keeper (the predicted track's crossing), the game state with the coach's acknowledged
commands, and how many actors run; and a small camera picture about twice a second, only
while a coach is subscribed to it. Everything it publishes is ``lossy`` in the key table:
best effort, dropped under congestion, below every control topic, so the robot never waits
on the wireless (7.1, 7.2.5).
"""

from __future__ import annotations

from kerberos.actors.base import Actor, Out
from kerberos.actors.rings import RingReader
from kerberos.world.messages import RobotView, Thumbnail
from kerberos.world.vision.thumbnail import thumbnail_jpeg

VIEW_HZ = 25.0
THUMBNAIL_EVERY = 12  # views: about 2 Hz
THUMBNAIL_CAMERA = "left"
HEALTH_STALE_S = 3.0


class CoachLink(Actor):
    name = "coach_link"
    consumes = (("world_state", {}), ("decision", {}), ("odometry", {}), ("kicker_state", {}),
                ("game_state", {}), ("health", {}))
    produces = ("coach_view", "thumbnail")
    tick_period_s = 1.0 / VIEW_HZ
    tick_in_lockstep = True

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.latest: dict[str, object] = {}
        self.health: dict[str, object] = {}
        self.seq = 0
        self.bus = None
        self.reader: RingReader | None = None

    async def start(self, ctx) -> None:
        self.bus = ctx.bus  # only to ask whether a coach looks at the thumbnail (matching status)
        self.reader = RingReader(ctx.bus.robot)

    async def on_message(self, topic, msg, now_ns):
        if topic == "health":
            self.health[msg.actor] = msg
        else:
            self.latest[topic] = msg
        return []

    async def on_tick(self, now_ns):
        game = self.latest.get("game_state")
        if game is None:
            return []  # the coach commands by the robot's boot id: not known yet
        self.seq += 1
        out = [Out("coach_view", self._view(game, now_ns))]
        if self.seq % THUMBNAIL_EVERY == 0 and self.bus.has_subscribers("thumbnail"):
            frame = self.reader.latest(THUMBNAIL_CAMERA)
            if frame is not None:
                out.append(Out("thumbnail", Thumbnail(t_ns=now_ns, camera=THUMBNAIL_CAMERA,
                                                      jpeg=thumbnail_jpeg(frame.pixels))))
        return out

    def _view(self, game, now_ns: int) -> RobotView:
        w, d = self.latest.get("world_state"), self.latest.get("decision")
        odo, kick = self.latest.get("odometry"), self.latest.get("kicker_state")
        running = sum(1 for h in self.health.values()
                      if h.state == "running" and (now_ns - h.t_ns) / 1e9 < HEALTH_STALE_S)
        return RobotView(
            t_ns=now_ns, seq=self.seq, robot=self.cfg.bus.robot, boot=game.boot,
            self_x_m=w.self_x_m if w else 0.0, self_y_m=w.self_y_m if w else 0.0,
            self_theta_rad=w.self_theta_rad if w else 0.0,
            ball_valid=bool(w and w.ball_valid), ball_source=w.ball_source if w else "none",
            ball_x_m=w.ball_x_m if w else 0.0, ball_y_m=w.ball_y_m if w else 0.0, ball_z_m=w.ball_z_m if w else 0.0,
            ball_vx_mps=w.ball_vx_mps if w else 0.0, ball_vy_mps=w.ball_vy_mps if w else 0.0,
            ball_age_s=min(w.ball_age_s, 1e6) if w else 1e6,
            situation=d.situation if d else "unknown", target_x_m=d.target_x_m if d else 0.0,
            target_y_m=d.target_y_m if d else 0.0, intercept_t_s=d.intercept_t_s if d else -1.0,
            left_mps=odo.left_mps if odo else 0.0, right_mps=odo.right_mps if odo else 0.0,
            kicks_fired=kick.kicks_fired if kick else 0,
            phase=game.phase, our_score=game.our_score, their_score=game.their_score,
            coach_session=game.coach_session, acked_seq=game.acked_seq, applied=game.applied,
            actors_running=running, actors_total=len(self.health), obstacles_xy_m=w.obstacles_xy_m if w else ())

    def close(self) -> None:
        if self.reader is not None:
            self.reader.close()
