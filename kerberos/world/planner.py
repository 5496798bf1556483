"""The decision module (seed ch. 6): where to go, whether to kick, where to look.

Two behaviours, chosen by ``planner.behaviour``, both state machines written as data:

- ``"seed"``: chapter 6 as written (``SEED_SITUATIONS``): unknown ball, far ball (the line
  to a point behind the goal), close ball (the track's crossing of the base line), and the
  seed's "does nothing" for a ball behind the keeper; kick when the ball is in the zone;
  the head's no-move zone.
- ``"project"`` (``PROJECT_SITUATIONS``): what went wrong in 7.1 mended. The base line
  bends back near the posts (no gap between keeper and post); a ball far away is met from
  the bisector of the goal's angle; a shot (a ball whose 3D prediction crosses the goal
  under the bar within a horizon) is met where it meets the body, a lob where it comes
  down under the bar, and the keeper covers the likely crossing interval from the ball's
  covariance rather than a point (``kerberos.world.intercept``); a ball behind the keeper
  but not yet in the goal is swept out along the line; a ball stuck against the keeper is
  held, never kicked; kicks are timed so that the plate meets the ball
  (``kerberos.world.kickers``); the head follows the ball smoothly (6.3), or with the
  seed's no-move zone (``pan_mode``).

A situation table is an ordered tuple of ``Situation`` rows: a name, the condition to enter
it and the looser condition to stay in it (the hysteresis), and the rule that gives its
target. The first row whose condition holds is the situation; conditions are the named
predicates below, over a ``View`` of one world state.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from kerberos.world import kickers
from kerberos.world.ballistics import BallisticsConfig
from kerberos.world.base_line import BaseLine
from kerberos.world.drive import Pose
from kerberos.world.field import FieldConfig
from kerberos.world.geometry import wrap_angle
from kerberos.world.intercept import Crossing, cover_y, shot_crossing
from kerberos.world.localization import OdometryFix
from kerberos.world.messages import Decision, DriveCommand, KickCommand, PanCommand, WorldState
from kerberos.world.robot import RobotConfig

_NS = 1_000_000_000
HEADING_RAD = math.pi / 2.0  # the keeper drives along the goal, right side to the field (6.1)
BEHAVIOURS = ("seed", "project")
PAN_MODES = ("smooth", "no_move_zone")


@dataclass(frozen=True, slots=True)
class PlannerConfig:
    """Distances in metres from our goal line and goal centre, times in seconds."""

    behaviour: str = "project"  # "seed": the seed's chapter 6 as written; "project": this project's
    base_line_dist_m: float = 0.35  # the base line, this far in front of our goal line
    base_end_margin_m: float = 0.15  # half length of the base line = half goal width - this
    behind_goal_dist_m: float = 1.0  # the "far" rule aims from a point this far behind the goal
    close_dist_m: float = 3.0  # ball nearer our goal centre than this: "close"
    close_hysteresis_m: float = 0.3  # ... and it stays close until this much further away
    behind_hysteresis_m: float = 0.05  # a ball behind the keeper must be this far in front again
    unknown_timeout_s: float = 1.0  # ball unknown this long: back to the base position
    min_approach_mps: float = 0.2  # slower towards the goal: no track crossing, "far" rule
    max_extrapolation_s: float = 0.3  # the state's ball is moved forward to now at most this
    position_speed_mps: float = 1.0  # speed limit of the positioning moves
    kick_zone_depth_m: float | None = None  # ball surface to side; None: robot.kicker_zone_m
    kick_zone_half_length_m: float | None = None  # along the side; None: half the body length
    kick_both_band_m: float = 0.06  # ball this near the middle of the kickers: fire both
    kick_refire_s: float = 0.5
    kick_duration_ms: int = 100
    pan_no_move_deg: float = 12.0  # half width of the no-move zone (6.3)
    # --- the project's behaviour (ignored by "seed") ---
    # the base line's ends this much nearer the goal line (7.1). In this hall the straight line
    # reaching the post already leaves no gap (12.5 cm behind the keeper, less than a ball), and
    # steering along a bend swung the heading by up to 6 degrees (measured): 0 by default
    curve_depth_m: float = 0.0
    curve_length_m: float = 0.30  # ... bending over this much of each end
    end_margin_m: float = 0.12  # the project's line ends this far inside the posts (its side at the post)
    far_speed_mps: float = 1.5  # positioning speed for a far ball
    far_rule: str = "bisector"  # "bisector" of the goal's angle, or the seed's "behind_goal" point
    far_dead_band_m: float = 0.04  # a far target moves only when the new one is this far off
    far_median_of: int = 5  # ... the new one being the median of the last this many (one stray frame is none)
    shot_horizon_s: float = 2.0  # a ball predicted to cross the goal within this is a shot
    shot_horizon_hysteresis_s: float = 0.4
    # a restarted (young) track holds the shot only when its ball is within this of where the
    # shot's ball would be now: a rebound or deflection starts where the old track left off, a
    # ball placed anew (a referee's, a second ball) does not
    shot_hold_m: float = 0.6
    # a shot whose path meets another robot before the goal (it passes within deflect_radius_m of
    # its centre: half a 45 cm robot's diagonal, the ball's radius and 10 cm) is met from where
    # the bisector of the goal's angle at that point meets the line, not where the path crosses
    # it: the robot deflects it, nobody knows where (traced: a keeper that ran to cover the first
    # path could not stop and come back in the 0.3-0.4 s left after the deflection)
    deflect_hedge: bool = True
    deflect_radius_m: float = 0.53
    shot_mouth_margin_m: float = 0.4  # ... crossing at most this far outside the posts
    shot_bar_margin_m: float = 0.15  # ... and at most this far over the bar
    shot_sigmas: float = 2.0  # ... and coming at the goal faster than this many sigma of its speed
    cover_sigma_floor_m: float = 0.05  # the crossing interval is at least this wide (1 sigma)
    stuck_gap_m: float = 0.04  # ball surface this near the body, and slow: stuck
    stuck_speed_mps: float = 0.25
    stuck_hysteresis_m: float = 0.05
    sweep_past_m: float = 0.5  # a ball behind the keeper is swept out: drive this far past it
    # ... to the side it lies on; a ball straight behind the keeper's centre would flip the side
    # with every frame's noise: the side changes only once the ball is this far on the other
    sweep_side_hysteresis_m: float = 0.05
    kick_lead_s: float = 0.04  # kick command to plate out (the kicker board's latency)
    kick_window_ms: int = 150  # the project's plate stays out this long
    kick_min_approach_mps: float = 0.4  # a ball slower at the side is not kicked (stuck, resting)
    pan_mode: str = "smooth"  # "smooth" (6.3's wish) or "no_move_zone" (what the seed built)
    pan_lead_s: float = 0.06  # the smooth head looks where the ball will be this much later
    pan_dead_band_deg: float = 1.5  # ... and moves only when that is this far from its target (a shot)
    pan_still_dead_band_deg: float = 6.0  # ... or this far, in any other situation (a still ball's noise)
    ballistics: BallisticsConfig = field(default_factory=BallisticsConfig)

    def __post_init__(self) -> None:
        if self.behaviour not in BEHAVIOURS:
            raise ValueError(f"planner.behaviour must be one of {BEHAVIOURS}, got {self.behaviour!r}")
        if self.far_rule not in ("bisector", "behind_goal"):
            raise ValueError(f"planner.far_rule must be 'bisector' or 'behind_goal', got {self.far_rule!r}")
        if self.pan_mode not in PAN_MODES:
            raise ValueError(f"planner.pan_mode must be one of {PAN_MODES}, got {self.pan_mode!r}")
        for name in ("close_dist_m", "unknown_timeout_s", "kick_refire_s", "pan_no_move_deg", "shot_horizon_s",
                     "cover_sigma_floor_m", "shot_hold_m", "deflect_radius_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"planner.{name} must be positive, got {getattr(self, name)}")


def base_pose(field_cfg: FieldConfig, cfg: PlannerConfig) -> Pose:
    """The base position (seed 6.1): the middle of the base line, sides parallel to the goal.

    The keeper is put down here at kick-off; it is the one statement of the start pose.
    """
    return Pose(field_cfg.our_goal_line_x_m + cfg.base_line_dist_m, 0.0, HEADING_RAD)


def base_line(field_cfg: FieldConfig, cfg: PlannerConfig) -> BaseLine:
    """The behaviour's base line: the seed's straight one, or the project's curved at the posts."""
    if cfg.behaviour == "seed":
        return BaseLine(field_cfg.our_goal_line_x_m, cfg.base_line_dist_m,
                        field_cfg.half_goal_width_m - cfg.base_end_margin_m)
    return BaseLine(field_cfg.our_goal_line_x_m, cfg.base_line_dist_m, field_cfg.half_goal_width_m - cfg.end_margin_m,
                    cfg.curve_depth_m, cfg.curve_length_m)


