"""The stereo head's pan angle at a frame's capture time.

The pan board reports its position when asked; a frame is captured in between. The head
moves at its top speed towards its target (seed 6.3), so the angle at a later time is the
last reported angle moved towards the target at that speed.
"""

from __future__ import annotations

from kerberos.world.messages import PanState


class PanTracker:
    def __init__(self, home_rad: float, max_speed_radps: float) -> None:
        self._state: PanState | None = None
        self._home = home_rad
        self._speed = max_speed_radps

    def update(self, state: PanState) -> None:
        if self._state is None or state.t_ns >= self._state.t_ns:
            self._state = state

    def angle_at(self, t_ns: int) -> float:
        s = self._state
        if s is None:
            return self._home
        dt = max(0.0, (t_ns - s.t_ns) / 1e9)
        gap = s.target_rad - s.angle_rad
        step = min(abs(gap), self._speed * dt)
        return s.angle_rad + (step if gap > 0 else -step)

    def rate_at(self, t_ns: int) -> float:
        """Estimated pan rate (rad/s) at ``t_ns``: top speed while short of the target."""
        s = self._state
        if s is None:
            return 0.0
        remaining = abs(s.target_rad - self.angle_at(t_ns))
        return self._speed if remaining > 1e-6 else 0.0
