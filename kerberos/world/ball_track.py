"""The ball's track (seed 5.2, 7.1): a track model behind the residual gate.

``BallTrack`` takes integer ``t_ns`` and hands the model seconds relative to its own start,
so no precision is lost to large monotonic clock values. Positions are field coordinates in
metres. ``TrackConfig.model`` picks the model:

- ``"linear"``: the seed's sliding linear model (5.2.1-5.2.3); the ball is on the floor;
- ``"parabolic"``: the linear model on the floor, the sliding parabola
  (``SlidingParabolicModel``) while a point of the window is in the air; no bounces;
- ``"parabolic3d"`` (default): ``Parabolic3DModel``, the parabola restarted at each bounce it
  finds, predicted across bounces and the roll;
- ``"kalman"``: ``KalmanModel``, a constant-velocity Kalman filter, for comparison.

Every model sits behind the same ``ResidualGate``: a kick or rebound resets the track, a
single outlier is dropped (seed 5.2.4's slow adaptation to a change of direction).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Protocol

from kerberos.world.ballistics import BallisticsConfig
from kerberos.world.gate import HOLD, RESET, ResidualGate
from kerberos.world.kalman import KalmanConfig, KalmanModel
from kerberos.world.parabolic3d import Parabolic3DModel
from kerberos.world.track import SlidingLinearModel, SlidingParabolicModel

MODELS = ("linear", "parabolic", "parabolic3d", "kalman")
MIN_SIGMA_M = 0.005  # a point's error is taken at least this (a calibrated locator's floor)
UNKNOWN_VAR_MPS2 = 25.0  # velocity variance of a track too young to fit (5 m/s sigma)


@dataclass(frozen=True, slots=True)
class Uncertainty:
    """Per-axis variances of the ball's position (m^2) and velocity (m^2/s^2) at a time, and
    each axis' position-velocity covariance (m^2/s); the fit's axes are independent."""

    var_m2: tuple[float, float, float]
    var_v_m2ps2: tuple[float, float, float]
    cov_m2ps: tuple[float, float, float]
    points: int
    age_s: float


def _axis_uncertainty(ts: list[float], vs: list[float], fit: list[float], ws: list[float],
                      t: float) -> tuple[float, float, float]:
    """(var position, var velocity, covariance) at ``t`` of a weighted line fit of one axis.

    The weights are the points' inverse variances; when the points scatter about the model
    more than their errors say (reduced chi-square > 1: an error the locator does not know),
    the figures grow with it.
    """
    n, sw = len(ts), sum(ws)
    tm = sum(w * x for w, x in zip(ws, ts)) / sw
    stt = sum(w * (x - tm) ** 2 for w, x in zip(ws, ts))
    if n < 2 or stt <= 0.0:
        return 1.0 / sw, UNKNOWN_VAR_MPS2, 0.0
    scale = 1.0
    if n > 2:
        scale = max(1.0, sum(w * (v - f) ** 2 for w, v, f in zip(ws, vs, fit)) / (n - 2))
    dt = t - tm
    return scale * (1.0 / sw + dt * dt / stt), scale / stt, scale * dt / stt


@dataclass(frozen=True, slots=True)
class TrackConfig:
    """How a ball track is kept (seed 5.2.4: 10 points) and when it is thrown away."""

    n_points: int = 10
    min_points: int = 3  # fewer points: hold the newest one, no speed, no prediction
    # one of MODELS; "parabolic3d": the decisions use where and how high a ball crosses the goal
    # (docs/decisions.md), which it predicts across bounces (lob height 0.5 s before: 2.7 cm
    # p50 against "parabolic"'s 12 cm, docs/world-model.md)
    model: str = "parabolic3d"
    reset_residual_m: float = 0.5  # a point this far off the prediction is a kick: reset
    # two points in a row this far off, to the same side, are a rebound (the sliding fit bends
    # towards a softer one and never leaves reset_residual_m); one alone is an outlier, dropped
    suspect_residual_m: float = 0.15
    # a ball lying still is suspect sooner: the first points of a kick from rest are held,
    # not averaged into the still track (which delays the reset by frames)
    still_suspect_residual_m: float = 0.10
    reset_sigmas: float = 3.0  # the reset gate widens to this many of the point's own error sigma_m
    # ... the suspect gate to this many: the stereo's sigma_m is its disparity quantisation, 13 cm
    # at 3 m, and at 3 sigma a ball kicked from rest went unnoticed for four frames
    suspect_sigmas: float = 1.0
    confirm_cos: float = 0.5  # "the same side": cosine between the two points' residuals
    min_std_m: float = 0.03  # the seed's not-moving check (5.2.3)
    airborne_margin_m: float = 0.10  # a point this far above rolling height is in the air
    fit_gravity: bool = False
    ballistics: BallisticsConfig = field(default_factory=BallisticsConfig)
    kalman: KalmanConfig = field(default_factory=KalmanConfig)

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"track.model must be one of {MODELS}, got {self.model!r}")
        if self.min_points < 2 or self.n_points < max(3, self.min_points):
            raise ValueError(f"track: need n_points >= max(3, min_points) and min_points >= 2, "
                             f"got {self.n_points} and {self.min_points}")


class TrackModel(Protocol):
    """What ``BallTrack`` asks of a model; times are seconds in the track's time base."""

    ready: bool
    airborne: bool
    three_d: bool  # models the height; a 2D model's gate ignores z

    def clear(self) -> None: ...
    def __len__(self) -> int: ...
    def add(self, t_s: float, x: float, y: float, z: float, sigma_m: float) -> None: ...
    def position_at(self, t_s: float) -> tuple[float, float, float]: ...
    def velocity(self) -> tuple[float, float, float]: ...
    def is_moving(self, min_std_m: float) -> bool: ...
    def crossing_x(self, x_line_m: float, t_now_s: float) -> tuple[float, float, float] | None: ...
    def landing(self, t_now_s: float) -> tuple[float, float, float] | None: ...


