"""The simulated hall as one object: ball, keeper, opponents, stepped in simulation time.

Pure: ``advance_to(t_ns)`` is handed the time; nothing here reads a clock or does I/O.
The keeper's devices (wheels, pan, kickers) are driven by the simulated boards through
``SimKeeper``'s device methods; this class moves the bodies and the ball, applies kicks
and gives the renderer its ``Scene`` and the referee its ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kerberos.sim.keeper import SimKeeper
from kerberos.sim.physics import BallEvent, BallState, BoxObstacle, apply_kick, step_ball
from kerberos.sim.scene import RobotBox, Scene
from kerberos.sim.shots import Shot
from kerberos.world.field import Color, FieldConfig
from kerberos.world.robot import RobotConfig

SHOOTER_BEHIND_M = 0.40  # the shooter stands this far behind the ball, facing the shot
PARKED_BALL = BallState(0.0, 0.0, -5.0)  # between shots the ball is off the field (the referee holds it)


@dataclass(frozen=True, slots=True)
class Truth:
    """Ground truth at one instant, for the localisation error figures."""

    t_ns: int
    ball_xyz_m: tuple[float, float, float]
    keeper_pose: tuple[float, float, float]
    ball_in_play: bool
    pan_rad: float = 0.0
    pan_rate_radps: float = 0.0
    ball_speed_mps: float = 0.0


class SimWorld:
    def __init__(self, field: FieldConfig, robot: RobotConfig, keeper: SimKeeper, t0_ns: int,
                 physics_dt_ns: int, opponents: tuple[RobotBox, ...] = ()) -> None:
        self.field, self.robot, self.keeper = field, robot, keeper
        self.t_ns = t0_ns
        self.dt_ns = physics_dt_ns
        self.ball = PARKED_BALL
        self.in_play = False
        self.opponents = opponents
        self.shooter: RobotBox | None = None
        self.events: list[BallEvent] = []
        self._kick_done = {"left": False, "right": False}
        self.board_ticks: list = []  # callables(now_ns): the boards' watchdog timers
        self.extras: tuple[RobotBox, ...] = ()  # robots standing for one shot only (a deflector)
        self.script = None  # a shot's script (a dribbler): ``step(world, events)`` after each ball step

    def place_shot(self, shot: Shot) -> None:
        """Put the ball on its spot with its velocity; the shooter stands behind it."""
        x, y, z = shot.from_m
        vx, vy, vz = shot.velocity_mps
        self.ball = BallState(x, y, max(z, self.field.ball_radius_m), vx, vy, vz)
        self.in_play = True
        heading = math.atan2(vy, vx)
        self.shooter = RobotBox(x - SHOOTER_BEHIND_M * math.cos(heading), y - SHOOTER_BEHIND_M * math.sin(heading),
                                heading, marker=Color.MAGENTA)

    def park_ball(self) -> None:
        self.ball, self.in_play, self.shooter = PARKED_BALL, False, None
        self.extras, self.script = (), None
        self.events.clear()

    def stage(self, ball_xy_m: tuple[float, float], heading_rad: float,
              extras: tuple[RobotBox, ...] = ()) -> None:
        """Before a shot: the ball lies still on its spot, the shooter behind it, not yet in play."""
        x, y = ball_xy_m
        self.ball, self.in_play, self.extras = BallState(x, y, self.field.ball_radius_m), False, tuple(extras)
        self.shooter = RobotBox(x - SHOOTER_BEHIND_M * math.cos(heading_rad),
                                y - SHOOTER_BEHIND_M * math.sin(heading_rad), heading_rad, marker=Color.MAGENTA)

    def advance_to(self, t_ns: int) -> None:
        """Step physics up to ``t_ns``; ball events wait in ``take_events``."""
        while self.t_ns < t_ns:
            step = min(self.dt_ns, t_ns - self.t_ns)
            self.t_ns += step
            for tick in self.board_ticks:
                tick(self.t_ns)
            self.keeper.step(self.t_ns)
            if self.in_play:
                events = self._step_ball(step / 1e9)
                if self.script is not None:
                    self.script.step(self, events)
                self.events.extend(events)

    def take_events(self) -> list[BallEvent]:
        """The ball events since the last call (the referee's input)."""
        events, self.events = self.events, []
        return events

    def _step_ball(self, dt_s: float) -> list[BallEvent]:
        self.ball, events = step_ball(self.ball, dt_s, self.field, self.obstacles())
        for side in ("left", "right"):
            active = self.keeper.kick_active(side)
            if active and not self._kick_done[side]:
                kicked = apply_kick(self.ball, self.keeper.pose(), side, self.keeper.kick_power(side),
                                    self.robot, self.field)
                if kicked is not None:
                    self.ball = kicked
                    self._kick_done[side] = True
                    b = kicked
                    events.append(BallEvent("kick", side, b.x_m, b.y_m, b.z_m, b.speed_mps()))
            elif not active:
                self._kick_done[side] = False
        return events

    def obstacles(self) -> tuple[BoxObstacle, ...]:
        x, y, th = self.keeper.pose()
        vx, vy, om = self.keeper.velocity()
        r = self.robot
        keeper = BoxObstacle(x, y, th, r.body_length_m, r.body_width_m, r.body_height_m, vx, vy, om, "keeper")
        others = tuple(BoxObstacle(b.x_m, b.y_m, b.theta_rad, b.length_m, b.width_m, b.height_m)
                       for b in self.robots())
        return (keeper, *others)

    def robots(self) -> tuple[RobotBox, ...]:
        return self.opponents + self.extras + ((self.shooter,) if self.shooter is not None else ())

    def scene(self) -> Scene:
        b = self.ball
        return Scene(ball_xyz_m=(b.x_m, b.y_m, b.z_m), ball_vel_mps=(b.vx_mps, b.vy_mps, b.vz_mps),
                     keeper_xy_theta=self.keeper.pose(), robots=self.robots())

    def truth(self) -> Truth:
        b = self.ball
        k = self.keeper
        return Truth(self.t_ns, (b.x_m, b.y_m, b.z_m), k.pose(), self.in_play, k.pan_rad(), k.pan_rate_radps(),
                     b.speed_mps())


def ball_in_robot_frame(truth: Truth) -> np.ndarray:
    """The true ball centre in the keeper's frame, shape (3,)."""
    x, y, th = truth.keeper_pose
    dx, dy = truth.ball_xyz_m[0] - x, truth.ball_xyz_m[1] - y
    c, s = math.cos(th), math.sin(th)
    return np.array([c * dx + s * dy, -s * dx + c * dy, truth.ball_xyz_m[2]])
