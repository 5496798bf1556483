"""A constant-velocity Kalman filter for the ball, to measure the sliding models against.

Each axis is its own two-state filter (position, velocity) with white-acceleration process
noise of spectral density ``accel_psd``: with isotropic measurement noise the axes of a
constant-velocity model do not couple, so three 2x2 filters are the whole 6x6 one. On the
floor z is the rolling height and the filter is the 2D one; in the air (``three_d``) z
falls with known gravity, and a bounce predicted between two points is applied to the state
(``kerberos.world.ballistics``). Prediction beyond the newest point uses the same
ballistics as the 3D parabolic model, so the two differ only in how they estimate the state.

Times are seconds, positions metres; ``sigma_m`` of a point is its measurement error.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from kerberos.world import ballistics as bl
from kerberos.world.track import spread_m


@dataclass(frozen=True, slots=True)
class KalmanConfig:
    """Noise of the constant-velocity model; speeds in m/s, the PSD in m^2/s^3."""

    # white-acceleration PSDs, chosen by a sweep 0.03-3 on the prediction bench: a straight
    # roll wants little (the rolling deceleration is along the track and does not bend it)
    accel_psd: float = 0.03  # horizontal
    accel_psd_z: float = 0.1  # vertical, in the air (gravity itself is known)
    speed_sigma_mps: float = 6.0  # prior on the velocity of a new track
    default_sigma_m: float = 0.02  # a point that comes without its own error
    three_d: bool = True  # False: the ball is always on the floor (the 2D filter)

    def __post_init__(self) -> None:
        for name in ("accel_psd", "accel_psd_z", "speed_sigma_mps", "default_sigma_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"kalman.{name} must be positive, got {getattr(self, name)}")


def _predict(a: list[float], dt: float, q: float, acc: float = 0.0) -> None:
    """Carry one axis [p, v, P00, P01, P11] forward ``dt`` s under acceleration ``acc``."""
    p, v, p00, p01, p11 = a
    dt2 = dt * dt
    a[0] = p + v * dt + 0.5 * acc * dt2
    a[1] = v + acc * dt
    a[2] = p00 + 2.0 * dt * p01 + dt2 * p11 + q * dt2 * dt / 3.0
    a[3] = p01 + dt * p11 + 0.5 * q * dt2
    a[4] = p11 + q * dt


def _update(a: list[float], z: float, var: float) -> None:
    """Measurement update of one axis with position ``z`` of variance ``var``."""
    p, v, p00, p01, p11 = a
    s = p00 + var
    k0, k1 = p00 / s, p01 / s
    innov = z - p
    a[0], a[1] = p + k0 * innov, v + k1 * innov
    a[2], a[3], a[4] = (1.0 - k0) * p00, (1.0 - k0) * p01, p11 - k1 * p01


class KalmanModel:
    """Constant-velocity Kalman filter with the track-model interface of ``BallTrack``."""

    def __init__(self, n_points: int = 10, ball_radius_m: float = 0.11,
                 cfg: KalmanConfig = KalmanConfig(), ballistics: bl.BallisticsConfig = bl.BallisticsConfig(),
                 airborne_margin_m: float = 0.10, min_points: int = 3) -> None:
        self.n_points, self.r, self.cfg, self.bcfg = n_points, ball_radius_m, cfg, ballistics
        self.min_points, self.airborne_z_m = min_points, ball_radius_m + airborne_margin_m
        self.three_d = cfg.three_d
        self.clear()

    def clear(self) -> None:
        self._ax: list[list[float]] = []  # x, y, z axes once started
        self._in_air = False
        self._t = 0.0
        self._z_prev = 0.0  # the previous point's height, for lift-off
        self._window: deque[tuple[float, float]] = deque()  # (x, y) for the seed's spread check
        self._sums = [0.0, 0.0, 0.0, 0.0]  # sum x, y, x^2, y^2

    def __len__(self) -> int:
        return len(self._window)

    @property
    def ready(self) -> bool:
        return len(self._window) >= self.min_points

    @property
    def airborne(self) -> bool:
        return self._in_air

    def add(self, t_s: float, x: float, y: float, z: float, sigma_m: float = 0.0) -> None:
        """Predict to ``t_s`` and take in the point; times must not decrease."""
        var = (sigma_m if sigma_m > 0.0 else self.cfg.default_sigma_m) ** 2
        if not self._ax:
            v0 = self.cfg.speed_sigma_mps ** 2
            self._ax = [[c, 0.0, var, 0.0, v0] for c in (x, y, max(z, self.r))]
            self._in_air = self.cfg.three_d and z > self.airborne_z_m
        else:
            if t_s < self._t:
                raise ValueError(f"time went backwards: {t_s} < {self._t}")
            self._propagate(t_s - self._t)
            _update(self._ax[0], x, var)
            _update(self._ax[1], y, var)
            if self._in_air:
                _update(self._ax[2], z, var)
            elif self.cfg.three_d and min(z, self._z_prev) > self.airborne_z_m:
                self._lift_off(t_s - self._t, z, var)
        self._t, self._z_prev = t_s, z
        self._spread_add(x, y)

    def _propagate(self, dt: float) -> None:
        """Predict all axes ``dt`` s ahead, bouncing on the floor on the way."""
        ax, ay, az = self._ax
        q, g = self.cfg.accel_psd, self.bcfg.g_mps2
        for _ in range(self.bcfg.max_bounces + 1):
            if not self._in_air:
                break
            tau = bl.time_to_floor(az[0] - self.r, az[1], g)
            if tau >= dt:
                break
            for a in (ax, ay):
                _predict(a, tau, q)
            _predict(az, tau, self.cfg.accel_psd_z, -g)
            dt -= tau
            self._bounce(ax, ay, az)
        _predict(ax, dt, q)
        _predict(ay, dt, q)
        if self._in_air:
            _predict(az, dt, self.cfg.accel_psd_z, -g)

    def _lift_off(self, dt: float, z: float, var: float) -> None:
        """Two points in a row above the floor: start the vertical filter from their difference."""
        g = self.bcfg.g_mps2
        vz = (z - self._z_prev) / dt - 0.5 * g * dt if dt > 0.0 else 0.0
        v_var = 2.0 * var / (dt * dt) if dt > 0.0 else self.cfg.speed_sigma_mps ** 2
        self._ax[2] = [z, vz, var, var / dt if dt > 0.0 else 0.0, v_var]
        self._in_air = True

    def _bounce(self, ax: list[float], ay: list[float], az: list[float]) -> None:
        """Apply a ground impact to the means; velocity covariances scale with them."""
        keep, e = self.bcfg.tangential_keep, self.bcfg.restitution
        for a in (ax, ay):
            a[1] *= keep
            a[3] *= keep
            a[4] *= keep * keep
        az[0], az[1] = self.r, -e * az[1]
        az[3], az[4] = -e * az[3], e * e * az[4]
        if az[1] < self.bcfg.settle_vz_mps:
            self._in_air = False
            az[0], az[1] = self.r, 0.0

    def _spread_add(self, x: float, y: float) -> None:
        s = self._sums
        self._window.append((x, y))
        s[0], s[1], s[2], s[3] = s[0] + x, s[1] + y, s[2] + x * x, s[3] + y * y
        if len(self._window) > self.n_points:
            ox, oy = self._window.popleft()
            s[0], s[1], s[2], s[3] = s[0] - ox, s[1] - oy, s[2] - ox * ox, s[3] - oy * oy

    def state(self) -> bl.State:
        """(t_s, x, y, z, vx, vy, vz) at the newest point."""
        ax, ay, az = self._ax
        if self._in_air:
            return self._t, ax[0], ay[0], az[0], ax[1], ay[1], az[1]
        return self._t, ax[0], ay[0], self.r, ax[1], ay[1], 0.0

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        _, x, y, z, _, _, _ = bl.state_at(self.state(), t_s, self.r, self.bcfg)
        return x, y, max(z, self.r)

    def velocity(self) -> tuple[float, float, float]:
        return self.state()[4:] if self._ax else (0.0, 0.0, 0.0)

    def speed_sigma_mps(self) -> float:
        """Standard deviation of the horizontal speed estimate."""
        return math.sqrt(self._ax[0][4] + self._ax[1][4]) if self._ax else math.inf

    def is_moving(self, min_std_m: float) -> bool:
        """The seed's spread check (5.2.3) over the last ``n_points`` measurements."""
        s = self._sums
        return spread_m(len(self._window), (s[0], s[1]), (s[2], s[3])) >= min_std_m

    def crossing_x(self, x_line_m: float, t_now_s: float) -> tuple[float, float, float] | None:
        c = bl.crossing_x(self.state(), x_line_m, self.r, self.bcfg)
        return c if c is not None and c[0] >= t_now_s else None

    def landing(self, t_now_s: float) -> tuple[float, float, float] | None:
        if not self._in_air:
            return None
        return bl.landing(self.state(), self.r, self.bcfg, t_now_s)
