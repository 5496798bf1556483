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

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Protocol

from kerberos.world.ballistics import BallisticsConfig
from kerberos.world.gate import ACCEPT, HOLD, RESET, ResidualGate
from kerberos.world.kalman import KalmanConfig, KalmanModel
from kerberos.world.parabolic3d import Parabolic3DModel
from kerberos.world.track import MIN_SIGMA_M, SlidingLinearModel, SlidingParabolicModel

MODELS = ("linear", "parabolic", "parabolic3d", "kalman")
KICK_TIME_STEPS = 20  # the grid a kick's time is sought on between the old track and the new
LAUNCH_SIGMAS = 2.0  # a kick's new points this many of their errors above its origin on the floor: into the air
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
    # on, "parabolic3d" fits each point with its inverse variance (sigma_m), as ``uncertainty``
    # assumes: a 12 cm stereo fix bends a young track a tenth as much as a 3.5 cm fisheye fix.
    # Off: the suites moved within their spread, and a keeper put down 45 cm off its spot found
    # itself at 3.4 s instead of 1.5 s in the match test (docs/decisions.md, 2026-12-24, evening)
    weighted_fit: bool = False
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
    # a moving ball's suspect gate is this many of the track's own prediction error where the
    # point was taken (its fit's scatter: a fast or noisy track widens it), within
    # [suspect_floor_m, suspect_residual_m]: a deflection bends a well-followed track by less
    # than 0.15 m a frame, and the sliding fit bends with it (seed 5.2.4); None: suspect_residual_m
    suspect_track_sigmas: float | None = 2.5
    suspect_floor_m: float = 0.06
    confirm_cos: float = 0.5  # "the same side": cosine between the two points' residuals
    # two points further apart than a ball this fast could go (plus their errors) are not one
    # ball's: they never confirm each other (a ball placed anew; RoboCup kickers reach ~10 m/s)
    max_speed_mps: float | None = 15.0
    min_std_m: float = 0.03  # the seed's not-moving check (5.2.3)
    airborne_margin_m: float = 0.10  # a point this far above rolling height is in the air
    # a point up to this much older than the newest is put in its place (the stereo pair, matched
    # on the right camera's later frame, reports after a fisheye frame captured after it); older,
    # or arriving while a suspect point is held, it is dropped (0: every older point dropped)
    late_max_s: float = 0.06
    # a kick starts where the ball left its old track (a ball at rest: where it lay): that point,
    # at the time the new track's points place it, becomes the new track's first (one frame
    # sooner ready, and a long lever for the direction); only when their line passes within this
    kick_origin_m: float | None = 0.20
    # a velocity change smaller than this is no kick to anchor (a ball at rest placed anew)
    kick_origin_min_speed_mps: float = 0.3
    # ... nor one within this many of the old track's own velocity error: a young track bent by
    # one far stereo fix (taken while the head turned) "moves", and the good points after it
    # would be anchored on its made-up path (seed 3's staging 234 of the saves suite)
    kick_origin_speed_sigmas: float = 2.0
    # the new points time the old track's point once they span this long (two fixes a few
    # milliseconds apart time nothing)
    kick_origin_min_span_s: float = 0.02
    # new points whose line times nothing (one a noisy stereo fix a frame before a fisheye fix)
    # still anchor if a straight path from the old track, at a time between its newest point and
    # their first, passes each of them within this many of its errors (None: no such anchor)
    kick_origin_sigmas: float | None = 3.0
    # ... only for a kick seen soon: the old track's newest point at most this long before the
    # new first (a ball unseen for longer fits a slow path from anywhere: a ball placed anew)
    kick_origin_max_gap_s: float = 0.05
    # the window looked back at: a point this many of its own errors off the line through the
    # others (leave one out; the height less gravity's fall in the air), whose leaving puts every
    # other point within it, is dropped; the gate only sees a point against the track before it,
    # and a young track's gate is wide (None: no look back). Only from ``outlier_min_points``
    # on (fewer points cannot tell which one is off), and never the newest point (the gate's)
    outlier_sigmas: float | None = 5.0
    outlier_min_points: int = 5
    # after a reset the old track is kept for this many points: one that lies within the old
    # track's suspect gate takes it back, and the reset is undone (two tail fixes in a row, to
    # the same side, are no rebound; a kick's points only get further from the old track). 0: never.
    # Off by default: with 2 the put-down keeper of tests/sim/test_match.py saves its first shot
    # by a hard turn, and the lines' heading correction (0.15 degrees a frame at most) lags it to
    # 1.2 degrees; docs/world-model.md has what 2 measured
    revert_points: int = 0
    fit_gravity: bool = False
    ballistics: BallisticsConfig = field(default_factory=BallisticsConfig)
    kalman: KalmanConfig = field(default_factory=KalmanConfig)

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"track.model must be one of {MODELS}, got {self.model!r}")
        if self.min_points < 2 or self.n_points < max(3, self.min_points):
            raise ValueError(f"track: need n_points >= max(3, min_points) and min_points >= 2, "
                             f"got {self.n_points} and {self.min_points}")
        if self.suspect_track_sigmas is not None and not (
                self.suspect_track_sigmas > 0 and 0 < self.suspect_floor_m <= self.suspect_residual_m):
            raise ValueError("track: need suspect_track_sigmas > 0 and 0 < suspect_floor_m <= suspect_residual_m, "
                             f"got {self.suspect_track_sigmas} and {self.suspect_floor_m}")
        if self.max_speed_mps is not None and self.max_speed_mps <= 0:
            raise ValueError(f"track.max_speed_mps must be positive (or none), got {self.max_speed_mps}")
        for name in ("late_max_s", "kick_origin_min_speed_mps", "kick_origin_speed_sigmas", "kick_origin_min_span_s",
                     "kick_origin_max_gap_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"track.{name} must not be negative, got {getattr(self, name)}")
        if self.kick_origin_sigmas is not None and self.kick_origin_sigmas <= 0:
            raise ValueError(f"track.kick_origin_sigmas must be positive (or none), got {self.kick_origin_sigmas}")
        if self.revert_points < 0:
            raise ValueError(f"track.revert_points must be 0 or more, got {self.revert_points}")
        if self.outlier_sigmas is not None and (self.outlier_sigmas <= 0 or self.outlier_min_points < 4):
            raise ValueError("track: need outlier_sigmas > 0 (or none) and outlier_min_points >= 4, "
                             f"got {self.outlier_sigmas} and {self.outlier_min_points}")
        if self.kick_origin_m is not None and self.kick_origin_m < 0:
            raise ValueError(f"track.kick_origin_m must not be negative, got {self.kick_origin_m}")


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
                                cfg.airborne_margin_m, cfg.min_points, cfg.weighted_fit)
    return KalmanModel(cfg.n_points, ball_radius_m, cfg.kalman, cfg.ballistics, cfg.airborne_margin_m,
                       cfg.min_points)


