"""The simulated keeper: differential drive with wheel slip, pan stepper, pneumatic kickers.

Pure and deterministic: ``step(t_ns)`` advances the body to an absolute simulation time;
the device methods are what the serial board emulators call. Commands are queued and take
effect at their ``apply_at_ns``, in order of that time (ties in order of arrival).

Drive: each motor follows its commanded wheel surface speed with at most
``MOTOR_ACCEL_MPS2``; the floor can give each wheel's contact point at most
``TRACTION_ACCEL_MPS2`` (seed 7.1: "the wheels didn't have enough grip on the ground to do
a fast acceleration"). Faster wheel changes slip: the encoders count the wheel, not the
body, so odometry drifts as the seed complains. A wall stops the body (the wheels may spin
on). The board drives each wheel by its encoder at the drawing's radius; a wheel of
another true radius (``kerberos.sim.tolerances``) covers more or less ground than the
encoders say. Pan: the stepper's own physics (``kerberos.sim.stepper``: firmware pulses, a
rotor that can lose steps, gear backlash), its true zero off the drawing's home by
``pan_zero_rad``. Kickers: two valves on one tank filled before the match (seed 2.3.5);
every plate fired costs ``KICK_DROP_BAR``.
"""

from __future__ import annotations

import heapq
import math
from typing import Callable

from kerberos.sim.physics import BoxObstacle, kick_power_from_pressure
from kerberos.sim.stepper import StepperHead
from kerberos.sim.tolerances import TrueRobot
from kerberos.world.field import FieldConfig
from kerberos.world.robot import RobotConfig

MOTOR_ACCEL_MPS2 = 5.0
TRACTION_ACCEL_MPS2 = 3.2
TANK_START_BAR = 8.0
KICK_DROP_BAR = 0.35  # per plate fired
KICK_MIN_BAR = 3.0  # below this the valves are not opened
KICKER_RECHARGE_NS = 500_000_000  # a kicker's cylinder refills for 0.5 s after firing
SUBSTEP_NS = 1_000_000
START_OFFSET_M = 0.35  # the base line in front of our goal line
SIDES = ("left", "right")


