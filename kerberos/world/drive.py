"""Drive control along the base line and wheel odometry (seed 2.3.5, 6.1).

The keeper is a differential drive: two powered wheels on its middle axis. It drives
forward and backward along the goal line, its fastest way to move. ``BaseLineDrive``
turns a target point into wheel speeds with a time-optimal braking profile and an
acceleration ramp kept under the wheels' grip (the seed's wheels slipped, 7.1);
``Odometer`` integrates encoder ticks into a pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from kerberos.world.geometry import wrap_angle
from kerberos.world.robot import RobotConfig


@dataclass(frozen=True, slots=True)
class DriveConfig:
    """How the drive controller moves the keeper; the speed limit comes with each command."""

    accel_mps2: float = 2.8  # ramp below the grip limit so the wheels do not slip
    # "fast" (a shot is coming, seed 6.1 case 3: "as fast as possible"): up to just under the
    # grip (3.2 m/s^2 in the simulated hall); odometry stays good, the margin is smaller
    fast_accel_mps2: float = 3.1
    brake_mps2: float = 2.8
    tolerance_m: float = 0.01
    heading_gain: float = 3.0
    # steering onto the target line: s^2 + heading_gain s + heading_gain lateral_gain v (a linear
    # model), damping 0.71 at 1 m/s and 0.53 at 1.8 m/s; with 3 it was 0.5 and 0.37
    lateral_gain: float = 1.5
    max_dt_s: float = 0.1  # a longer gap between commands does not mean a bigger speed step
    # commands reach the wheels this late (frame to board, measured on the robot; the lockstep
    # hall models 40 ms): the braking profile starts from where the commands in flight leave it
    latency_s: float = 0.08
    brake_margin: float = 0.8  # the braking profile asks for this share of brake_mps2: late is not past
    resume_m: float = 0.04  # once stopped on a target, move again only when this far off (hysteresis)

    def __post_init__(self) -> None:
        if not 0.0 < self.brake_margin <= 1.0:
            raise ValueError(f"drive.brake_margin must be in (0, 1], got {self.brake_margin}")
        if self.latency_s < 0 or self.resume_m < self.tolerance_m:
            raise ValueError("drive: need latency_s >= 0 and resume_m >= tolerance_m")


@dataclass(frozen=True, slots=True)
class Pose:
    x_m: float
    y_m: float
    theta_rad: float


class Odometer:
    """Integrates cumulative encoder ticks into a pose (midpoint rule).

    Speeds are taken over at least ``SPEED_WINDOW_NS``: two readings a few microseconds apart
    (a command and a tick of the controller) differ by a tick or none, and one tick over
    50 us would read as 3 m/s.
    """

    SPEED_WINDOW_NS = 10_000_000

    def __init__(self, robot: RobotConfig, start: Pose) -> None:
        self._m_per_tick = robot.metres_per_tick()
        self._base = robot.wheel_base_m
        self.pose = start
        self._last: tuple[int, int] | None = None
        self.v_mps = 0.0
        self.omega_radps = 0.0
        self._anchor: tuple[int, float, float] | None = None  # (t_ns, distance, turn) where the speed window began
        self._dist = self._turn = 0.0  # distance and turn integrated since the start

    def rebase(self) -> None:
        """Forget the last tick counts (a reconnected board may count from anew); keep the pose."""
        self._last = self._anchor = None

    def update(self, ticks_left: int, ticks_right: int, t_ns: int) -> Pose:
        if self._last is None:
            self._last = (ticks_left, ticks_right)
            self._anchor = (t_ns, self._dist, self._turn)
            return self.pose
        dl = (ticks_left - self._last[0]) * self._m_per_tick
        dr = (ticks_right - self._last[1]) * self._m_per_tick
        ds, dth = (dl + dr) / 2.0, (dr - dl) / self._base
        p = self.pose
        mid = p.theta_rad + dth / 2.0
        self.pose = Pose(p.x_m + ds * math.cos(mid), p.y_m + ds * math.sin(mid), wrap_angle(p.theta_rad + dth))
        self._last = (ticks_left, ticks_right)
        self._dist += ds
        self._turn += dth
        t0, d0, th0 = self._anchor
        if t_ns - t0 >= self.SPEED_WINDOW_NS:
            dt = (t_ns - t0) / 1e9
            self.v_mps, self.omega_radps = (self._dist - d0) / dt, (self._turn - th0) / dt
            self._anchor = (t_ns, self._dist, self._turn)
        return self.pose


class BaseLineDrive:
    """Wheel speeds that bring the keeper to a target point, driving along its heading."""

    def __init__(self, robot: RobotConfig, cfg: DriveConfig) -> None:
        self.robot, self.cfg = robot, cfg
        self._v_cmd = 0.0
        self._t_ns: int | None = None
        self._holding = False  # stopped on target: stays until the target is resume_m away
        self._wheels = (0.0, 0.0)  # the wheel speeds last commanded

    def wheel_speeds(self, pose: Pose, target_x_m: float, target_y_m: float, target_theta_rad: float,
                     mode: str, max_speed_mps: float, now_ns: int) -> tuple[float, float]:
        """(left, right) wheel speeds in m/s for this control step, at most ``max_speed_mps``."""
        dt = self._dt(now_ns)
        if mode == "halt":  # the coach's stop: no ramp, the board brakes the motors
            self._v_cmd = 0.0
            return 0.0, 0.0
        if mode == "stop":
            self._v_cmd = _approach(self._v_cmd, 0.0, self.cfg.brake_mps2 * dt)
            return self._ramp(self._v_cmd, self._v_cmd, self.cfg.brake_mps2 * dt)
        c, s = math.cos(pose.theta_rad), math.sin(pose.theta_rad)
        ex, ey = target_x_m - pose.x_m, target_y_m - pose.y_m
        along = ex * c + ey * s  # error along the drive direction
        # the target's line (through the target, along the target heading) to the left of the
        # keeper: measured across that line, not across the keeper's own heading. Across its
        # heading, a heading error counts times the distance still to go, and 1.6 m out the
        # heading loop's gain was 3 * (1 + 3 * 1.6) = 17 rad/s: with the loop's 60-100 ms it
        # swung 2-5 times a second on a still ball (docs/decisions.md)
        lateral = -ex * math.sin(target_theta_rad) + ey * math.cos(target_theta_rad)
        vmax = min(max_speed_mps, self.robot.max_wheel_speed_mps)
        v_goal = self._speed_goal(along, vmax)
        accel = self.cfg.fast_accel_mps2 if mode == "fast" else self.cfg.accel_mps2
        self._v_cmd = _approach(self._v_cmd, v_goal, accel * dt)
        # steer back onto the base line while moving; hold the heading when standing
        steer = math.atan(self.cfg.lateral_gain * lateral) * (1.0 if self._v_cmd >= 0 else -1.0)
        steer *= min(1.0, abs(self._v_cmd) / 0.3)
        omega = self.cfg.heading_gain * wrap_angle(target_theta_rad + steer - pose.theta_rad)
        half = omega * self.robot.wheel_base_m / 2.0
        limit = self.robot.max_wheel_speed_mps
        return self._ramp(_clamp(self._v_cmd - half, limit), _clamp(self._v_cmd + half, limit), accel * dt)

    def _ramp(self, left: float, right: float, step: float) -> tuple[float, float]:
        """Each wheel changes by at most ``step``: steering on top of the speed ramp would push
        one wheel past the grip, and a wheel that slips makes odometry drift for good (7.1)."""
        self._wheels = (_approach(self._wheels[0], left, step), _approach(self._wheels[1], right, step))
        self._v_cmd = 0.5 * (self._wheels[0] + self._wheels[1])
        return self._wheels

    def _speed_goal(self, along_m: float, vmax: float) -> float:
        """The braking profile from where the keeper will be once the commands in flight are done."""
        cfg = self.cfg
        if self._holding and abs(along_m) < cfg.resume_m:
            return 0.0
        self._holding = False
        ahead = along_m - self._v_cmd * cfg.latency_s
        if abs(ahead) < cfg.tolerance_m or ahead * along_m < 0.0:
            self._holding = abs(self._v_cmd) < cfg.tolerance_m / max(cfg.latency_s, 1e-3) + 1e-9
            return 0.0
        return math.copysign(min(vmax, math.sqrt(2.0 * cfg.brake_margin * cfg.brake_mps2 * abs(ahead))), ahead)

    def _dt(self, now_ns: int) -> float:
        dt = 0.0 if self._t_ns is None else (now_ns - self._t_ns) / 1e9
        self._t_ns = now_ns
        return min(max(dt, 0.0), self.cfg.max_dt_s)


def _approach(value: float, goal: float, step: float) -> float:
    return min(goal, value + step) if goal > value else max(goal, value - step)


def _clamp(v: float, limit: float) -> float:
    return max(-limit, min(limit, v))