@dataclass(frozen=True, slots=True)
class PlannerOutput:
    decision: Decision
    drive: DriveCommand
    pan: PanCommand
    kick: KickCommand | None


@dataclass(frozen=True, slots=True)
class View:
    """One world state as the situation tables see it (ball moved forward to now)."""

    valid: bool
    bx: float
    by: float
    vx: float
    vy: float
    moving: bool
    sx: float
    sy: float
    dist_goal_m: float  # ball to our goal centre
    unknown_s: float  # how long the ball has been unknown (0 while known)
    bz: float = 0.0
    speed_mps: float = 0.0
    gap_m: float = math.inf  # ball surface to the keeper's body (footprint), 0 when touching
    shot: Crossing | None = None  # the project's prediction of the shot, from the state's time
    shot_in_s: float = math.inf  # time from now until the shot crosses the goal line
    sigma_vx: float = 0.0  # the ball's speed towards the goal is this uncertain (1 sigma, m/s)
    sigma_v: float = 0.0  # ... and its speed over the floor
    young: bool = False  # the ball's track has just (re)started: too few points to fit
    from_shot_m: float = math.inf  # the ball from where the last shot's ball would be now
    half_goal_m: float = 1.0  # the goal the predicates defend
    goal_height_m: float = 1.0
    obstacles: tuple[tuple[float, float], ...] = ()  # other robots (field x, y), from the fisheye