class SimKeeper:
    """The keeper's body and actuators in the simulated field."""

    def __init__(self, robot: RobotConfig = RobotConfig(), field: FieldConfig = FieldConfig(),
                 pose: tuple[float, float, float] | None = None, t0_ns: int = 0,
                 tank_bar: float = TANK_START_BAR, body: TrueRobot | None = None) -> None:
        body = body if body is not None else TrueRobot.exact(robot)
        self.robot, self.field, self.body = body.robot, field, body
        robot = body.robot
        # ground covered per metre the encoders count, per wheel
        self._wheel_scale = tuple(r / robot.wheel_radius_m for r in body.wheel_radii_m)
        if pose is None:
            pose = (field.our_goal_line_x_m + START_OFFSET_M, 0.0, math.pi / 2)
        self._x, self._y, self._th = pose
        self._t_ns = t0_ns
        self._queue: list[tuple[int, int, Callable[[], None]]] = []
        self._seq = 0
        # drive: commanded and actual wheel surface speeds, body speeds, wheel distances
        self._cmd = [0.0, 0.0]
        self._wheel = [0.0, 0.0]
        self._v = self._omega = 0.0
        self._wheel_dist = [0.0, 0.0]
        # what _drive and _clamp use every millisecond, looked up once
        self._half_base = robot.wheel_base_m / 2
        self._half_lw = (robot.body_length_m / 2, robot.body_width_m / 2)
        self._mouth = field.half_goal_width_m - field.post_radius_m
        self._field_half = (field.half_length_m, field.half_width_m, field.goal_depth_m)
        # pan stepper (continuous position, steps; signed speed, steps/s)
        rps = robot.pan_rad_per_step()
        self._pan_lo = math.ceil((robot.pan_min_rad - robot.pan_home_rad) / rps)
        self._pan_hi = math.floor((robot.pan_max_rad - robot.pan_home_rad) / rps)
        self._pan_top_sps = robot.pan_max_speed_radps / rps
        self.stepper = StepperHead(self._pan_top_sps, robot.pan_accel_radps2 / rps,
                                   body.pan_accel_limit_radps2 / rps, body.pan_backlash_rad / rps,
                                   body.pan_pull_out_radps / rps)
        # kickers
        self._full_bar = tank_bar
        self._pressure = tank_bar
        self._pending_drop = 0.0
        self._ready_at = [t0_ns, t0_ns]
        self._active_until = [t0_ns, t0_ns]
        self._power = [0.0, 0.0]
        self._kicks = 0

    # --- time ---------------------------------------------------------------------------

    @property
    def t_ns(self) -> int:
        return self._t_ns

    def step(self, t_ns: int) -> None:
        """Advance to absolute time ``t_ns``, applying queued commands when they fall due."""
        if t_ns < self._t_ns:
            raise ValueError(f"time runs forward: {t_ns} < {self._t_ns}")
        while True:
            while self._queue and self._queue[0][0] <= self._t_ns:
                heapq.heappop(self._queue)[2]()
            if self._t_ns >= t_ns:
                return
            end = min(t_ns, self._t_ns + SUBSTEP_NS)
            if self._queue:
                end = min(end, self._queue[0][0])
            dt_s = (end - self._t_ns) * 1e-9
            self._drive(dt_s)
            self._pan(dt_s)
            self._t_ns = end

    def _schedule(self, apply_at_ns: int, action: Callable[[], None]) -> None:
        heapq.heappush(self._queue, (max(apply_at_ns, self._t_ns), self._seq, action))
        self._seq += 1

    # --- drive board --------------------------------------------------------------------

    def set_wheel_speeds(self, left_mps: float, right_mps: float, apply_at_ns: int) -> None:
        top = self.robot.max_wheel_speed_mps
        cmd = (min(top, max(-top, left_mps)), min(top, max(-top, right_mps)))

        def apply() -> None:
            self._cmd = list(cmd)
        self._schedule(apply_at_ns, apply)

    def encoder_ticks(self) -> tuple[int, int]:
        """Cumulative encoder ticks of the left and right wheel (they count the wheel turning)."""
        mpt = self.robot.metres_per_tick()
        return (math.floor(self._wheel_dist[0] / mpt), math.floor(self._wheel_dist[1] / mpt))

    def wheel_speeds_mps(self) -> tuple[float, float]:
        return (self._wheel[0], self._wheel[1])

    def _drive(self, dt: float) -> None:
        half_b = self._half_base
        ground = [self._v - self._omega * half_b, self._v + self._omega * half_b]
        wheel, cmd, scale, dist = self._wheel, self._cmd, self._wheel_scale, self._wheel_dist
        dw = MOTOR_ACCEL_MPS2 * dt
        dg = TRACTION_ACCEL_MPS2 * dt
        for i in (0, 1):
            wheel[i] += min(dw, max(-dw, cmd[i] - wheel[i]))
            dist[i] += wheel[i] * dt
            # the floor pulls the contact point towards the wheel speed, up to the grip limit
            ground[i] += min(dg, max(-dg, wheel[i] * scale[i] - ground[i]))
        self._v = (ground[0] + ground[1]) / 2
        self._omega = (ground[1] - ground[0]) / self.robot.wheel_base_m
        mid = self._th + 0.5 * self._omega * dt
        x = self._x + self._v * math.cos(mid) * dt
        y = self._y + self._v * math.sin(mid) * dt
        self._th = math.remainder(self._th + self._omega * dt, 2 * math.pi)
        self._x, self._y, hit = self._clamp(x, y)
        if hit:  # a collision with the border or the goal stops the body
            self._v = self._omega = 0.0

    def _clamp(self, x: float, y: float) -> tuple[float, float, bool]:
        """Keep the footprint inside the border; it may back into a goal that it fits."""
        c, s = abs(math.cos(self._th)), abs(math.sin(self._th))
        hl, hw = self._half_lw
        ex, ey = c * hl + s * hw, s * hl + c * hw
        mouth = self._mouth
        half_length, half_width, goal_depth = self._field_half
        x_lim = half_length - ex
        if abs(y) + ey <= mouth:
            x_lim += goal_depth
        cx = min(x_lim, max(-x_lim, x))
        in_goal = abs(cx) + ex > half_length
        y_lim = (mouth if in_goal else half_width) - ey
        cy = min(y_lim, max(-y_lim, y))
        return cx, cy, (cx != x or cy != y)

    # --- pan board ----------------------------------------------------------------------

    def set_target_steps(self, steps: int, max_speed_sps: int, apply_at_ns: int) -> None:
        target = min(self._pan_hi, max(self._pan_lo, int(steps)))  # mechanical stops
        top = min(self._pan_top_sps, max(1.0, float(max_speed_sps)))

        self._schedule(apply_at_ns, lambda: self.stepper.set_target(target, top))

    def home_pan(self, max_speed_sps: int, apply_at_ns: int) -> None:
        """Run the head to its home switch and count from zero there (lost steps are gone)."""
        top = min(self._pan_top_sps, max(1.0, float(max_speed_sps)))
        self._schedule(apply_at_ns, lambda: self.stepper.home(top))

    def position_steps(self) -> int:
        """The board's step count."""
        return self.stepper.count

    def target_steps(self) -> int:
        return self.stepper.target

    def pan_rad(self) -> float:
        """Where the head truly points (robot frame): its true zero plus the head's steps."""
        return self.robot.pan_home_rad + self.body.pan_zero_rad + self.stepper.head * self.robot.pan_rad_per_step()

    def pan_rate_radps(self) -> float:
        return self.stepper.rotor_speed * self.robot.pan_rad_per_step()

    def speed_sps(self) -> float:
        """The step rate the board's firmware is running."""
        return self.stepper.rate_sps

    def lost_steps(self) -> int:
        """Steps the rotor slipped since the start (the board never knew)."""
        return self.stepper.lost_total

    def _pan(self, dt: float) -> None:
        self.stepper.advance(dt)

    # --- kicker board -------------------------------------------------------------------

    def fire(self, mask: int, duration_ms: int, apply_at_ns: int) -> bool:
        """Open the valves in ``mask`` (bit0 left, bit1 right) for ``duration_ms``.

        Refused (False) when the mask is empty or has other bits, the duration is not
        positive, a requested kicker is still recharging at ``apply_at_ns``, or the tank,
        counting the kicks already queued, is below ``KICK_MIN_BAR``.
        """
        sides = [i for i in (0, 1) if mask >> i & 1]
        if not sides or mask & ~3 or duration_ms <= 0:
            return False
        apply_at_ns = max(apply_at_ns, self._t_ns)
        if self._pressure - self._pending_drop < KICK_MIN_BAR:
            return False
        if any(apply_at_ns < self._ready_at[i] for i in sides):
            return False
        dur_ns = int(duration_ms) * 1_000_000
        drop = KICK_DROP_BAR * len(sides)
        self._pending_drop += drop
        for i in sides:
            self._ready_at[i] = apply_at_ns + max(dur_ns, KICKER_RECHARGE_NS)

        def apply() -> None:
            power = kick_power_from_pressure(self._pressure, self._full_bar, KICK_MIN_BAR)
            self._pressure = max(0.0, self._pressure - drop)
            self._pending_drop -= drop
            for i in sides:
                self._active_until[i] = self._t_ns + dur_ns
                self._power[i] = power
            self._kicks += 1
        self._schedule(apply_at_ns, apply)
        return True

    def pressure_bar(self) -> float:
        return self._pressure

    def refill_tank(self) -> None:
        """Fill the tank again (a bench plays each shot as a trial of its own); queued kicks keep their air."""
        self._pressure = self._full_bar

    def kicks_fired(self) -> int:
        """Fire commands that opened valves (one command may fire both plates)."""
        return self._kicks

    def kick_active(self, side: str) -> bool:
        """Is the plate of kicker 'left' or 'right' extended now?"""
        return self._t_ns < self._active_until[SIDES.index(side)]

    def kick_power(self, side: str) -> float:
        """Power in [0, 1] of that kicker's latest kick (falls with the tank pressure)."""
        return self._power[SIDES.index(side)]

    # --- truth --------------------------------------------------------------------------

    def pose(self) -> tuple[float, float, float]:
        """True pose (x_m, y_m, theta_rad) in the field frame."""
        return (self._x, self._y, self._th)

    def velocity(self) -> tuple[float, float, float]:
        """True (vx_mps, vy_mps, omega_radps) in the field frame."""
        return (self._v * math.cos(self._th), self._v * math.sin(self._th), self._omega)

    def obstacle(self) -> BoxObstacle:
        """The body as a moving box for the ball physics."""
        vx, vy, omega = self.velocity()
        r = self.robot
        return BoxObstacle(self._x, self._y, self._th, r.body_length_m, r.body_width_m,
                           r.body_height_m, vx, vy, omega, kind="keeper")
