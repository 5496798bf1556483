"""The ball track's change detector (seed 5.2.4): a kick or rebound resets, an outlier does not.

The seed's sliding model averages across a change of direction and "adapts very slowly"
with many points (5.2.4). The gate compares each new point with the track's prediction at
the point's time and says what to do with it:

- ``ACCEPT``: the point agrees; add it;
- ``HOLD``: the point is suspect; keep it aside, the next point decides;
- ``RESET``: the track has changed; start a new one from ``restart`` points.

A point further off than ``reset_residual_m`` resets at once (a kick). One further off than
``suspect_residual_m`` is held; a second suspect point in a row resets (a rebound the
sliding fit would bend towards) only if both lie off the track to the same side, so that
two independent outliers in a row, which scatter in all directions, do not. The reset gate
widens to ``reset_sigmas`` times the point's own measurement error, the suspect gate to
``suspect_sigmas`` times it (a held point costs nothing but a frame if it was an outlier).

Two cameras report at their own pace: a point captured before the held one may arrive after
it (the stereo pair's fix, matched on the right camera's later frame). ``check_earlier`` lets
it confirm the held point as the next point would: suspect too, to the same side and less far
off (the ball moves on), the two reset the track in their time order, a frame sooner than
waiting for the next.

Two points confirm each other only if one ball could have been at both: apart by no more than
``max_speed_mps`` for the time between them, plus ``reset_sigmas`` of their errors. A ball
placed anew (by hand, or a second ball) is not a shot from where the last one was: the new
point restarts the track alone (seen: a held point in the goal and the ball placed 3 m out
confirmed each other into a track of 50 m/s, and the keeper ran for a shot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ACCEPT, HOLD, RESET = "accept", "hold", "reset"

Point = tuple[int, float, float, float]  # (t_ns, x_m, y_m, z_m)
Residual = tuple[float, float, float]  # point - prediction, m


@dataclass(frozen=True, slots=True)
class Verdict:
    """What to do with a point; ``restart`` are the points a reset starts the track from."""

    action: str
    residual_m: float
    restart: tuple[Point, ...] = ()


class ResidualGate:
    """Two-in-a-row residual gate in metres and in sigmas of the point's own error."""

    def __init__(self, reset_residual_m: float = 0.5, suspect_residual_m: float = 0.15,
                 reset_sigmas: float = 3.0, confirm_cos: float = 0.5, suspect_sigmas: float | None = None,
                 max_speed_mps: float | None = None) -> None:
        if not 0.0 < suspect_residual_m <= reset_residual_m:
            raise ValueError("need 0 < suspect_residual_m <= reset_residual_m, got "
                             f"{suspect_residual_m} and {reset_residual_m}")
        self.reset_residual_m, self.suspect_residual_m = reset_residual_m, suspect_residual_m
        self.reset_sigmas, self.confirm_cos = reset_sigmas, confirm_cos
        self.suspect_sigmas = reset_sigmas if suspect_sigmas is None else suspect_sigmas
        if max_speed_mps is not None and max_speed_mps <= 0:
            raise ValueError(f"need max_speed_mps > 0 or None, got {max_speed_mps}")
        self.max_speed_mps = max_speed_mps
        self.clear()

    def clear(self) -> None:
        self._pending: tuple[Point, Residual, float] | None = None  # (point, residual, sigma_m)

    @property
    def pending(self) -> Point | None:
        """The suspect point held back, if any."""
        return self._pending[0] if self._pending else None

    def check(self, point: Point, residual: Residual, sigma_m: float = 0.0,
              suspect_m: float | None = None) -> Verdict:
        """The verdict on ``point`` whose offset from the track's prediction is ``residual``.

        ``sigma_m``: the point's error (and the prediction's, when the caller knows it);
        ``suspect_m``: this point's suspect gate instead of ``suspect_residual_m``.
        """
        r = math.sqrt(residual[0] ** 2 + residual[1] ** 2 + residual[2] ** 2)
        widen = self.reset_sigmas * sigma_m
        suspect = self.suspect_residual_m if suspect_m is None else min(suspect_m, self.reset_residual_m)
        pending, self._pending = self._pending, None
        agrees = (pending is not None and self._same_side(pending[1], residual)
                  and self._one_ball(pending[0], pending[2], point, sigma_m))
        if r > max(self.reset_residual_m, widen):
            return Verdict(RESET, r, (pending[0], point) if agrees else (point,))
        if r > max(suspect, self.suspect_sigmas * sigma_m):
            if agrees:
                return Verdict(RESET, r, (pending[0], point))
            self._pending = (point, residual, sigma_m)
            return Verdict(HOLD, r)
        return Verdict(ACCEPT, r)

    def check_earlier(self, point: Point, residual: Residual, sigma_m: float = 0.0,
                      suspect_m: float | None = None) -> Verdict:
        """The verdict on ``point``, captured before the held one (arriving after it).

        ``RESET`` from (``point``, held) when it is suspect too, off to the held one's side and
        less far off than the held one (a ball that left the track gets further from it with
        time; two cameras that place a still ball apart do not); otherwise ``HOLD``: nothing
        changes, the held point waits for the next (this one is not the track's to take while a
        suspect point is held).
        """
        r = math.sqrt(residual[0] ** 2 + residual[1] ** 2 + residual[2] ** 2)
        if self._pending is None or not point[0] < self._pending[0][0]:
            raise ValueError("check_earlier needs a held point captured after this one")
        suspect = self.suspect_residual_m if suspect_m is None else min(suspect_m, self.reset_residual_m)
        held_r = math.sqrt(sum(x * x for x in self._pending[1]))
        if (max(suspect, self.suspect_sigmas * sigma_m) < r < held_r
                and self._same_side(residual, self._pending[1])
                and self._one_ball(point, sigma_m, self._pending[0], self._pending[2])):
            held, self._pending = self._pending[0], None
            return Verdict(RESET, r, (point, held))
        return Verdict(HOLD, r)

    def _one_ball(self, a: Point, sigma_a: float, b: Point, sigma_b: float) -> bool:
        """Could one ball have been at both points (``max_speed_mps`` between them)?"""
        if self.max_speed_mps is None:
            return True
        d = math.sqrt((a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2 + (a[3] - b[3]) ** 2)
        return d <= self.max_speed_mps * abs(b[0] - a[0]) * 1e-9 + self.reset_sigmas * (sigma_a + sigma_b)

    def _same_side(self, a: Residual, b: Residual) -> bool:
        dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        na = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
        nb = math.sqrt(b[0] ** 2 + b[1] ** 2 + b[2] ** 2)
        return na > 0.0 and nb > 0.0 and dot >= self.confirm_cos * na * nb