@dataclass(frozen=True, slots=True)
class Situation:
    """A row of a situation table: its name, when to enter it, when to stay in it."""

    name: str
    enter: Callable[[View, PlannerConfig], bool]
    stay: Callable[[View, PlannerConfig], bool]


def _always(v: View, c: PlannerConfig) -> bool:
    return True


# --- conditions (named, so that tests and the docs can hold them against the report) -------

def ball_unknown(v: View, c: PlannerConfig) -> bool:
    return not v.valid


def behind_keeper(v: View, c: PlannerConfig) -> bool:
    return v.bx < v.sx


def still_behind_keeper(v: View, c: PlannerConfig) -> bool:
    return v.bx < v.sx + c.behind_hysteresis_m


def ball_close(v: View, c: PlannerConfig) -> bool:
    return v.dist_goal_m < c.close_dist_m


def still_close(v: View, c: PlannerConfig) -> bool:
    return v.dist_goal_m < c.close_dist_m + c.close_hysteresis_m


def stuck_at_keeper(v: View, c: PlannerConfig) -> bool:
    """A slow ball against the body's field side or ends: held there (by an opponent, 7.1) or
    come to rest at it. (One against its back is behind it.)"""
    return v.gap_m <= c.stuck_gap_m and v.speed_mps < c.stuck_speed_mps and v.bx >= v.sx


def still_stuck(v: View, c: PlannerConfig) -> bool:
    return (v.gap_m <= c.stuck_gap_m + c.stuck_hysteresis_m and v.speed_mps < 2.0 * c.stuck_speed_mps
            and v.bx >= v.sx - c.behind_hysteresis_m)


def really_moving(v: View, c: PlannerConfig) -> bool:
    """The track says moving, and its speed is more than ``shot_sigmas`` of its own noise."""
    return v.moving and v.speed_mps > c.shot_sigmas * v.sigma_v