class SeedModel:
    """The linear model on the floor and, unless ``air`` is off, the parabola in the air.

    Both models see every point; a window holding a point higher than rolling height plus
    the margin is a lob and is predicted by the parabola (z clamped at rolling height).
    """

    def __init__(self, cfg: TrackConfig, ball_radius_m: float, air: bool = True) -> None:
        self.cfg, self.r, self.air, self.three_d = cfg, ball_radius_m, air, air
        self._lin = SlidingLinearModel(cfg.n_points)
        self._par = SlidingParabolicModel(cfg.n_points, cfg.fit_gravity, cfg.ballistics.g_mps2)
        self._zs: deque[float] = deque(maxlen=cfg.n_points)

    def clear(self) -> None:
        self._lin.clear()
        self._par.clear()
        self._zs.clear()

    def __len__(self) -> int:
        return len(self._lin)

    @property
    def ready(self) -> bool:
        return len(self._lin) >= self.cfg.min_points

    @property
    def airborne(self) -> bool:
        return self.air and bool(self._zs) and max(self._zs) > self.r + self.cfg.airborne_margin_m

    def add(self, t_s: float, x: float, y: float, z: float, sigma_m: float = 0.0) -> None:
        self._lin.add(t_s, x, y)
        if self.air:
            self._par.add(t_s, x, y, z)
            self._zs.append(z)

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        if self.airborne:
            x, y, z = self._par.position_at(t_s)
            return x, y, max(z, self.r)
        return (*self._lin.position_at(t_s), self.r)

    def velocity(self) -> tuple[float, float, float]:
        return self._par.velocity() if self.airborne else (*self._lin.velocity(), 0.0)

    def is_moving(self, min_std_m: float) -> bool:
        return (self._par if self.airborne else self._lin).is_moving(min_std_m)

    def crossing_x(self, x_line_m: float, t_now_s: float) -> tuple[float, float, float] | None:
        """Straight on at the newest velocity from the position now (seed 6.1, case 3)."""
        vx = self.velocity()[0]
        x_now = self.position_at(t_now_s)[0]
        if abs(vx) < 1e-6 or (x_line_m - x_now) / vx < 0.0:
            return None
        t = t_now_s + (x_line_m - x_now) / vx
        _, y, z = self.position_at(t)
        return t, y, z

    def landing(self, t_now_s: float) -> tuple[float, float, float] | None:
        if not self.airborne:
            return None
        t_land = self._par.time_at_height(self.r)
        if t_land is None or t_land < t_now_s:
            return None
        x, y, _ = self._par.position_at(t_land)
        return t_land, x, y


def make_model(cfg: TrackConfig, ball_radius_m: float) -> TrackModel:
    """The model ``cfg.model`` names."""
    if cfg.model in ("linear", "parabolic"):
        return SeedModel(cfg, ball_radius_m, air=cfg.model == "parabolic")
    if cfg.model == "parabolic3d":
        return Parabolic3DModel(cfg.n_points, ball_radius_m, cfg.ballistics, cfg.fit_gravity,
                                cfg.airborne_margin_m, cfg.min_points)
    return KalmanModel(cfg.n_points, ball_radius_m, cfg.kalman, cfg.ballistics, cfg.airborne_margin_m,
                       cfg.min_points)


