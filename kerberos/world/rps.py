"""The Robot Perceptual Space (seed 5.1): everything the keeper knows about its world.

Only the parts the seed's keeper used (5.1.8) are here: the ball (``RPSBall``), the keeper
itself (``RPSSelf``), the field and the pan angle. Each data member has a TimeToLive
(5.1.7); instead of counting it down every cycle it is computed from capture times, which
is the same thing without a clock. The seed merged the ball by priority (stereo > fisheye >
network > prediction: ``merge = "priority"``); by default every camera's fix goes into the
ball's track at its own capture time (``"both"``), the network's ball only while the cameras
have none.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

from kerberos.world.field import FieldConfig
from kerberos.world.geometry import wrap_angle
from kerberos.world.messages import BallObservation, Odometry, PanState, TeamBall, WorldState, unpack_points_mm
from kerberos.world.robot import RobotConfig
from kerberos.world.ball_track import BallTrack, TrackConfig
from kerberos.world.localization import FieldLineMap, LocalizationConfig, OdometryFix, fit_pose, search_pose

_NS = 1_000_000_000
NO_CAUSE = ("none", 0, 0)  # (camera, seq, capture t_ns) of a state no frame caused
_POS_LIMIT = 100.0  # WorldState position range
_VEL_LIMIT = 50.0  # WorldState velocity range
MERGES = ("priority", "weighted", "both")
STATE_BALLS = ("fix", "track")


@dataclass(frozen=True, slots=True)
class RPSConfig:
    """TimeToLives, merge rule and odometry history of the keeper's RPS."""

    ball_ttl_s: float = 0.5  # an observation is valid this long after its capture
    team_ball_ttl_s: float = 1.0  # a team ball (another robot's, via the coach) this long
    stereo_hold_s: float = 0.08  # a fisheye ball does not override a stereo one this young
    # "priority" (seed 5.1.7: a fisheye ball never overrides a stereo one younger than
    # stereo_hold_s, so at 25 Hz the fisheye is unused while the stereo sees the ball),
    # "weighted" (fuse a fisheye fix with the stereo track's prediction by inverse variance and
    # add that; a ball kicked from rest was moving with the right speed 40 ms sooner than with
    # "priority", measured) or "both" (every fix into the track at its own capture time, a
    # stereo fix that reports after a later fisheye one put in its place)
    merge: str = "both"
    # a fix so far off the track that it would restart it at once is not used while the other
    # camera's newest fix, captured within this, lay on the track (a stereo pair matched on
    # something else than the ball, seen 0.7-1 m off it while the fisheye followed it); None: off
    dispute_s: float | None = 0.05
    # a flying track makes the fisheye's floor fixes untrusted (a ball in the air projects wrongly
    # on the floor); this many in a row that lie still within still_floor_m while the track moved
    # still_floor_track_m between them are a ball on the floor the flying one cannot be (a shot
    # over, the ball placed anew): the track restarts from them (0: never)
    still_floor_fixes: int = 3
    still_floor_m: float = 0.05
    still_floor_track_m: float = 0.2
    # the ball a state shows for a fix: "fix" (the camera's fix as it came) or "track" (the
    # track's ball at the fix's time, once the fix is in a ready track: two cameras that place a
    # still ball apart, within the track's gate, then give one ball, not one each frame in turn)
    state_ball: str = "track"
    # a fix beyond the field's walls (the goals' backs at the ends) by more than this, or than
    # three of its own errors, is something else (seen: the stereo matched on something 1.6 m
    # beyond the side wall while the head looked back into the goal)
    outside_margin_m: float = 0.3
    stereo_rel_sigma: float = 0.10  # stereo error ~10% of the distance (seed 4.3.6)
    fisheye_rel_sigma: float = 0.10  # fisheye radius error ~10% on the ground (seed 4.4.3)
    min_sigma_m: float = 0.02
    # the other robots the fisheye saw (seed 7.2's wish; 5.1's "evils" and "goods", teams not told
    # apart) stay in the state this long after their frame; those beyond the field's lines are not
    # robots in play (people beside the field, the goal's dark inside)
    obstacle_ttl_s: float = 0.3
    odom_history_s: float = 1.0  # how far back observations can be placed on the keeper's path
    odom_max_extrapolation_s: float = 0.2  # past the newest odometry, dead-reckon this long at most
    self_ttl_s: float = 0.5  # odometry older than this: the keeper is lost
    track: TrackConfig = field(default_factory=TrackConfig)
    # the keeper's pose corrected by the field's lines in the fisheye (seed 4.4.1, 7.2.1)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)

    def __post_init__(self) -> None:
        if self.state_ball not in STATE_BALLS:
            raise ValueError(f"rps.state_ball must be one of {STATE_BALLS}, got {self.state_ball!r}")
        if self.merge not in MERGES:
            raise ValueError(f"rps.merge must be one of {MERGES}, got {self.merge!r}")
        if self.still_floor_fixes < 0 or self.still_floor_fixes == 1:
            raise ValueError(f"rps.still_floor_fixes must be 0 (off) or at least 2, got {self.still_floor_fixes}")
        for name in ("still_floor_m", "still_floor_track_m", "outside_margin_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"rps.{name} must be positive, got {getattr(self, name)}")
        if self.dispute_s is not None and self.dispute_s < 0:
            raise ValueError(f"rps.dispute_s must not be negative, got {self.dispute_s}")
        for name in ("ball_ttl_s", "odom_history_s", "self_ttl_s", "obstacle_ttl_s"):
            if getattr(self, name) <= 0:
                raise ValueError(f"rps.{name} must be positive, got {getattr(self, name)}")


class RPSObject:
    """Base of the moving-object data members (5.1.5): position, source and TimeToLive."""

    def __init__(self, ttl_max_s: float) -> None:
        self.ttl_max_s = ttl_max_s
        self.t_ns: int | None = None  # capture time of the last observation
        self.source = "none"
        self.xyz_m = (0.0, 0.0, 0.0)  # global (field) position
        self.local_xyz_m = (0.0, 0.0, 0.0)  # robot-local position as observed

    def update(self, t_ns: int, source: str, xyz_m: tuple, local_xyz_m: tuple) -> None:
        self.t_ns, self.source = t_ns, source
        self.xyz_m, self.local_xyz_m = tuple(xyz_m), tuple(local_xyz_m)

    def age_s(self, now_ns: int) -> float:
        return math.inf if self.t_ns is None else max(0.0, (now_ns - self.t_ns) / _NS)

    def ttl_s(self, now_ns: int) -> float:
        """TimeToLive left at ``now_ns``; not valid once it drops to zero (5.1.7)."""
        return self.ttl_max_s - self.age_s(now_ns)

    def valid(self, now_ns: int) -> bool:
        return self.ttl_s(now_ns) > 0.0


class RPSBall(RPSObject):
    """The ball: an RPSObject with its track model and the last stereo sighting."""

    def __init__(self, ttl_max_s: float, track: BallTrack) -> None:
        super().__init__(ttl_max_s)
        self.track = track
        self.stereo_t_ns: int | None = None
        self.stereo_sigma_m = 0.0
        self.stereo_z_m = 0.0  # the newest stereo sighting's height


class RPSSelf:
    """The keeper itself (5.1.5) from odometry, with a short pose history.

    The locators report robot-local positions measured at a frame's capture time, so the
    pose used to make them global must be the pose at that time, not the newest one. The
    history is the odometry's own (``odometry_at``); ``pose_at`` is on the field, through the
    correction the field's lines give (``fix``, ``kerberos.world.localization``).
    """

    def __init__(self, start_pose: tuple[float, float, float], cfg: RPSConfig) -> None:
        self._start, self._cfg = start_pose, cfg
        self._t: list[int] = []
        self._pose: list[tuple[float, float, float]] = []  # theta unwrapped for interpolation
        self.v_mps = self.omega_radps = 0.0
        self.fix = OdometryFix(start_pose[:2], cfg.localization)

    def update(self, msg: Odometry) -> bool:
        """Append one odometry sample; older than the newest ones are dropped (False)."""
        if self._t and msg.t_ns < self._t[-1]:
            return False
        theta = msg.theta_rad
        if self._pose:
            last = self._pose[-1]
            theta = last[2] + wrap_angle(msg.theta_rad - last[2])
            self.fix.drove(math.hypot(msg.x_m - last[0], msg.y_m - last[1]), theta - last[2])
        self._t.append(msg.t_ns)
        self._pose.append((msg.x_m, msg.y_m, theta))
        self.v_mps, self.omega_radps = msg.v_mps, msg.omega_radps
        keep_from = bisect.bisect_left(self._t, msg.t_ns - int(self._cfg.odom_history_s * _NS))
        del self._t[:keep_from], self._pose[:keep_from]
        return True

    def lost(self, now_ns: int) -> bool:
        return not self._t or (now_ns - self._t[-1]) / _NS > self._cfg.self_ttl_s

    def pose_at(self, t_ns: int) -> tuple[float, float, float]:
        """(x_m, y_m, theta_rad) on the field at ``t_ns``."""
        return self.fix.to_field(self.odometry_at(t_ns))

    def odometry_at(self, t_ns: int) -> tuple[float, float, float]:
        """The odometry's pose at ``t_ns``: interpolated, or dead-reckoned a short while."""
        if not self._t:
            return self._start
        i = bisect.bisect_right(self._t, t_ns)
        if i == 0:
            x, y, th = self._pose[0]
        elif i == len(self._t):
            dt = min((t_ns - self._t[-1]) / _NS, self._cfg.odom_max_extrapolation_s)
            x, y, th = self._pose[-1]
            mid = th + 0.5 * self.omega_radps * dt  # midpoint heading of the arc
            x, y = x + self.v_mps * dt * math.cos(mid), y + self.v_mps * dt * math.sin(mid)
            th += self.omega_radps * dt
        else:
            w = (t_ns - self._t[i - 1]) / (self._t[i] - self._t[i - 1])
            a, b = self._pose[i - 1], self._pose[i]
            x, y, th = (a[k] + w * (b[k] - a[k]) for k in range(3))
        return x, y, wrap_angle(th)


def _clamp(v: float, limit: float) -> float:
    return max(-limit, min(limit, float(v)))


class RPS:
    """The keeper's RPS (RGoalPS): feed it messages, read back ``WorldState``."""

    def __init__(self, field: FieldConfig, robot: RobotConfig, cfg: RPSConfig,
                 start_pose: tuple[float, float, float]) -> None:
        """``start_pose`` (x_m, y_m, theta_rad): where the keeper is before any odometry."""
        self.field, self.robot, self.cfg = field, robot, cfg
        self.ball = RPSBall(cfg.ball_ttl_s, BallTrack(cfg.track, field.ball_radius_m))
        self.me = RPSSelf(tuple(start_pose), cfg)
        self.lines = FieldLineMap(field, cfg.localization.map_res_m) if cfg.localization.enabled else None
        self.pan_rad = robot.pan_home_rad
        self.pan_offset_rad = 0.0  # the pan board's count less the head's angle, by the stereo locator
        self.counts = {"used": 0, "unseen": 0, "overridden": 0, "untrusted": 0, "stale": 0, "late": 0,
                       "disputed": 0, "still_floor": 0, "outside": 0}
        self._untrusted: list[tuple[int, tuple, float]] = []  # the fisheye's untrusted floor fixes in a row
        self._fixes: dict[str, tuple[int, float]] = {}  # per camera: its newest fix's (t_ns, residual_m)
        self.team_ball: tuple[int, float, float] | None = None  # (seen at t_ns, x_m, y_m), field
        self.obstacles: tuple[int, tuple[tuple[float, float], ...]] = (0, ())  # (frame t_ns, field points)

    def on_team_ball(self, msg: TeamBall, now_ns: int) -> None:
        """A ball another robot sees, forwarded by the coach, with its age (5.1.7).

        It ranks below our own cameras: it is the ball only while they have none (a
        prediction included), and it is never put into the track.
        """
        self.team_ball = (now_ns - int(msg.age_s * _NS), msg.x_m, msg.y_m)

    def on_odometry(self, msg: Odometry) -> None:
        self.me.update(msg)

    def on_pan(self, msg: PanState) -> None:
        self.pan_rad = msg.angle_rad

    def on_ball(self, msg: BallObservation, now_ns: int) -> WorldState:
        """Merge one locator's observation and return the state published for it."""
        self._self_update(now_ns)
        if msg.source == "stereo":
            self.pan_offset_rad = msg.pan_offset_rad
        else:
            self._localize(msg)
            self.obstacles = (msg.t_ns, self._on_field(msg.t_ns, msg.obstacles_xy_m))
        used = msg.seen and self._merge(msg)
        if not msg.seen:
            self.counts["unseen"] += 1
        cause = (msg.cause_camera, msg.cause_seq, msg.cause_t_ns)
        return self._publish(msg.t_ns, now_ns, msg.source, msg.frame_seq, observed=used, cause=cause)

    def _localize(self, msg: BallObservation) -> None:
        """Correct the odometry by the field's lines the fisheye saw (seed 4.4.1)."""
        if self.lines is None or not msg.lines_xy_mm or self.me.lost(msg.t_ns):
            return
        odo = self.me.odometry_at(msg.t_ns)
        points, fix = unpack_points_mm(msg.lines_xy_mm), self.me.fix
        if not fix.update(odo, fit_pose(self.lines, points, fix.to_field(odo), self.cfg.localization)) and fix.search_due:
            fix.relocalise(odo, search_pose(self.lines, points, fix.to_field(odo), self.cfg.localization))

    def state(self, now_ns: int, obs_source: str = "none", obs_seq: int = 0) -> WorldState:
        """The state at ``now_ns`` with the ball predicted (e.g. on a timer); no frame caused it."""
        self._self_update(now_ns)
        return self._publish(now_ns, now_ns, obs_source, obs_seq, observed=False, cause=NO_CAUSE)

    def _self_update(self, now_ns: int) -> None:
        """Throw away the ball once its TimeToLive is over (5.1.7); its track goes with it."""
        if self.ball.t_ns is not None and not self.ball.valid(now_ns) and len(self.ball.track):
            self.ball.track.clear()

    def _sigma(self, msg: BallObservation) -> float:
        if msg.sigma_m > 0.0:
            return msg.sigma_m
        rel = self.cfg.stereo_rel_sigma if msg.source == "stereo" else self.cfg.fisheye_rel_sigma
        return max(rel * math.hypot(msg.x_m, msg.y_m), self.cfg.min_sigma_m)

    def _to_global(self, msg: BallObservation) -> tuple[float, float, float]:
        """Robot-local to field coordinates with the keeper's pose at capture time."""
        # the fisheye's floor fixes are at rolling height (seed 4.4.2); a ball in the air it
        # places by its size, with the height that gives
        return (*self._field_xy(self.me.pose_at(msg.t_ns), msg.x_m, msg.y_m), max(msg.z_m, self.field.ball_radius_m))

    @staticmethod
    def _field_xy(pose: tuple[float, float, float], x_m: float, y_m: float) -> tuple[float, float]:
        """A robot-local floor point in field coordinates, the keeper at ``pose``."""
        x0, y0, th = pose
        c, s = math.cos(th), math.sin(th)
        return x0 + c * x_m - s * y_m, y0 + s * x_m + c * y_m

    def _on_field(self, t_ns: int, local_xy: tuple) -> tuple[tuple[float, float], ...]:
        """Robot-local points of a frame in field coordinates, those beyond the lines left out."""
        if not local_xy:
            return ()
        pose = self.me.pose_at(t_ns)
        hx, hy = self.field.half_length_m, self.field.half_width_m
        pts = (self._field_xy(pose, x, y) for x, y in local_xy)
        return tuple((_clamp(x, _POS_LIMIT), _clamp(y, _POS_LIMIT)) for x, y in pts if abs(x) <= hx and abs(y) <= hy)

    def _obstacles_now(self, now_ns: int) -> tuple[tuple[float, float], ...]:
        t_ns, pts = self.obstacles
        return pts if pts and (now_ns - t_ns) / _NS <= self.cfg.obstacle_ttl_s else ()

    def _merge(self, msg: BallObservation) -> bool:
        """Apply the priority rules; True when the observation became the ball."""
        xyz, sigma, ball = self._to_global(msg), self._sigma(msg), self.ball
        if self._outside(xyz, sigma):
            self.counts["outside"] += 1
            return False
        if msg.source == "stereo":
            if ball.stereo_t_ns is None or msg.t_ns > ball.stereo_t_ns:
                ball.stereo_t_ns, ball.stereo_sigma_m, ball.stereo_z_m = msg.t_ns, sigma, xyz[2]
            return self._use(msg, xyz, sigma)
        predicted = ball.track.predict(msg.t_ns) if ball.track.ready else None
        r = self.field.ball_radius_m
        airborne = r + self.cfg.track.airborne_margin_m
        # a ball a little in the air still looks its floor size and projects wrongly on the floor:
        # a floor fix is not trusted when the track says the ball flies, or (before a young track
        # knows) the newest stereo sighting, seen within the TimeToLive, was that high
        stereo_high = (ball.stereo_t_ns is not None and ball.stereo_z_m > airborne
                       and msg.t_ns - ball.stereo_t_ns < self.cfg.ball_ttl_s * _NS)
        on_floor = xyz[2] <= r + 1e-6
        if on_floor and ((predicted is not None and predicted[2] > airborne) or stereo_high):
            if not self._still_on_floor(msg.t_ns, xyz, sigma, predicted):
                self.counts["untrusted"] += 1
                return False
        self._untrusted.clear()
        hold_ns = int(self.cfg.stereo_hold_s * _NS)
        if self.cfg.merge != "both" and ball.stereo_t_ns is not None and msg.t_ns - ball.stereo_t_ns < hold_ns:
            if self.cfg.merge != "weighted" or predicted is None:
                self.counts["overridden"] += 1
                return False
            # inverse-variance fusion with the stereo track at the fisheye's capture time
            ws, wf = 1.0 / ball.stereo_sigma_m ** 2, 1.0 / sigma ** 2
            fused = ((ws * p + wf * q) / (ws + wf) for p, q in zip(predicted[:2], xyz[:2]))
            xyz = (*fused, xyz[2])
            sigma = 1.0 / math.sqrt(ws + wf)
        return self._use(msg, xyz, sigma)

    def _outside(self, xyz: tuple, sigma: float) -> bool:
        """Beyond the walls around the field (the goals' backs at the ends) by more than the margin."""
        f = self.field
        margin = max(self.cfg.outside_margin_m, self.cfg.track.reset_sigmas * sigma)
        return abs(xyz[1]) > f.half_width_m + margin or abs(xyz[0]) > f.half_length_m + f.goal_depth_m + margin

    def _still_on_floor(self, t_ns: int, xyz: tuple, sigma: float, predicted: tuple | None) -> bool:
        """Untrusted floor fixes that lie still while the flying track moves on are a ball on the
        floor (``still_floor_fixes``): the track restarts from the earlier ones, True."""
        cfg, run = self.cfg, self._untrusted
        run.append((t_ns, xyz, sigma))
        del run[:-max(cfg.still_floor_fixes, 1)]
        if cfg.still_floor_fixes == 0 or len(run) < cfg.still_floor_fixes or predicted is None:
            return False
        mx, my = (sum(p[1][k] for p in run) / len(run) for k in (0, 1))
        if max(math.hypot(p[1][0] - mx, p[1][1] - my) for p in run) > cfg.still_floor_m:
            return False
        first = self.ball.track.predict(run[0][0])
        if first is None or math.dist(first[:2], predicted[:2]) < cfg.still_floor_track_m:
            return False
        self.ball.track.clear()
        for t, p, s in run[:-1]:
            self.ball.track.add(t, *p, sigma_m=s)
        run.clear()
        self.ball.stereo_z_m = self.field.ball_radius_m  # nor is the stereo's last sighting in the air the ball
        self.counts["still_floor"] += 1
        return True

    def _disputed(self, msg: BallObservation, xyz: tuple, sigma: float) -> bool:
        """This fix would restart the track at once, but the other camera's newest fix, captured
        within ``dispute_s`` of it, lay on the track: one of them sees something else, and the
        track sides with the one it agrees with. A kick moves the ball in both cameras."""
        track, tc = self.ball.track, self.cfg.track
        if self.cfg.dispute_s is None or not track.ready:
            return False
        residual = track.residual_m(msg.t_ns, *xyz)
        other = self._fixes.get("fisheye" if msg.source == "stereo" else "stereo")
        self._fixes[msg.source] = (msg.t_ns, residual)
        return (residual > max(tc.reset_residual_m, tc.reset_sigmas * sigma) and other is not None
                and abs(msg.t_ns - other[0]) <= self.cfg.dispute_s * _NS and other[1] <= tc.suspect_residual_m)

    def _use(self, msg: BallObservation, xyz: tuple, sigma: float) -> bool:
        if self._disputed(msg, xyz, sigma):
            self.counts["disputed"] += 1
            return False
        if self.ball.t_ns is not None and msg.t_ns < self.ball.t_ns:
            # a slower pipeline's frame older than the ball we have: into the track in its place
            late = self.cfg.merge == "both" and self.ball.track.add_late(msg.t_ns, *xyz, sigma_m=sigma)
            self.counts["late" if late else "stale"] += 1
            return late
        track = self.ball.track
        track.add(msg.t_ns, *xyz, sigma_m=sigma)
        self.counts["used"] += 1
        if (self.cfg.state_ball == "track" and track.held is not None and track.held[0] == msg.t_ns
                and track.residual_m(msg.t_ns, *xyz) <= self.cfg.track.reset_sigmas * sigma):
            # held, but within its own error of the track (a far stereo fix whose error is half a
            # metre): not the ball of its state, the track's is (else two cameras that place a
            # far ball apart give a ball that jumps between them every frame)
            return True
        self.ball.update(msg.t_ns, msg.source, xyz, (msg.x_m, msg.y_m, msg.z_m))
        return True

    def _team_ball_fresh(self, now_ns: int) -> bool:
        return self.team_ball is not None and (now_ns - self.team_ball[0]) / _NS < self.cfg.team_ball_ttl_s

    def _publish_team_ball(self, t_ns: int, now_ns: int, obs_source: str, obs_seq: int,
                           cause: tuple[str, int, int]) -> WorldState:
        seen_ns, bx, by = self.team_ball
        x, y, th = self.me.pose_at(t_ns)
        age = max(0.0, (now_ns - seen_ns) / _NS)
        return WorldState(
            t_ns=t_ns, obs_source=obs_source, obs_frame_seq=obs_seq, ball_valid=True, ball_source="network",
            ball_x_m=_clamp(bx, _POS_LIMIT), ball_y_m=_clamp(by, _POS_LIMIT), ball_z_m=self.field.ball_radius_m,
            ball_vx_mps=0.0, ball_vy_mps=0.0, ball_vz_mps=0.0, ball_moving=False,
            ball_ttl_s=_clamp(self.cfg.team_ball_ttl_s - age, 100.0), ball_age_s=min(age, 1e6),
            self_x_m=_clamp(x, _POS_LIMIT), self_y_m=_clamp(y, _POS_LIMIT), self_theta_rad=th,
            self_v_mps=_clamp(self.me.v_mps, _VEL_LIMIT), pan_rad=float(self.pan_rad - self.pan_offset_rad),
            pan_offset_rad=self.pan_offset_rad, obstacles_xy_m=self._obstacles_now(now_ns),
            cause_camera=cause[0], cause_seq=cause[1], cause_t_ns=cause[2], **self._fix_fields())

    def _publish(self, t_ns: int, now_ns: int, obs_source: str, obs_seq: int,
                 observed: bool, cause: tuple[str, int, int]) -> WorldState:
        ball, valid = self.ball, self.ball.valid(now_ns)
        if not valid and self._team_ball_fresh(now_ns):
            return self._publish_team_ball(t_ns, now_ns, obs_source, obs_seq, cause)
        held = ball.track.held is not None and ball.track.held[0] == ball.t_ns
        if valid and observed and self.cfg.state_ball == "track" and ball.track.ready and not held:
            source, xyz = ball.source, ball.track.predict(t_ns)
        elif valid and (observed or held):
            # a newest sighting the track's gate holds stays the ball in the states after it,
            # not the track it left (which would flip the ball between the two every state)
            source, xyz = ball.source, ball.xyz_m
        elif valid:
            source, xyz = "prediction", ball.track.predict(t_ns) or ball.xyz_m
        else:
            source, xyz = "none", ball.xyz_m  # the last known position, for the logs
        vel = ball.track.velocity() if valid else (0.0, 0.0, 0.0)
        unc = _uncertainty_fields(ball.track.uncertainty(t_ns) if valid else None)
        x, y, th = self.me.pose_at(t_ns)
        return WorldState(
            t_ns=t_ns, obs_source=obs_source, obs_frame_seq=obs_seq,
            ball_valid=valid, ball_source=source,
            ball_x_m=_clamp(xyz[0], _POS_LIMIT), ball_y_m=_clamp(xyz[1], _POS_LIMIT),
            ball_z_m=_clamp(xyz[2], _POS_LIMIT),
            ball_vx_mps=_clamp(vel[0], _VEL_LIMIT), ball_vy_mps=_clamp(vel[1], _VEL_LIMIT),
            ball_vz_mps=_clamp(vel[2], _VEL_LIMIT),
            ball_moving=valid and ball.track.is_moving(),
            ball_ttl_s=_clamp(ball.ttl_s(now_ns), 100.0), ball_age_s=min(ball.age_s(now_ns), 1e6),
            self_x_m=_clamp(x, _POS_LIMIT), self_y_m=_clamp(y, _POS_LIMIT), self_theta_rad=th,
            self_v_mps=_clamp(self.me.v_mps, _VEL_LIMIT), pan_rad=float(self.pan_rad - self.pan_offset_rad),
            pan_offset_rad=self.pan_offset_rad, obstacles_xy_m=self._obstacles_now(now_ns),
            cause_camera=cause[0], cause_seq=cause[1], cause_t_ns=cause[2], **unc, **self._fix_fields())

    def _fix_fields(self) -> dict:
        dx, dy, dth = self.me.fix.correction
        return dict(odom_fix_x_m=_clamp(dx, _POS_LIMIT), odom_fix_y_m=_clamp(dy, _POS_LIMIT), odom_fix_theta_rad=dth)


_VAR_LIMIT = 1e4  # WorldState variance range


def _uncertainty_fields(u) -> dict:
    """WorldState's uncertainty fields of a track's ``Uncertainty`` (zeros when there is none)."""
    if u is None:
        return {}
    var = [min(max(v, 0.0), _VAR_LIMIT) for v in (*u.var_m2, *u.var_v_m2ps2)]
    cov = [_clamp(c, _VAR_LIMIT) for c in u.cov_m2ps]
    return dict(ball_var_x_m2=var[0], ball_var_y_m2=var[1], ball_var_z_m2=var[2], ball_var_vx_m2ps2=var[3],
                ball_var_vy_m2ps2=var[4], ball_var_vz_m2ps2=var[5], ball_cov_x_vx_m2ps=cov[0],
                ball_cov_y_vy_m2ps=cov[1], ball_cov_z_vz_m2ps=cov[2], ball_track_age_s=min(u.age_s, 1e6),
                ball_track_points=u.points)
