"""The stereo head's pan angle at a frame's capture time.

The pan board reports its position and step rate when asked; frames are taken in
between. From the last report the head follows the firmware's motion profile
(``kerberos.world.stepper``): towards the target the board was moving to, and after the
actuation latency towards the target commanded last.
"""

from __future__ import annotations

from collections import deque

from kerberos.world import stepper
from kerberos.world.messages import PanState

HISTORY = 16  # reports kept: a frame may be paired after newer reports arrived


class PanTracker:
    def __init__(self, home_rad: float, max_speed_radps: float, accel_radps2: float,
                 latency_s: float = 0.0) -> None:
        self._states: deque[PanState] = deque(maxlen=HISTORY)
        self._home = home_rad
        self._speed, self._accel = max_speed_radps, accel_radps2
        self._latency_s = latency_s

    def update(self, state: PanState) -> None:
        if not self._states or state.t_ns >= self._states[-1].t_ns:
            self._states.append(state)

    def _report_before(self, t_ns: int) -> PanState | None:
        """The newest report taken at or before ``t_ns`` (else the oldest we have)."""
        for s in reversed(self._states):
            if s.t_ns <= t_ns:
                return s
        return self._states[0] if self._states else None

    def _at(self, t_ns: int) -> tuple[float, float]:
        s = self._report_before(t_ns)
        if s is None:
            return self._home, 0.0
        dt = max(0.0, (t_ns - s.t_ns) / 1e9)
        first = min(dt, self._latency_s)
        pos, rate = stepper.simulate(s.angle_rad, s.rate_radps, s.target_rad, first, self._speed, self._accel)
        return stepper.simulate(pos, rate, s.commanded_rad, dt - first, self._speed, self._accel)

    def angle_at(self, t_ns: int) -> float:
        return self._at(t_ns)[0]

    def rate_at(self, t_ns: int) -> float:
        """Pan rate (rad/s) at ``t_ns`` by the same profile."""
        return self._at(t_ns)[1]