class BallTrack:
    """The ball's track: ``cfg.model`` behind the residual gate, in integer nanoseconds."""

    def __init__(self, cfg: TrackConfig = TrackConfig(), ball_radius_m: float = 0.11) -> None:
        self.cfg, self.ball_radius_m = cfg, ball_radius_m
        self._model = make_model(cfg, ball_radius_m)
        self._gate = ResidualGate(cfg.reset_residual_m, cfg.suspect_residual_m, cfg.reset_sigmas,
                                  cfg.confirm_cos, cfg.suspect_sigmas)
        self.resets = 0
        self.clear()

    def clear(self) -> None:
        self._model.clear()
        self._gate.clear()
        self._t_base_ns = 0
        self._last: tuple[int, float, float, float] | None = None  # newest point in the model
        self._window: deque[tuple[float, float, float, float, float]] = deque(maxlen=self.cfg.n_points)

    def __len__(self) -> int:
        return len(self._model)

    @property
    def model(self) -> TrackModel:
        return self._model

    @property
    def ready(self) -> bool:
        return self._last is not None and self._model.ready

    @property
    def airborne(self) -> bool:
        return self._last is not None and self._model.airborne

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
        newest = self._gate.pending or self._last
        if newest is not None and t_ns < newest[0]:
            return False
        if self.ready:
            px, py, pz = self.predict(t_ns)
            dz = max(z_m, self.ball_radius_m) - pz if self._model.three_d else 0.0
            residual = (x_m - px, y_m - py, dz)
            verdict = self._gate.check(point, residual, sigma_m, self._suspect_gate())
            if verdict.action == RESET:
                self.clear()
                self.resets += 1
                for p in verdict.restart:
                    self._append(*p, sigma_m)
                return True
            if verdict.action == HOLD:
                return False
        self._append(*point, sigma_m)
        return False

    def _suspect_gate(self) -> float | None:
        """The suspect gate for the next point: tighter while the ball lies still."""
        return None if self._model.is_moving(self.cfg.min_std_m) else self.cfg.still_suspect_residual_m

    def _append(self, t_ns: int, x_m: float, y_m: float, z_m: float, sigma_m: float) -> None:
        if self._last is None:
            self._t_base_ns = t_ns
        self._model.add(self._t(t_ns), x_m, y_m, z_m, sigma_m)
        self._last = (t_ns, x_m, y_m, z_m)
        self._window.append((self._t(t_ns), x_m, y_m, z_m, max(sigma_m, MIN_SIGMA_M)))

    def predict(self, t_ns: int) -> tuple[float, float, float] | None:
        """Ball centre (x, y, z) at ``t_ns``; the newest point until the track is ready."""
        if self._last is None:
            return None
        if not self.ready:
            return self._last[1:]
        return self._model.position_at(self._t(t_ns))

    def uncertainty(self, t_ns: int) -> Uncertainty | None:
        """How well the track knows the ball at ``t_ns``: from a weighted line fit of each axis
        over the track's newest points, held against the model's own fit; None without points."""
        if self._last is None:
            return None
        pts = list(self._window)
        ts = [p[0] for p in pts]
        ws = [1.0 / p[4] ** 2 for p in pts]
        fits = [self._model.position_at(t) for t in ts] if self.ready else [p[1:4] for p in pts]
        t = self._t(t_ns)
        axes = [_axis_uncertainty(ts, [p[1 + k] for p in pts], [f[k] for f in fits], ws, t) for k in range(3)]
        return Uncertainty(tuple(a[0] for a in axes), tuple(a[1] for a in axes), tuple(a[2] for a in axes),
                           len(pts), max(0.0, (t_ns - self._t_base_ns) * 1e-9))

    def velocity(self) -> tuple[float, float, float]:
        """(vx, vy, vz) in m/s at the newest point; zeros until the track is ready."""
        return self._model.velocity() if self.ready else (0.0, 0.0, 0.0)

    def is_moving(self) -> bool:
        return self.ready and self._model.is_moving(self.cfg.min_std_m)

    def crossing_x(self, x_line_m: float, now_ns: int) -> tuple[float, float, float] | None:
        """(t_s_until, y_m, z_m) where the track crosses the line x = ``x_line_m``.

        None when the ball is not moving or moves away from the line (or already passed it).
        """
        if not self.is_moving():
            return None
        c = self._model.crossing_x(x_line_m, self._t(now_ns))
        return None if c is None else (c[0] - self._t(now_ns), c[1], c[2])

    def landing(self, now_ns: int) -> tuple[float, float, float] | None:
        """(t_s_until, x_m, y_m) where a ball in the air comes down to rolling height."""
        if not (self.ready and self.airborne):
            return None
        c = self._model.landing(self._t(now_ns))
        return None if c is None else (c[0] - self._t(now_ns), c[1], c[2])
