"""The pan stepper's motion profile, as the pan board's firmware runs it (seed 2.3.4, 6.3).

A trapezoid: accelerate at ``accel`` up to ``max_speed``, brake so as to stop on the
target. The simulated pan board moves the head with it, and the stereo locator uses the
same profile to know where the head was when a frame was taken: the host knows the
firmware it talks to.
"""

from __future__ import annotations

import math

STEP_S = 0.001  # integration step of ``simulate``


def advance(pos: float, speed: float, target: float, dt: float, max_speed: float,
            accel: float) -> tuple[float, float]:
    """One step of the profile: (position, speed) after ``dt`` seconds, units of your choice."""
    d = target - pos
    if abs(d) < 1e-9 and speed == 0.0:
        return target, 0.0
    if speed * d > 0 and speed * speed / (2 * accel) >= abs(d):
        speed -= math.copysign(min(abs(speed), accel * dt), speed)  # braking ramp
    else:
        speed += math.copysign(accel * dt, d)
        speed = min(max_speed, max(-max_speed, speed))
    new = pos + speed * dt
    if (target - new) * d <= 0 or (abs(d) < 1e-3 * max_speed * dt + 1e-12 and abs(speed) < accel * dt * 2):
        return target, 0.0  # arrived, or would pass the target
    return new, speed


def simulate(pos: float, speed: float, target: float, duration_s: float, max_speed: float,
             accel: float, step_s: float = STEP_S) -> tuple[float, float]:
    """(position, speed) after ``duration_s`` of the profile."""
    t = 0.0
    while t < duration_s - 1e-12:
        h = min(step_s, duration_s - t)
        pos, speed = advance(pos, speed, target, h, max_speed, accel)
        t += h
    return pos, speed
