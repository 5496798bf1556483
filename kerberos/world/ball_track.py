"""The ball's track (seed 5.2, 7.1): the sliding models combined, reset on rebounds and kicks.

``BallTrack`` takes integer ``t_ns`` and hands the models seconds relative to its own start,
so no precision is lost to large monotonic clock values. Positions are field coordinates in
metres.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from kerberos.world.track import SlidingLinearModel, SlidingParabolicModel

@dataclass(frozen=True, slots=True)
class TrackConfig:
    """How a ball track is kept (seed 5.2.4: 10 points) and when it is thrown away."""

    n_points: int = 10
    min_points: int = 3  # fewer points: hold the newest one, no speed, no prediction
    reset_residual_m: float = 0.5  # a point this far off the prediction is a kick: reset
    # two points in a row this far off are a rebound (the sliding fit bends towards a softer
    # one and never leaves reset_residual_m); one alone is an outlier and is dropped
    suspect_residual_m: float = 0.15
    reset_sigmas: float = 3.0  # both gates widen to this many of the point's own error sigma_m
    min_std_m: float = 0.03  # the seed's not-moving check (5.2.3)
    airborne_margin_m: float = 0.10  # a point this far above rolling height starts a 3D track
    fit_gravity: bool = False
    g_mps2: float = 9.81


class BallTrack:
    """The ball's track: the linear model on the ground, the parabolic one while in the air.

    Both models see every point; a window holding a point higher than rolling height plus
    ``airborne_margin_m`` is a lob and is predicted by the parabola (z clamped at rolling
    height, which is ``ball_radius_m``, the centre of a ball on the floor).
    """

    def __init__(self, cfg: TrackConfig = TrackConfig(), ball_radius_m: float = 0.11) -> None:
        self.cfg, self.ball_radius_m = cfg, ball_radius_m
        self._lin = SlidingLinearModel(cfg.n_points)
        self._par = SlidingParabolicModel(cfg.n_points, cfg.fit_gravity, cfg.g_mps2)
        self.resets = 0
        self.clear()

    def clear(self) -> None:
        self._lin.clear()
        self._par.clear()
        self._zs: deque[float] = deque(maxlen=self.cfg.n_points)
        self._t_base_ns = 0
        self._last: tuple[int, float, float, float] | None = None  # newest point in the models
        self._pending: tuple[int, float, float, float] | None = None  # a suspect point

    def __len__(self) -> int:
        return len(self._lin)

    @property
    def ready(self) -> bool:
        return len(self._lin) >= self.cfg.min_points

    @property
    def airborne(self) -> bool:
        return bool(self._zs) and max(self._zs) > self.ball_radius_m + self.cfg.airborne_margin_m

    @property
    def last_t_ns(self) -> int | None:
        return self._last[0] if self._last else None

    def _t(self, t_ns: int) -> float:
        return (t_ns - self._t_base_ns) * 1e-9

    def add(self, t_ns: int, x_m: float, y_m: float, z_m: float, sigma_m: float = 0.0) -> bool:
        """Add an observation; returns True when it disagreed with the track and reset it.

        Points older than the newest one are ignored (a slow pipeline's late frame).
        """
        point = (t_ns, x_m, y_m, z_m)
        newest = self._pending or self._last
        if newest is not None and t_ns < newest[0]:
            return False
        pending, self._pending = self._pending, None
        if self.ready:
            r = math.dist(self.predict(t_ns), (x_m, y_m, max(z_m, self.ball_radius_m)))
            widen = self.cfg.reset_sigmas * sigma_m
            suspect = r > max(self.cfg.suspect_residual_m, widen)
            if r > max(self.cfg.reset_residual_m, widen) or (suspect and pending):
                self.clear()
                self.resets += 1
                for p in (pending, point) if pending else (point,):
                    self._append(*p)
                return True
            if suspect:
                self._pending = point  # the next point tells an outlier from a new track
                return False
        self._append(*point)
        return False

    def _append(self, t_ns: int, x_m: float, y_m: float, z_m: float) -> None:
        if self._last is None:
            self._t_base_ns = t_ns
        t = self._t(t_ns)
        self._lin.add(t, x_m, y_m)
        self._par.add(t, x_m, y_m, z_m)
        self._zs.append(z_m)
        self._last = (t_ns, x_m, y_m, z_m)

    def predict(self, t_ns: int) -> tuple[float, float, float] | None:
        """Ball centre (x, y, z) at ``t_ns``; the newest point until the track is ready."""
        if self._last is None:
            return None
        if not self.ready:
            return self._last[1:]
        if self.airborne:
            x, y, z = self._par.position_at(self._t(t_ns))
            return x, y, max(z, self.ball_radius_m)
        return (*self._lin.position_at(self._t(t_ns)), self.ball_radius_m)

    def velocity(self) -> tuple[float, float, float]:
        """(vx, vy, vz) in m/s at the newest point; zeros until the track is ready."""
        if not self.ready:
            return 0.0, 0.0, 0.0
        return self._par.velocity() if self.airborne else (*self._lin.velocity(), 0.0)

    def is_moving(self) -> bool:
        if not self.ready:
            return False
        model = self._par if self.airborne else self._lin
        return model.is_moving(self.cfg.min_std_m)

    def crossing_x(self, x_line_m: float, now_ns: int) -> tuple[float, float, float] | None:
        """(t_s_until, y_m, z_m) where the track crosses the line x = ``x_line_m``.

        None when the ball is not moving or moves away from the line (or already passed it).
        """
        if not self.is_moving():
            return None
        vx = self.velocity()[0]
        x_now = self.predict(now_ns)[0]
        if abs(vx) < 1e-6 or (x_line_m - x_now) / vx < 0.0:
            return None
        t_until = (x_line_m - x_now) / vx
        _, y, z = self.predict(now_ns + int(round(t_until * 1e9)))
        return t_until, y, z

    def landing(self, now_ns: int) -> tuple[float, float, float] | None:
        """(t_s_until, x_m, y_m) where a ball in the air comes down to rolling height."""
        if not (self.ready and self.airborne):
            return None
        t_land = self._par.time_at_height(self.ball_radius_m)
        if t_land is None or t_land < self._t(now_ns):
            return None
        x, y, _ = self._par.position_at(t_land)
        return t_land - self._t(now_ns), x, y
