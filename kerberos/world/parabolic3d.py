"""The 3D parabolic model: Kimura's recursive fit per flight, restarted at every bounce.

The seed cites Kimura's recursive least squares parabolic fit (5.2.1) and built only its
2D linear special case; the ball in the air was its goalkeeper's weak spot (7.1). Here:

- in the air, x and y are lines and z a parabola with gravity fixed (or fitted), over the
  points since the last bounce, at most ``n_points`` (``SlidingParabolicModel``: running
  sums, constant work per point); ``weighted``: each point by its inverse variance (``sigma_m``);
- a bounce is found in the measurements: a point after the fit's landing that lies nearer
  the bounced prediction than the parabola continued below the floor starts a new window,
  so the fit never averages across the bounce. Until the new window holds ``min_points``
  the prediction follows the bounce of the old fit (``BallisticsConfig``);
- on the floor the same fit's x, y line, carried forward with rolling friction;
- where it lands and where and how high it crosses a line x = const follow from the state
  now by ``kerberos.world.ballistics``, across later bounces and the roll (with the
  configured gravity, also when the fit's own is fitted).

Times are seconds (the caller's time base), positions metres in the field frame.
"""

from __future__ import annotations

from collections import deque

from kerberos.world import ballistics as bl
from kerberos.world.track import MIN_SIGMA_M, SlidingParabolicModel


class Parabolic3DModel:
    """The ball's 3D track from its own points; see the module docstring."""

    three_d = True

    def __init__(self, n_points: int = 10, ball_radius_m: float = 0.11,
                 cfg: bl.BallisticsConfig = bl.BallisticsConfig(), fit_gravity: bool = False,
                 airborne_margin_m: float = 0.10, min_points: int = 3, weighted: bool = False) -> None:
        self.n_points, self.r, self.cfg, self.min_points = n_points, ball_radius_m, cfg, min_points
        self.weighted = weighted
        self.airborne_z_m = ball_radius_m + airborne_margin_m
        self._fit = SlidingParabolicModel(n_points, fit_gravity, cfg.g_mps2)
        self.bounces = 0  # bounces found in the measurements since construction
        self.clear()

    def clear(self) -> None:
        self._fit.clear()
        self._high: deque[bool] = deque()  # per window point: above rolling height + margin
        self._n_high = 0
        self._prior: bl.State | None = None  # the bounced state a young window starts from
        self._launched = False  # a kick from the floor into the air (``launch``), while the window is young
        self._t_last = 0.0
        self._state: bl.State | None = None  # cache of the state at the newest point

    def __len__(self) -> int:
        return len(self._fit)

    @property
    def ready(self) -> bool:
        """Enough points to predict, or a bounce the old window predicts across."""
        return len(self._fit) >= self.min_points or (self._prior is not None and len(self._fit) > 0)

    @property
    def airborne(self) -> bool:
        """In the air: after a bounce that did not settle, or several points well above the floor.

        Several (a third of the window, at least two), so that one stray height measurement
        does not turn a rolling ball into a lob.
        """
        if self._prior is not None:
            return self._prior[6] > 0.0
        n = len(self._high)
        if self._launched and n <= self.min_points:
            return True
        return n > 0 and self._n_high >= max(min(2, n), n // 3)

    def add(self, t_s: float, x: float, y: float, z: float, sigma_m: float = 0.0) -> None:
        """Add one point (times must not decrease); a point after a bounce restarts the window."""
        if len(self._fit) and self._after_bounce(t_s, z):
            landed = self._landing_state()
            self._fit.clear()
            self._high.clear()
            self._n_high = 0
            self._prior = bl.bounce(landed, self.cfg)
            self.bounces += 1
        # its inverse variance relative to the floor's (no point weighs more); no error given: 1
        w = (MIN_SIGMA_M / max(sigma_m, MIN_SIGMA_M)) ** 2 if self.weighted and sigma_m > 0.0 else 1.0
        self._fit.add(t_s, x, y, z, w)
        high = z > self.airborne_z_m
        self._high.append(high)
        self._n_high += high
        if len(self._high) > self.n_points:
            self._n_high -= self._high.popleft()
        self._t_last = t_s
        self._state = None

    def launch(self) -> None:
        """The window is a kick into the air from a point on the floor (its first point, the
        kick's origin): in the air from now, while the window is too young to vote (a lob's
        origin at rolling height and two points after it, only one of them yet above the margin)."""
        self._launched = True
        self._state = None

    def _landing_state(self) -> bl.State:
        """The state of the current flight as it meets the floor (before the bounce)."""
        s = self.state()
        kind, start, dur = next(bl.segments(s, self.r, self.cfg))
        t, x, y, z, vx, vy, vz = start
        return t + dur, x + vx * dur, y + vy * dur, self.r, vx, vy, vz - self.cfg.g_mps2 * dur

    def _after_bounce(self, t_s: float, z: float) -> bool:
        """``z`` measured at ``t_s`` belongs after the current flight's landing."""
        if not (self.ready and self.airborne):
            return False
        s = self.state()
        land = bl.landing(s, self.r, self.cfg)
        if land is None or t_s <= land[0]:
            return False
        tau = t_s - s[0]
        z_on = s[3] + (s[6] - 0.5 * self.cfg.g_mps2 * tau) * tau  # through the floor
        z_bounced = bl.state_at(s, t_s, self.r, self.cfg)[3]
        return abs(z - z_bounced) < abs(z - z_on)

    def state(self) -> bl.State:
        """(t_s, x, y, z, vx, vy, vz) at the newest point, from the fit or the bounce prior."""
        if self._state is None:
            self._state = self._compute_state()
        return self._state

    def _compute_state(self) -> bl.State:
        t = self._t_last
        if self._prior is not None and len(self._fit) < self.min_points:
            return bl.state_at(self._prior, t, self.r, self.cfg)
        x, y, z = self._fit.position_at(t)
        vx, vy, vz = self._fit.velocity_at(t)
        if self.airborne:
            return t, x, y, z, vx, vy, vz
        return t, x, y, self.r, vx, vy, 0.0

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        """Ball centre (x, y, z) at ``t_s``, across bounces and the roll."""
        _, x, y, z, _, _, _ = bl.state_at(self.state(), t_s, self.r, self.cfg)
        return x, y, max(z, self.r)

    def velocity(self) -> tuple[float, float, float]:
        """(vx, vy, vz) in m/s at the newest point."""
        return self.state()[4:]

    def is_moving(self, min_std_m: float) -> bool:
        """The seed's spread check (5.2.3); a ball just bounced moves."""
        young = self._prior is not None and len(self._fit) < self.min_points
        return young or self._fit.is_moving(min_std_m)

    def crossing_x(self, x_line_m: float, t_now_s: float) -> tuple[float, float, float] | None:
        """(t_s, y, z) of the next crossing of x = ``x_line_m`` at or after ``t_now_s``."""
        c = bl.crossing_x(self.state(), x_line_m, self.r, self.cfg)
        return c if c is not None and c[0] >= t_now_s else None

    def landing(self, t_now_s: float) -> tuple[float, float, float] | None:
        """(t_s, x, y) of the next landing at or after ``t_now_s``; None on the floor."""
        if not self.airborne:
            return None
        return bl.landing(self.state(), self.r, self.cfg, t_now_s)