def _shot_within(v: View, c: PlannerConfig, horizon_s: float, margin: float) -> bool:
    """Coming at the goal, and not surely wide or over: the posts and the bar are held against
    the prediction less ``shot_sigmas`` of its own uncertainty (a young lob's fit flies high)."""
    s = v.shot
    toward = -v.vx > max(c.min_approach_mps, c.shot_sigmas * v.sigma_vx / margin)
    k = c.shot_sigmas
    return (s is not None and toward and v.shot_in_s <= horizon_s
            and abs(s.goal_y_m) - k * s.sigma_goal_y_m <= v.half_goal_m + c.shot_mouth_margin_m * margin
            and s.goal_z_m - k * s.sigma_goal_z_m <= v.goal_height_m + c.shot_bar_margin_m * margin)


def shot_coming(v: View, c: PlannerConfig) -> bool:
    """The ball's 3D prediction crosses the goal line near the mouth, under the bar, soon."""
    return _shot_within(v, c, c.shot_horizon_s, 1.0)


def shot_still_coming(v: View, c: PlannerConfig) -> bool:
    """Looser, and held while the track restarts (a rebound or a deflection: a few frames
    without a fit are no reason to give the shot up)."""
    return ((v.valid and v.young and v.from_shot_m <= c.shot_hold_m)
            or _shot_within(v, c, c.shot_horizon_s + c.shot_horizon_hysteresis_s, 1.5))


SEED_SITUATIONS: tuple[Situation, ...] = (
    Situation("unknown", ball_unknown, ball_unknown),
    # seed 7.1: a ball behind the keeper but not yet in the goal gets no response
    Situation("behind", behind_keeper, still_behind_keeper),
    Situation("close", ball_close, still_close),
    Situation("far", _always, _always),
)
SITUATIONS = SEED_SITUATIONS  # the seed's table (kept under its old name)

PROJECT_SITUATIONS: tuple[Situation, ...] = (
    Situation("unknown", ball_unknown, ball_unknown),
    Situation("stuck", stuck_at_keeper, still_stuck),
    Situation("behind", behind_keeper, still_behind_keeper),
    Situation("shot", shot_coming, shot_still_coming),
    Situation("far", _always, _always),
)
TABLES = {"seed": SEED_SITUATIONS, "project": PROJECT_SITUATIONS}


@dataclass(frozen=True, slots=True)
class _Target:
    x_m: float
    y_m: float
    mode: str  # "position", "fast" or "stop"
    intercept_t_s: float = -1.0  # -1: no interception predicted
    speed_mps: float | None = None  # None: the mode's


