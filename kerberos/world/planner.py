"""The decision module (seed ch. 6): where to go, whether to kick, where to look.

Where to go is a state machine written as data: ``SITUATIONS`` is an ordered table of
situations, each with the condition to enter it and the (looser) condition to stay in it,
which is the hysteresis; the first row whose condition holds is the situation. Each
situation has one rule in ``Planner._TARGETS`` that gives the point of the base line to go
to. Kicking (6.2) and the stereo head (6.3) are direct response functions beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from kerberos.world.drive import Pose
from kerberos.world.field import FieldConfig
from kerberos.world.geometry import wrap_angle
from kerberos.world.messages import Decision, DriveCommand, KickCommand, PanCommand, WorldState
from kerberos.world.robot import RobotConfig

_NS = 1_000_000_000
HEADING_RAD = math.pi / 2.0  # the keeper drives along the goal, right side to the field (6.1)
BEHAVIOURS = ("seed", "project")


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

    def __post_init__(self) -> None:
        if self.behaviour not in BEHAVIOURS:
            raise ValueError(f"planner.behaviour must be one of {BEHAVIOURS}, got {self.behaviour!r}")
        for name in ("close_dist_m", "unknown_timeout_s", "kick_refire_s", "pan_no_move_deg"):
            if getattr(self, name) <= 0:
                raise ValueError(f"planner.{name} must be positive, got {getattr(self, name)}")


def base_pose(field: FieldConfig, cfg: PlannerConfig) -> Pose:
    """The base position (seed 6.1): the middle of the base line, sides parallel to the goal.

    The keeper is put down here at kick-off; it is the one statement of the start pose.
    """
    return Pose(field.our_goal_line_x_m + cfg.base_line_dist_m, 0.0, HEADING_RAD)


@dataclass(frozen=True, slots=True)
class PlannerOutput:
    decision: Decision
    drive: DriveCommand
    pan: PanCommand
    kick: KickCommand | None


@dataclass(frozen=True, slots=True)
class View:
    """One world state as the situation table sees it (ball moved forward to now)."""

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


@dataclass(frozen=True, slots=True)
class Situation:
    """A row of the situation table: its name, when to enter it, when to stay in it."""

    name: str
    enter: Callable[[View, PlannerConfig], bool]
    stay: Callable[[View, PlannerConfig], bool]


def _always(v: View, c: PlannerConfig) -> bool:
    return True


SITUATIONS: tuple[Situation, ...] = (
    Situation("unknown", lambda v, c: not v.valid, lambda v, c: not v.valid),
    # seed 7.1: a ball behind the keeper but not yet in the goal gets no response
    Situation("behind", lambda v, c: v.bx < v.sx, lambda v, c: v.bx < v.sx + c.behind_hysteresis_m),
    Situation("close", lambda v, c: v.dist_goal_m < c.close_dist_m,
              lambda v, c: v.dist_goal_m < c.close_dist_m + c.close_hysteresis_m),
    Situation("far", _always, _always),
)


@dataclass(frozen=True, slots=True)
class _Target:
    x_m: float
    y_m: float
    mode: str  # "position", "fast" or "stop"
    intercept_t_s: float = -1.0  # -1: no interception predicted


class Planner:
    """Decisions for one world state at a time; keeps only the situation, pan target, last kick."""

    def __init__(self, field: FieldConfig, robot: RobotConfig,
                 cfg: PlannerConfig = PlannerConfig()) -> None:
        self.field, self.robot, self.cfg = field, robot, cfg
        self.base_x_m = field.our_goal_line_x_m + cfg.base_line_dist_m
        self.base_half_m = field.half_goal_width_m - cfg.base_end_margin_m
        self.behind_x_m = field.our_goal_line_x_m - cfg.behind_goal_dist_m
        self.kick_depth_m = (robot.kicker_zone_m if cfg.kick_zone_depth_m is None
                             else cfg.kick_zone_depth_m)
        self.kick_half_m = (robot.body_length_m / 2.0 if cfg.kick_zone_half_length_m is None
                            else cfg.kick_zone_half_length_m)
        self.situation = "unknown"
        self._pan_target: float | None = None
        self._last_kick_ns: int | None = None
        self._known_ns: int | None = None  # last call with a known ball (or the first call)

    def decide(self, state: WorldState, now_ns: int) -> PlannerOutput:
        v = self._view(state, now_ns)
        self.situation = next(s.name for s in SITUATIONS
                              if (s.stay if s.name == self.situation else s.enter)(v, self.cfg))
        target = self._TARGETS[self.situation](self, v)
        kick = self._kick(v, state, now_ns)
        pan = self._pan(v, state)
        speed = {"fast": self.robot.max_wheel_speed_mps, "position": self.cfg.position_speed_mps,
                 "stop": 0.0}[target.mode]
        # every command says which frame caused it, for the latency measured where it is carried out
        cause = dict(cause_camera=state.cause_camera, cause_seq=state.cause_seq, cause_t_ns=state.cause_t_ns)
        decision = Decision(
            t_ns=state.t_ns, obs_source=state.obs_source, obs_frame_seq=state.obs_frame_seq,
            situation=self.situation, target_x_m=target.x_m, target_y_m=target.y_m,
            intercept_t_s=min(target.intercept_t_s, 1000.0), kick=kick, pan_target_rad=pan,
            drive_mode=target.mode, **cause)
        return PlannerOutput(
            decision=decision,
            drive=DriveCommand(t_ns=now_ns, target_x_m=target.x_m, target_y_m=target.y_m,
                               target_theta_rad=HEADING_RAD, mode=target.mode, max_speed_mps=speed, **cause),
            pan=PanCommand(t_ns=now_ns, target_rad=pan, **cause),
            kick=None if kick == "none" else KickCommand(
                t_ns=now_ns, kicker=kick, duration_ms=self.cfg.kick_duration_ms, **cause))

    def _view(self, state: WorldState, now_ns: int) -> View:
        if self._known_ns is None or state.ball_valid:
            self._known_ns = now_ns
        bx, by = state.ball_x_m, state.ball_y_m
        if state.ball_valid and state.ball_moving:
            # the state is about its capture time; the decision is about now
            dt = min(max((now_ns - state.t_ns) / _NS, 0.0), self.cfg.max_extrapolation_s)
            bx, by = bx + state.ball_vx_mps * dt, by + state.ball_vy_mps * dt
        return View(valid=state.ball_valid, bx=bx, by=by, vx=state.ball_vx_mps,
                    vy=state.ball_vy_mps, moving=state.ball_moving,
                    sx=state.self_x_m, sy=state.self_y_m,
                    dist_goal_m=math.hypot(bx - self.field.our_goal_line_x_m, by),
                    unknown_s=(now_ns - self._known_ns) / _NS)

    def _clamp_y(self, y_m: float) -> float:
        """The keeper never passes the ends of the base line (6.1)."""
        return max(-self.base_half_m, min(self.base_half_m, y_m))

    # --- where to go, one rule per situation (6.1) ---------------------------------------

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

    # --- kickers (6.2) and the stereo head (6.3) --------------------------------------------

    def _local(self, v: View, state: WorldState, x_m: float, y_m: float) -> tuple[float, float]:
        """A field point in the robot frame of the state's keeper pose."""
        c, s = math.cos(state.self_theta_rad), math.sin(state.self_theta_rad)
        dx, dy = x_m - v.sx, y_m - v.sy
        return c * dx + s * dy, -s * dx + c * dy

    def _kick(self, v: View, state: WorldState, now_ns: int) -> str:
        """Fire when the ball is in the zone in front of the field-facing (right) side."""
        if not v.valid:
            return "none"
        refire_ns = self.cfg.kick_refire_s * _NS
        if self._last_kick_ns is not None and now_ns - self._last_kick_ns < refire_ns:
            return "none"
        lx, ly = self._local(v, state, v.bx, v.by)
        gap = -ly - self.robot.body_width_m / 2.0 - self.field.ball_radius_m  # ball surface to side
        in_zone = -self.field.ball_radius_m <= gap <= self.kick_depth_m
        if not (in_zone and abs(lx) <= self.kick_half_m):
            return "none"
        d_left, d_right = (abs(lx - off) for off in self.robot.kicker_offsets_m)
        self._last_kick_ns = now_ns
        if abs(d_left - d_right) <= self.cfg.kick_both_band_m:
            return "both"
        return "left" if d_left < d_right else "right"

    def _pan(self, v: View, state: WorldState) -> float:
        """Look at the ball, moving only when it leaves the no-move zone; else the field centre."""
        px, py = (v.bx, v.by) if v.valid else (0.0, 0.0)
        lx, ly = self._local(v, state, px, py)
        home = self.robot.pan_home_rad
        # the pan range straddles +-pi: express the bearing around the home angle
        bearing = home + wrap_angle(math.atan2(ly, lx) - home)
        no_move = math.radians(self.cfg.pan_no_move_deg)
        if self._pan_target is None or abs(wrap_angle(bearing - state.pan_rad)) > no_move:
            self._pan_target = min(self.robot.pan_max_rad, max(self.robot.pan_min_rad, bearing))
        return self._pan_target
