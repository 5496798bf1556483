"""The pan head's stepper as a physical thing: firmware pulses, a rotor that can slip, gear backlash.

The stack predicts the head with ``kerberos.world.stepper`` (a continuous trapezoid). This
is the simulator's own model of what moves, in three parts:

- **firmware**: the pan board counts whole step pulses; at every 1 kHz control tick it
  chooses the pulse rate (accelerate, cruise, brake so as to stop on the target) and emits
  the whole pulses due. Its counter is what the board reports.
- **rotor**: follows the pulses as long as the motor's torque allows. The torque falls with
  speed (pull-out curve), so the acceleration the rotor can give the head is
  ``accel_limit * (1 - PULL_OUT_DROP * |v| / pull_out_sps)`` (the motor's rated speed, not
  the firmware's top speed). A rotor more than two half-steps
  behind the field slips one electrical cycle (4 half-steps): those steps are lost, the
  board's count goes on as if they were not (seed 7.1, "the stereo camera motor sometimes
  returned the wrong angle").
- **backlash**: between rotor and head a dead band of ``backlash_steps``; the head is
  pushed by whichever side of the band the rotor is on.

A homing run (``home``) drives gently (``HOMING_SPEED``) until the head's switch, where the
count is zeroed: lost steps are gone after it.
"""

from __future__ import annotations

import math

TICK_S = 0.001  # the firmware's control loop
SLIP_LAG_STEPS = 2.0  # half-steps of lag at which a half-stepped motor loses sync
SLIP_STEPS = 4  # one electrical cycle of half-steps
PULL_OUT_DROP = 0.3  # share of the torque lost at top speed
HOMING_SPEED = 0.25  # a homing run goes to the switch gently: this share of top speed and acceleration
FOLLOW_S = 0.004  # time constant of the rotor's lag behind the field


class StepperHead:
    """Count, rotor and head of the pan stepper, in half-steps from pan home."""

    def __init__(self, max_speed_sps: float, accel_sps2: float, accel_limit_sps2: float = math.inf,
                 backlash_steps: float = 0.0, pull_out_sps: float | None = None) -> None:
        """``max_speed_sps``, ``accel_sps2``: the firmware's profile; ``accel_limit_sps2`` at rest
        and ``pull_out_sps`` (default ``max_speed_sps``): the motor's."""
        self.max_speed_sps, self.accel_sps2 = max_speed_sps, accel_sps2
        self.pull_out_sps = max_speed_sps if pull_out_sps is None else pull_out_sps
        self.accel_limit_sps2, self.backlash_steps = accel_limit_sps2, backlash_steps
        self.count = 0  # the board's step counter (pulses issued)
        self.target = 0
        self.top_sps = max_speed_sps
        self.rate_sps = 0.0  # pulse rate chosen by the firmware
        self._frac = 0.0  # pulses owed between ticks
        self._tick_left = 0.0
        self.lost = 0  # count minus the rotor's field position: steps slipped
        self.rotor = 0.0  # rotor position (half-steps)
        self.rotor_speed = 0.0
        self.head = 0.0  # head position (half-steps), the rotor through the backlash
        self.lost_total = 0
        self.homing = False

    def set_target(self, steps: int, top_sps: float) -> None:
        self.target, self.top_sps, self.homing = int(steps), min(self.max_speed_sps, top_sps), False

    def home(self, top_sps: float) -> None:
        """Run to the home switch (the rotor at true zero), then count from zero there."""
        self.target, self.top_sps, self.homing = self.lost, min(self.max_speed_sps * HOMING_SPEED, top_sps), True

    def advance(self, dt_s: float) -> None:
        """Move everything on by ``dt_s`` seconds, in firmware ticks."""
        t = self._tick_left + dt_s
        resting = self._resting()
        while t >= TICK_S - 1e-12:
            if not resting:  # a tick at rest changes nothing
                self._tick()
            t -= TICK_S
        self._tick_left = max(0.0, t)

    def _resting(self) -> bool:
        """At rest on its target: a tick leaves every state as it is (a fixed point of _tick)."""
        half = self.backlash_steps / 2.0
        return (not self.homing and self.count == self.target and self._frac == 0.0 and self.rate_sps == 0.0
                and self.rotor_speed == 0.0 and self.rotor == float(self.count - self.lost)
                and self.rotor - half <= self.head <= self.rotor + half)

    def _tick(self) -> None:
        if self.homing:
            self.target = self.lost  # the switch is where the rotor is at true zero
        self._firmware()
        self._follow()
        if self.homing and self.count == self.target and self.rate_sps == 0.0:
            self.count, self.target, self.lost, self.homing = 0, 0, 0, False

    def _firmware(self) -> None:
        """Choose the pulse rate for this tick and emit the whole pulses due."""
        togo = self.target - self.count - self._frac
        a, v = self.accel_sps2 * (HOMING_SPEED if self.homing else 1.0), self.rate_sps
        if abs(togo) < 0.5 and abs(v) <= a * TICK_S:
            self.rate_sps, self._frac = 0.0, 0.0
            return
        stop_dist = v * v / (2.0 * a)
        if v * togo > 0 and stop_dist >= abs(togo):
            v -= math.copysign(min(abs(v), a * TICK_S), v)
        else:
            v = max(-self.top_sps, min(self.top_sps, v + math.copysign(a * TICK_S, togo)))
        move = v * TICK_S
        if abs(move) >= abs(togo) and v * togo > 0:
            move, v = togo, 0.0
        self.rate_sps = v
        self._frac += move
        whole = int(self._frac) if abs(self._frac) >= 1 else 0
        self.count += whole
        self._frac -= whole
        if self.count == self.target and v == 0.0:
            self._frac = 0.0

    def _follow(self) -> None:
        """The rotor chases the field with the torque it has; beyond two half-steps behind it slips."""
        field = self.count + self._frac - self.lost  # the half-stepped field, smoothed by the rotor's inertia
        limit = self.accel_limit_sps2 * max(0.1, 1.0 - PULL_OUT_DROP * abs(self.rotor_speed) / self.pull_out_sps)
        want = self.rate_sps + (field - self.rotor) / FOLLOW_S  # the field pulls the rotor like a stiff spring
        dv = max(-limit * TICK_S, min(limit * TICK_S, want - self.rotor_speed))
        if math.isinf(limit):
            self.rotor, self.rotor_speed = float(self.count - self.lost), self.rate_sps
        else:
            self.rotor_speed += dv
            self.rotor += self.rotor_speed * TICK_S
            lag = field - self.rotor
            if abs(lag) > SLIP_LAG_STEPS:
                slip = int(math.copysign(SLIP_STEPS, lag))
                self.lost += slip
                self.lost_total += abs(slip)
            elif abs(lag) < 0.05 and self.rate_sps == 0.0:
                self.rotor, self.rotor_speed = float(self.count - self.lost), 0.0  # detent: at rest on a step
        half = self.backlash_steps / 2.0
        self.head = min(self.rotor + half, max(self.rotor - half, self.head))