def window_outlier(pts: list[tuple[float, float, float, float, float]], sigmas: float, fall_mps2: float = 0.0,
                   three_d: bool = True) -> int | None:
    """The index of the one point of ``pts`` (t_s, x, y, z, sigma_m; in time order) that lies
    more than ``sigmas`` of its error off the weighted straight line through the others, when
    without it every other point lies within that of the line through the rest; None if there
    is none (or more than one: a bend is the gate's, seed 5.2.4). The newest point is never
    the one. The height counts with ``fall_mps2`` t^2 added (gravity's fall in the air), and
    only with ``three_d``. The errors are grown by how much more the other points scatter
    than they say (points that all claim too little are no outliers).

    Leave-one-out residuals of a weighted line (per axis, the same weights) come from the fit
    of all the points: e_i / (1 - h_i), with variance sigma_i^2 / (1 - h_i).
    """
    n = len(pts)
    if n < 4:
        return None
    ws = [1.0 / p[4] ** 2 for p in pts]
    axes = 3 if three_d else 2

    def fit(use: list[int]) -> tuple[list[float], float]:
        """Each point's leave-one-out distance in its errors, and the fit's chi^2 per degree of
        freedom on the axis that scatters most."""
        sw = sum(ws[j] for j in use)
        tm = sum(ws[j] * pts[j][0] for j in use) / sw
        stt = sum(ws[j] * (pts[j][0] - tm) ** 2 for j in use)
        if stt <= 0.0:
            return [0.0] * len(use), 1.0
        lev = [ws[j] * (1.0 / sw + (pts[j][0] - tm) ** 2 / stt) for j in use]
        z2, chi2 = [0.0] * len(use), 0.0  # chi2: the axis that scatters most
        for k in range(axes):
            chi2_k = 0.0
            vals = [pts[j][1 + k] + (fall_mps2 * pts[j][0] ** 2 if k == 2 else 0.0) for j in use]
            vm = sum(ws[j] * v for j, v in zip(use, vals)) / sw
            slope = sum(ws[j] * (pts[j][0] - tm) * (v - vm) for j, v in zip(use, vals)) / stt
            for m, (j, v) in enumerate(zip(use, vals)):
                e2 = ws[j] * (v - vm - slope * (pts[j][0] - tm)) ** 2
                chi2_k += e2
                z2[m] += e2 / max(1.0 - lev[m], 1e-6)
            chi2 = max(chi2, chi2_k)
        return [math.sqrt(v) for v in z2], chi2 / max(1, len(use) - 2)

    z, _ = fit(list(range(n)))
    worst = max(range(n - 1), key=lambda j: z[j])
    if z[worst] <= sigmas:
        return None
    z_rest, scale = fit([j for j in range(n) if j != worst])
    gate = sigmas * math.sqrt(max(1.0, scale))
    return worst if z[worst] > gate and max(z_rest) <= gate else None


