"""Track prediction (seed 5.2): the sliding linear model and a parabolic one for lobs.

Times given to the models are seconds (floats); positions are metres. ``BallTrack``
(``kerberos.world.ball_track``) combines them into the ball's track.

The running sums are plain Python floats, not numpy arrays: at two or three coordinates a
numpy operation costs about a microsecond of call overhead, a float one tens of
nanoseconds (seed 5.2.3 made the same choice with integers).
"""

from __future__ import annotations

import math
from collections import deque

# The running sums are updated in floats, not the seed's integers (5.2.3), so rounding errors
# drift over a long track (the binomial shift of sum t^4 fastest: ~1e-7 relative after
# 20000 slides); rebuilding them from the queue this often keeps them within ~1e-12.
_REBUILD_EVERY = 100
MIN_SIGMA_M = 0.005  # a point's error is taken at least this (a calibrated locator's floor)


def _line_fit(n: float, s_t: float, s_tt: float, s_c: float, s_ct: float,
              count: int | None = None) -> tuple[float, float]:
    """Seed eqs. (21)-(22): (v, p) of the best line c = p + v*t from the running sums.

    Weighted sums give the weighted fit: ``n`` is then the sum of the weights and ``count``
    the number of points."""
    den = n * s_tt - s_t * s_t
    if (n if count is None else count) < 2 or den <= 1e-12 * n * s_tt:  # all points at one time: no speed
        return 0.0, (s_c / n if n else 0.0)
    v = (n * s_ct - s_c * s_t) / den
    return v, (s_c - v * s_t) / n


def spread_m(n: int, sums: tuple[float, ...], squares: tuple[float, ...], total_weight: float | None = None) -> float:
    """Standard deviation of the points by the square mean / mean square method (5.2.3), m;
    of weighted sums when ``total_weight`` is given."""
    if n < 2:
        return 0.0
    w = n if total_weight is None else total_weight
    var = sum(max(s2 / w - (s / w) ** 2, 0.0) for s, s2 in zip(sums, squares))
    return math.sqrt(var)


class SlidingLinearModel:
    """The seed's sliding linear model over the last ``n_points`` (x, y) points (5.2.1-5.2.3).

    Times inside the sums are relative to the first point of the window; when that point is
    removed the sums are shifted to the second one with the seed's eqs. (23)-(27).
    """

    def __init__(self, n_points: int = 10) -> None:
        if n_points < 2:
            raise ValueError(f"n_points must be >= 2, got {n_points}")
        self.n_points = n_points
        self.clear()

    def clear(self) -> None:
        self._points: deque[tuple[float, float, float]] = deque()  # (t_s absolute, x, y)
        self._t0 = 0.0  # absolute time of the window's first point
        self._s_t = self._s_tt = 0.0
        self._s_x = self._s_y = self._s_xx = self._s_yy = self._s_xt = self._s_yt = 0.0
        self._slides = 0

    def __len__(self) -> int:
        return len(self._points)

    @property
    def t_first_s(self) -> float:
        return self._t0

    @property
    def t_last_s(self) -> float:
        return self._points[-1][0]

    def add(self, t_s: float, x: float, y: float) -> None:
        """Add one point; times must not decrease. Drops the oldest beyond ``n_points``."""
        pts = self._points
        if not pts:
            self._t0 = t_s
        elif t_s < pts[-1][0]:
            raise ValueError(f"time went backwards: {t_s} < {pts[-1][0]}")
        t = t_s - self._t0
        self._s_t += t
        self._s_tt += t * t
        self._s_x += x
        self._s_y += y
        self._s_xx += x * x
        self._s_yy += y * y
        self._s_xt += x * t
        self._s_yt += y * t
        pts.append((t_s, x, y))
        if len(pts) > self.n_points:
            self._remove_first()

    def _remove_first(self) -> None:
        _, x1, y1 = self._points.popleft()  # its relative time is 0
        n = len(self._points)  # N - 1 points remain
        dt = self._points[0][0] - self._t0
        self._s_x -= x1
        self._s_y -= y1
        self._s_xx -= x1 * x1
        self._s_yy -= y1 * y1
        self._s_t -= n * dt  # eq. (23)
        # eq. (25); the report's print drops the factor 2 of the cross term 2*t_i*dt (24)
        self._s_tt -= n * dt * dt + 2.0 * dt * self._s_t
        self._s_xt -= dt * self._s_x  # eq. (27)
        self._s_yt -= dt * self._s_y
        self._t0 = self._points[0][0]
        self._slides += 1
        if self._slides % _REBUILD_EVERY == 0:
            self._rebuild()

    def _rebuild(self) -> None:
        self._s_t = self._s_tt = 0.0
        self._s_x = self._s_y = self._s_xx = self._s_yy = self._s_xt = self._s_yt = 0.0
        pts, self._points = self._points, deque()
        for p in pts:
            self.add(*p)

    def params(self) -> tuple[float, float, float, float]:
        """(vx, vy, px, py): the fitted line c = p + v*(t - t_first_s), m/s and m."""
        n = len(self._points)
        vx, px = _line_fit(n, self._s_t, self._s_tt, self._s_x, self._s_xt)
        vy, py = _line_fit(n, self._s_t, self._s_tt, self._s_y, self._s_yt)
        return vx, vy, px, py

    def velocity(self) -> tuple[float, float]:
        """(vx, vy) in m/s; (0, 0) with fewer than two distinct times."""
        vx, vy, _, _ = self.params()
        return vx, vy

    def position_at(self, t_s: float) -> tuple[float, float]:
        """(x, y) of the fitted line at absolute time ``t_s``."""
        if not self._points:
            raise ValueError("empty model")
        vx, vy, px, py = self.params()
        tau = t_s - self._t0
        return px + vx * tau, py + vy * tau

    def std_m(self) -> float:
        return spread_m(len(self._points), (self._s_x, self._s_y), (self._s_xx, self._s_yy))

    def is_moving(self, min_std_m: float) -> bool:
        """The seed's check: the window's position spread is at least ``min_std_m``."""
        return self.std_m() >= min_std_m


