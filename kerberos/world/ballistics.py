"""Where a ball goes from a known state: flight, bounces, rolling to a stop (for seed 5.2, 7.1).

The track models (``kerberos.world.parabolic3d``, ``kerberos.world.kalman``) estimate the
ball's state now; these functions carry it forward. Field frame, metres, seconds; the state
is the ball's centre, so a ball on the floor has ``z == ball_radius_m``. A state is a plain
tuple ``(t_s, x, y, z, vx, vy, vz)`` because these run at every frame.

The model is the one the seed's keeper lives in, with the constants as config: flight under
gravity without drag; a bounce keeps ``restitution`` of the vertical and ``tangential_keep``
of the horizontal speed, and one slower than ``settle_vz_mps`` ends in rolling; rolling
decelerates by ``roll_decel_mps2 + roll_drag_per_s * speed``. The defaults are the values of
the simulated hall; a real ball only needs them roughly (the residual gate of the ball track
resets a track that disagrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

State = tuple[float, float, float, float, float, float, float]  # (t_s, x, y, z, vx, vy, vz)
Segment = tuple[str, State, float]  # (kind 'flight' | 'roll' | 'rest', start state, duration s)

_FLOOR_EPS_M = 1e-6
_NEWTON_STEPS = 30


@dataclass(frozen=True, slots=True)
class BallisticsConfig:
    """What the predictors assume of the ball (defaults: the simulated hall's physics)."""

    g_mps2: float = 9.81
    restitution: float = 0.6  # vertical speed kept by a bounce
    tangential_keep: float = 0.8  # horizontal speed kept by a bounce
    settle_vz_mps: float = 0.25  # a bounce slower than this ends in rolling
    roll_decel_mps2: float = 0.4  # rolling resistance: constant part
    roll_drag_per_s: float = 0.05  # ... and the part proportional to speed
    max_bounces: int = 8  # followed at most; then the ball is taken to roll

    def __post_init__(self) -> None:
        if self.g_mps2 <= 0:
            raise ValueError(f"ballistics.g_mps2 must be positive, got {self.g_mps2}")
        for name in ("restitution", "tangential_keep"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"ballistics.{name} must be in [0, 1], got {getattr(self, name)}")
        for name in ("settle_vz_mps", "roll_decel_mps2", "roll_drag_per_s", "max_bounces"):
            if getattr(self, name) < 0:
                raise ValueError(f"ballistics.{name} must be >= 0, got {getattr(self, name)}")


def time_to_floor(height_m: float, vz_mps: float, g_mps2: float) -> float:
    """Seconds until a centre ``height_m`` above rolling height comes down to it (>= 0)."""
    disc = vz_mps * vz_mps + 2.0 * g_mps2 * height_m
    return max(0.0, (vz_mps + math.sqrt(max(disc, 0.0))) / g_mps2)


def _roll_stop_s(speed: float, a: float, k: float) -> float:
    """Time for a ball rolling at ``speed`` to stop under dv/dt = -(a + k v)."""
    if speed <= 0.0:
        return 0.0
    if a <= 0.0:
        return math.inf
    return speed / a if k <= 0.0 else math.log1p(k * speed / a) / k


def _roll_distance(speed: float, tau: float, a: float, k: float) -> tuple[float, float]:
    """(distance, speed) after rolling ``tau`` s (tau before the stop) from ``speed``."""
    if k <= 0.0:
        return speed * tau - 0.5 * a * tau * tau, speed - a * tau
    decay = math.exp(-k * tau)
    return ((speed + a / k) * (1.0 - decay) - a * tau) / k, (speed + a / k) * decay - a / k


def _roll_time(speed: float, dist: float, t_stop: float, a: float, k: float) -> float | None:
    """Time to roll ``dist`` m from ``speed``, or None when the ball stops short of it.

    Newton from below on the concave distance curve: every step stays below the root.
    """
    if speed <= 0.0:
        return None
    if t_stop < math.inf and _roll_distance(speed, t_stop, a, k)[0] < dist:
        return None
    tau = dist / speed
    for _ in range(_NEWTON_STEPS):
        s, v = _roll_distance(speed, tau, a, k)
        step = (dist - s) / max(v, 1e-9)
        tau = min(tau + step, t_stop)
        if abs(step) < 1e-9:
            break
    return tau


def bounce(state: State, cfg: BallisticsConfig) -> State:
    """The state just after a ground impact of ``state`` (whose z is the floor's)."""
    t, x, y, z, vx, vy, vz = state
    vz_out = -cfg.restitution * vz if vz < 0.0 else vz
    if vz_out < cfg.settle_vz_mps:
        vz_out = 0.0
    keep = cfg.tangential_keep
    return t, x, y, z, vx * keep, vy * keep, vz_out


def segments(state: State, r: float, cfg: BallisticsConfig) -> Iterator[Segment]:
    """The ball's future as pieces: flights between bounces, the roll, then rest."""
    t, x, y, z, vx, vy, vz = state
    g = cfg.g_mps2
    for _ in range(cfg.max_bounces + 1):
        if z <= r + _FLOOR_EPS_M and abs(vz) <= cfg.settle_vz_mps:
            break  # on the floor: rolls (a faster fall at the floor bounces now)
        tau = time_to_floor(z - r, vz, g)
        yield "flight", (t, x, y, z, vx, vy, vz), tau
        t, x, y, vz = t + tau, x + vx * tau, y + vy * tau, vz - g * tau
        t, x, y, z, vx, vy, vz = bounce((t, x, y, r, vx, vy, vz), cfg)
    speed = math.hypot(vx, vy)
    a, k = cfg.roll_decel_mps2, cfg.roll_drag_per_s
    t_stop = _roll_stop_s(speed, a, k)
    yield "roll", (t, x, y, r, vx, vy, 0.0), t_stop
    if t_stop < math.inf:
        d, _ = _roll_distance(speed, t_stop, a, k)
        ux, uy = (vx / speed, vy / speed) if speed > 0.0 else (0.0, 0.0)
        yield "rest", (t + t_stop, x + ux * d, y + uy * d, r, 0.0, 0.0, 0.0), math.inf


def _along(kind: str, s: State, tau: float, cfg: BallisticsConfig) -> State:
    """The state ``tau`` s into one segment (tau may be negative for the first one)."""
    t, x, y, z, vx, vy, vz = s
    if kind == "flight":
        g = cfg.g_mps2
        return t + tau, x + vx * tau, y + vy * tau, z + (vz - 0.5 * g * tau) * tau, vx, vy, vz - g * tau
    if kind == "rest":
        return t + tau, x, y, z, 0.0, 0.0, 0.0
    speed = math.hypot(vx, vy)
    if speed <= 0.0:
        return t + tau, x, y, z, 0.0, 0.0, 0.0
    if tau < 0.0:  # before the state: straight back at its speed
        return t + tau, x + vx * tau, y + vy * tau, z, vx, vy, 0.0
    d, v = _roll_distance(speed, tau, cfg.roll_decel_mps2, cfg.roll_drag_per_s)
    ux, uy = vx / speed, vy / speed
    return t + tau, x + ux * d, y + uy * d, z, ux * v, uy * v, 0.0


def state_at(state: State, t_s: float, r: float, cfg: BallisticsConfig) -> State:
    """The ball's state at absolute time ``t_s``, across bounces and the roll."""
    for kind, s, dur in segments(state, r, cfg):
        if t_s <= s[0] + dur:
            return _along(kind, s, t_s - s[0], cfg)
    raise AssertionError("segments end with an endless piece")


def landing(state: State, r: float, cfg: BallisticsConfig,
            after_s: float = -math.inf) -> tuple[float, float, float] | None:
    """(t_s, x, y) of the first ground impact after ``after_s`` (and after the state's time).

    None once the ball rolls.
    """
    for kind, s, dur in segments(state, r, cfg):
        if kind != "flight":
            return None
        t, x, y, _, vx, vy, _ = s
        if t + dur >= after_s:
            return t + dur, x + vx * dur, y + vy * dur
    return None


def crossing_x(state: State, x_line_m: float, r: float,
               cfg: BallisticsConfig) -> tuple[float, float, float] | None:
    """(t_s, y, z) where the ball's centre next crosses x = ``x_line_m``.

    None when it moves away from the line or stops before it.
    """
    for kind, s, dur in segments(state, r, cfg):
        t, x, y, z, vx, vy, vz = s
        if kind == "rest" or vx == 0.0 or (x_line_m - x) / vx < 0.0:
            return None
        if kind == "flight":
            tau = (x_line_m - x) / vx
            if tau <= dur:
                return t + tau, y + vy * tau, z + (vz - 0.5 * cfg.g_mps2 * tau) * tau
            continue
        speed = math.hypot(vx, vy)
        dist = (x_line_m - x) * speed / vx  # along the path
        tau = _roll_time(speed, dist, dur, cfg.roll_decel_mps2, cfg.roll_drag_per_s)
        if tau is None:
            return None
        return t + tau, y + vy / speed * dist, r
    return None