class BallTrack:
    """The ball's track: ``cfg.model`` behind the residual gate, in integer nanoseconds."""

    def __init__(self, cfg: TrackConfig = TrackConfig(), ball_radius_m: float = 0.11) -> None:
        self.cfg, self.ball_radius_m = cfg, ball_radius_m
        self._model = make_model(cfg, ball_radius_m)
        self._gate = self._new_gate()
        self.resets = 0
        self.dropped = 0  # points the look back dropped
        self.reverted = 0  # resets undone (``TrackConfig.revert_points``)
        self.clear()

    def _new_gate(self) -> ResidualGate:
        cfg = self.cfg
        return ResidualGate(cfg.reset_residual_m, cfg.suspect_residual_m, cfg.reset_sigmas,
                            cfg.confirm_cos, cfg.suspect_sigmas, cfg.max_speed_mps)

    def clear(self) -> None:
        self._model.clear()
        self._gate.clear()
        self._t_base_ns = 0
        self._last: tuple[int, float, float, float] | None = None  # newest point in the model
        self._window: deque[tuple[float, float, float, float, float]] = deque(maxlen=self.cfg.n_points)
        # where the old track was left: (t_ns, position, velocity, sigma_m, the least velocity change a kick makes)
        self._kick_from: tuple[int, tuple, tuple, float, float] | None = None
        self._held_sigma_m = 0.0  # the error of the point the gate holds
        self._before_reset: BallTrack | None = None  # the old track, kept for revert_points points
        self._revert_left = 0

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

    @property
    def held(self) -> tuple[int, float, float, float] | None:
        """The suspect point the gate holds back (t_ns, x_m, y_m, z_m), if any."""
        return self._gate.pending

    def _t(self, t_ns: int) -> float:
        return (t_ns - self._t_base_ns) * 1e-9

    def add(self, t_ns: int, x_m: float, y_m: float, z_m: float, sigma_m: float = 0.0) -> bool:
        """Add an observation; returns True when it disagreed with the track and reset it.

        A point older than the newest one (a slower pipeline's frame) is put in its place if it
        agrees with the track (``add_late``), else ignored.
        """
        point = (t_ns, x_m, y_m, z_m)
        newest = self._gate.pending or self._last
        if newest is not None and t_ns < newest[0]:
            self.add_late(t_ns, x_m, y_m, z_m, sigma_m)
            return False
        if self._before_reset is not None:
            self._revert_if_old_holds(point, sigma_m)
        if self.ready:
            held = self._gate.pending
            verdict = self._gate.check(point, self._residual(point), sigma_m, self._suspect_gate(t_ns, sigma_m))
            if verdict.action != ACCEPT and self._young_look_back(point, sigma_m, held):
                return False
            if verdict.action == RESET:
                self._restart(verdict.restart, sigma_m, held)
                return True
            if verdict.action == HOLD:
                self._held_sigma_m = sigma_m
                return False
        self._append(*point, sigma_m)
        if self._kick_from is not None:
            self._place_kick_origin()
        self._drop_outlier()
        return False

    def _drop_outlier(self) -> None:
        """Look back over the model's points (``TrackConfig.outlier_sigmas``); drop one if off."""
        cfg = self.cfg
        n = len(self._model)
        if cfg.outlier_sigmas is None or n < cfg.outlier_min_points or isinstance(self._model, KalmanModel):
            return
        pts = list(self._window)[-n:]
        fall = 0.5 * cfg.ballistics.g_mps2 if self._model.airborne else 0.0
        i = window_outlier(pts, cfg.outlier_sigmas, fall, three_d=self._model.three_d)
        if i is not None:
            self.dropped += 1
            self._refit(pts[:i] + pts[i + 1:])

    def _young_look_back(self, point, sigma_m: float, held) -> bool:
        """A young track (fewer than ``outlier_min_points``, where the look back after each point
        cannot run) that disagrees with ``point``: if one of its own points lies off the line
        through the others and ``point`` (and the point the gate held), that one is dropped and
        the new ones taken (True). A tail fix among a kick's first three points bends their fit,
        and the good points after it were held and then started a track of their own, anchored
        where the bent one was left."""
        cfg = self.cfg
        n = len(self._model)
        if cfg.outlier_sigmas is None or n >= cfg.outlier_min_points or isinstance(self._model, KalmanModel):
            return False
        pts = list(self._window)[-n:]
        new = [(self._t(point[0]), *point[1:], max(sigma_m, MIN_SIGMA_M))]
        if held is not None and held[0] < point[0]:
            new.insert(0, (self._t(held[0]), *held[1:], max(self._held_sigma_m, MIN_SIGMA_M)))
        if new[0][0] <= pts[-1][0]:
            return False
        fall = 0.5 * cfg.ballistics.g_mps2 if self._model.airborne else 0.0
        i = window_outlier(pts + new, cfg.outlier_sigmas, fall, three_d=self._model.three_d)
        if i is None or i >= n:
            return False
        self.dropped += 1
        self._gate.clear()
        self._refit(pts[:i] + pts[i + 1:] + new)
        self._last = point
        if self._kick_from is not None:
            self._place_kick_origin()
        return True

    def _revert_if_old_holds(self, point, sigma_m: float) -> None:
        """Undo the last reset when ``point`` lies within the old track's suspect gate."""
        old, self._before_reset = self._before_reset, None
        gate = old._suspect_gate(point[0], sigma_m)
        gate = max(self.cfg.suspect_residual_m if gate is None else gate, self.cfg.suspect_sigmas * sigma_m)
        if old.residual_m(*point) > gate:
            self._revert_left -= 1
            self._before_reset = old if self._revert_left > 0 else None
            return
        counts = self.resets, self.dropped, self.reverted + 1
        self.__dict__.update(old.__dict__)
        self.resets, self.dropped, self.reverted = counts

    def _restart(self, points, sigma_m: float, held) -> None:
        """A new track from ``points`` (the gate's restart: ``held``, the point the gate held
        before, with its own error if among them, the others with ``sigma_m``), anchored where
        the old one was left. The old one is kept aside for ``revert_points`` points."""
        origin = self._leave_point()
        held_sigma = self._held_sigma_m
        old = None
        if self.cfg.revert_points > 0 and self.ready:
            old = BallTrack.__new__(BallTrack)
            old.__dict__.update(self.__dict__)
            old._before_reset = None
            self._model, self._gate = make_model(self.cfg, self.ball_radius_m), self._new_gate()
        self.clear()
        self._before_reset, self._revert_left = old, self.cfg.revert_points
        self.resets += 1
        for p in points:
            self._append(*p, held_sigma if p == held else sigma_m)
        self._kick_from = origin
        if origin is not None:
            self._place_kick_origin()

    def add_late(self, t_ns: int, x_m: float, y_m: float, z_m: float, sigma_m: float = 0.0) -> bool:
        """Put a point older than the newest into the track in its time order; True if taken.

        Only within ``late_max_s`` of the newest point and after the track's first, into a model
        that refits from its points (not the Kalman filter, nor a young window after a bounce
        that predicts from the bounce); into a ready track only within the suspect gate of its
        prediction at the point's time. The model is refitted from its own points with this one
        among them. While a suspect point is held, a late point captured between the track's
        newest and the held one can only confirm it (``ResidualGate.check_earlier``: the two
        reset the track); otherwise it is dropped.
        """
        n = len(self._model)
        held = self._gate.pending
        if held is not None:
            if not (self.ready and self._last[0] < t_ns < held[0]
                    and (held[0] - t_ns) * 1e-9 <= self.cfg.late_max_s):
                return False
            point = (t_ns, x_m, y_m, z_m)
            verdict = self._gate.check_earlier(point, self._residual(point), sigma_m, self._suspect_gate(t_ns, sigma_m))
            if verdict.action != RESET:
                return False
            self._restart(verdict.restart, sigma_m, held)
            return True
        if (self._last is None or isinstance(self._model, KalmanModel)
                or (self.ready and n < self.cfg.min_points) or (self._last[0] - t_ns) * 1e-9 > self.cfg.late_max_s):
            return False
        pts = list(self._window)[-n:]
        t_s = self._t(t_ns)
        if t_s <= pts[0][0] or any(p[0] == t_s for p in pts):
            return False
        if self.ready:
            gate = self._suspect_gate(t_ns, sigma_m)
            gate = max(self.cfg.suspect_residual_m if gate is None else gate, self.cfg.suspect_sigmas * sigma_m)
            if self.residual_m(t_ns, x_m, y_m, z_m) > gate:
                return False
        pts.append((t_s, x_m, y_m, z_m, max(sigma_m, MIN_SIGMA_M)))
        pts.sort(key=lambda p: p[0])
        self._refit(pts[-self.cfg.n_points:])
        if self._kick_from is not None:
            self._place_kick_origin()
        return True

    def _residual(self, point: tuple[int, float, float, float]) -> tuple[float, float, float]:
        """The point minus the track's prediction at its time (no height for a 2D model)."""
        t_ns, x_m, y_m, z_m = point
        px, py, pz = self.predict(t_ns)
        return x_m - px, y_m - py, max(z_m, self.ball_radius_m) - pz if self._model.three_d else 0.0

    def residual_m(self, t_ns: int, x_m: float, y_m: float, z_m: float) -> float:
        """How far a point lies from the track's prediction at its time (the gate's measure)."""
        return math.hypot(*self._residual((t_ns, x_m, y_m, z_m)))

    def _refit(self, pts: list[tuple[float, float, float, float, float]]) -> None:
        """The model and the window from ``pts`` (seconds in the track's time base), in order."""
        self._model.clear()
        self._window.clear()
        for p in pts:
            self._model.add(*p)
            self._window.append(p)

    def _leave_point(self) -> tuple[int, tuple, tuple, float, float] | None:
        """(t_ns, position, velocity, sigma_m, least kick) of the old track at its newest point,
        if on: the least kick is the velocity change that tells a kick from this track's own
        velocity error (``kick_origin_min_speed_mps``, ``kick_origin_speed_sigmas``)."""
        cfg = self.cfg
        if cfg.kick_origin_m is None or self._last is None:
            return None
        t_ns = self._last[0]
        unc = self.uncertainty(t_ns)
        sigma = max(MIN_SIGMA_M, math.sqrt(max(unc.var_m2[0], unc.var_m2[1]))) if unc else MIN_SIGMA_M
        sigma_v = math.sqrt(unc.var_v_m2ps2[0] + unc.var_v_m2ps2[1]) if unc else 0.0
        moving = self._model.is_moving(cfg.min_std_m)
        v = self._model.velocity() if moving else (0.0, 0.0, 0.0)
        least = max(cfg.kick_origin_min_speed_mps, cfg.kick_origin_speed_sigmas * sigma_v)
        return t_ns, self._model.position_at(self._t(t_ns)), v, sigma, least

    def _place_kick_origin(self) -> None:
        """Put where the ball left its old track first in the new one, once it can be timed.

        The ball left the old track (a ball at rest: its rest point) between the old track's
        newest point and the new track's first. The time is where the line through the new
        points, once they span ``kick_origin_min_span_s``, passes nearest the old track
        carried on at its velocity; the point is the old track's there. Too far from the new
        line, a time outside that interval by more than the interval, or a new track too little
        different from the old to be a kick: no anchor (a ball placed anew, or new points that
        are not one straight kick).
        """
        pts = list(self._window)
        if len(pts) < 2 or pts[-1][0] - pts[0][0] < self.cfg.kick_origin_min_span_s:
            return
        t_old_ns, pa, va, sigma0, least = self._kick_from
        self._kick_from = None
        n = len(pts)
        tm = sum(p[0] for p in pts) / n
        pm = [sum(p[1 + k] for p in pts) / n for k in range(3)]
        stt = sum((p[0] - tm) ** 2 for p in pts)
        v = [sum((p[0] - tm) * (p[1 + k] - pm[k]) for p in pts) / stt for k in range(3)]
        t_old, t_first = self._t(t_old_ns), pts[0][0]
        # old(t) - new(t) = c + w t: nearest at t = -c.w / w.w
        w = [va[k] - v[k] for k in range(3)]
        c = [pa[k] - va[k] * t_old - pm[k] + v[k] * tm for k in range(3)]
        w2 = sum(x * x for x in w)
        if w2 < least ** 2:
            return
        tk = -sum(c[k] * w[k] for k in range(3)) / w2
        if t_old - (t_first - t_old) <= tk <= t_first and math.sqrt(
                sum((c[k] + w[k] * max(tk, t_old)) ** 2 for k in range(3))) <= self.cfg.kick_origin_m:
            tk = max(tk, t_old)
        else:
            tk = self._kick_time_from_path(pts, t_old, pa, va, least)
            if tk is None:
                return
        p0 = [pa[k] + va[k] * (tk - t_old) for k in range(3)]
        p0[2] = max(p0[2], self.ball_radius_m)
        self._refit([(tk, *p0, sigma0)] + pts)
        if self._launched_from_floor(p0[2], pts):
            self._model.launch()

    def _launched_from_floor(self, z0: float, pts) -> bool:
        """A kick into the air: from an origin on the floor, every new point above it by more
        than ``LAUNCH_SIGMAS`` of its error and the newest above the airborne margin. The
        origin at rolling height and the first points of a lob outvote the one high point (the
        track took the lob's next point for a rolling ball's and reset: seen in the prediction
        bench once the ball was seen lying before the kick)."""
        if (not hasattr(self._model, "launch") or self._model.airborne
                or z0 > self.ball_radius_m + self.cfg.airborne_margin_m):
            return False
        return (len(pts) >= 2 and all(p[3] - z0 > LAUNCH_SIGMAS * p[4] for p in pts)
                and pts[-1][3] > self.ball_radius_m + self.cfg.airborne_margin_m)

    def _kick_time_from_path(self, pts, t_old: float, pa, va, least: float) -> float | None:
        """When the new points' own line times nothing, and the old track was seen at most
        ``kick_origin_max_gap_s`` before them: the time in [t_old, their first] whose
        straight path from the old track there (the velocity fitted to the points, weighted by
        their errors) passes each point within ``kick_origin_sigmas`` of its error, the best
        such time on a grid of the interval; None if there is none, or the path's velocity is
        too little different from the old track's (less than ``least``) or faster than a ball goes."""
        cfg = self.cfg
        t_first, best = pts[0][0], None
        if cfg.kick_origin_sigmas is None or t_first - t_old > cfg.kick_origin_max_gap_s:
            return None
        for j in range(KICK_TIME_STEPS + 1):
            tk = t_old + (t_first - t_old) * j / KICK_TIME_STEPS
            a = [pa[k] + va[k] * (tk - t_old) for k in range(3)]
            stt = sum((p[0] - tk) ** 2 / p[4] ** 2 for p in pts)
            v = [sum((p[0] - tk) * (p[1 + k] - a[k]) / p[4] ** 2 for p in pts) / stt for k in range(3)]
            off = [math.sqrt(sum((p[1 + k] - a[k] - v[k] * (p[0] - tk)) ** 2 for k in range(3))) / p[4] for p in pts]
            if max(off) <= cfg.kick_origin_sigmas and (best is None or sum(x * x for x in off) < best[0]):
                best = (sum(x * x for x in off), tk, v)
        if best is None:
            return None
        _, tk, v = best
        if sum((v[k] - va[k]) ** 2 for k in range(3)) < least ** 2:
            return None
        if cfg.max_speed_mps is not None and math.hypot(*v) > cfg.max_speed_mps:
            return None
        return tk

    def _suspect_gate(self, t_ns: int, sigma_m: float) -> float | None:
        """The suspect gate for a point at ``t_ns`` of error ``sigma_m``: tighter while the ball
        lies still; for a moving ball ``suspect_track_sigmas`` of how far such a point is expected
        off the prediction there (the prediction's error and the point's, both grown by how much
        more the track's points scatter than they say), within [suspect_floor_m,
        suspect_residual_m]; None: the gate's own."""
        cfg = self.cfg
        if not self._model.is_moving(cfg.min_std_m):
            return cfg.still_suspect_residual_m
        if cfg.suspect_track_sigmas is None or not self.ready:
            return None
        pts, ts, ws, fits = self._window_fit()
        t = self._t(t_ns)
        var = [_axis_uncertainty(ts, [p[1 + k] for p in pts], [f[k] for f in fits], ws, t)[0] for k in (0, 1)]
        chi2 = sum(w * ((p[1] - f[0]) ** 2 + (p[2] - f[1]) ** 2) for w, p, f in zip(ws, pts, fits))
        scale = max(1.0, chi2 / max(1, 2 * len(pts) - 4))  # two axes, two parameters each
        spread2 = var[0] + var[1] + 2.0 * scale * max(sigma_m, MIN_SIGMA_M) ** 2
        return min(cfg.suspect_residual_m, max(cfg.suspect_floor_m, cfg.suspect_track_sigmas * math.sqrt(spread2)))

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

    def _window_fit(self):
        """The window's points, their times and weights (inverse variances), and the model's fit
        at each (the points themselves until the track is ready)."""
        pts = list(self._window)
        ts = [p[0] for p in pts]
        ws = [1.0 / p[4] ** 2 for p in pts]
        fits = [self._model.position_at(t) for t in ts] if self.ready else [p[1:4] for p in pts]
        return pts, ts, ws, fits

    def uncertainty(self, t_ns: int) -> Uncertainty | None:
        """How well the track knows the ball at ``t_ns``: from a weighted line fit of each axis
        over the track's newest points, held against the model's own fit; None without points."""
        if self._last is None:
            return None
        pts, ts, ws, fits = self._window_fit()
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