class SlidingParabolicModel:
    """Kimura's parabolic fit, sliding: x, y linear in t, z = pz + vz*t + az*t^2 (metres, s).

    ``fit_gravity=False`` fixes az = -g/2, which needs only two points; ``True`` fits it.
    The running sums are power sums sum t^k (k <= 4) and sum c*t^k (k <= 2); removing the
    first point shifts them by the binomial expansion of (t - dt)^k, the seed's (23)-(27)
    generalised to higher powers. The fit is redone at every ``add``: constant work.
    """

    def __init__(self, n_points: int = 10, fit_gravity: bool = False, g_mps2: float = 9.81) -> None:
        if n_points < 3:
            raise ValueError(f"n_points must be >= 3, got {n_points}")
        self.n_points, self.fit_gravity, self.g_mps2 = n_points, fit_gravity, g_mps2
        self.clear()

    def clear(self) -> None:
        self._points: deque[tuple[float, float, float, float, float]] = deque()  # (t_s, x, y, z, w)
        self._t0 = 0.0
        self._p = [0.0] * 5  # sum t^k, k = 0..4
        self._mx, self._my, self._mz = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0, 0.0]  # sum c*t^k
        self._sq = [0.0, 0.0, 0.0]  # sum x^2, y^2, z^2
        self._coef = ((0.0, 0.0, 0.0),) * 3  # per coordinate (p, v, a): c = p + v*tau + a*tau^2
        self._slides = 0

    def __len__(self) -> int:
        return len(self._points)

    @property
    def t_first_s(self) -> float:
        return self._t0

    def add(self, t_s: float, x: float, y: float, z: float, weight: float = 1.0) -> None:
        """Add one point and refit; times must not decrease. Drops the oldest beyond ``n_points``."""
        pts = self._points
        if not pts:
            self._t0 = t_s
        elif t_s < pts[-1][0]:
            raise ValueError(f"time went backwards: {t_s} < {pts[-1][0]}")
        self._accumulate(t_s - self._t0, x, y, z, weight)
        pts.append((t_s, x, y, z, weight))
        if len(pts) > self.n_points:
            self._remove_first()
        self._fit()

    def _accumulate(self, t: float, x: float, y: float, z: float, w: float) -> None:
        """Add (w = 1) or take out (w = -1) one point at relative time ``t``."""
        p, t2 = self._p, t * t
        p[0] += w
        p[1] += w * t
        p[2] += w * t2
        p[3] += w * t2 * t
        p[4] += w * t2 * t2
        self._mx[0] += w * x
        self._mx[1] += w * x * t
        self._my[0] += w * y
        self._my[1] += w * y * t
        mz = self._mz
        mz[0] += w * z
        mz[1] += w * z * t
        mz[2] += w * z * t2
        sq = self._sq
        sq[0] += w * x * x
        sq[1] += w * y * y
        sq[2] += w * z * z

    def _remove_first(self) -> None:
        _, x1, y1, z1, w1 = self._points.popleft()
        self._accumulate(0.0, x1, y1, z1, -w1)
        d = self._t0 - self._points[0][0]  # -dt: sum (t - dt)^k by the binomial theorem
        d2 = d * d
        p0, p1, p2, p3, p4 = self._p
        self._p = [p0, p1 + d * p0, p2 + 2 * d * p1 + d2 * p0,
                   p3 + 3 * d * p2 + 3 * d2 * p1 + d2 * d * p0,
                   p4 + 4 * d * p3 + 6 * d2 * p2 + 4 * d2 * d * p1 + d2 * d2 * p0]
        for m in (self._mx, self._my):
            m[1] += d * m[0]
        mz = self._mz
        mz[2] += 2 * d * mz[1] + d2 * mz[0]
        mz[1] += d * mz[0]
        self._t0 = self._points[0][0]
        self._slides += 1
        if self._slides % _REBUILD_EVERY == 0:
            pts, self._points = self._points, deque()
            self._p, self._sq = [0.0] * 5, [0.0, 0.0, 0.0]
            self._mx, self._my, self._mz = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0, 0.0]
            for t_s, x, y, z, w in pts:
                self._accumulate(t_s - self._t0, x, y, z, w)
            self._points = pts

    def _fit(self) -> None:
        p0, p1, p2, p3, p4 = self._p
        n = len(self._points)
        vx, px = _line_fit(p0, p1, p2, *self._mx, count=n)
        vy, py = _line_fit(p0, p1, p2, *self._my, count=n)
        cz = self._fit_z(p0, p1, p2, p3, p4, n)
        self._coef = ((px, vx, 0.0), (py, vy, 0.0), cz)

    def _fit_z(self, p0: float, p1: float, p2: float, p3: float, p4: float, n: int) -> tuple[float, ...]:
        m0, m1, m2 = self._mz
        if self.fit_gravity and n >= 3:
            # Cramer's rule on the normal equations [[p0 p1 p2] [p1 p2 p3] [p2 p3 p4]] c = m
            c00, c01, c02 = p2 * p4 - p3 * p3, p2 * p3 - p1 * p4, p1 * p3 - p2 * p2
            det = p0 * c00 + p1 * c01 + p2 * c02
            if det > 1e-12 * p0 * p2 * p4:
                c11, c12, c22 = p0 * p4 - p2 * p2, p1 * p2 - p0 * p3, p0 * p2 - p1 * p1
                return ((c00 * m0 + c01 * m1 + c02 * m2) / det, (c01 * m0 + c11 * m1 + c12 * m2) / det,
                        (c02 * m0 + c12 * m1 + c22 * m2) / det)
        a = -0.5 * self.g_mps2  # fixed gravity: the line through z - a*t^2
        v, p = _line_fit(p0, p1, p2, m0 - a * p2, m1 - a * p3, count=n)
        return p, v, a

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        """(x, y, z) of the fit at absolute time ``t_s`` (the parabola continued, no floor)."""
        if not self._points:
            raise ValueError("empty model")
        tau = t_s - self._t0
        (px, vx, _), (py, vy, _), (pz, vz, az) = self._coef
        return px + vx * tau, py + vy * tau, pz + (vz + az * tau) * tau

    def velocity_at(self, t_s: float) -> tuple[float, float, float]:
        tau = t_s - self._t0
        (_, vx, _), (_, vy, _), (_, vz, az) = self._coef
        return vx, vy, vz + 2.0 * az * tau

    def velocity(self) -> tuple[float, float, float]:
        """(vx, vy, vz) in m/s at the newest point."""
        return self.velocity_at(self._points[-1][0]) if self._points else (0.0, 0.0, 0.0)

    def accel_z(self) -> float:
        """Vertical acceleration of the fit (m/s^2): -g when gravity is fixed."""
        return 2.0 * self._coef[2][2]

    def time_at_height(self, z_m: float) -> float | None:
        """The later absolute time at which the fitted z reaches ``z_m`` (the landing)."""
        pz, vz, az = self._coef[2]
        if abs(az) < 1e-12:
            return None if abs(vz) < 1e-12 else self._t0 + (z_m - pz) / vz
        disc = vz * vz - 4.0 * az * (pz - z_m)
        if disc < 0.0:
            return None
        roots = ((-vz + s * math.sqrt(disc)) / (2.0 * az) for s in (1.0, -1.0))
        return self._t0 + max(roots)

    def std_m(self) -> float:
        return spread_m(len(self._points), (self._mx[0], self._my[0], self._mz[0]), tuple(self._sq), self._p[0])

    def is_moving(self, min_std_m: float) -> bool:
        return self.std_m() >= min_std_m
