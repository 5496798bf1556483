"""Track prediction (seed 5.2): the sliding linear model and a parabolic one for lobs.

Times given to the models are seconds (floats); positions are metres. ``BallTrack``
(``kerberos.world.ball_track``) combines them into the ball's track.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

# The running sums are updated in floats, not the seed's integers (5.2.3), so rounding errors
# drift over a long track (the binomial shift of sum t^4 fastest: ~1e-7 relative after
# 20000 slides); rebuilding them from the queue this often keeps them within ~1e-12.
_REBUILD_EVERY = 100


def _line_fit(n: float, s_t: float, s_tt: float, s_c: float, s_ct: float) -> tuple[float, float]:
    """Seed eqs. (21)-(22): (v, p) of the best line c = p + v*t from the running sums."""
    den = n * s_tt - s_t * s_t
    if n < 2 or den <= 1e-12 * n * s_tt:  # all points at one time: no speed
        return 0.0, (s_c / n if n else 0.0)
    v = (n * s_ct - s_c * s_t) / den
    return v, (s_c - v * s_t) / n


def _spread(n: int, s_c: np.ndarray, s_cc: np.ndarray) -> float:
    """Standard deviation of the points by the square mean / mean square method (5.2.3)."""
    if n < 2:
        return 0.0
    var = s_cc / n - (s_c / n) ** 2
    return math.sqrt(float(np.maximum(var, 0.0).sum()))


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
        self._s_c = np.zeros(2)  # sum x, sum y
        self._s_cc = np.zeros(2)  # sum x^2, sum y^2
        self._s_ct = np.zeros(2)  # sum x*t, sum y*t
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
        if self._points and t_s < self._points[-1][0]:
            raise ValueError(f"time went backwards: {t_s} < {self._points[-1][0]}")
        if not self._points:
            self._t0 = t_s
        t = t_s - self._t0
        c = np.array((x, y), dtype=np.float64)
        self._s_t += t
        self._s_tt += t * t
        self._s_c += c
        self._s_cc += c * c
        self._s_ct += c * t
        self._points.append((t_s, x, y))
        if len(self._points) > self.n_points:
            self._remove_first()

    def _remove_first(self) -> None:
        _, x1, y1 = self._points.popleft()  # its relative time is 0
        c1 = np.array((x1, y1))
        n = len(self._points)  # N - 1 points remain
        dt = self._points[0][0] - self._t0
        self._s_c -= c1
        self._s_cc -= c1 * c1
        self._s_t -= n * dt  # eq. (23)
        # eq. (25); the report's print drops the factor 2 of the cross term 2*t_i*dt (24)
        self._s_tt -= n * dt * dt + 2.0 * dt * self._s_t
        self._s_ct -= dt * self._s_c  # eq. (27)
        self._t0 = self._points[0][0]
        self._slides += 1
        if self._slides % _REBUILD_EVERY == 0:
            self._rebuild()

    def _rebuild(self) -> None:
        pts = np.array(self._points)
        t = pts[:, 0] - self._t0
        c = pts[:, 1:]
        self._s_t, self._s_tt = float(t.sum()), float((t * t).sum())
        self._s_c, self._s_cc, self._s_ct = c.sum(0), (c * c).sum(0), (c * t[:, None]).sum(0)

    def _params(self) -> tuple[tuple[float, float], tuple[float, float]]:
        n = len(self._points)
        vx, px = _line_fit(n, self._s_t, self._s_tt, self._s_c[0], self._s_ct[0])
        vy, py = _line_fit(n, self._s_t, self._s_tt, self._s_c[1], self._s_ct[1])
        return (vx, vy), (px, py)

    def velocity(self) -> tuple[float, float]:
        """(vx, vy) in m/s; (0, 0) with fewer than two distinct times."""
        return self._params()[0]

    def position_at(self, t_s: float) -> tuple[float, float]:
        """(x, y) of the fitted line at absolute time ``t_s``."""
        if not self._points:
            raise ValueError("empty model")
        (vx, vy), (px, py) = self._params()
        tau = t_s - self._t0
        return px + vx * tau, py + vy * tau

    def std_m(self) -> float:
        return _spread(len(self._points), self._s_c, self._s_cc)

    def is_moving(self, min_std_m: float) -> bool:
        """The seed's check: the window's position spread is at least ``min_std_m``."""
        return self.std_m() >= min_std_m


class SlidingParabolicModel:
    """Kimura's parabolic fit, sliding: x, y linear in t, z = pz + vz*t + az*t^2 (metres, s).

    ``fit_gravity=False`` fixes az = -g/2, which needs only a few points; ``True`` fits it.
    The running sums are power sums sum t^k (k <= 4) and sum c*t^k (k <= 2); removing the
    first point shifts them by the binomial expansion of (t - dt)^k, the seed's (23)-(27)
    generalised to higher powers.
    """

    def __init__(self, n_points: int = 10, fit_gravity: bool = False, g_mps2: float = 9.81) -> None:
        if n_points < 3:
            raise ValueError(f"n_points must be >= 3, got {n_points}")
        self.n_points, self.fit_gravity, self.g_mps2 = n_points, fit_gravity, g_mps2
        k = np.arange(5)
        self._binom = np.array([[math.comb(i, j) for j in k] for i in k], dtype=np.float64)
        self._power = k[:, None] - k[None, :]
        self.clear()

    def clear(self) -> None:
        self._points: deque[tuple[float, float, float, float]] = deque()  # (t_s, x, y, z)
        self._t0 = 0.0
        self._p = np.zeros(5)  # sum t^k
        self._m = np.zeros((3, 3))  # [coord, k] = sum c * t^k
        self._s_cc = np.zeros(3)
        self._coef = np.zeros((3, 3))  # [coord] = (p, v, a)
        self._slides = 0

    def __len__(self) -> int:
        return len(self._points)

    def add(self, t_s: float, x: float, y: float, z: float) -> None:
        """Add one point; times must not decrease. Drops the oldest beyond ``n_points``."""
        if self._points and t_s < self._points[-1][0]:
            raise ValueError(f"time went backwards: {t_s} < {self._points[-1][0]}")
        if not self._points:
            self._t0 = t_s
        c = np.array((x, y, z), dtype=np.float64)
        tk = (t_s - self._t0) ** np.arange(5)
        self._p += tk
        self._m += np.outer(c, tk[:3])
        self._s_cc += c * c
        self._points.append((t_s, x, y, z))
        if len(self._points) > self.n_points:
            self._remove_first()
        self._fit()

    def _remove_first(self) -> None:
        c1 = np.array(self._points.popleft()[1:])
        self._p[0] -= 1.0  # the first point has t = 0: only the k = 0 sums hold it
        self._m[:, 0] -= c1
        self._s_cc -= c1 * c1
        dt = self._points[0][0] - self._t0
        # sum (t - dt)^k = sum_j C(k, j) (-dt)^(k-j) sum t^j
        shift = np.tril(self._binom * (-dt) ** np.maximum(self._power, 0))
        self._p = shift @ self._p
        self._m = self._m @ shift[:3, :3].T
        self._t0 = self._points[0][0]
        self._slides += 1
        if self._slides % _REBUILD_EVERY == 0:
            pts = np.array(self._points)
            tk = (pts[:, 0] - self._t0)[:, None] ** np.arange(5)
            self._p, self._m = tk.sum(0), pts[:, 1:].T @ tk[:, :3]
            self._s_cc = (pts[:, 1:] ** 2).sum(0)

    def _fit(self) -> None:
        p, m = self._p, self._m
        for i in range(2):
            v, p0 = _line_fit(p[0], p[1], p[2], m[i, 0], m[i, 1])
            self._coef[i] = (p0, v, 0.0)
        a = -0.5 * self.g_mps2
        if self.fit_gravity and len(self._points) >= 3:
            mat = np.array([[p[0], p[1], p[2]], [p[1], p[2], p[3]], [p[2], p[3], p[4]]])
            if np.linalg.cond(mat) < 1e12:
                self._coef[2] = np.linalg.solve(mat, m[2])
                return
        # fixed gravity: fit the line through z - a*t^2
        v, p0 = _line_fit(p[0], p[1], p[2], m[2, 0] - a * p[2], m[2, 1] - a * p[3])
        self._coef[2] = (p0, v, a)

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        if not self._points:
            raise ValueError("empty model")
        tau = t_s - self._t0
        x, y, z = self._coef @ np.array((1.0, tau, tau * tau))
        return float(x), float(y), float(z)

    def velocity_at(self, t_s: float) -> tuple[float, float, float]:
        tau = t_s - self._t0
        vx, vy, vz = self._coef[:, 1] + 2.0 * self._coef[:, 2] * tau
        return float(vx), float(vy), float(vz)

    def velocity(self) -> tuple[float, float, float]:
        """(vx, vy, vz) in m/s at the newest point."""
        return self.velocity_at(self._points[-1][0]) if self._points else (0.0, 0.0, 0.0)

    def accel_z(self) -> float:
        """Vertical acceleration of the fit (m/s^2): -g when gravity is fixed."""
        return float(2.0 * self._coef[2, 2])

    def time_at_height(self, z_m: float) -> float | None:
        """The later absolute time at which the fitted z reaches ``z_m`` (the landing)."""
        pz, vz, az = (float(c) for c in self._coef[2])
        if abs(az) < 1e-12:
            return None if abs(vz) < 1e-12 else self._t0 + (z_m - pz) / vz
        disc = vz * vz - 4.0 * az * (pz - z_m)
        if disc < 0.0:
            return None
        roots = ((-vz + s * math.sqrt(disc)) / (2.0 * az) for s in (1.0, -1.0))
        return self._t0 + max(roots)

    def std_m(self) -> float:
        return _spread(len(self._points), self._m[:, 0], self._s_cc)

    def is_moving(self, min_std_m: float) -> bool:
        return self.std_m() >= min_std_m