class Planner:
    """Decisions for one world state at a time; keeps the situation, its targets, the last kick."""

    def __init__(self, field_cfg: FieldConfig, robot: RobotConfig, cfg: PlannerConfig = PlannerConfig(),
                 min_fit_points: int = 3) -> None:
        """``min_fit_points``: a track with fewer points has no velocity yet (``rps.track.min_points``)."""
        self.min_fit_points = min_fit_points
        self.field, self.robot, self.cfg = field_cfg, robot, cfg
        self.project = cfg.behaviour == "project"
        self.table = TABLES[cfg.behaviour]
        self.line = base_line(field_cfg, cfg)
        home = base_pose(field_cfg, cfg)
        self.home_xy_m = (home.x_m, home.y_m)  # the pivot of the RPS's odometry correction (its start)
        self.base_x_m = self.line.x_m
        self.base_half_m = self.line.half_length_m
        self.behind_x_m = field_cfg.our_goal_line_x_m - cfg.behind_goal_dist_m
        self.kick_depth_m = robot.kicker_zone_m if cfg.kick_zone_depth_m is None else cfg.kick_zone_depth_m
        self.kick_half_m = (robot.body_length_m / 2.0 if cfg.kick_zone_half_length_m is None
                            else cfg.kick_zone_half_length_m)
        self.situation = "unknown"
        self._pan_target: float | None = None
        self._last_kick_ns: int | None = None
        self._known_ns: int | None = None  # last call with a known ball (or the first call)
        self._far_y: float | None = None  # the far target held inside its dead band
        self._far_recent: deque[float] = deque(maxlen=max(1, cfg.far_median_of))
        self._shot_y: float | None = None  # the last shot target, held while the track restarts
        self._shot_ball: tuple[int, float, float, float, float] | None = None  # (t_ns, x, y, vx, vy) of its ball
        self._sweep_side: float | None = None  # +1 / -1: the side a ball behind is swept to

    def decide(self, state: WorldState, now_ns: int) -> PlannerOutput:
        v = self._view(state, now_ns)
        self.situation = next(s.name for s in self.table
                              if (s.stay if s.name == self.situation else s.enter)(v, self.cfg))
        if self.situation != "far":
            self._far_y = None
            self._far_recent.clear()
        if self.situation != "shot":
            self._shot_y = None
            self._shot_ball = None
        elif v.shot is not None:
            self._shot_ball = (now_ns, v.bx, v.by, v.vx, v.vy)
        if self.situation != "behind":
            self._sweep_side = None
        target = self._rule()(self, v)
        kick = self._kick_project(v, state, now_ns) if self.project else self._kick(v, state, now_ns)
        pan = self._pan(v, state)
        speed = target.speed_mps if target.speed_mps is not None else {
            "fast": self.robot.max_wheel_speed_mps, "position": self.cfg.position_speed_mps, "stop": 0.0}[target.mode]
        # every command says which frame caused it, for the latency measured where it is carried out
        cause = dict(cause_camera=state.cause_camera, cause_seq=state.cause_seq, cause_t_ns=state.cause_t_ns)
        duration = self.cfg.kick_window_ms if self.project else self.cfg.kick_duration_ms
        decision = Decision(
            t_ns=state.t_ns, obs_source=state.obs_source, obs_frame_seq=state.obs_frame_seq,
            situation=self.situation, target_x_m=target.x_m, target_y_m=target.y_m,
            intercept_t_s=min(target.intercept_t_s, 1000.0), kick=kick, pan_target_rad=pan,
            drive_mode=target.mode, **cause)
        # the drive steers by its own odometry: the target goes into that frame (the RPS's correction)
        fix = (state.odom_fix_x_m, state.odom_fix_y_m, state.odom_fix_theta_rad)
        dx, dy, dth = OdometryFix.invert(fix, self.home_xy_m, (target.x_m, target.y_m, HEADING_RAD))
        return PlannerOutput(
            decision=decision,
            drive=DriveCommand(t_ns=now_ns, target_x_m=dx, target_y_m=dy,
                               target_theta_rad=dth, mode=target.mode, max_speed_mps=speed, **cause),
            pan=PanCommand(t_ns=now_ns, target_rad=pan, count_offset_rad=state.pan_offset_rad, **cause),
            kick=None if kick == "none" else KickCommand(t_ns=now_ns, kicker=kick, duration_ms=duration, **cause))

    def _rule(self) -> Callable[[Planner, View], _Target]:
        return (self._PROJECT_TARGETS if self.project else self._TARGETS)[self.situation]

    def _view(self, state: WorldState, now_ns: int) -> View:
        if self._known_ns is None or state.ball_valid:
            self._known_ns = now_ns
        bx, by = state.ball_x_m, state.ball_y_m
        dt = min(max((now_ns - state.t_ns) / _NS, 0.0), self.cfg.max_extrapolation_s)
        if state.ball_valid and state.ball_moving:
            # the state is about its capture time; the decision is about now
            bx, by = bx + state.ball_vx_mps * dt, by + state.ball_vy_mps * dt
        shot, shot_in = None, math.inf
        if self.project and state.ball_valid and state.ball_moving:
            r = self.field.ball_radius_m
            shot = shot_crossing(state, self.line.x_at(state.self_y_m), self.robot.body_width_m / 2 + r,
                                 self.robot.body_height_m + r, self.field.our_goal_line_x_m, r, self.cfg.ballistics)
            if shot is not None:
                shot_in = shot.goal_t_s - (now_ns - state.t_ns) / _NS
        speed = math.hypot(state.ball_vx_mps, state.ball_vy_mps) if state.ball_moving else 0.0
        return View(valid=state.ball_valid, bx=bx, by=by, vx=state.ball_vx_mps,
                    vy=state.ball_vy_mps, moving=state.ball_moving,
                    sx=state.self_x_m, sy=state.self_y_m,
                    dist_goal_m=math.hypot(bx - self.field.our_goal_line_x_m, by),
                    unknown_s=(now_ns - self._known_ns) / _NS, bz=state.ball_z_m, speed_mps=speed,
                    gap_m=self._gap(bx, by, state), shot=shot, shot_in_s=shot_in,
                    sigma_vx=math.sqrt(state.ball_var_vx_m2ps2),
                    sigma_v=math.sqrt(state.ball_var_vx_m2ps2 + state.ball_var_vy_m2ps2),
                    young=state.ball_valid and state.ball_track_points < self.min_fit_points,
                    from_shot_m=self._from_shot(bx, by, now_ns),
                    half_goal_m=self.field.half_goal_width_m, goal_height_m=self.field.goal_height_m,
                    obstacles=state.obstacles_xy_m)

    def _from_shot(self, bx: float, by: float, now_ns: int) -> float:
        """How far the ball is from where the last shot's ball would be now (inf: no shot)."""
        if self._shot_ball is None:
            return math.inf
        t_ns, x, y, vx, vy = self._shot_ball
        dt = (now_ns - t_ns) / _NS
        return math.hypot(bx - (x + vx * dt), by - (y + vy * dt))

    def _gap(self, bx: float, by: float, state: WorldState) -> float:
        """Ball surface to the keeper's footprint (0 when it touches or overlaps)."""
        c, s = math.cos(state.self_theta_rad), math.sin(state.self_theta_rad)
        dx, dy = bx - state.self_x_m, by - state.self_y_m
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ex = max(0.0, abs(lx) - self.robot.body_length_m / 2)
        ey = max(0.0, abs(ly) - self.robot.body_width_m / 2)
        return max(0.0, math.hypot(ex, ey) - self.field.ball_radius_m)

    def _clamp_y(self, y_m: float) -> float:
        """The keeper never passes the ends of the base line (6.1)."""
        return max(-self.base_half_m, min(self.base_half_m, y_m))

    # --- where to go, the seed's rules (6.1) -----------------------------------------------

    def _stay(self, v: View) -> _Target:
        return _Target(v.sx, v.sy, "stop")

    def _unknown(self, v: View) -> _Target:
        """Stay (the ball may be out of sight a moment), then go to the base position."""
        if v.unknown_s < self.cfg.unknown_timeout_s:
            return self._stay(v)
        return _Target(self.base_x_m, 0.0, "position")

    def _far(self, v: View) -> _Target:
        """The base line's crossing with the line from the ball to the point behind the goal."""
        dx = v.bx - self.behind_x_m
        y = v.by * (self.base_x_m - self.behind_x_m) / dx if dx > 1e-6 else v.by
        return _Target(self.base_x_m, self._clamp_y(y), "position")

    def _close(self, v: View) -> _Target:
        """Stand in the ball's track: its crossing with the base line, as fast as possible."""
        if v.moving and v.vx < -self.cfg.min_approach_mps:
            t = (self.base_x_m - v.bx) / v.vx
            if t >= 0.0:
                return _Target(self.base_x_m, self._clamp_y(v.by + v.vy * t), "fast", t)
        return self._far(v)

    _TARGETS: dict[str, Callable[[Planner, View], _Target]] = {
        "unknown": _unknown, "behind": _stay, "close": _close, "far": _far}

    # --- where to go, the project's rules ----------------------------------------------------

    def _on_line(self, y_m: float, mode: str, t_s: float = -1.0, speed: float | None = None) -> _Target:
        y = self.line.clamp_y(y_m)
        return _Target(self.line.x_at(y), y, mode, t_s, speed)

    def _far_rule_y(self, v: View) -> float:
        """Where to wait for a far ball: ``far_rule`` "bisector" (of the goal's angle at the ball)
        or "behind_goal" (the seed's line to a point behind the goal, 6.1), on this base line."""
        if self.cfg.far_rule == "bisector":
            return self.line.bisector_y(v.bx, v.by, self.field.half_goal_width_m)
        dx = v.bx - self.behind_x_m
        return self.line.clamp_y(v.by * (self.line.x_m - self.behind_x_m) / dx if dx > 1e-6 else v.by)

    def _bisector(self, v: View) -> _Target:
        """The far rule's point of the base line, held inside a dead band (no dithering)."""
        self._far_recent.append(self._far_rule_y(v))
        y = statistics.median(self._far_recent)
        if self._far_y is None or abs(y - self._far_y) > self.cfg.far_dead_band_m:
            self._far_y = y
        return self._on_line(self._far_y, "position", speed=self.cfg.far_speed_mps)

    def _shot(self, v: View) -> _Target:
        """Cover the likely crossing interval where the shot meets the body (7.1: lobs, posts)."""
        s = v.shot
        if s is None:  # the track restarts: hold on
            return self._bisector(v) if self._shot_y is None else self._on_line(self._shot_y, "fast")
        meets = self._deflector(v) if self.cfg.deflect_hedge else None
        if meets is not None:
            y = self.line.bisector_y(*meets, self.field.half_goal_width_m)
        else:
            half_cover = self.robot.body_length_m / 2 + self.field.ball_radius_m
            y = cover_y(s, half_cover, self.field.half_goal_width_m, -self.line.half_length_m,
                        self.line.half_length_m, self.cfg.cover_sigma_floor_m, self.field.our_goal_line_x_m)
        self._shot_y = y
        return self._on_line(y, "fast", max(v.shot_in_s, 0.0))

    def _deflector(self, v: View) -> tuple[float, float] | None:
        """Where the ball, rolling on as it goes, first meets another robot before it crosses
        the goal line (None: it meets none). On the floor plane; a ball in the air over a robot
        is met the same (a lob passing a robot rarely is a shot at all)."""
        sp2 = v.vx * v.vx + v.vy * v.vy
        if sp2 < 1e-6 or not v.obstacles:
            return None
        first = None
        for ox, oy in v.obstacles:
            t = ((ox - v.bx) * v.vx + (oy - v.by) * v.vy) / sp2  # closest approach, seconds from now
            if t <= 0.0 or t >= v.shot_in_s or (first is not None and t >= first[0]):
                continue
            px, py = v.bx + v.vx * t, v.by + v.vy * t
            if math.hypot(px - ox, py - oy) < self.cfg.deflect_radius_m:
                first = (t, px, py)
        return None if first is None else (first[1], first[2])

    def _sweep(self, v: View) -> _Target:
        """A ball behind the keeper, not yet in: push it out along the goal line with the body's
        end, if the body can reach it; else there is nothing to do (the seed's answer)."""
        reach = self.robot.body_width_m / 2 + self.field.ball_radius_m
        if v.bx < v.sx - reach:
            return self._stay(v)
        d = v.by - v.sy
        if self._sweep_side is None or d * self._sweep_side < -self.cfg.sweep_side_hysteresis_m:
            self._sweep_side = 1.0 if d >= 0.0 else -1.0
        y = v.by + self._sweep_side * self.cfg.sweep_past_m
        limit = self.field.half_goal_width_m + self.cfg.sweep_past_m
        return _Target(v.sx, max(-limit, min(limit, y)), "fast")

    _PROJECT_TARGETS: dict[str, Callable[[Planner, View], _Target]] = {
        "unknown": _unknown, "stuck": _stay, "behind": _sweep, "shot": _shot, "far": _bisector}

    # --- kickers (6.2) ----------------------------------------------------------------------

    def _side(self, v: View, state: WorldState) -> kickers.SideView:
        return kickers.side_view((v.bx, v.by), (v.vx, v.vy) if v.moving else (0.0, 0.0),
                                 (state.self_x_m, state.self_y_m, state.self_theta_rad), self.robot.body_width_m / 2)

    def _may_fire(self, now_ns: int) -> bool:
        return self._last_kick_ns is None or now_ns - self._last_kick_ns >= self.cfg.kick_refire_s * _NS

    def _fire(self, along_m: float, now_ns: int) -> str:
        self._last_kick_ns = now_ns
        d_left, d_right = (abs(along_m - off) for off in self.robot.kicker_offsets_m)
        if abs(d_left - d_right) <= self.cfg.kick_both_band_m:
            return "both"
        return "left" if d_left < d_right else "right"

    def _kick(self, v: View, state: WorldState, now_ns: int) -> str:
        """The seed's: fire when the ball is in the zone in front of the field-facing side."""
        if not v.valid or not self._may_fire(now_ns):
            return "none"
        side = self._side(v, state)
        if not kickers.in_zone(side, self.field.ball_radius_m, self.kick_depth_m, self.kick_half_m):
            return "none"
        return self._fire(side.lx_m, now_ns)

    def _kick_project(self, v: View, state: WorldState, now_ns: int) -> str:
        """Fire so that the plate meets a ball coming at it; never at a stuck or resting ball."""
        if not v.valid or not v.moving or self.situation in ("stuck", "unknown") or not self._may_fire(now_ns):
            return "none"
        if v.bz - self.field.ball_radius_m > PLATE_TOP_M:
            return "none"
        r = self.robot
        plate_half = r.body_length_m / 4 + 0.5 * self.field.ball_radius_m
        along = kickers.timed_kick(self._side(v, state), self.field.ball_radius_m, r.kicker_zone_m, plate_half,
                                   r.kicker_offsets_m, self.cfg.kick_lead_s, self.cfg.kick_window_ms / 1000.0,
                                   self.cfg.kick_min_approach_mps)
        return "none" if along is None else self._fire(along, now_ns)

    # --- the stereo head (6.3) --------------------------------------------------------------

    def _bearing(self, state: WorldState, px: float, py: float) -> float:
        """Robot-frame bearing of a field point, expressed around the pan's home (its range straddles +-pi)."""
        c, s = math.cos(state.self_theta_rad), math.sin(state.self_theta_rad)
        dx, dy = px - state.self_x_m, py - state.self_y_m
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        home = self.robot.pan_home_rad
        return home + wrap_angle(math.atan2(ly, lx) - home)

    def _pan_limit(self, a: float) -> float:
        return min(self.robot.pan_max_rad, max(self.robot.pan_min_rad, a))

    def _pan(self, v: View, state: WorldState) -> float:
        """Look at the ball; else at the field centre. The seed's no-move zone, or following smoothly."""
        if self.project and self.cfg.pan_mode == "smooth":
            return self._pan_smooth(v, state)
        px, py = (v.bx, v.by) if v.valid else (0.0, 0.0)
        bearing = self._bearing(state, px, py)
        no_move = math.radians(self.cfg.pan_no_move_deg)
        if self._pan_target is None or abs(wrap_angle(bearing - state.pan_rad)) > no_move:
            self._pan_target = self._pan_limit(bearing)
        return self._pan_target

    def _pan_smooth(self, v: View, state: WorldState) -> float:
        """Keep the ball where it will be a moment from now in the middle of the image (6.3)."""
        moving = really_moving(v, self.cfg)
        lead = self.cfg.pan_lead_s if moving else 0.0
        px, py = (v.bx + v.vx * lead, v.by + v.vy * lead) if v.valid else (0.0, 0.0)
        bearing = self._pan_limit(self._bearing(state, px, py))
        close_follow = self.situation == "shot" or (moving and self.situation == "far")
        dead = math.radians(self.cfg.pan_dead_band_deg if close_follow else self.cfg.pan_still_dead_band_deg)
        if self._pan_target is None or abs(bearing - self._pan_target) > dead:
            self._pan_target = bearing
        return self._pan_target


PLATE_TOP_M = 0.20  # the kickers sit in the lowest layer (seed 2.3.1)
